//! The integration tests, one binary (one link of the library instead of one per file):
//! each module holds the tests of one stage or concern, `common` the helpers they share.
//! A test that takes more than about 9 s on 2 cores (a whole-clip run, the realistic suite, a
//! thread-count sweep) is named `slow_…`: `cargo test -- --skip slow_` is the fast inner loop,
//! and CI runs them all.

mod codec_roundtrip;
mod common;
mod correct_loop;
mod fuzz;
mod icp;
mod ownership;
mod recon_light;
mod recon_plate;
mod recon_sfs;
mod recon_stages;
mod recon_water;
mod recon_water_oracle;
mod recording;
mod render_fidelity;
mod render_frame;
mod report;
mod robustness;
mod scene_extremes;
mod shards;
mod sph_contact;
mod sph_dam_break;
mod sph_entry;
mod sph_extremes;
mod sph_fluid;
mod sph_region;
mod sph_rings;
mod sph_scripted;
mod sph_solids;
mod sph_splash;
mod sph_wake;
mod surface_mesh;
mod trade;
mod usd_export;
mod video_sources;
mod wave_theory;

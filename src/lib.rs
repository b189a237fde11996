//! vsph: a single video of water turned into a physically simulated 3D water animation
//! (Wang, Wang, Qin, Zhang, "Video-based fluid reconstruction and its coupling with SPH
//! simulation"), as a recorded-data toolkit: every intermediate is logged to an MCAP channel
//! and mirrored to Rerun, and any stage can be replayed from a log.

pub mod artifact;
pub mod correct;
pub mod ids;
pub mod log;
pub mod outputs;
pub mod pipeline;
pub mod presets;
pub mod progress;
pub mod recon;
pub mod render;
pub mod report;
pub mod scene;
pub mod shading;
pub mod sim;
pub mod simd;
pub mod stages;
pub mod stop;
pub mod surface;
pub mod synth;
pub mod video;

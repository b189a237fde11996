//! The channel table: every topic vsph writes, the kind of artifact it carries and the stage
//! that produces it (design.md, "Pipeline").

use super::codec::ChannelKind;
use super::codec::JsonSchema;

pub const VIDEO_FRAME: &str = "/video/frame";
pub const TRUTH_HEIGHT: &str = "/truth/height";
pub const TRUTH_VELOCITY: &str = "/truth/velocity";
pub const RECON_HEIGHT_RAW: &str = "/recon/height_raw";
pub const RECON_HEIGHT: &str = "/recon/height";
pub const RECON_REMAP: &str = "/recon/remap";
pub const RECON_VELOCITY: &str = "/recon/velocity";
pub const RECON_VOLUME: &str = "/recon/volume";
pub const SPH_STATE: &str = "/sph/state";
pub const SPH_SOLID_PREFIX: &str = "/sph/solid/";
pub const CORRECT_ICP: &str = "/correct/icp";
pub const CORRECT_STATE: &str = "/correct/state";
pub const CORRECT_NUDGE: &str = "/correct/nudge";
pub const CORRECT_PREDICTION: &str = "/correct/prediction";
pub const MESH_FLUID: &str = "/mesh/fluid";
pub const MESH_SOLID_PREFIX: &str = "/mesh/solid/";
pub const RENDER_FRAME: &str = "/render/frame";
pub const RUN_INFO: &str = "/run/info";
pub const RUN_TIMING: &str = "/run/timing";

/// The solid's name in a per-solid topic `<prefix><name>` (not its `/stats` channel).
pub fn solid_name<'a>(topic: &'a str, prefix: &str) -> Option<&'a str> {
    topic.strip_prefix(prefix).filter(|n| !n.is_empty() && !n.contains('/'))
}

/// JSON record: the run's scene, input and tool version (`schemas/run_info.schema.json`).
pub const RUN_INFO_SCHEMA: JsonSchema =
    JsonSchema { name: "vsph.RunInfo", data: include_bytes!("../../schemas/run_info.schema.json") };
/// JSON record: wall-clock milliseconds of one stage on one frame (`schemas/timing.schema.json`).
pub const TIMING_SCHEMA: JsonSchema =
    JsonSchema { name: "vsph.Timing", data: include_bytes!("../../schemas/timing.schema.json") };
/// JSON record: named per-frame statistics of a stage (`schemas/frame_stats.schema.json`).
pub const FRAME_STATS_SCHEMA: JsonSchema =
    JsonSchema { name: "vsph.FrameStats", data: include_bytes!("../../schemas/frame_stats.schema.json") };

/// The artifact kind carried by `topic`, for the topics of the table above and the statistics
/// channels (`/.../stats`). `None` for a topic vsph does not know.
pub fn kind_of(topic: &str) -> Option<ChannelKind> {
    let kind = match topic {
        VIDEO_FRAME | RECON_REMAP | RENDER_FRAME => ChannelKind::Image,
        TRUTH_HEIGHT | TRUTH_VELOCITY | RECON_HEIGHT_RAW | RECON_HEIGHT | RECON_VELOCITY | CORRECT_NUDGE => {
            ChannelKind::Field
        }
        RECON_VOLUME | SPH_STATE | CORRECT_STATE => ChannelKind::Particles,
        CORRECT_ICP => ChannelKind::Transform,
        MESH_FLUID => ChannelKind::Mesh,
        RUN_INFO => ChannelKind::Json(RUN_INFO_SCHEMA),
        RUN_TIMING => ChannelKind::Json(TIMING_SCHEMA),
        t if t.ends_with("/stats") => ChannelKind::Json(FRAME_STATS_SCHEMA),
        t if t.starts_with(SPH_SOLID_PREFIX) => ChannelKind::Transform,
        t if t.starts_with(MESH_SOLID_PREFIX) => ChannelKind::Mesh,
        _ => return None,
    };
    Some(kind)
}

/// The stage that produces `topic` (statistics channels `/<stage topic>/stats` belong to the
/// stage of their parent topic); `None` for the runner's own channels and unknown topics.
pub fn producer(topic: &str) -> Option<&'static str> {
    let t = topic.strip_suffix("/stats").unwrap_or(topic);
    Some(match t {
        VIDEO_FRAME => "frames",
        t if t.starts_with("/truth/") => "frames",
        RECON_HEIGHT_RAW => "sfs",
        RECON_HEIGHT => "clean",
        RECON_REMAP => "remap",
        RECON_VELOCITY => "velocity",
        RECON_VOLUME => "volume",
        t if t.starts_with("/sph/") => "sph",
        t if t.starts_with("/correct/") => "correct",
        t if t.starts_with("/mesh/") => "mesh",
        t if t.starts_with("/render/") => "render",
        _ => return None,
    })
}

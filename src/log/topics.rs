//! The channel table: every topic vsph writes, declared once per stage in [`PIPELINE`] with the
//! kind of artifact it carries and how often; the runner, replay, the recorder, `inspect`,
//! `diff` and README's channel table are derived from it (ARCHITECTURE.md).

use super::codec::ChannelKind;
use super::codec::JsonSchema;

pub const VIDEO_FRAME: &str = "/video/frame";
/// The plate as filmed, beside its rectified frame (under `[video.camera]`).
pub const VIDEO_PLATE: &str = "/video/plate";
pub const TRUTH_HEIGHT: &str = "/truth/height";
pub const TRUTH_VELOCITY: &str = "/truth/velocity";
pub const RECON_HEIGHT_RAW: &str = "/recon/height_raw";
pub const RECON_MASK: &str = "/recon/mask";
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
/// The `world` frame (every cloud's, grid's and solid's frame id) under the root of the viewers'
/// frame trees, once: without it Rerun's 3D view of the MCAP, rooted at its entity tree
/// (`tf#/`, Rerun's name for the root's implicit frame), finds no transform path to `world`
/// and shows nothing until its target frame is changed by hand; Foxglove takes `tf#/` as the
/// root frame and `world` as its child.
pub const RUN_FRAME: &str = "/run/frame";
/// The frame id of everything vsph places in space (clouds, grids, scene entities, the parent
/// of the solids' transforms).
pub const WORLD_FRAME_ID: &str = "world";
/// Rerun's name for its entity tree's root frame, the parent [`RUN_FRAME`] gives `world`.
pub const VIEWER_ROOT_FRAME_ID: &str = "tf#/";
pub const RECON_LIGHT: &str = "/recon/light/stats";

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

/// A channel's topic: one topic, or one per solid, `<prefix><name><suffix>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    Exact(&'static str),
    PerSolid { prefix: &'static str, suffix: &'static str },
}

impl Topic {
    /// Whether `topic` is this one (for a per-solid topic: with a solid's name in it).
    pub fn matches(&self, topic: &str) -> bool {
        match *self {
            Self::Exact(t) => t == topic,
            Self::PerSolid { prefix, suffix } => topic
                .strip_prefix(prefix)
                .and_then(|rest| rest.strip_suffix(suffix))
                .is_some_and(|name| !name.is_empty() && !name.contains('/')),
        }
    }

    /// The topic as README's table writes it (`<name>` for a solid's name).
    pub fn pattern(&self) -> String {
        match *self {
            Self::Exact(t) => t.to_string(),
            Self::PerSolid { prefix, suffix } => format!("{prefix}<name>{suffix}"),
        }
    }
}

/// How often a channel is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cadence {
    /// One message per video frame.
    PerFrame,
    /// One message per recording.
    Once,
    /// One message per stage per recording round (timings).
    PerStage,
}

/// One channel: its topic, what it carries and how often.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel {
    pub topic: Topic,
    pub kind: ChannelKind,
    pub cadence: Cadence,
}

const fn per_frame(topic: &'static str, kind: ChannelKind) -> Channel {
    Channel { topic: Topic::Exact(topic), kind, cadence: Cadence::PerFrame }
}

/// The statistics channel `<topic>/stats` of a stage's topic (written as its full name).
const fn stats(topic: &'static str) -> Channel {
    per_frame(topic, ChannelKind::Json(FRAME_STATS_SCHEMA))
}

const fn per_solid(prefix: &'static str, suffix: &'static str, kind: ChannelKind) -> Channel {
    Channel { topic: Topic::PerSolid { prefix, suffix }, kind, cadence: Cadence::PerFrame }
}

/// A stage of the pipeline, in pipeline order (the order of [`PIPELINE`]). Its name is how
/// recordings, the command line and the timings name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum StageId {
    Frames,
    Sfs,
    Clean,
    Remap,
    Velocity,
    Volume,
    Sph,
    Correct,
    Mesh,
    Render,
}

impl StageId {
    /// Every stage, in pipeline order.
    pub const ALL: [StageId; 10] = [
        StageId::Frames,
        StageId::Sfs,
        StageId::Clean,
        StageId::Remap,
        StageId::Velocity,
        StageId::Volume,
        StageId::Sph,
        StageId::Correct,
        StageId::Mesh,
        StageId::Render,
    ];

    /// The stage's name.
    pub const fn name(self) -> &'static str {
        match self {
            StageId::Frames => "frames",
            StageId::Sfs => "sfs",
            StageId::Clean => "clean",
            StageId::Remap => "remap",
            StageId::Velocity => "velocity",
            StageId::Volume => "volume",
            StageId::Sph => "sph",
            StageId::Correct => "correct",
            StageId::Mesh => "mesh",
            StageId::Render => "render",
        }
    }

    /// The stage's channels ([`PIPELINE`]).
    pub fn channels(self) -> &'static StageChannels {
        &PIPELINE[self as usize]
    }
}

impl std::fmt::Display for StageId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// A name that is no stage's.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("unknown stage `{0}` (stages: {known})", known = StageId::ALL.map(StageId::name).join(", "))]
pub struct UnknownStage(pub String);

impl std::str::FromStr for StageId {
    type Err = UnknownStage;

    fn from_str(name: &str) -> Result<Self, UnknownStage> {
        StageId::ALL.into_iter().find(|s| s.name() == name).ok_or_else(|| UnknownStage(name.to_string()))
    }
}

/// A stage's channels: the topics it consumes and the channels it writes.
#[derive(Clone, Copy, Debug)]
pub struct StageChannels {
    pub stage: StageId,
    pub inputs: &'static [Topic],
    pub outputs: &'static [Channel],
}

impl StageChannels {
    /// Whether the stage consumes `topic`.
    pub fn consumes(&self, topic: &str) -> bool {
        self.inputs.iter().any(|t| t.matches(topic))
    }

    /// The declared channel `topic` is, if the stage writes it.
    pub fn output(&self, topic: &str) -> Option<&'static Channel> {
        self.outputs.iter().find(|c| c.topic.matches(topic))
    }
}

const SPH_SOLID: Topic = Topic::PerSolid { prefix: SPH_SOLID_PREFIX, suffix: "" };
const MESH_SOLID: Topic = Topic::PerSolid { prefix: MESH_SOLID_PREFIX, suffix: "" };

/// Every stage's channels, in pipeline order: the one place a channel is declared. The runner
/// delivers by the inputs and refuses a message its stage does not declare; replay, `inspect`,
/// `diff`, the recorder and README's channel table read the outputs.
pub const PIPELINE: [StageChannels; 10] = [
    StageChannels {
        stage: StageId::Frames,
        inputs: &[],
        outputs: &[
            per_frame(VIDEO_FRAME, ChannelKind::Image),
            per_frame(VIDEO_PLATE, ChannelKind::Image),
            per_frame(TRUTH_HEIGHT, ChannelKind::Field),
            per_frame(TRUTH_VELOCITY, ChannelKind::Field),
        ],
    },
    StageChannels {
        stage: StageId::Sfs,
        inputs: &[Topic::Exact(VIDEO_FRAME)],
        outputs: &[
            per_frame(RECON_MASK, ChannelKind::Field),
            per_frame(RECON_HEIGHT_RAW, ChannelKind::Field),
            stats("/recon/height_raw/stats"),
        ],
    },
    StageChannels {
        stage: StageId::Clean,
        inputs: &[Topic::Exact(RECON_HEIGHT_RAW)],
        outputs: &[per_frame(RECON_HEIGHT, ChannelKind::Field), stats("/recon/height/stats")],
    },
    StageChannels {
        stage: StageId::Remap,
        inputs: &[Topic::Exact(VIDEO_FRAME), Topic::Exact(RECON_HEIGHT)],
        outputs: &[per_frame(RECON_REMAP, ChannelKind::Image), stats("/recon/remap/stats")],
    },
    StageChannels {
        stage: StageId::Velocity,
        inputs: &[Topic::Exact(RECON_HEIGHT)],
        outputs: &[per_frame(RECON_VELOCITY, ChannelKind::Field), stats("/recon/velocity/stats")],
    },
    StageChannels {
        stage: StageId::Volume,
        inputs: &[Topic::Exact(RECON_HEIGHT), Topic::Exact(RECON_VELOCITY)],
        outputs: &[per_frame(RECON_VOLUME, ChannelKind::Particles), stats("/recon/volume/stats")],
    },
    StageChannels {
        stage: StageId::Sph,
        inputs: &[Topic::Exact(RECON_VOLUME), Topic::Exact(CORRECT_STATE), Topic::Exact(CORRECT_NUDGE)],
        outputs: &[
            per_frame(SPH_STATE, ChannelKind::Particles),
            stats("/sph/state/stats"),
            per_solid(SPH_SOLID_PREFIX, "", ChannelKind::Transform),
            per_solid(SPH_SOLID_PREFIX, "/stats", ChannelKind::Json(FRAME_STATS_SCHEMA)),
        ],
    },
    StageChannels {
        stage: StageId::Correct,
        inputs: &[Topic::Exact(RECON_VOLUME), Topic::Exact(SPH_STATE), Topic::Exact(RECON_HEIGHT)],
        outputs: &[
            per_frame(CORRECT_ICP, ChannelKind::Transform),
            stats("/correct/icp/stats"),
            per_frame(CORRECT_STATE, ChannelKind::Particles),
            stats("/correct/state/stats"),
            per_frame(CORRECT_NUDGE, ChannelKind::Field),
            stats("/correct/nudge/stats"),
            stats("/correct/prediction/stats"),
        ],
    },
    StageChannels {
        stage: StageId::Mesh,
        inputs: &[Topic::Exact(SPH_STATE), Topic::Exact(CORRECT_STATE), SPH_SOLID],
        outputs: &[
            per_frame(MESH_FLUID, ChannelKind::Mesh),
            stats("/mesh/fluid/stats"),
            per_solid(MESH_SOLID_PREFIX, "", ChannelKind::Mesh),
        ],
    },
    StageChannels {
        stage: StageId::Render,
        inputs: &[
            Topic::Exact(RUN_INFO),
            Topic::Exact(VIDEO_FRAME),
            Topic::Exact(VIDEO_PLATE),
            Topic::Exact(MESH_FLUID),
            MESH_SOLID,
        ],
        outputs: &[per_frame(RENDER_FRAME, ChannelKind::Image)],
    },
];

/// The runner's own channels: the run's description, the `world` frame's place
/// ([`RUN_FRAME`]), the stages' timings and the light it estimated before the run
/// (`sfs.light = "estimate"`, [`crate::recon::light`]).
pub const RUNNER: [Channel; 4] = [
    Channel { topic: Topic::Exact(RUN_INFO), kind: ChannelKind::Json(RUN_INFO_SCHEMA), cadence: Cadence::Once },
    Channel { topic: Topic::Exact(RUN_FRAME), kind: ChannelKind::Transform, cadence: Cadence::Once },
    Channel { topic: Topic::Exact(RUN_TIMING), kind: ChannelKind::Json(TIMING_SCHEMA), cadence: Cadence::PerStage },
    Channel { topic: Topic::Exact(RECON_LIGHT), kind: ChannelKind::Json(FRAME_STATS_SCHEMA), cadence: Cadence::Once },
];

/// The declared channel `topic` is ([`PIPELINE`], [`RUNNER`]); `None` for a topic vsph does not
/// write.
pub fn channel_of(topic: &str) -> Option<&'static Channel> {
    declared(topic).map(|(_, c)| c)
}

/// The declared channel `topic` is, and the stage that writes it (`None`: the runner).
fn declared(topic: &str) -> Option<(Option<StageId>, &'static Channel)> {
    PIPELINE
        .iter()
        .find_map(|s| s.output(topic).map(|c| (Some(s.stage), c)))
        .or_else(|| RUNNER.iter().find(|c| c.topic.matches(topic)).map(|c| (None, c)))
}

/// The artifact kind carried by `topic` ([`PIPELINE`], [`RUNNER`]); `None` for a topic vsph does
/// not write.
pub fn kind_of(topic: &str) -> Option<ChannelKind> {
    declared(topic).map(|(_, c)| c.kind)
}

/// The stage that writes `topic`; `None` for the runner's own channels and unknown topics.
pub fn producer(topic: &str) -> Option<StageId> {
    declared(topic).and_then(|(s, _)| s)
}

/// README's channel table, from [`PIPELINE`] and [`RUNNER`]: per stage, what it consumes and
/// what it writes (topic, schema, cadence).
pub fn markdown_table() -> String {
    let cadence = |c: Cadence| match c {
        Cadence::PerFrame => "per frame",
        Cadence::Once => "once",
        Cadence::PerStage => "per stage and frame",
    };
    let writes = |channels: &[Channel]| -> String {
        channels
            .iter()
            .map(|c| format!("`{}` {} ({})", c.topic.pattern(), c.kind.schema_name(), cadence(c.cadence)))
            .collect::<Vec<_>>()
            .join("<br>")
    };
    let mut table = String::from("| stage | consumes | writes |\n|---|---|---|\n");
    for s in &PIPELINE {
        let inputs: Vec<String> = s.inputs.iter().map(|t| format!("`{}`", t.pattern())).collect();
        let consumes = if inputs.is_empty() { "the input video".to_string() } else { inputs.join(", ") };
        table += &format!("| {} | {consumes} | {} |\n", s.stage, writes(s.outputs));
    }
    table += &format!("| (runner) | | {} |\n", writes(&RUNNER));
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each stage's entry stands at its place in [`PIPELINE`], and each name reads back.
    #[test]
    fn stages_are_their_pipeline_entries_and_names() {
        for (i, s) in StageId::ALL.into_iter().enumerate() {
            assert_eq!((s as usize, PIPELINE[i].stage, s.channels().stage), (i, s, s));
            assert_eq!(s.name().parse::<StageId>(), Ok(s));
            assert!(UnknownStage("x".into()).to_string().contains(s.name()));
        }
        assert_eq!("sfs ".parse::<StageId>(), Err(UnknownStage("sfs ".into())));
    }

    #[test]
    fn topics_resolve_to_their_declared_channel_and_stage() {
        assert_eq!(kind_of(SPH_STATE), Some(ChannelKind::Particles));
        assert_eq!(kind_of("/sph/solid/box"), Some(ChannelKind::Transform));
        assert_eq!(kind_of("/sph/solid/box/stats"), Some(ChannelKind::Json(FRAME_STATS_SCHEMA)));
        assert_eq!(kind_of("/mesh/solid/box"), Some(ChannelKind::Mesh));
        assert_eq!(producer("/correct/prediction/stats"), Some(StageId::Correct));
        assert_eq!(producer(TRUTH_HEIGHT), Some(StageId::Frames));
        assert_eq!(producer(RUN_INFO), None);
        assert_eq!(kind_of(RUN_TIMING), Some(ChannelKind::Json(TIMING_SCHEMA)));
        // Undeclared: no stats for the rendered frames, no unnamed or nested solid.
        for t in ["/render/frame/stats", "/sph/solid/", "/sph/solid/a/b", "/mesh/solid/box/stats", "/x"] {
            assert_eq!(kind_of(t), None, "{t}");
        }
    }

    #[test]
    fn each_channel_has_one_writer() {
        // A topic of every declared channel (a solid named `box` for the per-solid ones) is
        // matched by that channel alone.
        let all: Vec<&Channel> = PIPELINE.iter().flat_map(|s| s.outputs).chain(&RUNNER).collect();
        for c in &all {
            let topic = match c.topic {
                Topic::Exact(t) => t.to_string(),
                Topic::PerSolid { prefix, suffix } => format!("{prefix}box{suffix}"),
            };
            let matching = all.iter().filter(|d| d.topic.matches(&topic)).count();
            assert_eq!(matching, 1, "{topic} is declared by {matching} channels");
        }
    }

    /// README shows [`markdown_table`] between its channel markers.
    #[test]
    fn readme_shows_the_declared_channels() {
        let readme = include_str!("../../README.md");
        let (begin, end) = ("<!-- channels: generated by log::topics::markdown_table -->\n", "<!-- /channels -->");
        let at = readme.find(begin).expect("README has the channel markers") + begin.len();
        let shown = &readme[at..at + readme[at..].find(end).expect("end marker")];
        assert_eq!(shown, markdown_table(), "README's channel table is stale; it should read:\n{}", markdown_table());
    }
}

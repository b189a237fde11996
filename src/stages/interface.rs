//! The interface a stage implements to plug into the runner, what it emits through, and the
//! errors it stops with ([`StageError`]: the topic and frame of the input that broke it).

use crate::artifact::Artifact;

pub type Result<T, E = StageError> = std::result::Result<T, E>;

/// Why a stage stopped. The runner adds the stage's name and the frame.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// A message whose artifact is not what its channel carries.
    #[error("{topic} does not carry {expected}")]
    WrongKind { topic: String, expected: &'static str },
    #[error("{topic} frame {frame} has no field `{plane}` (fields: {available})")]
    MissingPlane { topic: String, frame: u32, plane: String, available: String },
    #[error("{topic} frame {frame}: NaN in field `{plane}` at row {row}, column {column}")]
    NotFinite { topic: String, frame: u32, plane: String, row: usize, column: usize },
    /// An input that does not fit the stage's other inputs: its size, its order, its absence.
    #[error("{topic} frame {frame} {problem}")]
    Input { topic: String, frame: u32, problem: String },
    /// The simulation cannot go on (a time step over its bound, a particle lost).
    #[error("frame {frame}: {problem}")]
    Numerics { frame: u32, problem: String },
    /// A setting that would need more memory than a run may take.
    #[error("{key} = {detail}")]
    TooLarge { key: &'static str, detail: String },
    /// `sfs.light = "estimate"` reached a stage unresolved (only `vsph record` estimates it).
    #[error(
        "sfs.light = \"estimate\" is found from the clip's frames by `vsph record`; give a light \
         (`{{ slant_deg = .., tilt_deg = .. }}`) or record again"
    )]
    UnresolvedLight,
    /// A stop signal arrived during the frame's work (the runner names the frame).
    #[error("interrupted (Ctrl-C or a stop signal)")]
    Interrupted,
    #[error("nothing to correct: {fluid} fluid particles simulated, {video} video particles away from the solids")]
    NothingToCorrect { fluid: usize, video: usize },
    #[error(
        "solid `{name}` spans x {x:?}, y {y:?}, z {z:?} px, outside the water's box x {water_x:?}, y {water_y:?}, \
         z from {water_z:.1} px up: nothing would hold it; place it over the water"
    )]
    SolidOutsideWater {
        name: String,
        x: [f32; 2],
        y: [f32; 2],
        z: [f32; 2],
        water_x: [f32; 2],
        water_y: [f32; 2],
        water_z: f32,
    },
    #[error(transparent)]
    Solid(#[from] super::SolidError),
    #[error(transparent)]
    Icp(#[from] crate::correct::icp::IcpError),
    #[error(transparent)]
    Surface(#[from] crate::surface::fluid::SurfaceError),
    #[error(transparent)]
    Render(#[from] crate::render::raster::RenderError),
    #[error(transparent)]
    Plate(#[from] crate::video::plate::PlateError),
}

impl StageError {
    pub fn wrong_kind(topic: &str, expected: &'static str) -> Self {
        Self::WrongKind { topic: topic.to_string(), expected }
    }

    pub fn input(topic: &str, frame: u32, problem: impl Into<String>) -> Self {
        Self::Input { topic: topic.to_string(), frame, problem: problem.into() }
    }
}

/// Messages a stage emits while handling one input.
#[derive(Default)]
pub struct Outbox {
    pub messages: Vec<(String, u32, Artifact)>,
}

impl Outbox {
    pub fn push(&mut self, topic: impl Into<String>, frame: u32, artifact: Artifact) {
        self.messages.push((topic.into(), frame, artifact));
    }
}

/// A `vsph.FrameStats` record of named per-frame statistics, for `/<topic>/stats`
/// ([`crate::log::records::FrameStats`]).
pub fn stats_record(frame: u32, values: &[(&str, f64)]) -> Artifact {
    crate::log::records::FrameStats::new(frame, values).into()
}

/// A processing stage. Its name and channels are its entry in `log::topics::PIPELINE`, which
/// the runner holds beside it.
pub trait Stage {
    /// Handles one logged message of an input topic.
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()>;
    /// End of input: emit whatever waits for a later frame (nothing, for most stages).
    fn finish(&mut self, _out: &mut Outbox) -> Result<()> {
        Ok(())
    }
}

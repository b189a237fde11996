//! The stage registry: the paper's stages in pipeline order, and the interface a stage
//! implements to plug into the runner. A stage is a pure function of the messages of its input
//! topics (delivered in frame order, exactly as logged) and the scene.

use anyhow::{Result, bail};

use crate::artifact::Artifact;
use crate::scene::Scene;

/// Every stage of the pipeline, in order (design.md, "Pipeline").
pub const STAGES: [&str; 10] =
    ["frames", "sfs", "clean", "remap", "velocity", "volume", "sph", "correct", "mesh", "render"];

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

/// A processing stage.
pub trait Stage {
    fn name(&self) -> &'static str;
    /// Whether the stage consumes messages of `topic`.
    fn consumes(&self, topic: &str) -> bool;
    /// Handles one logged message of an input topic.
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()>;
    /// End of input: emit whatever waits for a later frame.
    fn finish(&mut self, out: &mut Outbox) -> Result<()>;
}

/// Builds the processing stage `name` for `scene`; `None` for a stage that is not available.
/// `frames` is the runner's source and never built here.
pub fn build(name: &str, scene: &Scene) -> Option<Box<dyn Stage>> {
    // Processing stages register here as they arrive; none is available yet.
    let _ = (name, scene);
    None
}

/// Stages that can run now: the source and every stage `build` knows.
pub fn available(scene: &Scene) -> Vec<&'static str> {
    STAGES.iter().copied().filter(|s| *s == "frames" || build(s, scene).is_some()).collect()
}

/// Position of `name` in [`STAGES`], refusing unknown and unavailable stages by name.
pub fn index_of(name: &str, scene: &Scene) -> Result<usize> {
    let Some(i) = STAGES.iter().position(|s| *s == name) else {
        bail!("unknown stage `{name}` (stages: {})", STAGES.join(", "));
    };
    if !available(scene).contains(&name) {
        bail!("stage `{name}` is not implemented yet (available: {})", available(scene).join(", "));
    }
    Ok(i)
}

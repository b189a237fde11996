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

/// A `vsph.FrameStats` record of named per-frame statistics, for `/<topic>/stats`.
pub fn stats_record(frame: u32, values: &[(&str, f64)]) -> Artifact {
    let map: serde_json::Map<String, serde_json::Value> =
        values.iter().map(|(k, v)| (k.to_string(), serde_json::json!(v))).collect();
    Artifact::Json(serde_json::json!({ "frame": frame, "stats": map }))
}

/// A processing stage.
pub trait Stage {
    fn name(&self) -> &'static str;
    /// Whether the stage consumes messages of `topic`.
    fn consumes(&self, topic: &str) -> bool;
    /// Handles one logged message of an input topic.
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()>;
    /// End of input: emit whatever waits for a later frame (nothing, for most stages).
    fn finish(&mut self, _out: &mut Outbox) -> Result<()> {
        Ok(())
    }
}

/// Whether `scene` asks for stage `name` (stages a scene can switch off: remap, correct, mesh,
/// render).
pub fn enabled(name: &str, scene: &Scene) -> bool {
    match name {
        "remap" => scene.remap.enabled,
        "correct" => scene.correct.enabled,
        "mesh" => scene.mesh.enabled,
        "render" => scene.render.enabled,
        _ => true,
    }
}

/// Builds the processing stage `name` for `scene`. `frames` is the runner's source and never
/// built here.
pub fn build(name: &str, scene: &Scene) -> Result<Box<dyn Stage>> {
    use crate::recon::stages::{CleanStage, RemapStage, SfsStage, VelocityStage, VolumeStage};
    Ok(match name {
        "sfs" => Box::new(SfsStage::new(scene)),
        "clean" => Box::new(CleanStage::new(scene)),
        "remap" => Box::new(RemapStage::default()),
        "velocity" => Box::new(VelocityStage::new(scene)),
        "volume" => Box::new(VolumeStage::new(scene)),
        "sph" => Box::new(crate::sim::stage::SphStage::new(scene)),
        "correct" => Box::new(crate::correct::stage::CorrectStage::new(scene)),
        "mesh" => Box::new(crate::surface::stage::MeshStage::new(scene)?),
        "render" => Box::new(crate::render::stage::RenderStage::new(scene)),
        _ => bail!("`{name}` is not a processing stage"),
    })
}

/// Stages that can run for `scene`: the enabled ones, in pipeline order.
pub fn available(scene: &Scene) -> Vec<&'static str> {
    STAGES.iter().copied().filter(|s| enabled(s, scene)).collect()
}

/// Position of `name` in [`STAGES`], refusing unknown stages by name.
pub fn index_of(name: &str) -> Result<usize> {
    let Some(i) = STAGES.iter().position(|s| *s == name) else {
        bail!("unknown stage `{name}` (stages: {})", STAGES.join(", "));
    };
    Ok(i)
}

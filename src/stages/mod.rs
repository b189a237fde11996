//! The pipeline's stages (paper §4–5, Algorithm 1): the adapters that turn the algorithms of
//! `recon`, `sim`, `correct`, `surface` and `render` into stages of the log-centred runner, the
//! interface they implement, and the registry that builds them for a scene. A stage is a pure
//! function of the messages of its input topics (delivered in frame order, exactly as logged)
//! and the scene. Which topics a stage consumes and writes is declared once, in
//! [`crate::log::topics::PIPELINE`]; the runner delivers by it and refuses a message a stage
//! writes without declaring it.
//!
//! - `recon`: sfs, clean, remap, velocity, volume (paper §4);
//! - `sph`: the SPH simulation with solids (§5.1–5.2);
//! - `correct`: the coupling to the video (§5.3);
//! - `mesh`, `render`: surfaces and the rendered animation (§5.4);
//! - `solids`: the scene's `[[solid]]` tables as the simulation's solids (§5.2).

pub mod correct;
mod interface;
pub mod mesh;
pub mod recon;
pub mod render;
mod solids;
pub mod sph;

pub use interface::{Outbox, Stage, StageError, stats_record};
pub use solids::{SolidError, SolidProblem, solid_specs};

use crate::log::topics::PIPELINE;
use crate::scene::Scene;

/// Every stage of the pipeline, in order ([`PIPELINE`]).
pub const STAGES: [&str; PIPELINE.len()] = {
    let mut names = [""; PIPELINE.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = PIPELINE[i].stage;
        i += 1;
    }
    names
};

/// Whether `scene` asks for stage `name` (stages a scene can switch off: remap, correct, mesh,
/// render; render draws the meshes, so it runs only with them).
pub fn enabled(name: &str, scene: &Scene) -> bool {
    match name {
        "remap" => scene.remap.enabled,
        "correct" => scene.correct.enabled,
        "mesh" => scene.mesh.enabled,
        "render" => scene.render.enabled && scene.mesh.enabled,
        _ => true,
    }
}

/// Builds the processing stage `name` for `scene`. `frames` is the runner's source and never
/// built here.
pub fn build(name: &str, scene: &Scene) -> Result<Box<dyn Stage>, StageError> {
    use recon::{CleanStage, RemapStage, SfsStage, VelocityStage, VolumeStage};
    Ok(match name {
        "sfs" => Box::new(SfsStage::new(scene)?),
        "clean" => Box::new(CleanStage::new(scene)),
        "remap" => Box::new(RemapStage::default()),
        "velocity" => Box::new(VelocityStage::new(scene)),
        "volume" => Box::new(VolumeStage::new(scene)),
        "sph" => Box::new(sph::SphStage::new(scene)),
        "correct" => Box::new(correct::CorrectStage::new(scene)),
        "mesh" => Box::new(mesh::MeshStage::new(scene)?),
        "render" => Box::new(render::RenderStage::new(scene)),
        _ => return Err(StageError::NotProcessing(name.to_string())),
    })
}

/// Stages that can run for `scene`: the enabled ones, in pipeline order.
pub fn available(scene: &Scene) -> Vec<&'static str> {
    STAGES.iter().copied().filter(|s| enabled(s, scene)).collect()
}

/// Position of `name` in [`STAGES`], refusing unknown stages by name.
pub fn index_of(name: &str) -> Result<usize, StageError> {
    STAGES
        .iter()
        .position(|s| *s == name)
        .ok_or_else(|| StageError::UnknownStage { name: name.to_string(), known: STAGES.join(", ") })
}

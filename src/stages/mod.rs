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

use crate::log::topics::StageId;
use crate::scene::Scene;

/// Whether `scene` asks for `stage` (stages a scene can switch off: remap, correct, mesh,
/// render; render draws the meshes, so it runs only with them).
pub fn enabled(stage: StageId, scene: &Scene) -> bool {
    match stage {
        StageId::Remap => scene.remap.enabled,
        StageId::Correct => scene.correct.enabled,
        StageId::Mesh => scene.mesh.enabled,
        StageId::Render => scene.render.enabled && scene.mesh.enabled,
        _ => true,
    }
}

/// Builds the processing stage `stage` for `scene`; `None` for the frames, the runner's source.
pub fn build(stage: StageId, scene: &Scene) -> Result<Option<Box<dyn Stage>>, StageError> {
    use recon::{CleanStage, RemapStage, SfsStage, VelocityStage, VolumeStage};
    Ok(Some(match stage {
        StageId::Frames => return Ok(None),
        StageId::Sfs => Box::new(SfsStage::new(scene)?),
        StageId::Clean => Box::new(CleanStage::new(scene)),
        StageId::Remap => Box::new(RemapStage::default()),
        StageId::Velocity => Box::new(VelocityStage::new(scene)),
        StageId::Volume => Box::new(VolumeStage::new(scene)),
        StageId::Sph => Box::new(sph::SphStage::new(scene)),
        StageId::Correct => Box::new(correct::CorrectStage::new(scene)),
        StageId::Mesh => Box::new(mesh::MeshStage::new(scene)?),
        StageId::Render => Box::new(render::RenderStage::new(scene)?),
    }))
}

/// Stages that can run for `scene`: the enabled ones, in pipeline order.
pub fn available(scene: &Scene) -> Vec<StageId> {
    StageId::ALL.into_iter().filter(|&s| enabled(s, scene)).collect()
}

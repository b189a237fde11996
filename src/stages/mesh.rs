//! The `mesh` pipeline stage (paper §5.4): per frame the fluid surface of the particles that
//! enter the next frame — `/correct/state` when correction replaces the state (`correct.mode =
//! "replace"`; and `/sph/state` of frame 0, the simulation's start), else every `/sph/state` (fluid and splash particles, never the
//! solids' samples; with `mesh.particles = "band"` only the surface band of them) — as
//! `/mesh/fluid`, and each solid's own mesh at its pose from
//! `/sph/solid/<name>` as `/mesh/solid/<name>`. Statistics: `/mesh/fluid/stats` (particles,
//! vertices, triangles).

use super::interface::{Outbox, Result, Stage, StageError, stats_record};
use crate::artifact::{Artifact, ParticleKind, TriMesh};
use crate::log::topics::{CORRECT_STATE, MESH_FLUID, MESH_SOLID_PREFIX, SPH_SOLID_PREFIX, SPH_STATE, solid_name};
use crate::scene::Scene;
use crate::surface::fluid::{SurfaceParams, water_mesh};
use crate::surface::solid::{body_mesh, posed};

/// The marching-cubes settings of the scene's `[mesh]` for its particle radius.
pub fn surface_params(scene: &Scene) -> SurfaceParams {
    SurfaceParams {
        particle_radius: scene.volume.radius as f32,
        smoothing_length: scene.mesh.smoothing_length as f32,
        cell_size: scene.mesh.cell_size as f32,
        iso: scene.mesh.iso as f32,
        band: scene.mesh.particles == crate::scene::MeshParticles::Band,
    }
}

pub struct MeshStage {
    params: SurfaceParams,
    corrected: bool,
    /// Body-frame meshes of the solids, by name.
    bodies: Vec<TriMesh>,
}

impl MeshStage {
    pub fn new(scene: &Scene) -> Result<Self> {
        Ok(Self {
            params: surface_params(scene),
            corrected: scene.correct.enabled && scene.correct.mode == crate::scene::CorrectMode::Replace,
            bodies: super::solid_specs(scene)?.iter().map(body_mesh).collect(),
        })
    }
}

impl Stage for MeshStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        if let Some(name) = solid_name(topic, SPH_SOLID_PREFIX) {
            let Artifact::Transform(t) = artifact else { return Err(StageError::wrong_kind(topic, "a transform")) };
            let Some(body) = self.bodies.iter().find(|b| b.name == name) else {
                return Err(StageError::input(topic, frame, format!("names a solid `{name}` the scene does not have")));
            };
            out.push(format!("{MESH_SOLID_PREFIX}{name}"), frame, Artifact::Mesh(posed(body, t)));
            return Ok(());
        }
        let Artifact::Particles(p) = artifact else { return Err(StageError::wrong_kind(topic, "particles")) };
        // The simulation's start is frame 0 of every recording (a shard's stages see later
        // frames first: src/pipeline/shard.rs).
        let first_state = topic == SPH_STATE && frame == 0;
        let wanted = topic == CORRECT_STATE || !self.corrected || first_state;
        if !wanted {
            return Ok(());
        }
        let kind = |i: usize| p.kind.as_ref().map_or(ParticleKind::Fluid, |k| k[i]);
        let water: Vec<usize> = (0..p.len()).filter(|&i| kind(i) != ParticleKind::Solid).collect();
        let fluid: Vec<[f32; 3]> = water.iter().map(|&i| p.position[i]).collect();
        let splash: Vec<bool> = water.iter().map(|&i| kind(i) == ParticleKind::Splash).collect();
        let mesh = water_mesh(&fluid, &splash, &self.params)?;
        let stats = [
            ("particles", fluid.len() as f64),
            ("vertices", mesh.vertices.len() as f64),
            ("triangles", mesh.triangles.len() as f64),
        ];
        out.push(MESH_FLUID, frame, Artifact::Mesh(mesh));
        out.push(format!("{MESH_FLUID}/stats"), frame, stats_record(frame, &stats));
        Ok(())
    }
}

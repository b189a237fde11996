//! The scene's `[[solid]]` tables turned into the solids the simulation and the meshes take
//! ([`SolidSpec`]), an OBJ solid's file read once here. `vsph scene --check` runs it too, so a
//! missing or malformed mesh file is found before a recording starts.

use nalgebra::{UnitQuaternion, Vector3};

use crate::scene::{Scene, Solid, SolidMotion, SolidShape};
use crate::sim::obj::{ObjError, ObjMesh};
use crate::sim::script::{Key, Script};
use crate::sim::solid::{Shape, SolidSpec};

/// A solid whose mesh file could not be used.
#[derive(Debug, thiserror::Error)]
#[error("solid `{name}`")]
pub struct SolidError {
    pub name: String,
    #[source]
    pub source: SolidProblem,
}

/// What is wrong with a mesh solid.
#[derive(Debug, thiserror::Error)]
pub enum SolidProblem {
    #[error(transparent)]
    Mesh(#[from] ObjError),
    /// Its bounding box holds more lattice points at the fluid's spacing than a solid may be
    /// sampled with (each is tested against the mesh).
    #[error(
        "its mesh spans {extent:?} px: about {points:.1e} lattice points at the fluid's spacing {spacing} px to test; at most {max:.0e}",
        max = crate::scene::MAX_SOLID_SAMPLES
    )]
    TooLarge { extent: [f64; 3], points: f64, spacing: f64 },
}

/// Every solid of `scene`, in scene order, a mesh's sampling bounded as a box's is
/// ([`crate::scene::MAX_SOLID_SAMPLES`]).
pub fn solid_specs(scene: &Scene) -> Result<Vec<SolidSpec>, SolidError> {
    let spacing = 2.0 * scene.volume.radius;
    scene
        .solids
        .iter()
        .map(|s| {
            let spec = solid_spec(s)?;
            if let Shape::Mesh(mesh) = &spec.shape {
                let (lo, hi) = mesh.bounds();
                let extent = [0, 1, 2].map(|k| hi[k] - lo[k]);
                let points = extent.iter().map(|e| (e / spacing).floor().max(1.0)).product::<f64>();
                if points.is_nan() || points > crate::scene::MAX_SOLID_SAMPLES {
                    return Err(SolidError {
                        name: s.name.clone(),
                        source: SolidProblem::TooLarge { extent, points, spacing },
                    });
                }
            }
            Ok(spec)
        })
        .collect()
}

/// The path of a scripted `[[solid]]` (none for a dynamic one).
fn script(s: &Solid) -> Option<Script> {
    let rotation = |deg: [f64; 3]| {
        let [roll, pitch, yaw] = deg.map(f64::to_radians);
        UnitQuaternion::from_euler_angles(roll, pitch, yaw)
    };
    match (s.motion, s.keyframes.as_slice()) {
        (SolidMotion::Dynamic, _) => None,
        (SolidMotion::Scripted, []) => Some(Script::Constant {
            position: Vector3::from(s.position),
            orientation: rotation(s.orientation_deg),
            velocity: Vector3::from(s.velocity),
            angular_velocity: Vector3::from(s.angular_velocity),
        }),
        (SolidMotion::Scripted, keys) => Some(Script::Keys(
            keys.iter()
                .map(|k| Key {
                    time: k.time,
                    position: Vector3::from(k.position),
                    orientation: rotation(k.orientation_deg),
                })
                .collect(),
        )),
    }
}

/// One `[[solid]]`, validated by [`Scene::validate`] (a box has its size, a sphere its radius,
/// a mesh its path).
fn solid_spec(s: &Solid) -> Result<SolidSpec, SolidError> {
    let shape = match s.shape {
        SolidShape::Box => Shape::Box { size: s.size.unwrap_or([0.0; 3]) },
        SolidShape::Sphere => Shape::Sphere { radius: s.radius.unwrap_or(0.0) },
        SolidShape::Mesh => Shape::Mesh(
            ObjMesh::read(std::path::Path::new(s.path.as_deref().unwrap_or("")))
                .map_err(|e| SolidError { name: s.name.clone(), source: e.into() })?,
        ),
    };
    Ok(SolidSpec {
        name: s.name.clone(),
        shape,
        relative_density: s.relative_density,
        position: s.position,
        orientation_deg: s.orientation_deg,
        velocity: s.velocity,
        angular_velocity: s.angular_velocity,
        script: script(s),
        enter_time: s.enter_time,
    })
}

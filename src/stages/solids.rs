//! The scene's `[[solid]]` tables turned into the solids the simulation and the meshes take
//! ([`SolidSpec`]), an OBJ solid's file read once here. `vsph scene --check` runs it too, so a
//! missing or malformed mesh file is found before a recording starts.

use crate::scene::{Scene, Solid, SolidShape};
use crate::sim::obj::{ObjError, ObjMesh};
use crate::sim::solid::{Shape, SolidSpec};

/// A solid whose mesh file could not be used.
#[derive(Debug, thiserror::Error)]
#[error("solid `{name}`")]
pub struct SolidError {
    pub name: String,
    #[source]
    pub source: ObjError,
}

/// Every solid of `scene`, in scene order.
pub fn solid_specs(scene: &Scene) -> Result<Vec<SolidSpec>, SolidError> {
    scene.solids.iter().map(solid_spec).collect()
}

/// One `[[solid]]`, validated by [`Scene::validate`] (a box has its size, a sphere its radius,
/// a mesh its path).
pub fn solid_spec(s: &Solid) -> Result<SolidSpec, SolidError> {
    let shape = match s.shape {
        SolidShape::Box => Shape::Box { size: s.size.unwrap_or([0.0; 3]) },
        SolidShape::Sphere => Shape::Sphere { radius: s.radius.unwrap_or(0.0) },
        SolidShape::Mesh => Shape::Mesh(
            ObjMesh::read(std::path::Path::new(s.path.as_deref().unwrap_or("")))
                .map_err(|source| SolidError { name: s.name.clone(), source })?,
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
    })
}

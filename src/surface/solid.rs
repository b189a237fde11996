//! The solids' meshes (paper §5.4: solids keep their own shape): a box or sphere built exactly,
//! an OBJ solid's own triangles, all in the body frame (centred on the shape's centre, as
//! `sim::solid` places the body), moved each frame by the body's pose from `/sph/solid/<name>`.

use nalgebra::{Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::artifact::{RigidTransform, TriMesh};
use crate::sim::solid::{Shape, SolidSpec};

/// Warm wood colour of the solids.
pub const SOLID: [f32; 4] = [0.8, 0.55, 0.3, 1.0];

/// Rings of latitude (and half the meridians) of a sphere mesh.
const SPHERE_RINGS: usize = 24;

/// The mesh of `solid` in its body frame (outward-facing triangles).
pub fn body_mesh(solid: &SolidSpec) -> TriMesh {
    let (vertices, triangles) = match &solid.shape {
        &Shape::Box { size } => box_mesh(size),
        &Shape::Sphere { radius } => sphere_mesh(radius, SPHERE_RINGS),
        Shape::Mesh(obj) => {
            let (lo, hi) = obj.bounds();
            let centre = (lo + hi) / 2.0;
            let v = obj.vertices.iter().map(|p| (p - centre).map(|c| c as f32).into()).collect();
            (v, obj.triangles.iter().map(|t| t.map(|i| i as u32)).collect())
        }
    };
    TriMesh { name: solid.name.clone(), vertices, triangles, color: SOLID }
}

fn box_mesh(size: [f64; 3]) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let h = size.map(|s| (s / 2.0) as f32);
    let vertices = (0..8).map(|i| [0, 1, 2].map(|k| if i >> k & 1 == 1 { h[k] } else { -h[k] })).collect();
    // Two triangles per face, counter-clockwise seen from outside.
    let triangles = vec![
        [0, 2, 3],
        [0, 3, 1], // z−
        [4, 5, 7],
        [4, 7, 6], // z+
        [0, 1, 5],
        [0, 5, 4], // y−
        [2, 6, 7],
        [2, 7, 3], // y+
        [0, 4, 6],
        [0, 6, 2], // x−
        [1, 3, 7],
        [1, 7, 5], // x+
    ];
    (vertices, triangles)
}

/// A sphere of radius `r` about the origin: `rings` rings of latitude, twice as many meridians,
/// outward-facing triangles.
pub(crate) fn sphere_mesh(r: f64, rings: usize) -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
    let segments = 2 * rings;
    let mut vertices = vec![[0.0, 0.0, -r as f32]];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            let v = [r * theta.sin() * phi.cos(), r * theta.sin() * phi.sin(), -r * theta.cos()];
            vertices.push(v.map(|c| c as f32));
        }
    }
    vertices.push([0.0, 0.0, r as f32]);
    let ring = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let top = (vertices.len() - 1) as u32;
    let mut triangles = Vec::new();
    for j in 0..segments {
        triangles.push([0, ring(1, j + 1), ring(1, j)]);
        triangles.push([top, ring(rings - 1, j), ring(rings - 1, j + 1)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            let (a, b, c, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
            triangles.push([a, b, d]);
            triangles.push([a, d, c]);
        }
    }
    (vertices, triangles)
}

/// `mesh` moved by the pose `t` (body → world).
pub fn posed(mesh: &TriMesh, t: &RigidTransform) -> TriMesh {
    let [x, y, z, w] = t.rotation;
    let iso = nalgebra::Isometry3::from_parts(
        Translation3::from(Vector3::from(t.translation)),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    );
    let vertices = mesh
        .vertices
        .iter()
        .map(|v| {
            let p = iso * Point3::from(v.map(f64::from));
            [p.x as f32, p.y as f32, p.z as f32]
        })
        .collect();
    TriMesh { vertices, ..mesh.clone() }
}

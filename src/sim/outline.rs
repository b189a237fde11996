//! A solid's exact surface, for the contact between solids (`sim::fluid::touch`; the paper's
//! §5.2 solids meet only the fluid): the signed distance of a world point from the shape of
//! [`crate::sim::solid::Shape`] and the outward normal there, through parry3d's point
//! projection (its cuboid, ball and BVH-accelerated triangle mesh). A mesh's inside is the
//! ray-crossing test that samples it ([`ObjMesh::contains`]), so that its winding does not
//! matter.

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{Ball, Cuboid, TriMesh};

use super::obj::ObjMesh;
use super::solid::Shape;

/// The surface of one solid, in its body frame (centred as its samples are).
#[derive(Clone, Debug)]
pub enum Outline {
    Box(Cuboid),
    Sphere(Ball),
    Mesh(Arc<MeshOutline>),
}

/// A mesh's triangles in the body frame, indexed by parry for the nearest point, and as an
/// [`ObjMesh`] for the inside test, which only points within its bounds need.
#[derive(Debug)]
pub struct MeshOutline {
    triangles: TriMesh,
    mesh: ObjMesh,
    bounds: (Vector3<f64>, Vector3<f64>),
}

impl MeshOutline {
    fn contains(&self, p: &Vector3<f64>) -> bool {
        let (lo, hi) = &self.bounds;
        (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k]) && self.mesh.contains(p)
    }
}

impl PartialEq for Outline {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Self::Box(a), Self::Box(b)) => a == b,
            (Self::Sphere(a), Self::Sphere(b)) => a == b,
            (Self::Mesh(a), Self::Mesh(b)) => a.mesh == b.mesh,
            _ => false,
        }
    }
}

/// Where a point is against a surface: its signed distance (negative inside) and the surface's
/// outward normal at the nearest point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    pub distance: f64,
    pub normal: Vector3<f64>,
}

impl Outline {
    /// The outline of `shape`; `None` for a mesh parry cannot index (no triangles).
    pub fn of(shape: &Shape) -> Option<Self> {
        Some(match shape {
            &Shape::Box { size } => Self::Box(Cuboid::new(Vector3::from(size) / 2.0)),
            &Shape::Sphere { radius } => Self::Sphere(Ball::new(radius)),
            Shape::Mesh(mesh) => {
                let (lo, hi) = mesh.bounds();
                let centre = (lo + hi) / 2.0;
                let local = ObjMesh {
                    vertices: mesh.vertices.iter().map(|v| v - centre).collect(),
                    triangles: mesh.triangles.clone(),
                };
                let points = local.vertices.iter().map(|v| Point3::from(*v)).collect();
                let indices = local.triangles.iter().map(|t| t.map(|i| i as u32)).collect();
                let triangles = TriMesh::new(points, indices).ok()?;
                Self::Mesh(Arc::new(MeshOutline { triangles, bounds: local.bounds(), mesh: local }))
            }
        })
    }

    /// The radius of a ball about the body's centre that holds the outline.
    pub fn reach(&self) -> f64 {
        match self {
            Self::Box(c) => c.half_extents.norm(),
            Self::Sphere(b) => b.radius,
            Self::Mesh(m) => m.mesh.vertices.iter().map(|v| v.norm()).fold(0.0, f64::max),
        }
    }

    /// The signed distance of world point `x` from the outline placed at `position` with
    /// `orientation`, and the normal there; `None` on the surface itself (no direction).
    pub fn nearest(
        &self,
        position: &Vector3<f64>,
        orientation: &UnitQuaternion<f64>,
        x: &Vector3<f64>,
    ) -> Option<Nearest> {
        let pose = Isometry3::from_parts(Translation3::from(*position), *orientation);
        let p = Point3::from(*x);
        let (proj, inside) = match self {
            Self::Box(c) => {
                let q = c.project_point(&pose, &p, false);
                (q.point, q.is_inside)
            }
            Self::Sphere(b) => {
                let q = b.project_point(&pose, &p, false);
                (q.point, q.is_inside)
            }
            Self::Mesh(m) => {
                let q = m.triangles.project_point(&pose, &p, false);
                (q.point, m.contains(&(orientation.inverse() * (x - position))))
            }
        };
        let away = x - proj.coords;
        let d = away.norm();
        if d <= 0.0 {
            return None;
        }
        let sign = if inside { -1.0 } else { 1.0 };
        Some(Nearest { distance: sign * d, normal: away * (sign / d) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::obj::tests::CUBE;

    /// Against the box's distance written out (outside a face, off an edge, inside), turned.
    #[test]
    fn a_box_outline_measures_the_distance_from_its_faces() {
        let outline = Outline::of(&Shape::Box { size: [4.0, 6.0, 8.0] }).unwrap();
        let turn = UnitQuaternion::from_euler_angles(0.3, -0.2, 0.9);
        let at = Vector3::new(10.0, -5.0, 2.0);
        for (local, distance, normal) in [
            (Vector3::new(3.0, 0.0, 0.0), 1.0, Vector3::x()),
            (Vector3::new(0.0, 0.0, -4.5), 0.5, -Vector3::z()),
            (Vector3::new(3.0, 4.0, 0.0), 2f64.sqrt(), Vector3::new(1.0, 1.0, 0.0).normalize()),
            (Vector3::new(0.0, 2.5, 0.0), -0.5, Vector3::y()),
            (Vector3::new(1.5, 0.0, 3.9), -0.1, Vector3::z()),
        ] {
            let n = outline.nearest(&at, &turn, &(at + turn * local)).unwrap();
            assert!((n.distance - distance).abs() < 1e-9, "{local:?}: {} against {distance}", n.distance);
            assert!((n.normal - turn * normal).norm() < 1e-9, "{local:?}: {:?}", n.normal);
        }
    }

    /// A mesh cube (whatever its winding) measures as the box of its size does; a sphere too.
    #[test]
    fn a_mesh_cube_and_a_sphere_measure_as_their_shapes() {
        let mesh = ObjMesh::parse(CUBE).unwrap();
        let (lo, hi) = mesh.bounds();
        let size = hi - lo;
        let as_mesh = Outline::of(&Shape::Mesh(mesh.clone())).unwrap();
        let as_box = Outline::of(&Shape::Box { size: size.into() }).unwrap();
        let mut flipped = mesh.clone();
        flipped.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        let as_flipped = Outline::of(&Shape::Mesh(flipped)).unwrap();
        let (at, turn) = (Vector3::new(1.0, 2.0, 3.0), UnitQuaternion::from_euler_angles(0.1, 0.5, -0.4));
        let sphere = Outline::of(&Shape::Sphere { radius: 2.0 }).unwrap();
        for k in 0..40 {
            let t = k as f64 * 0.61;
            let local = Vector3::new(t.sin(), (1.7 * t).cos(), (0.3 * t).sin()) * (0.2 + 0.05 * k as f64) * size.max();
            let x = at + turn * local;
            let want = as_box.nearest(&at, &turn, &x).unwrap();
            for got in [as_mesh.nearest(&at, &turn, &x).unwrap(), as_flipped.nearest(&at, &turn, &x).unwrap()] {
                assert!(
                    (got.distance - want.distance).abs() < 1e-9,
                    "{local:?}: {} against {}",
                    got.distance,
                    want.distance
                );
            }
            let s = sphere.nearest(&at, &turn, &x).unwrap();
            assert!(
                (s.distance - (local.norm() - 2.0)).abs() < 1e-9 && (s.normal - turn * local.normalize()).norm() < 1e-9
            );
        }
    }
}

//! Fluid surfaces (paper §5.4) against shapes with known volume, area and extent, and the
//! solids' exact meshes.

mod common;

use common::block;
use vsph::scene::Scene;
use vsph::surface::fluid::{SurfaceParams, fluid_mesh, volume_and_area};

fn params() -> SurfaceParams {
    SurfaceParams::new(&Scene::default())
}

/// Every edge of a closed, consistently oriented mesh is used once in each direction.
fn is_closed(m: &vsph::artifact::TriMesh) -> bool {
    let mut edges = std::collections::BTreeMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    edges.iter().all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1))
}

#[test]
fn a_ball_of_particles_meshes_to_a_closed_sphere() {
    let p = params();
    let spacing = 2.0 * p.particle_radius;
    for radius in [12.0f32, 18.0, 24.0] {
        // Lattice particles within the sphere.
        let n = (2.0 * radius / spacing).ceil() as usize + 2;
        let o = -(n as f32 - 1.0) / 2.0 * spacing;
        let ball: Vec<[f32; 3]> = block([n; 3], spacing, [o; 3])
            .into_iter()
            .filter(|x| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() <= radius)
            .collect();
        let m = fluid_mesh(&ball, &p).unwrap();
        let (v, a) = volume_and_area(&m);
        // The sphere of the particles' own volume (N lattice cells of (2R)³; the lattice cut by
        // the radius holds a few per cent more or less than 4/3·π·r³).
        let v0 = ball.len() as f64 * f64::from(spacing).powi(3);
        let r_eff = (3.0 * v0 / (4.0 * std::f64::consts::PI)).cbrt();
        let a0 = 4.0 * std::f64::consts::PI * r_eff * r_eff;
        eprintln!(
            "ball r = {radius} px = {:.0} R (volume radius {r_eff:.2}), {} particles: volume {:.0} vs {:.0} ({:+.1} %), area {:.0} vs {:.0} ({:+.1} %), {} triangles",
            radius / p.particle_radius,
            ball.len(),
            v,
            v0,
            100.0 * (v / v0 - 1.0),
            a,
            a0,
            100.0 * (a / a0 - 1.0),
            m.triangles.len()
        );
        assert!(is_closed(&m), "the surface must be closed");
        assert!((v / v0 - 1.0).abs() <= 0.05 && (a / a0 - 1.0).abs() <= 0.05);
    }
}

#[test]
fn a_box_of_particles_meshes_to_its_box() {
    let p = params();
    let spacing = 2.0 * p.particle_radius;
    let n = [12usize, 8, 6];
    let m = fluid_mesh(&block(n, spacing, [10.0, 20.0, 0.0]), &p).unwrap();
    let (lo, hi) = vsph::sim::grid::bounds(&m.vertices);
    // The particles' cells fill [origin − R, origin + (n − 1)·2R + R] on each axis.
    for k in 0..3 {
        let origin = [10.0, 20.0, 0.0][k];
        let (want_lo, want_hi) =
            (origin - p.particle_radius, origin + (n[k] as f32 - 1.0) * spacing + p.particle_radius);
        eprintln!("axis {k}: mesh [{:.2}, {:.2}], box [{want_lo:.2}, {want_hi:.2}]", lo[k], hi[k]);
        assert!((lo[k] - want_lo).abs() <= p.cell_size && (hi[k] - want_hi).abs() <= p.cell_size);
    }
    assert!(is_closed(&m));
}

#[test]
fn no_particles_give_an_empty_mesh_and_nan_is_refused() {
    let p = params();
    assert!(fluid_mesh(&[], &p).unwrap().triangles.is_empty());
    let e = fluid_mesh(&[[0.0, f32::NAN, 0.0]], &p).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");
}

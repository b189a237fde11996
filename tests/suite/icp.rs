//! Point-to-plane ICP (paper §5.3, eq. 19) against known rigid transforms, and degenerate input.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use vsph::correct::icp::{IcpParams, align, normals};

fn params() -> IcpParams {
    IcpParams { max_iterations: 50, tolerance: 1e-9, max_correspondence: 12.0, trim_fraction: 0.0 }
}

/// Three layers of particles 3 px apart under a wavy surface, 60 × 60 px.
fn wavy_layer() -> Vec<[f32; 3]> {
    let mut out = Vec::new();
    for j in 0..21 {
        for i in 0..21 {
            let (x, y) = (3.0 * i as f32, 3.0 * j as f32);
            let h = 4.0 * (x / 9.0).sin() * (y / 11.0).cos() + 2.0 * ((x + y) / 7.0).sin();
            for k in 0..3 {
                out.push([x, y, h - 3.0 * k as f32]);
            }
        }
    }
    out
}

fn apply(m: &Isometry3<f64>, pts: &[[f32; 3]]) -> Vec<[f32; 3]> {
    pts.iter()
        .map(|p| {
            let q = m * Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect()
}

#[test]
fn recovers_a_known_rigid_transform() {
    let target = wavy_layer();
    let n = normals(&target, 30).unwrap();
    for (axis, degrees, t) in [
        (Vector3::new(1.0, 2.0, 3.0), 5.0, Vector3::new(2.0, -1.5, 0.8)),
        (Vector3::new(0.0, 0.0, 1.0), 3.0, Vector3::new(-3.0, 1.0, 0.0)),
        (Vector3::new(1.0, -1.0, 0.2), 1.0, Vector3::new(0.5, 0.5, -2.5)),
    ] {
        let truth = Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), f64::to_radians(degrees)),
        );
        // The source is the target moved by truth⁻¹, so the alignment is truth itself.
        let source = apply(&truth.inverse(), &target);
        let (m, report) = align(&source, &target, &n, &params()).unwrap();
        let angle = (m.rotation * truth.rotation.inverse()).angle();
        let dt = (m.translation.vector - truth.translation.vector).norm();
        eprintln!(
            "{degrees}° about {axis:?}, t = {t:?}: {report:?}; rotation error {angle:.2e} rad, translation error {dt:.2e} px"
        );
        assert!(angle <= 1e-4 && dt <= 1e-3, "rotation error {angle}, translation error {dt}");
        assert!(report.rms_after < report.rms_before && report.rms_after < 1e-3);
    }
}

#[test]
fn degenerate_clouds_stay_finite_or_fail_by_name() {
    let target = wavy_layer();
    let n = normals(&target, 30).unwrap();
    let (m, report) = align(&target, &target, &n, &params()).unwrap();
    assert!(m.translation.vector.norm() < 1e-9 && m.rotation.angle() < 1e-9, "identical clouds: {m:?}");
    assert!(report.rms_after.is_finite());
    // A flat layer: rotation about its normal and in-plane translation are unconstrained.
    let flat: Vec<[f32; 3]> = (0..400).map(|i| [3.0 * (i % 20) as f32, 3.0 * (i / 20) as f32, 0.0]).collect();
    let nf = normals(&flat, 30).unwrap();
    let lifted: Vec<[f32; 3]> = flat.iter().map(|p| [p[0] + 1.0, p[1] - 0.5, p[2] + 0.7]).collect();
    let (m, report) = align(&lifted, &flat, &nf, &params()).unwrap();
    eprintln!("flat layer: {report:?}, {m:?}");
    assert!(m.translation.vector.iter().all(|v| v.is_finite()) && m.rotation.angle().is_finite());
    assert!(report.condition_number > 1e9, "condition number {}", report.condition_number);
    assert!((m.translation.vector.z + 0.7).abs() < 1e-6, "the constrained direction is solved");
    assert!(m.translation.vector.xy().norm() < 1e-9 && m.rotation.angle() < 1e-9, "free directions stay put");
    // Too few points, mismatched normals, an impossible reach, clouds out of reach: each its error.
    use vsph::correct::icp::IcpError;
    let e = align(&[], &target, &n, &params()).unwrap_err();
    assert_eq!(e, IcpError::TooFewPoints { source_points: 0, target_points: target.len() });
    assert!(e.to_string().contains("ICP needs a source point"), "{e}");
    assert_eq!(normals(&[[0.0; 3]], 30).unwrap_err(), IcpError::TooFewForNormals(1));
    let e = align(&target, &target, &n[1..], &params()).unwrap_err();
    assert_eq!(e, IcpError::NormalsMismatch { normals: n.len() - 1, target_points: target.len() });
    let bad = vsph::correct::icp::IcpParams { max_correspondence: f64::NAN, ..params() };
    assert!(matches!(align(&target, &target, &n, &bad), Err(IcpError::BadMaxCorrespondence(_))));
    let far: Vec<[f32; 3]> = target.iter().map(|p| [p[0] + 1e4, p[1], p[2]]).collect();
    assert!(matches!(align(&far, &target, &n, &params()), Err(IcpError::NoCorrespondences { iteration: 0, .. })));
}

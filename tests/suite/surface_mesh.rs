//! Fluid surfaces (paper §5.4) against shapes with known volume, area and extent, and the
//! solids' exact meshes.

use crate::common;

use common::block;
use vsph::scene::Scene;
use vsph::surface::fluid::{SurfaceParams, fluid_mesh};

/// Enclosed volume (divergence theorem) and area of a closed mesh.
fn volume_and_area(m: &vsph::artifact::TriMesh) -> (f64, f64) {
    let (mut volume, mut area) = (0.0, 0.0);
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| nalgebra::Vector3::from(m.vertices[i as usize]).cast::<f64>());
        volume += a.dot(&b.cross(&c)) / 6.0;
        area += (b - a).cross(&(c - a)).norm() / 2.0;
    }
    (volume, area)
}

fn params() -> SurfaceParams {
    vsph::stages::mesh::surface_params(&Scene::default())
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

/// A PLY read back: vertices, normals, colour, triangles.
type Ply = (Vec<[f32; 3]>, Vec<[f32; 3]>, [u8; 3], Vec<[u32; 3]>);

/// Reads back the binary PLY `write_ply` writes.
fn read_ply(path: &std::path::Path) -> Ply {
    let bytes = std::fs::read(path).unwrap();
    let end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"));
    let count = |what: &str| -> usize {
        header.lines().find_map(|l| l.strip_prefix(&format!("element {what} "))).unwrap().parse().unwrap()
    };
    let (nv, nf) = (count("vertex"), count("face"));
    let f = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    let (mut v, mut n, mut colour) = (Vec::new(), Vec::new(), [0u8; 3]);
    for i in 0..nv {
        let o = end + i * 27;
        v.push([f(o), f(o + 4), f(o + 8)]);
        n.push([f(o + 12), f(o + 16), f(o + 20)]);
        colour = bytes[o + 24..o + 27].try_into().unwrap();
    }
    let mut t = Vec::new();
    let base = end + nv * 27;
    for i in 0..nf {
        let o = base + i * 13;
        assert_eq!(bytes[o], 3);
        let idx = |k: usize| i32::from_le_bytes(bytes[o + 1 + 4 * k..o + 5 + 4 * k].try_into().unwrap()) as u32;
        t.push([idx(0), idx(1), idx(2)]);
    }
    assert_eq!(base + nf * 13, bytes.len(), "nothing after the faces");
    (v, n, colour, t)
}

#[test]
fn exported_ply_and_obj_read_back() {
    use vsph::surface::export::{write_obj, write_ply};
    let dir = common::scratch("export_roundtrip");
    let p = params();
    let m = fluid_mesh(&block([6, 5, 4], 2.0 * p.particle_radius, [0.0; 3]), &p).unwrap();
    let (v, n, colour, t) = read_ply(&write_ply(&dir.join("fluid_000003.ply"), &m).unwrap());
    assert_eq!((v, t), (m.vertices.clone(), m.triangles.clone()));
    assert_eq!(n, m.vertex_normals());
    assert_eq!(colour, [0, 1, 2].map(|k| (vsph::surface::fluid::WATER[k] * 255.0).round() as u8));
    let obj = write_obj(&dir.join("fluid_000003.obj"), "fluid", &m).unwrap();
    let text = std::fs::read_to_string(&obj).unwrap();
    assert!(text.contains("mtllib fluid.mtl") && text.contains("usemtl fluid"));
    assert_eq!(text.lines().filter(|l| l.starts_with("vn ")).count(), m.vertices.len());
    let back = vsph::sim::solid::ObjMesh::parse(&text).unwrap();
    let verts: Vec<[f32; 3]> = back.vertices.iter().map(|x| [x.x as f32, x.y as f32, x.z as f32]).collect();
    assert_eq!(verts, m.vertices, "f32 values print and parse back exactly");
    assert_eq!(back.triangles.iter().map(|t| t.map(|i| i as u32)).collect::<Vec<_>>(), m.triangles);
}

#[test]
fn solid_meshes_are_closed_and_outward() {
    use vsph::sim::solid::{Shape, SolidSpec};
    let solid = |shape| SolidSpec::at_rest(shape, 0.5, [0.0; 3]);
    let b = vsph::surface::solid::body_mesh(&solid(Shape::Box { size: [30.0, 20.0, 10.0] }));
    assert!(is_closed(&b));
    assert!((volume_and_area(&b).0 - 6000.0).abs() < 1e-6, "outward faces give the positive volume");
    let s = vsph::surface::solid::body_mesh(&solid(Shape::Sphere { radius: 10.0 }));
    let (v, _) = volume_and_area(&s);
    let v0 = 4.0 / 3.0 * std::f64::consts::PI * 1000.0;
    assert!(is_closed(&s) && v > 0.98 * v0 && v < v0, "sphere volume {v} vs {v0}");
    // Posed by a quarter turn about z and a shift: the box's x extent becomes its y extent.
    let t = vsph::artifact::RigidTransform {
        parent: "world".into(),
        child: "s".into(),
        translation: [5.0, 0.0, 0.0],
        rotation: [0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2, std::f64::consts::FRAC_1_SQRT_2],
    };
    let (lo, hi) = vsph::sim::grid::bounds(&vsph::surface::solid::posed(&b, &t).vertices);
    assert!((lo[0] + 5.0).abs() < 1e-4 && (hi[0] - 15.0).abs() < 1e-4 && (hi[1] - 15.0).abs() < 1e-4);
}

#[test]
fn the_surface_band_gives_the_same_top_surface() {
    use vsph::surface::fluid::water_mesh;
    let mut p = params();
    let spacing = 2.0 * p.particle_radius;
    // Columns of a wavy volume as the volume stage builds them: layers from the bed, top on the surface.
    let mut pts = Vec::new();
    for j in 0..16 {
        for i in 0..20 {
            let (x, y) = (i as f32 * spacing, j as f32 * spacing);
            let top = 24.0 + 3.0 * (x / 8.0).sin() * (y / 10.0).cos();
            let layers = ((top - p.particle_radius) / spacing).floor() as usize + 1;
            pts.extend((0..layers).map(|m| [x, y, m as f32 * spacing]));
            pts.push([x, y, top]);
        }
    }
    let splash = vec![false; pts.len()];
    p.band = false;
    let full = water_mesh(&pts, &splash, &p).unwrap();
    p.band = true;
    let band = water_mesh(&pts, &splash, &p).unwrap();
    // Above every band's floor (the lowest top, 21, less the band depth) the two agree.
    let above = 21.0 - p.band_depth() + p.support();
    let near = |v: &[f32; 3], m: &vsph::artifact::TriMesh| {
        m.vertices.iter().map(|w| (0..3).map(|k| (v[k] - w[k]).powi(2)).sum::<f32>()).fold(f32::MAX, f32::min).sqrt()
    };
    let (mut checked, mut worst) = (0, 0.0f32);
    for (a, b) in [(&full, &band), (&band, &full)] {
        for v in a.vertices.iter().filter(|v| v[2] > above) {
            worst = worst.max(near(v, b));
            checked += 1;
        }
    }
    eprintln!(
        "{} particles meshed as {} in the band; {checked} vertices above z = {above:.1}: largest gap {worst:.2e} px; triangles {} vs {}",
        pts.len(),
        vsph::surface::fluid::surface_band(&pts, &splash, spacing, p.band_depth(), 3).len(),
        full.triangles.len(),
        band.triangles.len()
    );
    assert!(checked > 1000 && worst < 1e-3, "the top surfaces differ by {worst} px");
}

/// A hostile run found /mesh/fluid different between runs at 2 threads and between 1 and 2
/// (splashsurf's threads moved vertices by an ulp). A jittered slab like a clip's water.
#[test]
fn the_mesh_is_the_same_at_any_thread_count() {
    let p = params();
    let mut positions = block([24, 20, 6], 2.0 * p.particle_radius, [0.0; 3]);
    let mut state = 7u64;
    for x in positions.iter_mut().flatten() {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *x += 0.4 * ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5);
    }
    let mesh = || fluid_mesh(&positions, &p).unwrap();
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    let one = pool(1).install(mesh);
    for _ in 0..3 {
        assert!(pool(2).install(mesh) == one, "a mesh made on 2 threads differs from the one made on 1");
    }
}

/// Thin spray is drawn as droplets of a particle's volume, not as kernel-sized blobs; a splash
/// particle among others stays in the field.
#[test]
fn isolated_spray_becomes_droplets_of_a_particles_volume() {
    use vsph::surface::fluid::water_mesh;
    let p = params();
    let (r, s) = (p.particle_radius, 2.0 * p.particle_radius);
    let water = block([8, 8, 4], s, [0.0; 3]);
    let alone = [[10.0, 10.0, 40.0], [4.0, 15.0, 55.0], [18.0, 6.0, 70.0]];
    // A splash particle just above the water's top layer, among its neighbours.
    let touching = [6.0, 6.0, 3.0 * s + s];
    let mut points = water.clone();
    points.extend(alone);
    points.push(touching);
    let mut splash = vec![false; water.len()];
    splash.extend([true; 4]);
    let with_spray = water_mesh(&points, &splash, &p).unwrap();
    let mut with_touching = water.clone();
    with_touching.push(touching);
    let mut flags = vec![false; water.len()];
    flags.push(true);
    let body = water_mesh(&with_touching, &flags, &p).unwrap();
    let (v_spray, _) = volume_and_area(&with_spray);
    let (v_body, _) = volume_and_area(&body);
    let droplet = f64::from(s).powi(3);
    // Three droplets of (2R)³ each on top of the body's volume (which keeps the touching one).
    assert!(((v_spray - v_body) / (3.0 * droplet) - 1.0).abs() < 1e-3, "{v_spray} − {v_body} against 3 × {droplet}");
    // Every vertex high above the water lies within 1.5 R of a droplet's centre (a blob of the
    // field would reach out to the kernel's support, 2·smoothing_length·R).
    for v in with_spray.vertices.iter().filter(|v| v[2] > 30.0) {
        let near =
            alone.iter().map(|c| (0..3).map(|k| (v[k] - c[k]).powi(2)).sum::<f32>().sqrt()).fold(f32::MAX, f32::min);
        assert!(near < 1.5 * r, "vertex {v:?} is {near} from the nearest droplet");
    }
    assert!(is_closed(&with_spray));
}

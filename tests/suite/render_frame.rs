//! The preview renderer on a scene with a known picture: a flat water plane at a known height
//! and a box at a known place, under the scene's default camera.

use nalgebra::Vector3;
use vsph::artifact::{RigidTransform, TriMesh};
use vsph::render::raster::{MATTE, WATER, render_scene};
use vsph::scene::Scene;
use vsph::sim::solid::{Shape, SolidSpec};
use vsph::stages::render::RenderStage;
use vsph::surface::solid::{body_mesh, posed};

const W: u32 = 352;
const H: u32 = 288;
const Z: f32 = 10.0;

fn plane() -> TriMesh {
    let (w, h) = (W as f32, H as f32);
    TriMesh {
        name: "fluid".into(),
        vertices: vec![[0.0, 0.0, Z], [w, 0.0, Z], [w, h, Z], [0.0, h, Z]],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        color: vsph::surface::fluid::WATER,
    }
}

fn boxed(centre: [f64; 3], size: [f64; 3]) -> TriMesh {
    let solid = SolidSpec { name: "box".into(), ..SolidSpec::at_rest(Shape::Box { size }, 0.5, centre) };
    let t = RigidTransform {
        parent: "world".into(),
        child: "box".into(),
        translation: centre,
        rotation: [0.0, 0.0, 0.0, 1.0],
    };
    posed(&body_mesh(&solid), &t)
}

/// Area of the convex hull of `p` (monotone chain).
fn hull_area(mut p: Vec<[f64; 2]>) -> f64 {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let points: Vec<[f64; 2]> = if pass == 0 { p.clone() } else { p.iter().rev().copied().collect() };
        for q in points {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    (0..hull.len()).map(|i| cross([0.0, 0.0], hull[i], hull[(i + 1) % hull.len()])).sum::<f64>().abs() / 2.0
}

#[test]
fn a_water_plane_and_a_box_render_with_their_silhouettes() {
    let r = *RenderStage::new(&Scene::default()).unwrap().shot();
    let (water, solid) = (plane(), boxed([176.0, 144.0, 20.0], [60.0, 40.0, 20.0]));
    let img = render_scene(&[(&water, WATER), (&solid, MATTE)], None, None, &r, (W, H), (W, H)).unwrap();
    assert_eq!((img.width, img.height), (W, H));
    let px = |x: u32, y: u32| {
        let i = 3 * (y * W + x) as usize;
        [img.data[i], img.data[i + 1], img.data[i + 2]].map(i32::from)
    };
    // The box is warm (red above blue) on every face, the water deep blue, the sky pale.
    let is_box = |c: [i32; 3]| c[0] > c[2];
    let is_water = |c: [i32; 3]| c[2] > c[0] + 40 && c[0] < 160;
    let is_sky = |c: [i32; 3]| c.iter().all(|&v| v > 180);
    // Where the camera at the output size puts things.
    let view = r.camera((W, H), (W, H));
    let at = |p: [f64; 3]| view.project(&Vector3::from(p)).unwrap();
    let corners: Vec<[f64; 2]> = (0..8)
        .map(|i| {
            let p = [
                176.0 + if i & 1 == 1 { 30.0 } else { -30.0 },
                144.0 + if i & 2 == 2 { 20.0 } else { -20.0 },
                if i & 4 == 4 { 30.0 } else { 10.0 },
            ];
            let s = at(p);
            [s[0], s[1]]
        })
        .collect();
    let want = hull_area(corners.clone());
    let got = (0..H).flat_map(|y| (0..W).map(move |x| (x, y))).filter(|&(x, y)| is_box(px(x, y))).count() as f64;
    eprintln!("box silhouette: {got} pixels, projected hull {want:.0} ({:+.1} %)", 100.0 * (got / want - 1.0));
    assert!((got / want - 1.0).abs() < 0.05, "box silhouette {got} vs {want}");
    let top = at([176.0, 144.0, 30.0]);
    assert!(is_box(px(top[0] as u32, top[1] as u32)), "the box's top face at its projected centre");
    // The plane's far edge (y = 288) is the horizon of the water: sky above it, water below.
    for x in [20.0, 100.0, 300.0] {
        let edge = at([x, f64::from(H), f64::from(Z)]);
        let (c, r0) = (edge[0] as u32, edge[1].round() as u32);
        let (above, below) = (px(c, r0 - 3), px(c, r0 + 3));
        assert!(is_sky(above), "sky above the far edge at x = {x}: {above:?}");
        assert!(is_water(below), "water below the far edge at x = {x}: {below:?}");
    }
    // Near water in front of the box, and the bottom of the frame.
    let front = at([176.0, 60.0, f64::from(Z)]);
    assert!(is_water(px(front[0] as u32, front[1] as u32)));
}

#[test]
fn rendering_is_the_same_at_any_thread_count() {
    let r = *RenderStage::new(&Scene::default()).unwrap().shot();
    let (water, solid) = (plane(), boxed([100.0, 200.0, 15.0], [30.0, 30.0, 12.0]));
    let draw = || render_scene(&[(&water, WATER), (&solid, MATTE)], None, None, &r, (W, H), (W, H)).unwrap();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(draw);
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(draw);
    assert!(one == two);
}

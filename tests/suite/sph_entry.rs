//! Solids that enter later (`enter_time`): absent from the simulation and its poses until the
//! first frame at or after their time, their stats saying so; at entry the water inside one
//! makes way, and a solid dropped from above falls from there.

use crate::common;
use vsph::log::records::FrameStats;
use vsph::scene::{Scene, Solid, SolidMotion, SolidShape};
use vsph::stages::sph::SphStage;

fn solid(name: &str, shape: SolidShape, size: f64, position: [f64; 3]) -> Solid {
    Solid {
        name: name.into(),
        shape,
        size: (shape == SolidShape::Box).then_some([size; 3]),
        radius: (shape == SolidShape::Sphere).then_some(size),
        path: None,
        relative_density: 2.0,
        position,
        orientation_deg: [0.0; 3],
        velocity: [0.0; 3],
        angular_velocity: [0.0; 3],
        enter_time: 0.2,
        motion: SolidMotion::Dynamic,
        keyframes: Vec::new(),
    }
}

/// A rock dropped from 10 px above the water and a block laid inside it both enter at 0.2 s
/// (frame 5 at 25 fps): before, their stats say `entered = 0` and no pose is logged; at frame 5
/// each has its pose, the block has displaced the water it holds (the fluid's count falls by
/// just that) and the rock none; by frame 9 the rock has fallen.
#[test]
fn a_solid_enters_at_its_time() {
    let mut scene = Scene::default();
    scene.correct.enabled = false;
    scene.solids = vec![
        solid("rock", SolidShape::Sphere, 4.5, [18.0, 18.0, 25.0]),
        solid("block", SolidShape::Box, 9.0, [9.0, 9.0, 0.0]),
    ];
    let volume = common::volume_at_rest(common::block([12; 3], 3.0, [1.5, 1.5, -20.0]));
    let inputs: Vec<_> = (0..10).map(|k| ("/recon/volume", k, &volume)).collect();
    let out = common::run_stage(&mut SphStage::new(&scene), &inputs).expect("the run");
    let stats = |topic: &str, name: &str| -> Vec<(u32, f64)> {
        out.iter()
            .filter(|(t, _, _)| t == topic)
            .filter_map(|(_, f, a)| FrameStats::from_artifact(a)?.get(name).map(|v| (*f, v)))
            .collect()
    };
    let posed = |name: &str| -> Vec<u32> {
        out.iter().filter(|(t, _, _)| t == &format!("/sph/solid/{name}")).map(|(_, f, _)| *f).collect()
    };
    for name in ["rock", "block"] {
        let waiting = stats(&format!("/sph/solid/{name}/stats"), "entered");
        assert_eq!(waiting.iter().map(|w| w.0).collect::<Vec<_>>(), vec![0, 1, 2, 3, 4], "{name}: {waiting:?}");
        assert!(waiting.iter().all(|w| w.1 == 0.0));
        assert_eq!(posed(name), (5..10).collect::<Vec<_>>(), "{name}'s poses");
    }
    let displaced = |name: &str| stats(&format!("/sph/solid/{name}/stats"), "entered_displaced");
    assert_eq!(displaced("rock"), vec![(5, 0.0)]);
    let block = displaced("block");
    assert!(block.len() == 1 && block[0].0 == 5 && block[0].1 >= 27.0, "the block displaced {block:?}");
    let count = stats("/sph/state/stats", "particles");
    let before = count.iter().find(|c| c.0 == 4).expect("frame 4").1;
    let after = count.iter().find(|c| c.0 == 5).expect("frame 5").1;
    assert_eq!(before - after, block[0].1, "the fluid's count fell by what the block displaced");
    // On its first frame it has taken no step: the water carries none of its weight.
    let carried = stats("/sph/solid/rock/stats", "fluid_fz_over_weight");
    assert_eq!(carried.first(), Some(&(5, 0.0)), "{carried:?}");
    let z = stats("/sph/solid/rock/stats", "z_px");
    let (z5, z9) = (z.iter().find(|v| v.0 == 5).unwrap().1, z.iter().find(|v| v.0 == 9).unwrap().1);
    assert!((z5 - 25.0).abs() < 1e-9, "the rock enters where it was placed: {z5}");
    assert!(z9 < z5 - 5.0, "the rock falls after it enters: {z5} → {z9}");
}

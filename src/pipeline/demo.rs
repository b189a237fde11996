//! The built-in demo (`vsph record` without `--input`): its synthetic clip of filmed water and its
//! scene, a box floating on it.

use crate::scene::Scene;
use crate::synth::water::{Glitter, WaterLook};
use crate::synth::{Preset, SynthSpec};

/// The built-in demo's clip: the synthetic sea filmed as water is, under an overcast sky with
/// whitecaps, by a camera 60° from the vertical looking 20° off the waves' run (what `vsph synth
/// --shading water --view-tilt 60 --wind-direction 20 --foam --noise 1.5` writes).
pub fn demo_spec() -> SynthSpec {
    let mut spec = SynthSpec::preset(Preset::Waves);
    spec.noise = 1.5;
    crate::synth::suite::filmed(spec, WaterLook::new(60.0, 0.0, Glitter::None, true), 20.0)
}

/// The scene of the built-in demo: the defaults (the light estimated from the frames), the
/// camera's view as the clip's `scene.toml` gives it, and a box of half the water's density
/// floating in the middle.
pub fn demo_scene() -> Scene {
    let mut scene = Scene::default();
    let spec = demo_spec();
    scene.sfs.view_azimuth_deg = crate::synth::camera_view(&spec);
    scene.solids.push(floating_box((spec.width, spec.height), [30.0, 30.0, 18.0]));
    scene
}

/// A box of `size` px and half the water's density, turned 10° about z, in the middle of a
/// `frame` (width, height) clip: the demo's solid, and the one `bench pipeline` adds.
pub fn floating_box(frame: (u32, u32), size: [f64; 3]) -> crate::scene::Solid {
    crate::scene::Solid {
        name: "box".into(),
        shape: crate::scene::SolidShape::Box,
        size: Some(size),
        radius: None,
        path: None,
        relative_density: 0.5,
        position: [f64::from(frame.0) / 2.0, f64::from(frame.1) / 2.0, 0.0],
        orientation_deg: [0.0, 0.0, 10.0],
        velocity: [0.0; 3],
        angular_velocity: [0.0; 3],
        enter_time: 0.0,
        motion: crate::scene::SolidMotion::Dynamic,
        keyframes: Vec::new(),
    }
}

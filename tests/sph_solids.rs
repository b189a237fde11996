//! Rigid solids in the SPH fluid (paper §5.2): Archimedes. A box of half the water's density
//! floats half submerged; a box of twice its density sinks to the bed.

mod common;

use vsph::scene::Scene;
use vsph::sim::fluid::{Fluid, FluidParams, FluidState};
use vsph::sim::solid::RigidBody;

/// Water 20 × 20 × 12 particles (60 × 60 × 36 px) in a tank, a 15 px box dropped on it.
fn settle(relative_density: f64) -> (f64, f64, f64) {
    let (s, g) = (3.0f32, 981.0f32);
    let (n, layers) = (20usize, 12usize);
    let pos = common::block([n, n, layers], s, [s / 2.0; 3]);
    let count = pos.len();
    let width = n as f32 * s;
    let domain = ([0.0; 3], [width, width, 400.0]);
    let params = FluidParams::new(s, 2.0, common::water(1000.0, 3000.0, 40.0), [0.0, 0.0, -g], domain, (2e5, 200.0));
    let fluid_mass = params.mass;
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; count]));
    let toml = format!(
        "[[solid]]\nname = \"box\"\nshape = \"box\"\nsize = [15.0, 15.0, 15.0]\nrelative_density = {relative_density}\nposition = [30.0, 30.0, 44.0]\n"
    );
    let scene = Scene::from_toml_str(&toml).unwrap();
    fluid.bodies.push(RigidBody::sample(&scene.solids[0], f64::from(s), 1000.0, fluid_mass).unwrap());
    for step in 0..3000 {
        fluid.step(0.0005);
        if step < 2400 {
            fluid.state.velocity.iter_mut().flatten().for_each(|v| *v *= 0.995);
        }
    }
    let body = &fluid.bodies[0];
    // The free surface away from the box: the top particles' centres + R.
    let level = fluid
        .state
        .position
        .iter()
        .filter(|p| (p[0] - 30.0).abs() > 15.0 || (p[1] - 30.0).abs() > 15.0)
        .map(|p| p[2])
        .fold(f32::MIN, f32::max)
        + s / 2.0;
    let bottom = body.position.z - 7.5;
    (f64::from(level), bottom, body.velocity.norm())
}

#[test]
fn a_light_box_floats_half_submerged() {
    let (level, bottom, speed) = settle(0.5);
    let submerged = (level - bottom) / 15.0;
    eprintln!(
        "density 0.5: water level {level:.2} px, box bottom {bottom:.2} px, submerged fraction {submerged:.3}, speed {speed:.2} px/s"
    );
    assert!((submerged - 0.5).abs() <= 0.1, "submerged fraction {submerged}");
}

#[test]
fn a_heavy_box_sinks_to_the_bed() {
    let (level, bottom, speed) = settle(2.0);
    eprintln!("density 2: water level {level:.2} px, box bottom {bottom:.2} px, speed {speed:.2} px/s");
    assert!(bottom < 3.0, "the box rests {bottom} px above the bed");
}

/// Without gravity and away from the walls, fluid and solid only push each other: the total
/// momentum stays what the solid brought in.
#[test]
fn momentum_of_fluid_and_solid_is_conserved() {
    let s = 3.0f32;
    let pos = common::block([10, 10, 10], s, [60.0; 3]);
    let count = pos.len();
    let domain = ([0.0; 3], [160.0, 160.0, 160.0]);
    let params = FluidParams::new(s, 2.0, common::water(1000.0, 2000.0, 40.0), [0.0; 3], domain, (2e5, 200.0));
    let fluid_mass = params.mass;
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; count]));
    let scene = Scene::from_toml_str(
        "[[solid]]\nname = \"ball\"\nshape = \"sphere\"\nradius = 7.5\nrelative_density = 1.5\nposition = [73.5, 73.5, 96.0]\nvelocity = [0.0, 0.0, -80.0]\n",
    )
    .unwrap();
    fluid.bodies.push(RigidBody::sample(&scene.solids[0], f64::from(s), 1000.0, fluid_mass).unwrap());
    let momentum = |f: &Fluid| -> [f64; 3] {
        let mut p = [0.0; 3];
        for v in &f.state.velocity {
            for k in 0..3 {
                p[k] += f64::from(f.params.mass) * f64::from(v[k]);
            }
        }
        let b = &f.bodies[0];
        [p[0] + b.mass * b.velocity.x, p[1] + b.mass * b.velocity.y, p[2] + b.mass * b.velocity.z]
    };
    let p0 = momentum(&fluid);
    for _ in 0..300 {
        fluid.step(0.0005);
    }
    let p1 = momentum(&fluid);
    let b = &fluid.bodies[0];
    let norm = p0.iter().map(|x| x * x).sum::<f64>().sqrt();
    let drift = (0..3).map(|k| (p1[k] - p0[k]).powi(2)).sum::<f64>().sqrt() / norm;
    eprintln!("ball velocity {:.2} px/s after 0.15 s; relative momentum change {drift:.2e}", b.velocity.z);
    assert!(b.velocity.z > -79.0, "the fluid did not slow the ball");
    assert!(drift <= 1e-5, "relative momentum change {drift}");
}

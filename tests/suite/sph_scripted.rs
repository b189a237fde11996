//! Scripted solids (src/sim/script.rs) in the SPH fluid: a box on a path moves on it whatever
//! the water does, the water feels it (pushed ahead of it), and the force the water gives it is
//! logged though not applied; the same box left dynamic is slowed by that force.

use crate::common;

use nalgebra::{UnitQuaternion, Vector3};
use vsph::sim::fluid::{Fluid, FluidParams, FluidState};
use vsph::sim::script::Script;
use vsph::sim::solid::{RigidBody, Shape, SolidSpec};

const SPEED: f64 = 40.0;
const START: [f64; 3] = [18.0, 30.0, 36.0];
const STEPS: usize = 400;
const DT: f32 = 0.0005;

/// Water 20 × 20 × 12 particles in a 60 px tank with a 12 px box half in it at [`START`],
/// moving along x at [`SPEED`], scripted or dynamic (of the water's density); the water the box
/// holds is left out.
fn tank(scripted: bool) -> Fluid {
    let s = 3.0f32;
    let half = 6.0 + f64::from(s) / 2.0;
    let pos: Vec<[f32; 3]> = common::block([20, 20, 12], s, [s / 2.0; 3])
        .into_iter()
        .filter(|p| (0..3).any(|k| (f64::from(p[k]) - START[k]).abs() >= half))
        .collect();
    let count = pos.len();
    let domain = ([0.0; 3], [60.0, 60.0, 400.0]);
    let params =
        FluidParams::new(s, 2.0, common::water(1000.0, 3000.0, 80.0), [0.0, 0.0, -981.0], domain, (2e5, 200.0));
    let mass = params.mass;
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; count]));
    let mut solid = SolidSpec::at_rest(Shape::Box { size: [12.0; 3] }, 1.0, START);
    solid.velocity = [SPEED, 0.0, 0.0];
    if scripted {
        solid.script = Some(Script::Constant {
            position: Vector3::from(START),
            orientation: UnitQuaternion::identity(),
            velocity: Vector3::new(SPEED, 0.0, 0.0),
            angular_velocity: Vector3::zeros(),
        });
    }
    fluid.bodies.push(RigidBody::sample(&solid, f64::from(s), 1000.0, mass));
    fluid
}

/// The scripted box ends where its path has it (the dynamic one short of it), pushes the water
/// ahead of it along its way, and is logged a drag against its motion. Measured (2026-12-21,
/// 0.2 s at 40 px/s): the water within 1.5h ahead of the box moving at 0.72 of its speed, the
/// logged force −0.22 of the box's weight along x over the last 0.1 s, the dynamic box 3.5 px
/// short.
#[test]
fn a_scripted_box_follows_its_path_and_pushes_the_water() {
    let (mut scripted, mut dynamic) = (tank(true), tank(false));
    let weight = scripted.bodies[0].mass * 981.0;
    let mut drag = 0.0;
    for step in 0..STEPS {
        scripted.step(DT);
        dynamic.step(DT);
        if step >= STEPS / 2 {
            drag += scripted.bodies[0].force.x / weight / (STEPS / 2) as f64;
        }
    }
    let t = STEPS as f64 * f64::from(DT);
    let (body, free) = (&scripted.bodies[0], &dynamic.bodies[0]);
    let path = Vector3::from(START) + Vector3::new(SPEED * t, 0.0, 0.0);
    assert!((body.position - path).norm() < 1e-6, "the scripted box at {:?}, its path at {path:?}", body.position);
    assert_eq!(body.velocity, Vector3::new(SPEED, 0.0, 0.0));
    // Ahead of the front face, within the box's span and depth.
    let front = body.position.x + 6.0;
    let h = f64::from(scripted.params.kernels.h);
    let st = &scripted.state;
    let ahead: Vec<f64> = (0..st.len())
        .filter(|&i| {
            let p = st.position[i].map(f64::from);
            p[0] > front
                && p[0] < front + 1.5 * h
                && (p[1] - body.position.y).abs() < 6.0
                && p[2] > body.position.z - 6.0
        })
        .map(|i| f64::from(st.velocity[i][0]))
        .collect();
    let pushed = ahead.iter().sum::<f64>() / ahead.len() as f64 / SPEED;
    let short = path.x - free.position.x;
    eprintln!(
        "water ahead ({} particles) at {pushed:.3} of the box's speed; drag {drag:.3} of the weight; the dynamic box {short:.2} px short",
        ahead.len()
    );
    assert!(ahead.len() > 20, "water ahead of the box: {} particles", ahead.len());
    assert!(pushed > 0.3, "the water ahead moves at {pushed} of the box's speed");
    assert!(drag < -0.05, "the logged force along the motion, over the weight: {drag}");
    assert!(short > 0.5, "the dynamic box is {short} px short of the scripted one's path");
}

//! Contact between solids (src/sim/fluid/touch.rs): two boxes meeting head-on keep their
//! momentum and part without passing through each other; a box rests on another on the bed; a
//! scripted box pushes a dynamic one ahead of it. In air (one fluid particle far away), so that
//! only the contact and the walls act.

use crate::common;

use nalgebra::{UnitQuaternion, Vector3};
use vsph::sim::fluid::{Fluid, FluidParams, FluidState};
use vsph::sim::script::Script;
use vsph::sim::solid::{RigidBody, Shape, SolidSpec};

const SPACING: f32 = 3.0;
const R: f64 = 1.5;
const DT: f32 = 0.001;

/// A 120 × 60 × 200 px tank with `gravity` and one fluid particle in a far corner.
fn air(gravity: f32) -> Fluid {
    let domain = ([0.0; 3], [120.0, 60.0, 200.0]);
    let params =
        FluidParams::new(SPACING, 2.0, common::water(1000.0, 2000.0, 80.0), [0.0, 0.0, -gravity], domain, (2e5, 200.0));
    Fluid::new(params, FluidState::new(vec![[118.0, 58.0, 198.0]], vec![[0.0; 3]]))
}

fn add(fluid: &mut Fluid, spec: &SolidSpec) {
    let mass = fluid.params.mass;
    fluid.bodies.push(RigidBody::sample(spec, f64::from(SPACING), 1000.0, mass));
}

/// How deep a sample of either body reaches into the other's surface (the contact's
/// penetration R − s; negative: apart).
fn depth(fluid: &Fluid, a: usize, b: usize) -> f64 {
    let one_way = |a: &RigidBody, b: &RigidBody| {
        let outline = b.outline.as_ref().expect("an outline");
        a.offsets
            .iter()
            .filter_map(|q| outline.nearest(&b.position, &b.orientation, &(a.position + a.orientation * q)))
            .map(|n| R - n.distance)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (a, b) = (&fluid.bodies[a], &fluid.bodies[b]);
    one_way(a, b).max(one_way(b, a))
}

fn momentum(fluid: &Fluid) -> Vector3<f64> {
    fluid.bodies.iter().map(|b| b.velocity * b.mass).sum()
}

/// Two 12 px boxes at ±40 px/s along x, of relative densities `densities`, the second shifted
/// by `lateral` across the first (so that their lattices do not line up): the momentum before
/// and after, the deepest penetration, and both x velocities after.
fn head_on(densities: [f64; 2], lateral: f64) -> (Vector3<f64>, Vector3<f64>, f64, [f64; 2]) {
    let mut fluid = air(0.0);
    let mut a = SolidSpec::at_rest(Shape::Box { size: [12.0; 3] }, densities[0], [45.0, 30.0, 60.0]);
    a.velocity = [40.0, 0.0, 0.0];
    let mut b =
        SolidSpec::at_rest(Shape::Box { size: [12.0; 3] }, densities[1], [63.0, 30.0 + lateral, 60.0 + lateral]);
    b.velocity = [-40.0, 0.0, 0.0];
    add(&mut fluid, &a);
    add(&mut fluid, &b);
    let before = momentum(&fluid);
    let mut deepest = f64::NEG_INFINITY;
    for _ in 0..250 {
        fluid.step(DT);
        deepest = deepest.max(depth(&fluid, 0, 1));
    }
    (before, momentum(&fluid), deepest, [fluid.bodies[0].velocity.x, fluid.bodies[1].velocity.x])
}

/// Measured (2026-12-21): equal boxes part at ±29.9 px/s (restitution 0.75), boxes of 2 and
/// 0.5 ρ₀ at 0.72, equal boxes shifted by R across each other at 0.68 (turning apart); no
/// sample reaches deeper than 0.19 px (0.13 R) into the other's surface.
#[test]
fn boxes_meeting_head_on_keep_their_momentum_and_part() {
    for (densities, lateral) in [([1.0, 1.0], 0.0), ([2.0, 0.5], 0.0), ([1.0, 1.0], R)] {
        let (before, after, deepest, v) = head_on(densities, lateral);
        let scale = before.norm().max(densities[0] * 1000.0 * 64.0 * 27.0 * 40.0);
        assert!((after - before).norm() < 1e-9 * scale, "{densities:?}: momentum {before:?} → {after:?}");
        let restitution = (v[1] - v[0]) / 80.0;
        assert!(restitution > 0.3 && restitution < 1.0, "{densities:?}: they part at {v:?} (e = {restitution})");
        assert!(deepest < 0.5 * R, "{densities:?}, shifted {lateral}: {deepest:.3} px deep");
        if densities[0] == densities[1] && lateral == 0.0 {
            assert!((v[0] + v[1]).abs() < 1e-6 * v[0].abs(), "equal boxes part symmetrically: {v:?}");
        }
        println!("{densities:?} shifted {lateral}: after {v:?}, e = {restitution:.3}, {deepest:.3} px deep");
    }
}

/// A box of twice the water's density let go just above another just above the bed, their
/// lattices offset, come to rest stacked: neither sinks into what holds it by more than a fifth
/// of R, and the lower box carries the upper one's weight.
#[test]
fn a_box_rests_on_another_on_the_bed() {
    let mut fluid = air(981.0);
    add(&mut fluid, &SolidSpec::at_rest(Shape::Box { size: [12.0; 3] }, 1.0, [60.0, 30.0, 6.2]));
    add(&mut fluid, &SolidSpec::at_rest(Shape::Box { size: [12.0; 3] }, 2.0, [61.0, 30.5, 18.6]));
    let mut deepest = f64::NEG_INFINITY;
    let mut carried = 0.0;
    for step in 0..1000 {
        fluid.step(DT);
        if step >= 500 {
            deepest = deepest.max(depth(&fluid, 0, 1));
            carried += fluid.bodies[1].contact_force.z / (fluid.bodies[1].mass * 981.0) / 500.0;
        }
    }
    let lowest = fluid.bodies[0].points().iter().map(|p| f64::from(p[2])).fold(f64::INFINITY, f64::min);
    let (bottom, top) = (&fluid.bodies[0], &fluid.bodies[1]);
    assert!(lowest > R - 0.2 * R, "the lower box sank into the bed: its lowest sample at {lowest}");
    assert!(deepest < 0.2 * R, "the upper box sank into the lower one: {deepest:.3} px deep");
    assert!(top.position.z > bottom.position.z + 11.5, "stacked: {} over {}", top.position.z, bottom.position.z);
    assert!((carried - 1.0).abs() < 0.05, "the lower box carries {carried:.3} of the upper one's weight");
    // Still but for a creep: the sliding damper has no static friction.
    assert!(
        bottom.velocity.norm() < 2.0 && top.velocity.norm() < 2.0,
        "{} and {} px/s",
        bottom.velocity.norm(),
        top.velocity.norm()
    );
    println!(
        "lowest {lowest:.3}, {deepest:.3} px deep, carried {carried:.3}, speeds {:.2} {:.2}",
        bottom.velocity.norm(),
        top.velocity.norm()
    );
}

/// A scripted box at 30 px/s meets a dynamic one at rest: the scripted one stays on its path and
/// is logged the reaction; the dynamic one is pushed ahead and never into it.
#[test]
fn a_scripted_box_pushes_a_dynamic_one() {
    let mut fluid = air(0.0);
    let start = Vector3::new(30.0, 30.0, 60.0);
    let mut pusher = SolidSpec::at_rest(Shape::Box { size: [12.0; 3] }, 1.0, start.into());
    pusher.script = Some(Script::Constant {
        position: start,
        orientation: UnitQuaternion::identity(),
        velocity: Vector3::new(30.0, 0.0, 0.0),
        angular_velocity: Vector3::zeros(),
    });
    add(&mut fluid, &pusher);
    add(&mut fluid, &SolidSpec::at_rest(Shape::Box { size: [12.0; 3] }, 1.0, [45.0, 30.0, 60.0]));
    let mut deepest = f64::NEG_INFINITY;
    let mut reaction = 0.0f64;
    for _ in 0..600 {
        fluid.step(DT);
        deepest = deepest.max(depth(&fluid, 0, 1));
        reaction = reaction.min(fluid.bodies[0].contact_force.x);
    }
    let (s, d) = (&fluid.bodies[0], &fluid.bodies[1]);
    assert!(
        (s.position - (start + Vector3::new(30.0 * 0.6, 0.0, 0.0))).norm() < 1e-6,
        "the scripted box left its path: {:?}",
        s.position
    );
    assert!(d.position.x > 45.0 + 10.0 && d.velocity.x >= 29.0, "the pushed box at {:?}, {:?}", d.position, d.velocity);
    assert!(deepest < 0.5 * R, "pushed into it: {deepest:.3} px deep");
    assert!(reaction < 0.0, "the scripted box is logged the push back");
}

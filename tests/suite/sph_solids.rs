//! Rigid solids in the SPH fluid (paper §5.2): Archimedes. A box floats with the fraction of its
//! volume its relative density gives under the water around it; a box of twice the water's
//! density sinks to the bed; fluid and solid conserve momentum.

use crate::common;

use vsph::sim::fluid::{Fluid, FluidParams, FluidState};
use vsph::sim::gauge::{SurfaceGauge, horizontal_reach, submerged_fraction};
use vsph::sim::solid::{RigidBody, Shape, SolidSpec};

/// How a box settled in a still tank.
struct Floating {
    /// The water level around the box by volume (gauge ring), time-averaged [px].
    level: f64,
    /// The surface height around the box (gauge ring), time-averaged [px].
    surface: f64,
    /// The level a volume count gives: floor + (N·(2R)³ + submerged solid volume) / area [px].
    volume_level: f64,
    /// The mean of the 2R cells' highest particles + R, for comparison [px].
    cell_level: f64,
    /// Submerged volume fraction against `level`, time-averaged.
    submerged: f64,
    /// Mean vertical fluid force over the box's weight.
    force_ratio: f64,
    speed: f64,
}

/// Water 20 × 20 × 12 particles (60 × 60 × 36 px) in a tank with a 15 px box of
/// `relative_density` dropped on it. The particles start off the lattice by up to ±0.1
/// spacing (a fixed pseudo-random sequence), so that the water is a liquid: on the perfect
/// lattice, which calm water keeps, the level cannot rise by a fraction of a layer; the water
/// the box displaces packed into the columns beside it (13–15 particles where the others held
/// 12, their tops no higher) and a box of 0.8·ρ₀ floated at 0.732 (measured).
fn tank_with_box(relative_density: f64) -> Fluid {
    let s = 3.0f32;
    let mut pos = common::block([20, 20, 12], s, [s / 2.0; 3]);
    let mut state = 0x9e3779b97f4a7c15u64;
    for p in &mut pos {
        for c in p.iter_mut() {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            *c += s * 0.2 * (((state >> 40) as f32 / (1u64 << 24) as f32) - 0.5);
        }
    }
    let count = pos.len();
    let domain = ([0.0; 3], [60.0, 60.0, 400.0]);
    let params =
        FluidParams::new(s, 2.0, common::water(1000.0, 3000.0, 80.0), [0.0, 0.0, -981.0], domain, (2e5, 200.0));
    let fluid_mass = params.mass;
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; count]));
    let solid = SolidSpec::at_rest(Shape::Box { size: [15.0; 3] }, relative_density, [30.0, 30.0, 44.0]);
    fluid.bodies.push(RigidBody::sample(&solid, f64::from(s), 1000.0, fluid_mass));
    fluid
}

/// The tank of [`tank_with_box`], damped for 1.2 s and then left free for 0.5 s; the last 0.4 s
/// are averaged (released, a light box still heaves at up to 5 px/s).
fn settle(relative_density: f64) -> Floating {
    let (s, g, width) = (3.0f32, 981.0f32, 60.0f32);
    let mut fluid = tank_with_box(relative_density);
    let count = fluid.state.len();
    let weight = fluid.bodies[0].mass * f64::from(g);
    let (mut level, mut surface, mut cell_level, mut submerged, mut force, mut samples) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0usize);
    for step in 0..3400 {
        fluid.step(0.0005);
        if step < 2400 {
            fluid.state.velocity.iter_mut().flatten().for_each(|v| *v *= 0.995);
        }
        if step >= 2600 && step % 10 == 0 {
            let body = &fluid.bodies[0];
            let points = body.points();
            let centre = [body.position.x as f32, body.position.y as f32];
            let gauge = SurfaceGauge::new(&fluid.state.position, s);
            let reach = horizontal_reach(&points, centre, s);
            let h = fluid.params.kernels.h;
            let l = gauge.ring_volume_level(centre, reach + h, reach + 3.0 * h, 2.0 * h).unwrap();
            level += f64::from(l);
            surface += f64::from(gauge.ring_level(centre, reach + h, reach + 3.0 * h).unwrap());
            submerged += f64::from(submerged_fraction(&points, l, s));
            force += (body.force.z + weight) / weight;
            // The cells' tops away from the box.
            let mut tops = std::collections::BTreeMap::new();
            for p in fluid.state.position.iter().filter(|p| (p[0] - 30.0).abs() > 15.0 || (p[1] - 30.0).abs() > 15.0) {
                let top = tops.entry(((p[0] / s).floor() as i32, (p[1] / s).floor() as i32)).or_insert(f32::MIN);
                *top = top.max(p[2]);
            }
            cell_level += f64::from(tops.values().sum::<f32>() / tops.len() as f32 + s / 2.0);
            samples += 1;
        }
    }
    let k = samples as f64;
    let (level, submerged) = (level / k, submerged / k);
    let solid_volume = 15.0f64.powi(3);
    let volume_level = (count as f64 * f64::from(s).powi(3) + submerged * solid_volume) / f64::from(width * width);
    Floating {
        level,
        surface: surface / k,
        volume_level,
        cell_level: cell_level / k,
        submerged,
        force_ratio: force / k,
        speed: fluid.bodies[0].velocity.norm(),
    }
}

/// Archimedes across densities: the submerged volume fraction, measured against the water
/// level around the box, is the relative density within 0.05; the fluid carries the weight.
#[test]
fn slow_a_floating_box_is_submerged_by_its_relative_density() {
    let settled: Vec<(f64, Floating)> = [0.2, 0.36, 0.5, 0.8].into_iter().map(|d| (d, settle(d))).collect();
    for (density, f) in &settled {
        eprintln!(
            "density {density}: submerged {:.3}; level by volume {:.2} px (surface {:.2}, tank volume {:.2}, cells' tops {:.2}); fluid force / weight {:.3}; speed {:.2} px/s",
            f.submerged, f.level, f.surface, f.volume_level, f.cell_level, f.force_ratio, f.speed
        );
    }
    for (density, f) in settled {
        assert!((f.submerged - density).abs() <= 0.05, "density {density}: submerged fraction {}", f.submerged);
        assert!((f.force_ratio - 1.0).abs() <= 0.05, "density {density}: fluid force / weight {}", f.force_ratio);
    }
}

#[test]
fn a_heavy_box_sinks_to_the_bed() {
    let mut fluid = tank_with_box(2.0);
    for _ in 0..3000 {
        fluid.step(0.0005);
    }
    let bottom = fluid.bodies[0].position.z - 7.5;
    eprintln!("density 2: box bottom {bottom:.2} px");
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
    let ball = SolidSpec {
        velocity: [0.0, 0.0, -80.0],
        ..SolidSpec::at_rest(Shape::Sphere { radius: 7.5 }, 1.5, [73.5, 73.5, 96.0])
    };
    fluid.bodies.push(RigidBody::sample(&ball, f64::from(s), 1000.0, fluid_mass));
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

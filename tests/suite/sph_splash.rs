//! A splash that settles: a sphere of twice the water's density dropped from 30 px above still
//! water throws spray that falls back, the fluid keeps every particle, and the surface away
//! from the sphere calms (in the closed tank not to the 0.2 px RMS of flat 20 frames on that a
//! still shot needs: docs/limitations.md).

use super::common::still_tank;
use vsph::sim::fluid::Fluid;
use vsph::sim::solid::{RigidBody, Shape, SolidSpec};

const S: f64 = 3.0;

/// Measured (2026-12-21): a 9 px sphere of 2 ρ₀ dropped with its bottom 30 px above water
/// 30 px deep (in a tank 150 px square) enters at frame 7 at 230 px/s and comes to rest on the
/// bed by frame 11; the crater's collapse throws a jet 20 px high at frames 15–22 (at most 13
/// particles above two spacings, 0.05 % of the water), which has fallen back by frame 23. The surface
/// beyond 3h from the sphere is 0.04–0.10 px RMS from its mean before the entry, 0.70 px at the
/// jet (frame 16), 0.58 px 20 frames after the entry (frame 27) and 0.25 px at frame 40: its
/// waves run to and fro across the closed tank for longer than 20 frames (docs/limitations.md).
/// Asserted: no particle lost, a jet that rises above 10 px and falls back, spray under 0.1 %
/// on every frame and none from 17 frames after the entry on, and the surface at frame 40 at
/// less than half its largest RMS after the entry.
#[test]
fn slow_a_heavy_sphere_s_splash_settles() {
    let (mut fluid, lattice) = still_tank(50, 30.0, 2.0);
    // The surface as the pipeline compares surfaces (`correct.level_smoothing` = 2): at one
    // column spacing the level of whole particle counts reads 0.11–0.24 px RMS off flat on
    // still water, at two 0.04–0.10 px.
    let lattice = lattice.smoothed(2.0);
    let count = fluid.state.len();
    let levels = |fluid: &Fluid| -> Vec<f64> {
        lattice.level_of(&fluid.state.position, 0.0).into_iter().map(|l| f64::from(l.unwrap_or(0.0))).collect()
    };
    let start = levels(&fluid);
    let flat = start.iter().sum::<f64>() / start.len() as f64;
    let (centre, radius) = (75.0, 9.0);
    let mut rock = SolidSpec::at_rest(Shape::Sphere { radius }, 2.0, [centre, centre, flat + 30.0 + radius]);
    rock.name = "rock".into();
    let mass = fluid.params.mass;
    fluid.bodies.push(RigidBody::sample(&rock, S, 1000.0, mass));
    let reach = 3.0 * f64::from(fluid.params.kernels.h);
    let away: Vec<usize> = (0..lattice.len())
        .filter(|&c| {
            let a = lattice.axis(c);
            (f64::from(a[0]) - centre).hypot(f64::from(a[1]) - centre) > reach
        })
        .collect();
    let (mut entry, mut jet, mut most_spray, mut splash_rms) = (None, 0.0f64, 0usize, 0.0f64);
    let mut last_spray = 0;
    let mut rms = 0.0;
    for frame in 1..=40u32 {
        for _ in 0..40 {
            fluid.step(0.001);
        }
        if entry.is_none() && fluid.bodies[0].position.z - radius < flat {
            entry = Some(frame);
        }
        let level = levels(&fluid);
        // About the level the water away from the sphere stands at (the sphere's volume raises it).
        let mean = away.iter().map(|&c| level[c]).sum::<f64>() / away.len() as f64;
        rms = (away.iter().map(|&c| (level[c] - mean).powi(2)).sum::<f64>() / away.len() as f64).sqrt();
        let above: Vec<f64> =
            fluid.state.position.iter().map(|p| f64::from(p[2]) - flat).filter(|&z| z > 2.0 * S).collect();
        if entry.is_some() {
            splash_rms = splash_rms.max(rms);
            jet = jet.max(above.iter().copied().fold(0.0, f64::max));
            most_spray = most_spray.max(above.len());
            if !above.is_empty() {
                last_spray = frame;
            }
        }
        eprintln!(
            "frame {frame}: rock z {:.1}, surface {rms:.3} px RMS away, spray {}",
            fluid.bodies[0].position.z,
            above.len()
        );
    }
    eprintln!("jet {jet:.1} px, at most {most_spray} of {count} particles in the spray");
    let entry = entry.expect("the sphere reaches the water");
    assert_eq!(fluid.state.len(), count, "particles lost");
    assert!(jet > 10.0, "the splash throws nothing higher than {jet:.1} px");
    assert!((most_spray as f64) < 1e-3 * count as f64, "{most_spray} of {count} particles in the spray");
    assert!(last_spray < entry + 17, "spray still up at frame {last_spray} (entry at {entry})");
    assert!(
        rms < 0.5 * splash_rms,
        "the surface away from the sphere at {rms:.3} px RMS, {splash_rms:.3} at the splash"
    );
}

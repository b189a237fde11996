//! A splash that settles: a sphere of twice the water's density dropped from 30 px above still
//! water throws spray that falls back, the fluid keeps every particle, and the surface away
//! from the sphere calms (not yet to the 0.2 px RMS of flat 20 frames on that a still shot
//! needs: docs/limitations.md).

use vsph::recon::volume::{ColumnTop, Layering, fill};
use vsph::scene::Scene;
use vsph::sim::columns::ColumnLattice;
use vsph::sim::compression::Compression;
use vsph::sim::fluid::{Fluid, FluidParams, FluidState};
use vsph::sim::solid::{RigidBody, Shape, SolidSpec};

const S: f64 = 3.0;

/// Still water `depth` px deep over `n` × `n` columns, laid in hydrostatic equilibrium under the
/// default scene's water, and its column lattice.
fn still_tank(n: usize, depth: f64) -> (Fluid, ColumnLattice) {
    let scene = Scene::default();
    let water = vsph::stages::sph::water(&scene.sph);
    let g = scene.gravity_px();
    let eos = Compression::new(g, f64::from(water.speed_of_sound), 7.0, S, 2.0);
    let tops: Vec<ColumnTop> = (0..n * n)
        .map(|c| ColumnTop {
            x: S / 2.0 + S * (c % n) as f64,
            y: S / 2.0 + S * (c / n) as f64,
            z: depth,
            ..Default::default()
        })
        .collect();
    let p = fill(&tops, n, 0.0, S / 2.0, 0.0, Layering::Hydrostatic(eos));
    let side = (n as f64 * S) as f32;
    let domain = ([0.0, 0.0, -S as f32 / 2.0], [side, side, 400.0]);
    let params = FluidParams::new(S as f32, 2.0, water, [0.0, 0.0, -g as f32], domain, (2e5, 200.0));
    let lattice = ColumnLattice::of(&p.position, S as f32).expect("water");
    (Fluid::new(params, FluidState::new(p.position, p.velocity)), lattice)
}

/// Measured (2026-12-21): a 9 px sphere of 2 ρ₀ dropped with its bottom 30 px above water
/// 30 px deep (in a tank 150 px square) enters at frame 7 at 230 px/s and comes to rest on the
/// bed by frame 11; the crater's collapse throws a jet 19 px high at frames 16–20 (8–11
/// particles above two spacings, 0.04 % of the water), which has fallen back by frame 24. The
/// surface beyond 3h from the sphere is 0.11–0.24 px RMS from flat before the entry, 0.91 px at
/// the splash (frame 10), 0.66 px 20 frames after the entry (frame 27) and 0.34 px at frame 40: its waves
/// run to and fro across the closed tank, under the default viscosity, for longer than 20
/// frames (docs/limitations.md). Asserted: no particle lost, a jet that rises above 10 px and
/// falls back, spray under 0.1 % on every frame and none from 17 frames after the entry on,
/// and the surface at frame 40 at less than half its RMS at the splash.
#[test]
fn slow_a_heavy_sphere_s_splash_settles() {
    let (mut fluid, lattice) = still_tank(50, 30.0);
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
        rms = (away.iter().map(|&c| (level[c] - flat).powi(2)).sum::<f64>() / away.len() as f64).sqrt();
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

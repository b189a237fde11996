//! A splash that settles: a sphere of twice the water's density dropped from 30 px above still
//! water throws spray that falls back, the fluid keeps every particle, and the waves it leaves
//! are water waves: the surface away from the sphere settles as linear theory (Airy's modes of
//! the closed tank, damped at Lamb's rate 2νk² under the SPH's viscosity) predicts from the
//! SPH's own surface after the jet, and the rings' waves run at Airy's speed band by band
//! ([`super::wave_theory`]). In the closed tank the surface does not reach the 0.2 px RMS of
//! flat 20 frames after the entry that a still shot needs, and water would not either
//! (docs/limitations.md).

use super::common::still_tank;
use super::wave_theory::{FreeWaves, TankModes, speed_ratio_in_band};
use std::sync::OnceLock;
use vsph::sim::columns::ColumnLattice;
use vsph::sim::fluid::Fluid;
use vsph::sim::solid::{RigidBody, Shape, SolidSpec};

const S: f64 = 3.0;
/// Frames of 40 steps of 1 ms (25 fps) after the release.
const FRAMES: usize = 56;
const FRAME_DT: f64 = 0.04;
const COLUMNS: usize = 50;
const CENTRE: f64 = 75.0;
const RADIUS: f64 = 9.0;

/// What the drop left, frame by frame (index 0: the release).
struct Splash {
    /// The water's level by volume over every column (knots two spacings apart).
    levels: Vec<Vec<f64>>,
    /// Per frame, the heights over still water of the particles more than two spacings above it.
    spray: Vec<Vec<f64>>,
    /// The frame the sphere's bottom first passes under the still level.
    entry: usize,
    still: f64,
    lattice: ColumnLattice,
    count: [usize; 2],
    sphere: [f64; 3],
    viscosity: f64,
    gravity: f64,
}

fn splash() -> &'static Splash {
    static RUN: OnceLock<Splash> = OnceLock::new();
    RUN.get_or_init(|| {
        let (mut fluid, lattice) = still_tank(COLUMNS, 30.0, 2.0);
        // The surface as the pipeline compares surfaces (`correct.level_smoothing` = 2): at one
        // column spacing the level of whole particle counts reads 0.11–0.24 px RMS off flat on
        // still water, at two 0.04–0.10 px.
        let lattice = lattice.smoothed(2.0);
        let levels_of = |fluid: &Fluid| -> Vec<f64> {
            lattice.level_of(&fluid.state.position, 0.0).into_iter().map(|l| f64::from(l.unwrap_or(0.0))).collect()
        };
        let start = levels_of(&fluid);
        let still = start.iter().sum::<f64>() / start.len() as f64;
        let mut rock =
            SolidSpec::at_rest(Shape::Sphere { radius: RADIUS }, 2.0, [CENTRE, CENTRE, still + 30.0 + RADIUS]);
        rock.name = "rock".into();
        let mass = fluid.params.mass;
        fluid.bodies.push(RigidBody::sample(&rock, S, 1000.0, mass));
        let count = fluid.state.len();
        let (mut levels, mut spray, mut entry) = (vec![start], vec![Vec::new()], None);
        for frame in 1..=FRAMES {
            for _ in 0..40 {
                fluid.step(0.001);
            }
            if entry.is_none() && fluid.bodies[0].position.z - RADIUS < still {
                entry = Some(frame);
            }
            levels.push(levels_of(&fluid));
            spray.push(fluid.state.position.iter().map(|p| f64::from(p[2]) - still).filter(|&z| z > 2.0 * S).collect());
            eprintln!("frame {frame}: rock z {:.1}, spray {}", fluid.bodies[0].position.z, spray[frame].len());
        }
        let p = fluid.bodies[0].position;
        Splash {
            levels,
            spray,
            entry: entry.expect("the sphere reaches the water"),
            still,
            lattice,
            count: [count, fluid.state.len()],
            sphere: [p.x, p.y, p.z],
            viscosity: f64::from(fluid.params.viscosity),
            gravity: -f64::from(fluid.params.gravity[2]),
        }
    })
}

impl Splash {
    /// The columns beyond 3h of the sphere's axis (h = 2 spacings).
    fn away(&self) -> Vec<usize> {
        (0..self.lattice.len())
            .filter(|&c| {
                let a = self.lattice.axis(c);
                (f64::from(a[0]) - self.sphere[0]).hypot(f64::from(a[1]) - self.sphere[1]) > 6.0 * S
            })
            .collect()
    }

    /// RMS of `field` about its mean over the columns away from the sphere.
    fn rms_away(&self, field: &[f64]) -> f64 {
        let away = self.away();
        let mean = away.iter().map(|&c| field[c]).sum::<f64>() / away.len() as f64;
        (away.iter().map(|&c| (field[c] - mean).powi(2)).sum::<f64>() / away.len() as f64).sqrt()
    }

    /// The water's surface with the resting sphere's footprint put back: the level by volume is
    /// lower over the sphere by the water it displaces (its chord per column, read through the
    /// same B-spline), a static dip linear theory would take for a wave. The water keeps about a
    /// pixel off the sphere's samples: the level over it at frame 56 reads as a sphere of 10 px
    /// (the comparisons below move by under 0.1 between 9 and 10.5 px, measured).
    fn surface(&self, frame: usize) -> Vec<f64> {
        let r = RADIUS + 1.0;
        let held: Vec<([f64; 2], f64)> = (0..self.lattice.len())
            .map(|c| {
                let a = self.lattice.axis(c);
                let d2 = (f64::from(a[0]) - self.sphere[0]).powi(2) + (f64::from(a[1]) - self.sphere[1]).powi(2);
                ([f64::from(a[0]), f64::from(a[1])], 2.0 * (r * r - d2).max(0.0).sqrt() / S)
            })
            .collect();
        let footprint = self.lattice.level(&held, 0.0);
        self.levels[frame].iter().zip(footprint).map(|(l, f)| l + f64::from(f.expect("columns")) + S / 2.0).collect()
    }

    /// The closed tank's modes over the water's depth by volume (from the floor, half a spacing
    /// under the lowest layer).
    fn modes(&self) -> TankModes {
        TankModes::new(self.lattice.dims, S, self.still + S / 2.0, self.gravity)
    }
}

/// Measured (2026-12-21): a 9 px sphere of 2 ρ₀ dropped with its bottom 30 px above water
/// 30 px deep (in a tank 150 px square) enters at frame 7 at 230 px/s and comes to rest on the
/// bed by frame 11; the crater's collapse throws a jet 20 px high at frames 15–22 (at most 13
/// particles above two spacings, 0.05 % of the water), which has fallen back by frame 23.
/// Asserted: no particle lost, a jet that rises above 10 px and falls back, spray under 0.1 %
/// on every frame and none from 17 frames after the entry on.
#[test]
fn slow_a_heavy_sphere_s_splash_throws_spray_that_falls_back() {
    let run = splash();
    assert_eq!(run.count[1], run.count[0], "particles lost");
    let after = &run.spray[run.entry..];
    let jet = after.iter().flatten().copied().fold(0.0, f64::max);
    let most = after.iter().map(Vec::len).max().unwrap_or(0);
    let last = run.entry + after.iter().rposition(|s| !s.is_empty()).unwrap_or(0);
    eprintln!("jet {jet:.1} px, at most {most} of {} particles in the spray, the last at frame {last}", run.count[0]);
    assert!(jet > 10.0, "the splash throws nothing higher than {jet:.1} px");
    assert!((most as f64) < 1e-3 * run.count[0] as f64, "{most} of {} particles in the spray", run.count[0]);
    assert!(last < run.entry + 17, "spray still up at frame {last} (entry at {})", run.entry);
}

/// The surface away from the sphere, from frame 16 (the jet at its height) on, against linear
/// theory started from the SPH's surface at frames 15–17 in the same closed tank. Measured
/// (2026-12-21), the mean RMS over frames 20–29 and 30–39: SPH 0.515 and 0.378 px, linear
/// theory at the SPH's ν (80 px²/s) 0.493 and 0.346 (ratios 1.04, 1.09); at ν/2 0.600 and
/// 0.480, at 2ν 0.362 and 0.215, so the windows tell the viscosity within a factor 2. Linear
/// theory at water's viscosity (10⁻⁶ m²/s, 0.01 px²/s at 1 cm a pixel) keeps 0.87 px at frame 27
/// (20 frames after the entry) in this tank, and 0.80 in one 1200 px wide with the same water in
/// its middle (the reflections are not what keeps it up: the dispersing rings' short waves
/// linger). Asserted: both windows within 15 % of linear theory at the SPH's viscosity, and
/// water's own linear theory above 0.4 px at frame 27.
#[test]
fn slow_a_splash_settles_as_linear_waves_do() {
    let run = splash();
    let modes = run.modes();
    let (t0, dt) = (16, FRAME_DT);
    let at = |f: usize| modes.amplitudes(&run.surface(f));
    let (before, now, after) = (at(t0 - 1), at(t0), at(t0 + 1));
    let linear = |f: usize, nu: f64| {
        let free = FreeWaves::from_three(&modes, [&before, &now, &after], dt, 1.0, nu);
        run.rms_away(&modes.field(&free.amplitudes_at((f - t0) as f64 * dt)))
    };
    let window = |range: std::ops::Range<usize>, rms: &dyn Fn(usize) -> f64| {
        range.clone().map(rms).sum::<f64>() / range.len() as f64
    };
    for range in [20..30, 30..40] {
        let sph = window(range.clone(), &|f| run.rms_away(&run.surface(f)));
        let theory = window(range.clone(), &|f| linear(f, run.viscosity));
        eprintln!("frames {range:?}: SPH {sph:.3} px RMS, linear theory {theory:.3} ({:.2})", sph / theory);
        assert!((sph / theory - 1.0).abs() < 0.15, "frames {range:?}: SPH {sph:.3} px, linear theory {theory:.3}");
    }
    let water = 1e-6 / 1e-4;
    let still_water = linear(run.entry + 20, water);
    eprintln!("water's linear theory 20 frames after the entry: {still_water:.3} px RMS");
    assert!(still_water > 0.4, "water's own waves at {still_water:.3} px RMS 20 frames after the entry");
}

/// How fast the waves the splash leaves run, wavelength band by wavelength band (the closed
/// tank's modes, fitted from frame 16 over 40 frames; [`speed_ratio_in_band`]). Measured
/// (2026-12-21): 45–70 px 0.98 × Airy's speed (misfit 0.31), 70–110 px 1.06 × (0.18), beyond
/// 110 px 1.15 × (0.19; kd < 1.9, the long waves' known excess); over the 40 frames the
/// 45–110 px waves travel 2.1–2.7 of their wavelengths. The same drop into water 22.5 px deep
/// by volume (by hand, the same fit) gave 0.99 × (misfit 0.52), 1.07 × (0.35) and 1.19 × (0.43).
/// Asserted: the 45–70 and 70–110 px bands within 10 % of Airy's
/// speed over at least two wavelengths of travel, fitted with a misfit under 0.5, and the long
/// waves' excess under 25 %.
#[test]
fn slow_a_splash_s_rings_run_at_airys_speed_band_by_band() {
    let run = splash();
    let modes = run.modes();
    let (t0, dt) = (16, FRAME_DT);
    let series: Vec<Vec<f64>> = (0..=FRAMES).map(|f| modes.amplitudes(&run.surface(f))).collect();
    let depth = run.still + S / 2.0;
    for (band, within) in [((45.0, 70.0), 0.10), ((70.0, 110.0), 0.10), ((110.0, f64::INFINITY), 0.25)] {
        let (ratio, misfit) = speed_ratio_in_band(&modes, &series, t0, dt, run.viscosity, band);
        // The travel of the band's middle wavelength (its shortest for the open band).
        let lambda = if band.1.is_finite() { (band.0 * band.1).sqrt() } else { band.0 };
        let k = std::f64::consts::TAU / lambda;
        let travel = (run.gravity / k * (k * depth).tanh()).sqrt() * (FRAMES - t0) as f64 * dt / lambda;
        eprintln!("λ {band:?} px: {ratio:.2} × Airy's speed, misfit {misfit:.2}, {travel:.1} wavelengths travelled");
        assert!(misfit < 0.5, "λ {band:?}: the free waves do not follow the SPH's (misfit {misfit:.2})");
        if band.1.is_finite() {
            assert!(travel >= 2.0, "λ {band:?}: {travel:.1} wavelengths travelled");
            assert!((ratio - 1.0).abs() <= within, "λ {band:?}: {ratio:.2} × Airy's speed");
        } else {
            assert!(ratio <= 1.0 + within, "the long waves run {ratio:.2} × Airy's speed");
        }
    }
}

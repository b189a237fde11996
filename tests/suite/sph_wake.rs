//! Wakes against Kelvin's (Kelvin 1887; Lamb 1932 §256). A disturbance crossing still water at
//! constant speed U leaves waves that stand in its frame: their phase speed along its track is
//! U, so on the track their wavelength is the one Airy's c² = (g/k)·tanh(k·d) gives for c = U
//! (2πU²/g in deep water), and in deep water they lie inside a wedge of half-angle asin(1/3) =
//! 19.47°, because the group velocity is half the phase speed; Rabaud & Moisy (2013) measure that
//! angle behind ships for Froude numbers on the length below about 0.5. The level is averaged in
//! the disturbance's frame ([`WakeMean`]), its large scale (the water set down and pushed ahead)
//! taken off by a box mean of [`LARGE`] px.
//!
//! A moving surface pressure's train holds Airy's wavelength and, where a wavelength spans 34
//! spacings, linear theory's height over two wavelengths (at 17 it fades); a shallow scripted
//! box leaves a train whose wavelength is Airy's for a speed between its own and its own
//! relative to the water its wake carries forward (CI tests). A scripted box's wedge is the
//! full-scale measurement (23 minutes on 2 cores, ignored), read beside linear theory's twin in
//! the same tank, whose rays peak at Kelvin's angle there; it is not met: the SPH's divergent
//! waves, under 23 spacings long, fall to a sixth of the twin's (behind the box and behind its
//! footprint as a pressure alike), and its rays peak on the track (docs/limitations.md).

use crate::common::still_channel;
use crate::wave_theory::{ForcedWaves, TankModes};
use nalgebra::{UnitQuaternion, Vector3};
use vsph::sim::columns::ColumnLattice;
use vsph::sim::fluid::Fluid;
use vsph::sim::forcing::ColumnForcing;
use vsph::sim::script::{Key, Script};
use vsph::sim::solid::{RigidBody, Shape, SolidSpec};

const S: f64 = 3.0;
/// Kelvin's half-angle, asin(1/3).
const KELVIN_DEG: f64 = 19.47;
/// The width of the box mean taken off the level [px].
const LARGE: f64 = 93.0;

/// The mean level in a moving disturbance's frame over `bins` of 3 px (ξ behind its centre, |η|
/// off its track), the rise over the still level.
struct WakeMean {
    bins: [usize; 2],
    sum: Vec<f64>,
    count: Vec<u32>,
}

impl WakeMean {
    fn new(bins: [usize; 2]) -> Self {
        Self { bins, sum: vec![0.0; bins[0] * bins[1]], count: vec![0; bins[0] * bins[1]] }
    }

    fn add(&mut self, lattice: &ColumnLattice, fluid: &Fluid, box_xy: [f64; 2], still: f64) {
        let levels = lattice.level_of(&fluid.state.position, 0.0);
        let axes = (0..lattice.len()).map(|c| lattice.axis(c).map(f64::from));
        self.add_levels(axes.zip(levels.into_iter().map(|l| l.map(|l| f64::from(l) - still))), box_xy);
    }

    /// Adds one instant's rise over the still level, per cell at its axis (none: no water).
    fn add_levels(&mut self, cells: impl Iterator<Item = ([f64; 2], Option<f64>)>, box_xy: [f64; 2]) {
        for (a, rise) in cells {
            let (xi, eta) = (box_xy[0] - a[0], (a[1] - box_xy[1]).abs());
            let (i, j) = ((xi / S).floor(), (eta / S) as usize);
            if let (true, Some(rise)) = (i >= 0.0 && (i as usize) < self.bins[0] && j < self.bins[1], rise) {
                let b = i as usize * self.bins[1] + j;
                self.sum[b] += rise;
                self.count[b] += 1;
            }
        }
    }

    /// Adds one instant's rise of a field over a tank's cells of 3 px, `nx` along x (linear
    /// theory's surface, [`TankModes::field`]).
    fn add_field(&mut self, rise: &[f64], nx: usize, box_xy: [f64; 2]) {
        let cells = rise
            .iter()
            .enumerate()
            .map(|(c, &r)| ([((c % nx) as f64 + 0.5) * S, ((c / nx) as f64 + 0.5) * S], Some(r)));
        self.add_levels(cells, box_xy);
    }

    /// The mean over the bins within 6 px of the track (the first two across), by ξ.
    fn track(&self) -> Vec<f64> {
        let nj = self.bins[1];
        (0..self.bins[0])
            .map(|i| {
                self.sum[nj * i..nj * i + 2].iter().sum::<f64>()
                    / f64::from(self.count[nj * i] + self.count[nj * i + 1])
            })
            .collect()
    }

    /// The mean, both sides of the track laid out (rows ξ, columns η from −|η|max to +|η|max),
    /// less its box mean of [`LARGE`] px.
    fn waves(&self) -> Vec<Vec<f64>> {
        let [ni, nj] = self.bins;
        let mean = |i: usize, j: usize| {
            let b = i * nj + j;
            if self.count[b] > 0 { self.sum[b] / f64::from(self.count[b]) } else { 0.0 }
        };
        let full: Vec<Vec<f64>> =
            (0..ni).map(|i| (0..2 * nj).map(|c| mean(i, if c < nj { nj - 1 - c } else { c - nj })).collect()).collect();
        let half = (LARGE / S / 2.0) as isize;
        let blur = |rows: &Vec<Vec<f64>>, along_i: bool| -> Vec<Vec<f64>> {
            let (ri, rj) = (rows.len() as isize, rows[0].len() as isize);
            (0..ri)
                .map(|i| {
                    (0..rj)
                        .map(|j| {
                            let s: f64 = (-half..=half)
                                .map(|o| {
                                    let (a, b) = if along_i {
                                        ((i + o).clamp(0, ri - 1), j)
                                    } else {
                                        (i, (j + o).clamp(0, rj - 1))
                                    };
                                    rows[a as usize][b as usize]
                                })
                                .sum();
                            s / (2 * half + 1) as f64
                        })
                        .collect()
                })
                .collect()
        };
        let large = blur(&blur(&full, true), false);
        full.iter().zip(&large).map(|(f, l)| f.iter().zip(l).map(|(a, b)| a - b).collect()).collect()
    }
}

/// The RMS of `waves` along the ray from (`xi0`, 0) at `deg` off the track, over `r` from `r1`
/// to `r2` px, both sides (where the ray lies behind the centre, within the bins).
fn ray_rms(waves: &[Vec<f64>], xi0: f64, deg: f64, r1: f64, r2: f64) -> f64 {
    let nj = waves[0].len() / 2;
    let (mut e, mut n) = (0.0, 0usize);
    let mut r = r1;
    while r <= r2 {
        let (xi, eta) = (xi0 + r * deg.to_radians().cos(), r * deg.to_radians().sin());
        let (i, j) = ((xi / S) as usize, (eta / S) as usize);
        if xi >= 0.0 && i < waves.len() && j < nj {
            e += waves[i][nj + j].powi(2) + waves[i][nj - 1 - j].powi(2);
            n += 2;
        }
        r += 1.0;
    }
    if n > 0 { (e / n as f64).sqrt() } else { 0.0 }
}

/// A box 102 × 51 px drawing 3 px, started from rest over its first half second and then
/// crossing water 36 px deep at Froude number 0.4 on its length (U = 126 px/s, Fr 0.67 on the
/// depth, where Havelock's finite-depth angle is still Kelvin's; transverse wavelength λ_T =
/// 102 px, 34 spacings, the cusp's 68 px) at ν = 5 px²/s, in a tank 1260 × 420 px; the level
/// averaged in its frame over frames 176–200 (0.04 s each), its RMS read along rays from the
/// bow over 1.5–3.5 λ_T. Linear theory's twin (the same closed tank's modes under the box's
/// footprint as a pressure head of its draft, on the same path, damped at Lamb's rate for the
/// same ν: [`ForcedWaves`]) read the same way checks that this tank, window and reading show
/// Kelvin's angle at all: nearer the body, sooner after the start or over shallower water they
/// do not (linear theory, by hand). Measured (2026-12-22, 23 minutes on 2 cores): linear theory
/// peaks at 19.75° (1.28 px at 19°, 0.93 at 5°); the SPH at 5° (0.49 px), 0.21 px at 19°: its
/// transverse crests curve back to the wedge's lines (looked at) but its waves fall to a sixth
/// of water's off the track and halve every half wavelength on it. The footprint as a pressure
/// in place of the solid (by hand) leaves the same wedge, 0.19 px at 19°: the SPH damps the
/// divergent waves, 68 px and shorter (docs/limitations.md).
/// Asserted: linear theory's peak within 1° of Kelvin's, the SPH's within 2°.
#[test]
#[ignore = "the full-scale wake, 23 minutes on 2 cores; not met: the SPH damps the wedge's waves (docs/limitations.md)"]
fn a_scripted_box_leaves_kelvins_wedge() {
    let (length, beam, draft, depth) = (102.0, 51.0, 3.0, 36.0);
    let (columns, frames, from) = ([420, 140], 200, 176);
    let viscosity = 5.0;
    let mut water = vsph::stages::sph::water(&vsph::scene::Scene::default().sph);
    water.viscosity = viscosity as f32;
    let (tank, lattice) = still_channel(columns, depth, 2.0, water);
    let lattice = lattice.smoothed(2.0);
    let g = vsph::scene::Scene::default().gravity_px();
    let speed = 0.4 * (g * length).sqrt();
    let transverse = 2.0 * std::f64::consts::PI * speed * speed / g;
    let yc = columns[1] as f64 * S / 2.0;
    let (mut fluid, still) = scripted_box(&tank, &lattice, [length, beam, draft], speed, yc);
    let path = fluid.bodies[0].script.clone().expect("a scripted box");
    let bins = [200, columns[1] / 2 + 1];
    let (mut ours, mut theirs) = (WakeMean::new(bins), WakeMean::new(bins));
    let modes = TankModes::new(columns, S, still + S / 2.0, g);
    let mut linear = ForcedWaves::still(&modes, viscosity);
    // The share of each 3 px cell that [centre − half, centre + half] covers.
    let cover = |n: usize, centre: f64, half: f64| -> Vec<f64> {
        (0..n)
            .map(|i| {
                let x = (i as f64 + 0.5) * S;
                ((x + S / 2.0).min(centre + half) - (x - S / 2.0).max(centre - half)).max(0.0) / S
            })
            .collect()
    };
    let across: Vec<f64> = cover(columns[1], yc, beam / 2.0).iter().map(|c| c * draft).collect();
    let dt = 0.001;
    for frame in 1..=frames {
        for step in 0..40 {
            let t = dt * f64::from((frame - 1) * 40 + step);
            linear.step(
                &modes.separable_amplitudes(
                    &cover(columns[0], path.pose(t + dt / 2.0).position.x, length / 2.0),
                    &across,
                ),
                dt,
            );
            fluid.step(dt as f32);
        }
        if frame >= from {
            let body = fluid.bodies[0].position;
            ours.add(&lattice, &fluid, [body.x, body.y], still);
            theirs.add_field(
                &modes.field(&linear.amplitude),
                columns[0],
                [path.pose(dt * f64::from(frame * 40)).position.x, yc],
            );
        }
    }
    let (r1, r2) = (1.5 * transverse, 3.5 * transverse);
    let peak_of = |mean: &WakeMean, who: &str| -> f64 {
        let waves = mean.waves();
        let rms: Vec<(f64, f64)> = (0..=120)
            .map(|k| 5.0 + 0.25 * f64::from(k))
            .map(|deg| (deg, ray_rms(&waves, -length / 2.0, deg, r1, r2)))
            .collect();
        let (peak, _) = rms.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1)).expect("rays");
        let table: Vec<String> = rms.iter().step_by(8).map(|(d, e)| format!("{d:.0}°: {e:.3}")).collect();
        eprintln!("{who}: the RMS peaks {peak:.2}° off the track from the bow; px by ray: {}", table.join(", "));
        peak
    };
    let (sph, theory) = (peak_of(&ours, "SPH"), peak_of(&theirs, "linear theory"));
    assert!((theory - KELVIN_DEG).abs() <= 1.0, "linear theory's twin peaks at {theory:.2}° (Kelvin 19.47°)");
    assert!(
        (sph - KELVIN_DEG).abs() <= 2.0,
        "the SPH's waves peak at {sph:.2}° (Kelvin 19.47°; linear theory {theory:.2}°)"
    );
}

/// A shallow box's transverse train on its track (Lamb 1932 §256). A box 54 × 24 px drawing
/// 3 px is started from rest over its first half second and carried at Froude number 0.4 on its
/// length (U = 92 px/s) across water 22.5 px deep (tank 420 × 120 px, ν = 5 px²/s); the level
/// on its track (|η| < 6 px) is averaged in its frame over frames 66–90 (0.04 s each). The
/// waves stand in the box's frame. The water behind the box moves forward (its wake), fastest
/// at the top, so their speed relative to the water they cross lies between U (still water)
/// and U − ū, ū the current that a wave of wavenumber k feels on a sheared flow,
/// 2k∫u(z)e^(2kz)dz (Stewart & Joy 1974; u measured on the track over the train, by 3 px
/// layer); their wavelength then lies between Airy's, c² = (g/k)·tanh(k·d), for those two
/// speeds. Measured (2026-12-21): extremes +1.43, −0.70, +0.19, −0.22 px at 40.9, 60.9, 84.3
/// and 112.3 px behind the centre (the stern at 27), half a wavelength of 23.8 px; the layers
/// move forward at 16.1, 9.2, 4.6, 1.8 and 0.5 px/s from the top, ū = 12.5 px/s; Airy's half
/// wavelength 20.3 px for U − ū and 27.3 px for U (the train's is 0.87 of still water's). The
/// same box drawing 9 px leaves no train (no swing of 0.1 px on the track beyond its stern,
/// measured): its wake takes the waves' place. Asserted: four alternating extremes behind the
/// stern (two wavelengths), each swinging 0.1 px or more from the last, their mean spacing
/// between Airy's half wavelengths for U − ū and for U.
#[test]
fn a_shallow_scripted_box_leaves_a_train_at_airys_speed_through_its_wake() {
    let (length, beam, draft) = (54.0, 24.0, 3.0);
    let mut water = vsph::stages::sph::water(&vsph::scene::Scene::default().sph);
    water.viscosity = 5.0;
    let (tank, lattice) = still_channel([140, 40], 22.5, 2.0, water);
    let lattice = lattice.smoothed(2.0);
    let g = vsph::scene::Scene::default().gravity_px();
    let (speed, yc, bins) = (0.4 * (g * length).sqrt(), 60.0, 60);
    let (mut fluid, still) = scripted_box(&tank, &lattice, [length, beam, draft], speed, yc);
    let stern = length / 2.0;
    let mut mean = WakeMean::new([bins, 2]);
    // The water's forward speed on the track over the train, by 3 px layer under the still level.
    let (mut drift, mut drifting) = ([0.0f64; 8], [0u32; 8]);
    for frame in 1..=90 {
        for _ in 0..40 {
            fluid.step(0.001);
        }
        if frame > 65 {
            let body = fluid.bodies[0].position;
            mean.add(&lattice, &fluid, [body.x, body.y], still);
            for (x, v) in fluid.state.position.iter().zip(&fluid.state.velocity) {
                let (xi, eta) = (body.x - f64::from(x[0]), (f64::from(x[1]) - yc).abs());
                let layer = ((still - f64::from(x[2])) / S).max(0.0) as usize;
                if eta < 6.0 && layer < 8 && (stern..stern + 100.0).contains(&xi) {
                    drift[layer] += f64::from(v[0]);
                    drifting[layer] += 1;
                }
            }
        }
    }
    let layers: Vec<f64> = drift.iter().zip(&drifting).map(|(u, &n)| u / f64::from(n.max(1))).collect();
    // The current a wave of wavenumber k feels, 2k ∫ u(z) e^(2kz) dz (Stewart & Joy 1974),
    // and the wavenumber that stands in the box's frame on it, found together.
    let depth = still + S / 2.0;
    let mut k = steady_wavenumber(speed, depth, g);
    let mut drift = 0.0;
    for _ in 0..20 {
        let weights: Vec<f64> = (0..8).map(|m| (-2.0 * k * S * (m as f64 + 0.5)).exp()).collect();
        drift = layers.iter().zip(&weights).map(|(u, w)| u * w).sum::<f64>() / weights.iter().sum::<f64>();
        k = steady_wavenumber(speed - drift, depth, g);
    }
    let track = mean.track();
    let extremes = alternating_extremes(&track, stern, 0.1);
    let airy = std::f64::consts::PI / k;
    let still_water = std::f64::consts::PI / steady_wavenumber(speed, depth, g);
    let profile: Vec<String> = track.iter().step_by(2).map(|v| format!("{v:+.2}")).collect();
    assert!(
        extremes.len() >= 4,
        "extremes (px behind the centre, px) {extremes:.2?}; the track every 6 px: {}",
        profile.join(" ")
    );
    let half = (extremes[3].0 - extremes[0].0) / 3.0;
    assert!(
        (airy..=still_water).contains(&half),
        "half a wavelength of {half:.1} px, outside Airy's {airy:.1} px for U − ū (ū = {drift:.1} px/s, layers by 3 px \
         {layers:.1?}) to {still_water:.1} px for U; extremes {extremes:.2?}"
    );
}

/// Crests and troughs along a track, in order: (ξ px, level px, whether a crest).
type Extremes = Vec<(f64, f64, bool)>;

/// The alternating crests and troughs (ξ px, level px, whether a crest) of a track of 3 px bins
/// beyond `from` px, each at the vertex of the parabola through its bin and their neighbours;
/// one that swings less than `swing` px from the last is a wiggle and left out.
fn alternating_extremes(track: &[f64], from: f64, swing: f64) -> Extremes {
    let mut extremes = Extremes::new();
    for i in 1..track.len() - 1 {
        let (a, b, c) = (track[i - 1], track[i], track[i + 1]);
        if (i as f64 + 0.5) * S <= from || (b - a) * (c - b) >= 0.0 {
            continue;
        }
        let at = (i as f64 + 0.5 + 0.5 * (a - c) / (a - 2.0 * b + c)) * S;
        let crest = b > a;
        match extremes.last_mut() {
            None => extremes.push((at, b, crest)),
            // The same kind as the last and beyond it: the better extreme.
            Some(last) if last.2 == crest && (b > last.1) == crest => *last = (at, b, crest),
            Some(last) if last.2 != crest && (b - last.1).abs() >= swing => extremes.push((at, b, crest)),
            _ => {}
        }
    }
    extremes
}

/// `tank` with a box of `size` = [length, beam, draft] px (as high above the still level as it
/// draws) at (length, `yc`), the water it displaces taken out, scripted along the track at
/// `speed` from rest: keys every 0.5 s on the line x0 + U·(t − 1/4), the first at x0, so that
/// the path's first segment accelerates it. Returns the fluid and the still level by volume.
fn scripted_box(tank: &Fluid, lattice: &ColumnLattice, size: [f64; 3], speed: f64, yc: f64) -> (Fluid, f64) {
    let [length, beam, draft] = size;
    let levels = lattice.level_of(&tank.state.position, 0.0);
    let still = levels.iter().map(|l| f64::from(l.expect("water in every column"))).sum::<f64>() / levels.len() as f64;
    let x0 = length;
    let half = [length / 2.0 + S / 2.0, beam / 2.0 + S / 2.0, draft + S / 2.0];
    let keep: Vec<bool> = tank
        .state
        .position
        .iter()
        .map(|p| (0..3).any(|k| (f64::from(p[k]) - [x0, yc, still][k]).abs() >= half[k]))
        .collect();
    let mut state = tank.state.clone();
    state.retain(&keep);
    let mut fluid = Fluid::new(tank.params.clone(), state);
    let mut solid = SolidSpec::at_rest(Shape::Box { size: [length, beam, 2.0 * draft] }, 1.0, [x0, yc, still]);
    let key =
        |time: f64, x: f64| Key { time, position: Vector3::new(x, yc, still), orientation: UnitQuaternion::identity() };
    let path = std::iter::once(key(0.0, x0))
        .chain((1..24).map(|k| 0.5 * f64::from(k)).map(|t| key(t, x0 + speed * (t - 0.25))));
    solid.script = Some(Script::Keys(path.collect()));
    let mass = fluid.params.mass;
    fluid.bodies.push(RigidBody::sample(&solid, S, 1000.0, mass));
    (fluid, still)
}

/// A Gaussian surface pressure of head `head` px and e-folding radius `sigma` px centred at
/// `centre` on `lattice`'s columns, as the column forcing that carries it: the horizontal
/// acceleration −∇Φ, Φ = g·head·e^(−r²/σ²), the same at every depth. In water that is the
/// surface pressure ρΦ exactly: p + ρΦ obeys the equations the pressure obeys under that
/// surface pressure and no push, so where the waves do not reach the water's pressure takes the
/// push up (linear theory's twin in the test below is forced so).
fn pressure_patch(lattice: ColumnLattice, centre: [f64; 2], sigma: f64, head: f64, g: f64) -> ColumnForcing {
    let n = lattice.len();
    let (mut ax, mut ay) = (vec![0.0f32; n], vec![0.0f32; n]);
    for c in 0..n {
        let a = lattice.axis(c);
        let (dx, dy) = (f64::from(a[0]) - centre[0], f64::from(a[1]) - centre[1]);
        let push = g * head * 2.0 / (sigma * sigma) * (-(dx * dx + dy * dy) / (sigma * sigma)).exp();
        ax[c] = (push * dx) as f32;
        ay[c] = (push * dy) as f32;
    }
    ColumnForcing { lattice, ax, ay, ux: vec![0.0; n], uy: vec![0.0; n], div: vec![0.0; n], floor: 0.0 }
}

/// The wavenumber whose phase speed (g/k·tanh(k·d))^½ in water `depth` px deep is `speed`.
fn steady_wavenumber(speed: f64, depth: f64, g: f64) -> f64 {
    let mut k = g / (speed * speed);
    for _ in 0..100 {
        k = g * (k * depth).tanh() / (speed * speed);
    }
    k
}

/// A moving patch's level on its track (|η| < 6 px) in the SPH and in linear theory's twin.
struct PatchWake {
    track: Vec<f64>,
    theory: Vec<f64>,
    /// The water's depth by volume [px] and gravity [px/s²].
    depth: f64,
    g: f64,
}

/// A pressure patch of head 3 px and radius `sigma` started smoothly over 0.5 s and carried at
/// `speed` along the middle of a tank of `columns` (3 px) over water `depth` px deep at ν = 5
/// px²/s, 100 frames of 0.04 s; its level averaged in its frame over the last 25 in 3 px bins
/// behind it, and linear theory's twin (the same closed tank's modes under the same pressure on
/// the same path, damped at Lamb's rate for the same ν: [`ForcedWaves`]) read in the same
/// frames and bins.
fn patch_wake(speed: f64, sigma: f64, columns: [usize; 2], depth: f64) -> PatchWake {
    let (head, ramp, viscosity) = (3.0, 0.5, 5.0);
    let mut water = vsph::stages::sph::water(&vsph::scene::Scene::default().sph);
    water.viscosity = viscosity as f32;
    let (mut fluid, lattice) = still_channel(columns, depth, 2.0, water);
    let g = vsph::scene::Scene::default().gravity_px();
    let levels = lattice.level_of(&fluid.state.position, 0.0);
    let still = levels.iter().map(|l| f64::from(l.expect("water in every column"))).sum::<f64>() / levels.len() as f64;
    let [nx, ny] = columns;
    let (x0, yc) = (40.0, ny as f64 * S / 2.0);
    // x0 + U·t²/(2T) over the ramp T, then x0 + U·(t − T/2): the patch starts from rest.
    let at = |t: f64| if t < ramp { x0 + speed * t * t / (2.0 * ramp) } else { x0 + speed * (t - ramp / 2.0) };
    let (dt, steps, frames) = (0.001, 40, 100);
    let (bins, window) = ([nx * 4 / 7, 2], frames - 25);
    let mut mean = WakeMean::new(bins);
    for frame in 0..frames {
        for step in 0..steps {
            let t = dt * f64::from(frame * steps + step);
            fluid.forcing = Some(pressure_patch(lattice, [at(t + dt / 2.0), yc], sigma, head, g));
            fluid.step(dt as f32);
        }
        if frame >= window {
            mean.add(&lattice, &fluid, [at(dt * f64::from((frame + 1) * steps)), yc], still);
        }
    }
    let depth = still + S / 2.0;
    let modes = TankModes::new(columns, S, depth, g);
    let mut linear = ForcedWaves::still(&modes, viscosity);
    let mut theory = WakeMean::new(bins);
    let gauss =
        |n: usize, c: f64| (0..n).map(move |i| head * (-((i as f64 + 0.5) * S - c).powi(2) / (sigma * sigma)).exp());
    let ys: Vec<f64> = gauss(ny, yc).map(|v| v / head).collect();
    for frame in 0..frames {
        for step in 0..steps {
            let t = dt * f64::from(frame * steps + step);
            let xs: Vec<f64> = gauss(nx, at(t + dt / 2.0)).collect();
            linear.step(&modes.separable_amplitudes(&xs, &ys), dt);
        }
        if frame >= window {
            theory.add_field(&modes.field(&linear.amplitude), nx, [at(dt * f64::from((frame + 1) * steps)), yc]);
        }
    }
    PatchWake { track: mean.track(), theory: theory.track(), depth, g }
}

impl PatchWake {
    /// The train beyond the patch's own dip (two radii, `sigma` its radius): the SPH's crests
    /// and troughs and linear theory's, in order, and their first four side by side ("ours at
    /// ξ / theirs at ξ", printed).
    fn extremes(&self, sigma: f64) -> (Extremes, Extremes, String) {
        let ours = alternating_extremes(&self.track, 2.0 * sigma, 0.05);
        let theirs = alternating_extremes(&self.theory, 2.0 * sigma, 0.05);
        let pairs: Vec<String> = ours
            .iter()
            .zip(&theirs)
            .take(4)
            .map(|(o, t)| format!("{:+.2} at {:.0} / {:+.2} at {:.0}", o.1, o.0, t.1, t.0))
            .collect();
        let pairs = pairs.join(", ");
        eprintln!("the train's crests and troughs, SPH / linear theory (px, at px behind): {pairs}");
        (ours, theirs, pairs)
    }
}

/// Kelvin's transverse waves from a moving pressure patch: a patch crossing still water at U
/// leaves on its track a train of waves standing in its frame, whose phase speed is therefore
/// U: their wavelength is the one Airy's dispersion relation c² = (g/k)·tanh(k·d) gives for
/// c = U (Lamb 1932 §256), 2πU²/g in deep water. A patch of head 3 px and radius 12 px is
/// started smoothly over 0.5 s and carried at 90 px/s across water about 25.5 px deep by volume
/// (Fr 0.57 on the depth; a steady wavelength of 51.9 px, 17 spacings) in a tank 420 × 120 px at
/// ν = 5 px²/s; the level on the track (|η| < 6 px) averaged in the patch's frame over its last
/// second. Linear theory's twin is the same closed tank's modes under the same pressure on the
/// same path, damped at Lamb's rate for the same ν ([`ForcedWaves`]), read in the same frames
/// and bins. Measured (2026-12-21): crossings at 43.7, 66.3, 94.3, 121.0 and 151.4 px behind
/// the patch, half a wavelength of 26.9 px against Airy's 26.0 (1.03 ×); the train's crests and
/// troughs +2.68, −0.68, +0.46 and −0.11 px at 30, 53, 78 and 106 px behind, linear theory's
/// +4.91, −3.35, +2.42 and −1.56 px at 34, 58, 84 and 110 px: the SPH carries 0.55, 0.20, 0.19
/// and 0.07 of it, losing about 1 /s beyond Lamb's rate (each extreme was made 2ξ/U before it
/// is read). Asserted: at least four crossings (two wavelengths), their mean spacing within
/// 10 % of Airy's half wavelength, and the SPH's first four extremes, of the kinds linear
/// theory's have, no higher than theirs (its viscosity can only add to Lamb's damping).
#[test]
fn a_moving_pressure_patch_leaves_airys_steady_transverse_waves() {
    let (speed, sigma) = (90.0, 12.0);
    let wake = patch_wake(speed, sigma, [140, 40], 22.5);
    let (ours, theirs, pairs) = wake.extremes(sigma);
    let PatchWake { track, depth, g, .. } = wake;
    assert!(
        ours.len() >= 4
            && theirs.len() >= 4
            && ours.iter().zip(&theirs).take(4).all(|(o, t)| o.2 == t.2 && o.1.abs() <= t.1.abs()),
        "the SPH's train against linear theory's at the same viscosity (px, at px behind): {pairs}"
    );
    // Zero crossings of the track's level 40–160 px behind the patch (its own dip and the first
    // crest left out; beyond, the train is under 0.1 px, the box-frame mean's own noise),
    // interpolated linearly between bin centres.
    let crossings: Vec<f64> = (0..track.len() - 1)
        .filter(|&i| (i as f64 + 0.5) * S >= 40.0 && (i as f64 + 1.5) * S <= 160.0 && track[i] * track[i + 1] < 0.0)
        .map(|i| (i as f64 + 0.5 + track[i] / (track[i] - track[i + 1])) * S)
        .collect();
    let airy = std::f64::consts::PI / steady_wavenumber(speed, depth, g);
    let profile: Vec<String> = track.iter().step_by(3).map(|v| format!("{v:+.2}")).collect();
    assert!(
        crossings.len() >= 4,
        "crossings at {crossings:.0?} px; the track's level every 9 px: {}",
        profile.join(" ")
    );
    let half = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    eprintln!("crossings at {crossings:.1?} px: half a wavelength {half:.1} px, Airy's {airy:.1} px");
    assert!(
        (half / airy - 1.0).abs() <= 0.1,
        "half a wavelength of {half:.1} px against Airy's {airy:.1} px; crossings at {crossings:.0?}"
    );
}

/// The same patch twice as fast, over water 45 px deep (Fr 0.6 on the depth) in a tank 840 ×
/// 120 px: its steady waves are 103 px long, 34 spacings, twice the test above's 17. Measured
/// (2026-12-21): the SPH's train beyond the patch's dip +2.74, −1.32 and +0.51 px at 51, 94 and
/// 141 px behind, linear theory's +2.83, −1.03 and +0.68 at 56, 111 and 161 (0.97, 1.28 and
/// 0.75 of it), where at 17 spacings a wave the SPH keeps 0.55, 0.20 and 0.19 (the test above).
/// The SPH's crests come 5–20 px early: its half wavelength is 45 px against linear theory's
/// 52.5, its long waves running about 8 % fast (docs/limitations.md). Asserted: the SPH's
/// first three extremes beyond the dip, of the kinds linear theory's have, each at least half
/// of theirs: the train keeps water's height over two wavelengths.
#[test]
fn a_train_34_spacings_long_keeps_waters_height() {
    let sigma = 12.0;
    let (ours, theirs, pairs) = patch_wake(127.0, sigma, [280, 40], 45.0).extremes(sigma);
    assert!(
        ours.len() >= 3
            && theirs.len() >= 3
            && ours.iter().zip(&theirs).take(3).all(|(o, t)| o.2 == t.2 && o.1.abs() >= 0.5 * t.1.abs()),
        "the SPH's train against linear theory's at the same viscosity (px, at px behind): {pairs}"
    );
}

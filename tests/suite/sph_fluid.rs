//! The SPH fluid at rest (paper §5.1): a column of water in a closed tank settles to the rest
//! density and to the hydrostatic pressure ρ₀·g·d at depth d, with no particle lost.

use crate::common;

use vsph::sim::fluid::{Fluid, FluidParams, FluidState};

#[test]
fn hydrostatic_column() {
    let (s, g, rho0) = (3.0f32, 981.0f32, 1000.0f32);
    let n = [12, 12, 20];
    let pos = common::block(n, s, [s / 2.0; 3]);
    let count = pos.len();
    let width = n[0] as f32 * s;
    let domain = ([0.0; 3], [width, width, 400.0]);
    // c_s = 3000 px/s ≥ 10 × sqrt(2 g · 60 px); dt = 0.5 ms below 0.4 h / c_s = 0.8 ms.
    let params = FluidParams::new(s, 2.0, common::water(rho0, 3000.0, 200.0), [0.0, 0.0, -g], domain, (2e5, 200.0));
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; count]));
    let h = fluid.params.kernels.h;
    fluid.update_density();
    // Away from the free surface the rest lattice, walls and corners included, has density ρ₀.
    for (p, d) in fluid.state.position.iter().zip(&fluid.state.density) {
        if p[2] < 58.5 - h {
            assert!((d - rho0).abs() < 0.5, "density {d} at {p:?}");
        }
    }
    // Settling: 0.8 s with the velocities damped by 1 % a step, then 0.2 s free.
    for step in 0..2000 {
        fluid.step(0.0005);
        if step < 1600 {
            fluid.state.velocity.iter_mut().flatten().for_each(|v| *v *= 0.99);
        }
    }
    fluid.update_density();
    let st = &fluid.state;
    assert!(st.position.iter().flatten().chain(st.velocity.iter().flatten()).all(|v| v.is_finite()));
    let inside = |p: &[f32; 3]| (0..2).all(|k| p[k] > 0.0 && p[k] < width) && p[2] > 0.0;
    assert!(st.position.iter().all(inside), "a particle left the tank");
    let top = st.position.iter().map(|p| p[2]).fold(f32::MIN, f32::max) + s / 2.0;
    let (mut density_error, mut pressure_ratio, mut m, mut mp) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..count {
        let p = st.position[i];
        let depth = top - p[2];
        if p[0] > h && p[0] < width - h && p[1] > h && p[1] < width - h && depth > h {
            density_error += f64::from((st.density[i] - rho0).abs() / rho0);
            m += 1.0;
            if depth > 2.0 * h {
                pressure_ratio += f64::from(st.pressure[i] / (rho0 * g * depth));
                mp += 1.0;
            }
        }
    }
    let (density_error, pressure_ratio) = (density_error / m, pressure_ratio / mp);
    eprintln!(
        "mean density error {density_error:.4}, mean p/(ρ₀·g·d) below 2h {pressure_ratio:.4}, max speed {:.1} px/s",
        fluid.max_speed()
    );
    assert!(density_error <= 0.01, "mean density error {density_error}");
    assert!((pressure_ratio - 1.0).abs() <= 0.05, "pressure / hydrostatic = {pressure_ratio}");
}

/// Video water in equilibrium (paper §4.4 handed to §5.1): flat water laid by the volume stage,
/// 16 × 16 columns between the walls (which continue the lattice, so this is
/// a column among its like), run for one video frame under the default scene's water; the tops
/// of the columns 2h or more from the walls are followed, at the default depth and at a depth
/// half a layer off (61.5 px), where the rest-spacing layerings must stretch their columns.
#[test]
fn video_columns_start_in_equilibrium() {
    use vsph::recon::volume::{ColumnTop, Layering, fill};
    use vsph::sim::compression::Compression;
    const N: usize = 16;
    let (s, g, c) = (3.0f32, 981.0f32, 2000.0f32);
    let eos = Compression::new(f64::from(g), f64::from(c), 7.0, f64::from(s), 2.0);
    eprintln!("kappa = {:.4}", eos.response);
    let run = |layers: Layering, depth: f64| -> (f64, f64) {
        let tops: Vec<ColumnTop> = (0..N * N)
            .map(|k| ColumnTop {
                x: 1.0 + 3.0 * (k % N) as f64,
                y: 1.0 + 3.0 * (k / N) as f64,
                z: depth,
                ..Default::default()
            })
            .collect();
        let p = fill(&tops, N, 0.0, 1.5, 0.0, layers);
        let r = s / 2.0;
        let far = 1.0 + 3.0 * (N - 1) as f32;
        let domain = ([1.0 - r, 1.0 - r, -r], [far + r, far + r, 400.0]);
        let params = FluidParams::new(s, 2.0, common::water(1000.0, c, 80.0), [0.0, 0.0, -g], domain, (2e5, 200.0));
        let mut fluid = Fluid::new(params, FluidState::new(p.position.clone(), p.velocity.clone()));
        for _ in 0..40 {
            fluid.step(0.001);
        }
        // The top particle of each column two kernel radii (4 columns) or more from the walls,
        // by id (the state is sorted by cell as it runs; every column holds as many).
        let inner = |k: usize| (4..N - 4).contains(&(k % N)) && (4..N - 4).contains(&(k / N));
        let per_column = p.len() / (N * N);
        let top_ids: Vec<usize> = (0..N * N).filter(|&k| inner(k)).map(|k| (k + 1) * per_column - 1).collect();
        let moved: Vec<f64> = top_ids
            .iter()
            .map(|&id| {
                let i = fluid.state.id.iter().position(|&x| x as usize == id).unwrap();
                f64::from(fluid.state.position[i][2]) - f64::from(p.position[id][2])
            })
            .collect();
        let mean = moved.iter().sum::<f64>() / moved.len() as f64;
        (mean, f64::from(fluid.max_speed()))
    };
    let mut moved = std::collections::BTreeMap::new();
    for depth in [60.0, 61.5] {
        for (name, layers) in
            [("lattice", Layering::Lattice), ("even", Layering::Even), ("hydrostatic", Layering::Hydrostatic(eos))]
        {
            let (m, speed) = run(layers, depth);
            eprintln!("depth {depth} px, {name:>11}: top moved {m:+.3} px in one frame, largest speed {speed:.1} px/s");
            moved.insert((depth.to_string(), name), m);
        }
    }
    // Pre-compressed, the column moves a sixth of what the rest-spacing layerings do, at either
    // depth (the aim of 0.05 px is not reached: the lattice is only metastable in WCSPH).
    for depth in ["60", "61.5"] {
        let (even, hydrostatic) = (moved[&(depth.to_string(), "even")], moved[&(depth.to_string(), "hydrostatic")]);
        assert!(hydrostatic.abs() <= 0.2, "depth {depth}: the hydrostatic column's top moved {hydrostatic} px");
        assert!(hydrostatic.abs() <= even.abs() / 3.0, "depth {depth}: hydrostatic {hydrostatic} px, even {even} px");
    }
}

/// Still water stays still (paper §5.1 with the scene's water; the coupling's baseline): flat
/// water 60 px deep, laid in hydrostatic equilibrium by the volume stage over 16 × 16 columns,
/// run for 20 video frames under the default scene's water. Its particles rearrange from the
/// lattice, and the water must neither sink nor keep moving: the mean height of the columns'
/// highest particles stays within 0.75 px of its start (the top layer, short of neighbours,
/// settles 0.4–0.6 px closer to the one below), and over the last five frames the mean
/// particle speed is at most 4 px/s and the largest at most 12 px/s: 0.7–1.3 and 4.6–8.2 px/s
/// measured, where the error diffusion of the layer counts gives 15 % of the columns a layer
/// more than their neighbours. With the walls' pressure mirrored (src/sim/fluid.rs) they were
/// 2.6–3.3 and 28–37 px/s, the fastest particles at the walls. With the paper's kernel pair (W_poly6 density, W_spiky
/// gradient) the top sank 1.7 px in 12 frames; at ν = 40 px²/s the mean speed rose to 14 px/s
/// after 30 frames (src/sim/kernels.rs, src/scene/default.toml; measured).
#[test]
fn still_water_neither_sinks_nor_stirs() {
    use vsph::recon::volume::{ColumnTop, Layering, fill};
    use vsph::scene::Scene;
    use vsph::sim::compression::Compression;
    const N: usize = 16;
    let scene = Scene::default();
    let water = vsph::stages::sph::water(&scene.sph);
    let (s, g) = (3.0f32, 981.0f32);
    let eos = Compression::new(f64::from(g), f64::from(water.speed_of_sound), 7.0, f64::from(s), 2.0);
    let tops: Vec<ColumnTop> = (0..N * N)
        .map(|k| ColumnTop {
            x: 1.0 + 3.0 * (k % N) as f64,
            y: 1.0 + 3.0 * (k / N) as f64,
            z: 60.0,
            ..Default::default()
        })
        .collect();
    let p = fill(&tops, N, 0.0, 1.5, 0.0, Layering::Hydrostatic(eos));
    let far = 1.0 + 3.0 * (N - 1) as f32;
    let domain = ([1.0 - s / 2.0, 1.0 - s / 2.0, -s / 2.0], [far + s / 2.0, far + s / 2.0, 400.0]);
    let params = FluidParams::new(s, 2.0, water, [0.0, 0.0, -g], domain, (2e5, 200.0));
    let mut fluid = Fluid::new(params, FluidState::new(p.position.clone(), p.velocity.clone()));
    let top = |pos: &[[f32; 3]]| {
        let mut top = vec![f32::MIN; N * N];
        for q in pos {
            let column = |v: f32| (((v - 1.0) / s).round().clamp(0.0, (N - 1) as f32)) as usize;
            let c = column(q[1]) * N + column(q[0]);
            top[c] = top[c].max(q[2]);
        }
        top.iter().sum::<f32>() / top.len() as f32
    };
    let start = top(&fluid.state.position);
    let steps = (1.0 / (scene.video.fps * scene.sph.dt)).round() as usize;
    let (mut late_speed, mut late_largest) = (0.0f32, 0.0f32);
    for frame in 0..20 {
        for _ in 0..steps {
            fluid.step(scene.sph.dt as f32);
        }
        let v = &fluid.state.velocity;
        let mean = v.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).sum::<f32>() / v.len() as f32;
        let sank = top(&fluid.state.position) - start;
        eprintln!(
            "frame {frame:>2}: top {sank:+.3} px, mean speed {mean:.2} px/s, largest {:.1} px/s",
            fluid.max_speed()
        );
        assert!(sank.abs() <= 0.75, "frame {frame}: the top moved {sank} px");
        if frame >= 15 {
            late_speed = late_speed.max(mean);
            late_largest = late_largest.max(fluid.max_speed());
        }
    }
    assert!(late_speed <= 4.0, "mean particle speed {late_speed} px/s over the last five frames");
    assert!(late_largest <= 12.0, "largest particle speed {late_largest} px/s over the last five frames");
}

/// Gravity waves (paper §5.1 against linear (Airy) wave theory): a standing wave of one
/// wavelength λ = 120 px across a tank 60 px deep (kD = π, so ω² = g k tanh(kD): a period of
/// 0.878 s, 22.0 video frames), 6 px high, released at rest under the default scene's water,
/// in a tank 48 px wide. Its amplitude is the cos(kx) component of the columns' level by
/// volume. Measured: the first trough 10.8 frames after the release (a period of 21.6 frames,
/// 1.8 % short of Airy's) at 0.43 of the start. The figures below were measured with the
/// walls' pressure mirrored (src/sim/fluid.rs) in a tank 24 px wide, where the first trough
/// was 0.42 (with the walls' pressure the particle's own alone, 0.35; the side walls' no-slip
/// drag reaches more of the water in the narrow tank). Lamb's viscous decay, e^(−2νk²t), leaves 0.83 per half period at
/// ν = 80 px²/s. In a tank 96 px wide over 44 frames the extremes fall by 0.51, then 0.90,
/// 0.77 and 0.66 per half period: after the first, near Lamb's. Without viscosity the first
/// falls by 0.77 and the next ones beat (0.66, then 1.67). The first half period's loss is not
/// the columns' hydrostatic (shallow-water) compression: laid for the wave's own pressure
/// (p/ρg = d + η(e^{k(η−d)} − 1)) the first trough is the same, 0.51 (measured), as the
/// pressure adjusts within D/c_s = 30 ms anyway. Nor is it the lattice's rearrangement: the
/// same wave started by Airy's velocity field instead, on fresh water or on water relaxed for
/// 20 frames alike, peaks at 4.66 px a quarter period on where Lamb leaves 5.5, then decays by
/// 0.83 and 0.77 per half period. Its cause is open; it bounds how well freshly laid water
/// carries the video's waves (src/correct/diagnostics.rs). At twice the resolution (R = 0.75 px,
/// 24 px wide) the first trough is 0.29 and the period 21.8 frames; free-slip walls left 0.62
/// in the wide tank but stirred still water to 5–6 px/s (with the present walls, 0.54 at 24 px
/// wide with the particle's own pressure on the walls, and still water's mean speed swung between
/// 1.2 and 4.8 px/s). Asserted: the period
/// within 10 % of Airy's, the first trough at least 0.35 of the start.
/// A standing wave of one wavelength across a tank of `nx` × `ny` columns, `depth` px deep and
/// `height` px high, released at rest under the default scene's water (its viscosity replaced by
/// `viscosity` if given) with a kernel support of `support` spacings and run for `frames`
/// frames: its amplitude (the cos(kx) component of the columns' level by volume) `samples` times
/// a frame, Airy's period in frames, and the water's depth by volume (a spacing more than `depth`, the top layer's height over the bed).
fn standing_wave(
    (nx, ny, depth, height): (usize, usize, f64, f64),
    support: f32,
    viscosity: Option<f32>,
    frames: usize,
    samples: usize,
) -> (Vec<f64>, f64, f64) {
    use vsph::recon::volume::{ColumnTop, Layering, fill};
    use vsph::scene::Scene;
    use vsph::sim::columns::ColumnLattice;
    use vsph::sim::compression::Compression;
    let s = 3.0f64;
    let scene = Scene::default();
    let mut water = vsph::stages::sph::water(&scene.sph);
    water.viscosity = viscosity.unwrap_or(water.viscosity);
    let g = scene.gravity_px();
    let length = nx as f64 * s;
    let k = std::f64::consts::TAU / length;
    let eos = Compression::new(g, f64::from(water.speed_of_sound), 7.0, s, 2.0);
    let tops: Vec<ColumnTop> = (0..nx * ny)
        .map(|c| {
            let x = s / 2.0 + s * (c % nx) as f64;
            ColumnTop { x, y: s / 2.0 + s * (c / nx) as f64, z: depth + height * (k * x).cos(), ..Default::default() }
        })
        .collect();
    let p = fill(&tops, nx, 0.0, s / 2.0, 0.0, Layering::Hydrostatic(eos));
    let domain = ([0.0, 0.0, -s as f32 / 2.0], [length as f32, (ny as f64 * s) as f32, 400.0]);
    let params = FluidParams::new(s as f32, support, water, [0.0, 0.0, -g as f32], domain, (2e5, 200.0));
    let mut fluid = Fluid::new(params, FluidState::new(p.position.clone(), p.velocity.clone()));
    let lattice = ColumnLattice::of(&p.position, s as f32).unwrap();
    let amplitude = |pos: &[[f32; 3]]| -> f64 {
        let level = lattice.level_of(pos, 0.0);
        let (mut projected, mut norm) = (0.0, 0.0);
        for (c, l) in level.iter().enumerate() {
            let w = (k * f64::from(lattice.axis(c)[0])).cos();
            projected += f64::from(l.expect("water on every column")) * w;
            norm += w * w;
        }
        projected / norm
    };
    // The water reaches from the floor, half a spacing under the lowest layer, to its level by
    // volume: a spacing deeper than the top layer's height `depth` (the top particle sits on
    // the surface it was laid for, and holds a spacing's column of water).
    let level = lattice.level_of(&fluid.state.position, 0.0);
    let water_depth =
        level.iter().map(|l| f64::from(l.expect("water on every column"))).sum::<f64>() / level.len() as f64 + s / 2.0;
    let airy = std::f64::consts::TAU / (g * k * (k * water_depth).tanh()).sqrt() * scene.video.fps;
    let steps = (1.0 / (scene.video.fps * scene.sph.dt) / samples as f64).round() as usize;
    let mut a = vec![amplitude(&fluid.state.position)];
    for _ in 0..frames * samples {
        for _ in 0..steps {
            fluid.step(scene.sph.dt as f32);
        }
        a.push(amplitude(&fluid.state.position));
    }
    (a, airy, water_depth)
}

/// The times of a signal's extremes (the vertices of the parabolas through each and its two
/// neighbours), in samples.
fn extremes(a: &[f64]) -> Vec<f64> {
    (1..a.len() - 1)
        .filter(|&i| (a[i] - a[i - 1]) * (a[i + 1] - a[i]) < 0.0)
        .map(|i| i as f64 + 0.5 * (a[i - 1] - a[i + 1]) / (a[i - 1] - 2.0 * a[i] + a[i + 1]))
        .collect()
}

/// The decay rate [1/s] of a standing wave sampled `samples` times a frame at the video's rate
/// with Airy's period `airy` frames: the log of its largest |amplitude| in each half period
/// after the release (windows of half a period centred on Airy's extremes) fitted by least
/// squares against the windows' centres.
fn decay_rate(a: &[f64], airy: f64, samples: usize, fps: f64) -> f64 {
    let half = airy * samples as f64 / 2.0;
    let points: Vec<(f64, f64)> = (1..)
        .map(|n| f64::from(n) * half)
        .take_while(|centre| centre + half / 2.0 < a.len() as f64)
        .map(|centre| {
            let window = &a[(centre - half / 2.0) as usize..(centre + half / 2.0) as usize];
            (centre / (samples as f64 * fps), window.iter().fold(0.0f64, |m, v| m.max(v.abs())).ln())
        })
        .collect();
    let n = points.len() as f64;
    let (mt, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let slope = points.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum::<f64>()
        / points.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
    -slope
}

/// Free waves are damped by the scheme itself, and the viscosity adds Lamb's decay on top
/// (Lamb 1932 §348: a standing wave's amplitude falls as e^(−2νk²t)). A standing wave of
/// λ = 54 px, 1.5 px high, over about 27 px of water (a tank 54 × 24 px), its largest amplitude
/// in each of ten half periods fitted over 3 s. Measured (2026-12-21): 0.60 /s with no
/// viscosity, as a viscosity of 22 px²/s would damp it by Lamb's rate (not the side walls: by
/// hand, fitting the extremes, 0.58 /s in a tank four times as wide against 0.65 in this one),
/// and 0.95 /s at ν = 20, the viscosity adding 0.35 /s where Lamb's rate is 0.54. Asserted: the scheme's own rate under 0.8 /s, so that a
/// change that damps more shows, and ν = 20 adding at least half of Lamb's rate.
#[test]
fn the_viscosity_adds_lambs_decay_to_the_schemes_own() {
    let fps = vsph::scene::Scene::default().video.fps;
    let k = std::f64::consts::TAU / 54.0;
    let rate = |nu: f32| {
        let (a, airy, _) = standing_wave((18, 8, 24.0, 1.5), 2.0, Some(nu), 80, 4);
        decay_rate(&a, airy, 4, fps)
    };
    let (own, viscous) = (rate(0.0), rate(20.0));
    let lamb = 2.0 * 20.0 * k * k;
    eprintln!("decay {own:.2} /s with no viscosity, {viscous:.2} /s at ν = 20 (Lamb's rate {lamb:.2} /s)");
    assert!(own < 0.8, "the scheme alone damps the wave at {own:.2} /s");
    assert!(viscous - own >= 0.5 * lamb, "ν = 20 adds {:.2} /s to {own:.2}; Lamb's rate is {lamb:.2}", viscous - own);
}

#[test]
fn a_standing_wave_keeps_airys_period() {
    let (a, airy, _) = standing_wave((40, 16, 60.0, 6.0), 2.0, None, 18, 1);
    eprintln!("amplitude by frame [px]: {:?}", a.iter().map(|v| (v * 100.0).round() / 100.0).collect::<Vec<_>>());
    // The first trough, at the vertex of the parabola through the lowest frame and its two
    // neighbours, is half a period after the release.
    let low = (1..a.len() - 1).min_by(|&i, &j| a[i].total_cmp(&a[j])).expect("frames");
    let offset = 0.5 * (a[low - 1] - a[low + 1]) / (a[low - 1] - 2.0 * a[low] + a[low + 1]);
    let period = 2.0 * (low as f64 + offset);
    let trough = a[low] / a[0];
    eprintln!("period {period:.1} frames (Airy {airy:.1}); first trough {trough:.2} of the start");
    assert!((period / airy - 1.0).abs() <= 0.1, "period {period} frames against Airy's {airy}");
    assert!(-trough >= 0.35, "the first trough is {trough} of the start");
}

/// Standing waves in shallow water run fast under the default kernel support of 2 spacings
/// (docs/limitations.md): in a tank 8 columns wide, λ = 78 px over 19.5 px of water by volume
/// (the top layer 16.5 px over the bed; kd 1.57) oscillates with a period of 0.89 of Airy's
/// (measured 2026-12-21: 16.4 frames against 18.45, the speed 1.12 × Airy's), the same wave
/// 63 px deep at 0.92–0.95 (16.3–16.8 against 17.67). Asserted: the deep wave within
/// 10 % of Airy's period, and the shallow one no further off than 0.82 of Airy's, so that a
/// change that makes waves faster or slower shows.
#[test]
fn shallow_standing_waves_run_fast_by_a_measured_margin() {
    for (depth, lowest) in [(60.0, 0.9), (16.5, 0.82)] {
        let samples = 4;
        let (a, airy, water) = standing_wave((26, 8, depth, 1.5), 2.0, None, 34, samples);
        let t = extremes(&a);
        let periods: Vec<f64> = t.windows(3).map(|w| (w[2] - w[0]) / samples as f64).collect();
        eprintln!("{water:.1} px deep: periods {periods:.2?} frames, Airy {airy:.2}");
        assert!(periods.len() >= 2, "{depth} px deep: extremes at {t:?}");
        for p in &periods {
            assert!(
                p / airy >= lowest && p / airy <= 1.1,
                "{depth} px deep: a period of {p:.2} frames against Airy's {airy:.2}"
            );
        }
    }
}

/// With a kernel support of 2.5 spacings (`sph.support_factor = 2.5`, 1.9 × the SPH stage's
/// time: docs/trade.md) standing waves keep Airy's period in shallow and deep water alike.
/// Measured (2026-12-21, tanks 8 columns wide, ν = 80 px²/s, 44 frames; depths by volume):
/// λ = 78 px 19.5 px deep 19.0–19.8 frames against 18.45 (2 spacings: 16.4), λ = 120 px 19.5 px
/// deep 25.1 against 24.96 (2 spacings: 21.5–22.3), λ = 78 px 63 px deep 19.0–19.2 against
/// 17.67, λ = 120 px 63 px deep 22.8 against 21.95; and the wave swings about flat (under 2
/// spacings +0.3–0.5 px of a 1.5 px start stays). Asserted: every period within 10 % of Airy's.
#[test]
fn slow_a_wider_kernel_keeps_airys_period_over_shallow_and_deep_water() {
    let samples = 4;
    for (nx, depth) in [(26, 16.5), (40, 16.5), (26, 60.0), (40, 60.0)] {
        let (a, airy, water) = standing_wave((nx, 8, depth, 1.5), 2.5, None, 44, samples);
        let t = extremes(&a);
        let periods: Vec<f64> = t.windows(3).map(|w| (w[2] - w[0]) / samples as f64).collect();
        eprintln!("λ = {} px, {water:.1} px deep: periods {periods:.2?} frames, Airy {airy:.2}", nx * 3);
        assert!(!periods.is_empty(), "λ = {} px, {depth} px deep: extremes at {t:?}", nx * 3);
        for p in &periods {
            assert!(
                (p / airy - 1.0).abs() <= 0.1,
                "λ = {} px, {depth} px deep: {p:.2} frames against Airy's {airy:.2}",
                nx * 3
            );
        }
    }
}

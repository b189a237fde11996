//! Shape from shading against synthetic ground truth (paper §4.1): Tsai–Shah on the survey's
//! sphere under the paper's frontal light, the global method on gentle travelling waves under
//! oblique lights, and the extremes of input and light.

use vsph::recon::remap::pearson;
use vsph::recon::sfs::{Method, SfsParams, height_field, photometric_error, tsai_shah};
use vsph::shading::{LightGradient, reflectance};
use vsph::synth::waves::{WaveField, WaveMix};
use vsph::synth::{DEFAULT_GRAVITY_PX, Preset, SynthSpec};

fn params(method: Method, light: LightGradient) -> SfsParams {
    let mut p = vsph::stages::recon::sfs_params(&crate::common::lit_default_sfs()).expect("a light is given");
    p.method = method;
    p.light = light;
    p
}

/// Mean |a·x + b − y| after the least-squares fit of a and b.
fn affine_fit_error(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let a = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    x.iter().zip(y).map(|(xi, yi)| (a * xi + my - a * mx - yi).abs()).sum::<f64>() / n
}

#[test]
fn tsai_shah_recovers_the_sphere_up_to_an_affine_map() {
    let spec = SynthSpec::preset(Preset::Sphere);
    let f = spec.render(0);
    let e = f.image.luma();
    let truth = &f.height.planes[0];
    // The exact surface under the same backward differences: the discretisation's own error.
    let truth_z: Vec<f64> = truth.iter().map(|&v| f64::from(v)).collect();
    let truth_photometric = photometric_error(&truth_z, &e, 128, 128, spec.light);
    // Where the error lies: the flat ground, the sphere's outer ring (radius > 46 px of 52,
    // where backward differences straddle the silhouette's jump) and its core.
    let regions = |z: &[f64]| -> [f64; 3] {
        let (mut sum, mut count) = ([0.0; 3], [0usize; 3]);
        for r in 0..128usize {
            for c in 0..128usize {
                let i = r * 128 + c;
                let p = if c > 0 { z[i] - z[i - 1] } else { 0.0 };
                let q = if r > 0 { z[i] - z[i - 128] } else { 0.0 };
                let rho = ((c as f64 - 63.5).powi(2) + (r as f64 - 63.5).powi(2)).sqrt();
                let k = if truth[i] <= 0.0 {
                    0
                } else if rho > 46.0 {
                    1
                } else {
                    2
                };
                sum[k] += (reflectance(p, q, spec.light) - f64::from(e[i])).abs();
                count[k] += 1;
            }
        }
        [0, 1, 2].map(|k| sum[k] / count[k].max(1) as f64)
    };
    let [ground, ring, core] = regions(&truth_z);
    eprintln!(
        "true surface, backward differences: photometric mean |R - E| {truth_photometric:.4} \
         (ground {ground:.4}, outer ring {ring:.4}, core {core:.4})"
    );
    assert!(truth_photometric > 0.01 && truth_photometric < 0.02, "{truth_photometric}");
    // The exact surface misses the bound only at the silhouette: its core is within it.
    assert!(core < 0.01 && ring > 0.01 && ground > 0.01, "{ground} {ring} {core}");
    for sweeps in [1, 2, 5] {
        let mut p = params(Method::TsaiShah, spec.light);
        p.iterations = sweeps;
        let z = tsai_shah(&e, 128, 128, &p);
        let inside: Vec<usize> = (0..z.len()).filter(|&i| truth[i] > 0.0).collect();
        let xs: Vec<f64> = inside.iter().map(|&i| z[i]).collect();
        let ys: Vec<f64> = inside.iter().map(|&i| f64::from(truth[i])).collect();
        let dz = affine_fit_error(&xs, &ys);
        let photometric = photometric_error(&z, &e, 128, 128, p.light);
        let [ground, ring, core] = regions(&z);
        eprintln!(
            "tsai-shah, {sweeps} sweeps: affine-fit mean |dZ| {dz:.3} px, photometric mean |R - E| {photometric:.4} \
             (ground {ground:.4}, outer ring {ring:.4}, core {core:.4})"
        );
        assert!(dz <= 1.0, "{sweeps} sweeps: mean |dZ| = {dz}");
        assert!(photometric < 3.0 * truth_photometric, "{sweeps} sweeps: photometric error {photometric}");
    }
}

/// Pearson r of recovered and true heights for frames of `waves` under (slant, tilt).
fn correlation(waves: WaveField, slant: f64, tilt: f64, method: Method) -> f64 {
    let mut spec = SynthSpec::preset(Preset::Waves);
    spec.light = LightGradient::from_angles(slant.to_radians(), tilt.to_radians());
    spec.waves = waves;
    let f = spec.render(7);
    let (h, _) = height_field(&f.image.luma(), None, 176, 144, &params(method, spec.light));
    let h: Vec<f64> = h.iter().map(|&v| f64::from(v)).collect();
    let truth: Vec<f64> = f.height.planes[0].iter().map(|&v| f64::from(v)).collect();
    pearson(&h, &truth)
}

#[test]
fn global_sfs_recovers_gentle_waves_under_oblique_light() {
    for (seed, slant, tilt) in [(1u64, 30.0, 0.0), (2, 45.0, 15.0), (3, 60.0, 40.0), (4, 50.0, -20.0)] {
        // Waves of 1–3 px over 40–200 px within ±30° of the light's tilt.
        let mix = WaveMix {
            count: 5,
            amplitude: (1.0, 3.0),
            wavelength: (40.0, 200.0),
            direction: f64::to_radians(tilt),
            spread: 30f64.to_radians(),
        };
        let waves = WaveField::seeded(seed, &mix, 60.0, DEFAULT_GRAVITY_PX);
        let r = correlation(waves.clone(), slant, tilt, Method::Global);
        let r_ts = correlation(waves, slant, tilt, Method::TsaiShah);
        eprintln!("slant {slant}, tilt {tilt}: global r = {r:.3}, tsai-shah r = {r_ts:.3}");
        assert!(r >= 0.85, "global r = {r}");
    }
    // Any direction: a component running across the light leaves little trace in the shading.
    let mix = WaveMix {
        count: 5,
        amplitude: (1.0, 3.0),
        wavelength: (40.0, 200.0),
        direction: 0.0,
        spread: std::f64::consts::PI,
    };
    let waves = WaveField::seeded(9, &mix, 60.0, DEFAULT_GRAVITY_PX);
    let (r, r_ts) =
        (correlation(waves.clone(), 45.0, 0.0, Method::Global), correlation(waves, 45.0, 0.0, Method::TsaiShah));
    eprintln!("random directions, slant 45: global r = {r:.3}, tsai-shah r = {r_ts:.3}");
    assert!(r > 0.3, "global r = {r} on mixed directions");
}

#[test]
fn extreme_inputs_and_lights_give_finite_heights() {
    let lights = [
        LightGradient { ps: 0.01, qs: 0.01 },
        LightGradient::from_angles(0.0, 0.0),
        LightGradient::from_angles(89f64.to_radians(), 0.3),
        LightGradient { ps: 1e6, qs: -1e6 },
    ];
    for (w, h) in [(1usize, 1usize), (2, 2), (7, 5)] {
        for fill in [0.0f32, 1.0, 0.5] {
            let e = vec![fill; w * h];
            for light in lights {
                for method in [Method::TsaiShah, Method::Global] {
                    let (hf, err) = height_field(&e, None, w, h, &params(method, light));
                    assert!(
                        hf.iter().all(|v| v.is_finite()) && err.is_finite(),
                        "{w}x{h} E={fill} {light:?} {method:?}"
                    );
                }
            }
        }
    }
    // Grazing light over a scene whose every facet faces away: R = 0 everywhere.
    let spec = SynthSpec::preset(Preset::Vase);
    let e = spec.render(0).image.luma();
    for method in [Method::TsaiShah, Method::Global] {
        let (hf, _) = height_field(&e, None, 128, 128, &params(method, LightGradient { ps: -1e9, qs: 0.0 }));
        assert!(hf.iter().all(|v| v.is_finite()));
    }
}

/// A 2-D DFT of `v` (`w`×`h`, row-major) as separable 1-D DFTs, `sign` −1 forward, +1 inverse
/// (unnormalised).
fn dft2(v: &[(f64, f64)], w: usize, h: usize, sign: f64) -> Vec<(f64, f64)> {
    let line = |input: &[(f64, f64)], n: usize| -> Vec<(f64, f64)> {
        (0..n)
            .map(|k| {
                input.iter().enumerate().fold((0.0, 0.0), |(re, im), (j, &(a, b))| {
                    let t = sign * std::f64::consts::TAU * (k * j) as f64 / n as f64;
                    let (s, c) = t.sin_cos();
                    (re + a * c - b * s, im + a * s + b * c)
                })
            })
            .collect()
    };
    let rows: Vec<(f64, f64)> = (0..h).flat_map(|r| line(&v[r * w..(r + 1) * w], w)).collect();
    let mut out = vec![(0.0, 0.0); w * h];
    for c in 0..w {
        let col: Vec<(f64, f64)> = (0..h).map(|r| rows[r * w + c]).collect();
        for (r, x) in line(&col, h).into_iter().enumerate() {
            out[r * w + c] = x;
        }
    }
    out
}

/// The yardstick of the global method on waves in all directions: on a periodic frame (waves of
/// whole cycles per frame) the linearised eq. 1 is diagonal in frequency, E − E₀ = H(k)·ẑ(k)
/// with H = i(P_s sin k_x + Q_s sin k_y)/N for the central differences, so its least-squares
/// solution with the method's own λ|∇z|² (Tikhonov, H*/(|H|² + λ|G|²), |G|² the Laplacian's
/// symbol) is computed exactly. Measured: the global method r = 0.823 against that optimum's
/// 0.973 (slant 45°, 8 waves of slope 0.15, 96×80). The gap is the frame's borders, not the
/// solver: the same linearised problem solved on the frame alone to convergence (no pyramid,
/// zero-flux borders, CG to 1e-8) gave 0.793, below the method's 0.822 (its Gauss–Newton steps
/// on the full eq. 1 gain), and the CG tolerance does not matter (1e-9 and 20,000 iterations:
/// 0.822); the periodic solution knows the wrap-around, which no frame of real water has, and
/// the slow modes across the light (those only λ|∇z|² decides) are held by the borders over
/// the whole frame (0.819–0.845 over the interior 8–24 px in; measured). Run with `--nocapture`.
#[test]
fn the_global_method_against_its_own_least_squares_optimum_on_waves_in_all_directions() {
    let (w, h) = (96usize, 80usize);
    let mut rng = vsph::synth::Rng::new(17);
    let waves: Vec<vsph::synth::waves::Wave> = (0..8)
        .map(|_| {
            let (m, n) = (rng.uniform(-5.0, 5.0).round(), rng.uniform(-4.0, 4.0).round());
            let (m, n) = if m == 0.0 && n == 0.0 { (1.0, 1.0) } else { (m, n) };
            let (kx, ky) = (std::f64::consts::TAU * m / w as f64, std::f64::consts::TAU * n / h as f64);
            let k = (kx * kx + ky * ky).sqrt();
            vsph::synth::waves::Wave {
                amplitude: 0.15 / k,
                wavelength: std::f64::consts::TAU / k,
                direction: ky.atan2(kx),
                phase: rng.uniform(0.0, std::f64::consts::TAU),
            }
        })
        .collect();
    let mut spec = SynthSpec::preset(Preset::Waves);
    (spec.width, spec.height) = (w as u32, h as u32);
    spec.waves = WaveField { waves, depth: 60.0, gravity: DEFAULT_GRAVITY_PX, gerstner: false };
    spec.light = LightGradient::from_angles(45f64.to_radians(), 20f64.to_radians());
    let frame = spec.render(0);
    let e = frame.image.luma();
    let truth: Vec<f64> = frame.height.planes[0].iter().map(|&v| f64::from(v)).collect();
    let p = params(Method::Global, spec.light);
    let (z, _) = height_field(&e, None, w, h, &p);
    let r_global = pearson(&z.iter().map(|&v| f64::from(v)).collect::<Vec<_>>(), &truth);
    // The frequency-domain solutions.
    let mean = e.iter().map(|&v| f64::from(v)).sum::<f64>() / (w * h) as f64;
    let e_hat = dft2(&e.iter().map(|&v| (f64::from(v) - mean, 0.0)).collect::<Vec<_>>(), w, h, -1.0);
    let norm = spec.light.norm();
    let solve = |gain: &dyn Fn(f64, f64) -> f64| -> f64 {
        let z_hat: Vec<(f64, f64)> = (0..w * h)
            .map(|i| {
                let (kx, ky) = (
                    std::f64::consts::TAU * (i % w) as f64 / w as f64,
                    std::f64::consts::TAU * (i / w) as f64 / h as f64,
                );
                let hk = (spec.light.ps * kx.sin() + spec.light.qs * ky.sin()) / norm; // H = i·hk
                let g = gain(hk, 4.0 * ((kx / 2.0).sin().powi(2) + (ky / 2.0).sin().powi(2)));
                // ẑ = conj(H)·g·Ê = −i·hk·g·Ê
                let (a, b) = e_hat[i];
                (hk * g * b, -hk * g * a)
            })
            .collect();
        let z: Vec<f64> = dft2(&z_hat, w, h, 1.0).into_iter().map(|c| c.0).collect();
        pearson(&z, &truth)
    };
    let r_tikhonov = solve(&|hk, g2| 1.0 / (hk * hk + p.lambda * g2).max(1e-300));
    eprintln!(
        "waves in all directions, slant 45: global r = {r_global:.3}, its least-squares optimum (λ = {}) r = {r_tikhonov:.3}",
        p.lambda
    );
    assert!(r_tikhonov > 0.95, "the optimum recovers the waves: {r_tikhonov}");
    assert!(r_global > 0.78 && r_global < r_tikhonov, "the global method {r_global} against its optimum {r_tikhonov}");
}

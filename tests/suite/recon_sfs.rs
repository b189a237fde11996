//! Shape from shading against synthetic ground truth (paper §4.1): Tsai–Shah on the survey's
//! sphere under the paper's frontal light, the global method on gentle travelling waves under
//! oblique lights, and the extremes of input and light.

use vsph::recon::remap::pearson;
use vsph::recon::sfs::{Method, SfsParams, height_field, photometric_error, tsai_shah};
use vsph::scene::Scene;
use vsph::shading::{LightGradient, reflectance};
use vsph::synth::waves::{WaveField, WaveMix};
use vsph::synth::{DEFAULT_GRAVITY_PX, Preset, SynthSpec};

fn params(method: Method, light: LightGradient) -> SfsParams {
    let mut p = vsph::stages::recon::sfs_params(&Scene::default().sfs).expect("the default light is given");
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
    let (h, _) = height_field(&f.image.luma(), 176, 144, &params(method, spec.light));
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
                    let (hf, err) = height_field(&e, w, h, &params(method, light));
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
        let (hf, _) = height_field(&e, 128, 128, &params(method, LightGradient { ps: -1e9, qs: 0.0 }));
        assert!(hf.iter().all(|v| v.is_finite()));
    }
}

//! What one frame of filmed water holds of its heights, read with everything known: the
//! renderer's own reflectance (the camera's view, the sky, Fresnel, the exposure and the sensor's
//! curve of src/synth/water.rs), its foam left out, the amplitude given by the truth. A nonlinear
//! shape from shading on that model — the frame's three channels against the model's, a small
//! penalty on the heights' Laplacian, Gauss–Newton (Levenberg-damped, the normal equations by
//! conjugate gradients) — is run from the default's heights (the view given) and from the truth.
//!
//! On the views across the waves the two runs end at heights that explain the frame equally well
//! (the same energy, both below the sensor's noise) and lie far apart: the frame does not hold
//! the slope across the view, so no reading of it, linear or not, can be held to a correlation
//! the frame does not decide (docs/water.md, "What is not reached").

use vsph::recon::light::estimate_viewed;
use vsph::recon::remap::pearson;
use vsph::recon::sfs::{SfsParams, height_field};
use vsph::recon::unexplained;
use vsph::synth::suite::{SuiteClip, realistic};
use vsph::synth::water::{Glitter, WaterLook, expose};

const SIZE: (usize, usize) = (96, 72);
/// The penalty on the heights' Laplacian, in grey levels² per px⁻²: the one of 1, 3, 10, 100 and
/// 1000 whose run from the default correlated best with the truth (overcast, 2026-12-21).
const SMOOTHNESS: f64 = 10.0;
const ROUNDS: usize = 30;

/// Central differences (one-sided at the edges) along x (`axis` 1) or y (`axis` W).
fn derivative(z: &[f64], i: usize, axis: usize, len: usize, at: usize) -> f64 {
    if at == 0 {
        z[i + axis] - z[i]
    } else if at + 1 == len {
        z[i] - z[i - axis]
    } else {
        0.5 * (z[i + axis] - z[i - axis])
    }
}

/// The slopes (p, q) of `z` at every pixel.
fn slopes(z: &[f64]) -> Vec<(f64, f64)> {
    let (w, h) = SIZE;
    (0..w * h).map(|i| (derivative(z, i, 1, w, i % w), derivative(z, i, w, h, i / w))).collect()
}

/// The adjoint of [`slopes`]: Σ_i gp_i ∂p_i/∂z + gq_i ∂q_i/∂z.
fn slopes_adjoint(g: &[(f64, f64)]) -> Vec<f64> {
    let (w, h) = SIZE;
    let mut out = vec![0.0; w * h];
    let mut spread = |i: usize, axis: usize, len: usize, at: usize, v: f64| {
        if at == 0 {
            out[i + axis] += v;
            out[i] -= v;
        } else if at + 1 == len {
            out[i] += v;
            out[i - axis] -= v;
        } else {
            out[i + axis] += 0.5 * v;
            out[i - axis] -= 0.5 * v;
        }
    };
    for (i, &(gp, gq)) in g.iter().enumerate() {
        spread(i, 1, w, i % w, gp);
        spread(i, w, h, i / w, gq);
    }
    out
}

/// The 5-point Laplacian with mirrored edges (symmetric, so LᵀL = L L).
fn laplacian(z: &[f64]) -> Vec<f64> {
    let (w, h) = SIZE;
    (0..w * h)
        .map(|i| {
            let (r, c) = (i / w, i % w);
            let mut s = 0.0;
            for (ok, j) in
                [(c > 0, i.wrapping_sub(1)), (c + 1 < w, i + 1), (r > 0, i.wrapping_sub(w)), (r + 1 < h, i + w)]
            {
                if ok {
                    s += z[j] - z[i];
                }
            }
            s
        })
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The frame as the renderer's model sees it.
struct Oracle<'a> {
    look: WaterLook,
    exposure: f64,
    rgb: &'a [u8],
    kept: &'a [bool],
}

impl Oracle<'_> {
    fn grey(&self, p: f64, q: f64) -> [f64; 3] {
        expose(self.look.facet(p, q), self.exposure)
    }

    /// The data term per kept pixel and channel [grey levels²], and the whole energy.
    fn energy(&self, z: &[f64]) -> (f64, f64) {
        let mut data = 0.0;
        for (i, (p, q)) in slopes(z).into_iter().enumerate().filter(|(i, _)| self.kept[*i]) {
            let g = self.grey(p, q);
            data += (0..3).map(|c| (g[c] - f64::from(self.rgb[3 * i + c])).powi(2)).sum::<f64>();
        }
        let n = self.kept.iter().filter(|k| **k).count() as f64;
        let l = laplacian(z);
        (data / (3.0 * n), data + SMOOTHNESS * dot(&l, &l))
    }

    /// Levenberg-damped Gauss–Newton rounds on the energy from `z`.
    fn solve(&self, mut z: Vec<f64>) -> Vec<f64> {
        let mut damping = 100.0;
        let mut energy = self.energy(&z).1;
        for _ in 0..ROUNDS {
            // The residuals and their derivatives by the slopes, per kept pixel and channel.
            let step = 1e-4;
            let mut jac = vec![[[0.0; 3]; 2]; z.len()];
            let mut res = vec![[0.0; 3]; z.len()];
            for (i, (p, q)) in slopes(&z).into_iter().enumerate().filter(|(i, _)| self.kept[*i]) {
                let (g, gp, gq) = (self.grey(p, q), self.grey(p + step, q), self.grey(p, q + step));
                for c in 0..3 {
                    jac[i][0][c] = (gp[c] - g[c]) / step;
                    jac[i][1][c] = (gq[c] - g[c]) / step;
                    res[i][c] = g[c] - f64::from(self.rgb[3 * i + c]);
                }
            }
            let normal = |x: &[f64]| -> Vec<f64> {
                let g: Vec<(f64, f64)> = slopes(x)
                    .into_iter()
                    .zip(&jac)
                    .map(|((p, q), j)| {
                        j[0].iter().zip(&j[1]).fold((0.0, 0.0), |(a, b), (jp, jq)| {
                            let v = jp * p + jq * q;
                            (a + jp * v, b + jq * v)
                        })
                    })
                    .collect();
                let ll = laplacian(&laplacian(x));
                slopes_adjoint(&g).iter().zip(&ll).zip(x).map(|((a, l), x)| a + SMOOTHNESS * l + damping * x).collect()
            };
            let g: Vec<(f64, f64)> = jac
                .iter()
                .zip(&res)
                .map(|(j, r)| ((0..3).map(|c| j[0][c] * r[c]).sum(), (0..3).map(|c| j[1][c] * r[c]).sum()))
                .collect();
            let ll = laplacian(&laplacian(&z));
            let rhs: Vec<f64> = slopes_adjoint(&g).iter().zip(&ll).map(|(a, l)| -(a + SMOOTHNESS * l)).collect();
            let delta = conjugate_gradients(normal, &rhs);
            let trial: Vec<f64> = z.iter().zip(&delta).map(|(a, b)| a + b).collect();
            let e = self.energy(&trial).1;
            if e < energy {
                (z, energy, damping) = (trial, e, (damping * 0.3).max(1e-3));
            } else {
                damping *= 10.0;
            }
        }
        z
    }
}

/// Solves A x = b for the symmetric positive definite `a` (to 10⁻⁴ of |b|).
fn conjugate_gradients(a: impl Fn(&[f64]) -> Vec<f64>, b: &[f64]) -> Vec<f64> {
    let mut x = vec![0.0; b.len()];
    let (mut r, mut d) = (b.to_vec(), b.to_vec());
    let (mut rr, r0) = (dot(b, b), dot(b, b));
    for _ in 0..300 {
        if rr <= 1e-8 * r0 {
            break;
        }
        let ad = a(&d);
        let alpha = rr / dot(&d, &ad);
        x.iter_mut().zip(&d).for_each(|(x, d)| *x += alpha * d);
        r.iter_mut().zip(&ad).for_each(|(r, a)| *r -= alpha * a);
        let next = dot(&r, &r);
        d.iter_mut().zip(&r).for_each(|(d, r)| *d = r + next / rr * *d);
        rr = next;
    }
    x
}

/// One clip: the default's r (the view given), and after the oracle's solve from it and from
/// the truth, the r and the data term of each.
fn read_with_the_oracle(clip: &SuiteClip) -> [f64; 5] {
    let (w, h) = SIZE;
    let frames: Vec<_> = (0..3).map(|k| clip.spec.render(k)).collect();
    let scene = vsph::scene::Scene::default();
    let mask = vsph::stages::recon::mask_params(&scene.sfs);
    let lumas: Vec<Vec<f32>> = frames.iter().map(|f| f.image.luma()).collect();
    let masks: Vec<Vec<bool>> = frames.iter().zip(&lumas).map(|(f, l)| unexplained::mask(&f.image, l, &mask)).collect();
    let lit = vsph::stages::recon::sfs_params(&crate::common::lit_default_sfs()).expect("a light is given");
    let view = vsph::synth::camera_view(&clip.spec);
    let light = estimate_viewed(&lumas, &masks, w, h, &lit, view).expect("a light").gradient();
    let (z, _) = height_field(&lumas[0], Some(&masks[0]), w, h, &SfsParams { light, ..lit });
    let truth: Vec<f64> = frames[0].height.planes[0].iter().map(|&v| f64::from(v)).collect();
    // The amplitude from the truth: the default's heights scaled to their best fit.
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let z: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
    let (mz, mt) = (mean(&z), mean(&truth));
    let scale = z.iter().zip(&truth).map(|(a, b)| (a - mz) * (b - mt)).sum::<f64>()
        / z.iter().map(|a| (a - mz).powi(2)).sum::<f64>();
    let start: Vec<f64> = z.iter().map(|a| (a - mz) * scale).collect();
    // Foam left out where the truth is steep enough for it (it starts at 1.8 RMS slopes).
    let rms = clip.spec.waves.slope_rms();
    let kept: Vec<bool> = (0..w * h)
        .map(|i| {
            let s = clip.spec.waves.sample((i % w) as f64, (i / w) as f64, 0.0);
            !masks[0][i] && s.p.hypot(s.q) < 1.7 * rms
        })
        .collect();
    let look = WaterLook { foam: false, ..clip.spec.look.expect("filmed water") };
    let oracle = Oracle { look, exposure: look.exposure(rms), rgb: &frames[0].image.data, kept: &kept };
    let (from_default, from_truth) = (oracle.solve(start.clone()), oracle.solve(truth.clone()));
    [
        pearson(&start, &truth),
        pearson(&from_default, &truth),
        oracle.energy(&from_default).0,
        pearson(&from_truth, &truth),
        oracle.energy(&from_truth).0,
    ]
}

/// On the overcast views across the waves (55° and 75° from the vertical, 90° and 270° from the
/// wind), the oracle's solve from the truth stays at the truth (the model is the renderer's),
/// and from the default's heights it ends elsewhere with the same data term: two heights
/// explain the frame equally and differ. Measured (96×72, 2026-12-21): from the default r 0.59,
/// 0.73, 0.88, 0.86 (mean 0.77; over all twelve overcast clips 0.83), from the truth 0.90,
/// 0.98, 1.00, 1.00, data terms 1.60 / 1.60, 1.62 / 1.61, 1.58 / 1.57, 1.62 / 1.58 grey levels²
/// per channel (the sensor's noise is 2.25).
#[test]
fn slow_a_frame_does_not_hold_the_slope_across_the_view() {
    let suite = realistic(SIZE.0 as u32, SIZE.1 as u32, 3);
    let across: Vec<&SuiteClip> = suite
        .iter()
        .filter(|c| {
            c.glitter == Glitter::None
                && !c.name.contains("tilt35")
                && (c.name.contains("-az90-") || c.name.contains("-az270-"))
        })
        .collect();
    assert_eq!(across.len(), 4);
    let (mut gap, mut from_truth) = (0.0, 0.0);
    for clip in &across {
        let [start, r_default, e_default, r_truth, e_truth] = read_with_the_oracle(clip);
        eprintln!(
            "{:34} default {start:.3} -> oracle {r_default:.3} (data {e_default:.2}) | from the truth {r_truth:.3} (data {e_truth:.2})",
            clip.name
        );
        assert!(e_default < 2.25 && e_truth < 2.25, "{}: both explain the frame to its noise", clip.name);
        assert!((e_default - e_truth).abs() < 0.06 * e_truth, "{}: data terms {e_default} and {e_truth}", clip.name);
        (gap, from_truth) = (gap + r_truth - r_default, from_truth + r_truth);
    }
    let n = across.len() as f64;
    assert!(from_truth / n > 0.95, "the truth is not a minimum of the renderer's model: r {}", from_truth / n);
    assert!(gap / n > 0.1, "the frame decides the heights: mean gap in r {}", gap / n);
}

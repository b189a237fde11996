//! The reconstruction on filmed water (src/synth/suite.rs: Fresnel reflection of a sky, sun
//! glitter, foam, oblique views of a wind sea with Gerstner crests): the default scene's
//! heights against the truth, signed (crests up), per sky, with and without the camera's view
//! given (`sfs.view_azimuth_deg`), beside the paper's Tsai–Shah with the light it estimates
//! (the tensor's axis, no mask); and what any linear reading of a frame's shading can recover
//! of the overcast clips (the ceiling). Run with `--nocapture` for the tables.

use vsph::recon::light::estimate_viewed;
use vsph::recon::remap::pearson;
use vsph::recon::sfs::{Method, SfsParams, height_field};
use vsph::recon::unexplained::{self, MaskParams};
use vsph::synth::suite::{SuiteClip, glitter_name, realistic};
use vsph::synth::water::Glitter;

const SIZE: (u32, u32) = (96, 72);
/// Frames read for the light (`record` reads 8; fewer keep the test small).
const LIGHT_FRAMES: u32 = 3;

/// One clip's signed height correlation with the truth on its frame 0 under `p` and `mask`,
/// with the light estimated from the clip's first frames (given the camera's view if `viewed`).
fn measure(clip: &SuiteClip, p: &SfsParams, mask: &MaskParams, viewed: bool) -> f64 {
    let frames: Vec<_> = (0..LIGHT_FRAMES).map(|k| clip.spec.render(k)).collect();
    let lumas: Vec<Vec<f32>> = frames.iter().map(|f| f.image.luma()).collect();
    let masks: Vec<Vec<bool>> = frames.iter().zip(&lumas).map(|(f, l)| unexplained::mask(&f.image, l, mask)).collect();
    let (w, h) = (SIZE.0 as usize, SIZE.1 as usize);
    let view = viewed.then(|| vsph::synth::camera_view(&clip.spec).expect("filmed water"));
    // As `record` does, the paper's light where the frames give none.
    let light = estimate_viewed(&lumas, &masks, w, h, p, view)
        .map_or(vsph::shading::LightGradient { ps: 0.01, qs: 0.01 }, |l| l.gradient());
    let p = SfsParams { light, ..p.clone() };
    let (z, _) = height_field(&lumas[0], Some(&masks[0]), w, h, &p);
    let z: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
    let truth: Vec<f64> = frames[0].height.planes[0].iter().map(|&v| f64::from(v)).collect();
    pearson(&z, &truth)
}

/// One clip's figures: its sky, the default's r, the default's r given the view, Tsai–Shah's r.
struct Row {
    glitter: Glitter,
    default: f64,
    viewed: f64,
    paper: f64,
}

/// Of the clips recovered to |r| ≥ 0.5 by `pick`, how many, and the share with the crests up.
fn half_turns(rows: &[Row], pick: fn(&Row) -> f64) -> (usize, f64) {
    let recovered: Vec<f64> = rows.iter().map(pick).filter(|r| r.abs() >= 0.5).collect();
    let right = recovered.iter().filter(|&&r| r > 0.0).count() as f64 / recovered.len().max(1) as f64;
    (recovered.len(), right)
}

/// The default (the global method, the mask, the half turn by crest sharpness) recovers the
/// filmed waves with the crests up where the view sees them; the camera's view given recovers
/// the views across the waves too; the paper's Tsai–Shah (the light estimated for it, no mask:
/// the previous default) recovers nothing. Measured on this suite (96×72, 2026-12-21), mean
/// signed r default / with the view / Tsai–Shah: overcast 0.580 / 0.742 / 0.055, moderate
/// glitter 0.376 / 0.419 / 0.094, strong glitter −0.021 / 0.082 / 0.001; the half turn right
/// on 15 of 15 and 18 of 18 clips recovered to |r| ≥ 0.5.
#[test]
fn slow_the_default_recovers_filmed_waves_crests_up() {
    let suite = realistic(SIZE.0, SIZE.1, LIGHT_FRAMES);
    let scene = vsph::scene::Scene::default();
    let default = vsph::stages::recon::sfs_params(&crate::common::lit_default_sfs()).expect("a light is given");
    let mask = vsph::stages::recon::mask_params(&scene.sfs);
    let paper = SfsParams { method: Method::TsaiShah, ..default.clone() };
    let no_mask = MaskParams { enabled: false, ..mask };
    assert_eq!(default.method, Method::Global, "the default scene's method");
    assert_eq!(scene.sfs.view_azimuth_deg, None, "the default scene knows no camera");
    let mut rows: Vec<Row> = Vec::new();
    eprintln!("clip                               | r default  viewed  tsai-shah");
    for clip in &suite {
        let row = Row {
            glitter: clip.glitter,
            default: measure(clip, &default, &mask, false),
            viewed: measure(clip, &default, &mask, true),
            paper: measure(clip, &paper, &no_mask, false),
        };
        eprintln!("{:34} | {:7.3} {:7.3} {:7.3}", clip.name, row.default, row.viewed, row.paper);
        rows.push(row);
    }
    let mean = |g: Glitter, pick: fn(&Row) -> f64| {
        let v: Vec<f64> = rows.iter().filter(|row| row.glitter == g).map(pick).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    for g in [Glitter::None, Glitter::Moderate, Glitter::Strong] {
        eprintln!(
            "{:9} mean r {:.3}  viewed {:.3}  tsai-shah {:.3}",
            glitter_name(g),
            mean(g, |r| r.default),
            mean(g, |r| r.viewed),
            mean(g, |r| r.paper)
        );
    }
    let (recovered, right) = half_turns(&rows, |r| r.default);
    let (recovered_viewed, right_viewed) = half_turns(&rows, |r| r.viewed);
    eprintln!("half turn right on {:.0} % of {recovered} recovered clips", 100.0 * right);
    eprintln!("with the view: on {:.0} % of {recovered_viewed}", 100.0 * right_viewed);
    let (overcast, moderate) = (mean(Glitter::None, |r| r.default), mean(Glitter::Moderate, |r| r.default));
    let (overcast_v, moderate_v) = (mean(Glitter::None, |r| r.viewed), mean(Glitter::Moderate, |r| r.viewed));
    let ts = mean(Glitter::None, |r| r.paper);
    assert!(overcast >= 0.53, "overcast: mean signed r {overcast}");
    assert!(moderate >= 0.33, "moderate glitter: mean signed r {moderate}");
    assert!(overcast_v >= 0.7, "overcast, the view given: mean signed r {overcast_v}");
    assert!(moderate_v >= 0.38, "moderate glitter, the view given: mean signed r {moderate_v}");
    assert!(ts.abs() < 0.2, "Tsai–Shah overcast: {ts}");
    assert!(recovered >= 12 && right >= 0.95, "{recovered} recovered, {right} right");
    assert!(recovered_viewed >= 16 && right_viewed >= 0.95, "{recovered_viewed} recovered, {right_viewed} right");
}

/// A discrete Fourier transform of a `w`×`h` complex field (row-major), by rows then columns,
/// with the twiddles of each length computed once; `inverse` without the 1/n.
fn dft2(v: &[(f64, f64)], w: usize, h: usize, inverse: bool) -> Vec<(f64, f64)> {
    let sign = if inverse { 1.0 } else { -1.0 };
    let twiddles = |n: usize| -> Vec<(f64, f64)> {
        (0..n).map(|k| std::f64::consts::TAU * k as f64 / n as f64).map(|a| (a.cos(), sign * a.sin())).collect()
    };
    let line = |x: &[(f64, f64)], t: &[(f64, f64)]| -> Vec<(f64, f64)> {
        let n = x.len();
        (0..n)
            .map(|k| {
                x.iter().enumerate().fold((0.0, 0.0), |acc, (j, a)| {
                    let (c, s) = t[(k * j) % n];
                    (acc.0 + a.0 * c - a.1 * s, acc.1 + a.0 * s + a.1 * c)
                })
            })
            .collect()
    };
    let (tw, th) = (twiddles(w), twiddles(h));
    let mut out: Vec<(f64, f64)> = v.chunks(w).flat_map(|row| line(row, &tw)).collect();
    for c in 0..w {
        let col: Vec<(f64, f64)> = (0..h).map(|r| out[r * w + c]).collect();
        for (r, x) in line(&col, &th).into_iter().enumerate() {
            out[r * w + c] = x;
        }
    }
    out
}

/// The linear ceiling of a clip: the best linear shift-invariant filter from a frame's grey
/// values (masked pixels at the median of the kept ones) to its heights, fitted with the truth
/// on frames 1..`frames` (its transfer function per frequency, pooled over the 3×3 neighbouring
/// frequencies), applied to frame 0: its r with frame 0's truth. No linear reading of one
/// frame's shading, an SFS linearised about the flat surface among them, does much better (the
/// filter is periodic, so a frame's edges cost it a little).
fn linear_ceiling(clip: &SuiteClip, mask: &MaskParams, frames: u32) -> f64 {
    let (w, h) = (SIZE.0 as usize, SIZE.1 as usize);
    let centred = |v: Vec<f64>| -> Vec<(f64, f64)> {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        v.into_iter().map(|x| (x - m, 0.0)).collect()
    };
    let mut spectra = Vec::new();
    for k in 0..frames {
        let f = clip.spec.render(k);
        let luma = f.image.luma();
        let m = unexplained::mask(&f.image, &luma, mask);
        let mut kept: Vec<f32> = luma.iter().zip(&m).filter(|(_, m)| !**m).map(|(v, _)| *v).collect();
        let median = if kept.is_empty() { 0.0 } else { unexplained::median(&mut kept) };
        let e: Vec<f64> = luma.iter().zip(&m).map(|(&v, &m)| f64::from(if m { median } else { v })).collect();
        let z: Vec<f64> = f.height.planes[0].iter().map(|&v| f64::from(v)).collect();
        spectra.push((dft2(&centred(e), w, h, false), dft2(&centred(z.clone()), w, h, false), z));
    }
    let transfer: Vec<(f64, f64)> = (0..w * h)
        .map(|i| {
            let (ky, kx) = ((i / w) as i64, (i % w) as i64);
            let (mut num, mut den) = ((0.0, 0.0), 1e-30);
            for (dy, dx) in (-1..=1).flat_map(|dy| (-1..=1).map(move |dx| (dy, dx))) {
                let j = (ky + dy).rem_euclid(h as i64) as usize * w + (kx + dx).rem_euclid(w as i64) as usize;
                for (e, z, _) in &spectra[1..] {
                    let (a, b) = (z[j], e[j]);
                    num = (num.0 + a.0 * b.0 + a.1 * b.1, num.1 + a.1 * b.0 - a.0 * b.1);
                    den += b.0 * b.0 + b.1 * b.1;
                }
            }
            (num.0 / den, num.1 / den)
        })
        .collect();
    let (e0, _, z0) = &spectra[0];
    let filtered: Vec<(f64, f64)> =
        e0.iter().zip(&transfer).map(|(e, t)| (e.0 * t.0 - e.1 * t.1, e.0 * t.1 + e.1 * t.0)).collect();
    let estimate: Vec<f64> = dft2(&filtered, w, h, true).iter().map(|c| c.0).collect();
    pearson(&estimate, z0)
}

/// Under an overcast sky the default with the camera's view given reaches what a linear
/// filter fitted with the truth reaches: the information a frame's shading holds linearly is
/// spent, and what it leaves (views across a narrow sea see little of its slope) is not the
/// solver's. Nor is it the sensor's: without noise the default gains next to nothing. Measured
/// (96×72, 8 frames, 2026-12-21): mean ceiling 0.754 (0.751 from 16 frames), the view given
/// 0.742, without noise 0.751; the ceiling is 0.47 on the 55° view across a narrow sea.
#[test]
fn slow_overcast_views_reach_the_linear_ceiling() {
    let scene = vsph::scene::Scene::default();
    let mask = vsph::stages::recon::mask_params(&scene.sfs);
    let default = vsph::stages::recon::sfs_params(&crate::common::lit_default_sfs()).expect("a light is given");
    let suite = realistic(SIZE.0, SIZE.1, 8);
    let overcast: Vec<&SuiteClip> = suite.iter().filter(|c| c.glitter == Glitter::None).collect();
    let (mut ceiling, mut viewed, mut noiseless) = (0.0, 0.0, 0.0);
    for clip in &overcast {
        let (c, v) = (linear_ceiling(clip, &mask, 8), measure(clip, &default, &mask, true));
        let quiet = SuiteClip { spec: vsph::synth::SynthSpec { noise: 0.0, ..clip.spec.clone() }, ..(*clip).clone() };
        let q = measure(&quiet, &default, &mask, true);
        eprintln!("{:34} ceiling {c:6.3}  the view given {v:6.3}  without noise {q:6.3}", clip.name);
        (ceiling, viewed, noiseless) = (ceiling + c, viewed + v, noiseless + q);
    }
    let n = overcast.len() as f64;
    let (ceiling, viewed, noiseless) = (ceiling / n, viewed / n, noiseless / n);
    eprintln!("overcast mean: ceiling {ceiling:.3}, the view given {viewed:.3}, without noise {noiseless:.3}");
    assert!(ceiling > 0.6 && ceiling < 0.85, "the linear ceiling {ceiling}");
    assert!(viewed >= ceiling - 0.05, "the view given {viewed} against the ceiling {ceiling}");
    assert!((noiseless - viewed).abs() < 0.03, "without noise {noiseless}, with {viewed}");
}

/// The built-in demo records filmed water (colour, not eq. 1's grey), and the demo's scene
/// recovers its waves crests up. Measured (176×144, frame 0, the light from 8 frames as `record`
/// reads it, 2026-12-21): r = 0.79, the heights' RMS 0.36 of the truth's (the amplitude the
/// eq. 1 slant gives filmed water, docs/water.md).
#[test]
fn the_demo_is_filmed_water_recovered_crests_up() {
    let spec = vsph::pipeline::demo_spec();
    let scene = vsph::pipeline::demo_scene();
    // As `record` does, the light from the first 8 frames.
    let frames: Vec<_> = (0..8).map(|k| spec.render(k)).collect();
    let rgb = &frames[0].image;
    let colour = rgb.data.chunks(3).filter(|px| px[2] as i32 - px[0] as i32 > 10).count();
    assert!(colour * 2 > rgb.data.len() / 3, "{colour} of {} pixels bluer than red", rgb.data.len() / 3);
    let (w, h) = (spec.width as usize, spec.height as usize);
    let lumas: Vec<Vec<f32>> = frames.iter().map(|f| f.image.luma()).collect();
    let mask = vsph::stages::recon::mask_params(&scene.sfs);
    let masks: Vec<Vec<bool>> = frames.iter().zip(&lumas).map(|(f, l)| unexplained::mask(&f.image, l, &mask)).collect();
    let lit = vsph::stages::recon::sfs_params(&crate::common::lit_default_sfs()).expect("a light is given");
    let light = estimate_viewed(&lumas, &masks, w, h, &lit, scene.sfs.view_azimuth_deg).expect("a light").gradient();
    let p = SfsParams { light, ..lit };
    let (z, _) = height_field(&lumas[0], Some(&masks[0]), w, h, &p);
    let z: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
    let truth: Vec<f64> = frames[0].height.planes[0].iter().map(|&v| f64::from(v)).collect();
    let r = pearson(&z, &truth);
    let spread = crate::common::rms(z.iter().copied())
        / crate::common::rms(truth.iter().map(|t| t - truth.iter().sum::<f64>() / truth.len() as f64));
    eprintln!("the demo: r {r:.3}, spread {spread:.3} of the truth's");
    assert!(r >= 0.75, "the demo's heights against the truth: r {r}");
}

//! The reconstruction on filmed water (src/synth/suite.rs: Fresnel reflection of a sky, sun
//! glitter, foam, oblique views of a wind sea with Gerstner crests): the default scene's
//! heights against the truth, signed (crests up), per sky, beside the paper's Tsai–Shah with
//! the light it estimates (the tensor's axis, no mask). Run with `--nocapture` for the table.

use vsph::recon::light::estimate;
use vsph::recon::remap::pearson;
use vsph::recon::sfs::{Method, SfsParams, height_field};
use vsph::recon::unexplained::{self, MaskParams};
use vsph::synth::suite::{SuiteClip, glitter_name, realistic};
use vsph::synth::water::Glitter;

const SIZE: (u32, u32) = (96, 72);
/// Frames read for the light (`record` reads 8; fewer keep the test small).
const LIGHT_FRAMES: u32 = 3;

/// One clip's signed height correlation with the truth on its frame 0 under `p` and `mask`,
/// with the light estimated from the clip's first frames.
fn measure(clip: &SuiteClip, p: &SfsParams, mask: &MaskParams) -> f64 {
    let frames: Vec<_> = (0..LIGHT_FRAMES).map(|k| clip.spec.render(k)).collect();
    let lumas: Vec<Vec<f32>> = frames.iter().map(|f| f.image.luma()).collect();
    let masks: Vec<Vec<bool>> = frames.iter().zip(&lumas).map(|(f, l)| unexplained::mask(&f.image, l, mask)).collect();
    let (w, h) = (SIZE.0 as usize, SIZE.1 as usize);
    // As `record` does, the paper's light where the frames give none.
    let light =
        estimate(&lumas, &masks, w, h, p).map_or(vsph::shading::LightGradient { ps: 0.01, qs: 0.01 }, |l| l.gradient());
    let p = SfsParams { light, ..p.clone() };
    let (z, _) = height_field(&lumas[0], Some(&masks[0]), w, h, &p);
    let z: Vec<f64> = z.iter().map(|&v| f64::from(v)).collect();
    let truth: Vec<f64> = frames[0].height.planes[0].iter().map(|&v| f64::from(v)).collect();
    pearson(&z, &truth)
}

/// The default (the global method, the mask, the half turn by crest sharpness) recovers the
/// filmed waves with the crests up where the view sees them, and the paper's Tsai–Shah (with
/// the light estimated for it, without the mask: the previous default) recovers nothing. Measured on this suite (96×72, 2026-12-20), mean
/// signed r default / Tsai–Shah: overcast 0.449 / 0.056, moderate glitter 0.305 / −0.009, strong
/// glitter −0.056 / −0.003; the half turn right on 13 of the 14 clips recovered to |r| ≥ 0.5.
/// Views across a narrow sea (azimuth 90° or 270° from the wind) see little of its slope and
/// give r near 0 whatever the light's axis the estimate takes; strong glitter is not recovered.
#[test]
fn the_default_recovers_filmed_waves_crests_up() {
    let suite = realistic(SIZE.0, SIZE.1, LIGHT_FRAMES);
    let scene = vsph::scene::Scene::default();
    let default = vsph::stages::recon::sfs_params(&crate::common::lit_default_sfs()).expect("a light is given");
    let mask = vsph::stages::recon::mask_params(&scene.sfs);
    let paper = SfsParams { method: Method::TsaiShah, ..default.clone() };
    let no_mask = MaskParams { enabled: false, ..mask };
    assert_eq!(default.method, Method::Global, "the default scene's method");
    let mut rows: Vec<(Glitter, f64, f64)> = Vec::new();
    eprintln!("clip                               | r default  r tsai-shah");
    for clip in &suite {
        let (r, r_ts) = (measure(clip, &default, &mask), measure(clip, &paper, &no_mask));
        eprintln!("{:34} | {r:7.3} {r_ts:7.3}", clip.name);
        rows.push((clip.glitter, r, r_ts));
    }
    let mean = |g: Glitter, pick: fn(&(Glitter, f64, f64)) -> f64| {
        let v: Vec<f64> = rows.iter().filter(|row| row.0 == g).map(pick).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    for g in [Glitter::None, Glitter::Moderate, Glitter::Strong] {
        eprintln!("{:9} mean r {:.3}  tsai-shah {:.3}", glitter_name(g), mean(g, |r| r.1), mean(g, |r| r.2));
    }
    let overcast = mean(Glitter::None, |r| r.1);
    let ts = mean(Glitter::None, |r| r.2);
    // Crests up: of the clips whose heights the default recovers (|r| ≥ 0.5), the share with
    // the right sign.
    let recovered: Vec<f64> = rows.iter().map(|r| r.1).filter(|r| r.abs() >= 0.5).collect();
    let right = recovered.iter().filter(|&&r| r > 0.0).count() as f64 / recovered.len().max(1) as f64;
    eprintln!("half turn right on {:.0} % of {} recovered clips", 100.0 * right, recovered.len());
    let moderate = mean(Glitter::Moderate, |r| r.1);
    assert!(overcast >= 0.4, "overcast: mean signed r {overcast}");
    assert!(ts.abs() < 0.2, "Tsai–Shah overcast: {ts}");
    assert!(moderate >= 0.25, "moderate glitter: mean signed r {moderate}");
    assert!(recovered.len() >= 10 && right >= 0.85, "{} recovered, {right} right", recovered.len());
}

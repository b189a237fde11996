//! The light from the frames (`sfs.light = "estimate"`): the illuminant's slant σ and tilt τ of
//! paper eq. 1 estimated from the clip itself, by image moments in the manner of Lee &
//! Rosenfeld (1985) and Zheng & Chellappa (1991), with their assumed distribution of surface
//! normals (a sphere's, uniform over the visible hemisphere) replaced by water's: small slopes,
//! of zero mean and no preferred direction.
//!
//! For such slopes eq. 1 expands to second order as
//!
//!   E = cos σ · (1 + l·∇z) / √(1 + |∇z|²) ≈ cos σ · (1 + l·∇z − |∇z|²/2),   l = tan σ (cos τ, sin τ),
//!
//! (albedo 1, as the SFS itself assumes), so over a frame
//!
//! - **slant**: the mean μ = cos σ (1 − ⟨|∇z|²⟩/2) and the variance V = sin²σ ⟨(∂_l̂ z)²⟩ =
//!   sin²σ ⟨|∇z|²⟩/2 (isotropy), hence μ = cos σ (1 − V/sin²σ), solved for σ. The right side
//!   rises from −∞ at σ = 0 to a maximum and falls to 0 at 90°: two roots, the steep-slope
//!   reading under a frontal light and the gentle-slope one under an oblique light; the gentle
//!   one is taken (water's slopes are small), and where μ lies above the maximum (the two
//!   readings merge: a nearly frontal light) the maximum's σ;
//! - **tilt**: ∇E = cos σ · H l (H the height's Hessian), whose covariance over isotropic waves
//!   has its principal axis along l (eigenvalues 3:1, the moments of k⁴cos⁴θ and k⁴cos²θsin²θ);
//!   so τ is the principal axis of the image-gradient structure tensor, up to a half turn.
//!   With the global method that axis and its seven turns by π/8 are each solved on the first
//!   frame and the one of least objective is kept ([`least_objective_axis`]): on filmed water
//!   the shading follows the slope along the camera's view, which the gradients' axis misses
//!   where the waves run across it. Where the camera's view is known (`sfs.view_azimuth_deg`,
//!   [`estimate_viewed`]) the axis is the view's, with the light behind the camera.
//!
//! The half turn is the convex–concave ambiguity: light τ + π on heights −z gives exactly the
//! same image (eq. 1 is unchanged under (l, z) → (−l, −z)), and the SFS's heights under it are
//! −z. It is broken by a prior: crests sharper than troughs (Stokes and Gerstner waves; the
//! heights of real seas are positively skewed, Longuet-Higgins 1963), read as the skewness of
//! the curvature −∇²z of the heights the run's own method solves (with its mask), taken over a
//! step of 0.15 of the heights' own wavelength ([`curvature_step`]): positive where the crests
//! are sharp. The heights' own skewness would be drawn at random on a frame of a few waves
//! (±0.3 on the synthetic seas); the curvature's reads every wave. On linear (Airy) waves, symmetric by construction, the choice is a guess, and the
//! estimate's `height_skewness` (the curvature's) says how strong the evidence was.
//!
//! Each statistic is taken over the four quadrants of every frame (weighted by the pixels its
//! mask keeps; a quadrant masked whole is left out), and the estimate's
//! uncertainty is the spread of the per-quadrant estimates over √(their count): the tilt's as
//! the circular spread of the doubled angle. `anisotropy` is the structure tensor's eigenvalue
//! ratio: 3 for isotropic waves, near 1 where the image has no preferred direction and the tilt
//! is unknown; waves all running one way make the axis theirs, not the light's (the image of a
//! single wave train is the same pattern under any tilt but the perpendicular one). Measured on
//! 32 synthetic clips (tests/suite/recon_light.rs: slants 10–70°, tilts every 45°, 48 waves in
//! all directions, 112×96, 4 frames): slant error mean 0.37°, worst 1.35°; the structure tensor's
//! axis error mean 11.8°, worst 32.4°, the waves' own anisotropy (a finite set of random waves is never
//! isotropic); the half turn right in 18 of 32, as it must be on symmetric waves; the global
//! SFS's heights correlate with the truth at |r| 0.649 under the estimate against 0.717 under
//! the true light.

use rayon::prelude::*;

use super::sfs::{self, Method, SfsParams};
use crate::shading::LightGradient;

/// What was estimated, with its uncertainty (one standard error).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightEstimate {
    pub slant_deg: f64,
    pub tilt_deg: f64,
    pub slant_sd_deg: f64,
    pub tilt_sd_deg: f64,
    /// λ₁/λ₂ of the clip's image-gradient structure tensor.
    pub anisotropy: f64,
    /// The structure tensor's axis \[deg\] (the tilt is this, a turn of it by the least
    /// objective, and the half turn).
    pub tensor_axis_deg: f64,
    /// Mean and variance of the grey value E over the frames.
    pub mean: f64,
    pub variance: f64,
    /// Whether μ lay above the slant equation's maximum (the slant is that maximum's σ).
    pub at_fold: bool,
    /// Mean skewness of the frames' height curvature −∇²z under the chosen tilt (≥ 0: crests
    /// sharper than troughs).
    pub height_skewness: f64,
    pub frames: usize,
}

impl LightEstimate {
    /// The light as eq. 1's gradients (P_s, Q_s).
    pub fn gradient(&self) -> LightGradient {
        LightGradient::from_angles(self.slant_deg.to_radians(), self.tilt_deg.to_radians())
    }

    /// The estimate as named statistics (for `/recon/light`).
    pub fn values(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("slant_deg", self.slant_deg),
            ("tilt_deg", self.tilt_deg),
            ("slant_sd_deg", self.slant_sd_deg),
            ("tilt_sd_deg", self.tilt_sd_deg),
            ("anisotropy", self.anisotropy),
            ("tensor_axis_deg", self.tensor_axis_deg),
            ("mean_grey", self.mean),
            ("grey_variance", self.variance),
            ("at_fold", f64::from(u8::from(self.at_fold))),
            ("height_skewness", self.height_skewness),
            ("frames", self.frames as f64),
        ]
    }
}

/// Why no light could be estimated.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LightError {
    #[error("no frames to estimate the light from")]
    NoFrames,
    #[error("frame {frame} has {got} grey values, not {width}×{height}")]
    WrongSize { frame: usize, got: usize, width: usize, height: usize },
    #[error("the frames are {width}×{height}: the light's estimate needs at least 8×8 pixels")]
    TooSmall { width: usize, height: usize },
    #[error("the frames have no shading to estimate a light from (grey variance {variance:.2e}, mean {mean:.3})")]
    NoShading { mean: f64, variance: f64 },
}

/// Grey-value moments of one region: mean, variance and the structure tensor
/// (⟨E_x²⟩, ⟨E_x E_y⟩, ⟨E_y²⟩) of central differences.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Moments {
    mean: f64,
    variance: f64,
    tensor: [f64; 3],
    /// Pixels kept, and differences taken.
    count: f64,
    pairs: f64,
}

/// The moments of rows `rows` and columns `cols` of `e` (row-major, `w` wide) over the pixels
/// not in `mask` (empty: none), the differences taken at interior pixels whose four
/// neighbours are kept.
fn moments(
    e: &[f32],
    mask: &[bool],
    w: usize,
    h: usize,
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
) -> Moments {
    let kept = |i: usize| mask.get(i).is_none_or(|m| !m);
    let (mut s, mut s2, mut t, mut n, mut m) = (0.0f64, 0.0f64, [0.0f64; 3], 0.0f64, 0.0f64);
    for r in rows {
        for c in cols.clone() {
            let i = r * w + c;
            if !kept(i) {
                continue;
            }
            let v = f64::from(e[i]);
            s += v;
            s2 += v * v;
            n += 1.0;
            if r > 0 && c > 0 && r + 1 < h && c + 1 < w && [i - 1, i + 1, i - w, i + w].into_iter().all(kept) {
                let ex = 0.5 * f64::from(e[i + 1] - e[i - 1]);
                let ey = 0.5 * f64::from(e[i + w] - e[i - w]);
                t[0] += ex * ex;
                t[1] += ex * ey;
                t[2] += ey * ey;
                m += 1.0;
            }
        }
    }
    let mean = s / n.max(1.0);
    Moments {
        mean,
        variance: (s2 / n.max(1.0) - mean * mean).max(0.0),
        tensor: t.map(|v| v / m.max(1.0)),
        count: n,
        pairs: m,
    }
}

/// The gentle-slope root σ of cos σ (1 − V/sin²σ) = μ \[rad\], and whether μ lay above the
/// left side's maximum (then the maximum's σ).
fn slant_of(mean: f64, variance: f64) -> (f64, bool) {
    let f = |s: f64| s.cos() * (1.0 - variance / (s.sin() * s.sin()));
    let (lo, hi) = (1e-3, 89.9f64.to_radians());
    // The maximum, by golden-section search (f is unimodal on (0, π/2)).
    let (mut a, mut b) = (lo, hi);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..200 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) > f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let peak = 0.5 * (a + b);
    if mean >= f(peak) {
        return (peak, true);
    }
    // f falls from f(peak) to f(hi) on [peak, hi]: bisection for f = μ.
    let (mut a, mut b) = (peak, hi);
    if mean <= f(hi) {
        return (hi, false);
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(m) > mean {
            a = m;
        } else {
            b = m;
        }
    }
    (0.5 * (a + b), false)
}

/// The principal axis of a structure tensor (angle in (−π/2, π/2] from the column axis toward
/// the row axis) and its eigenvalue ratio.
fn axis_of(t: [f64; 3]) -> (f64, f64) {
    let angle = 0.5 * (2.0 * t[1]).atan2(t[0] - t[2]);
    let (half_trace, root) = (0.5 * (t[0] + t[2]), (0.25 * (t[0] - t[2]).powi(2) + t[1] * t[1]).sqrt());
    let (l1, l2) = (half_trace + root, half_trace - root);
    (angle, if l2 > 0.0 { l1 / l2 } else { f64::INFINITY })
}

/// Skewness of `z` (0 for a constant field).
fn skewness(z: impl Iterator<Item = f64> + Clone) -> f64 {
    let (s, n) = z.clone().fold((0.0, 0.0), |(s, n), v| (s + v, n + 1.0));
    let mean = s / n;
    let (m2, m3) = z.fold((0.0, 0.0), |(a, b), v| {
        let d = v - mean;
        (a + d * d, b + d * d * d)
    });
    let (m2, m3) = (m2 / n, m3 / n);
    if m2 > 0.0 { m3 / m2.powf(1.5) } else { 0.0 }
}

/// Skewness of the curvature −∇²z of heights `z` over the interior pixels whose four
/// neighbours are not masked: positive where crests are sharper than troughs. A crest's
/// sharpness shows in every wave, so this reads far more samples than the heights'
/// own skewness, which a frame of a few waves draws at random (±0.3 on the synthetic seas).
fn crest_sharpness(z: &[f32], mask: &[bool], w: usize, h: usize) -> f64 {
    let kept = |i: usize| mask.get(i).is_none_or(|m| !m);
    let s = curvature_step(z, w, h);
    let curvature = (s..h.saturating_sub(s)).flat_map(move |r| {
        (s..w.saturating_sub(s)).filter_map(move |c| {
            let i = r * w + c;
            [i, i - s, i + s, i - s * w, i + s * w]
                .into_iter()
                .all(kept)
                .then(|| -f64::from(z[i - s] + z[i + s] + z[i - s * w] + z[i + s * w] - 4.0 * z[i]))
        })
    });
    skewness(curvature)
}

/// Fraction of the heights' own wavelength over which [`crest_sharpness`] takes its differences.
const CURVATURE_STEP_PER_WAVELENGTH: f64 = 0.15;

/// The step \[px\] of [`crest_sharpness`]'s differences: 0.15 of the heights' own wavelength
/// L = 2π·rms(z)/rms(∇z) (exact for one sinusoid; the solve's residual noise makes it short, about
/// 14–21 px on the realistic suite's 32 px seas), at least 1 px and at most a quarter of the
/// frame. At 1 px the curvature of heights solved from a noisy frame is mostly the noise's: on the
/// realistic suite (96×72) the 1 px step read no sign (skewness −0.07 to 0.03) on the overcast
/// 35° views, and 0.15 took the default's mean signed r from 0.449 to 0.580 overcast and 0.325
/// to 0.373 under moderate glitter (0.15 and 0.2 alike; 0.3: 0.580 and 0.373 but fewer
/// half turns right with the camera's view given).
fn curvature_step(z: &[f32], w: usize, h: usize) -> usize {
    let n = z.len().max(1) as f64;
    let mean = z.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = z.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum::<f64>() / n;
    let (mut g2, mut m) = (0.0f64, 0.0f64);
    for r in 0..h.saturating_sub(1) {
        for c in 0..w.saturating_sub(1) {
            let i = r * w + c;
            g2 += f64::from(z[i + 1] - z[i]).powi(2) + f64::from(z[i + w] - z[i]).powi(2);
            m += 1.0;
        }
    }
    let wavelength = std::f64::consts::TAU * (var / (g2 / m.max(1.0)).max(1e-30)).sqrt();
    let limit = (w.min(h) / 4).max(1);
    ((CURVATURE_STEP_PER_WAVELENGTH * wavelength).round() as usize).clamp(1, limit)
}

/// Axes tried by [`least_objective_axis`]: the structure tensor's and its turns by π/8.
const AXES: u32 = 8;

/// Of the structure tensor's axis and its turns by π/8, the one whose global height field of
/// frame `e` has the least objective (data misfit plus λ|∇z|²). The tensor's axis is the
/// image gradients' own; under eq. 1 that is the light's, but on filmed water the shading
/// follows the slope along the camera's view, and where the waves run across that view their
/// own direction dominates the gradients. On the realistic suite (96×72) the least objective
/// took the mean |r| from 0.348 to 0.377 (an oracle's best axis: 0.479); on the eq. 1 clips of
/// tests/suite/recon_light.rs the global heights' mean |r| went from 0.658 to 0.649 (one clip of
/// 32 turned 80° off its light). A turn required to lower the objective by a tenth did worse on
/// both (0.431 and 0.271 overcast and moderate against 0.451 and 0.306; 0.648).
fn least_objective_axis(
    e: &[f32],
    mask: Option<&[bool]>,
    w: usize,
    h: usize,
    slant: f64,
    tensor_axis: f64,
    sfs: &SfsParams,
) -> f64 {
    let weight = mask.map_or_else(|| vec![1.0; e.len()], super::unexplained::weights);
    let objective = |axis: f64| {
        let p = SfsParams { light: LightGradient::from_angles(slant, axis), ..*sfs };
        sfs::objective(e, &weight, &sfs::global(e, &weight, w, h, &p), w, h, &p)
    };
    let axes: Vec<f64> =
        (0..AXES).map(|j| tensor_axis + std::f64::consts::PI * f64::from(j) / f64::from(AXES)).collect();
    let scores: Vec<f64> = axes.iter().map(|&a| objective(a)).collect();
    // The first of equal scores (the tensor's), so that ties do not depend on rounding order.
    let best = (1..axes.len()).fold(0, |b, i| if scores[i] < scores[b] { i } else { b });
    axes[best]
}

/// Frames whose heights decide the half turn (each a full SFS solve).
const SIGN_FRAMES: usize = 4;

/// The light of grey frames `frames` (values in [0, 1], row-major `w`×`h`, as the SFS reads
/// them) over the pixels not in each frame's mask (`masks` empty: every pixel;
/// [`super::unexplained`]); `sfs` holds the run's settings, with whose method the half turn's
/// heights are solved (its light is replaced).
pub fn estimate(
    frames: &[Vec<f32>],
    masks: &[Vec<bool>],
    w: usize,
    h: usize,
    sfs: &SfsParams,
) -> Result<LightEstimate, LightError> {
    estimate_viewed(frames, masks, w, h, sfs, None)
}

/// [`estimate`], with the light's axis the camera's view where `view_deg` (the direction the
/// camera looks, image axes, degrees) is known: on filmed water the shading follows the slope
/// along the view ([`crate::synth::water`]), and no moment of the frames finds that
/// axis where the waves run across it. The slant and the half turn are estimated as without it.
pub fn estimate_viewed(
    frames: &[Vec<f32>],
    masks: &[Vec<bool>],
    w: usize,
    h: usize,
    sfs: &SfsParams,
    view_deg: Option<f64>,
) -> Result<LightEstimate, LightError> {
    if frames.is_empty() {
        return Err(LightError::NoFrames);
    }
    if w < 8 || h < 8 {
        return Err(LightError::TooSmall { width: w, height: h });
    }
    if let Some((frame, e)) = frames.iter().enumerate().find(|(_, e)| e.len() != w * h) {
        return Err(LightError::WrongSize { frame, got: e.len(), width: w, height: h });
    }
    let (hw, hh) = (w / 2, h / 2);
    let quadrants = [(0..hh, 0..hw), (0..hh, hw..w), (hh..h, 0..hw), (hh..h, hw..w)];
    let none = Vec::new();
    let mask_of = |k: usize| masks.get(k).unwrap_or(&none);
    let parts: Vec<Moments> = frames
        .par_iter()
        .enumerate()
        .flat_map_iter(|(k, e)| quadrants.iter().map(move |(r, c)| moments(e, mask_of(k), w, h, r.clone(), c.clone())))
        .collect();
    // Quadrants the mask covers whole say nothing; the others weigh by the pixels they keep.
    let parts: Vec<Moments> = parts.into_iter().filter(|m| m.count > 0.0).collect();
    let n = parts.len() as f64;
    let (kept, pairs) = parts.iter().fold((0.0, 0.0), |(a, b), m| (a + m.count, b + m.pairs));
    let mean = parts.iter().map(|m| m.count * m.mean).sum::<f64>() / kept.max(1.0);
    // The clip's variance about its own mean: the quadrants' variances and their means' spread.
    let variance = parts.iter().map(|m| m.count * (m.variance + (m.mean - mean).powi(2))).sum::<f64>() / kept.max(1.0);
    let tensor = [0, 1, 2].map(|k| parts.iter().map(|m| m.pairs * m.tensor[k]).sum::<f64>() / pairs.max(1.0));
    if parts.is_empty() || variance < 1e-8 || tensor[0] + tensor[2] <= 0.0 {
        return Err(LightError::NoShading { mean, variance });
    }
    let (slant, at_fold) = slant_of(mean, variance);
    let (tensor_axis, anisotropy) = axis_of(tensor);
    let axis = match (view_deg, sfs.method) {
        // Facets facing the camera reflect less (Fresnel): the light lies behind it.
        (Some(view), _) => view.to_radians() + std::f64::consts::PI,
        (None, Method::Global) => {
            least_objective_axis(&frames[0], masks.first().map(Vec::as_slice), w, h, slant, tensor_axis, sfs)
        }
        (None, Method::TsaiShah) => tensor_axis,
    };
    // Standard errors from the quadrants' own estimates.
    let slants: Vec<f64> = parts.iter().map(|m| slant_of(m.mean, m.variance).0).collect();
    let slant_mean = slants.iter().sum::<f64>() / n;
    let slant_sd =
        (slants.iter().map(|s| (s - slant_mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt() / n.sqrt();
    let (c, s) =
        parts.iter().map(|m| 2.0 * axis_of(m.tensor).0).fold((0.0, 0.0), |(c, s), a| (c + a.cos(), s + a.sin()));
    let resultant = ((c * c + s * s).sqrt() / n).clamp(1e-12, 1.0);
    let tilt_sd = 0.5 * (-2.0 * resultant.ln()).sqrt() / n.sqrt();
    // The half turn: the tilt whose heights have crests sharper than troughs (with z0 = 0 the
    // linearised solve is odd in the light, so the other tilt's curvature skewness is this
    // one's negative).
    let sample = &frames[..frames.len().min(SIGN_FRAMES)];
    let params = SfsParams { light: LightGradient::from_angles(slant, axis), ..*sfs };
    let skew = sample
        .iter()
        .enumerate()
        .map(|(k, e)| {
            let mask = masks.get(k).map(Vec::as_slice);
            crest_sharpness(&sfs::height_field(e, mask, w, h, &params).0, mask.unwrap_or(&[]), w, h)
        })
        .sum::<f64>()
        / sample.len() as f64;
    let (tilt, height_skewness) = if skew >= 0.0 { (axis, skew) } else { (axis + std::f64::consts::PI, -skew) };
    let tilt_deg = tilt.to_degrees().rem_euclid(360.0);
    Ok(LightEstimate {
        slant_deg: slant.to_degrees(),
        tilt_deg,
        slant_sd_deg: slant_sd.to_degrees(),
        tilt_sd_deg: tilt_sd.to_degrees(),
        anisotropy,
        tensor_axis_deg: tensor_axis.to_degrees(),
        mean,
        variance,
        at_fold,
        height_skewness,
        frames: frames.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The slant equation's gentle root returns the σ it was made from, and the steep one is
    /// not taken.
    #[test]
    fn the_slant_equation_gives_back_its_slant() {
        for deg in [20.0f64, 35.0, 50.0, 70.0] {
            let s = deg.to_radians();
            // Slopes of mean square 0.02: V = sin²σ·0.01, μ = cos σ·0.99.
            let (v, mu) = (s.sin().powi(2) * 0.01, s.cos() * 0.99);
            let (got, fold) = slant_of(mu, v);
            assert!(!fold && (got.to_degrees() - deg).abs() < 1e-6, "{deg}: {}", got.to_degrees());
        }
        // Above the maximum: the fold.
        let (s, fold) = slant_of(0.999, 1e-3);
        assert!(fold && s > 0.0 && s < 30f64.to_radians());
    }

    #[test]
    fn the_axis_of_a_tensor_is_its_principal_direction() {
        for deg in [-80.0f64, -30.0, 0.0, 25.0, 60.0, 89.0] {
            let a = deg.to_radians();
            let (c, s) = (a.cos(), a.sin());
            // 3 along (c, s), 1 across.
            let t = [3.0 * c * c + s * s, 2.0 * c * s, 3.0 * s * s + c * c];
            let (got, ratio) = axis_of(t);
            assert!((got.to_degrees() - deg).abs() < 1e-9 && (ratio - 3.0).abs() < 1e-9, "{deg}");
        }
    }

    /// The default Tsai–Shah settings under the paper's light.
    fn tsai_shah() -> SfsParams {
        SfsParams {
            method: Method::TsaiShah,
            light: LightGradient { ps: 0.01, qs: 0.01 },
            iterations: 2,
            s0: 0.01,
            wn: 1e-8,
            z0: 0.0,
            remove_drift: true,
            lambda: 0.05,
            gauss_newton: 0,
            tolerance: 1e-2,
        }
    }

    /// Foam over a quadrant (grey 1.0) moves the slant read from the grey values' moments; masked,
    /// it is left out and the estimate is the clean frames' own within the quadrants' spread.
    #[test]
    fn masked_pixels_are_left_out_of_the_moments() {
        let mut spec = crate::synth::SynthSpec::preset(crate::synth::Preset::Waves);
        (spec.width, spec.height) = (64, 48);
        let (w, h) = (64usize, 48usize);
        let clean: Vec<Vec<f32>> = (0..3).map(|k| spec.render(k).image.luma()).collect();
        let foam = |r: usize, c: usize| r < h / 2 && c < w / 2;
        let mask: Vec<bool> = (0..w * h).map(|i| foam(i / w, i % w)).collect();
        let foamed: Vec<Vec<f32>> =
            clean.iter().map(|e| e.iter().zip(&mask).map(|(&v, &m)| if m { 1.0 } else { v }).collect()).collect();
        let p = tsai_shah();
        let truth = estimate(&clean, &[], w, h, &p).unwrap();
        let unmasked = estimate(&foamed, &[], w, h, &p).unwrap();
        let masks = vec![mask.clone(); 3];
        let masked = estimate(&foamed, &masks, w, h, &p).unwrap();
        // The clean frames restricted to the same three quadrants.
        let restricted = estimate(&clean, &masks, w, h, &p).unwrap();
        assert_eq!(masked, LightEstimate { height_skewness: masked.height_skewness, ..restricted });
        assert!((masked.slant_deg - truth.slant_deg).abs() < 3.0, "{} against {}", masked.slant_deg, truth.slant_deg);
        assert!((unmasked.slant_deg - truth.slant_deg).abs() > 10.0, "foam moves the slant: {}", unmasked.slant_deg);
    }

    #[test]
    fn flat_and_misshapen_input_is_refused_by_name() {
        let sfs = tsai_shah();
        let estimate = |f: &[Vec<f32>], w, h| estimate(f, &[], w, h, &sfs);
        assert_eq!(estimate(&[], 16, 16), Err(LightError::NoFrames));
        assert!(matches!(estimate(&[vec![0.5; 256]], 16, 16), Err(LightError::NoShading { .. })));
        assert!(matches!(estimate(&[vec![0.5; 255]], 16, 16), Err(LightError::WrongSize { frame: 0, got: 255, .. })));
        assert!(matches!(estimate(&[vec![0.5; 16]], 4, 4), Err(LightError::TooSmall { .. })));
    }
}

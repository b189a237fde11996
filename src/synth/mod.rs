//! Synthetic water video with ground truth (`vsph synth`, the built-in demo input and the
//! accuracy reference of every later stage).
//!
//! A height field (travelling waves, a wind sea with Gerstner crests ([`sea`]), or the survey's
//! sphere, vase or a tilted plane) is shaded either with the paper's Lambertian reflectance
//! (eq. 1, [`crate::shading`]) under a chosen light and quantised to 8-bit grey, or as water is
//! filmed ([`water`]: Fresnel reflection of a sky, sun glitter, the water's colour, foam, a
//! sensor's clipping and gamma), in RGB; with optional Gaussian sensor noise and a global
//! luminance drift. Heights are z in pixels; truth fields are in image axes (x along columns, y
//! along rows).

pub mod sea;
pub mod suite;
pub mod surfaces;
pub mod water;
pub mod waves;

use serde::{Deserialize, Serialize};

use crate::artifact::{Field, RgbImage};
use crate::shading::{LightGradient, reflectance};
use water::{Pixel, WaterLook};
use waves::{WaveField, WaveMix};

/// A small deterministic generator (SplitMix64), so synthetic data never depends on a crate's
/// choice of algorithm.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Standard normal by Box–Muller.
    pub fn normal(&mut self) -> f64 {
        let u1 = self.unit().max(1e-300);
        let u2 = self.unit();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// What the synthetic video shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Travelling waves (the demo's sea; shaded by eq. 1 unless `--shading water`).
    Waves,
    /// Hemisphere of radius 52 px on 128×128 (the survey's sphere).
    Sphere,
    /// The survey's vase.
    Vase,
    /// A plane of constant slope (p, q) = (0.2, −0.1).
    Plane,
}

/// A complete description of a synthetic clip.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthSpec {
    pub preset: Preset,
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    pub fps: f64,
    pub light: LightGradient,
    /// Standard deviation of Gaussian sensor noise [grey levels of 255].
    pub noise: f64,
    /// Relative amplitude of a global luminance drift (E · (1 + drift · sin(2π t / 2 s))).
    pub drift: f64,
    pub seed: u64,
    /// The waves (for [`Preset::Waves`]).
    pub waves: WaveField,
    /// Filmed water's look, or `None` for eq. 1's Lambertian grey.
    pub look: Option<WaterLook>,
}

/// Gravity in px/s² at the default 0.01 m per pixel.
pub const DEFAULT_GRAVITY_PX: f64 = 981.0;

/// Slope of [`Preset::Plane`].
pub const PLANE_SLOPE: (f64, f64) = (0.2, -0.1);

impl SynthSpec {
    /// The defaults of `preset`: waves on 176×144 for 50 frames under a light of slant 45°,
    /// tilt 15°; the survey surfaces on 128×128, one frame, frontal light as in the paper.
    pub fn preset(preset: Preset) -> Self {
        let (width, height, frames) = match preset {
            Preset::Waves => (176, 144, 50),
            _ => (128, 128, 1),
        };
        let light = match preset {
            Preset::Waves => LightGradient::from_angles(45f64.to_radians(), 15f64.to_radians()),
            _ => LightGradient { ps: 0.01, qs: 0.01 },
        };
        Self {
            preset,
            width,
            height,
            frames,
            fps: 25.0,
            light,
            noise: 0.0,
            drift: 0.0,
            seed: 1,
            waves: Self::default_waves(1),
            look: None,
        }
    }

    /// Waves of a wind sea (`sea`, drawn with `seed`) filmed as `look`.
    pub fn water(mut self, look: WaterLook, sea: &sea::SeaSpec) -> Self {
        self.waves = sea.waves(self.seed);
        self.look = Some(look);
        self
    }

    /// Gentle waves of 1–3 px over 40–200 px, travelling within ±30° of the light's tilt, on
    /// water 60 px deep.
    pub fn default_waves(seed: u64) -> WaveField {
        let mix = WaveMix {
            count: 5,
            amplitude: (1.0, 3.0),
            wavelength: (40.0, 200.0),
            direction: 15f64.to_radians(),
            spread: 30f64.to_radians(),
        };
        WaveField::seeded(seed, &mix, 60.0, DEFAULT_GRAVITY_PX)
    }

    /// Same spec with waves drawn from `seed` (the default waves; call before [`Self::water`]).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self.waves = Self::default_waves(seed);
        self
    }

    /// A one-line description for the run info.
    pub fn describe(&self) -> String {
        let shading = match &self.look {
            None => format!("ps={:.4} qs={:.4}", self.light.ps, self.light.qs),
            Some(l) => format!(
                "water view_tilt={} view_azimuth={} sky={:?} foam={}",
                l.view_tilt_deg, l.view_azimuth_deg, l.sky, l.foam
            ),
        };
        format!(
            "synth:{:?} {}x{} frames={} fps={} {shading} noise={} drift={} seed={}",
            self.preset, self.width, self.height, self.frames, self.fps, self.noise, self.drift, self.seed
        )
        .to_lowercase()
    }

    /// Depth and gradient of the surface at pixel (col, row) and time t.
    fn surface(&self, col: f64, row: f64, t: f64) -> (f64, f64, f64, Option<waves::WaveSample>) {
        match self.preset {
            Preset::Waves => {
                let s = self.waves.sample(col, row, t);
                (s.height, s.p, s.q, Some(s))
            }
            Preset::Sphere => {
                let (z, p, q) = surfaces::sphere(col, row, self.width, self.height, 52.0);
                (z, p, q, None)
            }
            Preset::Vase => {
                let (z, p, q) = surfaces::vase(col, row, self.width, self.height);
                (z, p, q, None)
            }
            Preset::Plane => {
                let (p, q) = PLANE_SLOPE;
                (p * col + q * row, p, q, None)
            }
        }
    }

    /// Renders frame `k`.
    pub fn render(&self, k: u32) -> SynthFrame {
        let t = f64::from(k) / self.fps;
        let (w, h) = (self.width, self.height);
        let names: &[&str] = if self.preset == Preset::Waves { &["u", "v", "um", "vm", "w"] } else { &[] };
        let mut height = Field::zeros(w, h, &["h"]);
        let mut velocity = (!names.is_empty()).then(|| Field::zeros(w, h, names));
        let mut radiance = Vec::with_capacity((w * h) as usize);
        let mut rng = Rng::new(self.seed ^ (u64::from(k) << 32) ^ 0x5EED);
        let gain = 1.0 + self.drift * (std::f64::consts::TAU * t / 2.0).sin();
        let mut rgb = Vec::with_capacity(3 * (w * h) as usize);
        let slope_rms = self.waves.slope_rms();
        let exposure = self.look.map_or(1.0, |look| gain * look.exposure(slope_rms));
        for row in 0..h {
            for col in 0..w {
                let i = (row * w + col) as usize;
                let (x, y) = (f64::from(col), f64::from(row));
                let (z, p, q, wave) = self.surface(x, y, t);
                height.planes[0][i] = z as f32;
                if let (Some(v), Some(s)) = (velocity.as_mut(), wave) {
                    for (plane, value) in v.planes.iter_mut().zip([s.u_surface, s.v_surface, s.u_mean, s.v_mean, s.w]) {
                        plane[i] = value as f32;
                    }
                }
                if let Some(look) = &self.look {
                    let c = look.shade(&Pixel { x, y, p, q, slope_rms }, exposure, self.noise, self.seed, &mut rng);
                    radiance.push(crate::artifact::luma_of(c[0], c[1], c[2]));
                    rgb.extend_from_slice(&c);
                    continue;
                }
                let e = reflectance(p, q, self.light);
                radiance.push(e as f32);
                let noisy = gain * e * 255.0 + if self.noise > 0.0 { self.noise * rng.normal() } else { 0.0 };
                let g = noisy.round().clamp(0.0, 255.0) as u8;
                rgb.extend_from_slice(&[g, g, g]);
            }
        }
        let image = RgbImage::new(w, h, rgb).expect("three bytes a pixel");
        SynthFrame { image, radiance, height, velocity }
    }
}

/// The direction `spec`'s camera looks [deg, image axes] (`sfs.view_azimuth_deg`), for
/// filmed water.
pub fn camera_view(spec: &SynthSpec) -> Option<f64> {
    spec.look.map(|l| l.view_azimuth_deg)
}

/// The scene light that matches `spec`'s light; filmed water has no eq. 1 light, so its scene
/// estimates one.
pub fn scene_light(spec: &SynthSpec) -> crate::scene::Light {
    match spec.look {
        None => crate::scene::Light::Gradient { ps: spec.light.ps, qs: spec.light.qs },
        Some(_) => crate::scene::Light::Named(crate::scene::LightName::Estimate),
    }
}

/// One rendered frame with its truth.
pub struct SynthFrame {
    /// The 8-bit frame as a camera would record it.
    pub image: RgbImage,
    /// E = R(p, q) of eq. 1 before drift, noise and quantisation; for filmed water, the
    /// recorded pixel's luma.
    pub radiance: Vec<f32>,
    /// True depth z \[px\] (`h`).
    pub height: Field,
    /// True velocities [px/s] for waves: surface `u`, `v`, depth-averaged `um`, `vm`, vertical `w`.
    pub velocity: Option<Field>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_reproduces_eq1_exactly() {
        let mut spec = SynthSpec::preset(Preset::Plane);
        spec.light = LightGradient::from_angles(0.6, 1.1);
        let f = spec.render(0);
        let (p, q) = PLANE_SLOPE;
        let (ps, qs) = (spec.light.ps, spec.light.qs);
        let want = (1.0 + p * ps + q * qs) / ((1.0 + p * p + q * q).sqrt() * (1.0 + ps * ps + qs * qs).sqrt());
        assert!(f.radiance.iter().all(|&e| e == want as f32));
        let g = (want * 255.0).round() as u8;
        assert!(f.image.data.iter().all(|&b| b == g));
    }

    #[test]
    fn survey_surfaces_match_their_formulas() {
        let s = SynthSpec::preset(Preset::Sphere).render(0);
        let h = &s.height.planes[0];
        let c = 63.5;
        for (col, row) in [(64u32, 64u32), (30, 70), (100, 90), (5, 5)] {
            let r2 = 52.0f64.powi(2) - (f64::from(col) - c).powi(2) - (f64::from(row) - c).powi(2);
            let want = if r2 > 0.0 { r2.sqrt() } else { 0.0 };
            assert!((f64::from(h[(row * 128 + col) as usize]) - want).abs() < 1e-4);
        }
        let v = SynthSpec::preset(Preset::Vase).render(0);
        let h = &v.height.planes[0];
        for (col, row) in [(64u32, 20u32), (50, 64), (70, 110)] {
            let (x, y) = (f64::from(col) / 127.0 - 0.5, f64::from(row) / 127.0);
            let f = 0.15 - 0.1 * y * (6.0 * y + 1.0).powi(2) * (y - 1.0).powi(2) * (3.0 * y - 2.0);
            let want = 127.0 * (f * f - x * x).max(0.0).sqrt();
            assert!((f64::from(h[(row * 128 + col) as usize]) - want).abs() < 1e-3, "{col},{row}");
        }
    }

    #[test]
    fn noise_and_drift_change_frames_deterministically() {
        let mut spec = SynthSpec::preset(Preset::Waves);
        spec.noise = 2.0;
        spec.drift = 0.1;
        let a = spec.render(3);
        assert_eq!(a.image, spec.render(3).image);
        spec.noise = 0.0;
        spec.drift = 0.0;
        assert_ne!(a.image, spec.render(3).image);
    }
}

//! Water shaded as a camera films it (`vsph synth --shading water`), not by eq. 1.
//!
//! The camera is orthographic and tilted `view_tilt` from the vertical toward `view_azimuth`,
//! its image rectified to the ground grid (one pixel one ground cell; a real oblique camera's
//! foreshortening is taken as already undone). Per pixel, with the facet normal
//! n = (−p, −q, 1)/|·| and the view ray d, the radiance is
//!
//!   L = F(θᵢ) L_sky(r) + (1 − F(θᵢ)) L_w + L_glint, then foam over it,
//!
//! - F: Fresnel reflectance by Schlick's approximation (1994), F₀ = ((n − 1)/(n + 1))², n = 1.33;
//!   r = d − 2 (d·n) n the reflected ray (a ray sent below the horizon is taken at the horizon).
//! - L_sky: the CIE standard overcast sky (Moon & Spencer 1942), L ∝ (1 + 2 cos θ)/3, grey; or
//!   the CIE clear sky (Kittler 1967; CIE S 011/E:2003 type 12), brighter toward the horizon and
//!   around the sun, L ∝ (0.91 + 10 e^{−3γ} + 0.45 cos²γ)(1 − e^{−0.32/cos θ}), blue at the
//!   zenith and whiter at the horizon.
//! - L_w: the upwelling colour of the water body (blue-green), transmitted by 1 − F.
//! - L_glint: sun glitter (Cox & Munk 1954): E_sun F(h) ρ(Δ) / (4 cos θ_v cos⁴β), with h the
//!   half vector between the sun and the camera, β its tilt, Δ the slope h needs relative to the
//!   pixel's resolved slope, and ρ the isotropic Gaussian density of the sub-pixel slopes whose
//!   mean square is Cox–Munk's 0.003 + 5.12·10⁻³ U for a wind of U m/s.
//! - Foam (whitecaps): where the resolved slope passes 1.8–2.6 times its RMS, a textured white
//!   of albedo 0.6 under the sky's light.
//!
//! The sensor: an exposure metered on the water as a camera's averaging meter reads it, the mean
//! luma over the sea's slopes (an isotropic Gaussian of its RMS slope, glints included) at 0.3
//! of full scale; clipping at full scale (the brightest glints saturate as they do on a sensor),
//! the sRGB transfer curve, Gaussian noise in grey levels, 8 bits per channel.

use std::f64::consts::PI;

use super::Rng;

/// The sky over the water.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sky {
    /// CIE standard overcast: no sun, no glitter.
    Overcast,
    /// CIE clear sky with the sun at `elevation_deg`, `azimuth_deg` (image axes), irradiance
    /// `sun` times the zenith sky's radiance.
    Clear { elevation_deg: f64, azimuth_deg: f64, sun: f64 },
}

/// How the water is filmed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaterLook {
    /// Camera tilt from the vertical \[deg\] (0 = looking straight down).
    pub view_tilt_deg: f64,
    /// Horizontal direction the camera looks along, in image axes \[deg\].
    pub view_azimuth_deg: f64,
    pub sky: Sky,
    /// Wind speed [m/s] of the sub-pixel slopes' Cox–Munk mean square.
    pub wind: f64,
    /// Whitecaps where the waves are steep.
    pub foam: bool,
    /// Upwelling radiance of the water body, linear RGB, in zenith-sky units.
    pub water: [f64; 3],
}

/// Which glitter a look has, as the suite names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Glitter {
    /// An overcast sky: no sun.
    None,
    /// A clear sky, the sun well away from the mirror direction: sparse glints.
    Moderate,
    /// A clear sky, the sun near the mirror direction: a field of glints.
    Strong,
}

impl WaterLook {
    /// A look with tilt and azimuth \[deg\] under an overcast sky (`Glitter::None`) or a clear
    /// sky whose sun lies 30° above and 25° beside (moderate) or 20° above (strong) the flat
    /// water's mirror direction (its elevation held at 85° at most, so that at tilts under 35°
    /// or 25° it lies nearer); sub-pixel slopes of a 0.5 m/s wind (the pixel's own waves
    /// carry the rest of Cox–Munk's slope).
    pub fn new(view_tilt_deg: f64, view_azimuth_deg: f64, glitter: Glitter, foam: bool) -> Self {
        let sun = |offset: f64, side: f64| Sky::Clear {
            elevation_deg: (90.0 - view_tilt_deg + offset).min(85.0),
            azimuth_deg: view_azimuth_deg + side,
            sun: 100.0,
        };
        let sky = match glitter {
            Glitter::None => Sky::Overcast,
            Glitter::Moderate => sun(30.0, 25.0),
            Glitter::Strong => sun(20.0, 0.0),
        };
        Self { view_tilt_deg, view_azimuth_deg, sky, wind: 0.5, foam, water: [0.015, 0.055, 0.065] }
    }

    /// The view ray d (from the camera to the water; z up).
    fn view(&self) -> [f64; 3] {
        let (t, a) = (self.view_tilt_deg.to_radians(), self.view_azimuth_deg.to_radians());
        [t.sin() * a.cos(), t.sin() * a.sin(), -t.cos()]
    }

    /// The direction toward the sun, if the sky has one.
    fn sun(&self) -> Option<([f64; 3], f64)> {
        match self.sky {
            Sky::Overcast => None,
            Sky::Clear { elevation_deg, azimuth_deg, sun } => {
                let (e, a) = (elevation_deg.to_radians(), azimuth_deg.to_radians());
                Some(([e.cos() * a.cos(), e.cos() * a.sin(), e.sin()], sun))
            }
        }
    }

    /// Sky radiance (linear RGB, zenith units) along the upward unit ray `r`.
    fn sky_radiance(&self, r: [f64; 3]) -> [f64; 3] {
        let cos_z = r[2].max(0.02);
        match self.sun() {
            None => {
                let l = (1.0 + 2.0 * cos_z) / 3.0;
                [0.86 * l, 0.88 * l, 0.92 * l]
            }
            Some((s, _)) => {
                let gamma = dot(r, s).clamp(-1.0, 1.0).acos();
                let zs = s[2].clamp(-1.0, 1.0).acos();
                let indicatrix = |g: f64| 0.91 + 10.0 * (-3.0 * g).exp() + 0.45 * g.cos().powi(2);
                let l = indicatrix(gamma) * (1.0 - (-0.32 / cos_z).exp()) / (indicatrix(zs) * (1.0 - (-0.32f64).exp()));
                // Blue at the zenith, whiter toward the horizon.
                let white = (1.0 - cos_z).powi(3);
                [l * (0.35 + 0.55 * white), l * (0.55 + 0.38 * white), l * (1.0 - 0.05 * white)]
            }
        }
    }

    /// The linear RGB radiance of a facet of slope (p, q), before foam.
    pub fn facet(&self, p: f64, q: f64) -> [f64; 3] {
        let (mut out, glint) = (self.diffuse(p, q), self.glint(p, q));
        out.iter_mut().for_each(|o| *o += glint);
        out
    }

    /// The reflected sky and the water's colour of a facet of slope (p, q).
    fn diffuse(&self, p: f64, q: f64) -> [f64; 3] {
        let d = self.view();
        let norm = (1.0 + p * p + q * q).sqrt();
        let n = [-p / norm, -q / norm, 1.0 / norm];
        let cos_i = (-dot(d, n)).max(1e-3);
        let mut r = [d[0] + 2.0 * cos_i * n[0], d[1] + 2.0 * cos_i * n[1], d[2] + 2.0 * cos_i * n[2]];
        if r[2] < 0.02 {
            r[2] = 0.02;
            let l = dot(r, r).sqrt();
            r = r.map(|v| v / l);
        }
        let f = fresnel(cos_i);
        let sky = self.sky_radiance(r);
        let mut out = [0.0; 3];
        for c in 0..3 {
            out[c] = f * sky[c] + (1.0 - f) * self.water[c];
        }
        out
    }

    /// The sun's glitter off a facet of slope (p, q) (grey).
    fn glint(&self, p: f64, q: f64) -> f64 {
        let d = self.view();
        let mut out = 0.0;
        if let Some((s, e_sun)) = self.sun() {
            let v = [-d[0], -d[1], -d[2]];
            let h = [s[0] + v[0], s[1] + v[1], s[2] + v[2]];
            let l = dot(h, h).sqrt();
            let h = h.map(|x| x / l);
            if h[2] > 0.05 {
                let (zx, zy) = (-h[0] / h[2], -h[1] / h[2]);
                let m2 = 0.003 + 5.12e-3 * self.wind;
                let delta2 = (zx - p).powi(2) + (zy - q).powi(2);
                let rho = (-delta2 / m2).exp() / (PI * m2);
                out = e_sun * fresnel(dot(h, v).max(0.0)) * rho / (4.0 * (-d[2]).max(0.05) * h[2].powi(4));
            }
        }
        out
    }

    /// The radiance of foam: albedo 0.6 under the sky's light (the zenith radiance × 1.6, or
    /// with the sun's irradiance at its elevation).
    fn foam_radiance(&self) -> f64 {
        let sun = self.sun().map_or(0.0, |(s, e)| e * s[2].max(0.0) / PI);
        0.6 * (1.6 + sun)
    }

    /// The exposure that puts the water's mean luma at 0.3 of full scale: the facets' luma
    /// averaged over an isotropic Gaussian of slopes of RMS `slope_rms` (each component of
    /// standard deviation slope_rms/√2), on a grid of ±4 standard deviations.
    pub fn exposure(&self, slope_rms: f64) -> f64 {
        const STEPS: i32 = 40;
        let sd = slope_rms / std::f64::consts::SQRT_2;
        let (mut sum, mut weight) = (0.0, 0.0);
        for i in -STEPS..=STEPS {
            for j in -STEPS..=STEPS {
                let (a, b) = (4.0 * f64::from(i) / f64::from(STEPS), 4.0 * f64::from(j) / f64::from(STEPS));
                let g = (-0.5 * (a * a + b * b)).exp();
                sum += g * luma(self.facet(a * sd, b * sd));
                weight += g;
            }
        }
        0.3 / (sum / weight).max(1e-6)
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn luma(c: [f64; 3]) -> f64 {
    0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]
}

/// Schlick's Fresnel reflectance of water (n = 1.33) at incidence cosine `cos_i`.
pub fn fresnel(cos_i: f64) -> f64 {
    let f0 = ((1.33f64 - 1.0) / (1.33 + 1.0)).powi(2);
    f0 + (1.0 - f0) * (1.0 - cos_i.clamp(0.0, 1.0)).powi(5)
}

/// The sRGB transfer curve of a linear value in [0, 1].
fn srgb(v: f64) -> f64 {
    if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

/// A smooth value-noise texture in [0, 1] with features of about `cell` px (foam's).
fn texture(x: f64, y: f64, cell: f64, seed: u64) -> f64 {
    let (gx, gy) = (x / cell, y / cell);
    let (ix, iy) = (gx.floor(), gy.floor());
    let (fx, fy) = (gx - ix, gy - iy);
    let corner = |dx: f64, dy: f64| {
        let k =
            ((ix + dx) as i64 as u64).wrapping_mul(0x9E37_79B9) ^ ((iy + dy) as i64 as u64).wrapping_mul(0x85EB_CA6B);
        Rng::new(seed ^ k).unit()
    };
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let top = corner(0.0, 0.0) * (1.0 - sx) + corner(1.0, 0.0) * sx;
    let bottom = corner(0.0, 1.0) * (1.0 - sx) + corner(1.0, 1.0) * sx;
    top * (1.0 - sy) + bottom * sy
}

/// One pixel to shade: the facet of slope (p, q) at ground (x, y), and the sea's RMS slope
/// against which whitecaps are steep.
pub struct Pixel {
    pub x: f64,
    pub y: f64,
    pub p: f64,
    pub q: f64,
    pub slope_rms: f64,
}

impl WaterLook {
    /// The 8-bit RGB of `px` at `exposure` (the clip's [`WaterLook::exposure`] times its
    /// gain); `rng` draws the sensor noise of σ `noise` grey levels.
    pub fn shade(&self, px: &Pixel, exposure: f64, noise: f64, seed: u64, rng: &mut Rng) -> [u8; 3] {
        let mut l = self.facet(px.p, px.q);
        if self.foam && px.slope_rms > 0.0 {
            let steep = (px.p * px.p + px.q * px.q).sqrt() / px.slope_rms;
            let t = ((steep - 1.8) / 0.8).clamp(0.0, 1.0);
            let cover = t * t * (3.0 - 2.0 * t) * (0.55 + 0.45 * texture(px.x, px.y, 3.0, seed));
            let white = self.foam_radiance();
            l.iter_mut().for_each(|c| *c = (1.0 - cover) * *c + cover * white);
        }
        expose(l, exposure).map(|v| {
            let n = if noise > 0.0 { noise * rng.normal() } else { 0.0 };
            (v + n).round().clamp(0.0, 255.0) as u8
        })
    }
}

/// The sensor's response to linear radiance `l` at `exposure`, in grey levels before noise and
/// quantisation: clipped at full scale, the sRGB curve.
pub fn expose(l: [f64; 3], exposure: f64) -> [f64; 3] {
    l.map(|c| 255.0 * srgb((c * exposure).clamp(0.0, 1.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresnel_runs_from_two_percent_to_one() {
        assert!((fresnel(1.0) - 0.02006).abs() < 1e-4);
        assert_eq!(fresnel(0.0), 1.0);
        assert!(fresnel(0.5) > fresnel(0.9));
    }

    /// Tilting a facet toward the camera darkens it (less Fresnel, a higher and, overcast,
    /// brighter sky, but Fresnel dominates at oblique views), and the clear sky is brighter at
    /// the horizon than at the zenith away from the sun.
    #[test]
    fn facets_facing_the_camera_are_darker_and_the_clear_horizon_is_bright() {
        let look = WaterLook::new(60.0, 0.0, Glitter::None, false);
        // The camera looks along +x: a facet facing it has its normal toward −x, p > 0.
        let toward = luma(look.facet(0.2, 0.0));
        let away = luma(look.facet(-0.2, 0.0));
        assert!(toward < luma(look.facet(0.0, 0.0)) && luma(look.facet(0.0, 0.0)) < away, "{toward} {away}");
        let clear = WaterLook::new(60.0, 0.0, Glitter::Moderate, false);
        let back = [-1.0f64, 0.0, 0.0];
        let horizon = clear.sky_radiance([back[0] * 0.99, 0.0, 0.141]);
        let zenith = clear.sky_radiance([0.0, 0.0, 1.0]);
        assert!(luma(horizon) > luma(zenith), "{horizon:?} {zenith:?}");
    }

    /// Strong glitter saturates a facet that mirrors the sun at the metered exposure, and flat
    /// water under an overcast sky is blue-green and unclipped.
    #[test]
    fn a_facet_mirroring_the_sun_saturates() {
        let strong = WaterLook::new(50.0, 30.0, Glitter::Strong, false);
        let px = |p, q| Pixel { x: 0.0, y: 0.0, p, q, slope_rms: 0.2 };
        let mut rng = Rng::new(1);
        // The mirror slope: the half vector's.
        let (s, _) = strong.sun().unwrap();
        let v = strong.view().map(|x| -x);
        let h = [s[0] + v[0], s[1] + v[1], s[2] + v[2]];
        let glint = strong.shade(&px(-h[0] / h[2], -h[1] / h[2]), strong.exposure(0.2), 0.0, 1, &mut rng);
        assert_eq!(glint, [255, 255, 255]);
        let overcast = WaterLook::new(50.0, 30.0, Glitter::None, false);
        let flat = overcast.shade(&px(0.0, 0.0), overcast.exposure(0.2), 0.0, 1, &mut rng);
        assert!(flat[2] > flat[0] && flat.iter().all(|&c| c < 250), "water is blue-green: {flat:?}");
    }

    /// The metered exposure puts the mean linear luma of facets drawn at random from the sea's
    /// slope distribution (Monte Carlo, not the exposure's own quadrature) at 0.3.
    #[test]
    fn the_exposure_meters_the_mean_of_the_slopes() {
        let mut rng = Rng::new(7);
        for glitter in [Glitter::None, Glitter::Moderate] {
            let look = WaterLook::new(55.0, 10.0, glitter, false);
            let (rms, n) = (0.2, 40_000);
            let sd = rms / std::f64::consts::SQRT_2;
            let mean =
                (0..n).map(|_| luma(look.facet(sd * rng.normal(), sd * rng.normal()))).sum::<f64>() / f64::from(n);
            let metered = mean * look.exposure(rms);
            assert!((metered - 0.3).abs() < 0.015, "{glitter:?}: mean linear luma {metered}");
        }
    }
}

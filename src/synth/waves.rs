//! Travelling linear (Airy) waves with ground-truth heights and velocities.
//!
//! η(x, y, t) = Σ aᵢ sin(kᵢ·x − ωᵢ t + φᵢ) over a water depth D, with the finite-depth dispersion
//! ωᵢ² = g |kᵢ| tanh(|kᵢ| D). Truth velocities, in image axes (x along columns, y along rows):
//! the horizontal surface (orbital) velocity uᵢ = aᵢ ωᵢ coth(|kᵢ| D) sin(θᵢ) k̂ᵢ; the
//! depth-averaged velocity ūᵢ = aᵢ ωᵢ / (|kᵢ| D) sin(θᵢ) k̂ᵢ, which satisfies the linearised
//! shallow-water continuity η_t + D ∇·ū = 0 of paper eq. 4 exactly; and the vertical surface
//! velocity w = η_t.

use std::f64::consts::TAU;

use super::Rng;

/// One sinusoidal wave component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wave {
    /// Amplitude [px].
    pub amplitude: f64,
    /// Wavelength [px].
    pub wavelength: f64,
    /// Direction of travel in image axes [rad from the column axis toward the row axis].
    pub direction: f64,
    /// Phase [rad].
    pub phase: f64,
}

/// Everything the synthetic renderer and the truth channels need at one point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WaveSample {
    pub height: f64,
    /// ∂η/∂x (along columns).
    pub p: f64,
    /// ∂η/∂y (along rows).
    pub q: f64,
    pub u_surface: f64,
    pub v_surface: f64,
    pub u_mean: f64,
    pub v_mean: f64,
    /// ∂η/∂t.
    pub w: f64,
}

/// How random waves are drawn: `count` waves with amplitudes and wavelengths uniform in the
/// given ranges [px] and directions within `spread` of `direction` [rad].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WaveMix {
    pub count: usize,
    pub amplitude: (f64, f64),
    pub wavelength: (f64, f64),
    pub direction: f64,
    pub spread: f64,
}

/// A sum of travelling waves over water of depth `depth`.
#[derive(Clone, Debug, PartialEq)]
pub struct WaveField {
    pub waves: Vec<Wave>,
    /// Mean water depth D [px].
    pub depth: f64,
    /// Gravity [px/s²].
    pub gravity: f64,
}

impl WaveField {
    /// Waves drawn from `mix` with `seed`.
    pub fn seeded(seed: u64, mix: &WaveMix, depth: f64, gravity: f64) -> Self {
        let mut rng = Rng::new(seed);
        let waves = (0..mix.count)
            .map(|_| Wave {
                amplitude: rng.uniform(mix.amplitude.0, mix.amplitude.1),
                wavelength: rng.uniform(mix.wavelength.0, mix.wavelength.1),
                direction: mix.direction + rng.uniform(-mix.spread, mix.spread),
                phase: rng.uniform(0.0, TAU),
            })
            .collect();
        Self { waves, depth, gravity }
    }

    /// Angular frequency of a wave by the finite-depth dispersion relation [rad/s].
    pub fn omega(&self, w: &Wave) -> f64 {
        let k = TAU / w.wavelength;
        (self.gravity * k * (k * self.depth).tanh()).sqrt()
    }

    /// Height, gradient and velocities at (x, y) [px] and time t [s].
    pub fn sample(&self, x: f64, y: f64, t: f64) -> WaveSample {
        let mut s = WaveSample::default();
        for w in &self.waves {
            let k = TAU / w.wavelength;
            let (dx, dy) = (w.direction.cos(), w.direction.sin());
            let omega = self.omega(w);
            let theta = k * (dx * x + dy * y) - omega * t + w.phase;
            let (sin, cos) = theta.sin_cos();
            s.height += w.amplitude * sin;
            s.p += w.amplitude * k * dx * cos;
            s.q += w.amplitude * k * dy * cos;
            let surface = w.amplitude * omega / (k * self.depth).tanh() * sin;
            let mean = w.amplitude * omega / (k * self.depth) * sin;
            s.u_surface += surface * dx;
            s.v_surface += surface * dy;
            s.u_mean += mean * dx;
            s.v_mean += mean * dy;
            s.w -= w.amplitude * omega * cos;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences_and_continuity_holds() {
        let mix = WaveMix { count: 4, amplitude: (1.0, 3.0), wavelength: (40.0, 200.0), direction: 0.3, spread: 0.5 };
        let f = WaveField::seeded(7, &mix, 60.0, 981.0);
        let (x, y, t, e) = (37.0, 81.0, 0.44, 1e-4);
        let s = f.sample(x, y, t);
        let dx = (f.sample(x + e, y, t).height - f.sample(x - e, y, t).height) / (2.0 * e);
        let dy = (f.sample(x, y + e, t).height - f.sample(x, y - e, t).height) / (2.0 * e);
        let dt = (f.sample(x, y, t + e).height - f.sample(x, y, t - e).height) / (2.0 * e);
        assert!((s.p - dx).abs() < 1e-6 && (s.q - dy).abs() < 1e-6 && (s.w - dt).abs() < 1e-4);
        // Linearised continuity: η_t + D (∂ū/∂x + ∂v̄/∂y) = 0.
        let dudx = (f.sample(x + e, y, t).u_mean - f.sample(x - e, y, t).u_mean) / (2.0 * e);
        let dvdy = (f.sample(x, y + e, t).v_mean - f.sample(x, y - e, t).v_mean) / (2.0 * e);
        assert!((s.w + f.depth * (dudx + dvdy)).abs() < 1e-4 * s.w.abs().max(1.0));
    }
}

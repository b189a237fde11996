//! Travelling linear (Airy) waves with ground-truth heights and velocities.
//!
//! η(x, y, t) = Σ aᵢ sin(kᵢ·x − ωᵢ t + φᵢ) over a water depth D, with the finite-depth dispersion
//! ωᵢ² = g |kᵢ| tanh(|kᵢ| D). Truth velocities, in image axes (x along columns, y along rows):
//! the horizontal surface (orbital) velocity uᵢ = aᵢ ωᵢ coth(|kᵢ| D) sin(θᵢ) k̂ᵢ; the
//! depth-averaged velocity ūᵢ = aᵢ ωᵢ / (|kᵢ| D) sin(θᵢ) k̂ᵢ, which satisfies the linearised
//! shallow-water continuity η_t + D ∇·ū = 0 of paper eq. 4 exactly; and the vertical surface
//! velocity w = η_t. With `gerstner`, the water at undisplaced x₀ is carried horizontally by
//! D(x₀) = Σ k̂ᵢ aᵢ coth(|kᵢ| D) cos θᵢ (Gerstner 1802's trochoids; Tessendorf 2001's "choppy"
//! waves), so that the surface seen at x = x₀ + D(x₀) has sharp crests and flat troughs; the
//! height, its gradient and η_t are those at x, the velocities those of the linear waves at x₀.

use std::f64::consts::TAU;

use super::Rng;

/// One sinusoidal wave component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wave {
    /// Amplitude \[px\].
    pub amplitude: f64,
    /// Wavelength \[px\].
    pub wavelength: f64,
    /// Direction of travel in image axes [rad from the column axis toward the row axis].
    pub direction: f64,
    /// Phase \[rad\].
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
/// given ranges \[px\] and directions within `spread` of `direction` \[rad\].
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
    /// Mean water depth D \[px\].
    pub depth: f64,
    /// Gravity [px/s²].
    pub gravity: f64,
    /// Whether the water is displaced horizontally as in Gerstner's trochoidal waves.
    pub gerstner: bool,
}

/// One component's phase at a point ([`WaveField::phase`]).
struct Phase {
    k: f64,
    dx: f64,
    dy: f64,
    omega: f64,
    sin: f64,
    cos: f64,
}

/// The Gerstner displacement of one point with its derivatives.
#[derive(Default)]
struct Displacement {
    d: [f64; 2],
    grad: [f64; 3],
    dt: [f64; 2],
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
        Self { waves, depth, gravity, gerstner: false }
    }

    /// Angular frequency of a wave by the finite-depth dispersion relation [rad/s].
    pub fn omega(&self, w: &Wave) -> f64 {
        let k = TAU / w.wavelength;
        (self.gravity * k * (k * self.depth).tanh()).sqrt()
    }

    /// The first-order surface's RMS slope √(Σ (a k)² / 2).
    pub fn slope_rms(&self) -> f64 {
        self.waves.iter().map(|w| 0.5 * (w.amplitude * TAU / w.wavelength).powi(2)).sum::<f64>().sqrt()
    }

    /// Height, gradient and velocities at (x, y) \[px\] and time t \[s\]: of the linear waves, or
    /// with `gerstner`, of the water that the displacement has carried to (x, y).
    pub fn sample(&self, x: f64, y: f64, t: f64) -> WaveSample {
        if !self.gerstner {
            return self.linear(x, y, t);
        }
        // The undisplaced position x₀ with x₀ + D(x₀) = (x, y), by Newton's method on the
        // Jacobian J = I + ∇D, invertible below breaking; where a crest folds (det J ≤ 0, the
        // sea steeper than Gerstner's waves can be) det J is held at 10⁻⁶, so the truth stays
        // finite there.
        let (mut x0, mut y0) = (x, y);
        let mut d = self.displacement(x0, y0, t);
        for _ in 0..12 {
            let (rx, ry) = (x0 + d.d[0] - x, y0 + d.d[1] - y);
            if rx.abs().max(ry.abs()) < 1e-11 {
                break;
            }
            let (a, b, c) = (1.0 + d.grad[0], d.grad[1], 1.0 + d.grad[2]);
            let det = (a * c - b * b).max(1e-6);
            (x0, y0) = (x0 - (c * rx - b * ry) / det, y0 - (a * ry - b * rx) / det);
            d = self.displacement(x0, y0, t);
        }
        let s = self.linear(x0, y0, t);
        // J = I + ∇D (symmetric): ∇ₓη = J⁻¹ ∇₀η, and ∂x₀/∂t at fixed x is −J⁻¹ ∂D/∂t.
        let (a, b, c) = (1.0 + d.grad[0], d.grad[1], 1.0 + d.grad[2]);
        let det = (a * c - b * b).max(1e-6);
        let solve = |u: f64, v: f64| ((c * u - b * v) / det, (a * v - b * u) / det);
        let (p, q) = solve(s.p, s.q);
        let (xt, yt) = solve(-d.dt[0], -d.dt[1]);
        WaveSample { p, q, w: s.w + s.p * xt + s.q * yt, ..s }
    }

    /// Component `w`'s wavenumber, direction, frequency and the sine and cosine of its phase
    /// θ = k·x − ω t + φ at (x, y) and t.
    fn phase(&self, w: &Wave, x: f64, y: f64, t: f64) -> Phase {
        let k = TAU / w.wavelength;
        let (dx, dy) = (w.direction.cos(), w.direction.sin());
        let omega = self.omega(w);
        let (sin, cos) = (k * (dx * x + dy * y) - omega * t + w.phase).sin_cos();
        Phase { k, dx, dy, omega, sin, cos }
    }

    /// The Gerstner displacement at undisplaced (x, y): D = Σ k̂ a coth(k D_w) cos θ, its
    /// gradient (∂Dx/∂x, ∂Dx/∂y = ∂Dy/∂x, ∂Dy/∂y) and its time derivative.
    fn displacement(&self, x: f64, y: f64, t: f64) -> Displacement {
        let mut out = Displacement::default();
        for w in &self.waves {
            let Phase { k, dx, dy, omega, sin, cos } = self.phase(w, x, y, t);
            let a = w.amplitude / (k * self.depth).tanh();
            out.d[0] += a * dx * cos;
            out.d[1] += a * dy * cos;
            out.grad[0] -= a * k * dx * dx * sin;
            out.grad[1] -= a * k * dx * dy * sin;
            out.grad[2] -= a * k * dy * dy * sin;
            out.dt[0] += a * omega * dx * sin;
            out.dt[1] += a * omega * dy * sin;
        }
        out
    }

    /// The linear (Airy) sum at (x, y) and t.
    fn linear(&self, x: f64, y: f64, t: f64) -> WaveSample {
        let mut s = WaveSample::default();
        for w in &self.waves {
            let Phase { k, dx, dy, omega, sin, cos } = self.phase(w, x, y, t);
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
        // The displaced surface's gradient and η_t are the derivatives of its height too.
        let f = WaveField { gerstner: true, ..f };
        let s = f.sample(x, y, t);
        let dx = (f.sample(x + e, y, t).height - f.sample(x - e, y, t).height) / (2.0 * e);
        let dy = (f.sample(x, y + e, t).height - f.sample(x, y - e, t).height) / (2.0 * e);
        let dt = (f.sample(x, y, t + e).height - f.sample(x, y, t - e).height) / (2.0 * e);
        assert!((s.p - dx).abs() < 1e-6 && (s.q - dy).abs() < 1e-6 && (s.w - dt).abs() < 1e-4);
        assert_ne!(s.height, WaveField { gerstner: false, ..f.clone() }.sample(x, y, t).height);
    }
}

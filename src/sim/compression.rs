//! The compression of resting water under the simulation's equation of state (the Tait
//! equation of `super::fluid`), for columns that start in hydrostatic equilibrium
//! (`volume.layers = "hydrostatic"`, `recon::volume`): at depth d the Tait equation asks
//! ρ/ρ₀ = (1 + γgd/c_s²)^(1/γ) = 1 + δ, and layers of rest spacing s stand s(1 − δ/κ) apart, κ the
//! strain response at which the simulation's own discrete forces balance gravity on such a
//! lattice ([`balanced_response`]; 0.97 at the defaults).

use super::fluid::{FluidParams, Water};

/// The equation of state that `layers = "hydrostatic"` pre-compresses the columns for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Compression {
    /// γ·g/c_s² [1/px]: the Tait equation's ρ₀gd/B per pixel of depth.
    pub head: f64,
    pub gamma: f64,
    /// κ: the strain of the layers is −δ/κ for the density excess δ the Tait equation asks.
    pub response: f64,
}

impl Compression {
    /// For gravity `g` [px/s²], speed of sound `c` [px/s], Tait γ, particle spacing `spacing`
    /// \[px\] and kernel support `support_factor` × the spacing; κ from [`balanced_response`].
    pub fn new(g: f64, c: f64, gamma: f64, spacing: f64, support_factor: f64) -> Self {
        let mut eos = Self { head: gamma * g / (c * c), gamma, response: 1.0 };
        eos.response = balanced_response(&eos, g, c, spacing, support_factor);
        eos
    }

    /// The spacing of layers at depth `depth` \[px\] for the rest spacing `spacing`.
    pub fn layer_spacing(&self, spacing: f64, depth: f64) -> f64 {
        let delta = (1.0 + self.head * depth.max(0.0)).powf(1.0 / self.gamma) - 1.0;
        spacing * (1.0 - delta / self.response)
    }
}

/// The κ at which the simulation's own discrete forces hold a layer of a pre-compressed lattice
/// at rest: the z-acceleration (gravity plus the symmetric pressure force with its gradient
/// normalisation, sim/fluid.rs) of a particle 30 px deep in a laterally infinite lattice whose
/// layers stand s(1 − δ(d)/κ) apart, found by bisection: 0.970 at the defaults, near the
/// kernel-sum density's own response to a uniaxial strain on the lattice,
/// Σ z²·|∇W|/r / Σ W = 0.950.
fn balanced_response(eos: &Compression, g: f64, c: f64, spacing: f64, support_factor: f64) -> f64 {
    let water = Water { rest_density: 1000.0, speed_of_sound: c as f32, gamma: eos.gamma as f32, viscosity: 0.0 };
    let p = FluidParams::new(spacing as f32, support_factor as f32, water, [0.0; 3], ([0.0; 3], [1.0; 3]), (0.0, 0.0));
    let (s, h) = (spacing, f64::from(p.kernels.h));
    let reach = (h / s).ceil() as i64;
    let depth = 30.0;
    let acceleration = |kappa: f64| -> f64 {
        let trial = Compression { response: kappa, ..*eos };
        // Layers k = −2·reach..=2·reach around the probe at z = 0, `depth` below the surface.
        let n = 2 * reach;
        let mut z = vec![0.0; (2 * n + 1) as usize];
        for k in 1..=n as usize {
            let (up, down) = (n as usize + k, n as usize - k);
            z[up] = z[up - 1] + trial.layer_spacing(s, depth - z[up - 1] - s / 2.0);
            z[down] = z[down + 1] - trial.layer_spacing(s, depth - z[down + 1] + s / 2.0);
        }
        let lateral = |dz: f64, f: &mut dyn FnMut(f64, f64)| {
            for i in -reach..=reach {
                for j in -reach..=reach {
                    let r2 = ((i * i + j * j) as f64) * s * s + dz * dz;
                    if r2 < h * h {
                        f(r2, dz);
                    }
                }
            }
        };
        let density = |k: usize| -> f64 {
            let mut sum = 0.0;
            for zk in &z {
                lateral(z[k] - zk, &mut |r2, _| sum += f64::from(p.kernels.w(r2 as f32)));
            }
            f64::from(p.mass) * sum
        };
        let pressure = |rho: f64| f64::from(p.stiffness()) * ((rho / 1000.0).powf(eos.gamma) - 1.0);
        let centre = n as usize;
        let rho0 = density(centre);
        let p0 = pressure(rho0);
        let mut a = -g;
        for k in (centre - reach as usize)..=(centre + reach as usize) {
            let rho_k = density(k);
            let p_k = pressure(rho_k);
            let w = p0 / (rho0 * rho0) + p_k / (rho_k * rho_k);
            lateral(z[centre] - z[k], &mut |r2, dz| {
                if r2 > 0.0 {
                    let grad = f64::from(p.kernels.grad_over_r(r2.sqrt() as f32));
                    a += f64::from(p.pressure_scale) * f64::from(p.mass) * w * grad * dz;
                }
            });
        }
        a
    };
    // Too little compression (large κ) lets the layer fall.
    let (mut lo, mut hi) = (0.2, 4.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if acceleration(mid) < 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

//! SPH smoothing kernels in 3D (paper eq. 10–12), support h.
//!
//! Density and pressure gradient use one kernel, the Wendland C2 function (Wendland 1995;
//! Dehnen & Aly 2012): W(r) = 21/(2π h³)·(1 − q)⁴(1 + 4q), q = r/h, and its own gradient
//! ∇W(r⃗) = −210/(π h⁵)·(1 − q)³·r⃗. The paper takes W_poly6 = 315/(64π h⁹)·(h² − r²)³ for the
//! density (eq. 10, which prints h⁴ for the normalised h⁹) and the gradient of another kernel,
//! W_spiky = 15/(π h⁶)(h − r)³, for the pressure (eq. 11; Müller, Charypar & Gross 2003). With
//! that pair the pressure force is not the gradient of the density it answers to, and still
//! water does not stay still: a flat tank 60 px deep, laid in hydrostatic equilibrium, sank
//! 1.7 px in 12 frames as its lattice rearranged, and the simulated surface of the eq. 1 waves
//! fell 1.3 px below the video's; with Wendland C2 the same tank stays within 0.2 px
//! (tests/suite/sph_fluid.rs, measured). Viscosity keeps the paper's ∇²W_visc(r) = 45/(π h⁶)·(h − r)
//! (eq. 12).

use std::f32::consts::PI;

/// The kernels for one support radius, with their constants precomputed.
/// The kernels are written without branches (the support's edge is a clamp at 0), so a pair
/// loop over a neighbour list holds no data-dependent jump: on the default scene's 352×288
/// volume (238,632 particles, lists of 74 within h + skin, about half of them within h) the
/// density pass went from 2.20 s to 1.71 s per video frame when the `r < h` test left it
/// (single runs on 2 cores, which vary by up to 25 %); on a lattice, where the test is
/// predictable, it was not faster.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernels {
    pub h: f32,
    pub(super) inv_h: f32,
    /// 21/(2π h³) of W.
    pub(super) w: f32,
    /// 210/(π h⁵) of |∇W|/r.
    pub(super) grad: f32,
    pub(super) visc_lap: f32,
}

impl Kernels {
    pub fn new(h: f32) -> Self {
        let h3 = h * h * h;
        let h6 = h3 * h3;
        Self {
            h,
            inv_h: 1.0 / h,
            w: 21.0 / (2.0 * PI * h3),
            grad: 210.0 / (PI * h3 * h * h),
            visc_lap: 45.0 / (PI * h6),
        }
    }

    /// W at squared distance r² (0 from r = h on).
    #[inline]
    pub fn w(&self, r2: f32) -> f32 {
        self.w_at(r2.sqrt())
    }

    /// W at distance r (0 from r = h on).
    #[inline]
    pub fn w_at(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        let a = positive(1.0 - q);
        self.w * a * a * a * a * (1.0 + 4.0 * q)
    }

    /// |∇W| / r at distance r ≥ 0: ∇W(r⃗) = −this · r⃗ (0 from r = h on).
    #[inline]
    pub fn grad_over_r(&self, r: f32) -> f32 {
        let a = positive(1.0 - r * self.inv_h);
        self.grad * a * a * a
    }

    /// ∇²W_visc at distance r (0 from r = h on).
    #[inline]
    pub fn visc_laplacian(&self, r: f32) -> f32 {
        self.visc_lap * positive(self.h - r)
    }
}

/// max(x, 0).
#[inline]
fn positive(x: f32) -> f32 {
    x.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ f(|x|) d³x over the support by the midpoint rule on a fine grid.
    fn integrate(h: f32, f: impl Fn(f32) -> f32) -> f64 {
        let n = 80;
        let dx = 2.0 * h / n as f32;
        let mut sum = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let p = [i, j, k].map(|a| -h + (a as f32 + 0.5) * dx);
                    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                    sum += f64::from(f(r));
                }
            }
        }
        sum * f64::from(dx).powi(3)
    }

    #[test]
    fn the_kernel_integrates_to_one() {
        for h in [1.0f32, 6.0] {
            let k = Kernels::new(h);
            let w = integrate(h, |r| k.w(r * r));
            assert!((w - 1.0).abs() < 2e-3, "W integrates to {w}");
        }
    }

    #[test]
    fn the_gradient_is_the_kernels_derivative_and_antisymmetric() {
        let k = Kernels::new(6.0);
        for r in [0.5f32, 2.0, 4.5, 5.9] {
            let e = 1e-3;
            let numeric = (k.w((r + e) * (r + e)) - k.w((r - e) * (r - e))) / (2.0 * e);
            // ∇W(r⃗)·r̂ = −grad_over_r·r.
            assert!(
                (numeric + k.grad_over_r(r) * r).abs() < 1e-3 * numeric.abs().max(1e-4),
                "r = {r}: dW/dr {numeric}, gradient {}",
                -k.grad_over_r(r) * r
            );
        }
        // ∇W(r⃗) = −g(r)·r⃗ is odd in r⃗: the pair forces are equal and opposite.
        let r = [1.0f32, -2.0, 0.5];
        let d = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let g = k.grad_over_r(d);
        let (a, b) = (r.map(|x| -g * x), r.map(|x| -g * -x));
        assert!(a.iter().zip(&b).all(|(x, y)| x + y == 0.0));
        assert!(k.visc_laplacian(0.0) > 0.0 && k.visc_laplacian(6.0) == 0.0);
    }
}

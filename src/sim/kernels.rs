//! SPH smoothing kernels in 3D (paper eq. 10–12; Müller, Charypar & Gross 2003), support h.
//!
//! W_poly6(r) = 315/(64π h⁹)·(h² − r²)³ for density (eq. 10 prints h⁴ where the normalised 3D
//! kernel has h⁹); ∇W_spiky(r) = −45/(π h⁶)·(h − r)²·r̂ for pressure (the gradient of
//! W_spiky = 15/(π h⁶)(h − r)³, eq. 11); ∇²W_visc(r) = 45/(π h⁶)·(h − r) for viscosity.

use std::f32::consts::PI;

/// The kernels for one support radius, with their constants precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernels {
    pub h: f32,
    h2: f32,
    poly6: f32,
    spiky_grad: f32,
    visc_lap: f32,
}

impl Kernels {
    pub fn new(h: f32) -> Self {
        let h3 = h * h * h;
        let h6 = h3 * h3;
        Self {
            h,
            h2: h * h,
            poly6: 315.0 / (64.0 * PI * h6 * h3),
            spiky_grad: 45.0 / (PI * h6),
            visc_lap: 45.0 / (PI * h6),
        }
    }

    /// W_poly6 at squared distance r².
    #[inline]
    pub fn poly6(&self, r2: f32) -> f32 {
        if r2 >= self.h2 {
            return 0.0;
        }
        let d = self.h2 - r2;
        self.poly6 * d * d * d
    }

    /// W_spiky at distance r (for tests of normalisation).
    pub fn spiky(&self, r: f32) -> f32 {
        if r >= self.h { 0.0 } else { self.spiky_grad / 3.0 * (self.h - r).powi(3) }
    }

    /// |∇W_spiky| / r at distance r: ∇W_spiky(r⃗) = −this · r⃗.
    #[inline]
    pub fn spiky_grad_over_r(&self, r: f32) -> f32 {
        if r >= self.h || r <= 0.0 {
            return 0.0;
        }
        let d = self.h - r;
        self.spiky_grad * d * d / r
    }

    /// ∇²W_visc at distance r.
    #[inline]
    pub fn visc_laplacian(&self, r: f32) -> f32 {
        if r >= self.h { 0.0 } else { self.visc_lap * (self.h - r) }
    }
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
    fn kernels_integrate_to_one() {
        for h in [1.0f32, 6.0] {
            let k = Kernels::new(h);
            let poly6 = integrate(h, |r| k.poly6(r * r));
            let spiky = integrate(h, |r| k.spiky(r));
            assert!((poly6 - 1.0).abs() < 2e-3, "poly6 integrates to {poly6}");
            assert!((spiky - 1.0).abs() < 2e-3, "spiky integrates to {spiky}");
        }
    }

    #[test]
    fn spiky_gradient_is_the_derivative_and_antisymmetric() {
        let k = Kernels::new(6.0);
        for r in [0.5f32, 2.0, 4.5, 5.9] {
            let e = 1e-3;
            let numeric = (k.spiky(r + e) - k.spiky(r - e)) / (2.0 * e);
            // ∇W(r⃗)·r̂ = −spiky_grad_over_r·r.
            assert!((numeric + k.spiky_grad_over_r(r) * r).abs() < 1e-4 * numeric.abs().max(1e-3));
        }
        // ∇W(r⃗) = −g(r)·r⃗ is odd in r⃗: the pair forces are equal and opposite.
        let r = [1.0f32, -2.0, 0.5];
        let d = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        let g = k.spiky_grad_over_r(d);
        let (a, b) = (r.map(|x| -g * x), r.map(|x| -g * -x));
        assert!(a.iter().zip(&b).all(|(x, y)| x + y == 0.0));
        assert!(k.visc_laplacian(0.0) > 0.0 && k.visc_laplacian(6.0) == 0.0);
    }
}

//! Lambertian reflectance map of paper eq. 1, shared by the synthetic renderer and the
//! shape-from-shading stage:
//!
//! R(p, q) = (1 + p·P_s + q·Q_s) / (sqrt(1 + p² + q²) · sqrt(1 + P_s² + Q_s²)), clamped at 0,
//!
//! with p = ∂z/∂x, q = ∂z/∂y and the light (P_s, Q_s) = (cos τ tan σ, sin τ tan σ). As in Tsai
//! & Shah's code, x runs along image columns and y along image rows (downward), and the
//! light's tilt τ is measured from the column axis toward the row axis.

/// A light direction as surface-gradient components (P_s, Q_s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightGradient {
    pub ps: f64,
    pub qs: f64,
}

impl LightGradient {
    /// Light from slant σ and tilt τ in radians.
    pub fn from_angles(slant: f64, tilt: f64) -> Self {
        Self { ps: tilt.cos() * slant.tan(), qs: tilt.sin() * slant.tan() }
    }

    /// sqrt(1 + P_s² + Q_s²).
    pub fn norm(&self) -> f64 {
        (1.0 + self.ps * self.ps + self.qs * self.qs).sqrt()
    }
}

/// Eq. 1 for one surface gradient, clamped at 0 (self-shadowed facets are black).
pub fn reflectance(p: f64, q: f64, light: LightGradient) -> f64 {
    let r = (1.0 + p * light.ps + q * light.qs) / ((1.0 + p * p + q * q).sqrt() * light.norm());
    r.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn facing_the_light_is_one_and_perpendicular_is_zero() {
        let l = LightGradient::from_angles(0.7, 0.3);
        // A facet whose normal is the light direction: (p, q) = (P_s, Q_s).
        assert!((reflectance(l.ps, l.qs, l) - 1.0).abs() < 1e-12);
        // A flat facet under a frontal light.
        assert_eq!(reflectance(0.0, 0.0, LightGradient { ps: 0.0, qs: 0.0 }), 1.0);
        // Normal perpendicular to the light gives 0; facing away is clamped to 0.
        let l = LightGradient { ps: 1.0, qs: 0.0 };
        assert!(reflectance(-1.0, 0.0, l).abs() < 1e-12);
        assert_eq!(reflectance(-5.0, 0.0, l), 0.0);
    }
}

//! The time-step bounds of the weakly compressible SPH (references.md): the acoustic bound
//! 0.4·h/(c_s + |v|max) (Monaghan 1992), the viscous bound 0.125·h²/ν (Morris, Fox & Zhu 1997)
//! and the force bound 0.25·√(h/|g|) (Monaghan 1992), h the kernel support. One home for what
//! [`Scene::validate`](super::Scene::validate) refuses before a run (the bounds at rest) and what
//! the sph stage substeps by during it (the bounds at the frame's fastest particle).

/// Which bound is the tightest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bound {
    Acoustic,
    Viscous,
    Force,
}

impl Bound {
    /// The bound as a formula, for messages.
    pub fn formula(self) -> &'static str {
        match self {
            Bound::Acoustic => "the acoustic bound 0.4·h/(c_s + |v|max)",
            Bound::Viscous => "the viscous bound 0.125·h²/ν",
            Bound::Force => "the force bound 0.25·√(h/|g|)",
        }
    }

    /// The scene key that sets it.
    pub fn key(self) -> &'static str {
        match self {
            Bound::Acoustic => "sph.speed_of_sound",
            Bound::Viscous => "sph.viscosity",
            Bound::Force => "sph.gravity",
        }
    }
}

/// The bounds \[s\] of one kernel support, sound speed, fastest particle, viscosity and gravity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepBounds {
    pub acoustic: f64,
    /// ∞ without viscosity.
    pub viscous: f64,
    /// ∞ without gravity.
    pub force: f64,
}

impl StepBounds {
    /// The bounds for kernel support `h` \[px\], `speed_of_sound` and `max_speed` [px/s],
    /// `viscosity` [px²/s] and the magnitude of `gravity` [px/s²].
    pub fn new(h: f64, speed_of_sound: f64, max_speed: f64, viscosity: f64, gravity: f64) -> Self {
        StepBounds {
            acoustic: 0.4 * h / (speed_of_sound + max_speed),
            viscous: if viscosity > 0.0 { 0.125 * h * h / viscosity } else { f64::INFINITY },
            force: if gravity > 0.0 { 0.25 * (h / gravity).sqrt() } else { f64::INFINITY },
        }
    }

    /// The tightest finite bound and its value (none where every bound is infinite).
    pub fn tightest(&self) -> Option<(Bound, f64)> {
        [(Bound::Acoustic, self.acoustic), (Bound::Viscous, self.viscous), (Bound::Force, self.force)]
            .into_iter()
            .filter(|b| b.1.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bounds at the default scene's values (h = 6 px, c_s = 2000 px/s, ν = 80 px²/s,
    /// g = 981 px/s²) by hand, and the tightest named.
    #[test]
    fn the_bounds_are_the_formulas_and_the_least_is_named() {
        let b = StepBounds::new(6.0, 2000.0, 0.0, 80.0, 981.0);
        assert!((b.acoustic - 1.2e-3).abs() < 1e-15);
        assert!((b.viscous - 0.05625).abs() < 1e-15);
        assert!((b.force - 0.25 * (6.0f64 / 981.0).sqrt()).abs() < 1e-15);
        assert_eq!(b.tightest(), Some((Bound::Acoustic, b.acoustic)));
        // A fast particle tightens the acoustic bound; a slow sound leaves gravity's the least.
        assert!(StepBounds::new(6.0, 2000.0, 2000.0, 80.0, 981.0).acoustic < b.acoustic);
        assert_eq!(StepBounds::new(6.0, 10.0, 0.0, 0.0, 981.0).tightest().map(|t| t.0), Some(Bound::Force));
        assert_eq!(StepBounds::new(6.0, f64::INFINITY, 0.0, 0.0, 0.0).tightest(), Some((Bound::Acoustic, 0.0)));
    }
}

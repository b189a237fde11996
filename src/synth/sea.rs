//! A wind sea with ground truth: a directional wave spectrum sampled into travelling wave
//! components, with Gerstner's sharp crests.
//!
//! Frequency spectrum: JONSWAP (Hasselmann et al. 1973),
//! S(ω) ∝ ω⁻⁵ exp(−5/4 (ω_p/ω)⁴) γ^exp(−(ω − ω_p)² / (2 s² ω_p²)), s = 0.07 below the peak and
//! 0.09 above; γ = 1 is Pierson–Moskowitz (1964), γ = 3.3 the mean JONSWAP sea. Directional
//! spreading: D(θ) ∝ cos^{2s}((θ − θ_w)/2) (Longuet-Higgins, Cartwright & Smith 1963), whose
//! directions spread by about √(2/(s + 1)) rad. Components are drawn as in Tessendorf,
//! "Simulating ocean water" (SIGGRAPH course notes, 2001): frequencies stratified over
//! 0.7–1.8 ω_p (shorter waves would alias on the pixel grid), a direction drawn from D for each, amplitude √(2 S(ω) Δω), and the whole scaled
//! so that the RMS slope is the one asked for. Wavelengths follow the finite-depth dispersion
//! ω² = g k tanh(k D).
//!
//! Crests: the water is displaced horizontally as in Gerstner's trochoidal waves
//! ([`super::waves`]), which sharpens the crests and flattens the troughs as real seas do; a
//! random sea's heights are then skewed by about 3 k σ_η, the size Longuet-Higgins (1963) gives
//! for its second-order theory (a second harmonic per component alone gives about 1/N of it).

use std::f64::consts::{PI, TAU};

use super::Rng;
use super::waves::{Wave, WaveField};

/// A directional sea state, in pixels and seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeaSpec {
    /// Wavelength of the spectral peak \[px\].
    pub peak_wavelength: f64,
    /// JONSWAP peak enhancement γ (1 = Pierson–Moskowitz).
    pub peak_enhancement: f64,
    /// Spreading exponent s of cos^{2s}(Δθ/2).
    pub spreading: f64,
    /// Mean direction of travel (the wind's) in image axes \[rad\].
    pub direction: f64,
    /// RMS slope |∇η| of the first-order surface.
    pub slope_rms: f64,
    /// Number of wave components.
    pub components: usize,
    /// Water depth \[px\].
    pub depth: f64,
    /// Gravity [px/s²].
    pub gravity: f64,
}

impl SeaSpec {
    /// A narrow young wind sea: JONSWAP γ = 3.3, spreading s = 24 (about ±16°).
    pub fn narrow(peak_wavelength: f64, direction: f64, slope_rms: f64, gravity: f64) -> Self {
        Self {
            peak_wavelength,
            peak_enhancement: 3.3,
            spreading: 24.0,
            direction,
            slope_rms,
            components: 64,
            depth: 60.0,
            gravity,
        }
    }

    /// A broad, fully developed sea: Pierson–Moskowitz, spreading s = 4 (about ±36°).
    pub fn broad(peak_wavelength: f64, direction: f64, slope_rms: f64, gravity: f64) -> Self {
        Self { peak_enhancement: 1.0, spreading: 4.0, ..Self::narrow(peak_wavelength, direction, slope_rms, gravity) }
    }

    /// The wavenumber of angular frequency ω by the finite-depth dispersion relation (Newton).
    fn wavenumber(&self, omega: f64) -> f64 {
        let mut k = omega * omega / self.gravity;
        for _ in 0..50 {
            let t = (k * self.depth).tanh();
            let f = self.gravity * k * t - omega * omega;
            let df = self.gravity * (t + k * self.depth * (1.0 - t * t));
            let step = f / df;
            k -= step;
            if step.abs() < 1e-12 * k {
                break;
            }
        }
        k
    }

    /// The JONSWAP density at ω (unnormalised).
    fn density(&self, omega: f64, peak: f64) -> f64 {
        let width = if omega <= peak { 0.07 } else { 0.09 };
        let r = (-(omega - peak).powi(2) / (2.0 * width * width * peak * peak)).exp();
        omega.powi(-5) * (-1.25 * (peak / omega).powi(4)).exp() * self.peak_enhancement.powf(r)
    }

    /// A direction drawn from the spreading function (rejection from the uniform).
    fn direction(&self, rng: &mut Rng) -> f64 {
        loop {
            let d = rng.uniform(-PI, PI);
            if rng.unit() <= (0.5 * d).cos().abs().powf(2.0 * self.spreading) {
                return self.direction + d;
            }
        }
    }

    /// The sea's components drawn with `seed`, as a wave field with Gerstner crests.
    pub fn waves(&self, seed: u64) -> WaveField {
        let mut rng = Rng::new(seed ^ 0x5EA5_7A7E);
        let k_peak = TAU / self.peak_wavelength;
        let peak = (self.gravity * k_peak * (k_peak * self.depth).tanh()).sqrt();
        let (lo, hi) = (0.7 * peak, 1.8 * peak);
        let n = self.components.max(1);
        let step = (hi - lo) / n as f64;
        let mut waves: Vec<Wave> = (0..n)
            .map(|i| {
                let omega = lo + step * (i as f64 + rng.unit());
                Wave {
                    amplitude: (2.0 * self.density(omega, peak) * step).sqrt(),
                    wavelength: TAU / self.wavenumber(omega),
                    direction: self.direction(&mut rng),
                    phase: rng.uniform(0.0, TAU),
                }
            })
            .collect();
        let slope2: f64 = waves.iter().map(|w| 0.5 * (w.amplitude * TAU / w.wavelength).powi(2)).sum();
        let scale = if slope2 > 0.0 { self.slope_rms / slope2.sqrt() } else { 0.0 };
        waves.iter_mut().for_each(|w| w.amplitude *= scale);
        WaveField { waves, depth: self.depth, gravity: self.gravity, gerstner: true }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(v: &[f64]) -> (f64, f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let m2 = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
        let m3 = v.iter().map(|x| (x - m).powi(3)).sum::<f64>() / n;
        (m, m2.sqrt(), m3 / m2.powf(1.5))
    }

    /// The sea has the asked RMS slope, travels within its spread, obeys the dispersion
    /// relation, and its crests are sharper than its troughs (positive skewness, of the
    /// size Longuet-Higgins 1963 gives for a random sea, about 3 k σ_η).
    #[test]
    fn the_sea_has_its_slope_spread_dispersion_and_skewed_crests() {
        let spec = SeaSpec::narrow(40.0, 0.4, 0.15, 981.0);
        let f = spec.waves(3);
        for w in &f.waves {
            let k = TAU / w.wavelength;
            let omega = f.omega(w);
            assert!((omega * omega - 981.0 * k * (k * 60.0).tanh()).abs() < 1e-6 * omega * omega);
        }
        let mean_dir = f.waves.iter().map(|w| (w.direction - 0.4).abs()).sum::<f64>() / f.waves.len() as f64;
        assert!(mean_dir < 0.35, "narrow spreading: mean |Δθ| {mean_dir}");
        let (mut h, mut slope2) = (Vec::new(), 0.0);
        let mut flat = f.clone();
        flat.gerstner = false;
        let mut h1 = Vec::new();
        for r in 0..96 {
            for c in 0..128 {
                let s = f.sample(f64::from(c) * 3.0, f64::from(r) * 3.0, 0.0);
                h.push(s.height);
                h1.push(flat.sample(f64::from(c) * 3.0, f64::from(r) * 3.0, 0.0).height);
                let l = flat.sample(f64::from(c) * 3.0, f64::from(r) * 3.0, 0.0);
                slope2 += l.p * l.p + l.q * l.q;
            }
        }
        let slope_rms = (slope2 / h.len() as f64).sqrt();
        assert!((slope_rms - 0.15).abs() < 0.03, "RMS slope {slope_rms}");
        // A frame's height skewness is dominated by its few waves' sampling (±0.3 here); the
        // displacement's effect is its change from the linear surface's, of the size of k σ_η.
        let (_, sd, skew) = stats(&h);
        let (_, _, skew1) = stats(&h1);
        let k = TAU / 40.0;
        assert!(skew - skew1 > 0.3 * k * sd && skew - skew1 < 6.0 * k * sd, "skew {skew} from {skew1}, k σ {}", k * sd);
    }
}

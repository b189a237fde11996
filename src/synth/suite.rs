//! The realistic suite: small clips of a wind sea filmed as water is ([`super::water`]), over
//! the views, skies and seas a user's clip may have, each with its truth. The reconstruction's
//! accuracy on filmed water is measured on it (tests/suite/recon_water.rs, docs/water.md); the
//! sweep's filmed water is [`bench_water`].
//!
//! Per sky (overcast, moderate glitter, strong glitter) twelve clips: view tilts 35°, 55° and
//! 75° from the vertical, each at view azimuths 0°, 90°, 180° and 270° from the wind; narrow
//! (JONSWAP, s = 24) and broad (Pierson–Moskowitz, s = 4) seas and foam alternating; the
//! wind's own direction turns from clip to clip so that the views run all round the image too.

use super::sea::SeaSpec;
use super::water::{Glitter, WaterLook};
use super::{DEFAULT_GRAVITY_PX, Preset, SynthSpec};

/// One clip of the suite.
#[derive(Clone, Debug)]
pub struct SuiteClip {
    pub name: String,
    pub glitter: Glitter,
    pub foam: bool,
    pub narrow: bool,
    pub spec: SynthSpec,
}

/// RMS slope of the suite's seas (a light to moderate wind sea).
pub const SLOPE_RMS: f64 = 0.2;
/// Peak wavelength of the suite's seas \[px\].
pub const PEAK_WAVELENGTH: f64 = 32.0;

/// The suite on `width`×`height` clips of `frames` frames.
pub fn realistic(width: u32, height: u32, frames: u32) -> Vec<SuiteClip> {
    let mut out = Vec::new();
    for (g, glitter) in [Glitter::None, Glitter::Moderate, Glitter::Strong].into_iter().enumerate() {
        for (t, tilt) in [35.0, 55.0, 75.0].into_iter().enumerate() {
            for (a, relative) in [0.0, 90.0, 180.0, 270.0].into_iter().enumerate() {
                let k = 12 * g + 4 * t + a;
                let wind = (20.0 + 37.0 * k as f64).rem_euclid(360.0);
                let (narrow, foam) = ((t + a) % 2 == 0, (g + t + a) % 2 == 1);
                let look = WaterLook::new(tilt, wind + relative, glitter, foam);
                let sea = if narrow { SeaSpec::narrow } else { SeaSpec::broad }(
                    PEAK_WAVELENGTH,
                    wind.to_radians(),
                    SLOPE_RMS,
                    DEFAULT_GRAVITY_PX,
                );
                let mut spec = SynthSpec::preset(Preset::Waves);
                (spec.width, spec.height, spec.frames, spec.noise) = (width, height, frames, 1.5);
                spec.seed = 100 + k as u64;
                let spec = spec.water(look, &sea);
                let name = format!(
                    "{}-tilt{tilt:.0}-az{relative:.0}-{}{}",
                    glitter_name(glitter),
                    if narrow { "narrow" } else { "broad" },
                    if foam { "-foam" } else { "" }
                );
                out.push(SuiteClip { name, glitter, foam, narrow, spec });
            }
        }
    }
    out
}

/// The suite's name of a sky.
pub fn glitter_name(g: Glitter) -> &'static str {
    match g {
        Glitter::None => "overcast",
        Glitter::Moderate => "moderate",
        Glitter::Strong => "strong",
    }
}

/// `spec` (its size, frames and seed) as a broad wind sea of the suite's slope and peak
/// wavelength running toward `wind_deg`, filmed as `look`: `vsph synth --shading water` and the
/// benchmarks' filmed water.
pub fn filmed(spec: SynthSpec, look: WaterLook, wind_deg: f64) -> SynthSpec {
    let sea = SeaSpec::broad(PEAK_WAVELENGTH, wind_deg.to_radians(), SLOPE_RMS, DEFAULT_GRAVITY_PX);
    spec.water(look, &sea)
}

/// The benchmarks' filmed water (`vsph bench sweep --shading water`): a camera 55° from the
/// vertical looking 30° off the waves' run, moderate glitter and foam.
pub fn bench_water(spec: SynthSpec) -> SynthSpec {
    filmed(spec, WaterLook::new(55.0, 30.0, Glitter::Moderate, true), 0.0)
}

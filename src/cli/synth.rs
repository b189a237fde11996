//! `vsph synth`: a synthetic water clip with its ground truth.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use super::common::{parse_finite, parse_size};
use vsph::shading::LightGradient;
use vsph::synth::suite::filmed;
use vsph::synth::water::{Glitter, WaterLook};
use vsph::synth::{Preset, SynthSpec};

#[derive(Args)]
pub struct SynthArgs {
    /// Output: a directory (PNG frames plus truth.mcap) or a .mcap file.
    #[arg(long, short)]
    out: PathBuf,
    #[arg(long, value_enum, default_value_t = Preset::Waves)]
    preset: Preset,
    /// Number of frames (default: the preset's).
    #[arg(long)]
    frames: Option<u32>,
    /// Frame size WxH (default: the preset's).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Light slant in degrees (with --tilt; default: the preset's light).
    #[arg(long, requires = "tilt", value_parser = parse_slant)]
    slant: Option<f64>,
    /// Light tilt in degrees.
    #[arg(long, requires = "slant", value_parser = parse_finite)]
    tilt: Option<f64>,
    /// Gaussian sensor noise, standard deviation in grey levels.
    #[arg(long, default_value_t = 0.0, value_parser = parse_non_negative)]
    noise: f64,
    /// Relative amplitude of a global luminance drift.
    #[arg(long, default_value_t = 0.0, value_parser = parse_finite)]
    drift: f64,
    /// Seed of the waves and the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// How the waves are shaded: `eq1` (the paper's Lambertian grey, under --slant/--tilt) or
    /// `water` (a wind sea filmed as water is: Fresnel sky reflection, glitter, foam, RGB).
    #[arg(long, value_enum, default_value_t = Shading::Eq1)]
    shading: Shading,
    /// `water`: camera tilt from the vertical in degrees.
    #[arg(long, default_value_t = 55.0, value_parser = parse_view_tilt)]
    view_tilt: f64,
    /// `water`: the direction the camera looks along, in image axes, in degrees.
    #[arg(long, default_value_t = 0.0, value_parser = parse_finite)]
    view_azimuth: f64,
    /// `water`: the direction the waves run (the wind's), in degrees.
    #[arg(long, default_value_t = 0.0, value_parser = parse_finite)]
    wind_direction: f64,
    /// `water`: the sky and its sun glitter.
    #[arg(long, value_enum, default_value_t = Glitter::None)]
    glitter: Glitter,
    /// `water`: whitecap foam where the waves are steep.
    #[arg(long)]
    foam: bool,
}

/// `vsph synth --shading`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Shading {
    Eq1,
    Water,
}

pub fn run(a: SynthArgs) -> Result<ExitCode> {
    let mut spec = SynthSpec::preset(a.preset).with_seed(a.seed);
    a.frames.inspect(|n| spec.frames = *n);
    if let Some((w, h)) = a.size {
        let pixels = u64::from(w) * u64::from(h);
        anyhow::ensure!(
            pixels <= vsph::video::MAX_FRAME_PIXELS,
            "--size {w}x{h}: {pixels} pixels a frame; vsph reads frames of at most {} pixels",
            vsph::video::MAX_FRAME_PIXELS
        );
        (spec.width, spec.height) = (w, h);
    }
    if let (Some(s), Some(t)) = (a.slant, a.tilt) {
        spec.light = LightGradient::from_angles(s.to_radians(), t.to_radians());
    }
    (spec.noise, spec.drift) = (a.noise, a.drift);
    if a.shading == Shading::Water {
        if a.preset != Preset::Waves {
            anyhow::bail!("--shading water films waves: it needs --preset waves, not {:?}", a.preset);
        }
        spec = filmed(spec, WaterLook::new(a.view_tilt, a.view_azimuth, a.glitter, a.foam), a.wind_direction);
    }
    let n = vsph::pipeline::clip::write(&spec, &a.out)?;
    eprintln!("wrote {n} synthetic frames ({}) to {}", spec.describe(), a.out.display());
    Ok(ExitCode::SUCCESS)
}

fn parse_non_negative(s: &str) -> Result<f64, String> {
    parse_finite(s).and_then(|v| if v >= 0.0 { Ok(v) } else { Err("must be >= 0".into()) })
}

fn parse_slant(s: &str) -> Result<f64, String> {
    parse_finite(s)
        .and_then(|v| if (0.0..90.0).contains(&v) { Ok(v) } else { Err("must be in [0, 90) degrees".into()) })
}

fn parse_view_tilt(s: &str) -> Result<f64, String> {
    parse_finite(s)
        .and_then(|v| if (0.0..=85.0).contains(&v) { Ok(v) } else { Err("must be in [0, 85] degrees".into()) })
}

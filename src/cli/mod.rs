//! The `vsph` subcommands, one file each; this module holds the command line's shape, the
//! parsers and options they share, and the dispatch.

mod bench;
mod diff;
mod export;
mod inspect;
mod record;
mod replay;
mod scene;
mod synth;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

use vsph::log::mirror::MirrorTarget;
use vsph::pipeline::Output;
use vsph::scene::Scene;

#[derive(Parser)]
#[command(name = "vsph", version, about = "Video of water → SPH simulation with solids, logged to MCAP and Rerun")]
pub struct Cli {
    /// Log progress details to stderr (repeat for more).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the pipeline on a video (the built-in demo without --input) and record every stage.
    Record(record::RecordArgs),
    /// Re-run stages of a recording on its logged inputs.
    Replay(replay::ReplayArgs),
    /// Compare two recordings channel by channel (exit 0 equal, 1 different, 2 error).
    Diff(diff::DiffArgs),
    /// Show what a recording holds: channels, schemas, counts, frames, scene, timings.
    Inspect(inspect::InspectArgs),
    /// Write a synthetic water video with ground truth.
    Synth(synth::SynthArgs),
    /// Print the scene configuration.
    Scene(scene::SceneArgs),
    /// Write the recorded meshes (one PLY or OBJ file per frame and object) or the rendered
    /// frames (PNG, and an MP4 with ffmpeg on PATH).
    Export(export::ExportArgs),
    /// Benchmarks: reconstruction ms per frame on synthetic waves (the default), or `sph`,
    /// `sor`, `icp`, `surface`.
    Bench(bench::BenchArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Record(a) => record::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Diff(a) => diff::run(a),
        Command::Inspect(a) => inspect::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Scene(a) => scene::run(a),
        Command::Export(a) => export::run(a),
        Command::Bench(a) => bench::run(a),
    }
}

/// The Rerun mirror and timing options of `record` and `replay`.
#[derive(Args)]
struct MirrorArgs {
    /// Mirror everything to a Rerun .rrd file.
    #[arg(long, value_name = "FILE.rrd")]
    rerun: Option<PathBuf>,
    /// Stream to a running Rerun viewer (default address if none given).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "")]
    rerun_connect: Option<String>,
    /// Start a Rerun viewer and stream to it (`rerun` on PATH).
    #[arg(long)]
    rerun_spawn: bool,
    /// Record wall-clock stage timings on /run/timing (the file is then no longer
    /// byte-identical run to run).
    #[arg(long)]
    timing: bool,
}

impl MirrorArgs {
    fn output(&self, path: PathBuf) -> Result<Output> {
        let targets = [
            self.rerun.clone().map(MirrorTarget::Save),
            self.rerun_connect.clone().map(|a| MirrorTarget::Connect((!a.is_empty()).then_some(a))),
            self.rerun_spawn.then_some(MirrorTarget::Spawn),
        ];
        let mut chosen = targets.into_iter().flatten();
        let mirror = chosen.next();
        anyhow::ensure!(chosen.next().is_none(), "choose one of --rerun, --rerun-connect, --rerun-spawn");
        Ok(Output { path, mirror, timing: self.timing, progress: true })
    }
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once('x').ok_or("size is WxH, e.g. 176x144")?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| "bad width")?, h.parse().map_err(|_| "bad height")?);
    if w == 0 || h == 0 {
        return Err("width and height must be >= 1".into());
    }
    Ok((w, h))
}

fn parse_finite(s: &str) -> Result<f64, String> {
    s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("`{s}` is not a finite number"))
}

fn load_scene(path: Option<&Path>) -> Result<Scene> {
    path.map_or_else(|| Ok(Scene::default()), Scene::from_file)
}

fn report_animation(a: &vsph::render::animation::Animation, dir: &Path) {
    eprintln!("wrote {} rendered frames to {}", a.frames.len(), dir.display());
    match &a.mp4 {
        Ok(mp4) => eprintln!("wrote the animation {}", mp4.display()),
        Err(why) => eprintln!("no MP4: {why}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("vsph").chain(args.iter().copied()))
    }

    #[test]
    fn the_command_line_parses_as_documented() {
        assert!(parse(&["record", "--count", "2", "--until", "frames", "--out", "x.mcap"]).is_ok());
        assert!(parse(&["replay", "run.mcap", "--from", "sph"]).is_ok());
        assert!(parse(&["diff", "a.mcap", "b.mcap", "--channels", "/sph/*"]).is_ok());
        assert!(parse(&["synth", "--out", "clip", "--size", "48x40", "--frames", "4", "--noise", "1"]).is_ok());
        assert!(parse(&["bench", "--size", "176x144", "--frames", "3"]).is_ok());
        assert!(parse(&["bench", "sph", "--frames", "1"]).is_ok());
        assert!(parse(&["bench", "icp", "dir"]).is_ok());
        assert!(parse(&["scene", "--default"]).is_ok());
    }

    #[test]
    fn nonsense_combinations_are_refused() {
        // replay needs exactly one of --from and --only.
        assert!(parse(&["replay", "run.mcap"]).is_err());
        assert!(parse(&["replay", "run.mcap", "--from", "sph", "--only", "mesh"]).is_err());
        // One benchmark at a time, each with its own options.
        assert!(parse(&["bench", "sph", "icp", "dir"]).is_err());
        assert!(parse(&["bench", "icp", "dir", "--size", "10x10"]).is_err());
        assert!(parse(&["bench", "--size", "10x10", "sph"]).is_err());
        // A synthetic light needs both angles, the slant below 90°.
        assert!(parse(&["synth", "--out", "c", "--slant", "30"]).is_err());
        assert!(parse(&["synth", "--out", "c", "--slant", "95", "--tilt", "0"]).is_err());
        assert!(parse(&["synth", "--out", "c", "--size", "0x4"]).is_err());
        assert!(parse(&["scene", "--default", "--check", "s.toml"]).is_err());
    }
}

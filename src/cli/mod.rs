//! The `vsph` subcommands, one file each; this module holds the command line's shape, the
//! parsers and options they share, and the dispatch.

/// `print!` that ends the process quietly when stdout is a closed pipe (`vsph inspect … | head`)
/// instead of panicking, as a Unix filter does.
macro_rules! out {
    ($($arg:tt)*) => { $crate::cli::common::write_stdout(format_args!($($arg)*)) };
}

/// `println!` with [`out!`]'s handling of a closed pipe.
macro_rules! outln {
    ($($arg:tt)*) => { $crate::cli::common::write_stdout(format_args!("{}\n", format_args!($($arg)*))) };
}

mod bench;
mod common;
mod diff;
mod export;
mod inspect;
mod merge;
mod plan;
mod record;
mod recover;
mod replay;
mod report;
mod scene;
mod synth;

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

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
    /// Join shard recordings of one run (`--frames`) into the file the whole run writes.
    Merge(merge::MergeArgs),
    /// Split a run into shards by frame, or a show into its shots: the commands, or a Slurm
    /// job array with the merge after it (`--slurm DIR`).
    Plan(plan::PlanArgs),
    /// Rewrite the complete frames of a recording whose writer was killed (no footer) into a
    /// valid file.
    Recover(recover::RecoverArgs),
    /// Write a synthetic water video with ground truth.
    Synth(synth::SynthArgs),
    /// Print the scene configuration.
    Scene(scene::SceneArgs),
    /// Write the recorded meshes (one PLY or OBJ file per frame and object) or the rendered
    /// frames (PNG, and an MP4 with ffmpeg on PATH).
    Export(export::ExportArgs),
    /// A folder to look at from a recording: per-frame charts (stage times, errors, particles,
    /// each solid's height and forces), a contact sheet of input beside rendered frames, and
    /// an index page.
    Report(report::ReportArgs),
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
        Command::Merge(a) => merge::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Recover(a) => recover::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Scene(a) => scene::run(a),
        Command::Export(a) => export::run(a),
        Command::Report(a) => report::run(a),
        Command::Bench(a) => bench::run(a),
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
        assert!(parse(&["recover", "run.partial.mcap", "run.mcap"]).is_ok());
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

//! `vsph bench`: the reconstruction's milliseconds per frame on synthetic waves (the default),
//! or one other stage's benchmark on the peers' data, one at a time.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Subcommand};

mod npy;
mod pipeline;
mod shards;
mod sweep;
mod timing;

use super::common::{load_scene, parse_size};
use vsph::scene::{Scene, SfsMethod};

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    #[command(subcommand)]
    target: Option<Target>,
    #[command(flatten)]
    recon: ReconArgs,
}

#[derive(Subcommand)]
enum Target {
    /// Reconstruction ms per frame, per stage (what `vsph bench` alone runs).
    Recon(ReconArgs),
    /// The SPH fluid on the paper's layout (117 × 96 columns × 20 layers), 8 steps per frame.
    Sph {
        /// Frames' worth of steps timed.
        #[arg(long, default_value_t = 5)]
        frames: u32,
        /// Scene whose `[sph]` is timed (default: the built-in scene).
        #[arg(long, short)]
        scene: Option<PathBuf>,
    },
    /// Every stage of a recorded run, ms per video frame (synthetic waves with the default
    /// scene and a floating box, unless given a clip or a scene).
    Pipeline {
        /// Frame size WxH of the synthetic clip.
        #[arg(long, value_parser = parse_size, default_value = "352x288")]
        size: (u32, u32),
        /// Frames timed, after the warm-up frames.
        #[arg(long, default_value_t = 5)]
        frames: u32,
        /// Frames run first and not timed.
        #[arg(long, default_value_t = 2)]
        warmup: u32,
        /// Scene (default: the built-in defaults, plus a floating box when it has no solid).
        #[arg(long, short)]
        scene: Option<PathBuf>,
        /// A clip to run instead of synthetic waves.
        #[arg(long)]
        input: Option<PathBuf>,
    },
    /// Speed against accuracy: every knob that costs time moved alone from the scene, each
    /// point recorded with timings; writes sweep.csv and the Pareto charts (SVG) to --out.
    Sweep {
        /// Frame size WxH of the synthetic clip.
        #[arg(long, value_parser = parse_size, default_value = "176x144")]
        size: (u32, u32),
        /// Frames timed per point, after the warm-up frames.
        #[arg(long, default_value_t = 6)]
        frames: u32,
        /// Frames run first at each point and not timed (at least 2: the velocity stage emits
        /// with a lag of two frames, so the simulation's frames start two rounds late).
        #[arg(long, default_value_t = 2)]
        warmup: u32,
        /// Base scene (default: the built-in defaults, plus a floating box when it has no solid).
        #[arg(long, short)]
        scene: Option<PathBuf>,
        /// A clip to run instead of synthetic waves (no truth: its height and flow errors are blank).
        #[arg(long)]
        input: Option<PathBuf>,
        /// The synthetic waves filmed as water is (`water`: Fresnel sky, glitter, foam, an
        /// oblique view; the light estimated) instead of shaded by eq. 1 (`eq1`).
        #[arg(long, value_enum, default_value_t = SweepShading::Eq1, conflicts_with = "input")]
        shading: SweepShading,
        /// Only the points of these knobs (comma-separated, e.g. `sph.region,mesh.cell_size`).
        #[arg(long, value_delimiter = ',')]
        knobs: Vec<String>,
        /// Folder for sweep.csv and the charts.
        #[arg(long, short, default_value = "vsph-sweep")]
        out: PathBuf,
    },
    /// The reconstruction unsharded and in shards run at once (`record --frames`), and their
    /// merge: wall times, checked byte for byte (docs/scaling.md).
    Shards {
        /// Frame size WxH of the synthetic clip.
        #[arg(long, value_parser = parse_size, default_value = "352x288")]
        size: (u32, u32),
        /// Frames of the clip.
        #[arg(long, default_value_t = 200)]
        frames: u32,
        /// The counts of shards timed (the first is the reference; 1 = unsharded).
        #[arg(long, value_delimiter = ',', default_value = "1,2,4")]
        shards: Vec<u32>,
    },
    /// Outlier removal on the peers' data (a directory with sor_cloud.npy and sor_spikes.npy
    /// from the peers' point-cloud generator `gen_data.py`, which is not in this repository).
    Sor {
        dir: PathBuf,
        /// Runs timed (at least 3).
        #[arg(long, default_value_t = 5)]
        runs: u32,
    },
    /// Normals and ICP on the peers' data (vol_target.npy, vol_source.npy, T_gt.npy).
    Icp { dir: PathBuf },
    /// The fluid surface and one rendered frame on the peers' vol_target.npy.
    Surface {
        dir: PathBuf,
        /// Runs timed (1 to 3).
        #[arg(long, default_value_t = 3)]
        runs: u32,
    },
}

#[derive(Args)]
struct ReconArgs {
    /// Frame size WxH.
    #[arg(long, value_parser = parse_size, default_value = "352x288")]
    size: (u32, u32),
    /// Frames timed (after two warm-up frames).
    #[arg(long, default_value_t = 5)]
    frames: u32,
    /// Scene to benchmark (default: the demo's scene, once with each SFS method).
    #[arg(long, short)]
    scene: Option<PathBuf>,
}

pub fn run(a: BenchArgs) -> Result<ExitCode> {
    match a.target {
        None => reconstruction(&a.recon)?,
        Some(Target::Recon(r)) => reconstruction(&r)?,
        Some(Target::Sph { frames, scene }) => {
            out!("{}", timing::sph(&load_scene(scene.as_deref())?, (117, 96), 20, frames.max(1) * 8));
        }
        Some(Target::Pipeline { size, frames, warmup, scene, input }) => {
            let scene = load_scene(scene.as_deref())?;
            let work = tempfile_dir()?;
            let report = pipeline::pipeline(input.as_deref(), &scene, size, frames.max(1), warmup, &work);
            let _ = std::fs::remove_dir_all(&work);
            out!("{}", report?);
        }
        Some(Target::Sweep { size, frames, warmup, scene, input, shading, knobs, out }) => {
            let clip = (input.as_deref(), shading == SweepShading::Water);
            sweep(&load_scene(scene.as_deref())?, clip, size, (frames.max(1), warmup.max(2)), &knobs, &out)?
        }
        Some(Target::Shards { size, frames, shards }) => {
            anyhow::ensure!(
                shards.first() == Some(&1),
                "--shards starts with 1, the unsharded run the others are checked against"
            );
            let work = tempfile_dir()?;
            let report = shards::shards(size, frames.max(1), &shards, &work);
            let _ = std::fs::remove_dir_all(&work);
            out!("{}", report?);
        }
        Some(Target::Sor { dir, runs }) => out!("{}", timing::outlier_removal(&dir, runs.max(3))?),
        Some(Target::Icp { dir }) => out!("{}", timing::icp(&dir)?),
        Some(Target::Surface { dir, runs }) => out!("{}", timing::surface(&dir, runs.clamp(1, 3))?),
    }
    Ok(ExitCode::SUCCESS)
}

/// A fresh folder for the benchmarked recording, under the system's temporary directory.
fn tempfile_dir() -> Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("vsph-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
    Ok(dir)
}

/// `vsph bench sweep --shading`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum SweepShading {
    Eq1,
    Water,
}

fn sweep(
    scene: &Scene,
    input: (Option<&std::path::Path>, bool),
    size: (u32, u32),
    frames: (u32, u32),
    knobs: &[String],
    out: &std::path::Path,
) -> Result<()> {
    use sweep::{self, POINTS};
    let points: Vec<_> =
        POINTS.iter().copied().filter(|p| knobs.is_empty() || knobs.iter().any(|k| k == p.knob)).collect();
    if points.is_empty() {
        let known: std::collections::BTreeSet<&str> = POINTS.iter().map(|p| p.knob).collect();
        anyhow::bail!(
            "--knobs {}: no such knob (known: {})",
            knobs.join(","),
            known.into_iter().collect::<Vec<_>>().join(", ")
        );
    }
    let mut reads: Vec<(&str, &std::path::Path)> = Vec::new();
    if let Some(clip) = input.0 {
        reads.push(("--input", clip));
    }
    vsph::outputs::check_paths(&reads, &[("--out", out)])?;
    vsph::outputs::own_folder(out, vsph::outputs::kind::SWEEP, |name| name == "sweep.csv" || name.ends_with(".svg"))?;
    let work = tempfile_dir()?;
    eprintln!(
        "sweeping {} points (each with its uncorrected reference) on {} cores",
        points.len(),
        rayon::current_num_threads()
    );
    let rows = sweep::sweep(scene, input, size, frames, &points, &work, |r| {
        eprintln!("  {} = {}: {:.0} ms/frame", r.point.knob, r.point.value, r.total_ms);
    });
    let _ = std::fs::remove_dir_all(&work);
    let rows = rows?;
    let write = |name: &str, text: &str| {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))
    };
    let table = sweep::csv(&rows);
    write("sweep.csv", &table)?;
    let charts = sweep::charts(&rows);
    for (name, svg) in &charts {
        write(name, svg)?;
    }
    out!("{table}");
    eprintln!("wrote sweep.csv and {} charts to {}", charts.len(), out.display());
    Ok(())
}

fn reconstruction(a: &ReconArgs) -> Result<()> {
    let scenes = match &a.scene {
        Some(path) => vec![Scene::from_file(path)?],
        None => [SfsMethod::TsaiShah, SfsMethod::Global]
            .map(|m| {
                let mut s = vsph::pipeline::demo_scene();
                s.sfs.method = m;
                s
            })
            .to_vec(),
    };
    for scene in &scenes {
        outln!("sfs.method = {:?}", scene.sfs.method);
        let work = tempfile_dir()?;
        let report = timing::reconstruction(scene, a.size.0, a.size.1, a.frames, &work);
        let _ = std::fs::remove_dir_all(&work);
        outln!("{}", report?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use clap::Parser;
    use clap::error::ErrorKind;

    fn bench(args: &[&str]) -> Result<BenchArgs, clap::Error> {
        match Cli::try_parse_from(["vsph", "bench"].into_iter().chain(args.iter().copied()))?.command {
            Command::Bench(b) => Ok(b),
            _ => unreachable!("a bench command"),
        }
    }

    #[test]
    fn each_benchmark_takes_its_own_options_and_only_one_runs() {
        let b = bench(&["--size", "10x8", "--frames", "2"]).unwrap();
        assert!(b.target.is_none() && b.recon.size == (10, 8) && b.recon.frames == 2);
        assert!(matches!(
            bench(&["sph", "--frames", "3"]).unwrap().target,
            Some(Target::Sph { frames: 3, scene: None })
        ));
        assert!(
            matches!(bench(&["surface", "d"]).unwrap().target, Some(Target::Surface { ref dir, runs: 3 }) if dir.as_os_str() == "d")
        );
        assert_eq!(bench(&["--size", "10x10", "sph"]).err().expect("refused").kind(), ErrorKind::ArgumentConflict);
        assert_eq!(bench(&["icp", "d", "--size", "10x10"]).err().expect("refused").kind(), ErrorKind::UnknownArgument);
        assert_eq!(bench(&["sph", "icp", "d"]).err().expect("refused").kind(), ErrorKind::UnknownArgument);
    }
}

//! What the subcommands share: the Rerun mirror and timing options, the value parsers, the
//! scene loader and the animation report.

use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use vsph::log::mirror::MirrorTarget;
use vsph::log::retention::{Retention, RetentionError};
use vsph::pipeline::Output;
use vsph::scene::Scene;

/// Writes to stdout (through [`out!`]/[`outln!`]). A closed pipe ends the process with exit
/// code 0, its reader having taken what it wanted; any other failure is an error on stderr and
/// exit code 2. Only commands whose output is on stdout and whose files are complete print.
pub fn write_stdout(args: std::fmt::Arguments) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("vsph: error: cannot write to stdout: {e}");
        std::process::exit(2);
    }
}

/// The Rerun mirror, timing, keep and shard options of `record` and `replay`.
#[derive(Args)]
pub struct MirrorArgs {
    /// Leave these channels out of the file (comma-separated topics; `/sph/solid/` or
    /// `/mesh/solid/` for every solid's); `vsph replay --from STAGE` regenerates them exactly.
    #[arg(long, value_name = "TOPIC,...", value_delimiter = ',')]
    drop: Vec<String>,
    /// Keep the heavy channels (point clouds and meshes) only at every N-th frame.
    #[arg(long, value_name = "N", default_value_t = 1)]
    heavy_every: u32,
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
    /// Write only the rounds of input frames A..B: a shard of the run, which `vsph merge` joins
    /// with the others into the file the whole run writes (docs/scaling.md).
    #[arg(long, value_name = "A..B", value_parser = vsph::pipeline::shard::parse_range)]
    pub frames: Option<std::ops::Range<u32>>,
}

impl MirrorArgs {
    pub fn output(&self, path: PathBuf) -> Result<Output> {
        let targets = [
            self.rerun.clone().map(MirrorTarget::Save),
            self.rerun_connect.clone().map(|a| MirrorTarget::Connect((!a.is_empty()).then_some(a))),
            self.rerun_spawn.then_some(MirrorTarget::Spawn),
        ];
        let mut chosen = targets.into_iter().flatten();
        let mirror = chosen.next();
        anyhow::ensure!(chosen.next().is_none(), "choose one of --rerun, --rerun-connect, --rerun-spawn");
        anyhow::ensure!(
            mirror.is_none() || self.frames.is_none(),
            "--frames writes a shard, whose warm-up rounds a mirror would show too: mirror the merged recording \
             instead (`vsph replay merged.mcap --from render --rerun run.rrd`)"
        );
        let keep = Retention::new(&self.drop, self.heavy_every).map_err(|e| match e {
            RetentionError::ZeroEvery => anyhow::anyhow!("--heavy-every 0: {e}"),
            _ => anyhow::anyhow!("--drop {e}"),
        })?;
        Ok(Output { path, mirror, timing: self.timing, progress: true, keep, shard: self.frames.clone() })
    }
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once('x').ok_or("size is WxH, e.g. 176x144")?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| "bad width")?, h.parse().map_err(|_| "bad height")?);
    if w == 0 || h == 0 {
        return Err("width and height must be >= 1".into());
    }
    Ok((w, h))
}

pub fn parse_finite(s: &str) -> Result<f64, String> {
    s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| format!("`{s}` is not a finite number"))
}

pub fn load_scene(path: Option<&Path>) -> Result<Scene> {
    Ok(path.map_or_else(|| Ok(Scene::default()), Scene::from_file)?)
}

pub fn report_animation(a: &vsph::render::animation::Animation, dir: &Path) {
    eprintln!("wrote {} rendered frames to {}", a.frames.len(), dir.display());
    match &a.mp4 {
        Ok(mp4) => eprintln!("wrote the animation {}", mp4.display()),
        Err(why) => eprintln!("no MP4: {why}"),
    }
}

//! The `vsph` command line: parses arguments and calls the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

use vsph::log::mirror::MirrorTarget;
use vsph::pipeline::{self, Input, Output, ReplayMode};
use vsph::scene::{DEFAULT_SCENE_TOML, Scene, SfsMethod};
use vsph::shading::LightGradient;
use vsph::synth::{Preset, SynthSpec};

#[derive(Parser)]
#[command(name = "vsph", version, about = "Video of water → SPH simulation with solids, logged to MCAP and Rerun")]
struct Cli {
    /// Log progress details to stderr (repeat for more).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the pipeline on a video (the built-in demo without --input) and record every stage.
    Record(RecordArgs),
    /// Re-run stages of a recording on its logged inputs.
    Replay(ReplayArgs),
    /// Compare two recordings channel by channel (exit 0 equal, 1 different, 2 error).
    Diff(DiffArgs),
    /// Show what a recording holds: channels, schemas, counts, frames, scene, timings.
    Inspect(InspectArgs),
    /// Write a synthetic water video with ground truth.
    Synth(SynthArgs),
    /// Print the scene configuration.
    Scene(SceneArgs),
    /// Write the recorded meshes (one PLY or OBJ file per frame and object) or the rendered
    /// frames (PNG, and an MP4 with ffmpeg on PATH).
    Export(ExportArgs),
    /// Benchmarks: reconstruction ms per frame on synthetic waves, or --sph, --sor-data,
    /// --icp-data, --surface-data.
    Bench(BenchArgs),
}

#[derive(Args)]
struct ExportArgs {
    /// Recording made through the `mesh` stage.
    file: PathBuf,
    /// Directory for the mesh files (created if missing).
    #[arg(long, value_name = "DIR", required_unless_present = "frames")]
    meshes: Option<PathBuf>,
    /// Directory for the rendered frames as PNG files and animation.mp4.
    #[arg(long, value_name = "DIR")]
    frames: Option<PathBuf>,
    /// File format: binary PLY with normals, or OBJ with an MTL.
    #[arg(long, value_enum, default_value = "ply")]
    format: ExportFormat,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ExportFormat {
    Ply,
    Obj,
}

#[derive(Args)]
struct BenchArgs {
    /// Frame size WxH.
    #[arg(long, value_parser = parse_size, default_value = "352x288")]
    size: (u32, u32),
    /// Frames timed (after two warm-up frames).
    #[arg(long, default_value_t = 5)]
    frames: u32,
    /// Scene to benchmark (default: the demo's scene, once with each SFS method).
    #[arg(long, short)]
    scene: Option<PathBuf>,
    /// Instead, time outlier removal on the peers' data (a directory with sor_cloud.npy and
    /// sor_spikes.npy from ../shared/peers/pointcloud/gen_data.py).
    #[arg(long, value_name = "DIR")]
    sor_data: Option<PathBuf>,
    /// Instead, time the SPH fluid on the paper's layout (117 × 96 columns × 20 layers).
    #[arg(long)]
    sph: bool,
    /// Instead, time normals and ICP on the peers' data (vol_target.npy, vol_source.npy, T_gt.npy).
    #[arg(long, value_name = "DIR")]
    icp_data: Option<PathBuf>,
    /// Instead, time the fluid surface and one rendered frame on the peers' vol_target.npy.
    #[arg(long, value_name = "DIR")]
    surface_data: Option<PathBuf>,
}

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

#[derive(Args)]
struct RecordArgs {
    /// Video: image directory, .y4m, .gif, .mcap, or anything ffmpeg reads. Default: the demo.
    #[arg(long, short)]
    input: Option<PathBuf>,
    /// Image topic when the input is an MCAP file.
    #[arg(long)]
    topic: Option<String>,
    /// Scene configuration (TOML); default: the built-in scene.
    #[arg(long, short)]
    scene: Option<PathBuf>,
    /// Output MCAP file (default: vsph-demo.mcap, or <input name>.mcap).
    #[arg(long, short)]
    out: Option<PathBuf>,
    /// Stop after this stage.
    #[arg(long, value_name = "STAGE")]
    until: Option<String>,
    /// First input frame (overrides video.first_frame).
    #[arg(long)]
    first: Option<u32>,
    /// Number of frames (overrides video.frame_count; 0 = all).
    #[arg(long)]
    count: Option<u32>,
    /// Use every N-th frame (overrides video.stride).
    #[arg(long)]
    stride: Option<u32>,
    #[command(flatten)]
    mirror: MirrorArgs,
}

#[derive(Args)]
struct ReplayArgs {
    /// Recording to replay.
    log: PathBuf,
    /// Re-run this stage and all after it.
    #[arg(long, value_name = "STAGE", conflicts_with = "only", required_unless_present = "only")]
    from: Option<String>,
    /// Re-run only this stage.
    #[arg(long, value_name = "STAGE")]
    only: Option<String>,
    /// Scene overriding the recorded one.
    #[arg(long, short)]
    scene: Option<PathBuf>,
    /// Output MCAP file (default: <log>-replay.mcap).
    #[arg(long, short)]
    out: Option<PathBuf>,
    #[command(flatten)]
    mirror: MirrorArgs,
}

#[derive(Args)]
struct DiffArgs {
    a: PathBuf,
    b: PathBuf,
    /// Only channels matching this glob (`*`, `?`), e.g. '/sph/*'.
    #[arg(long)]
    channels: Option<String>,
    /// Largest absolute difference still equal.
    #[arg(long, default_value_t = 0.0)]
    tol: f64,
    /// Also compare /run/timing (wall-clock, different on every run).
    #[arg(long)]
    include_timing: bool,
}

#[derive(Args)]
struct InspectArgs {
    file: PathBuf,
    /// Also print the recorded scene.
    #[arg(long)]
    scene: bool,
    /// Print the per-frame statistics of the `/…/stats` channels starting with this prefix
    /// as a table instead (e.g. `/correct/prediction`, `/sph/solid/box`).
    #[arg(long, value_name = "PREFIX")]
    stats: Option<String>,
}

#[derive(Args)]
struct SynthArgs {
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
}

#[derive(Args)]
struct SceneArgs {
    /// Print the complete annotated default scene.
    #[arg(long)]
    default: bool,
    /// Check a scene file and print it complete.
    #[arg(long, conflicts_with = "default")]
    check: Option<PathBuf>,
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

fn parse_non_negative(s: &str) -> Result<f64, String> {
    parse_finite(s).and_then(|v| if v >= 0.0 { Ok(v) } else { Err("must be >= 0".into()) })
}

fn parse_slant(s: &str) -> Result<f64, String> {
    parse_finite(s)
        .and_then(|v| if (0.0..90.0).contains(&v) { Ok(v) } else { Err("must be in [0, 90) degrees".into()) })
}

fn load_scene(path: Option<&Path>) -> Result<Scene> {
    path.map_or_else(|| Ok(Scene::default()), Scene::from_file)
}

fn default_out(input: &Option<PathBuf>) -> PathBuf {
    match input.as_ref().and_then(|p| p.file_stem()) {
        Some(stem) => PathBuf::from(stem).with_extension("mcap"),
        None => PathBuf::from("vsph-demo.mcap"),
    }
}

fn report_animation(a: &vsph::render::animation::Animation, dir: &Path) {
    eprintln!("wrote {} rendered frames to {}", a.frames.len(), dir.display());
    match &a.mp4 {
        Ok(mp4) => eprintln!("wrote the animation {}", mp4.display()),
        Err(why) => eprintln!("no MP4: {why}"),
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Record(a) => {
            let mut scene = match (&a.input, &a.scene) {
                (None, None) => pipeline::demo_scene(),
                _ => load_scene(a.scene.as_deref())?,
            };
            a.first.inspect(|v| scene.video.first_frame = *v);
            a.count.inspect(|v| scene.video.frame_count = *v);
            a.stride.inspect(|v| scene.video.stride = *v);
            scene.validate()?;
            let input = match &a.input {
                Some(p) => Input::Path { path: p.clone(), topic: a.topic.clone() },
                None => Input::Demo,
            };
            let out = a.mirror.output(a.out.clone().unwrap_or_else(|| default_out(&a.input)))?;
            let s = pipeline::record(&input, &scene, a.until.as_deref(), &out)?;
            eprintln!("recorded {} frames ({}) to {}", s.frames, s.stages.join(" → "), s.path.display());
            // The animation: PNG frames (and the MP4) next to the recording.
            if s.stages.iter().any(|st| st == "render") {
                let stem = s.path.file_stem().and_then(|x| x.to_str()).unwrap_or("run");
                let dir = s.path.with_file_name(format!("{stem}-frames"));
                report_animation(&vsph::render::animation::export_frames(&s.path, &dir, scene.render.mp4)?, &dir);
            }
        }
        Command::Replay(a) => {
            let scene = a.scene.as_deref().map(Scene::from_file).transpose()?;
            let mode = match (&a.from, &a.only) {
                (Some(f), _) => ReplayMode::From(f),
                (None, Some(o)) => ReplayMode::Only(o),
                (None, None) => unreachable!("clap requires --from or --only"),
            };
            let default = a
                .log
                .with_file_name(format!("{}-replay.mcap", a.log.file_stem().and_then(|s| s.to_str()).unwrap_or("run")));
            let out = a.mirror.output(a.out.clone().unwrap_or(default))?;
            let s = pipeline::replay(&a.log, mode, scene.as_ref(), &out)?;
            eprintln!("replayed {} ({} frames) to {}", s.stages.join(" → "), s.frames, s.path.display());
        }
        Command::Diff(a) => {
            let report = vsph::log::diff::diff(&a.a, &a.b, a.channels.as_deref(), a.tol, a.include_timing)?;
            print!("{report}");
            return Ok(if report.equal() { ExitCode::SUCCESS } else { ExitCode::from(1) });
        }
        Command::Export(a) => {
            let format = match a.format {
                ExportFormat::Ply => vsph::surface::export::MeshFormat::Ply,
                ExportFormat::Obj => vsph::surface::export::MeshFormat::Obj,
            };
            if let Some(dir) = &a.meshes {
                let files = vsph::surface::export::export_meshes(&a.file, dir, format)?;
                println!("wrote {} mesh files to {}", files.len(), dir.display());
            }
            if let Some(dir) = &a.frames {
                report_animation(&vsph::render::animation::export_frames(&a.file, dir, true)?, dir);
            }
        }
        Command::Inspect(a) => {
            if let Some(prefix) = &a.stats {
                print!("{}", vsph::log::inspect::stats_table(&a.file, prefix)?);
            } else {
                let i = vsph::log::inspect::inspect(&a.file)?;
                print!("{i}");
                if a.scene
                    && let Some(r) = &i.run
                {
                    println!("\n{}", r.scene_toml);
                }
            }
        }
        Command::Synth(a) => {
            let mut spec = SynthSpec::preset(a.preset).with_seed(a.seed);
            a.frames.inspect(|n| spec.frames = *n);
            if let Some((w, h)) = a.size {
                (spec.width, spec.height) = (w, h);
            }
            if let (Some(s), Some(t)) = (a.slant, a.tilt) {
                spec.light = LightGradient::from_angles(s.to_radians(), t.to_radians());
            }
            (spec.noise, spec.drift) = (a.noise, a.drift);
            let n = vsph::synth::write(&spec, &a.out)?;
            eprintln!("wrote {n} synthetic frames ({}) to {}", spec.describe(), a.out.display());
        }
        Command::Bench(a) if a.surface_data.is_some() => {
            print!("{}", vsph::bench::surface(a.surface_data.as_deref().expect("checked"), a.frames.clamp(1, 3))?);
        }
        Command::Bench(a) if a.icp_data.is_some() => {
            print!("{}", vsph::bench::icp(a.icp_data.as_deref().expect("checked"))?);
        }
        Command::Bench(a) if a.sph => {
            let scene = load_scene(a.scene.as_deref())?;
            print!("{}", vsph::bench::sph(&scene, (117, 96), 20, a.frames.max(1) * 8));
        }
        Command::Bench(a) if a.sor_data.is_some() => {
            print!("{}", vsph::bench::outlier_removal(a.sor_data.as_deref().expect("checked"), a.frames.max(3))?);
        }
        Command::Bench(a) => {
            let scenes = match &a.scene {
                Some(path) => vec![Scene::from_file(path)?],
                None => [SfsMethod::TsaiShah, SfsMethod::Global]
                    .map(|m| {
                        let mut s = pipeline::demo_scene();
                        s.sfs.method = m;
                        s
                    })
                    .to_vec(),
            };
            for scene in &scenes {
                println!("sfs.method = {:?}", scene.sfs.method);
                println!("{}", vsph::bench::reconstruction(scene, a.size.0, a.size.1, a.frames)?);
            }
        }
        Command::Scene(a) => match a.check {
            Some(path) => print!("{}", Scene::from_file(&path)?.to_toml()),
            None => print!("{DEFAULT_SCENE_TOML}"),
        },
    }
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(format!("vsph={level}"))).init();
    vsph::pipeline::interrupt::install();
    // The command runs on a worker of the thread pool, so the pool's idle workers do not
    // compete with it for the cores between parallel loops (RAYON_NUM_THREADS sets the size).
    let outcome = match rayon::ThreadPoolBuilder::new().build() {
        Ok(pool) => pool.install(|| run(cli)),
        Err(e) => Err(anyhow::anyhow!("cannot start the thread pool: {e}")),
    };
    match outcome {
        Ok(code) => code,
        Err(e) => {
            eprintln!("vsph: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

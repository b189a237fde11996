//! `vsph record`: a video (the built-in demo without `--input`) through the stages, recorded;
//! with the render stage, the animation's PNG frames (and MP4) beside the recording.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;

use super::common::{MirrorArgs, parse_finite, report_animation};
use vsph::log::topics::StageId;
use vsph::pipeline::{self, Input};
use vsph::scene::Scene;

#[derive(Args)]
pub struct RecordArgs {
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
    /// Lay a preset's keys over the scene (docs/trade.md).
    #[arg(long, value_parser = vsph::presets::NAMES, conflicts_with = "budget_ms")]
    preset: Option<String>,
    /// Take the most accurate preset whose predicted time per frame fits this many milliseconds.
    #[arg(long, value_name = "MS", value_parser = parse_finite)]
    budget_ms: Option<f64>,
    /// With --budget-ms: predict from this `vsph bench sweep` CSV (this machine's) instead of
    /// the figures the presets were chosen by.
    #[arg(long, value_name = "sweep.csv", requires = "budget_ms")]
    front: Option<PathBuf>,
    #[command(flatten)]
    mirror: MirrorArgs,
}

impl RecordArgs {
    /// The scene the run takes: the file's (or the demo's, or the defaults') under the preset,
    /// with the frame selection of the command line, validated.
    pub(super) fn scene(&self) -> Result<Scene> {
        let preset = match self.budget_ms {
            Some(budget) => Some(budget_preset(budget, self)?),
            None => self.preset.clone(),
        };
        // A scene file's own keys win over a preset; the demo's and the defaults lie under it.
        let mut scene = match (&self.input, &self.scene) {
            (None, None) => pipeline::demo_scene().with_preset(preset.as_deref())?,
            (_, Some(path)) => Scene::from_file_with_preset(path, preset.as_deref())?,
            (Some(_), None) => Scene::default().with_preset(preset.as_deref())?,
        };
        self.first.inspect(|v| scene.video.first_frame = *v);
        self.count.inspect(|v| scene.video.frame_count = *v);
        self.stride.inspect(|v| scene.video.stride = *v);
        scene.validate()?;
        Ok(scene)
    }

    pub(super) fn input(&self) -> Input {
        match &self.input {
            Some(p) => Input::Path { path: p.clone(), topic: self.topic.clone() },
            None => Input::Demo,
        }
    }

    /// The recording it writes.
    pub(super) fn out(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| default_out(&self.input))
    }

    pub(super) fn shard(&self) -> Option<&std::ops::Range<u32>> {
        self.mirror.frames.as_ref()
    }
}

pub fn run(a: RecordArgs) -> Result<ExitCode> {
    let scene = a.scene()?;
    let input = a.input();
    let out = a.mirror.output(a.out())?;
    // Where the animation goes, checked before the recording starts (a run that stops before
    // the render stage writes no frames).
    let frames_dir =
        out.path.with_file_name(format!("{}-frames", out.path.file_stem().and_then(|x| x.to_str()).unwrap_or("run")));
    let renders = a.until.as_deref().is_none_or(|u| u == "render");
    if renders && frames_dir.exists() && !frames_dir.is_dir() {
        anyhow::bail!(
            "{} is a file, and the rendered frames go into a folder of that name; move it or choose another --out",
            frames_dir.display()
        );
    }
    let mut reads: Vec<(&str, &std::path::Path)> = Vec::new();
    if let Some(p) = &a.input {
        reads.push(("--input", p));
    }
    if let Some(p) = &a.scene {
        reads.push(("--scene", p));
    }
    if let Some(p) = &a.front {
        reads.push(("--front", p));
    }
    let folder = [("the rendered frames' folder", frames_dir.as_path())];
    pipeline::check_output(&out, &reads, if renders { &folder } else { &[] })?;
    if renders {
        vsph::outputs::check_folder(&frames_dir, vsph::outputs::kind::FRAMES)?;
    }
    let until = a.until.as_deref().map(str::parse::<StageId>).transpose()?;
    let s = pipeline::record(&input, &scene, until, &out)?;
    match &out.shard {
        Some(r) => eprintln!(
            "recorded {} on the rounds of frames {}..{} (a shard: `vsph merge` joins it with the others) to {}",
            s.stages.join(" → "),
            r.start,
            r.end.min(s.frames),
            s.path.display()
        ),
        None => eprintln!("recorded {} frames ({}) to {}", s.frames, s.stages.join(" → "), s.path.display()),
    }
    // The animation: PNG frames (and the MP4) next to the recording.
    if s.stages.iter().any(|st| st == "render") {
        let animation = vsph::render::animation::export_frames(&s.path, &frames_dir, scene.render.mp4)?;
        report_animation(&animation, &frames_dir);
    }
    Ok(ExitCode::SUCCESS)
}

/// The preset `--budget-ms` picks for this clip's frame size, said on stderr.
fn budget_preset(budget: f64, a: &RecordArgs) -> Result<String> {
    let size = match &a.input {
        None => {
            let spec = pipeline::demo_spec();
            (spec.width, spec.height)
        }
        Some(path) => {
            let frame = vsph::video::open(path, a.topic.as_deref())?.next_frame()?;
            frame
                .map(|f| (f.image.width, f.image.height))
                .ok_or_else(|| anyhow::anyhow!("{} holds no frame", path.display()))?
        }
    };
    let measured = match &a.front {
        Some(csv) => vsph::presets::from_front(csv).context("--front")?,
        None => vsph::presets::built_in(),
    };
    let pick = vsph::presets::pick(budget, size, &measured);
    let (w, h) = size;
    if pick.fits {
        eprintln!(
            "--budget-ms {budget}: preset {}, predicted {:.0} ms per frame at {w}x{h} (from the figures {})",
            pick.name, pick.predicted_ms, pick.source
        );
    } else {
        eprintln!(
            "vsph: warning: --budget-ms {budget}: no preset fits at {w}x{h}; taking the fastest, {}, predicted {:.0} ms per frame (from the figures {})",
            pick.name, pick.predicted_ms, pick.source
        );
    }
    Ok(pick.name.to_string())
}

fn default_out(input: &Option<PathBuf>) -> PathBuf {
    match input.as_ref().and_then(|p| p.file_stem()) {
        Some(stem) => PathBuf::from(stem).with_extension("mcap"),
        None => PathBuf::from("vsph-demo.mcap"),
    }
}

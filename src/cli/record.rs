//! `vsph record`: a video (the built-in demo without `--input`) through the stages, recorded;
//! with the render stage, the animation's PNG frames (and MP4) beside the recording.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use super::common::{MirrorArgs, load_scene, report_animation};
use vsph::pipeline::{self, Input};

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
    #[command(flatten)]
    mirror: MirrorArgs,
}

pub fn run(a: RecordArgs) -> Result<ExitCode> {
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
    // Where the animation goes, checked before the recording starts.
    let frames_dir =
        out.path.with_file_name(format!("{}-frames", out.path.file_stem().and_then(|x| x.to_str()).unwrap_or("run")));
    if frames_dir.exists() && !frames_dir.is_dir() {
        anyhow::bail!(
            "{} is a file, and the rendered frames go into a folder of that name; move it or choose another --out",
            frames_dir.display()
        );
    }
    let s = pipeline::record(&input, &scene, a.until.as_deref(), &out)?;
    eprintln!("recorded {} frames ({}) to {}", s.frames, s.stages.join(" → "), s.path.display());
    // The animation: PNG frames (and the MP4) next to the recording.
    if s.stages.iter().any(|st| st == "render") {
        let animation = vsph::render::animation::export_frames(&s.path, &frames_dir, scene.render.mp4)?;
        report_animation(&animation, &frames_dir);
    }
    Ok(ExitCode::SUCCESS)
}

fn default_out(input: &Option<PathBuf>) -> PathBuf {
    match input.as_ref().and_then(|p| p.file_stem()) {
        Some(stem) => PathBuf::from(stem).with_extension("mcap"),
        None => PathBuf::from("vsph-demo.mcap"),
    }
}

//! `vsph synth --out`: a synthetic clip as a PNG directory (a folder vsph made, an earlier
//! clip's files removed first, [`crate::outputs::own_folder`]: frames, `truth.mcap` with the truth
//! channels and `scene.toml` with the light the frames were shaded with and, for filmed water,
//! the camera's view) or as one MCAP recording of the `frames` stage (its recorded scene has
//! them).

use std::path::Path;

use anyhow::{Context, Result};

use super::{Input, Output};
use crate::artifact::Artifact;
use crate::log::recorder::Recorder;
use crate::log::topics::{TRUTH_HEIGHT, TRUTH_VELOCITY};
use crate::scene::Scene;
use crate::synth::{SynthSpec, camera_view, scene_light};

/// Writes `spec` to `out` and returns the number of frames.
pub fn write(spec: &SynthSpec, out: &Path) -> Result<u32> {
    if out.extension().is_some_and(|e| e.eq_ignore_ascii_case("mcap")) {
        let mut scene = Scene::default();
        scene.video.fps = spec.fps;
        scene.sfs.light = scene_light(spec);
        scene.sfs.view_azimuth_deg = camera_view(spec);
        let output = Output { path: out.to_path_buf(), progress: true, ..Output::default() };
        return Ok(super::record(
            &Input::Synth(spec.clone()),
            &scene,
            Some(crate::log::topics::StageId::Frames),
            &output,
        )?
        .frames);
    }
    crate::outputs::own_folder(out, crate::outputs::kind::CLIP, |name| {
        crate::outputs::numbered(name, "frame_", ".png")
            || ["truth.mcap", "truth.partial.mcap", "scene.toml"].contains(&name)
    })?;
    // A scene beside the frames with the light they were shaded with.
    let mut scene = Scene::default();
    scene.sfs.light = scene_light(spec);
    scene.sfs.view_azimuth_deg = camera_view(spec);
    scene.video.fps = spec.fps;
    let scene_path = out.join("scene.toml");
    std::fs::write(&scene_path, scene.to_toml()).with_context(|| format!("cannot write {}", scene_path.display()))?;
    let mut truth = Recorder::create(&out.join("truth.mcap"), spec.fps, None)?;
    for k in 0..spec.frames {
        if crate::stop::requested() {
            anyhow::bail!(
                "interrupted (Ctrl-C or a stop signal) after {k} of {} frames in {}",
                spec.frames,
                out.display()
            );
        }
        let f = spec.render(k);
        let path = out.join(format!("frame_{k:05}.png"));
        image::RgbImage::from_raw(f.image.width, f.image.height, f.image.data)
            .context("frame buffer size")?
            .save(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        truth.log(TRUTH_HEIGHT, k, &Artifact::Field(f.height))?;
        if let Some(v) = f.velocity {
            truth.log(TRUTH_VELOCITY, k, &Artifact::Field(v))?;
        }
        truth.commit_frame()?;
    }
    truth.finish()?;
    Ok(spec.frames)
}

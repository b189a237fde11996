//! `record`: the input read frame by frame (the light estimated first from the frames read
//! ahead, where the scene asks for it) and pushed through the stages.

use std::time::Instant;

use anyhow::{Result, anyhow, bail};

use super::runner::{Runner, build_stages, stages_until};
use super::shard;
use super::{Input, Output, RunSummary, check_output, demo_spec, interrupt, open_recorder};
use crate::artifact::Artifact;
use crate::log::mirror::Layout;
use crate::log::reader::RunInfo;
use crate::log::topics::{RECON_LIGHT, RUN_FRAME, RUN_INFO, StageId, VIDEO_FRAME};
use crate::progress::Progress;
use crate::recon::light::{self, LightEstimate};
use crate::scene::{Light, Scene};
use crate::stages as stage;
use crate::video::plate::{Plate, Rectified};
use crate::video::{self, FrameSource, Selected, SynthSource};

/// The `world` frame at the viewers' root, unmoved ([`RUN_FRAME`]).
fn world_frame() -> crate::artifact::RigidTransform {
    crate::artifact::RigidTransform {
        parent: crate::log::topics::VIEWER_ROOT_FRAME_ID.into(),
        child: crate::log::topics::WORLD_FRAME_ID.into(),
        translation: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
    }
}

/// The run's frames (rectified through `[video.camera]` when it declares one), their label and
/// the plate camera.
fn open_source(input: &Input, scene: &Scene) -> Result<(Selected, String, Option<Plate>)> {
    let (src, label): (Box<dyn FrameSource>, String) = match input {
        Input::Demo => (Box::new(SynthSource::new(demo_spec())), "demo".into()),
        Input::Synth(spec) => (Box::new(SynthSource::new(spec.clone())), spec.describe()),
        Input::Path { path, topic } => {
            let src = video::open(path, topic.as_deref())?;
            let label = src.describe();
            (src, label)
        }
    };
    let v = &scene.video;
    let (src, plate): (Box<dyn FrameSource>, _) = match &v.camera {
        Some(camera) => {
            let rectified = Rectified::open(src, camera)?;
            let plate = rectified.plate().copied();
            (Box::new(rectified), plate)
        }
        None => (src, None),
    };
    Ok((Selected::new(src, v.first_frame, v.frame_count, v.stride), label, plate))
}

/// The frames a run of `scene` on `input` reads (its selection), counted by reading them: for
/// a plan of shards (`vsph plan`), which splits them.
pub fn count_frames(input: &Input, scene: &Scene) -> Result<u32> {
    let (mut source, ..) = open_source(input, scene)?;
    let mut n = 0;
    while source.skip_frame()? {
        n += 1;
    }
    Ok(n)
}

/// Frames read for `sfs.light = "estimate"`: the first of the clip (after its selection).
pub const LIGHT_FRAMES: usize = 8;

/// Frames read before the run for the light's estimate, handed to the run first; reading stops
/// at the first that cannot be read (its error comes in its place, after the frames before it
/// are recorded).
#[derive(Default)]
struct ReadAhead {
    frames: std::collections::VecDeque<crate::video::SourceFrame>,
    error: Option<crate::video::VideoError>,
}

impl ReadAhead {
    fn read(source: &mut Selected, n: usize) -> Self {
        let mut ahead = Self::default();
        while ahead.frames.len() < n {
            match source.next_frame() {
                Ok(Some(f)) => ahead.frames.push_back(f),
                Ok(None) => break,
                Err(e) => {
                    ahead.error = Some(e);
                    break;
                }
            }
        }
        ahead
    }

    /// The light of the frames read (those of the first one's size), the half turn solved with
    /// the scene's own `[sfs]` settings.
    fn estimate(&self, scene: &Scene) -> Result<LightEstimate, light::LightError> {
        let size = self.frames.front().map_or((0, 0), |f| (f.image.width as usize, f.image.height as usize));
        let same_size = || self.frames.iter().take_while(|f| (f.image.width as usize, f.image.height as usize) == size);
        let lumas: Vec<Vec<f32>> = same_size().map(|f| f.image.luma()).collect();
        let mask = stage::recon::mask_params(&scene.sfs);
        let masks: Vec<Vec<bool>> =
            same_size().zip(&lumas).map(|(f, l)| crate::recon::unexplained::mask(&f.image, l, &mask)).collect();
        let mut lit = scene.sfs.clone();
        lit.light = Light::Gradient { ps: 0.01, qs: 0.01 }; // replaced by the estimate's own
        let sfs = stage::recon::sfs_params(&lit).expect("a light is given");
        light::estimate_viewed(&lumas, &masks, size.0, size.1, &sfs, scene.sfs.view_azimuth_deg)
    }

    /// The next frame: those read ahead, their error, then `source`'s.
    fn next(&mut self, source: &mut Selected) -> Result<Option<crate::video::SourceFrame>, crate::video::VideoError> {
        if let Some(f) = self.frames.pop_front() {
            return Ok(Some(f));
        }
        match self.error.take() {
            Some(e) => Err(e),
            None => source.next_frame(),
        }
    }

    /// Passes over the next frame (a shard's before its own): whether there was one.
    fn skip(&mut self, source: &mut Selected) -> Result<bool, crate::video::VideoError> {
        if self.frames.pop_front().is_some() {
            return Ok(true);
        }
        match self.error.take() {
            Some(e) => Err(e),
            None => source.skip_frame(),
        }
    }
}

/// `vsph record`: frames from `input` through the stages up to `until`, into `out`.
pub fn record(input: &Input, scene: &Scene, until: Option<StageId>, out: &Output) -> Result<RunSummary> {
    if let Input::Path { path, .. } = input {
        check_output(out, &[("--input", path)], &[])?;
    }
    let (mut source, label, plate) = open_source(input, scene)?;
    // Stages and the recorded scene see the frame rate the frames actually have, and the
    // plate's size its camera draws at.
    let mut scene = scene.clone();
    scene.video.fps = source.fps().unwrap_or(scene.video.fps);
    if let (Some(camera), Some(plate)) = (&mut scene.video.camera, plate) {
        camera.plate_size = Some([plate.size.0, plate.size.1]);
        log::info!(
            "plate {}x{} seen {:.1}° below the horizon, rectified to {}x{}",
            plate.size.0,
            plate.size.1,
            plate.pitch.to_degrees(),
            plate.rectified.0,
            plate.rectified.1
        );
    }
    scene.validate()?;
    // `sfs.light = "estimate"`: found from the first frames (read ahead from the run's own
    // source, which may be a stream), then recorded in the scene's place.
    let mut ahead = ReadAhead::default();
    let light = match scene.sfs.light.gradient() {
        Some(_) => None,
        None => {
            ahead = ReadAhead::read(&mut source, LIGHT_FRAMES);
            let estimate = ahead.estimate(&scene);
            if interrupt::requested() {
                bail!(
                    "interrupted (Ctrl-C or a stop signal) while estimating the light; {} was not written",
                    out.path.display()
                );
            }
            match estimate {
                Ok(estimate) => {
                    log::info!(
                        "light estimated from {} frames: slant {:.1}° ± {:.1}, tilt {:.1}° ± {:.1}",
                        estimate.frames,
                        estimate.slant_deg,
                        estimate.slant_sd_deg,
                        estimate.tilt_deg,
                        estimate.tilt_sd_deg
                    );
                    scene.sfs.light = Light::Angles { slant_deg: estimate.slant_deg, tilt_deg: estimate.tilt_deg };
                    Some(estimate)
                }
                Err(e) => {
                    // Frames too few, too small or without shading: any light reads them alike.
                    log::info!("sfs.light = \"estimate\": {e}; using the paper's frontal light (0.01, 0.01)");
                    scene.sfs.light = Light::Gradient { ps: 0.01, qs: 0.01 };
                    None
                }
            }
        }
    };
    let fps = scene.video.fps;
    let names = stages_until(until, &scene);
    let stages = build_stages(&names, &scene)?;
    let layout =
        Layout { name: label.clone(), meshes: names.contains(&StageId::Mesh), plate: scene.video.camera.is_some() };
    let rec = open_recorder(out, fps, &layout)?;
    let listed = names.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ");
    log::info!("recording {label} at {fps} fps through {listed} into {}", out.path.display());
    let plan = out.shard.as_ref().map(|range| shard::Plan::new(range, None, &names)).transpose()?;
    let kept = plan.as_ref().map(|p| p.kept.clone());
    let mut runner = Runner { rec, keep: out.keep.clone(), stages, frame: 0, round_times: Vec::new(), kept };
    // A shard's input ends within its frames (it holds the run's last) or goes on beyond them.
    let mut input_ended = false;
    let progress = Progress::new(out.progress, None, "recording");
    let mut info = RunInfo {
        vsph_version: env!("CARGO_PKG_VERSION").into(),
        input: label,
        fps,
        width: 0,
        height: 0,
        stages: names.iter().map(|s| s.to_string()).collect(),
        scene_toml: scene.to_toml(),
    };
    loop {
        if let Some(p) = &plan {
            let r = runner.frame;
            // Beyond the shard, one frame more says whether the input ended with it; before
            // its warm-up, frames are read and passed over.
            if r >= p.kept.end || !p.runs(r) {
                if interrupt::requested() {
                    return Err(runner.fail(anyhow!("interrupted (Ctrl-C or a stop signal)")));
                }
                match ahead.skip(&mut source) {
                    Ok(true) if r < p.kept.end => {
                        runner.skip();
                        continue;
                    }
                    Ok(true) => break,
                    Ok(false) => {
                        input_ended = true;
                        break;
                    }
                    Err(e) => return Err(runner.fail(e.into())),
                }
            }
        }
        let result = runner.round(|r| {
            let start = Instant::now();
            let Some(frame) = ahead.next(&mut source)? else {
                return Ok(false);
            };
            let k = r.frame;
            if k == 0 {
                info.width = frame.image.width;
                info.height = frame.image.height;
                r.publish(None, RUN_INFO, 0, &Artifact::Json(serde_json::to_value(&info)?))?;
                r.publish(None, RUN_FRAME, 0, &Artifact::Transform(world_frame()))?;
                if let Some(estimate) = &light {
                    r.publish(None, RECON_LIGHT, 0, &stage::stats_record(0, &estimate.values()))?;
                }
            }
            r.time(StageId::Frames.name(), start);
            for (topic, artifact) in &frame.beside {
                r.publish(None, topic, k, artifact)?;
            }
            r.publish(None, VIDEO_FRAME, k, &Artifact::Image(frame.image))?;
            Ok(true)
        });
        match result {
            Ok(true) => progress.tick(),
            Ok(false) => {
                input_ended = true;
                break;
            }
            Err(e) => return Err(runner.fail(e)),
        }
    }
    progress.done();
    if let Some(range) = &out.shard {
        let read = runner.frame;
        if read <= range.start {
            let e = anyhow!("--frames {}..{}: {} has {read} frames", range.start, range.end, info.input);
            return Err(runner.fail(e));
        }
        // The shard that holds the last frame holds the last round too (the stages' end of input).
        if input_ended {
            runner.kept = Some(range.start..read + 1);
        }
        shard::mark(&mut runner.rec, &(range.start..read.min(range.end)), input_ended, &info)?;
    }
    if runner.frame == 0 {
        let e = anyhow!("{} yielded no frames (check video.first_frame / frame_count / stride)", info.input);
        return Err(runner.fail(e));
    }
    let frames = runner.frame;
    runner.finish(|_| Ok(()), None)?;
    Ok(RunSummary { path: out.path.clone(), frames, stages: info.stages })
}

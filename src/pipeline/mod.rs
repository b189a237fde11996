//! The pipeline runner (paper Algorithm 1 as a log-centred dataflow): `record` reads the input
//! frame by frame and pushes every message through the stages in order; `replay` takes its
//! input from a recording, copies the channels of the stages it does not re-run byte for byte,
//! and re-runs the others on exactly the logged inputs.
//!
//! Each input frame is one round: every message of the round is logged, delivered to the stages
//! that consume it, and committed to the file together. Ctrl-C, a stage error or a panic ends
//! the run after the last completed round; the file is finished and the error reported.

pub mod clip;
pub mod interrupt;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};

use crate::artifact::Artifact;
use crate::log::codec::ChannelKind;
use crate::log::error::LogError;
use crate::log::keep::Keep;
use crate::log::mirror::{Mirror, MirrorTarget};
use crate::log::reader::{LogReader, RunInfo};
use crate::log::recorder::{Recorder, partial_path};
use crate::log::topics::StageChannels;
use crate::log::topics::{self, RECON_LIGHT, RUN_INFO, VIDEO_FRAME};
use crate::progress::Progress;
use crate::recon::light::{self, LightEstimate};
use crate::scene::{Light, Scene};
use crate::stages::{self as stage, Outbox, STAGES, Stage};
use crate::synth::water::{Glitter, WaterLook};
use crate::synth::{Preset, SynthSpec};
use crate::video::{self, FrameSource, Selected, SynthSource};

/// Where the frames come from.
#[derive(Clone, Debug)]
pub enum Input {
    /// The built-in demo: a synthetic sea filmed as water is ([`demo_spec`], with its truth
    /// channels).
    Demo,
    /// A synthetic clip.
    Synth(SynthSpec),
    /// A file or directory; for MCAP input, optionally the image topic.
    Path { path: PathBuf, topic: Option<String> },
}

/// Options shared by `record` and `replay`.
#[derive(Clone, Debug, Default)]
pub struct Output {
    pub path: PathBuf,
    pub mirror: Option<MirrorTarget>,
    /// Record wall-clock stage timings on `/run/timing`.
    pub timing: bool,
    /// Show a progress bar (only drawn on a terminal).
    pub progress: bool,
    /// The channels and frames written ([`Keep`]; default: all).
    pub keep: Keep,
}

/// What a run wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub path: PathBuf,
    pub frames: u32,
    pub stages: Vec<String>,
}

/// The built-in demo's clip: the synthetic sea filmed as water is, under an overcast sky with
/// whitecaps, by a camera 60° from the vertical looking 20° off the waves' run (what `vsph synth
/// --shading water --view-tilt 60 --wind-direction 20 --foam --noise 1.5` writes).
pub fn demo_spec() -> SynthSpec {
    let mut spec = SynthSpec::preset(Preset::Waves);
    spec.noise = 1.5;
    crate::synth::suite::filmed(spec, WaterLook::new(60.0, 0.0, Glitter::None, true), 20.0)
}

/// The scene of the built-in demo: the defaults (the light estimated from the frames), the
/// camera's view as the clip's `scene.toml` gives it, and a box of half the water's density
/// floating in the middle.
pub fn demo_scene() -> Scene {
    let mut scene = Scene::default();
    let spec = demo_spec();
    scene.sfs.view_azimuth_deg = crate::synth::camera_view(&spec);
    scene.solids.push(floating_box((spec.width, spec.height), [30.0, 30.0, 18.0]));
    scene
}

/// A box of `size` px and half the water's density, turned 10° about z, in the middle of a
/// `frame` (width, height) clip: the demo's solid, and the one `bench pipeline` adds.
pub fn floating_box(frame: (u32, u32), size: [f64; 3]) -> crate::scene::Solid {
    crate::scene::Solid {
        name: "box".into(),
        shape: crate::scene::SolidShape::Box,
        size: Some(size),
        radius: None,
        path: None,
        relative_density: 0.5,
        position: [f64::from(frame.0) / 2.0, f64::from(frame.1) / 2.0, 0.0],
        orientation_deg: [0.0, 0.0, 10.0],
        velocity: [0.0; 3],
        angular_velocity: [0.0; 3],
    }
}

/// Refuses a run whose outputs (`out`'s recording, its partial file and `.rrd`, and `more`)
/// would write over what it reads (`reads`) or over each other ([`crate::outputs`]).
pub fn check_output(out: &Output, reads: &[(&str, &std::path::Path)], more: &[(&str, &std::path::Path)]) -> Result<()> {
    let partial = partial_path(&out.path);
    let mut writes = vec![("--out", out.path.as_path()), ("its partial file", partial.as_path())];
    let partial_rrd = match &out.mirror {
        Some(MirrorTarget::Save(rrd)) => Some((rrd.as_path(), crate::log::mirror::partial_rrd(rrd))),
        _ => None,
    };
    if let Some((rrd, partial)) = &partial_rrd {
        if rrd.is_dir() {
            bail!("--rerun {} is a folder; a Rerun recording is written to a file", rrd.display());
        }
        writes.push(("--rerun", rrd));
        writes.push(("its partial file", partial.as_path()));
    }
    writes.extend_from_slice(more);
    Ok(crate::outputs::check_paths(reads, &writes)?)
}

fn open_recorder(out: &Output, fps: f64) -> Result<Recorder> {
    let mirror = out.mirror.as_ref().map(Mirror::open).transpose()?;
    let mut rec = Recorder::create(&out.path, fps, mirror)?;
    rec.set_record_timing(out.timing);
    Ok(rec)
}

/// Runs the stages in `stages` (each with its declared channels) over the rounds
/// `next_round` yields and records everything.
struct Runner {
    rec: Recorder,
    keep: Keep,
    stages: Vec<(&'static StageChannels, Box<dyn Stage>)>,
    frame: u32,
    /// Each stage's wall-clock time this round \[ms\] and the messages it handled.
    round_times: Vec<(&'static str, f64, u32)>,
}

impl Runner {
    /// Logs one message of stage `producer` (`None`: the runner's source) and delivers it to
    /// every other stage that consumes it.
    fn publish(&mut self, producer: Option<usize>, topic: &str, frame: u32, artifact: &Artifact) -> Result<()> {
        if self.keep.keeps(topic, frame) {
            self.rec.log(topic, frame, artifact)?;
        } else {
            self.rec.leave_out(topic);
        }
        self.deliver(producer, topic, frame, artifact)
    }

    /// Delivers a message to the stages that consume it, in pipeline order. Messages flow
    /// downstream, except the coupling's feedback edge: `/correct/nudge` (the forcing) or
    /// `/correct/state` (Algorithm 1's replaced state) goes back to the sph stage, which uses it
    /// in the next round.
    fn deliver(&mut self, producer: Option<usize>, topic: &str, frame: u32, artifact: &Artifact) -> Result<()> {
        for i in 0..self.stages.len() {
            if Some(i) == producer || !self.stages[i].0.consumes(topic) {
                continue;
            }
            let mut out = Outbox::default();
            let start = Instant::now();
            let name = self.stages[i].0.stage;
            self.stages[i]
                .1
                .on_message(topic, frame, artifact, &mut out)
                .with_context(|| format!("stage {name}, frame {frame}"))?;
            self.time(name, start);
            self.emit(i, out)?;
        }
        Ok(())
    }

    /// Adds the time since `start` to `stage`'s in this round.
    fn time(&mut self, stage: &'static str, start: Instant) {
        let ms = start.elapsed().as_secs_f64() * 1e3;
        match self.round_times.iter_mut().find(|t| t.0 == stage) {
            Some(t) => (t.1, t.2) = (t.1 + ms, t.2 + 1),
            None => self.round_times.push((stage, ms, 1)),
        }
    }

    /// Publishes what stage `i` emitted, refusing a topic it does not declare.
    fn emit(&mut self, i: usize, out: Outbox) -> Result<()> {
        for (t, f, a) in out.messages {
            let declared = self.stages[i].0;
            if declared.output(&t).is_none() {
                bail!("stage {} wrote `{t}`, a channel it does not declare (log::topics::PIPELINE)", declared.stage);
            }
            self.publish(Some(i), &t, f, &a)?;
        }
        Ok(())
    }

    /// Runs `round` as one atomic frame of the recording; `round` returns whether it had a
    /// frame to record (false at the end of the input: nothing is committed).
    fn round(&mut self, round: impl FnOnce(&mut Self) -> Result<bool>) -> Result<bool> {
        if interrupt::requested() {
            bail!("interrupted (Ctrl-C or a stop signal)");
        }
        match catch_unwind(AssertUnwindSafe(|| round(self))) {
            Ok(Ok(false)) => return Ok(false),
            Ok(r) => {
                r?;
            }
            Err(panic) => {
                let msg = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".into());
                bail!("internal error (panic) at frame {}: {msg}", self.frame);
            }
        }
        // Work cut short by a stop signal (a solver's iterations end early) is not a frame.
        if interrupt::requested() {
            bail!("interrupted (Ctrl-C or a stop signal)");
        }
        for (stage, ms, calls) in std::mem::take(&mut self.round_times) {
            self.rec.log_timing(self.frame, stage, ms, calls)?;
        }
        self.rec.commit_frame()?;
        self.frame += 1;
        Ok(true)
    }

    /// The last round: `last` (replay's copy of the recorded last round), then each stage in
    /// order emits what it still holds, delivered downstream before the next stage finishes.
    /// Then the file is finished: complete, or marked cut short for `cut_short` (a replay of a
    /// recording that was).
    fn finish(mut self, last: impl FnOnce(&mut Self) -> Result<()>, cut_short: Option<&str>) -> Result<()> {
        let result = self.round(|r| {
            last(r)?;
            for i in 0..r.stages.len() {
                let mut out = Outbox::default();
                let name = r.stages[i].0.stage;
                r.stages[i].1.finish(&mut out).with_context(|| format!("stage {name}, end of input"))?;
                r.emit(i, out)?;
            }
            Ok(true)
        });
        match (result, cut_short) {
            (Ok(_), None) => Ok(self.rec.finish().map(drop)?),
            (Ok(_), Some(reason)) => Ok(self.rec.finish_cut_short(reason).map(drop)?),
            (Err(e), _) => Err(self.fail(e)),
        }
    }

    /// On an error, keeps what was recorded (marked as cut short, beside the output path, which
    /// is left as it was) and says where.
    fn fail(self, e: anyhow::Error) -> anyhow::Error {
        let (frames, target_path) = (self.rec.frames_committed(), self.rec.path().to_path_buf());
        let target = target_path.display().to_string();
        let Runner { rec, stages, .. } = self;
        drop(stages);
        match rec.abandon(&format!("{e:#}")) {
            Ok(Some(kept)) => e.context(format!(
                "stopped; {} holds the {frames} completed rounds, one per input frame read (the later stages' outputs lag behind; {target} was not written)",
                kept.display()
            )),
            Ok(None) => e.context(format!("stopped before the first frame; {target} was not written")),
            Err(close) => {
                // A full disk fails the close as it failed the run: say it once.
                let run_failed_writing =
                    e.chain().any(|c| matches!(c.downcast_ref::<LogError>(), Some(LogError::Write { .. })));
                let also = if run_failed_writing { String::new() } else { format!(" ({:#})", anyhow!(close)) };
                let partial = partial_path(&target_path);
                if frames == 0 {
                    let _ = std::fs::remove_file(&partial);
                    return e.context(format!("stopped before the first frame; {target} was not written"));
                }
                let partial = partial.display();
                e.context(format!(
                    "stopped; {partial} could not be finished{also}: `vsph recover {partial} OUT` rewrites the \
                     frames it holds ({target} was not written)"
                ))
            }
        }
    }
}

fn build_stages(names: &[&str], scene: &Scene) -> Result<Vec<(&'static StageChannels, Box<dyn Stage>)>> {
    names
        .iter()
        .filter(|n| **n != "frames")
        .map(|n| {
            let channels = topics::stage_channels(n).ok_or_else(|| anyhow!("`{n}` declares no channels"))?;
            Ok((channels, stage::build(n, scene)?))
        })
        .collect()
}

/// Stages `record` runs: all available ones up to `until` (inclusive). The meshes are for the
/// render: with `render.enabled = false` they are built only when asked for by name
/// (`--until mesh`).
fn stages_until(until: Option<&str>, scene: &Scene) -> Result<Vec<&'static str>> {
    let last = match until {
        Some(u) => stage::index_of(u)?,
        None => STAGES.len() - 1,
    };
    let avail = stage::available(scene);
    let wanted = |s: &&str| *s != "mesh" || scene.render.enabled || until == Some("mesh");
    Ok(STAGES[..=last].iter().copied().filter(|s| avail.contains(s) && wanted(s)).collect())
}

fn open_source(input: &Input, scene: &Scene) -> Result<(Selected, String)> {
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
    Ok((Selected::new(src, v.first_frame, v.frame_count, v.stride), label))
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
}

/// `vsph record`: frames from `input` through the stages up to `until`, into `out`.
pub fn record(input: &Input, scene: &Scene, until: Option<&str>, out: &Output) -> Result<RunSummary> {
    if let Input::Path { path, .. } = input {
        check_output(out, &[("--input", path)], &[])?;
    }
    let (mut source, label) = open_source(input, scene)?;
    // Stages and the recorded scene see the frame rate the frames actually have.
    let mut scene = scene.clone();
    scene.video.fps = source.fps().unwrap_or(scene.video.fps);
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
    let names = stages_until(until, &scene)?;
    let stages = build_stages(&names, &scene)?;
    let rec = open_recorder(out, fps)?;
    log::info!("recording {label} at {fps} fps through {} into {}", names.join(", "), out.path.display());
    let mut runner = Runner { rec, keep: out.keep.clone(), stages, frame: 0, round_times: Vec::new() };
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
                if let Some(estimate) = &light {
                    r.publish(None, RECON_LIGHT, 0, &stage::stats_record(0, &estimate.values()))?;
                }
            }
            r.time("frames", start);
            for (topic, artifact) in &frame.truth {
                r.publish(None, topic, k, artifact)?;
            }
            r.publish(None, VIDEO_FRAME, k, &Artifact::Image(frame.image))?;
            Ok(true)
        });
        match result {
            Ok(true) => progress.tick(),
            Ok(false) => break,
            Err(e) => return Err(runner.fail(e)),
        }
    }
    progress.done();
    if runner.frame == 0 {
        let e = anyhow!("{} yielded no frames (check video.first_frame / frame_count / stride)", info.input);
        return Err(runner.fail(e));
    }
    let frames = runner.frame;
    runner.finish(|_| Ok(()), None)?;
    Ok(RunSummary { path: out.path.clone(), frames, stages: info.stages })
}

/// Refuses a replay scene that changes a table read first by a stage the replay copies instead
/// of re-running (a solid added to a replay from mesh once wrote a file whose meshes name a
/// solid its simulation never had): the copied channels would not be the ones that scene makes.
fn check_replay_scene(recorded: &Scene, scene: &Scene, rerun: &[&str]) -> Result<()> {
    let table = |s: &Scene| -> toml::Table { s.to_toml().parse().expect("a scene's TOML parses") };
    let (a, b) = (table(recorded), table(scene));
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    for key in keys.into_iter().filter(|k| a.get(*k) != b.get(*k)) {
        let reader = match key.as_str() {
            "video" => "frames",
            "solid" => "sph",
            // A preset is only the keys it sets, which are compared one by one.
            "preset" => continue,
            other => other,
        };
        if !rerun.contains(&reader) {
            bail!(
                "--scene changes [{key}], which stage {reader} reads, but this replay copies {reader}'s channels \
                 from the recording; replay --from {reader} (or earlier) to re-run it"
            );
        }
    }
    Ok(())
}

/// Which stages a replay re-runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplayMode<'a> {
    /// Re-run this stage and every stage after it.
    From(&'a str),
    /// Re-run only this stage.
    Only(&'a str),
}

/// `vsph replay`: re-runs stages of the recording `log` on its logged inputs, into `out`.
/// `scene` overrides the recorded scene when given.
pub fn replay(log: &std::path::Path, mode: ReplayMode, scene: Option<&Scene>, out: &Output) -> Result<RunSummary> {
    check_output(out, &[("the recording", log)], &[])?;
    let reader = LogReader::open(log)?;
    let mut info = reader.run_info()?;
    let recorded_scene =
        Scene::from_toml_str(&info.scene_toml).with_context(|| format!("the scene recorded in {}", log.display()))?;
    let mut scene = scene.cloned().unwrap_or_else(|| recorded_scene.clone());
    if scene.sfs.light.gradient().is_none() {
        // The light `record` estimated, as its scene recorded it.
        scene.sfs.light = recorded_scene.sfs.light;
    }
    let recorded: Vec<&str> = info.stages.iter().map(String::as_str).collect();
    let (name, only) = match mode {
        ReplayMode::From(n) => (n, false),
        ReplayMode::Only(n) => (n, true),
    };
    let first = stage::index_of(name)?;
    let rerun: Vec<&'static str> = STAGES
        .iter()
        .enumerate()
        .filter(|(i, s)| recorded.contains(s) && (*i == first || (!only && *i > first)))
        .map(|(_, s)| *s)
        .collect();
    if !rerun.contains(&name) {
        bail!("{} did not record stage `{name}` (recorded: {})", log.display(), info.stages.join(", "));
    }
    if !rerun.contains(&"frames") {
        // The frames are copied: their rate and range are the recording's, and a scene given
        // for the replay whose [video] asks others (not the defaults') is refused, not ignored.
        let asked = scene.video != Scene::default().video;
        if asked && scene.video != recorded_scene.video {
            bail!(
                "the scene's [video] differs from the one {} was recorded with; a replay copies the recorded frames (their rate, range and scale), so give the recorded [video] or record again",
                log.display()
            );
        }
        scene.video = recorded_scene.video.clone();
    }
    check_replay_scene(&recorded_scene, &scene, &rerun)?;
    let stages = build_stages(&rerun, &scene)?;
    info.scene_toml = scene.to_toml();
    let partial = reader.partial_channels()?;
    check_inputs_whole(&partial, &rerun, &stages, log)?;
    // A recording cut short before a stage's inputs were written gives it nothing to run on.
    if let Some((first, _)) = stages.first().filter(|_| !rerun.contains(&"frames")) {
        let fed = reader.channels().iter().any(|c| {
            c.message_count > 0
                && first.consumes(&c.topic)
                && topics::producer(&c.topic).is_none_or(|p| !rerun.contains(&p))
        });
        if !fed {
            bail!(
                "{} holds nothing stage {} reads (it was cut short before the stages ahead of it wrote a frame); nothing to replay",
                log.display(),
                first.stage
            );
        }
    }
    let rec = open_recorder(out, info.fps)?;
    let mut runner = Runner { rec, keep: out.keep.clone(), stages, frame: 0, round_times: Vec::new() };
    let frames_rerun = rerun.contains(&"frames");
    // The frame count from the (CRC-checked) statistics; the rounds are read one at a time.
    let frames = reader.channels().iter().find(|c| c.topic == VIDEO_FRAME).map_or(0, |c| c.message_count) as u32;
    // The recording's last round (after the last input frame) is replayed with the stages' own.
    let finish_time = crate::log::recorder::frame_time_ns(frames, info.fps);
    let mut last = Vec::new();
    let schemas: std::collections::BTreeMap<String, _> =
        reader.channels().into_iter().filter_map(|c| reader.channel_schema(&c.topic).map(|s| (c.topic, s))).collect();
    // One recorded round: copy what is not re-run (byte for byte), re-publish the frames
    // stage's messages when it re-runs, and deliver inputs to the stages that re-run.
    let copy_round = |r: &mut Runner, group: &[crate::log::reader::RawMessage]| -> Result<()> {
        for m in group {
            let producer = topics::producer(&m.topic);
            if m.topic == topics::RUN_TIMING || producer.is_some_and(|p| rerun.contains(&p) && p != "frames") {
                continue; // recomputed by the stages that run (timings too)
            }
            if m.topic == RUN_INFO {
                r.publish(None, RUN_INFO, m.frame, &Artifact::Json(serde_json::to_value(&info)?))?;
                continue;
            }
            let decode = |kind: &ChannelKind| -> Result<Artifact> {
                let (schema, _) = &schemas[&m.topic];
                crate::log::codec::decode(kind, &schema.name, &m.data)
                    .with_context(|| format!("{}: {}, frame {}", log.display(), m.topic, m.frame))
            };
            let kind = topics::kind_of(&m.topic);
            let consumed = r.stages.iter().any(|s| s.0.consumes(&m.topic));
            match kind {
                Some(kind) if frames_rerun && producer == Some("frames") => {
                    reader.check_channel(&m.topic, &kind)?;
                    r.publish(None, &m.topic, m.frame, &decode(&kind)?)?;
                }
                _ => {
                    let (schema, encoding) = &schemas[&m.topic];
                    if r.keep.keeps(&m.topic, m.frame) {
                        r.rec.log_encoded(&m.topic, schema, encoding, m.frame, m.log_time, &m.data)?;
                    } else {
                        r.rec.leave_out(&m.topic);
                    }
                    // A copy of what the recording left out lacks it in the new file too.
                    if partial.contains(&m.topic) {
                        r.rec.leave_out(&m.topic);
                    }
                    if let (Some(kind), true) = (kind, consumed) {
                        r.deliver(None, &m.topic, m.frame, &decode(&kind)?)?;
                    }
                }
            }
        }
        Ok(())
    };
    let progress = Progress::new(out.progress, Some(u64::from(frames)), "replaying");
    for group in reader.stream_rounds()? {
        let group = match group {
            Ok(g) if g[0].publish_time == finish_time => {
                last = g;
                continue;
            }
            Ok(g) => g,
            Err(e) => return Err(runner.fail(e.into())),
        };
        let result = runner.round(|r| copy_round(r, &group).map(|()| true));
        match result {
            Ok(_) => progress.tick(),
            Err(e) => return Err(runner.fail(e)),
        }
    }
    progress.done();
    // A recording cut short (or recovered) has no last round; its replay is cut short as well.
    let cut_short = match reader.status()? {
        Some(st) if st.get("status").map(String::as_str) == Some("cut short") => Some(format!(
            "replayed from {}, which was cut short: {}",
            log.display(),
            st.get("reason").map_or("no reason given", String::as_str)
        )),
        _ => None,
    };
    runner.finish(|r| copy_round(r, &last), cut_short.as_deref())?;
    // The frames the re-run stages wrote: the most messages of a channel they produce (fewer
    // than the recording's frames where it was cut short before a stage's lag was made up).
    let written = LogReader::open(&out.path)?
        .channels()
        .iter()
        .filter(|c| topics::producer(&c.topic).is_some_and(|p| rerun.contains(&p)))
        .map(|c| c.message_count as u32)
        .max()
        .unwrap_or(0);
    Ok(RunSummary { path: out.path.clone(), frames: written, stages: rerun.iter().map(|s| s.to_string()).collect() })
}

/// Refuses a replay whose re-run stages would read a channel the recording left out (wholly or
/// at some frames, [`Keep`]), naming the stage to replay from instead.
fn check_inputs_whole(
    partial: &[String],
    rerun: &[&str],
    stages: &[(&'static StageChannels, Box<dyn Stage>)],
    log: &std::path::Path,
) -> Result<()> {
    for (declared, _) in stages {
        for t in partial {
            let Some(producer) = topics::producer(t).filter(|p| !rerun.contains(p)) else { continue };
            if declared.consumes(t) {
                bail!(
                    "{} does not hold {t} at every frame (the recording left it out), and stage {} reads it; \
                     `vsph replay --from {producer}` regenerates it",
                    log.display(),
                    declared.stage
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::artifact::RgbImage;

    /// Run as sfs, writing clean's channel.
    struct Stray;

    impl Stage for Stray {
        fn on_message(
            &mut self,
            _topic: &str,
            frame: u32,
            _artifact: &Artifact,
            out: &mut Outbox,
        ) -> Result<(), crate::stages::StageError> {
            out.push(topics::RECON_HEIGHT, frame, Artifact::Json(serde_json::json!({})));
            Ok(())
        }
    }

    #[test]
    fn a_stage_that_writes_an_undeclared_channel_is_stopped_by_name() {
        let dir = std::env::temp_dir().join(format!("vsph-undeclared-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let rec = Recorder::create(&dir.join("run.mcap"), 25.0, None).unwrap();
        let sfs = topics::stage_channels("sfs").unwrap();
        let stages: Vec<(_, Box<dyn Stage>)> = vec![(sfs, Box::new(Stray))];
        let mut runner = Runner { rec, keep: Keep::default(), stages, frame: 0, round_times: Vec::new() };
        let image = Artifact::Image(RgbImage { width: 1, height: 1, data: vec![0; 3] });
        let err = runner.round(|r| r.publish(None, VIDEO_FRAME, 0, &image).map(|()| true)).unwrap_err();
        let message = format!("{err:#}");
        assert!(message.contains("stage sfs wrote `/recon/height`, a channel it does not declare"), "{message}");
        drop(runner);
        std::fs::remove_dir_all(&dir).ok();
    }
}

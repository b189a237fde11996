//! `vsph bench pipeline`: every stage of the recorded pipeline, per video frame, in one run —
//! the figure beside the paper's Table 1 (reconstruction and SPH per frame). The clip is
//! synthetic waves of the chosen size (the paper's 352×288 by default) or the user's; the scene
//! is the user's or the default one (what a user with their own clip gets) with a floating box
//! of half the water's density in the middle when it has no solid. The run is a real `record`
//! with timings into a temporary file; `/run/timing` (one record per stage and frame) is read
//! back, and each stage's figure is its median over the frames after the warm-up ones.

use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use vsph::log::codec::ChannelKind;
use vsph::log::reader::LogReader;
use vsph::log::records::{FrameStats, Timing};
use vsph::log::topics::{self, RUN_TIMING, SPH_STATE, StageId};
use vsph::pipeline::{self, Input, Output};
use vsph::scene::Scene;
use vsph::synth::{Preset, SynthSpec};

/// The median of `ms` (0 for none).
pub(super) fn median(mut ms: Vec<f64>) -> f64 {
    ms.sort_by(f64::total_cmp);
    ms.get(ms.len() / 2).copied().unwrap_or(0.0)
}

/// One stage's time per video frame.
#[derive(Clone, Debug)]
pub struct StageRow {
    pub stage: String,
    /// Median over the timed frames \[ms\].
    pub median_ms: f64,
    /// Messages the stage handled per frame (sph and correct are fed twice).
    pub calls: f64,
}

#[derive(Clone, Debug)]
pub struct PipelineReport {
    pub input: String,
    pub width: u32,
    pub height: u32,
    /// Frames timed (after the warm-up).
    pub frames: usize,
    pub threads: usize,
    pub rows: Vec<StageRow>,
    /// Median over the timed frames of the sum over stages \[ms\].
    pub total_ms: f64,
    /// Simulated fluid particles at the last frame.
    pub particles: Option<f64>,
}

/// Records `frames + warmup` frames of `clip` (synthetic waves of `size` if `None`) with
/// `scene` and timings into `work`, and reports the medians of the last `frames`.
pub fn pipeline(
    clip: Option<&Path>,
    scene: &Scene,
    size: (u32, u32),
    frames: u32,
    warmup: u32,
    work: &Path,
) -> Result<PipelineReport> {
    let out = PathBuf::from(work).join("bench-pipeline.mcap");
    record_timed(clip, false, scene, size, frames + warmup, &out)?;
    let report = read_report(&out, warmup..warmup + frames);
    let _ = std::fs::remove_file(&out);
    report
}

/// Records `frames` frames of `clip` (if `None`, synthetic waves of `size`: lit by their own
/// light, or with `water` a sea filmed as water is, [`vsph::synth::suite::bench_water`]) with
/// `scene`, a floating box added when it has none, and timings, to `out`.
pub fn record_timed(
    clip: Option<&Path>,
    water: bool,
    scene: &Scene,
    size: (u32, u32),
    frames: u32,
    out: &Path,
) -> Result<()> {
    let mut scene = scene.clone();
    scene.video.first_frame = 0;
    scene.video.frame_count = frames;
    let input = match clip {
        Some(path) => Input::Path { path: path.to_path_buf(), topic: None },
        None => {
            let mut spec = SynthSpec::preset(Preset::Waves);
            (spec.width, spec.height, spec.frames) = (size.0, size.1, frames);
            if water {
                spec = vsph::synth::suite::bench_water(spec);
            }
            scene.sfs.light = vsph::synth::scene_light(&spec);
            Input::Synth(spec)
        }
    };
    let output = Output { path: out.to_path_buf(), timing: true, progress: true, ..Output::default() };
    if scene.solids.is_empty() {
        // The frame size is known once the clip is open; a synthetic one has it already.
        let (w, h) = match &input {
            Input::Synth(s) => (s.width, s.height),
            _ => vsph::video::open(clip.expect("a clip"), None)?
                .next_frame()?
                .map_or((0, 0), |f| (f.image.width, f.image.height)),
        };
        // A tenth of the frame wide.
        let side = f64::from(w.min(h)) / 10.0;
        scene.solids.push(pipeline::floating_box((w, h), [side, side, 0.6 * side]));
    }
    pipeline::record(&input, &scene, None, &output).context("the benchmarked run")?;
    Ok(())
}

/// The statistic `name` of the last record of the `/…/stats` channel `topic` (none where the
/// recording holds no such record).
pub(super) fn last_stat(log: &LogReader, topic: &str, name: &str) -> Option<f64> {
    log.stream_decoded(topic, &ChannelKind::Json(topics::FRAME_STATS_SCHEMA))
        .ok()
        .and_then(|s| s.filter_map(|(_, a)| a.ok()).last())
        .and_then(|a| FrameStats::from_artifact(&a)?.get(name))
}

/// One `/run/timing` record: frame, milliseconds, calls.
type FrameTime = (u32, f64, f64);

/// Per-stage medians of `/run/timing` over the rounds `timed` (the end-of-input round, where
/// the lagging stages flush, is not one), stages in pipeline order.
pub fn read_report(path: &Path, timed: std::ops::Range<u32>) -> Result<PipelineReport> {
    let log = LogReader::open(path)?;
    let info = log.run_info()?;
    let kind = topics::kind_of(RUN_TIMING).expect("a declared channel");
    let mut stages: Vec<(String, Vec<FrameTime>)> = Vec::new();
    for (frame, record) in log.stream_decoded(RUN_TIMING, &kind)? {
        let Some(t) = Timing::from_artifact(&record?) else { continue };
        let row = (frame, t.milliseconds, f64::from(t.calls));
        match stages.iter_mut().find(|s| s.0 == t.stage) {
            Some(s) => s.1.push(row),
            None => stages.push((t.stage, vec![row])),
        }
    }
    let rank = |stage: &str| stage.parse::<StageId>().map_or(0, |s| s as usize + 1);
    stages.sort_by_key(|s| rank(&s.0));
    let timed = |rows: &[FrameTime]| rows.iter().filter(|r| timed.contains(&r.0)).copied().collect::<Vec<_>>();
    let mut per_frame_total = std::collections::BTreeMap::<u32, f64>::new();
    let rows = stages
        .iter()
        .map(|(stage, rows)| {
            let rows = timed(rows);
            for r in &rows {
                *per_frame_total.entry(r.0).or_default() += r.1;
            }
            let calls = rows.iter().map(|r| r.2).sum::<f64>() / rows.len().max(1) as f64;
            StageRow { stage: stage.clone(), median_ms: median(rows.iter().map(|r| r.1).collect()), calls }
        })
        .collect();
    let stats = format!("{SPH_STATE}/stats");
    let particles = last_stat(&log, &stats, "particles");
    Ok(PipelineReport {
        input: info.input,
        width: info.width,
        height: info.height,
        frames: per_frame_total.len(),
        threads: rayon::current_num_threads(),
        rows,
        total_ms: median(per_frame_total.into_values().collect()),
        particles,
    })
}

impl fmt::Display for PipelineReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "pipeline on {} ({}x{}), median of {} frames, {} threads",
            self.input, self.width, self.height, self.frames, self.threads
        )?;
        if let Some(n) = self.particles {
            writeln!(f, "simulated particles: {n:.0}")?;
        }
        writeln!(f, "{:<10} {:>12} {:>8}", "stage", "ms/frame", "calls")?;
        for r in &self.rows {
            writeln!(f, "{:<10} {:>12.1} {:>8.1}", r.stage, r.median_ms, r.calls)?;
        }
        writeln!(f, "{:<10} {:>12.1}", "total", self.total_ms)
    }
}

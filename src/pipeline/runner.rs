//! One run's rounds: each input frame's messages logged, delivered to the stages that consume
//! them in pipeline order, and committed to the file together; the stages a run needs, built
//! from the scene.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};

use super::interrupt;
use crate::artifact::Artifact;
use crate::log::error::LogError;
use crate::log::recorder::{Recorder, partial_path};
use crate::log::retention::Retention;
use crate::log::topics::{StageChannels, StageId};
use crate::scene::Scene;
use crate::stages as stage;
use crate::stages::{Outbox, Stage};

/// Runs the stages in `stages` (each with its declared channels) over the rounds
/// `next_round` yields and records everything.
pub(super) struct Runner {
    pub(super) rec: Recorder,
    pub(super) keep: Retention,
    pub(super) stages: Vec<(&'static StageChannels, Box<dyn Stage>)>,
    pub(super) frame: u32,
    /// Each stage's wall-clock time this round \[ms\] and the messages it handled.
    pub(super) round_times: Vec<(&'static str, f64, u32)>,
    /// The rounds the file holds (`None`: all); the others run for the stages' sake and are
    /// dropped (a shard's warm-up, [`super::shard`]).
    pub(super) kept: Option<std::ops::Range<u32>>,
}

impl Runner {
    /// Logs one message of stage `producer` (`None`: the runner's source) and delivers it to
    /// every other stage that consumes it.
    pub(super) fn publish(
        &mut self,
        producer: Option<usize>,
        topic: &str,
        frame: u32,
        artifact: &Artifact,
    ) -> Result<()> {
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
    pub(super) fn deliver(
        &mut self,
        producer: Option<usize>,
        topic: &str,
        frame: u32,
        artifact: &Artifact,
    ) -> Result<()> {
        for i in 0..self.stages.len() {
            if Some(i) == producer || !self.stages[i].0.consumes(topic) {
                continue;
            }
            let mut out = Outbox::default();
            let start = Instant::now();
            let name = self.stages[i].0.stage.name();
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
    pub(super) fn time(&mut self, stage: &'static str, start: Instant) {
        let ms = start.elapsed().as_secs_f64() * 1e3;
        match self.round_times.iter_mut().find(|t| t.0 == stage) {
            Some(t) => (t.1, t.2) = (t.1 + ms, t.2 + 1),
            None => self.round_times.push((stage, ms, 1)),
        }
    }

    /// Publishes what stage `i` emitted, refusing a topic it does not declare.
    pub(super) fn emit(&mut self, i: usize, out: Outbox) -> Result<()> {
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
    pub(super) fn round(&mut self, round: impl FnOnce(&mut Self) -> Result<bool>) -> Result<bool> {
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
        if self.kept.as_ref().is_none_or(|k| k.contains(&self.frame)) {
            self.rec.commit_frame()?;
        } else {
            self.rec.skip_round();
        }
        self.frame += 1;
        Ok(true)
    }

    /// Passes over a round without running it (a shard's rounds beyond its range and warm-up).
    pub(super) fn skip(&mut self) {
        self.rec.skip_round();
        self.frame += 1;
    }

    /// The last round: `last` (replay's copy of the recorded last round), then each stage in
    /// order emits what it still holds, delivered downstream before the next stage finishes.
    /// Then the file is finished: complete, or marked cut short for `cut_short` (a replay of a
    /// recording that was).
    pub(super) fn finish(mut self, last: impl FnOnce(&mut Self) -> Result<()>, cut_short: Option<&str>) -> Result<()> {
        let result = self.round(|r| {
            last(r)?;
            for i in 0..r.stages.len() {
                let mut out = Outbox::default();
                let name = r.stages[i].0.stage.name();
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
    pub(super) fn fail(self, e: anyhow::Error) -> anyhow::Error {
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

pub(super) fn build_stages(stages: &[StageId], scene: &Scene) -> Result<Vec<(&'static StageChannels, Box<dyn Stage>)>> {
    let mut built = Vec::new();
    for &s in stages {
        if let Some(stage) = stage::build(s, scene)? {
            built.push((s.channels(), stage));
        }
    }
    Ok(built)
}

/// Stages `record` runs: all available ones up to `until` (inclusive). The meshes are for the
/// render: with `render.enabled = false` they are built only when asked for by name
/// (`--until mesh`).
pub(super) fn stages_until(until: Option<StageId>, scene: &Scene) -> Vec<StageId> {
    let last = until.unwrap_or(StageId::Render);
    let wanted = |s: StageId| s != StageId::Mesh || scene.render.enabled || until == Some(StageId::Mesh);
    stage::available(scene).into_iter().filter(|&s| s <= last && wanted(s)).collect()
}

//! `replay`: a recording's channels copied byte for byte for the stages not re-run, and the
//! others re-run on exactly the logged inputs.

use anyhow::bail;
use anyhow::{Context, Result};

use super::runner::{Runner, build_stages};
use super::shard;
use super::{Output, RunSummary, check_output, open_recorder};
use crate::artifact::Artifact;
use crate::log::codec::ChannelKind;
use crate::log::mirror::Layout;
use crate::log::reader::LogReader;
use crate::log::topics::{self, RUN_INFO, StageChannels, StageId, VIDEO_FRAME};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::stages::Stage;

/// Refuses a replay scene that changes a table read first by a stage the replay copies instead
/// of re-running (a solid added to a replay from mesh once wrote a file whose meshes name a
/// solid its simulation never had): the copied channels would not be the ones that scene makes.
fn check_replay_scene(recorded: &Scene, scene: &Scene, rerun: &[StageId]) -> Result<()> {
    let table = |s: &Scene| -> toml::Table { s.to_toml().parse().expect("a scene's TOML parses") };
    let (a, b) = (table(recorded), table(scene));
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    for key in keys.into_iter().filter(|k| a.get(*k) != b.get(*k)) {
        let reader = match key.as_str() {
            "video" => StageId::Frames,
            "solid" => StageId::Sph,
            // A preset is only the keys it sets, which are compared one by one.
            "preset" => continue,
            other => other.parse().with_context(|| format!("the scene's table [{other}]"))?,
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
pub enum ReplayMode {
    /// Re-run this stage and every stage after it.
    From(StageId),
    /// Re-run only this stage.
    Only(StageId),
}

/// `vsph replay`: re-runs stages of the recording `log` on its logged inputs, into `out`.
/// `scene` overrides the recorded scene when given. With `out.shard` (a..b) the file is the
/// shard of those input frames' rounds ([`super::shard`]).
pub fn replay(log: &std::path::Path, mode: ReplayMode, scene: Option<&Scene>, out: &Output) -> Result<RunSummary> {
    check_output(out, &[("the recording", log)], &[])?;
    let frames_range = out.shard.clone();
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
    let (first, only) = match mode {
        ReplayMode::From(s) => (s, false),
        ReplayMode::Only(s) => (s, true),
    };
    let rerun: Vec<StageId> = StageId::ALL
        .into_iter()
        .filter(|s| recorded.contains(&s.name()) && (*s == first || (!only && *s > first)))
        .collect();
    if !rerun.contains(&first) {
        let name = first.name();
        bail!("{} did not record stage `{name}` (recorded: {})", log.display(), info.stages.join(", "));
    }
    if !rerun.contains(&StageId::Frames) {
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
    if let Some((first, _)) = stages.first().filter(|_| !rerun.contains(&StageId::Frames)) {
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
    let layout = Layout {
        name: format!("{} (replayed from {first})", info.input),
        meshes: recorded.contains(&StageId::Mesh.name()),
        plate: recorded_scene.video.camera.is_some(),
    };
    // The frame count from the (CRC-checked) statistics; the rounds are read one at a time.
    let frames = reader.channels().iter().find(|c| c.topic == VIDEO_FRAME).map_or(0, |c| c.message_count) as u32;
    let plan = frames_range.as_ref().map(|range| shard::Plan::new(range, Some(frames), &rerun)).transpose()?;
    let mut rec = open_recorder(out, info.fps, &layout)?;
    if let Some(range) = &frames_range {
        shard::mark(&mut rec, range, range.end == frames, &info)?;
    }
    let kept = plan.as_ref().map(|p| p.kept.clone());
    let mut runner = Runner { rec, keep: out.keep.clone(), stages, frame: 0, round_times: Vec::new(), kept };
    let frames_rerun = rerun.contains(&StageId::Frames);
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
            if m.topic == topics::RUN_TIMING || producer.is_some_and(|p| rerun.contains(&p) && p != StageId::Frames) {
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
                Some(kind) if frames_rerun && producer == Some(StageId::Frames) => {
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
        // The round the group was published in: a shard passes over those it does not run.
        let Some(round) = crate::log::recorder::round_of(group[0].publish_time, info.fps) else {
            let e = anyhow::anyhow!("{}: a round published off the clock of {} fps", log.display(), info.fps);
            return Err(runner.fail(e));
        };
        while runner.frame < round {
            runner.skip();
        }
        if plan.as_ref().is_some_and(|p| !p.runs(round)) {
            runner.skip();
            continue;
        }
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
/// at some frames, [`Retention`](crate::log::retention::Retention)), naming the stage to replay from instead.
fn check_inputs_whole(
    partial: &[String],
    rerun: &[StageId],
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

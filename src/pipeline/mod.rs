//! The pipeline runner (paper Algorithm 1 as a log-centred dataflow): `record` reads the input
//! frame by frame and pushes every message through the stages in order; `replay` takes its
//! input from a recording, copies the channels of the stages it does not re-run byte for byte,
//! and re-runs the others on exactly the logged inputs.
//!
//! Each input frame is one round: every message of the round is logged, delivered to the stages
//! that consume it, and committed to the file together. Ctrl-C, a stage error or a panic ends
//! the run after the last completed round; the file is finished and the error reported.

pub mod clip;
mod demo;
pub mod interrupt;
mod record;
mod replay;
mod runner;
pub mod shard;

pub use demo::{demo_scene, demo_spec, floating_box};
pub use record::{LIGHT_FRAMES, count_frames, record};
pub use replay::{ReplayMode, replay};

use std::path::PathBuf;

use anyhow::{Result, bail};

use crate::log::mirror::{Layout, Mirror, MirrorTarget};
use crate::log::recorder::{Recorder, partial_path};
use crate::log::retention::Retention;
use crate::synth::SynthSpec;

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
    /// The channels and frames written ([`Retention`]; default: all).
    pub keep: Retention,
    /// Only the rounds of these input frames: a shard of the run ([`shard`]).
    pub shard: Option<std::ops::Range<u32>>,
}

/// What a run wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub path: PathBuf,
    pub frames: u32,
    pub stages: Vec<String>,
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

/// The recording at `out`, mirrored as `layout` when `out` asks for a mirror.
fn open_recorder(out: &Output, fps: f64, layout: &Layout) -> Result<Recorder> {
    let mirror = out.mirror.as_ref().map(|target| Mirror::open(target, layout)).transpose()?;
    let mut rec = Recorder::create(&out.path, fps, mirror)?;
    rec.set_record_timing(out.timing);
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::runner::Runner;
    use super::*;
    use crate::artifact::{Artifact, RgbImage};
    use crate::log::topics::{self, VIDEO_FRAME};
    use crate::stages::{Outbox, Stage};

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
        let sfs = topics::StageId::Sfs.channels();
        let stages: Vec<(_, Box<dyn Stage>)> = vec![(sfs, Box::new(Stray))];
        let mut runner =
            Runner { rec, keep: Retention::default(), stages, frame: 0, round_times: Vec::new(), kept: None };
        let image = Artifact::Image(RgbImage { width: 1, height: 1, data: vec![0; 3] });
        let err = runner.round(|r| r.publish(None, VIDEO_FRAME, 0, &image).map(|()| true)).unwrap_err();
        let message = format!("{err:#}");
        assert!(message.contains("stage sfs wrote `/recon/height`, a channel it does not declare"), "{message}");
        drop(runner);
        std::fs::remove_dir_all(&dir).ok();
    }
}

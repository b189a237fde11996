//! Shards of a replay by frame: `vsph replay --frames a..b` writes the rounds of input frames
//! a to b − 1 (and the last round, after the input, when b is the last frame) of the replay the
//! whole range would write, byte for byte, so that `vsph merge` joins the shards of a run into
//! that file (`crate::log::merge`, whose status keys a shard's file carries; docs/scaling.md).
//!
//! A round is what the stages published while one input frame was read: frame k's mesh is
//! published in the round of frame k + 2, after the velocity's and the volume's lag of two
//! frames (ARCHITECTURE.md, "Recordings on disk"). A shard therefore runs its stages on more
//! rounds than it keeps: round 0 (the run's once-channels, `/run/info`, and the first frame the
//! river bed is laid under) and the [`WARM_UP`] rounds before a, whose outputs it drops. A
//! stage whose output depends on every frame before it cannot shard this way: the simulation
//! (`sph`) and the correction carry their state from frame to frame, and are refused.

use std::ops::Range;

use anyhow::{Result, bail};

use crate::log::merge;
pub use crate::log::merge::parse_range;
use crate::log::reader::RunInfo;
use crate::log::recorder::Recorder;
use crate::log::topics::StageId;

/// Rounds a shard runs before its first: a kept round a holds the velocity of frame a − 2 (the
/// velocity and the volume lag two rounds), which reads the heights of frames a − 3 to a − 1.
pub const WARM_UP: u32 = 3;

/// Marks the file `rec` writes as the shard of input frames `frames` of the run `info`,
/// `ends` when it holds the run's last frame (the status keys of [`merge`]).
pub fn mark(rec: &mut Recorder, frames: &Range<u32>, ends: bool, info: &RunInfo) -> Result<()> {
    rec.mark(merge::SHARD_FRAMES, &format!("{}..{}", frames.start, frames.end));
    rec.mark(merge::SHARD_ENDS_RUN, if ends { "yes" } else { "no" });
    rec.mark(merge::SHARD_RUN, &serde_json::to_string(info)?);
    Ok(())
}

/// Whether a stage's output for a frame depends only on the frames within [`WARM_UP`] of it
/// (and on the first): the stages a shard may re-run.
pub fn frame_local(stage: StageId) -> bool {
    !matches!(stage, StageId::Sph | StageId::Correct)
}

/// What a shard of `range` out of `frames` input frames does with each round.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plan {
    /// The rounds the shard's file holds: its frames' rounds, and the last round (the stages'
    /// end of input) when it holds the last frame.
    pub kept: Range<u32>,
    /// The first round it runs (its warm-up's); round 0 also runs.
    pub start: u32,
}

impl Plan {
    /// The plan of the shard of `range` out of `frames` (`None`: a recording's, whose input's
    /// length is known when it ends), refused when it reaches beyond the frames or when a stage
    /// in `stages` cannot shard.
    pub fn new(range: &Range<u32>, frames: Option<u32>, stages: &[StageId]) -> Result<Self> {
        if let Some(frames) = frames.filter(|&f| range.end > f) {
            bail!("--frames {}..{} reaches beyond the recording's {frames} frames", range.start, range.end);
        }
        if let Some(s) = stages.iter().find(|s| !frame_local(**s)) {
            bail!(
                "stage {s} carries its state from frame to frame and cannot re-run on a frame range; shard the stages \
                 after it (replay --from mesh) or the reconstruction's (record --until volume --frames a..b)"
            );
        }
        let end = if Some(range.end) == frames { range.end + 1 } else { range.end };
        Ok(Self { kept: range.start..end, start: range.start.saturating_sub(WARM_UP) })
    }

    /// Whether round `r` runs (kept, warm-up, or round 0).
    pub fn runs(&self, r: u32) -> bool {
        r == 0 || r >= self.start
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_keeps_its_rounds_and_warms_up_on_those_before() {
        let plan = Plan::new(&(5..8), Some(12), &[StageId::Mesh, StageId::Render]).unwrap();
        assert_eq!(plan, Plan { kept: 5..8, start: 2 });
        assert!(plan.runs(0) && !plan.runs(1) && plan.runs(2) && plan.runs(11));
        // The last shard keeps the last round, the stages' end of input.
        assert_eq!(Plan::new(&(8..12), Some(12), &[StageId::Mesh]).unwrap().kept, 8..13);
        assert_eq!(Plan::new(&(0..4), Some(12), &[StageId::Sfs]).unwrap().start, 0);
        // A recording's shard learns whether it ends the run when its input ends.
        assert_eq!(Plan::new(&(8..12), None, &[StageId::Volume]).unwrap().kept, 8..12);
        let beyond = Plan::new(&(8..13), Some(12), &[StageId::Mesh]).unwrap_err().to_string();
        assert!(beyond.contains("12 frames"), "{beyond}");
        for s in [StageId::Sph, StageId::Correct] {
            let e = Plan::new(&(0..4), Some(12), &[StageId::Volume, s]).unwrap_err().to_string();
            assert!(e.contains(&format!("stage {s} carries")), "{e}");
        }
    }
}

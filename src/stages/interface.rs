//! The interface a stage implements to plug into the runner, and what it emits through.

use anyhow::Result;

use crate::artifact::Artifact;

/// Messages a stage emits while handling one input.
#[derive(Default)]
pub struct Outbox {
    pub messages: Vec<(String, u32, Artifact)>,
}

impl Outbox {
    pub fn push(&mut self, topic: impl Into<String>, frame: u32, artifact: Artifact) {
        self.messages.push((topic.into(), frame, artifact));
    }
}

/// A `vsph.FrameStats` record of named per-frame statistics, for `/<topic>/stats`.
pub fn stats_record(frame: u32, values: &[(&str, f64)]) -> Artifact {
    let map: serde_json::Map<String, serde_json::Value> =
        values.iter().map(|(k, v)| (k.to_string(), serde_json::json!(v))).collect();
    Artifact::Json(serde_json::json!({ "frame": frame, "stats": map }))
}

/// A processing stage. Its name and channels are its entry in `log::topics::PIPELINE`, which
/// the runner holds beside it.
pub trait Stage {
    /// Handles one logged message of an input topic.
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()>;
    /// End of input: emit whatever waits for a later frame (nothing, for most stages).
    fn finish(&mut self, _out: &mut Outbox) -> Result<()> {
        Ok(())
    }
}

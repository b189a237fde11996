//! The recording's JSON records that are tables of numbers, one type each, written by the stages
//! and the recorder and read back by `inspect`, the Rerun mirror, the report, the benchmarks and
//! the tests:
//!
//! - [`FrameStats`] (`vsph.FrameStats`, on every `/<topic>/stats` channel and `/recon/light/stats`):
//!   a stage's named statistics of one frame, `{"frame": k, "stats": {name: value, …}}`, the names
//!   in sorted order; a value that is not finite is written as `null` and reads back as NaN;
//! - [`Timing`] (`vsph.Timing`, on `/run/timing`): a stage's wall-clock time on one frame,
//!   `{"frame", "stage", "milliseconds", "calls"}`.

use std::collections::BTreeMap;

use serde_json::{Value, json};

use crate::artifact::Artifact;

/// A stage's named statistics of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameStats {
    pub frame: u32,
    /// By name, in sorted order (of a name given twice, the last value).
    pub values: Vec<(String, f64)>,
}

impl FrameStats {
    pub fn new(frame: u32, values: &[(&str, f64)]) -> Self {
        let sorted: BTreeMap<&str, f64> = values.iter().copied().collect();
        Self { frame, values: sorted.into_iter().map(|(k, v)| (k.to_string(), v)).collect() }
    }

    /// The value named `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.values.binary_search_by(|(k, _)| k.as_str().cmp(name)).ok().map(|i| self.values[i].1)
    }

    /// The record as JSON.
    pub fn to_json(&self) -> Value {
        let stats: serde_json::Map<String, Value> = self.values.iter().map(|(k, v)| (k.clone(), json!(v))).collect();
        json!({ "frame": self.frame, "stats": stats })
    }

    /// The record in `v`, if it is one (a `stats` object; a missing frame reads as 0).
    pub fn from_json(v: &Value) -> Option<Self> {
        let stats = v.get("stats")?.as_object()?;
        let frame = v.get("frame").and_then(Value::as_u64).unwrap_or(0) as u32;
        let values = stats.iter().map(|(k, x)| (k.clone(), x.as_f64().unwrap_or(f64::NAN))).collect();
        Some(Self { frame, values })
    }

    /// The record an artifact holds, if it holds one.
    pub fn from_artifact(a: &Artifact) -> Option<Self> {
        match a {
            Artifact::Json(v) => Self::from_json(v),
            _ => None,
        }
    }
}

impl From<FrameStats> for Artifact {
    fn from(s: FrameStats) -> Self {
        Artifact::Json(s.to_json())
    }
}

/// A stage's wall-clock time on one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Timing {
    pub frame: u32,
    pub stage: String,
    pub milliseconds: f64,
    /// The stage's calls on the frame (1 where a record leaves it out).
    pub calls: u32,
}

impl Timing {
    /// The record as JSON.
    pub fn to_json(&self) -> Value {
        json!({ "frame": self.frame, "stage": self.stage, "milliseconds": self.milliseconds, "calls": self.calls })
    }

    /// The record in `v`, if it is one (a stage and its milliseconds).
    pub fn from_json(v: &Value) -> Option<Self> {
        Some(Self {
            frame: v.get("frame").and_then(Value::as_u64).unwrap_or(0) as u32,
            stage: v.get("stage")?.as_str()?.to_string(),
            milliseconds: v.get("milliseconds")?.as_f64()?,
            calls: v.get("calls").and_then(Value::as_u64).unwrap_or(1) as u32,
        })
    }

    /// The record an artifact holds, if it holds one.
    pub fn from_artifact(a: &Artifact) -> Option<Self> {
        match a {
            Artifact::Json(v) => Self::from_json(v),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record reads back as written, in sorted order, a NaN as null and back, and a name
    /// given twice keeps its last value; what is not a record reads as none.
    #[test]
    fn records_read_back_as_written() {
        let s = FrameStats::new(7, &[("rms", 0.25), ("count", 12.0), ("bad", f64::NAN), ("rms", 0.5)]);
        let text = s.to_json().to_string();
        assert_eq!(text, r#"{"frame":7,"stats":{"bad":null,"count":12.0,"rms":0.5}}"#);
        let back = FrameStats::from_json(&serde_json::from_str(&text).unwrap()).unwrap();
        assert_eq!(
            (back.frame, back.get("count"), back.get("rms"), back.get("none")),
            (7, Some(12.0), Some(0.5), None)
        );
        assert!(back.get("bad").unwrap().is_nan());
        assert_eq!(FrameStats::from_json(&json!({ "frame": 1 })), None);
        let t = Timing { frame: 3, stage: "sfs".into(), milliseconds: 41.5, calls: 2 };
        assert_eq!(Timing::from_json(&t.to_json()), Some(t));
        let old = Timing::from_json(&json!({ "frame": 3, "stage": "sfs", "milliseconds": 1.0 })).unwrap();
        assert_eq!(old.calls, 1);
        assert_eq!(Timing::from_json(&json!({ "stage": "sfs" })), None);
    }
}

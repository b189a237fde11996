//! `vsph inspect`: what a recording holds — run info, channels with schemas and counts, frame
//! range, stage timings — after decoding every message of every known channel.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use super::error::LogError;
use super::reader::ReadOrder;

type Result<T, E = LogError> = std::result::Result<T, E>;

use super::codec;
use super::reader::{ChannelInfo, LogReader, RunInfo};
use super::records::{FrameStats, Timing};
use super::topics::{self, RUN_TIMING};

/// One channel's row.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelRow {
    pub info: ChannelInfo,
    pub first_frame: Option<u32>,
    pub last_frame: Option<u32>,
    /// The payloads' bytes, before the file's compression.
    pub bytes: u64,
}

/// The result of inspecting a file.
#[derive(Clone, Debug, PartialEq)]
pub struct Inspection {
    pub run: Option<RunInfo>,
    pub channels: Vec<ChannelRow>,
    /// Messages decoded by their codecs (all messages of known channels).
    pub decoded: u64,
    /// Milliseconds per frame (total over the frames it handled) and in total per stage, from
    /// `/run/timing` if recorded.
    pub timings: BTreeMap<String, (f64, f64)>,
    /// Why the recording is incomplete, if its status record says it was cut short.
    pub cut_short: Option<String>,
}

/// Reads and decodes everything in `path`.
pub fn inspect(path: &Path) -> Result<Inspection> {
    let log = LogReader::open(path)?;
    let run = log.run_info().ok();
    let cut_short = log.status()?.filter(|s| s.get("status").map(String::as_str) != Some("complete")).map(|s| {
        let get = |k: &str| s.get(k).cloned().unwrap_or_else(|| "?".into());
        format!("{} after {} frames: {}", get("status"), get("frames"), get("reason"))
    });
    let mut channels = Vec::new();
    let mut decoded = 0;
    let mut timings: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    let mut frames_timed: BTreeMap<String, std::collections::BTreeSet<u32>> = BTreeMap::new();
    for info in log.channels() {
        let kind = topics::kind_of(&info.topic);
        if let Some(kind) = &kind {
            log.check_channel(&info.topic, kind)?;
        }
        // One message at a time: the file is never held whole.
        let (mut first_frame, mut last_frame, mut bytes) = (None::<u32>, None::<u32>, 0u64);
        for m in log.stream(Some(&[info.topic.as_str()]), ReadOrder::LogTime)? {
            let m = m?;
            bytes += m.data.len() as u64;
            first_frame = Some(first_frame.map_or(m.frame, |f| f.min(m.frame)));
            last_frame = Some(last_frame.map_or(m.frame, |f| f.max(m.frame)));
            if let Some(kind) = &kind {
                let a = codec::decode(kind, &info.schema_name, &m.data).map_err(|source| LogError::Decode {
                    path: path.to_path_buf(),
                    topic: info.topic.clone(),
                    frame: m.frame,
                    source,
                })?;
                decoded += 1;
                if info.topic == RUN_TIMING
                    && let Some(t) = Timing::from_artifact(&a)
                {
                    timings.entry(t.stage.clone()).or_default().1 += t.milliseconds;
                    frames_timed.entry(t.stage).or_default().insert(m.frame);
                }
            }
        }
        channels.push(ChannelRow { first_frame, last_frame, info, bytes });
    }
    for (stage, t) in &mut timings {
        t.0 = t.1 / frames_timed[stage].len() as f64;
    }
    Ok(Inspection { run, channels, decoded, timings, cut_short })
}

impl fmt::Display for Inspection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(r) = &self.run {
            writeln!(f, "vsph {}  input: {}", r.vsph_version, r.input)?;
            writeln!(f, "video: {}x{} at {} fps  stages: {}", r.width, r.height, r.fps, r.stages.join(" → "))?;
        } else {
            writeln!(f, "(no /run/info: not a vsph recording)")?;
        }
        if let Some(why) = &self.cut_short {
            writeln!(f, "INCOMPLETE: {why}")?;
        }
        let frames = self.channels.iter().filter_map(|c| c.last_frame).max();
        if let Some(last) = frames {
            writeln!(f, "frames: 0..={last}")?;
        }
        let frame_count = frames.map_or(1, |last| u64::from(last) + 1);
        writeln!(
            f,
            "\n{:<24} {:<26} {:<10} {:>8} {:>12}  frames",
            "channel", "schema", "encoding", "messages", "kB/frame"
        )?;
        for c in &self.channels {
            let range = match (c.first_frame, c.last_frame) {
                (Some(a), Some(b)) => format!("{a}..={b}"),
                _ => "-".into(),
            };
            let per_frame = c.bytes as f64 / frame_count as f64 / 1e3;
            writeln!(
                f,
                "{:<24} {:<26} {:<10} {:>8} {per_frame:>12.1}  {range}",
                c.info.topic, c.info.schema_name, c.info.message_encoding, c.info.message_count
            )?;
        }
        let total: u64 = self.channels.iter().map(|c| c.bytes).sum();
        writeln!(
            f,
            "{:<24} {:<26} {:<10} {:>8} {:>12.1}  (before compression; the file holds it compressed)",
            "all",
            "",
            "",
            "",
            total as f64 / frame_count as f64 / 1e3
        )?;
        writeln!(f, "\nall {} messages of known channels decode", self.decoded)?;
        if !self.timings.is_empty() {
            writeln!(f, "\n{:<10} {:>12} {:>12}", "stage", "ms/frame", "total ms")?;
            for (stage, (mean, total)) in &self.timings {
                writeln!(f, "{stage:<10} {mean:>12.3} {total:>12.1}")?;
            }
        }
        Ok(())
    }
}

/// The per-frame statistics of the `/…/stats` channels whose topic starts with `prefix`, as a
/// table: one row per frame, one column per channel and value (`vsph inspect --stats PREFIX`).
pub fn stats_table(path: &Path, prefix: &str) -> Result<String> {
    let log = LogReader::open(path)?;
    let topics: Vec<String> = log
        .channels()
        .into_iter()
        .map(|c| c.topic)
        .filter(|t| t.starts_with(prefix) && t.ends_with("/stats"))
        .collect();
    if topics.is_empty() {
        return Err(LogError::NoStatistics { path: path.to_path_buf(), prefix: prefix.to_string() });
    }
    let mut columns: Vec<String> = Vec::new();
    let mut rows: BTreeMap<u32, BTreeMap<String, f64>> = BTreeMap::new();
    for topic in &topics {
        let short = topic.strip_suffix("/stats").unwrap_or(topic).rsplit('/').next().unwrap_or(topic);
        for (frame, stats) in frame_stats(&log, topic)? {
            for (name, value) in stats {
                let column = if topics.len() > 1 { format!("{short}.{name}") } else { name };
                if !columns.contains(&column) {
                    columns.push(column.clone());
                }
                rows.entry(frame).or_default().insert(column, value);
            }
        }
    }
    let mut out = format!("{:>5}", "frame");
    for c in &columns {
        out += &format!(" {:>w$}", c, w = c.len().max(10));
    }
    out.push('\n');
    for (frame, values) in &rows {
        out += &format!("{frame:>5}");
        for c in &columns {
            let w = c.len().max(10);
            match values.get(c) {
                Some(v) => out += &format!(" {:>w$}", format_value(*v)),
                None => out += &format!(" {:>w$}", "-"),
            }
        }
        out.push('\n');
    }
    Ok(out)
}

/// The named values of a `/…/stats` channel, per frame ([`FrameStats`]: in sorted order; a value
/// that is not a number reads as NaN). Read as vsph.FrameStats whatever the file's table declares: a
/// channel of another schema is refused by name (a file from another tool or version), not a
/// panic.
pub fn frame_stats(log: &LogReader, topic: &str) -> Result<BTreeMap<u32, Vec<(String, f64)>>> {
    let kind = crate::log::codec::ChannelKind::Json(topics::FRAME_STATS_SCHEMA);
    let mut out = BTreeMap::new();
    for (frame, a) in log.read(topic, &kind)? {
        if let Some(stats) = FrameStats::from_artifact(&a) {
            out.insert(frame, stats.values);
        }
    }
    Ok(out)
}

/// A statistic in at most ten characters.
fn format_value(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e9 {
        format!("{v:.0}")
    } else if v.abs() >= 1e5 || (v != 0.0 && v.abs() < 1e-3) {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

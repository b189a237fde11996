//! `vsph merge`: the shards of one run (`vsph replay --frames a..b`, src/pipeline/shard.rs)
//! joined into the file the whole run writes, byte for byte.
//!
//! A shard's status record names the input frames it holds ([`SHARD_FRAMES`]), whether it
//! holds the run's last frame and its last round ([`SHARD_ENDS_RUN`]: a shard of a recording
//! learns so when its input ends) and the run itself (its `/run/info`, [`SHARD_RUN`]). The merge refuses
//! a file that is not a complete shard, shards of different runs, and shards that leave a frame
//! out; where two shards hold the same rounds, those rounds must be equal byte for byte, and
//! are written once. It writes the rounds in order through the same [`Recorder`] a run writes
//! with (so the channels come in the order a run makes them, one chunk per round, the same
//! status record), each message copied as it is: its frame, log time and bytes, and the round it
//! was published in. Shards are read a round at a time; only the rounds two shards share are
//! held for the comparison.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use super::error::LogError;
use super::reader::{LogReader, RawMessage, RunInfo};
use super::recorder::{self, Recorder};

/// Status keys of a shard: the input frames it holds ("a..b"), whether it ends the run ("yes"
/// or "no"), and the run's `/run/info` as JSON.
pub const SHARD_FRAMES: &str = "shard_frames";
pub const SHARD_ENDS_RUN: &str = "shard_ends_run";
pub const SHARD_RUN: &str = "shard_run";

#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("{} is not a complete shard of a run (no `{SHARD_FRAMES}` in its status record, or it was cut short): write shards with `vsph replay --frames a..b`", .0.display())]
    NotAShard(PathBuf),
    #[error("{} and {} are shards of different runs (their /run/info or frame counts differ)", .0.display(), .1.display())]
    DifferentRuns(PathBuf, PathBuf),
    #[error("no shard holds frames {}..{} of the run's {total}", .missing.start, .missing.end)]
    Gap { missing: Range<u32>, total: u32 },
    #[error("no shard holds the run's last frame (the shard whose input ends; the last so far ends at frame {0})")]
    NoEnd(u32),
    #[error("{} and {} both hold round {} and disagree on it", .0.display(), .1.display(), .2)]
    Disagree(PathBuf, PathBuf, u32),
    #[error("{}: a message published at {publish_time} ns is not on the round clock of {fps} fps", .path.display())]
    OffClock { path: PathBuf, publish_time: u64, fps: f64 },
    #[error("no shard given")]
    Empty,
}

type Result<T, E = MergeError> = std::result::Result<T, E>;

/// What a merge wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Merged {
    pub path: PathBuf,
    /// Rounds written (the run's input frames and its last round).
    pub rounds: u32,
    pub messages: usize,
}

struct Shard {
    path: PathBuf,
    reader: LogReader,
    /// The input frames it holds, and the rounds: the last shard holds the last round too.
    frames: Range<u32>,
    rounds: Range<u32>,
}

/// Merges `shards` (in any order) into `out`.
pub fn merge(shards: &[PathBuf], out: &Path) -> Result<Merged> {
    let mut opened = Vec::new();
    let mut run: Option<(PathBuf, String)> = None;
    let mut end: Option<(PathBuf, u32)> = None;
    let mut left_out = std::collections::BTreeSet::new();
    for path in shards {
        let reader = LogReader::open(path)?;
        let status = reader.status()?.unwrap_or_default();
        let not_a_shard = || MergeError::NotAShard(path.clone());
        if status.get("status").map(String::as_str) != Some("complete") {
            return Err(not_a_shard());
        }
        let (Some(frames), Some(ends), Some(info)) =
            (status.get(SHARD_FRAMES), status.get(SHARD_ENDS_RUN), status.get(SHARD_RUN))
        else {
            return Err(not_a_shard());
        };
        let frames = parse_range(frames).map_err(|_| not_a_shard())?;
        match &run {
            Some((first, i)) if i != info => return Err(MergeError::DifferentRuns(first.clone(), path.clone())),
            Some(_) => {}
            None => run = Some((path.clone(), info.clone())),
        }
        let ends = ends == "yes";
        if ends {
            match &end {
                Some((other, total)) if *total != frames.end => {
                    return Err(MergeError::DifferentRuns(other.clone(), path.clone()));
                }
                _ => end = Some((path.clone(), frames.end)),
            }
        }
        left_out.extend(reader.partial_channels()?);
        let rounds = frames.start..if ends { frames.end + 1 } else { frames.end };
        opened.push(Shard { path: path.clone(), reader, frames, rounds });
    }
    let Some((first, info)) = run else { return Err(MergeError::Empty) };
    opened.sort_by_key(|s| (s.frames.start, s.frames.end));
    let reach = opened.iter().map(|s| s.frames.end).max().unwrap_or(0);
    let Some((_, total)) = end else { return Err(MergeError::NoEnd(reach)) };
    let mut covered = 0;
    for s in &opened {
        if s.frames.start > covered {
            return Err(MergeError::Gap { missing: covered..s.frames.start, total });
        }
        if s.frames.end > total {
            return Err(MergeError::DifferentRuns(first.clone(), s.path.clone()));
        }
        covered = covered.max(s.frames.end);
    }
    let info: RunInfo = serde_json::from_str(&info).map_err(|_| MergeError::NotAShard(first))?;
    let mut rec = Recorder::create(out, info.fps, None)?;
    // A merge refused half way leaves nothing behind (no partial file to block the next).
    let messages = match write_rounds(&opened, &mut rec, info.fps) {
        Ok(n) => n,
        Err(e) => {
            drop(rec);
            let _ = std::fs::remove_file(recorder::partial_path(out));
            return Err(e);
        }
    };
    for topic in &left_out {
        rec.leave_out(topic);
    }
    let rounds = rec.rounds();
    let path = rec.finish()?;
    Ok(Merged { path, rounds, messages })
}

/// Writes the shards' rounds in order into `rec`, each once; the messages written.
fn write_rounds(opened: &[Shard], rec: &mut Recorder, fps: f64) -> Result<usize> {
    let mut messages = 0;
    // Rounds of the shard before that the next one holds too, for the comparison.
    let mut shared: BTreeMap<u32, (PathBuf, Vec<RawMessage>)> = BTreeMap::new();
    for (i, shard) in opened.iter().enumerate() {
        let next_start = opened.get(i + 1).map_or(u32::MAX, |n| n.rounds.start);
        let mut schemas = BTreeMap::new();
        for group in shard.reader.stream_rounds()? {
            let group = group?;
            let round = round_of(&shard.path, group[0].publish_time, fps)?;
            if !shard.rounds.contains(&round) {
                continue; // beyond what its status says it holds (vsph writes no such round)
            }
            if let Some((other, theirs)) = shared.remove(&round) {
                if !same(theirs.as_slice(), group.as_slice()) {
                    return Err(MergeError::Disagree(other, shard.path.clone(), round));
                }
            } else if round >= rec.rounds() {
                while rec.rounds() < round {
                    rec.skip_round();
                }
                for m in &group {
                    if !schemas.contains_key(&m.topic) {
                        let s = shard.reader.channel_schema(&m.topic).expect("a message's channel has a schema");
                        schemas.insert(m.topic.clone(), s);
                    }
                    let (schema, encoding) = &schemas[&m.topic];
                    rec.log_encoded(&m.topic, schema, encoding, m.frame, m.log_time, &m.data)?;
                }
                rec.commit_frame()?;
                messages += group.len();
            }
            if round >= next_start {
                shared.insert(round, (shard.path.clone(), group));
            }
        }
        shared.retain(|&r, _| r >= next_start);
    }
    Ok(messages)
}

/// Input frames a..b, parsed from "a..b".
pub fn parse_range(text: &str) -> Result<Range<u32>, String> {
    let (a, b) = text.split_once("..").ok_or_else(|| format!("`{text}` is not a range a..b"))?;
    let number = |s: &str| s.trim().parse::<u32>().map_err(|_| format!("`{s}` in `{text}` is not a frame number"));
    let (a, b) = (number(a)?, number(b)?);
    if a >= b {
        return Err(format!("`{text}` holds no frame (a..b takes frames a to b − 1)"));
    }
    Ok(a..b)
}

/// The round whose video time is `publish_time`.
fn round_of(path: &Path, publish_time: u64, fps: f64) -> Result<u32> {
    recorder::round_of(publish_time, fps).ok_or_else(|| MergeError::OffClock {
        path: path.to_path_buf(),
        publish_time,
        fps,
    })
}

fn same(a: &[RawMessage], b: &[RawMessage]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            (x.topic == y.topic)
                && (x.frame, x.log_time, x.publish_time) == (y.frame, y.log_time, y.publish_time)
                && x.data == y.data
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse_and_refuse_what_holds_no_frame() {
        assert_eq!(parse_range("3..7"), Ok(3..7));
        assert_eq!(parse_range(" 0 .. 1"), Ok(0..1));
        for bad in ["7..3", "4..4", "3", "a..4", "-1..2"] {
            assert!(parse_range(bad).is_err(), "{bad}");
        }
    }
}

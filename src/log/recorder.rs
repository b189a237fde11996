//! The MCAP recorder: one chunked, zstd-compressed file per run, one channel per stage output.
//!
//! Messages of one video frame are buffered and written together by [`Recorder::commit_frame`],
//! which also closes the current chunk, so a file cut short by an error, a panic or Ctrl-C holds
//! every completed frame and nothing of an incomplete one. Message log time is video time (frame
//! k at k/fps), the MCAP `sequence` field holds the frame index and `publish_time` the video
//! time of the round (input frame) during which the message was produced: a stage that waits
//! for later frames publishes frame k's result in a later round, and replay keeps those rounds. Payloads hold no wall-clock
//! value; compression runs single-threaded, so the bytes do not depend on the machine.
//!
//! The file is written beside its target as `<stem>.partial.mcap`, created exclusively (a
//! partial file that exists is another run's, or a cut-short run's still to recover, and the
//! run is refused), and only renamed to the target by [`Recorder::finish`], so a recording at
//! the target is complete and an earlier one there survives a failed run. A run that stops early ([`Recorder::abandon`], or a recorder
//! dropped unfinished) keeps what it committed in the partial file, marked in its
//! `vsph.recording` metadata record (`status = "cut short"`, with the reason and the frame
//! count); a complete one says `status = "complete"`. A run that committed no frame leaves
//! nothing behind. A process killed outright leaves the partial file without its summary:
//! `vsph recover` rewrites its complete frames.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use super::codec::{self, ChannelKind, SchemaRecord};
use super::error::LogError;
use super::mirror::Mirror;
use super::records::Timing;
use super::topics::{self, RUN_TIMING};
use crate::artifact::Artifact;

type Result<T, E = LogError> = std::result::Result<T, E>;

/// Name of the metadata record that says whether a recording is complete.
pub const STATUS_METADATA: &str = "vsph.recording";

struct Pending {
    channel_id: u16,
    frame: u32,
    log_time: u64,
    publish_time: u64,
    data: Vec<u8>,
}

/// Log time in nanoseconds of video frame `frame` at `fps` frames per second.
pub fn frame_time_ns(frame: u32, fps: f64) -> u64 {
    (f64::from(frame) * 1e9 / fps).round() as u64
}

/// The round whose video time is `publish_time` at `fps` (the inverse of [`frame_time_ns`]),
/// `None` for a time off that clock.
pub fn round_of(publish_time: u64, fps: f64) -> Option<u32> {
    let round = (publish_time as f64 * fps / 1e9).round() as u32;
    (frame_time_ns(round, fps) == publish_time).then_some(round)
}

pub struct Recorder {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    /// Where the finished recording goes.
    path: PathBuf,
    /// Where it is written until then.
    partial: PathBuf,
    fps: f64,
    channels: BTreeMap<String, (u16, Option<ChannelKind>)>,
    /// Topics with a message left out of the file (see [`Recorder::leave_out`]).
    left_out: std::collections::BTreeSet<String>,
    pending: Vec<Pending>,
    mirror: Option<Mirror>,
    record_timing: bool,
    frames_committed: u32,
    /// Rounds passed, committed or skipped ([`Recorder::skip_round`]): the clock of `publish_time`.
    rounds: u32,
    /// Extra keys of the status record ([`Recorder::mark`]).
    marks: BTreeMap<String, String>,
}

impl Recorder {
    /// Starts a recording for `path` at `fps` frames per second (written to its partial file
    /// until [`Recorder::finish`]).
    pub fn create(path: &Path, fps: f64, mirror: Option<Mirror>) -> Result<Self> {
        Self::create_via(path, &partial_path(path), fps, mirror)
    }

    /// [`Recorder::create`] written through `partial` until it is finished. The partial file is
    /// created exclusively: one that exists is another run's, or a cut-short run's to recover,
    /// and is refused untouched ([`LogError::PartialExists`]).
    pub fn create_via(path: &Path, partial: &Path, fps: f64, mirror: Option<Mirror>) -> Result<Self> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(LogError::FrameRate(fps));
        }
        if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
            return Err(LogError::NotAFile(path.to_path_buf()));
        }
        let partial = partial.to_path_buf();
        let file = std::fs::OpenOptions::new().write(true).create_new(true).open(&partial).map_err(|source| {
            if source.kind() == std::io::ErrorKind::AlreadyExists {
                LogError::PartialExists(partial.clone())
            } else {
                LogError::Create { path: partial.clone(), source }
            }
        })?;
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .profile("")
            .library(concat!("vsph/", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|source| LogError::Write { path: partial.clone(), source })?;
        Ok(Self {
            writer: Some(writer),
            path: path.to_path_buf(),
            partial,
            fps,
            channels: BTreeMap::new(),
            left_out: Default::default(),
            pending: Vec::new(),
            mirror,
            record_timing: false,
            frames_committed: 0,
            rounds: 0,
            marks: BTreeMap::new(),
        })
    }

    /// Whether stage timings go to `/run/timing` (off by default: they are the only
    /// wall-clock values, and a file without them is byte-identical run to run).
    pub fn set_record_timing(&mut self, on: bool) {
        self.record_timing = on;
    }

    pub fn fps(&self) -> f64 {
        self.fps
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames whose messages are in the file.
    pub fn frames_committed(&self) -> u32 {
        self.frames_committed
    }

    /// Video time of the round being recorded.
    fn round_time(&self) -> u64 {
        frame_time_ns(self.rounds, self.fps)
    }

    /// Rounds passed so far, committed or skipped.
    pub fn rounds(&self) -> u32 {
        self.rounds
    }

    /// Drops the messages of the current round and moves on to the next: a round a shard of a
    /// run runs for its stages' sake but does not hold (src/pipeline/shard.rs).
    pub fn skip_round(&mut self) {
        self.pending.clear();
        self.rounds += 1;
    }

    /// Adds `key = value` to the status record the file closes with (a shard says which rounds
    /// of which run it holds).
    pub fn mark(&mut self, key: &str, value: &str) {
        self.marks.insert(key.to_string(), value.to_string());
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>> {
        self.writer.as_mut().ok_or_else(|| LogError::Finished(self.path.clone()))
    }

    fn channel(
        &mut self,
        topic: &str,
        kind: Option<ChannelKind>,
        schema: &SchemaRecord,
        encoding: &str,
    ) -> Result<u16> {
        if let Some((id, _)) = self.channels.get(topic) {
            return Ok(*id);
        }
        let err = write_error(&self.partial);
        let w = self.writer()?;
        let schema_id = w.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(&err)?;
        let id = w.add_channel(schema_id, topic, encoding, &BTreeMap::new()).map_err(&err)?;
        self.channels.insert(topic.to_string(), (id, kind));
        Ok(id)
    }

    /// Encodes and buffers `artifact` on `topic` for video frame `frame`, and mirrors it.
    pub fn log(&mut self, topic: &str, frame: u32, artifact: &Artifact) -> Result<()> {
        let channel = topics::channel_of(topic).ok_or_else(|| LogError::UnknownTopic(topic.to_string()))?;
        let kind = channel.kind;
        let log_time = frame_time_ns(frame, self.fps);
        let data = codec::encode(&kind, artifact, log_time).map_err(|source| LogError::Encode {
            topic: topic.to_string(),
            frame,
            source,
        })?;
        let channel_id = self.channel(topic, Some(kind), &kind.schema(), kind.message_encoding())?;
        let publish_time = self.round_time();
        self.pending.push(Pending { channel_id, frame, log_time, publish_time, data });
        if let Some(m) = &self.mirror {
            m.log(topic, channel, frame, self.fps, artifact).map_err(LogError::Mirror)?;
        }
        Ok(())
    }

    /// Buffers an already encoded message (replay copies channels this way, byte for byte).
    pub fn log_encoded(
        &mut self,
        topic: &str,
        schema: &SchemaRecord,
        encoding: &str,
        frame: u32,
        log_time: u64,
        data: &[u8],
    ) -> Result<()> {
        let channel_id = self.channel(topic, topics::kind_of(topic), schema, encoding)?;
        let publish_time = self.round_time();
        self.pending.push(Pending { channel_id, frame, log_time, publish_time, data: data.to_vec() });
        Ok(())
    }

    /// Records the wall-clock time of `stage` on `frame`, if timing is on.
    pub fn log_timing(&mut self, frame: u32, stage: &str, milliseconds: f64, calls: u32) -> Result<()> {
        if !self.record_timing {
            return Ok(());
        }
        let record = Timing { frame, stage: stage.to_string(), milliseconds, calls };
        self.log(RUN_TIMING, frame, &Artifact::Json(record.to_json()))
    }

    /// Writes the buffered messages of the current frame and closes the chunk.
    pub fn commit_frame(&mut self) -> Result<()> {
        let pending = std::mem::take(&mut self.pending);
        let err = write_error(&self.partial);
        let w = self.writer()?;
        for p in pending {
            let header = mcap::records::MessageHeader {
                channel_id: p.channel_id,
                sequence: p.frame,
                log_time: p.log_time,
                publish_time: p.publish_time,
            };
            w.write_to_known_channel(&header, &p.data).map_err(&err)?;
        }
        w.flush().map_err(&err)?;
        self.frames_committed += 1;
        self.rounds += 1;
        Ok(())
    }

    /// Finishes the recording and moves it to its path; the path it is at.
    pub fn finish(mut self) -> Result<PathBuf> {
        self.close(&[("status", "complete")])?;
        self.move_to_path()
    }

    /// Finishes the recording at its path, marked as cut short because of `reason` (a recovered
    /// recording: whole as a file, short of its run).
    pub fn finish_cut_short(mut self, reason: &str) -> Result<PathBuf> {
        let frames = self.frames_committed.to_string();
        self.close(&[("status", "cut short"), ("reason", reason), ("frames", &frames)])?;
        self.move_to_path()
    }

    /// Renames the closed partial file to the recording's path.
    fn move_to_path(&self) -> Result<PathBuf> {
        std::fs::rename(&self.partial, &self.path).map_err(|source| LogError::Rename {
            from: self.partial.clone(),
            to: self.path.clone(),
            source,
        })?;
        Ok(self.path.clone())
    }

    /// Finishes a recording that stopped early because of `reason`, marked as cut short, in
    /// its partial file; the path it is at (`None`: no frame was committed, and nothing is
    /// kept).
    pub fn abandon(mut self, reason: &str) -> Result<Option<PathBuf>> {
        self.cut_short(reason)
    }

    fn cut_short(&mut self, reason: &str) -> Result<Option<PathBuf>> {
        let frames = self.frames_committed.to_string();
        self.close(&[("status", "cut short"), ("reason", reason), ("frames", &frames)])?;
        if self.frames_committed == 0 {
            let _ = std::fs::remove_file(&self.partial);
            return Ok(None);
        }
        Ok(Some(self.partial.clone()))
    }

    /// Notes that a message on `topic` was left out of the file (listed in the status record as
    /// `partial`, for replay: [`super::retention::Retention`]).
    pub fn leave_out(&mut self, topic: &str) {
        if !self.left_out.contains(topic) {
            self.left_out.insert(topic.to_string());
        }
    }

    /// Drops what was not committed, writes the status record, the summary and the footer.
    fn close(&mut self, status: &[(&str, &str)]) -> Result<()> {
        self.pending.clear();
        let err = write_error(&self.partial);
        if let Some(mut w) = self.writer.take() {
            let mut metadata: BTreeMap<String, String> =
                status.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
            if !self.left_out.is_empty() {
                metadata.insert("partial".into(), self.left_out.iter().cloned().collect::<Vec<_>>().join(","));
            }
            metadata.extend(std::mem::take(&mut self.marks));
            let metadata = mcap::records::Metadata { name: STATUS_METADATA.into(), metadata };
            w.write_metadata(&metadata).map_err(&err)?;
            w.finish().map_err(&err)?;
            w.into_inner().flush().map_err(|e| err(e.into()))?;
            log::info!("closed {} with {} frames", self.partial.display(), self.frames_committed);
        }
        // The MCAP file is whole by now: a viewer that went away costs the mirror, not the
        // recording (it once turned a complete recording into exit 2).
        let complete = status.iter().any(|&(k, v)| k == "status" && v == "complete");
        if let Some(Err(e)) = self.mirror.take().map(|m| m.finish(complete)) {
            eprintln!("vsph: warning: the Rerun mirror is incomplete: {e:#}");
        }
        Ok(())
    }
}

/// Where a recording for `path` is written until it is complete: `<stem>.partial.mcap`.
pub fn partial_path(path: &Path) -> PathBuf {
    path.with_extension("partial.mcap")
}

fn write_error(path: &Path) -> impl Fn(mcap::McapError) -> LogError + use<> {
    let path = path.to_path_buf();
    move |source| LogError::Write { path: path.clone(), source }
}

impl Drop for Recorder {
    /// A recorder dropped unfinished (on an error path, or during a panic) keeps what it
    /// committed, marked as cut short.
    fn drop(&mut self) {
        if self.writer.is_none() {
            return;
        }
        if let Err(e) = self.cut_short("the run stopped unexpectedly") {
            eprintln!("vsph: while closing {}: {:#}", self.partial.display(), anyhow::Error::from(e));
        }
    }
}

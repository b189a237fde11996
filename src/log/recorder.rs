//! The MCAP recorder: one chunked, zstd-compressed file per run, one channel per stage output.
//!
//! Messages of one video frame are buffered and written together by [`Recorder::commit_frame`],
//! which also closes the current chunk, so a file cut short by an error, a panic or Ctrl-C holds
//! every completed frame and nothing of an incomplete one. Message log time is video time (frame
//! k at k/fps), the MCAP `sequence` field holds the frame index and `publish_time` the video
//! time of the round (input frame) during which the message was produced: a stage that waits
//! for later frames publishes frame k's result in a later round, and replay keeps those rounds. Payloads hold no wall-clock
//! value; compression runs single-threaded, so the bytes do not depend on the machine.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::codec::{self, ChannelKind, SchemaRecord};
use super::mirror::Mirror;
use super::topics::{self, RUN_TIMING};
use crate::artifact::Artifact;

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

pub struct Recorder {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    fps: f64,
    channels: BTreeMap<String, (u16, Option<ChannelKind>)>,
    pending: Vec<Pending>,
    mirror: Option<Mirror>,
    record_timing: bool,
    frames_committed: u32,
}

impl Recorder {
    /// Creates `path` (overwriting it) for a run at `fps` frames per second.
    pub fn create(path: &Path, fps: f64, mirror: Option<Mirror>) -> Result<Self> {
        anyhow::ensure!(fps.is_finite() && fps > 0.0, "frame rate {fps} must be a positive number");
        let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .profile("")
            .library(concat!("vsph/", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .with_context(|| format!("cannot start MCAP file {}", path.display()))?;
        Ok(Self {
            writer: Some(writer),
            path: path.to_path_buf(),
            fps,
            channels: BTreeMap::new(),
            pending: Vec::new(),
            mirror,
            record_timing: false,
            frames_committed: 0,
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
        frame_time_ns(self.frames_committed, self.fps)
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>> {
        self.writer.as_mut().context("recorder already finished")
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
        let w = self.writer()?;
        let schema_id = w.add_schema(&schema.name, &schema.encoding, &schema.data)?;
        let id = w.add_channel(schema_id, topic, encoding, &BTreeMap::new())?;
        self.channels.insert(topic.to_string(), (id, kind));
        Ok(id)
    }

    /// Encodes and buffers `artifact` on `topic` for video frame `frame`, and mirrors it.
    pub fn log(&mut self, topic: &str, frame: u32, artifact: &Artifact) -> Result<()> {
        let channel = topics::channel_of(topic).with_context(|| format!("unknown topic {topic}"))?;
        let kind = channel.kind;
        let log_time = frame_time_ns(frame, self.fps);
        let data = codec::encode(&kind, artifact, log_time).with_context(|| format!("{topic}, frame {frame}"))?;
        let channel_id = self.channel(topic, Some(kind), &kind.schema(), kind.message_encoding())?;
        let publish_time = self.round_time();
        self.pending.push(Pending { channel_id, frame, log_time, publish_time, data });
        if let Some(m) = &self.mirror {
            m.log(topic, channel, frame, self.fps, artifact)?;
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
    pub fn log_timing(&mut self, frame: u32, stage: &str, milliseconds: f64) -> Result<()> {
        if !self.record_timing {
            return Ok(());
        }
        let record = serde_json::json!({ "frame": frame, "stage": stage, "milliseconds": milliseconds });
        self.log(RUN_TIMING, frame, &Artifact::Json(record))
    }

    /// Writes the buffered messages of the current frame and closes the chunk.
    pub fn commit_frame(&mut self) -> Result<()> {
        let pending = std::mem::take(&mut self.pending);
        let w = self.writer()?;
        for p in pending {
            let header = mcap::records::MessageHeader {
                channel_id: p.channel_id,
                sequence: p.frame,
                log_time: p.log_time,
                publish_time: p.publish_time,
            };
            w.write_to_known_channel(&header, &p.data)?;
        }
        w.flush()?;
        self.frames_committed += 1;
        Ok(())
    }

    /// Writes the summary and footer. Messages not committed are dropped.
    pub fn finish(mut self) -> Result<()> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<()> {
        self.pending.clear();
        if let Some(mut w) = self.writer.take() {
            w.finish().with_context(|| format!("cannot finish {}", self.path.display()))?;
            w.into_inner().flush().with_context(|| format!("cannot write {}", self.path.display()))?;
            log::info!("closed {} with {} frames", self.path.display(), self.frames_committed);
        }
        if let Some(m) = self.mirror.take() {
            m.finish()?;
        }
        Ok(())
    }
}

impl Drop for Recorder {
    /// A recorder dropped on an error path or during a panic still leaves a valid file.
    fn drop(&mut self) {
        if let Err(e) = self.finish_inner() {
            eprintln!("vsph: while closing {}: {e:#}", self.path.display());
        }
    }
}

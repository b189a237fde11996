//! Reading recordings back: the channel list, and one channel's messages in frame order decoded
//! to artifacts. A channel whose schema or encoding is not what its codec expects is refused
//! with an error naming both.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use mcap::sans_io::indexed_reader::ReadOrder;
use mcap::sans_io::{IndexedReadEvent, IndexedReader, IndexedReaderOptions};

use super::codec::{self, ChannelKind, SchemaRecord};
use super::recorder::STATUS_METADATA;
use super::topics::RUN_INFO;
use crate::artifact::Artifact;

/// One channel of a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelInfo {
    pub topic: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub message_encoding: String,
    pub message_count: u64,
}

/// One message as stored, not decoded.
#[derive(Clone, Debug)]
pub struct RawMessage {
    pub topic: String,
    /// Video frame index (the MCAP `sequence` field).
    pub frame: u32,
    pub log_time: u64,
    /// Video time of the recording round that produced the message.
    pub publish_time: u64,
    pub data: Vec<u8>,
}

/// The `/run/info` record of a recording.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunInfo {
    pub vsph_version: String,
    pub input: String,
    pub fps: f64,
    pub width: u32,
    pub height: u32,
    pub stages: Vec<String>,
    pub scene_toml: String,
}

/// Checks the CRC-32 of the data section against the one in its DataEnd record (0 = not
/// recorded), so that damaged chunks are found before any message is decoded.
fn verify_data_crc(bytes: &[u8]) -> Result<()> {
    const DATA_END_OPCODE: u8 = 0x0f;
    const DATA_END_LEN: usize = 1 + 8 + 4;
    let footer = mcap::read::footer(bytes)?;
    let end = usize::try_from(footer.summary_start)?;
    let end = if end == 0 { bytes.len() - mcap::MAGIC.len() - 29 } else { end };
    let start = end.checked_sub(DATA_END_LEN).filter(|&s| s >= mcap::MAGIC.len()).context("no DataEnd record")?;
    let record = &bytes[start..end];
    if record[0] != DATA_END_OPCODE {
        bail!("no DataEnd record before the summary");
    }
    let stored = u32::from_le_bytes(record[9..13].try_into().expect("4 bytes"));
    let actual = crc32fast::hash(&bytes[..start]);
    if stored != 0 && stored != actual {
        bail!("data section CRC is {actual:08x}, the file says {stored:08x}");
    }
    Ok(())
}

pub struct LogReader {
    path: PathBuf,
    bytes: Vec<u8>,
    summary: mcap::Summary,
}

impl LogReader {
    /// Opens and checks a finished MCAP file.
    pub fn open(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let name = path.display();
        if bytes.len() < mcap::MAGIC.len() || &bytes[..mcap::MAGIC.len()] != mcap::MAGIC {
            bail!("{name} is not an MCAP file (it does not start with the MCAP magic bytes)");
        }
        if bytes.len() < 2 * mcap::MAGIC.len() || &bytes[bytes.len() - mcap::MAGIC.len()..] != mcap::MAGIC {
            bail!("{name} is a truncated MCAP file (no footer: the recording was cut off before it was finished)");
        }
        verify_data_crc(&bytes).with_context(|| format!("{name} is a corrupt MCAP file"))?;
        let summary = mcap::Summary::read(&bytes)
            .with_context(|| format!("{name} is a corrupt MCAP file"))?
            .with_context(|| format!("{name} has no MCAP summary section"))?;
        Ok(Self { path: path.to_path_buf(), bytes, summary })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    fn channel_by_topic(&self, topic: &str) -> Option<&Arc<mcap::Channel<'static>>> {
        self.summary.channels.values().find(|c| c.topic == topic)
    }

    /// The channels, sorted by topic.
    pub fn channels(&self) -> Vec<ChannelInfo> {
        let counts = self.summary.stats.as_ref().map(|s| &s.channel_message_counts);
        let mut out: Vec<ChannelInfo> = self
            .summary
            .channels
            .values()
            .map(|c| ChannelInfo {
                topic: c.topic.clone(),
                schema_name: c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
                schema_encoding: c.schema.as_ref().map(|s| s.encoding.clone()).unwrap_or_default(),
                message_encoding: c.message_encoding.clone(),
                message_count: counts.and_then(|m| m.get(&c.id).copied()).unwrap_or(0),
            })
            .collect();
        out.sort_by(|a, b| a.topic.cmp(&b.topic));
        out
    }

    pub fn has_topic(&self, topic: &str) -> bool {
        self.channel_by_topic(topic).is_some()
    }

    /// The schema record and message encoding of `topic`.
    pub fn channel_schema(&self, topic: &str) -> Option<(SchemaRecord, String)> {
        let c = self.channel_by_topic(topic)?;
        let schema = match &c.schema {
            Some(s) => SchemaRecord { name: s.name.clone(), encoding: s.encoding.clone(), data: s.data.to_vec() },
            None => SchemaRecord { name: String::new(), encoding: String::new(), data: Vec::new() },
        };
        Some((schema, c.message_encoding.clone()))
    }

    /// All messages of the given topics (all topics if `None`) in log-time order, equal
    /// times in file order.
    pub fn raw_messages(&self, topics: Option<&[&str]>) -> Result<Vec<RawMessage>> {
        self.messages(topics, ReadOrder::LogTime)
    }

    /// Every message in file order, grouped by recording round (equal publish time).
    pub fn rounds(&self) -> Result<Vec<Vec<RawMessage>>> {
        let mut rounds: Vec<Vec<RawMessage>> = Vec::new();
        for m in self.messages(None, ReadOrder::File)? {
            match rounds.last_mut() {
                Some(r) if r[0].publish_time == m.publish_time => r.push(m),
                _ => rounds.push(vec![m]),
            }
        }
        Ok(rounds)
    }

    fn messages(&self, topics: Option<&[&str]>, order: ReadOrder) -> Result<Vec<RawMessage>> {
        let mut opts = IndexedReaderOptions::new().with_order(order);
        if let Some(t) = topics {
            opts = opts.include_topics(t.iter().map(|s| s.to_string()));
        }
        let mut reader = IndexedReader::new_with_options(&self.summary, opts)
            .with_context(|| format!("{}: cannot index messages", self.path.display()))?;
        let mut out = Vec::new();
        while let Some(event) = reader.next_event() {
            match event.with_context(|| format!("{}: corrupt chunk", self.path.display()))? {
                IndexedReadEvent::ReadChunkRequest { offset, length } => {
                    let start = offset as usize;
                    let chunk = self
                        .bytes
                        .get(start..start + length)
                        .with_context(|| format!("{}: chunk past the end of the file", self.path.display()))?;
                    reader.insert_chunk_record_data(offset, chunk)?;
                }
                IndexedReadEvent::Message { header, data } => {
                    let channel = &self.summary.channels[&header.channel_id];
                    out.push(RawMessage {
                        topic: channel.topic.clone(),
                        frame: header.sequence,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: data.to_vec(),
                    });
                }
            }
        }
        Ok(out)
    }

    /// Checks that `topic` exists and carries `kind`.
    pub fn check_channel(&self, topic: &str, kind: &ChannelKind) -> Result<String> {
        let c =
            self.channel_by_topic(topic).with_context(|| format!("{} has no channel {topic}", self.path.display()))?;
        let schema_name = c.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
        if !kind.accepts(schema_name, &c.message_encoding) {
            bail!(
                "{}: channel {topic} has schema `{schema_name}` with message encoding `{}`, expected `{}` with `{}`",
                self.path.display(),
                c.message_encoding,
                kind.schema_name(),
                kind.message_encoding()
            );
        }
        Ok(schema_name.to_string())
    }

    /// The messages of `topic` in frame order, decoded as `kind`.
    pub fn read(&self, topic: &str, kind: &ChannelKind) -> Result<Vec<(u32, Artifact)>> {
        let schema_name = self.check_channel(topic, kind)?;
        self.raw_messages(Some(&[topic]))?
            .into_iter()
            .map(|m| {
                let a = codec::decode(kind, &schema_name, &m.data)
                    .with_context(|| format!("{}: {topic}, frame {}", self.path.display(), m.frame))?;
                Ok((m.frame, a))
            })
            .collect()
    }

    /// The recording's `vsph.recording` status: `status` ("complete" or "cut short"), and for a
    /// cut-short one `reason` and `frames`. `None` for a file without it (written by another
    /// tool, or by vsph before 0.1's status record).
    pub fn status(&self) -> Result<Option<BTreeMap<String, String>>> {
        let Some(index) = self.summary.metadata_indexes.iter().find(|m| m.name == STATUS_METADATA) else {
            return Ok(None);
        };
        let record = mcap::read::metadata(&self.bytes, index)
            .with_context(|| format!("{}: unreadable {STATUS_METADATA} record", self.path.display()))?;
        Ok(Some(record.metadata))
    }

    /// The run's `/run/info` record.
    pub fn run_info(&self) -> Result<RunInfo> {
        let kind = super::topics::kind_of(RUN_INFO).expect("known topic");
        let mut msgs = self.read(RUN_INFO, &kind)?;
        let Some((_, Artifact::Json(v))) = msgs.pop() else {
            bail!("{}: {RUN_INFO} is empty", self.path.display());
        };
        serde_json::from_value(v).with_context(|| format!("{}: malformed {RUN_INFO}", self.path.display()))
    }
}

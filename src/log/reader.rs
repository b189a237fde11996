//! Reading recordings back: the channel list, and one channel's messages in frame order decoded
//! to artifacts. A channel whose schema or encoding is not what its codec expects is refused
//! with an error naming both.

use std::borrow::Borrow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};

pub use mcap::sans_io::indexed_reader::ReadOrder;
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
use mcap::sans_io::{IndexedReadEvent, IndexedReader, IndexedReaderOptions};

use super::codec::{self, ChannelKind, SchemaRecord};
use super::error::LogError;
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

/// Largest record (a chunk, compressed or not) read: 2 GiB. A length field beyond it is refused
/// before anything is allocated for it (a flipped byte once asked for 17.6 TB).
pub const MAX_RECORD_BYTES: usize = 1 << 31;

/// Footer record (opcode, length, summary start, summary offset start, CRC) and end magic.
const FOOTER_AND_MAGIC: u64 = 1 + 8 + 8 + 8 + 4 + 8;
/// DataEnd record: opcode, length, data section CRC.
const DATA_END_LEN: u64 = 1 + 8 + 4;
const DATA_END_OPCODE: u8 = 0x0f;

pub struct LogReader {
    path: PathBuf,
    file: std::sync::Mutex<File>,
    summary: mcap::Summary,
}

type Result<T, E = LogError> = std::result::Result<T, E>;

impl LogReader {
    /// Opens and checks a finished MCAP file: its magic bytes, its footer's offsets, the CRCs of
    /// its data and summary sections, then reads the summary. Messages are read from the file
    /// chunk by chunk when asked for; the file is never held whole.
    pub fn open(path: &Path) -> Result<Self> {
        let read_err = |source| LogError::Read { path: path.to_path_buf(), source };
        let corrupt = |detail: String| LogError::Corrupt { path: path.to_path_buf(), detail };
        let mut file = File::open(path).map_err(read_err)?;
        let len = file.metadata().map_err(read_err)?.len();
        let magic = mcap::MAGIC.len() as u64;
        if len < magic || read_at(&mut file, 0, magic as usize).map_err(read_err)? != mcap::MAGIC {
            return Err(LogError::NotMcap(path.to_path_buf()));
        }
        if len < 2 * magic + FOOTER_AND_MAGIC - magic
            || read_at(&mut file, len - magic, magic as usize).map_err(read_err)? != mcap::MAGIC
        {
            return Err(LogError::Truncated(path.to_path_buf()));
        }
        let footer_start = len - FOOTER_AND_MAGIC;
        let footer = read_at(&mut file, footer_start, (FOOTER_AND_MAGIC - magic) as usize).map_err(read_err)?;
        let field = |at: usize| u64::from_le_bytes(footer[at..at + 8].try_into().expect("8 bytes"));
        let (summary_start, summary_crc) = (field(9), u32::from_le_bytes(footer[25..29].try_into().expect("4 bytes")));
        if summary_start > footer_start || (summary_start != 0 && summary_start < magic + DATA_END_LEN) {
            return Err(corrupt(format!(
                "the footer puts the summary at byte {summary_start}, outside the file's {len} bytes"
            )));
        }
        // The summary section and the footer up to its CRC field.
        if summary_start != 0 && summary_crc != 0 {
            let mut summary =
                read_at(&mut file, summary_start, (footer_start - summary_start) as usize).map_err(read_err)?;
            summary.extend_from_slice(&footer[..25]);
            let actual = crc32fast::hash(&summary);
            if actual != summary_crc {
                return Err(corrupt(format!("summary section CRC is {actual:08x}, the footer says {summary_crc:08x}")));
            }
        }
        let data_end = if summary_start == 0 { footer_start } else { summary_start } - DATA_END_LEN;
        let record = read_at(&mut file, data_end, DATA_END_LEN as usize).map_err(read_err)?;
        if record[0] != DATA_END_OPCODE {
            return Err(corrupt("no DataEnd record before the summary".into()));
        }
        let stored = u32::from_le_bytes(record[9..13].try_into().expect("4 bytes"));
        if stored != 0 {
            let actual = crc_of_prefix(&mut file, data_end).map_err(read_err)?;
            if actual != stored {
                return Err(corrupt(format!("data section CRC is {actual:08x}, the file says {stored:08x}")));
            }
        }
        let summary = read_summary(&mut file, len)
            .map_err(|source| LogError::Mcap { path: path.to_path_buf(), source })?
            .ok_or_else(|| corrupt("it has no summary section".into()))?;
        Ok(Self { path: path.to_path_buf(), file: std::sync::Mutex::new(file), summary })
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
        self.stream(topics, ReadOrder::LogTime)?.collect()
    }

    /// The recording rounds one at a time, in file order: only one round's messages (and one
    /// chunk) are in memory at once.
    pub fn stream_rounds(&self) -> Result<Rounds<'_>> {
        Ok(Rounds { messages: self.stream(None, ReadOrder::File)?, next: None })
    }

    /// The messages of the given topics (all if `None`) in `order`, read chunk by chunk as the
    /// iterator advances.
    pub fn stream(&self, topics: Option<&[&str]>, order: ReadOrder) -> Result<Messages<&Self>> {
        Messages::new(self, topics, order)
    }

    /// [`LogReader::stream`] holding the reader itself, for a consumer that outlives the borrow
    /// (a clip read from a recording's image topic).
    pub fn into_stream(self, topics: Option<&[&str]>, order: ReadOrder) -> Result<Messages<Self>> {
        Messages::new(self, topics, order)
    }

    fn indexed_reader(&self, topics: Option<&[&str]>, order: ReadOrder) -> Result<Option<IndexedReader>> {
        let mut opts = IndexedReaderOptions::new().with_order(order).with_record_length_limit(MAX_RECORD_BYTES);
        let mut empty = false;
        if let Some(t) = topics {
            // mcap reads every topic when none of the included ones exists.
            let present: Vec<String> = t.iter().filter(|t| self.has_topic(t)).map(|s| s.to_string()).collect();
            empty = present.is_empty();
            opts = opts.include_topics(present);
        }
        let reader = IndexedReader::new_with_options(&self.summary, opts)
            .map_err(|source| LogError::Mcap { path: self.path.clone(), source })?;
        Ok((!empty).then_some(reader))
    }

    /// Checks that `topic` exists and carries `kind`.
    pub fn check_channel(&self, topic: &str, kind: &ChannelKind) -> Result<String> {
        let c = self
            .channel_by_topic(topic)
            .ok_or_else(|| LogError::NoChannel { path: self.path.clone(), topic: topic.to_string() })?;
        let schema_name = c.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
        if !kind.accepts(schema_name, &c.message_encoding) {
            return Err(LogError::WrongSchema {
                path: self.path.clone(),
                topic: topic.to_string(),
                found: format!("`{schema_name}` with message encoding `{}`", c.message_encoding),
                expected: format!("`{}` with `{}`", kind.schema_name(), kind.message_encoding()),
            });
        }
        Ok(schema_name.to_string())
    }

    /// The messages of `topic` in frame order, each decoded as `kind` as it is read: (frame,
    /// the artifact or why it did not decode).
    pub fn stream_decoded<'a>(
        &'a self,
        topic: &'a str,
        kind: &'a ChannelKind,
    ) -> Result<impl Iterator<Item = (u32, Result<Artifact>)> + 'a> {
        let schema_name = self.check_channel(topic, kind)?;
        Ok(self.stream(Some(&[topic]), ReadOrder::LogTime)?.map(move |m| match m {
            Ok(m) => {
                let decoded = codec::decode(kind, &schema_name, &m.data).map_err(|source| LogError::Decode {
                    path: self.path.clone(),
                    topic: topic.to_string(),
                    frame: m.frame,
                    source,
                });
                (m.frame, decoded)
            }
            Err(e) => (0, Err(e)),
        }))
    }

    /// The messages of `topic` in frame order, decoded as `kind`.
    pub fn read(&self, topic: &str, kind: &ChannelKind) -> Result<Vec<(u32, Artifact)>> {
        let schema_name = self.check_channel(topic, kind)?;
        self.raw_messages(Some(&[topic]))?
            .into_iter()
            .map(|m| {
                let a = codec::decode(kind, &schema_name, &m.data).map_err(|source| LogError::Decode {
                    path: self.path.clone(),
                    topic: topic.to_string(),
                    frame: m.frame,
                    source,
                })?;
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
        let mut file = self.file.lock().expect("the file lock is never poisoned");
        let bytes = read_at(&mut file, index.offset, index.length as usize)
            .map_err(|source| LogError::Read { path: self.path.clone(), source })?;
        let corrupt = |detail: String| LogError::Corrupt { path: self.path.clone(), detail };
        match mcap::parse_record(bytes[0], bytes.get(9..).unwrap_or_default()) {
            Ok(mcap::records::Record::Metadata(m)) => Ok(Some(m.metadata)),
            _ => Err(corrupt(format!("its {STATUS_METADATA} record is unreadable"))),
        }
    }

    /// The channels the recording left out at some frames ([`super::retention::Retention`]), from its
    /// status record (`partial`, comma-separated); none for a recording that holds everything.
    pub fn partial_channels(&self) -> Result<Vec<String>> {
        let status = self.status()?.unwrap_or_default();
        let listed = status.get("partial").map_or("", String::as_str);
        Ok(listed.split(',').filter(|t| !t.is_empty()).map(str::to_string).collect())
    }

    /// The run's `/run/info` record.
    pub fn run_info(&self) -> Result<RunInfo> {
        let kind = super::topics::kind_of(RUN_INFO).expect("known topic");
        let mut msgs = self.read(RUN_INFO, &kind)?;
        let run_info = |detail: String| LogError::RunInfo { path: self.path.clone(), topic: RUN_INFO, detail };
        let Some((_, Artifact::Json(v))) = msgs.pop() else {
            return Err(run_info("no record".into()));
        };
        serde_json::from_value(v).map_err(|e| run_info(e.to_string()))
    }
}

/// Messages of a recording as they are read ([`LogReader::stream`]), from a borrowed or an
/// owned reader.
pub struct Messages<L: Borrow<LogReader>> {
    log: L,
    /// `None`: nothing to read.
    reader: Option<IndexedReader>,
}

impl<L: Borrow<LogReader>> Messages<L> {
    fn new(log: L, topics: Option<&[&str]>, order: ReadOrder) -> Result<Self> {
        let reader = log.borrow().indexed_reader(topics, order)?;
        Ok(Self { log, reader })
    }
}

impl<L: Borrow<LogReader>> Iterator for Messages<L> {
    type Item = Result<RawMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        let log = self.log.borrow();
        let mcap_err = |source| LogError::Mcap { path: log.path.clone(), source };
        let reader = self.reader.as_mut()?;
        loop {
            let event = match reader.next_event()? {
                Ok(event) => event,
                Err(e) => return Some(Err(mcap_err(e))),
            };
            match event {
                IndexedReadEvent::ReadChunkRequest { offset, length } => {
                    let mut file = log.file.lock().expect("the file lock is never poisoned");
                    let chunk = match read_at(&mut file, offset, length) {
                        Ok(chunk) => chunk,
                        Err(e) => {
                            let detail = format!("a chunk of {length} bytes at {offset} cannot be read ({e})");
                            return Some(Err(LogError::Corrupt { path: log.path.clone(), detail }));
                        }
                    };
                    if let Err(e) = reader.insert_chunk_record_data(offset, &chunk) {
                        return Some(Err(mcap_err(e)));
                    }
                }
                IndexedReadEvent::Message { header, data } => {
                    let channel = &log.summary.channels[&header.channel_id];
                    return Some(Ok(RawMessage {
                        topic: channel.topic.clone(),
                        frame: header.sequence,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: data.to_vec(),
                    }));
                }
            }
        }
    }
}

/// Recording rounds as they are read ([`LogReader::stream_rounds`]).
pub struct Rounds<'a> {
    messages: Messages<&'a LogReader>,
    /// The first message of the next round, read ahead.
    next: Option<RawMessage>,
}

impl Iterator for Rounds<'_> {
    type Item = Result<Vec<RawMessage>>;

    fn next(&mut self) -> Option<Self::Item> {
        let first = match self.next.take() {
            Some(m) => m,
            None => match self.messages.next()? {
                Ok(m) => m,
                Err(e) => return Some(Err(e)),
            },
        };
        let mut round = vec![first];
        for m in self.messages.by_ref() {
            match m {
                Ok(m) if m.publish_time == round[0].publish_time => round.push(m),
                Ok(m) => {
                    self.next = Some(m);
                    break;
                }
                Err(e) => return Some(Err(e)),
            }
        }
        Some(Ok(round))
    }
}

/// `length` bytes of `file` from `offset`; an error if the file ends before.
fn read_at(file: &mut File, offset: u64, length: usize) -> std::io::Result<Vec<u8>> {
    let file_len = file.metadata()?.len();
    let end = offset.checked_add(length as u64).filter(|&e| e <= file_len);
    if end.is_none() || length > MAX_RECORD_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::UnexpectedEof,
            format!("{length} bytes at {offset} lie past the end of the file"),
        ));
    }
    file.seek(SeekFrom::Start(offset))?;
    let mut buf = vec![0; length];
    file.read_exact(&mut buf)?;
    Ok(buf)
}

/// The CRC-32 of the first `len` bytes of `file`, read a MiB at a time.
fn crc_of_prefix(file: &mut File, len: u64) -> std::io::Result<u32> {
    file.seek(SeekFrom::Start(0))?;
    let mut hasher = crc32fast::Hasher::new();
    let mut buf = vec![0; 1 << 20];
    let mut left = len;
    while left > 0 {
        let n = (left.min(buf.len() as u64)) as usize;
        file.read_exact(&mut buf[..n])?;
        hasher.update(&buf[..n]);
        left -= n as u64;
    }
    Ok(hasher.finalize())
}

/// The summary section, through mcap's sans-I/O summary reader with a record length limit.
fn read_summary(file: &mut File, len: u64) -> mcap::McapResult<Option<mcap::Summary>> {
    let options = SummaryReaderOptions::default().with_file_size(len).with_record_length_limit(MAX_RECORD_BYTES);
    let mut reader = SummaryReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        match event? {
            SummaryReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need))?;
                reader.notify_read(n);
            }
            SummaryReadEvent::SeekRequest(to) => reader.notify_seeked(file.seek(to)?),
        }
    }
    Ok(reader.finish())
}

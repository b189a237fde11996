//! `vsph recover`: a recording whose writer was killed outright (`kill -9`, a lost machine)
//! has complete chunks but no summary or footer, and no reader takes it. Its records are read
//! in file order, chunk by chunk with each chunk's CRC checked, until the first that is cut off
//! or damaged; every recording round (one video frame's messages, equal publish time) that a
//! later round follows is complete and is written again, byte for byte, into a new, indexed
//! file marked as cut short. The last round read is left out: the kill may have cut it.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::codec::SchemaRecord;
use super::error::LogError;
use super::reader::{MAX_RECORD_BYTES, RunInfo};
use super::recorder::Recorder;
use super::topics::RUN_INFO;

/// What a recovery read and kept.
#[derive(Clone, Debug, PartialEq)]
pub struct Recovered {
    /// Complete rounds (frames) written.
    pub frames: u32,
    pub messages: usize,
    /// Messages of the last, possibly cut, round left out.
    pub dropped: usize,
    /// Why reading stopped: the end of the file, or the damage found.
    pub stopped: String,
}

struct Message {
    channel: u16,
    frame: u32,
    log_time: u64,
    publish_time: u64,
    data: Vec<u8>,
}

/// Rewrites the complete rounds of `input` into `output`.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, LogError> {
    let read_err = |source| LogError::Read { path: input.to_path_buf(), source };
    let mut file = File::open(input).map_err(read_err)?;
    let options = LinearReaderOptions::default()
        .with_skip_end_magic(true)
        .with_validate_chunk_crcs(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(MAX_RECORD_BYTES);
    let mut reader = LinearReader::new_with_options(options);
    let mut schemas: BTreeMap<u16, SchemaRecord> = BTreeMap::new();
    let mut channels: BTreeMap<u16, (String, u16, String)> = BTreeMap::new();
    let mut messages: Vec<Message> = Vec::new();
    let stopped = loop {
        let Some(event) = reader.next_event() else { break "the end of the file".to_string() };
        match event {
            Err(e) => break format!("damage: {e}"),
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let got = file.read(reader.insert(n)).map_err(read_err)?;
                reader.notify_read(got);
            }
            Ok(LinearReadEvent::Record { data, opcode }) => match mcap::parse_record(opcode, data) {
                Err(e) => break format!("damage: {e}"),
                Ok(Record::Schema { header, data }) => {
                    let record = SchemaRecord { name: header.name, encoding: header.encoding, data: data.into_owned() };
                    schemas.insert(header.id, record);
                }
                Ok(Record::Channel(c)) => {
                    channels.insert(c.id, (c.topic, c.schema_id, c.message_encoding));
                }
                Ok(Record::Message { header, data }) => messages.push(Message {
                    channel: header.channel_id,
                    frame: header.sequence,
                    log_time: header.log_time,
                    publish_time: header.publish_time,
                    data: data.into_owned(),
                }),
                Ok(Record::DataEnd(_) | Record::Footer(_)) => break "the end of its data section".to_string(),
                Ok(_) => {}
            },
        }
    };
    // The rounds, in file order; the last is left out unless the data section ended cleanly.
    let mut rounds: Vec<Vec<Message>> = Vec::new();
    for m in messages {
        match rounds.last_mut() {
            Some(r) if r[0].publish_time == m.publish_time => r.push(m),
            _ => rounds.push(vec![m]),
        }
    }
    let dropped = if stopped == "the end of its data section" { 0 } else { rounds.pop().map_or(0, |r| r.len()) };
    let fps = run_fps(&rounds, &channels).ok_or_else(|| LogError::Corrupt {
        path: input.to_path_buf(),
        detail: format!("no complete frame with its {RUN_INFO} record to recover (reading stopped at {stopped})"),
    })?;
    let mut rec = Recorder::create(output, fps, None)?;
    let mut kept = 0;
    for round in &rounds {
        for m in round {
            let (topic, schema_id, encoding) = &channels[&m.channel];
            let empty = SchemaRecord { name: String::new(), encoding: String::new(), data: Vec::new() };
            let schema = schemas.get(schema_id).unwrap_or(&empty);
            rec.log_encoded(topic, schema, encoding, m.frame, m.log_time, &m.data)?;
            kept += 1;
        }
        rec.commit_frame()?;
    }
    let frames = rounds.len() as u32;
    rec.finish_cut_short(&format!("recovered from {}: {frames} complete frames", input.display()))?;
    Ok(Recovered { frames, messages: kept, dropped, stopped })
}

/// The frame rate of the recording's `/run/info`, among the complete rounds.
fn run_fps(rounds: &[Vec<Message>], channels: &BTreeMap<u16, (String, u16, String)>) -> Option<f64> {
    rounds.iter().flatten().find(|m| channels.get(&m.channel).is_some_and(|c| c.0 == RUN_INFO)).and_then(|m| {
        let info: RunInfo = serde_json::from_slice(&m.data).ok()?;
        Some(info.fps)
    })
}

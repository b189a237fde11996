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

/// Where [`recover`] writes `output` until it is whole: `<stem>.recovering.mcap` (not the
/// recorder's `<stem>.partial.mcap`, which is the usual input).
pub fn recovering_path(output: &Path) -> std::path::PathBuf {
    output.with_extension("recovering.mcap")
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
                Ok(Record::Message { header, .. }) if !channels.contains_key(&header.channel_id) => {
                    break format!("damage: a message on channel {}, which the file never declares", header.channel_id);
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
    let mut rec = Recorder::create_via(output, &recovering_path(output), fps, None)?;
    let mut kept = 0;
    for round in &rounds {
        if crate::stop::requested() {
            return Err(LogError::Interrupted { path: recovering_path(output), written: kept });
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
        [&[opcode][..], &(body.len() as u64).to_le_bytes(), body].concat()
    }

    fn string(s: &str) -> Vec<u8> {
        [&(s.len() as u32).to_le_bytes()[..], s.as_bytes()].concat()
    }

    fn message(channel: u16, publish_time: u64, data: &[u8]) -> Vec<u8> {
        let head = [&channel.to_le_bytes()[..], &0u32.to_le_bytes(), &0u64.to_le_bytes(), &publish_time.to_le_bytes()];
        record(0x05, &[&head.concat()[..], data].concat())
    }

    /// Found by the fuzz loop: a message on a channel the file never declared, in a round that
    /// is kept, panicked on the channel lookup. Laid by hand: `/run/info` on channel 1, then a
    /// message on channel 7 in the same round, then a second round.
    #[test]
    fn a_message_on_an_undeclared_channel_stops_the_reading() {
        let info = RunInfo {
            vsph_version: "0".into(),
            input: "x".into(),
            fps: 25.0,
            width: 1,
            height: 1,
            stages: vec!["frames".into()],
            scene_toml: String::new(),
        };
        let info = serde_json::to_vec(&info).unwrap();
        let header = [string(""), string("")].concat();
        let channel =
            [&1u16.to_le_bytes()[..], &0u16.to_le_bytes(), &string(RUN_INFO), &string("json"), &0u32.to_le_bytes()]
                .concat();
        let bytes = [
            mcap::MAGIC.to_vec(),
            record(0x01, &header),
            record(0x04, &channel),
            message(1, 0, &info),
            message(7, 0, b"payload"),
            message(1, 40_000_000, &info),
        ]
        .concat();
        let dir = std::env::temp_dir().join(format!("vsph-recover-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("in.mcap"), bytes).unwrap();
        let e = recover(&dir.join("in.mcap"), &dir.join("out.mcap")).unwrap_err().to_string();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(e.contains("a message on channel 7, which the file never declares"), "{e}");
    }
}

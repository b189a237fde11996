//! An image topic of an MCAP file (`foxglove.RawImage` or `foxglove.CompressedImage`) as a clip:
//! `/video/frame` of a vsph recording by default, else the first image channel.

use std::path::{Path, PathBuf};

use super::{FrameSource, Result, SourceFrame, VideoError};
use crate::artifact::Artifact;
use crate::log::codec::{self, ChannelKind};
use crate::log::error::LogError;
use crate::log::reader::{LogReader, Messages, ReadOrder};
use crate::log::topics::VIDEO_FRAME;

/// Frames are read from the file as they are asked for: a clip longer than memory streams.
pub struct McapSource {
    name: String,
    input: String,
    schema_name: String,
    frames: Messages<LogReader>,
    fps: Option<f64>,
}

impl McapSource {
    pub fn open(path: &Path, topic: Option<&str>) -> Result<Self> {
        let input = path.display().to_string();
        let recording =
            |e: crate::log::error::LogError| VideoError::Recording { input: input.clone(), source: e.into() };
        let log = LogReader::open(path).map_err(recording)?;
        let kind = ChannelKind::Image;
        let topic = match topic {
            Some(t) => t.to_string(),
            None if log.has_topic(VIDEO_FRAME) => VIDEO_FRAME.to_string(),
            None => match log.channels().into_iter().find(|c| kind.accepts(&c.schema_name, &c.message_encoding)) {
                Some(c) => c.topic,
                None => {
                    return Err(VideoError::format(
                        input,
                        "has no image channel (foxglove.RawImage or foxglove.CompressedImage)",
                    ));
                }
            },
        };
        let schema_name = log.check_channel(&topic, &kind).map_err(recording)?;
        let fps = match log.run_info() {
            Ok(info) => Some(info.fps),
            Err(_) => rate_of(&log, &topic),
        };
        let frames = log.into_stream(Some(&[topic.as_str()]), ReadOrder::LogTime).map_err(recording)?;
        Ok(Self { name: format!("{}:{topic}", path.display()), input, schema_name, frames, fps })
    }
}

/// The frame rate of a topic from its first and last log times, for a file without `/run/info`.
fn rate_of(log: &LogReader, topic: &str) -> Option<f64> {
    let (mut count, mut first, mut last) = (0u64, None, 0u64);
    for m in log.stream(Some(&[topic]), ReadOrder::LogTime).ok()? {
        let t = m.ok()?.log_time;
        first.get_or_insert(t);
        (count, last) = (count + 1, t);
    }
    let span = last.checked_sub(first?)?;
    (count > 1 && span > 0).then(|| (count - 1) as f64 * 1e9 / span as f64)
}

impl FrameSource for McapSource {
    fn describe(&self) -> String {
        self.name.clone()
    }

    fn fps(&self) -> Option<f64> {
        self.fps
    }

    fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        let Some(message) = self.frames.next() else { return Ok(None) };
        let recording = |source: LogError| VideoError::Recording { input: self.input.clone(), source: source.into() };
        let message = message.map_err(recording)?;
        let path = PathBuf::from(&self.input);
        let decoded = codec::decode(&ChannelKind::Image, &self.schema_name, &message.data).map_err(|source| {
            recording(LogError::Decode { path, topic: message.topic.clone(), frame: message.frame, source })
        })?;
        match decoded {
            Artifact::Image(image) => Ok(Some(SourceFrame { image, beside: Vec::new() })),
            _ => unreachable!("the image codec yields images"),
        }
    }
}

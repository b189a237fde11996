//! An image topic of an MCAP file (`foxglove.RawImage` or `foxglove.CompressedImage`) as a clip:
//! `/video/frame` of a vsph recording by default, else the first image channel.

use std::path::Path;

use super::{FrameSource, Result, SourceFrame, VideoError};
use crate::artifact::Artifact;
use crate::log::codec::ChannelKind;
use crate::log::reader::LogReader;
use crate::log::topics::VIDEO_FRAME;

pub struct McapSource {
    name: String,
    frames: std::vec::IntoIter<(u32, Artifact)>,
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
        let msgs = log.read(&topic, &kind).map_err(recording)?;
        let fps = log.run_info().ok().map(|i| i.fps).or_else(|| {
            let raw = log.raw_messages(Some(&[topic.as_str()])).ok()?;
            let span = raw.last()?.log_time.checked_sub(raw.first()?.log_time)?;
            (raw.len() > 1 && span > 0).then(|| (raw.len() - 1) as f64 * 1e9 / span as f64)
        });
        Ok(Self { name: format!("{}:{topic}", path.display()), frames: msgs.into_iter(), fps })
    }
}

impl FrameSource for McapSource {
    fn describe(&self) -> String {
        self.name.clone()
    }

    fn fps(&self) -> Option<f64> {
        self.fps
    }

    fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        Ok(self.frames.next().map(|(_, a)| match a {
            Artifact::Image(image) => SourceFrame { image, truth: Vec::new() },
            _ => unreachable!("the image codec yields images"),
        }))
    }
}

//! What a recording keeps. Bytes are a cost too: by default every channel at every frame; the
//! user may leave channels out by name (`vsph record --drop`) and keep the heavy ones (point
//! clouds and meshes, [`is_heavy`]) only every Nth frame (`--heavy-every`). The stages still
//! see every message; only the file holds less. What was left out is regenerated exactly by
//! `vsph replay --from STAGE` with the stage that writes it, because every stage is a pure
//! function of its logged inputs: replay checks that the inputs it needs are whole and names the
//! stage to replay from where they are not (a recording lists the topics it left out at some
//! frame in its status record, `partial`).

use super::codec::ChannelKind;
use super::topics::{self, RUN_INFO, VIDEO_FRAME, VIDEO_PLATE};

/// Channels a recording cannot leave out: replay starts from them.
const ALWAYS_KEPT: [&str; 3] = [RUN_INFO, VIDEO_FRAME, VIDEO_PLATE];

/// The channels and frames a recording keeps.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Retention {
    /// Topics left out at every frame (declared channels; `/sph/solid/` and `/mesh/solid/` stand
    /// for every solid's).
    drop: Vec<String>,
    /// The heavy channels at frames 0, N, 2N, … only (1: every frame).
    heavy_every: u32,
}

impl Default for Retention {
    fn default() -> Self {
        Self { drop: Vec::new(), heavy_every: 1 }
    }
}

/// Whether `topic` is a heavy channel: a point cloud or a mesh (the bulk of a recording's bytes).
pub fn is_heavy(topic: &str) -> bool {
    matches!(topics::kind_of(topic), Some(ChannelKind::Particles | ChannelKind::Mesh))
}

/// A channel that cannot be left out, or a topic that is no channel.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum RetentionError {
    #[error("{0}: no such channel (see the channel table in README, or `vsph inspect`)")]
    Unknown(String),
    #[error("{0}: replay starts from this channel, so a recording always keeps it")]
    Required(String),
    #[error("the heavy channels' interval must be at least 1 frame (1 keeps every frame)")]
    ZeroEvery,
}

impl Retention {
    /// Leaves out `drop` (declared channels, not `/run/info` or `/video/frame`) and keeps the
    /// heavy channels every `heavy_every` frames.
    pub fn new(drop: &[String], heavy_every: u32) -> Result<Self, RetentionError> {
        if heavy_every == 0 {
            return Err(RetentionError::ZeroEvery);
        }
        for t in drop {
            if ALWAYS_KEPT.contains(&t.as_str()) {
                return Err(RetentionError::Required(t.clone()));
            }
            let solid_prefix = matches!(t.as_str(), "/sph/solid/" | "/mesh/solid/");
            if topics::channel_of(t).is_none() && !solid_prefix {
                return Err(RetentionError::Unknown(t.clone()));
            }
        }
        Ok(Self { drop: drop.to_vec(), heavy_every })
    }

    /// Whether the message on `topic` for video frame `frame` is written.
    pub fn keeps(&self, topic: &str, frame: u32) -> bool {
        let dropped =
            self.drop.iter().any(|d| if d.ends_with('/') { topic.starts_with(d.as_str()) } else { d == topic });
        !dropped && (self.heavy_every == 1 || !is_heavy(topic) || frame.is_multiple_of(self.heavy_every))
    }

    /// Whether everything is kept.
    pub fn is_all(&self) -> bool {
        self.drop.is_empty() && self.heavy_every == 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heavy_channels_are_kept_every_nth_frame_and_dropped_ones_never() {
        let keep = Retention::new(&["/mesh/fluid".into(), "/sph/solid/".into()], 3).unwrap();
        assert!(!keep.keeps("/mesh/fluid", 0));
        assert!(!keep.keeps("/sph/solid/box", 4) && !keep.keeps("/sph/solid/box/stats", 4));
        assert!(keep.keeps("/sph/state", 3) && !keep.keeps("/sph/state", 4));
        assert!(keep.keeps("/sph/state/stats", 4) && keep.keeps("/recon/height", 4) && keep.keeps("/video/frame", 4));
        assert!(is_heavy("/recon/volume") && is_heavy("/mesh/solid/box") && !is_heavy("/video/frame"));
        assert!(Retention::default().is_all() && !keep.is_all());
    }

    #[test]
    fn unknown_and_required_channels_are_refused_by_name() {
        assert_eq!(Retention::new(&["/sph/stat".into()], 1), Err(RetentionError::Unknown("/sph/stat".into())));
        assert_eq!(Retention::new(&["/video/frame".into()], 1), Err(RetentionError::Required("/video/frame".into())));
        assert_eq!(Retention::new(&[], 0), Err(RetentionError::ZeroEvery));
    }
}

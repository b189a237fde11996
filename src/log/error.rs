//! What can go wrong writing or reading a recording, with the file (and the topic and frame)
//! it concerns.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("cannot create {}", path.display())]
    Create {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Writing failed (a full disk, a closed device); what was committed before is kept.
    #[error("cannot write {}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("cannot move the finished recording {} to {}", from.display(), to.display())]
    Rename {
        from: PathBuf,
        to: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("frame rate {0} must be a positive number")]
    FrameRate(f64),
    #[error("unknown topic {0}")]
    UnknownTopic(String),
    #[error("{topic}, frame {frame}")]
    Encode {
        topic: String,
        frame: u32,
        #[source]
        source: super::codec::CodecError,
    },
    #[error("the recorder of {} is already finished", .0.display())]
    Finished(PathBuf),
    #[error("the Rerun mirror")]
    Mirror(#[source] anyhow::Error),
}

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
    /// The output path holds a device, a folder or a fifo, which a finished recording would
    /// replace (`--out /dev/null` once replaced the device node).
    #[error("{} is not a regular file; a recording is written to a file", .0.display())]
    NotAFile(PathBuf),
    #[error(transparent)]
    Output(#[from] crate::outputs::OutputError),
    #[error("interrupted (Ctrl-C or a stop signal) with {written} written to {}", path.display())]
    Interrupted { path: PathBuf, written: usize },
    #[error(
        "{} exists: another run is writing it, or a run was cut short there (recover its frames with `vsph recover {} OUT.mcap`, or delete it)",
        .0.display(), .0.display()
    )]
    PartialExists(PathBuf),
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
    #[error("cannot read {}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{} is not an MCAP file (it does not start with the MCAP magic bytes)", .0.display())]
    NotMcap(PathBuf),
    #[error(
        "{} is a truncated MCAP file (no footer: the recording was cut off before it was finished; `vsph recover` rewrites its complete frames)",
        .0.display()
    )]
    Truncated(PathBuf),
    /// The file's structure contradicts itself (a CRC, an offset, a length).
    #[error("{} is a corrupt MCAP file: {detail}", path.display())]
    Corrupt { path: PathBuf, detail: String },
    #[error("{} is a corrupt MCAP file", path.display())]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{} has no channel {topic}", path.display())]
    NoChannel { path: PathBuf, topic: String },
    /// `found` and `expected`: "`<schema>` with message encoding `<encoding>`".
    #[error("{}: channel {topic} has schema {found}, expected {expected}", path.display())]
    WrongSchema { path: PathBuf, topic: String, found: String, expected: String },
    #[error("{}: {topic}, frame {frame}", path.display())]
    Decode {
        path: PathBuf,
        topic: String,
        frame: u32,
        #[source]
        source: super::codec::CodecError,
    },
    #[error("{}: {topic} is empty or malformed ({detail})", path.display())]
    RunInfo { path: PathBuf, topic: &'static str, detail: String },
    /// A recording without the channels a command reads (`what`: e.g. "meshes").
    #[error("{} holds no {what} (record through the `{stage}` stage first)", path.display())]
    Missing { path: PathBuf, what: String, stage: &'static str },
    #[error("{} has no statistics channel starting with `{prefix}`", path.display())]
    NoStatistics { path: PathBuf, prefix: String },
    #[error("a diff's tolerance {0}: must be a number >= 0")]
    Tolerance(f64),
    /// A file written from a recording (an exported mesh or frame).
    #[error("cannot write {}", path.display())]
    Export {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

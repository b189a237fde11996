//! What can go wrong reading a clip, with the input (and frame) it concerns, and the frame-size
//! limit checked before a decoder allocates a frame.

use std::path::PathBuf;

/// Largest frame read, in pixels (4096 × 4096: 48 MiB of rgb8). The paper's clips are 352 × 288;
/// a header claiming more than this is refused before its frame is allocated.
pub const MAX_FRAME_PIXELS: u64 = 4096 * 4096;

#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("input {} does not exist", .0.display())]
    Missing(PathBuf),
    #[error("cannot read {input}")]
    Io {
        input: String,
        #[source]
        source: std::io::Error,
    },
    /// The container or its header is not what it claims to be.
    #[error("{input}: {problem}")]
    Format { input: String, problem: String },
    /// One frame of an otherwise readable input is broken.
    #[error("{input}: frame {frame} {problem}")]
    Frame { input: String, frame: u32, problem: String },
    #[error("{input}: frame {frame} is {}x{} but the first frame is {}x{}", size.0, size.1, first.0, first.1)]
    SizeChanged { input: String, frame: u32, size: (u32, u32), first: (u32, u32) },
    #[error(
        "{} is {}x{} but {} is {}x{}: all frames of a clip need one size",
        file.display(), size.0, size.1, first_file.display(), first.0, first.1
    )]
    FileSizeChanged { file: PathBuf, size: (u32, u32), first_file: PathBuf, first: (u32, u32) },
    #[error(
        "{input}: frames of {width}x{height} px would need {} MiB each; vsph reads frames of at most {MAX_FRAME_PIXELS} pixels (4096x4096)",
        width.saturating_mul(*height).saturating_mul(3) / (1 << 20)
    )]
    TooLarge { input: String, width: u64, height: u64 },
    #[error("cannot decode {input}")]
    Decode {
        input: String,
        #[source]
        source: image::ImageError,
    },
    #[error(
        "reading {input} needs ffmpeg on PATH ({source}); install it (e.g. `apt-get install ffmpeg`) or give a directory of PNG frames, a .y4m or a .gif"
    )]
    NoFfmpeg { input: String, source: std::io::Error },
    /// An MCAP recording used as the clip could not be read.
    #[error("{input}")]
    Recording {
        input: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl VideoError {
    pub(super) fn format(input: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::Format { input: input.into(), problem: problem.into() }
    }

    pub(super) fn frame(input: impl Into<String>, frame: u32, problem: impl Into<String>) -> Self {
        Self::Frame { input: input.into(), frame, problem: problem.into() }
    }

    pub(super) fn io(input: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io { input: input.into(), source }
    }
}

/// Refuses a frame size of more than [`MAX_FRAME_PIXELS`] (or zero) before anything is allocated
/// for it.
pub fn check_frame_size(input: &str, width: u64, height: u64) -> Result<(), VideoError> {
    if width == 0 || height == 0 {
        return Err(VideoError::format(input, format!("frames of {width}x{height} px are empty")));
    }
    if width.saturating_mul(height) > MAX_FRAME_PIXELS {
        return Err(VideoError::TooLarge { input: input.to_string(), width, height });
    }
    Ok(())
}

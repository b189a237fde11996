//! Frame sources: the input video of the `frames` stage (`/video/frame`).
//!
//! A directory of images (PNG, JPEG, PGM/PPM, BMP, sorted by name), a `.y4m` file, an animated
//! GIF, an image topic of an MCAP file (RawImage or CompressedImage), the built-in synthetic
//! clips, or any other container through `ffmpeg` on PATH. Colour is kept (rgb8); the SFS stage
//! takes luma from it. Every frame of a clip must have the size of the first, and at most
//! [`MAX_FRAME_PIXELS`] pixels: a header that claims more is refused before anything is
//! allocated for it. Failures are [`VideoError`]s naming the input and, where there is one, the
//! frame.

mod dir;
mod error;
mod ffmpeg;
mod gif;
mod mcap_topic;
mod synth;
mod y4m;

use std::path::Path;

use crate::artifact::{Artifact, RgbImage};

pub use error::{MAX_FRAME_PIXELS, VideoError, check_frame_size};
pub use synth::SynthSource;

pub type Result<T, E = VideoError> = std::result::Result<T, E>;

/// One input frame, with the truth channels of synthetic input.
pub struct SourceFrame {
    pub image: RgbImage,
    pub truth: Vec<(&'static str, Artifact)>,
}

/// A stream of frames of one size.
pub trait FrameSource {
    /// What the source reads, for the run info and messages.
    fn describe(&self) -> String;
    /// Frame rate the input carries, if any.
    fn fps(&self) -> Option<f64>;
    /// The next frame, or `None` at the end.
    fn next_frame(&mut self) -> Result<Option<SourceFrame>>;
}

/// Opens `input` by its kind: a directory, `.y4m`, `.gif`, `.mcap` (image `topic`, by default
/// `/video/frame` or the first image channel), one still image (a frame), else through ffmpeg.
pub fn open(input: &Path, topic: Option<&str>) -> Result<Box<dyn FrameSource>> {
    if !input.exists() {
        return Err(VideoError::Missing(input.to_path_buf()));
    }
    if input.is_dir() {
        return Ok(Box::new(dir::DirSource::open(input)?));
    }
    let ext = input.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    Ok(match ext.as_str() {
        "y4m" => Box::new(y4m::Y4mSource::open(input)?),
        "gif" => Box::new(gif::GifSource::open(input)?),
        "mcap" => Box::new(mcap_topic::McapSource::open(input, topic)?),
        e if dir::EXTENSIONS.contains(&e) => Box::new(dir::DirSource::file(input)),
        _ => Box::new(ffmpeg::open(input)?),
    })
}

/// Frame range and stride over another source, with a size check on every frame.
pub struct Selected {
    inner: Box<dyn FrameSource>,
    first: u32,
    count: u32,
    stride: u32,
    /// Index of the next frame `inner` yields.
    next_index: u32,
    yielded: u32,
    size: Option<(u32, u32)>,
}

impl Selected {
    /// Frames `first`, `first + stride`, ... of `inner`, at most `count` of them (0 = all).
    pub fn new(inner: Box<dyn FrameSource>, first: u32, count: u32, stride: u32) -> Self {
        Self { inner, first, count, stride: stride.max(1), next_index: 0, yielded: 0, size: None }
    }

    pub fn describe(&self) -> String {
        self.inner.describe()
    }

    /// Frame rate of the selected frames (the input's divided by the stride), if known.
    pub fn fps(&self) -> Option<f64> {
        self.inner.fps().map(|f| f / f64::from(self.stride))
    }

    pub fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        if self.count != 0 && self.yielded >= self.count {
            return Ok(None);
        }
        let want = self.first + self.yielded * self.stride;
        loop {
            let index = self.next_index;
            let Some(frame) = self.inner.next_frame()? else {
                return Ok(None);
            };
            self.next_index += 1;
            if index < want {
                continue;
            }
            let size = (frame.image.width, frame.image.height);
            match self.size {
                None if size.0 == 0 || size.1 == 0 => {
                    return Err(VideoError::frame(self.describe(), index, format!("is empty ({}x{})", size.0, size.1)));
                }
                None => self.size = Some(size),
                Some(first) if first != size => {
                    return Err(VideoError::SizeChanged { input: self.describe(), frame: index, size, first });
                }
                Some(_) => {}
            }
            self.yielded += 1;
            return Ok(Some(frame));
        }
    }
}

fn rgb_of(img: image::DynamicImage) -> RgbImage {
    let rgb = img.to_rgb8();
    RgbImage { width: rgb.width(), height: rgb.height(), data: rgb.into_raw() }
}

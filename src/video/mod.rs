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
pub mod plate;
mod synth;
mod y4m;

use std::path::Path;

use crate::artifact::{Artifact, RgbImage};

pub use error::{MAX_FRAME_PIXELS, VideoError, check_frame_size};
pub use synth::SynthSource;

pub type Result<T, E = VideoError> = std::result::Result<T, E>;

/// One input frame, with the channels published beside it: a synthetic clip's truth, an
/// oblique clip's plate as filmed.
pub struct SourceFrame {
    pub image: RgbImage,
    pub beside: Vec<(&'static str, Artifact)>,
}

/// A stream of frames of one size.
pub trait FrameSource {
    /// What the source reads, for the run info and messages.
    fn describe(&self) -> String;
    /// Frame rate the input carries, if any.
    fn fps(&self) -> Option<f64>;
    /// The next frame, or `None` at the end.
    fn next_frame(&mut self) -> Result<Option<SourceFrame>>;
    /// Passes over the next frame; whether there was one. A source that can tell without
    /// decoding it (an image directory) does so: a shard passes over the frames before its own.
    fn skip_frame(&mut self) -> Result<bool> {
        Ok(self.next_frame()?.is_some())
    }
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

    /// Passes over the next selected frame without decoding it where the source can (its size
    /// is then not checked); whether there was one.
    pub fn skip_frame(&mut self) -> Result<bool> {
        if self.count != 0 && self.yielded >= self.count {
            return Ok(false);
        }
        let want = self.first + self.yielded * self.stride;
        while self.next_index <= want {
            if !self.inner.skip_frame()? {
                return Ok(false);
            }
            self.next_index += 1;
        }
        self.yielded += 1;
        Ok(true)
    }

    pub fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        if self.count != 0 && self.yielded >= self.count {
            return Ok(None);
        }
        let want = self.first + self.yielded * self.stride;
        // The frames the selection leaves out, passed over.
        while self.next_index < want {
            if !self.inner.skip_frame()? {
                return Ok(None);
            }
            self.next_index += 1;
        }
        let index = self.next_index;
        let Some(frame) = self.inner.next_frame()? else {
            return Ok(None);
        };
        self.next_index += 1;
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
        Ok(Some(frame))
    }
}

fn rgb_of(img: image::DynamicImage) -> RgbImage {
    let rgb = img.to_rgb8();
    RgbImage { width: rgb.width(), height: rgb.height(), data: rgb.into_raw() }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frames 0..n of 1×1 px whose red value is their index, counting what it decodes.
    struct Counting {
        n: u8,
        next: u8,
        decoded: std::rc::Rc<std::cell::RefCell<Vec<u8>>>,
    }

    impl FrameSource for Counting {
        fn describe(&self) -> String {
            "counting".into()
        }
        fn fps(&self) -> Option<f64> {
            None
        }
        fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
            if self.next == self.n {
                return Ok(None);
            }
            self.decoded.borrow_mut().push(self.next);
            self.next += 1;
            let image = RgbImage { width: 1, height: 1, data: vec![self.next - 1, 0, 0] };
            Ok(Some(SourceFrame { image, beside: Vec::new() }))
        }
        fn skip_frame(&mut self) -> Result<bool> {
            let there = self.next < self.n;
            self.next += u8::from(there);
            Ok(there)
        }
    }

    #[test]
    fn a_selection_decodes_only_the_frames_it_yields() {
        let decoded = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
        let source = Counting { n: 12, next: 0, decoded: decoded.clone() };
        // Frames 2, 5, 8, 11; the second passed over, as a shard passes over the frames before its own.
        let mut s = Selected::new(Box::new(source), 2, 4, 3);
        let red = |f: Option<SourceFrame>| f.map(|f| f.image.data[0]);
        assert_eq!(red(s.next_frame().unwrap()), Some(2));
        assert!(s.skip_frame().unwrap());
        assert_eq!(red(s.next_frame().unwrap()), Some(8));
        assert_eq!(red(s.next_frame().unwrap()), Some(11));
        assert_eq!(red(s.next_frame().unwrap()), None);
        assert!(!s.skip_frame().unwrap());
        assert_eq!(*decoded.borrow(), [2, 8, 11]);
        // Past the input's end a skip says so.
        let mut short = Selected::new(Box::new(Counting { n: 3, next: 0, decoded }), 0, 0, 2);
        assert!(short.skip_frame().unwrap() && short.skip_frame().unwrap() && !short.skip_frame().unwrap());
    }
}

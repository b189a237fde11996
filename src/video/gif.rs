//! Animated GIF clips, composited frame by frame as they are read (a clip is never held whole).
//! The logical screen size is checked against [`super::MAX_FRAME_PIXELS`] before a frame is
//! decoded.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use image::{AnimationDecoder, ImageDecoder};

use super::{FrameSource, Result, SourceFrame, VideoError, check_frame_size, rgb_of};

pub struct GifSource {
    path: PathBuf,
    frames: std::iter::Peekable<image::Frames<'static>>,
    fps: Option<f64>,
    index: u32,
}

impl GifSource {
    pub fn open(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let file = File::open(path).map_err(|e| VideoError::io(&name, e))?;
        let decoder = image::codecs::gif::GifDecoder::new(BufReader::new(file))
            .map_err(|source| VideoError::Decode { input: name.clone(), source })?;
        let (width, height) = decoder.dimensions();
        check_frame_size(&name, width.into(), height.into())?;
        let mut frames = decoder.into_frames().peekable();
        let fps = match frames.peek() {
            Some(Ok(f)) => {
                let (num, den) = f.delay().numer_denom_ms();
                (num > 0).then(|| 1000.0 * f64::from(den) / f64::from(num))
            }
            _ => None,
        };
        Ok(Self { path: path.to_path_buf(), frames, fps, index: 0 })
    }
}

impl FrameSource for GifSource {
    fn describe(&self) -> String {
        self.path.display().to_string()
    }

    fn fps(&self) -> Option<f64> {
        self.fps
    }

    fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        let Some(frame) = self.frames.next() else {
            return Ok(None);
        };
        let frame =
            frame.map_err(|e| VideoError::frame(self.describe(), self.index, format!("cannot be decoded: {e}")))?;
        self.index += 1;
        Ok(Some(SourceFrame {
            image: rgb_of(image::DynamicImage::ImageRgba8(frame.into_buffer())),
            beside: Vec::new(),
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hostile run's GIF claiming a 65535² screen aborted allocating its frames.
    #[test]
    fn a_huge_logical_screen_is_refused_before_decoding() {
        let path = std::env::temp_dir().join(format!("vsph-huge-{}.gif", std::process::id()));
        // Logical screen 65535², a two-colour palette, and one 1×1 frame.
        let gif = b"GIF89a\xff\xff\xff\xff\x80\x00\x00\x00\x00\x00\xff\xff\xff,\x00\x00\x00\x00\x01\x00\x01\x00\x00\x02\x02\x44\x01\x00;";
        std::fs::write(&path, gif).unwrap();
        let e = GifSource::open(&path).err().map(|e| e.to_string());
        std::fs::remove_file(&path).unwrap();
        let e = e.expect("refused");
        assert!(e.contains("frames of 65535x65535 px would need 12287 MiB each"), "{e}");
    }
}

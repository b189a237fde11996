//! Animated GIF clips, composited frame by frame.

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use image::AnimationDecoder;

use super::{FrameSource, SourceFrame, rgb_of};

pub struct GifSource {
    path: PathBuf,
    frames: std::vec::IntoIter<image::Frame>,
    fps: Option<f64>,
}

impl GifSource {
    pub fn open(path: &Path) -> Result<Self> {
        let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
        let decoder = image::codecs::gif::GifDecoder::new(BufReader::new(file))
            .with_context(|| format!("{} is not a readable GIF", path.display()))?;
        let frames = decoder
            .into_frames()
            .collect_frames()
            .with_context(|| format!("cannot decode the frames of {}", path.display()))?;
        let fps = frames.first().and_then(|f| {
            let (num, den) = f.delay().numer_denom_ms();
            (num > 0).then(|| 1000.0 * f64::from(den) / f64::from(num))
        });
        Ok(Self { path: path.to_path_buf(), frames: frames.into_iter(), fps })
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
        Ok(self.frames.next().map(|f| SourceFrame {
            image: rgb_of(image::DynamicImage::ImageRgba8(f.into_buffer())),
            truth: Vec::new(),
        }))
    }
}

//! A directory of still images, one frame per file, in name order.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use super::{FrameSource, SourceFrame, rgb_of};

const EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "pgm", "ppm", "pnm", "bmp"];

pub struct DirSource {
    dir: PathBuf,
    files: Vec<PathBuf>,
    next: usize,
    first_size: Option<(u32, u32, PathBuf)>,
}

impl DirSource {
    pub fn open(dir: &Path) -> Result<Self> {
        let mut files = Vec::new();
        for entry in std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))? {
            let path = entry?.path();
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
            if path.is_file() && EXTENSIONS.contains(&ext.as_str()) {
                files.push(path);
            }
        }
        if files.is_empty() {
            bail!("{} holds no images ({})", dir.display(), EXTENSIONS.join(", "));
        }
        files.sort();
        Ok(Self { dir: dir.to_path_buf(), files, next: 0, first_size: None })
    }
}

impl FrameSource for DirSource {
    fn describe(&self) -> String {
        self.dir.display().to_string()
    }

    fn fps(&self) -> Option<f64> {
        None
    }

    fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        let Some(path) = self.files.get(self.next) else {
            return Ok(None);
        };
        self.next += 1;
        let img = image::open(path).with_context(|| format!("cannot decode image {}", path.display()))?;
        let image = rgb_of(img);
        match &self.first_size {
            None => self.first_size = Some((image.width, image.height, path.clone())),
            Some((w, h, first)) if (*w, *h) != (image.width, image.height) => bail!(
                "{} is {}x{} but {} is {w}x{h}: all frames of a clip need one size",
                path.display(),
                image.width,
                image.height,
                first.display()
            ),
            Some(_) => {}
        }
        Ok(Some(SourceFrame { image, truth: Vec::new() }))
    }
}

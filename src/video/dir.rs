//! A directory of still images, one frame per file, in name order (or one image file, one
//! frame). Each file's size is read from its header and checked before it is decoded.

use std::path::{Path, PathBuf};

use super::{FrameSource, Result, SourceFrame, VideoError, check_frame_size, rgb_of};

/// The still-image files a directory's frames (or a one-frame input) may be.
pub const EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "pgm", "ppm", "pnm", "bmp"];

pub struct DirSource {
    dir: PathBuf,
    files: Vec<PathBuf>,
    next: usize,
    first_size: Option<(u32, u32, PathBuf)>,
}

impl DirSource {
    pub fn open(dir: &Path) -> Result<Self> {
        let name = dir.display().to_string();
        let mut files = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(|e| VideoError::io(&name, e))? {
            let path = entry.map_err(|e| VideoError::io(&name, e))?.path();
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
            if path.is_file() && EXTENSIONS.contains(&ext.as_str()) {
                files.push(path);
            }
        }
        if files.is_empty() {
            return Err(VideoError::format(name, format!("holds no images ({})", EXTENSIONS.join(", "))));
        }
        files.sort();
        Ok(Self { dir: dir.to_path_buf(), files, next: 0, first_size: None })
    }

    /// One still image as a clip of one frame.
    pub fn file(path: &Path) -> Self {
        Self { dir: path.to_path_buf(), files: vec![path.to_path_buf()], next: 0, first_size: None }
    }
}

impl FrameSource for DirSource {
    fn describe(&self) -> String {
        self.dir.display().to_string()
    }

    fn fps(&self) -> Option<f64> {
        None
    }

    fn skip_frame(&mut self) -> Result<bool> {
        let there = self.next < self.files.len();
        self.next += usize::from(there);
        Ok(there)
    }

    fn next_frame(&mut self) -> Result<Option<SourceFrame>> {
        let Some(path) = self.files.get(self.next) else {
            return Ok(None);
        };
        self.next += 1;
        let name = path.display().to_string();
        let decode = |source| VideoError::Decode { input: name.clone(), source };
        let (width, height) = image::image_dimensions(path).map_err(decode)?;
        match &self.first_size {
            None => check_frame_size(&name, width.into(), height.into())?,
            Some((w, h, first)) if (*w, *h) != (width, height) => {
                return Err(VideoError::FileSizeChanged {
                    file: path.clone(),
                    size: (width, height),
                    first_file: first.clone(),
                    first: (*w, *h),
                });
            }
            Some(_) => {}
        }
        let image = rgb_of(image::open(path).map_err(decode)?);
        self.first_size.get_or_insert((width, height, path.clone()));
        Ok(Some(SourceFrame { image, beside: Vec::new() }))
    }
}

//! The rendered animation as files (`vsph export --frames DIR`, and the end of `vsph record`):
//! every `/render/frame` of a recording as `frame_<frame:06>.png`, and, when `ffmpeg` is on
//! PATH, `animation.mp4` (H.264, yuv420p, at the recording's frame rate) from those files.
//! The folder is one vsph made ([`crate::outputs::own_folder`]): frame files an earlier export
//! left there are removed first, so it holds this recording's frames only, and a folder of
//! someone else's files is refused untouched.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::artifact::Artifact;
use crate::log::codec::ChannelKind;
use crate::log::error::LogError;
use crate::log::reader::LogReader;
use crate::log::topics::{RENDER_FRAME, VIDEO_FRAME, VIDEO_PLATE};

/// What [`export_frames`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    pub frames: Vec<PathBuf>,
    /// The MP4, or why there is none.
    pub mp4: Result<PathBuf, String>,
}

/// Writes the rendered frames of `log` into `dir` (and the MP4 when `mp4` is set).
pub fn export_frames(log: &Path, dir: &Path, mp4: bool) -> Result<Animation, LogError> {
    let reader = LogReader::open(log)?;
    if !reader.has_topic(RENDER_FRAME) {
        return Err(LogError::Missing { path: log.to_path_buf(), what: RENDER_FRAME.into(), stage: "render" });
    }
    let fps = reader.run_info()?.fps;
    crate::outputs::own_folder(dir, crate::outputs::kind::FRAMES, |name| {
        crate::outputs::numbered(name, "frame_", ".png") || name == "animation.mp4"
    })?;
    let frames = write_pngs(&reader, RENDER_FRAME, dir, "frame_")?.into_iter().map(|(_, path)| path).collect();
    let mp4 = if mp4 { encode_mp4(dir, fps) } else { Err("not asked for".into()) };
    Ok(Animation { frames, mp4 })
}

/// The input video's frames an export wrote ([`export_video_frames`]): each frame's number and
/// file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VideoFiles {
    /// `/video/frame`, as `frame_<frame:06>.png`.
    pub frames: Vec<(u32, PathBuf)>,
    /// `/video/plate` (a recording through a plate camera), as `plate_<frame:06>.png`.
    pub plates: Vec<(u32, PathBuf)>,
}

/// Writes the input video's frames of the recording `reader` reads into `dir`, the USD export's
/// textures ([`crate::surface::usd`]): `/video/frame`, the water's, and `/video/plate` where
/// recorded, the backplate's.
pub fn export_video_frames(reader: &LogReader, dir: &Path) -> Result<VideoFiles, LogError> {
    if !reader.has_topic(VIDEO_FRAME) {
        return Err(LogError::Missing { path: reader.path().to_path_buf(), what: VIDEO_FRAME.into(), stage: "frames" });
    }
    crate::outputs::own_folder(dir, crate::outputs::kind::VIDEO, |name| {
        crate::outputs::numbered(name, "frame_", ".png") || crate::outputs::numbered(name, "plate_", ".png")
    })?;
    let frames = write_pngs(reader, VIDEO_FRAME, dir, "frame_")?;
    let plates =
        if reader.has_topic(VIDEO_PLATE) { write_pngs(reader, VIDEO_PLATE, dir, "plate_")? } else { Vec::new() };
    Ok(VideoFiles { frames, plates })
}

/// Every image of `topic` as `dir/<prefix><frame:06>.png`, one at a time (a long recording's
/// frames are never held together): each frame's number and file.
fn write_pngs(reader: &LogReader, topic: &str, dir: &Path, prefix: &str) -> Result<Vec<(u32, PathBuf)>, LogError> {
    let mut frames = Vec::new();
    for (k, artifact) in reader.stream_decoded(topic, &ChannelKind::Image)? {
        if crate::stop::requested() {
            return Err(LogError::Interrupted { path: dir.to_path_buf(), written: frames.len() });
        }
        let Artifact::Image(img) = artifact? else { unreachable!("the image codec yields images") };
        let path = dir.join(format!("{prefix}{k:06}.png"));
        image::save_buffer(&path, &img.data, img.width, img.height, image::ExtendedColorType::Rgb8)
            .map_err(|e| LogError::Export { path: path.clone(), source: std::io::Error::other(e) })?;
        frames.push((k, path));
    }
    Ok(frames)
}

/// `ffmpeg` over `dir/frame_%06d.png`; an error message when ffmpeg is missing or fails.
fn encode_mp4(dir: &Path, fps: f64) -> Result<PathBuf, String> {
    let out = dir.join("animation.mp4");
    let status = Command::new("ffmpeg")
        .args(["-y", "-loglevel", "error", "-framerate", &fps.to_string(), "-i"])
        .arg(dir.join("frame_%06d.png"))
        // Even dimensions for yuv420p.
        .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p"])
        .arg(&out)
        .stdin(Stdio::null())
        .status();
    match status {
        Ok(s) if s.success() => Ok(out),
        Ok(s) => Err(format!("ffmpeg failed ({s})")),
        Err(e) => Err(format!("no ffmpeg on PATH ({e}); the PNG frames are written")),
    }
}

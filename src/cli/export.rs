//! `vsph export`: a recording's meshes as PLY or OBJ files or one USD stage, its rendered frames
//! as PNG (and MP4).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use super::common::report_animation;
use vsph::surface::export::{MeshFormat, export_meshes};

#[derive(Args)]
pub struct ExportArgs {
    /// Recording made through the `mesh` stage.
    file: PathBuf,
    /// Directory for the mesh files (created if missing).
    #[arg(long, value_name = "DIR", required_unless_present_any = ["frames", "usd"])]
    meshes: Option<PathBuf>,
    /// One USD stage (text, `.usda`): the fluid surface time-sampled, each solid's mesh under its
    /// time-sampled transform, the spray, the camera and the sun, the frame rate and metres per
    /// unit; the video's frames beside it as the water's texture (and the plate's as the
    /// backplate, under a plate camera).
    #[arg(long, value_name = "FILE")]
    usd: Option<PathBuf>,
    /// Directory for the rendered frames as PNG files and animation.mp4.
    #[arg(long, value_name = "DIR")]
    frames: Option<PathBuf>,
    /// File format: binary PLY with normals, or OBJ with an MTL.
    #[arg(long, value_enum, default_value = "ply")]
    format: ExportFormat,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ExportFormat {
    Ply,
    Obj,
}

pub fn run(a: ExportArgs) -> Result<ExitCode> {
    let format = match a.format {
        ExportFormat::Ply => MeshFormat::Ply,
        ExportFormat::Obj => MeshFormat::Obj,
    };
    let mut writes: Vec<(&str, &std::path::Path)> = Vec::new();
    if let Some(dir) = &a.meshes {
        writes.push(("--meshes", dir));
    }
    if let Some(dir) = &a.frames {
        writes.push(("--frames", dir));
    }
    let video = a.usd.as_deref().map(vsph::surface::usd::video_folder);
    if let (Some(file), Some(video)) = (&a.usd, &video) {
        if file.extension().is_none_or(|e| e != "usda") {
            anyhow::bail!("--usd {}: the stage is written as text, to a file named .usda", file.display());
        }
        writes.push(("--usd", file));
        writes.push(("the stage's video frames", video));
    }
    vsph::outputs::check_paths(&[("the recording", &a.file)], &writes)?;
    if let Some(dir) = &a.meshes {
        let files = export_meshes(&a.file, dir, format)?;
        outln!("wrote {} mesh files to {}", files.len(), dir.display());
    }
    if let Some(file) = &a.usd {
        let stage = vsph::surface::usd::export_usda(&a.file, file, video.as_deref())?;
        outln!(
            "wrote {} ({} frames of the fluid surface, {} solids{}{})",
            stage.path.display(),
            stage.frames,
            stage.solids.len(),
            stage.spray.map_or(String::new(), |n| format!(", spray points (at most {n} a frame)")),
            match (&video, stage.textured, stage.backplate) {
                (Some(dir), true, false) =>
                    format!("; the water textured with the video's frames in {}", dir.display()),
                (Some(dir), true, true) => format!(
                    "; the water textured with the video's frames and the backplate with the plate's, in {}",
                    dir.display()
                ),
                _ => "; the recording holds no video frames to texture the water with".into(),
            }
        );
    }
    if let Some(dir) = &a.frames {
        report_animation(&vsph::render::animation::export_frames(&a.file, dir, true)?, dir);
    }
    Ok(ExitCode::SUCCESS)
}

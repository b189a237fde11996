//! `vsph export`: a recording's meshes as PLY or OBJ files, its rendered frames as PNG (and MP4).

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
    #[arg(long, value_name = "DIR", required_unless_present = "frames")]
    meshes: Option<PathBuf>,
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
    vsph::outputs::check_paths(&[("the recording", &a.file)], &writes)?;
    if let Some(dir) = &a.meshes {
        let files = export_meshes(&a.file, dir, format)?;
        outln!("wrote {} mesh files to {}", files.len(), dir.display());
    }
    if let Some(dir) = &a.frames {
        report_animation(&vsph::render::animation::export_frames(&a.file, dir, true)?, dir);
    }
    Ok(ExitCode::SUCCESS)
}

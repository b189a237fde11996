//! `vsph scene`: the annotated default scene, or a scene file checked (its values and its
//! solids' mesh files) and printed complete.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;

use vsph::scene::{DEFAULT_SCENE_TOML, Scene};

#[derive(Args)]
pub struct SceneArgs {
    /// Print the complete annotated default scene.
    #[arg(long)]
    default: bool,
    /// Check a scene file and print it complete.
    #[arg(long, conflicts_with = "default")]
    check: Option<PathBuf>,
}

pub fn run(a: SceneArgs) -> Result<ExitCode> {
    match a.check {
        Some(path) => {
            let scene = Scene::from_file(&path)?;
            // The solids' mesh files are read, as a recording would.
            vsph::stages::solid_specs(&scene).with_context(|| format!("scene {}", path.display()))?;
            out!("{}", scene.to_toml());
        }
        None => out!("{DEFAULT_SCENE_TOML}"),
    }
    Ok(ExitCode::SUCCESS)
}

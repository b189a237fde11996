//! `vsph scene`: the annotated default scene, or a scene file checked and printed complete.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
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
        Some(path) => print!("{}", Scene::from_file(&path)?.to_toml()),
        None => print!("{DEFAULT_SCENE_TOML}"),
    }
    Ok(ExitCode::SUCCESS)
}

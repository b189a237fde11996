//! `vsph inspect`: what a recording holds, or one prefix's statistics as a table. A recording
//! marked as cut short is listed with its reason and exits with code 1.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct InspectArgs {
    file: PathBuf,
    /// Also print the recorded scene.
    #[arg(long)]
    scene: bool,
    /// Print the per-frame statistics of the `/…/stats` channels starting with this prefix
    /// as a table instead (e.g. `/correct/prediction`, `/sph/solid/box`).
    #[arg(long, value_name = "PREFIX")]
    stats: Option<String>,
}

pub fn run(a: InspectArgs) -> Result<ExitCode> {
    if let Some(prefix) = &a.stats {
        out!("{}", vsph::log::inspect::stats_table(&a.file, prefix)?);
        return Ok(ExitCode::SUCCESS);
    }
    let i = vsph::log::inspect::inspect(&a.file)?;
    out!("{i}");
    if a.scene
        && let Some(r) = &i.run
    {
        outln!("\n{}", r.scene_toml);
    }
    Ok(if i.cut_short.is_some() { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

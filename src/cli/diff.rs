//! `vsph diff`: two recordings compared channel by channel (exit 0 equal, 1 different, 2 when
//! nothing was compared or a file cannot be read).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;
use vsph::log::error::LogError;

#[derive(Args)]
pub struct DiffArgs {
    a: PathBuf,
    b: PathBuf,
    /// Only channels matching this glob (`*`, `?`), e.g. '/sph/*'.
    #[arg(long)]
    channels: Option<String>,
    /// Largest absolute difference still equal.
    #[arg(long, default_value_t = 0.0)]
    tol: f64,
    /// Also compare /run/timing (wall-clock, different on every run).
    #[arg(long)]
    include_timing: bool,
}

pub fn run(a: DiffArgs) -> Result<ExitCode> {
    let report =
        vsph::log::diff::diff(&a.a, &a.b, a.channels.as_deref(), a.tol, a.include_timing).map_err(|e| match e {
            LogError::Tolerance(_) => anyhow::Error::new(e).context("--tol"),
            e => e.into(),
        })?;
    // Nothing compared is no evidence of equality: a golden check with a mistyped pattern fails.
    anyhow::ensure!(
        !report.channels.is_empty(),
        "no channel of {} or {} matches {}; nothing was compared",
        a.a.display(),
        a.b.display(),
        a.channels.as_deref().map_or("any channel".to_string(), |g| format!("--channels '{g}'"))
    );
    out!("{report}");
    Ok(if report.equal() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

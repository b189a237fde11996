//! `vsph recover`: the complete frames of a recording whose writer was killed outright (no
//! summary, no footer), rewritten into a valid, indexed MCAP file marked as cut short.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct RecoverArgs {
    /// The unfinished recording (e.g. `run.partial.mcap` after `kill -9`).
    input: PathBuf,
    /// The recovered recording to write.
    output: PathBuf,
}

pub fn run(a: RecoverArgs) -> Result<ExitCode> {
    let recovering = vsph::log::recover::recovering_path(&a.output);
    vsph::outputs::check_paths(
        &[("the recording", &a.input)],
        &[("the output", &a.output), ("its partial file", &recovering)],
    )?;
    let r = vsph::log::recover::recover(&a.input, &a.output)?;
    eprintln!(
        "recovered {} complete frames ({} messages) into {}; left out {} messages of the last frame read; reading stopped at {}",
        r.frames,
        r.messages,
        a.output.display(),
        r.dropped,
        r.stopped
    );
    Ok(ExitCode::SUCCESS)
}

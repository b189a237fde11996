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
    // A complete recording has nothing to recover (rewritten, it would be marked cut short).
    if let Ok(log) = vsph::log::reader::LogReader::open(&a.input)
        && log.status()?.is_some_and(|s| s.get("status").map(String::as_str) == Some("complete"))
    {
        anyhow::bail!("{} is a complete recording: nothing to recover (copy it instead)", a.input.display());
    }
    let r = vsph::log::recover::recover(&a.input, &a.output)?;
    eprintln!(
        "recovered {} complete rounds, one per input frame read ({} messages) into {}; left out {} messages of the last round read; reading stopped at {}",
        r.frames,
        r.messages,
        a.output.display(),
        r.dropped,
        r.stopped
    );
    Ok(ExitCode::SUCCESS)
}

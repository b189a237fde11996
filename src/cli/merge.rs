//! `vsph merge`: shard recordings of one run (`vsph replay --frames a..b`) joined into the file
//! the whole run writes, byte for byte.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct MergeArgs {
    /// The shards, in any order.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// The merged recording to write.
    #[arg(long, short)]
    out: PathBuf,
}

pub fn run(a: MergeArgs) -> Result<ExitCode> {
    let partial = vsph::log::recorder::partial_path(&a.out);
    let reads: Vec<(&str, &std::path::Path)> = a.shards.iter().map(|s| ("a shard", s.as_path())).collect();
    vsph::outputs::check_paths(&reads, &[("the output", &a.out), ("its partial file", &partial)])?;
    let m = vsph::log::merge::merge(&a.shards, &a.out)?;
    eprintln!(
        "merged {} shards ({} rounds, {} messages) into {}",
        a.shards.len(),
        m.rounds,
        m.messages,
        m.path.display()
    );
    Ok(ExitCode::SUCCESS)
}

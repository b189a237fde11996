//! `vsph replay`: stages of a recording re-run on its logged inputs.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use super::common::MirrorArgs;
use vsph::pipeline::{self, ReplayMode};
use vsph::scene::Scene;

#[derive(Args)]
pub struct ReplayArgs {
    /// Recording to replay.
    log: PathBuf,
    /// Re-run this stage and all after it.
    #[arg(long, value_name = "STAGE", conflicts_with = "only", required_unless_present = "only")]
    from: Option<String>,
    /// Re-run only this stage.
    #[arg(long, value_name = "STAGE")]
    only: Option<String>,
    /// Scene overriding the recorded one.
    #[arg(long, short)]
    scene: Option<PathBuf>,
    /// Output MCAP file (default: <log>-replay.mcap).
    #[arg(long, short)]
    out: Option<PathBuf>,
    #[command(flatten)]
    mirror: MirrorArgs,
}

impl ReplayArgs {
    /// The recording it replays.
    pub(super) fn log(&self) -> &std::path::Path {
        &self.log
    }

    /// The recording it writes.
    pub(super) fn out(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| {
            self.log.with_file_name(format!(
                "{}-replay.mcap",
                self.log.file_stem().and_then(|s| s.to_str()).unwrap_or("run")
            ))
        })
    }

    pub(super) fn shard(&self) -> Option<&std::ops::Range<u32>> {
        self.mirror.frames.as_ref()
    }
}

pub fn run(a: ReplayArgs) -> Result<ExitCode> {
    let scene = a.scene.as_deref().map(Scene::from_file).transpose()?;
    let mode = match (&a.from, &a.only) {
        (Some(f), _) => ReplayMode::From(f.parse()?),
        (None, Some(o)) => ReplayMode::Only(o.parse()?),
        (None, None) => unreachable!("clap requires --from or --only"),
    };
    let out = a.mirror.output(a.out())?;
    let mut reads: Vec<(&str, &std::path::Path)> = vec![("the recording", &a.log)];
    if let Some(p) = &a.scene {
        reads.push(("--scene", p));
    }
    pipeline::check_output(&out, &reads, &[])?;
    let s = pipeline::replay(&a.log, mode, scene.as_ref(), &out)?;
    match &a.mirror.frames {
        Some(r) => eprintln!(
            "replayed {} on the rounds of frames {}..{} (a shard: `vsph merge` joins it with the others) to {}",
            s.stages.join(" → "),
            r.start,
            r.end,
            s.path.display()
        ),
        None => eprintln!("replayed {} ({} frames) to {}", s.stages.join(" → "), s.frames, s.path.display()),
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::{Cli, Command};
    use clap::Parser;
    use clap::error::ErrorKind;

    fn replay(args: &[&str]) -> Result<ReplayArgs, clap::Error> {
        match Cli::try_parse_from(["vsph", "replay", "run.mcap"].into_iter().chain(args.iter().copied()))?.command {
            Command::Replay(r) => Ok(r),
            _ => unreachable!("a replay command"),
        }
    }

    #[test]
    fn replay_takes_one_of_from_and_only() {
        let r = replay(&["--only", "mesh", "--out", "x.mcap"]).unwrap();
        assert_eq!((r.from, r.only.as_deref(), r.out), (None, Some("mesh"), Some(PathBuf::from("x.mcap"))));
        assert_eq!(replay(&["--from", "sph"]).unwrap().from.as_deref(), Some("sph"));
        assert_eq!(replay(&[]).err().expect("refused").kind(), ErrorKind::MissingRequiredArgument);
        assert_eq!(
            replay(&["--from", "sph", "--only", "mesh"]).err().expect("refused").kind(),
            ErrorKind::ArgumentConflict
        );
    }
}

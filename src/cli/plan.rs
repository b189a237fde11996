//! `vsph plan`: a run split into shards by frame (`--frames a..b`, src/pipeline/shard.rs) or a
//! show's shots, as the commands that run them and, with `--slurm DIR`, as a Slurm job array:
//! `shards.sbatch` (one array task per shard or shot, its threads the task's
//! `SLURM_CPUS_PER_TASK`), `merge.sbatch` (the shards joined by `vsph merge`) and `submit.sh`,
//! which submits the array and the merge after it (`--dependency=afterok`). vsph brings no
//! scheduler of its own (docs/scaling.md).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser};

use super::{Cli, Command};

#[derive(Args)]
pub struct PlanArgs {
    /// Split the run into this many shards by frame (the command after `--`: `record …
    /// --until volume` or `replay … --from mesh`).
    #[arg(long, conflicts_with = "show", required_unless_present = "show")]
    shards: Option<u32>,
    /// A show: one task per shot, each a folder of SHOW holding `scene.toml` and its clip
    /// (`clip`, a folder of images, or `clip.<ext>`); each records `run.mcap` in its folder.
    #[arg(long, value_name = "SHOW")]
    show: Option<PathBuf>,
    /// Write the Slurm scripts into this folder (and its `logs/`) instead of printing commands.
    #[arg(long, value_name = "DIR")]
    slurm: Option<PathBuf>,
    /// Cores per array task (`#SBATCH --cpus-per-task`, the task's thread count).
    #[arg(long, default_value_t = 2)]
    cpus_per_task: u32,
    /// The run to split: a `vsph record` or `vsph replay` command line, with its `--out`.
    #[arg(last = true, value_name = "COMMAND")]
    command: Vec<String>,
}

/// One task: the arguments of one vsph invocation (after the program's name).
type Task = Vec<String>;

/// What a plan runs: the tasks (an array), and the merge after them, if any.
struct Plan {
    tasks: Vec<Task>,
    merge: Option<Task>,
    /// The folder the commands run in (their relative paths are relative to it).
    dir: PathBuf,
    name: String,
}

pub fn run(a: PlanArgs) -> Result<ExitCode> {
    let plan = match (&a.show, a.shards) {
        (Some(show), _) => show_plan(show, &a.command)?,
        (None, Some(n)) => shard_plan(n, &a.command)?,
        (None, None) => unreachable!("clap requires --shards or --show"),
    };
    match &a.slurm {
        Some(dir) => {
            let exe = std::env::current_exe().context("the path of the vsph binary")?;
            let written = write_slurm(&plan, dir, &exe, a.cpus_per_task)?;
            for path in &written {
                eprintln!("wrote {}", path.display());
            }
            eprintln!("submit with: sh {}", dir.join("submit.sh").display());
        }
        None => {
            for task in plan.tasks.iter().chain(&plan.merge) {
                outln!("vsph {}", quote(task));
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `n` shards of the run `command`, its frames split evenly.
fn shard_plan(n: u32, command: &[String]) -> Result<Plan> {
    if n == 0 {
        bail!("--shards 0: a plan has at least one shard");
    }
    let cli = Cli::try_parse_from(std::iter::once("vsph".to_string()).chain(command.iter().cloned()))
        .context("the command after `--` (a `vsph record` or `vsph replay` command line)")?;
    let (frames, out) = match &cli.command {
        Command::Record(r) => {
            if r.shard().is_some() {
                bail!("the command after `--` has --frames: the plan gives each shard its own");
            }
            let frames = vsph::pipeline::count_frames(&r.input(), &r.scene()?)?;
            (frames, r.out())
        }
        Command::Replay(r) => {
            if r.shard().is_some() {
                bail!("the command after `--` has --frames: the plan gives each shard its own");
            }
            let reader = vsph::log::reader::LogReader::open(r.log())?;
            let channels = reader.channels();
            let frames = channels.iter().find(|c| c.topic == vsph::log::topics::VIDEO_FRAME);
            (frames.map_or(0, |c| c.message_count) as u32, r.out())
        }
        _ => bail!("`vsph plan --shards` splits a `record` or a `replay` command line, not `{}`", command[0]),
    };
    if frames == 0 {
        bail!("the run reads no frame: nothing to split");
    }
    let n = n.min(frames);
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("run").to_string();
    let shard_path = |i: u32| out.with_file_name(format!("{stem}.shard-{i:03}.mcap"));
    let mut tasks = Vec::new();
    for i in 0..n {
        let (a, b) = (split(frames, n, i), split(frames, n, i + 1));
        let mut task = without_out(command);
        task.extend(["--frames".into(), format!("{a}..{b}"), "--out".into(), path_arg(&shard_path(i))]);
        tasks.push(task);
    }
    let mut merge = vec!["merge".to_string()];
    merge.extend((0..n).map(|i| path_arg(&shard_path(i))));
    merge.extend(["--out".into(), path_arg(&out)]);
    let dir = std::env::current_dir().context("the current folder")?;
    Ok(Plan { tasks, merge: Some(merge), dir, name: stem })
}

/// Frame i·frames/n, the start of shard i (the shards' sizes differ by one at most).
fn split(frames: u32, n: u32, i: u32) -> u32 {
    (u64::from(frames) * u64::from(i) / u64::from(n)) as u32
}

/// `command` without its `--out` / `-o` and the value after it.
fn without_out(command: &[String]) -> Task {
    let mut task = Vec::new();
    let mut args = command.iter();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" | "-o" => {
                args.next();
            }
            a if a.starts_with("--out=") => {}
            _ => task.push(arg.clone()),
        }
    }
    task
}

fn path_arg(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// One `vsph record` per shot of `show`, with `extra` arguments (a stage to stop at, a preset).
fn show_plan(show: &Path, extra: &[String]) -> Result<Plan> {
    let mut shots: Vec<PathBuf> = std::fs::read_dir(show)
        .with_context(|| format!("the show {}", show.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("scene.toml").is_file())
        .collect();
    shots.sort();
    if shots.is_empty() {
        bail!("{} holds no shot (a folder with a scene.toml and its clip)", show.display());
    }
    let mut tasks = Vec::new();
    for shot in &shots {
        let clip = clip_of(shot)?;
        let mut task: Task = vec!["record".into(), "--input".into(), path_arg(&clip)];
        task.extend(["--scene".into(), path_arg(&shot.join("scene.toml"))]);
        task.extend(["--out".into(), path_arg(&shot.join("run.mcap"))]);
        task.extend(extra.iter().cloned());
        tasks.push(task);
    }
    let dir = std::env::current_dir().context("the current folder")?;
    let name = show.file_name().and_then(|s| s.to_str()).unwrap_or("show").to_string();
    Ok(Plan { tasks, merge: None, dir, name })
}

/// The clip of a shot: `clip` (a folder of images or a file) or the one `clip.<ext>`.
fn clip_of(shot: &Path) -> Result<PathBuf> {
    if shot.join("clip").exists() {
        return Ok(shot.join("clip"));
    }
    let mut clips: Vec<PathBuf> = std::fs::read_dir(shot)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_stem().is_some_and(|s| s == "clip"))
        .collect();
    match clips.len() {
        1 => Ok(clips.remove(0)),
        0 => bail!("the shot {} has a scene.toml but no clip (`clip` or `clip.<ext>`)", shot.display()),
        _ => bail!("the shot {} has {} clips named clip.<ext>; keep one", shot.display(), clips.len()),
    }
}

/// The arguments quoted for a POSIX shell.
fn quote(args: &[String]) -> String {
    args.iter()
        .map(|a| shlex::try_quote(a).map_or_else(|_| a.clone(), |q| q.into_owned()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Writes `shards.sbatch`, `merge.sbatch` (when the plan merges) and `submit.sh` into `dir`.
fn write_slurm(plan: &Plan, dir: &Path, exe: &Path, cpus: u32) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir.join("logs")).with_context(|| format!("creating {}", dir.display()))?;
    let dir = dir.canonicalize()?;
    let vsph = quote(&[path_arg(exe)]);
    let workdir = quote(&[path_arg(&plan.dir)]);
    let logs = dir.join("logs");
    let n = plan.tasks.len();
    let mut array = String::new();
    writeln!(array, "#!/bin/sh")?;
    writeln!(array, "#SBATCH --job-name=vsph-{}", plan.name)?;
    writeln!(array, "#SBATCH --array=0-{}", n - 1)?;
    writeln!(array, "#SBATCH --cpus-per-task={cpus}")?;
    writeln!(array, "#SBATCH --output={}/task-%a.log", logs.display())?;
    writeln!(array, "# One vsph run per array task; its threads are the cores Slurm gave it.")?;
    writeln!(array, "set -eu")?;
    writeln!(array, "cd {workdir}")?;
    writeln!(array, "export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-{cpus}}}\"")?;
    writeln!(array, "case \"$SLURM_ARRAY_TASK_ID\" in")?;
    for (i, task) in plan.tasks.iter().enumerate() {
        // A task run again (requeued after a lost node) starts over: its own partial file
        // would refuse the run.
        let out = task.iter().skip_while(|a| *a != "--out").nth(1).expect("every task has --out");
        let partial = vsph::log::recorder::partial_path(Path::new(out));
        writeln!(array, "  {i}) rm -f {}; exec {vsph} {} ;;", quote(&[path_arg(&partial)]), quote(task))?;
    }
    writeln!(array, "  *) echo \"no task $SLURM_ARRAY_TASK_ID in this plan\" >&2; exit 2 ;;")?;
    writeln!(array, "esac")?;
    let mut written = vec![write_script(&dir.join("shards.sbatch"), &array)?];
    let mut submit =
        String::from("#!/bin/sh\n# Submits the array, then the merge once every task has succeeded.\nset -eu\n");
    writeln!(submit, "cd {}", quote(&[path_arg(&dir)]))?;
    match &plan.merge {
        Some(merge) => {
            let mut m = String::new();
            writeln!(m, "#!/bin/sh")?;
            writeln!(m, "#SBATCH --job-name=vsph-{}-merge", plan.name)?;
            writeln!(m, "#SBATCH --cpus-per-task=1")?;
            writeln!(m, "#SBATCH --output={}/merge.log", logs.display())?;
            writeln!(m, "set -eu")?;
            writeln!(m, "cd {workdir}")?;
            writeln!(m, "exec {vsph} {}", quote(merge))?;
            written.push(write_script(&dir.join("merge.sbatch"), &m)?);
            writeln!(submit, "array=$(sbatch --parsable shards.sbatch)")?;
            writeln!(submit, "sbatch --parsable --dependency=afterok:\"${{array%%;*}}\" merge.sbatch")?;
        }
        None => writeln!(submit, "sbatch --parsable shards.sbatch")?,
    }
    written.push(write_script(&dir.join("submit.sh"), &submit)?);
    Ok(written)
}

fn write_script(path: &Path, text: &str) -> Result<PathBuf> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(path.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_split_into_shards_that_differ_by_one_at_most() {
        let starts: Vec<u32> = (0..=4).map(|i| split(10, 4, i)).collect();
        assert_eq!(starts, [0, 2, 5, 7, 10]);
        assert_eq!((0..=3).map(|i| split(200, 3, i)).collect::<Vec<_>>(), [0, 66, 133, 200]);
    }

    #[test]
    fn a_task_is_the_command_with_its_own_out() {
        let cmd: Vec<String> = ["replay", "a b.mcap", "--from", "mesh", "--out", "x.mcap", "-o", "y", "--out=z"]
            .map(String::from)
            .to_vec();
        assert_eq!(without_out(&cmd), ["replay", "a b.mcap", "--from", "mesh"]);
        assert_eq!(quote(&without_out(&cmd)), "replay 'a b.mcap' --from mesh");
    }
}

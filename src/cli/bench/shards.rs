//! `vsph bench shards`: the reconstruction (`record --until volume`) of a synthetic clip
//! unsharded and in N shards run at once as separate processes (each with the machine's
//! threads shared out, at least one), wall time against the unsharded run's, and the merge's
//! time; the merged file is checked byte for byte against the unsharded one
//! (docs/scaling.md).

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail, ensure};

/// Wall times of one count of shards \[s\].
pub struct ShardTimes {
    pub shards: u32,
    pub threads: usize,
    pub run: f64,
    pub merge: f64,
}

pub struct ShardsReport {
    pub size: (u32, u32),
    pub frames: u32,
    pub cores: usize,
    pub bytes: u64,
    pub points: Vec<ShardTimes>,
}

/// Times the reconstruction of a `size` × `frames` clip (in `work`) at each count of `shards`.
pub fn shards(size: (u32, u32), frames: u32, counts: &[u32], work: &Path) -> Result<ShardsReport> {
    let exe = std::env::current_exe().context("the path of the vsph binary")?;
    let vsph = |args: &[String], threads: usize| -> Result<()> {
        let o =
            Command::new(&exe).args(args).current_dir(work).env("RAYON_NUM_THREADS", threads.to_string()).output()?;
        ensure!(o.status.success(), "vsph {}: {}", args.join(" "), String::from_utf8_lossy(&o.stderr));
        Ok(())
    };
    let s = |v: &[&str]| v.iter().map(|a| a.to_string()).collect::<Vec<_>>();
    let size_arg = format!("{}x{}", size.0, size.1);
    vsph(&s(&["synth", "--out", "clip", "--size", &size_arg, "--frames", &frames.to_string(), "--noise", "1"]), 1)?;
    let record = s(&["record", "--input", "clip", "--scene", "clip/scene.toml", "--until", "volume"]);
    let cores = rayon::current_num_threads();
    let mut points = Vec::new();
    let mut bytes = 0;
    for &n in counts {
        let n = n.clamp(1, frames);
        let threads = (cores / n as usize).max(1);
        let start = Instant::now();
        if n == 1 {
            vsph(&[record.clone(), s(&["--out", "whole.mcap"])].concat(), cores)?;
        } else {
            let mut children = Vec::new();
            for i in 0..n {
                let (a, b) = (frames * i / n, frames * (i + 1) / n);
                let args =
                    [record.clone(), s(&["--frames", &format!("{a}..{b}"), "--out", &format!("shard-{i}.mcap")])];
                let child = Command::new(&exe)
                    .args(args.concat())
                    .current_dir(work)
                    .env("RAYON_NUM_THREADS", threads.to_string())
                    .stderr(std::process::Stdio::piped())
                    .spawn()?;
                children.push(child);
            }
            for child in children {
                let o = child.wait_with_output()?;
                ensure!(o.status.success(), "a shard: {}", String::from_utf8_lossy(&o.stderr));
            }
        }
        let run = start.elapsed().as_secs_f64();
        let mut merge = 0.0;
        if n > 1 {
            let start = Instant::now();
            let shards: Vec<String> = (0..n).map(|i| format!("shard-{i}.mcap")).collect();
            vsph(&[s(&["merge"]), shards.clone(), s(&["--out", "merged.mcap"])].concat(), 1)?;
            merge = start.elapsed().as_secs_f64();
            let equal = std::fs::read(work.join("merged.mcap"))? == std::fs::read(work.join("whole.mcap"))?;
            if !equal {
                bail!("the {n} shards merged differ from the unsharded recording");
            }
            for f in shards.iter().map(String::as_str).chain(["merged.mcap"]) {
                std::fs::remove_file(work.join(f))?;
            }
        } else {
            bytes = std::fs::metadata(work.join("whole.mcap"))?.len();
        }
        points.push(ShardTimes { shards: n, threads: if n == 1 { cores } else { threads }, run, merge });
    }
    Ok(ShardsReport { size, frames, cores, bytes, points })
}

impl std::fmt::Display for ShardsReport {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        writeln!(
            f,
            "reconstruction (record --until volume) of {}x{} x {} synthetic frames, {} cores; the recording {:.1} MB",
            self.size.0,
            self.size.1,
            self.frames,
            self.cores,
            self.bytes as f64 / 1e6
        )?;
        writeln!(f, "shards  threads each  wall s  speed-up  merge s")?;
        let base = self.points.first().map_or(1.0, |p| p.run);
        for p in &self.points {
            let merge = if p.shards == 1 { "-".to_string() } else { format!("{:.1}", p.merge) };
            writeln!(f, "{:>6}  {:>12}  {:>6.1}  {:>8.2}  {:>7}", p.shards, p.threads, p.run, base / p.run, merge)?;
        }
        Ok(())
    }
}

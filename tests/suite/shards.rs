//! Shards by frame: `vsph replay --frames a..b` run as separate processes and joined by
//! `vsph merge` give the file the unsharded replay writes, byte for byte, for the stages after
//! the simulation (mesh, render) and the reconstruction's, as do `record --until volume --frames`
//! shards (src/pipeline/shard.rs); a shard killed outright is run again alone; the merge refuses
//! what does not make one run.

use std::path::{Path, PathBuf};

use super::common::{scratch, stderr, vsph};

/// A 9-frame 48×40 synthetic clip with the golden scene's floating box, recorded through every
/// stage into `run.mcap`.
fn recorded(name: &str) -> PathBuf {
    let dir = scratch(name);
    let o = vsph(&dir, &["synth", "--out", "clip", "--size", "48x40", "--frames", "9", "--noise", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = std::fs::read_to_string(dir.join("clip/scene.toml")).unwrap()
        + &std::fs::read_to_string(root.join("fixtures/golden-solid.toml")).unwrap();
    std::fs::write(dir.join("scene.toml"), scene).unwrap();
    let o = vsph(&dir, &["record", "--input", "clip", "--scene", "scene.toml", "--out", "run.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    dir
}

/// Runs `replay run.mcap <how> --frames <range> --out <out>`, one process.
fn shard(dir: &Path, how: &[&str], range: &str, out: &str) {
    let args = [&["replay", "run.mcap"], how, &["--frames", range, "--out", out]].concat();
    let o = vsph(dir, &args);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn merge(dir: &Path, shards: &[&str], out: &str) -> std::process::Output {
    vsph(dir, &[&["merge"], shards, &["--out", out]].concat())
}

fn bytes(dir: &Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap()
}

#[test]
fn mesh_and_render_shards_merge_into_the_unsharded_replay() {
    let dir = recorded("shards-mesh");
    let o = vsph(&dir, &["replay", "run.mcap", "--from", "mesh", "--out", "whole.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let from_mesh = ["--from", "mesh"];
    for (range, out) in [("0..3", "a.mcap"), ("3..6", "b.mcap"), ("6..9", "c.mcap")] {
        shard(&dir, &from_mesh, range, out);
    }
    // A shard holds its own rounds only; the three together hold the run.
    assert!(bytes(&dir, "b.mcap").len() < bytes(&dir, "whole.mcap").len() / 2);
    let o = merge(&dir, &["c.mcap", "a.mcap", "b.mcap"], "merged.mcap");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        bytes(&dir, "merged.mcap") == bytes(&dir, "whole.mcap"),
        "the merged shards differ from the unsharded replay"
    );
    // Shards that overlap agree where they do, and merge into the same file.
    shard(&dir, &from_mesh, "2..9", "late.mcap");
    let o = merge(&dir, &["a.mcap", "late.mcap"], "overlapped.mcap");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(bytes(&dir, "overlapped.mcap") == bytes(&dir, "whole.mcap"));
    // What does not make the run is refused, naming the problem, and writes nothing.
    let gap = merge(&dir, &["a.mcap", "c.mcap"], "gap.mcap");
    assert!(
        !gap.status.success() && stderr(&gap).contains("no shard holds frames 3..6 of the run's 9"),
        "{}",
        stderr(&gap)
    );
    let whole = merge(&dir, &["a.mcap", "whole.mcap"], "x.mcap");
    assert!(stderr(&whole).contains("whole.mcap is not a complete shard"), "{}", stderr(&whole));
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/pipeline-48x40.mcap");
    let o =
        vsph(&dir, &["replay", fixture.to_str().unwrap(), "--from", "mesh", "--frames", "3..4", "--out", "other.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let other = merge(&dir, &["a.mcap", "b.mcap", "other.mcap"], "y.mcap");
    assert!(stderr(&other).contains("shards of different runs"), "{}", stderr(&other));
    for f in ["gap.mcap", "x.mcap", "y.mcap", "gap.partial.mcap"] {
        assert!(!dir.join(f).exists(), "{f} written");
    }
}

/// The reconstruction shards at the recording: `record --until volume --frames a..b` from the
/// clip itself, merged, is the unsharded recording (the light, the bed and the velocity's
/// neighbours come from the frames each shard reads besides its own).
#[test]
fn reconstruction_shards_merge_into_the_unsharded_recording() {
    let dir = recorded("shards-recon");
    let record = |extra: &[&str], out: &str| {
        let args =
            [&["record", "--input", "clip", "--scene", "scene.toml", "--until", "volume"], extra, &["--out", out]];
        let o = vsph(&dir, &args.concat());
        assert!(o.status.success(), "{}", stderr(&o));
    };
    record(&[], "recon.mcap");
    // The last shard's range may reach beyond the clip: it holds what there is.
    for (range, out) in [("0..4", "r0.mcap"), ("4..7", "r1.mcap"), ("7..100", "r2.mcap")] {
        record(&["--frames", range], out);
    }
    let o = merge(&dir, &["r2.mcap", "r0.mcap", "r1.mcap"], "recon-merged.mcap");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        bytes(&dir, "recon-merged.mcap") == bytes(&dir, "recon.mcap"),
        "the merged shards differ from the recording"
    );
    // Without the shard that reads the clip to its end the run is not whole.
    let o = merge(&dir, &["r0.mcap", "r1.mcap"], "short.mcap");
    assert!(stderr(&o).contains("no shard holds the run's last frame"), "{}", stderr(&o));
    // A replay of one reconstruction stage shards as well.
    let o = vsph(&dir, &["replay", "run.mcap", "--only", "velocity", "--out", "velocity.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    shard(&dir, &["--only", "velocity"], "0..5", "v0.mcap");
    shard(&dir, &["--only", "velocity"], "5..9", "v1.mcap");
    let o = merge(&dir, &["v0.mcap", "v1.mcap"], "velocity-merged.mcap");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(bytes(&dir, "velocity-merged.mcap") == bytes(&dir, "velocity.mcap"));
    // The simulation carries its state from frame to frame: it does not shard, and says so.
    let o = vsph(&dir, &["replay", "run.mcap", "--from", "sph", "--frames", "0..4", "--out", "s.mcap"]);
    assert!(!o.status.success() && stderr(&o).contains("stage sph carries its state"), "{}", stderr(&o));
    let o = vsph(&dir, &["replay", "run.mcap", "--from", "mesh", "--frames", "4..12", "--out", "s.mcap"]);
    assert!(stderr(&o).contains("beyond the recording's 9 frames"), "{}", stderr(&o));
}

/// A shard killed outright (`kill -9`, a lost node) leaves its partial file; removed, the
/// shard runs again alone, and the merge equals the unsharded replay.
#[test]
fn a_killed_shard_runs_again_alone() {
    let dir = recorded("shards-killed");
    let o = vsph(&dir, &["replay", "run.mcap", "--from", "mesh", "--out", "whole.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    shard(&dir, &["--from", "mesh"], "0..4", "a.mcap");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_vsph"))
        .args(["replay", "run.mcap", "--from", "mesh", "--frames", "4..9", "--out", "b.mcap"])
        .current_dir(&dir)
        .spawn()
        .unwrap();
    let partial = dir.join("b.partial.mcap");
    while !partial.exists() {
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!dir.join("b.mcap").exists(), "the shard finished before it was killed");
    let o = merge(&dir, &["a.mcap", "b.partial.mcap"], "merged.mcap");
    assert!(!o.status.success(), "a killed shard merged");
    std::fs::remove_file(&partial).unwrap();
    shard(&dir, &["--from", "mesh"], "4..9", "b.mcap");
    let o = merge(&dir, &["a.mcap", "b.mcap"], "merged.mcap");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(bytes(&dir, "merged.mcap") == bytes(&dir, "whole.mcap"));
}

/// A single-node Slurm cluster (munged, slurmctld, slurmd) in a scratch folder, stopped when
/// dropped; `None` (and why) where Slurm is not installed or cannot start here.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
}

impl Cluster {
    fn start(dir: &Path) -> Result<Self, String> {
        let have = |tool: &str| std::process::Command::new("sh").args(["-c", &format!("command -v {tool}")]).output();
        for tool in ["munged", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo"] {
            if !have(tool).is_ok_and(|o| o.status.success()) {
                return Err(format!("{tool} is not installed (Debian: apt-get install slurm-wlm munge)"));
            }
        }
        let uid = std::process::Command::new("id").arg("-u").output().map_err(|e| e.to_string())?;
        if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
            return Err("slurmd starts jobs as their user, which takes root".into());
        }
        let dir = dir.join("cluster");
        for sub in ["munge", "state", "spool", "log"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        let cluster = Self { conf: dir.join("slurm.conf"), dir: dir.clone() };
        let key: Vec<u8> = (0..1024u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
        std::fs::write(dir.join("munge/munge.key"), key).unwrap();
        let run = |cmd: &mut std::process::Command| {
            let o = cmd.output().map_err(|e| e.to_string())?;
            if o.status.success() { Ok(()) } else { Err(String::from_utf8_lossy(&o.stderr).into_owned()) }
        };
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(dir.join("munge/munge.key"), std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::set_permissions(dir.join("munge"), std::fs::Permissions::from_mode(0o700)).unwrap();
        let d = dir.display();
        run(std::process::Command::new("munged").args([
            format!("--key-file={d}/munge/munge.key"),
            format!("--socket={d}/munge/socket"),
            format!("--pid-file={d}/munge/munged.pid"),
            format!("--log-file={d}/munge/munged.log"),
            format!("--seed-file={d}/munge/munged.seed"),
            "--force".into(),
        ]))
        .map_err(|e| format!("munged: {e}"))?;
        // Two free ports for the daemons.
        let free = || std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let (ctld, slurmd) = (free(), free());
        let host = String::from_utf8_lossy(&std::process::Command::new("hostname").output().unwrap().stdout)
            .trim()
            .to_string();
        let conf = format!(
            "ClusterName=vsphtest\nSlurmctldHost={host}\nSlurmUser=root\nSlurmdUser=root\nAuthType=auth/munge\n\
             AuthInfo=socket={d}/munge/socket\nCredType=cred/munge\nSlurmctldPort={ctld}\nSlurmdPort={slurmd}\n\
             StateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\nSlurmctldPidFile={d}/slurmctld.pid\n\
             SlurmdPidFile={d}/slurmd.pid\nSlurmctldLogFile={d}/log/slurmctld.log\nSlurmdLogFile={d}/log/slurmd.log\n\
             ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\n\
             SelectTypeParameters=CR_Core\nReturnToService=2\nMpiDefault=none\nJobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\nNodeName={host} CPUs=2 State=UNKNOWN\n\
             PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP\n"
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        run(std::process::Command::new("slurmctld").arg("-c").env("SLURM_CONF", &cluster.conf))
            .map_err(|e| format!("slurmctld: {e}"))?;
        run(std::process::Command::new("slurmd").env("SLURM_CONF", &cluster.conf))
            .map_err(|e| format!("slurmd: {e}"))?;
        for _ in 0..200 {
            let o = cluster.command("sinfo").args(["-h", "-o", "%t"]).output().unwrap();
            if String::from_utf8_lossy(&o.stdout).trim() == "idle" {
                return Ok(cluster);
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        panic!("the node never came up idle (logs in {})", dir.join("log").display());
    }

    /// A Slurm client command for this cluster.
    fn command(&self, tool: &str) -> std::process::Command {
        let mut c = std::process::Command::new(tool);
        c.env("SLURM_CONF", &self.conf);
        c
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for pid in ["slurmd.pid", "slurmctld.pid", "munge/munged.pid"] {
            if let Ok(p) = std::fs::read_to_string(self.dir.join(pid)) {
                let _ = std::process::Command::new("kill").arg(p.trim()).status();
            }
        }
    }
}

/// `vsph plan --slurm` on a real scheduler: the array of three shards and the merge after
/// them, submitted to a single-node cluster, give the unsharded replay's file.
#[test]
fn a_slurm_array_of_shards_and_its_merge_give_the_unsharded_replay() {
    let dir = recorded("shards-slurm");
    let cluster = match Cluster::start(&dir) {
        Ok(c) => c,
        Err(why) => {
            eprintln!("skipped: no Slurm here: {why}");
            return;
        }
    };
    let o = vsph(&dir, &["replay", "run.mcap", "--from", "mesh", "--out", "whole.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = ["plan", "--shards", "3", "--cpus-per-task", "1", "--slurm", "plan", "--"];
    let o = vsph(&dir, &[&plan[..], &["replay", "run.mcap", "--from", "mesh", "--out", "merged.mcap"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let submit = cluster.command("sh").arg(dir.join("plan/submit.sh")).output().unwrap();
    assert!(submit.status.success(), "{}", String::from_utf8_lossy(&submit.stderr));
    let start = std::time::Instant::now();
    while !cluster.command("squeue").arg("-h").output().unwrap().stdout.is_empty() {
        assert!(start.elapsed().as_secs() < 300, "the jobs did not finish within 5 minutes");
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let logs: Vec<String> = (0..3)
        .map(|i| std::fs::read_to_string(dir.join(format!("plan/logs/task-{i}.log"))).unwrap_or_default())
        .collect();
    assert!(dir.join("merged.mcap").exists(), "no merged file; the tasks said: {logs:?}");
    assert!(
        bytes(&dir, "merged.mcap") == bytes(&dir, "whole.mcap"),
        "the merged shards differ from the unsharded replay"
    );
    for (i, log) in logs.iter().enumerate() {
        assert!(log.contains("a shard"), "task {i}: {log}");
    }
}

/// A show planned by shot: one `record` a shot folder, its clip and scene found in it, and the
/// printed commands run as they are.
#[test]
fn a_show_plans_one_recording_per_shot() {
    let dir = scratch("shards-show");
    for shot in ["sh010", "sh020"] {
        let o = vsph(&dir, &["synth", "--out", &format!("show/{shot}/clip"), "--size", "24x20", "--frames", "2"]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::rename(dir.join(format!("show/{shot}/clip/scene.toml")), dir.join(format!("show/{shot}/scene.toml")))
            .unwrap();
    }
    std::fs::create_dir_all(dir.join("show/notes")).unwrap();
    let o = vsph(&dir, &["plan", "--show", "show", "--", "--until", "sfs"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<String> = super::common::stdout(&o).lines().map(str::to_string).collect();
    assert_eq!(lines.len(), 2, "{lines:?}");
    for (line, shot) in lines.iter().zip(["sh010", "sh020"]) {
        let args = shlex::split(line).unwrap();
        assert_eq!(args[0], "vsph");
        let args: Vec<&str> = args[1..].iter().map(String::as_str).collect();
        let o = vsph(&dir, &args);
        assert!(o.status.success(), "{line}: {}", stderr(&o));
        assert!(dir.join(format!("show/{shot}/run.mcap")).exists(), "{line}");
    }
    let empty = vsph(&dir, &["plan", "--show", "show/notes"]);
    assert!(stderr(&empty).contains("holds no shot"), "{}", stderr(&empty));
}

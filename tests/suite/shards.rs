//! Shards by frame: `vsph replay --frames a..b` run as separate processes and joined by
//! `vsph merge` give the file the unsharded replay writes, byte for byte, for the stages after
//! the simulation (mesh, render) and those of the reconstruction that shard (src/pipeline/shard.rs);
//! a shard killed outright is run again alone; the merge refuses what does not make one run.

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

#[test]
fn reconstruction_stages_shard_where_each_frame_needs_only_its_neighbours() {
    let dir = recorded("shards-recon");
    for stage in ["clean", "volume"] {
        let whole = format!("{stage}-whole.mcap");
        let o = vsph(&dir, &["replay", "run.mcap", "--only", stage, "--out", &whole]);
        assert!(o.status.success(), "{}", stderr(&o));
        let only = ["--only", stage];
        let (a, b) = (format!("{stage}-a.mcap"), format!("{stage}-b.mcap"));
        shard(&dir, &only, "0..5", &a);
        shard(&dir, &only, "5..9", &b);
        let merged = format!("{stage}-merged.mcap");
        let o = merge(&dir, &[&b, &a], &merged);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            bytes(&dir, &merged) == bytes(&dir, &whole),
            "{stage}: the merged shards differ from the unsharded replay"
        );
    }
    // The velocity's solver starts from the frame before's flow: it does not shard, and says so.
    let o = vsph(&dir, &["replay", "run.mcap", "--only", "velocity", "--frames", "0..4", "--out", "v.mcap"]);
    assert!(!o.status.success() && stderr(&o).contains("stage velocity carries its state"), "{}", stderr(&o));
    let o = vsph(&dir, &["replay", "run.mcap", "--from", "mesh", "--frames", "4..12", "--out", "v.mcap"]);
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

//! Bad input gets a one-line error naming the problem and a non-zero exit, never a panic; a
//! recording cut short keeps every completed frame.

use crate::common;

use common::{assert_clean_error, scratch, stderr, vsph};
use vsph::artifact::{Artifact, RgbImage};
use vsph::log::reader::LogReader;
use vsph::log::recorder::Recorder;
use vsph::log::topics::VIDEO_FRAME;

fn write_png(path: &std::path::Path, w: u32, h: u32) {
    image::RgbImage::from_pixel(w, h, image::Rgb([90, 120, 200])).save(path).unwrap();
}

#[test]
fn bad_files_get_one_line_errors() {
    let dir = scratch("bad_files");
    assert_clean_error(&vsph(&dir, &["inspect", "missing.mcap"]), "cannot read missing.mcap");
    assert_clean_error(&vsph(&dir, &["record", "--input", "nothing/here"]), "input nothing/here does not exist");

    std::fs::write(dir.join("text.mcap"), "this is not a recording").unwrap();
    assert_clean_error(&vsph(&dir, &["inspect", "text.mcap"]), "text.mcap is not an MCAP file");

    let o = vsph(&dir, &["record", "--count", "2", "--out", "good.mcap"]);
    assert!(o.status.success());
    let bytes = std::fs::read(dir.join("good.mcap")).unwrap();
    std::fs::write(dir.join("cut.mcap"), &bytes[..bytes.len() / 2]).unwrap();
    assert_clean_error(&vsph(&dir, &["inspect", "cut.mcap"]), "cut.mcap is a truncated MCAP file");
    assert_clean_error(&vsph(&dir, &["replay", "cut.mcap", "--from", "frames"]), "truncated");
    assert_clean_error(&vsph(&dir, &["diff", "good.mcap", "cut.mcap"]), "truncated");
    let mut corrupt = bytes.clone();
    let mid = corrupt.len() / 2;
    corrupt[mid..mid + 64].iter_mut().for_each(|b| *b ^= 0x5a);
    std::fs::write(dir.join("corrupt.mcap"), &corrupt).unwrap();
    let o = vsph(&dir, &["inspect", "corrupt.mcap"]);
    assert_clean_error(&o, "corrupt.mcap");
    // Found by a hostile run: a flipped high byte of the footer's summary offset panicked; a
    // flipped byte in the summary (statistics, chunk indexes) was trusted.
    let footer = bytes.len() - 8 - 29;
    let summary_start = u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap()) as usize;
    for (name, at, needle) in [
        ("offset.mcap", footer + 16, "the footer puts the summary at byte"),
        ("summary.mcap", summary_start + 20, "summary section CRC is"),
        ("index.mcap", footer - 40, "summary section CRC is"),
    ] {
        let mut flipped = bytes.clone();
        flipped[at] ^= 0x80;
        std::fs::write(dir.join(name), &flipped).unwrap();
        assert_clean_error(&vsph(&dir, &["inspect", name]), needle);
    }
}

#[test]
fn mixed_size_image_directory_is_refused_by_name() {
    let dir = scratch("mixed_sizes");
    std::fs::create_dir(dir.join("clip")).unwrap();
    write_png(&dir.join("clip/f0.png"), 16, 12);
    write_png(&dir.join("clip/f1.png"), 16, 12);
    write_png(&dir.join("clip/f2.png"), 20, 12);
    let o = vsph(&dir, &["record", "--input", "clip", "--out", "mixed.mcap"]);
    assert_clean_error(&o, "f2.png is 20x12 but clip/f0.png is 16x12");
    // The two good frames before it are in the file.
    let frames = LogReader::open(&dir.join("mixed.partial.mcap")).unwrap().raw_messages(Some(&[VIDEO_FRAME])).unwrap();
    assert_eq!(frames.len(), 2);
    std::fs::create_dir(dir.join("empty")).unwrap();
    assert_clean_error(&vsph(&dir, &["record", "--input", "empty"]), "holds no images");
}

#[test]
fn bad_scenes_are_refused_naming_key_and_range() {
    let dir = scratch("bad_scenes");
    std::fs::write(dir.join("unknown.toml"), "[sph]\ndt = 0.001\nstifness = 3\n").unwrap();
    assert_clean_error(&vsph(&dir, &["record", "--scene", "unknown.toml"]), "unknown key `sph.stifness`");
    std::fs::write(dir.join("range.toml"), "[sph]\ndt = -1\n").unwrap();
    assert_clean_error(&vsph(&dir, &["record", "--scene", "range.toml"]), "sph.dt = -1: must be > 0");
    std::fs::write(dir.join("syntax.toml"), "[sph\n").unwrap();
    assert_clean_error(&vsph(&dir, &["record", "--scene", "syntax.toml"]), "syntax.toml");
    assert_clean_error(&vsph(&dir, &["scene", "--check", "range.toml"]), "sph.dt = -1");
    assert_clean_error(&vsph(&dir, &["record", "--until", "nope"]), "unknown stage `nope`");
    // Sizes that would need more memory than there is are refused before allocating, by key
    // (a hostile run: a 1e7 px box asked for 6.4 GB, volume.radius = 0.01 for 128 GB).
    let big = "[[solid]]\nname = \"b\"\nshape = \"box\"\nsize = [1e7, 1e7, 10.0]\nrelative_density = 0.5\nposition = [1.0, 1.0, 1.0]\n";
    std::fs::write(dir.join("big.toml"), big).unwrap();
    assert_clean_error(
        &vsph(&dir, &["scene", "--check", "big.toml"]),
        "solid[0].size = [10000000.0, 10000000.0, 10.0]: needs about",
    );
    std::fs::write(dir.join("tiny.toml"), "[volume]\nradius = 0.01\n").unwrap();
    let o = vsph(&dir, &["record", "--scene", "tiny.toml", "--count", "2", "--until", "volume", "--out", "tiny.mcap"]);
    assert_clean_error(&o, "volume.radius = 0.01 px gives about");
    assert!(stderr(&o).contains("vsph takes at most 5e7"), "{}", stderr(&o));
    // A mesh solid's file is read by the check, as by a recording.
    let mesh = |path: &str| {
        format!(
            "[[solid]]\nname = \"m\"\nshape = \"mesh\"\npath = \"{path}\"\nrelative_density = 0.5\nposition = [1.0, 1.0, 1.0]\n"
        )
    };
    std::fs::write(dir.join("nomesh.toml"), mesh("absent.obj")).unwrap();
    assert_clean_error(&vsph(&dir, &["scene", "--check", "nomesh.toml"]), "solid `m`: cannot read mesh absent.obj");
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    std::fs::write(dir.join("badmesh.toml"), mesh("bad.obj")).unwrap();
    assert_clean_error(
        &vsph(&dir, &["scene", "--check", "badmesh.toml"]),
        "solid `m`: mesh bad.obj: line 3: face index 7 has no vertex",
    );
    // The printed default scene is a valid scene file.
    let o = vsph(&dir, &["scene", "--default"]);
    std::fs::write(dir.join("default.toml"), &o.stdout).unwrap();
    assert!(vsph(&dir, &["scene", "--check", "default.toml"]).status.success());
}

#[test]
fn impossible_synth_parameters_are_refused_by_flag() {
    let dir = scratch("bad_synth");
    for (args, flag, why) in [
        (&["--noise=-1"][..], "--noise", "must be >= 0"),
        (&["--drift", "nan"], "--drift", "not a finite number"),
        (&["--slant", "90", "--tilt", "0"], "--slant", "must be in [0, 90)"),
    ] {
        let o = vsph(&dir, &[&["synth", "--out", "clip"][..], args].concat());
        let err = stderr(&o);
        assert!(!o.status.success() && err.contains(flag) && err.contains(why), "{args:?}: {err}");
        assert!(!dir.join("clip").exists(), "{args:?} wrote frames");
    }
}

#[test]
fn slow_corrupt_frame_stops_the_recording_after_the_completed_frames() {
    let dir = scratch("corrupt_frame");
    std::fs::create_dir(dir.join("clip")).unwrap();
    for k in 0..4 {
        write_png(&dir.join(format!("clip/f{k}.png")), 8, 8);
    }
    std::fs::write(dir.join("clip/f4.png"), b"\x89PNG broken").unwrap();
    write_png(&dir.join("clip/f5.png"), 8, 8);
    // An earlier recording at the output path survives the failed run.
    std::fs::write(dir.join("cut.mcap"), b"an earlier recording").unwrap();
    let o = vsph(&dir, &["record", "--input", "clip", "--out", "cut.mcap"]);
    assert_clean_error(&o, "stopped; cut.partial.mcap holds the 4 completed rounds, one per input frame read");
    assert_eq!(std::fs::read(dir.join("cut.mcap")).unwrap(), b"an earlier recording");
    let log = LogReader::open(&dir.join("cut.partial.mcap")).unwrap();
    let frames: Vec<u32> = log.raw_messages(Some(&[VIDEO_FRAME])).unwrap().iter().map(|m| m.frame).collect();
    assert_eq!(frames, vec![0, 1, 2, 3]);
    // It says it was cut short, and why; inspect lists it so and exits with 1.
    let status = log.status().unwrap().unwrap();
    assert_eq!((status["status"].as_str(), status["frames"].as_str()), ("cut short", "4"));
    assert!(status["reason"].contains("frame_00004.png") || status["reason"].contains("f4.png"), "{status:?}");
    let o = vsph(&dir, &["inspect", "cut.partial.mcap"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(common::stdout(&o).contains("INCOMPLETE: cut short after 4 frames: cannot decode clip/f4.png"));
    // A run that fails before its first frame leaves no file at all.
    let o = vsph(&dir, &["record", "--count", "2", "--first", "1000", "--out", "none.mcap"]);
    assert_clean_error(&o, "stopped before the first frame; none.mcap was not written");
    let left: Vec<_> =
        std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()?.file_name().into_string().ok()).collect();
    assert!(!left.iter().any(|n| n.contains("none")), "{left:?}");
}

/// A hostile run's worst find: `record --input run.mcap` wrote run.mcap over itself, `--out`
/// into the input folder overwrote a frame, `replay X --out X` replaced its input.
#[test]
fn an_output_that_is_an_input_is_refused() {
    let dir = scratch("output_is_input");
    std::fs::create_dir(dir.join("clip")).unwrap();
    for k in 0..2 {
        write_png(&dir.join(format!("clip/f{k}.png")), 8, 8);
    }
    let o = vsph(&dir, &["record", "--input", "clip", "--out", "clip/f1.png"]);
    assert_clean_error(&o, "--out clip/f1.png is inside --input clip");
    assert!(vsph(&dir, &["record", "--input", "clip", "--until", "sfs", "--out", "run.mcap"]).status.success());
    let before = std::fs::read(dir.join("run.mcap")).unwrap();
    assert_clean_error(
        &vsph(&dir, &["record", "--input", "run.mcap", "--until", "sfs"]),
        "--out run.mcap is --input run.mcap itself",
    );
    assert_clean_error(&vsph(&dir, &["replay", "run.mcap", "--from", "sfs", "--out", "./run.mcap"]), "itself");
    assert_eq!(std::fs::read(dir.join("run.mcap")).unwrap(), before);
    assert!(LogReader::open(&dir.join("run.mcap")).unwrap().status().unwrap().unwrap()["status"] == "complete");
    // An output that is not a regular file (here a fifo and a folder; `--out /dev/null` once
    // replaced the device node with a recording) is refused, and stays what it was.
    assert!(std::process::Command::new("mkfifo").arg(dir.join("pipe")).status().unwrap().success());
    for out in ["pipe", "clip"] {
        let o = vsph(&dir, &["record", "--count", "1", "--until", "sfs", "--out", out]);
        assert_clean_error(&o, &format!("{out} is not a regular file"));
    }
    assert!(!std::fs::metadata(dir.join("pipe")).unwrap().is_file());
}

#[test]
fn a_panic_mid_frame_leaves_a_file_with_the_completed_frames() {
    let dir = scratch("panic");
    let path = dir.join("p.mcap");
    let result = std::panic::catch_unwind(|| {
        let mut rec = Recorder::create(&path, 25.0, None).unwrap();
        for k in 0..5u32 {
            rec.log(VIDEO_FRAME, k, &Artifact::Image(RgbImage::from_grey(4, 4, &[k as u8; 16]))).unwrap();
            if k == 3 {
                panic!("stage failed in frame 3");
            }
            rec.commit_frame().unwrap();
        }
    });
    assert!(result.is_err());
    assert!(!path.exists(), "an unfinished recording is not at its path");
    let log = LogReader::open(&dir.join("p.partial.mcap")).unwrap();
    let frames: Vec<u32> = log.raw_messages(Some(&[VIDEO_FRAME])).unwrap().iter().map(|m| m.frame).collect();
    assert_eq!(frames, vec![0, 1, 2]);
}

#[test]
fn missing_ffmpeg_is_explained() {
    let dir = scratch("ffmpeg");
    std::fs::write(dir.join("clip.mp4"), b"not really").unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_vsph"))
        .args(["record", "--input", "clip.mp4"])
        .current_dir(&dir)
        .env("PATH", "")
        .output()
        .unwrap();
    assert_clean_error(&o, "needs ffmpeg on PATH");
}

/// Runs a live recording from a fifo, sends `signal` while it waits for the fourth frame, and
/// checks that the three frames before it and the fourth are kept, marked as cut short.
fn interrupted_recording_keeps_its_frames(signal: &str) {
    use std::io::Write;
    let dir = scratch(&format!("interrupt_{signal}"));
    let fifo = dir.join("live.y4m");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    // A given light: the default's estimate reads 8 frames before it records the first.
    std::fs::write(dir.join("lit.toml"), "[sfs]\nlight = { ps = 0.01, qs = 0.01 }\n").unwrap();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_vsph"))
        .args(["record", "--input", "live.y4m", "--scene", "lit.toml", "--out", "live.mcap"])
        .current_dir(&dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let frame = |v: u8| [b"FRAME\n".to_vec(), vec![v; 16], vec![128; 32]].concat();
    let mut pipe = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
    pipe.write_all(b"YUV4MPEG2 W4 H4 F25:1 C444\n").unwrap();
    for v in 0..3 {
        pipe.write_all(&frame(40 + v)).unwrap();
    }
    pipe.flush().unwrap();
    // vsph now waits for the fourth frame; the signal arrives, then the frame, whose
    // simulation stops at its first substep: the file keeps the three completed frames.
    std::thread::sleep(std::time::Duration::from_millis(500));
    let pid = child.id().to_string();
    assert!(std::process::Command::new("kill").args([&format!("-{signal}"), &pid]).status().unwrap().success());
    std::thread::sleep(std::time::Duration::from_millis(200));
    let _ = pipe.write_all(&frame(50));
    drop(pipe);
    let out = child.wait_with_output().unwrap();
    assert_clean_error(&out, "interrupted (Ctrl-C or a stop signal)");
    assert!(common::stderr(&out).contains("holds the 3 completed rounds"), "{}", common::stderr(&out));
    let log = LogReader::open(&dir.join("live.partial.mcap")).unwrap();
    assert_eq!(log.raw_messages(Some(&[VIDEO_FRAME])).unwrap().len(), 3);
}

#[test]
fn ctrl_c_finishes_the_file_with_the_completed_frames() {
    interrupted_recording_keeps_its_frames("INT");
}

/// `timeout` and container stops send SIGTERM; it once lost the whole file.
#[test]
fn sigterm_finishes_the_file_as_ctrl_c_does() {
    interrupted_recording_keeps_its_frames("TERM");
}

/// `vsph inspect --stats PREFIX` prints a recording's per-frame statistics as a table (here the
/// golden recording's coupling diagnostics), and a prefix with no statistics is an error
/// naming it.
#[test]
fn inspect_prints_statistics_as_a_table() {
    let dir = scratch("stats_table");
    let golden = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/pipeline-48x40.mcap");
    let o = vsph(&dir, &["inspect", golden, "--stats", "/correct/prediction"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = common::stdout(&o);
    let rows: Vec<&str> = text.lines().collect();
    assert!(
        rows[0].split_whitespace().eq([
            "frame",
            "fluid_particles",
            "prediction_mean_px",
            "prediction_rms_px",
            "spray",
            "still_mean_px",
            "still_rms_px",
            "volume_ratio",
            "change_correlation",
            "change_gain",
            "handoff_rms_px"
        ]
        .into_iter()),
        "{text}"
    );
    // One row per corrected frame (1–3 of the 4 recorded), every value a number; the split of
    // the error into hand-off and change needs a frame before (a `-` on the first).
    assert_eq!(rows.len(), 4, "{text}");
    for (k, row) in rows[1..].iter().enumerate() {
        let cells: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cells[0], (k + 1).to_string());
        let numbers = if k == 0 { &cells[1..8] } else { &cells[1..] };
        assert!(numbers.iter().all(|c| c.parse::<f64>().is_ok_and(f64::is_finite)), "{row}");
        assert!(k > 0 || cells[8..].iter().all(|c| *c == "-"), "{row}");
    }
    assert_clean_error(
        &vsph(&dir, &["inspect", golden, "--stats", "/nothing"]),
        "no statistics channel starting with `/nothing`",
    );
}

/// `vsph scene --default | head -1`: a reader that closes the pipe early once made vsph panic
/// ("failed printing to stdout").
#[test]
fn a_closed_stdout_pipe_ends_quietly() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_vsph"))
        .args(["scene", "--default"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader is gone before vsph writes
    let o = child.wait_with_output().unwrap();
    let err = common::stderr(&o);
    assert!(o.status.success() && err.is_empty(), "exit {:?}, stderr: {err}", o.status);
}

/// A recorded message as stored: topic, frame, log time, publish time, payload.
type Row = (String, u32, u64, u64, Vec<u8>);

/// `kill -9` during `record`, at two points: the unfinished file is refused naming `vsph
/// recover`, which rewrites its complete rounds into a file every command takes, equal message
/// for message to the first rounds of the same run recorded whole.
#[test]
fn slow_a_killed_recording_is_recovered_up_to_its_last_complete_frame() {
    let dir = scratch("killed");
    let args = ["record", "--count", "12", "--until", "volume", "--out"];
    let o = vsph(&dir, &[&args[..], &["whole.mcap"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let rounds_of = |name: &str| -> Vec<Vec<Row>> {
        let log = LogReader::open(&dir.join(name)).unwrap();
        let rounds: Vec<Vec<_>> = log.stream_rounds().unwrap().collect::<Result<_, _>>().unwrap();
        let row = |m: vsph::log::reader::RawMessage| (m.topic, m.frame, m.log_time, m.publish_time, m.data);
        rounds.into_iter().map(|r| r.into_iter().map(row).collect()).collect()
    };
    let whole = rounds_of("whole.mcap");
    for (i, after_bytes) in [4_000_000u64, 10_000_000].into_iter().enumerate() {
        let out = format!("k{i}.mcap");
        let partial = dir.join(format!("k{i}.partial.mcap"));
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_vsph"))
            .args([&args[..], &[out.as_str()]].concat())
            .current_dir(&dir)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let start = std::time::Instant::now();
        while std::fs::metadata(&partial).map_or(0, |m| m.len()) < after_bytes {
            assert!(start.elapsed().as_secs() < 120, "the recording did not grow to {after_bytes} bytes");
            assert!(child.try_wait().unwrap().is_none(), "the recording ended before it was killed");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let name = format!("k{i}.partial.mcap");
        assert_clean_error(&vsph(&dir, &["inspect", &name]), "`vsph recover` rewrites its complete frames");
        let fixed = format!("r{i}.mcap");
        let o = vsph(&dir, &["recover", &name, &fixed]);
        assert!(o.status.success(), "{}", stderr(&o));
        let recovered = rounds_of(&fixed);
        assert!(!recovered.is_empty() && recovered.len() < whole.len(), "{} rounds", recovered.len());
        assert!(recovered[..] == whole[..recovered.len()], "the recovered rounds differ from the complete run's");
        let log = LogReader::open(&dir.join(&fixed)).unwrap();
        assert_eq!(log.status().unwrap().unwrap()["status"], "cut short");
        // (mcap alone reads every topic when asked for one the file does not have.)
        assert!(log.raw_messages(Some(&["/no/such/topic"])).unwrap().is_empty());
        assert_eq!(vsph(&dir, &["inspect", &fixed]).status.code(), Some(1));
        let o = vsph(&dir, &["replay", &fixed, "--from", "volume", "--out", &format!("again{i}.mcap")]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_clean_error(&vsph(&dir, &["recover", "r0.mcap", "r0.mcap"]), "itself");
}

/// Exit 2 after a complete recording, found by a hostile run: `mesh.enabled = false` still ran
/// the render stage, a file named like the frames folder failed the export at the end, and a
/// second recording left the first one's extra frames in the folder.
#[test]
fn the_animation_export_neither_fails_a_recording_nor_keeps_stale_frames() {
    let dir = scratch("animation_export");
    let o = vsph(&dir, &["synth", "--out", "clip", "--size", "48x40", "--frames", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let record = |out: &str, count: &str, scene: &str| {
        vsph(&dir, &["record", "--input", "clip", "--scene", scene, "--count", count, "--out", out])
    };
    let scene = std::fs::read_to_string(dir.join("clip/scene.toml")).unwrap();
    let no_mesh = scene.replace("[mesh]\nenabled = true", "[mesh]\nenabled = false");
    assert_ne!(no_mesh, scene);
    std::fs::write(dir.join("no_mesh.toml"), no_mesh).unwrap();
    let o = record("plain.mcap", "2", "no_mesh.toml");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("render") && !dir.join("plain-frames").exists(), "{}", stderr(&o));
    std::fs::write(dir.join("blocked-frames"), b"a file").unwrap();
    assert_clean_error(&record("blocked.mcap", "2", "clip/scene.toml"), "blocked-frames is a file");
    assert!(!dir.join("blocked.mcap").exists() && !dir.join("blocked.partial.mcap").exists());
    assert!(record("run.mcap", "2", "clip/scene.toml").status.success());
    std::fs::write(dir.join("run-frames/frame_000009.png"), b"stale").unwrap();
    assert!(record("run.mcap", "1", "clip/scene.toml").status.success());
    let mut left: Vec<String> = std::fs::read_dir(dir.join("run-frames"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".png"))
        .collect();
    left.sort();
    assert_eq!(left, ["frame_000000.png"]);
}

/// `replay --scene` with a scene that changes what the replay copies (found by a hostile run: an
/// added solid, a changed frame rate, written into an inconsistent file with exit 0) is refused
/// naming the table and the stage; a change to what it re-runs is taken.
#[test]
fn a_replay_scene_may_change_only_what_the_replay_reruns() {
    let dir = scratch("replay_scene");
    let golden = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/pipeline-48x40.mcap");
    let recorded = LogReader::open(std::path::Path::new(golden)).unwrap().run_info().unwrap().scene_toml;
    let write = |name: &str, change: &dyn Fn(&mut vsph::scene::Scene)| {
        let mut scene = vsph::scene::Scene::from_toml_str(&recorded).unwrap();
        change(&mut scene);
        std::fs::write(dir.join(name), scene.to_toml()).unwrap();
    };
    write("dt.toml", &|s| s.sph.dt = 0.0005);
    write("solid.toml", &|s| {
        let mut extra = s.solids[0].clone();
        extra.name = "second".into();
        s.solids.push(extra);
    });
    write("cell.toml", &|s| s.mesh.cell_size = 2.0);
    write("fps.toml", &|s| s.video.fps = 30.0);
    let replay = |from: &str, scene: &str| {
        vsph(&dir, &["replay", golden, "--from", from, "--scene", scene, "--out", &format!("{scene}.mcap")])
    };
    assert_clean_error(&replay("mesh", "dt.toml"), "--scene changes [sph], which stage sph reads");
    assert_clean_error(&replay("correct", "solid.toml"), "--scene changes [solid], which stage sph reads");
    assert!(replay("sph", "dt.toml").status.success());
    assert!(replay("mesh", "cell.toml").status.success());
    // The frames are copied: a scene asking another rate is refused, not silently ignored.
    assert_clean_error(&replay("mesh", "fps.toml"), "the scene's [video] differs");
    assert!(!dir.join("fps.toml.mcap").exists());
}

/// A full disk, simulated by a file size limit (`ulimit -f`, SIGXFSZ ignored, so a write past it
/// fails with EFBIG as on a full file system): the run stops naming the file and the way back,
/// the output path is not written, nothing claims to be complete, and `recover` rewrites the
/// frames that reached the disk. (A hostile run once got "holds 5 frames" for an unreadable file.)
#[test]
fn a_full_disk_stops_the_recording_and_leaves_a_recoverable_file() {
    let dir = scratch("full_disk");
    let o = vsph(&dir, &["synth", "--out", "clip", "--size", "48x40", "--frames", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let record = format!("{} record --input clip --until volume --out big.mcap", env!("CARGO_BIN_EXE_vsph"));
    // 400 blocks of 512 bytes: the first frame's chunk fits, the whole run (about 550 kB) does not.
    let o = std::process::Command::new("sh")
        .args(["-c", &format!("trap '' XFSZ; ulimit -f 400; exec {record}")])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_clean_error(&o, "stopped; big.partial.mcap could not be finished");
    let err = stderr(&o);
    assert!(err.contains("`vsph recover big.partial.mcap OUT`") && err.contains("File too large"), "{err}");
    assert!(!dir.join("big.mcap").exists());
    assert_clean_error(&vsph(&dir, &["inspect", "big.partial.mcap"]), "truncated MCAP file");
    let o = vsph(&dir, &["recover", "big.partial.mcap", "back.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let log = LogReader::open(&dir.join("back.mcap")).unwrap();
    assert_eq!(log.status().unwrap().unwrap()["status"], "cut short");
    let frames = log.raw_messages(Some(&[VIDEO_FRAME])).unwrap().len();
    assert!((1..3).contains(&frames), "{frames} frames recovered");
}

/// A solid placed beside the water (a hostile run's find: nothing held it, and it fell for the
/// whole run) is refused when the simulation starts, naming it and both extents.
#[test]
fn a_solid_beside_the_water_is_refused() {
    let dir = scratch("solid_beside_water");
    let o = vsph(&dir, &["synth", "--out", "clip", "--size", "48x40", "--frames", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let scene = std::fs::read_to_string(dir.join("clip/scene.toml")).unwrap()
        + "[[solid]]\nname = \"far\"\nshape = \"sphere\"\nradius = 3.0\nrelative_density = 0.5\nposition = [500.0, 20.0, 0.0]\n";
    std::fs::write(dir.join("scene.toml"), scene).unwrap();
    let o = vsph(&dir, &["record", "--input", "clip", "--scene", "scene.toml", "--until", "sph", "--out", "a.mcap"]);
    assert_clean_error(&o, "stage sph, frame 0: solid `far` spans x [498.5, 501.5], y [18.5, 21.5]");
    assert!(stderr(&o).contains("outside the water's box x [-0.5, 47.5], y [0.5, 39.5]"), "{}", stderr(&o));
    assert!(!dir.join("a.mcap").exists());
}

/// `--rerun-connect` to an address where no viewer listens is refused before the run (it once
/// failed only at the end, with exit 2 after a complete recording); a viewer that accepts and
/// then goes away costs the mirror, with a warning, not the recording.
#[cfg(feature = "rerun")]
#[test]
fn a_missing_rerun_viewer_is_found_before_the_run_and_a_lost_one_costs_only_the_mirror() {
    let dir = scratch("rerun_connect");
    let o = vsph(&dir, &["synth", "--out", "clip", "--size", "48x40", "--frames", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let unused = format!("rerun+http://{}/proxy", free.local_addr().unwrap());
    drop(free);
    let record = |url: &str| {
        vsph(&dir, &["record", "--input", "clip", "--until", "volume", "--out", "a.mcap", "--rerun-connect", url])
    };
    assert_clean_error(&record(&unused), &format!("no Rerun viewer is listening at {unused}"));
    assert!(!dir.join("a.mcap").exists() && !dir.join("a.partial.mcap").exists());
    // A listener that hangs up on every connection: not a viewer.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("rerun+http://{}/proxy", listener.local_addr().unwrap());
    std::thread::spawn(move || listener.incoming().for_each(drop));
    let o = record(&url);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: the Rerun mirror is incomplete"), "{}", stderr(&o));
    assert_eq!(LogReader::open(&dir.join("a.mcap")).unwrap().status().unwrap().unwrap()["status"], "complete");
}

/// Recording, replaying and diffing stream: a 73 MB recording (400 frames of a 48×40 clip up to
/// the volume particles) is written, replayed and diffed by processes whose address space is
/// capped at 60 MB (`ulimit -v`), so none of them can hold the file.
#[test]
fn slow_a_recording_larger_than_the_address_space_is_written_replayed_and_diffed() {
    let dir = scratch("larger_than_memory");
    let o = vsph(&dir, &["synth", "--out", "clip", "--size", "48x40", "--frames", "400"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let capped = |args: &str| {
        let line = format!("ulimit -v 60000; exec {} {args}", env!("CARGO_BIN_EXE_vsph"));
        std::process::Command::new("sh")
            .args(["-c", &line])
            .env("MALLOC_ARENA_MAX", "1")
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let o = capped("record --input clip --until volume --out long.mcap");
    assert!(o.status.success(), "{}", stderr(&o));
    let size = std::fs::metadata(dir.join("long.mcap")).unwrap().len();
    assert!(size > 61_440_000, "the recording is {size} bytes, not more than the cap");
    let o = capped("replay long.mcap --from volume --out again.mcap");
    assert!(o.status.success(), "{}", stderr(&o));
    let o = capped("diff long.mcap again.mcap");
    assert!(o.status.success(), "{}", common::stdout(&o));
}

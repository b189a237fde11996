//! The demo recording: what `inspect` lists, `diff` on equal and changed files, byte-identical
//! recordings at any thread count, replay equality and an independent golden recording.

use crate::common;

use std::path::Path;

use common::{assert_clean_error, scratch, stdout, vsph, vsph_env};
use vsph::artifact::Artifact;
use vsph::log::inspect::inspect;
use vsph::log::reader::LogReader;
use vsph::log::recorder::Recorder;
use vsph::log::topics::{VIDEO_FRAME, kind_of};

/// Records 6 frames of the demo through the reconstruction (`--until volume`).
fn record_demo(dir: &Path, name: &str, extra: &[&str], env: &[(&str, &str)]) -> std::path::PathBuf {
    let mut args = vec!["record", "--count", "6", "--until", "volume", "--out", name];
    args.extend_from_slice(extra);
    run_record(dir, name, &args, env)
}

/// Records 3 frames of the demo through every stage.
fn record_demo_all(dir: &Path, name: &str, env: &[(&str, &str)]) -> std::path::PathBuf {
    run_record(dir, name, &["record", "--count", "3", "--out", name], env)
}

fn run_record(dir: &Path, name: &str, args: &[&str], env: &[(&str, &str)]) -> std::path::PathBuf {
    let o = vsph_env(dir, args, env);
    assert!(o.status.success(), "{}", common::stderr(&o));
    dir.join(name)
}

#[test]
fn inspect_lists_the_demo_channels_and_every_message_decodes() {
    let dir = scratch("inspect_demo");
    let path = record_demo(&dir, "demo.mcap", &[], &[]);
    let i = inspect(&path).unwrap();
    let rows: Vec<(&str, &str, u64)> =
        i.channels.iter().map(|c| (c.info.topic.as_str(), c.info.schema_name.as_str(), c.info.message_count)).collect();
    assert_eq!(
        rows,
        vec![
            ("/recon/height", "foxglove.Grid", 6),
            ("/recon/height/stats", "vsph.FrameStats", 6),
            ("/recon/height_raw", "foxglove.Grid", 6),
            ("/recon/height_raw/stats", "vsph.FrameStats", 6),
            // The demo's light is estimated from its first frames, once a run.
            ("/recon/light/stats", "vsph.FrameStats", 1),
            ("/recon/mask", "foxglove.Grid", 6),
            ("/recon/remap", "foxglove.RawImage", 6),
            ("/recon/remap/stats", "vsph.FrameStats", 6),
            ("/recon/velocity", "foxglove.Grid", 6),
            ("/recon/velocity/stats", "vsph.FrameStats", 6),
            ("/recon/volume", "foxglove.PointCloud", 6),
            ("/recon/volume/stats", "vsph.FrameStats", 6),
            // The world frame placed under the viewers' root, once.
            ("/run/frame", "foxglove.FrameTransform", 1),
            ("/run/info", "vsph.RunInfo", 1),
            ("/truth/height", "foxglove.Grid", 6),
            ("/truth/velocity", "foxglove.Grid", 6),
            ("/video/frame", "foxglove.RawImage", 6),
        ]
    );
    assert_eq!(i.decoded, 6 * 14 + 3);
    for c in &i.channels {
        let json = c.info.schema_name.starts_with("vsph.");
        assert_eq!(c.info.message_encoding, if json { "json" } else { "protobuf" }, "{}", c.info.topic);
    }
    let run = i.run.unwrap();
    assert_eq!((run.width, run.height, run.fps), (176, 144, 25.0));
    assert!(run.scene_toml.contains("[sph]"));
    let text = stdout(&vsph(&dir, &["inspect", "demo.mcap"]));
    assert!(
        text.contains("/video/frame") && text.contains("foxglove.RawImage") && text.contains("frames: 0..=5"),
        "{text}"
    );
    // Frames sit at video time k/fps.
    let log = LogReader::open(&path).unwrap();
    let times: Vec<u64> = log.raw_messages(Some(&[VIDEO_FRAME])).unwrap().iter().map(|m| m.log_time).collect();
    assert_eq!(times, (0..6).map(|k| k * 40_000_000).collect::<Vec<u64>>());
}

#[test]
fn slow_same_demo_is_byte_identical_at_any_thread_count() {
    let dir = scratch("determinism");
    let a = std::fs::read(record_demo_all(&dir, "a.mcap", &[("RAYON_NUM_THREADS", "1")])).unwrap();
    let b = std::fs::read(record_demo_all(&dir, "b.mcap", &[("RAYON_NUM_THREADS", "2")])).unwrap();
    let c = std::fs::read(record_demo_all(&dir, "c.mcap", &[])).unwrap();
    let channels = inspect(&dir.join("a.mcap")).unwrap().channels;
    for topic in
        ["/sph/state", "/correct/nudge", "/correct/prediction/stats", "/mesh/fluid", "/mesh/solid/box", "/render/frame"]
    {
        assert!(channels.iter().any(|c| c.info.topic == topic && c.info.message_count > 0), "{topic}");
    }
    assert!(a == b && b == c, "recordings differ");
}

/// Copies `src` to `dst`, changing one value of one message of `topic`.
fn copy_with_change(src: &Path, dst: &Path, topic: &str, message: usize) {
    let log = LogReader::open(src).unwrap();
    let info = log.run_info().unwrap();
    let mut rec = Recorder::create(dst, info.fps, None).unwrap();
    let msgs = log.raw_messages(None).unwrap();
    let mut seen = 0;
    let mut frame = 0;
    for m in msgs {
        if m.frame != frame {
            rec.commit_frame().unwrap();
            frame = m.frame;
        }
        let kind = kind_of(&m.topic).unwrap();
        let mut a = vsph::log::codec::decode(&kind, &kind.schema_name(), &m.data).unwrap();
        if m.topic == topic {
            if seen == message
                && let Artifact::Field(f) = &mut a
            {
                f.planes[0][100] += 0.25;
            }
            seen += 1;
        }
        rec.log(&m.topic, m.frame, &a).unwrap();
    }
    rec.commit_frame().unwrap();
    rec.finish().unwrap();
}

#[test]
fn diff_is_equal_on_itself_and_names_a_changed_value() {
    let dir = scratch("diff");
    let a = record_demo(&dir, "a.mcap", &[], &[]);
    let o = vsph(&dir, &["diff", "a.mcap", "a.mcap"]);
    assert!(o.status.success(), "{}", stdout(&o));
    // A decode-and-re-encode copy is equal too: the codecs are exact.
    copy_with_change(&a, &dir.join("same.mcap"), "/none", 0);
    assert!(vsph(&dir, &["diff", "a.mcap", "same.mcap"]).status.success());

    copy_with_change(&a, &dir.join("b.mcap"), "/truth/height", 3);
    let o = vsph(&dir, &["diff", "a.mcap", "b.mcap"]);
    assert_eq!(o.status.code(), Some(1));
    let text = stdout(&o);
    let line = text.lines().find(|l| l.starts_with("/truth/height")).unwrap();
    assert!(line.contains("DIFFERENT: message 3 (frame 3), field `h`: value 100"), "{line}");
    assert!(text.lines().filter(|l| l.contains("DIFFERENT")).count() == 1, "{text}");
    // A tolerance above the change, or a channel filter that leaves it out, is equal.
    assert!(vsph(&dir, &["diff", "a.mcap", "b.mcap", "--tol", "0.5"]).status.success());
    assert!(vsph(&dir, &["diff", "a.mcap", "b.mcap", "--channels", "/video/*"]).status.success());
}

/// Every channel of `a` and `b` holds the same payloads, byte for byte, at the same frames.
fn assert_same_channels(a: &Path, b: &Path) {
    let (la, lb) = (LogReader::open(a).unwrap(), LogReader::open(b).unwrap());
    let topics: Vec<String> = la.channels().into_iter().map(|c| c.topic).collect();
    assert_eq!(topics, lb.channels().into_iter().map(|c| c.topic).collect::<Vec<_>>());
    for t in &topics {
        let ma = la.raw_messages(Some(&[t.as_str()])).unwrap();
        let mb = lb.raw_messages(Some(&[t.as_str()])).unwrap();
        assert_eq!(ma.len(), mb.len(), "{t} in {}", b.display());
        for (x, y) in ma.iter().zip(&mb) {
            assert!(x.frame == y.frame && x.data == y.data, "{t} frame {} differs in {}", x.frame, b.display());
        }
    }
}

#[test]
fn slow_replay_reproduces_every_stage_byte_for_byte() {
    let dir = scratch("replay_frames");
    record_demo_all(&dir, "a.mcap", &[]);
    let o = vsph(&dir, &["replay", "a.mcap", "--from", "frames", "--out", "b.mcap"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(std::fs::read(dir.join("a.mcap")).unwrap(), std::fs::read(dir.join("b.mcap")).unwrap());
    let o = vsph(&dir, &["replay", "a.mcap", "--from", "sph", "--out", "from-sph.mcap"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_same_channels(&dir.join("a.mcap"), &dir.join("from-sph.mcap"));
    for stage in ["sfs", "clean", "remap", "velocity", "volume", "sph", "correct", "mesh", "render"] {
        let out = format!("only-{stage}.mcap");
        let o = vsph(&dir, &["replay", "a.mcap", "--only", stage, "--out", &out]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        assert_same_channels(&dir.join("a.mcap"), &dir.join(&out));
    }
    let o = vsph(&dir, &["replay", "a.mcap", "--from", "clean", "--out", "from-clean.mcap"]);
    assert!(o.status.success());
    assert_same_channels(&dir.join("a.mcap"), &dir.join("from-clean.mcap"));
    assert_clean_error(&vsph(&dir, &["replay", "a.mcap", "--only", "warp"]), "unknown stage `warp`");
    // Export: one file per frame and object, frame numbers in the names.
    for format in ["ply", "obj"] {
        let o = vsph(&dir, &["export", "a.mcap", "--meshes", "meshes", "--format", format]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        for name in ["fluid_000000", "fluid_000002", "box_000001"] {
            assert!(dir.join("meshes").join(format!("{name}.{format}")).is_file(), "{name}.{format}");
        }
    }
    assert!(dir.join("meshes/fluid.mtl").is_file() && dir.join("meshes/box.mtl").is_file());
    record_demo(&dir, "frames.mcap", &[], &[]);
    assert_clean_error(&vsph(&dir, &["export", "frames.mcap", "--meshes", "m2"]), "holds no meshes");
}

/// `--drop` and `--heavy-every`: the file holds less, says so in `/run/info`, refuses a replay
/// that would read what it left out, and `replay --from` the stage that writes it regenerates
/// every channel byte for byte.
#[test]
fn slow_a_thinned_recording_is_smaller_and_replay_regenerates_what_it_left_out() {
    let dir = scratch("keep");
    let full = record_demo_all(&dir, "a.mcap", &[]);
    let thin =
        ["record", "--count", "3", "--drop", "/mesh/fluid,/mesh/solid/", "--heavy-every", "2", "--out", "thin.mcap"];
    let thin = run_record(&dir, "thin.mcap", &thin, &[]);
    let size = |p: &Path| std::fs::metadata(p).unwrap().len() as f64;
    eprintln!("full {:.0} bytes, thinned {:.0} ({:.1} %)", size(&full), size(&thin), 100.0 * size(&thin) / size(&full));
    assert!(size(&thin) < 0.7 * size(&full));
    let log = LogReader::open(&thin).unwrap();
    let count = |t: &str| log.channels().into_iter().find(|c| c.topic == t).map_or(0, |c| c.message_count);
    assert_eq!(
        (count("/sph/state"), count("/recon/volume"), count("/mesh/fluid"), count("/mesh/solid/box")),
        (2, 2, 0, 0)
    );
    assert_eq!((count("/sph/state/stats"), count("/recon/height"), count("/render/frame")), (3, 3, 3));
    let partial = log.partial_channels().unwrap();
    assert_eq!(partial, ["/mesh/fluid", "/mesh/solid/box", "/recon/volume", "/sph/state"], "the channels left out");
    assert_clean_error(
        &vsph(&dir, &["replay", "thin.mcap", "--from", "mesh"]),
        "`vsph replay --from sph` regenerates it",
    );
    let o = vsph(&dir, &["replay", "thin.mcap", "--from", "volume", "--out", "back.mcap"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_same_channels(&full, &dir.join("back.mcap"));
    assert_clean_error(&vsph(&dir, &["record", "--drop", "/video/frame"]), "replay starts from this channel");
    assert_clean_error(&vsph(&dir, &["record", "--drop", "/sph/stat"]), "no such channel");
    assert_clean_error(&vsph(&dir, &["record", "--heavy-every", "0"]), "must be at least 1");
}

#[test]
fn slow_timing_is_opt_in_and_ignored_by_diff() {
    let dir = scratch("timing");
    record_demo(&dir, "a.mcap", &[], &[]);
    record_demo(&dir, "t.mcap", &["--timing"], &[]);
    let i = inspect(&dir.join("t.mcap")).unwrap();
    assert!(i.timings.contains_key("frames"));
    // One record per stage and frame, however often the stage was fed in it.
    let log = LogReader::open(&dir.join("t.mcap")).unwrap();
    let kind = vsph::log::topics::kind_of("/run/timing").unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for (frame, record) in log.stream_decoded("/run/timing", &kind).unwrap() {
        let Artifact::Json(v) = record.unwrap() else { panic!("a JSON record") };
        let stage = v["stage"].as_str().unwrap().to_string();
        assert!(v["calls"].as_u64().unwrap() >= 1 && v["milliseconds"].as_f64().unwrap() >= 0.0, "{v}");
        assert!(seen.insert((frame, stage.clone())), "two records of {stage} in frame {frame}");
    }
    assert_eq!(seen.iter().filter(|(_, s)| s == "frames").count(), 6);
    assert!(seen.contains(&(5, "volume".to_string())), "{seen:?}");
    assert!(vsph(&dir, &["diff", "a.mcap", "t.mcap"]).status.success());
    assert_eq!(vsph(&dir, &["diff", "a.mcap", "t.mcap", "--include-timing"]).status.code(), Some(1));
}

/// `bench pipeline` runs every stage on a clip with a floating box and prints each one's time
/// per frame in pipeline order, with the simulated particle count.
#[test]
fn bench_pipeline_times_every_stage_per_frame() {
    let dir = scratch("bench_pipeline");
    let o = vsph(&dir, &["bench", "pipeline", "--size", "48x40", "--frames", "2", "--warmup", "1"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("(48x40), median of 2 frames"), "{text}");
    let rows: Vec<&str> = text.lines().filter_map(|l| l.split_whitespace().next()).collect();
    let stages = ["frames", "sfs", "clean", "remap", "velocity", "volume", "sph", "correct", "mesh", "render", "total"];
    let at: Vec<usize> = stages.iter().map(|s| rows.iter().position(|r| r == s).expect(s)).collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "{text}");
    let particles: f64 = text.split("simulated particles: ").nth(1).unwrap().lines().next().unwrap().parse().unwrap();
    assert!(particles > 1000.0, "{text}");
}

/// `vsph bench recon` times the five reconstruction stages as the runner runs them: each once
/// per SFS method, in pipeline order, with the volume's particle count read back from the run.
#[test]
fn bench_recon_times_the_five_stages_through_the_runner() {
    let dir = scratch("bench_recon");
    let o = vsph(&dir, &["bench", "recon", "--size", "48x40", "--frames", "2"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = stdout(&o);
    assert_eq!(text.matches("reconstruction at 48x40, 2 frames").count(), 2, "{text}");
    let stages = ["sfs", "clean", "remap", "velocity", "volume"];
    let timed = |l: &str| {
        let cells: Vec<&str> = l.split_whitespace().collect();
        cells.len() == 2 && stages.contains(&cells[0]) && cells[1].parse::<f64>().is_ok_and(|ms| ms > 0.0)
    };
    assert_eq!(text.lines().filter(|l| timed(l)).count(), 10, "{text}");
    for report in text.split("sfs.method").skip(1) {
        let at: Vec<usize> = stages.iter().map(|s| report.find(&format!("\n{s} ")).expect(s)).collect();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "{report}");
        let particles: f64 =
            report.split("volume particles per frame: ").nth(1).unwrap().lines().next().unwrap().parse().unwrap();
        assert!(particles > 100.0, "{report}");
    }
}

/// The golden recording in fixtures/ was made by `tools/regen-golden.sh`; any change in what
/// the demo records shows here, value by value.
#[test]
fn demo_matches_the_golden_recording() {
    let dir = scratch("golden");
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/demo-frames-2.mcap");
    let o = vsph(&dir, &["record", "--count", "2", "--until", "frames", "--out", "now.mcap"]);
    assert!(o.status.success());
    let o = vsph(&dir, &["diff", golden.to_str().unwrap(), "now.mcap", "--channels", "/video/*"]);
    assert!(o.status.success(), "{}", stdout(&o));
    let o = vsph(&dir, &["diff", golden.to_str().unwrap(), "now.mcap", "--channels", "/truth/*"]);
    assert!(o.status.success(), "{}", stdout(&o));
}

/// Every stage on a small noisy synthetic clip with a floating box, against the golden recording
/// made by `tools/regen-golden.sh`: every channel, exactly (the first differing field and value
/// is printed when one differs). Then `replay --from X` of the golden file, for every stage X,
/// reproduces it: what X and the stages after it compute from the recorded inputs is what was
/// recorded.
#[test]
fn the_pipeline_matches_the_golden_recording() {
    let dir = scratch("golden_pipeline");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let golden = root.join("fixtures/pipeline-48x40.mcap");
    let golden = golden.to_str().unwrap();
    let o = vsph(&dir, &["synth", "--out", "clip", "--size", "48x40", "--frames", "4", "--noise", "1"]);
    assert!(o.status.success());
    let scene = std::fs::read_to_string(dir.join("clip/scene.toml")).unwrap()
        + &std::fs::read_to_string(root.join("fixtures/golden-solid.toml")).unwrap();
    std::fs::write(dir.join("scene.toml"), scene).unwrap();
    let o = vsph(&dir, &["record", "--input", "clip", "--scene", "scene.toml", "--out", "now.mcap"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let o = vsph(&dir, &["diff", golden, "now.mcap"]);
    assert!(o.status.success(), "regenerate with tools/regen-golden.sh only on purpose:\n{}", stdout(&o));
    assert!(stdout(&o).contains("equal within 0 on 25 channels"), "{}", stdout(&o));
    for stage in ["sfs", "clean", "remap", "velocity", "volume", "sph", "correct", "mesh", "render"] {
        let out = format!("from-{stage}.mcap");
        let o = vsph(&dir, &["replay", golden, "--from", stage, "--out", &out]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let o = vsph(&dir, &["diff", golden, &out]);
        assert!(o.status.success(), "replay --from {stage}:\n{}", stdout(&o));
    }
}

/// The Rerun mirror takes every channel as its declaration says, and leaves the MCAP log as it
/// is without it.
#[cfg(feature = "rerun")]
#[test]
fn the_rerun_mirror_leaves_the_log_unchanged() {
    let dir = scratch("rerun_mirror");
    let args = ["record", "--count", "2", "--until", "volume"];
    let plain = run_record(&dir, "plain.mcap", &[&args[..], &["--out", "plain.mcap"]].concat(), &[]);
    let mirrored = run_record(
        &dir,
        "mirrored.mcap",
        &[&args[..], &["--out", "mirrored.mcap", "--rerun", "run.rrd"]].concat(),
        &[],
    );
    assert_eq!(std::fs::read(plain).unwrap(), std::fs::read(mirrored).unwrap());
    // Two 176×144 frames, their fields and 6 particle clouds at least, uncompressed.
    let rrd = std::fs::metadata(dir.join("run.rrd")).unwrap().len();
    assert!(rrd > 100_000, "run.rrd holds {rrd} bytes");
}

//! Nothing a user owns is overwritten, and every scene value that scales work is bounded
//! (src/outputs.rs, the recorder's exclusive partial file, `Scene::validate`): each case a
//! hostile probe of the binary once found losing data, hanging, or misreporting.

use crate::common::{self, assert_clean_error, scratch, stderr, vsph};
use vsph::log::reader::LogReader;

fn write_png(path: &std::path::Path) {
    image::RgbImage::from_pixel(8, 8, image::Rgb([90, 120, 200])).save(path).unwrap();
}

/// `record` rendered into `<stem>-frames/` over the input's own frames; `export --frames` and
/// `export --meshes` wrote into folders of someone else's files.
#[test]
fn folders_of_the_users_files_are_never_written_into() {
    let dir = scratch("own_folders");
    std::fs::create_dir(dir.join("q-frames")).unwrap();
    for k in 0..2 {
        write_png(&dir.join(format!("q-frames/frame_{k:06}.png")));
    }
    let before = std::fs::read(dir.join("q-frames/frame_000001.png")).unwrap();
    assert_clean_error(
        &vsph(&dir, &["record", "--input", "q-frames", "--out", "q.mcap", "--count", "2"]),
        "the rendered frames' folder q-frames is --input q-frames itself",
    );
    assert!(!dir.join("q.mcap").exists() && !dir.join("q.partial.mcap").exists());
    let golden = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/pipeline-48x40.mcap");
    for flag in ["--frames", "--meshes"] {
        assert_clean_error(&vsph(&dir, &["export", golden, flag, "q-frames"]), "holds files vsph did not write");
    }
    assert_eq!(std::fs::read(dir.join("q-frames/frame_000001.png")).unwrap(), before);
    // A synthetic clip's folder is a video, not a folder of renders: a recording beside it
    // whose frames would go there is refused before it runs, and the clip stays whole.
    assert!(vsph(&dir, &["synth", "--out", "data-frames", "--size", "16x12", "--frames", "2"]).status.success());
    std::fs::write(dir.join("data.mcap"), b"precious").unwrap();
    let o = vsph(&dir, &["record", "--out", "data.mcap", "--count", "2"]);
    assert_clean_error(&o, "holds a vsph synthetic clip");
    assert_eq!(std::fs::read(dir.join("data.mcap")).unwrap(), b"precious");
    assert!(dir.join("data-frames/frame_00001.png").exists());
    // A folder vsph made is its own: exported twice, it holds the second export only.
    assert!(vsph(&dir, &["export", golden, "--frames", "out"]).status.success());
    std::fs::write(dir.join("out/frame_000999.png"), b"stale").unwrap();
    assert!(vsph(&dir, &["export", golden, "--frames", "out"]).status.success());
    assert!(!dir.join("out/frame_000999.png").exists() && dir.join("out").join(vsph::outputs::MARKER).exists());
}

/// `--rerun` once replaced the input recording, and `--rerun y.mcap --out y.mcap` lost the .rrd.
#[test]
fn the_rerun_file_is_checked_as_every_output_is() {
    let dir = scratch("own_rerun");
    let golden = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/pipeline-48x40.mcap");
    std::fs::copy(golden, dir.join("in.mcap")).unwrap();
    let before = std::fs::read(dir.join("in.mcap")).unwrap();
    let o = vsph(&dir, &["record", "--input", "in.mcap", "--out", "z.mcap", "--count", "2", "--rerun", "in.mcap"]);
    assert_clean_error(&o, "--rerun in.mcap is --input in.mcap itself");
    let o = vsph(&dir, &["replay", "in.mcap", "--from", "mesh", "--out", "y.mcap", "--rerun", "y.mcap"]);
    assert_clean_error(&o, "--out y.mcap is --rerun y.mcap itself");
    assert_eq!(std::fs::read(dir.join("in.mcap")).unwrap(), before);
    // A run that fails leaves an earlier .rrd as it was, as it leaves --out.
    if cfg!(feature = "rerun") {
        std::fs::create_dir(dir.join("clip")).unwrap();
        write_png(&dir.join("clip/f0.png"));
        std::fs::write(dir.join("clip/f1.png"), b"not a png").unwrap();
        std::fs::write(dir.join("keep.rrd"), b"precious").unwrap();
        let o = vsph(&dir, &["record", "--input", "clip", "--until", "sfs", "--out", "o.mcap", "--rerun", "keep.rrd"]);
        assert!(!o.status.success(), "{}", stderr(&o));
        assert_eq!(std::fs::read(dir.join("keep.rrd")).unwrap(), b"precious");
    }
}

/// Two runs with one `--out` shared `<stem>.partial.mcap` and corrupted the recording; a new run
/// deleted the cut-short partial file README tells users to recover; `recover run.partial.mcap
/// run.mcap` wrote over its own input.
#[test]
fn slow_a_partial_file_belongs_to_one_run_and_recover_leaves_its_input() {
    let dir = scratch("own_partial");
    let args = ["record", "--count", "6", "--until", "sfs", "--out", "run.mcap"];
    assert!(vsph(&dir, &args).status.success());
    let good = std::fs::read(dir.join("run.mcap")).unwrap();
    // A cut-short run's partial file (a writer killed outright: no footer): a new run is
    // refused and touches neither file.
    let cut = good[..good.len() * 2 / 3].to_vec();
    std::fs::write(dir.join("run.partial.mcap"), &cut).unwrap();
    assert_clean_error(&vsph(&dir, &args), "run.partial.mcap exists: another run is writing it");
    assert_eq!(std::fs::read(dir.join("run.mcap")).unwrap(), good);
    assert_eq!(std::fs::read(dir.join("run.partial.mcap")).unwrap(), cut);
    // A complete recording has nothing to recover.
    assert_clean_error(&vsph(&dir, &["recover", "run.mcap", "copy.mcap"]), "is a complete recording");
    // README's example: the recovered file goes to run.mcap, its input stays as it was.
    std::fs::remove_file(dir.join("run.mcap")).unwrap();
    let o = vsph(&dir, &["recover", "run.partial.mcap", "run.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.join("run.partial.mcap")).unwrap(), cut);
    let log = LogReader::open(&dir.join("run.mcap")).unwrap();
    assert!(!log.raw_messages(Some(&["/video/frame"])).unwrap().is_empty());
    assert!(!dir.join("run.recovering.mcap").exists());
}

/// `video.metres_per_pixel = 1e-7` grew a run to 23.5 GB (a hydrostatic layering whose gaps
/// never reached the bed); a mesh solid with a vertex at 1e30 spun for minutes in its sampling.
/// Both are refused by `scene --check`, naming the key.
#[test]
fn scene_values_that_scale_work_are_bounded_before_the_run() {
    let dir = scratch("own_bounds");
    for mpp in ["1e-7", "1e-9"] {
        std::fs::write(dir.join("g.toml"), format!("[video]\nmetres_per_pixel = {mpp}\n")).unwrap();
        assert_clean_error(&vsph(&dir, &["scene", "--check", "g.toml"]), "video.metres_per_pixel");
        assert_clean_error(&vsph(&dir, &["record", "--scene", "g.toml", "--count", "1"]), "compresses water");
    }
    std::fs::write(dir.join("ok.toml"), "[video]\nmetres_per_pixel = 0.005\n").unwrap();
    assert!(vsph(&dir, &["scene", "--check", "ok.toml"]).status.success());
    let cube = "v 0 0 0\nv 1e30 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n";
    std::fs::write(dir.join("huge.obj"), cube).unwrap();
    std::fs::write(
        dir.join("m.toml"),
        "[[solid]]\nname = \"rock\"\nshape = \"mesh\"\npath = \"huge.obj\"\nrelative_density = 0.5\nposition = [20.0, 20.0, 60.0]\n",
    )
    .unwrap();
    assert_clean_error(&vsph(&dir, &["scene", "--check", "m.toml"]), "lattice points");
}

/// `replay --from sph` of a recovered recording said "(8 frames)", wrote fewer and marked the
/// output complete, and its report did not say it was cut short; `diff --channels` matching
/// nothing said "equal" and exited 0.
#[test]
fn a_replay_of_a_cut_short_recording_is_cut_short_and_an_empty_diff_fails() {
    let dir = scratch("own_replay");
    let golden = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/pipeline-48x40.mcap");
    let o = vsph(&dir, &["record", "--input", golden, "--count", "8", "--until", "sph", "--out", "full.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A cut-short recording: the first rounds of a longer run, recovered.
    let log = LogReader::open(&dir.join("full.mcap")).unwrap();
    let status = log.status().unwrap().unwrap();
    assert_eq!(status["status"], "complete");
    std::fs::copy(dir.join("full.mcap"), dir.join("cut.mcap")).unwrap();
    let bytes = std::fs::read(dir.join("cut.mcap")).unwrap();
    std::fs::write(dir.join("cut.partial.mcap"), &bytes[..bytes.len() * 2 / 3]).unwrap();
    let o = vsph(&dir, &["recover", "cut.partial.mcap", "rec.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = vsph(&dir, &["replay", "rec.mcap", "--from", "sph", "--out", "re.mcap"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let replayed = LogReader::open(&dir.join("re.mcap")).unwrap();
    assert_eq!(replayed.status().unwrap().unwrap()["status"], "cut short", "{}", stderr(&o));
    let said: u32 = stderr(&o).split('(').nth(1).and_then(|s| s.split(' ').next()).unwrap().parse().unwrap();
    let written = replayed.raw_messages(Some(&["/sph/state"])).unwrap().len() as u32;
    assert!(written >= 1 && said == written, "{written} written; {}", stderr(&o));
    // Its report says so at the top.
    assert!(vsph(&dir, &["report", "re.mcap", "--out", "rep"]).status.success());
    assert!(std::fs::read_to_string(dir.join("rep/index.html")).unwrap().contains("<strong>Cut short</strong>"));
    // Cut short before the stages ahead of sph wrote a frame: nothing to replay, said so.
    std::fs::write(dir.join("early.partial.mcap"), &bytes[..bytes.len() / 6]).unwrap();
    assert!(vsph(&dir, &["recover", "early.partial.mcap", "early.mcap"]).status.success());
    let o = vsph(&dir, &["replay", "early.mcap", "--from", "sph", "--out", "none.mcap"]);
    assert_clean_error(&o, "nothing to replay");
    assert!(!dir.join("none.mcap").exists());
    let o = vsph(&dir, &["diff", "full.mcap", "full.mcap", "--channels", "/no/such/*"]);
    assert_clean_error(&o, "nothing was compared");
    assert_eq!(o.status.code(), Some(2));
}

/// `synth --out DIR` left an earlier clip's frames beside the new ones; `--preset` overrode a
/// scene file's own keys; `--front` took NaN and negative times; a duplicate key said "parse
/// error" and a light in two forms "untagged enum Light"; one `.png` asked for ffmpeg.
#[test]
fn small_misreadings_are_gone() {
    let dir = scratch("own_small");
    let synth = |frames: &str| vsph(&dir, &["synth", "--out", "clip", "--frames", frames, "--size", "16x12"]);
    assert!(synth("5").status.success() && synth("2").status.success());
    let pngs = std::fs::read_dir(dir.join("clip"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "png"))
        .count();
    assert_eq!(pngs, 2);
    std::fs::write(dir.join("r.toml"), "[volume]\nradius = 1.7\n").unwrap();
    let o = vsph(&dir, &["record", "--scene", "r.toml", "--preset", "preview", "--count", "1", "--until", "frames"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info = LogReader::open(&dir.join("vsph-demo.mcap")).unwrap().run_info().unwrap();
    let scene = vsph::scene::Scene::from_toml_str(&info.scene_toml).unwrap();
    assert_eq!((scene.volume.radius, scene.sph.region), (1.7, vsph::scene::SphRegion::Solids));
    for bad in ["NaN", "0", "-5"] {
        let csv = format!("knob,value,width,height,total_ms\npreset,preview,176,144,{bad}\n");
        std::fs::write(dir.join("front.csv"), csv).unwrap();
        let o = vsph(&dir, &["record", "--budget-ms", "100", "--front", "front.csv", "--count", "1"]);
        assert_clean_error(&o, "a time per frame is a positive number");
    }
    std::fs::write(dir.join("dup.toml"), "[sfs]\nmask = true\nmask = false\n").unwrap();
    assert_clean_error(&vsph(&dir, &["scene", "--check", "dup.toml"]), "duplicate key");
    std::fs::write(dir.join("two.toml"), "[sfs]\nlight = { ps = 0.1, qs = 0.1, slant_deg = 3.0, tilt_deg = 2.0 }\n")
        .unwrap();
    assert_clean_error(&vsph(&dir, &["scene", "--check", "two.toml"]), "one of them, alone");
    // A synthetic frame larger than any frame vsph reads (it aborted allocating 40 GB), and a
    // --rerun that names a folder (it exited 0 with a stray file), are refused before the run.
    let o = vsph(&dir, &["synth", "--out", "huge", "--size", "100000x100000", "--frames", "1"]);
    assert_clean_error(&o, "pixels a frame");
    assert!(!dir.join("huge").exists());
    std::fs::create_dir(dir.join("viewer")).unwrap();
    let o = vsph(&dir, &["record", "--count", "1", "--until", "frames", "--out", "v.mcap", "--rerun", "viewer"]);
    assert_clean_error(&o, "--rerun viewer is a folder");
    write_png(&dir.join("still.png"));
    let o = vsph(&dir, &["record", "--input", "still.png", "--until", "sfs", "--out", "still.mcap"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
}

/// The light's estimate on a large frame (eight global solves before the first frame) ran on
/// for tens of seconds after SIGTERM: its solver's iterations poll the stop flag, and the run
/// stops there, writing nothing.
#[test]
fn sigterm_stops_the_lights_estimate() {
    let dir = scratch("own_estimate_stop");
    let o = vsph(&dir, &["synth", "--out", "big", "--size", "512x512", "--frames", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(dir.join("estimate.toml"), "[sfs]\nlight = \"estimate\"\n").unwrap();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_vsph"))
        .args(["record", "--input", "big", "--scene", "estimate.toml", "--until", "frames", "--out", "b.mcap"])
        .current_dir(&dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(std::process::Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    assert_clean_error(&out, "while estimating the light");
    assert!(!dir.join("b.mcap").exists() && !dir.join("b.partial.mcap").exists());
}

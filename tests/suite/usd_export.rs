//! `vsph export --usd` (src/surface/usd.rs): the golden pipeline recording as one USD stage,
//! read back by Pixar's own library (`tools/check_usd.py`) where `pxr` is installed and
//! imported into Blender (`tools/blender/check_import.py`) where a Blender built with USD is
//! (the `bpy` module, or a `blender` binary; Debian's 3.4 is built without USD); a recording
//! without meshes and a file that is not `.usda` are refused by name.

use crate::common::{self, scratch};

use std::path::Path;
use std::process::Command;

fn golden() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/pipeline-48x40.mcap")
}

#[test]
fn the_golden_run_exports_as_a_usd_stage_pxr_opens() {
    let dir = scratch("usd_export");
    let o = common::vsph(&dir, &["export", golden().to_str().unwrap(), "--usd", "shot.usda"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert!(common::stdout(&o).contains("4 frames of the fluid surface, 1 solids"), "{}", common::stdout(&o));
    let text = std::fs::read_to_string(dir.join("shot.usda")).unwrap();
    assert!(text.starts_with("#usda 1.0\n"));
    for needle in [
        "def Mesh \"Fluid\"",
        "def Xform \"box\"",
        "def Camera \"Camera\"",
        "def DistantLight \"Sun\"",
        "metersPerUnit = 0.01",
        "framesPerSecond = 25",
        "endTimeCode = 3",
    ] {
        assert!(text.contains(needle), "the stage lacks `{needle}`");
    }
    assert!(!dir.join("shot.usda.partial").exists(), "the partial file is moved into place");
    // The water's texture: the clip's four frames beside the stage, at its size.
    assert!(common::stdout(&o).contains("textured with the video's frames in shot-video"), "{}", common::stdout(&o));
    for k in 0..4 {
        let frame = image::open(dir.join(format!("shot-video/frame_{k:06}.png"))).expect("a video frame");
        assert_eq!((frame.width(), frame.height()), (48, 40));
        assert!(text.contains(&format!("{k}: @./shot-video/frame_{k:06}.png@")), "frame {k}'s texture");
    }
    let pxr = common::runs("python3", &["-c", "import pxr"]);
    if !pxr {
        eprintln!("skipped: Pixar's USD (`pip install usd-core`) is not installed; the stage was not opened by it");
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/check_usd.py");
    // The render camera: [render]'s eye and target scaled from 352×288 to the clip's 48×40.
    let camera = ["--fov", "45", "--look-at", "24", "20", "0"];
    // The sun: the light the recording's reconstruction used.
    let info = vsph::log::reader::LogReader::open(&golden()).unwrap().run_info().unwrap();
    let (ps, qs) = vsph::scene::Scene::from_toml_str(&info.scene_toml).unwrap().sfs.light.gradient().unwrap();
    let (ps, qs) = (ps.to_string(), qs.to_string());
    let args = [
        &["shot.usda", "--frames", "4", "--solids", "box", "--metres-per-unit", "0.01", "--textured"][..],
        &camera,
        &["--sun", &ps, &qs],
    ]
    .concat();
    let check = Command::new("python3").arg(&script).args(&args).current_dir(&dir).output().unwrap();
    assert!(check.status.success(), "{}{}", common::stdout(&check), common::stderr(&check));
    eprintln!("{}", common::stdout(&check).trim());
    // The check fails on a sun from elsewhere (the light mirrored across the frame's columns).
    let mirrored = (-qs.parse::<f64>().unwrap()).to_string();
    let sun = args.iter().map(|a| if *a == qs { mirrored.as_str() } else { a }).collect::<Vec<_>>();
    let wrong = Command::new("python3").arg(&script).args(&sun).current_dir(&dir).output().unwrap();
    assert!(!wrong.status.success(), "the check took a sun from (P_s, −Q_s)");
    // The check fails on what does not hold: a frame count the stage does not have.
    let args = [&["shot.usda", "--frames", "5", "--solids", "box", "--metres-per-unit", "0.01"][..], &camera].concat();
    let wrong = Command::new("python3").arg(&script).args(args).current_dir(&dir).output().unwrap();
    assert!(!wrong.status.success(), "the check took 5 frames for 4");
    // And on a texture whose frame file is gone.
    std::fs::remove_file(dir.join("shot-video/frame_000002.png")).unwrap();
    let args =
        [&["shot.usda", "--frames", "4", "--solids", "box", "--metres-per-unit", "0.01", "--textured"][..], &camera]
            .concat();
    let gone = Command::new("python3").arg(&script).args(args).current_dir(&dir).output().unwrap();
    assert!(!gone.status.success(), "the check took a missing texture frame");
}

#[test]
fn a_usd_export_without_meshes_or_to_another_format_is_refused() {
    let dir = scratch("usd_refused");
    let frames_only = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/demo-frames-2.mcap");
    let o = common::vsph(&dir, &["export", frames_only.to_str().unwrap(), "--usd", "shot.usda"]);
    common::assert_clean_error(&o, "holds no meshes");
    assert!(!dir.join("shot.usda").exists() && !dir.join("shot.usda.partial").exists());
    let o = common::vsph(&dir, &["export", golden().to_str().unwrap(), "--usd", "shot.usdc"]);
    common::assert_clean_error(&o, ".usda");
    let o = common::vsph(&dir, &["export", golden().to_str().unwrap(), "--usd", golden().to_str().unwrap()]);
    assert!(!o.status.success(), "the recording itself is not overwritten");
}

#[test]
fn the_golden_run_s_stage_imports_into_blender() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/blender/check_import.py");
    let Some(mut command) = common::blender_with_usd(&script) else {
        eprintln!(
            "skipped: no Blender built with USD (`pip install bpy`, or a blender.org build); the stage was not imported"
        );
        return;
    };
    let dir = scratch("usd_blender");
    let o = common::vsph(&dir, &["export", golden().to_str().unwrap(), "--usd", "shot.usda"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let check = command.args(["shot.usda", "4", "box"]).current_dir(&dir).output().unwrap();
    let said = common::stdout(&check);
    assert!(check.status.success() && said.contains("check_import: Blender"), "{said}{}", common::stderr(&check));
    eprintln!("{}", said.lines().find(|l| l.starts_with("check_import")).unwrap_or_default());
}

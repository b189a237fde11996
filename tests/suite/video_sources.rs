//! Frame sources: image directories in name order, animated GIF, an MCAP image topic, Y4M, and
//! the frame range and stride options; an oblique plate rectified through its declared camera,
//! rendered and exported through it.

use crate::common;

use common::{scratch, vsph};
use vsph::artifact::Artifact;
use vsph::log::reader::LogReader;
use vsph::log::topics::{VIDEO_FRAME, kind_of};

fn frames_of(path: &std::path::Path) -> Vec<(u32, vsph::artifact::RgbImage)> {
    let log = LogReader::open(path).unwrap();
    log.read(VIDEO_FRAME, &kind_of(VIDEO_FRAME).unwrap())
        .unwrap()
        .into_iter()
        .map(|(k, a)| match a {
            Artifact::Image(i) => (k, i),
            _ => unreachable!(),
        })
        .collect()
}

fn shade(k: u8) -> image::Rgb<u8> {
    image::Rgb([10 * k, 255 - 10 * k, 7])
}

#[test]
fn directory_gif_y4m_and_mcap_sources_agree() {
    let dir = scratch("sources");
    std::fs::create_dir(dir.join("clip")).unwrap();
    for k in 0..6u8 {
        // Names sort as frames 0..5 even though they were written in another order.
        image::RgbImage::from_pixel(5, 3, shade(k)).save(dir.join(format!("clip/img_{k:03}.png"))).unwrap();
    }
    let o = vsph(&dir, &["record", "--input", "clip", "--out", "dir.mcap", "--first", "1", "--stride", "2"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let frames = frames_of(&dir.join("dir.mcap"));
    assert_eq!(frames.len(), 3);
    for (i, (k, img)) in frames.iter().enumerate() {
        assert_eq!(*k as usize, i);
        let s = shade(1 + 2 * i as u8).0;
        assert_eq!(&img.data[..3], &s);
    }
    // The first recording is itself a clip: its image topic reads back frame for frame.
    assert!(vsph(&dir, &["record", "--input", "dir.mcap", "--out", "again.mcap"]).status.success());
    assert_eq!(
        frames_of(&dir.join("again.mcap")).iter().map(|f| &f.1).collect::<Vec<_>>(),
        frames.iter().map(|f| &f.1).collect::<Vec<_>>()
    );

    // An animated GIF with exact palette colours.
    let file = std::fs::File::create(dir.join("clip.gif")).unwrap();
    let mut enc = image::codecs::gif::GifEncoder::new(file);
    let gif_frames = (0..4u8).map(|k| {
        let img = image::RgbaImage::from_pixel(6, 4, image::Rgba([40 * k, 80, 160, 255]));
        image::Frame::from_parts(img, 0, 0, image::Delay::from_numer_denom_ms(40, 1))
    });
    enc.encode_frames(gif_frames).unwrap();
    drop(enc);
    assert!(vsph(&dir, &["record", "--input", "clip.gif", "--out", "gif.mcap", "--count", "3"]).status.success());
    let g = frames_of(&dir.join("gif.mcap"));
    assert_eq!(g.len(), 3);
    assert_eq!(&g[2].1.data[..3], &[80, 80, 160]);
    assert_eq!(LogReader::open(&dir.join("gif.mcap")).unwrap().run_info().unwrap().fps, 25.0);

    // Y4M, 4:4:4 full range: mid grey.
    let mut y4m = b"YUV4MPEG2 W2 H2 F30:1 C444 XCOLORRANGE=FULL\n".to_vec();
    for v in [100u8, 150] {
        y4m.extend_from_slice(b"FRAME\n");
        y4m.extend_from_slice(&[v; 4]);
        y4m.extend_from_slice(&[128; 8]);
    }
    std::fs::write(dir.join("clip.y4m"), y4m).unwrap();
    assert!(vsph(&dir, &["record", "--input", "clip.y4m", "--out", "y.mcap"]).status.success());
    let y = frames_of(&dir.join("y.mcap"));
    assert_eq!(y.iter().map(|f| f.1.data[0]).collect::<Vec<_>>(), vec![100, 150]);
    assert_eq!(LogReader::open(&dir.join("y.mcap")).unwrap().run_info().unwrap().fps, 30.0);
}

#[test]
fn synth_writes_png_frames_with_truth() {
    let dir = scratch("synth_dir");
    let o = vsph(&dir, &["synth", "--out", "waves", "--frames", "3", "--size", "32x24", "--noise", "1.5"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let pngs = std::fs::read_dir(dir.join("waves"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "png"))
        .count();
    assert_eq!(pngs, 3);
    let truth = LogReader::open(&dir.join("waves/truth.mcap")).unwrap();
    let h = truth.read("/truth/height", &kind_of("/truth/height").unwrap()).unwrap();
    assert_eq!(h.len(), 3);
    assert!(vsph(&dir, &["synth", "--out", "s.mcap", "--preset", "sphere"]).status.success());
    let r = LogReader::open(&dir.join("s.mcap")).unwrap().run_info().unwrap();
    assert_eq!((r.width, r.height), (128, 128));
}

#[test]
fn an_oblique_clip_is_rectified_rendered_and_exported_through_its_camera() {
    use vsph::scene::PlateCamera;
    use vsph::video::plate::Plate;
    let dir = scratch("plate");
    std::fs::create_dir(dir.join("clip")).unwrap();
    let camera = PlateCamera { tilt_deg: Some(35.0), horizon_row: None, fov_deg: 50.0, plate_size: None };
    let plate = Plate::new(&camera, (64, 48)).unwrap();
    // Waves on the plane, filmed through the camera (sky above the horizon).
    let film = |k: u32| {
        image::RgbImage::from_fn(64, 48, |x, y| {
            let g = plate
                .ground(f64::from(x) + 0.5, f64::from(y) + 0.5)
                .map_or(250.0, |g| 120.0 + 60.0 * ((g[0] + 2.0 * f64::from(k)) / 7.0).sin() * (g[1] / 11.0).cos());
            image::Rgb([(g * 0.4) as u8, (g * 0.8) as u8, g as u8])
        })
    };
    for k in 0..3 {
        film(k).save(dir.join(format!("clip/f_{k}.png"))).unwrap();
    }
    let scene = "[video.camera]\ntilt_deg = 35.0\nfov_deg = 50.0\n\n[render]\nscale = 1.0\nmp4 = false\n\n[sfs]\nlight = { slant_deg = 40.0, tilt_deg = 0.0 }\n";
    std::fs::write(dir.join("scene.toml"), scene).unwrap();
    let o = vsph(&dir, &["record", "--input", "clip", "--scene", "scene.toml", "--out", "run.mcap"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    // The frames are the plate's rectified, and the recorded scene carries the plate's size.
    let frames = frames_of(&dir.join("run.mcap"));
    assert_eq!(frames.len(), 3);
    let first = film(0);
    let first = vsph::artifact::RgbImage { width: 64, height: 48, data: first.into_raw() };
    assert_eq!(frames[0].1, plate.rectify(&first));
    let log = LogReader::open(&dir.join("run.mcap")).unwrap();
    let info = log.run_info().unwrap();
    assert_eq!((info.width, info.height), plate.rectified);
    let recorded = vsph::scene::Scene::from_toml_str(&info.scene_toml).unwrap();
    assert_eq!(recorded.video.camera.and_then(|c| c.plate_size), Some([64, 48]));
    // The render looks through the plate's camera at the plate's size.
    let topic = vsph::log::topics::RENDER_FRAME;
    let rendered = log.read(topic, &kind_of(topic).unwrap()).unwrap();
    assert_eq!(rendered.len(), 3);
    let Artifact::Image(render) = &rendered[0].1 else { unreachable!() };
    assert_eq!((render.width, render.height), (64, 48));
    // Beyond the rectified rectangle (the plate's top corners) the render is the plate as filmed.
    let plate_frame = film(0);
    let far_edge = plate.centre_distance() + f64::from(plate.rectified.1) / 2.0;
    assert!(plate.ground(0.5, 0.5).unwrap()[1] > far_edge, "the plate's top row lies in the rectangle");
    for x in [0u32, 63] {
        let (got, filmed) = (&render.data[(x * 3) as usize..(x * 3 + 3) as usize], plate_frame.get_pixel(x, 0).0);
        assert!(
            got.iter().zip(filmed).all(|(&a, b)| a.abs_diff(b) <= 3),
            "corner ({x}, 0): {got:?} against {filmed:?}"
        );
    }
    // The USD stage looks through the plate's camera and stands the plate behind the water.
    let o = vsph(&dir, &["export", "run.mcap", "--usd", "shot.usda"]);
    assert!(
        o.status.success() && common::stdout(&o).contains("the backplate with the plate's"),
        "{}",
        common::stdout(&o)
    );
    let backplate = image::open(dir.join("shot-video/plate_000000.png")).unwrap().to_rgb8();
    assert_eq!(backplate, film(0), "the backplate's first frame is the plate as filmed");
    let text = std::fs::read_to_string(dir.join("shot.usda")).unwrap();
    assert!(text.contains("def Mesh \"Backplate\"") && text.contains("0: @./shot-video/plate_000000.png@"));
    let pxr = common::runs("python3", &["-c", "import pxr"]);
    if pxr {
        let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/check_usd.py");
        // The plate's camera aims at the rectified rectangle's middle.
        let (w, h) = plate.rectified;
        let (x, y) = ((f64::from(w) / 2.0 - 0.5).to_string(), (f64::from(h) / 2.0 - 0.5).to_string());
        let args = ["shot.usda", "--frames", "3", "--metres-per-unit", "0.01", "--fov", "50", "--look-at", &x, &y, "0"];
        let check = std::process::Command::new("python3")
            .arg(&script)
            .args(args)
            .args(["--textured", "--backplate"])
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(check.status.success(), "{}{}", common::stdout(&check), common::stderr(&check));
        // The golden run, straight down, has no plate: the check refuses it a backplate.
        let golden = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/pipeline-48x40.mcap");
        assert!(vsph(&dir, &["export", golden.to_str().unwrap(), "--usd", "flat.usda"]).status.success());
        let flat =
            ["flat.usda", "--frames", "4", "--metres-per-unit", "0.01", "--fov", "45", "--look-at", "24", "20", "0"];
        let check = std::process::Command::new("python3")
            .arg(&script)
            .args(flat)
            .arg("--backplate")
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            !check.status.success() && common::stdout(&check).contains("no /World/Backplate"),
            "{}",
            common::stdout(&check)
        );
    } else {
        eprintln!(
            "skipped: Pixar's USD (`pip install usd-core`) is not installed; the plate's stage was not opened by it"
        );
    }
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/blender/check_import.py");
    match common::blender_with_usd(&script) {
        Some(mut blender) => {
            let check = blender.args(["shot.usda", "3", "--backplate"]).current_dir(&dir).output().unwrap();
            let said = common::stdout(&check);
            assert!(
                check.status.success() && said.contains("check_import: Blender"),
                "{said}{}",
                common::stderr(&check)
            );
        }
        None => eprintln!("skipped: no Blender built with USD (`pip install bpy`); the plate's stage was not imported"),
    }
    // A horizon at or under the frame's middle is refused by name, before anything is written.
    let low = scene.replace("tilt_deg = 35.0\nfov", "horizon_row = 30.0\nfov");
    std::fs::write(dir.join("low.toml"), low).unwrap();
    let o = vsph(&dir, &["record", "--input", "clip", "--scene", "low.toml", "--out", "low.mcap"]);
    assert!(!o.status.success() && common::stderr(&o).contains("video.camera.horizon_row"), "{}", common::stderr(&o));
    assert!(!dir.join("low.mcap").exists());
}

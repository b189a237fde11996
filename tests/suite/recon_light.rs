//! The light estimated from the frames (`sfs.light = "estimate"`, src/recon/light.rs) on
//! synthetic clips with known lights: slants 10–70°, tilts all round, waves running in all
//! directions; the error in degrees, and the global SFS's height correlation with the truth
//! under the estimate against under the true light. Run with `--nocapture` for the table.

use vsph::recon::light::estimate;
use vsph::recon::remap::pearson;
use vsph::recon::sfs::{Method, SfsParams, height_field};
use vsph::scene::Scene;
use vsph::shading::LightGradient;
use vsph::synth::waves::{WaveField, WaveMix};
use vsph::synth::{DEFAULT_GRAVITY_PX, Preset, SynthSpec};

const SIZE: (u32, u32) = (112, 96);
const FRAMES: u32 = 4;

/// A clip of gentle waves in all directions (48 of 0.15–0.3 px over 30–90 px: slopes of about
/// 0.1 RMS) under (slant, tilt) [degrees].
fn clip(seed: u64, slant: f64, tilt: f64) -> SynthSpec {
    let mix = WaveMix {
        count: 48,
        amplitude: (0.15, 0.3),
        wavelength: (30.0, 90.0),
        direction: 0.0,
        spread: std::f64::consts::PI,
    };
    let mut spec = SynthSpec::preset(Preset::Waves);
    (spec.width, spec.height, spec.frames) = (SIZE.0, SIZE.1, FRAMES);
    spec.light = LightGradient::from_angles(slant.to_radians(), tilt.to_radians());
    spec.waves = WaveField::seeded(seed, &mix, 60.0, DEFAULT_GRAVITY_PX);
    spec
}

/// The default scene's SFS settings (the estimate replaces their light).
fn sfs_settings() -> SfsParams {
    vsph::stages::recon::sfs_params(&crate::common::lit_default_sfs()).expect("a light is given")
}

/// Angle a − b wrapped into (−180, 180].
fn wrapped(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

/// The global SFS's Pearson r with the truth on frame 0 under `light`.
fn height_r(spec: &SynthSpec, light: LightGradient) -> f64 {
    let mut p: SfsParams =
        vsph::stages::recon::sfs_params(&crate::common::lit_default_sfs()).expect("a light is given");
    (p.method, p.light) = (Method::Global, light);
    let f = spec.render(0);
    let (h, _) = height_field(&f.image.luma(), None, SIZE.0 as usize, SIZE.1 as usize, &p);
    let h: Vec<f64> = h.iter().map(|&v| f64::from(v)).collect();
    let truth: Vec<f64> = f.height.planes[0].iter().map(|&v| f64::from(v)).collect();
    pearson(&h, &truth)
}

#[test]
fn slow_the_light_of_synthetic_waves_is_found_within_a_few_degrees_up_to_a_half_turn() {
    let (mut slant_errors, mut axis_errors, mut r_true, mut r_est, mut signs) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), 0);
    eprintln!("slant  tilt | slant^  ±    tilt^   ±   aniso | d slant  d axis | r(true) r(est)");
    for (k, slant) in [10.0, 30.0, 50.0, 70.0].into_iter().enumerate() {
        for (j, tilt) in (0..8).map(|j| 45.0 * f64::from(j)).enumerate() {
            let spec = clip(1 + (8 * k + j) as u64, slant, tilt);
            let frames: Vec<Vec<f32>> = (0..FRAMES).map(|f| spec.render(f).image.luma()).collect();
            let e = estimate(&frames, &[], SIZE.0 as usize, SIZE.1 as usize, &sfs_settings()).expect("shaded frames");
            let d_slant = e.slant_deg - slant;
            let d_tilt = wrapped(e.tilt_deg, tilt);
            // The axis error: the structure tensor's axis up to the half turn eq. 1 cannot tell
            // (the tilt itself may be a turn of it, by the global method's least objective,
            // which the heights' correlation judges).
            let d_tensor = wrapped(e.tensor_axis_deg, tilt);
            let d_axis = if d_tensor.abs() > 90.0 { wrapped(d_tensor, 180.0) } else { d_tensor };
            signs += usize::from(d_tilt.abs() <= 90.0);
            let (rt, re) = (height_r(&spec, spec.light), height_r(&spec, e.gradient()));
            eprintln!(
                "{slant:5.0} {tilt:5.0} | {:6.1} {:4.1} {:7.1} {:4.1} {:5.2} | {d_slant:6.1} {d_axis:7.1} | {rt:6.3} {re:6.3}",
                e.slant_deg, e.slant_sd_deg, e.tilt_deg, e.tilt_sd_deg, e.anisotropy
            );
            slant_errors.push(d_slant.abs());
            axis_errors.push(d_axis.abs());
            r_true.push(rt);
            r_est.push(re);
        }
    }
    let n = slant_errors.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let worst = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let abs_est: Vec<f64> = r_est.iter().map(|r| r.abs()).collect();
    eprintln!(
        "slant error mean {:.2}° worst {:.2}°; tilt axis error mean {:.2}° worst {:.2}°; half turn right {signs} of {n}; \
         r under the true light {:.3}, |r| under the estimate {:.3}",
        mean(&slant_errors),
        worst(&slant_errors),
        mean(&axis_errors),
        worst(&axis_errors),
        mean(&r_true),
        mean(&abs_est)
    );
    // Measured: slant error mean 0.37°, worst 1.35°; axis error mean 11.8°, worst 32.4° (the 48
    // waves' own anisotropy, which the tensor cannot tell from the light's); the half turn right
    // in 18 of 32 (Airy waves are symmetric); r 0.717 under the true light, |r| 0.649 under
    // the estimate (0.658 with the tensor's axis alone).
    assert!(mean(&slant_errors) < 1.0 && worst(&slant_errors) < 3.0, "slant errors {slant_errors:?}");
    assert!(mean(&axis_errors) < 15.0 && worst(&axis_errors) < 40.0, "tilt axis errors {axis_errors:?}");
    // Up to the sign the half turn leaves, the estimate recovers the heights nearly as the true light does.
    let (est, truth) = (mean(&abs_est), mean(&r_true));
    assert!(est > truth - 0.1, "|r| {est:.3} under the estimate, {truth:.3} under the truth");
}

/// Waves all running one way carry their own direction into the image whatever the tilt: the
/// estimate then says so through its anisotropy, far above the 3 of isotropic waves.
#[test]
fn one_wave_train_shows_in_the_anisotropy() {
    let mut spec = clip(5, 40.0, 60.0);
    spec.waves = WaveField::seeded(
        5,
        &WaveMix { count: 3, amplitude: (0.5, 1.0), wavelength: (40.0, 80.0), direction: 0.0, spread: 0.05 },
        60.0,
        DEFAULT_GRAVITY_PX,
    );
    let frames: Vec<Vec<f32>> = (0..FRAMES).map(|f| spec.render(f).image.luma()).collect();
    let e = estimate(&frames, &[], SIZE.0 as usize, SIZE.1 as usize, &sfs_settings()).unwrap();
    assert!(e.anisotropy > 20.0, "{e:?}");
    // The axis is the waves' (0°), not the light's (60°).
    assert!(wrapped(e.tilt_deg, 0.0).abs().min(wrapped(e.tilt_deg, 180.0).abs()) < 5.0, "{e:?}");
}

/// `vsph record` with `sfs.light = "estimate"`: the estimate is logged once on
/// `/recon/light/stats`, the recorded scene carries it in the light's place, and a replay of
/// the sfs stage (which takes the recorded light) reproduces the heights to the byte.
#[test]
fn a_recording_estimates_the_light_once_and_records_it_in_the_scene() {
    use vsph::log::reader::LogReader;
    use vsph::pipeline::{self, Input, Output, ReplayMode};
    use vsph::scene::{Light, LightName};

    let dir = crate::common::scratch("light-estimate");
    let spec = clip(3, 40.0, 30.0);
    let mut scene = Scene::default();
    scene.sfs.light = Light::Named(LightName::Estimate);
    let out = Output { path: dir.join("run.mcap"), ..Default::default() };
    pipeline::record(&Input::Synth(spec), &scene, Some(vsph::log::topics::StageId::Sfs), &out).unwrap();
    let log = LogReader::open(&out.path).unwrap();
    let recorded = Scene::from_toml_str(&log.run_info().unwrap().scene_toml).unwrap();
    let Light::Angles { slant_deg, tilt_deg } = recorded.sfs.light else { panic!("{:?}", recorded.sfs.light) };
    assert!((slant_deg - 40.0).abs() < 3.0, "slant {slant_deg}");
    let topic = vsph::log::topics::RECON_LIGHT;
    let light = log.read(topic, &vsph::log::topics::kind_of(topic).unwrap()).unwrap();
    assert_eq!(light.len(), 1);
    let stats = vsph::log::records::FrameStats::from_artifact(&light[0].1).expect("stats");
    assert_eq!(stats.get("tilt_deg"), Some(tilt_deg));
    assert!(stats.get("slant_sd_deg").is_some_and(|s| s > 0.0 && s < 2.0), "{stats:?}");
    let again = Output { path: dir.join("replay.mcap"), ..Default::default() };
    pipeline::replay(&out.path, ReplayMode::From(vsph::log::topics::StageId::Sfs), Some(&scene), &again).unwrap();
    let height = |path: &std::path::Path| {
        let log = LogReader::open(path).unwrap();
        log.read("/recon/height_raw", &vsph::log::topics::kind_of("/recon/height_raw").unwrap()).unwrap()
    };
    assert_eq!(height(&out.path), height(&again.path));
}

/// The estimate reads its frames ahead from the run's own source, so a stream read once (a FIFO)
/// loses none: every frame is recorded, the first eight after the estimate, and a frame that
/// cannot be read stops the run after the frames before it, as without the estimate.
#[test]
fn the_estimate_reads_a_stream_once_and_records_every_frame() {
    use std::io::Write;
    let dir = crate::common::scratch("light-stream");
    std::fs::write(dir.join("estimate.toml"), "[sfs]\nlight = \"estimate\"\n").unwrap();
    let fifo = dir.join("live.y4m");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_vsph"))
        .args(["record", "--input", "live.y4m", "--scene", "estimate.toml", "--until", "sfs", "--out", "live.mcap"])
        .current_dir(&dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (w, h) = (16usize, 16usize);
    // Shaded frames: a ramp along x whose slope changes from frame to frame.
    let frame = |k: usize| {
        let y: Vec<u8> = (0..w * h).map(|i| (100 + (i % w) * (2 + k % 3) + (i / w) % 5) as u8).collect();
        [b"FRAME\n".to_vec(), y, vec![128; 2 * w * h]].concat()
    };
    let mut pipe = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
    pipe.write_all(format!("YUV4MPEG2 W{w} H{h} F25:1 C444\n").as_bytes()).unwrap();
    for k in 0..11 {
        pipe.write_all(&frame(k)).unwrap();
    }
    drop(pipe);
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = vsph::log::reader::LogReader::open(&dir.join("live.mcap")).unwrap();
    assert_eq!(log.raw_messages(Some(&[vsph::log::topics::VIDEO_FRAME])).unwrap().len(), 11);
    assert!(log.has_topic(vsph::log::topics::RECON_LIGHT));
}

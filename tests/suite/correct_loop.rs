//! The coupling end to end (paper §5.3). `"replace"` (Algorithm 1): the simulation corrected
//! every frame against the video's volume particles follows the video's surface, and with a
//! floating box the deviation from the video gathers around the box. `"nudge"`: a floating box
//! rides as it would without correction, the water around it keeps its particles, the
//! simulation keeps its volume, and what ICP would still add is measured.

use crate::common;

use std::collections::BTreeMap;

use common::scratch;
use vsph::artifact::{Artifact, ParticleKind, ParticleSet};
use vsph::log::codec::ChannelKind;
use vsph::log::reader::LogReader;
use vsph::pipeline::{self, Input, Output};
use vsph::scene::{CorrectMode, Scene};

/// Records `frames` frames of a `w`×`h` cut of the eq. 1 waves under `scene`.
fn record(name: &str, scene: &Scene, w: u32, h: u32, frames: u32) -> LogReader {
    record_clip(name, scene, common::eq1_waves(), w, h, frames)
}

/// Records `frames` frames of a `w`×`h` cut of the synthetic clip `spec` under `scene`.
fn record_clip(name: &str, scene: &Scene, mut spec: vsph::synth::SynthSpec, w: u32, h: u32, frames: u32) -> LogReader {
    let dir = scratch(name);
    (spec.width, spec.height, spec.frames) = (w, h, frames);
    let out = Output { path: dir.join("run.mcap"), ..Default::default() };
    pipeline::record(&Input::Synth(spec), scene, None, &out).unwrap();
    LogReader::open(&out.path).unwrap()
}

fn particles(log: &LogReader, topic: &str) -> BTreeMap<u32, ParticleSet> {
    log.read(topic, &ChannelKind::Particles)
        .unwrap()
        .into_iter()
        .map(|(k, a)| match a {
            Artifact::Particles(p) => (k, p),
            _ => panic!("{topic}: particles expected"),
        })
        .collect()
}

/// The surface of a particle set: the highest fluid or splash particle over each 2R×2R column
/// cell (cells of the volume's column lattice, which starts at `origin`).
fn surface(p: &ParticleSet, origin: [f32; 2], spacing: f32) -> BTreeMap<(i32, i32), f32> {
    let mut top = BTreeMap::new();
    for i in 0..p.len() {
        if p.kind.as_ref().is_some_and(|k| k[i] == ParticleKind::Solid) {
            continue;
        }
        let x = p.position[i];
        let cell = (((x[0] - origin[0]) / spacing).round() as i32, ((x[1] - origin[1]) / spacing).round() as i32);
        let z = top.entry(cell).or_insert(f32::MIN);
        *z = z.max(x[2]);
    }
    top
}

/// Per video column: the simulated or corrected surface height minus the video's (columns
/// without fluid count as the bed's depth below the video).
fn deviation(p: &ParticleSet, video: &ParticleSet, spacing: f32) -> Vec<((i32, i32), f32)> {
    let origin = video.position.iter().fold([f32::MAX; 2], |o, x| [o[0].min(x[0]), o[1].min(x[1])]);
    let (s, v) = (surface(p, origin, spacing), surface(video, origin, spacing));
    let bed = video.position.iter().map(|x| x[2]).fold(f32::MAX, f32::min);
    v.iter().map(|(c, &zv)| (*c, s.get(c).copied().unwrap_or(bed) - zv)).collect()
}

fn rms(d: &[((i32, i32), f32)]) -> f32 {
    crate::common::rms(d.iter().map(|(_, e)| f64::from(*e))) as f32
}

#[test]
fn the_corrected_fluid_follows_the_video_surface() {
    let mut scene = common::eq1_scene();
    scene.correct.mode = CorrectMode::Replace;
    scene.solids.clear();
    let log = record("tracking", &scene, 72, 48, 25);
    let radius = scene.volume.radius as f32;
    let spacing = 2.0 * radius;
    let (video, sim, corrected) =
        (particles(&log, "/recon/volume"), particles(&log, "/sph/state"), particles(&log, "/correct/state"));
    assert_eq!(corrected.len(), 24, "every frame after the first is corrected");
    // The simulated state of frame k (corrected at k − 1, then one frame of substeps) against
    // the video at k; "still" is the video's own change from k − 1 (a prediction of no motion).
    eprintln!(
        "frame  still [px]  simulated [px]  corrected [px]  (RMS surface height error; 0.5 R = {:.2} px)",
        0.5 * radius
    );
    for (k, c) in &corrected {
        let still = rms(&deviation(&video[&(k - 1)], &video[k], spacing));
        let (before, after) = (rms(&deviation(&sim[k], &video[k], spacing)), rms(&deviation(c, &video[k], spacing)));
        eprintln!("{k:>5}  {still:>10.3}  {before:>14.3}  {after:>14.3}");
        assert!(after <= 0.5 * radius, "frame {k}: corrected surface RMS error {after} px");
        assert!(before <= 2.0 * radius, "frame {k}: the simulation drifts from the video by {before} px");
    }
    // Nearly every simulated particle finds its video partner (ICP did not slide the clouds).
    let kind = vsph::log::topics::kind_of("/correct/state/stats").unwrap();
    for (k, a) in log.read("/correct/state/stats", &kind).unwrap() {
        let stats = vsph::log::records::FrameStats::from_artifact(&a).expect("stats");
        let (matched, n) = (stats.get("matched").unwrap(), stats.get("particles").unwrap());
        assert!(matched >= 0.95 * n, "frame {k}: {matched} of {n} matched");
    }
}

#[test]
fn with_a_floating_box_the_deviation_gathers_around_the_box() {
    let mut scene = common::eq1_scene();
    scene.correct.mode = CorrectMode::Replace;
    let (w, h) = (96u32, 64u32);
    let solid = &mut scene.solids[0];
    solid.size = Some([12.0, 12.0, 9.0]);
    solid.position = [f64::from(w) / 2.0, f64::from(h) / 2.0, 0.0];
    let log = record("floating_box", &scene, w, h, 8);
    let spacing = 2.0 * scene.volume.radius as f32;
    let kernel = spacing * scene.sph.support_factor as f32;
    let (video, sim, corrected) =
        (particles(&log, "/recon/volume"), particles(&log, "/sph/state"), particles(&log, "/correct/state"));
    let pose = log.read("/sph/solid/box", &ChannelKind::Transform).unwrap();
    let reach = 6.0f32.hypot(6.0) + 2.0 * kernel;
    eprintln!(
        "share of the squared surface deviation within {reach:.1} px of the box (half diagonal + 2 kernel radii)"
    );
    for ((k, c), (_, t)) in corrected.iter().zip(pose.iter().skip(1)) {
        let Artifact::Transform(t) = t else { panic!("transform expected") };
        let origin = video[k].position.iter().fold([f32::MAX; 2], |o, x| [o[0].min(x[0]), o[1].min(x[1])]);
        let near = |c: &(i32, i32)| {
            let x = [origin[0] + c.0 as f32 * spacing, origin[1] + c.1 as f32 * spacing];
            (x[0] - t.translation[0] as f32).hypot(x[1] - t.translation[1] as f32) <= reach
        };
        let share = |d: &[((i32, i32), f32)]| {
            let total: f32 = d.iter().map(|(_, e)| e * e).sum();
            (d.iter().filter(|(c, _)| near(c)).map(|(_, e)| e * e).sum::<f32>() / total, total)
        };
        let d = deviation(c, &video[k], spacing);
        let columns = d.iter().filter(|(c, _)| near(c)).count() as f32 / d.len() as f32;
        let ((after, total), (before, _)) = (share(&d), share(&deviation(&sim[k], &video[k], spacing)));
        eprintln!(
            "frame {k}: corrected {:.0} %, simulated {:.0} %, on {:.0} % of the columns; box centre at z = {:.1} px",
            100.0 * after,
            100.0 * before,
            100.0 * columns,
            t.translation[2]
        );
        assert!(total > 0.0, "the box must displace water");
        assert!(after > 0.5, "frame {k}: only {after} of the deviation near the box");
    }
}

/// Per-frame statistics `name` of the stats channel `topic`.
/// The eq. 1 waves' scene with a 15×15×9 px box of half the water's density on a 96×64 cut.
fn box_scene(mode: Option<CorrectMode>) -> Scene {
    let mut scene = common::eq1_scene();
    let solid = &mut scene.solids[0];
    solid.size = Some([15.0, 15.0, 9.0]);
    solid.position = [48.0, 32.0, 0.0];
    match mode {
        Some(m) => scene.correct.mode = m,
        None => scene.correct.enabled = false,
    }
    scene
}

#[test]
fn slow_a_nudged_box_rides_as_it_would_uncorrected_and_keeps_its_water() {
    let frames = 20;
    let free = record("box_free", &box_scene(None), 96, 64, frames);
    let nudged = record("box_nudged", &box_scene(Some(CorrectMode::Nudge)), 96, 64, frames);
    let topic = "/sph/solid/box/stats";
    let (z_free, z) = (common::stat(&free, topic, "z_px"), common::stat(&nudged, topic, "z_px"));
    let (force, near) =
        (common::stat(&nudged, topic, "fluid_fz_over_weight"), common::stat(&nudged, topic, "water_nearby"));
    let near_free = common::stat(&free, topic, "water_nearby");
    let (sub, prediction) = (common::stat(&nudged, topic, "submerged_fraction"), "/correct/prediction/stats");
    let (ratio, particles) =
        (common::stat(&nudged, prediction, "volume_ratio"), common::stat(&nudged, prediction, "fluid_particles"));
    eprintln!("frame  z free  z nudged  submerged  fluid force/weight  water within 4h (free)  V_sim/V_video");
    let mut deviation = Vec::new();
    for k in 1..frames {
        let d = z[&k] - z_free[&k];
        deviation.push(d.abs());
        eprintln!(
            "{k:>5} {:>7.2} {:>9.2} {:>10.3} {:>19.3} {:>15} ({:>5}) {:>14.4}",
            z_free[&k], z[&k], sub[&k], force[&k], near[&k], near_free[&k], ratio[&k]
        );
        assert!(d.abs() <= 3.0, "frame {k}: the nudged box is {d} px from its uncorrected path");
        assert!((ratio[&k] - 1.0).abs() <= 0.01, "frame {k}: V_sim / V_video = {}", ratio[&k]);
        assert_eq!(particles[&k], particles[&1], "frame {k}: the particle count changed");
    }
    let mean = deviation.iter().sum::<f64>() / deviation.len() as f64;
    let mean_force = (2..frames).map(|k| force[&k]).sum::<f64>() / f64::from(frames - 2);
    // The water within 4h changes as the box heaves; against the uncorrected run it must not drain.
    let kept = (1..frames).map(|k| near[&k] / near_free[&k] - 1.0).fold(0.0f64, |m, d| m.max(d.abs()));
    eprintln!(
        "mean |Δz| {mean:.3} px; mean fluid force / weight (frames 2–{}) {mean_force:.3}; water within 4h within {:.2} % of the uncorrected run's",
        frames - 1,
        100.0 * kept
    );
    assert!(mean <= 1.0, "mean deviation {mean} px");
    assert!((mean_force - 1.0).abs() <= 0.1, "mean fluid force / weight {mean_force}");
    assert!(kept <= 0.02, "the water within 4h changed by {kept}");
}

/// Waves without solids under the nudge: the simulation keeps its particles and its volume,
/// throws no spray, and its one-frame prediction of the video is printed beside no motion's.
#[test]
fn nudged_waves_keep_their_volume_and_throw_no_spray() {
    let mut scene = common::eq1_scene();
    scene.solids.clear();
    let frames = 25;
    let log = record("waves_nudged", &scene, 72, 48, frames);
    let topic = "/correct/prediction/stats";
    let (rms, mean) = (common::stat(&log, topic, "prediction_rms_px"), common::stat(&log, topic, "prediction_mean_px"));
    let (still, ratio) = (common::stat(&log, topic, "still_rms_px"), common::stat(&log, topic, "volume_ratio"));
    let (spray, count) = (common::stat(&log, topic, "spray"), common::stat(&log, topic, "fluid_particles"));
    eprintln!("frame  prediction RMS [px]  signed mean [px]  no motion RMS [px]  V_sim/V_video  spray");
    for k in 1..frames {
        eprintln!(
            "{k:>5} {:>20.3} {:>17.3} {:>19.3} {:>14.4} {:>6}",
            rms[&k], mean[&k], still[&k], ratio[&k], spray[&k]
        );
        assert!((ratio[&k] - 1.0).abs() <= 0.01, "frame {k}: V_sim / V_video = {}", ratio[&k]);
        assert!(spray[&k] <= 0.001 * count[&k], "frame {k}: {} spray particles", spray[&k]);
        assert_eq!(count[&k], count[&1], "frame {k}: the particle count changed");
    }
    // What ICP would still add: the rigid drift between the video's volume and the nudged
    // state (the "replace" mode's ICP, the scene's settings).
    let (video, sim) = (particles(&log, "/recon/volume"), particles(&log, "/sph/state"));
    let c = &scene.correct;
    let params = vsph::correct::icp::IcpParams {
        max_iterations: c.icp_max_iterations,
        tolerance: c.icp_tolerance,
        max_correspondence: c.max_correspondence,
        trim_fraction: c.trim_fraction,
    };
    for k in [8, 16, 24] {
        let target = &sim[&k].position;
        let normals = vsph::correct::icp::normals(target, c.normal_neighbours as usize).unwrap();
        let (m, _) = vsph::correct::icp::align(&video[&k].position, target, &normals, &params).unwrap();
        let (t, angle) = (m.translation.vector, m.rotation.angle());
        eprintln!("frame {k}: ICP would move the video by {:.3} px and {:.5} rad", t.norm(), angle);
        // A rigid drift of a pixel or a degree is what ICP could still remove; ICP between the
        // clouds measured 0.16–0.65 px and 0.004–0.011 rad (the video's dithered top is rough).
        assert!(t.norm() <= 1.0 && angle <= 0.02, "frame {k}: a rigid drift of {} px, {angle} rad", t.norm());
    }
}

/// The simulated frame k (after the substeps from the state at k − 1) against the video's k, in
/// both modes, on 24 frames of the eq. 1 waves without solids (176×144): below the prediction
/// of no motion (video k − 1) on every frame and at most 0.8 × it on at least 90 % of them; the
/// signed mean within ±0.1 px (the nudge's: 0.020 px at most, measured; 0.111 px while the
/// volume's blocks dropped the image's last 2 columns, `recon::volume::column_tops`).
/// `"replace"` hands the video's own volume on, which reads its height field's level to
/// 0.11 px at the default level smoothing (0.38 px at knots one column apart).
#[test]
fn slow_both_modes_predict_the_video_better_than_no_motion() {
    let mut scene = common::eq1_scene();
    scene.solids.clear();
    let frames = 24;
    for mode in [CorrectMode::Nudge, CorrectMode::Replace] {
        scene.correct.mode = mode;
        let log = record(&format!("predict_{mode:?}"), &scene, 176, 144, frames);
        let topic = "/correct/prediction/stats";
        let (rms, mean) =
            (common::stat(&log, topic, "prediction_rms_px"), common::stat(&log, topic, "prediction_mean_px"));
        let (still, handoff) = (common::stat(&log, topic, "still_rms_px"), common::stat(&log, topic, "handoff_rms_px"));
        let (gain, correlation) =
            (common::stat(&log, topic, "change_gain"), common::stat(&log, topic, "change_correlation"));
        eprintln!(
            "{mode:?}: frame  prediction RMS  signed mean  no motion RMS  ratio  hand-off RMS  change gain  correlation [px]"
        );
        let mut within = 0;
        for k in 2..frames {
            let ratio = rms[&k] / still[&k];
            eprintln!(
                "{k:>5} {:>15.3} {:>12.3} {:>14.3} {ratio:>6.2} {:>13.3} {:>12.3} {:>12.3}",
                rms[&k], mean[&k], still[&k], handoff[&k], gain[&k], correlation[&k]
            );
            assert!(ratio < 1.0, "{mode:?} frame {k}: prediction {} px, no motion {} px", rms[&k], still[&k]);
            within += usize::from(ratio <= 0.8);
            assert!(mean[&k].abs() <= 0.1, "{mode:?} frame {k}: signed mean {} px", mean[&k]);
            if mode == CorrectMode::Replace {
                assert!(handoff[&k] <= 0.15, "frame {k}: the corrected state reads {} px off the video", handoff[&k]);
            }
        }
        let share = within as f64 / f64::from(frames - 2);
        eprintln!("{mode:?}: at most 0.8 × no motion on {within} of {} frames", frames - 2);
        assert!(share >= 0.9, "{mode:?}: at most 0.8 × no motion on only {:.0} % of the frames", 100.0 * share);
    }
}

/// A sphere of 0.7·ρ₀ in a still-water clip (a uniformly shaded plane: flat water) under the
/// default scene with the clip's light: after settling (frames 5–19) it floats with 0.7 of its
/// volume below the water around it, within 0.05 on average (0.700 measured). Its height and the
/// water's largest speed are printed: the centre between −1.02 and −0.73 px over frames 5–19,
/// the largest speed 3.2–12.7 px/s after frame 9, from the waves its drop (centre on the
/// surface) makes in the small tank and from single particles of the top layer (README, known
/// limitations).
#[test]
fn a_sphere_in_still_water_floats_by_its_density() {
    let spec = vsph::synth::SynthSpec::preset(vsph::synth::Preset::Plane);
    let mut scene = Scene::default();
    scene.sfs.light = vsph::synth::scene_light(&spec);
    scene.solids = Scene::from_toml_str(
        "[[solid]]\nname = \"ball\"\nshape = \"sphere\"\nradius = 7.5\nrelative_density = 0.7\nposition = [32.0, 32.0, 0.0]\n",
    )
    .unwrap()
    .solids;
    let frames = 20;
    let log = record_clip("still_sphere", &scene, spec, 64, 64, frames);
    let topic = "/sph/solid/ball/stats";
    let (z, sub) = (common::stat(&log, topic, "z_px"), common::stat(&log, topic, "submerged_fraction"));
    let speed = common::stat(&log, "/sph/state/stats", "max_speed");
    for k in 0..frames {
        eprintln!(
            "frame {k:>2}: centre z {:+.2} px, submerged {:.3}, water's largest speed {:.1} px/s",
            z[&k], sub[&k], speed[&k]
        );
    }
    let settled = (5..frames).map(|k| sub[&k]).sum::<f64>() / f64::from(frames - 5);
    eprintln!("mean submerged fraction over frames 5–{}: {settled:.3}", frames - 1);
    assert!((settled - 0.7).abs() <= 0.05, "mean submerged fraction {settled}");
}

/// The default scene (with the clip's light and the paper's Tsai–Shah) on 160×128 waves with a 30×30×18 px box of
/// half the water's density, nudged: the water the box's clearance took is laid back beside it
/// (`sim::placement`), so the level away from the box stays on the video's. Measured: the signed
/// mean within −0.080 to +0.038 px over these 14 frames (−0.087 to +0.038 over 30) and
/// V_sim/V_video 0.9990–0.9992; with the clearance lost, the mean fell to −0.35 px by frame 10
/// and V_sim/V_video was 0.9956.
#[test]
fn slow_a_box_under_the_default_scene_leaves_the_video_level_away_from_it() {
    let spec = vsph::synth::SynthSpec::preset(vsph::synth::Preset::Waves);
    let mut scene = Scene::default();
    scene.sfs.light = vsph::synth::scene_light(&spec);
    scene.solids = common::eq1_scene().solids;
    scene.solids[0].position = [80.0, 64.0, 0.0];
    // The clearance on near-flat water: the paper's Tsai–Shah heights (r ≈ 0.1 with these waves).
    // On the default global method's heights of the same waves (1–3 px, r ≈ 0.99) the level
    // away from the box drifted to −0.50 px by frame 11 and V_sim/V_video to 0.9965 (measured
    // 2026-12-20): the nudge does not hold the volume on waves that tall.
    scene.sfs.method = vsph::scene::SfsMethod::TsaiShah;
    let frames = 14;
    let log = record_clip("default_box", &scene, spec, 160, 128, frames);
    let start = "/sph/state/stats";
    let (cleared, displaced) =
        (common::stat(&log, start, "solids_cleared")[&0], common::stat(&log, start, "solids_displaced")[&0]);
    let restored = common::stat(&log, start, "clearance_restored")[&0];
    eprintln!("the box cleared {cleared} particles, displaced {displaced}; {restored} laid back beside it");
    assert!(
        restored > 0.0 && restored == cleared - displaced,
        "{cleared} cleared, {displaced} displaced, {restored} laid back"
    );
    let topic = "/correct/prediction/stats";
    let (mean, ratio) = (common::stat(&log, topic, "prediction_mean_px"), common::stat(&log, topic, "volume_ratio"));
    for k in 1..frames {
        eprintln!("frame {k:>2}: signed mean {:+.3} px, V_sim/V_video {:.4}", mean[&k], ratio[&k]);
    }
    for k in 1..frames {
        assert!(mean[&k].abs() <= 0.15, "frame {k}: the level away from the box is {} px off the video's", mean[&k]);
        assert!((ratio[&k] - 1.0).abs() <= 0.002, "frame {k}: V_sim / V_video = {}", ratio[&k]);
    }
}

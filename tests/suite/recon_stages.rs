//! Cleaning, velocity and volume against ground truth (paper §4.2–4.4), and the stages at the
//! extremes of input.

use crate::common;

use common::{centred_rms_difference as rms, run_stage, scratch, vsph};
use vsph::artifact::{Artifact, Field};
use vsph::recon::clean::{self, Search, mean_knn_distances, outliers};
use vsph::recon::stencil::Grid2;
use vsph::recon::velocity::{SolverSettings, solve};
use vsph::recon::volume::{self, column_count};
use vsph::scene::Scene;
use vsph::stages::recon::{CleanStage, VolumeStage};
use vsph::stages::{Outbox, Stage, StageError};
use vsph::synth::{Preset, Rng, SynthSpec};

#[test]
fn outlier_removal_finds_planted_spikes() {
    let truth = SynthSpec::preset(Preset::Waves).render(0).height.planes.remove(0);
    let (w, h) = (176usize, 144usize);
    let sigma = (truth.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>() / truth.len() as f64).sqrt();
    let mut rng = Rng::new(11);
    let mut raw = truth.clone();
    let mut planted = vec![false; raw.len()];
    let mut n = 0;
    while n < raw.len() / 100 {
        let i = (rng.next_u64() % raw.len() as u64) as usize;
        if !planted[i] {
            planted[i] = true;
            raw[i] += (if rng.unit() < 0.5 { 10.0 } else { -10.0 } * sigma) as f32;
            n += 1;
        }
    }
    let p = vsph::stages::recon::clean_params(&Scene::default().clean);
    let grid = outliers(&mean_knn_distances(&raw, w, h, 30, Search::Grid), p.eps_d).0;
    let tree = outliers(&mean_knn_distances(&raw, w, h, 30, Search::Kdtree), p.eps_d).0;
    assert_eq!(grid, tree, "grid search and k-d tree disagree");
    let tp = grid.iter().zip(&planted).filter(|(a, b)| **a && **b).count() as f64;
    let (precision, recall) = (tp / grid.iter().filter(|&&a| a).count() as f64, tp / n as f64);
    eprintln!("spikes: precision {precision:.3}, recall {recall:.3}");
    assert!(precision >= 0.95 && recall >= 0.95, "precision {precision}, recall {recall}");
    let (cleaned, _, _) = clean::clean(&raw, w, h, &p);
    let (before, after) = (rms(&raw, &truth), rms(&cleaned, &truth));
    eprintln!("RMS height error: raw {before:.3} px, cleaned {after:.3} px");
    assert!(after < before / 5.0);
}

fn pattern(x: f64, y: f64) -> f64 {
    2.0 * (x / 9.0).sin() * (y / 13.0).cos() + 1.2 * ((x + 2.0 * y) / 17.0).sin()
}

/// Depth 60 + pattern translating at (cx, cy): eq. 4 holds exactly with u = (cx, cy).
fn translating(w: usize, h: usize, cx: f64, cy: f64) -> (Vec<f64>, Vec<f64>) {
    let e = 1e-4;
    let mut depth = vec![0.0; w * h];
    let mut ht = vec![0.0; w * h];
    for r in 0..h {
        for c in 0..w {
            let (x, y) = (c as f64, r as f64);
            depth[r * w + c] = 60.0 + pattern(x, y);
            let px = (pattern(x + e, y) - pattern(x - e, y)) / (2.0 * e);
            let py = (pattern(x, y + e) - pattern(x, y - e)) / (2.0 * e);
            ht[r * w + c] = -(cx * px + cy * py);
        }
    }
    (depth, ht)
}

#[test]
fn velocity_recovers_an_exact_shallow_water_flow() {
    let (w, h, cx, cy) = (96, 72, 12.0, -7.0);
    let (depth, ht) = translating(w, h, cx, cy);
    let mut last = f64::INFINITY;
    for iterations in [2, 10, 50, 300] {
        let s =
            SolverSettings { alpha: 1.0, magnitude: 0.0, tolerance: 1e-6, max_iterations: iterations, coarsening: 0 };
        let f = solve(&depth, &ht, Grid2::new(w, h), &s);
        let (mut err, mut norm) = (0.0, 0.0);
        for r in 4..h - 4 {
            for c in 4..w - 4 {
                let i = r * w + c;
                err += (f.u[i] - cx).powi(2) + (f.v[i] - cy).powi(2);
                norm += cx * cx + cy * cy;
            }
        }
        let rel = (err / norm).sqrt();
        eprintln!(
            "{iterations:>4} CG iterations: eq. 4 residual RMS {:.5} px/s, relative L2 error {rel:.4}",
            f.residual_rms
        );
        assert!(f.residual_rms < last, "the residual must fall with iterations");
        last = f.residual_rms;
        if iterations == 300 {
            assert!(rel <= 0.2, "relative error {rel}");
        }
    }
}

#[test]
fn velocity_is_finite_and_converges_at_extreme_alpha() {
    let (w, h) = (48, 40);
    let (depth, ht) = translating(w, h, 5.0, 3.0);
    for alpha in [1e-6, 1e6] {
        let s = SolverSettings { alpha, magnitude: 0.0, tolerance: 1e-4, max_iterations: 2000, coarsening: 0 };
        let f = solve(&depth, &ht, Grid2::new(w, h), &s);
        eprintln!("alpha {alpha:e}: {:?}, residual RMS {:.4}", f.report, f.residual_rms);
        assert!(f.u.iter().chain(&f.v).chain(&f.w).all(|x| x.is_finite()));
        assert!(f.report.converged, "alpha {alpha}: {:?}", f.report);
    }
}

#[test]
fn volume_of_a_flat_surface_matches_the_closed_form() {
    for smoothing in [0.0, 6.0] {
        let mut scene = Scene::default();
        scene.volume.layers = vsph::scene::Layers::Lattice;
        scene.volume.smoothing_radius = smoothing;
        check_flat_volume(&scene);
    }
}

fn check_flat_volume(scene: &Scene) {
    let (w, h) = (30u32, 21u32);
    let (r, bed_depth) = (scene.volume.radius, scene.volume.bed_depth);
    let mut stage = VolumeStage::new(scene);
    let height = Field { width: w, height: h, names: vec!["h".into()], planes: vec![vec![4.0; (w * h) as usize]] };
    let mut vel = Field::zeros(w, h, &["u", "v", "w", "ax", "ay", "az"]);
    vel.planes[0].fill(10.0);
    vel.planes[1].fill(-4.0);
    vel.planes[3].fill(2.0);
    let (height, vel) = (Artifact::Field(height), Artifact::Field(vel));
    let out = run_stage(&mut stage, &[("/recon/height", 0, &height), ("/recon/velocity", 0, &vel)]).unwrap();
    let Artifact::Particles(p) = &out[0].2 else { panic!("particles expected") };
    let per_column = column_count(bed_depth, r);
    assert_eq!(per_column, 21);
    assert_eq!(p.len(), 10 * 7 * per_column, "closed-form count");
    let bed = 4.0 - bed_depth;
    for col in p.position.chunks(per_column).zip(p.velocity.chunks(per_column)) {
        let (pos, v) = col;
        assert!((f64::from(pos[per_column - 1][2]) - 4.0).abs() < 1e-4, "top on the surface");
        for k in 1..per_column - 1 {
            assert!((f64::from(pos[k][2] - pos[k - 1][2]) - 2.0 * r).abs() < 1e-4, "spacing 2R");
        }
        assert!(pos.iter().all(|q| f64::from(q[2]) >= bed - 1e-4), "none below the bed");
        assert!((f64::from(pos[0][2]) - bed).abs() < 1e-4);
        assert_eq!(v[0], [0.0, 0.0, 0.0], "at rest on the bed");
        // World axes: v_y = −v; the top moves with the surface (less what smoothing with the
        // layers below takes), and speed falls toward the bed.
        let top = v[per_column - 1];
        if scene.volume.smoothing_radius == 0.0 {
            assert!((top[0] - 10.0).abs() < 1e-5 && (top[1] - 4.0).abs() < 1e-5, "{top:?}");
        } else {
            assert!(top[0] > 9.0 && top[0] <= 10.0 && (top[1] / top[0] - 0.4).abs() < 1e-5, "{top:?}");
        }
        assert!(v.windows(2).all(|p| p[0][0] <= p[1][0] + 1e-6), "speed rises from the bed up");
    }
    // Horizontal spacing 2R between neighbouring columns.
    assert!((p.position[per_column][0] - p.position[0][0] - 3.0).abs() < 1e-6);
    assert_eq!(volume::kernel(0.0, 6.0), 1.0);
    assert_eq!(volume::kernel(6.0, 6.0), 0.0);
}

#[test]
fn a_field_with_nan_is_refused_by_name() {
    let mut f = Field::zeros(5, 4, &["h"]);
    f.planes[0][7] = f32::NAN;
    let mut stage = CleanStage::new(&Scene::default());
    let e = stage.on_message("/recon/height_raw", 3, &Artifact::Field(f.clone()), &mut Outbox::default()).unwrap_err();
    assert_eq!(e.to_string(), "/recon/height_raw frame 3: NaN in field `h` at row 1, column 2");
    assert!(
        matches!(&e, StageError::NotFinite { topic, frame: 3, plane, row: 1, column: 2 } if topic == "/recon/height_raw" && plane == "h"),
        "{e:?}"
    );
    // A plane it needs, missing; an artifact of another kind: both by the topic.
    let other = Field::zeros(5, 4, &["u"]);
    let e = stage.on_message("/recon/height_raw", 4, &Artifact::Field(other), &mut Outbox::default()).unwrap_err();
    assert!(
        matches!(&e, StageError::MissingPlane { plane, available, .. } if plane == "h" && available == "u"),
        "{e:?}"
    );
    let e = stage.on_message("/recon/height_raw", 5, &Artifact::Json(serde_json::json!({})), &mut Outbox::default());
    assert_eq!(e.unwrap_err().to_string(), "/recon/height_raw does not carry a field");
}

#[test]
fn tiny_and_flat_clips_run_through_every_stage() {
    let dir = scratch("tiny_clips");
    for (name, w, h, grey) in [("black1", 1, 1, 0u8), ("white2", 2, 2, 255), ("grey5", 5, 4, 128), ("black9", 9, 7, 0)]
    {
        let clip = dir.join(name);
        std::fs::create_dir(&clip).unwrap();
        for k in 0..3 {
            image::RgbImage::from_pixel(w, h, image::Rgb([grey; 3])).save(clip.join(format!("{k}.png"))).unwrap();
        }
        for method in ["tsai-shah", "global"] {
            let scene = dir.join(format!("{method}.toml"));
            std::fs::write(
                &scene,
                format!("[sfs]\nmethod = \"{method}\"\nlight = {{ slant_deg = 89.0, tilt_deg = 10.0 }}\n"),
            )
            .unwrap();
            let out = format!("{name}-{method}.mcap");
            let o = vsph(&dir, &["record", "--input", name, "--scene", scene.to_str().unwrap(), "--out", &out]);
            assert!(o.status.success(), "{name} {method}: {}", common::stderr(&o));
            // Every message decodes, and the codecs refuse NaN, so every value is a number.
            let i = vsph::log::inspect::inspect(&dir.join(&out)).unwrap();
            assert!(i.channels.iter().any(|c| c.info.topic == "/recon/volume" && c.info.message_count == 3));
        }
    }
}

/// On travelling waves (true heights, so that only eq. 7 is judged), the paper's eq. 7 returns
/// the pattern's phase velocity as a mean flow far above the water's own depth-averaged flow;
/// the magnitude term recovers the water's flow pattern.
#[test]
fn velocity_of_travelling_waves_with_and_without_the_magnitude_term() {
    let spec = SynthSpec::preset(Preset::Waves);
    let (w, h) = (spec.width as usize, spec.height as usize);
    let (a, b) = (spec.render(3), spec.render(4));
    let (ha, hb) = (&a.height.planes[0], &b.height.planes[0]);
    let bed = vsph::recon::velocity::bed_level(ha, 60.0);
    let depth: Vec<f64> = ha.iter().zip(hb).map(|(&x, &y)| (f64::from(x) + f64::from(y)) / 2.0 - bed).collect();
    let ht: Vec<f64> = ha.iter().zip(hb).map(|(&x, &y)| (f64::from(y) - f64::from(x)) * spec.fps).collect();
    let truth = a.velocity.unwrap();
    let (um, vm) = (truth.plane("um").unwrap(), truth.plane("vm").unwrap());
    let rms = |u: &[f64], v: &[f64]| (u.iter().zip(v).map(|(a, b)| a * a + b * b).sum::<f64>() / u.len() as f64).sqrt();
    let truth_rms = rms(
        &um.iter().map(|&x| f64::from(x)).collect::<Vec<_>>(),
        &vm.iter().map(|&x| f64::from(x)).collect::<Vec<_>>(),
    );
    let mut results = Vec::new();
    for (magnitude, coarsening) in [(0.0, 0), (0.01, 0), (0.01, 1), (0.01, 2), (0.01, 3), (0.01, 4)] {
        let s = SolverSettings { alpha: 1.0, magnitude, tolerance: 1e-4, max_iterations: 300, coarsening };
        let f = solve(&depth, &ht, Grid2::new(w, h), &s);
        let mean = f.u.iter().sum::<f64>() / f.u.len() as f64;
        let centred: Vec<f64> = f.u.iter().map(|x| x - mean).collect();
        let corr = vsph::recon::remap::pearson(&centred, &um.iter().map(|&x| f64::from(x)).collect::<Vec<_>>());
        eprintln!(
            "magnitude weight {magnitude}, coarsening {coarsening}: mean u {mean:.1} px/s, rms {:.1} px/s (water's depth-averaged rms {truth_rms:.1}), corr(u, ū) {corr:.3}",
            rms(&f.u, &f.v)
        );
        results.push((mean.abs(), corr));
    }
    assert!(results[0].0 > 5.0 * truth_rms, "eq. 7 alone: the phase velocity dominates");
    for (i, r) in results.iter().enumerate().skip(1) {
        assert!(r.0 < truth_rms && r.1 >= 0.85, "with the magnitude term (case {i}): {r:?}");
    }
}

/// The flow is taken at the frame's time: the velocity stage solves eq. 7
/// between frames k and k + 1, which is the flow at k + ½; frame k's volume gets the mean of
/// the flows at k − ½ and k + ½. On travelling waves (true heights) the emitted flow of frames
/// 1–4 is compared with the water's depth-averaged flow at the frames' own times: correlation
/// 0.924–0.930 along x and 0.798–0.830 along y (the flow of k + ½, emitted before: 0.900–0.914
/// and 0.801–0.836; the waves travel within 30° of x). Asserted: at least 0.92 along x, 0.78
/// along y.
#[test]
fn the_flow_is_taken_at_the_frames_time() {
    use vsph::stages::recon::VelocityStage;
    let spec = SynthSpec::preset(Preset::Waves);
    let rendered: Vec<_> = (0..6).map(|k| spec.render(k)).collect();
    // On the image grid, where the figures above were measured; the default 8× coarser solve
    // gives 0.919–0.926 along x and 0.797–0.831 along y (measured).
    let mut scene = Scene::default();
    scene.velocity.coarsening = 0;
    let mut stage = VelocityStage::new(&scene);
    let heights: Vec<Artifact> = rendered
        .iter()
        .map(|f| {
            Artifact::Field(Field {
                width: spec.width,
                height: spec.height,
                names: vec!["h".into()],
                planes: vec![f.height.planes[0].clone()],
            })
        })
        .collect();
    let inputs: Vec<_> = heights.iter().enumerate().map(|(k, h)| ("/recon/height", k as u32, h)).collect();
    let flows: std::collections::BTreeMap<u32, Field> = run_stage(&mut stage, &inputs)
        .unwrap()
        .into_iter()
        .filter(|(topic, _, _)| topic == "/recon/velocity")
        .map(|(_, k, a)| match a {
            Artifact::Field(f) => (k, f),
            _ => panic!("a field expected"),
        })
        .collect();
    let corr = |u: &[f32], truth: &[f32]| {
        let (u, t): (Vec<f64>, Vec<f64>) = u.iter().zip(truth).map(|(&a, &b)| (f64::from(a), f64::from(b))).unzip();
        vsph::recon::remap::pearson(&u, &t)
    };
    for k in 1..5u32 {
        let truth = rendered[k as usize].velocity.as_ref().unwrap();
        let (um, vm) = (truth.plane("um").unwrap(), truth.plane("vm").unwrap());
        let f = &flows[&k];
        let (cu, cv) = (corr(&f.planes[0], um), corr(&f.planes[1], vm));
        eprintln!("frame {k}: corr(u, ū) {cu:.3}, corr(v, v̄) {cv:.3}");
        assert!(cu >= 0.92 && cv >= 0.78, "frame {k}: corr(u, ū) {cu}, corr(v, v̄) {cv}");
    }
}

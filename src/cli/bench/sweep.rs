//! `vsph bench sweep`: speed against accuracy, measured. Each point of the sweep is the base
//! scene (the user's, or the built-in defaults with a floating box) with one knob that costs
//! time moved ([`POINTS`]); each is recorded for real with timings ([`super::pipeline`]), and
//! its time per frame per stage is read back beside the errors that knob moves:
//!
//! - `height_error` = 1 − r of `/recon/height` against `/truth/height` (synthetic clips), r the
//!   Pearson correlation (SFS heights are defined up to scale and offset);
//! - `velocity_error` = 1 − the mean of r(u, ū) and r(v, v̄), `/recon/velocity` against the
//!   truth's depth-averaged flow;
//! - `prediction_px`: `/correct/prediction/stats` `prediction_rms_px`, the simulated frame's
//!   surface against the next video frame;
//! - `level_px`: the mean |water level − video level| around the floating solid
//!   (`/sph/solid/<name>/stats`): the corrected surface near it against the video;
//! - `solid_px`: the RMS over frames of the solid's distance from its path in the same point's
//!   run without correction and with all the water simulated ([`uncorrected`]; the coupling
//!   must not move it, nor must leaving the far water to the video; a point at another frame
//!   size has no such reference: its box is another);
//! - `mesh_px`: the RMS difference of the fluid mesh's top (the highest vertex over 4×4 px
//!   cells) from that of the same particles meshed at half the cell size (`replay --only mesh`
//!   of the point's recording).
//!
//! Each figure is the mean over the frames after the warm-up (the times their median). A
//! point's `bytes_per_frame` is its recording's size over its frames. [`csv`] writes the table
//! and [`charts`] the Pareto fronts: per stage (its own time against the error it moves) and for
//! the whole pipeline.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Result;

use super::pipeline::{read_report, record_timed};
use vsph::artifact::{Artifact, Field};
use vsph::log::codec::ChannelKind;
use vsph::log::reader::LogReader;
use vsph::log::records::FrameStats;
use vsph::log::topics::{self, MESH_FLUID, RECON_HEIGHT, RECON_VELOCITY, StageId, TRUTH_HEIGHT, TRUTH_VELOCITY};
use vsph::pipeline::{self, Output, ReplayMode};
use vsph::recon::remap::pearson;
use vsph::report::svg;
use vsph::scene::{Scene, SphRegion};

/// One point of the sweep: the knob, its value, and the scene keys that set it (laid over the
/// base scene); `size` another frame size for the synthetic clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    pub knob: &'static str,
    pub value: &'static str,
    pub overlay: &'static str,
    pub size: Option<(u32, u32)>,
}

const fn point(knob: &'static str, value: &'static str, overlay: &'static str) -> Point {
    Point { knob, value, overlay, size: None }
}

/// The base scene unchanged.
pub const BASE: Point = point("base", "defaults", "");
/// The base without correction.
pub const UNCORRECTED: Point = point("correct", "off", "[correct]\nenabled = false");

/// The reference run of a point for `solid_px`: its scene without correction, all the water
/// simulated, and no meshes (nor, with them, rendering) to save the time.
pub fn uncorrected(scene: &Scene) -> Result<Scene> {
    let off = "[correct]\nenabled = false\n[sph]\nregion = \"all\"\n[mesh]\nenabled = false";
    Ok(scene.overlaid(off)?)
}

/// The knobs that cost time, each moved alone from the base scene (within the CFL bound: a
/// larger dt comes with a lower speed of sound).
pub const POINTS: &[Point] = &[
    BASE,
    Point { knob: "video size", value: "88x72", overlay: "", size: Some((88, 72)) },
    Point { knob: "video size", value: "352x288", overlay: "", size: Some((352, 288)) },
    point("volume.radius", "1.0", "[volume]\nradius = 1.0"),
    point("volume.radius", "2.0", "[volume]\nradius = 2.0"),
    point("sfs.method", "tsai-shah", "[sfs]\nmethod = \"tsai-shah\""),
    point("sfs.iterations", "1 (tsai-shah)", "[sfs]\nmethod = \"tsai-shah\"\niterations = 1"),
    point("sfs.iterations", "5 (tsai-shah)", "[sfs]\nmethod = \"tsai-shah\"\niterations = 5"),
    point("sfs.mask", "false", "[sfs]\nmask = false"),
    point("sfs.global_tolerance", "0.001", "[sfs]\nglobal_tolerance = 0.001"),
    point("sfs.global_tolerance", "0.05", "[sfs]\nglobal_tolerance = 0.05"),
    point("velocity.coarsening", "0", "[velocity]\ncoarsening = 0"),
    point("velocity.coarsening", "5", "[velocity]\ncoarsening = 5"),
    point("velocity.tolerance", "1e-2", "[velocity]\ntolerance = 1e-2"),
    point("velocity.tolerance", "1e-5", "[velocity]\ntolerance = 1e-5"),
    point("sph.dt", "0.002 with c_s 1000", "[sph]\ndt = 0.002\nspeed_of_sound = 1000.0"),
    point("sph.dt", "0.0005", "[sph]\ndt = 0.0005"),
    UNCORRECTED,
    point("correct.mode", "replace", "[correct]\nmode = \"replace\""),
    point("correct.height_relaxation", "4", "[correct]\nheight_relaxation = 4.0"),
    point("correct.icp_max_iterations", "3 (replace)", "[correct]\nmode = \"replace\"\nicp_max_iterations = 3"),
    point("correct.icp_points", "surface (replace)", "[correct]\nmode = \"replace\"\nicp_points = \"surface\""),
    point("mesh.cell_size", "0.75", "[mesh]\ncell_size = 0.75"),
    point("mesh.cell_size", "3.0", "[mesh]\ncell_size = 3.0"),
    point("mesh.particles", "all", "[mesh]\nparticles = \"all\""),
    point("sph.region", "solids 4h", "[sph]\nregion = \"solids\"\nregion_margin = 4.0"),
    point("sph.region", "solids 6h", "[sph]\nregion = \"solids\"\nregion_margin = 6.0"),
    point("sph.region", "solids 8h", "[sph]\nregion = \"solids\"\nregion_margin = 8.0"),
    point("preset", "preview", "preset = \"preview\""),
    point("preset", "balanced", "preset = \"balanced\""),
    point("preset", "film", "preset = \"film\""),
];

/// The errors of one point (NaN where the run has no such figure; see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Errors {
    pub height: f64,
    pub velocity: f64,
    pub prediction_px: f64,
    pub level_px: f64,
    pub solid_px: f64,
    pub mesh_px: f64,
}

/// One measured point.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub point: Point,
    /// The clip's frame size.
    pub size: (u32, u32),
    /// Median ms per frame of each stage, in pipeline order.
    pub stage_ms: Vec<(String, f64)>,
    pub total_ms: f64,
    pub errors: Errors,
    pub bytes_per_frame: f64,
}

impl Row {
    pub fn ms(&self, stage: &str) -> f64 {
        self.stage_ms.iter().find(|s| s.0 == stage).map_or(f64::NAN, |s| s.1)
    }
}

/// What one recording holds for the errors: per frame, the solid's position, the mesh's top.
struct Measured {
    row: Row,
    path: BTreeMap<u32, [f64; 3]>,
    tops: BTreeMap<u32, BTreeMap<(i32, i32), f32>>,
}

/// Sweeps `points` over `clip` (synthetic waves of `size` if `None`, filmed as water with
/// `water`) with the base scene
/// `base`, `frames` timed frames after `warmup`, recording into `work`; calls `done` after
/// each point. Each point's uncorrected reference is run after it.
pub fn sweep(
    base: &Scene,
    (clip, water): (Option<&Path>, bool),
    size: (u32, u32),
    (frames, warmup): (u32, u32),
    points: &[Point],
    work: &Path,
    mut done: impl FnMut(&Row),
) -> Result<Vec<Row>> {
    let timed = warmup..warmup + frames;
    let scene_of =
        |p: &Point| base.overlaid(p.overlay).map_err(|e| anyhow::anyhow!("sweep point {} = {}: {e}", p.knob, p.value));
    let run = |scene: &Scene, p: &Point| -> Result<Measured> {
        let out = work.join("sweep-point.mcap");
        record_timed(clip, water, scene, p.size.unwrap_or(size), frames + warmup, &out)?;
        let mut measured = measure(&out, *p, timed.clone())?;
        if scene.mesh.enabled {
            let fine = work.join("sweep-fine-mesh.mcap");
            // The scene as recorded (with the box and the light the run added).
            let recorded = Scene::from_toml_str(&LogReader::open(&out)?.run_info()?.scene_toml)?;
            let finer = recorded.overlaid(&format!("[mesh]\ncell_size = {}", recorded.mesh.cell_size / 2.0))?;
            let output = Output { path: fine.clone(), ..Output::default() };
            pipeline::replay(&out, ReplayMode::Only(StageId::Mesh), Some(&finer), &output)?;
            let tops = mesh_tops_of(&LogReader::open(&fine)?);
            measured.row.errors.mesh_px = tops_rms(&measured.tops, &tops, &timed);
            let _ = std::fs::remove_file(&fine);
        }
        let _ = std::fs::remove_file(&out);
        Ok(measured)
    };
    let mut rows = Vec::new();
    for p in points {
        let scene = scene_of(p)?;
        let m = run(&scene, p)?;
        let mut row = m.row;
        if p.size.is_none() {
            let reference = if scene.correct.enabled || scene.sph.region != SphRegion::All {
                run(&uncorrected(&scene)?, p)?.path
            } else {
                m.path.clone()
            };
            row.errors.solid_px = path_rms(&m.path, &reference, &timed);
        }
        done(&row);
        rows.push(row);
    }
    Ok(rows)
}

fn measure(path: &Path, point: Point, timed: std::ops::Range<u32>) -> Result<Measured> {
    let report = read_report(path, timed.clone())?;
    let log = LogReader::open(path)?;
    let bytes = std::fs::metadata(path).map_or(f64::NAN, |m| m.len() as f64);
    let fields = |topic: &str| -> BTreeMap<u32, Field> {
        let read = log.read(topic, &ChannelKind::Field).unwrap_or_default();
        read.into_iter().filter_map(|(k, a)| if let Artifact::Field(f) = a { Some((k, f)) } else { None }).collect()
    };
    let (height, truth_h, velocity, truth_v) =
        (fields(RECON_HEIGHT), fields(TRUTH_HEIGHT), fields(RECON_VELOCITY), fields(TRUTH_VELOCITY));
    let r = |a: Option<&[f32]>, b: Option<&[f32]>| match (a, b) {
        (Some(a), Some(b)) if a.len() == b.len() => {
            let f = |x: &[f32]| x.iter().map(|&v| f64::from(v)).collect::<Vec<_>>();
            pearson(&f(a), &f(b))
        }
        _ => f64::NAN,
    };
    let height_error = mean(
        timed
            .clone()
            .map(|k| 1.0 - r(height.get(&k).and_then(|f| f.plane("h")), truth_h.get(&k).and_then(|f| f.plane("h")))),
    );
    let velocity_error = mean(timed.clone().map(|k| {
        let (v, t) = (velocity.get(&k), truth_v.get(&k));
        let ru = r(v.and_then(|f| f.plane("u")), t.and_then(|f| f.plane("um")));
        let rv = r(v.and_then(|f| f.plane("v")), t.and_then(|f| f.plane("vm")));
        1.0 - (ru + rv) / 2.0
    }));
    let stat = |topic: &str, name: &str| -> BTreeMap<u32, f64> {
        let kind = ChannelKind::Json(topics::FRAME_STATS_SCHEMA);
        let read = log.read(topic, &kind).unwrap_or_default();
        read.into_iter()
            .filter_map(|(k, a)| Some((k, FrameStats::from_artifact(&a)?.get(name).filter(|v| !v.is_nan())?)))
            .collect()
    };
    let in_time = |m: &BTreeMap<u32, f64>| mean(timed.clone().filter_map(|k| m.get(&k).copied()));
    let prediction = in_time(&stat("/correct/prediction/stats", "prediction_rms_px"));
    let solid = log
        .channels()
        .into_iter()
        .map(|c| c.topic)
        .find_map(|t| topics::solid_name(t.strip_suffix("/stats")?, topics::SPH_SOLID_PREFIX).map(|_| t.clone()));
    let (mut level, mut path) = (f64::NAN, BTreeMap::new());
    if let Some(topic) = &solid {
        let (water, video) = (stat(topic, "water_level_px"), stat(topic, "video_level_px"));
        level = mean(timed.clone().filter_map(|k| Some((water.get(&k)? - video.get(&k)?).abs())));
        let axes = ["x_px", "y_px", "z_px"].map(|a| stat(topic, a));
        path = axes[0].keys().filter_map(|&k| Some((k, [axes[0][&k], *axes[1].get(&k)?, *axes[2].get(&k)?]))).collect();
    }
    let tops = mesh_tops_of(&log);
    let errors = Errors {
        height: height_error,
        velocity: velocity_error,
        prediction_px: prediction,
        level_px: level,
        solid_px: f64::NAN,
        mesh_px: f64::NAN,
    };
    let frames = f64::from(timed.end);
    let stage_ms = report.rows.iter().map(|r| (r.stage.clone(), r.median_ms)).collect();
    let size = (report.width, report.height);
    let row = Row { point, size, stage_ms, total_ms: report.total_ms, errors, bytes_per_frame: bytes / frames };
    Ok(Measured { row, path, tops })
}

/// The mean of the finite `values` (NaN for none).
fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.filter(|v| v.is_finite()).fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

/// The fluid mesh's tops of every frame of `log`.
fn mesh_tops_of(log: &LogReader) -> BTreeMap<u32, BTreeMap<(i32, i32), f32>> {
    let meshes = log.read(MESH_FLUID, &ChannelKind::Mesh).unwrap_or_default();
    meshes
        .into_iter()
        .filter_map(|(k, a)| if let Artifact::Mesh(m) = a { Some((k, mesh_tops(&m.vertices))) } else { None })
        .collect()
}

/// The highest vertex over each 4×4 px cell.
fn mesh_tops(vertices: &[[f32; 3]]) -> BTreeMap<(i32, i32), f32> {
    let mut tops = BTreeMap::new();
    for v in vertices {
        let cell = ((v[0] / 4.0).floor() as i32, (v[1] / 4.0).floor() as i32);
        let top = tops.entry(cell).or_insert(f32::MIN);
        *top = top.max(v[2]);
    }
    tops
}

/// RMS over the frames `timed` of the distance between two paths.
fn path_rms(a: &BTreeMap<u32, [f64; 3]>, b: &BTreeMap<u32, [f64; 3]>, timed: &std::ops::Range<u32>) -> f64 {
    let d2 = timed.clone().filter_map(|k| Some(a.get(&k)?.iter().zip(b.get(&k)?).map(|(x, y)| (x - y).powi(2)).sum()));
    mean(d2).sqrt()
}

/// RMS over the frames `timed` and the cells both meshes cover of their tops' difference.
fn tops_rms(
    a: &BTreeMap<u32, BTreeMap<(i32, i32), f32>>,
    b: &BTreeMap<u32, BTreeMap<(i32, i32), f32>>,
    timed: &std::ops::Range<u32>,
) -> f64 {
    let frames = timed.clone().filter_map(|k| {
        let (ta, tb) = (a.get(&k)?, b.get(&k)?);
        let d2 = ta.iter().filter_map(|(c, za)| Some(f64::from(za - tb.get(c)?).powi(2)));
        Some(mean(d2))
    });
    mean(frames).sqrt()
}

/// The rows as CSV: knob, value (neither holds a comma), frame size, each stage's ms per frame,
/// the total, the errors, the bytes.
pub fn csv(rows: &[Row]) -> String {
    let stages: Vec<String> =
        rows.first().map(|r| r.stage_ms.iter().map(|s| s.0.clone()).collect()).unwrap_or_default();
    use vsph::presets::sweep_columns::{HEIGHT, KNOB, TOTAL_MS, VALUE, WIDTH};
    let mut out = format!("{KNOB},{VALUE},{WIDTH},{HEIGHT}");
    for s in &stages {
        out.push_str(&format!(",{s}_ms"));
    }
    out.push_str(&format!(
        ",{TOTAL_MS},height_error,velocity_error,prediction_px,level_px,solid_px,mesh_px,bytes_per_frame\n"
    ));
    let num = |v: f64| if v.is_finite() { format!("{v:.6}") } else { String::new() };
    for r in rows {
        out.push_str(&format!("{},{},{},{}", r.point.knob, r.point.value, r.size.0, r.size.1));
        for s in &stages {
            out.push_str(&format!(",{}", num(r.ms(s))));
        }
        let e = r.errors;
        let figures = [r.total_ms, e.height, e.velocity, e.prediction_px, e.level_px, e.solid_px, e.mesh_px];
        for v in figures {
            out.push_str(&format!(",{}", num(v)));
        }
        out.push_str(&format!(",{:.0}\n", r.bytes_per_frame));
    }
    out
}

/// The Pareto charts (file name, SVG): each stage's time against the error it moves, and the
/// whole pipeline's against each error.
pub fn charts(rows: &[Row]) -> Vec<(String, String)> {
    let label = |r: &Row| format!("{} {}", r.point.knob, r.point.value);
    let chart =
        |file: &str, title: &str, x: &dyn Fn(&Row) -> f64, x_label: &str, y: &dyn Fn(&Row) -> f64, y_label: &str| {
            let points: Vec<(String, f64, f64)> = rows.iter().map(|r| (label(r), x(r), y(r))).collect();
            (file.to_string(), svg::pareto_chart(title, x_label, y_label, &points))
        };
    vec![
        chart(
            "sfs.svg",
            "SFS and cleaning: height",
            &|r| r.ms("sfs") + r.ms("clean"),
            "sfs + clean ms/frame",
            &|r| r.errors.height,
            "1 − r(height, truth)",
        ),
        chart(
            "velocity.svg",
            "Velocity: depth-averaged flow",
            &|r| r.ms("velocity"),
            "velocity ms/frame",
            &|r| r.errors.velocity,
            "1 − r(flow, truth)",
        ),
        chart(
            "sph.svg",
            "SPH: the solid's path",
            &|r| r.ms("sph"),
            "sph ms/frame",
            &|r| r.errors.solid_px,
            "solid off its uncorrected path [px]",
        ),
        chart(
            "correct.svg",
            "Coupling: prediction",
            &|r| r.ms("sph") + r.ms("correct"),
            "sph + correct ms/frame",
            &|r| r.errors.prediction_px,
            "prediction RMS [px]",
        ),
        chart(
            "mesh.svg",
            "Mesh: surface",
            &|r| r.ms("mesh"),
            "mesh ms/frame",
            &|r| r.errors.mesh_px,
            "mesh top vs fine mesh [px]",
        ),
        chart(
            "pipeline-level.svg",
            "Pipeline: the water at the solid",
            &|r| r.total_ms,
            "total ms/frame",
            &|r| r.errors.level_px,
            "|level − video level| at the solid [px]",
        ),
        chart(
            "pipeline-prediction.svg",
            "Pipeline: prediction",
            &|r| r.total_ms,
            "total ms/frame",
            &|r| r.errors.prediction_px,
            "prediction RMS [px]",
        ),
        chart(
            "pipeline-height.svg",
            "Pipeline: reconstruction",
            &|r| r.total_ms,
            "total ms/frame",
            &|r| r.errors.height,
            "1 − r(height, truth)",
        ),
    ]
}

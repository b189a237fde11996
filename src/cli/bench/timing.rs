//! `vsph bench`: milliseconds per frame of each reconstruction stage on synthetic waves at a
//! chosen size (the paper's 352×288 by default), with the machine's core count. The stages run
//! in the runner, as a recording runs them; their times are the runner's own (`/run/timing`),
//! which leave out the logging.

use std::fmt;
use std::path::Path;
use std::time::Instant;

use vsph::log::reader::LogReader;
use vsph::log::topics::StageId;
use vsph::pipeline::{Input, Output};
use vsph::scene::Scene;
use vsph::synth::{Preset, SynthSpec};

use super::npy;
use super::pipeline::{self, median};

/// The values of the `.npy` file at `path`, flattened.
fn read_npy(path: &std::path::Path) -> Result<Vec<f64>, npy::NpyError> {
    Ok(npy::read(path)?.values)
}

/// The median time of one stage per input frame.
#[derive(Clone, Debug)]
pub struct StageTime {
    pub stage: StageId,
    pub ms_per_frame: f64,
}

/// A benchmark run.
#[derive(Clone, Debug)]
pub struct BenchReport {
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    pub threads: usize,
    pub times: Vec<StageTime>,
    pub volume_particles: usize,
}

/// Times sfs, clean, remap, velocity and volume over `frames` frames of `width`×`height` waves,
/// recorded by the runner itself (`record --until volume` with timings, into `work`, read back
/// from `/run/timing`), so what is timed is routed as a run routes it. The first two frames warm
/// up and are not counted (the velocity stage emits with a lag of two frames, so every stage has
/// then reached its steady state); each stage's figure is the median over the frames of its
/// time per frame: a shared machine's hiccups do not move it. The scene's light is the clip's
/// own, as in [`pipeline::pipeline`]: with another light the height field, and so the volume's
/// depth and the cleaning's work, would be another clip's.
pub fn reconstruction(scene: &Scene, width: u32, height: u32, frames: u32, work: &Path) -> anyhow::Result<BenchReport> {
    const WARMUP: u32 = 2;
    let mut spec = SynthSpec::preset(Preset::Waves);
    (spec.width, spec.height, spec.frames) = (width, height, frames + WARMUP);
    let mut scene = scene.clone();
    scene.sfs.light = vsph::synth::scene_light(&spec);
    (scene.video.first_frame, scene.video.frame_count) = (0, spec.frames);
    let out = work.join("bench-recon.mcap");
    let output = Output { path: out.clone(), timing: true, ..Output::default() };
    vsph::pipeline::record(&Input::Synth(spec), &scene, Some(StageId::Volume), &output)?;
    let report = pipeline::read_report(&out, WARMUP..WARMUP + frames);
    let particles = LogReader::open(&out).map(|log| pipeline::last_stat(&log, "/recon/volume/stats", "particles"));
    let _ = std::fs::remove_file(&out);
    let (report, particles) = (report?, particles?);
    let names = [StageId::Sfs, StageId::Clean, StageId::Remap, StageId::Velocity, StageId::Volume];
    let times = names
        .iter()
        .filter_map(|&stage| {
            let row = report.rows.iter().find(|r| r.stage == stage.name())?;
            Some(StageTime { stage, ms_per_frame: row.median_ms })
        })
        .collect();
    let volume_particles = particles.unwrap_or(0.0) as usize;
    Ok(BenchReport { width, height, frames, threads: rayon::current_num_threads(), times, volume_particles })
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "reconstruction at {}x{}, {} frames, {} threads",
            self.width, self.height, self.frames, self.threads
        )?;
        writeln!(f, "{:<10} {:>12}", "stage", "ms/frame")?;
        for t in &self.times {
            writeln!(f, "{:<10} {:>12.2}", t.stage, t.ms_per_frame)?;
        }
        let total: f64 = self.times.iter().map(|t| t.ms_per_frame).sum();
        writeln!(f, "reconstruction (all five stages): {total:.1} ms/frame")?;
        writeln!(f, "volume particles per frame: {}", self.volume_particles)
    }
}

/// Statistical outlier removal on the peers' data set (`sor_cloud.npy`: one (x, y, h) point
/// per pixel, `sor_spikes.npy`: the planted spikes), by grid and k-d tree search.
#[derive(Clone, Debug)]
pub struct SorReport {
    pub points: usize,
    pub grid_ms: f64,
    pub kdtree_ms: f64,
    pub removed: usize,
    pub same_set: bool,
    pub precision: f64,
    pub recall: f64,
}

pub fn outlier_removal(dir: &std::path::Path, repeats: u32) -> anyhow::Result<SorReport> {
    use vsph::recon::clean::Search;
    use vsph::recon::clean::{mean_knn_distances, outliers};
    let cloud = read_npy(&dir.join("sor_cloud.npy"))?;
    let spikes = read_npy(&dir.join("sor_spikes.npy"))?;
    let pts: Vec<[f64; 3]> = cloud.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let w = pts.iter().map(|p| p[0] as usize).max().unwrap_or(0) + 1;
    let h = pts.iter().map(|p| p[1] as usize).max().unwrap_or(0) + 1;
    anyhow::ensure!(w * h == pts.len(), "the points are not one per pixel of a {w}x{h} grid");
    let mut field = vec![0f32; w * h];
    let mut truth = vec![false; w * h];
    for (p, s) in pts.iter().zip(&spikes) {
        let i = p[1] as usize * w + p[0] as usize;
        field[i] = p[2] as f32;
        truth[i] = *s != 0.0;
    }
    let time = |search: Search| {
        let mut ms = Vec::new();
        let mut mask = Vec::new();
        for _ in 0..repeats.max(1) {
            let start = Instant::now();
            mask = outliers(&mean_knn_distances(&field, w, h, 30, search), 2.0).0;
            ms.push(start.elapsed().as_secs_f64() * 1e3);
        }
        (median(ms), mask)
    };
    let (grid_ms, grid) = time(Search::Grid);
    let (kdtree_ms, tree) = time(Search::Kdtree);
    let removed = grid.iter().filter(|&&r| r).count();
    let tp = grid.iter().zip(&truth).filter(|(a, b)| **a && **b).count() as f64;
    Ok(SorReport {
        points: field.len(),
        grid_ms,
        kdtree_ms,
        removed,
        same_set: grid == tree,
        precision: tp / removed.max(1) as f64,
        recall: tp / truth.iter().filter(|&&t| t).count().max(1) as f64,
    })
}

impl fmt::Display for SorReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "statistical outlier removal, k = 30, 2σ, {} points, {} threads",
            self.points,
            rayon::current_num_threads()
        )?;
        writeln!(f, "grid search   {:>9.2} ms", self.grid_ms)?;
        writeln!(f, "k-d tree      {:>9.2} ms", self.kdtree_ms)?;
        writeln!(
            f,
            "removed {} (precision {:.3}, recall {:.3} against the planted spikes); grid and k-d tree sets {}",
            self.removed,
            self.precision,
            self.recall,
            if self.same_set { "equal" } else { "DIFFER" }
        )
    }
}

/// SPH throughput on the paper's layout: a water slab of `columns.0 × columns.1` columns of
/// `layers` particles at spacing 2R (117 × 96 × 20 = 224,640 for 352×288), `steps` steps.
#[derive(Clone, Debug)]
pub struct SphReport {
    pub particles: usize,
    pub steps: u32,
    pub seconds: f64,
    pub threads: usize,
}

pub fn sph(scene: &Scene, columns: (usize, usize), layers: usize, steps: u32) -> SphReport {
    use vsph::sim::fluid::{Fluid, FluidState};
    let s = 2.0 * scene.volume.radius as f32;
    let mut pos = Vec::with_capacity(columns.0 * columns.1 * layers);
    for k in 0..layers {
        for j in 0..columns.1 {
            for i in 0..columns.0 {
                pos.push([s / 2.0 + i as f32 * s, s / 2.0 + j as f32 * s, s / 2.0 + k as f32 * s]);
            }
        }
    }
    let n = pos.len();
    let sp = &scene.sph;
    let hi = [columns.0 as f32 * s, columns.1 as f32 * s, 4.0 * layers as f32 * s];
    let params = vsph::stages::sph::fluid_params(scene, ([0.0; 3], hi));
    let mut fluid = Fluid::new(params, FluidState::new(pos, vec![[0.0; 3]; n]));
    fluid.step(sp.dt as f32);
    let start = Instant::now();
    for _ in 0..steps {
        fluid.step(sp.dt as f32);
    }
    SphReport { particles: n, steps, seconds: start.elapsed().as_secs_f64(), threads: rayon::current_num_threads() }
}

impl fmt::Display for SphReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rate = self.particles as f64 * f64::from(self.steps) / self.seconds;
        writeln!(
            f,
            "sph: {} particles, {} steps in {:.2} s on {} threads",
            self.particles, self.steps, self.seconds, self.threads
        )?;
        writeln!(
            f,
            "{:.3e} particle-steps/s; {:.0} ms per video frame of 40 steps",
            rate,
            40.0 * self.seconds / f64::from(self.steps) * 1e3
        )
    }
}

/// Normals, point-to-plane ICP and the merge on the peers' data set (`vol_target.npy`,
/// `vol_source.npy`, `T_gt.npy` from the peers' point-cloud generator `gen_data.py`, source = T_gt ·
/// target + noise), with every particle and with the surfaces only (`correct.icp_points`).
#[derive(Clone, Debug)]
pub struct IcpBench {
    pub points: usize,
    pub runs: Vec<IcpRun>,
}

/// One alignment of [`IcpBench`].
#[derive(Clone, Debug)]
pub struct IcpRun {
    pub mode: vsph::scene::IcpPoints,
    /// Points aligned (per cloud).
    pub aligned: usize,
    /// Surface selection of both clouds (0 for all points) \[ms\].
    pub select_ms: f64,
    pub normals_ms: f64,
    pub icp_ms: f64,
    pub merge_ms: f64,
    pub report: vsph::correct::icp::IcpReport,
    pub rotation_error_deg: f64,
    pub translation_error: f64,
}

pub fn icp(dir: &std::path::Path) -> anyhow::Result<IcpBench> {
    use nalgebra::{Matrix4, Point3};
    use vsph::artifact::ParticleSet;
    use vsph::correct::icp::{IcpParams, align, normals, surface};
    use vsph::scene::IcpPoints;
    let load = |name: &str| -> anyhow::Result<Vec<[f32; 3]>> {
        let v = read_npy(&dir.join(name))?;
        Ok(v.chunks_exact(3).map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).collect())
    };
    let (target, source) = (load("vol_target.npy")?, load("vol_source.npy")?);
    let t = read_npy(&dir.join("T_gt.npy"))?;
    anyhow::ensure!(t.len() == 16, "T_gt.npy is not a 4x4 matrix");
    let t_gt = Matrix4::from_row_slice(&t);
    let set = |x: &[[f32; 3]]| ParticleSet {
        id: (0..x.len() as u32).collect(),
        position: x.to_vec(),
        velocity: vec![[0.0; 3]; x.len()],
        ..Default::default()
    };
    let (sph, video) = (set(&target), set(&source));
    let mut runs = Vec::new();
    for mode in [IcpPoints::All, IcpPoints::Surface] {
        let start = Instant::now();
        let (src, tgt): (Vec<[f32; 3]>, Vec<[f32; 3]>) = match mode {
            IcpPoints::All => (source.clone(), target.clone()),
            IcpPoints::Surface => (
                surface(&source, 3.0).into_iter().map(|i| source[i]).collect(),
                surface(&target, 3.0).into_iter().map(|i| target[i]).collect(),
            ),
        };
        let select_ms = if mode == IcpPoints::All { 0.0 } else { start.elapsed().as_secs_f64() * 1e3 };
        let start = Instant::now();
        let n = normals(&tgt, 30)?;
        let normals_ms = start.elapsed().as_secs_f64() * 1e3;
        let params = IcpParams { max_iterations: 50, tolerance: 1e-6, max_correspondence: 1.5, trim_fraction: 0.0 };
        let start = Instant::now();
        let (m, report) = align(&src, &tgt, &n, &params)?;
        let icp_ms = start.elapsed().as_secs_f64() * 1e3;
        let start = Instant::now();
        let aligned: Vec<[f32; 3]> = source
            .iter()
            .map(|&x| {
                let y = m * Point3::from(x.map(f64::from));
                [y.x as f32, y.y as f32, y.z as f32]
            })
            .collect();
        let _ = vsph::correct::merge::merge(&sph, &video, &aligned, 1.5, 3.0, false);
        let merge_ms = start.elapsed().as_secs_f64() * 1e3;
        let e = m.to_homogeneous() * t_gt;
        let cos = ((e[(0, 0)] + e[(1, 1)] + e[(2, 2)] - 1.0) / 2.0).clamp(-1.0, 1.0);
        runs.push(IcpRun {
            mode,
            aligned: tgt.len(),
            select_ms,
            normals_ms,
            icp_ms,
            merge_ms,
            report,
            rotation_error_deg: cos.acos().to_degrees(),
            translation_error: (e[(0, 3)].powi(2) + e[(1, 3)].powi(2) + e[(2, 3)].powi(2)).sqrt(),
        });
    }
    Ok(IcpBench { points: target.len(), runs })
}

impl fmt::Display for IcpBench {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "correction of {} particles, {} threads", self.points, rayon::current_num_threads())?;
        for r in &self.runs {
            writeln!(f, "icp_points = {:?}: {} points aligned", r.mode, r.aligned)?;
            writeln!(f, "  surface selection {:>9.1} ms", r.select_ms)?;
            writeln!(f, "  normals (k = 30)  {:>9.1} ms", r.normals_ms)?;
            writeln!(f, "  ICP               {:>9.1} ms ({} iterations)", r.icp_ms, r.report.iterations)?;
            writeln!(f, "  merge (all)       {:>9.1} ms", r.merge_ms)?;
            writeln!(f, "  total             {:>9.1} ms", r.select_ms + r.normals_ms + r.icp_ms + r.merge_ms)?;
            writeln!(
                f,
                "  error against the truth: {:.5}° and {:.5} px; RMS {:.4} → {:.4} px over {} pairs",
                r.rotation_error_deg,
                r.translation_error,
                r.report.rms_before,
                r.report.rms_after,
                r.report.correspondences
            )?;
        }
        Ok(())
    }
}

/// The fluid surface of the peers' particle lattice (`vol_target.npy`, ~2.2e5 particles over
/// 352×288) at two cell sizes, of all particles and of the surface band, and one rendered frame
/// of the last mesh (band, cell 1.5) at the default camera and scale (704×576).
#[derive(Clone, Debug)]
pub struct SurfaceBench {
    pub particles: usize,
    /// (cell size \[px\], band only, ms, triangles).
    pub meshes: Vec<(f32, bool, f64, usize)>,
    pub render_ms: f64,
    pub render_size: (u32, u32),
}

pub fn surface(dir: &std::path::Path, repeats: u32) -> anyhow::Result<SurfaceBench> {
    use vsph::render::raster::{WATER, render_scene};
    use vsph::surface::fluid::{SurfaceParams, water_mesh};
    let v = read_npy(&dir.join("vol_target.npy"))?;
    let points: Vec<[f32; 3]> = v.chunks_exact(3).map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).collect();
    let scene = Scene::default();
    let splash = vec![false; points.len()];
    let mut meshes = Vec::new();
    let mut coarse = None;
    for (cell, band) in [(0.75f32, false), (1.5, false), (0.75, true), (1.5, true)] {
        let params = SurfaceParams { cell_size: cell, band, ..vsph::stages::mesh::surface_params(&scene) };
        let mut best = f64::INFINITY;
        for _ in 0..repeats.max(1) {
            let start = Instant::now();
            let m = water_mesh(&points, &splash, &params)?;
            best = best.min(start.elapsed().as_secs_f64() * 1e3);
            coarse = Some(m);
        }
        let triangles = coarse.as_ref().map_or(0, |m| m.triangles.len());
        meshes.push((cell, band, best, triangles));
    }
    let mesh = coarse.expect("meshed");
    let stage = vsph::stages::render::RenderStage::new(&scene)?;
    let video = (352, 288);
    let size = stage.image_size(video);
    let mut render_ms = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        render_scene(&[(&mesh, WATER)], None, None, stage.shot(), video, size)?;
        render_ms = render_ms.min(start.elapsed().as_secs_f64() * 1e3);
    }
    Ok(SurfaceBench { particles: points.len(), meshes, render_ms, render_size: size })
}

impl fmt::Display for SurfaceBench {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "fluid surface of {} particles, {} threads (best of the runs)",
            self.particles,
            rayon::current_num_threads()
        )?;
        for (cell, band, ms, triangles) in &self.meshes {
            let which = if *band { "band" } else { "all " };
            writeln!(f, "marching cubes, {which}, cell {cell:<4}  {ms:>9.1} ms  ({triangles} triangles)")?;
        }
        writeln!(f, "render {}x{}         {:>9.1} ms", self.render_size.0, self.render_size.1, self.render_ms)
    }
}

//! The reconstruction stages as pipeline stages: each takes the logged artifacts of its input
//! channels, checks them, runs its numerics and emits its channel and a statistics record.

use std::collections::BTreeMap;

use rayon::prelude::*;

use super::interface::{Outbox, Result, Stage, StageError, stats_record as stats};
use crate::artifact::{Artifact, Field, RgbImage};
use crate::log::topics::{
    RECON_HEIGHT, RECON_HEIGHT_RAW, RECON_MASK, RECON_REMAP, RECON_VELOCITY, RECON_VOLUME, VIDEO_FRAME,
};
use crate::recon::stencil::Grid2;
use crate::recon::{clean, remap, sfs, unexplained, velocity, volume};
use crate::scene::Scene;

fn stats_topic(topic: &str) -> String {
    format!("{topic}/stats")
}

/// The plane `name` of a field from `topic`, refusing a missing plane or NaN by name.
fn plane<'a>(f: &'a Field, name: &str, topic: &str, frame: u32) -> Result<&'a [f32]> {
    let Some(p) = f.plane(name) else {
        return Err(StageError::MissingPlane {
            topic: topic.into(),
            frame,
            plane: name.into(),
            available: f.names.join(", "),
        });
    };
    // A branch-free scan (it vectorises) first; the position only for the message.
    if p.iter().fold(false, |nan, v| nan | v.is_nan())
        && let Some(i) = p.iter().position(|v| v.is_nan())
    {
        let w = f.width as usize;
        return Err(StageError::NotFinite {
            topic: topic.into(),
            frame,
            plane: name.into(),
            row: i / w,
            column: i % w,
        });
    }
    Ok(p)
}

fn as_field<'a>(a: &'a Artifact, topic: &str) -> Result<&'a Field> {
    match a {
        Artifact::Field(f) => Ok(f),
        _ => Err(StageError::wrong_kind(topic, "a field")),
    }
}

fn as_image<'a>(a: &'a Artifact, topic: &str) -> Result<&'a RgbImage> {
    match a {
        Artifact::Image(i) => Ok(i),
        _ => Err(StageError::wrong_kind(topic, "an image")),
    }
}

fn single_plane(w: u32, h: u32, name: &str, data: Vec<f32>) -> Field {
    Field { width: w, height: h, names: vec![name.into()], planes: vec![data] }
}

/// `sfs`: `/video/frame` → `/recon/mask`, `/recon/height_raw`.
pub struct SfsStage(sfs::SfsParams, unexplained::MaskParams);

impl SfsStage {
    pub fn new(scene: &Scene) -> Result<Self> {
        Ok(Self(sfs_params(&scene.sfs).ok_or(StageError::UnresolvedLight)?, mask_params(&scene.sfs)))
    }
}

/// The scene's `[sfs]` mask settings.
pub fn mask_params(s: &crate::scene::Sfs) -> unexplained::MaskParams {
    unexplained::MaskParams {
        enabled: s.mask,
        saturated: s.mask_saturated.clamp(1, 255) as u8,
        bright: s.mask_spread,
        dark: s.mask_spread,
        grow: s.mask_grow as usize,
    }
}

/// The scene's `[sfs]` as the solve's parameters; `None` while its light is still to be
/// estimated (`vsph record` resolves it first).
pub fn sfs_params(s: &crate::scene::Sfs) -> Option<sfs::SfsParams> {
    let (ps, qs) = s.light.gradient()?;
    Some(sfs::SfsParams {
        method: match s.method {
            crate::scene::SfsMethod::TsaiShah => sfs::Method::TsaiShah,
            crate::scene::SfsMethod::Global => sfs::Method::Global,
        },
        light: crate::shading::LightGradient { ps, qs },
        iterations: s.iterations,
        s0: s.s0,
        wn: s.wn,
        z0: s.z0,
        remove_drift: s.remove_drift,
        lambda: s.global_lambda,
        gauss_newton: s.global_gauss_newton,
        tolerance: s.global_tolerance,
    })
}

impl Stage for SfsStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        let img = as_image(artifact, topic)?;
        let (w, h) = (img.width as usize, img.height as usize);
        let luma = img.luma();
        let mask = unexplained::mask(img, &luma, &self.1);
        let (z, err) = sfs::height_field(&luma, Some(&mask), w, h, &self.0);
        let (lo, hi) = z.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let masked = mask.iter().filter(|&&m| m).count() as f64 / mask.len().max(1) as f64;
        let plane = mask.iter().map(|&m| f32::from(u8::from(m))).collect();
        out.push(RECON_MASK, frame, Artifact::Field(single_plane(img.width, img.height, "unexplained", plane)));
        out.push(RECON_HEIGHT_RAW, frame, Artifact::Field(single_plane(img.width, img.height, "h", z)));
        out.push(
            stats_topic(RECON_HEIGHT_RAW),
            frame,
            stats(
                frame,
                &[("photometric_error", err), ("h_min", lo.into()), ("h_max", hi.into()), ("masked_fraction", masked)],
            ),
        );
        Ok(())
    }
}

/// `clean`: `/recon/height_raw` → `/recon/height` (fields `h`, `removed`).
/// Its statistics give the cleaned heights' spread (`h_std`, `h_range`) and their RMS change
/// from the previous frame's (`h_change_rms`, 0 on the first): what a solid riding them feels.
pub struct CleanStage(clean::CleanParams, Option<Vec<f32>>);

impl CleanStage {
    pub fn new(scene: &Scene) -> Self {
        Self(clean_params(&scene.clean), None)
    }
}

/// Standard deviation and range of `h`, and the RMS of its difference from `previous` (0 when
/// there is none or its size differs).
fn height_spread(h: &[f32], previous: Option<&[f32]>) -> (f64, f64, f64) {
    let n = h.len().max(1) as f64;
    let mean = h.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let sd = (h.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum::<f64>() / n).sqrt();
    let (lo, hi) = h.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let change = match previous {
        Some(p) if p.len() == h.len() => {
            (h.iter().zip(p).map(|(&a, &b)| f64::from(a - b).powi(2)).sum::<f64>() / n).sqrt()
        }
        _ => 0.0,
    };
    (sd, if h.is_empty() { 0.0 } else { f64::from(hi - lo) }, change)
}

/// The scene's `[clean]` as the cleaning's settings.
pub fn clean_params(c: &crate::scene::Clean) -> clean::CleanParams {
    use crate::scene::NeighbourSearch;
    clean::CleanParams {
        k: c.k as usize,
        eps_d: c.eps_d,
        search: match c.search {
            NeighbourSearch::Grid => clean::Search::Grid,
            NeighbourSearch::Kdtree => clean::Search::Kdtree,
        },
        fill_window: c.fill_window as usize,
        smooth_window: c.smooth_window as usize,
        normalise_mean: c.normalise_mean,
    }
}

impl Stage for CleanStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        let f = as_field(artifact, topic)?;
        let raw = plane(f, "h", topic, frame)?;
        let (h, removed, threshold) = clean::clean(raw, f.width as usize, f.height as usize, &self.0);
        let count = removed.iter().filter(|&&r| r).count();
        let (sd, range, change) = height_spread(&h, self.1.as_deref());
        self.1 = Some(h.clone());
        let field = Field {
            width: f.width,
            height: f.height,
            names: vec!["h".into(), "removed".into()],
            planes: vec![h, removed.iter().map(|&r| f32::from(u8::from(r))).collect()],
        };
        out.push(RECON_HEIGHT, frame, Artifact::Field(field));
        out.push(
            stats_topic(RECON_HEIGHT),
            frame,
            stats(
                frame,
                &[
                    ("removed", count as f64),
                    ("outlier_threshold", threshold),
                    ("h_std", sd),
                    ("h_range", range),
                    ("h_change_rms", change),
                ],
            ),
        );
        Ok(())
    }
}

/// Pairs two channels' messages of one frame, whichever comes first.
struct Join<A, B> {
    left: BTreeMap<u32, A>,
    right: BTreeMap<u32, B>,
}

impl<A, B> Join<A, B> {
    fn new() -> Self {
        Self { left: BTreeMap::new(), right: BTreeMap::new() }
    }
    fn take(&mut self, frame: u32) -> Option<(A, B)> {
        if self.left.contains_key(&frame) && self.right.contains_key(&frame) {
            Some((self.left.remove(&frame)?, self.right.remove(&frame)?))
        } else {
            None
        }
    }
}

/// `remap`: `/recon/height` with `/video/frame` → `/recon/remap`.
pub struct RemapStage(Join<RgbImage, Vec<f32>>);

impl Default for RemapStage {
    fn default() -> Self {
        Self(Join::new())
    }
}

impl Stage for RemapStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        if topic == VIDEO_FRAME {
            self.0.left.insert(frame, as_image(artifact, topic)?.clone());
        } else {
            let f = as_field(artifact, topic)?;
            self.0.right.insert(frame, plane(f, "h", topic, frame)?.to_vec());
        }
        if let Some((img, h)) = self.0.take(frame) {
            if h.len() != img.data.len() / 3 {
                return Err(StageError::input(RECON_HEIGHT, frame, "does not have the size of the video frame"));
            }
            let (remapped, mad, corr) = remap::remap(&h, &img);
            out.push(RECON_REMAP, frame, Artifact::Image(remapped));
            out.push(
                stats_topic(RECON_REMAP),
                frame,
                stats(frame, &[("mean_abs_difference", mad), ("luma_correlation", corr)]),
            );
        }
        Ok(())
    }
}

/// One frame's solved flow in f64, image axes.
struct Solved {
    u: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
}

/// `velocity`: consecutive `/recon/height` fields → `/recon/velocity`. Frame k is emitted once
/// frame k + 2 has arrived (the first frame's acceleration needs the flow between frames 1
/// and 2), the last two at the end.
pub struct VelocityStage {
    fps: f64,
    solver: velocity::SolverSettings,
    bed_depth: f64,
    /// The river bed, fixed at the first frame (see [`velocity::bed_level`]).
    bed: Option<f64>,
    size: (u32, u32),
    heights: BTreeMap<u32, Vec<f32>>,
    flows: BTreeMap<u32, Solved>,
    next_emit: u32,
}

impl VelocityStage {
    pub fn new(scene: &Scene) -> Self {
        Self {
            fps: scene.video.fps,
            solver: velocity::SolverSettings {
                alpha: scene.velocity.alpha,
                magnitude: scene.velocity.magnitude_weight,
                tolerance: scene.velocity.tolerance,
                max_iterations: scene.velocity.max_iterations,
                coarsening: scene.velocity.coarsening,
            },
            bed_depth: scene.volume.bed_depth,
            bed: None,
            size: (0, 0),
            heights: BTreeMap::new(),
            flows: BTreeMap::new(),
            next_emit: 0,
        }
    }

    /// Depth above the river bed (placed under the first frame), at the mean of `a` and `b` \[px\].
    fn depth(&self, a: &[f32], b: &[f32]) -> Vec<f64> {
        let bed = self.bed.expect("set by the first frame");
        a.iter().zip(b).map(|(&x, &y)| (f64::from(x) + f64::from(y)) / 2.0 - bed).collect()
    }

    /// h_t = (later − earlier)·fps [px/s].
    fn ht(&self, earlier: &[f32], later: &[f32]) -> Vec<f64> {
        earlier.iter().zip(later).map(|(&x, &y)| (f64::from(y) - f64::from(x)) * self.fps).collect()
    }

    /// Solves the flow of frame `k` (between k and k + 1).
    fn solve(&mut self, k: u32, depth: &[f64], ht: &[f64], out: &mut Outbox) {
        let (w, h) = (self.size.0 as usize, self.size.1 as usize);
        let f = velocity::solve(depth, ht, Grid2::new(w, h), &self.solver);
        out.push(
            stats_topic(RECON_VELOCITY),
            k,
            stats(
                k,
                &[
                    ("cg_iterations", f64::from(f.report.iterations)),
                    ("cg_relative_residual", f.report.relative_residual),
                    ("converged", f64::from(u8::from(f.report.converged))),
                    ("eq4_residual_rms", f.residual_rms),
                ],
            ),
        );
        self.flows.insert(k, Solved { u: f.u, v: f.v, w: f.w });
    }

    /// Emits frame `k`: the flow solved between k and k + 1 is the flow at k + ½, so frame k
    /// takes the mean of the flows at k − ½ and k + ½ (at the first frame, the one at ½), and
    /// their difference over a frame as its acceleration (one-sided at the ends, zero for a clip
    /// of one frame).
    fn emit(&mut self, k: u32, out: &mut Outbox) {
        let cur = &self.flows[&k];
        let prev = k.checked_sub(1).and_then(|p| self.flows.get(&p));
        let (a, b) = match (prev, self.flows.get(&(k + 1))) {
            (Some(p), _) => (p, cur),
            (None, Some(n)) => (cur, n),
            (None, None) => (cur, cur),
        };
        let mean =
            |x: &[f64], y: &[f64]| x.par_iter().zip(y).map(|(x, y)| (0.5 * (x + y)) as f32).collect::<Vec<f32>>();
        let fps = self.fps;
        let rate =
            |x: &[f64], y: &[f64]| x.par_iter().zip(y).map(|(x, y)| ((y - x) * fps) as f32).collect::<Vec<f32>>();
        let at = prev.unwrap_or(cur);
        let field = Field {
            width: self.size.0,
            height: self.size.1,
            names: ["u", "v", "w", "ax", "ay", "az"].map(String::from).to_vec(),
            planes: vec![
                mean(&at.u, &cur.u),
                mean(&at.v, &cur.v),
                mean(&at.w, &cur.w),
                rate(&a.u, &b.u),
                rate(&a.v, &b.v),
                rate(&a.w, &b.w),
            ],
        };
        out.push(RECON_VELOCITY, k, Artifact::Field(field));
        self.flows.retain(|&f, _| f + 1 >= k);
        self.next_emit = k + 1;
    }
}

impl Stage for VelocityStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        let f = as_field(artifact, topic)?;
        let h = plane(f, "h", topic, frame)?.to_vec();
        if self.heights.is_empty() && self.flows.is_empty() {
            self.size = (f.width, f.height);
        } else if self.size != (f.width, f.height) {
            return Err(StageError::input(
                topic,
                frame,
                format!("is {}x{}, earlier frames {}x{}", f.width, f.height, self.size.0, self.size.1),
            ));
        }
        self.bed.get_or_insert_with(|| velocity::bed_level(&h, self.bed_depth));
        self.heights.insert(frame, h);
        // A frame without its predecessor (a shard's first after frame 0) starts the pairs.
        if let Some(k) = frame.checked_sub(1).filter(|k| self.heights.contains_key(k)) {
            let (a, b) = (&self.heights[&k], &self.heights[&frame]);
            let (depth, ht) = (self.depth(a, b), self.ht(a, b));
            self.solve(k, &depth, &ht, out);
            self.heights.retain(|&f, _| f + 1 >= frame);
        }
        if let Some(k) = frame.checked_sub(2).filter(|k| self.flows.contains_key(k)) {
            self.emit(k, out);
        }
        Ok(())
    }
    fn finish(&mut self, out: &mut Outbox) -> Result<()> {
        let Some((&last, b)) = self.heights.last_key_value() else {
            return Ok(());
        };
        // The last frame: h_t by the backward difference, depth at the frame itself.
        let (depth, ht) = match last.checked_sub(1).and_then(|p| self.heights.get(&p)) {
            Some(a) => (self.depth(b, b), self.ht(a, b)),
            None => (self.depth(b, b), vec![0.0; b.len()]),
        };
        self.heights.clear();
        self.solve(last, &depth, &ht, out);
        for k in self.next_emit..=last {
            if self.flows.contains_key(&k) {
                self.emit(k, out);
            }
        }
        Ok(())
    }
}

/// `volume`: `/recon/height` with `/recon/velocity` → `/recon/volume`.
pub struct VolumeStage {
    radius: f64,
    bed_depth: f64,
    /// The river bed, fixed at the first frame (see [`velocity::bed_level`]).
    bed: Option<f64>,
    sigma: f64,
    layers: volume::Layering,
    join: Join<Field, Field>,
}

/// The layering the scene's `[volume]` asks for, compressed for its `[sph]` water.
pub fn layering(scene: &Scene) -> volume::Layering {
    use crate::scene::Layers;
    let (v, s) = (&scene.volume, &scene.sph);
    match v.layers {
        Layers::Lattice => volume::Layering::Lattice,
        Layers::Even => volume::Layering::Even,
        Layers::Hydrostatic => volume::Layering::Hydrostatic(crate::sim::compression::Compression::new(
            scene.gravity_px(),
            s.speed_of_sound,
            s.gamma,
            2.0 * v.radius,
            s.support_factor,
        )),
    }
}

/// Most volume particles a frame may have (the paper's 352×288 clips: 200–286 thousand; the
/// default scene there: 367 thousand).
pub const MAX_PARTICLES: f64 = 5e7;

/// Bytes a particle takes through the pipeline, roughly (its attributes in the volume, the
/// state and the neighbour lists).
const PARTICLE_BYTES: f64 = 400.0;

impl VolumeStage {
    pub fn new(scene: &Scene) -> Self {
        let v = &scene.volume;
        Self {
            radius: v.radius,
            bed_depth: v.bed_depth,
            bed: None,
            sigma: v.smoothing_radius,
            layers: layering(scene),
            join: Join::new(),
        }
    }
}

impl Stage for VolumeStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        let f = as_field(artifact, topic)?.clone();
        if topic == RECON_HEIGHT {
            // The bed lies under the first frame's heights, whichever frame joins its flow first
            // (a shard's first joined frame is not the run's: src/pipeline/shard.rs).
            if self.bed.is_none() {
                self.bed = Some(velocity::bed_level(plane(&f, "h", RECON_HEIGHT, frame)?, self.bed_depth));
            }
            self.join.left.insert(frame, f);
        } else {
            self.join.right.insert(frame, f);
        }
        let Some((hf, vf)) = self.join.take(frame) else {
            return Ok(());
        };
        if (hf.width, hf.height) != (vf.width, vf.height) {
            return Err(StageError::input(RECON_VELOCITY, frame, format!("does not have the size of {RECON_HEIGHT}")));
        }
        let h = plane(&hf, "h", RECON_HEIGHT, frame)?;
        let mut planes = Vec::with_capacity(6);
        for name in ["u", "v", "w", "ax", "ay", "az"] {
            planes.push(plane(&vf, name, RECON_VELOCITY, frame)?);
        }
        let planes: [&[f32]; 6] = planes.try_into().expect("six planes");
        let (w, hh) = (hf.width as usize, hf.height as usize);
        let spacing = 2.0 * self.radius;
        let bed = self.bed.expect("set by the first height");
        // Refused before anything is allocated: the columns times their layers.
        let top = h.iter().fold(bed, |m, &v| m.max(f64::from(v)));
        let estimate = (w as f64 / spacing).ceil() * (hh as f64 / spacing).ceil() * ((top - bed) / spacing + 2.0);
        if estimate > MAX_PARTICLES {
            return Err(StageError::TooLarge {
                key: "volume.radius",
                detail: format!(
                    "{} px gives about {estimate:.2e} particles for a {w}x{hh} frame ({:.0} GB); vsph takes at most {MAX_PARTICLES:.0e}",
                    self.radius,
                    estimate * PARTICLE_BYTES / 1e9
                ),
            });
        }
        if top - bed > crate::scene::MAX_COLUMN_DEPTH {
            return Err(StageError::TooLarge {
                key: "volume.bed_depth",
                detail: format!(
                    "the water would stand {:.0} px over its bed; vsph takes columns of at most {} px",
                    top - bed,
                    crate::scene::MAX_COLUMN_DEPTH
                ),
            });
        }
        let tops = volume::column_tops(h, planes, w, hh, spacing);
        let columns_x = ((w as f64 / spacing).floor() as usize).max(1);
        let particles = volume::fill(&tops, columns_x, bed, self.radius, self.sigma, self.layers);
        let count = particles.len() as f64;
        out.push(RECON_VOLUME, frame, Artifact::Particles(particles));
        out.push(
            stats_topic(RECON_VOLUME),
            frame,
            stats(frame, &[("particles", count), ("columns", tops.len() as f64), ("bed_z", bed)]),
        );
        Ok(())
    }
}

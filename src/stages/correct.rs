//! The `correct` pipeline stage (paper §5.3): each simulated state `/sph/state` of frame k (after
//! the substeps from k − 1) is coupled to the video's volume particles of the same frame,
//! `/recon/volume` k and its surface `/recon/height` k, in one of two modes (`correct.mode`),
//! and measured against it either way (`/correct/prediction/stats`, [`crate::correct::diagnostics`]).
//!
//! `"nudge"` (the default): the drift and relaxation forces of [`crate::correct::nudge`] for the frame after k,
//! `/correct/nudge` (Field on the column lattice) with `/correct/nudge/stats` (RMS and mean of
//! the height error, CG iterations and residual, the largest forcing); the sph stage applies
//! them (the runner's feedback edge). No particle is replaced; ICP is not run (what it would add
//! there was measured: tests/suite/correct_loop.rs).
//!
//! `"replace"`, the paper's Algorithm 1 lines 12–17:
//!
//! 1. the water around the solids is left to the simulation: video and SPH particles inside a
//!    solid (closer than 2R to a sample) or within `correct.solid_margin` of one horizontally
//!    (the full depth of those columns) take no part, nor do video particles closer than 1.5R
//!    to the water kept there (the seam at about the rest spacing, see [`correct`]); the SPH
//!    ones go on unchanged, as do the
//!    SPH particles at the seam that would be dropped without a video particle taking their
//!    place (the video knows nothing of the solid). Solid particles are never corrected;
//! 2. point-to-plane ICP (eq. 19) aligns them to the SPH fluid particles, whose PCA normals are
//!    the planes — all particles, or with `correct.icp_points = "surface"` only the highest
//!    particle of each 2R column of both (the interior lattice has no planes);
//! 3. the two sets are merged (Fig. 10), pairing the SPH particles with the aligned video
//!    particles: matched pairs become one particle at the video's own position, unmatched SPH
//!    particles near the video are dropped, far ones kept as splash, unmatched video particles
//!    added.
//!
//! The merged fluid is `/correct/state`; the sph stage continues from it (the runner's feedback
//! edge). The first state (the simulation's start, which is the first volume) is not corrected.
//! Output: `/correct/icp` (FrameTransform video → world), `/correct/icp/stats` (iterations, RMS
//! point-to-plane distance before and after, correspondences, condition number), `/correct/state`
//! (PointCloud with kind fluid / splash) and `/correct/state/stats` (counts of each class).

use std::collections::BTreeMap;

use nalgebra::Point3;

use super::interface::{Outbox, Result, Stage, StageError, stats_record};
use crate::artifact::{Artifact, ParticleKind, ParticleSet, RigidTransform};
use crate::correct::diagnostics::Diagnostics;
use crate::correct::icp::{self, IcpParams};
use crate::correct::merge::{MergeCounts, merge};
use crate::correct::nudge::{FrameSurfaces, NudgeParams, nudge};
use crate::log::topics::{
    CORRECT_ICP, CORRECT_NUDGE, CORRECT_PREDICTION, CORRECT_STATE, RECON_HEIGHT, RECON_VOLUME, SPH_STATE,
};
use crate::recon::volume::{LayerTable, Layering, surface_columns};
use crate::scene::{CorrectMode, IcpPoints, MergedVelocity, Scene};
use crate::sim::columns::ColumnLattice;
use crate::sim::grid::clear_of;

/// The largest condition number written to the statistics: an unconstrained direction (a flat
/// layer's in-plane motion) makes it infinite, which JSON cannot carry.
const CONDITION_CAP: f64 = 1e300;

/// What one correction did.
#[derive(Clone, Debug)]
pub struct Correction {
    pub transform: nalgebra::Isometry3<f64>,
    pub report: icp::IcpReport,
    pub counts: MergeCounts,
    /// Fluid particles left as simulated because they are near a solid.
    pub near_solids: usize,
    /// The fluid (and splash) particles that enter the next frame.
    pub state: ParticleSet,
}

/// Correction settings (scene `[correct]` and the particle spacing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CorrectParams {
    pub icp: IcpParams,
    pub icp_points: IcpPoints,
    pub normal_neighbours: usize,
    pub match_radius: f32,
    pub splash_threshold: f32,
    /// Matched pairs take the video's velocity (else the pair's mean).
    pub video_velocity: bool,
    /// Particle spacing 2R: video particles this close to a solid sample are inside it.
    pub spacing: f32,
    /// Horizontal reach of the zone around each solid left to the simulation \[px\].
    pub solid_margin: f32,
    pub mode: CorrectMode,
    pub nudge: NudgeParams,
    /// How the volume stage layers the video's columns: how many particles a depth holds.
    pub layers: Layering,
    /// The knot spacing of the levels' B-spline, in column spacings.
    pub level_smoothing: f32,
}

impl CorrectParams {
    pub fn new(scene: &Scene) -> Self {
        let c = &scene.correct;
        Self {
            icp: IcpParams {
                max_iterations: c.icp_max_iterations,
                tolerance: c.icp_tolerance,
                max_correspondence: c.max_correspondence,
                trim_fraction: c.trim_fraction,
            },
            icp_points: c.icp_points,
            normal_neighbours: c.normal_neighbours as usize,
            match_radius: c.match_radius as f32,
            splash_threshold: c.splash_threshold as f32,
            video_velocity: c.merged_velocity == MergedVelocity::Video,
            spacing: (2.0 * scene.volume.radius) as f32,
            solid_margin: c.solid_margin as f32,
            mode: c.mode,
            nudge: NudgeParams {
                height_relaxation: c.height_relaxation / scene.video.fps,
                velocity_relaxation: c.velocity_relaxation / scene.video.fps,
                solid_margin: c.taper as f32,
                rest_density: scene.sph.rest_density as f32,
                max_acceleration: 0.25 * scene.gravity_px(),
            },
            layers: super::recon::layering(scene),
            level_smoothing: c.level_smoothing as f32,
        }
    }
}

/// Corrects the simulated `state` (fluid, splash and solid particles) against the `video`
/// volume particles of the same frame (see the module doc).
pub fn correct(state: &ParticleSet, video: &ParticleSet, p: &CorrectParams) -> Result<Correction> {
    let kind = |i: usize| state.kind.as_ref().map_or(ParticleKind::Fluid, |k| k[i]);
    let samples: Vec<[f32; 3]> =
        (0..state.len()).filter(|&i| kind(i) == ParticleKind::Solid).map(|i| state.position[i]).collect();
    let zone = SolidZone::new(&samples, p.spacing, p.solid_margin);
    let (kept, fluid): (Vec<usize>, Vec<usize>) =
        (0..state.len()).filter(|&i| kind(i) != ParticleKind::Solid).partition(|&i| zone.contains(state.position[i]));
    let sph = state.select(&fluid);
    // Video particles in the zone, or closer than 1.5R to the water kept there, are left out.
    // Leaving out those closer than 2R, the rest spacing, the demo's box (50 frames of the eq. 1 waves) rode 3.4 px
    // below its uncorrected path on average (largest 5.1 px); at 1.7R 2.3 px (3.9); at 1.5R
    // 1.5 px (2.9), spray at most 24 of 64k particles; at 1.2R the overlap threw 441 (measured).
    // Why is not settled: 8–40 px deep within 30 px of the box the water stood at
    // ρ₀·1.002–1.004 at 2R and 0.997–1.000 at 1.5R, against 1.006–1.007 farther out.
    let zone_water: Vec<[f32; 3]> = kept.iter().map(|&i| state.position[i]).collect();
    let outside: Vec<usize> = clear_of(&zone_water, &video.position, 0.75 * p.spacing)
        .into_iter()
        .filter(|&i| !zone.contains(video.position[i]))
        .collect();
    let video = video.select(&outside);
    if sph.len() < 3 || video.is_empty() {
        return Err(StageError::NothingToCorrect { fluid: sph.len(), video: video.len() });
    }
    let pick = |x: &[[f32; 3]]| -> Vec<[f32; 3]> {
        match p.icp_points {
            IcpPoints::All => x.to_vec(),
            IcpPoints::Surface => icp::surface(x, p.spacing).into_iter().map(|i| x[i]).collect(),
        }
    };
    let (source, target) = (pick(&video.position), pick(&sph.position));
    let normals = icp::normals(&target, p.normal_neighbours)?;
    let (m, report) = icp::align(&source, &target, &normals, &p.icp)?;
    let aligned: Vec<[f32; 3]> = video
        .position
        .iter()
        .map(|&x| {
            let y = m * Point3::from(x.map(f64::from));
            [y.x as f32, y.y as f32, y.z as f32]
        })
        .collect();
    let (mut merged, counts, dropped) =
        merge(&sph, &video, &aligned, p.match_radius, p.splash_threshold, p.video_velocity);
    // The water around the solids goes on as simulated, and so do the dropped SPH particles at
    // its seam that no video particle replaced (the video's were left out there): else the
    // water around a solid drains away through the seam, frame by frame.
    let dropped_at: Vec<[f32; 3]> = dropped.iter().map(|&i| sph.position[i]).collect();
    let mut seam = vec![true; dropped.len()];
    clear_of(&zone_water, &dropped_at, 2.0 * p.spacing).into_iter().for_each(|k| seam[k] = false);
    let restored: Vec<usize> = clear_of(&merged.position, &dropped_at, 0.75 * p.spacing)
        .into_iter()
        .filter(|&k| seam[k])
        .map(|k| dropped[k])
        .collect();
    let near = state.select(&kept);
    let back = sph.select(&restored);
    for set in [&near, &back] {
        merged.id.extend(&set.id);
        merged.position.extend(&set.position);
        merged.velocity.extend(&set.velocity);
        merged
            .acceleration
            .as_mut()
            .expect("set")
            .extend(set.acceleration.clone().unwrap_or(vec![[0.0; 3]; set.len()]));
        merged.kind.as_mut().expect("set").extend(std::iter::repeat_n(ParticleKind::Fluid, set.len()));
    }
    let counts = MergeCounts { dropped: counts.dropped - restored.len(), ..counts };
    Ok(Correction { transform: m, report, counts, near_solids: kept.len() + restored.len(), state: merged })
}

/// Where the correction leaves the water to the simulation: within 2R of a solid sample (inside
/// the solid), and within `margin` of one horizontally — the water a floating solid displaces,
/// lifts and splashes, which the video knows nothing of.
struct SolidZone<'a> {
    samples: &'a [[f32; 3]],
    cell: f32,
    /// Sample indices by horizontal cell.
    cells: std::collections::HashMap<(i64, i64), Vec<usize>>,
    spacing: f32,
    margin: f32,
}

impl<'a> SolidZone<'a> {
    fn new(samples: &'a [[f32; 3]], spacing: f32, margin: f32) -> Self {
        let cell = spacing.max(margin);
        let mut cells: std::collections::HashMap<(i64, i64), Vec<usize>> = std::collections::HashMap::new();
        for (i, s) in samples.iter().enumerate() {
            cells.entry(Self::key(*s, cell)).or_default().push(i);
        }
        Self { samples, cell, cells, spacing, margin }
    }

    fn key(p: [f32; 3], cell: f32) -> (i64, i64) {
        ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64)
    }

    fn contains(&self, x: [f32; 3]) -> bool {
        if self.samples.is_empty() {
            return false;
        }
        let (cx, cy) = Self::key(x, self.cell);
        let (s2, m2) = (self.spacing * self.spacing, self.margin * self.margin);
        (cx - 1..=cx + 1).any(|i| {
            (cy - 1..=cy + 1).any(|j| {
                self.cells.get(&(i, j)).is_some_and(|list| {
                    list.iter().any(|&k| {
                        let s = self.samples[k];
                        let h2 = (x[0] - s[0]).powi(2) + (x[1] - s[1]).powi(2);
                        h2 + (x[2] - s[2]).powi(2) < s2 || h2 < m2
                    })
                })
            })
        })
    }
}

pub struct CorrectStage {
    params: CorrectParams,
    /// Video volumes and simulated states waiting for their partner of the same frame (the
    /// runner may deliver either first: the volume reaches the sph stage before this one).
    volumes: BTreeMap<u32, ParticleSet>,
    states: BTreeMap<u32, ParticleSet>,
    /// The video's height fields (`/recon/height`) of this frame and the one before.
    heights: BTreeMap<u32, crate::artifact::Field>,
    /// The level of the state the simulation went on from, and its frame.
    handed: Option<(u32, Vec<Option<f32>>)>,
    started: bool,
}

impl CorrectStage {
    pub fn new(scene: &Scene) -> Self {
        let params = CorrectParams::new(scene);
        Self {
            params,
            volumes: BTreeMap::new(),
            states: BTreeMap::new(),
            heights: BTreeMap::new(),
            handed: None,
            started: false,
        }
    }

    fn emit(frame: u32, c: &Correction, out: &mut Outbox) {
        let (t, q) = (c.transform.translation.vector, c.transform.rotation.coords);
        out.push(
            CORRECT_ICP,
            frame,
            Artifact::Transform(RigidTransform {
                parent: crate::log::topics::WORLD_FRAME_ID.into(),
                child: "video".into(),
                translation: [t.x, t.y, t.z],
                rotation: [q.x, q.y, q.z, q.w],
            }),
        );
        let r = &c.report;
        let icp_stats = [
            ("iterations", f64::from(r.iterations)),
            ("rms_before_px", r.rms_before),
            ("rms_after_px", r.rms_after),
            ("correspondences", r.correspondences as f64),
            ("condition_number", r.condition_number.min(CONDITION_CAP)),
            ("converged", f64::from(u8::from(r.converged))),
            ("rotation_rad", c.transform.rotation.angle()),
            ("translation_px", t.norm()),
        ];
        out.push(format!("{CORRECT_ICP}/stats"), frame, stats_record(frame, &icp_stats));
        let n = &c.counts;
        let counts = [
            ("particles", c.state.len() as f64),
            ("matched", n.matched as f64),
            ("dropped", n.dropped as f64),
            ("added", n.added as f64),
            ("splash", n.splash as f64),
            ("near_solids", c.near_solids as f64),
        ];
        out.push(CORRECT_STATE, frame, Artifact::Particles(c.state.clone()));
        out.push(format!("{CORRECT_STATE}/stats"), frame, stats_record(frame, &counts));
    }
}

impl Stage for CorrectStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        if topic == RECON_HEIGHT {
            let Artifact::Field(f) = artifact else { return Err(StageError::wrong_kind(topic, "a field")) };
            self.heights.insert(frame, f.clone());
            return Ok(());
        }
        let Artifact::Particles(p) = artifact else {
            return Err(StageError::wrong_kind(topic, "particles"));
        };
        if topic == SPH_STATE && !std::mem::replace(&mut self.started, true) {
            return Ok(()); // the simulation's start is the first volume itself
        }
        let (mine, other) = if topic == RECON_VOLUME {
            (&mut self.volumes, &mut self.states)
        } else {
            (&mut self.states, &mut self.volumes)
        };
        let Some(partner) = other.remove(&frame) else {
            mine.insert(frame, p.clone());
            return Ok(());
        };
        let (state, video) = if topic == SPH_STATE { (p, &partner) } else { (&partner, p) };
        let lattice = ColumnLattice::of(&video.position, self.params.spacing)
            .ok_or_else(|| StageError::input(RECON_VOLUME, frame, "has no particles"))?
            .smoothed(self.params.level_smoothing);
        let spacing = f64::from(self.params.spacing);
        let columns_of = |f: &crate::artifact::Field| -> Result<Vec<([f64; 2], f64)>> {
            let h = f.plane("h").ok_or_else(|| StageError::MissingPlane {
                topic: RECON_HEIGHT.into(),
                frame,
                plane: "h".into(),
                available: f.names.join(", "),
            })?;
            Ok(surface_columns(h, f.width as usize, f.height as usize, spacing))
        };
        let Some(now) = self.heights.get(&frame) else {
            return Err(StageError::input(
                RECON_HEIGHT,
                frame,
                "is missing (the correct stage reads the video's surface from it)",
            ));
        };
        let columns = columns_of(now)?;
        let before = frame.checked_sub(1).and_then(|k| self.heights.get(&k)).map(columns_of).transpose()?;
        let bed = video.position.iter().map(|x| x[2]).fold(f32::MAX, f32::min);
        let (layers, radius) = (self.params.layers, f64::from(self.params.spacing) / 2.0);
        // Per column, the particles its surface holds over the bed.
        let held = |c: &[([f64; 2], f64)]| -> Vec<([f64; 2], f64)> {
            let table = LayerTable::for_tops(layers, radius, f64::from(bed), c.iter().map(|&(_, h)| h));
            c.iter().map(|&(a, h)| (a, table.gaps((h - f64::from(bed)).max(0.0)) + 1.0)).collect()
        };
        let held_now = held(&columns);
        let before = before.map(|c| lattice.level(&held(&c), bed));
        let surfaces = FrameSurfaces::new(state, lattice.level(&held_now, bed), lattice, bed, &self.params.nudge);
        let d = Diagnostics::measure(
            state,
            video,
            &surfaces,
            before.as_deref(),
            self.handed.as_ref().filter(|(k, _)| k + 1 == frame).map(|(_, l)| l.as_slice()),
            &columns,
            held_now.iter().map(|(_, n)| n).sum(),
            self.params.splash_threshold,
        );
        out.push(format!("{CORRECT_PREDICTION}/stats"), frame, stats_record(frame, &d.values()));
        self.heights.retain(|&k, _| k >= frame);
        match self.params.mode {
            CorrectMode::Replace => {
                let c = correct(state, video, &self.params)?;
                self.handed = Some((frame, surfaces.lattice.level_of(&c.state.position, bed)));
                Self::emit(frame, &c, out);
            }
            CorrectMode::Nudge => {
                self.handed = Some((frame, surfaces.simulated.clone()));
                let n = nudge(state, &surfaces, video, bed, &self.params.nudge);
                let largest = n.field.planes[0].iter().chain(&n.field.planes[1]).fold(0.0f32, |m, a| m.max(a.abs()));
                let stats = [
                    ("error_rms_px", n.error_rms),
                    ("error_mean_px", n.error_mean),
                    ("cg_iterations", f64::from(n.solve.iterations)),
                    ("cg_relative_residual", n.solve.relative_residual),
                    ("max_acceleration", f64::from(largest)),
                ];
                out.push(CORRECT_NUDGE, frame, Artifact::Field(n.field));
                out.push(format!("{CORRECT_NUDGE}/stats"), frame, stats_record(frame, &stats));
            }
        }
        // Volumes of frames the simulation skipped (its first) are not waited for.
        self.volumes.retain(|&k, _| k > frame);
        Ok(())
    }
}

//! The `sph` pipeline stage (paper §5.1, Algorithm 1 lines 1–11): the simulation starts from the
//! first frame's volume particles, and every later volume message advances it by one video
//! frame, 1/(fps·dt) substeps, after which the state is logged (`/sph/state`, PointCloud: id,
//! position, velocity, density, pressure, kind) with statistics (`/sph/state/stats`).
//!
//! With correction on, each `/correct/state` (`correct.mode = "replace"`: the frame's particles
//! merged with the video's, Algorithm 1 lines 12–17) replaces the fluid particles before the next
//! frame, the solids keeping their own state; each `/correct/nudge` (`"nudge"`) is the column
//! forcing of the next frame's substeps ([`ColumnForcing`], on the column lattice of the first
//! volume).
//!
//! With `sph.region = "solids"` only the water within `sph.region_margin` kernel supports of a
//! solid's footprint is simulated ([`RegionRun`]: a band 2h wide around it moves on the video's
//! path, the rest of `/sph/state` is the frame's volume with kind `Video`, and the simulated
//! surface is blended into the video's over 2h inside the region's edge); `/sph/state/stats`
//! then logs `region_simulated`, `region_band`, `region_spray`, `region_added` and
//! `region_dropped`.
//!
//! The solids displace the first volume's water, and what their clearance takes beyond that is
//! laid back beside them ([`crate::sim::placement`]); the first frame's `/sph/state/stats` logs
//! `solids_displaced`, `solids_cleared` and `clearance_restored`.
//!
//! Diagnostics of the coupling, per frame: in `/sph/state/stats` `probe_pressure_ratio`, the
//! mean of p/(ρ₀·g·d) over the particles deeper than 2h within 2R of a probe axis (the domain's centre
//! without solids, else the first of its quarter points clear of them by 4h; d below the
//! column's surface by [`SurfaceGauge`]); in `/sph/solid/<name>/stats` `water_level_px` (the
//! water around the solid by volume, [`SurfaceGauge::ring_volume_level`], over a ring from h to
//! 3h beyond the solid's reach), `video_level_px` (the same of the frame's volume particles:
//! the video's water there), `draft_px` (that level minus the solid's lowest point),
//! `submerged_fraction`, `fluid_fz_over_weight` (the vertical force of the fluid, averaged over
//! the frame's substeps, over the solid's weight, the other solids' push left out),
//! `water_nearby` (fluid particles within 4h of a sample) and, in a scene of several solids,
//! `contact_fx_n` … `contact_fz_n` (the other solids' push, [`crate::sim::fluid`]'s contact, in
//! newtons, averaged over the frame).
//!
//! The domain is the box around the first volume (its columns R inside the walls, the bed R
//! below the lowest particle; the top is open). Every frame the time step is checked against
//! the time-step bounds at the frame's fastest particle ([`crate::scene::StepBounds`]: acoustic,
//! viscous and force): with
//! `sph.on_cfl_violation = "substep"` the frame is split into more, equal substeps so frame
//! boundaries stay on video time; with `"error"` the run stops naming the bound. A NaN or a
//! particle faster than `sph.max_speed` stops the run with the frame and the particle id.

use super::interface::{Outbox, Result, Stage, StageError, stats_record};
use crate::artifact::{Artifact, ParticleKind, ParticleSet, RigidTransform};
use crate::ids;
use crate::log::topics::{CORRECT_NUDGE, CORRECT_STATE, RECON_VOLUME, SPH_SOLID_PREFIX, SPH_STATE};
use crate::scene::{Boundary, OnCflViolation, Scene, SphRegion, StepBounds};
use crate::sim::columns::ColumnLattice;
use crate::sim::entry::{self, Waiting};
use crate::sim::fluid::{Fluid, FluidParams, FluidState, Water};
use crate::sim::forcing::ColumnForcing;
use crate::sim::gauge::{SurfaceGauge, horizontal_reach, submerged_fraction};
use crate::sim::grid::{bounds, clear_of};
use crate::sim::placement::{Placement, place};
use crate::sim::region::{Region, RegionRun};
use crate::sim::solid::RigidBody;

pub struct SphStage {
    scene: Scene,
    fluid: Option<Fluid>,
    /// The first volume's column lattice, for the nudge's forcing.
    lattice: Option<ColumnLattice>,
    /// Each solid's force (gravity included) and the other solids' push in it, averaged over
    /// the last frame's substeps.
    mean_force: Vec<[nalgebra::Vector3<f64>; 2]>,
    last_frame: u32,
    /// The first frame and what its solids took from the water (logged with that frame).
    start: Option<(u32, Placement)>,
    /// `sph.region = "solids"`: the simulated region and the video's water around it.
    region: Option<RegionRun>,
    /// The last volume's particles: the video's water, for the level around each solid (kept
    /// only when the scene has solids).
    video: Vec<[f32; 3]>,
    /// The solids that enter later (`enter_time`), in scene order.
    waiting: Vec<Waiting>,
    /// The scene index of each of the fluid's bodies (their particle ids name it).
    scene_index: Vec<usize>,
    /// The bodies that entered during the last frame, and the fluid particles each displaced.
    entered: Vec<(usize, usize)>,
}

impl SphStage {
    pub fn new(scene: &Scene) -> Self {
        Self {
            scene: scene.clone(),
            fluid: None,
            lattice: None,
            mean_force: Vec::new(),
            last_frame: 0,
            start: None,
            region: None,
            video: Vec::new(),
            waiting: Vec::new(),
            scene_index: Vec::new(),
            entered: Vec::new(),
        }
    }

    /// Lets in the waiting solids present by `time` \[s\] ([`crate::sim::entry`]).
    fn admit(&mut self, time: f64) {
        let fluid = self.fluid.as_mut().expect("started");
        for e in entry::admit(&mut self.waiting, fluid, time) {
            self.scene_index.push(e.index);
            self.entered.push((e.body, e.displaced));
            if let Some(region) = self.region.as_mut() {
                region.displace(e.displaced);
            }
        }
    }

    /// The region of interest's extent for the fluid's kernel support h: the scene's margin
    /// \[h\], a band of 2h and a blend of 2h (at most half the margin).
    fn region(&self, h: f32) -> Region {
        let margin = self.scene.sph.region_margin as f32 * h;
        Region { margin, band: 2.0 * h, blend: (2.0 * h).min(margin / 2.0) }
    }

    /// The water to log: the fluid's particles, or with a region of interest its simulated
    /// particles (blended at its edge) and the video's beyond it (kind `Video`).
    fn water(&self, fluid: &Fluid) -> ParticleSet {
        let st = &fluid.state;
        let Some(region) = &self.region else {
            return ParticleSet {
                id: st.id.clone(),
                position: st.position.clone(),
                velocity: st.velocity.clone(),
                acceleration: Some(st.acceleration.clone()),
                density: Some(st.density.clone()),
                pressure: Some(st.pressure.clone()),
                kind: Some(vec![ParticleKind::Fluid; st.len()]),
            };
        };
        let (simulated, shifts, beyond) = region.logged(st);
        let video = region.video();
        let n = simulated.len() + beyond.len();
        let mut set = ParticleSet {
            id: Vec::with_capacity(n),
            position: Vec::with_capacity(n),
            velocity: Vec::with_capacity(n),
            acceleration: Some(Vec::with_capacity(n)),
            density: Some(Vec::with_capacity(n)),
            pressure: Some(Vec::with_capacity(n)),
            kind: Some(Vec::with_capacity(n)),
        };
        let video_acc = |j: usize| video.acceleration.as_ref().map_or([0.0; 3], |a| a[j]);
        let rho0 = fluid.params.rest_density;
        let rows = simulated.iter().zip(&shifts).map(|(&i, &dz)| {
            let x = st.position[i];
            let row = (st.velocity[i], st.acceleration[i], st.density[i], st.pressure[i], ParticleKind::Fluid);
            (st.id[i], [x[0], x[1], x[2] + dz], row)
        });
        let rows = rows.chain(beyond.iter().map(|&j| {
            let row = (video.velocity[j], video_acc(j), rho0, 0.0, ParticleKind::Video);
            (ids::prescribed(j), region.logged_video()[j], row)
        }));
        for (id, x, (v, a, rho, p, kind)) in rows {
            set.id.push(id);
            set.position.push(x);
            set.velocity.push(v);
            set.acceleration.as_mut().expect("set").push(a);
            set.density.as_mut().expect("set").push(rho);
            set.pressure.as_mut().expect("set").push(p);
            set.kind.as_mut().expect("set").push(kind);
        }
        set
    }

    /// The simulation started from the first volume: the fluid with the solids present from
    /// the start, what they took from the water, the solids that wait, and the present ones'
    /// scene indices.
    fn start(&self, p: &ParticleSet, frame: u32) -> Result<(Fluid, Placement, Vec<Waiting>, Vec<usize>)> {
        if p.is_empty() {
            return Err(StageError::input(RECON_VOLUME, frame, "has no particles to start the simulation from"));
        }
        let sph = &self.scene.sph;
        let radius = self.scene.volume.radius as f32;
        let (lo, hi) = bounds(&p.position);
        let domain =
            ([lo[0] - radius, lo[1] - radius, lo[2] - radius], [hi[0] + radius, hi[1] + radius, hi[2] + radius]);
        let params = fluid_params(&self.scene, domain);
        let (spacing, rho0, mass) = (f64::from(params.spacing), f64::from(params.rest_density), params.mass);
        // The solids present now start their clocks; those that enter later wait, in the order
        // of their times.
        let now = f64::from(frame) / self.scene.video.fps;
        let (mut waiting, mut present) = (Vec::new(), Vec::new());
        for (index, spec) in super::solid_specs(&self.scene)?.iter().enumerate() {
            let mut body = RigidBody::sample(spec, spacing, rho0, mass);
            check_over_water(&body, domain)?;
            if entry::present(spec.enter_time, now) {
                body.start_at(now);
                present.push((index, body));
            } else {
                waiting.push(Waiting { index, time: spec.enter_time, body });
            }
        }
        waiting.sort_by(|a, b| a.time.total_cmp(&b.time));
        let (present_index, bodies): (Vec<usize>, Vec<RigidBody>) = present.into_iter().unzip();
        // The solids displace the water; what their clearance takes is laid back beside them.
        let mut placed = place(p, &bodies, params.spacing, 4.0 * params.kernels.h);
        let state = FluidState::with_ids(
            std::mem::take(&mut placed.id),
            std::mem::take(&mut placed.position),
            std::mem::take(&mut placed.velocity),
        );
        let mut fluid = Fluid::new(params, state);
        fluid.bodies = bodies;
        fluid.contact_beta = sph.contact_beta as f32;
        fluid.contact_distance = (sph.contact_distance * self.scene.volume.radius) as f32;
        fluid.update_density();
        Ok((fluid, placed, waiting, present_index))
    }

    /// Substeps for one frame: 1/(fps·dt), more if the time step breaks a stability bound.
    fn substeps(&self, fluid: &Fluid, frame: u32) -> Result<u32> {
        let sph = &self.scene.sph;
        let frame_time = 1.0 / self.scene.video.fps;
        let h = f64::from(fluid.params.kernels.h);
        let vmax = f64::from(fluid.max_speed());
        let n = (frame_time / sph.dt).round().max(1.0);
        let Some((which, bound)) =
            StepBounds::new(h, sph.speed_of_sound, vmax, sph.viscosity, self.scene.gravity_px()).tightest()
        else {
            return Ok(n as u32);
        };
        if sph.dt <= bound {
            return Ok(n as u32);
        }
        let which = format!("{} = {bound:.3e} s", which.formula());
        match sph.on_cfl_violation {
            OnCflViolation::Error => {
                Err(StageError::Numerics { frame, problem: format!("sph.dt = {} exceeds {which}", sph.dt) })
            }
            OnCflViolation::Substep => Ok((frame_time / bound).ceil().max(n) as u32),
        }
    }

    fn emit(&self, frame: u32, out: &mut Outbox) -> Result<()> {
        let fluid = self.fluid.as_ref().expect("started");
        let st = &fluid.state;
        let rho0 = fluid.params.rest_density;
        let (mut ke, mut err_sum, mut err_max) = (0.0f64, 0.0f64, 0.0f64);
        // Kinetic energy in joules: mass ρ₀-calibrated per px³, lengths in px.
        let mpp = self.scene.video.metres_per_pixel;
        let joules_per_unit = mpp.powi(5);
        for i in 0..st.len() {
            let v = st.velocity[i];
            ke += 0.5
                * f64::from(fluid.params.mass)
                * f64::from(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                * joules_per_unit;
            let e = f64::from((st.density[i] - rho0).abs() / rho0);
            err_sum += e;
            err_max = err_max.max(e);
        }
        let vmax = fluid.max_speed();
        let cfl = f64::from(vmax + fluid.params.speed_of_sound) * self.scene.sph.dt / f64::from(fluid.params.kernels.h);
        let mut set = self.water(fluid);
        // The solids' samples follow, with their ids (crate::ids).
        for (bi, body) in fluid.bodies.iter().enumerate() {
            let n = body.offsets.len();
            set.id.extend((0..n).map(|k| ids::solid_sample(self.scene_index[bi], k)));
            set.position.extend(body.points());
            set.velocity.extend(body.point_velocities());
            set.acceleration.as_mut().expect("set").extend(std::iter::repeat_n([0.0; 3], n));
            set.density.as_mut().expect("set").extend(std::iter::repeat_n(rho0, n));
            set.pressure.as_mut().expect("set").extend(std::iter::repeat_n(0.0, n));
            set.kind.as_mut().expect("set").extend(std::iter::repeat_n(ParticleKind::Solid, n));
        }
        out.push(SPH_STATE, frame, Artifact::Particles(set));
        let gauge = SurfaceGauge::new(&st.position, fluid.params.spacing);
        // The video's water, for the level around each solid (none without solids).
        let video_gauge = SurfaceGauge::new(&self.video, fluid.params.spacing);
        let mut values = vec![
            ("particles", st.len() as f64),
            ("max_speed", f64::from(vmax)),
            ("mean_density_error", err_sum / st.len().max(1) as f64),
            ("max_density_error", err_max),
            ("kinetic_energy_j", ke),
            ("cfl", cfl),
            ("probe_pressure_ratio", probe_pressure_ratio(fluid, &gauge)),
            ("neighbour_list_builds", fluid.list_builds() as f64),
        ];
        if let Some(r) = &self.region {
            let c = r.counts;
            values.extend([
                ("region_simulated", c.simulated as f64),
                ("region_band", c.band as f64),
                ("region_spray", c.spray as f64),
                ("region_added", c.added as f64),
                ("region_dropped", c.dropped as f64),
            ]);
        }
        if let Some((first, placed)) = &self.start
            && *first == frame
            && !fluid.bodies.is_empty()
        {
            values.extend([
                ("solids_displaced", placed.displaced as f64),
                ("solids_cleared", placed.cleared as f64),
                ("clearance_restored", placed.restored as f64),
            ]);
        }
        let stats = stats_record(frame, &values);
        out.push(format!("{SPH_STATE}/stats"), frame, stats);
        for (bi, body) in fluid.bodies.iter().enumerate() {
            let topic = format!("{SPH_SOLID_PREFIX}{}", body.name);
            let q = body.orientation.coords;
            out.push(
                topic.clone(),
                frame,
                Artifact::Transform(RigidTransform {
                    parent: crate::log::topics::WORLD_FRAME_ID.into(),
                    child: body.name.clone(),
                    translation: body.position.into(),
                    rotation: [q.x, q.y, q.z, q.w],
                }),
            );
            // Force in newtons and torque in N·m (masses are ρ₀ per px³ times px³, lengths px).
            let mpp = self.scene.video.metres_per_pixel;
            let (v, w, f, t) =
                (body.velocity, body.angular_velocity, body.force * mpp.powi(4), body.torque * mpp.powi(5));
            let [force, push] = self.mean_force.get(bi).copied().unwrap_or([body.force, body.contact_force]);
            let solid = solid_diagnostics(fluid, body, force - push, [&gauge, &video_gauge]);
            let mut values = vec![
                ("x_px", body.position.x),
                ("y_px", body.position.y),
                ("z_px", body.position.z),
                ("water_level_px", solid.level),
                ("video_level_px", solid.video_level),
                ("draft_px", solid.draft),
                ("submerged_fraction", solid.submerged),
                ("fluid_fz_over_weight", solid.force_ratio),
                ("water_nearby", solid.nearby),
                ("vx", v.x),
                ("vy", v.y),
                ("vz", v.z),
                ("wx", w.x),
                ("wy", w.y),
                ("wz", w.z),
                ("fx_n", f.x),
                ("fy_n", f.y),
                ("fz_n", f.z),
                ("tx_nm", t.x),
                ("ty_nm", t.y),
                ("tz_nm", t.z),
            ];
            if self.scene.solids.len() > 1 {
                let f = push * mpp.powi(4);
                values.extend([("contact_fx_n", f.x), ("contact_fy_n", f.y), ("contact_fz_n", f.z)]);
            }
            if let Some(&(_, displaced)) = self.entered.iter().find(|e| e.0 == bi) {
                values.push(("entered_displaced", displaced as f64));
            }
            out.push(format!("{topic}/stats"), frame, stats_record(frame, &values));
        }
        // A solid yet to enter has no pose: its stats say so.
        for w in &self.waiting {
            let topic = format!("{SPH_SOLID_PREFIX}{}/stats", w.body.name);
            out.push(topic, frame, stats_record(frame, &[("entered", 0.0), ("enter_time_s", w.time)]));
        }
        Ok(())
    }

    /// Advances the simulation by one video frame, checking for blow-up after every substep.
    fn advance(&mut self, frame: u32) -> Result<()> {
        let n = self.substeps(self.fluid.as_ref().expect("started"), frame)?;
        let dt = (1.0 / (self.scene.video.fps * f64::from(n))) as f32;
        let max_speed = self.scene.sph.max_speed as f32;
        let fluid = self.fluid.as_mut().expect("started");
        self.mean_force = vec![[nalgebra::Vector3::zeros(); 2]; fluid.bodies.len()];
        if fluid.state.is_empty() {
            // A region of interest with no solids: the water is the video's, nothing to step.
            return Ok(());
        }
        for _ in 0..n {
            if crate::stop::requested() {
                return Err(StageError::Interrupted);
            }
            fluid.step(dt);
            for (sum, b) in self.mean_force.iter_mut().zip(&fluid.bodies) {
                sum[0] += b.force / f64::from(n);
                sum[1] += b.contact_force / f64::from(n);
            }
            let bad = fluid.state.velocity.iter().position(|v| {
                let s2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                !s2.is_finite() || s2 > max_speed * max_speed
            });
            if let Some(i) = bad {
                let v = fluid.state.velocity[i];
                return Err(StageError::Numerics {
                    frame,
                    problem: format!(
                        "the simulation blew up: particle id {} has velocity {v:?} (sph.max_speed = {max_speed} px/s)",
                        fluid.state.id[i]
                    ),
                });
            }
            // A solid shot away (a box of 1e-3 water's density once left at 1e27 px, then NaN,
            // with every fluid particle finite) is a blow-up too.
            let fast = |v: &nalgebra::Vector3<f64>| !v.iter().all(|x| x.is_finite()) || v.norm() > f64::from(max_speed);
            if let Some(b) =
                fluid.bodies.iter().find(|b| fast(&b.velocity) || !b.position.iter().all(|x| x.is_finite()))
            {
                return Err(StageError::Numerics {
                    frame,
                    problem: format!(
                        "the simulation blew up: solid `{}` has velocity {:?} px/s at {:?} px (sph.max_speed = {max_speed} px/s)",
                        b.name,
                        b.velocity.as_slice(),
                        b.position.as_slice()
                    ),
                });
            }
        }
        Ok(())
    }
}

/// The scene's `[sph]` water.
pub fn water(s: &crate::scene::Sph) -> Water {
    Water {
        rest_density: s.rest_density as f32,
        speed_of_sound: s.speed_of_sound as f32,
        gamma: s.gamma as f32,
        viscosity: s.viscosity as f32,
    }
}

/// The fluid's parameters for `scene` in the box `domain` \[px\]: the one place the scene's
/// `[sph]` and `[volume]` become [`FluidParams`] (the sph stage and `vsph bench sph`).
pub fn fluid_params(scene: &Scene, domain: ([f32; 3], [f32; 3])) -> FluidParams {
    let sph = &scene.sph;
    let gravity = sph.gravity.map(|g| (g / scene.video.metres_per_pixel) as f32);
    let mut params = FluidParams::new(
        2.0 * scene.volume.radius as f32,
        sph.support_factor as f32,
        water(sph),
        gravity,
        domain,
        (sph.wall_stiffness as f32, sph.wall_damping as f32),
    );
    params.wall_particles = sph.boundary == Boundary::Particles;
    params
}

impl Stage for SphStage {
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        if topic == CORRECT_NUDGE {
            let Artifact::Field(f) = artifact else { return Err(StageError::wrong_kind(topic, "a field")) };
            let (fluid, lattice) = match (self.fluid.as_mut(), self.lattice) {
                (Some(fl), Some(l)) => (fl, l),
                _ => return Err(StageError::input(topic, frame, "came before the simulation started")),
            };
            if (f.width as usize, f.height as usize) != (lattice.dims[0], lattice.dims[1]) {
                let (w, h) = (lattice.dims[0], lattice.dims[1]);
                let problem = format!("is a {}×{} field for a {w}×{h} column lattice", f.width, f.height);
                return Err(StageError::input(topic, frame, problem));
            }
            let plane = |name: &str| {
                f.plane(name).map(<[f32]>::to_vec).ok_or_else(|| StageError::MissingPlane {
                    topic: topic.into(),
                    frame,
                    plane: name.into(),
                    available: f.names.join(", "),
                })
            };
            fluid.forcing = Some(ColumnForcing {
                lattice,
                ax: plane("ax")?,
                ay: plane("ay")?,
                ux: plane("ux")?,
                uy: plane("uy")?,
                div: plane("div")?,
                floor: fluid.params.domain_lo[2],
            });
            return Ok(());
        }
        let Artifact::Particles(p) = artifact else {
            return Err(StageError::wrong_kind(topic, "particles"));
        };
        if topic == CORRECT_STATE {
            // Algorithm 1: the corrected particles continue the simulation; the solids go on.
            let fluid = self
                .fluid
                .as_mut()
                .ok_or_else(|| StageError::input(topic, frame, "came before the simulation started"))?;
            fluid.state = FluidState::with_ids(p.id.clone(), p.position.clone(), p.velocity.clone());
            fluid.update_density();
            return Ok(());
        }
        let frame_time = (1.0 / self.scene.video.fps) as f32;
        if !self.scene.solids.is_empty() {
            self.video.clone_from(&p.position);
        }
        if self.fluid.is_none() {
            let (mut fluid, placed, waiting, scene_index) = self.start(p, frame)?;
            (self.waiting, self.scene_index) = (waiting, scene_index);
            self.lattice = ColumnLattice::of(&p.position, 2.0 * self.scene.volume.radius as f32);
            if let (SphRegion::Solids, Some(lattice)) = (self.scene.sph.region, self.lattice) {
                let region = self.region(fluid.params.kernels.h);
                self.region = Some(RegionRun::start(region, lattice, &mut fluid, (p, placed.displaced), frame_time));
                fluid.update_density();
            }
            self.fluid = Some(fluid);
            self.start = Some((frame, placed));
        } else {
            if let (Some(region), Some(fluid)) = (self.region.as_mut(), self.fluid.as_mut()) {
                region.next_frame(fluid, p, frame.saturating_sub(self.last_frame).max(1) as f32 * frame_time);
            }
            self.entered.clear();
            for k in self.last_frame..frame {
                self.admit(f64::from(k) / self.scene.video.fps);
                self.advance(frame)?;
            }
            // A solid due at this frame's time is in its log.
            self.admit(f64::from(frame) / self.scene.video.fps);
        }
        self.last_frame = frame;
        self.emit(frame, out)
    }
}

/// A solid's coupling figures (see the module doc).
struct SolidDiagnostics {
    level: f64,
    /// The video's level over the same ring, from the frame's volume particles.
    video_level: f64,
    draft: f64,
    submerged: f64,
    force_ratio: f64,
    nearby: f64,
}

fn solid_diagnostics(
    fluid: &Fluid,
    body: &RigidBody,
    force: nalgebra::Vector3<f64>,
    [gauge, video]: [&SurfaceGauge; 2],
) -> SolidDiagnostics {
    let (s, h) = (fluid.params.spacing, fluid.params.kernels.h);
    let points = body.points();
    let centre = [body.position.x as f32, body.position.y as f32];
    let reach = horizontal_reach(&points, centre, s);
    let ring = |g: &SurfaceGauge| g.ring_volume_level(centre, reach + h, reach + 3.0 * h, 2.0 * h);
    let (level, video_level) = (ring(gauge), ring(video));
    let bottom = points.iter().map(|p| p[2]).fold(f32::MAX, f32::min) - s / 2.0;
    let weight = body.mass * -f64::from(fluid.params.gravity[2]);
    let fluid_fz = force.z + weight;
    let nearby = fluid.state.len() - clear_of(&points, &fluid.state.position, 4.0 * h).len();
    SolidDiagnostics {
        level: level.map_or(f64::NAN, f64::from),
        video_level: video_level.map_or(f64::NAN, f64::from),
        draft: level.map_or(f64::NAN, |l| f64::from(l - bottom)),
        submerged: level.map_or(0.0, |l| f64::from(submerged_fraction(&points, l, s))),
        force_ratio: if weight > 0.0 { fluid_fz / weight } else { 0.0 },
        nearby: nearby as f64,
    }
}

/// The probe column's mean p/(ρ₀·g·d) below 2h (see the module doc); 0 where it has no water
/// that deep.
fn probe_pressure_ratio(fluid: &Fluid, gauge: &SurfaceGauge) -> f64 {
    let (p, st) = (&fluid.params, &fluid.state);
    let (lo, hi) = (p.domain_lo, p.domain_hi);
    let at = |fx: f32, fy: f32| [lo[0] + fx * (hi[0] - lo[0]), lo[1] + fy * (hi[1] - lo[1]), 0.0];
    let samples: Vec<[f32; 3]> = fluid.bodies.iter().flat_map(RigidBody::points).map(|q| [q[0], q[1], 0.0]).collect();
    let candidates = [at(0.5, 0.5), at(0.25, 0.25), at(0.75, 0.25), at(0.25, 0.75), at(0.75, 0.75)];
    let clear = clear_of(&samples, &candidates, 4.0 * p.kernels.h);
    let Some(&first) = clear.first() else { return 0.0 };
    let axis = candidates[first];
    let Some(surface) = gauge.height(axis[0], axis[1]) else { return 0.0 };
    let g = -p.gravity[2];
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (x, pr) in st.position.iter().zip(&st.pressure) {
        let d = surface - x[2];
        if (x[0] - axis[0]).hypot(x[1] - axis[1]) <= p.spacing && d > 2.0 * p.kernels.h {
            sum += f64::from(*pr / (p.rest_density * g * d));
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}
/// Refuses a solid that misses the water's box sideways or lies wholly below it: nothing
/// (no wall, no water) would hold it, and it would fall without end.
fn check_over_water(body: &RigidBody, domain: ([f32; 3], [f32; 3])) -> Result<()> {
    let (lo, hi) = bounds(&body.points());
    let (wlo, whi) = domain;
    let misses = |k: usize| hi[k] < wlo[k] || lo[k] > whi[k];
    if !(misses(0) || misses(1) || hi[2] < wlo[2]) {
        return Ok(());
    }
    Err(StageError::SolidOutsideWater {
        name: body.name.clone(),
        x: [lo[0], hi[0]],
        y: [lo[1], hi[1]],
        z: [lo[2], hi[2]],
        water_x: [wlo[0], whi[0]],
        water_y: [wlo[1], whi[1]],
        water_z: wlo[2],
    })
}

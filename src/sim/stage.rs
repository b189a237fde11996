//! The `sph` pipeline stage (paper §5.1, Algorithm 1 lines 1–11): the simulation starts from the
//! first frame's volume particles, and every later volume message advances it by one video
//! frame, 1/(fps·dt) substeps, after which the state is logged (`/sph/state`, PointCloud: id,
//! position, velocity, density, pressure, kind) with statistics (`/sph/state/stats`).
//!
//! With correction on, each `/correct/state` (the frame's particles merged with the video's,
//! Algorithm 1 lines 12–17) replaces the fluid particles before the next frame; the solids
//! keep their own state.
//!
//! The domain is the box around the first volume (its columns R inside the walls, the bed R
//! below the lowest particle; the top is open). Every frame the time step is checked against
//! the acoustic bound 0.4·h/(c_s + |v|max) and the viscous bound 0.125·h²/ν: with
//! `sph.on_cfl_violation = "substep"` the frame is split into more, equal substeps so frame
//! boundaries stay on video time; with `"error"` the run stops naming the bound. A NaN or a
//! particle faster than `sph.max_speed` stops the run with the frame and the particle id.

use anyhow::{Result, anyhow, bail};

use super::fluid::{Fluid, FluidParams, FluidState, Water};
use super::grid::{bounds, clear_of};
use super::solid::RigidBody;
use crate::artifact::{Artifact, ParticleKind, ParticleSet, RigidTransform};
use crate::log::topics::{CORRECT_STATE, RECON_VOLUME, SPH_SOLID_PREFIX, SPH_STATE};
use crate::pipeline::stage::{Outbox, Stage, stats_record};
use crate::scene::{Boundary, OnCflViolation, Scene};

pub struct SphStage {
    scene: Scene,
    fluid: Option<Fluid>,
    last_frame: u32,
}

impl SphStage {
    pub fn new(scene: &Scene) -> Self {
        Self { scene: scene.clone(), fluid: None, last_frame: 0 }
    }

    fn start(&self, p: &ParticleSet) -> Result<Fluid> {
        if p.is_empty() {
            bail!("{RECON_VOLUME}: no particles to start the simulation from");
        }
        let sph = &self.scene.sph;
        let radius = self.scene.volume.radius as f32;
        let (lo, hi) = bounds(&p.position);
        let domain =
            ([lo[0] - radius, lo[1] - radius, lo[2] - radius], [hi[0] + radius, hi[1] + radius, hi[2] + radius]);
        let mpp = self.scene.video.metres_per_pixel;
        let gravity = sph.gravity.map(|g| (g / mpp) as f32);
        let params = FluidParams::new(
            2.0 * radius,
            sph.support_factor as f32,
            Water::from(sph),
            gravity,
            domain,
            (sph.wall_stiffness as f32, sph.wall_damping as f32),
        );
        let mut params = params;
        params.wall_particles = sph.boundary == Boundary::Particles;
        let (spacing, rho0, mass) = (f64::from(params.spacing), f64::from(params.rest_density), params.mass);
        let bodies =
            self.scene.solids.iter().map(|s| RigidBody::sample(s, spacing, rho0, mass)).collect::<Result<Vec<_>>>()?;
        // The solids displace the water: fluid particles closer than the spacing to a sample go.
        let samples: Vec<[f32; 3]> = bodies.iter().flat_map(RigidBody::points).collect();
        let keep = clear_of(&samples, &p.position, params.spacing);
        let pick = |v: &[[f32; 3]]| keep.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let ids = keep.iter().map(|&i| p.id[i]).collect();
        let state = FluidState::with_ids(ids, pick(&p.position), pick(&p.velocity));
        let mut fluid = Fluid::new(params, state);
        fluid.bodies = bodies;
        fluid.contact_beta = sph.contact_beta as f32;
        fluid.contact_distance = (sph.contact_distance * self.scene.volume.radius) as f32;
        fluid.update_density();
        Ok(fluid)
    }

    /// Substeps for one frame: 1/(fps·dt), more if the time step breaks a stability bound.
    fn substeps(&self, fluid: &Fluid, frame: u32) -> Result<u32> {
        let sph = &self.scene.sph;
        let frame_time = 1.0 / self.scene.video.fps;
        let h = f64::from(fluid.params.kernels.h);
        let vmax = f64::from(fluid.max_speed());
        let acoustic = 0.4 * h / (sph.speed_of_sound + vmax);
        let viscous = if sph.viscosity > 0.0 { 0.125 * h * h / sph.viscosity } else { f64::INFINITY };
        let bound = acoustic.min(viscous);
        let n = (frame_time / sph.dt).round().max(1.0);
        if sph.dt <= bound {
            return Ok(n as u32);
        }
        let which = if acoustic <= viscous {
            format!("the acoustic bound 0.4·h/(c_s + |v|max) = {acoustic:.3e} s")
        } else {
            format!("the viscous bound 0.125·h²/ν = {viscous:.3e} s")
        };
        match sph.on_cfl_violation {
            OnCflViolation::Error => bail!("frame {frame}: sph.dt = {} exceeds {which}", sph.dt),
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
        let mut set = ParticleSet {
            id: st.id.clone(),
            position: st.position.clone(),
            velocity: st.velocity.clone(),
            acceleration: Some(st.acceleration.clone()),
            density: Some(st.density.clone()),
            pressure: Some(st.pressure.clone()),
            kind: Some(vec![ParticleKind::Fluid; st.len()]),
        };
        // The solids' samples follow, with ids 2³¹ + 2²⁰·body + sample.
        for (bi, body) in fluid.bodies.iter().enumerate() {
            let n = body.offsets.len();
            set.id.extend((0..n as u32).map(|k| (1 << 31) | ((bi as u32) << 20) | k));
            set.position.extend(body.points());
            set.velocity.extend(body.point_velocities());
            set.acceleration.as_mut().expect("set").extend(std::iter::repeat_n([0.0; 3], n));
            set.density.as_mut().expect("set").extend(std::iter::repeat_n(rho0, n));
            set.pressure.as_mut().expect("set").extend(std::iter::repeat_n(0.0, n));
            set.kind.as_mut().expect("set").extend(std::iter::repeat_n(ParticleKind::Solid, n));
        }
        out.push(SPH_STATE, frame, Artifact::Particles(set));
        let stats = stats_record(
            frame,
            &[
                ("particles", st.len() as f64),
                ("max_speed", f64::from(vmax)),
                ("mean_density_error", err_sum / st.len().max(1) as f64),
                ("max_density_error", err_max),
                ("kinetic_energy_j", ke),
                ("cfl", cfl),
            ],
        );
        out.push(format!("{SPH_STATE}/stats"), frame, stats);
        for body in &fluid.bodies {
            let topic = format!("{SPH_SOLID_PREFIX}{}", body.name);
            let q = body.orientation.coords;
            out.push(
                topic.clone(),
                frame,
                Artifact::Transform(RigidTransform {
                    parent: "world".into(),
                    child: body.name.clone(),
                    translation: body.position.into(),
                    rotation: [q.x, q.y, q.z, q.w],
                }),
            );
            // Force in newtons and torque in N·m (masses are ρ₀ per px³ times px³, lengths px).
            let mpp = self.scene.video.metres_per_pixel;
            let (v, w, f, t) =
                (body.velocity, body.angular_velocity, body.force * mpp.powi(4), body.torque * mpp.powi(5));
            let values = [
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
            out.push(format!("{topic}/stats"), frame, stats_record(frame, &values));
        }
        Ok(())
    }

    /// Advances the simulation by one video frame, checking for blow-up after every substep.
    fn advance(&mut self, frame: u32) -> Result<()> {
        let n = self.substeps(self.fluid.as_ref().expect("started"), frame)?;
        let dt = (1.0 / (self.scene.video.fps * f64::from(n))) as f32;
        let max_speed = self.scene.sph.max_speed as f32;
        let fluid = self.fluid.as_mut().expect("started");
        for _ in 0..n {
            fluid.step(dt);
            let bad = fluid.state.velocity.iter().position(|v| {
                let s2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                !s2.is_finite() || s2 > max_speed * max_speed
            });
            if let Some(i) = bad {
                let v = fluid.state.velocity[i];
                bail!(
                    "frame {frame}: the simulation blew up: particle id {} has velocity {v:?} (sph.max_speed = {max_speed} px/s)",
                    fluid.state.id[i]
                );
            }
        }
        Ok(())
    }
}

impl Stage for SphStage {
    fn name(&self) -> &'static str {
        "sph"
    }
    fn consumes(&self, topic: &str) -> bool {
        topic == RECON_VOLUME || topic == CORRECT_STATE
    }
    fn on_message(&mut self, topic: &str, frame: u32, artifact: &Artifact, out: &mut Outbox) -> Result<()> {
        let Artifact::Particles(p) = artifact else {
            bail!("{topic} does not carry particles");
        };
        if topic == CORRECT_STATE {
            // Algorithm 1: the corrected particles continue the simulation; the solids go on.
            let fluid = self.fluid.as_mut().ok_or_else(|| anyhow!("{topic} before the simulation started"))?;
            fluid.state = FluidState::with_ids(p.id.clone(), p.position.clone(), p.velocity.clone());
            fluid.update_density();
            return Ok(());
        }
        if self.fluid.is_none() {
            self.fluid = Some(self.start(p)?);
        } else {
            for _ in self.last_frame..frame {
                self.advance(frame)?;
            }
        }
        self.last_frame = frame;
        self.emit(frame, out)
    }
}

//! Weakly compressible SPH fluid (paper §5.1, eq. 9–12; Becker & Teschner 2007).
//!
//! Density ρᵢ = Σⱼ m W(rᵢⱼ) (eq. 9; W the Wendland C2 kernel in place of eq. 10's W_poly6 and
//! eq. 11's W_spiky, for the reason given in [`super::kernels`]); pressure by the Tait equation
//! pᵢ = B((ρᵢ/ρ₀)^γ − 1), B = ρ₀c_s²/γ, clamped at 0 (a free surface pulls nothing);
//! acceleration
//!
//!   aᵢ = g − Σⱼ m (pᵢ/ρᵢ² + pⱼ/ρⱼ²) ∇W(xᵢ − xⱼ) + μ Σⱼ m (vⱼ − vᵢ)/(ρᵢρⱼ) ∇²W_visc(rᵢⱼ).
//!
//! Eq. 12 as printed differs in two places. Its pressure sum has a minus with (xᵢ − xⱼ), which
//! would pull neighbours together; and its weight (pᵢ + pⱼ)/(2ρᵢρⱼ) estimates half the pressure
//! gradient (Σⱼ Vⱼ pᵢ ∇W vanishes inside the fluid and Σⱼ Vⱼ (pⱼ − pᵢ)/2 ∇W is ∇p/2), so a column
//! at rest settled at 2.2 × ρ₀·g·d (measured). The momentum-conserving symmetric form of Monaghan
//! (1992) above is the consistent reading, and the one used. On the particle lattice
//! (support 2 × spacing) the discrete kernel gradient recovers 0.95 of a linear field's gradient
//! (Σⱼ Vⱼ (xⱼ − xᵢ) ⊗ ∇Wᵢⱼ ≠ I), which the pressure force divides out (`pressure_scale`, the
//! scalar form of Bonet & Lok's gradient correction, for the rest lattice). μ is the kinematic
//! viscosity ν times ρ₀.
//!
//! Walls are the paper's stationary spring–damper boundary: a particle closer than R to a wall
//! of the domain box gets a = (k_s·δ − k_d·(v·n))·n, δ its penetration and n the wall's inward
//! normal. With `wall_particles` (scene `sph.boundary = "particles"`, the default) each wall
//! also acts as a frozen half-lattice of particles continuing the fluid's rest lattice behind it
//! (as boundary particles do, Akinci et al. 2012, generated on the fly where a particle is
//! within h of a wall, each point behind a corner counted once), so that a particle at a wall
//! has the neighbours it would have inside the fluid: it adds its density m·Σ_b W(r_b), the
//! pressure force −m·Σ_b (pᵢ + p_b)/ρᵢ² ∇W, and, at rest (v_b = 0, ρ_b = ρ₀), the viscous drag
//! of eq. 12: a no-slip wall. A wall point's pressure is extrapolated from the fluid as Adami,
//! Hu & Adams (2012, eq. 27) do for boundary particles: p_b = p̄ᵢ + ρᵢ g·(x_b − xᵢ), at least 0,
//! with p̄ᵢ the Shepard mean Σⱼ pⱼWᵢⱼ / Σⱼ Wᵢⱼ over the particle and its neighbours. The
//! hydrostatic term gives a particle beside a side wall the vertical support its missing
//! neighbours would, and the floor its full weight; the mean keeps the wall's push from
//! following the particle's own pressure, which pumps energy into still water. The designs
//! measured against this one are in docs/design.md ("Walls").
//!
//! Time integration is symplectic Euler. Every per-particle loop is parallel and reads only the
//! previous state, so results do not depend on the thread count.

use rayon::prelude::*;

use nalgebra::Vector3;

use super::forcing::ColumnForcing;
use super::grid::NeighbourGrid;
use super::kernels::Kernels;
use super::neighbours::NeighbourLists;
use super::pairs::{self, ForceScales, LANES, Lanes};
use super::prescribed::Prescribed;
use super::solid::RigidBody;
use crate::ids;

mod solids;
mod touch;
mod walls;

use solids::Samples;
use walls::{WallLayer, WallSide, wall_acceleration};

/// Constants of one fluid simulation, in pixels and seconds; densities are the scene's ρ₀ in
/// kg/m³ taken per px³ (see [`Water`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FluidParams {
    /// Particle spacing 2R \[px\].
    pub spacing: f32,
    /// Particle radius R \[px\].
    pub radius: f32,
    pub kernels: Kernels,
    pub rest_density: f32,
    /// Particle mass, calibrated so that a rest lattice has density ρ₀.
    pub mass: f32,
    /// 1 / (Σⱼ Vⱼ (xⱼ − xᵢ)_z ∂_z Wᵢⱼ) on the rest lattice: the discrete kernel gradient's
    /// normalisation, divided out of the pressure force.
    pub pressure_scale: f32,
    pub speed_of_sound: f32,
    pub gamma: f32,
    /// Kinematic viscosity ν [px²/s].
    pub viscosity: f32,
    pub gravity: [f32; 3],
    /// The domain box \[px\]; its top is open.
    pub domain_lo: [f32; 3],
    pub domain_hi: [f32; 3],
    pub wall_stiffness: f32,
    pub wall_damping: f32,
    /// Whether each wall is backed by its frozen half-lattice of particles (`sph.boundary =
    /// "particles"`); without it only the paper's springs act (`"spring"`).
    pub wall_particles: bool,
    /// The lateral offsets of one layer of a wall's frozen points, for [`FluidParams::single_wall`].
    wall_layer: WallLayer,
}

/// The water's material: rest density ρ₀ (the scene's value in kg/m³, used per px³: masses are
/// then in kg·(px/m)³, and the sph stage reports forces and energies in newtons and joules
/// through `video.metres_per_pixel`), Tait equation (c_s [px/s], γ) and kinematic viscosity ν
/// [px²/s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Water {
    pub rest_density: f32,
    pub speed_of_sound: f32,
    pub gamma: f32,
    pub viscosity: f32,
}

impl FluidParams {
    /// Parameters for particles `spacing` apart with kernel support `support_factor × spacing`;
    /// the mass makes the density of a cubic lattice ρ₀. `walls` = (stiffness, damping).
    pub fn new(
        spacing: f32,
        support_factor: f32,
        water: Water,
        gravity: [f32; 3],
        domain: ([f32; 3], [f32; 3]),
        walls: (f32, f32),
    ) -> Self {
        let Water { rest_density, speed_of_sound, gamma, viscosity } = water;
        let kernels = Kernels::new(support_factor * spacing);
        let reach = support_factor.ceil() as i32;
        let (mut lattice_sum, mut gradient_sum) = (0.0f64, 0.0f64);
        for i in -reach..=reach {
            for j in -reach..=reach {
                for k in -reach..=reach {
                    let r2 = ((i * i + j * j + k * k) as f32) * spacing * spacing;
                    lattice_sum += f64::from(kernels.w(r2));
                    let dz = k as f32 * spacing;
                    gradient_sum += f64::from(kernels.grad_over_r(r2.sqrt()) * dz * dz);
                }
            }
        }
        let mass = (f64::from(rest_density) / lattice_sum) as f32;
        // Σⱼ Vⱼ (xⱼ − xᵢ) ⊗ ∇Wᵢⱼ is the identity in the continuum; on the rest lattice it is
        // this multiple of it, which the pressure force divides out.
        let gradient_norm = (gradient_sum * f64::from(mass) / f64::from(rest_density)) as f32;
        Self {
            spacing,
            radius: spacing / 2.0,
            kernels,
            rest_density,
            mass,
            pressure_scale: 1.0 / gradient_norm,
            speed_of_sound,
            gamma,
            viscosity,
            gravity,
            domain_lo: domain.0,
            domain_hi: domain.1,
            wall_stiffness: walls.0,
            wall_damping: walls.1,
            wall_particles: true,
            wall_layer: WallLayer::new(support_factor * spacing, spacing),
        }
    }

    /// Tait stiffness B = ρ₀c_s²/γ.
    pub fn stiffness(&self) -> f32 {
        self.rest_density * self.speed_of_sound * self.speed_of_sound / self.gamma
    }
}

/// The fluid's particles, attribute by attribute.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FluidState {
    /// Particle ids (the order of the particles changes as they are sorted by cell).
    pub id: Vec<u32>,
    pub position: Vec<[f32; 3]>,
    pub velocity: Vec<[f32; 3]>,
    pub density: Vec<f32>,
    pub pressure: Vec<f32>,
    pub acceleration: Vec<[f32; 3]>,
}

impl FluidState {
    /// Particles with ids 0, 1, ...
    pub fn new(position: Vec<[f32; 3]>, velocity: Vec<[f32; 3]>) -> Self {
        let id = (0..position.len() as u32).collect();
        Self::with_ids(id, position, velocity)
    }

    pub fn with_ids(id: Vec<u32>, position: Vec<[f32; 3]>, velocity: Vec<[f32; 3]>) -> Self {
        let n = position.len();
        Self { id, position, velocity, density: vec![0.0; n], pressure: vec![0.0; n], acceleration: vec![[0.0; 3]; n] }
    }

    /// Reorders every attribute so that new particle k is old particle `order[k]`, through the
    /// scratch buffers (no allocation once they are sized).
    fn permute(&mut self, order: &[u32], scratch: &mut Scratch) {
        fn apply<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[u32], tmp: &mut Vec<T>) {
            tmp.clear();
            tmp.extend(order.iter().map(|&i| v[i as usize]));
            std::mem::swap(v, tmp);
        }
        apply(&mut self.id, order, &mut scratch.ids);
        apply(&mut self.position, order, &mut scratch.vectors);
        apply(&mut self.velocity, order, &mut scratch.vectors);
        apply(&mut self.acceleration, order, &mut scratch.vectors);
        apply(&mut self.density, order, &mut scratch.scalars);
        apply(&mut self.pressure, order, &mut scratch.scalars);
    }

    /// Keeps the particles whose `keep` is true, every attribute.
    pub fn retain(&mut self, keep: &[bool]) {
        fn apply<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            v.retain(|_| *k.next().expect("one flag a particle"));
        }
        apply(&mut self.id, keep);
        apply(&mut self.position, keep);
        apply(&mut self.velocity, keep);
        apply(&mut self.acceleration, keep);
        apply(&mut self.density, keep);
        apply(&mut self.pressure, keep);
    }

    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Buffers the sort by cell permutes through.
#[derive(Default)]
struct Scratch {
    ids: Vec<u32>,
    vectors: Vec<[f32; 3]>,
    scalars: Vec<f32>,
    /// Per particle: near a wall (set by the density pass), and then the Shepard sums of its
    /// pressure ([`pairs::Shepard`]).
    near_wall: Vec<bool>,
    shepard: Vec<[f32; 2]>,
}

/// The neighbour lists' skin \[particle spacings\]: lists of every particle within h + skin serve
/// while they hold every pair within h (see [`super::neighbours`]). Fewer candidates per pass
/// outweigh more rebuilds: of the skins from 0.05 to 0.5 spacings, 0.15 ran the default scene's
/// 352×288 waves fastest (docs/design.md, "Neighbour lists").
pub const LIST_SKIN: f32 = 0.15;

/// A fluid simulation: state, constants, the neighbour grid and the neighbour lists.
pub struct Fluid {
    pub params: FluidParams,
    pub state: FluidState,
    /// Rigid solids coupled to the fluid (none: no coupling work at all).
    pub bodies: Vec<RigidBody>,
    /// β of the contact impulses (eq. 17): the share of tangential relative velocity kept.
    pub contact_beta: f32,
    /// Centre distance below which a fluid particle moving into a solid sample gets the contact
    /// impulse \[px\] (see [`Fluid::contacts`]).
    pub contact_distance: f32,
    /// Accelerations and drifts by column added to every particle's (the coupling's nudge).
    pub forcing: Option<ColumnForcing>,
    /// The particles with ids from [`ids::PRESCRIBED_BASE`] on this path instead of their forces
    /// (the region of interest's band, `sim::region`).
    pub prescribed: Option<Prescribed>,
    /// The particles by cell as the lists were last built (cells h + skin wide).
    grid: NeighbourGrid,
    lists: NeighbourLists,
    /// The attributes the pair sums read, array by array.
    lanes: Lanes,
    samples: Samples,
    scratch: Scratch,
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl Fluid {
    pub fn new(params: FluidParams, state: FluidState) -> Self {
        let contact_distance = 0.75 * params.spacing;
        let lists = NeighbourLists::new(params.kernels.h, LIST_SKIN * params.spacing);
        let grid = NeighbourGrid::new(lists.reach(), params.domain_lo, params.domain_hi);
        let samples = Samples::new(&params);
        Self {
            params,
            state,
            bodies: Vec::new(),
            contact_beta: 0.5,
            contact_distance,
            forcing: None,
            prescribed: None,
            grid,
            lists,
            lanes: Lanes::default(),
            samples,
            scratch: Scratch::default(),
        }
    }

    /// Where the neighbour lists have gone stale, sorts the particles by cell (the state is
    /// permuted into slot order) and rebuilds the lists; then densities and pressures from the
    /// current positions.
    pub fn update_density(&mut self) {
        if self.lists.is_stale(&self.grid, &self.state.position) {
            self.grid.build(&self.state.position);
            self.state.permute(self.grid.order(), &mut self.scratch);
            self.lists.build(&self.grid, &self.state.position);
        }
        self.samples.gather(&self.bodies, self.params.kernels.h);
        let (p, near_wall) = (&self.params, &mut self.scratch.near_wall);
        near_wall.clear();
        near_wall.par_extend(self.state.position.par_iter().map(|&x| p.near_wall(x)));
        self.lanes.load_positions(&self.state.position);
        pairs::kernel_sums(&mut self.state.density, &self.lists, &self.lanes, &self.params.kernels);
        let (p, pos, samples, near_wall) = (&self.params, &self.state.position, &self.samples, &self.scratch.near_wall);
        let (b, inv_rho0) = (p.stiffness(), 1.0 / p.rest_density);
        let w0 = p.kernels.w(0.0);
        let rho_pr = self.state.density.par_iter_mut().zip(self.state.pressure.par_iter_mut());
        rho_pr.zip(pos.par_iter().zip(near_wall)).for_each(|((rho, pr), (&xi, &near))| {
            let mut sum = w0 + *rho;
            // Away from the walls (most particles) no wall term: every wall is h or more away.
            if near {
                match p.single_wall(xi) {
                    Some((_, z)) => sum += p.single_wall_density(z),
                    None => p.for_each_wall_point(xi, |d| sum += p.kernels.w(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])),
                }
            }
            let mut solid = 0.0;
            if samples.within_reach(xi) {
                samples.grid.for_each_near(xi, |b| {
                    let d = sub(xi, samples.position[b]);
                    solid += samples.psi[b] * p.kernels.w(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                });
            }
            *rho = p.mass * sum + solid;
            *pr = (b * (tait_power(*rho * inv_rho0, p.gamma) - 1.0)).max(0.0);
        });
        if !self.samples.position.is_empty() {
            self.samples.extrapolate_pressure(&self.params, &self.grid, &self.state);
        }
    }

    /// Accelerations (pressure, viscosity, gravity, walls) from the current state.
    pub fn update_acceleration(&mut self) {
        let p = &self.params;
        let mu = p.viscosity * p.rest_density;
        let scales = ForceScales { pressure_mass: p.pressure_scale * p.mass, drag_mass: mu * p.mass };
        self.lanes.load_motion(&self.state.position, &self.state.velocity, &self.state.density, &self.state.pressure);
        // `near_wall` as the density pass set it, for the same positions.
        let Scratch { near_wall, shepard, .. } = &mut self.scratch;
        shepard.resize(near_wall.len(), [0.0; 2]);
        let wanted = pairs::Shepard { near: near_wall, sums: shepard };
        pairs::accelerations(&mut self.state.acceleration, wanted, &self.lists, &self.lanes, &p.kernels, scales);
        let (pos, vel, rho, pr) =
            (&self.state.position, &self.state.velocity, &self.state.density, &self.state.pressure);
        let (lanes, samples, near_wall, shepard) = (&self.lanes, &self.samples, &*near_wall, &*shepard);
        let w0 = p.kernels.w(0.0);
        self.state.acceleration.par_iter_mut().enumerate().for_each(|(i, acc)| {
            let (xi, vi) = (pos[i], vel[i]);
            let mut a = [0, 1, 2].map(|k| acc[k] + p.gravity[k]);
            wall_acceleration(p, xi, vi, &mut a);
            if near_wall[i] {
                // Next to a wall, the Shepard mean of the pressure around the particle (itself
                // included) for the wall's pressure.
                let [sum_w, sum_wp] = shepard[i];
                let (sum_w, sum_wp) = (w0 + sum_w, w0 * pr[i] + sum_wp);
                let inv_rho2 = 1.0 / (rho[i] * rho[i]);
                let mean_pressure = sum_wp / sum_w;
                let drag = mu * p.mass / (rho[i] * p.rest_density);
                if let Some((wall, z)) = p.single_wall(xi) {
                    let side = WallSide { density: rho[i], pressure: pr[i], mean_pressure, drag, velocity: vi };
                    let w = p.single_wall_acceleration(wall, z, side);
                    for k in 0..3 {
                        a[k] += w[k];
                    }
                } else {
                    p.for_each_wall_point(xi, |d| {
                        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                        // p_b = p̄ᵢ + ρᵢ g·(x_b − xᵢ), x_b − xᵢ = −d.
                        let g_d = p.gravity[0] * d[0] + p.gravity[1] * d[1] + p.gravity[2] * d[2];
                        let wall_pressure = (mean_pressure - rho[i] * g_d).max(0.0);
                        let push = p.pressure_scale * p.mass * (pr[i] + wall_pressure) * inv_rho2;
                        let (g, v) = (push * p.kernels.grad_over_r(r), drag * p.kernels.visc_laplacian(r));
                        for k in 0..3 {
                            a[k] += g * d[k] - v * vi[k];
                        }
                    });
                }
            }
            if samples.within_reach(xi) {
                let own = lanes.pressure_term(i);
                samples.grid.for_each_near(xi, |b| {
                    let d = sub(xi, samples.position[b]);
                    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    let push = p.pressure_scale * (own + samples.pressure_term[b]);
                    let g = push * samples.psi[b] * p.kernels.grad_over_r(r);
                    for k in 0..3 {
                        a[k] += g * d[k];
                    }
                });
            }
            *acc = a;
        });
    }

    /// One symplectic Euler step of `dt` seconds: forces (and the column forcing, if any),
    /// solids, fluid velocities, contacts, positions (with the column forcing's drift); then the
    /// prescribed particles, if any, to their path.
    pub fn step(&mut self, dt: f32) {
        self.update_density();
        self.update_acceleration();
        if let Some(f) = &self.forcing {
            f.apply(&self.state.position, &mut self.state.acceleration);
        }
        self.move_bodies(dt);
        let s = &mut self.state;
        s.velocity.par_iter_mut().zip(&s.acceleration).for_each(|(v, a)| {
            for k in 0..3 {
                v[k] += a[k] * dt;
            }
        });
        self.contacts();
        let s = &mut self.state;
        let forcing = self.forcing.as_ref();
        s.position.par_iter_mut().zip(&s.velocity).for_each(|(x, v)| {
            let d = forcing.map_or([0.0; 3], |f| f.drift(*x));
            for k in 0..3 {
                x[k] += (v[k] + d[k]) * dt;
            }
        });
        if let Some(path) = &mut self.prescribed {
            path.progress = (path.progress + dt * path.rate).min(1.0);
            let path = &*path;
            let moving = s.position.par_iter_mut().zip(s.velocity.par_iter_mut());
            moving.zip(&s.id).filter_map(|(xv, &id)| Some((xv, ids::prescribed_index(id)?))).for_each(|((x, v), k)| {
                (*x, *v) = (path.position(k), path.velocity[k]);
            });
        }
    }

    /// Neighbour-list builds so far (one per step would mean the skin buys nothing).
    pub fn list_builds(&self) -> u64 {
        self.lists.builds
    }

    /// Largest particle speed.
    pub fn max_speed(&self) -> f32 {
        self.state.velocity.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0, f32::max)
    }
}

/// x^γ of the Tait equation: for a whole γ up to 16 (the default 7) by repeated squaring, a
/// few multiplications in a fixed order instead of a call to `powf`, which took 2–3 % of the
/// SPH's time on the default scene (measured); otherwise `powf`.
#[inline]
fn tait_power(x: f32, gamma: f32) -> f32 {
    if gamma.fract() != 0.0 || !(1.0..=16.0).contains(&gamma) {
        return x.powf(gamma);
    }
    let (mut e, mut base, mut out) = (gamma as u32, x, 1.0f32);
    while e > 0 {
        if e & 1 == 1 {
            out *= base;
        }
        base *= base;
        e >>= 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tait_power_is_powf_to_rounding() {
        for gamma in [1.0f32, 2.0, 7.0, 16.0, 7.5, 0.5] {
            for k in 0..200 {
                let x = 0.8 + k as f32 * 0.002;
                let (fast, exact) = (tait_power(x, gamma), f64::from(x).powf(f64::from(gamma)));
                assert!(((f64::from(fast) - exact) / exact).abs() < 1e-6, "{x}^{gamma}: {fast} against {exact}");
            }
        }
        assert_eq!(tait_power(1.5, 1.0), 1.5);
        assert_eq!(tait_power(3.0, 2.0), 9.0);
    }
}

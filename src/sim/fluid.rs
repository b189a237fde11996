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

/// Every lateral offset (i·s, j·s) closer than h of one layer of a wall's frozen points (9 at
/// the default support h = 2s), one coordinate per array, padded to whole groups of [`LANES`]
/// with offsets far beyond the support (where every kernel is 0): the points beyond h at a
/// layer's depth add nothing either.
#[derive(Clone, Debug, PartialEq)]
struct WallLayer {
    a: Vec<f32>,
    b: Vec<f32>,
}

impl WallLayer {
    fn new(h: f32, s: f32) -> Self {
        let reach = (h / s).ceil() as i32;
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for i in -reach..=reach {
            for j in -reach..=reach {
                // Beyond h laterally, a point is beyond h at any depth.
                if ((i * i + j * j) as f32) * s * s < h * h {
                    a.push(i as f32 * s);
                    b.push(j as f32 * s);
                }
            }
        }
        while a.len() % LANES != 0 {
            a.push(pairs::FAR);
            b.push(0.0);
        }
        Self { a, b }
    }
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

    /// The five closed walls as (axis, sign of the inward normal, wall coordinate).
    fn walls(&self) -> [(usize, f32, f32); 5] {
        [
            (0, 1.0, self.domain_lo[0]),
            (0, -1.0, self.domain_hi[0]),
            (1, 1.0, self.domain_lo[1]),
            (1, -1.0, self.domain_hi[1]),
            (2, 1.0, self.domain_lo[2]),
        ]
    }

    /// Calls `f(x − x_b)` for every frozen boundary point b within the support of `x`: each
    /// wall continues the rest lattice behind it (layers at s/2 + k·s behind the wall, laterally
    /// aligned with x), and a point behind an earlier wall of [`FluidParams::walls`] belongs to
    /// that wall alone.
    fn for_each_wall_point(&self, x: [f32; 3], mut f: impl FnMut([f32; 3])) {
        if !self.wall_particles {
            return;
        }
        let (h, s) = (self.kernels.h, self.spacing);
        let walls = self.walls();
        let reach = (h / s).ceil() as i32;
        let behind = |w: &(usize, f32, f32), p: &[f32; 3]| (p[w.0] - w.2) * w.1 < 0.0;
        // The lattice steps within √room of the normal through x, with a margin far above
        // rounding: only points that the exact test below rejects are left out.
        let steps = |room: f32| ((room.max(0.0).sqrt() / s) * (1.0 + 1e-4)).floor().min(reach as f32) as i32;
        for (wi, &(axis, sign, at)) in walls.iter().enumerate() {
            let z = (x[axis] - at) * sign;
            if z >= h || z < -s {
                continue;
            }
            // Only an earlier wall within reach of x can have points of this one behind it.
            let corner = walls[..wi].iter().any(|&(ax, sg, w)| (x[ax] - w) * sg < h + s);
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            for k in 0..=reach {
                let dn = z + s / 2.0 + k as f32 * s;
                if dn >= h {
                    break;
                }
                let room = h * h - dn * dn;
                let ni = steps(room);
                for i in -ni..=ni {
                    let di = i as f32 * s;
                    let nj = steps(room - di * di);
                    for j in -nj..=nj {
                        let mut d = [0.0f32; 3];
                        d[axis] = sign * dn;
                        d[a] = di;
                        d[b] = j as f32 * s;
                        if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= h * h {
                            continue;
                        }
                        let point = [x[0] - d[0], x[1] - d[1], x[2] - d[2]];
                        if corner && walls[..wi].iter().any(|w| behind(w, &point)) {
                            continue;
                        }
                        f(d);
                    }
                }
            }
        }
    }

    /// The wall (axis, sign, coordinate) and the distance z from it, when the frozen points of
    /// exactly that one wall reach `x` and every other wall is at least h + s away: then no
    /// point is excluded behind a corner, and each layer of points is the whole lateral
    /// pattern [`WallLayer`] at depth z + s/2 + k·s (the kernels drop the points beyond h).
    fn single_wall(&self, x: [f32; 3]) -> Option<((usize, f32, f32), f32)> {
        if !self.wall_particles {
            return None;
        }
        let (h, s) = (self.kernels.h, self.spacing);
        let mut found = None;
        for w in self.walls() {
            let z = (x[w.0] - w.2) * w.1;
            if z < h + s {
                if found.is_some() || z >= h || z < -s {
                    return None;
                }
                found = Some((w, z));
            }
        }
        found
    }

    /// The depths z + s/2 + k·s below h of a single wall's layers of frozen points at distance
    /// z (see [`FluidParams::single_wall`]).
    #[inline(always)]
    fn wall_depths(&self, z: f32) -> impl Iterator<Item = f32> {
        let (h, s) = (self.kernels.h, self.spacing);
        (0..).map(move |k| z + s / 2.0 + k as f32 * s).take_while(move |&dn| dn < h)
    }

    /// Σ_b W(|x − x_b|) over a single wall's frozen points at distance z.
    fn single_wall_density(&self, z: f32) -> f32 {
        let layer = &self.wall_layer;
        let mut acc = [0.0f32; LANES];
        for dn in self.wall_depths(z) {
            for (a, b) in layer.a.chunks_exact(LANES).zip(layer.b.chunks_exact(LANES)) {
                for l in 0..LANES {
                    acc[l] += self.kernels.w_at((dn * dn + a[l] * a[l] + b[l] * b[l]).sqrt());
                }
            }
        }
        pairs::total(acc)
    }

    /// What a single wall's frozen points at distance z give the acceleration of a particle
    /// of density ρ, pressure p and velocity v, with p̄ the Shepard mean around it and
    /// `drag` = μm/(ρρ₀): the sums of [`Fluid::update_acceleration`]'s wall term, pressure
    /// p_b = max(p̄ − ρ g·(x − x_b), 0).
    fn single_wall_acceleration(&self, wall: (usize, f32, f32), z: f32, particle: WallSide) -> [f32; 3] {
        let (axis, sign, _) = wall;
        let (ax_a, ax_b) = ((axis + 1) % 3, (axis + 2) % 3);
        let g = self.gravity;
        let WallSide { density, pressure, mean_pressure, drag, velocity } = particle;
        let scale = self.pressure_scale * self.mass / (density * density);
        let layer = &self.wall_layer;
        let (mut n, mut la, mut lb, mut visc) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
        for dn in self.wall_depths(z) {
            let dn = sign * dn;
            for (a, b) in layer.a.chunks_exact(LANES).zip(layer.b.chunks_exact(LANES)) {
                for l in 0..LANES {
                    let r = (dn * dn + a[l] * a[l] + b[l] * b[l]).sqrt();
                    let g_d = g[axis] * dn + g[ax_a] * a[l] + g[ax_b] * b[l];
                    let wall_pressure = (mean_pressure - density * g_d).max(0.0);
                    let push = scale * (pressure + wall_pressure) * self.kernels.grad_over_r(r);
                    n[l] += push * dn;
                    la[l] += push * a[l];
                    lb[l] += push * b[l];
                    visc[l] += self.kernels.visc_laplacian(r);
                }
            }
        }
        let mut out = [0.0f32; 3];
        out[axis] = pairs::total(n);
        out[ax_a] = pairs::total(la);
        out[ax_b] = pairs::total(lb);
        let v = drag * pairs::total(visc);
        [0, 1, 2].map(|k| out[k] - v * velocity[k])
    }

    /// Whether `x` is within the kernel support of a wall backed by boundary points.
    fn near_wall(&self, x: [f32; 3]) -> bool {
        self.wall_particles && self.walls().iter().any(|&(axis, sign, at)| (x[axis] - at) * sign < self.kernels.h)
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

    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// What the walls' pressure and drag on a particle depend on (see
/// [`FluidParams::single_wall_acceleration`]).
#[derive(Clone, Copy, Debug)]
struct WallSide {
    density: f32,
    pressure: f32,
    mean_pressure: f32,
    drag: f32,
    velocity: [f32; 3],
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

/// The neighbour lists' skin [particle spacings]: lists of every particle within h + skin serve
/// while they hold every pair within h (see [`super::neighbours`]). Fewer candidates per pass
/// outweigh more rebuilds: on the default scene's 352×288 waves (238,632 particles) the SPH took
/// 3.3–3.4 s per video frame at 0.15, 3.6–4.1 at 0.1, 3.9 at 0.05, 4.3–5.0 at 0.25 and
/// 5.6–5.8 at 0.5 (two runs each, 2 cores; measured).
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

/// The solids' sample particles of the current step, sorted by cell.
struct Samples {
    grid: NeighbourGrid,
    /// The samples' bounding box grown by the kernel support: a fluid particle outside it has
    /// no sample within reach, and skips the grid's 27 cells.
    reach_lo: [f32; 3],
    reach_hi: [f32; 3],
    position: Vec<[f32; 3]>,
    psi: Vec<f32>,
    body: Vec<u32>,
    /// Each body's linear acceleration of the last step, for the pressure extrapolation.
    body_acceleration: Vec<[f32; 3]>,
    /// p_b/ρ_b² of each sample, extrapolated from the fluid around it (Adami et al. 2012).
    pressure_term: Vec<f32>,
}

impl Samples {
    fn new(params: &FluidParams) -> Self {
        Self {
            grid: NeighbourGrid::new(params.kernels.h, params.domain_lo, params.domain_hi),
            reach_lo: [f32::MAX; 3],
            reach_hi: [f32::MIN; 3],
            position: Vec::new(),
            psi: Vec::new(),
            body: Vec::new(),
            body_acceleration: Vec::new(),
            pressure_term: Vec::new(),
        }
    }

    /// Whether a sample may lie within the kernel support of `x`.
    #[inline]
    fn within_reach(&self, x: [f32; 3]) -> bool {
        (0..3).all(|k| x[k] >= self.reach_lo[k] && x[k] <= self.reach_hi[k])
    }

    fn gather(&mut self, bodies: &[RigidBody], h: f32) {
        let (mut position, mut psi, mut body) = (Vec::new(), Vec::new(), Vec::new());
        for (bi, b) in bodies.iter().enumerate() {
            position.extend(b.points());
            psi.extend_from_slice(&b.psi);
            body.extend(std::iter::repeat_n(bi as u32, b.psi.len()));
        }
        self.grid.build(&position);
        let (lo, hi) = super::grid::bounds(&position);
        (self.reach_lo, self.reach_hi) = (lo.map(|v| v - h), hi.map(|v| v + h));
        let order = self.grid.order();
        self.position = order.iter().map(|&i| position[i as usize]).collect();
        self.psi = order.iter().map(|&i| psi[i as usize]).collect();
        self.body = order.iter().map(|&i| body[i as usize]).collect();
        self.body_acceleration = bodies.iter().map(|b| (b.force / b.mass).map(|v| v as f32).into()).collect();
    }

    /// The pressure of each sample extrapolated from the fluid within the support (Adami, Hu &
    /// Adams 2012, eq. 27): p_b = (Σ_f p_f W_bf + (g − a_b)·Σ_f ρ_f (x_b − x_f) W_bf) / Σ_f W_bf,
    /// at least 0; ρ_b from the Tait equation. Stored as p_b/ρ_b².
    fn extrapolate_pressure(&mut self, p: &FluidParams, grid: &NeighbourGrid, st: &FluidState) {
        let (position, body, acc) = (&self.position, &self.body, &self.body_acceleration);
        let b_stiffness = p.stiffness();
        self.pressure_term = (0..position.len())
            .into_par_iter()
            .map(|b| {
                let xb = position[b];
                let a = acc[body[b] as usize];
                let ga = [p.gravity[0] - a[0], p.gravity[1] - a[1], p.gravity[2] - a[2]];
                let (mut sw, mut sp) = (0.0f32, 0.0f32);
                grid.for_each_near(xb, |f| {
                    let d = sub(xb, st.position[f]);
                    let w = p.kernels.w(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                    if w > 0.0 {
                        sw += w;
                        sp += w * (st.pressure[f] + st.density[f] * (ga[0] * d[0] + ga[1] * d[1] + ga[2] * d[2]));
                    }
                });
                if sw <= 0.0 {
                    return 0.0;
                }
                let pb = (sp / sw).max(0.0);
                let rho = p.rest_density * (pb / b_stiffness + 1.0).powf(1.0 / p.gamma);
                pb / (rho * rho)
            })
            .collect();
    }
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

    /// The force on each solid sample from the fluid: the opposite of what it gives the fluid.
    fn sample_forces(&self) -> Vec<[f64; 3]> {
        let (p, samples, st) = (&self.params, &self.samples, &self.state);
        (0..samples.position.len())
            .into_par_iter()
            .map(|b| {
                let xb = samples.position[b];
                let mut f = [0.0f64; 3];
                self.grid.for_each_near(xb, |i| {
                    let d = sub(st.position[i], xb);
                    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    let push = p.pressure_scale
                        * (st.pressure[i] / (st.density[i] * st.density[i]) + samples.pressure_term[b]);
                    let g = f64::from(p.mass * push * samples.psi[b] * p.kernels.grad_over_r(r));
                    for k in 0..3 {
                        f[k] -= g * f64::from(d[k]);
                    }
                });
                // The walls push a sample that comes within R like a fluid particle.
                let mut w = [0.0f32; 3];
                wall_acceleration(p, xb, [0.0; 3], &mut w);
                for k in 0..3 {
                    f[k] += f64::from(w[k] * p.mass);
                }
                f
            })
            .collect()
    }

    /// Moves the solids one step under gravity, the fluid's forces and the walls.
    fn move_bodies(&mut self, dt: f32) {
        if self.bodies.is_empty() {
            return;
        }
        let forces = self.sample_forces();
        let mut totals = vec![(Vector3::<f64>::zeros(), Vector3::<f64>::zeros()); self.bodies.len()];
        for (b, f) in forces.iter().enumerate() {
            let bi = self.samples.body[b] as usize;
            let f = Vector3::from(*f);
            let r = Vector3::from(self.samples.position[b].map(f64::from)) - self.bodies[bi].position;
            totals[bi].0 += f;
            totals[bi].1 += r.cross(&f);
        }
        let g = Vector3::from(self.params.gravity.map(f64::from));
        for (body, (force, torque)) in self.bodies.iter_mut().zip(totals) {
            body.integrate(force + g * body.mass, torque, f64::from(dt));
        }
    }

    /// Contact impulses (eq. 15–17) for fluid particles closer than `contact_distance` to a solid
    /// sample, applied one after another in particle order, nearest sample first. The paper
    /// detects contact at 2R, the rest spacing, where the pressure coupling already holds the
    /// water: there every particle at rest touches, and the inelastic impulses carried 7–14 % of
    /// a floating box's weight (tests/suite/sph_solids.rs, measured) and lifted it; at the default 1.5R
    /// they only stop the particles that the pressure did not keep out.
    fn contacts(&mut self) {
        if self.bodies.is_empty() {
            return;
        }
        let reach = self.contact_distance;
        let (s2, samples, pos) = (reach * reach, &self.samples, &self.state.position);
        let touching: Vec<(usize, usize)> = (0..pos.len())
            .into_par_iter()
            .filter_map(|i| {
                if !samples.within_reach(pos[i]) {
                    return None;
                }
                let mut best: Option<(f32, usize)> = None;
                samples.grid.for_each_near(pos[i], |b| {
                    let d = sub(pos[i], samples.position[b]);
                    let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    if r2 < s2 && r2 > 0.0 && best.is_none_or(|(r, _)| r2 < r) {
                        best = Some((r2, b));
                    }
                });
                best.map(|(_, b)| (i, b))
            })
            .collect();
        let (radius, mass, beta) =
            (f64::from(self.params.radius), f64::from(self.params.mass), f64::from(self.contact_beta));
        for (i, b) in touching {
            let xs = Vector3::from(self.samples.position[b].map(f64::from));
            let xf = Vector3::from(self.state.position[i].map(f64::from));
            let n = (xf - xs).normalize();
            let v_f = Vector3::from(self.state.velocity[i].map(f64::from));
            let body = &mut self.bodies[self.samples.body[b] as usize];
            if let Some(dv) = body.contact(xs + n * radius, n, v_f, mass, beta) {
                let v = &mut self.state.velocity[i];
                for k in 0..3 {
                    v[k] += dv[k] as f32;
                }
            }
        }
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

/// Spring–damper walls on the five closed faces of the domain (the top is open).
fn wall_acceleration(p: &FluidParams, x: [f32; 3], v: [f32; 3], a: &mut [f32; 3]) {
    for k in 0..3 {
        let below = p.domain_lo[k] + p.radius - x[k];
        if below > 0.0 {
            a[k] += p.wall_stiffness * below - p.wall_damping * v[k].min(0.0);
        }
        if k < 2 {
            let above = x[k] - (p.domain_hi[k] - p.radius);
            if above > 0.0 {
                a[k] -= p.wall_stiffness * above + p.wall_damping * v[k].max(0.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Rng;

    /// The brute-force twin of the single-wall sums: every frozen point enumerated one by one
    /// (as next to a corner), for particles beside each of the five walls, with a gravity
    /// that has lateral parts too.
    #[test]
    fn a_single_walls_sums_match_its_points_one_by_one() {
        let water = Water { rest_density: 1000.0, speed_of_sound: 2000.0, gamma: 7.0, viscosity: 80.0 };
        let p = FluidParams::new(3.0, 2.0, water, [30.0, -20.0, -981.0], ([0.0; 3], [60.0, 50.0, 70.0]), (1e4, 10.0));
        let mut rng = Rng::new(21);
        let mut tested = [0usize; 5];
        for _ in 0..4000 {
            let x = [0, 1, 2].map(|k| rng.uniform(-3.0, [60.0, 50.0, 70.0][k]) as f32);
            let Some((wall, z)) = p.single_wall(x) else { continue };
            tested[p.walls().iter().position(|w| *w == wall).unwrap()] += 1;
            let mut density = 0.0f64;
            p.for_each_wall_point(x, |d| density += f64::from(p.kernels.w(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])));
            let fast = f64::from(p.single_wall_density(z));
            assert!((fast - density).abs() <= 1e-5 * density.max(1e-3), "{x:?}: {fast} against {density}");
            let side = WallSide {
                density: 1010.0,
                pressure: 3.0e5,
                mean_pressure: 2.5e5,
                drag: 0.07,
                velocity: [2.0, -1.0, 5.0],
            };
            let scale = p.pressure_scale * p.mass / (side.density * side.density);
            let mut a = [0.0f64; 3];
            p.for_each_wall_point(x, |d| {
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let g_d = p.gravity[0] * d[0] + p.gravity[1] * d[1] + p.gravity[2] * d[2];
                let push = scale * (side.pressure + (side.mean_pressure - side.density * g_d).max(0.0));
                let (g, v) = (push * p.kernels.grad_over_r(r), side.drag * p.kernels.visc_laplacian(r));
                for k in 0..3 {
                    a[k] += f64::from(g * d[k] - v * side.velocity[k]);
                }
            });
            let fast = p.single_wall_acceleration(wall, z, side);
            let size = a.iter().map(|v| v.abs()).fold(1e-3, f64::max);
            for k in 0..3 {
                assert!((f64::from(fast[k]) - a[k]).abs() <= 1e-5 * size, "{x:?}: {fast:?} against {a:?}");
            }
        }
        assert!(tested.iter().all(|&n| n > 20), "particles beside each wall: {tested:?}");
    }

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

//! The two-way coupling of the fluid with rigid solids (paper §5.2, eq. 13–18): each step the
//! solids' samples are gathered into a grid, take the pressure extrapolated from the fluid
//! around them, and exchange pressure forces with the fluid particles in reach; the solids move
//! under the sum of those forces, gravity and their contacts with each other and the walls
//! ([`super::touch`]), and the contact impulses of eq. 15–17 stop a fluid
//! particle moving into a sample closer than the contact distance.

use super::*;

/// The solids' sample particles of the current step, sorted by cell.
pub(super) struct Samples {
    pub(super) grid: NeighbourGrid,
    /// The samples' bounding box grown by the kernel support: a fluid particle outside it has
    /// no sample within reach, and skips the grid's 27 cells.
    pub(super) reach_lo: [f32; 3],
    pub(super) reach_hi: [f32; 3],
    pub(super) position: Vec<[f32; 3]>,
    /// v_o + ω × r of each sample.
    pub(super) velocity: Vec<[f32; 3]>,
    pub(super) psi: Vec<f32>,
    pub(super) body: Vec<u32>,
    /// Each body's linear acceleration of the last step, for the pressure extrapolation.
    pub(super) body_acceleration: Vec<[f32; 3]>,
    /// p_b/ρ_b² of each sample, extrapolated from the fluid around it (Adami et al. 2012).
    pub(super) pressure_term: Vec<f32>,
}

impl Samples {
    pub(super) fn new(params: &FluidParams) -> Self {
        Self {
            grid: NeighbourGrid::new(params.kernels.h, params.domain_lo, params.domain_hi),
            reach_lo: [f32::MAX; 3],
            reach_hi: [f32::MIN; 3],
            position: Vec::new(),
            velocity: Vec::new(),
            psi: Vec::new(),
            body: Vec::new(),
            body_acceleration: Vec::new(),
            pressure_term: Vec::new(),
        }
    }

    /// Whether a sample may lie within the kernel support of `x`.
    #[inline]
    pub(super) fn within_reach(&self, x: [f32; 3]) -> bool {
        (0..3).all(|k| x[k] >= self.reach_lo[k] && x[k] <= self.reach_hi[k])
    }

    pub(super) fn gather(&mut self, bodies: &[RigidBody], h: f32) {
        let (mut position, mut velocity, mut psi, mut body) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (bi, b) in bodies.iter().enumerate() {
            position.extend(b.points());
            velocity.extend(b.point_velocities());
            psi.extend_from_slice(&b.psi);
            body.extend(std::iter::repeat_n(bi as u32, b.psi.len()));
        }
        self.grid.build(&position);
        let (lo, hi) = crate::sim::grid::bounds(&position);
        (self.reach_lo, self.reach_hi) = (lo.map(|v| v - h), hi.map(|v| v + h));
        let order = self.grid.order();
        self.position = order.iter().map(|&i| position[i as usize]).collect();
        self.velocity = order.iter().map(|&i| velocity[i as usize]).collect();
        self.psi = order.iter().map(|&i| psi[i as usize]).collect();
        self.body = order.iter().map(|&i| body[i as usize]).collect();
        self.body_acceleration = bodies.iter().map(|b| b.acceleration().map(|v| v as f32).into()).collect();
    }

    /// The pressure of each sample extrapolated from the fluid within the support (Adami, Hu &
    /// Adams 2012, eq. 27): p_b = (Σ_f p_f W_bf + (g − a_b)·Σ_f ρ_f (x_b − x_f) W_bf) / Σ_f W_bf,
    /// at least 0; ρ_b from the Tait equation. Stored as p_b/ρ_b².
    pub(super) fn extrapolate_pressure(&mut self, p: &FluidParams, grid: &NeighbourGrid, st: &FluidState) {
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

impl Fluid {
    /// The force on each solid sample from the fluid: the opposite of what it gives the fluid.
    pub(super) fn sample_forces(&self) -> Vec<[f64; 3]> {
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
                // The walls touch a sample as another solid would (`touch`).
                let w = super::touch::wall_contact(p, xb, samples.velocity[b]);
                [f[0] + w.x, f[1] + w.y, f[2] + w.z]
            })
            .collect()
    }

    /// Moves the solids one step under gravity, the fluid's forces, the walls and each other
    /// ([`super::touch`]).
    pub(super) fn move_bodies(&mut self, dt: f32) {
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
        let contacts = self.solid_contacts(true);
        let g = Vector3::from(self.params.gravity.map(f64::from));
        for ((body, (force, torque)), (push, twist)) in self.bodies.iter_mut().zip(totals).zip(contacts) {
            body.contact_force = push;
            body.integrate(force + push + g * body.mass, torque + twist, f64::from(dt));
        }
    }

    /// Contact impulses (eq. 15–17) for fluid particles closer than `contact_distance` to a solid
    /// sample, applied one after another in particle order, nearest sample first. The paper
    /// detects contact at 2R, the rest spacing, where the pressure coupling already holds the
    /// water: there every particle at rest touches, and the inelastic impulses carried 7–14 % of
    /// a floating box's weight (tests/suite/sph_solids.rs, measured) and lifted it; at the default 1.5R
    /// they only stop the particles that the pressure did not keep out.
    pub(super) fn contacts(&mut self) {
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
}

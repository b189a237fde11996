//! The walls of the domain box (see the module doc of `super`): the paper's spring–damper
//! boundary on the five closed faces, and the frozen half-lattice of boundary points behind
//! each wall (Akinci et al. 2012), whose density, pressure (extrapolated from the fluid, Adami,
//! Hu & Adams 2012) and no-slip drag a particle within the kernel support of a wall feels;
//! beside a single wall its points are summed as one lateral pattern per layer.

use super::*;

/// Every lateral offset (i·s, j·s) closer than h of one layer of a wall's frozen points (9 at
/// the default support h = 2s), one coordinate per array, padded to whole groups of [`LANES`]
/// with offsets far beyond the support (where every kernel is 0): the points beyond h at a
/// layer's depth add nothing either.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct WallLayer {
    a: Vec<f32>,
    b: Vec<f32>,
}

impl WallLayer {
    pub(super) fn new(h: f32, s: f32) -> Self {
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

impl FluidParams {
    /// The five closed walls as (axis, sign of the inward normal, wall coordinate).
    pub(super) fn walls(&self) -> [(usize, f32, f32); 5] {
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
    pub(super) fn for_each_wall_point(&self, x: [f32; 3], mut f: impl FnMut([f32; 3])) {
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
    pub(super) fn single_wall(&self, x: [f32; 3]) -> Option<((usize, f32, f32), f32)> {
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
    pub(super) fn wall_depths(&self, z: f32) -> impl Iterator<Item = f32> {
        let (h, s) = (self.kernels.h, self.spacing);
        (0..).map(move |k| z + s / 2.0 + k as f32 * s).take_while(move |&dn| dn < h)
    }

    /// Σ_b W(|x − x_b|) over a single wall's frozen points at distance z.
    pub(super) fn single_wall_density(&self, z: f32) -> f32 {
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
    pub(super) fn single_wall_acceleration(&self, wall: (usize, f32, f32), z: f32, particle: WallSide) -> [f32; 3] {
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
    pub(super) fn near_wall(&self, x: [f32; 3]) -> bool {
        self.wall_particles && self.walls().iter().any(|&(axis, sign, at)| (x[axis] - at) * sign < self.kernels.h)
    }
}

/// What the walls' pressure and drag on a particle depend on (see
/// [`FluidParams::single_wall_acceleration`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct WallSide {
    pub(super) density: f32,
    pub(super) pressure: f32,
    pub(super) mean_pressure: f32,
    pub(super) drag: f32,
    pub(super) velocity: [f32; 3],
}

/// Spring–damper walls on the five closed faces of the domain (the top is open).
pub(super) fn wall_acceleration(p: &FluidParams, x: [f32; 3], v: [f32; 3], a: &mut [f32; 3]) {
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
}

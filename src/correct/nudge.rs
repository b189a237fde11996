//! The video coupled by relaxation forces (`correct.mode = "nudge"`): Newtonian relaxation, or
//! nudging, as ocean and weather models assimilate observations, in place of the paper's §5.3
//! replacement of the state (Algorithm 1, the
//! `"replace"` mode). No particle is moved, added or removed: the pressure field the simulation
//! built stays consistent, and the water around a solid keeps its particles.
//!
//! After the substeps that reach frame k, per column c of the video's 2R lattice:
//!
//! 1. the height error e_c = w_c (H_c − S_c) between the video's level H (its height field
//!    smoothed over the lattice, [`ColumnLattice::level`]) and the simulated level by volume S
//!    ([`ColumnLattice::level_of`]: the particles per column, which the drift of step 2 moves),
//!    less w_c·ē (ē = Σe/Σw) so that the correction moves water and creates none: the
//!    particle count is fixed;
//! 2. the depth-uniform horizontal velocity Δū = ∇φ whose shallow-water divergence (paper
//!    eq. 4, linearised about the simulated depth D) removes the error over τ_h:
//!    −∇·(D ∇φ) = e/τ_h, five-point, zero flux at the border, solved by the conjugate gradients
//!    of the reconstruction (deterministic reductions). It is applied as a **drift**: a rate
//!    added to the particles' positions over the next frame's substeps and not to their
//!    momentum (incremental analysis update, in data assimilation's terms), horizontal w_c·Δū
//!    at every depth and vertical −ζ·w_c∇²φ at a height ζ over the bed, so that the drift is
//!    divergence-free and moves water between columns without compressing it;
//! 3. the flow: a_c = w_c (ū_video − ū_sim)/τ_v, with ū_video the horizontal velocity of the
//!    video column's top particle (the surface value of the velocity stage's eq. 4 flow) and
//!    ū_sim the mean horizontal velocity of the simulated particles in the column, each
//!    component bounded by g/4.
//!
//! The sph stage applies the drift and a_c to every fluid particle of the column, at any depth
//! (the vertical motion follows from the drift and the fluid's own pressure), for the substeps
//! to frame k + 1: held for a frame, so τ_h and τ_v are at least one frame.
//! A drift and not a velocity target: a target reaches the water only as fast as τ_v lets it
//! and then stays in its momentum, so the height error lags and persists. The simulated surface
//! is read from the bulk only (particles of at least half the rest density): spray above a
//! column is not its surface, and read as surface it makes the forcing feed the spray. The
//! measurements behind τ_h, τ_v, the drift and this guard are in docs/design.md ("The coupling
//! by relaxation").
//! The weight w_c tapers from 0 within `correct.taper` of a solid horizontally to 1 at
//! twice that: the water a solid displaces and the waves it makes are the simulation's own, not
//! errors. Output: a [`Field`] on the column lattice (row j at the j-th lowest y), planes `ax`,
//! `ay` [px/s²], `ux`, `uy` [px/s], `div` [1/s], `e` \[px\] and `w`.

use crate::artifact::{Field, ParticleKind, ParticleSet};
use crate::recon::cg;
use crate::sim::columns::ColumnLattice;
use crate::sim::grid::NeighbourGrid;

/// Nudging settings (scene `[correct]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NudgeParams {
    /// τ_h \[s\].
    pub height_relaxation: f64,
    /// τ_v \[s\].
    pub velocity_relaxation: f64,
    /// The taper's inner radius around solids \[px\] (0 within, 1 beyond twice it).
    pub solid_margin: f32,
    /// ρ₀ of the simulation: particles below half of it are spray, not surface.
    pub rest_density: f32,
    /// Bound on each component of the flow's acceleration [px/s²].
    pub max_acceleration: f64,
}

/// What one nudge computed.
#[derive(Clone, Debug)]
pub struct Nudge {
    /// `ax`, `ay`, `ux`, `uy`, `div`, `e`, `w` on the lattice.
    pub field: Field,
    /// The CG solve of step 2.
    pub solve: cg::CgReport,
    /// RMS of the weighted height error e \[px\].
    pub error_rms: f64,
    /// The mean height error ē removed from it \[px\] (the volume's drift per area).
    pub error_mean: f64,
}

/// One frame's surfaces on the column lattice, shared by the forcing and the diagnostics.
pub struct FrameSurfaces {
    pub lattice: ColumnLattice,
    /// The video's level ([`ColumnLattice::level`]).
    pub seen: Vec<Option<f32>>,
    /// The simulated level: its bulk's ([`bulk`]), by [`ColumnLattice::level_of`].
    pub simulated: Vec<Option<f32>>,
    /// The taper: 0 near solids, 1 away from them.
    pub weight: Vec<f64>,
    /// The simulation's water (fluid and splash) and its solids' samples.
    pub water: Vec<usize>,
    pub samples: Vec<[f32; 3]>,
}

impl FrameSurfaces {
    /// `seen`: the video's level; `bed`: the lowest particle centres of the video's volume.
    pub fn new(state: &ParticleSet, seen: Vec<Option<f32>>, lattice: ColumnLattice, bed: f32, p: &NudgeParams) -> Self {
        let kind = |i: usize| state.kind.as_ref().map_or(ParticleKind::Fluid, |k| k[i]);
        let (mut water, mut samples) = (Vec::new(), Vec::new());
        for i in 0..state.len() {
            if kind(i) == ParticleKind::Solid { samples.push(state.position[i]) } else { water.push(i) }
        }
        let simulated = lattice.level_of(&bulk(state, &water, p.rest_density), bed);
        let weight = taper(&lattice, &samples, p.solid_margin);
        Self { lattice, seen, simulated, weight, water, samples }
    }
}

/// The forcing for the frame after `state` (simulated: fluid, splash and solid particles) from the
/// video of the same frame: the `surfaces` of both and its `video` volume (the flow), whose
/// river bed is at `bed` (see the module doc).
pub fn nudge(state: &ParticleSet, surfaces: &FrameSurfaces, video: &ParticleSet, bed: f32, p: &NudgeParams) -> Nudge {
    let FrameSurfaces { lattice, seen, simulated: sim, weight, water, .. } = surfaces;
    let n = lattice.len();
    // 1. The weighted height error, less its weighted mean.
    let mut e: Vec<f64> = (0..n)
        .map(|c| match (seen[c], sim[c]) {
            (Some(h), Some(s)) => weight[c] * f64::from(h - s),
            _ => 0.0,
        })
        .collect();
    let total_weight: f64 = weight.iter().sum();
    let error_mean = if total_weight > 0.0 { e.iter().sum::<f64>() / total_weight } else { 0.0 };
    e.iter_mut().zip(weight).for_each(|(e, w)| *e -= w * error_mean);
    let error_rms = (e.iter().map(|e| e * e).sum::<f64>() / n.max(1) as f64).sqrt();
    // 2. −∇·(D∇φ) = e/τ_h.
    let depth: Vec<f64> = (0..n)
        .map(|c| f64::from(sim[c].or(seen[c]).map_or(lattice.spacing, |s| (s - bed).max(lattice.spacing))))
        .collect();
    let rhs: Vec<f64> = e.iter().map(|e| e / p.height_relaxation).collect();
    let (phi, solve) = solve_divergence(lattice, &depth, &rhs);
    // 3. The acceleration of the flow toward the video's.
    let video_flow = top_velocities(lattice, video);
    let sim_flow = mean_velocities(lattice, state, water);
    let [nx, ny] = lattice.dims;
    let s = f64::from(lattice.spacing);
    let gradient = |c: usize, axis: usize| -> f64 {
        let (i, j) = (c % nx, c / nx);
        let (k, len, step) = if axis == 0 { (i, nx, 1) } else { (j, ny, nx) };
        let lo = if k > 0 { c - step } else { c };
        let hi = if k + 1 < len { c + step } else { c };
        if lo == hi { 0.0 } else { (phi[hi] - phi[lo]) / (s * (hi - lo) as f64 / step as f64) }
    };
    // 4. The drift ∇φ and its divergence ∇²φ (five-point, zero flux at the border), tapered.
    let laplacian =
        |c: usize| -> f64 { faces(c, nx, ny).iter().flatten().map(|&m| phi[m] - phi[c]).sum::<f64>() / (s * s) };
    let mut field = Field::zeros(nx as u32, ny as u32, &["ax", "ay", "ux", "uy", "div", "e", "w"]);
    for c in 0..n {
        for axis in 0..2 {
            let a = weight[c] * f64::from(video_flow[c][axis] - sim_flow[c][axis]) / p.velocity_relaxation;
            field.planes[axis][c] = a.clamp(-p.max_acceleration, p.max_acceleration) as f32;
            field.planes[2 + axis][c] = (weight[c] * gradient(c, axis)) as f32;
        }
        field.planes[4][c] = (weight[c] * laplacian(c)) as f32;
        field.planes[5][c] = e[c] as f32;
        field.planes[6][c] = weight[c] as f32;
    }
    Nudge { field, solve, error_rms, error_mean }
}

/// The positions of the particles `water` of `state` that belong to the bulk: density at least
/// half of ρ₀ (an isolated spray particle has about a tenth; a surface particle about two
/// thirds). States without densities are taken whole.
pub fn bulk(state: &ParticleSet, water: &[usize], rest_density: f32) -> Vec<[f32; 3]> {
    water
        .iter()
        .filter(|&&i| state.density.as_ref().is_none_or(|d| d[i] >= 0.5 * rest_density))
        .map(|&i| state.position[i])
        .collect()
}

/// Per column, 0 within `margin` of a solid sample horizontally, rising linearly to 1 at twice
/// it; 1 everywhere without solids.
fn taper(lattice: &ColumnLattice, samples: &[[f32; 3]], margin: f32) -> Vec<f64> {
    if samples.is_empty() {
        return vec![1.0; lattice.len()];
    }
    let flat: Vec<[f32; 3]> = samples.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let reach = 2.0 * margin.max(lattice.spacing);
    let (lo, hi) = crate::sim::grid::bounds(&flat);
    let mut grid = NeighbourGrid::new(reach, [lo[0] - reach, lo[1] - reach, -1.0], [hi[0] + reach, hi[1] + reach, 1.0]);
    grid.build(&flat);
    (0..lattice.len())
        .map(|c| {
            let a = lattice.axis(c);
            let mut d2 = f32::MAX;
            let inside = (0..2).all(|k| a[k] > lo[k] - reach && a[k] < hi[k] + reach);
            if inside {
                grid.for_each_near([a[0], a[1], 0.0], |slot| {
                    let q = flat[grid.particle(slot)];
                    d2 = d2.min((q[0] - a[0]).powi(2) + (q[1] - a[1]).powi(2));
                });
            }
            let d = f64::from(d2.sqrt());
            let m = f64::from(margin.max(lattice.spacing));
            ((d - m) / m).clamp(0.0, 1.0)
        })
        .collect()
}

/// The horizontal velocity of each video column's top particle.
fn top_velocities(lattice: &ColumnLattice, video: &ParticleSet) -> Vec<[f32; 2]> {
    let mut top = vec![(f32::MIN, [0.0f32; 2]); lattice.len()];
    for (x, v) in video.position.iter().zip(&video.velocity) {
        let c = lattice.column(x[0], x[1]);
        if x[2] > top[c].0 {
            top[c] = (x[2], [v[0], v[1]]);
        }
    }
    top.into_iter().map(|(_, v)| v).collect()
}

/// The mean horizontal velocity of the particles `water` of `state` in each column (0 where
/// none), summed in particle order.
fn mean_velocities(lattice: &ColumnLattice, state: &ParticleSet, water: &[usize]) -> Vec<[f32; 2]> {
    let mut sum = vec![([0.0f64; 2], 0u32); lattice.len()];
    for &i in water {
        let (x, v) = (state.position[i], state.velocity[i]);
        let cell = &mut sum[lattice.column(x[0], x[1])];
        cell.0[0] += f64::from(v[0]);
        cell.0[1] += f64::from(v[1]);
        cell.1 += 1;
    }
    sum.into_iter()
        .map(|(s, k)| if k == 0 { [0.0; 2] } else { [(s[0] / f64::from(k)) as f32, (s[1] / f64::from(k)) as f32] })
        .collect()
}

/// The five-point neighbours of column `c` on an `nx`×`ny` lattice (left, right, below, above),
/// `None` past the border.
fn faces(c: usize, nx: usize, ny: usize) -> [Option<usize>; 4] {
    let (i, j) = (c % nx, c / nx);
    [(i > 0).then(|| c - 1), (i + 1 < nx).then(|| c + 1), (j > 0).then(|| c - nx), (j + 1 < ny).then(|| c + nx)]
}

/// Solves −∇·(D∇φ) = rhs on the lattice (five-point, zero flux at the border; the constant is
/// fixed by a small multiple of φ added to the operator) by preconditioned CG.
fn solve_divergence(lattice: &ColumnLattice, depth: &[f64], rhs: &[f64]) -> (Vec<f64>, cg::CgReport) {
    let [nx, ny] = lattice.dims;
    let inv_s2 = 1.0 / f64::from(lattice.spacing).powi(2);
    let mean_depth = depth.iter().sum::<f64>() / depth.len().max(1) as f64;
    let shift = 1e-6 * mean_depth * inv_s2;
    let diag: Vec<f64> = (0..nx * ny)
        .map(|c| shift + faces(c, nx, ny).iter().flatten().map(|&m| 0.5 * (depth[c] + depth[m]) * inv_s2).sum::<f64>())
        .collect();
    let apply = |v: &[f64], out: &mut [f64]| {
        use rayon::prelude::*;
        out.par_iter_mut().enumerate().for_each(|(c, o)| {
            let mut a = shift * v[c];
            for &m in faces(c, nx, ny).iter().flatten() {
                a += 0.5 * (depth[c] + depth[m]) * inv_s2 * (v[c] - v[m]);
            }
            *o = a;
        });
    };
    let mut phi = vec![0.0; nx * ny];
    let report = cg::solve(apply, &diag, rhs, &mut phi, 1e-4, 500);
    (phi, report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::forcing::ColumnForcing;

    /// Relaxation over 0.2 s (height) and 0.04 s (flow), the taper's inner radius `margin`.
    fn params(margin: f32) -> NudgeParams {
        NudgeParams {
            height_relaxation: 0.2,
            velocity_relaxation: 0.04,
            solid_margin: margin,
            rest_density: 1000.0,
            max_acceleration: 1e4,
        }
    }

    /// A still column lattice of `nx`×`ny` columns at 3 px with tops at `top(i, j)`.
    fn volume(nx: usize, ny: usize, top: impl Fn(usize, usize) -> f32) -> ParticleSet {
        let mut position = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                let t = top(i, j);
                let mut z = t;
                while z > 0.0 {
                    position.push([1.0 + 3.0 * i as f32, 1.0 + 3.0 * j as f32, z]);
                    z -= 3.0;
                }
            }
        }
        let n = position.len();
        ParticleSet { id: (0..n as u32).collect(), position, velocity: vec![[0.0; 3]; n], ..Default::default() }
    }

    #[test]
    fn the_drift_moves_the_water_to_the_video_level_in_its_relaxation_time() {
        // The simulation is flat at 30 px; the video has a hump of 2 px in the middle.
        let (nx, ny) = (24, 16);
        let sim = volume(nx, ny, |_, _| 30.0);
        let hump = |i: usize, j: usize| {
            let r2 = (i as f32 - 12.0).powi(2) + (j as f32 - 8.0).powi(2);
            30.0 + 2.0 * (-r2 / 8.0).exp()
        };
        let video = volume(nx, ny, hump);
        let lattice = ColumnLattice::of(&video.position, 3.0).unwrap().smoothed(2.0);
        assert_eq!(lattice.dims, [nx, ny]);
        let p = params(12.0);
        // The particles the video's surface holds, as its height field gives them (its own
        // particles hold whole layers).
        let held: Vec<([f64; 2], f64)> = (0..lattice.len())
            .map(|c| {
                let a = lattice.axis(c);
                ([f64::from(a[0]), f64::from(a[1])], (f64::from(hump(c % nx, c / nx)) - 3.0) / 3.0 + 1.0)
            })
            .collect();
        let seen = lattice.level(&held, 3.0);
        let surfaces = FrameSurfaces::new(&sim, seen.clone(), lattice, 3.0, &p);
        let out = nudge(&sim, &surfaces, &video, 3.0, &p);
        assert!(out.solve.converged, "{:?}", out.solve);
        let plane = |name: &str| out.field.plane(name).unwrap().to_vec();
        let (ux, uy) = (plane("ux"), plane("uy"));
        // Water drifts toward the hump: left of it +x, right of it −x; still water is not pushed.
        assert!(ux[8 * nx + 9] > 0.0 && ux[8 * nx + 15] < 0.0, "{} {}", ux[8 * nx + 9], ux[8 * nx + 15]);
        assert!(uy[5 * nx + 12] > 0.0 && uy[11 * nx + 12] < 0.0);
        assert!(plane("ax").iter().chain(&plane("ay")).all(|a| *a == 0.0));
        // Drifted for τ_h, the particles stand at the video's level: the error falls by more than
        // 80 % (86 % measured; the centred gradient is not quite the five-point operator's).
        let forcing =
            ColumnForcing { lattice, ax: plane("ax"), ay: plane("ay"), ux, uy, div: plane("div"), floor: 3.0 - 1.5 };
        let mut moved = sim.position.clone();
        let steps = 200;
        let dt = (p.height_relaxation / f64::from(steps)) as f32;
        for _ in 0..steps {
            for x in &mut moved {
                let d = forcing.drift(*x);
                (0..3).for_each(|k| x[k] += d[k] * dt);
            }
        }
        let error = |level: &[Option<f32>]| -> f64 {
            let d: Vec<f64> = level.iter().zip(&seen).map(|(a, b)| f64::from(a.unwrap() - b.unwrap())).collect();
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt()
        };
        let (before, after) = (error(&lattice.level_of(&sim.position, 3.0)), error(&lattice.level_of(&moved, 3.0)));
        assert!(before > 0.2 && after < 0.2 * before, "level error {before} px before, {after} px after");
        // The hump's column rises with the water drifting in (the vertical drift lifts it).
        let top = |x: &[[f32; 3]], c: usize| {
            x.iter().filter(|q| lattice.column(q[0], q[1]) == c).fold(0.0f32, |m, q| m.max(q[2]))
        };
        let c = 8 * nx + 12;
        assert!(top(&moved, c) > top(&sim.position, c) + 0.5, "the hump's column rose {}", top(&moved, c));
        // No net source: the error's weighted mean is removed.
        let e = plane("e");
        assert!(e.iter().map(|&v| f64::from(v)).sum::<f64>().abs() < 1e-3);
    }

    #[test]
    fn the_forcing_vanishes_near_a_solid_and_without_error() {
        let (nx, ny) = (20, 20);
        let flat = volume(nx, ny, |_, _| 20.0);
        let mut sim = flat.clone();
        sim.kind = Some(vec![ParticleKind::Fluid; sim.len()]);
        sim.position.push([31.0, 31.0, 20.0]);
        sim.velocity.push([0.0; 3]);
        sim.id.push(99_999);
        sim.kind.as_mut().unwrap().push(ParticleKind::Solid);
        let lattice = ColumnLattice::of(&flat.position, 3.0).unwrap();
        let p = params(9.0);
        let surfaces = FrameSurfaces::new(&sim, lattice.level_of(&flat.position, 2.0), lattice, 2.0, &p);
        let out = nudge(&sim, &surfaces, &flat, 0.0, &p);
        assert!(out.field.planes[..5].iter().flatten().all(|a| a.abs() < 1e-6));
        let w = out.field.plane("w").unwrap();
        assert_eq!(w[lattice.column(31.0, 31.0)], 0.0);
        assert_eq!(w[lattice.column(1.0, 1.0)], 1.0);
    }
}

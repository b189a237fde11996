//! The fluid's two pair sums over the neighbour lists (paper eq. 9 and 12), eight pairs at a
//! time: Σⱼ W(rᵢⱼ) for the density, and for the acceleration
//!
//!   Σⱼ m·s·(pᵢ/ρᵢ² + pⱼ/ρⱼ²)·g(rᵢⱼ)·(xᵢ − xⱼ) + Σⱼ μm/(ρᵢρⱼ)·∇²W_visc(rᵢⱼ)·(vⱼ − vᵢ)
//!
//! with ∇W(r⃗) = −g(r)·r⃗ and s the lattice's gradient normalisation (see [`super::fluid`]).
//!
//! The attributes are read from one array each (struct of arrays, [`Lanes`]) and a list is
//! taken in groups of [`LANES`] neighbours: each lane keeps its own running sum, and the lanes
//! are added in one fixed tree at the end, so the result depends only on the list, never on the
//! thread count or the instruction set. The last group of a list is padded with a slot past the
//! particles, far from all of them, where every kernel is 0. On x86-64 the same code is also
//! compiled for AVX2 and chosen at run time when the processor has it; without fused
//! multiply–adds both builds round alike, so they give the same bits (tested below).

use rayon::prelude::*;

use super::kernels::Kernels;
use super::neighbours::NeighbourLists;

/// Pairs evaluated side by side (one AVX2 register of f32).
pub const LANES: usize = 8;

/// Particles per parallel task.
const CHUNK: usize = 1024;

/// Where the padding slot sits [px]: its kernels vanish at any particle of a domain smaller
/// than this, and its distances stay finite in f32.
const FAR: f32 = 1.0e6;

/// The particle attributes the pair sums read, one array each, plus the padding slot at the
/// end (position [`FAR`], everything else 0).
#[derive(Clone, Debug, Default)]
pub struct Lanes {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    vx: Vec<f32>,
    vy: Vec<f32>,
    vz: Vec<f32>,
    /// p/ρ² of each particle.
    pressure_term: Vec<f32>,
    /// 1/ρ of each particle.
    inv_rho: Vec<f32>,
}

impl Lanes {
    /// Copies the positions in (no allocation once sized).
    pub fn load_positions(&mut self, position: &[[f32; 3]]) {
        for (k, v) in [&mut self.x, &mut self.y, &mut self.z].into_iter().enumerate() {
            v.clear();
            v.extend(position.iter().map(|p| p[k]));
            v.push(FAR);
        }
    }

    /// Copies velocities, p/ρ² and 1/ρ in, after [`Lanes::load_positions`] of the same
    /// particles.
    pub fn load_motion(&mut self, velocity: &[[f32; 3]], density: &[f32], pressure: &[f32]) {
        for (k, v) in [&mut self.vx, &mut self.vy, &mut self.vz].into_iter().enumerate() {
            v.clear();
            v.extend(velocity.iter().map(|u| u[k]));
            v.push(0.0);
        }
        self.pressure_term.clear();
        self.pressure_term.par_extend(pressure.par_iter().zip(density).map(|(p, r)| p / (r * r)));
        self.pressure_term.push(0.0);
        self.inv_rho.clear();
        self.inv_rho.par_extend(density.par_iter().map(|r| 1.0 / r));
        self.inv_rho.push(0.0);
    }

    /// Particles loaded (the padding slot not counted).
    fn len(&self) -> usize {
        self.x.len().saturating_sub(1)
    }

    pub fn pressure_term(&self, i: usize) -> f32 {
        self.pressure_term[i]
    }
}

/// Constants of the acceleration sum: m·s and μ·m (see the module doc).
#[derive(Clone, Copy, Debug)]
pub struct ForceScales {
    pub pressure_mass: f32,
    pub drag_mass: f32,
}

/// `out[i]` = Σⱼ W(rᵢⱼ) over particle i's list.
pub fn kernel_sums(out: &mut [f32], lists: &NeighbourLists, lanes: &Lanes, kernels: &Kernels) {
    assert_eq!(out.len(), lanes.len(), "one sum per loaded particle");
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { kernel_sums_avx2(c * CHUNK, chunk, lists, lanes, kernels) };
        }
        kernel_sums_chunk(c * CHUNK, chunk, lists, lanes, kernels);
    });
}

/// `out[i]` = the pressure and viscous acceleration of particle i from its list (see the
/// module doc).
pub fn accelerations(
    out: &mut [[f32; 3]],
    lists: &NeighbourLists,
    lanes: &Lanes,
    kernels: &Kernels,
    scales: ForceScales,
) {
    assert_eq!(out.len(), lanes.len(), "one acceleration per loaded particle");
    assert_eq!(lanes.vx.len(), lanes.x.len(), "motion loaded for the same particles");
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { accelerations_avx2(c * CHUNK, chunk, lists, lanes, kernels, scales) };
        }
        accelerations_chunk(c * CHUNK, chunk, lists, lanes, kernels, scales);
    });
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn kernel_sums_avx2(first: usize, out: &mut [f32], lists: &NeighbourLists, lanes: &Lanes, kernels: &Kernels) {
    kernel_sums_chunk(first, out, lists, lanes, kernels);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn accelerations_avx2(
    first: usize,
    out: &mut [[f32; 3]],
    lists: &NeighbourLists,
    lanes: &Lanes,
    kernels: &Kernels,
    scales: ForceScales,
) {
    accelerations_chunk(first, out, lists, lanes, kernels, scales);
}

/// The [`LANES`] entries of `row` from `start` on, padded with `pad` past its end.
#[inline(always)]
fn group_at(row: &[u32], start: usize, pad: u32) -> [u32; LANES] {
    match row.get(start..start + LANES) {
        Some(whole) => whole.try_into().expect("LANES entries"),
        None => {
            let mut group = [pad; LANES];
            group[..row.len() - start].copy_from_slice(&row[start..]);
            group
        }
    }
}

/// The lanes' sums added in one fixed tree.
#[inline(always)]
fn total(a: [f32; LANES]) -> f32 {
    let h = [a[0] + a[4], a[1] + a[5], a[2] + a[6], a[3] + a[7]];
    (h[0] + h[2]) + (h[1] + h[3])
}

#[inline(always)]
fn kernel_sums_chunk(first: usize, out: &mut [f32], lists: &NeighbourLists, lanes: &Lanes, kernels: &Kernels) {
    let n = lanes.x.len();
    let (x, y, z) = (&lanes.x[..n], &lanes.y[..n], &lanes.z[..n]);
    let pad = (n - 1) as u32;
    for (i, sum) in (first..).zip(out.iter_mut()) {
        let (xi, yi, zi) = (x[i], y[i], z[i]);
        let mut acc = [0.0f32; LANES];
        let row = lists.of(i);
        for start in (0..row.len()).step_by(LANES) {
            let group = group_at(row, start, pad);
            for (a, &j) in acc.iter_mut().zip(&group) {
                // min: an index the compiler can see is in bounds (lists hold slots < n − 1).
                let j = (j as usize).min(n - 1);
                let (dx, dy, dz) = (xi - x[j], yi - y[j], zi - z[j]);
                *a += kernels.w_at((dx * dx + dy * dy + dz * dz).sqrt());
            }
        }
        *sum = total(acc);
    }
}

#[inline(always)]
fn accelerations_chunk(
    first: usize,
    out: &mut [[f32; 3]],
    lists: &NeighbourLists,
    lanes: &Lanes,
    kernels: &Kernels,
    scales: ForceScales,
) {
    let n = lanes.x.len();
    let (x, y, z) = (&lanes.x[..n], &lanes.y[..n], &lanes.z[..n]);
    let (vx, vy, vz) = (&lanes.vx[..n], &lanes.vy[..n], &lanes.vz[..n]);
    let (pt, inv_rho) = (&lanes.pressure_term[..n], &lanes.inv_rho[..n]);
    let pad = (n - 1) as u32;
    for (i, acc) in (first..).zip(out.iter_mut()) {
        let (xi, yi, zi) = (x[i], y[i], z[i]);
        let (vxi, vyi, vzi) = (vx[i], vy[i], vz[i]);
        let (own, drag_i) = (pt[i], scales.drag_mass * inv_rho[i]);
        let (mut ax, mut ay, mut az) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
        let row = lists.of(i);
        for start in (0..row.len()).step_by(LANES) {
            let group = group_at(row, start, pad);
            for (l, &j) in group.iter().enumerate() {
                let j = (j as usize).min(n - 1);
                let (dx, dy, dz) = (xi - x[j], yi - y[j], zi - z[j]);
                let r2 = dx * dx + dy * dy + dz * dz;
                let r = r2.sqrt();
                let fp = scales.pressure_mass * (own + pt[j]) * kernels.grad_over_r(r);
                // A particle on top of another (r = 0) gets no drag from it: no direction
                // separates them.
                let apart = f32::from(u8::from(r2 > 0.0));
                let fv = apart * drag_i * inv_rho[j] * kernels.visc_laplacian(r);
                ax[l] += fp * dx + fv * (vx[j] - vxi);
                ay[l] += fp * dy + fv * (vy[j] - vyi);
                az[l] += fp * dz + fv * (vz[j] - vzi);
            }
        }
        *acc = [total(ax), total(ay), total(az)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::NeighbourGrid;
    use crate::synth::Rng;

    /// Random particles sorted by cell, their lists, and their attributes loaded.
    struct Scene {
        pos: Vec<[f32; 3]>,
        lists: NeighbourLists,
        lanes: Lanes,
        k: Kernels,
        vel: Vec<[f32; 3]>,
        rho: Vec<f32>,
        pr: Vec<f32>,
    }

    fn scene(n: usize) -> Scene {
        let mut rng = Rng::new(5);
        let mut pos: Vec<[f32; 3]> = (0..n).map(|_| [0, 1, 2].map(|_| rng.uniform(0.0, 24.0) as f32)).collect();
        let kernels = Kernels::new(4.0);
        let mut lists = NeighbourLists::new(kernels.h, 0.5);
        let mut grid = NeighbourGrid::new(lists.reach(), [0.0; 3], [24.0; 3]);
        grid.build(&pos);
        pos = grid.order().iter().map(|&i| pos[i as usize]).collect();
        grid.build(&pos);
        lists.build(&grid, &pos);
        let vel: Vec<[f32; 3]> = (0..n).map(|_| [0, 1, 2].map(|_| rng.uniform(-5.0, 5.0) as f32)).collect();
        let rho: Vec<f32> = (0..n).map(|_| rng.uniform(900.0, 1100.0) as f32).collect();
        let pr: Vec<f32> = (0..n).map(|_| rng.uniform(0.0, 2.0e5) as f32).collect();
        let mut lanes = Lanes::default();
        lanes.load_positions(&pos);
        lanes.load_motion(&vel, &rho, &pr);
        Scene { pos, lists, lanes, k: kernels, vel, rho, pr }
    }

    /// The brute-force twin: every pair of particles, one at a time, in f64.
    #[test]
    fn the_lane_sums_match_every_pair_summed_one_by_one() {
        let Scene { pos, lists, lanes, k, vel, rho, pr } = scene(1500);
        let n = pos.len();
        let scales = ForceScales { pressure_mass: 0.8, drag_mass: 0.3 };
        let mut sums = vec![0.0; n];
        kernel_sums(&mut sums, &lists, &lanes, &k);
        let mut acc = vec![[0.0; 3]; n];
        accelerations(&mut acc, &lists, &lanes, &k, scales);
        for i in 0..n {
            let (mut w, mut a) = (0.0f64, [0.0f64; 3]);
            for j in (0..n).filter(|&j| j != i) {
                let d = [0, 1, 2].map(|c| pos[i][c] - pos[j][c]);
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                w += f64::from(k.w_at(r));
                let terms = pr[i] / (rho[i] * rho[i]) + pr[j] / (rho[j] * rho[j]);
                let fp = f64::from(scales.pressure_mass * terms * k.grad_over_r(r));
                let fv = f64::from(scales.drag_mass / (rho[i] * rho[j]) * k.visc_laplacian(r));
                for c in 0..3 {
                    a[c] += fp * f64::from(d[c]) + fv * f64::from(vel[j][c] - vel[i][c]);
                }
            }
            assert!(
                (f64::from(sums[i]) - w).abs() <= 1e-5 * w.max(1e-3),
                "particle {i}: W sum {} against {w}",
                sums[i]
            );
            let scale = a.iter().map(|v| v.abs()).fold(1.0, f64::max);
            for c in 0..3 {
                assert!(
                    (f64::from(acc[i][c]) - a[c]).abs() <= 1e-5 * scale,
                    "particle {i}: {:?} against {a:?}",
                    acc[i]
                );
            }
        }
    }

    /// The AVX2 build and the portable one give the same bits.
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let Scene { pos, lists, lanes, k, .. } = scene(2500);
        let n = pos.len();
        let scales = ForceScales { pressure_mass: 0.8, drag_mass: 0.3 };
        let (mut sums, mut acc) = (vec![0.0; n], vec![[0.0; 3]; n]);
        kernel_sums_chunk(0, &mut sums, &lists, &lanes, &k);
        accelerations_chunk(0, &mut acc, &lists, &lanes, &k, scales);
        let (mut fast_sums, mut fast_acc) = (vec![0.0; n], vec![[0.0; 3]; n]);
        kernel_sums(&mut fast_sums, &lists, &lanes, &k);
        accelerations(&mut fast_acc, &lists, &lanes, &k, scales);
        assert!(sums.iter().zip(&fast_sums).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(acc.iter().flatten().zip(fast_acc.iter().flatten()).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

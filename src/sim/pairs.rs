//! The fluid's two pair sums over the neighbour lists (paper eq. 9 and 12), eight pairs at a
//! time: Σⱼ W(rᵢⱼ) for the density, and for the acceleration
//!
//!   Σⱼ m·s·(pᵢ/ρᵢ² + pⱼ/ρⱼ²)·g(rᵢⱼ)·(xᵢ − xⱼ) + Σⱼ μm/(ρᵢρⱼ)·∇²W_visc(rᵢⱼ)·(vⱼ − vᵢ)
//!
//! with ∇W(r⃗) = −g(r)·r⃗ and s the lattice's gradient normalisation (see [`super::fluid`]);
//! for the particles near a wall the acceleration pass also sums Σⱼ W(rᵢⱼ) and Σⱼ W(rᵢⱼ)·pⱼ, the
//! Shepard mean of the pressure that the wall mirrors ([`Shepard`]).
//!
//! A list is taken in groups of [`LANES`] neighbours: each lane keeps its own running sum, and
//! the lanes are added in one fixed tree at the end, so the result depends only on the list,
//! never on the thread count or the instruction set. The last group of a list is padded with a
//! slot past the particles, far from all of them, where every kernel is 0. The density reads
//! the positions one coordinate per array ([`Lanes`]); the acceleration reads one 32-byte record
//! per neighbour. On x86-64 an AVX2 build in intrinsics (coordinates gathered eight at a time,
//! records loaded whole and transposed) is chosen at run time when the processor has it; it
//! performs the portable build's operations lane for lane, without fused multiply–adds, so both
//! give the same bits (tested below). On the 224,640-particle bench lattice (2 cores) the
//! density pass took 11.5 ms per step written as eight scalar lanes for the compiler to
//! vectorise (it built the gathers from single-element inserts) and 5.6–5.9 ms in intrinsics; the
//! acceleration 11.5 and 9.0–9.4 ms, gathers and transposes alike. Copying a list's last group
//! into a padded array before a vector load cost 1.6 and 2.1 ms of those (the load waited for
//! the copy's stores); the AVX2 build masks that load instead (measured).

use rayon::prelude::*;

use super::kernels::Kernels;
use super::neighbours::NeighbourLists;

/// Pairs evaluated side by side (one AVX2 register of f32).
pub const LANES: usize = 8;

/// Particles per parallel task.
const CHUNK: usize = 1024;

/// Where the padding slot sits \[px\]: its kernels vanish at any particle of a domain smaller
/// than this, and its distances stay finite in f32.
pub(super) const FAR: f32 = 1.0e6;

/// What the acceleration sum reads of a neighbour, in one aligned record: position, p/ρ²,
/// velocity, 1/ρ (one 256-bit load).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
struct Motion([f32; 8]);

/// The particle attributes the pair sums read, plus the padding slot at the end (position
/// [`FAR`], everything else 0): the positions one coordinate per array, for the density, and
/// one [`Motion`] record per particle, for the acceleration.
#[derive(Clone, Debug, Default)]
pub struct Lanes {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    motion: Vec<Motion>,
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

    /// Copies positions, velocities, p/ρ² and 1/ρ into the records.
    pub fn load_motion(&mut self, position: &[[f32; 3]], velocity: &[[f32; 3]], density: &[f32], pressure: &[f32]) {
        self.motion.clear();
        self.motion.par_extend(
            position
                .par_iter()
                .zip(velocity)
                .zip(density.par_iter().zip(pressure))
                .map(|((x, v), (r, p))| Motion([x[0], x[1], x[2], p / (r * r), v[0], v[1], v[2], 1.0 / r])),
        );
        // 1/ρ = 1, not 0: the Shepard sum reads p = (p/ρ²)/(1/ρ)², 0 here (every kernel is 0).
        self.motion.push(Motion([FAR, FAR, FAR, 0.0, 0.0, 0.0, 0.0, 1.0]));
    }

    /// Particles loaded (the padding slot not counted).
    fn len(&self) -> usize {
        self.x.len().saturating_sub(1)
    }

    /// p/ρ² of particle i.
    pub fn pressure_term(&self, i: usize) -> f32 {
        self.motion[i].0[3]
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
        if crate::simd::has_avx2() {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { avx2::kernel_sums_chunk(c * CHUNK, chunk, lists, lanes, kernels) };
        }
        kernel_sums_chunk(c * CHUNK, chunk, lists, lanes, kernels);
    });
}

/// The particles that also want the Shepard sums of the pressure (those near a wall, whose
/// mirrored pressure is the mean around them), and where those go: for particle i with
/// `near[i]`, `sums[i]` = (Σⱼ W(rᵢⱼ), Σⱼ W(rᵢⱼ)·pⱼ) over its list, pⱼ read back from the
/// records as (p/ρ²)ⱼ/(1/ρ)ⱼ². Summed in the acceleration pass from the records it loads anyway:
/// as a loop of its own, one neighbour at a time, it took 2 of the 4.3 ms per step that the
/// wall terms cost on the bench lattice (measured).
pub struct Shepard<'a> {
    pub near: &'a [bool],
    pub sums: &'a mut [[f32; 2]],
}

/// `out[i]` = the pressure and viscous acceleration of particle i from its list (see the
/// module doc), and the Shepard sums of `shepard`.
pub fn accelerations(
    out: &mut [[f32; 3]],
    shepard: Shepard,
    lists: &NeighbourLists,
    lanes: &Lanes,
    kernels: &Kernels,
    scales: ForceScales,
) {
    assert_eq!(out.len(), lanes.len(), "one acceleration per loaded particle");
    assert_eq!(lanes.motion.len(), lanes.x.len(), "motion loaded for the same particles");
    assert!(
        shepard.near.len() == out.len() && shepard.sums.len() == out.len(),
        "one Shepard flag and sum per particle"
    );
    out.par_chunks_mut(CHUNK).zip(shepard.sums.par_chunks_mut(CHUNK)).enumerate().for_each(|(c, (chunk, sums))| {
        let near = &shepard.near[c * CHUNK..c * CHUNK + chunk.len()];
        let shepard = Shepard { near, sums };
        #[cfg(target_arch = "x86_64")]
        if crate::simd::has_avx2() {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { avx2::accelerations_chunk(c * CHUNK, chunk, shepard, lists, lanes, kernels, scales) };
        }
        accelerations_chunk(c * CHUNK, chunk, shepard, lists, lanes, kernels, scales);
    });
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
pub(crate) fn total(a: [f32; LANES]) -> f32 {
    let h = [a[0] + a[4], a[1] + a[5], a[2] + a[6], a[3] + a[7]];
    (h[0] + h[2]) + (h[1] + h[3])
}

/// The portable build of [`kernel_sums`] for particles `first..first + out.len()`.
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

/// The portable build of [`accelerations`] for particles `first..first + out.len()`.
fn accelerations_chunk(
    first: usize,
    out: &mut [[f32; 3]],
    shepard: Shepard,
    lists: &NeighbourLists,
    lanes: &Lanes,
    kernels: &Kernels,
    scales: ForceScales,
) {
    let motion = &lanes.motion[..];
    let n = motion.len();
    let pad = (n - 1) as u32;
    for (((i, acc), &near), sums) in (first..).zip(out.iter_mut()).zip(shepard.near).zip(shepard.sums.iter_mut()) {
        let [xi, yi, zi, own, vxi, vyi, vzi, inv_rho_i] = motion[i].0;
        let drag_i = scales.drag_mass * inv_rho_i;
        let (mut ax, mut ay, mut az) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
        let (mut w_sum, mut wp_sum) = ([0.0f32; LANES], [0.0f32; LANES]);
        let row = lists.of(i);
        for start in (0..row.len()).step_by(LANES) {
            let group = group_at(row, start, pad);
            for (l, &j) in group.iter().enumerate() {
                let [xj, yj, zj, pt_j, vxj, vyj, vzj, inv_rho_j] = motion[(j as usize).min(n - 1)].0;
                let (dx, dy, dz) = (xi - xj, yi - yj, zi - zj);
                let r2 = dx * dx + dy * dy + dz * dz;
                let r = r2.sqrt();
                let fp = scales.pressure_mass * (own + pt_j) * kernels.grad_over_r(r);
                // A particle on top of another (r = 0) gets no drag from it: no direction
                // separates them.
                let apart = f32::from(u8::from(r2 > 0.0));
                let fv = apart * drag_i * inv_rho_j * kernels.visc_laplacian(r);
                ax[l] += fp * dx + fv * (vxj - vxi);
                ay[l] += fp * dy + fv * (vyj - vyi);
                az[l] += fp * dz + fv * (vzj - vzi);
                if near {
                    let w = kernels.w_at(r);
                    w_sum[l] += w;
                    wp_sum[l] += w * (pt_j / (inv_rho_j * inv_rho_j));
                }
            }
        }
        *acc = [total(ax), total(ay), total(az)];
        if near {
            *sums = [total(w_sum), total(wp_sum)];
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2;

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
        lanes.load_motion(&pos, &vel, &rho, &pr);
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
        let (mut acc, mut shepard) = (vec![[0.0; 3]; n], vec![[-1.0; 2]; n]);
        // Every third particle wants the Shepard sums.
        let near: Vec<bool> = (0..n).map(|i| i % 3 == 0).collect();
        accelerations(&mut acc, Shepard { near: &near, sums: &mut shepard }, &lists, &lanes, &k, scales);
        for i in 0..n {
            let (mut w, mut wp, mut a) = (0.0f64, 0.0f64, [0.0f64; 3]);
            for j in (0..n).filter(|&j| j != i) {
                let d = [0, 1, 2].map(|c| pos[i][c] - pos[j][c]);
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                w += f64::from(k.w_at(r));
                wp += f64::from(k.w_at(r)) * f64::from(pr[j]);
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
            if near[i] {
                let [sw, swp] = shepard[i].map(f64::from);
                assert!((sw - w).abs() <= 1e-5 * w.max(1e-3), "particle {i}: Shepard W sum {sw} against {w}");
                assert!((swp - wp).abs() <= 1e-5 * wp.max(1.0), "particle {i}: Shepard W·p sum {swp} against {wp}");
            } else {
                assert_eq!(shepard[i], [-1.0; 2], "particle {i} asked for no Shepard sums");
            }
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
        if !crate::simd::parity_testable("every_instruction_set_gives_the_same_bits") {
            return;
        }
        let Scene { pos, lists, lanes, k, .. } = scene(2500);
        let n = pos.len();
        let scales = ForceScales { pressure_mass: 0.8, drag_mass: 0.3 };
        let near: Vec<bool> = (0..n).map(|i| i % 2 == 1).collect();
        let (mut sums, mut acc, mut shepard) = (vec![0.0; n], vec![[0.0; 3]; n], vec![[0.0; 2]; n]);
        kernel_sums_chunk(0, &mut sums, &lists, &lanes, &k);
        accelerations_chunk(0, &mut acc, Shepard { near: &near, sums: &mut shepard }, &lists, &lanes, &k, scales);
        let (mut fast_sums, mut fast_acc, mut fast_shepard) = (vec![0.0; n], vec![[0.0; 3]; n], vec![[0.0; 2]; n]);
        kernel_sums(&mut fast_sums, &lists, &lanes, &k);
        accelerations(&mut fast_acc, Shepard { near: &near, sums: &mut fast_shepard }, &lists, &lanes, &k, scales);
        assert!(sums.iter().zip(&fast_sums).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(acc.iter().flatten().zip(fast_acc.iter().flatten()).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(shepard.iter().flatten().zip(fast_shepard.iter().flatten()).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(shepard.iter().skip(1).step_by(2).all(|s| s[0] > 0.0));
    }
}

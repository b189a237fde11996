//! The volume particles' velocity and acceleration (paper §4.4, eq. 8): each particle's is its
//! column top's times (z − z_b)/(s − z_b), averaged over the neighbours within σ with the
//! weights W(d) = 1 − 3d/(2σ) + d³/(2σ³); the bed layer stays at rest. The sums run
//! [`LANES`] neighbours at a time, portable or in AVX2 (`avx2.rs`), to the same bits.

use rayon::prelude::*;

use super::tops::ColumnTop;
use crate::sim::pairs::total;

#[cfg(target_arch = "x86_64")]
mod avx2;

/// Eq. 8.
pub fn kernel(d: f64, sigma: f64) -> f64 {
    if d > sigma {
        0.0
    } else {
        let x = d / sigma;
        1.0 - 1.5 * x + 0.5 * x * x * x
    }
}

/// Columns per parallel task of the filling and the smoothing.
pub(super) const COLUMNS_PER_TASK: usize = 64;

/// `data`, one value per particle, cut into the parallel tasks' parts: each task's columns
/// (`start` as in [`Columns`]) and their particles' values.
pub(super) fn per_task<'a, T>(data: &'a mut [T], start: &[usize]) -> Vec<(std::ops::Range<usize>, &'a mut [T])> {
    let columns = start.len() - 1;
    let mut rest = data;
    (0..columns.div_ceil(COLUMNS_PER_TASK))
        .map(|t| {
            let cols = t * COLUMNS_PER_TASK..((t + 1) * COLUMNS_PER_TASK).min(columns);
            let (part, tail) = std::mem::take(&mut rest).split_at_mut(start[cols.end] - start[cols.start]);
            rest = tail;
            (cols, part)
        })
        .collect()
}

/// The particle columns: heights, the factor (z − z_b)/(s − z_b) of each particle, and the
/// column tops whose velocity and acceleration that factor scales.
pub(super) struct Columns<'a> {
    pub(super) z: &'a [f64],
    pub(super) factor: &'a [f64],
    /// `start[c]..start[c + 1]` are the particles of column c, bottom up.
    pub(super) start: &'a [usize],
    pub(super) tops: &'a [ColumnTop],
}

impl Columns<'_> {
    pub(super) fn range(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c]..self.start[c + 1]
    }

    /// A surface value of each particle's column times the particle's factor.
    pub(super) fn scaled(&self, pick: fn(&ColumnTop) -> [f64; 3]) -> Vec<[f32; 3]> {
        let mut out = vec![[0f32; 3]; self.z.len()];
        per_task(&mut out, self.start).into_par_iter().for_each(|(cols, out)| {
            let first = self.start[cols.start];
            for c in cols {
                let top = pick(&self.tops[c]);
                for i in self.range(c) {
                    out[i - first] = top.map(|x| (x * self.factor[i]) as f32);
                }
            }
        });
        out
    }
}

/// Eq. 8-weighted neighbour averages of velocity and acceleration; bed particles stay at rest.
/// Columns stand `column_spacing` (2R) apart, so only the columns whose axis lies within σ
/// can hold a neighbour. A particle's velocity and acceleration are its column top's times
/// its factor, so each neighbour column contributes its top's values times Σ W·factor over
/// its particles in reach. Both columns' particles are sorted by height: the neighbours of
/// successive particles are windows that only move up the neighbour column, and a window is
/// weighed [`LANES`] particles at a time in f32 ([`Padded`]): at 352×288 (238,907 particles,
/// 2 cores) the volume stage took 14.2 ms against 16.5 ms with the pairs one by one in f64
/// (medians of 5 runs of `vsph bench recon` each, in turn; measured).
pub(super) fn smooth(
    col: &Columns,
    columns_x: usize,
    column_spacing: f64,
    sigma: f64,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let total = col.z.len();
    let (mut vel, mut acc) = (vec![[0f32; 3]; total], vec![[0f32; 3]; total]);
    let neighbours = NeighbourColumns::new(col, columns_x, column_spacing, sigma);
    let padded = Padded::new(col);
    per_task(&mut vel, col.start).into_par_iter().zip(per_task(&mut acc, col.start)).for_each_init(
        Vec::new,
        |in_reach, ((cols, vel), (_, acc))| {
            let first = col.start[cols.start];
            for c in cols {
                neighbours.of(c, in_reach);
                let range = col.range(c);
                let at = range.start - first..range.end - first;
                padded.smooth_column(c, in_reach, sigma as f32, &mut vel[at.clone()], &mut acc[at]);
            }
        },
    );
    (vel, acc)
}

/// Neighbour particles weighed side by side (one AVX2 register of f32).
const LANES: usize = crate::sim::pairs::LANES;

/// One value per lane.
type Lane = [f32; LANES];

/// The particle columns in f32 for the smoothing, each followed by [`LANES`] padding particles
/// far above it (out of reach, weight 0), so that a window of [`LANES`] particles can start at
/// any particle of a column; the column tops' velocity and acceleration in f32.
struct Padded {
    z: Vec<f32>,
    factor: Vec<f32>,
    /// Column c is `start[c]..start[c] + len[c]`.
    start: Vec<usize>,
    len: Vec<usize>,
    vel: Vec<[f32; 3]>,
    acc: Vec<[f32; 3]>,
}

/// The padding particles' height \[px\]: out of reach of any particle, finite in f32.
const FAR: f32 = 1.0e6;

impl Padded {
    fn new(col: &Columns) -> Self {
        let columns = col.start.len() - 1;
        let mut p = Self {
            z: Vec::with_capacity(col.z.len() + LANES * columns),
            factor: Vec::with_capacity(col.z.len() + LANES * columns),
            start: Vec::with_capacity(columns),
            len: Vec::with_capacity(columns),
            vel: col.tops.iter().map(|t| t.vel.map(|v| v as f32)).collect(),
            acc: col.tops.iter().map(|t| t.acc.map(|v| v as f32)).collect(),
        };
        for c in 0..columns {
            let range = col.range(c);
            p.start.push(p.z.len());
            p.len.push(range.len());
            p.z.extend(col.z[range.clone()].iter().map(|&z| z as f32).chain([FAR; LANES]));
            p.factor.extend(col.factor[range].iter().map(|&f| f as f32).chain([0.0; LANES]));
        }
        p
    }

    /// The smoothed velocities and accelerations of column `c` from its `neighbours`.
    fn smooth_column(
        &self,
        c: usize,
        neighbours: &mut [InReach],
        sigma: f32,
        vel: &mut [[f32; 3]],
        acc: &mut [[f32; 3]],
    ) {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::has_avx2() {
            // SAFETY: the processor has AVX2 (checked above).
            unsafe { self.smooth_column_avx2(c, neighbours, sigma, vel, acc) };
            return;
        }
        self.smooth_column_with::<LaneSums>(c, neighbours, sigma, vel, acc);
    }

    /// [`Self::smooth_column_with`] on AVX2 registers.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn smooth_column_avx2(
        &self,
        c: usize,
        neighbours: &mut [InReach],
        sigma: f32,
        vel: &mut [[f32; 3]],
        acc: &mut [[f32; 3]],
    ) {
        self.smooth_column_with::<avx2::Sums>(c, neighbours, sigma, vel, acc);
    }

    #[inline(always)]
    fn smooth_column_with<S: WindowSums>(
        &self,
        c: usize,
        neighbours: &mut [InReach],
        sigma: f32,
        vel: &mut [[f32; 3]],
        acc: &mut [[f32; 3]],
    ) {
        let z = &self.z[self.start[c]..self.start[c] + self.len[c]];
        let reach = Reach { sigma2: sigma * sigma, inv_sigma: 1.0 / sigma };
        // The bed layer stays at rest (no slip).
        let skip = usize::from(z.len() > 1);
        vel[..skip].fill([0.0; 3]);
        acc[..skip].fill([0.0; 3]);
        for ((&zm, v_out), a_out) in z.iter().zip(vel.iter_mut()).zip(acc.iter_mut()).skip(skip) {
            let mut sums = S::default();
            for nb in neighbours.iter_mut() {
                let (base, len) = (self.start[nb.column], self.len[nb.column]);
                let h2 = nb.h2 as f32;
                // A neighbour below reach stays below it for the higher particles.
                while nb.lowest < len && {
                    let q = self.z[base + nb.lowest];
                    q < zm && h2 + (q - zm) * (q - zm) >= reach.sigma2
                } {
                    nb.lowest += 1;
                }
                let top = (self.vel[nb.column], self.acc[nb.column]);
                let mut at = base + nb.lowest;
                // The window goes on while its last particle is in reach.
                while sums.add(&self.z[at..at + LANES], &self.factor[at..at + LANES], zm, h2, &reach, top) {
                    at += LANES;
                }
            }
            let (weight, v, a) = sums.totals();
            *v_out = v.map(|x| x / weight);
            *a_out = a.map(|x| x / weight);
        }
    }
}

/// The kernel's support σ as the smoothing reads it.
struct Reach {
    sigma2: f32,
    inv_sigma: f32,
}

/// The running sums of one particle's smoothing, [`LANES`] neighbours at a time: per lane Σ W
/// and Σ W·factor times the neighbour column's top velocity and acceleration, added in lanes
/// and totalled in one fixed tree at the end (the same bits on any instruction set).
trait WindowSums: Default {
    /// Adds the [`LANES`] neighbours at heights `zq` with factors `fq` of a column whose axis
    /// lies `h2` (squared) from the particle's at height `zm`, its top's values `top`; returns
    /// whether the last of them is in reach (the window goes on).
    fn add(&mut self, zq: &[f32], fq: &[f32], zm: f32, h2: f32, reach: &Reach, top: ([f32; 3], [f32; 3])) -> bool;

    /// Σ W, Σ W·factor·v, Σ W·factor·a.
    fn totals(self) -> (f32, [f32; 3], [f32; 3]);
}

/// The portable [`WindowSums`].
#[derive(Default)]
struct LaneSums {
    weight: Lane,
    v: [Lane; 3],
    a: [Lane; 3],
}

impl WindowSums for LaneSums {
    #[inline(always)]
    fn add(
        &mut self,
        zq: &[f32],
        fq: &[f32],
        zm: f32,
        h2: f32,
        reach: &Reach,
        (top_v, top_a): ([f32; 3], [f32; 3]),
    ) -> bool {
        let mut last = false;
        for j in 0..LANES {
            let dz = zq[j] - zm;
            let d2 = h2 + dz * dz;
            let x = d2.sqrt() * reach.inv_sigma;
            let in_reach = d2 < reach.sigma2;
            let w = if in_reach { 1.0 - 1.5 * x + 0.5 * x * x * x } else { 0.0 };
            self.weight[j] += w;
            let wf = w * fq[j];
            for k in 0..3 {
                self.v[k][j] += top_v[k] * wf;
                self.a[k][j] += top_a[k] * wf;
            }
            last = in_reach;
        }
        last
    }

    fn totals(self) -> (f32, [f32; 3], [f32; 3]) {
        (total(self.weight), self.v.map(total), self.a.map(total))
    }
}

/// A neighbour column of the column being smoothed: its index, its squared horizontal
/// distance, and the lowest of its particles that can still be in reach.
#[derive(Clone, Copy)]
struct InReach {
    column: usize,
    h2: f64,
    lowest: usize,
}

/// The columns whose axis lies within σ of a column's axis, with their squared horizontal
/// distances.
struct NeighbourColumns<'a> {
    col: &'a Columns<'a>,
    columns_x: usize,
    rows: usize,
    reach: i64,
    sigma2: f64,
}

impl<'a> NeighbourColumns<'a> {
    fn new(col: &'a Columns<'a>, columns_x: usize, column_spacing: f64, sigma: f64) -> Self {
        let columns_x = columns_x.max(1);
        let rows = (col.start.len() - 1) / columns_x;
        Self { col, columns_x, rows, reach: (sigma / column_spacing).ceil() as i64, sigma2: sigma * sigma }
    }

    /// Sets `out` to the neighbour columns of column `c`.
    fn of(&self, c: usize, out: &mut Vec<InReach>) {
        let (cr, cc) = ((c / self.columns_x) as i64, (c % self.columns_x) as i64);
        let here = &self.col.tops[c];
        let (reach, wide) = (self.reach, self.columns_x as i64);
        out.clear();
        for nr in (cr - reach).max(0)..=(cr + reach).min(self.rows as i64 - 1) {
            for nc in (cc - reach).max(0)..=(cc + reach).min(wide - 1) {
                let column = (nr * wide + nc) as usize;
                let there = &self.col.tops[column];
                let h2 = (here.x - there.x).powi(2) + (here.y - there.y).powi(2);
                if h2 < self.sigma2 {
                    out.push(InReach { column, h2, lowest: 0 });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recon::volume::{LayerTable, Layering, fill};
    use crate::sim::compression::Compression;

    /// 14 × 11 columns of a rough surface 20–40 px deep with random top velocities.
    fn rough_tops() -> (Vec<ColumnTop>, usize) {
        let mut rng = crate::synth::Rng::new(7);
        let nx = 14;
        let tops = (0..nx * 11)
            .map(|c| {
                let mut pick = |lo, hi| rng.uniform(lo, hi);
                let (x, y) = (1.0 + 3.0 * (c % nx) as f64, 1.0 + 3.0 * (c / nx) as f64);
                let z = pick(20.0, 40.0);
                ColumnTop { x, y, z, vel: [0; 3].map(|_| pick(-50.0, 50.0)), acc: [0; 3].map(|_| pick(-9.0, 9.0)) }
            })
            .collect();
        (tops, nx)
    }

    #[test]
    fn the_smoothing_is_eq8_over_every_particle_in_reach() {
        let (tops, nx) = rough_tops();
        let sigma = 6.0;
        for layers in [Layering::Lattice, Layering::Hydrostatic(Compression::new(981.0, 2000.0, 7.0, 3.0, 2.0))] {
            let smoothed = fill(&tops, nx, 0.0, 1.5, sigma, layers);
            // Unsmoothed: each particle has its column top's values times its factor.
            let raw = fill(&tops, nx, 0.0, 1.5, 0.0, layers);
            let (vel, acc) = (&raw.velocity, raw.acceleration.as_ref().expect("acceleration"));
            let pos = &raw.position;
            for (i, p) in pos.iter().enumerate() {
                let (mut weight, mut v, mut a) = (0.0, [0.0f64; 3], [0.0f64; 3]);
                for (j, q) in pos.iter().enumerate() {
                    let d = (0..3).map(|k| f64::from(p[k] - q[k]).powi(2)).sum::<f64>().sqrt();
                    let wgt = kernel(d, sigma);
                    weight += wgt;
                    for k in 0..3 {
                        v[k] += wgt * f64::from(vel[j][k]);
                        a[k] += wgt * f64::from(acc[j][k]);
                    }
                }
                // The bed layer stays at rest.
                let on_bed = p[2] == 0.0;
                let want = |s: [f64; 3]| s.map(|x| if on_bed { 0.0 } else { x / weight });
                let got_acc = smoothed.acceleration.as_ref().expect("acceleration")[i];
                for (got, want) in [(smoothed.velocity[i], want(v)), (got_acc, want(a))] {
                    for k in 0..3 {
                        assert!(
                            (f64::from(got[k]) - want[k]).abs() < 1e-4 * (1.0 + want[k].abs()),
                            "{layers:?} particle {i}: {got:?} against {want:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_smoothing_gives_the_same_bits_on_every_instruction_set() {
        if !crate::simd::parity_testable("the_smoothing_gives_the_same_bits_on_every_instruction_set") {
            return;
        }
        let (tops, nx) = rough_tops();
        let (sigma, layers) = (6.0, Layering::Even);
        let table = LayerTable::for_tops(layers, 1.5, 0.0, tops.iter().map(|t| t.z));
        let raw = fill(&tops, nx, 0.0, 1.5, 0.0, layers);
        let mut start = vec![0];
        for t in &tops {
            start.push(start.last().copied().unwrap_or(0) + table.column_layers(t.z).0);
        }
        let z: Vec<f64> = raw.position.iter().map(|p| f64::from(p[2])).collect();
        let depth: Vec<f64> = tops.iter().map(|t| t.z).collect();
        let depth = &depth;
        let factor: Vec<f64> =
            (0..tops.len()).flat_map(|c| z[start[c]..start[c + 1]].iter().map(move |&zm| zm / depth[c])).collect();
        let col = Columns { z: &z, factor: &factor, start: &start, tops: &tops };
        let (padded, neighbours) = (Padded::new(&col), NeighbourColumns::new(&col, nx, 3.0, sigma));
        let mut in_reach = Vec::new();
        let mut out = |portable: bool| -> Vec<u32> {
            let (mut vel, mut acc) = (vec![[0f32; 3]; z.len()], vec![[0f32; 3]; z.len()]);
            for c in 0..tops.len() {
                neighbours.of(c, &mut in_reach);
                let at = col.range(c);
                let (v, a) = (&mut vel[at.clone()], &mut acc[at]);
                if portable {
                    padded.smooth_column_with::<LaneSums>(c, &mut in_reach, sigma as f32, v, a);
                } else {
                    padded.smooth_column(c, &mut in_reach, sigma as f32, v, a);
                }
            }
            vel.iter().chain(&acc).flatten().map(|x| x.to_bits()).collect()
        };
        let portable = out(true);
        assert!(portable.iter().any(|&b| b != 0));
        assert_eq!(portable, out(false));
    }
}

//! Volume particles under the surface (paper §4.4, eq. 8).
//!
//! A river bed lies `bed_depth` below the first frame's lowest surface point (fixed for the
//! clip, so every frame's particles stand on the same floor). The surface is
//! resampled on blocks of 2R×2R pixels (block means of height and velocity; one particle column
//! per block, at the block centre), and each column is filled from the bed up at spacing 2R:
//! particles at z_b + 2R·m while they stay at least R below the surface, and a top particle
//! exactly on it (`layers = "lattice"`, the paper's); or, with `layers = "even"`,
//! round(depth/2R) + 1 particles evenly from the bed to the surface, which avoids the lattice's
//! close pair under the top (a gap anywhere in [R, 3R)) and so the SPH pressure spike there. A particle's velocity and acceleration are the surface values times
//! (z − z_b)/(s − z_b), 1 at the surface and 0 at the bed, then averaged over the neighbours
//! within the smoothing radius σ with the weights of eq. 8, W(d) = 1 − 3d/(2σ) + d³/(2σ³); the
//! bed layer stays at rest (no slip). Positions are in the world frame (x = column, y = height −
//! 1 − row, z up); velocities likewise (v_y = −v). Output: `/recon/volume` (PointCloud: id,
//! position, velocity, acceleration) and `/recon/volume/stats`.

use rayon::prelude::*;

use crate::artifact::ParticleSet;
use crate::scene::Layers;

/// Surface values of one particle column.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ColumnTop {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub vel: [f64; 3],
    pub acc: [f64; 3],
}

/// Column ranges of pixels for blocks of `spacing` along a line of `n` pixels (at least one).
fn blocks(n: usize, spacing: f64) -> Vec<(usize, usize)> {
    let count = ((n as f64 / spacing).floor() as usize).max(1);
    (0..count)
        .map(|b| {
            let a = ((b as f64 * spacing).floor() as usize).min(n - 1);
            let e = (((b + 1) as f64 * spacing).floor() as usize).clamp(a + 1, n);
            (a, e)
        })
        .collect()
}

/// Block means of height `h` and the image-axes velocity and acceleration planes.
pub fn column_tops(h: &[f32], planes: [&[f32]; 6], w: usize, hh: usize, spacing: f64) -> Vec<ColumnTop> {
    let (cols, rows) = (blocks(w, spacing), blocks(hh, spacing));
    rows.par_iter()
        .flat_map_iter(|&(r0, r1)| {
            cols.iter().map(move |&(c0, c1)| {
                let n = ((r1 - r0) * (c1 - c0)) as f64;
                let mean = |p: &[f32]| -> f64 {
                    let mut s = 0.0;
                    for r in r0..r1 {
                        s += p[r * w + c0..r * w + c1].iter().map(|&v| f64::from(v)).sum::<f64>();
                    }
                    s / n
                };
                let m = planes.map(mean);
                ColumnTop {
                    x: (c0 + c1 - 1) as f64 / 2.0,
                    y: hh as f64 - 1.0 - (r0 + r1 - 1) as f64 / 2.0,
                    z: mean(h),
                    vel: [m[0], -m[1], m[2]],
                    acc: [m[3], -m[4], m[5]],
                }
            })
        })
        .collect()
}

/// Particles per column for a surface `depth` above the bed at radius R: the layers
/// z_b + 2R·m ≤ s − R, and the top.
pub fn column_count(depth: f64, radius: f64) -> usize {
    if depth < radius { 1 } else { ((depth - radius) / (2.0 * radius)).floor() as usize + 2 }
}

/// The particle count of a column of `depth` and the spacing of its layers below the top.
pub fn column_layers(depth: f64, radius: f64, layers: Layers) -> (usize, f64) {
    let spacing = 2.0 * radius;
    match layers {
        Layers::Lattice => (column_count(depth, radius), spacing),
        Layers::Even => {
            let gaps = (depth / spacing).round();
            if gaps < 1.0 { (1, spacing) } else { (gaps as usize + 1, depth / gaps) }
        }
    }
}

/// Eq. 8.
pub fn kernel(d: f64, sigma: f64) -> f64 {
    if d > sigma {
        0.0
    } else {
        let x = d / sigma;
        1.0 - 1.5 * x + 0.5 * x * x * x
    }
}

/// The volume particles under `tops` with the bed at `bed` (see the module doc).
pub fn fill(tops: &[ColumnTop], columns_x: usize, bed: f64, radius: f64, sigma: f64, layers: Layers) -> ParticleSet {
    let layout: Vec<(usize, f64)> = tops.par_iter().map(|t| column_layers(t.z - bed, radius, layers)).collect();
    let mut start = Vec::with_capacity(tops.len() + 1);
    start.push(0);
    for &(n, _) in &layout {
        start.push(start.last().copied().unwrap_or(0) + n);
    }
    let total = start.last().copied().unwrap_or(0);
    let (mut z, mut factor, mut position) = (vec![0.0; total], vec![0.0; total], vec![[0f32; 3]; total]);
    per_task(&mut z, &start)
        .into_par_iter()
        .zip(per_task(&mut factor, &start))
        .zip(per_task(&mut position, &start))
        .for_each(|(((cols, z), (_, factor)), (_, position))| {
            let mut i = 0;
            for c in cols {
                let (t, (n, spacing)) = (&tops[c], layout[c]);
                let depth = t.z - bed;
                for m in 0..n {
                    let zm = if m + 1 == n { t.z } else { bed + spacing * m as f64 };
                    z[i] = zm;
                    factor[i] = if depth > 0.0 { ((zm - bed) / depth).clamp(0.0, 1.0) } else { 1.0 };
                    position[i] = [t.x as f32, t.y as f32, zm as f32];
                    i += 1;
                }
            }
        });
    let columns = Columns { z: &z, factor: &factor, start: &start, tops };
    let (velocity, acceleration) = if sigma > 0.0 {
        smooth(&columns, columns_x, 2.0 * radius, sigma)
    } else {
        (columns.scaled(|t| t.vel), columns.scaled(|t| t.acc))
    };
    ParticleSet {
        id: (0..total as u32).collect(),
        position,
        velocity,
        acceleration: Some(acceleration),
        ..Default::default()
    }
}

/// Columns per parallel task of the filling and the smoothing.
const COLUMNS_PER_TASK: usize = 64;

/// `data`, one value per particle, cut into the parallel tasks' parts: each task's columns
/// (`start` as in [`Columns`]) and their particles' values.
fn per_task<'a, T>(data: &'a mut [T], start: &[usize]) -> Vec<(std::ops::Range<usize>, &'a mut [T])> {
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
struct Columns<'a> {
    z: &'a [f64],
    factor: &'a [f64],
    /// `start[c]..start[c + 1]` are the particles of column c, bottom up.
    start: &'a [usize],
    tops: &'a [ColumnTop],
}

impl Columns<'_> {
    fn range(&self, c: usize) -> std::ops::Range<usize> {
        self.start[c]..self.start[c + 1]
    }

    /// A surface value of each particle's column times the particle's factor.
    fn scaled(&self, pick: fn(&ColumnTop) -> [f64; 3]) -> Vec<[f32; 3]> {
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
/// successive particles are windows that only move up the neighbour column.
fn smooth(col: &Columns, columns_x: usize, column_spacing: f64, sigma: f64) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let total = col.z.len();
    let (mut vel, mut acc) = (vec![[0f32; 3]; total], vec![[0f32; 3]; total]);
    let neighbours = NeighbourColumns::new(col, columns_x, column_spacing, sigma);
    per_task(&mut vel, col.start).into_par_iter().zip(per_task(&mut acc, col.start)).for_each_init(
        Vec::new,
        |in_reach, ((cols, vel), (_, acc))| {
            let first = col.start[cols.start];
            for c in cols {
                neighbours.of(c, in_reach);
                let range = col.range(c);
                let at = range.start - first..range.end - first;
                smooth_column(col, c, in_reach, sigma, &mut vel[at.clone()], &mut acc[at]);
            }
        },
    );
    (vel, acc)
}

/// A neighbour column of the column being smoothed: its index, its squared horizontal
/// distance, and the lowest of its particles that can still be in reach.
#[derive(Clone, Copy)]
struct InReach {
    column: usize,
    h2: f64,
    lowest: usize,
}

/// The smoothed velocities and accelerations of column `c` from its `neighbours`.
fn smooth_column(
    col: &Columns,
    c: usize,
    neighbours: &mut [InReach],
    sigma: f64,
    vel: &mut [[f32; 3]],
    acc: &mut [[f32; 3]],
) {
    let z = &col.z[col.range(c)];
    let sigma2 = sigma * sigma;
    // The bed layer stays at rest (no slip).
    let skip = usize::from(z.len() > 1);
    vel[..skip].fill([0.0; 3]);
    acc[..skip].fill([0.0; 3]);
    for ((&zm, v_out), a_out) in z.iter().zip(vel.iter_mut()).zip(acc.iter_mut()).skip(skip) {
        let (mut weight, mut v, mut a) = (0.0, [0.0; 3], [0.0; 3]);
        for nb in neighbours.iter_mut() {
            let there = col.range(nb.column);
            let (zn, fnb) = (&col.z[there.clone()], &col.factor[there]);
            // A neighbour below reach stays below it for the higher particles.
            while nb.lowest < zn.len() && zn[nb.lowest] < zm && nb.h2 + (zn[nb.lowest] - zm).powi(2) >= sigma2 {
                nb.lowest += 1;
            }
            let mut weighted_factor = 0.0;
            for (&q, &f) in zn[nb.lowest..].iter().zip(&fnb[nb.lowest..]) {
                let dz = q - zm;
                let d2 = nb.h2 + dz * dz;
                if d2 >= sigma2 {
                    break;
                }
                let wgt = kernel(d2.sqrt(), sigma);
                weight += wgt;
                weighted_factor += wgt * f;
            }
            let top = &col.tops[nb.column];
            for k in 0..3 {
                v[k] += top.vel[k] * weighted_factor;
                a[k] += top.acc[k] * weighted_factor;
            }
        }
        *v_out = v.map(|x| (x / weight) as f32);
        *a_out = a.map(|x| (x / weight) as f32);
    }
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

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
    let mut tops = Vec::with_capacity(cols.len() * rows.len());
    for &(r0, r1) in &rows {
        for &(c0, c1) in &cols {
            let n = ((r1 - r0) * (c1 - c0)) as f64;
            let mean = |p: &[f32]| -> f64 {
                let mut s = 0.0;
                for r in r0..r1 {
                    s += p[r * w + c0..r * w + c1].iter().map(|&v| f64::from(v)).sum::<f64>();
                }
                s / n
            };
            let m: Vec<f64> = planes.iter().map(|p| mean(p)).collect();
            tops.push(ColumnTop {
                x: (c0 + c1 - 1) as f64 / 2.0,
                y: hh as f64 - 1.0 - (r0 + r1 - 1) as f64 / 2.0,
                z: mean(h),
                vel: [m[0], -m[1], m[2]],
                acc: [m[3], -m[4], m[5]],
            });
        }
    }
    tops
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
    let mut start = Vec::with_capacity(tops.len() + 1);
    let (mut z, mut factor) = (Vec::new(), Vec::new());
    for t in tops {
        start.push(z.len());
        let depth = t.z - bed;
        let (n, spacing) = column_layers(depth, radius, layers);
        for m in 0..n {
            let zm = if m + 1 == n { t.z } else { bed + spacing * m as f64 };
            z.push(zm);
            factor.push(if depth > 0.0 { ((zm - bed) / depth).clamp(0.0, 1.0) } else { 1.0 });
        }
    }
    start.push(z.len());
    let columns = Columns { z: &z, factor: &factor, start: &start, tops };
    let position = tops
        .iter()
        .enumerate()
        .flat_map(|(c, t)| columns.range(c).map(|i| [t.x as f32, t.y as f32, columns.z[i] as f32]))
        .collect();
    let (velocity, acceleration) = if sigma > 0.0 {
        smooth(&columns, columns_x, 2.0 * radius, sigma)
    } else {
        (columns.scaled(|t| t.vel), columns.scaled(|t| t.acc))
    };
    ParticleSet {
        id: (0..z.len() as u32).collect(),
        position,
        velocity,
        acceleration: Some(acceleration),
        ..Default::default()
    }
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
        (0..self.tops.len())
            .flat_map(|c| self.range(c).map(move |i| pick(&self.tops[c]).map(|x| (x * self.factor[i]) as f32)))
            .collect()
    }
}

/// Columns per parallel task of the smoothing.
const COLUMNS_PER_TASK: usize = 64;

/// Eq. 8-weighted neighbour averages of velocity and acceleration; bed particles stay at rest.
/// Columns stand `column_spacing` (2R) apart, so only the columns whose axis lies within σ
/// can hold a neighbour. A particle's velocity and acceleration are its column top's times
/// its factor, so each neighbour column contributes its top's values times Σ W·factor over
/// its particles in reach. Both columns' particles are sorted by height: the neighbours of
/// successive particles are windows that only move up the neighbour column.
fn smooth(col: &Columns, columns_x: usize, column_spacing: f64, sigma: f64) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let columns = col.start.len() - 1;
    let total = col.z.len();
    let (mut vel, mut acc) = (vec![[0f32; 3]; total], vec![[0f32; 3]; total]);
    // The output split into the particles of each task's columns.
    let tasks = columns.div_ceil(COLUMNS_PER_TASK);
    let (mut vel_parts, mut acc_parts) = (Vec::with_capacity(tasks), Vec::with_capacity(tasks));
    let (mut vel_rest, mut acc_rest) = (vel.as_mut_slice(), acc.as_mut_slice());
    for t in 0..tasks {
        let c = (t * COLUMNS_PER_TASK)..((t + 1) * COLUMNS_PER_TASK).min(columns);
        let n = col.start[c.end] - col.start[c.start];
        let (v, vr) = std::mem::take(&mut vel_rest).split_at_mut(n);
        let (a, ar) = std::mem::take(&mut acc_rest).split_at_mut(n);
        (vel_rest, acc_rest) = (vr, ar);
        vel_parts.push((c, v));
        acc_parts.push(a);
    }
    let neighbours = NeighbourColumns::new(col, columns_x, column_spacing, sigma);
    vel_parts.into_par_iter().zip(acc_parts).for_each_init(ColumnSums::default, |sums, ((cols, vel), acc)| {
        let first = col.start[cols.start];
        for c in cols {
            sums.smooth_column(col, c, &neighbours.of(c), sigma);
            let range = col.range(c);
            let at = range.start - first..range.end - first;
            for ((v, a), (sv, sa)) in vel[at.clone()].iter_mut().zip(&mut acc[at]).zip(sums.values()) {
                (*v, *a) = (sv, sa);
            }
        }
    });
    (vel, acc)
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

    fn of(&self, c: usize) -> Vec<(usize, f64)> {
        let (cr, cc) = ((c / self.columns_x) as i64, (c % self.columns_x) as i64);
        let here = &self.col.tops[c];
        let (reach, wide) = (self.reach, self.columns_x as i64);
        ((cr - reach).max(0)..=(cr + reach).min(self.rows as i64 - 1))
            .flat_map(|nr| ((cc - reach).max(0)..=(cc + reach).min(wide - 1)).map(move |nc| (nr * wide + nc) as usize))
            .map(|nb| {
                let there = &self.col.tops[nb];
                (nb, (here.x - there.x).powi(2) + (here.y - there.y).powi(2))
            })
            .filter(|&(_, h2)| h2 < self.sigma2)
            .collect()
    }
}

/// One column's running sums: Σ W, and Σ W·factor times the top's velocity and acceleration.
#[derive(Default)]
struct ColumnSums {
    weight: Vec<f64>,
    vel: Vec<[f64; 3]>,
    acc: Vec<[f64; 3]>,
}

impl ColumnSums {
    /// The sums of column `c` over its `neighbours` (column, squared horizontal distance).
    fn smooth_column(&mut self, col: &Columns, c: usize, neighbours: &[(usize, f64)], sigma: f64) {
        let range = col.range(c);
        let n = range.len();
        self.weight.clear();
        self.weight.resize(n, 0.0);
        self.vel.clear();
        self.vel.resize(n, [0.0; 3]);
        self.acc.clear();
        self.acc.resize(n, [0.0; 3]);
        // The bed layer stays at rest (no slip): its sums stay 0.
        let skip = usize::from(n > 1);
        let sigma2 = sigma * sigma;
        let z = &col.z[range];
        for &(nb, h2) in neighbours {
            let there = col.range(nb);
            let (zn, fnb) = (&col.z[there.clone()], &col.factor[there]);
            let top = &col.tops[nb];
            let mut lo = 0;
            for (m, &zm) in z.iter().enumerate().skip(skip) {
                // Neighbours below reach stay below it for the higher particles.
                while lo < zn.len() && zn[lo] < zm && h2 + (zn[lo] - zm).powi(2) >= sigma2 {
                    lo += 1;
                }
                let (weight, mut weighted_factor) = (&mut self.weight[m], 0.0);
                for (&q, &f) in zn[lo..].iter().zip(&fnb[lo..]) {
                    let dz = q - zm;
                    let d2 = h2 + dz * dz;
                    if d2 >= sigma2 {
                        break;
                    }
                    let wgt = kernel(d2.sqrt(), sigma);
                    *weight += wgt;
                    weighted_factor += wgt * f;
                }
                for k in 0..3 {
                    self.vel[m][k] += top.vel[k] * weighted_factor;
                    self.acc[m][k] += top.acc[k] * weighted_factor;
                }
            }
        }
    }

    /// The averages of the last column summed.
    fn values(&self) -> impl Iterator<Item = ([f32; 3], [f32; 3])> + '_ {
        self.weight.iter().zip(&self.vel).zip(&self.acc).map(|((&w, v), a)| {
            if w > 0.0 { (v.map(|x| (x / w) as f32), a.map(|x| (x / w) as f32)) } else { ([0.0; 3], [0.0; 3]) }
        })
    }
}

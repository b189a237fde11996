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
    let mut spacings = Vec::with_capacity(tops.len());
    let (mut pos, mut factor) = (Vec::new(), Vec::new());
    for t in tops {
        start.push(pos.len());
        let depth = t.z - bed;
        let (n, spacing) = column_layers(depth, radius, layers);
        spacings.push(spacing);
        for m in 0..n {
            let z = if m + 1 == n { t.z } else { bed + spacing * m as f64 };
            pos.push([t.x, t.y, z]);
            factor.push(if depth > 0.0 { ((z - bed) / depth).clamp(0.0, 1.0) } else { 1.0 });
        }
    }
    start.push(pos.len());
    let column = Column { pos: &pos, factor: &factor, start: &start, tops };
    let (vel, acc) = if sigma > 0.0 {
        smooth(&column, columns_x, bed, 2.0 * radius, &spacings, sigma)
    } else {
        (column.scaled(|t| t.vel), column.scaled(|t| t.acc))
    };
    let f32s = |v: &[[f64; 3]]| v.iter().map(|a| a.map(|x| x as f32)).collect::<Vec<[f32; 3]>>();
    ParticleSet {
        id: (0..pos.len() as u32).collect(),
        position: f32s(&pos),
        velocity: f32s(&vel),
        acceleration: Some(f32s(&acc)),
        ..Default::default()
    }
}

/// The particles of the columns: positions, the factor (z − z_b)/(s − z_b) of each, and the
/// column tops whose velocity and acceleration that factor scales.
struct Column<'a> {
    pos: &'a [[f64; 3]],
    factor: &'a [f64],
    /// `start[c]..start[c + 1]` are the particles of column c, bottom up.
    start: &'a [usize],
    tops: &'a [ColumnTop],
}

impl Column<'_> {
    /// A surface value of each particle's column times the particle's factor.
    fn scaled(&self, pick: fn(&ColumnTop) -> [f64; 3]) -> Vec<[f64; 3]> {
        (0..self.tops.len())
            .flat_map(|c| {
                (self.start[c]..self.start[c + 1]).map(move |i| pick(&self.tops[c]).map(|x| x * self.factor[i]))
            })
            .collect()
    }
}

/// Eq. 8-weighted neighbour averages of velocity and acceleration; bed particles stay at rest.
/// Columns stand `column_spacing` (2R) apart. A particle's velocity and acceleration are its
/// column top's times its factor, so each neighbour column contributes its top's values times
/// Σ W·factor over its particles in reach. Neighbours are looked up by column and layer:
/// particle m of column c sits at bed + spacings[c]·m, so only the layers within σ of a
/// particle's height are visited, and only columns whose axis lies within σ.
fn smooth(
    col: &Column,
    columns_x: usize,
    bed: f64,
    column_spacing: f64,
    spacings: &[f64],
    sigma: f64,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let (pos, start) = (col.pos, col.start);
    let columns = start.len() - 1;
    let rows = columns / columns_x.max(1);
    let reach = (sigma / column_spacing).ceil() as i64;
    let sigma2 = sigma * sigma;
    let per_column: Vec<Vec<([f64; 3], [f64; 3])>> = (0..columns)
        .into_par_iter()
        .map(|c| {
            let (cr, cc) = ((c / columns_x) as i64, (c % columns_x) as i64);
            let axis = |c: usize| pos[start[c]];
            let here = axis(c);
            // (column, squared horizontal distance) of the columns that can hold a neighbour.
            let neighbours: Vec<(usize, f64)> = ((cr - reach).max(0)..=(cr + reach).min(rows as i64 - 1))
                .flat_map(|nr| {
                    ((cc - reach).max(0)..=(cc + reach).min(columns_x as i64 - 1))
                        .map(move |nc| (nr * columns_x as i64 + nc) as usize)
                })
                .map(|nb| {
                    let there = axis(nb);
                    (nb, (here[0] - there[0]).powi(2) + (here[1] - there[1]).powi(2))
                })
                .filter(|&(_, h2)| h2 < sigma2)
                .collect();
            (start[c]..start[c + 1])
                .map(|i| {
                    if i == start[c] && start[c + 1] - start[c] > 1 {
                        return ([0.0; 3], [0.0; 3]); // the bed layer: no slip
                    }
                    let z = pos[i][2];
                    let (mut wsum, mut v, mut a) = (0.0, [0.0; 3], [0.0; 3]);
                    for &(nb, h2) in &neighbours {
                        let (s, e) = (start[nb], start[nb + 1]);
                        let lo = (((z - sigma - bed) / spacings[nb]).floor().max(0.0) as usize).min(e - s - 1);
                        let mut weighted_factor = 0.0;
                        for (q, f) in pos[s + lo..e].iter().zip(&col.factor[s + lo..e]) {
                            let dz = q[2] - z;
                            if dz > sigma {
                                break;
                            }
                            let d2 = h2 + dz * dz;
                            if d2 >= sigma2 {
                                continue;
                            }
                            let wgt = kernel(d2.sqrt(), sigma);
                            wsum += wgt;
                            weighted_factor += wgt * f;
                        }
                        let top = &col.tops[nb];
                        for k in 0..3 {
                            v[k] += top.vel[k] * weighted_factor;
                            a[k] += top.acc[k] * weighted_factor;
                        }
                    }
                    (v.map(|x| x / wsum), a.map(|x| x / wsum))
                })
                .collect()
        })
        .collect();
    per_column.into_iter().flatten().unzip()
}

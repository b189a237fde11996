//! Volume particles under the surface (paper §4.4, eq. 8).
//!
//! A river bed lies `bed_depth` below the first frame's lowest surface point (fixed for the
//! clip, so every frame's particles stand on the same floor). The surface is
//! resampled on blocks of 2R×2R pixels (block means of height and velocity, the heights moved
//! to the whole image's mean level, [`uncovered_offset`]; one particle column per block, at the
//! block centre), and each column is filled from the bed up at spacing 2R:
//! particles at z_b + 2R·m while they stay at least R below the surface, and a top particle
//! exactly on it (`layers = "lattice"`, the paper's); or, with `layers = "even"`,
//! round(depth/2R) + 1 particles evenly from the bed to the surface, which avoids the lattice's
//! close pair under the top (a gap anywhere in [R, 3R)) and so the SPH pressure spike there; or,
//! with `layers = "hydrostatic"`, as "even" but with the layers pre-compressed to the density the
//! simulation's equation of state gives at their depth, so that the column starts in
//! hydrostatic equilibrium: at depth d the Tait equation asks ρ/ρ₀ = (1 + γgd/c_s²)^(1/γ) = 1 + δ,
//! and the layers stand s(1 − δ/κ) apart, d measured from the column's top, with κ the
//! strain response at which the simulation's own discrete forces balance gravity
//! ([`Compression::new`]; 0.97 at the defaults). A column holds a whole number of such gaps
//! and stands on the bed, so its top lies within a gap of the surface instead of on it:
//! stretching the column to the surface, as "even" does, leaves its mean density at ρ₀ and it
//! then sinks by g·D²/(2κc_s²) (0.4 px at the defaults) and rings. The whole numbers are the
//! fractional gap counts rounded with error diffusion across the columns ([`diffuse`]), so that
//! any few neighbouring columns hold the water of their surface.
//! Measured on flat water 60 px deep (tests/suite/sph_fluid.rs), one frame after the start: the tops
//! of "lattice" and "even" columns fell 0.75 px and "hydrostatic" ones 0.06 px; 61.5 px deep,
//! "lattice" threw its tops 42 px up (1028 px/s, the close pair under the top), "even" lifted
//! them 1.3 px, "hydrostatic" 0.06 px down.
//! A particle's velocity and acceleration are the surface values times
//! (z − z_b)/(s − z_b), 1 at the surface and 0 at the bed, then averaged over the neighbours
//! within the smoothing radius σ with the weights of eq. 8, W(d) = 1 − 3d/(2σ) + d³/(2σ³); the
//! bed layer stays at rest (no slip). Positions are in the world frame (x = column, y = height −
//! 1 − row, z up); velocities likewise (v_y = −v). Output: `/recon/volume` (PointCloud: id,
//! position, velocity, acceleration) and `/recon/volume/stats`.

use rayon::prelude::*;

use crate::artifact::ParticleSet;
use crate::sim::pairs::total;

/// The equation of state that `layers = "hydrostatic"` pre-compresses the columns for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Compression {
    /// γ·g/c_s² [1/px]: the Tait equation's ρ₀gd/B per pixel of depth.
    pub head: f64,
    pub gamma: f64,
    /// κ: the strain of the layers is −δ/κ for the density excess δ the Tait equation asks.
    pub response: f64,
}

impl Compression {
    /// For gravity `g` [px/s²], speed of sound `c` [px/s], Tait γ, particle spacing `spacing`
    /// [px] and kernel support `support_factor` × the spacing; κ from [`balanced_response`].
    pub fn new(g: f64, c: f64, gamma: f64, spacing: f64, support_factor: f64) -> Self {
        let mut eos = Self { head: gamma * g / (c * c), gamma, response: 1.0 };
        eos.response = balanced_response(&eos, g, c, spacing, support_factor);
        eos
    }

    /// The spacing of layers at depth `depth` [px] for the rest spacing `spacing`.
    fn spacing(&self, spacing: f64, depth: f64) -> f64 {
        let delta = (1.0 + self.head * depth.max(0.0)).powf(1.0 / self.gamma) - 1.0;
        spacing * (1.0 - delta / self.response)
    }
}

/// The κ at which the simulation's own discrete forces hold a layer of a pre-compressed lattice
/// at rest: the z-acceleration (gravity plus the symmetric pressure force with its gradient
/// normalisation, sim/fluid.rs) of a particle 30 px deep in a laterally infinite lattice whose
/// layers stand s(1 − δ(d)/κ) apart, found by bisection: 0.970 at the defaults, near the
/// kernel-sum density's own response to a uniaxial strain on the lattice,
/// Σ z²·|∇W|/r / Σ W = 0.950.
fn balanced_response(eos: &Compression, g: f64, c: f64, spacing: f64, support_factor: f64) -> f64 {
    use crate::sim::fluid::{FluidParams, Water};
    let water = Water { rest_density: 1000.0, speed_of_sound: c as f32, gamma: eos.gamma as f32, viscosity: 0.0 };
    let p = FluidParams::new(spacing as f32, support_factor as f32, water, [0.0; 3], ([0.0; 3], [1.0; 3]), (0.0, 0.0));
    let (s, h) = (spacing, f64::from(p.kernels.h));
    let reach = (h / s).ceil() as i64;
    let depth = 30.0;
    let acceleration = |kappa: f64| -> f64 {
        let trial = Compression { response: kappa, ..*eos };
        // Layers k = −2·reach..=2·reach around the probe at z = 0, `depth` below the surface.
        let n = 2 * reach;
        let mut z = vec![0.0; (2 * n + 1) as usize];
        for k in 1..=n as usize {
            let (up, down) = (n as usize + k, n as usize - k);
            z[up] = z[up - 1] + trial.spacing(s, depth - z[up - 1] - s / 2.0);
            z[down] = z[down + 1] - trial.spacing(s, depth - z[down + 1] + s / 2.0);
        }
        let lateral = |dz: f64, f: &mut dyn FnMut(f64, f64)| {
            for i in -reach..=reach {
                for j in -reach..=reach {
                    let r2 = ((i * i + j * j) as f64) * s * s + dz * dz;
                    if r2 < h * h {
                        f(r2, dz);
                    }
                }
            }
        };
        let density = |k: usize| -> f64 {
            let mut sum = 0.0;
            for zk in &z {
                lateral(z[k] - zk, &mut |r2, _| sum += f64::from(p.kernels.w(r2 as f32)));
            }
            f64::from(p.mass) * sum
        };
        let pressure = |rho: f64| f64::from(p.stiffness()) * ((rho / 1000.0).powf(eos.gamma) - 1.0);
        let centre = n as usize;
        let rho0 = density(centre);
        let p0 = pressure(rho0);
        let mut a = -g;
        for k in (centre - reach as usize)..=(centre + reach as usize) {
            let rho_k = density(k);
            let p_k = pressure(rho_k);
            let w = p0 / (rho0 * rho0) + p_k / (rho_k * rho_k);
            lateral(z[centre] - z[k], &mut |r2, dz| {
                if r2 > 0.0 {
                    let grad = f64::from(p.kernels.grad_over_r(r2.sqrt() as f32));
                    a += f64::from(p.pressure_scale) * f64::from(p.mass) * w * grad * dz;
                }
            });
        }
        a
    };
    // Too little compression (large κ) lets the layer fall.
    let (mut lo, mut hi) = (0.2, 4.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if acceleration(mid) < 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

/// How a column is divided into layers (the scene's `volume.layers`, converted with the
/// compression of its `[sph]` water in `stages::recon::layering`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Layering {
    Lattice,
    Even,
    Hydrostatic(Compression),
}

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

/// What the blocks' heights are moved by so that their mean is the whole image's: the pixels
/// past the last whole block (2 of 176 columns on the demo) are in no block, and as the waves
/// pass under that strip the blocks' mean moved by 0.09 px over 11 frames, though the clean
/// stage holds the image's mean at 0 (measured): the volume's water came and went with it,
/// and a simulation inside walls, which keeps its volume, fell behind the video by as much.
/// 0 where the blocks cover the image.
fn uncovered_offset(h: &[f32], w: usize, hh: usize, spacing: f64) -> f64 {
    let (cols, rows) = (blocks(w, spacing), blocks(hh, spacing));
    let (cw, ch) = (cols.last().map_or(0, |b| b.1), rows.last().map_or(0, |b| b.1));
    if cw == w && ch == hh {
        return 0.0;
    }
    let mean = |width: usize, height: usize| -> f64 {
        let s: f64 = (0..height).flat_map(|r| &h[r * w..r * w + width]).map(|&v| f64::from(v)).sum();
        s / (width * height) as f64
    };
    mean(w, hh) - mean(cw, ch)
}

/// Block means of height `h` (moved by [`uncovered_offset`]) and the image-axes velocity and
/// acceleration planes.
pub fn column_tops(h: &[f32], planes: [&[f32]; 6], w: usize, hh: usize, spacing: f64) -> Vec<ColumnTop> {
    let (cols, rows) = (blocks(w, spacing), blocks(hh, spacing));
    let offset = uncovered_offset(h, w, hh, spacing);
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
                    z: mean(h) + offset,
                    vel: [m[0], -m[1], m[2]],
                    acc: [m[3], -m[4], m[5]],
                }
            })
        })
        .collect()
}

/// The block-mean surface height of each particle column and its axis (x, y) in the world,
/// in the order and at the places of [`column_tops`], moved alike.
pub fn surface_columns(h: &[f32], w: usize, hh: usize, spacing: f64) -> Vec<([f64; 2], f64)> {
    let (cols, rows) = (blocks(w, spacing), blocks(hh, spacing));
    let offset = uncovered_offset(h, w, hh, spacing);
    rows.iter()
        .flat_map(|&(r0, r1)| {
            cols.iter().map(move |&(c0, c1)| {
                let sum: f64 = (r0..r1).flat_map(|r| &h[r * w + c0..r * w + c1]).map(|&v| f64::from(v)).sum();
                let axis = [(c0 + c1 - 1) as f64 / 2.0, hh as f64 - 1.0 - (r0 + r1 - 1) as f64 / 2.0];
                (axis, sum / ((r1 - r0) * (c1 - c0)) as f64 + offset)
            })
        })
        .collect()
}

/// Particles per column for a surface `depth` above the bed at radius R: the layers
/// z_b + 2R·m ≤ s − R, and the top.
pub fn column_count(depth: f64, radius: f64) -> usize {
    if depth < radius { 1 } else { ((depth - radius) / (2.0 * radius)).floor() as usize + 2 }
}

impl Layering {
    /// The gaps between layers a column of `depth` holds, fractional: depth/2R, or for
    /// "hydrostatic" the compressed gaps from the surface down, the last one in part. For many
    /// columns, [`LayerTable::gaps`] tabulates the gaps once.
    pub fn gaps(&self, depth: f64, radius: f64) -> f64 {
        LayerTable::new(*self, radius, depth).gaps(depth)
    }
}

/// The layers of columns up to a given depth, counted from the top down. For "hydrostatic"
/// the gaps s(1 − δ(d)/κ) do not depend on the column (d is measured from its top), so they
/// are tabulated once, with one `powf` each, instead of once per column and use (at 352×288,
/// 11,232 columns of 21 particles: about 0.7 million `powf` a frame, measured as a quarter of
/// the volume stage). The table sums the gaps in the order a column's loop would, so that every
/// depth and count is the same to the bit.
#[derive(Clone, Debug)]
pub struct LayerTable {
    layers: Layering,
    radius: f64,
    /// "hydrostatic": the gaps, top down, and the depth below the top at which each begins
    /// (`below_top[k + 1] = below_top[k] + gap[k]`, one more entry than `gap`).
    gap: Vec<f64>,
    below_top: Vec<f64>,
}

/// Gaps tabulated past the deepest column: the error diffusion moves a column's whole count by
/// less than one gap.
const SPARE_GAPS: usize = 3;

impl LayerTable {
    /// The table for columns of depths up to `deepest` [px] at radius R.
    pub fn new(layers: Layering, radius: f64, deepest: f64) -> Self {
        let (mut gap, mut below_top) = (Vec::new(), vec![0.0]);
        if let Layering::Hydrostatic(eos) = layers {
            let spacing = 2.0 * radius;
            let mut d = 0.0;
            let mut spare = 0;
            while spare < SPARE_GAPS {
                spare += usize::from(d > deepest);
                let step = eos.spacing(spacing, d + spacing / 2.0);
                gap.push(step);
                d += step;
                below_top.push(d);
            }
        }
        Self { layers, radius, gap, below_top }
    }

    /// The table for the depths above `bed` of the column tops `tops`.
    pub fn for_tops(layers: Layering, radius: f64, bed: f64, tops: impl Iterator<Item = f64>) -> Self {
        Self::new(layers, radius, tops.fold(0.0, |m, z| m.max(z - bed)))
    }

    /// The depth below the top of the lower end of the first `whole` gaps.
    fn depth_of(&self, whole: usize) -> f64 {
        *self.below_top.get(whole).unwrap_or_else(|| {
            panic!(
                "{whole} gaps asked of a layer table of {} (the deepest column's and {SPARE_GAPS} more)",
                self.gap.len()
            )
        })
    }

    /// [`Layering::gaps`] for a column of `depth` (at most the table's deepest and a gap).
    pub fn gaps(&self, depth: f64) -> f64 {
        let spacing = 2.0 * self.radius;
        match self.layers {
            Layering::Lattice | Layering::Even => depth / spacing,
            Layering::Hydrostatic(_) => {
                // The gaps that begin above the bottom: all but the last two are whole (the
                // bottom lies more than a gap below them), the last two are summed as a column's
                // loop sums them.
                let begun = self.below_top.partition_point(|&d| d < depth);
                assert!(begun < self.below_top.len(), "a column {depth} px deep is below the layer table");
                let whole = begun.saturating_sub(2);
                (whole..begun).fold(whole as f64, |g, k| g + ((depth - self.below_top[k]) / self.gap[k]).min(1.0))
            }
        }
    }

    /// The particle count of a column of `depth` and the spacing of its layers below the top
    /// (for "hydrostatic": the height of its top above the bed), the gaps rounded.
    pub fn column_layers(&self, depth: f64) -> (usize, f64) {
        match self.layers {
            Layering::Lattice => (column_count(depth, self.radius), 2.0 * self.radius),
            Layering::Even | Layering::Hydrostatic(_) => self.layers_of(depth, self.gaps(depth).round()),
        }
    }

    /// [`Self::column_layers`] for "even" and "hydrostatic" with `whole` gaps.
    fn layers_of(&self, depth: f64, whole: f64) -> (usize, f64) {
        let spacing = 2.0 * self.radius;
        match self.layers {
            Layering::Hydrostatic(_) if whole < 1.0 => (1, depth),
            Layering::Hydrostatic(_) => (whole as usize + 1, self.depth_of(whole as usize)),
            _ if whole < 1.0 => (1, spacing),
            _ => (whole as usize + 1, depth / whole),
        }
    }

    /// Heights above the bed of the `n` particles of a column of `depth`, bottom up, into `out`
    /// (`param` from [`Self::column_layers`]); the top is on the surface but for "hydrostatic".
    fn column_heights(&self, depth: f64, n: usize, param: f64, out: &mut Vec<f64>) {
        out.clear();
        match self.layers {
            Layering::Lattice | Layering::Even => {
                out.extend((0..n).map(|m| if m + 1 == n { depth } else { param * m as f64 }))
            }
            Layering::Hydrostatic(_) => out.extend((0..n).rev().map(|u| (param - self.depth_of(u)).max(0.0))),
        }
    }
}

/// Whole gap counts for `gaps` (row-major, `columns_x` per row) by error diffusion (Floyd &
/// Steinberg 1976): each column's rounding error is passed on to the columns not yet rounded
/// (7/16 to the next in the row, 3/16, 5/16 and 1/16 to the three below), so that the particle
/// count over any few columns matches the video's water. Rounding each column alone turns a
/// smooth surface into terraces a layer high whose errors do not average out: on the eq. 1
/// waves the volume's level by volume then lay 0.66 px RMS from the video's (measured).
fn diffuse(gaps: &[f64], columns_x: usize) -> Vec<f64> {
    let mut carry = vec![0.0; gaps.len()];
    let mut whole = vec![0.0; gaps.len()];
    for c in 0..gaps.len() {
        let wanted = gaps[c] + carry[c];
        let w = wanted.round().max(0.0);
        whole[c] = w;
        let e = wanted - w;
        let (i, last) = (c % columns_x, c + columns_x >= gaps.len());
        let mut pass = |to: usize, share: f64| carry[to] += e * share;
        if i + 1 < columns_x {
            pass(c + 1, 7.0 / 16.0);
        }
        if !last {
            if i > 0 {
                pass(c + columns_x - 1, 3.0 / 16.0);
            }
            pass(c + columns_x, 5.0 / 16.0);
            if i + 1 < columns_x {
                pass(c + columns_x + 1, 1.0 / 16.0);
            }
        }
    }
    whole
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
pub fn fill(tops: &[ColumnTop], columns_x: usize, bed: f64, radius: f64, sigma: f64, layers: Layering) -> ParticleSet {
    let table = LayerTable::for_tops(layers, radius, bed, tops.iter().map(|t| t.z));
    let layout: Vec<(usize, f64)> = match layers {
        Layering::Hydrostatic(_) => {
            let gaps: Vec<f64> = tops.par_iter().map(|t| table.gaps(t.z - bed)).collect();
            let whole = diffuse(&gaps, columns_x);
            tops.par_iter().zip(whole).map(|(t, w)| table.layers_of(t.z - bed, w)).collect()
        }
        _ => tops.par_iter().map(|t| table.column_layers(t.z - bed)).collect(),
    };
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
            let (mut i, mut heights) = (0, Vec::new());
            for c in cols {
                let (t, (n, param)) = (&tops[c], layout[c]);
                let depth = t.z - bed;
                table.column_heights(depth, n, param, &mut heights);
                let on_surface = !matches!(layers, Layering::Hydrostatic(_));
                for (m, &above) in heights.iter().enumerate() {
                    let zm = if m + 1 == n && on_surface { t.z } else { bed + above };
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
/// successive particles are windows that only move up the neighbour column, and a window is
/// weighed [`LANES`] particles at a time in f32 ([`Padded`]): at 352×288 (238,907 particles,
/// 2 cores) the volume stage took 14.2 ms against 16.5 ms with the pairs one by one in f64
/// (medians of 5 runs of `vsph bench recon` each, in turn; measured).
fn smooth(col: &Columns, columns_x: usize, column_spacing: f64, sigma: f64) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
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

/// The padding particles' height [px]: out of reach of any particle, finite in f32.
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
        if std::arch::is_x86_feature_detected!("avx2") {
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

/// [`WindowSums`] in AVX2 intrinsics: [`LaneSums`]'s operations lane for lane, without fused
/// multiply–adds.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{LANES, Lane, Reach, WindowSums};
    use crate::sim::pairs::total;

    pub(super) struct Sums {
        weight: __m256,
        v: [__m256; 3],
        a: [__m256; 3],
    }

    impl Default for Sums {
        #[inline(always)]
        fn default() -> Self {
            // SAFETY: only built in `Padded::smooth_column_avx2`, on a processor with AVX2.
            let zero = unsafe { _mm256_setzero_ps() };
            Self { weight: zero, v: [zero; 3], a: [zero; 3] }
        }
    }

    impl WindowSums for Sums {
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
            assert!(zq.len() >= LANES && fq.len() >= LANES);
            // SAFETY: on a processor with AVX2 (see `default`); the loads read LANES values of
            // slices at least that long.
            unsafe {
                let dz = _mm256_sub_ps(_mm256_loadu_ps(zq.as_ptr()), _mm256_set1_ps(zm));
                let d2 = _mm256_add_ps(_mm256_set1_ps(h2), _mm256_mul_ps(dz, dz));
                let x = _mm256_mul_ps(_mm256_sqrt_ps(d2), _mm256_set1_ps(reach.inv_sigma));
                let x3 = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5), x), x), x);
                let kernel =
                    _mm256_add_ps(_mm256_sub_ps(_mm256_set1_ps(1.0), _mm256_mul_ps(_mm256_set1_ps(1.5), x)), x3);
                let in_reach = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, _mm256_set1_ps(reach.sigma2));
                let w = _mm256_and_ps(in_reach, kernel);
                self.weight = _mm256_add_ps(self.weight, w);
                let wf = _mm256_mul_ps(w, _mm256_loadu_ps(fq.as_ptr()));
                for k in 0..3 {
                    self.v[k] = _mm256_add_ps(self.v[k], _mm256_mul_ps(_mm256_set1_ps(top_v[k]), wf));
                    self.a[k] = _mm256_add_ps(self.a[k], _mm256_mul_ps(_mm256_set1_ps(top_a[k]), wf));
                }
                _mm256_movemask_ps(in_reach) >> (LANES - 1) != 0
            }
        }

        #[inline(always)]
        fn totals(self) -> (f32, [f32; 3], [f32; 3]) {
            let lanes = |r: __m256| -> Lane {
                let mut out = [0f32; LANES];
                // SAFETY: on a processor with AVX2; `out` holds LANES values.
                unsafe { _mm256_storeu_ps(out.as_mut_ptr(), r) };
                out
            };
            (total(lanes(self.weight)), self.v.map(|r| total(lanes(r))), self.a.map(|r| total(lanes(r))))
        }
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

    #[test]
    fn the_blocks_hold_the_whole_images_mean_level() {
        // 8 × 6 pixels in 3 px blocks: the last 2 columns are in no block. Water only there.
        let (w, hh) = (8usize, 6usize);
        let h: Vec<f32> = (0..w * hh).map(|i| if i % w >= 6 { 1.0 } else { 0.0 }).collect();
        let zero = vec![0.0f32; w * hh];
        let planes = [&zero[..], &zero[..], &zero[..], &zero[..], &zero[..], &zero[..]];
        let tops = column_tops(&h, planes, w, hh, 3.0);
        assert_eq!(tops.len(), 4);
        // The image's mean is 2/8: every block (whose own pixels are dry) stands at it.
        assert!(tops.iter().all(|t| (t.z - 0.25).abs() < 1e-12), "{:?}", tops.iter().map(|t| t.z).collect::<Vec<_>>());
        let surface = surface_columns(&h, w, hh, 3.0);
        assert!(surface.iter().zip(&tops).all(|(s, t)| s.1 == t.z && s.0 == [t.x, t.y]));
        // Blocks that cover the image are not moved.
        let exact: Vec<f32> = (0..6 * hh).map(|i| (i % 6) as f32).collect();
        let tops = column_tops(&exact, [&zero[..36]; 6], 6, hh, 3.0);
        assert_eq!(tops.iter().map(|t| t.z).collect::<Vec<_>>(), vec![1.0, 4.0, 1.0, 4.0]);
    }

    #[test]
    fn hydrostatic_columns_stand_on_the_bed_compressed_with_depth() {
        let eos = Compression::new(981.0, 2000.0, 7.0, 3.0, 2.0);
        assert!((eos.response - 0.970).abs() < 0.01, "κ = {}", eos.response);
        let layers = Layering::Hydrostatic(eos);
        let table = LayerTable::new(layers, 1.5, 60.0);
        let (n, top) = table.column_layers(60.0);
        // 20.15 compressed gaps in 60 px: 20 of them, the top 0.44 px under the surface.
        assert_eq!(n, 21);
        assert!((top - 59.6).abs() < 0.05, "top {top}");
        let mut z = Vec::new();
        table.column_heights(60.0, n, top, &mut z);
        assert_eq!((z[0], z[n - 1]), (0.0, top));
        let gaps: Vec<f64> = z.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(gaps.windows(2).all(|g| g[0] < g[1]), "deeper gaps are closer: {gaps:?}");
        // The deepest gap: the Tait density at 60 px, (1 + γg·60/c²)^(1/γ) − 1 = 1.41 %, over κ.
        assert!((gaps[0] / 3.0 - (1.0 - 0.01412 / eos.response)).abs() < 1e-3, "{}", gaps[0]);
        // Shallow water: one particle.
        assert_eq!(table.column_layers(1.0), (1, 1.0));
    }

    #[test]
    fn the_layer_table_gives_a_columns_own_loop_to_the_bit() {
        // The twin: each column walks its gaps from the top down (a powf per gap).
        let eos = Compression::new(981.0, 2000.0, 7.0, 3.0, 2.0);
        let (spacing, deepest) = (3.0, 70.0);
        let walk = |depth: f64| -> (f64, Vec<f64>) {
            let (mut d, mut gaps, mut below_top) = (0.0, 0.0, vec![0.0]);
            while d < depth {
                let step = eos.spacing(spacing, d + spacing / 2.0);
                gaps += ((depth - d) / step).min(1.0);
                d += step;
                below_top.push(d);
            }
            (gaps, below_top)
        };
        let table = LayerTable::new(Layering::Hydrostatic(eos), 1.5, deepest);
        let (_, bounds) = walk(deepest);
        // Depths across the range, on gap boundaries and a hair either side of them.
        let depths = (0..=7000)
            .map(|k| f64::from(k) / 100.0)
            .chain(bounds.iter().flat_map(|&b| [b.next_down(), b, b.next_up()]));
        for depth in depths.filter(|&d| (0.0..=deepest).contains(&d)) {
            let (gaps, below_top) = walk(depth);
            assert_eq!(table.gaps(depth).to_bits(), gaps.to_bits(), "{depth} px");
            let whole = gaps.round() as usize;
            if whole >= 1 {
                let (n, top) = table.column_layers(depth);
                assert_eq!((n, top.to_bits()), (whole + 1, bounds[whole].to_bits()), "{depth} px");
                let mut z = Vec::new();
                table.column_heights(depth, n, top, &mut z);
                let expect: Vec<f64> = (0..n).rev().map(|u| (top - below_top[u]).max(0.0)).collect();
                assert_eq!(z, expect, "{depth} px");
            }
        }
        // A count past the table is a clear error, not a silent layer.
        let shallow = LayerTable::new(Layering::Hydrostatic(eos), 1.5, 6.0);
        assert!(std::panic::catch_unwind(|| shallow.column_heights(6.0, 12, 30.0, &mut Vec::new())).is_err());
    }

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

    #[test]
    fn hydrostatic_columns_hold_the_water_of_their_neighbourhood() {
        // A swell 2 px high over 32 × 24 columns 60 px deep: rounded alone, neighbouring
        // columns round alike; diffused, any 4 × 4 block holds the particles its water asks.
        let layers = Layering::Hydrostatic(Compression::new(981.0, 2000.0, 7.0, 3.0, 2.0));
        let (nx, ny) = (32usize, 24usize);
        let tops: Vec<ColumnTop> = (0..nx * ny)
            .map(|c| {
                let (x, y) = (1.0 + 3.0 * (c % nx) as f64, 1.0 + 3.0 * (c / nx) as f64);
                ColumnTop { x, y, z: 60.0 + 2.0 * (x / 15.0).sin() * (y / 20.0).cos(), ..Default::default() }
            })
            .collect();
        let p = fill(&tops, nx, 0.0, 1.5, 0.0, layers);
        let mut count = vec![0.0f64; nx * ny];
        for q in &p.position {
            count[((q[1] - 1.0) / 3.0).round() as usize * nx + ((q[0] - 1.0) / 3.0).round() as usize] += 1.0;
        }
        let wanted: Vec<f64> = tops.iter().map(|t| layers.gaps(t.z, 1.5) + 1.0).collect();
        let table = LayerTable::new(layers, 1.5, 62.0);
        let rounded: Vec<f64> = tops.iter().map(|t| table.column_layers(t.z).0 as f64).collect();
        let block_error = |n: &[f64]| -> f64 {
            let mut worst = 0.0f64;
            for j in (0..ny).step_by(4) {
                for i in (0..nx).step_by(4) {
                    let sum = |v: &[f64]| (0..16).map(|k| v[(j + k / 4) * nx + i + k % 4]).sum::<f64>();
                    worst = worst.max((sum(n) - sum(&wanted)).abs());
                }
            }
            worst
        };
        let (diffused, alone) = (block_error(&count), block_error(&rounded));
        eprintln!("largest 4×4 block error: {diffused:.2} particles diffused, {alone:.2} rounded alone");
        assert!(diffused <= 2.5 && diffused < alone / 2.0, "a block is {diffused} particles off ({alone} rounded)");
        assert!(p.position.iter().all(|q| q[2] >= 0.0));
        let total: f64 = wanted.iter().sum();
        // What is lost is the error carried off the last row and column.
        assert!((p.len() as f64 / total - 1.0).abs() <= 1e-3, "{} particles for {total}", p.len());
    }
}

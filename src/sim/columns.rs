//! The water as vertical columns. The volume stage lays its particles in columns 2R apart
//! (paper §4.4), and the coupling (§5.3), the region of interest and the first water beside the
//! solids read the water by those columns: [`ColumnLattice`] (the columns' axes, and the level
//! by volume of any water over them), [`ByColumn`] (a volume's particles by column), and
//! [`ColumnBins`] (square bins over any point set, for per-column look-ups).

use rayon::prelude::*;

use super::grid::bounds;

/// The video's column lattice: axes at `origin` + (i, j)·spacing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColumnLattice {
    pub origin: [f32; 2],
    pub spacing: f32,
    pub dims: [usize; 2],
    /// The knot spacing of the levels' horizontal B-spline, in column spacings (1 from
    /// [`Self::of`]; see [`Self::level_of`]).
    pub smoothing: f32,
}

impl ColumnLattice {
    /// The lattice of a volume's columns (every column holds at least its top particle);
    /// `None` for no particles.
    pub fn of(volume: &[[f32; 3]], spacing: f32) -> Option<Self> {
        if volume.is_empty() {
            return None;
        }
        let (lo, hi) = bounds(volume);
        let dims = [0, 1].map(|a| ((hi[a] - lo[a]) / spacing).round() as usize + 1);
        Some(Self { origin: [lo[0], lo[1]], spacing, dims, smoothing: 1.0 })
    }

    /// The same lattice with the levels read through a B-spline of knots `smoothing` column
    /// spacings apart (at least 1).
    pub fn smoothed(self, smoothing: f32) -> Self {
        Self { smoothing: smoothing.max(1.0), ..self }
    }

    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The axis of column `c`.
    pub fn axis(&self, c: usize) -> [f32; 2] {
        let (i, j) = (c % self.dims[0], c / self.dims[0]);
        [self.origin[0] + i as f32 * self.spacing, self.origin[1] + j as f32 * self.spacing]
    }

    /// The column whose axis is nearest to (x, y), clamped into the lattice.
    pub fn column(&self, x: f32, y: f32) -> usize {
        let at =
            |v: f32, a: usize| (((v - self.origin[a]) / self.spacing).round().max(0.0) as usize).min(self.dims[a] - 1);
        at(y, 1) * self.dims[0] + at(x, 0)
    }

    /// The video's level by volume over every axis, from `held`: per column (axis, the
    /// particles a column of its depth holds, fractional: `gaps` + 1 by
    /// `recon::volume::Layering::gaps`), over the bed at `bed`. The level by volume
    /// ([`Self::level_of`]) of that many particles, smoothed alike: for layers at rest spacing
    /// h + R; pre-compressed ("hydrostatic") columns hold more.
    pub fn level(&self, held: &[([f64; 2], f64)], bed: f32) -> Vec<Option<f32>> {
        let (s, base) = (f64::from(self.spacing), f64::from(bed) - f64::from(self.spacing) / 2.0);
        let spread = self.spread(held.iter().map(|(a, n)| ([a[0] as f32, a[1] as f32], base + s * n)));
        spread.iter().map(|&(kv, k)| (k > 0.0).then(|| (kv / k) as f32)).collect()
    }

    /// The level by volume of the water `points` standing on a bed whose lowest particle
    /// centres lie at `bed`, over every axis: bed − R + 2R·N(c), N(c) the particles per column
    /// around the axis, Σᵢ K(xᵢ − a_c) / Σ_m K(a_m − a_c) with the horizontal kernel K of
    /// [`Self::spread`], 2·`smoothing` spacings each way (a rearranged lattice puts a column's
    /// particles at either side of its axis); `None` where no water is within its reach.
    ///
    /// A column holds a whole number of particles, so a volume laid from a height field (its
    /// counts rounded with error diffusion, `recon::volume::diffuse`) reads that field's level
    /// only to within the rounding the kernel leaves: at knots one spacing apart the kernel is
    /// three columns wide and the eq. 1 waves' volume read 0.38 px RMS from its own height field's
    /// level; two spacings apart 0.11 px, three 0.07 px (measured: `handoff_rms_px` of the
    /// `"replace"` mode, whose corrected state is the video's volume; 176×144 eq. 1 waves). The
    /// eq. 1 waves are 40 px and longer; knots 6 px apart (2R = 3 px) keep 86 % of a 40 px
    /// wave's height (the kernel's transfer sinc⁴(6/40), computed).
    ///
    /// The highest particle is not the level: in WCSPH the top layer, short of neighbours, has
    /// no pressure and sits closer to the layer below, and where the lattice has rearranged a
    /// column's highest particle is any of several. Read that way
    /// ([`super::gauge::SurfaceGauge::height`]), the nudged surface of a 72×48 cut of the eq. 1
    /// waves lay 0.38–0.50 px under the video's over frames 17–24, its RMS error 0.58–0.70 px
    /// where the waves moved 0.08–0.16 px a frame (measured). The level by volume is what the
    /// shallow-water divergence of the nudge moves (∂H/∂t = −∇·(D ū)).
    pub fn level_of(&self, points: &[[f32; 3]], bed: f32) -> Vec<Option<f32>> {
        let norm = self.spread((0..self.len()).map(|c| (self.axis(c), 1.0)));
        let spread = self.spread(points.iter().map(|p| ([p[0], p[1]], 1.0)));
        let (s, base) = (f64::from(self.spacing), f64::from(bed) - f64::from(self.spacing) / 2.0);
        spread
            .iter()
            .zip(&norm)
            .map(|(&(n, _), &(lattice, _))| (n > 0.0).then(|| (base + s * n / lattice) as f32))
            .collect()
    }

    /// Per column, (Σ K·v, Σ K) over `sources` (horizontal position, value v); K(x, y) =
    /// B(x/ms)·B(y/ms) with B the cubic B-spline and m the `smoothing`, whose shifts by 1/m sum
    /// to m wherever a source sits (a particle between axes is counted whole). The sources are
    /// spread in fixed chunks of [`SPREAD_CHUNK`] on rayon's threads, each summed in the sources'
    /// order into its own grid, and the grids added in chunk order: the same sums at any thread
    /// count (the 352×288 pipeline's 238,632 particles took 32–50 ms serial, 20–24 ms so on 2
    /// cores, measured).
    fn spread(&self, sources: impl Iterator<Item = ([f32; 2], f64)>) -> Vec<(f64, f64)> {
        let sources: Vec<([f32; 2], f64)> = sources.collect();
        let partials: Vec<Vec<(f64, f64)>> =
            sources.par_chunks(SPREAD_CHUNK).map(|chunk| self.spread_chunk(chunk)).collect();
        let mut partials = partials.into_iter();
        let mut out = partials.next().unwrap_or_else(|| vec![(0.0, 0.0); self.len()]);
        for part in partials {
            for (o, p) in out.iter_mut().zip(part) {
                o.0 += p.0;
                o.1 += p.1;
            }
        }
        out
    }

    /// [`Self::spread`] of one chunk of sources, in their order.
    fn spread_chunk(&self, sources: &[([f32; 2], f64)]) -> Vec<(f64, f64)> {
        let [nx, ny] = self.dims.map(|d| d as i64);
        let m = f64::from(self.smoothing);
        // The axes within 2m spacings of t (the kernel's support).
        let reach =
            |t: f64, n: i64| ((t - 2.0 * m).floor() as i64 + 1).max(0)..=((t + 2.0 * m).floor() as i64).min(n - 1);
        let mut out = vec![(0.0f64, 0.0f64); self.len()];
        // The kernel is separable: one row of x weights per source, reused for every y.
        let mut bx: Vec<(i64, f64)> = Vec::new();
        for &(x, v) in sources {
            let u = f64::from((x[0] - self.origin[0]) / self.spacing);
            let w = f64::from((x[1] - self.origin[1]) / self.spacing);
            bx.clear();
            bx.extend(reach(u, nx).map(|i| (i, cubic_bspline((u - i as f64) / m))));
            for j in reach(w, ny) {
                let bj = cubic_bspline((w - j as f64) / m);
                for &(i, b) in &bx {
                    let k = b * bj;
                    let o = &mut out[(j * nx + i) as usize];
                    o.0 += k * v;
                    o.1 += k;
                }
            }
        }
        out
    }
}

/// Sources per chunk of [`ColumnLattice::spread`].
const SPREAD_CHUNK: usize = 16384;

/// The cubic B-spline, support (−2, 2): its integer shifts sum to 1 everywhere.
fn cubic_bspline(t: f64) -> f64 {
    let t = t.abs();
    if t < 1.0 {
        (4.0 - 6.0 * t * t + 3.0 * t * t * t) / 6.0
    } else if t < 2.0 {
        (2.0 - t).powi(3) / 6.0
    } else {
        0.0
    }
}

/// A volume's particles by column of `lattice`: column c holds `order[start[c]..start[c + 1]]`,
/// bottom to top (the volume fills each column from the bed up; the sort is stable).
pub struct ByColumn {
    pub start: Vec<usize>,
    pub order: Vec<u32>,
}

impl ByColumn {
    pub fn of(lattice: &ColumnLattice, position: &[[f32; 3]]) -> Self {
        let column: Vec<usize> = position.iter().map(|x| lattice.column(x[0], x[1])).collect();
        let mut start = vec![0usize; lattice.len() + 1];
        for &c in &column {
            start[c + 1] += 1;
        }
        for c in 0..lattice.len() {
            start[c + 1] += start[c];
        }
        let mut next = start.clone();
        let mut order = vec![0u32; position.len()];
        for (i, &c) in column.iter().enumerate() {
            order[next[c]] = i as u32;
            next[c] += 1;
        }
        Self { start, order }
    }

    /// The particles of column `c`, bottom to top.
    pub fn column(&self, c: usize) -> &[u32] {
        &self.order[self.start[c]..self.start[c + 1]]
    }

    /// The top particle's height of every column (−∞ for an empty one).
    pub fn tops(&self, position: &[[f32; 3]]) -> Vec<f32> {
        (0..self.start.len() - 1)
            .map(|c| self.column(c).iter().map(|&i| position[i as usize][2]).fold(f32::NEG_INFINITY, f32::max))
            .collect()
    }
}

/// The vertical columns of any point set: square bins of edge `cell` from its lowest corner
/// over its horizontal extent (a point goes to the bin its coordinates floor into), for
/// per-column look-ups (the highest point of a column, the columns at the border). Unlike
/// [`ColumnLattice`], which centres its columns on a volume's axes, the bins hold whatever
/// points they are given: the simulated water for its surface (`surface::fluid`) and ICP's
/// clouds (`correct::icp`).
#[derive(Clone, Debug)]
pub struct ColumnBins {
    lo: [f32; 2],
    cell: f32,
    pub dims: [usize; 2],
}

impl ColumnBins {
    pub fn new(points: &[[f32; 3]], cell: f32) -> Self {
        let (lo, hi) = bounds(points);
        let dims =
            if points.is_empty() { [0, 0] } else { [0, 1].map(|a| (((hi[a] - lo[a]) / cell).floor() as usize) + 1) };
        Self { lo: [lo[0], lo[1]], cell, dims }
    }

    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The column of `p` (points outside the extent go to the nearest border column).
    pub fn index(&self, p: [f32; 3]) -> usize {
        let c = [0, 1].map(|a| (((p[a] - self.lo[a]) / self.cell).floor().max(0.0) as usize).min(self.dims[a] - 1));
        c[1] * self.dims[0] + c[0]
    }

    /// Whether column `index` lies within `margin` columns of the extent's border.
    pub fn near_border(&self, index: usize, margin: usize) -> bool {
        let (x, y) = (index % self.dims[0], index / self.dims[0]);
        x < margin || y < margin || x + margin >= self.dims[0] || y + margin >= self.dims[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spread_in_chunks_sums_what_one_pass_over_every_source_sums() {
        let lattice = ColumnLattice { origin: [0.0, 0.0], spacing: 3.0, dims: [40, 30], smoothing: 2.0 };
        let mut rng = crate::synth::Rng::new(4);
        let sources: Vec<([f32; 2], f64)> = (0..3 * SPREAD_CHUNK + 77)
            .map(|_| ([rng.uniform(-5.0, 125.0) as f32, rng.uniform(-5.0, 95.0) as f32], rng.uniform(0.0, 2.0)))
            .collect();
        let chunked = lattice.spread(sources.iter().copied());
        let whole = lattice.spread_chunk(&sources);
        for (c, (a, b)) in chunked.iter().zip(&whole).enumerate() {
            for (x, y) in [(a.0, b.0), (a.1, b.1)] {
                assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0), "column {c}: {x} vs {y}");
            }
        }
        assert!(whole.iter().all(|w| w.1 > 0.0), "every column has sources");
    }

    #[test]
    fn the_level_by_volume_counts_the_layers_wherever_the_particles_sit() {
        // 12 × 10 columns of 7 particles 3 px apart over a bed at z = 2: the water's top is at
        // 2 − 1.5 + 7·3 = 21.5, on every column, the border ones included.
        let stack = |dx: f32, dy: f32| -> Vec<[f32; 3]> {
            let mut p = Vec::new();
            for j in 0..10 {
                for i in 0..12 {
                    for k in 0..7 {
                        p.push([1.0 + 3.0 * i as f32 + dx, 1.0 + 3.0 * j as f32 + dy, 2.0 + 3.0 * k as f32]);
                    }
                }
            }
            p
        };
        let lattice = ColumnLattice::of(&stack(0.0, 0.0), 3.0).unwrap();
        let level = lattice.level_of(&stack(0.0, 0.0), 2.0);
        assert!(level.iter().all(|l| (l.unwrap() - 21.5).abs() < 1e-4), "{level:?}");
        // Shifted off the axes by part of a spacing, the interior reads the same.
        let shifted = lattice.level_of(&stack(1.1, -0.7), 2.0);
        for (c, l) in shifted.iter().enumerate() {
            let (i, j) = (c % 12, c / 12);
            if (3..9).contains(&i) && (3..7).contains(&j) {
                assert!((l.unwrap() - 21.5).abs() < 1e-3, "column {c}: {l:?}");
            }
        }
        // A plane surface h = 10 + 0.2 x − 0.1 y is its own level (h + R) away from the border.
        let plane: Vec<([f64; 2], f64)> = (0..lattice.len())
            .map(|c| {
                let a = lattice.axis(c).map(f64::from);
                (a, 10.0 + 0.2 * a[0] - 0.1 * a[1])
            })
            .collect();
        let held: Vec<([f64; 2], f64)> = plane.iter().map(|&(a, h)| (a, (h - 2.0) / 3.0 + 1.0)).collect();
        let seen = lattice.level(&held, 2.0);
        for c in 0..lattice.len() {
            let (i, j) = (c % 12, c / 12);
            if (3..9).contains(&i) && (3..7).contains(&j) {
                assert!((f64::from(seen[c].unwrap()) - plane[c].1 - 1.5).abs() < 1e-4, "column {c}");
            }
        }
        assert!(lattice.level_of(&[], 2.0).iter().all(Option::is_none));
    }
}

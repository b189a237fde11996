//! Finite differences on a W×H pixel grid (f64, row-major) and their adjoints, for the least
//! squares of the global SFS and of the velocity field (eq. 7).
//!
//! `dx`, `dy`: central differences in the interior, one-sided on the border (0 on a line of one
//! pixel). `dxt`, `dyt`: their exact transposes. `neumann_laplacian`: GᵀG for the forward-
//! difference gradient G with natural (Neumann) boundaries, i.e. Σ over the 4-neighbours of
//! (zᵢ − zⱼ). Differences are divided by the grid spacing (1 px on the image grid, more on the
//! coarse grids of the velocity solver). All are parallel over rows and write every output
//! element once; each has a row kernel (`*_row`) through which callers fuse several operators
//! into one pass over the rows (the normal operators of the global SFS and of eq. 7).

use rayon::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid2 {
    pub width: usize,
    pub height: usize,
    /// Distance between neighbouring nodes \[px\].
    pub spacing: f64,
}

/// Coefficient of element `i` in the difference at `k` along a line of `n` elements.
fn coef(k: usize, i: usize, n: usize) -> f64 {
    if n < 2 {
        0.0
    } else if k == 0 {
        match i {
            0 => -1.0,
            1 => 1.0,
            _ => 0.0,
        }
    } else if k == n - 1 {
        if i == n - 2 {
            -1.0
        } else if i == n - 1 {
            1.0
        } else {
            0.0
        }
    } else if i + 1 == k {
        -0.5
    } else if i == k + 1 {
        0.5
    } else {
        0.0
    }
}

/// The difference along one contiguous line, scaled by `s`.
fn diff_line(line: &[f64], out: &mut [f64], s: f64) {
    let n = line.len();
    if n < 2 {
        out.fill(0.0);
        return;
    }
    out[0] = s * (line[1] - line[0]);
    out[n - 1] = s * (line[n - 1] - line[n - 2]);
    for k in 1..n - 1 {
        out[k] = 0.5 * s * (line[k + 1] - line[k - 1]);
    }
}

/// The transposed difference along one contiguous line, scaled by `s`: in the interior
/// (2 ≤ i ≤ n − 3) `out[i] = (r[i−1] − r[i+1])/2`; near the ends by the coefficients.
fn diff_t_line(line: &[f64], out: &mut [f64], s: f64) {
    let n = line.len();
    for (i, o) in out.iter_mut().enumerate() {
        *o = if i >= 2 && i + 2 < n {
            0.5 * s * (line[i - 1] - line[i + 1])
        } else {
            s * line_diff_t(i, n, |k| line[k])
        };
    }
}

/// The transposed difference: `out[i] = Σₖ coef(k, i) r[k]`.
fn line_diff_t(i: usize, n: usize, at: impl Fn(usize) -> f64) -> f64 {
    if n < 2 {
        return 0.0;
    }
    let lo = i.saturating_sub(1);
    let hi = (i + 1).min(n - 1);
    (lo..=hi).map(|k| coef(k, i, n) * at(k)).sum()
}

impl Grid2 {
    /// The image grid (spacing 1 px).
    pub fn new(width: usize, height: usize) -> Self {
        Self { width, height, spacing: 1.0 }
    }

    /// A grid whose nodes are `spacing` pixels apart.
    pub fn with_spacing(width: usize, height: usize, spacing: f64) -> Self {
        Self { width, height, spacing }
    }

    pub fn len(&self) -> usize {
        self.width * self.height
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rows per parallel task: at least 8192 elements (small grids stay on one thread: their
    /// work is less than a task's overhead).
    pub fn rows_per_task(&self) -> usize {
        (8192 / self.width.max(1)).max(1)
    }

    /// Rows of `out` in parallel, in tasks of [`Grid2::rows_per_task`] rows.
    fn rows<'a>(&self, out: &'a mut [f64]) -> impl IndexedParallelIterator<Item = (usize, &'a mut [f64])> {
        out.par_chunks_mut(self.width.max(1)).enumerate().with_min_len(self.rows_per_task())
    }

    /// ∂/∂x (along columns).
    pub fn dx(&self, v: &[f64], out: &mut [f64]) {
        self.rows(out).for_each(|(r, row)| self.dx_row(v, r, row));
    }

    /// Transpose of [`Grid2::dx`].
    pub fn dxt(&self, v: &[f64], out: &mut [f64]) {
        self.rows(out).for_each(|(r, row)| self.dxt_row(v, r, row));
    }

    /// ∂/∂y (along rows, downward).
    pub fn dy(&self, v: &[f64], out: &mut [f64]) {
        self.rows(out).for_each(|(r, row)| self.dy_row(v, r, row));
    }

    /// Transpose of [`Grid2::dy`].
    pub fn dyt(&self, v: &[f64], out: &mut [f64]) {
        self.rows(out).for_each(|(r, row)| self.dyt_row(v, r, row));
    }

    /// GᵀG v: Σ over the 4-neighbours j of (vᵢ − vⱼ).
    pub fn neumann_laplacian(&self, v: &[f64], out: &mut [f64]) {
        self.rows(out).for_each(|(r, row)| self.laplacian_row(v, r, row));
    }

    /// Row `r` of [`Grid2::dx`].
    pub fn dx_row(&self, v: &[f64], r: usize, row: &mut [f64]) {
        let w = self.width;
        diff_line(&v[r * w..(r + 1) * w], row, 1.0 / self.spacing);
    }

    /// Row `r` of [`Grid2::dxt`].
    pub fn dxt_row(&self, v: &[f64], r: usize, row: &mut [f64]) {
        let w = self.width;
        diff_t_line(&v[r * w..(r + 1) * w], row, 1.0 / self.spacing);
    }

    /// Row `r` of [`Grid2::dy`].
    pub fn dy_row(&self, v: &[f64], r: usize, row: &mut [f64]) {
        let (w, h, s) = (self.width, self.height, 1.0 / self.spacing);
        if h < 2 {
            row.fill(0.0);
        } else if r == 0 {
            row.iter_mut().enumerate().for_each(|(c, o)| *o = s * (v[w + c] - v[c]));
        } else if r == h - 1 {
            row.iter_mut().enumerate().for_each(|(c, o)| *o = s * (v[r * w + c] - v[(r - 1) * w + c]));
        } else {
            let (up, down) = (&v[(r - 1) * w..r * w], &v[(r + 1) * w..(r + 2) * w]);
            row.iter_mut().zip(up.iter().zip(down)).for_each(|(o, (a, b))| *o = 0.5 * s * (b - a));
        }
    }

    /// Row `r` of [`Grid2::dyt`].
    pub fn dyt_row(&self, v: &[f64], r: usize, row: &mut [f64]) {
        let (w, h, s) = (self.width, self.height, 1.0 / self.spacing);
        if r >= 2 && r + 2 < h {
            let (up, down) = (&v[(r - 1) * w..r * w], &v[(r + 1) * w..(r + 2) * w]);
            row.iter_mut().zip(up.iter().zip(down)).for_each(|(o, (a, b))| *o = 0.5 * s * (a - b));
        } else {
            for (c, o) in row.iter_mut().enumerate() {
                *o = s * line_diff_t(r, h, |k| v[k * w + c]);
            }
        }
    }

    /// Row `r` of [`Grid2::neumann_laplacian`].
    pub fn laplacian_row(&self, v: &[f64], r: usize, row: &mut [f64]) {
        let (w, h, s2) = (self.width, self.height, 1.0 / (self.spacing * self.spacing));
        for (c, o) in row.iter_mut().enumerate() {
            let i = r * w + c;
            let mut s = 0.0;
            if c > 0 {
                s += v[i] - v[i - 1];
            }
            if c + 1 < w {
                s += v[i] - v[i + 1];
            }
            if r > 0 {
                s += v[i] - v[i - w];
            }
            if r + 1 < h {
                s += v[i] - v[i + w];
            }
            *o = s * s2;
        }
    }

    /// The diagonal of GᵀG at node i: its number of 4-neighbours over spacing².
    pub fn degree(&self, i: usize) -> f64 {
        let (r, c) = (i / self.width, i % self.width);
        let n = [c > 0, c + 1 < self.width, r > 0, r + 1 < self.height].iter().filter(|&&b| b).count() as f64;
        n / (self.spacing * self.spacing)
    }

    /// Σₖ coef(k, i)² along x and along y: the diagonals of DxᵀDx and DyᵀDy at pixel i.
    pub fn diff_diagonals(&self, i: usize) -> (f64, f64) {
        let (r, c) = (i / self.width, i % self.width);
        let sq = |i: usize, n: usize| -> f64 {
            let lo = i.saturating_sub(1);
            let hi = (i + 1).min(n.saturating_sub(1));
            (lo..=hi).map(|k| coef(k, i, n).powi(2)).sum()
        };
        let s2 = 1.0 / (self.spacing * self.spacing);
        (s2 * sq(c, self.width), s2 * sq(r, self.height))
    }
}

/// 2×2 block means: the next coarser grid.
pub fn coarsen(v: &[f64], g: Grid2) -> (Vec<f64>, Grid2) {
    let c = Grid2::with_spacing(g.width.div_ceil(2), g.height.div_ceil(2), 2.0 * g.spacing);
    let mut out = vec![0.0; c.len()];
    out.par_chunks_mut(c.width.max(1)).enumerate().with_min_len(c.rows_per_task()).for_each(|(r, row)| {
        let fine_rows = 2 * r..(2 * r + 2).min(g.height);
        for (col, o) in row.iter_mut().enumerate() {
            let fine_cols = 2 * col..(2 * col + 2).min(g.width);
            let mut sum = 0.0;
            for rr in fine_rows.clone() {
                for x in &v[rr * g.width + fine_cols.start..rr * g.width + fine_cols.end] {
                    sum += x;
                }
            }
            *o = sum / (fine_rows.len() * fine_cols.len()) as f64;
        }
    });
    (out, c)
}

/// The two coarse nodes and the weight of the second for each of `fine` nodes along a line
/// of `coarse` nodes (node i of the finer grid sits at (i − ½)/2 on the coarser one).
fn taps(fine: usize, coarse: usize) -> Vec<(usize, usize, f64)> {
    (0..fine)
        .map(|i| {
            let x = ((i as f64 - 0.5) / 2.0).clamp(0.0, (coarse - 1) as f64);
            let i0 = x.floor() as usize;
            (i0, (i0 + 1).min(coarse - 1), x - i0 as f64)
        })
        .collect()
}

/// Bilinear interpolation of a coarse-grid field onto the finer grid `fine`.
pub fn refine(v: &[f64], coarse: Grid2, fine: Grid2) -> Vec<f64> {
    let (cols, rows) = (taps(fine.width, coarse.width), taps(fine.height, coarse.height));
    let cw = coarse.width;
    let mut out = vec![0.0; fine.len()];
    out.par_chunks_mut(fine.width.max(1)).zip(&rows).with_min_len(fine.rows_per_task()).for_each(
        |(row, &(r0, r1, fr))| {
            let (upper, lower) = (&v[r0 * cw..(r0 + 1) * cw], &v[r1 * cw..(r1 + 1) * cw]);
            for (o, &(c0, c1, fc)) in row.iter_mut().zip(&cols) {
                let top = upper[c0] * (1.0 - fc) + upper[c1] * fc;
                let bottom = lower[c0] * (1.0 - fc) + lower[c1] * fc;
                *o = top * (1.0 - fr) + bottom * fr;
            }
        },
    );
    out
}

/// Smallest grid side the coarse-to-fine cascades coarsen to.
const COARSEST_SIDE: usize = 12;

/// Number of grids in a coarse-to-fine pyramid over `g` (1 = `g` alone): halve while the
/// smaller side stays at least 2 × 12 nodes.
pub fn pyramid_sizes(g: Grid2) -> usize {
    let (mut w, mut h, mut n) = (g.width, g.height, 1);
    while w.min(h) >= 2 * COARSEST_SIDE {
        (w, h, n) = (w.div_ceil(2), h.div_ceil(2), n + 1);
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Rng;

    #[test]
    fn transposes_are_exact_adjoints() {
        let mut rng = Rng::new(3);
        for (w, h) in [(1, 1), (1, 5), (2, 3), (7, 4), (16, 9)] {
            let g = Grid2::new(w, h);
            let a: Vec<f64> = (0..g.len()).map(|_| rng.normal()).collect();
            let b: Vec<f64> = (0..g.len()).map(|_| rng.normal()).collect();
            let (mut da, mut dtb) = (vec![0.0; g.len()], vec![0.0; g.len()]);
            for (d, dt) in [
                (Grid2::dx as fn(&Grid2, &[f64], &mut [f64]), Grid2::dxt as fn(&Grid2, &[f64], &mut [f64])),
                (Grid2::dy, Grid2::dyt),
            ] {
                d(&g, &a, &mut da);
                dt(&g, &b, &mut dtb);
                let lhs: f64 = da.iter().zip(&b).map(|(x, y)| x * y).sum();
                let rhs: f64 = a.iter().zip(&dtb).map(|(x, y)| x * y).sum();
                assert!((lhs - rhs).abs() < 1e-12, "{w}x{h}");
            }
        }
    }

    #[test]
    fn coarse_grids_scale_by_their_spacing() {
        let g = Grid2::with_spacing(4, 3, 2.0);
        let v: Vec<f64> = (0..12).map(|i| 6.0 * (i % 4) as f64).collect();
        let mut d = vec![0.0; 12];
        g.dx(&v, &mut d);
        assert!(d.iter().all(|&x| x == 3.0));
        assert_eq!(g.degree(5), 1.0);
    }

    #[test]
    fn differences_of_a_plane_are_its_slope() {
        let g = Grid2::new(5, 4);
        let v: Vec<f64> = (0..20).map(|i| 2.0 * (i % 5) as f64 - 3.0 * (i / 5) as f64).collect();
        let (mut dx, mut dy, mut lap) = (vec![0.0; 20], vec![0.0; 20], vec![0.0; 20]);
        g.dx(&v, &mut dx);
        g.dy(&v, &mut dy);
        g.neumann_laplacian(&[1.0; 20], &mut lap);
        assert!(dx.iter().all(|&d| d == 2.0) && dy.iter().all(|&d| d == -3.0));
        assert!(lap.iter().all(|&l| l == 0.0));
    }
}

//! A circulant preconditioner for the global SFS's normal equations (paper §4.1, eq. 1, solved
//! as in [`super::sfs`]).
//!
//! Each Gauss–Newton step of the global method solves
//!
//!   (Dₗᵀ Dₗ + λ GᵀG + ε) δ = rhs,   Dₗ = a·Dx + b·Dy,
//!
//! with a, b the (weighted) derivatives of R(p, q) per pixel, Dx, Dy central differences and G
//! the forward-difference gradient. With a, b replaced by their frame means and the borders
//! wrapped round, the operator is circulant: the 2D discrete Fourier transform diagonalises it,
//! with the real, even symbol
//!
//!   σ(θx, θy) = (⟨a²⟩ sin²θx + 2⟨ab⟩ sinθx sinθy + ⟨b²⟩ sin²θy) / s²
//!             + λ (4 sin²(θx/2) + 4 sin²(θy/2)) / s² + ε
//!
//! (s the grid spacing). Its inverse, F⁻¹ σ⁻¹ F, is symmetric positive definite and is the
//! preconditioner of the conjugate gradients (Strang 1986; T. Chan, "An optimal circulant
//! preconditioner for Toeplitz systems", SIAM J. Sci. Stat. Comput. 9, 1988): it captures the
//! operator's anisotropy along the light, which a diagonal (Jacobi) preconditioner cannot, so
//! the iterations no longer grow with the frame's size. The mean frequency, where σ = ε, is
//! scaled by the operator's mean diagonal instead, as Jacobi would.
//!
//! The transforms are rustfft's, whole lines per task, so the result does not depend on the
//! thread count.

use std::sync::{Arc, Mutex, OnceLock};

use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

/// The frame means of the products of the data term's coefficients a, b.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    pub aa: f64,
    pub ab: f64,
    pub bb: f64,
}

impl Coefficients {
    /// ⟨a²⟩, ⟨ab⟩, ⟨b²⟩ over the frame, summed in order.
    pub fn mean(a: &[f64], b: &[f64]) -> Self {
        let n = a.len().max(1) as f64;
        let (mut aa, mut ab, mut bb) = (0.0, 0.0, 0.0);
        for (x, y) in a.iter().zip(b) {
            aa += x * x;
            ab += x * y;
            bb += y * y;
        }
        Self { aa: aa / n, ab: ab / n, bb: bb / n }
    }
}

/// rustfft's planner, shared so that each transform length is planned once per process.
fn plans(width: usize, height: usize) -> [Arc<dyn Fft<f64>>; 4] {
    static PLANNER: OnceLock<Mutex<FftPlanner<f64>>> = OnceLock::new();
    let mut planner = PLANNER.get_or_init(|| Mutex::new(FftPlanner::new())).lock().unwrap_or_else(|e| e.into_inner());
    [
        planner.plan_fft_forward(width),
        planner.plan_fft_inverse(width),
        planner.plan_fft_forward(height),
        planner.plan_fft_inverse(height),
    ]
}

/// The inverse of the circulant approximation of the operator on a `width`×`height` grid, with
/// the buffers of its transforms.
pub struct Circulant {
    width: usize,
    height: usize,
    /// σ⁻¹ in the transposed (column-major) layout the forward transform leaves.
    inverse_symbol: Vec<f64>,
    plans: [Arc<dyn Fft<f64>>; 4],
    buffer: Vec<Complex64>,
    transposed: Vec<Complex64>,
}

impl Circulant {
    /// The preconditioner of coefficients `k`, smoothness `lambda`, ridge `ridge` on a grid of
    /// spacing `spacing`; `mean_diagonal` scales the mean frequency.
    pub fn new(
        width: usize,
        height: usize,
        spacing: f64,
        k: Coefficients,
        lambda: f64,
        ridge: f64,
        mean_diagonal: f64,
    ) -> Self {
        let s2 = 1.0 / (spacing * spacing);
        // Per axis: sin θ and 4 sin²(θ/2) of each frequency.
        let axis = |n: usize| -> Vec<(f64, f64)> {
            (0..n)
                .map(|j| std::f64::consts::TAU * j as f64 / n as f64)
                .map(|t| (t.sin(), 4.0 * (t / 2.0).sin().powi(2)))
                .collect()
        };
        let (xs, ys) = (axis(width), axis(height));
        let mut inverse_symbol = vec![0.0; width * height];
        for (kx, column) in inverse_symbol.chunks_mut(height.max(1)).enumerate() {
            let (sx, lx) = xs[kx];
            for (ky, out) in column.iter_mut().enumerate() {
                let (sy, ly) = ys[ky];
                let data = k.aa * sx * sx + 2.0 * k.ab * sx * sy + k.bb * sy * sy;
                let sigma = (data + lambda * (lx + ly)) * s2 + ridge;
                *out = if kx == 0 && ky == 0 || sigma <= 0.0 { 1.0 / mean_diagonal.max(ridge) } else { 1.0 / sigma };
            }
        }
        let plans = plans(width, height);
        let zero = Complex64::default();
        Self {
            width,
            height,
            inverse_symbol,
            plans,
            buffer: vec![zero; width * height],
            transposed: vec![zero; width * height],
        }
    }

    /// out = F⁻¹ σ⁻¹ F r: the rows' transforms, a transpose, the columns' transforms, σ⁻¹, and
    /// back the same way.
    pub fn apply(&mut self, r: &[f64], out: &mut [f64]) {
        let (w, h) = (self.width, self.height);
        assert_eq!(r.len(), w * h, "a residual of {} values for a {w}×{h} grid", r.len());
        if r.is_empty() {
            return;
        }
        let [row_forward, row_inverse, column_forward, column_inverse] = &self.plans;
        for (b, &x) in self.buffer.iter_mut().zip(r) {
            *b = Complex64::new(x, 0.0);
        }
        lines(row_forward.as_ref(), &mut self.buffer, w);
        transpose::transpose(&self.buffer, &mut self.transposed, w, h);
        lines(column_forward.as_ref(), &mut self.transposed, h);
        for (x, s) in self.transposed.iter_mut().zip(&self.inverse_symbol) {
            *x *= *s;
        }
        lines(column_inverse.as_ref(), &mut self.transposed, h);
        transpose::transpose(&self.transposed, &mut self.buffer, h, w);
        lines(row_inverse.as_ref(), &mut self.buffer, w);
        let scale = 1.0 / (w * h) as f64;
        for (o, x) in out.iter_mut().zip(&self.buffer) {
            *o = x.re * scale;
        }
    }
}

/// Values per task of [`lines`]: below it, splitting costs more than it saves.
const LINES_TASK: usize = 16384;

/// `fft` applied to each line of `len` values of `v`, in tasks of whole lines (each line's
/// transform is the same on any thread).
fn lines(fft: &dyn Fft<f64>, v: &mut [Complex64], len: usize) {
    let per_task = (LINES_TASK / len.max(1)).max(1) * len;
    v.par_chunks_mut(per_task).for_each_init(
        || vec![Complex64::default(); fft.get_inplace_scratch_len()],
        |scratch, block| fft.process_with_scratch(block, scratch),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The periodic operator Dₗᵀ Dₗ + λ GᵀG + ε applied by its stencil (the brute-force twin of
    /// the symbol): central differences and forward-difference gradients that wrap round.
    fn periodic_operator(v: &[f64], w: usize, h: usize, a: f64, b: f64, lambda: f64, ridge: f64) -> Vec<f64> {
        let at = |r: isize, c: isize| v[r.rem_euclid(h as isize) as usize * w + c.rem_euclid(w as isize) as usize];
        let dl = |r: isize, c: isize| a * 0.5 * (at(r, c + 1) - at(r, c - 1)) + b * 0.5 * (at(r + 1, c) - at(r - 1, c));
        let mut out = vec![0.0; w * h];
        for r in 0..h as isize {
            for c in 0..w as isize {
                // Dₗᵀ = −Dₗ for central differences on a ring.
                let dldl = -(a * 0.5 * (dl(r, c + 1) - dl(r, c - 1)) + b * 0.5 * (dl(r + 1, c) - dl(r - 1, c)));
                let lap = 4.0 * at(r, c) - at(r, c + 1) - at(r, c - 1) - at(r + 1, c) - at(r - 1, c);
                out[r as usize * w + c as usize] = dldl + lambda * lap + ridge * at(r, c);
            }
        }
        out
    }

    #[test]
    fn inverts_the_periodic_operator_exactly() {
        let (w, h) = (12, 9);
        let (a, b, lambda, ridge) = (0.7, -0.4, 0.05, 1e-3);
        let k = Coefficients::mean(&[a; 4], &[b; 4]);
        let mut pre = Circulant::new(w, h, 1.0, k, lambda, ridge, 1.0);
        // A zero-mean field (the mean frequency is scaled, not inverted).
        let mut v: Vec<f64> = (0..w * h).map(|i| ((i * 7919) % 101) as f64 / 101.0 - 0.5).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        v.iter_mut().for_each(|x| *x -= mean);
        let av = periodic_operator(&v, w, h, a, b, lambda, ridge);
        let mut back = vec![0.0; w * h];
        pre.apply(&av, &mut back);
        let worst = v.iter().zip(&back).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "M A v differs from v by {worst}");
    }

    #[test]
    fn is_symmetric() {
        let (w, h) = (10, 7);
        let k = Coefficients { aa: 0.3, ab: 0.1, bb: 0.2 };
        let mut pre = Circulant::new(w, h, 2.0, k, 0.05, 1e-9, 0.5);
        let u: Vec<f64> = (0..w * h).map(|i| (i as f64 * 0.37).sin()).collect();
        let v: Vec<f64> = (0..w * h).map(|i| (i as f64 * 0.71).cos()).collect();
        let (mut mu, mut mv) = (vec![0.0; w * h], vec![0.0; w * h]);
        pre.apply(&u, &mut mu);
        pre.apply(&v, &mut mv);
        let (vmu, umv): (f64, f64) =
            (v.iter().zip(&mu).map(|(a, b)| a * b).sum(), u.iter().zip(&mv).map(|(a, b)| a * b).sum());
        assert!((vmu - umv).abs() < 1e-9 * vmu.abs().max(1.0), "vᵀMu {vmu} ≠ uᵀMv {umv}");
        assert!(u.iter().zip(&mu).map(|(a, b)| a * b).sum::<f64>() > 0.0, "uᵀMu > 0");
    }
}

//! Matrix-free preconditioned conjugate gradients for the symmetric positive (semi-)definite
//! normal equations of the reconstruction stages (global SFS, velocity eq. 7). Every reduction
//! runs over fixed-size chunks summed in order, so results do not depend on the thread count.

use rayon::prelude::*;

/// Chunk length of the deterministic reductions.
const CHUNK: usize = 4096;

/// Σ of `parts` in order.
fn ordered_sum(parts: impl IntoIterator<Item = f64>) -> f64 {
    parts.into_iter().fold(0.0, |s, x| s + x)
}

/// Σ aᵢbᵢ over fixed chunks, combined in order.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let parts: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| ordered_sum(x.iter().zip(y).map(|(p, q)| p * q)))
        .collect();
    ordered_sum(parts)
}

/// One pass of the CG update: x += α·p, r −= α·Ap; returns r·r summed over fixed chunks in
/// order.
fn update(x: &mut [f64], r: &mut [f64], p: &[f64], ap: &[f64], alpha: f64) -> f64 {
    let parts: Vec<f64> = x
        .par_chunks_mut(CHUNK)
        .zip(r.par_chunks_mut(CHUNK))
        .zip(p.par_chunks(CHUNK).zip(ap.par_chunks(CHUNK)))
        .map(|((x, r), (p, ap))| {
            let mut rr = 0.0;
            for i in 0..x.len() {
                x[i] += alpha * p[i];
                r[i] -= alpha * ap[i];
                rr += r[i] * r[i];
            }
            rr
        })
        .collect();
    ordered_sum(parts)
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CgReport {
    pub iterations: u32,
    /// ‖b − A x‖ / ‖b‖ at the end (0 when b = 0).
    pub relative_residual: f64,
    pub converged: bool,
}

/// Solves A x = b from the initial guess in `x`, with the Jacobi preconditioner `diag` (A's
/// diagonal), until ‖b − A x‖ ≤ tol·‖b‖ or `max_iterations`. `apply(v, out)` sets out = A v.
pub fn solve(
    apply: impl FnMut(&[f64], &mut [f64]),
    diag: &[f64],
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iterations: u32,
) -> CgReport {
    let inv: Vec<f64> = diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 1.0 }).collect();
    let jacobi = |r: &[f64], z: &mut [f64]| {
        z.par_iter_mut().zip(r).zip(&inv).with_min_len(CHUNK).for_each(|((z, r), m)| *z = r * m);
    };
    solve_preconditioned(apply, jacobi, b, x, tol, max_iterations)
}

/// As [`solve`], with the symmetric positive definite preconditioner `precondition(r, z)`
/// (z = M r, M ≈ A⁻¹).
pub fn solve_preconditioned(
    mut apply: impl FnMut(&[f64], &mut [f64]),
    mut precondition: impl FnMut(&[f64], &mut [f64]),
    b: &[f64],
    x: &mut [f64],
    tol: f64,
    max_iterations: u32,
) -> CgReport {
    let n = b.len();
    let b_norm = dot(b, b).sqrt();
    if b_norm == 0.0 {
        x.fill(0.0);
        return CgReport { iterations: 0, relative_residual: 0.0, converged: true };
    }
    let mut ax = vec![0.0; n];
    apply(x, &mut ax);
    let mut r: Vec<f64> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let mut z = vec![0.0; n];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut ap = vec![0.0; n];
    let mut rel = dot(&r, &r).sqrt() / b_norm;
    let mut it = 0;
    // A stop signal ends the iteration early; the runner then drops the frame it was for.
    while rel > tol && it < max_iterations && !crate::stop::requested() {
        apply(&p, &mut ap);
        let pap = dot(&p, &ap);
        if pap <= 0.0 || !pap.is_finite() {
            break; // the search direction lies in the null space: nothing left to reduce
        }
        let rr = update(x, &mut r, &p, &ap, rz / pap);
        precondition(&r, &mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        p.par_iter_mut().zip(&z).with_min_len(CHUNK).for_each(|(p, z)| *p = z + beta * *p);
        rel = rr.sqrt() / b_norm;
        it += 1;
    }
    CgReport { iterations: it, relative_residual: rel, converged: rel <= tol }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_1d_poisson_problem() {
        // (−Δ + 0.01) x = b on 200 points.
        let n = 200;
        let apply = |v: &[f64], out: &mut [f64]| {
            for i in 0..n {
                let l = if i > 0 { v[i - 1] } else { 0.0 };
                let r = if i + 1 < n { v[i + 1] } else { 0.0 };
                out[i] = 2.01 * v[i] - l - r;
            }
        };
        let truth: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
        let mut b = vec![0.0; n];
        apply(&truth, &mut b);
        let mut x = vec![0.0; n];
        let rep = solve(apply, &vec![2.01; n], &b, &mut x, 1e-10, 1000);
        assert!(rep.converged, "{rep:?}");
        assert!(x.iter().zip(&truth).all(|(a, b)| (a - b).abs() < 1e-7));
    }
}

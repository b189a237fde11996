//! Height field from shading (paper §4.1, eq. 1).
//!
//! `tsai-shah`: Tsai & Shah's linear SFS (Image and Vision Computing 12(8), 1994). With p, q the
//! backward differences of the depth Z (0 on the first row and column), R(p, q) of eq. 1 clamped
//! at 0 and f = E − R, each Jacobi sweep (reading only the previous iterate) applies per pixel
//!
//!   K = S·df / (W_n + S·df²),  S ← (1 − K·df)·S,  Z ← Z − K·f,   df = ∂f/∂Z(i, j),
//!
//! from Z⁰ = z0, S⁰ = s0. A pixel whose R is clamped (df = 0) is left as it is.
//!
//! `global`: the height field minimising Σ (E − R(p, q))² + λ|∇z|² over the whole frame, with
//! central differences for p, q and forward differences for ∇z: a linearised solve about the
//! flat surface, then Gauss–Newton steps on the full eq. 1, each step by conjugate gradients
//! preconditioned by the operator's circulant approximation ([`super::circulant`]), coarse to
//! fine over a pyramid of 2× coarser grids.
//!
//! Both end with h = z − z_b (z_b the lowest depth) and, with `remove_drift`, the subtraction of
//! the frame mean that removes global luminance drift. Output: `/recon/height_raw` (Grid `h`),
//! and `/recon/height_raw/stats` (photometric error mean |R(p, q) − E| by backward differences).

use rayon::prelude::*;

use super::cg;
use super::circulant::{Circulant, Coefficients};
use super::stencil::{Grid2, coarsen, pyramid_sizes, refine};
use crate::shading::{LightGradient, reflectance};

/// Which height field eq. 1 is solved for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The paper's linear Tsai–Shah iteration.
    TsaiShah,
    /// A global least-squares height field (the linearised eq. 1 with a |∇z|² smoothness term).
    Global,
}

/// The parameters of one SFS solve (scene `[sfs]`, converted by `stages::recon::sfs_params`).
#[derive(Clone, Debug, PartialEq)]
pub struct SfsParams {
    pub method: Method,
    pub light: LightGradient,
    pub iterations: u32,
    pub s0: f64,
    pub wn: f64,
    pub z0: f64,
    pub remove_drift: bool,
    pub lambda: f64,
    pub gauss_newton: u32,
    /// Relative residual at which each conjugate-gradient solve of the global method stops.
    pub tolerance: f64,
}

/// Backward differences (p, q) of `z` at pixel (r, c); 0 on the first column / row.
fn backward(z: &[f64], w: usize, r: usize, c: usize) -> (f64, f64) {
    let i = r * w + c;
    let p = if c > 0 { z[i] - z[i - 1] } else { 0.0 };
    let q = if r > 0 { z[i] - z[i - w] } else { 0.0 };
    (p, q)
}

/// One Tsai–Shah update of a pixel: the new (Z, S).
fn tsai_shah_pixel(z: f64, s: f64, e: f64, p: f64, q: f64, light: LightGradient, wn: f64) -> (f64, f64) {
    let (ps, qs) = (light.ps, light.qs);
    let pq = 1.0 + p * p + q * q;
    let (sqrt_pq, norm_s) = (pq.sqrt(), light.norm());
    let num = 1.0 + p * ps + q * qs;
    let r = num / (sqrt_pq * norm_s);
    if r <= 0.0 {
        return (z, s); // self-shadowed: R is clamped, ∂R/∂Z = 0
    }
    let f = e - r;
    let df = -((ps + qs) / (sqrt_pq * norm_s) - (p + q) * num / (pq * sqrt_pq * norm_s));
    let denom = wn + s * df * df;
    if denom == 0.0 || !denom.is_finite() {
        return (z, s);
    }
    let k = s * df / denom;
    let z_next = z - k * f;
    if !z_next.is_finite() {
        return (z, s);
    }
    (z_next, (1.0 - k * df) * s)
}

/// Tsai–Shah depth of the grey image `e` (values in [0, 1], row-major `w`×`h`); masked pixels
/// are to be given a neutral grey by the caller ([`height_field`]).
pub fn tsai_shah(e: &[f32], w: usize, h: usize, p: &SfsParams) -> Vec<f64> {
    let mut z = vec![p.z0; w * h];
    let mut s = vec![p.s0; w * h];
    let mut z_next = z.clone();
    for _ in 0..p.iterations {
        z_next.par_chunks_mut(w).zip(s.par_chunks_mut(w)).enumerate().for_each(|(r, (zrow, srow))| {
            for c in 0..w {
                let (pp, qq) = backward(&z, w, r, c);
                let i = r * w + c;
                (zrow[c], srow[c]) = tsai_shah_pixel(z[i], srow[c], f64::from(e[i]), pp, qq, p.light, p.wn);
            }
        });
        std::mem::swap(&mut z, &mut z_next);
    }
    z
}

/// CG iteration cap of each Gauss–Newton step.
const GLOBAL_MAX_ITERATIONS: u32 = 300;

/// One grid of the global method's pyramid: its grey values and their data weights.
struct Level {
    grid: Grid2,
    e: Vec<f64>,
    weight: Vec<f64>,
}

impl Level {
    /// The next coarser level: weights by block means, grey values by weighted block means.
    fn coarsen(&self) -> Self {
        let we: Vec<f64> = self.e.iter().zip(&self.weight).map(|(e, w)| e * w).collect();
        let (cwe, grid) = coarsen(&we, self.grid);
        let (weight, _) = coarsen(&self.weight, self.grid);
        let (plain, _) = coarsen(&self.e, self.grid);
        let e = cwe.iter().zip(&weight).zip(&plain).map(|((s, w), p)| if *w > 0.0 { s / w } else { *p }).collect();
        Self { grid, e, weight }
    }
}

/// The global least-squares height field (see the module doc), each pixel's data term
/// weighted by `weight` (0 leaves a pixel to the smoothness, [`super::unexplained`]).
/// Solved coarse to fine: on a pyramid of 2× coarser grids (block means of E), each grid's
/// height field, interpolated, starts the next finer grid's Gauss–Newton steps.
pub fn global(e: &[f32], weight: &[f64], w: usize, h: usize, p: &SfsParams) -> Vec<f64> {
    let grid = Grid2::new(w, h);
    let mut levels = vec![Level { grid, e: e.iter().map(|&v| f64::from(v)).collect(), weight: weight.to_vec() }];
    for _ in 1..pyramid_sizes(grid) {
        let next = levels.last().expect("one level").coarsen();
        levels.push(next);
    }
    let mut z = vec![0.0; levels.last().expect("one level").grid.len()];
    for li in (0..levels.len()).rev() {
        let level = &levels[li];
        gauss_newton(&level.e, &level.weight, level.grid, p, &mut z);
        if li > 0 {
            z = refine(&z, level.grid, levels[li - 1].grid);
        }
    }
    z
}

/// A linearised solve and `p.gauss_newton` refinements of the global objective from `z`.
fn gauss_newton(e: &[f64], weight: &[f64], g: Grid2, p: &SfsParams, z: &mut [f64]) {
    let n = g.len();
    let light = p.light;
    let (mut pz, mut qz) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..=p.gauss_newton {
        g.dx(z, &mut pz);
        g.dy(z, &mut qz);
        // Residual and Jacobian of R at the current gradients.
        let (mut res, mut a, mut b) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (pp, qq) = (pz[i], qz[i]);
            let eps = 1e-6;
            let r0 = reflectance(pp, qq, light);
            let sw = weight[i].sqrt();
            res[i] = sw * (e[i] - r0);
            a[i] = sw * (reflectance(pp + eps, qq, light) - reflectance(pp - eps, qq, light)) / (2.0 * eps);
            b[i] = sw * (reflectance(pp, qq + eps, light) - reflectance(pp, qq - eps, light)) / (2.0 * eps);
        }
        // (LᵀL + λ GᵀG + ε) δ = Lᵀ res − λ GᵀG z, with L δ = a·Dx δ + b·Dy δ.
        let ridge = 1e-9;
        // Two row-parallel passes: (l·a, l·b) with l = a·Dx v + b·Dy v, then the transposes.
        let (w, rows_per_task) = (g.width, g.rows_per_task());
        let (mut la, mut lb) = (vec![0.0; n], vec![0.0; n]);
        let apply = |v: &[f64], out: &mut [f64]| {
            la.par_chunks_mut(w).zip(lb.par_chunks_mut(w)).enumerate().with_min_len(rows_per_task).for_each_init(
                || (vec![0.0; w], vec![0.0; w]),
                |(dxv, dyv), (r, (la, lb))| {
                    g.dx_row(v, r, dxv);
                    g.dy_row(v, r, dyv);
                    for c in 0..w {
                        let i = r * w + c;
                        let l = a[i] * dxv[c] + b[i] * dyv[c];
                        la[c] = l * a[i];
                        lb[c] = l * b[i];
                    }
                },
            );
            out.par_chunks_mut(w).enumerate().with_min_len(rows_per_task).for_each_init(
                || (vec![0.0; w], vec![0.0; w], vec![0.0; w]),
                |(t1, t2, lap), (r, out)| {
                    g.dxt_row(&la, r, t1);
                    g.dyt_row(&lb, r, t2);
                    g.laplacian_row(v, r, lap);
                    for c in 0..w {
                        out[c] = t1[c] + t2[c] + p.lambda * lap[c] + ridge * v[r * w + c];
                    }
                },
            );
        };
        let (mut rhs, mut r1, mut r2, mut rl) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let ra: Vec<f64> = res.iter().zip(&a).map(|(r, a)| r * a).collect();
        let rb: Vec<f64> = res.iter().zip(&b).map(|(r, b)| r * b).collect();
        g.dxt(&ra, &mut r1);
        g.dyt(&rb, &mut r2);
        g.neumann_laplacian(z, &mut rl);
        for i in 0..n {
            rhs[i] = r1[i] + r2[i] - p.lambda * rl[i];
        }
        let diag: Vec<f64> = (0..n)
            .map(|i| {
                let (dxx, dyy) = g.diff_diagonals(i);
                a[i] * a[i] * dxx + b[i] * b[i] * dyy + p.lambda * g.degree(i) + ridge
            })
            .collect();
        let mean_diagonal = diag.iter().sum::<f64>() / n.max(1) as f64;
        let mut circulant =
            Circulant::new(g.width, g.height, g.spacing, Coefficients::mean(&a, &b), p.lambda, ridge, mean_diagonal);
        let mut delta = vec![0.0; n];
        cg::solve_preconditioned(
            apply,
            |r, z| circulant.apply(r, z),
            &rhs,
            &mut delta,
            p.tolerance,
            GLOBAL_MAX_ITERATIONS,
        );
        for (z, d) in z.iter_mut().zip(&delta) {
            *z += d;
        }
    }
}

/// The global method's objective at `z`: Σ wᵢ (Eᵢ − R(p, q))² with central differences, plus
/// λ Σ |∇z|² with forward differences, per pixel.
pub fn objective(e: &[f32], weight: &[f64], z: &[f64], w: usize, h: usize, p: &SfsParams) -> f64 {
    let g = Grid2::new(w, h);
    let (mut pz, mut qz, mut lap) = (vec![0.0; z.len()], vec![0.0; z.len()], vec![0.0; z.len()]);
    g.dx(z, &mut pz);
    g.dy(z, &mut qz);
    g.neumann_laplacian(z, &mut lap);
    let data: f64 =
        (0..z.len()).map(|i| weight[i] * (f64::from(e[i]) - reflectance(pz[i], qz[i], p.light)).powi(2)).sum();
    // zᵀ GᵀG z = Σ over the forward differences of their squares.
    let smooth: f64 = z.iter().zip(&lap).map(|(a, b)| a * b).sum();
    (data + p.lambda * smooth) / z.len().max(1) as f64
}

/// Mean |R(p, q) − E| with backward differences of `z`.
pub fn photometric_error(z: &[f64], e: &[f32], w: usize, h: usize, light: LightGradient) -> f64 {
    if z.is_empty() {
        return 0.0;
    }
    let sum: f64 = (0..h)
        .into_par_iter()
        .map(|r| {
            (0..w)
                .map(|c| {
                    let (p, q) = backward(z, w, r, c);
                    (reflectance(p, q, light) - f64::from(e[r * w + c])).abs()
                })
                .sum::<f64>()
        })
        .collect::<Vec<f64>>()
        .iter()
        .sum();
    sum / z.len() as f64
}

/// The height field h of grey image `e`: depth by the chosen method, z − z_b, and the drift
/// removal, with the pixels of `mask` (if any) left out of the solve
/// ([`super::unexplained`]). Returns h and the photometric error of the depth.
pub fn height_field(e: &[f32], mask: Option<&[bool]>, w: usize, h: usize, p: &SfsParams) -> (Vec<f32>, f64) {
    assert!(
        mask.is_none_or(|m| m.len() == e.len()),
        "a mask of {} pixels for a frame of {}",
        mask.map_or(0, <[bool]>::len),
        e.len()
    );
    let weight: Vec<f64> = match mask {
        Some(m) => super::unexplained::weights(m),
        None => vec![1.0; e.len()],
    };
    let z = match p.method {
        Method::TsaiShah => match mask {
            Some(m) if m.iter().any(|&x| x) => {
                let mut kept: Vec<f32> = e.iter().zip(m).filter(|(_, m)| !**m).map(|(v, _)| *v).collect();
                let neutral = super::unexplained::median(&mut kept);
                let filled: Vec<f32> = e.iter().zip(m).map(|(&v, &m)| if m { neutral } else { v }).collect();
                tsai_shah(&filled, w, h, p)
            }
            _ => tsai_shah(e, w, h, p),
        },
        Method::Global => global(e, &weight, w, h, p),
    };
    let err = photometric_error(&z, e, w, h, p.light);
    let offset = if p.remove_drift {
        z.iter().sum::<f64>() / z.len().max(1) as f64
    } else {
        z.iter().copied().fold(f64::INFINITY, f64::min)
    };
    (z.iter().map(|&v| (v - offset) as f32).collect(), err)
}

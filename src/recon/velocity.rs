//! Velocity field from two height fields (paper §4.3, eq. 4–7).
//!
//! With D the water depth above the river bed (the bed lies `volume.bed_depth` below the
//! first frame's lowest surface point, fixed for the clip; D is taken at the midpoint of frames k and k+1) and the
//! held-fixed h_t = (h^{k+1} − h^k)·fps, the discrete residual of eq. 4 is
//! r = h_t + D_x u + D_y v + D (u_x + v_y) (central differences, one-sided on the border), and
//! (u, v) minimises Σ r² + α²(|∇u|² + |∇v|²) (eq. 7): the symmetric positive definite system
//! (AᵀA + α² GᵀG + γ² I) w = −Aᵀ h_t (γ = `velocity.magnitude_weight`, 0 in the paper), solved matrix-free by Jacobi-preconditioned conjugate gradients
//! to a relative residual, each frame from rest: the flow of frame k then depends on frames
//! k − 1 to k + 1 only, and the reconstruction shards by frame (src/pipeline/shard.rs). (The
//! previous frame's flow as the coarsest grid's start saved 18 % of the CG iterations on
//! 352×288 eq. 1 waves, 44 against 53 a frame over 12 frames, and 1 % on the filmed-water clip,
//! 44.3 against 44.8: at most 1.5 % of the reconstruction's time; measured 2026-12-21.) The
//! residual is weighed in
//! units of divergence, r/D̄ with D̄ the mean depth, so that α = 1 balances smoothness against
//! divergence in any unit of depth (pixels here; with r itself a depth of 60 px would make
//! α = 1 a 3600× weaker prior and the system that much worse conditioned); γ likewise.
//!
//! A travelling wave satisfies eq. 4 both with the water's depth-averaged flow and with the
//! uniform flow that moves its pattern at the phase speed; the smoothness term costs nothing
//! for the latter, so eq. 7 alone returns the phase velocity (measured on the synthetic waves:
//! about 160 px/s against the water's 8.7 px/s). γ > 0 prefers the smaller flow. The vertical velocity is the
//! kinematic surface condition w = h_t + u·h_x + v·h_y. The flow solved from frames k and k + 1
//! is the flow at k + ½: the velocity stage gives frame k the mean of the flows at k − ½ and
//! k + ½, and their difference over a frame as its acceleration (one-sided at the ends; along
//! x, 0.924–0.930 correlation with the waves' flow at the frame against 0.900–0.914 for the
//! flow of k + ½, tests/suite/recon_stages.rs). Velocities are in image axes
//! (u along columns, v along rows) in px/s. Output: `/recon/velocity` (Grid u, v, w, ax, ay, az)
//! and `/recon/velocity/stats` (CG iterations and relative residual, RMS of eq. 4).

use rayon::prelude::*;

use super::cg::{self, CgReport};
use super::stencil::{Grid2, coarsen, pyramid_sizes, refine};

/// A solved frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Flow {
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub w: Vec<f64>,
    pub report: CgReport,
    /// RMS of the eq. 4 residual [px/s].
    pub residual_rms: f64,
}

/// The operator A of eq. 4 at depth D: (u, v) ↦ D_x u + D_y v + D (u_x + v_y).
struct Continuity<'a> {
    g: Grid2,
    depth: &'a [f64],
    depth_x: Vec<f64>,
    depth_y: Vec<f64>,
}

impl<'a> Continuity<'a> {
    fn new(g: Grid2, depth: &'a [f64]) -> Self {
        let (mut depth_x, mut depth_y) = (vec![0.0; g.len()], vec![0.0; g.len()]);
        g.dx(depth, &mut depth_x);
        g.dy(depth, &mut depth_y);
        Self { g, depth, depth_x, depth_y }
    }

    /// Row `row` of A (u, v); `ux` and `vy` are scratch rows.
    fn apply_row(&self, u: &[f64], v: &[f64], row: usize, ux: &mut [f64], vy: &mut [f64], out: &mut [f64]) {
        self.g.dx_row(u, row, ux);
        self.g.dy_row(v, row, vy);
        let w = self.g.width;
        for c in 0..w {
            let i = row * w + c;
            out[c] = self.depth_x[i] * u[i] + self.depth_y[i] * v[i] + self.depth[i] * (ux[c] + vy[c]);
        }
    }

    /// out = A (u, v).
    fn apply(&self, u: &[f64], v: &[f64], out: &mut [f64]) {
        let w = self.g.width;
        out.par_chunks_mut(w).enumerate().with_min_len(self.g.rows_per_task()).for_each_init(
            || (vec![0.0; w], vec![0.0; w]),
            |(ux, vy), (row, out)| self.apply_row(u, v, row, ux, vy, out),
        );
    }

    /// out = (AᵀA + α²GᵀG + γ²I) x for x = (u, v), in two row-parallel passes: r = A x with
    /// D·r, then the transposes. `r` and `dr` are scratch of one grid each.
    fn normal_apply(&self, x: &[f64], out: &mut [f64], alpha2: f64, gamma2: f64, r: &mut [f64], dr: &mut [f64]) {
        let (g, n) = (self.g, self.g.len());
        let (w, rows_per_task) = (g.width, g.rows_per_task());
        let (u, v) = x.split_at(n);
        r.par_chunks_mut(w).zip(dr.par_chunks_mut(w)).enumerate().with_min_len(rows_per_task).for_each_init(
            || (vec![0.0; w], vec![0.0; w]),
            |(ux, vy), (row, (r, dr))| {
                self.apply_row(u, v, row, ux, vy, r);
                for c in 0..w {
                    dr[c] = self.depth[row * w + c] * r[c];
                }
            },
        );
        let (r, dr) = (&*r, &*dr);
        let (out_u, out_v) = out.split_at_mut(n);
        out_u.par_chunks_mut(w).zip(out_v.par_chunks_mut(w)).enumerate().with_min_len(rows_per_task).for_each_init(
            || (vec![0.0; w], vec![0.0; w], vec![0.0; w]),
            |(t, lap_u, lap_v), (row, (ou, ov))| {
                g.laplacian_row(u, row, lap_u);
                g.laplacian_row(v, row, lap_v);
                g.dxt_row(dr, row, ou);
                g.dyt_row(dr, row, t);
                for c in 0..w {
                    let i = row * w + c;
                    ou[c] = (ou[c] + self.depth_x[i] * r[i]) + (alpha2 * lap_u[c] + gamma2 * u[i]);
                    ov[c] = (t[c] + self.depth_y[i] * r[i]) + (alpha2 * lap_v[c] + gamma2 * v[i]);
                }
            },
        );
    }

    /// (out_u, out_v) = Aᵀ r.
    fn apply_t(&self, r: &[f64], out_u: &mut [f64], out_v: &mut [f64], scratch: &mut [f64]) {
        for i in 0..r.len() {
            scratch[i] = self.depth[i] * r[i];
        }
        self.g.dxt(scratch, out_u);
        self.g.dyt(scratch, out_v);
        for i in 0..r.len() {
            out_u[i] += self.depth_x[i] * r[i];
            out_v[i] += self.depth_y[i] * r[i];
        }
    }
}

/// How the linear system is solved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings {
    pub alpha: f64,
    /// Weight γ of a γ²|w|² term (0 in the paper's eq. 7).
    pub magnitude: f64,
    /// Relative residual at which CG stops on the image grid.
    pub tolerance: f64,
    /// CG iteration cap per grid level.
    pub max_iterations: u32,
    /// Number of the finest pyramid levels left unsolved: the flow is solved on a grid
    /// 2^`coarsening` times coarser than the image and interpolated up (0 = the image grid).
    pub coarsening: u32,
}

/// Conjugate gradients on one grid level from the guess `x` (u then v).
fn solve_level(
    depth: &[f64],
    ht: &[f64],
    g: Grid2,
    s: &SolverSettings,
    x: &mut [f64],
    max_iterations: u32,
) -> CgReport {
    let n = g.len();
    let a = Continuity::new(g, depth);
    let (alpha2, gamma2) = (s.alpha * s.alpha, s.magnitude * s.magnitude);
    let (mut r, mut dr) = (vec![0.0; n], vec![0.0; n]);
    let apply = |x: &[f64], out: &mut [f64]| a.normal_apply(x, out, alpha2, gamma2, &mut r, &mut dr);
    let mut b = vec![0.0; 2 * n];
    {
        let (bu, bv) = b.split_at_mut(n);
        let mut t = vec![0.0; n];
        a.apply_t(ht, bu, bv, &mut t);
        b.iter_mut().for_each(|x| *x = -*x);
    }
    let diag: Vec<f64> = (0..2 * n)
        .map(|j| {
            let i = j % n;
            let (dxx, dyy) = g.diff_diagonals(i);
            let d2 = depth[i] * depth[i];
            let own = if j < n { a.depth_x[i].powi(2) + d2 * dxx } else { a.depth_y[i].powi(2) + d2 * dyy };
            own + alpha2 * g.degree(i) + gamma2
        })
        .collect();
    cg::solve(apply, &diag, &b, x, s.tolerance, max_iterations)
}

/// Solves eq. 7 for depth `depth` and h_t `ht` (both row-major on `g`). Eq. 4 barely sees
/// divergence-free flow (only through D_x u + D_y v), which leaves CG on the image grid with
/// very slow modes; so the problem is first solved on a pyramid of 2× coarser grids (block
/// means of D and h_t), each solution interpolated as the next finer grid's starting point
/// (a cascadic multigrid), the coarsest from rest. With `coarsening` = c the c finest levels are not solved (speed for resolution: the
/// reported residual is then the last solved level's).
pub fn solve(depth: &[f64], ht: &[f64], g: Grid2, s: &SolverSettings) -> Flow {
    let n = g.len();
    // Eq. 4 is weighed in units of the divergence it implies (divided by the mean depth D̄),
    // so α compares smoothness with divergence whatever the depth's unit: α_eff = α·D̄.
    let mean_depth = depth.iter().sum::<f64>() / n.max(1) as f64;
    let scale = mean_depth.abs().max(1e-12);
    let s = &SolverSettings { alpha: s.alpha * scale, magnitude: s.magnitude * scale, ..*s };
    let mut levels = vec![(g, depth.to_vec(), ht.to_vec())];
    for _ in 1..pyramid_sizes(g) {
        let (lg, d, h) = levels.last().expect("one level");
        let (dc, cg) = coarsen(d, *lg);
        let (hc, _) = coarsen(h, *lg);
        levels.push((cg, dc, hc));
    }
    let (coarsest, _, _) = levels.last().expect("one level");
    let mut x = vec![0.0; 2 * coarsest.len()];
    let mut report = CgReport { iterations: 0, relative_residual: 0.0, converged: true };
    let finest_solved = (s.coarsening as usize).min(levels.len() - 1);
    for li in (0..levels.len()).rev() {
        let (lg, d, h) = &levels[li];
        // The small coarse grids are solved hard; the finer ones up to the cap; the
        // `coarsening` finest ones only receive the interpolated solution.
        let cap = if li == levels.len() - 1 && li > 0 { 20 * s.max_iterations } else { s.max_iterations };
        if li >= finest_solved {
            report = solve_level(d, h, *lg, s, &mut x, cap);
        }
        if li > 0 {
            let fine = levels[li - 1].0;
            let (u, v) = x.split_at(lg.len());
            x = [refine(u, *lg, fine), refine(v, *lg, fine)].concat();
        }
    }
    let a = Continuity::new(g, depth);
    let v = x.split_off(n);
    let u = x;
    let mut r = vec![0.0; n];
    a.apply(&u, &v, &mut r);
    let residual_rms = (r.iter().zip(ht).map(|(r, h)| (r + h).powi(2)).sum::<f64>() / n.max(1) as f64).sqrt();
    // Kinematic surface condition, with the gradient of the surface (= of the depth).
    let w: Vec<f64> = (0..n).into_par_iter().map(|i| ht[i] + u[i] * a.depth_x[i] + v[i] * a.depth_y[i]).collect();
    Flow { u, v, w, report, residual_rms }
}

/// Level of the river bed under height field `h`: `bed_depth` below its lowest point. The
/// stages place it under the first frame and keep it for the clip: a river bed does not move,
/// and the corrected simulation (Algorithm 1) needs every frame's volume on the same floor.
pub fn bed_level(h: &[f32], bed_depth: f64) -> f64 {
    f64::from(h.iter().copied().fold(f32::INFINITY, f32::min)) - bed_depth
}

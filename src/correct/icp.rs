//! Point-to-plane ICP (paper §5.3, eq. 19): the rigid transform M minimising
//! Σᵢ ((M·sᵢ − dᵢ)·nᵢ)² that aligns the next frame's video particles s to the SPH particles d,
//! with nᵢ the target's unit normal at dᵢ.
//!
//! Normals are the smallest-eigenvalue eigenvectors of the covariance of each target point's k
//! nearest neighbours (found exactly on a uniform grid, kiddo where the grid cannot be sure).
//! Each iteration pairs every transformed source point with its nearest target point within
//! `max_correspondence` (a grid look-up; optionally dropping the worst `trim_fraction`),
//! linearises the rotation for small angles about the source centroid c — the residual
//! rᵢ + ((pᵢ − c) × nᵢ)·ω + nᵢ·t, p the transformed source point, ω scaled by the cloud's RMS
//! radius so that the six unknowns share one unit — and solves the 6×6 normal equations in f64,
//! summed over fixed chunks in order so the result does not depend on the thread count.
//! Directions of the normal matrix with an eigenvalue below 1e-9 of the largest (a flat layer
//! leaves rotation about its normal and in-plane translation free) are left unchanged instead
//! of solved, and the others are damped by 1e-3 of the largest eigenvalue (Levenberg–Marquardt:
//! the fixed point is unchanged, but noise cannot walk the transform along a weakly constrained
//! direction); the condition number λ_max/λ_min is reported.

use std::num::NonZeroUsize;

use nalgebra::{Isometry3, Matrix3, Matrix6, SymmetricEigen, Translation3, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;

use crate::sim::columns::ColumnBins;
use crate::sim::grid::{NeighbourGrid, bounds};

/// Chunk length of the deterministic reductions.
const CHUNK: usize = 4096;
/// Eigenvalues of the normal matrix below this fraction of the largest are not solved for.
const DEGENERATE: f64 = 1e-9;
/// Levenberg–Marquardt damping of the normal equations, relative to their largest eigenvalue.
const DAMPING: f64 = 1e-3;

/// ICP settings (scene `[correct]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcpParams {
    pub max_iterations: u32,
    /// Stop when the update's rotation \[rad\] and translation \[px\] are both below this.
    pub tolerance: f64,
    pub max_correspondence: f64,
    pub trim_fraction: f64,
}

/// How an alignment went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcpReport {
    pub iterations: u32,
    /// RMS point-to-plane distance of the correspondences before and after \[px\].
    pub rms_before: f64,
    pub rms_after: f64,
    pub correspondences: usize,
    /// λ_max/λ_min of the last normal matrix (infinite when a direction is unconstrained).
    pub condition_number: f64,
    pub converged: bool,
}

/// The normal of a neighbourhood: the smallest-eigenvalue eigenvector of its covariance,
/// oriented so that its largest component is positive.
fn pca_normal(points: &[[f32; 3]], neighbours: impl Iterator<Item = usize> + Clone) -> [f32; 3] {
    let count = neighbours.clone().count() as f64;
    let mean = neighbours.clone().map(|i| Vector3::from(points[i].map(f64::from))).sum::<Vector3<f64>>() / count;
    let cov = neighbours.fold(Matrix3::zeros(), |c, i| {
        let d = Vector3::from(points[i].map(f64::from)) - mean;
        c + d * d.transpose()
    });
    let eig = SymmetricEigen::new(cov);
    let (i, _) =
        eig.eigenvalues.iter().enumerate().fold((0, f64::INFINITY), |a, (i, &v)| if v < a.1 { (i, v) } else { a });
    let n = eig.eigenvectors.column(i).into_owned();
    let sign = if n.iter().fold(0.0f64, |a, &v| if v.abs() > a.abs() { v } else { a }) < 0.0 { -1.0 } else { 1.0 };
    (n * sign).map(|v| v as f32).into()
}

/// Why normals or an alignment could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IcpError {
    #[error("normals need at least 3 points, got {0}")]
    TooFewForNormals(usize),
    #[error("ICP needs a source point and at least 3 target points (source {source_points}, target {target_points})")]
    TooFewPoints { source_points: usize, target_points: usize },
    #[error("{normals} normals for {target_points} target points")]
    NormalsMismatch { normals: usize, target_points: usize },
    #[error("max_correspondence = {0}: must be a positive number of px")]
    BadMaxCorrespondence(f64),
    #[error("no correspondences within {max_correspondence} px (iteration {iteration})")]
    NoCorrespondences { max_correspondence: f64, iteration: u32 },
}

/// Unit normals of `points` by PCA over their `k` nearest neighbours (the point included).
///
/// The neighbours come from a uniform grid of cells of edge r, with r sized from the cloud's mean
/// spacing so that about 2k points lie within it: when at least k points lie within r of a point,
/// its k nearest are among them, so the search is exact; the few points with fewer (at borders
/// of sparse clouds) ask the kiddo k-d tree.
pub fn normals(points: &[[f32; 3]], k: usize) -> Result<Vec<[f32; 3]>, IcpError> {
    if points.len() < 3 {
        return Err(IcpError::TooFewForNormals(points.len()));
    }
    let k = k.clamp(3, points.len());
    let (lo, hi) = bounds(points);
    let volume: f64 = (0..3).map(|a| f64::from(hi[a] - lo[a]).max(1e-6)).product();
    let spacing = (volume / points.len() as f64).cbrt();
    let r = (spacing * (6.0 * k as f64 / (4.0 * std::f64::consts::PI)).cbrt()) as f32;
    let mut grid = NeighbourGrid::new(r, lo, hi);
    grid.build(points);
    let r2 = r * r;
    let tree = std::sync::OnceLock::new();
    Ok(points
        .par_iter()
        .map_init(Vec::new, |near: &mut Vec<(f32, u32)>, q| {
            near.clear();
            grid.for_each_near(*q, |slot| {
                let j = grid.particle(slot);
                let d2: f32 = (0..3).map(|a| (points[j][a] - q[a]).powi(2)).sum();
                if d2 <= r2 {
                    near.push((d2, j as u32));
                }
            });
            if near.len() >= k {
                near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                near.truncate(k);
                near.sort_unstable_by_key(|n| n.1);
                pca_normal(points, near.iter().map(|n| n.1 as usize))
            } else {
                let tree = tree
                    .get_or_init(|| kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(points).expect("points index"));
                let want = NonZeroUsize::new(k).expect("k >= 3");
                let mut nn: Vec<u32> = tree
                    .query(q)
                    .nearest_n::<kiddo::SquaredEuclidean<f32>>(want)
                    .execute()
                    .iter()
                    .map(|n| n.item)
                    .collect();
                nn.sort_unstable();
                pca_normal(points, nn.iter().map(|&i| i as usize))
            }
        })
        .collect())
}

/// Indices of the surface of a particle volume: the highest point over each `cell`×`cell`
/// column of the horizontal plane, in index order. A volume's interior is a lattice whose
/// neighbourhoods are isotropic, so its PCA normals are arbitrary and its point-to-plane terms
/// noise; the surface is where eq. 19's planes are, and it is a twentieth of the points.
pub fn surface(points: &[[f32; 3]], cell: f32) -> Vec<usize> {
    let columns = ColumnBins::new(points, cell);
    let mut top: Vec<Option<usize>> = vec![None; columns.len()];
    for (i, p) in points.iter().enumerate() {
        let slot = &mut top[columns.index(*p)];
        if slot.is_none_or(|j| p[2] > points[j][2]) {
            *slot = Some(i);
        }
    }
    let mut out: Vec<usize> = top.into_iter().flatten().collect();
    out.sort_unstable();
    out
}

/// One correspondence: transformed source point, target point, target normal.
struct Pair {
    p: Vector3<f64>,
    d: Vector3<f64>,
    n: Vector3<f64>,
}

impl Pair {
    fn residual(&self) -> f64 {
        (self.p - self.d).dot(&self.n)
    }
}

/// Centroid of the pairs' transformed source points and their RMS distance from it (≥ 1 px).
fn centroid_and_radius(pairs: &[Pair]) -> (Vector3<f64>, f64) {
    let n = pairs.len().max(1) as f64;
    let c = pairs.iter().map(|p| p.p).sum::<Vector3<f64>>() / n;
    let r2 = pairs.iter().map(|p| (p.p - c).norm_squared()).sum::<f64>() / n;
    (c, r2.sqrt().max(1.0))
}

/// Aligns `source` to `target` (with the target's `normals`): the transform M with M·s ≈ d.
pub fn align(
    source: &[[f32; 3]],
    target: &[[f32; 3]],
    normals: &[[f32; 3]],
    params: &IcpParams,
) -> Result<(Isometry3<f64>, IcpReport), IcpError> {
    if source.is_empty() || target.len() < 3 {
        return Err(IcpError::TooFewPoints { source_points: source.len(), target_points: target.len() });
    }
    if normals.len() != target.len() {
        return Err(IcpError::NormalsMismatch { normals: normals.len(), target_points: target.len() });
    }
    if !(params.max_correspondence.is_finite() && params.max_correspondence > 0.0) {
        return Err(IcpError::BadMaxCorrespondence(params.max_correspondence));
    }
    // Correspondences by grid look-up: cells of edge max_correspondence, so the 27 cells around a
    // point hold every target point within reach; the nearest wins, ties to the lower index.
    let (lo, hi) = bounds(target);
    let mut grid = NeighbourGrid::new(params.max_correspondence as f32, lo, hi);
    grid.build(target);
    let max_d2 = (params.max_correspondence * params.max_correspondence) as f32;
    let mut m = Isometry3::identity();
    let mut report = IcpReport {
        iterations: 0,
        rms_before: f64::NAN,
        rms_after: f64::NAN,
        correspondences: 0,
        condition_number: f64::INFINITY,
        converged: false,
    };
    let pairs_for = |m: &Isometry3<f64>| -> Vec<Pair> {
        let mut pairs: Vec<Pair> = source
            .par_iter()
            .filter_map(|s| {
                let p = m * nalgebra::Point3::from(Vector3::from(s.map(f64::from)));
                let q = [p.x as f32, p.y as f32, p.z as f32];
                let mut best: Option<(f32, usize)> = None;
                grid.for_each_near(q, |slot| {
                    let j = grid.particle(slot);
                    let d2: f32 = (0..3).map(|a| (target[j][a] - q[a]).powi(2)).sum();
                    if d2 <= max_d2 && best.is_none_or(|(bd, bj)| d2 < bd || (d2 == bd && j < bj)) {
                        best = Some((d2, j));
                    }
                });
                best.map(|(_, j)| Pair {
                    p: p.coords,
                    d: Vector3::from(target[j].map(f64::from)),
                    n: Vector3::from(normals[j].map(f64::from)),
                })
            })
            .collect();
        if params.trim_fraction > 0.0 && !pairs.is_empty() {
            let keep = ((1.0 - params.trim_fraction) * pairs.len() as f64).ceil() as usize;
            let mut order: Vec<usize> = (0..pairs.len()).collect();
            order.sort_by(|&a, &b| pairs[a].residual().abs().total_cmp(&pairs[b].residual().abs()).then(a.cmp(&b)));
            order.truncate(keep.max(1));
            order.sort_unstable();
            let mut kept = Vec::with_capacity(order.len());
            let mut slots: Vec<Option<Pair>> = pairs.into_iter().map(Some).collect();
            for i in order {
                kept.push(slots[i].take().expect("each index once"));
            }
            pairs = kept;
        }
        pairs
    };
    let rms =
        |pairs: &[Pair]| (pairs.iter().map(|p| p.residual().powi(2)).sum::<f64>() / pairs.len().max(1) as f64).sqrt();
    for it in 0..params.max_iterations {
        let pairs = pairs_for(&m);
        if pairs.is_empty() {
            return Err(IcpError::NoCorrespondences { max_correspondence: params.max_correspondence, iteration: it });
        }
        if it == 0 {
            report.rms_before = rms(&pairs);
        }
        // Rotation about the centroid c of the transformed source, with ω scaled by the cloud's
        // RMS radius L so that all six unknowns are lengths: J = [((p − c) × n)/L, n].
        let (c, scale) = centroid_and_radius(&pairs);
        // Normal equations over fixed chunks, combined in order.
        let parts: Vec<(Matrix6<f64>, Vector6<f64>)> = pairs
            .par_chunks(CHUNK)
            .map(|chunk| {
                chunk.iter().fold((Matrix6::zeros(), Vector6::zeros()), |(a, b), pr| {
                    let r = (pr.p - c).cross(&pr.n) / scale;
                    let j = Vector6::new(r.x, r.y, r.z, pr.n.x, pr.n.y, pr.n.z);
                    (a + j * j.transpose(), b - j * pr.residual())
                })
            })
            .collect();
        let (a, b) = parts.iter().fold((Matrix6::zeros(), Vector6::zeros()), |(a, b), (pa, pb)| (a + pa, b + pb));
        let eig = SymmetricEigen::new(a);
        let lmax = eig.eigenvalues.max();
        let lmin = eig.eigenvalues.min();
        report.condition_number = if lmin > 0.0 { lmax / lmin } else { f64::INFINITY };
        // Damped pseudo-inverse over the constrained directions only: the damping slows the
        // weakly constrained directions (a gentle surface's in-plane motion) without moving the
        // fixed point, so noise cannot walk the transform away along them.
        let mut delta = Vector6::zeros();
        for k in 0..6 {
            let l = eig.eigenvalues[k];
            if l > DEGENERATE * lmax && l > 0.0 {
                let v = eig.eigenvectors.column(k);
                delta += v * (v.dot(&b) / (l + DAMPING * lmax));
            }
        }
        let (w, t) = (Vector3::new(delta[0], delta[1], delta[2]) / scale, Vector3::new(delta[3], delta[4], delta[5]));
        // x ↦ R(x − c) + c + t.
        let rot = UnitQuaternion::from_scaled_axis(w);
        let step = Isometry3::from_parts(Translation3::from(c - rot * c + t), rot);
        m = step * m;
        report.iterations = it + 1;
        report.correspondences = pairs.len();
        if w.norm() < params.tolerance && t.norm() < params.tolerance {
            report.converged = true;
            break;
        }
    }
    let pairs = pairs_for(&m);
    report.rms_after = rms(&pairs);
    report.correspondences = pairs.len();
    Ok((m, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Rng;

    #[test]
    fn grid_normals_equal_brute_force_k_nearest_normals() {
        let mut rng = Rng::new(8);
        // A jittered slab (no distance ties) with a sparse corner that needs the k-d tree.
        let mut pts: Vec<[f32; 3]> = (0..800)
            .map(|_| [rng.uniform(0.0, 40.0) as f32, rng.uniform(0.0, 40.0) as f32, rng.uniform(0.0, 4.0) as f32])
            .collect();
        pts.push([120.0, 120.0, 30.0]);
        let k = 30;
        let fast = normals(&pts, k).unwrap();
        for (i, q) in pts.iter().enumerate() {
            let mut order: Vec<usize> = (0..pts.len()).collect();
            let d2 = |j: usize| (0..3).map(|a| (pts[j][a] - q[a]).powi(2)).sum::<f32>();
            order.sort_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)));
            order.truncate(k);
            order.sort_unstable();
            let slow = pca_normal(&pts, order.into_iter());
            let dot: f32 = (0..3).map(|a| fast[i][a] * slow[a]).sum();
            assert!(dot > 1.0 - 1e-5, "point {i}: {:?} vs {slow:?}", fast[i]);
        }
    }
}

//! Height-field cleaning (paper §4.2): statistical outlier removal, hole filling, box
//! smoothing and per-frame mean normalisation.
//!
//! Each pixel is the point (column, row, h). Its mean distance d̄ to its k nearest neighbours
//! (itself excluded) is found; with μ and σ the mean and standard deviation of d̄ over the
//! frame, pixels with d̄ > μ + ε_d·σ are outliers. `grid` search is exact on the pixel grid: it
//! visits the pixels around a point in order of their distance in the image plane, keeping the
//! k nearest so far in a max-heap, and stops when the next pixel's image-plane distance alone
//! reaches the k-th distance (no pixel further out can be nearer in (x, y, h)). Where that
//! takes more than [`RING_RADIUS`] pixels (a spike far above its neighbours) the candidates are
//! the pixels of a window of radius ρ, grown until the k-th distance is at most ρ + 1, the
//! smallest distance any pixel outside it can have. Away from the image's edge a shortcut comes
//! first ([`Rings`]): the whole rings of equal image-plane distance that hold at most k pixels
//! are taken whole and the rest picked from the next two rings, when the distances show that
//! this is the k nearest (on the 352×288 bench waves, clean took 6.2–8.7 ms instead of
//! 11.0–17.1, 2 cores; measured). `kdtree`
//! searches a k-d tree (kiddo) over the same points and is the reference. Removed pixels are
//! filled with the mean of the valid values in a k×k window (growing while it holds none), the
//! field is box-smoothed over k×k (in-bounds pixels only) and its mean subtracted. Output:
//! `/recon/height` (Grid `h`, `removed` = 1 for removed pixels) and `/recon/height/stats`.

use std::num::NonZeroUsize;

use rayon::prelude::*;

/// How far (in pixels) the nearest-first search visits before the growing window takes over.
pub const RING_RADIUS: i64 = 8;

/// The pixel offsets (row, column, squared distance) within [`RING_RADIUS`] of a pixel,
/// itself excluded, nearest first (ties in row-major order).
fn offsets_nearest_first() -> Vec<(i64, i64, f32)> {
    let r = RING_RADIUS;
    let mut offsets: Vec<(i64, i64, f32)> = (-r..=r)
        .flat_map(|dr| (-r..=r).map(move |dc| (dr, dc, (dr * dr + dc * dc) as f32)))
        .filter(|&(dr, dc, d2)| (dr, dc) != (0, 0) && d2 <= (r * r) as f32)
        .collect();
    offsets.sort_by(|a, b| a.2.total_cmp(&b.2).then((a.0, a.1).cmp(&(b.0, b.1))));
    offsets
}

/// The k-nearest-neighbour search of the outlier removal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Search {
    /// Exact, on the pixel grid.
    Grid,
    /// The kiddo k-d tree over (x, y, h).
    Kdtree,
}

/// Settings of the cleaning (scene `[clean]`, converted by `stages::recon::clean_params`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CleanParams {
    /// Neighbours of the mean distance.
    pub k: usize,
    /// Outliers lie beyond mean + eps_d · standard deviation.
    pub eps_d: f64,
    pub search: Search,
    /// Hole-filling window (odd).
    pub fill_window: usize,
    /// Box-smoothing window (odd; 1 = off).
    pub smooth_window: usize,
    /// Subtract the mean after smoothing.
    pub normalise_mean: bool,
}

/// Restores the max-heap order of `heap` below slot `i`.
fn sift_down(heap: &mut [f32], mut i: usize) {
    loop {
        let (l, r) = (2 * i + 1, 2 * i + 2);
        let mut top = i;
        if l < heap.len() && heap[l] > heap[top] {
            top = l;
        }
        if r < heap.len() && heap[r] > heap[top] {
            top = r;
        }
        if top == i {
            return;
        }
        heap.swap(i, top);
        i = top;
    }
}

/// Mean distance from pixel `i` to its `k` nearest neighbours by the nearest-first search, or
/// `None` when [`RING_RADIUS`] does not settle it.
fn nearest_first_mean_distance(
    h: &[f32],
    w: usize,
    hh: usize,
    i: usize,
    k: usize,
    offsets: &[(i64, i64, f32)],
    heap: &mut Vec<f32>,
) -> Option<f32> {
    let (r, c) = ((i / w) as i64, (i % w) as i64);
    let z = h[i];
    heap.clear();
    for &(dr, dc, d2_plane) in offsets {
        if heap.len() == k && d2_plane >= heap[0] {
            return Some(heap.iter().map(|d| d.sqrt()).sum::<f32>() / k as f32);
        }
        let (rr, cc) = (r + dr, c + dc);
        if rr < 0 || cc < 0 || rr >= hh as i64 || cc >= w as i64 {
            continue;
        }
        let dz = h[rr as usize * w + cc as usize] - z;
        let d2 = d2_plane + dz * dz;
        if heap.len() < k {
            heap.push(d2);
            if heap.len() == k {
                for j in (0..k / 2).rev() {
                    sift_down(heap, j);
                }
            }
        } else if d2 < heap[0] {
            heap[0] = d2;
            sift_down(heap, 0);
        }
    }
    None
}

/// Mean distance from pixel `i` to its `k` nearest neighbours by the growing-window search.
fn grid_mean_distance(h: &[f32], w: usize, hh: usize, i: usize, k: usize, buf: &mut Vec<f32>) -> f32 {
    let (r, c) = ((i / w) as i64, (i % w) as i64);
    let z = h[i];
    let mut rho = ((k as f64 + 1.0).sqrt() / 2.0).ceil() as i64;
    loop {
        buf.clear();
        let (r0, r1) = ((r - rho).max(0), (r + rho).min(hh as i64 - 1));
        let (c0, c1) = ((c - rho).max(0), (c + rho).min(w as i64 - 1));
        for rr in r0..=r1 {
            for cc in c0..=c1 {
                if rr == r && cc == c {
                    continue;
                }
                let (dx, dy) = ((cc - c) as f32, (rr - r) as f32);
                let dz = h[rr as usize * w + cc as usize] - z;
                buf.push(dx * dx + dy * dy + dz * dz);
            }
        }
        let covers_all = r0 == 0 && c0 == 0 && r1 == hh as i64 - 1 && c1 == w as i64 - 1;
        let kk = k.min(buf.len());
        if kk == 0 {
            return 0.0;
        }
        buf.select_nth_unstable_by(kk - 1, f32::total_cmp);
        let kth = buf[kk - 1];
        let bound = (rho + 1) as f32;
        if covers_all || (buf.len() >= k && kth <= bound * bound) {
            let sum: f32 = buf[..kk].iter().map(|d| d.sqrt()).sum();
            return sum / kk as f32;
        }
        rho *= 2;
    }
}

/// The shortcut of the grid search for a pixel away from the image's edge: the offsets of the
/// whole rings of equal image-plane distance that hold at most k pixels (`inner`), those of the
/// next two rings (`outer`, of which `more` = k − |inner| are wanted) and the image-plane
/// distance² of the ring after them (`bound`: every pixel further out is at least that far).
/// The k nearest are `inner` and the `more` nearest of `outer` when the `more`-th of `outer` is
/// within `bound` and no pixel of `inner` is farther than the next one of `outer` (or `bound`):
/// on a smooth field, almost always. Then the k distances are known without a heap.
struct Rings {
    inner: Vec<isize>,
    inner_d2: Vec<f32>,
    outer: Vec<isize>,
    outer_d2: Vec<f32>,
    more: usize,
    bound: f32,
    /// The largest row or column offset of `inner` and `outer`.
    margin: usize,
}

/// The most pixels of `outer` [`Rings`] takes: the `more` nearest and one to compare with.
const MAX_MORE: usize = 8;

impl Rings {
    /// For `k` neighbours on an image `w` pixels wide; `None` when the rings within
    /// [`RING_RADIUS`] do not hold k pixels, two more rings and a bound.
    fn new(k: usize, w: usize, offsets: &[(i64, i64, f32)]) -> Option<Self> {
        let ring_ends: Vec<usize> =
            (1..=offsets.len()).filter(|&e| e == offsets.len() || offsets[e].2 != offsets[e - 1].2).collect();
        // The whole rings that fit, and where the second ring after them ends.
        let whole = ring_ends.iter().take_while(|&&e| e <= k).count();
        let a = whole.checked_sub(1).map_or(0, |r| ring_ends[r]);
        let b = *ring_ends.get(whole + 1)?;
        let bound = offsets.get(b)?.2;
        let more = k - a;
        let linear =
            |o: &[(i64, i64, f32)]| o.iter().map(|&(dr, dc, _)| dr as isize * w as isize + dc as isize).collect();
        let margin = offsets[..b].iter().map(|&(dr, dc, _)| dr.unsigned_abs().max(dc.unsigned_abs())).max()? as usize;
        (more < MAX_MORE && k >= 1).then(|| Self {
            inner: linear(&offsets[..a]),
            inner_d2: offsets[..a].iter().map(|o| o.2).collect(),
            outer: linear(&offsets[a..b]),
            outer_d2: offsets[a..b].iter().map(|o| o.2).collect(),
            more,
            bound,
            margin,
        })
    }

    /// The mean distance of pixel `i` (at least `margin` from every edge) to its k nearest, or
    /// `None` when the rings do not settle it.
    fn mean_distance(&self, h: &[f32], i: usize) -> Option<f32> {
        let z = h[i];
        let at = |o: isize| h[(i as isize + o) as usize] - z;
        // The `more` + 1 nearest of the outer rings, in order (the rest at `bound` or beyond).
        let mut near = [self.bound; MAX_MORE];
        let near = &mut near[..=self.more];
        for (&o, &p2) in self.outer.iter().zip(&self.outer_d2) {
            let dz = at(o);
            let d2 = p2 + dz * dz;
            if d2 < near[self.more] {
                let mut j = self.more;
                while j > 0 && near[j - 1] > d2 {
                    near[j] = near[j - 1];
                    j -= 1;
                }
                near[j] = d2;
            }
        }
        // Four running sums and maxima (no chain of dependent additions; `if` rather than
        // `f32::max`, whose NaN handling took half of this loop's time).
        let (mut sums, mut farthest) = ([0.0f32; 4], [0.0f32; 4]);
        for (j, (&o, &p2)) in self.inner.iter().zip(&self.inner_d2).enumerate() {
            let dz = at(o);
            let d2 = p2 + dz * dz;
            let l = j % 4;
            farthest[l] = if d2 > farthest[l] { d2 } else { farthest[l] };
            sums[l] += d2.sqrt();
        }
        let inner_sum = (sums[0] + sums[1]) + (sums[2] + sums[3]);
        let farthest = farthest.into_iter().fold(0.0f32, |m, d| if d > m { d } else { m });
        let settled = self.more == 0 || near[self.more - 1] < self.bound;
        (settled && farthest <= near[self.more]).then(|| {
            let sum = near[..self.more].iter().fold(inner_sum, |s, d2| s + d2.sqrt());
            sum / (self.inner.len() + self.more) as f32
        })
    }
}

/// Mean distance of every pixel to its `k` nearest neighbours.
pub fn mean_knn_distances(h: &[f32], w: usize, hh: usize, k: usize, search: Search) -> Vec<f32> {
    match search {
        Search::Grid => {
            let offsets = offsets_nearest_first();
            let rings = Rings::new(k, w, &offsets);
            (0..h.len())
                .into_par_iter()
                .with_min_len(1024)
                .map_init(Vec::new, |buf, i| {
                    let (r, c) = (i / w, i % w);
                    rings
                        .as_ref()
                        .filter(|g| r >= g.margin && c >= g.margin && r + g.margin < hh && c + g.margin < w)
                        .and_then(|g| g.mean_distance(h, i))
                        .or_else(|| nearest_first_mean_distance(h, w, hh, i, k, &offsets, buf))
                        .unwrap_or_else(|| grid_mean_distance(h, w, hh, i, k, buf))
                })
                .collect()
        }
        Search::Kdtree => {
            let pts: Vec<[f32; 3]> = (0..h.len()).map(|i| [(i % w) as f32, (i / w) as f32, h[i]]).collect();
            let kk = k.min(pts.len().saturating_sub(1));
            let Some(want) = NonZeroUsize::new(kk + 1) else {
                return vec![0.0; h.len()];
            };
            let tree = kiddo::ImmutableKdTree::<f32, 3>::new_from_slice(&pts).expect("points build a tree");
            pts.par_iter()
                .enumerate()
                .map(|(i, q)| {
                    let nn = tree.query(q).nearest_n::<kiddo::SquaredEuclidean<f32>>(want).execute();
                    let mut d: Vec<f32> =
                        nn.iter().filter(|n| n.item as usize != i).map(|n| n.distance.sqrt()).collect();
                    d.truncate(kk);
                    d.iter().sum::<f32>() / kk as f32
                })
                .collect()
        }
    }
}

/// Outlier mask: d̄ > μ + ε_d·σ (sequential f64 sums), and the threshold.
pub fn outliers(mean_d: &[f32], eps_d: f64) -> (Vec<bool>, f64) {
    let n = mean_d.len().max(1) as f64;
    let mu = mean_d.iter().map(|&d| f64::from(d)).sum::<f64>() / n;
    let var = mean_d.iter().map(|&d| (f64::from(d) - mu).powi(2)).sum::<f64>() / n;
    let threshold = mu + eps_d * var.sqrt();
    (mean_d.iter().map(|&d| f64::from(d) > threshold).collect(), threshold)
}

/// Fills removed pixels from the valid values of a `window`×`window` neighbourhood, growing it
/// by 2 while it holds no valid value; 0 when no pixel is valid.
pub fn fill_holes(h: &[f32], removed: &[bool], w: usize, hh: usize, window: usize) -> Vec<f32> {
    let any_valid = removed.iter().any(|r| !r);
    (0..h.len())
        .into_par_iter()
        .map(|i| {
            if !removed[i] {
                return h[i];
            }
            if !any_valid {
                return 0.0;
            }
            let (r, c) = ((i / w) as i64, (i % w) as i64);
            let mut half = (window / 2).max(1) as i64;
            loop {
                let (mut sum, mut count) = (0.0f64, 0u32);
                for rr in (r - half).max(0)..=(r + half).min(hh as i64 - 1) {
                    for cc in (c - half).max(0)..=(c + half).min(w as i64 - 1) {
                        let j = rr as usize * w + cc as usize;
                        if !removed[j] {
                            sum += f64::from(h[j]);
                            count += 1;
                        }
                    }
                }
                if count > 0 {
                    return (sum / f64::from(count)) as f32;
                }
                half += 1;
            }
        })
        .collect()
}

/// Mean over the in-bounds part of a `window`×`window` box, by separable running sums.
pub fn box_smooth(h: &[f32], w: usize, hh: usize, window: usize) -> Vec<f32> {
    let half = window / 2;
    if half == 0 {
        return h.to_vec();
    }
    let mean_1d = |line: &[f64], out: &mut [f64]| {
        let mut prefix = vec![0.0; line.len() + 1];
        for (i, v) in line.iter().enumerate() {
            prefix[i + 1] = prefix[i] + v;
        }
        for (i, o) in out.iter_mut().enumerate() {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(line.len()));
            *o = (prefix[b] - prefix[a]) / (b - a) as f64;
        }
    };
    let mut rows = vec![0.0f64; h.len()];
    rows.par_chunks_mut(w).enumerate().for_each(|(r, out)| {
        let line: Vec<f64> = h[r * w..(r + 1) * w].iter().map(|&v| f64::from(v)).collect();
        mean_1d(&line, out);
    });
    let mut cols = vec![0.0f32; h.len()];
    let columns: Vec<Vec<f64>> = (0..w)
        .into_par_iter()
        .map(|c| {
            let line: Vec<f64> = (0..hh).map(|r| rows[r * w + c]).collect();
            let mut out = vec![0.0; hh];
            mean_1d(&line, &mut out);
            out
        })
        .collect();
    for (c, col) in columns.iter().enumerate() {
        for (r, v) in col.iter().enumerate() {
            cols[r * w + c] = *v as f32;
        }
    }
    cols
}

/// The cleaned field: (h, removed mask, outlier threshold).
pub fn clean(h: &[f32], w: usize, hh: usize, p: &CleanParams) -> (Vec<f32>, Vec<bool>, f64) {
    let d = mean_knn_distances(h, w, hh, p.k, p.search);
    let (removed, threshold) = outliers(&d, p.eps_d);
    let filled = fill_holes(h, &removed, w, hh, p.fill_window);
    let mut smooth = box_smooth(&filled, w, hh, p.smooth_window);
    if p.normalise_mean && !smooth.is_empty() {
        let mean = smooth.iter().map(|&v| f64::from(v)).sum::<f64>() / smooth.len() as f64;
        smooth.iter_mut().for_each(|v| *v = (f64::from(*v) - mean) as f32);
    }
    (smooth, removed, threshold)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The twin: the ring shortcut gives the heap search's mean distances wherever it answers,
    /// and on smooth waves it answers for most pixels; spikes and their neighbours fall back.
    #[test]
    fn the_ring_shortcut_agrees_with_the_heap_search() {
        let (w, hh) = (64usize, 48usize);
        let mut rng = crate::synth::Rng::new(3);
        let mut h: Vec<f32> =
            (0..w * hh).map(|i| (3.0 * ((i % w) as f64 / 7.0).sin() * ((i / w) as f64 / 9.0).cos()) as f32).collect();
        for _ in 0..40 {
            let i = (rng.unit() * (w * hh) as f64) as usize;
            h[i] += rng.uniform(-12.0, 12.0) as f32;
        }
        let offsets = offsets_nearest_first();
        let mut buf = Vec::new();
        for k in [1, 8, 20, 30, 40] {
            let rings = Rings::new(k, w, &offsets).expect("rings for k within the ring radius");
            let m = rings.margin;
            let (mut answered, mut interior) = (0, 0);
            for r in m..hh - m {
                for c in m..w - m {
                    let i = r * w + c;
                    interior += 1;
                    let heap = nearest_first_mean_distance(&h, w, hh, i, k, &offsets, &mut buf)
                        .unwrap_or_else(|| grid_mean_distance(&h, w, hh, i, k, &mut buf));
                    if let Some(d) = rings.mean_distance(&h, i) {
                        answered += 1;
                        assert!((d - heap).abs() <= 1e-5 * heap, "k = {k}, pixel ({r}, {c}): {d} against {heap}");
                    }
                }
            }
            let share = f64::from(answered) / f64::from(interior);
            assert!(share > 0.6, "k = {k}: the rings answered {share:.2} of the pixels");
        }
        // Measured: 0.99, 0.88, 0.75, 0.62 and 0.62 of these steep waves' pixels for k = 1, 8, 20,
        // 30 and 40. Beyond the ring radius there is no shortcut.
        assert!(Rings::new(400, w, &offsets).is_none());
    }
}

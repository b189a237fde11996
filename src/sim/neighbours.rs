//! Verlet neighbour lists with a skin (Verlet 1967; as SPH codes keep them, e.g. Domínguez,
//! Crespo, Gómez-Gesteira & Marongiu 2011): each particle's list holds every other particle
//! within `h + skin` when the lists are built, and the lists serve every step until the two
//! largest moves since add up to more than the skin. Two particles within h of each other now
//! were then within h + dᵢ + dⱼ ≤ h + skin (dᵢ, dⱼ their moves, at most the two largest), so a
//! list is a superset of the kernel's neighbours for as long as it is kept; the passes test
//! r < h themselves. The skin trades candidates per pass (more pairs to reject) against rebuilds
//! (a sort and a grid search). The usual test, every particle within skin/2 of where it was,
//! is the same bound for the worst pair of equal moves; the sum lets a few fast particles (the
//! spray beside a floating solid) go twice as far before the lists are rebuilt.
//!
//! The lists are in compressed rows (`start`, `index`), built and kept in fixed chunks of
//! particles: the same positions give the same lists at any thread count.
//! Particles sorted by cell come cell by cell, and all of one cell's particles share the 27
//! cells around it: a build copies those cells' candidates once per cell into arrays by
//! coordinate ([`Candidates`]) and filters them for each particle of the cell, eight at a time
//! in AVX2 where the processor has it (the same lists as the portable filter: a set, kept in
//! slot order). Queried particle by particle through the grid, a build of the 352×288
//! pipeline's 238,632 particles took 93–170 ms, several steps' pair sums (measured).

use rayon::prelude::*;

use super::grid::NeighbourGrid;

/// Particles per chunk of the parallel build.
const CHUNK: usize = 2048;

/// One chunk's part of the lists: its particles' lists in compressed rows (`index[start[k]..
/// start[k + 1]]` for its k-th particle), and the candidates of the cell a build is in. The
/// lists stay in their chunks: concatenated, the 352×288 pipeline's 17.7 million entries were a
/// 71 MB single-threaded copy per build.
#[derive(Clone, Debug, Default)]
struct Chunk {
    start: Vec<u32>,
    index: Vec<u32>,
    candidates: Candidates,
}

/// Every slot of the 27 cells around one cell, with its coordinates one array each.
#[derive(Clone, Debug, Default)]
struct Candidates {
    cell: Option<usize>,
    slot: Vec<u32>,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl Candidates {
    /// Makes these the candidates of the cell `p` is in (nothing to do if they are).
    fn gather(&mut self, grid: &NeighbourGrid, positions: &[[f32; 3]], p: [f32; 3]) {
        let cell = grid.cell_of(p);
        if self.cell == Some(cell) {
            return;
        }
        self.cell = Some(cell);
        for v in [&mut self.x, &mut self.y, &mut self.z] {
            v.clear();
        }
        self.slot.clear();
        grid.for_each_run_near(p, |run| {
            self.slot.extend(run.clone().map(|k| k as u32));
            for (k, v) in [&mut self.x, &mut self.y, &mut self.z].into_iter().enumerate() {
                v.extend(positions[run.clone()].iter().map(|q| q[k]));
            }
        });
    }

    /// Appends to `out`, in slot order, every candidate other than slot `me` closer than
    /// √reach2 to `p`.
    fn within(&self, p: [f32; 3], me: u32, reach2: f32, out: &mut Vec<u32>) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            return unsafe { avx2::within(self, p, me, reach2, out) };
        }
        self.within_from(0, p, me, reach2, out);
    }

    /// [`Candidates::within`] one candidate at a time from candidate `first` on.
    fn within_from(&self, first: usize, p: [f32; 3], me: u32, reach2: f32, out: &mut Vec<u32>) {
        for k in first..self.slot.len() {
            let d = [p[0] - self.x[k], p[1] - self.y[k], p[2] - self.z[k]];
            if self.slot[k] != me && d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < reach2 {
                out.push(self.slot[k]);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::Candidates;

    /// [`Candidates::within`], eight candidates compared at once and the near ones taken from
    /// the comparison's bit mask in order; the squared distance added as the portable filter
    /// adds it.
    #[target_feature(enable = "avx2")]
    pub(super) fn within(c: &Candidates, p: [f32; 3], me: u32, reach2: f32, out: &mut Vec<u32>) {
        let n = c.slot.len();
        assert!(c.x.len() == n && c.y.len() == n && c.z.len() == n);
        let whole = n / 8 * 8;
        let (px, py, pz, r2) =
            (_mm256_set1_ps(p[0]), _mm256_set1_ps(p[1]), _mm256_set1_ps(p[2]), _mm256_set1_ps(reach2));
        let me_lanes = _mm256_set1_epi32(me as i32);
        for s in (0..whole).step_by(8) {
            // SAFETY: s + 8 <= n, the length of every array read.
            let (xs, ys, zs, slots) = unsafe {
                (
                    _mm256_loadu_ps(c.x.as_ptr().add(s)),
                    _mm256_loadu_ps(c.y.as_ptr().add(s)),
                    _mm256_loadu_ps(c.z.as_ptr().add(s)),
                    _mm256_loadu_si256(c.slot.as_ptr().add(s).cast()),
                )
            };
            let (dx, dy, dz) = (_mm256_sub_ps(px, xs), _mm256_sub_ps(py, ys), _mm256_sub_ps(pz, zs));
            let d2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz));
            let near = _mm256_cmp_ps::<_CMP_LT_OQ>(d2, r2);
            let same = _mm256_castsi256_ps(_mm256_cmpeq_epi32(slots, me_lanes));
            let mut mask = _mm256_movemask_ps(_mm256_andnot_ps(same, near)) as u32;
            while mask != 0 {
                out.push(c.slot[s + mask.trailing_zeros() as usize]);
                mask &= mask - 1;
            }
        }
        c.within_from(whole, p, me, reach2, out);
    }
}

#[derive(Clone, Debug, Default)]
pub struct NeighbourLists {
    /// h + skin [px]: the search radius of a build.
    reach: f32,
    skin: f32,
    /// The positions the lists were built from.
    built_at: Vec<[f32; 3]>,
    /// The lists of particles c·CHUNK.. in chunk c, ascending by slot.
    chunks: Vec<Chunk>,
    /// Builds so far, for the report.
    pub builds: u64,
}

impl NeighbourLists {
    pub fn new(h: f32, skin: f32) -> Self {
        Self { reach: h + skin, skin, ..Self::default() }
    }

    /// The radius a build searches: the grid it is built from needs cells at least this wide.
    pub fn reach(&self) -> f32 {
        self.reach
    }

    /// Whether the lists no longer cover `positions`: another particle count, or the two
    /// largest moves since the build add up to more than the skin.
    pub fn is_stale(&self, positions: &[[f32; 3]]) -> bool {
        if positions.len() != self.built_at.len() {
            return true;
        }
        // Squared moves, the largest first.
        let keep = |(a, b): (f32, f32), d: f32| if d > a { (d, a) } else { (a, b.max(d)) };
        let (first, second) = positions
            .par_iter()
            .zip(&self.built_at)
            .with_min_len(CHUNK)
            .fold(
                || (0.0, 0.0),
                |top, (x, b)| {
                    let d = [x[0] - b[0], x[1] - b[1], x[2] - b[2]];
                    keep(top, d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
                },
            )
            .reduce(|| (0.0, 0.0), |a, b| keep(keep(a, b.0), b.1));
        first.sqrt() + second.sqrt() > self.skin
    }

    /// Builds the lists of `positions` from `grid`, built on the same positions with cells of
    /// at least [`NeighbourLists::reach`] and slot k holding particle k.
    pub fn build(&mut self, grid: &NeighbourGrid, positions: &[[f32; 3]]) {
        let n = positions.len();
        let reach2 = self.reach * self.reach;
        self.chunks.resize_with(n.div_ceil(CHUNK), Default::default);
        self.chunks.par_iter_mut().enumerate().for_each(|(c, chunk)| {
            let Chunk { start, index, candidates } = chunk;
            start.clear();
            start.push(0);
            index.clear();
            candidates.cell = None;
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                candidates.gather(grid, positions, positions[i]);
                candidates.within(positions[i], i as u32, reach2, index);
                start.push(index.len() as u32);
            }
        });
        self.built_at.clear();
        self.built_at.extend_from_slice(positions);
        self.builds += 1;
    }

    /// Particle i's neighbours (within h + skin at the last build).
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        let Chunk { start, index, .. } = &self.chunks[i / CHUNK];
        let k = i % CHUNK;
        &index[start[k] as usize..start[k + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Rng;

    fn distance2(a: [f32; 3], b: [f32; 3]) -> f32 {
        (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
    }

    /// The AVX2 filter and the portable one keep the same candidates in the same order, on
    /// candidates at distances around the reach (and the particle itself among them).
    #[test]
    fn every_instruction_set_filters_alike() {
        let mut rng = Rng::new(3);
        let mut c = Candidates::default();
        for k in 0..203u32 {
            c.slot.push(k * 3);
            for v in [&mut c.x, &mut c.y, &mut c.z] {
                v.push(rng.uniform(-4.0, 4.0) as f32);
            }
        }
        let p = [c.x[17], c.y[17], c.z[17]];
        let (mut fast, mut portable) = (Vec::new(), Vec::new());
        c.within(p, c.slot[17], 9.0, &mut fast);
        c.within_from(0, p, c.slot[17], 9.0, &mut portable);
        assert_eq!(fast, portable);
        assert!(!fast.contains(&c.slot[17]) && fast.len() > 20 && fast.len() < 150, "{} kept", fast.len());
    }

    /// The brute-force twin: every pair within h + skin, and after moves of less than skin/2
    /// (or one of almost the skin) the lists still hold every pair within h; two moves that add
    /// up to more and they are stale.
    #[test]
    fn lists_hold_every_pair_within_reach_until_two_moves_add_up_to_the_skin() {
        let mut rng = Rng::new(11);
        let mut pts: Vec<[f32; 3]> = (0..3000).map(|_| [0, 1, 2].map(|_| rng.uniform(0.0, 30.0) as f32)).collect();
        let (h, skin) = (3.0f32, 1.0f32);
        let mut lists = NeighbourLists::new(h, skin);
        let mut grid = NeighbourGrid::new(lists.reach(), [0.0; 3], [30.0; 3]);
        grid.build(&pts);
        let order = grid.order().to_vec();
        pts = order.iter().map(|&i| pts[i as usize]).collect();
        grid.build(&pts);
        assert!(lists.is_stale(&pts));
        lists.build(&grid, &pts);
        let reach2 = lists.reach() * lists.reach();
        for i in 0..pts.len() {
            let brute: Vec<u32> =
                (0..pts.len()).filter(|&j| j != i && distance2(pts[i], pts[j]) < reach2).map(|j| j as u32).collect();
            let mut found = lists.of(i).to_vec();
            found.sort_unstable();
            assert_eq!(found, brute, "particle {i}");
        }
        // Every particle moves just under skin/2 in a random direction.
        for p in &mut pts {
            let d = [0, 1, 2].map(|_| rng.uniform(-1.0, 1.0) as f32);
            let norm = distance2(d, [0.0; 3]).sqrt().max(1e-6);
            for k in 0..3 {
                p[k] += 0.499 * skin * d[k] / norm;
            }
        }
        assert!(!lists.is_stale(&pts));
        let moved = pts.clone();
        for i in 0..pts.len() {
            for j in 0..pts.len() {
                if j != i && distance2(pts[i], pts[j]) < h * h {
                    assert!(lists.of(i).contains(&(j as u32)), "pair {i}, {j} within h is missing");
                }
            }
        }
        pts[7] = lists.built_at[7];
        pts[7][0] += 0.51 * skin;
        assert!(lists.is_stale(&pts));
        assert!(!lists.is_stale(&moved));
        // One particle alone may go almost the whole skin: every pair within h is still listed.
        let mut one = lists.built_at.clone();
        one[1234][2] += 0.97 * skin;
        assert!(!lists.is_stale(&one));
        for j in (0..one.len()).filter(|&j| j != 1234 && distance2(one[1234], one[j]) < h * h) {
            assert!(lists.of(1234).contains(&(j as u32)) && lists.of(j).contains(&1234), "pair 1234, {j} is missing");
        }
        // Two of them: their moves add up.
        one[99][0] -= 0.04 * skin;
        assert!(lists.is_stale(&one));
    }
}

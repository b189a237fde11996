//! Verlet neighbour lists with a skin (Verlet 1967; as SPH codes keep them, e.g. Domínguez,
//! Crespo, Gómez-Gesteira & Marongiu 2011): each particle's list holds every other particle
//! within `h + skin` when the lists are built, and the lists serve every step while they still
//! hold every pair within h; the passes test r < h themselves. Two particles within h of each
//! other now were then within h + dᵢ + dⱼ (dᵢ, dⱼ their moves since the build), so while the
//! two largest moves add up to at most the skin every pair is listed. When they add up to more,
//! the particles that moved more than skin/2 (the few fast ones: the spray beside a floating
//! solid) are checked one by one: any pair without one of them is still covered (both moved at
//! most skin/2), and a fast particle's pairs are its particles within h now, found through the
//! build's grid while every move is within the skin (the grid's cells are h + skin wide), each
//! looked up in its list. Only a missing pair, a move beyond the skin or more than
//! [`MAX_CHECKED`] fast particles rebuild the lists. On the 352×288 pipeline's waves 1–6
//! particles had moved more than skin/2 when the two largest moves reached the skin, against
//! 22–3,340 more than skin/4 (measured): the usual test (every particle within skin/2 of
//! where it was) rebuilt there at the first fast particle. The skin trades candidates per pass
//! (more pairs to reject) against rebuilds (a sort and a grid search).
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

/// The most particles beyond skin/2 whose pairs are checked one by one before the lists are
/// rebuilt instead (each check is a grid query, a few hundred candidates).
pub const MAX_CHECKED: usize = 256;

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
        if crate::simd::has_avx2() {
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
mod avx2;

#[derive(Clone, Debug, Default)]
pub struct NeighbourLists {
    /// h + skin \[px\]: the search radius of a build.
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

    /// Whether the lists no longer cover `positions`: another particle count, a move beyond the
    /// skin, or the two largest moves since the build adding up to more than the skin and a
    /// pair within h of a particle that moved more than skin/2 missing from its list (more than
    /// [`MAX_CHECKED`] such particles count as stale unchecked). `grid` is the one the lists
    /// were built from.
    pub fn is_stale(&self, grid: &NeighbourGrid, positions: &[[f32; 3]]) -> bool {
        if positions.len() != self.built_at.len() {
            return true;
        }
        let moved2 = |x: &[f32; 3], b: &[f32; 3]| {
            let d = [x[0] - b[0], x[1] - b[1], x[2] - b[2]];
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        };
        // Squared moves, the largest first.
        let keep = |(a, b): (f32, f32), d: f32| if d > a { (d, a) } else { (a, b.max(d)) };
        let (first, second) = positions
            .par_iter()
            .zip(&self.built_at)
            .with_min_len(CHUNK)
            .fold(|| (0.0, 0.0), |top, (x, b)| keep(top, moved2(x, b)))
            .reduce(|| (0.0, 0.0), |a, b| keep(keep(a, b.0), b.1));
        if first.sqrt() + second.sqrt() <= self.skin {
            return false;
        }
        if first.sqrt() > self.skin {
            return true;
        }
        let half2 = self.skin * self.skin / 4.0;
        let fast: Vec<usize> = (0..positions.len())
            .into_par_iter()
            .with_min_len(CHUNK)
            .filter(|&i| moved2(&positions[i], &self.built_at[i]) > half2)
            .collect();
        fast.len() > MAX_CHECKED || !fast.iter().all(|&f| self.holds_pairs_of(grid, positions, f))
    }

    /// Whether particle f's list holds every particle within h of it (h a little enlarged,
    /// against rounding in the passes' own distances), every move being within the skin.
    fn holds_pairs_of(&self, grid: &NeighbourGrid, positions: &[[f32; 3]], f: usize) -> bool {
        let h = (self.reach - self.skin) * (1.0 + 1e-5);
        let (x, list) = (positions[f], self.of(f));
        let mut holds = true;
        grid.for_each_near(x, |j| {
            let q = positions[j];
            let d = [x[0] - q[0], x[1] - q[1], x[2] - q[2]];
            if j != f && d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < h * h {
                holds &= list.binary_search(&(j as u32)).is_ok();
            }
        });
        holds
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
        if !crate::simd::parity_testable("every_instruction_set_filters_alike") {
            return;
        }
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

    /// Every pair within h of `pts` is in the lists.
    fn holds_every_pair(lists: &NeighbourLists, pts: &[[f32; 3]], h: f32) -> bool {
        (0..pts.len()).all(|i| {
            (0..pts.len()).all(|j| j == i || distance2(pts[i], pts[j]) >= h * h || lists.of(i).contains(&(j as u32)))
        })
    }

    /// `pts` sorted into the slot order of a grid for `lists`, the grid built on them and the
    /// lists built from it.
    fn built(lists: &mut NeighbourLists, pts: &mut Vec<[f32; 3]>, side: f32) -> NeighbourGrid {
        let mut grid = NeighbourGrid::new(lists.reach(), [0.0; 3], [side; 3]);
        grid.build(pts);
        *pts = grid.order().iter().map(|&i| pts[i as usize]).collect();
        grid.build(pts);
        assert!(lists.is_stale(&grid, pts));
        lists.build(&grid, pts);
        grid
    }

    /// The brute-force twin: every pair within h + skin; after moves of less than skin/2 (or
    /// one of almost the skin) the lists still hold every pair within h and are not stale.
    #[test]
    fn lists_hold_every_pair_within_reach_while_moves_stay_within_half_the_skin() {
        let mut rng = Rng::new(11);
        let mut pts: Vec<[f32; 3]> = (0..3000).map(|_| [0, 1, 2].map(|_| rng.uniform(0.0, 30.0) as f32)).collect();
        let (h, skin) = (3.0f32, 1.0f32);
        let mut lists = NeighbourLists::new(h, skin);
        let grid = built(&mut lists, &mut pts, 30.0);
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
        assert!(!lists.is_stale(&grid, &pts));
        assert!(holds_every_pair(&lists, &pts, h));
        // One particle alone may go almost the whole skin, and with another's small move the
        // two add up to more than the skin: the fast one's pairs are checked, and all listed.
        let mut one = lists.built_at.clone();
        one[1234][2] += 0.97 * skin;
        assert!(!lists.is_stale(&grid, &one));
        one[99][0] -= 0.04 * skin;
        assert!(!lists.is_stale(&grid, &one));
        assert!(holds_every_pair(&lists, &one, h));
        // Beyond the skin the grid no longer finds every pair: stale unchecked.
        one[1234][2] += 0.04 * skin;
        assert!(lists.is_stale(&grid, &one));
    }

    /// With a few particles beyond skin/2 the lists are stale exactly when a pair within h is
    /// missing (random moves, the brute-force twin deciding), and with more than
    /// [`MAX_CHECKED`] of them stale.
    #[test]
    fn fast_particles_make_the_lists_stale_exactly_when_a_pair_is_missing() {
        let mut rng = Rng::new(23);
        let mut pts: Vec<[f32; 3]> = (0..1500).map(|_| [0, 1, 2].map(|_| rng.uniform(0.0, 20.0) as f32)).collect();
        let (h, skin) = (3.0f32, 1.0f32);
        let mut lists = NeighbourLists::new(h, skin);
        let grid = built(&mut lists, &mut pts, 20.0);
        let mut push = |p: &mut [f32; 3], length: f32| {
            let d = [0, 1, 2].map(|_| rng.uniform(-1.0, 1.0) as f32);
            let norm = distance2(d, [0.0; 3]).sqrt().max(1e-6);
            for k in 0..3 {
                p[k] += length * d[k] / norm;
            }
        };
        let (mut stale, mut kept) = (0, 0);
        for trial in 0..200 {
            let mut moved = lists.built_at.clone();
            for p in &mut moved {
                push(p, 0.45 * skin);
            }
            for k in 0..1 + trial % 5 {
                let i = (trial * 37 + k * 101) % moved.len();
                moved[i] = lists.built_at[i];
                push(&mut moved[i], 0.99 * skin);
            }
            let complete = holds_every_pair(&lists, &moved, h);
            assert_eq!(lists.is_stale(&grid, &moved), !complete, "trial {trial}");
            if complete { kept += 1 } else { stale += 1 }
        }
        assert!(stale > 10 && kept > 10, "both outcomes occur: {stale} stale, {kept} kept");
        let mut many = lists.built_at.clone();
        for p in many.iter_mut().take(MAX_CHECKED + 1) {
            p[0] += 0.6 * skin;
        }
        assert!(lists.is_stale(&grid, &many));
    }
}

//! Verlet neighbour lists with a skin (Verlet 1967; as SPH codes keep them, e.g. Domínguez,
//! Crespo, Gómez-Gesteira & Marongiu 2011): each particle's list holds every other particle
//! within `h + skin` when the lists are built, and the lists serve every step until some
//! particle has moved more than `skin / 2` since. Two particles within h of each other now were
//! then within h + skin (each moved at most skin/2), so a list is a superset of the kernel's
//! neighbours for as long as it is kept; the passes test r < h themselves. The skin trades
//! candidates per pass (more pairs to reject) against rebuilds (a sort and a grid search).
//!
//! The lists are in compressed rows (`start`, `index`), built in fixed chunks of particles and
//! concatenated in chunk order: the same positions give the same lists at any thread count.

use rayon::prelude::*;

use super::grid::NeighbourGrid;

/// Grid cells per reach of a build ([`NeighbourGrid::for_each_within`] trims its runs to the
/// ball at any cell size).
pub const CELLS_PER_REACH: f32 = 2.0;

/// Particles per chunk of the parallel build.
const CHUNK: usize = 2048;

#[derive(Clone, Debug, Default)]
pub struct NeighbourLists {
    /// h + skin [px]: the search radius of a build.
    reach: f32,
    skin: f32,
    /// `index[start[i]..start[i + 1]]` are particle i's neighbours, ascending by slot.
    start: Vec<u32>,
    index: Vec<u32>,
    /// The positions the lists were built from.
    built_at: Vec<[f32; 3]>,
    /// Per-chunk scratch of a build: counts and indices.
    chunks: Vec<(Vec<u32>, Vec<u32>)>,
    /// Builds so far, for the report.
    pub builds: u64,
}

impl NeighbourLists {
    pub fn new(h: f32, skin: f32) -> Self {
        Self { reach: h + skin, skin, ..Self::default() }
    }

    /// The radius a build searches.
    pub fn reach(&self) -> f32 {
        self.reach
    }

    /// Whether the lists no longer cover `positions`: another particle count, or some particle
    /// more than skin/2 from where the lists were built.
    pub fn is_stale(&self, positions: &[[f32; 3]]) -> bool {
        if positions.len() != self.built_at.len() {
            return true;
        }
        let limit = (0.5 * self.skin) * (0.5 * self.skin);
        positions.par_iter().zip(&self.built_at).any(|(x, b)| {
            let d = [x[0] - b[0], x[1] - b[1], x[2] - b[2]];
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > limit
        })
    }

    /// Builds the lists of `positions` from `grid`, built on the same positions with slot k
    /// holding particle k (any cell size; [`CELLS_PER_REACH`] per reach searches fewest).
    pub fn build(&mut self, grid: &NeighbourGrid, positions: &[[f32; 3]]) {
        let n = positions.len();
        let reach2 = self.reach * self.reach;
        self.chunks.resize_with(n.div_ceil(CHUNK), Default::default);
        self.chunks.par_iter_mut().enumerate().for_each(|(c, (counts, index))| {
            counts.clear();
            index.clear();
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let xi = positions[i];
                let before = index.len();
                grid.for_each_within(xi, self.reach, |j| {
                    let xj = positions[j];
                    let d = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
                    if j != i && d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < reach2 {
                        index.push(j as u32);
                    }
                });
                counts.push((index.len() - before) as u32);
            }
        });
        self.start.clear();
        self.start.reserve(n + 1);
        self.start.push(0);
        self.index.clear();
        for (counts, index) in &self.chunks {
            for &c in counts {
                let last = *self.start.last().expect("start holds 0");
                self.start.push(last + c);
            }
            self.index.extend_from_slice(index);
        }
        self.built_at.clear();
        self.built_at.extend_from_slice(positions);
        self.builds += 1;
    }

    /// Particle i's neighbours (within h + skin at the last build).
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.index[self.start[i] as usize..self.start[i + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Rng;

    fn distance2(a: [f32; 3], b: [f32; 3]) -> f32 {
        (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
    }

    /// The brute-force twin: every pair within h + skin, and after moves of less than skin/2
    /// the lists still hold every pair within h; one more move and they are stale.
    #[test]
    fn lists_hold_every_pair_within_reach_until_a_particle_moves_half_the_skin() {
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
    }
}

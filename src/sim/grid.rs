//! Uniform-grid neighbour search (paper §5.1; Ihmsen et al.): cells of edge = kernel support,
//! particles counting-sorted by cell (stable, so the order depends only on the positions), and a
//! query visits the 27 cells around a point as 9 runs of consecutive slots. The fluid permutes
//! its particles into slot order after each sort, so neighbour loops walk contiguous memory. Particles outside the grid's box are clamped into
//! its border cells, so no particle is ever lost from a query.

use rayon::prelude::*;

/// The axis-aligned box [lo, hi] around `points` (lo > hi when there are none).
pub fn bounds<'a>(points: impl IntoIterator<Item = &'a [f32; 3]>) -> ([f32; 3], [f32; 3]) {
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

/// Indices of the `points` at least `distance` from every point of `samples` (all of them for
/// no samples): the water a solid displaces, video particles clear of kept water, unmatched
/// particles far from the video. Points outside the samples' box grown by `distance` are clear
/// without a query (the grid would clamp them into its border cells and search those); the rest
/// are tested in parallel, collected in order.
pub fn clear_of(samples: &[[f32; 3]], points: &[[f32; 3]], distance: f32) -> Vec<usize> {
    if samples.is_empty() {
        return (0..points.len()).collect();
    }
    let (lo, hi) = bounds(samples);
    let mut near = NeighbourGrid::new(distance, lo, hi);
    near.build(samples);
    let d2 = distance * distance;
    let clear = |i: usize| {
        let x = points[i];
        if (0..3).any(|a| x[a] < lo[a] - distance || x[a] > hi[a] + distance) {
            return true;
        }
        let mut clear = true;
        near.for_each_near(x, |k| {
            let q = samples[near.particle(k)];
            clear &= (0..3).map(|a| (x[a] - q[a]).powi(2)).sum::<f32>() >= d2;
        });
        clear
    };
    (0..points.len()).into_par_iter().with_min_len(4096).filter(|&i| clear(i)).collect()
}

/// Particles sorted by cell.
#[derive(Clone, Debug, Default)]
pub struct NeighbourGrid {
    cell: f32,
    origin: [f32; 3],
    dims: [usize; 3],
    /// `cell_start[c]..cell_start[c + 1]` indexes `order` for cell c.
    cell_start: Vec<u32>,
    /// Particle indices sorted by cell, ascending within a cell.
    order: Vec<u32>,
    cell_of: Vec<u32>,
    /// Scratch of the counting sort.
    next: Vec<u32>,
}

impl NeighbourGrid {
    /// A grid of cells of edge `cell` over the box [lo, hi].
    pub fn new(cell: f32, lo: [f32; 3], hi: [f32; 3]) -> Self {
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / cell).ceil() as usize).max(1));
        Self {
            cell,
            origin: lo,
            dims,
            cell_start: vec![0; dims[0] * dims[1] * dims[2] + 1],
            order: Vec::new(),
            cell_of: Vec::new(),
            next: Vec::new(),
        }
    }

    fn coords(&self, p: [f32; 3]) -> [usize; 3] {
        [0, 1, 2].map(|k| (((p[k] - self.origin[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1))
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Sorts `positions` into the cells (counting sort; no allocation once the buffers are sized).
    pub fn build(&mut self, positions: &[[f32; 3]]) {
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend(positions.iter().map(|&p| self.index(self.coords(p)) as u32));
        self.cell_of = cell_of;
        self.cell_start.fill(0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for i in 1..self.cell_start.len() {
            self.cell_start[i] += self.cell_start[i - 1];
        }
        self.order.resize(positions.len(), 0);
        self.next.clear();
        self.next.extend_from_slice(&self.cell_start);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.order[self.next[c as usize] as usize] = i as u32;
            self.next[c as usize] += 1;
        }
    }

    /// The particle sorted into slot `k` (slots run through the cells in order).
    pub fn particle(&self, k: usize) -> usize {
        self.order[k] as usize
    }

    /// The particles in slot order: a state permuted by this makes slot k particle k.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// The cell `p` falls in (clamped into the grid): two points of one cell have the same
    /// 27 cells around them.
    pub fn cell_of(&self, p: [f32; 3]) -> usize {
        self.index(self.coords(p))
    }

    /// Calls `f(k)` for every slot k in the 27 cells around `p` (a superset of the particles
    /// within one cell edge), in a fixed order; [`NeighbourGrid::particle`] maps a slot to its
    /// particle.
    #[inline]
    pub fn for_each_near(&self, p: [f32; 3], mut f: impl FnMut(usize)) {
        self.for_each_run_near(p, |slots| slots.for_each(&mut f));
    }

    /// The slots of [`NeighbourGrid::for_each_near`] as its runs of consecutive slots (three
    /// cells along x each), in the same order.
    #[inline]
    pub fn for_each_run_near(&self, p: [f32; 3], mut f: impl FnMut(std::ops::Range<usize>)) {
        let c = self.coords(p);
        let range = |k: usize| c[k].saturating_sub(1)..=(c[k] + 1).min(self.dims[k] - 1);
        for z in range(2) {
            for y in range(1) {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let xs = range(0);
                f(self.cell_start[row + xs.start()] as usize..self.cell_start[row + xs.end() + 1] as usize);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Rng;

    #[test]
    fn clear_of_keeps_exactly_the_points_a_brute_force_scan_finds_clear() {
        let mut rng = Rng::new(11);
        let samples: Vec<[f32; 3]> = (0..300).map(|_| [0, 1, 2].map(|_| rng.uniform(10.0, 30.0) as f32)).collect();
        let points: Vec<[f32; 3]> = (0..20_000).map(|_| [0, 1, 2].map(|_| rng.uniform(0.0, 40.0) as f32)).collect();
        let d = 2.5f32;
        let brute: Vec<usize> = (0..points.len())
            .filter(|&i| samples.iter().all(|q| (0..3).map(|a| (points[i][a] - q[a]).powi(2)).sum::<f32>() >= d * d))
            .collect();
        let fast = clear_of(&samples, &points, d);
        assert_eq!(fast, brute);
        assert!(brute.len() > 1000 && brute.len() < points.len(), "both kinds of point occur: {}", brute.len());
    }

    #[test]
    fn finds_exactly_the_brute_force_neighbours() {
        let mut rng = Rng::new(5);
        let pts: Vec<[f32; 3]> = (0..2000).map(|_| [0, 1, 2].map(|_| rng.uniform(-3.0, 40.0) as f32)).collect();
        let h = 4.0f32;
        let mut grid = NeighbourGrid::new(h, [0.0; 3], [37.0; 3]);
        grid.build(&pts);
        for (i, p) in pts.iter().enumerate().step_by(37) {
            let mut found = Vec::new();
            grid.for_each_near(*p, |slot| {
                let j = grid.particle(slot);
                let d2: f32 = (0..3).map(|k| (p[k] - pts[j][k]).powi(2)).sum();
                if d2 < h * h {
                    found.push(j);
                }
            });
            found.sort_unstable();
            let brute: Vec<usize> =
                (0..pts.len()).filter(|&j| (0..3).map(|k| (p[k] - pts[j][k]).powi(2)).sum::<f32>() < h * h).collect();
            assert_eq!(found, brute, "particle {i}");
        }
    }
}

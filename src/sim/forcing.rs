//! External forcing of the fluid by columns (the coupling of paper §5.3 as relaxation forces,
//! `correct.mode = "nudge"`, src/correct/nudge.rs): a horizontal acceleration per column of the
//! video's 2R lattice, applied to every fluid particle whose axis is nearest, at any depth.

use anyhow::{Result, bail};
use rayon::prelude::*;

use super::gauge::SurfaceGauge;
use super::grid::bounds;

/// The video's column lattice: axes at `origin` + (i, j)·spacing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColumnLattice {
    pub origin: [f32; 2],
    pub spacing: f32,
    pub dims: [usize; 2],
}

impl ColumnLattice {
    /// The lattice of a volume's columns (every column holds at least its top particle).
    pub fn of(volume: &[[f32; 3]], spacing: f32) -> Result<Self> {
        if volume.is_empty() {
            bail!("no video particles to take the column lattice from");
        }
        let (lo, hi) = bounds(volume);
        let dims = [0, 1].map(|a| ((hi[a] - lo[a]) / spacing).round() as usize + 1);
        Ok(Self { origin: [lo[0], lo[1]], spacing, dims })
    }

    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The axis of column `c`.
    pub fn axis(&self, c: usize) -> [f32; 2] {
        let (i, j) = (c % self.dims[0], c / self.dims[0]);
        [self.origin[0] + i as f32 * self.spacing, self.origin[1] + j as f32 * self.spacing]
    }

    /// The column whose axis is nearest to (x, y), clamped into the lattice.
    pub fn column(&self, x: f32, y: f32) -> usize {
        let at =
            |v: f32, a: usize| (((v - self.origin[a]) / self.spacing).round().max(0.0) as usize).min(self.dims[a] - 1);
        at(y, 1) * self.dims[0] + at(x, 0)
    }

    /// The surface heights `columns` (axis, height; the video's own surface, as
    /// `recon::volume::surface_columns` gives it) read as [`SurfaceGauge::height`] reads
    /// particles on the surface: the highest within one spacing of each axis, plus R.
    pub fn surface(&self, columns: &[([f64; 2], f64)]) -> Vec<Option<f32>> {
        let mut at = vec![None::<f32>; self.len()];
        for (axis, z) in columns {
            let c = self.column(axis[0] as f32, axis[1] as f32);
            at[c] = Some(*z as f32);
        }
        let [nx, ny] = self.dims;
        (0..self.len())
            .map(|c| {
                let (i, j) = (c % nx, c / nx);
                // The column and its four neighbours: the lattice points within one spacing.
                let near = [
                    Some(c),
                    (i > 0).then(|| c - 1),
                    (i + 1 < nx).then(|| c + 1),
                    (j > 0).then(|| c - nx),
                    (j + 1 < ny).then(|| c + nx),
                ];
                near.into_iter().flatten().filter_map(|m| at[m]).reduce(f32::max).map(|z| z + self.spacing / 2.0)
            })
            .collect()
    }

    /// The surface height over every axis ([`SurfaceGauge::height`]).
    pub fn heights(&self, points: &[[f32; 3]]) -> Vec<Option<f32>> {
        let gauge = SurfaceGauge::new(points, self.spacing);
        (0..self.len()).map(|c| self.axis(c)).map(|a| gauge.height(a[0], a[1])).collect()
    }
}

/// A horizontal acceleration per lattice column [px/s²].
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnForcing {
    pub lattice: ColumnLattice,
    pub ax: Vec<f32>,
    pub ay: Vec<f32>,
}

impl ColumnForcing {
    /// Adds each particle's column acceleration to `acceleration`.
    pub fn apply(&self, position: &[[f32; 3]], acceleration: &mut [[f32; 3]]) {
        acceleration.par_iter_mut().zip(position).for_each(|(a, x)| {
            let c = self.lattice.column(x[0], x[1]);
            a[0] += self.ax[c];
            a[1] += self.ay[c];
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn particles_take_their_nearest_column_and_stay_clamped_inside() {
        let lattice = ColumnLattice::of(&[[1.0, 1.0, 0.0], [7.0, 4.0, 0.0]], 3.0).unwrap();
        assert_eq!(lattice.dims, [3, 2]);
        assert_eq!(lattice.axis(5), [7.0, 4.0]);
        assert_eq!(lattice.column(2.4, 1.0), 0);
        assert_eq!(lattice.column(2.6, 1.0), 1);
        assert_eq!(lattice.column(-50.0, 90.0), 3);
        let forcing = ColumnForcing { lattice, ax: (0..6).map(|c| c as f32).collect(), ay: vec![-1.0; 6] };
        let mut acc = vec![[0.0, 0.0, -9.0]; 2];
        forcing.apply(&[[7.2, 4.1, 30.0], [1.0, 1.0, 0.0]], &mut acc);
        assert_eq!(acc, vec![[5.0, -1.0, -9.0], [0.0, -1.0, -9.0]]);
        assert!(ColumnLattice::of(&[], 3.0).is_err());
    }
}

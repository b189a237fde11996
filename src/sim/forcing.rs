//! External forcing of the fluid by columns (the coupling of paper §5.3 by relaxation,
//! `correct.mode = "nudge"`, src/correct/nudge.rs): per column of the video's 2R lattice, a
//! horizontal acceleration and a kinematic drift, applied to every fluid particle whose axis is
//! nearest, at any depth (the lattice and the level by volume that both sides of the coupling
//! are read by: `super::columns`).

use rayon::prelude::*;

use super::columns::ColumnLattice;

/// Per lattice column, a horizontal acceleration (ax, ay) [px/s²] and a drift [px/s]: a
/// rate added to the positions and not to the momentum, horizontal (ux, uy) at every depth and
/// vertical −ζ·div, ζ the height over the `floor`. With div the divergence of (ux, uy) the
/// drift is divergence-free: it moves water between columns without compressing it.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnForcing {
    pub lattice: ColumnLattice,
    pub ax: Vec<f32>,
    pub ay: Vec<f32>,
    pub ux: Vec<f32>,
    pub uy: Vec<f32>,
    pub div: Vec<f32>,
    pub floor: f32,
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

    /// The drift at `x`.
    pub fn drift(&self, x: [f32; 3]) -> [f32; 3] {
        let c = self.lattice.column(x[0], x[1]);
        [self.ux[c], self.uy[c], -(x[2] - self.floor).max(0.0) * self.div[c]]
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
        let ramp: Vec<f32> = (0..6).map(|c| c as f32).collect();
        let forcing = ColumnForcing {
            lattice,
            ax: ramp.clone(),
            ay: vec![-1.0; 6],
            ux: ramp,
            uy: vec![2.0; 6],
            div: vec![0.5; 6],
            floor: -2.0,
        };
        let mut acc = vec![[0.0, 0.0, -9.0]; 2];
        forcing.apply(&[[7.2, 4.1, 30.0], [1.0, 1.0, 0.0]], &mut acc);
        assert_eq!(acc, vec![[5.0, -1.0, -9.0], [0.0, -1.0, -9.0]]);
        // The drift: the column's horizontal rate, and −(z − floor)·div (none below the floor).
        assert_eq!(forcing.drift([7.2, 4.1, 30.0]), [5.0, 2.0, -16.0]);
        assert_eq!(forcing.drift([1.0, 1.0, -3.0]), [0.0, 2.0, 0.0]);
        assert!(ColumnLattice::of(&[], 3.0).is_none());
    }
}

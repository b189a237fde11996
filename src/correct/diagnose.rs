//! Per-frame diagnostics of the coupling (paper §5.3), logged on `/correct/prediction/stats`
//! in either mode: how well the simulation predicts the video one frame on, against the
//! prediction of no motion, and whether it keeps its water.
//!
//! - `prediction_rms_px`, `prediction_mean_px`: the simulated surface of frame k (after the
//!   substeps from k − 1, before any correction; its bulk, without spray, [`super::nudge::bulk`])
//!   minus the video's surface of frame k, over the columns where both have water, read by the
//!   same gauge ([`crate::sim::gauge::SurfaceGauge`]);
//! - `still_rms_px`, `still_mean_px`: the video's frame k − 1 against its frame k (no motion);
//! - `fluid_particles`, `volume_ratio`: the simulated water (fluid and splash) and its particle
//!   count over the video's, leaving out the video particles inside a solid (closer than 2R to a
//!   sample), since the simulation displaced those when it started;
//! - `spray`: simulated particles farther than `correct.splash_threshold` from every video
//!   particle (water thrown out of the video's volume).

use crate::artifact::{ParticleKind, ParticleSet};
use crate::sim::forcing::ColumnLattice;
use crate::sim::grid::clear_of;

/// RMS and mean of a − b over the columns where both have water (0, 0 where none do).
pub fn surface_error(a: &[Option<f32>], b: &[Option<f32>]) -> (f64, f64) {
    let d: Vec<f64> = a.iter().zip(b).filter_map(|(a, b)| Some(f64::from((*a)? - (*b)?))).collect();
    if d.is_empty() {
        return (0.0, 0.0);
    }
    let n = d.len() as f64;
    ((d.iter().map(|x| x * x).sum::<f64>() / n).sqrt(), d.iter().sum::<f64>() / n)
}

/// The figures of one frame (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics {
    pub prediction: (f64, f64),
    pub still: Option<(f64, f64)>,
    pub fluid_particles: usize,
    pub volume_ratio: f64,
    pub spray: usize,
}

impl Diagnostics {
    /// `state` (simulated, with its solids' samples) against `video` of the same frame, whose
    /// surface heights are `seen`; `before`: the video's heights one frame earlier.
    pub fn measure(
        state: &ParticleSet,
        video: &ParticleSet,
        lattice: &ColumnLattice,
        seen: &[Option<f32>],
        before: Option<&[Option<f32>]>,
        splash_threshold: f32,
        rest_density: f32,
    ) -> Self {
        let kind = |i: usize| state.kind.as_ref().map_or(ParticleKind::Fluid, |k| k[i]);
        let (mut water_index, mut samples) = (Vec::new(), Vec::new());
        for i in 0..state.len() {
            if kind(i) == ParticleKind::Solid { samples.push(state.position[i]) } else { water_index.push(i) }
        }
        let water: Vec<[f32; 3]> = water_index.iter().map(|&i| state.position[i]).collect();
        let simulated = lattice.heights(&super::nudge::bulk(state, &water_index, rest_density));
        let video_water = clear_of(&samples, &video.position, lattice.spacing).len();
        Self {
            prediction: surface_error(&simulated, seen),
            still: before.map(|b| surface_error(b, seen)),
            fluid_particles: water.len(),
            volume_ratio: water.len() as f64 / video_water.max(1) as f64,
            spray: clear_of(&video.position, &water, splash_threshold).len(),
        }
    }

    /// The named values of `/correct/prediction/stats`.
    pub fn values(&self) -> Vec<(&'static str, f64)> {
        let mut v = vec![("prediction_rms_px", self.prediction.0), ("prediction_mean_px", self.prediction.1)];
        if let Some((rms, mean)) = self.still {
            v.extend([("still_rms_px", rms), ("still_mean_px", mean)]);
        }
        v.extend([
            ("fluid_particles", self.fluid_particles as f64),
            ("volume_ratio", self.volume_ratio),
            ("spray", self.spray as f64),
        ]);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_over_shared_columns() {
        let a = [Some(1.0), Some(3.0), None, Some(5.0)];
        let b = [Some(0.0), Some(4.0), Some(9.0), None];
        let (rms, mean) = surface_error(&a, &b);
        assert!((rms - 1.0).abs() < 1e-12 && mean.abs() < 1e-12);
        assert_eq!(surface_error(&[None], &[Some(1.0)]), (0.0, 0.0));
    }
}

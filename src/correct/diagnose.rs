//! Per-frame diagnostics of the coupling (paper §5.3), logged on `/correct/prediction/stats`
//! in either mode: how well the simulation predicts the video one frame on, against the
//! prediction of no motion, and whether it keeps its water.
//!
//! - `prediction_rms_px`, `prediction_mean_px`: away from solids (where the taper of
//!   [`super::nudge`] is not 0), the simulated level of frame k (after the substeps from
//!   k − 1, before any correction; the level by volume of its bulk, without spray,
//!   [`super::nudge::bulk`], [`crate::sim::forcing::ColumnLattice::level_of`]) minus the
//!   video's level of frame k (its height field `/recon/height` smoothed alike,
//!   [`crate::sim::forcing::ColumnLattice::level`]: not its particles, whose tops a layering
//!   may place up to half a layer off the surface);
//! - `still_rms_px`, `still_mean_px`: the video's surface of frame k − 1 against its frame k
//!   (the prediction of no motion), read alike;
//! - `fluid_particles`, `volume_ratio`: the simulated water (fluid and splash) and its volume
//!   over the video's, both in particles at rest spacing: N plus the solids' samples below the
//!   video's surface (each (2R)³ of displaced water), over Σ_c (gaps(h_c − z_bed) + 1), the
//!   particles the video's columns hold with fractional layers (`recon::volume::Layering::gaps`;
//!   the volume stage rounds them to whole layers with error diffusion, so its own count is
//!   within a few particles of this);
//! - `spray`: simulated particles farther than `correct.splash_threshold` from every video
//!   particle (water thrown out of the video's volume).

use super::nudge::FrameSurfaces;
use crate::artifact::ParticleSet;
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
    /// `state` (simulated, with its solids' samples) against `video` of the same frame by their
    /// `surfaces`; `before`: the video's level one frame earlier; `columns`: the video's
    /// block-mean surface heights (`recon::volume::surface_columns`), which hold `video_count`
    /// particles (see the module doc). The levels are compared where the taper is not 0 (a
    /// solid's footprint has its own).
    pub fn measure(
        state: &ParticleSet,
        video: &ParticleSet,
        surfaces: &FrameSurfaces,
        before: Option<&[Option<f32>]>,
        columns: &[([f64; 2], f64)],
        video_count: f64,
        splash_threshold: f32,
    ) -> Self {
        let FrameSurfaces { lattice, seen, simulated, weight, water, samples } = surfaces;
        let water: Vec<[f32; 3]> = water.iter().map(|&i| state.position[i]).collect();
        let free = |v: &[Option<f32>]| -> Vec<Option<f32>> {
            v.iter().zip(weight).map(|(h, &w)| if w > 0.0 { *h } else { None }).collect()
        };
        let mut level = vec![f64::NEG_INFINITY; lattice.len()];
        for (axis, h) in columns {
            level[lattice.column(axis[0] as f32, axis[1] as f32)] = *h;
        }
        let displaced = samples.iter().filter(|q| f64::from(q[2]) < level[lattice.column(q[0], q[1])]).count();
        let particles = (water.len() + displaced) as f64;
        Self {
            prediction: surface_error(&free(simulated), seen),
            still: before.map(|b| surface_error(&free(b), seen)),
            fluid_particles: water.len(),
            volume_ratio: particles / video_count.max(f64::MIN_POSITIVE),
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

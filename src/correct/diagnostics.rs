//! Per-frame diagnostics of the coupling (paper §5.3), logged on `/correct/prediction/stats`
//! in either mode: how well the simulation predicts the video one frame on, against the
//! prediction of no motion, and whether it keeps its water.
//!
//! - `prediction_rms_px`, `prediction_mean_px`: away from solids (where the taper of
//!   [`super::nudge`] is not 0), the simulated level of frame k (after the substeps from
//!   k − 1, before any correction; the level by volume of its bulk, without spray,
//!   [`super::nudge::bulk`], [`crate::sim::columns::ColumnLattice::level_of`]) minus the
//!   video's level of frame k (its height field `/recon/height` smoothed alike,
//!   [`crate::sim::columns::ColumnLattice::level`]: not its particles, whose tops a layering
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
//!   particle (water thrown out of the video's volume);
//! - `handoff_rms_px`, `change_gain`, `change_correlation`: the prediction error split in two,
//!   e_k = (s_{k−1} − v_{k−1}) + (Δs − Δv), with s_{k−1} the level of the state the simulation
//!   went on from at k − 1 (the corrected state under `"replace"`, the simulated one under
//!   `"nudge"`), Δs = s_k − s_{k−1} and Δv = v_k − v_{k−1}: the RMS of the first term (what
//!   the hand-off left), and the regression slope Σ Δs·Δv / Σ Δv² and correlation of the
//!   simulated change on the video's (1 and 1 for a simulation that moves as the video does;
//!   a gain below 1 is motion lost within the frame).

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
    pub change: Option<Change>,
}

/// The hand-off and the change over one frame (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Change {
    pub handoff_rms: f64,
    pub gain: f64,
    pub correlation: f64,
}

impl Change {
    /// `s`, `v`: the simulated and video levels of frame k; `s0`, `v0`: of frame k − 1 (`s0` the
    /// state handed on), over the columns where all four have water. None where there are none.
    pub fn of(s: &[Option<f32>], v: &[Option<f32>], s0: &[Option<f32>], v0: &[Option<f32>]) -> Option<Self> {
        let (mut handoff, mut ss, mut sv, mut vv, mut n) = (0.0, 0.0, 0.0, 0.0, 0usize);
        for k in 0..s.len().min(v.len()).min(s0.len()).min(v0.len()) {
            let (Some(a), Some(b), Some(a0), Some(b0)) = (s[k], v[k], s0[k], v0[k]) else { continue };
            let (ds, dv) = (f64::from(a - a0), f64::from(b - b0));
            handoff += f64::from(a0 - b0).powi(2);
            ss += ds * ds;
            sv += ds * dv;
            vv += dv * dv;
            n += 1;
        }
        (n > 0).then(|| Self {
            handoff_rms: (handoff / n as f64).sqrt(),
            gain: sv / vv.max(f64::MIN_POSITIVE),
            correlation: sv / (ss * vv).sqrt().max(f64::MIN_POSITIVE),
        })
    }
}

impl Diagnostics {
    /// `state` (simulated, with its solids' samples) against `video` of the same frame by their
    /// `surfaces`; `before`: the video's level one frame earlier; `columns`: the video's
    /// block-mean surface heights (`recon::volume::surface_columns`), which hold `video_count`
    /// particles (see the module doc). The levels are compared where the taper is not 0 (a
    /// solid's footprint has its own). `handed`: the level of the state the simulation went on
    /// from at k − 1.
    #[allow(clippy::too_many_arguments)]
    pub fn measure(
        state: &ParticleSet,
        video: &ParticleSet,
        surfaces: &FrameSurfaces,
        before: Option<&[Option<f32>]>,
        handed: Option<&[Option<f32>]>,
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
        let change = before.zip(handed).and_then(|(v0, s0)| Change::of(&free(simulated), seen, s0, v0));
        Self {
            prediction: surface_error(&free(simulated), seen),
            still: before.map(|b| surface_error(&free(b), seen)),
            fluid_particles: water.len(),
            volume_ratio: particles / video_count.max(f64::MIN_POSITIVE),
            spray: clear_of(&video.position, &water, splash_threshold).len(),
            change,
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
        if let Some(c) = self.change {
            v.extend([
                ("handoff_rms_px", c.handoff_rms),
                ("change_gain", c.gain),
                ("change_correlation", c.correlation),
            ]);
        }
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

    #[test]
    fn the_change_is_split_from_the_hand_off() {
        // The video rises by 1 and 2 px; the simulation, handed on 0.5 px high, rises by half.
        let (v0, v) = ([Some(0.0), Some(0.0)], [Some(1.0), Some(2.0)]);
        let (s0, s) = ([Some(0.5), Some(0.5)], [Some(1.0), Some(1.5)]);
        let c = Change::of(&s, &v, &s0, &v0).expect("columns");
        assert!((c.handoff_rms - 0.5).abs() < 1e-9, "{c:?}");
        assert!((c.gain - 0.5).abs() < 1e-9 && (c.correlation - 1.0).abs() < 1e-9, "{c:?}");
        assert_eq!(Change::of(&[None], &v, &s0, &v0), None);
    }
}

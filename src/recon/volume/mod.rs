//! Volume particles under the surface (paper §4.4, eq. 8).
//!
//! A river bed lies `bed_depth` below the first frame's lowest surface point (fixed for the
//! clip, so every frame's particles stand on the same floor). The surface is
//! resampled on blocks of 2R×2R pixels (block means of height and velocity, the heights moved
//! to the whole image's mean level, `tops::uncovered_offset`; one particle column per block, at the
//! block centre), and each column is filled from the bed up at spacing 2R:
//! particles at z_b + 2R·m while they stay at least R below the surface, and a top particle
//! exactly on it (`layers = "lattice"`, the paper's); or, with `layers = "even"`,
//! round(depth/2R) + 1 particles evenly from the bed to the surface, which avoids the lattice's
//! close pair under the top (a gap anywhere in [R, 3R)) and so the SPH pressure spike there; or,
//! with `layers = "hydrostatic"`, as "even" but with the layers pre-compressed to the density the
//! simulation's equation of state gives at their depth, so that the column starts in
//! hydrostatic equilibrium: at depth d the Tait equation asks ρ/ρ₀ = (1 + γgd/c_s²)^(1/γ) = 1 + δ,
//! and the layers stand s(1 − δ/κ) apart, d measured from the column's top, with κ the
//! strain response at which the simulation's own discrete forces balance gravity
//! ([`Compression::new`](crate::sim::compression::Compression::new); 0.97 at the defaults). A column holds a whole number of such gaps
//! and stands on the bed, so its top lies within a gap of the surface instead of on it:
//! stretching the column to the surface, as "even" does, leaves its mean density at ρ₀ and it
//! then sinks by g·D²/(2κc_s²) (0.4 px at the defaults) and rings. The whole numbers are the
//! fractional gap counts rounded with error diffusion across the columns ([`diffuse`]), so that
//! any few neighbouring columns hold the water of their surface.
//! Measured on flat water 60 px deep (tests/suite/sph_fluid.rs), one frame after the start: the tops
//! of "lattice" and "even" columns fell 0.75 px and "hydrostatic" ones 0.06 px; 61.5 px deep,
//! "lattice" threw its tops 42 px up (1028 px/s, the close pair under the top), "even" lifted
//! them 1.3 px, "hydrostatic" 0.06 px down.
//! A particle's velocity and acceleration are the surface values times
//! (z − z_b)/(s − z_b), 1 at the surface and 0 at the bed, then averaged over the neighbours
//! within the smoothing radius σ with the weights of eq. 8, W(d) = 1 − 3d/(2σ) + d³/(2σ³); the
//! bed layer stays at rest (no slip). Positions are in the world frame (x = column, y = height −
//! 1 − row, z up); velocities likewise (v_y = −v). Output: `/recon/volume` (PointCloud: id,
//! position, velocity, acceleration) and `/recon/volume/stats`.

mod layers;
mod smoothing;
#[cfg(test)]
mod tests;
mod tops;

use rayon::prelude::*;

use crate::artifact::ParticleSet;
use layers::diffuse;
pub use layers::{LayerTable, Layering, column_count};
pub use smoothing::kernel;
use smoothing::{Columns, per_task, smooth};
pub use tops::{ColumnTop, column_tops, surface_columns};

/// The volume particles under `tops` with the bed at `bed` (see the module doc).
pub fn fill(tops: &[ColumnTop], columns_x: usize, bed: f64, radius: f64, sigma: f64, layers: Layering) -> ParticleSet {
    let table = LayerTable::for_tops(layers, radius, bed, tops.iter().map(|t| t.z));
    let layout: Vec<(usize, f64)> = match layers {
        Layering::Hydrostatic(_) => {
            let gaps: Vec<f64> = tops.par_iter().map(|t| table.gaps(t.z - bed)).collect();
            let whole = diffuse(&gaps, columns_x);
            tops.par_iter().zip(whole).map(|(t, w)| table.layers_of(t.z - bed, w)).collect()
        }
        _ => tops.par_iter().map(|t| table.column_layers(t.z - bed)).collect(),
    };
    let mut start = Vec::with_capacity(tops.len() + 1);
    start.push(0);
    for &(n, _) in &layout {
        start.push(start.last().copied().unwrap_or(0) + n);
    }
    let total = start.last().copied().unwrap_or(0);
    let (mut z, mut factor, mut position) = (vec![0.0; total], vec![0.0; total], vec![[0f32; 3]; total]);
    per_task(&mut z, &start)
        .into_par_iter()
        .zip(per_task(&mut factor, &start))
        .zip(per_task(&mut position, &start))
        .for_each(|(((cols, z), (_, factor)), (_, position))| {
            let (mut i, mut heights) = (0, Vec::new());
            for c in cols {
                let (t, (n, param)) = (&tops[c], layout[c]);
                let depth = t.z - bed;
                table.column_heights(depth, n, param, &mut heights);
                let on_surface = !matches!(layers, Layering::Hydrostatic(_));
                for (m, &above) in heights.iter().enumerate() {
                    let zm = if m + 1 == n && on_surface { t.z } else { bed + above };
                    z[i] = zm;
                    factor[i] = if depth > 0.0 { ((zm - bed) / depth).clamp(0.0, 1.0) } else { 1.0 };
                    position[i] = [t.x as f32, t.y as f32, zm as f32];
                    i += 1;
                }
            }
        });
    let columns = Columns { z: &z, factor: &factor, start: &start, tops };
    let (velocity, acceleration) = if sigma > 0.0 {
        smooth(&columns, columns_x, 2.0 * radius, sigma)
    } else {
        (columns.scaled(|t| t.vel), columns.scaled(|t| t.acc))
    };
    ParticleSet {
        id: (0..total as u32).collect(),
        position,
        velocity,
        acceleration: Some(acceleration),
        ..Default::default()
    }
}

//! The first frame's water beside the solids (paper §5.1: the simulation starts from the first
//! frame's volume particles, and the solids displace them).
//!
//! A fluid particle closer than the spacing 2R to a solid's sample goes: nearer, the pair's
//! density spike throws the solid. That clears more than the solid displaces. The solid
//! displaces the water its samples' cubes hold (one spacing each, the volume the fluid sees:
//! `solid.rs`), the video particles whose centre lies in one of those cubes; the rest of the
//! cleared particles are the clearance, a moat of up to a spacing around the solid's wetted
//! faces. With a fixed particle count the water filling the moat would lower the level
//! everywhere, where the nudge, which moves water and creates none, cannot restore it.
//!
//! So as many particles as the clearance took are laid back beside the solid: on the columns
//! at least a spacing from every sample horizontally (not over or under it) and nearer than
//! `reach` (the sph stage gives 4h, the "water within a few kernel radii" of the diagnostics),
//! one at a time, each on the column whose own level by volume (bed + 2R·N_c, N_c its
//! particles) lies lowest under its neighbourhood's in the video's volume before the clearing
//! (the level of [`ColumnLattice::level_of`] at knots two columns apart, the coupling's default
//! `level_smoothing`), a spacing above the column's top particle (the gap between its top
//! two) with the top's velocity. These are the columns whose layering the error diffusion of the
//! volume stage rounded down the most, so the laid-back water fills the rounding's dips and
//! leaves no tower; the moat then fills from the water beside it. The levels this keeps, and
//! the two other rankings measured against it, are in docs/design.md ("The first water beside
//! the solids").

use std::collections::HashSet;

use nalgebra::Vector3;

use super::columns::ColumnLattice;
use super::grid::clear_of;
use super::solid::RigidBody;
use crate::artifact::ParticleSet;

/// The water the simulation starts from, with what the solids took.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Placement {
    pub id: Vec<u32>,
    pub position: Vec<[f32; 3]>,
    pub velocity: Vec<[f32; 3]>,
    /// Video particles within the solids' sample cubes.
    pub displaced: usize,
    /// Video particles cleared (within the spacing of a sample), the displaced among them.
    pub cleared: usize,
    /// Particles laid back beside the solids: `cleared − displaced` where such columns exist.
    pub restored: usize,
}

/// Places the `volume` (a lattice of columns `spacing` apart) around `bodies`, laying the
/// clearance back within `reach` of them (see the module doc).
pub fn place(volume: &ParticleSet, bodies: &[RigidBody], spacing: f32, reach: f32) -> Placement {
    let samples: Vec<[f32; 3]> = bodies.iter().flat_map(RigidBody::points).collect();
    let keep = clear_of(&samples, &volume.position, spacing);
    let mut out = Placement {
        id: keep.iter().map(|&i| volume.id[i]).collect(),
        position: keep.iter().map(|&i| volume.position[i]).collect(),
        velocity: keep.iter().map(|&i| volume.velocity[i]).collect(),
        cleared: volume.len() - keep.len(),
        ..Default::default()
    };
    if out.cleared == 0 {
        return out;
    }
    let cells: Vec<SampleCells> = bodies.iter().map(|b| SampleCells::of(b, f64::from(spacing))).collect();
    out.displaced = volume.position.iter().filter(|x| cells.iter().any(|c| c.holds(x))).count();
    let Some(lattice) = ColumnLattice::of(&volume.position, spacing) else { return out };
    let flat = |p: &[f32; 3]| [p[0], p[1], 0.0];
    let axes: Vec<[f32; 3]> = (0..lattice.len()).map(|c| lattice.axis(c)).map(|a| [a[0], a[1], 0.0]).collect();
    let footprint: Vec<[f32; 3]> = samples.iter().map(flat).collect();
    let beside: HashSet<usize> = clear_of(&footprint, &axes, spacing).into_iter().collect();
    let far: HashSet<usize> = clear_of(&footprint, &axes, reach).into_iter().collect();
    let ring: HashSet<usize> = beside.difference(&far).copied().collect();
    let clearance = out.cleared.saturating_sub(out.displaced);
    out.restored = lay_back(&mut out, volume, &lattice, &ring, clearance, spacing);
    if out.restored < clearance {
        log::warn!(
            "{} of the {clearance} particles the solids' clearance took had no column beside them to go to",
            clearance - out.restored
        );
    }
    out
}

/// Adds `count` particles on the `columns` of `lattice` that hold water, lowest own level under
/// the `video` volume's smoothed level first (see the module doc), with ids after the video's;
/// returns how many it laid (0 without such columns).
fn lay_back(
    water: &mut Placement,
    video: &ParticleSet,
    lattice: &ColumnLattice,
    columns: &HashSet<usize>,
    count: usize,
    spacing: f32,
) -> usize {
    let n = lattice.len();
    // Per column: particles, the top two heights, the top's velocity.
    let mut count_in = vec![0usize; n];
    let mut top = vec![(f32::MIN, f32::MIN, [0.0f32; 3]); n];
    for (x, v) in water.position.iter().zip(&water.velocity) {
        let c = lattice.column(x[0], x[1]);
        count_in[c] += 1;
        let t = &mut top[c];
        if x[2] > t.0 {
            *t = (x[2], t.0, *v);
        } else if x[2] > t.1 {
            t.1 = x[2];
        }
    }
    let smooth = lattice.smoothed(2.0).level_of(&video.position, 0.0);
    let s = f64::from(spacing);
    let base = -s / 2.0;
    let mut residual: Vec<Option<f64>> = (0..n)
        .map(|c| match smooth[c] {
            Some(l) if columns.contains(&c) && count_in[c] > 0 => Some(base + s * count_in[c] as f64 - f64::from(l)),
            _ => None,
        })
        .collect();
    let first_id = crate::ids::after(&video.id);
    for (laid, next_id) in (0..count).zip(first_id..) {
        let lowest = residual
            .iter()
            .enumerate()
            .filter_map(|(c, r)| r.map(|r| (c, r)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        let Some((c, _)) = lowest else { return laid };
        let (z, below, v) = top[c];
        let gap = if below > f32::MIN { z - below } else { spacing };
        let a = lattice.axis(c);
        let x = [a[0], a[1], z + gap];
        water.id.push(next_id);
        water.position.push(x);
        water.velocity.push(v);
        top[c] = (x[2], z, v);
        residual[c] = residual[c].map(|r| r + s);
    }
    count
}

/// A body's sample cubes (edge one spacing, centred on the samples) in its body frame, by
/// lattice cell.
struct SampleCells {
    position: Vector3<f64>,
    orientation: nalgebra::UnitQuaternion<f64>,
    spacing: f64,
    /// The lattice's offset from the body frame's origin, per axis (0 or ½ spacing).
    shift: Vector3<f64>,
    cells: HashSet<[i64; 3]>,
}

impl SampleCells {
    fn of(body: &RigidBody, spacing: f64) -> Self {
        let first = body.offsets.first().copied().unwrap_or_else(Vector3::zeros);
        let shift = first.map(|o| o - (o / spacing).round() * spacing);
        let cell = |q: &Vector3<f64>| [0, 1, 2].map(|a| ((q[a] - shift[a]) / spacing).round() as i64);
        let cells = body.offsets.iter().map(cell).collect();
        Self { position: body.position, orientation: body.orientation, spacing, shift, cells }
    }

    /// Whether `x` (world) lies in one of the cubes.
    fn holds(&self, x: &[f32; 3]) -> bool {
        let q = self.orientation.inverse()
            * (Vector3::new(f64::from(x[0]), f64::from(x[1]), f64::from(x[2])) - self.position);
        let cell = [0, 1, 2].map(|a| ((q[a] - self.shift[a]) / self.spacing).round() as i64);
        self.cells.contains(&cell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::solid::Shape;

    /// A flat 60×60 px pool, 3 px columns of particles 3 px apart up to z = −1.5 (its surface
    /// at 0), with a 30×30×18 px box turned 10° about z, centred at (31, 29, z).
    fn pool_and_box(z: f64) -> (ParticleSet, RigidBody) {
        let mut position = Vec::new();
        for j in 0..20 {
            for i in 0..20 {
                for k in 0..12 {
                    position.push([1.5 + 3.0 * i as f32, 1.5 + 3.0 * j as f32, -1.5 - 3.0 * k as f32]);
                }
            }
        }
        let n = position.len();
        let volume =
            ParticleSet { id: (0..n as u32).collect(), position, velocity: vec![[0.0; 3]; n], ..Default::default() };
        let solid = crate::sim::solid::SolidSpec {
            orientation_deg: [0.0, 0.0, 10.0],
            ..crate::sim::solid::SolidSpec::at_rest(Shape::Box { size: [30.0, 30.0, 18.0] }, 0.5, [31.0, 29.0, z])
        };
        (volume, RigidBody::sample(&solid, 3.0, 1000.0, 1.0))
    }

    #[test]
    fn the_solid_takes_the_water_its_cubes_hold_and_the_clearance_is_laid_back_beside_it() {
        let (volume, body) = pool_and_box(0.0);
        let placed = place(&volume, std::slice::from_ref(&body), 3.0, 24.0);
        // The box's samples fill it exactly (30 and 18 are multiples of 3): the particles it
        // displaces are those inside the box itself, counted from its shape.
        let (yaw, c) = (10f64.to_radians(), [31.0, 29.0, 0.0]);
        let inside = |x: &[f32; 3]| {
            let (dx, dy, dz) = (f64::from(x[0]) - c[0], f64::from(x[1]) - c[1], f64::from(x[2]) - c[2]);
            let (u, v) = (dx * yaw.cos() + dy * yaw.sin(), -dx * yaw.sin() + dy * yaw.cos());
            u.abs() <= 15.0 && v.abs() <= 15.0 && dz.abs() <= 9.0
        };
        let displaced = volume.position.iter().filter(|x| inside(x)).count();
        assert_eq!(placed.displaced, displaced);
        assert!(placed.cleared > displaced + 50, "the clearance took only {}", placed.cleared - displaced);
        assert_eq!(placed.restored, placed.cleared - displaced);
        assert_eq!(placed.position.len(), volume.len() - displaced, "the water is the pool's less the box's");
        // The laid-back particles stand clear of the box, beside it, one per column here (the
        // clearance is smaller than the ring), above the columns' tops, with new ids.
        let points = body.points();
        let laid = &placed.position[placed.position.len() - placed.restored..];
        let mut columns = HashSet::new();
        for x in laid {
            let near = points.iter().map(|q| (q[0] - x[0]).hypot(q[1] - x[1])).fold(f32::MAX, f32::min);
            assert!((3.0..24.0).contains(&near), "a laid-back particle {near} px from the box");
            assert!((x[2] - 1.5).abs() < 1e-4, "laid at z = {}", x[2]);
            assert!(columns.insert([x[0].to_bits(), x[1].to_bits()]), "two laid on the column at {x:?}");
        }
        let ids: HashSet<u32> = placed.id.iter().copied().collect();
        assert_eq!(ids.len(), placed.id.len());
    }

    #[test]
    fn the_clearance_fills_the_deepest_dip_beside_the_solid_first() {
        let (mut volume, body) = pool_and_box(0.0);
        // The column at (55.5, 28.5), 9 px beside the box, one particle short.
        let dip = volume.position.iter().position(|x| *x == [55.5, 28.5, -1.5]).unwrap();
        volume.position.remove(dip);
        volume.velocity.remove(dip);
        volume.id.remove(dip);
        let placed = place(&volume, std::slice::from_ref(&body), 3.0, 24.0);
        let first = volume.len() - placed.cleared;
        assert_eq!(placed.position[first], [55.5, 28.5, -1.5], "the first laid-back particle");
        assert!(placed.id[first] > *volume.id.iter().max().unwrap(), "new ids follow the video's");
    }

    #[test]
    fn without_columns_beside_the_solid_the_clearance_is_not_laid_back() {
        let (volume, body) = pool_and_box(0.0);
        let placed = place(&volume, std::slice::from_ref(&body), 3.0, 3.0);
        assert!(placed.cleared > placed.displaced);
        assert_eq!(placed.restored, 0);
        assert_eq!(placed.position.len(), volume.len() - placed.cleared);
    }

    #[test]
    fn a_solid_clear_of_the_water_takes_nothing() {
        let (volume, body) = pool_and_box(30.0);
        let placed = place(&volume, std::slice::from_ref(&body), 3.0, 24.0);
        assert_eq!((placed.cleared, placed.displaced, placed.restored), (0, 0, 0));
        assert_eq!(placed.position, volume.position);
    }
}

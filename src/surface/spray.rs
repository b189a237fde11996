//! The spray of a simulated state (the splashes of paper Fig. 12), for the exports: the
//! particles the correction's merge marks as splash (`correct.mode = "replace"`, §5.3), and any
//! fluid particle standing more than two spacings over its column's level by volume
//! ([`ColumnLattice::level_of`], the reading the coupling compares surfaces by; the region of
//! interest takes spray by the same two spacings, `sim::region`). A particle resting on the
//! surface is not spray, one thrown clear of it is, whichever mode ran.

use crate::artifact::{ParticleKind, ParticleSet};
use crate::sim::columns::ColumnLattice;

/// The positions of the spray of `state`, whose particles sit `spacing` apart.
pub fn spray_of(state: &ParticleSet, spacing: f32) -> Vec<[f32; 3]> {
    let kind = |i: usize| state.kind.as_ref().map_or(ParticleKind::Fluid, |k| k[i]);
    let water: Vec<usize> = (0..state.len()).filter(|&i| kind(i) != ParticleKind::Solid).collect();
    let points: Vec<[f32; 3]> = water.iter().map(|&i| state.position[i]).collect();
    let Some(lattice) = ColumnLattice::of(&points, spacing) else { return Vec::new() };
    // The level by volume counts from the lowest layer.
    let bed = points.iter().map(|p| p[2]).fold(f32::INFINITY, f32::min);
    let level = lattice.level_of(&points, bed);
    water
        .iter()
        .zip(&points)
        .filter(|&(&i, p)| {
            kind(i) == ParticleKind::Splash
                || level[lattice.column(p[0], p[1])].is_some_and(|l| p[2] > l + 2.0 * spacing)
        })
        .map(|(_, p)| *p)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn particles_thrown_clear_of_the_surface_are_spray_and_the_surface_is_not() {
        let s = 3.0;
        // Water 5 layers deep over 10 × 10 columns, a solid's sample in it, three drops over it.
        let mut position = Vec::new();
        for k in 0..5 {
            for j in 0..10 {
                for i in 0..10 {
                    position.push([i as f32 * s, j as f32 * s, k as f32 * s]);
                }
            }
        }
        let water = position.len();
        // Over column (4, 4), whose top layer is at 12 and level by volume 13.5 (and about 3 px
        // more from the drops spread over it): 15 px over the top layer is spray, 2 px is not;
        // 12 px over a corner column is.
        let drops = [[12.0, 12.0, 12.0 + 5.0 * s], [12.0, 12.0, 14.0], [27.0, 27.0, 12.0 + 4.0 * s]];
        position.extend(drops);
        position.push([15.0, 15.0, 30.0]); // a solid's sample, high up: not water
        let mut kind = vec![ParticleKind::Fluid; position.len()];
        kind[water + 3] = ParticleKind::Solid;
        // A particle the merge marked as splash is spray wherever it is.
        kind[0] = ParticleKind::Splash;
        let n = position.len();
        let state = ParticleSet {
            id: (0..n as u32).collect(),
            velocity: vec![[0.0; 3]; n],
            position: position.clone(),
            kind: Some(kind),
            ..Default::default()
        };
        let spray = spray_of(&state, s);
        assert_eq!(spray, vec![position[0], drops[0], drops[2]]);
        // Without kinds (a state logged without them) only the geometry counts.
        let plain = ParticleSet { kind: None, ..state };
        assert_eq!(spray_of(&plain, s), vec![drops[0], drops[2], [15.0, 15.0, 30.0]]);
    }
}

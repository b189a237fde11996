//! The particle ids of a run: one scheme for every particle set the simulation and the coupling
//! log (`/recon/volume`, `/sph/state`, `/correct/state`, `/sph/solid/<name>`). An id names one
//! particle from frame to frame, so a viewer can follow it and a diff can match it.
//!
//! | ids | particles |
//! |---|---|
//! | 0 … 2³⁰ − 1 | the fluid: a volume's particles by index, then the water a run adds (laid back beside the solids, entering the region of interest, added by the merge), each after the largest id of the set it joins |
//! | 2³⁰ … 2³¹ − 1 | the region of interest's prescribed band: its particle k is 2³⁰ + k |
//! | 2³¹ + 2²⁰·b + k | sample k of solid b, as logged beside the water (the fluid never holds them) |

/// The first id of the prescribed band; fluid ids lie below it.
pub const PRESCRIBED_BASE: u32 = 1 << 30;

/// The first id of the solids' samples.
pub const SOLID_BASE: u32 = 1 << 31;

/// Samples one solid's ids can name.
pub const SAMPLES_PER_SOLID: u32 = 1 << 20;

/// Solids the ids can name.
pub const MAX_SOLIDS: u32 = 1 << 11;

/// Whether `id` is a fluid particle's.
pub fn is_fluid(id: u32) -> bool {
    id < PRESCRIBED_BASE
}

/// The id of the band's particle `k`.
pub fn prescribed(k: usize) -> u32 {
    PRESCRIBED_BASE + k as u32
}

/// The band index of a prescribed particle's id (none for any other).
pub fn prescribed_index(id: u32) -> Option<usize> {
    (PRESCRIBED_BASE..SOLID_BASE).contains(&id).then(|| (id - PRESCRIBED_BASE) as usize)
}

/// The id of sample `k` of solid `body`.
pub fn solid_sample(body: usize, k: usize) -> u32 {
    assert!(body < MAX_SOLIDS as usize && k < SAMPLES_PER_SOLID as usize, "solid {body}, sample {k}: beyond the ids");
    SOLID_BASE | ((body as u32) << 20) | k as u32
}

/// The first id for water added to a set holding `ids`: after the largest (0 for none).
pub fn after(ids: &[u32]) -> u32 {
    ids.iter().max().map_or(0, |m| m + 1)
}

/// The fluid id after `id`, wrapping within the fluid's range (a run adding more than 2³⁰
/// particles in all reuses them: about 10⁶ frames of a solid crossing fresh water at the demo's
/// size).
pub fn next_fluid(id: u32) -> u32 {
    (id + 1) % PRESCRIBED_BASE
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three ranges do not overlap, and each id reads back as what it was made for.
    #[test]
    fn the_ranges_are_disjoint_and_read_back() {
        let last_fluid = PRESCRIBED_BASE - 1;
        assert!(is_fluid(last_fluid) && !is_fluid(prescribed(0)) && prescribed_index(last_fluid).is_none());
        assert_eq!(prescribed_index(prescribed(12_345)), Some(12_345));
        let first_sample = solid_sample(0, 0);
        assert!(!is_fluid(first_sample) && prescribed_index(first_sample).is_none());
        assert!(prescribed(SOLID_BASE as usize - PRESCRIBED_BASE as usize - 1) < first_sample);
        // Solid b's last sample lies below solid b + 1's first.
        assert!(solid_sample(3, SAMPLES_PER_SOLID as usize - 1) < solid_sample(4, 0));
        assert_eq!(solid_sample(MAX_SOLIDS as usize - 1, SAMPLES_PER_SOLID as usize - 1), u32::MAX);
        assert_eq!(next_fluid(last_fluid), 0);
        assert_eq!(after(&[]), 0);
        assert_eq!(after(&[4, 9, 2]), 10);
    }
}

//! Classification and merge of the SPH particles with the next frame's video particles (paper
//! §5.3, Fig. 10), after ICP has aligned them.
//!
//! Pairs closer than `match_radius` are matched one to one, nearest first (ties to the lower
//! indices), comparing the SPH positions with `aligned`, the video positions moved by ICP; a
//! matched pair becomes one particle at the video's own position (the data, so the correction
//! anchors the simulation to the video and ICP transforms do not accumulate from frame to frame)
//! with the mean velocity and acceleration (the paper's), or the video's
//! (`correct.merged_velocity`), keeping the SPH id. Measured on 24 frames of eq. 1 waves
//! without solids, the prediction one frame on: 176×144, 0.275 px RMS with the mean and 0.290
//! with the video's; 72×48, 0.112 and 0.105 (no motion: 0.571 and 0.189). The splash test measures the
//! distance to the video particles where they will be (their own positions), so no splash
//! particle is kept on top of one. An unmatched SPH particle nearer than
//! `splash_threshold` to any video particle is dropped (the video's particle there replaces
//! it); one farther away is kept as splash. Unmatched video particles are added with new ids.
//! Solid particles never enter: the caller passes the fluid and splash particles only.

use rayon::prelude::*;

use crate::artifact::{ParticleKind, ParticleSet};
use crate::sim::grid::{NeighbourGrid, bounds, clear_of};

/// How many particles went where.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MergeCounts {
    pub matched: usize,
    pub dropped: usize,
    pub added: usize,
    pub splash: usize,
}

fn d2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

/// Merges `sph` (fluid and splash particles) with `video` (the next frame's volume), matched
/// at the `aligned` video positions (one per video particle); a matched pair takes the video's
/// velocity and acceleration with `video_velocity`, else the pair's mean. Also returns the
/// indices of the dropped SPH particles.
pub fn merge(
    sph: &ParticleSet,
    video: &ParticleSet,
    aligned: &[[f32; 3]],
    match_radius: f32,
    splash_threshold: f32,
    video_velocity: bool,
) -> (ParticleSet, MergeCounts, Vec<usize>) {
    assert_eq!(aligned.len(), video.len(), "one aligned position per video particle");
    let (lo, hi) = bounds(sph.position.iter().chain(aligned));
    let mut near = NeighbourGrid::new(match_radius.max(1e-6), lo, hi);
    near.build(aligned);
    // Candidate pairs within the match radius, nearest first.
    let r2 = match_radius * match_radius;
    // The keys (distance, SPH index, video index) are unique, so the order is total and the
    // parallel collection and sort give one result whatever the thread count.
    let mut pairs: Vec<(f32, u32, u32)> = sph
        .position
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, &x)| {
            let mut near_pairs = Vec::new();
            near.for_each_near(x, |slot| {
                let j = near.particle(slot);
                let d = d2(x, aligned[j]);
                if d <= r2 {
                    near_pairs.push((d, i as u32, j as u32));
                }
            });
            near_pairs
        })
        .collect();
    pairs.par_sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let (mut sph_match, mut video_used) = (vec![None; sph.len()], vec![false; video.len()]);
    for (_, i, j) in pairs {
        if sph_match[i as usize].is_none() && !video_used[j as usize] {
            sph_match[i as usize] = Some(j as usize);
            video_used[j as usize] = true;
        }
    }
    // Unmatched SPH particles at least the splash threshold from every video particle.
    let unmatched: Vec<usize> = (0..sph.len()).filter(|&i| sph_match[i].is_none()).collect();
    let at: Vec<[f32; 3]> = unmatched.iter().map(|&i| sph.position[i]).collect();
    let mut splash = vec![false; sph.len()];
    clear_of(&video.position, &at, splash_threshold.max(1e-6)).into_iter().for_each(|k| splash[unmatched[k]] = true);
    let zero = [0.0f32; 3];
    let acc = |set: &ParticleSet, i: usize| set.acceleration.as_ref().map_or(zero, |a| a[i]);
    let mut out = ParticleSet { acceleration: Some(Vec::new()), kind: Some(Vec::new()), ..Default::default() };
    let mut counts = MergeCounts::default();
    let mut dropped = Vec::new();
    let push = |out: &mut ParticleSet, id: u32, x: [f32; 3], v: [f32; 3], a: [f32; 3], k: ParticleKind| {
        out.id.push(id);
        out.position.push(x);
        out.velocity.push(v);
        out.acceleration.as_mut().expect("set").push(a);
        out.kind.as_mut().expect("set").push(k);
    };
    let mean = |a: [f32; 3], b: [f32; 3]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])];
    for (i, matched) in sph_match.iter().enumerate() {
        match *matched {
            Some(j) => {
                counts.matched += 1;
                let (v, a) = if video_velocity {
                    (video.velocity[j], acc(video, j))
                } else {
                    (mean(sph.velocity[i], video.velocity[j]), mean(acc(sph, i), acc(video, j)))
                };
                push(&mut out, sph.id[i], video.position[j], v, a, ParticleKind::Fluid);
            }
            None => {
                if !splash[i] {
                    counts.dropped += 1;
                    dropped.push(i);
                } else {
                    counts.splash += 1;
                    push(&mut out, sph.id[i], sph.position[i], sph.velocity[i], acc(sph, i), ParticleKind::Splash);
                }
            }
        }
    }
    let first_new_id = crate::ids::after(&sph.id);
    for (n, j) in (0..video.len()).filter(|&j| !video_used[j]).enumerate() {
        counts.added += 1;
        push(
            &mut out,
            first_new_id + n as u32,
            video.position[j],
            video.velocity[j],
            acc(video, j),
            ParticleKind::Fluid,
        );
    }
    (out, counts, dropped)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(nx: usize, ny: usize, z: f32, v: [f32; 3]) -> ParticleSet {
        let position: Vec<[f32; 3]> = (0..nx * ny).map(|i| [3.0 * (i % nx) as f32, 3.0 * (i / nx) as f32, z]).collect();
        let n = position.len();
        ParticleSet {
            id: (0..n as u32).collect(),
            position,
            velocity: vec![v; n],
            acceleration: Some(vec![[0.0; 3]; n]),
            ..Default::default()
        }
    }

    #[test]
    fn a_moved_patch_matches_one_to_one() {
        let sph = layer(10, 10, 0.0, [2.0, 0.0, 0.0]);
        let mut video = layer(10, 10, 0.0, [0.0, 0.0, 4.0]);
        video.position.iter_mut().for_each(|p| p[0] += 0.5);
        let (out, c, _) = merge(&sph, &video, &video.position, 1.5, 3.0, false);
        assert_eq!(c, MergeCounts { matched: 100, dropped: 0, added: 0, splash: 0 });
        assert_eq!(out.position, video.position);
        assert!(out.velocity.iter().all(|v| *v == [1.0, 0.0, 2.0]));
        assert_eq!(out.id, sph.id);
        // With the video's velocity, the pairs take it whole.
        let (out, _, _) = merge(&sph, &video, &video.position, 1.5, 3.0, true);
        assert!(out.velocity.iter().all(|v| *v == [0.0, 0.0, 4.0]));
    }

    #[test]
    fn splash_is_kept_and_a_vanished_region_is_dropped_and_new_water_added() {
        let mut sph = layer(10, 10, 0.0, [0.0; 3]);
        // Three drops high above the water: splash.
        for (k, x) in [[3.0, 3.0, 12.0], [6.0, 3.0, 14.0], [9.0, 9.0, 20.0]].into_iter().enumerate() {
            sph.id.push(1000 + k as u32);
            sph.position.push(x);
            sph.velocity.push([0.0, 0.0, 5.0]);
            sph.acceleration.as_mut().unwrap().push([0.0; 3]);
        }
        // The video lacks the first row of the SPH layer but has a row beyond its last.
        let mut video = layer(10, 10, 0.0, [0.0; 3]);
        video.position.iter_mut().for_each(|p| p[1] += 3.0);
        let (out, c, dropped) = merge(&sph, &video, &video.position, 1.5, 4.0, false);
        assert_eq!(dropped, (0..10).collect::<Vec<_>>(), "the first row");
        assert_eq!(c, MergeCounts { matched: 90, dropped: 10, added: 10, splash: 3 });
        let kinds = out.kind.as_ref().unwrap();
        assert_eq!(kinds.iter().filter(|k| **k == ParticleKind::Splash).count(), 3);
        assert_eq!(out.len(), 103);
        // New ids do not collide with the SPH's.
        let mut ids = out.id.clone();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), out.len());
    }
}

//! Ring waves from a sphere dropped into still water travel at the linear dispersion
//! relation's phase speed, c² = (g/k)·tanh(k·d) (Airy; Lamb 1932 §228): each zero crossing of
//! the rings' azimuthal mean level is tracked outward, its local wavelength read from the
//! crossings beside it, and the distance it travels set against ∫ c(λ(t)) dt.

use super::common::still_tank;
use vsph::sim::columns::ColumnLattice;
use vsph::sim::fluid::Fluid;
use vsph::sim::solid::{RigidBody, Shape, SolidSpec};

const S: f64 = 3.0;

/// The rise of the columns' level over `still`, averaged over rings one spacing wide about
/// `centre` (ring b holds the columns at b·s ≤ r < (b + 1)·s), then smoothed by a Gaussian of
/// 1.5 rings.
fn ring_profile(fluid: &Fluid, lattice: &ColumnLattice, centre: f64, still: f64, rings: usize) -> Vec<f64> {
    let (mut sum, mut count) = (vec![0.0; rings], vec![0usize; rings]);
    for (c, level) in lattice.level_of(&fluid.state.position, 0.0).into_iter().enumerate() {
        let a = lattice.axis(c);
        let b = ((f64::from(a[0]) - centre).hypot(f64::from(a[1]) - centre) / S) as usize;
        if let (true, Some(level)) = (b < rings, level) {
            sum[b] += f64::from(level) - still;
            count[b] += 1;
        }
    }
    let mean: Vec<f64> = sum.iter().zip(&count).map(|(s, &n)| if n > 0 { s / n as f64 } else { 0.0 }).collect();
    let weight: Vec<f64> = (-4i32..=4).map(|i| (-0.5 * (f64::from(i) / 1.5).powi(2)).exp()).collect();
    (0..rings)
        .map(|b| {
            let (mut s, mut w) = (0.0, 0.0);
            for (i, wi) in (-4i32..=4).zip(&weight) {
                if let Some(m) = b.checked_add_signed(i as isize).and_then(|j| mean.get(j)) {
                    s += wi * m;
                    w += wi;
                }
            }
            s / w
        })
        .collect()
}

/// The zero crossings of `profile` between rings `lo` and `hi`, inner to outer, as (radius,
/// whether the lobe inside is a crest): only between lobes whose peak exceeds `threshold`
/// (lobes of one sign separated by a lesser lobe are one), at the last sign change before the
/// outer lobe's peak, interpolated linearly.
fn crossings(profile: &[f64], lo: usize, hi: usize, threshold: f64) -> Vec<(f64, bool)> {
    // (is a crest, peak ring) of each lobe.
    let mut lobes: Vec<(bool, usize)> = Vec::new();
    let mut b = lo;
    while b < hi {
        let crest = profile[b] > 0.0;
        let mut end = b;
        while end < hi && (profile[end] > 0.0) == crest {
            end += 1;
        }
        let peak = (b..end).max_by(|&i, &j| profile[i].abs().total_cmp(&profile[j].abs())).expect("a ring");
        if profile[peak].abs() > threshold {
            match lobes.last_mut() {
                Some(last) if last.0 == crest => {
                    if profile[peak].abs() > profile[last.1].abs() {
                        last.1 = peak;
                    }
                }
                _ => lobes.push((crest, peak)),
            }
        }
        b = end;
    }
    lobes
        .windows(2)
        .filter_map(|w| {
            let (inner, outer) = (w[0], w[1]);
            (inner.1 + 1..=outer.1)
                .rev()
                .find(|&i| (profile[i - 1] > 0.0) == inner.0 && (profile[i] > 0.0) != inner.0)
                .map(|i| {
                    let (a, b) = (profile[i - 1], profile[i]);
                    ((i as f64 - 0.5 + a / (a - b)) * S, inner.0)
                })
        })
        .collect()
}

/// One zero crossing followed from sample to sample: (time, radius, local wavelength; NaN
/// while it is the innermost).
struct Track {
    crest_inside: bool,
    points: Vec<(f64, f64, f64)>,
}

/// Links each sample's crossings to the tracks of the sample before (the nearest of the same
/// kind within 4 px), and reads a crossing's local wavelength as the distance between the
/// crossings either side of it (twice the distance to the inner one for the outermost).
fn tracks(samples: &[(f64, Vec<(f64, bool)>)]) -> Vec<Track> {
    let mut all: Vec<(Track, usize)> = Vec::new();
    for (n, (t, cs)) in samples.iter().enumerate() {
        for (j, &(r, crest)) in cs.iter().enumerate() {
            let lambda = match (j.checked_sub(1).map(|i| cs[i].0), cs.get(j + 1).map(|c| c.0)) {
                (Some(inner), Some(outer)) => outer - inner,
                (Some(inner), None) => 2.0 * (r - inner),
                _ => f64::NAN,
            };
            let near = all
                .iter_mut()
                .filter(|(tr, last)| tr.crest_inside == crest && *last + 1 == n)
                .map(|(tr, last)| ((tr.points.last().expect("a point").1 - r).abs(), tr, last))
                .filter(|(d, ..)| *d < 4.0)
                .min_by(|a, b| a.0.total_cmp(&b.0));
            match near {
                Some((_, tr, last)) => {
                    tr.points.push((*t, r, lambda));
                    *last = n;
                }
                None => all.push((Track { crest_inside: crest, points: vec![(*t, r, lambda)] }, n)),
            }
        }
    }
    all.into_iter().map(|(t, _)| t).collect()
}

/// Airy's phase speed [px/s] of a wave `lambda` px long over water `depth` px deep.
fn airy_speed(lambda: f64, depth: f64, g: f64) -> f64 {
    let k = std::f64::consts::TAU / lambda;
    (g / k * (k * depth).tanh()).sqrt()
}

/// A sphere `radius` px across of the water's density dropped with its bottom 10 px above still
/// water (top layer 16.5 px over the bed) in a tank `n` columns square under a kernel support of
/// `support` spacings, followed for `seconds`: every crossing track that travels at least 30 px
/// between 3 sphere radii out and 8 rings short of the wall, as (distance travelled, distance
/// ∫ c dt that Airy's speed at its wavelength predicts, its mean wavelength).
fn rings(n: usize, radius: f64, support: f32, seconds: f64) -> Vec<(f64, f64, f64)> {
    let (mut fluid, lattice) = still_tank(n, 16.5, support);
    let g = -f64::from(fluid.params.gravity[2]);
    let still_level = lattice.level_of(&fluid.state.position, 0.0);
    let still = still_level.iter().map(|l| f64::from(l.expect("water"))).sum::<f64>() / still_level.len() as f64;
    let depth = still + S / 2.0;
    let centre = n as f64 * S / 2.0;
    let rock = SolidSpec::at_rest(Shape::Sphere { radius }, 1.0, [centre, centre, still + 10.0 + radius]);
    let mass = fluid.params.mass;
    fluid.bodies.push(RigidBody::sample(&rock, S, 1000.0, mass));
    let rings = n / 2;
    let (lo, hi) = ((3.0 * radius / S).ceil() as usize, rings - 8);
    let mut samples = Vec::new();
    for step in 1..=(seconds * 1000.0).round() as usize {
        fluid.step(0.001);
        if step % 10 == 0 {
            let profile = ring_profile(&fluid, &lattice, centre, still, rings);
            samples.push((step as f64 * 0.001, crossings(&profile, lo, hi, 0.05)));
        }
    }
    tracks(&samples)
        .into_iter()
        .filter_map(|t| {
            let points: Vec<_> = t.points.iter().copied().filter(|p| p.2.is_finite()).collect();
            let (&first, &last) = (points.first()?, points.last()?);
            if points.len() < 20 {
                return None;
            }
            let travelled = last.1 - first.1;
            let predicted: f64 = points
                .windows(2)
                .map(|w| (w[1].0 - w[0].0) * (airy_speed(w[0].2, depth, g) + airy_speed(w[1].2, depth, g)) / 2.0)
                .sum();
            let wavelength = points.iter().map(|p| p.2).sum::<f64>() / points.len() as f64;
            eprintln!(
                "{} inside: t {:.2}–{:.2} s, r {:.0}–{:.0} px, λ {wavelength:.0} px: travelled {travelled:.0} px, Airy {predicted:.0} ({:.3})",
                if t.crest_inside { "crest" } else { "trough" },
                first.0,
                last.0,
                first.1,
                last.1,
                travelled / predicted
            );
            (travelled >= 30.0).then_some((travelled, predicted, wavelength))
        })
        .collect()
}

/// The track that travels farthest, as (travelled, Airy's prediction, mean wavelength).
fn farthest(found: &[(f64, f64, f64)]) -> (f64, f64, f64) {
    *found.iter().max_by(|a, b| a.0.total_cmp(&b.0)).expect("a crossing tracked over 30 px")
}

/// Measured (2026-12-21, a 15 px sphere of ρ₀ in a 450 px tank, water 19.5 px deep by volume,
/// the default kernel support of 2 spacings and ν = 80 px²/s): the leading trough's outer
/// crossing travels from r = 93 to 193 px in 0.83 s, 100 px where Airy's speed at its
/// wavelength (104 px on average, growing as the rings disperse) gives 96 (1.04 ×); two shorter
/// tracks, 22 and 32 px, give 0.97 and 1.24 ×. Under a support of 2.5 spacings the rings are
/// weaker and their crossings are followed over 42–44 px only (0.81 and 0.94 ×). Asserted: a
/// crossing followed over at least 0.9 of its wavelength, within −5 % and +15 % of Airy's
/// (the default's waves run fast: docs/limitations.md).
#[test]
fn slow_a_dropped_sphere_s_rings_travel_at_airys_speed() {
    let (travelled, airy, wavelength) = farthest(&rings(150, 15.0, 2.0, 1.9));
    assert!(travelled >= 0.9 * wavelength, "the farthest crossing travelled {travelled:.0} px, λ {wavelength:.0} px");
    let ratio = travelled / airy;
    assert!((0.95..=1.15).contains(&ratio), "{travelled:.0} px travelled where Airy's speed gives {airy:.0}");
}

/// The same drop in an 810 px tank, followed for 3.2 s: measured (2026-12-21) the leading
/// trough's outer crossing from r = 94 to 281 px (1.5 of its mean wavelength, 123 px), 187 px
/// where Airy's speed gives 155 (1.20 ×): 145 px/s, beyond even the long-wave limit √(g·d) =
/// 138 px/s. Asserted: a crossing over at least 1.4 wavelengths, within 0.9–1.3 × Airy's.
#[test]
#[ignore = "the full-scale measurement: an 810 px tank, about 5 minutes on 2 cores"]
fn a_dropped_sphere_s_rings_over_one_and_a_half_wavelengths() {
    let (travelled, airy, wavelength) = farthest(&rings(270, 15.0, 2.0, 3.2));
    assert!(travelled >= 1.4 * wavelength, "the farthest crossing travelled {travelled:.0} px, λ {wavelength:.0} px");
    let ratio = travelled / airy;
    assert!((0.9..=1.3).contains(&ratio), "{travelled:.0} px travelled where Airy's speed gives {airy:.0}");
}

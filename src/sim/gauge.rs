//! Water gauges for the coupling's diagnostics (paper §5.2–5.3): the height of the free surface
//! over a vertical axis, the level of the water around a solid, and the fraction of a solid's
//! volume below a level (Archimedes: a floating solid of relative density ρ_s/ρ₀ has that
//! fraction submerged).
//!
//! The surface over an axis is the highest particle centre within one spacing 2R of the axis
//! horizontally, plus R (the particle's own extent). Taking the highest particle of a 2R×2R cell
//! instead fails on simulated water: its top layer is not aligned with the cells, so a cell
//! often holds no top particle (on a still tank: 34.9 px from the cells, 35.7 px from the disc).
//! Both read the top layer, which in WCSPH sits lower than the water's volume would put it; the
//! level by volume ([`SurfaceGauge::ring_volume_level`]) read 36.1–37.0 px on the same tank, the
//! tank's particle count 36.2–36.8 px (tests/suite/sph_solids.rs, measured). Buoyancy answers to the
//! volume, so a solid's draft is measured against that level.

use std::collections::HashMap;

/// Particles binned by horizontal cells of one spacing, for surface heights over an axis.
pub struct SurfaceGauge<'a> {
    points: &'a [[f32; 3]],
    spacing: f32,
    cells: HashMap<(i32, i32), Vec<u32>>,
}

impl<'a> SurfaceGauge<'a> {
    /// A gauge over `points` (fluid particles only) of spacing 2R = `spacing`.
    pub fn new(points: &'a [[f32; 3]], spacing: f32) -> Self {
        let mut cells: HashMap<(i32, i32), Vec<u32>> = HashMap::new();
        for (i, p) in points.iter().enumerate() {
            cells.entry(Self::cell(p[0], p[1], spacing)).or_default().push(i as u32);
        }
        Self { points, spacing, cells }
    }

    fn cell(x: f32, y: f32, spacing: f32) -> (i32, i32) {
        ((x / spacing).floor() as i32, (y / spacing).floor() as i32)
    }

    /// The surface height over the vertical axis through (x, y): the highest particle within
    /// one spacing horizontally, plus R; `None` where there is no water.
    pub fn height(&self, x: f32, y: f32) -> Option<f32> {
        let s = self.spacing;
        let (cx, cy) = Self::cell(x, y, s);
        let mut top: Option<f32> = None;
        for i in cx - 1..=cx + 1 {
            for j in cy - 1..=cy + 1 {
                for &k in self.cells.get(&(i, j)).map_or(&[][..], Vec::as_slice) {
                    let p = self.points[k as usize];
                    if (p[0] - x).hypot(p[1] - y) <= s {
                        top = Some(top.map_or(p[2], |t| t.max(p[2])));
                    }
                }
            }
        }
        top.map(|t| t + s / 2.0)
    }

    /// The axes of a ring around `centre` (horizontal) from `inner` to `outer` \[px\], on a
    /// lattice of one spacing centred on `centre`.
    fn ring(&self, centre: [f32; 2], inner: f32, outer: f32) -> Vec<[f32; 2]> {
        let s = self.spacing;
        let n = (outer / s).ceil() as i32;
        let mut axes = Vec::new();
        for j in -n..=n {
            for i in -n..=n {
                let (dx, dy) = (i as f32 * s, j as f32 * s);
                let r = dx.hypot(dy);
                if r >= inner && r <= outer {
                    axes.push([centre[0] + dx, centre[1] + dy]);
                }
            }
        }
        axes
    }

    /// The mean surface height over the axes of a ring around `centre` (see [`Self::ring`]);
    /// `None` if no axis of the ring has water.
    pub fn ring_level(&self, centre: [f32; 2], inner: f32, outer: f32) -> Option<f32> {
        let heights: Vec<f32> =
            self.ring(centre, inner, outer).iter().filter_map(|a| self.height(a[0], a[1])).collect();
        (!heights.is_empty())
            .then(|| (heights.iter().map(|&h| f64::from(h)).sum::<f64>() / heights.len() as f64) as f32)
    }

    /// The level of the water in the same ring by its volume: a reference height `depth` below
    /// the ring's surface height plus the volume of the water above it per area, each particle
    /// a slab of one spacing centred on it, over the ring's 2R×2R cells. Unlike the surface
    /// height it does not depend on how the top layer is arranged; `depth` a few layers keeps it
    /// clear of the compression of the deep water.
    pub fn ring_volume_level(&self, centre: [f32; 2], inner: f32, outer: f32, depth: f32) -> Option<f32> {
        let s = self.spacing;
        let axes = self.ring(centre, inner, outer);
        let reference = self.ring_level(centre, inner, outer)? - depth;
        let mut volume = 0.0f64;
        for a in &axes {
            let (cx, cy) = Self::cell(a[0], a[1], s);
            for i in cx - 1..=cx + 1 {
                for j in cy - 1..=cy + 1 {
                    for &k in self.cells.get(&(i, j)).map_or(&[][..], Vec::as_slice) {
                        let p = self.points[k as usize];
                        let (dx, dy) = (p[0] - a[0], p[1] - a[1]);
                        let inside = (-s / 2.0..s / 2.0).contains(&dx) && (-s / 2.0..s / 2.0).contains(&dy);
                        if inside {
                            volume += f64::from(((p[2] + s / 2.0 - reference) / s).clamp(0.0, 1.0));
                        }
                    }
                }
            }
        }
        Some(reference + (volume * f64::from(s) / axes.len() as f64) as f32)
    }
}

/// The fraction of a solid's volume below `level`: each sample stands for a cube of one spacing
/// centred on it, cut by the level.
pub fn submerged_fraction(samples: &[[f32; 3]], level: f32, spacing: f32) -> f32 {
    if samples.is_empty() {
        return 0.0;
    }
    let below: f32 = samples.iter().map(|p| ((level - (p[2] - spacing / 2.0)) / spacing).clamp(0.0, 1.0)).sum();
    below / samples.len() as f32
}

/// The horizontal reach of a solid's samples from its centre, plus R: the radius of the
/// vertical cylinder around it.
pub fn horizontal_reach(samples: &[[f32; 3]], centre: [f32; 2], spacing: f32) -> f32 {
    samples.iter().map(|p| (p[0] - centre[0]).hypot(p[1] - centre[1])).fold(0.0, f32::max) + spacing / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lattice_reads_its_top_plus_r_and_the_disc_finds_a_shifted_top() {
        // Columns at 3 px spacing, tops at z = 10 except one column shifted by half a cell.
        let mut pts = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                let (mut x, y) = (1.5 + 3.0 * i as f32, 1.5 + 3.0 * j as f32);
                if (i, j) == (5, 5) {
                    x += 1.4;
                }
                for k in 0..4 {
                    pts.push([x, y, 1.0 + 3.0 * k as f32]);
                }
            }
        }
        let g = SurfaceGauge::new(&pts, 3.0);
        assert_eq!(g.height(1.5, 1.5), Some(11.5));
        // The shifted column's own axis is empty in its cell, but the disc still sees water.
        assert_eq!(g.height(16.5, 16.5), Some(11.5));
        assert_eq!(g.height(-20.0, 0.0), None);
        assert_eq!(g.ring_level([15.0, 15.0], 3.0, 9.0), Some(11.5));
        // Four particles a column, slabs from −0.5 to 11.5 px: the same level by volume, from
        // any reference depth.
        for depth in [4.0, 7.0, 8.5] {
            let v = g.ring_volume_level([16.5, 16.5], 3.0, 9.0, depth).unwrap();
            assert!((v - 11.5).abs() < 1e-4, "depth {depth}: {v}");
        }
    }

    #[test]
    fn a_box_cut_at_mid_height_is_half_below() {
        let samples: Vec<[f32; 3]> = (0..4).map(|k| [0.0, 0.0, 1.5 + 3.0 * k as f32]).collect();
        assert!((submerged_fraction(&samples, 6.0, 3.0) - 0.5).abs() < 1e-6);
        assert_eq!(submerged_fraction(&samples, -1.0, 3.0), 0.0);
        assert_eq!(submerged_fraction(&samples, 40.0, 3.0), 1.0);
        assert!((horizontal_reach(&[[3.0, 4.0, 0.0]], [0.0, 0.0], 3.0) - 6.5).abs() < 1e-6);
    }
}

//! Particles on a prescribed path instead of their forces (the region of interest's band,
//! `sim::region`): the fluid moves every particle whose id is the band's
//! ([`crate::ids::prescribed_index`]) along the path of that index.

/// The band's particles on their path over one step of the video: particle k goes from
/// `from[k]` to `to[k]` as `progress` runs from 0 to 1, with `velocity[k]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Prescribed {
    pub from: Vec<[f32; 3]>,
    pub to: Vec<[f32; 3]>,
    pub velocity: Vec<[f32; 3]>,
    /// Share of the path run so far.
    pub progress: f32,
    /// Share of the path per second [1/s].
    pub rate: f32,
}

impl Prescribed {
    pub fn len(&self) -> usize {
        self.to.len()
    }

    pub fn is_empty(&self) -> bool {
        self.to.is_empty()
    }

    /// Where band particle k is now.
    pub fn position(&self, k: usize) -> [f32; 3] {
        let t = self.progress;
        let (a, b) = (self.from[k], self.to[k]);
        [0, 1, 2].map(|d| a[d] + t * (b[d] - a[d]))
    }
}

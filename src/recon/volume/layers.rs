//! How a column is divided into layers (`volume.layers`): the paper's lattice at spacing 2R
//! with a top particle on the surface, "even" layers from the bed to the surface, or
//! "hydrostatic" layers pre-compressed by [`Compression`]; the layer table that tabulates a
//! hydrostatic column's gaps once per frame; and the error diffusion that rounds the columns'
//! fractional gap counts so that any few neighbouring columns hold the water of their surface.

use crate::sim::compression::Compression;

/// How a column is divided into layers (the scene's `volume.layers`, converted with the
/// compression of its `[sph]` water in `stages::recon::layering`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Layering {
    Lattice,
    Even,
    Hydrostatic(Compression),
}

/// Particles per column for a surface `depth` above the bed at radius R: the layers
/// z_b + 2R·m ≤ s − R, and the top.
pub fn column_count(depth: f64, radius: f64) -> usize {
    if depth < radius { 1 } else { ((depth - radius) / (2.0 * radius)).floor() as usize + 2 }
}

impl Layering {
    /// The gaps between layers a column of `depth` holds, fractional: depth/2R, or for
    /// "hydrostatic" the compressed gaps from the surface down, the last one in part. For many
    /// columns, [`LayerTable::gaps`] tabulates the gaps once.
    pub fn gaps(&self, depth: f64, radius: f64) -> f64 {
        LayerTable::new(*self, radius, depth).gaps(depth)
    }
}

/// The layers of columns up to a given depth, counted from the top down. For "hydrostatic"
/// the gaps s(1 − δ(d)/κ) do not depend on the column (d is measured from its top), so they
/// are tabulated once, with one `powf` each, instead of once per column and use (at 352×288,
/// 11,232 columns of 21 particles: about 0.7 million `powf` a frame, measured as a quarter of
/// the volume stage). The table sums the gaps in the order a column's loop would, so that every
/// depth and count is the same to the bit.
#[derive(Clone, Debug)]
pub struct LayerTable {
    layers: Layering,
    radius: f64,
    /// "hydrostatic": the gaps, top down, and the depth below the top at which each begins
    /// (`below_top[k + 1] = below_top[k] + gap[k]`, one more entry than `gap`).
    gap: Vec<f64>,
    below_top: Vec<f64>,
}

/// Gaps tabulated past the deepest column: the error diffusion moves a column's whole count by
/// less than one gap.
const SPARE_GAPS: usize = 3;

impl LayerTable {
    /// The table for columns of depths up to `deepest` \[px\] at radius R.
    pub fn new(layers: Layering, radius: f64, deepest: f64) -> Self {
        let (mut gap, mut below_top) = (Vec::new(), vec![0.0]);
        if let Layering::Hydrostatic(eos) = layers {
            let spacing = 2.0 * radius;
            let mut d = 0.0;
            let mut spare = 0;
            while spare < SPARE_GAPS {
                spare += usize::from(d > deepest);
                let step = eos.layer_spacing(spacing, d + spacing / 2.0);
                gap.push(step);
                d += step;
                below_top.push(d);
            }
        }
        Self { layers, radius, gap, below_top }
    }

    /// The table for the depths above `bed` of the column tops `tops`.
    pub fn for_tops(layers: Layering, radius: f64, bed: f64, tops: impl Iterator<Item = f64>) -> Self {
        Self::new(layers, radius, tops.fold(0.0, |m, z| m.max(z - bed)))
    }

    /// The depth below the top of the lower end of the first `whole` gaps.
    fn depth_of(&self, whole: usize) -> f64 {
        *self.below_top.get(whole).unwrap_or_else(|| {
            panic!(
                "{whole} gaps asked of a layer table of {} (the deepest column's and {SPARE_GAPS} more)",
                self.gap.len()
            )
        })
    }

    /// [`Layering::gaps`] for a column of `depth` (at most the table's deepest and a gap).
    pub fn gaps(&self, depth: f64) -> f64 {
        let spacing = 2.0 * self.radius;
        match self.layers {
            Layering::Lattice | Layering::Even => depth / spacing,
            Layering::Hydrostatic(_) => {
                // The gaps that begin above the bottom: all but the last two are whole (the
                // bottom lies more than a gap below them), the last two are summed as a column's
                // loop sums them.
                let begun = self.below_top.partition_point(|&d| d < depth);
                assert!(begun < self.below_top.len(), "a column {depth} px deep is below the layer table");
                let whole = begun.saturating_sub(2);
                (whole..begun).fold(whole as f64, |g, k| g + ((depth - self.below_top[k]) / self.gap[k]).min(1.0))
            }
        }
    }

    /// The particle count of a column of `depth` and the spacing of its layers below the top
    /// (for "hydrostatic": the height of its top above the bed), the gaps rounded.
    pub fn column_layers(&self, depth: f64) -> (usize, f64) {
        match self.layers {
            Layering::Lattice => (column_count(depth, self.radius), 2.0 * self.radius),
            Layering::Even | Layering::Hydrostatic(_) => self.layers_of(depth, self.gaps(depth).round()),
        }
    }

    /// [`Self::column_layers`] for "even" and "hydrostatic" with `whole` gaps.
    pub(super) fn layers_of(&self, depth: f64, whole: f64) -> (usize, f64) {
        let spacing = 2.0 * self.radius;
        match self.layers {
            Layering::Hydrostatic(_) if whole < 1.0 => (1, depth),
            Layering::Hydrostatic(_) => (whole as usize + 1, self.depth_of(whole as usize)),
            _ if whole < 1.0 => (1, spacing),
            _ => (whole as usize + 1, depth / whole),
        }
    }

    /// Heights above the bed of the `n` particles of a column of `depth`, bottom up, into `out`
    /// (`param` from [`Self::column_layers`]); the top is on the surface but for "hydrostatic".
    pub(super) fn column_heights(&self, depth: f64, n: usize, param: f64, out: &mut Vec<f64>) {
        out.clear();
        match self.layers {
            Layering::Lattice | Layering::Even => {
                out.extend((0..n).map(|m| if m + 1 == n { depth } else { param * m as f64 }))
            }
            Layering::Hydrostatic(_) => out.extend((0..n).rev().map(|u| (param - self.depth_of(u)).max(0.0))),
        }
    }
}

/// Whole gap counts for `gaps` (row-major, `columns_x` per row) by error diffusion (Floyd &
/// Steinberg 1976): each column's rounding error is passed on to the columns not yet rounded
/// (7/16 to the next in the row, 3/16, 5/16 and 1/16 to the three below), so that the particle
/// count over any few columns matches the video's water. Rounding each column alone turns a
/// smooth surface into terraces a layer high whose errors do not average out: on the eq. 1
/// waves the volume's level by volume then lay 0.66 px RMS from the video's (measured).
pub(super) fn diffuse(gaps: &[f64], columns_x: usize) -> Vec<f64> {
    let mut carry = vec![0.0; gaps.len()];
    let mut whole = vec![0.0; gaps.len()];
    for c in 0..gaps.len() {
        let wanted = gaps[c] + carry[c];
        let w = wanted.round().max(0.0);
        whole[c] = w;
        let e = wanted - w;
        let (i, last) = (c % columns_x, c + columns_x >= gaps.len());
        let mut pass = |to: usize, share: f64| carry[to] += e * share;
        if i + 1 < columns_x {
            pass(c + 1, 7.0 / 16.0);
        }
        if !last {
            if i > 0 {
                pass(c + columns_x - 1, 3.0 / 16.0);
            }
            pass(c + columns_x, 5.0 / 16.0);
            if i + 1 < columns_x {
                pass(c + columns_x + 1, 1.0 / 16.0);
            }
        }
    }
    whole
}

//! Pixels that shading cannot explain (paper §4.1's limit: "shadow and reflection of water
//! surface"): sun glints, whitecap foam and deep shadow. They are found per frame, logged on
//! `/recon/mask` (plane `unexplained`), left out of the height solve (weight 0 in the global
//! method's data term, the frame's median grey in Tsai–Shah's) and filled there by the
//! solve's smoothness from their neighbours, so that neither the volume nor the flow takes
//! foam or a glint for height.
//!
//! A pixel is unexplained when a channel is clipped (≥ `saturated`), or its luma E lies more
//! than `bright` robust standard deviations above the frame's median (σ = 1.4826 · MAD), or
//! more than `dark` below it; the mask is then grown by `grow` pixels (a glint's halo and a
//! foam patch's edge are brighter than shading makes them too).

use crate::artifact::RgbImage;

/// How unexplained pixels are found (scene `[sfs]`'s `mask_*` keys).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaskParams {
    pub enabled: bool,
    /// A channel at or above this value is clipped [0–255].
    pub saturated: u8,
    /// Robust standard deviations above the median.
    pub bright: f64,
    /// Robust standard deviations below the median.
    pub dark: f64,
    /// Pixels the mask is grown by.
    pub grow: usize,
}

/// The median of `v` (empty: 0), by selection.
pub fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// The frame's median luma and robust standard deviation (1.4826 · MAD).
pub fn robust_spread(luma: &[f32]) -> (f32, f32) {
    let mut v = luma.to_vec();
    let m = median(&mut v);
    v.iter_mut().for_each(|x| *x = (*x - m).abs());
    (m, 1.4826 * median(&mut v))
}

/// The unexplained pixels of `img` whose luma is `luma`, row-major.
pub fn mask(img: &RgbImage, luma: &[f32], p: &MaskParams) -> Vec<bool> {
    let (w, h) = (img.width as usize, img.height as usize);
    if !p.enabled || luma.len() != w * h {
        return vec![false; w * h];
    }
    let (m, sd) = robust_spread(luma);
    let (hi, lo) = (m + (p.bright * f64::from(sd)) as f32, m - (p.dark * f64::from(sd)) as f32);
    let seed: Vec<bool> = img
        .data
        .chunks_exact(3)
        .zip(luma)
        .map(|(c, &e)| c.iter().any(|&v| v >= p.saturated) || (sd > 0.0 && (e > hi || e < lo)))
        .collect();
    grow(&seed, w, h, p.grow)
}

/// `seed` dilated by a (2g + 1)² square, separably.
fn grow(seed: &[bool], w: usize, h: usize, g: usize) -> Vec<bool> {
    if g == 0 {
        return seed.to_vec();
    }
    let mut rows = vec![false; w * h];
    for r in 0..h {
        for c in 0..w {
            let (a, b) = (c.saturating_sub(g), (c + g).min(w - 1));
            rows[r * w + c] = seed[r * w + a..=r * w + b].iter().any(|&s| s);
        }
    }
    let mut out = vec![false; w * h];
    for r in 0..h {
        let (a, b) = (r.saturating_sub(g), (r + g).min(h - 1));
        for c in 0..w {
            out[r * w + c] = (a..=b).any(|rr| rows[rr * w + c]);
        }
    }
    out
}

/// The data weights of the height solve: 0 on `mask`, 1 elsewhere.
pub fn weights(mask: &[bool]) -> Vec<f64> {
    mask.iter().map(|&m| if m { 0.0 } else { 1.0 }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipped_and_outlying_pixels_are_masked_and_grown() {
        let (w, h) = (9usize, 7usize);
        let mut grey = vec![100u8; w * h];
        // Gentle shading everywhere, a clipped glint at (3, 2), a dark hole at (6, 5).
        for (i, g) in grey.iter_mut().enumerate() {
            *g = 95 + (i % 5) as u8 * 2;
        }
        grey[2 * w + 3] = 255;
        grey[5 * w + 6] = 5;
        let img = RgbImage::from_grey(w as u32, h as u32, &grey);
        let luma = img.luma();
        let p = MaskParams { enabled: true, saturated: 250, bright: 5.0, dark: 5.0, grow: 1 };
        let m = mask(&img, &luma, &p);
        let brute = |r: usize, c: usize| {
            [(2usize, 3usize), (5, 6)].iter().any(|&(sr, sc)| r.abs_diff(sr) <= 1 && c.abs_diff(sc) <= 1)
        };
        for r in 0..h {
            for c in 0..w {
                assert_eq!(m[r * w + c], brute(r, c), "({r}, {c})");
            }
        }
        assert!(mask(&img, &luma, &MaskParams { enabled: false, ..p }).iter().all(|&x| !x));
    }
}

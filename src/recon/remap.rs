//! Colour remapping (paper §4.2, eq. 2–3): the height field shown in the video's own colours.
//!
//! Heights map linearly onto the frame's grey (luma, Y of YUV) range,
//! G = (h − h_min)(G_max − G_min)/(h_max − h_min) + G_min (eq. 2). A table from each grey value
//! to a colour of the frame is built from the frame itself: among the pixels of grey G, the one
//! whose colour c_i is most like its 8 neighbours, s_i = Σⱼ |c_i − c_j|² (eq. 3), gives G's colour
//! (ties to the first pixel in raster order). A grey value absent from the frame takes the
//! colour of the nearest present one. Output: `/recon/remap` (RawImage rgb8) and
//! `/recon/remap/stats` (mean absolute difference to the frame per channel, and the Pearson
//! correlation of the two luma images).

use rayon::prelude::*;

use crate::artifact::RgbImage;

fn grey_of(p: &[u8]) -> u8 {
    (0.299 * f32::from(p[0]) + 0.587 * f32::from(p[1]) + 0.114 * f32::from(p[2])).round().clamp(0.0, 255.0) as u8
}

/// Rows per parallel task of the table (a fixed cut, so the table is the same at any thread
/// count).
const ROWS_PER_TASK: usize = 16;

/// The best pixel found so far for each grey: (s_i, colour), the first in raster order on ties.
type Best = [Option<(u32, [u8; 3])>; 256];

/// The grey → colour table of `frame` (eq. 3), found in bands of rows in parallel and the bands'
/// tables merged in order.
pub fn colour_table(frame: &RgbImage) -> [Option<[u8; 3]>; 256] {
    let h = frame.height as usize;
    let bands: Vec<Best> = (0..h.div_ceil(ROWS_PER_TASK))
        .into_par_iter()
        .map(|b| band_table(frame, b * ROWS_PER_TASK..((b + 1) * ROWS_PER_TASK).min(h)))
        .collect();
    let mut best: Best = [None; 256];
    for band in bands {
        for (b, candidate) in best.iter_mut().zip(band) {
            if let Some((s, _)) = candidate
                && b.is_none_or(|(bs, _)| s < bs)
            {
                *b = candidate;
            }
        }
    }
    best.map(|b| b.map(|(_, c)| c))
}

/// [`colour_table`]'s candidates among the pixels of `rows`.
fn band_table(frame: &RgbImage, rows: std::ops::Range<usize>) -> Best {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let data = &frame.data;
    let mut best: Best = [None; 256];
    let sq = |a: usize, b: usize| -> u32 { (0..3).map(|k| u32::from(data[a + k].abs_diff(data[b + k])).pow(2)).sum() };
    for r in rows {
        let (r0, r1) = (r.saturating_sub(1), (r + 1).min(h - 1));
        for c in 0..w {
            let (c0, c1) = (c.saturating_sub(1), (c + 1).min(w - 1));
            let i = 3 * (r * w + c);
            let mut s = 0;
            for rr in r0..=r1 {
                for cc in c0..=c1 {
                    s += sq(i, 3 * (rr * w + cc));
                }
            }
            let g = grey_of(&data[i..i + 3]) as usize;
            if best[g].is_none_or(|(bs, _)| s < bs) {
                best[g] = Some((s, [data[i], data[i + 1], data[i + 2]]));
            }
        }
    }
    best
}

/// The remapped image of height field `h` over `frame`, with (mean absolute difference,
/// luma correlation).
pub fn remap(h: &[f32], frame: &RgbImage) -> (RgbImage, f64, f64) {
    let table = colour_table(frame);
    let greys: Vec<u8> = frame.data.par_chunks_exact(3).map(grey_of).collect();
    let (g_min, g_max) = greys.iter().fold((255u8, 0u8), |(lo, hi), &g| (lo.min(g), hi.max(g)));
    let (h_min, h_max) = h.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let nearest = |g: usize| -> [u8; 3] {
        (0..256)
            .flat_map(|d| [g.checked_sub(d), Some(g + d).filter(|&x| x < 256)])
            .flatten()
            .find_map(|x| table[x])
            .unwrap_or([0, 0, 0])
    };
    let lut: Vec<[u8; 3]> = (0..256).map(nearest).collect();
    let span = f64::from(h_max) - f64::from(h_min);
    let colour = |v: f32| -> [u8; 3] {
        let g = if span > 0.0 {
            (f64::from(v) - f64::from(h_min)) * (f64::from(g_max) - f64::from(g_min)) / span + f64::from(g_min)
        } else {
            f64::from(g_min)
        };
        lut[g.round().clamp(0.0, 255.0) as usize]
    };
    let data: Vec<u8> = h.par_iter().flat_map_iter(|&v| colour(v)).collect();
    let out = RgbImage { width: frame.width, height: frame.height, data };
    let mad = out.data.par_iter().zip(&frame.data).map(|(a, b)| u64::from(a.abs_diff(*b))).sum::<u64>() as f64
        / frame.data.len().max(1) as f64;
    let ga: Vec<f64> = out.data.par_chunks_exact(3).map(|p| f64::from(grey_of(p))).collect();
    let gb: Vec<f64> = greys.iter().map(|&g| f64::from(g)).collect();
    (out, mad, pearson(&ga, &gb))
}

/// Pearson correlation of two equally long samples (0 when either is constant).
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().max(1) as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    if saa == 0.0 || sbb == 0.0 { 0.0 } else { sab / (saa * sbb).sqrt() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_picks_the_colour_most_like_its_neighbours() {
        // Two pixels share grey 100: an isolated one and one inside a patch of its own colour.
        let mut img = RgbImage::from_grey(5, 5, &[30; 25]);
        let set = |img: &mut RgbImage, i: usize, c: [u8; 3]| img.data[3 * i..3 * i + 3].copy_from_slice(&c);
        let a = [100, 100, 100];
        let b = [160, 80, 100]; // grey 0.299·160 + 0.587·80 + 0.114·100 = 106.2 → 106
        set(&mut img, 0, a);
        for i in [12, 13, 17, 18] {
            set(&mut img, i, a);
        }
        set(&mut img, 24, b);
        let t = colour_table(&img);
        assert_eq!(t[100], Some(a));
        assert_eq!(t[106], Some(b));
        assert_eq!(t[30], Some([30, 30, 30]));
    }

    #[test]
    fn remap_of_the_frames_own_luma_is_the_frame() {
        let grey: Vec<u8> = (0..64).map(|i| (i * 4) as u8).collect();
        let img = RgbImage::from_grey(8, 8, &grey);
        let h: Vec<f32> = grey.iter().map(|&g| f32::from(g) * 0.1 - 3.0).collect();
        let (out, mad, corr) = remap(&h, &img);
        assert_eq!(out, img);
        assert_eq!(mad, 0.0);
        assert!((corr - 1.0).abs() < 1e-12);
    }
}

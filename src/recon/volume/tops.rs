//! The surface as particle columns (paper §4.4): the height field and its velocity and
//! acceleration planes resampled on blocks of 2R×2R pixels, one column per block at its centre,
//! the blocks' heights moved to the whole image's mean level ([`uncovered_offset`]).

use rayon::prelude::*;

/// Surface values of one particle column.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ColumnTop {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub vel: [f64; 3],
    pub acc: [f64; 3],
}

/// Column ranges of pixels for blocks of `spacing` along a line of `n` pixels (at least one).
fn blocks(n: usize, spacing: f64) -> Vec<(usize, usize)> {
    let count = ((n as f64 / spacing).floor() as usize).max(1);
    (0..count)
        .map(|b| {
            let a = ((b as f64 * spacing).floor() as usize).min(n - 1);
            let e = (((b + 1) as f64 * spacing).floor() as usize).clamp(a + 1, n);
            (a, e)
        })
        .collect()
}

/// What the blocks' heights are moved by so that their mean is the whole image's: the pixels
/// past the last whole block (2 of 176 columns on the demo) are in no block, and as the waves
/// pass under that strip the blocks' mean moved by 0.09 px over 11 frames, though the clean
/// stage holds the image's mean at 0 (measured): the volume's water came and went with it,
/// and a simulation inside walls, which keeps its volume, fell behind the video by as much.
/// 0 where the blocks cover the image.
fn uncovered_offset(h: &[f32], w: usize, hh: usize, spacing: f64) -> f64 {
    let (cols, rows) = (blocks(w, spacing), blocks(hh, spacing));
    let (cw, ch) = (cols.last().map_or(0, |b| b.1), rows.last().map_or(0, |b| b.1));
    if cw == w && ch == hh {
        return 0.0;
    }
    let mean = |width: usize, height: usize| -> f64 {
        let s: f64 = (0..height).flat_map(|r| &h[r * w..r * w + width]).map(|&v| f64::from(v)).sum();
        s / (width * height) as f64
    };
    mean(w, hh) - mean(cw, ch)
}

/// Block means of height `h` (moved by [`uncovered_offset`]) and the image-axes velocity and
/// acceleration planes.
pub fn column_tops(h: &[f32], planes: [&[f32]; 6], w: usize, hh: usize, spacing: f64) -> Vec<ColumnTop> {
    let (cols, rows) = (blocks(w, spacing), blocks(hh, spacing));
    let offset = uncovered_offset(h, w, hh, spacing);
    rows.par_iter()
        .flat_map_iter(|&(r0, r1)| {
            cols.iter().map(move |&(c0, c1)| {
                let n = ((r1 - r0) * (c1 - c0)) as f64;
                let mean = |p: &[f32]| -> f64 {
                    let mut s = 0.0;
                    for r in r0..r1 {
                        s += p[r * w + c0..r * w + c1].iter().map(|&v| f64::from(v)).sum::<f64>();
                    }
                    s / n
                };
                let m = planes.map(mean);
                ColumnTop {
                    x: (c0 + c1 - 1) as f64 / 2.0,
                    y: hh as f64 - 1.0 - (r0 + r1 - 1) as f64 / 2.0,
                    z: mean(h) + offset,
                    vel: [m[0], -m[1], m[2]],
                    acc: [m[3], -m[4], m[5]],
                }
            })
        })
        .collect()
}

/// The block-mean surface height of each particle column and its axis (x, y) in the world,
/// in the order and at the places of [`column_tops`], moved alike.
pub fn surface_columns(h: &[f32], w: usize, hh: usize, spacing: f64) -> Vec<([f64; 2], f64)> {
    let (cols, rows) = (blocks(w, spacing), blocks(hh, spacing));
    let offset = uncovered_offset(h, w, hh, spacing);
    rows.iter()
        .flat_map(|&(r0, r1)| {
            cols.iter().map(move |&(c0, c1)| {
                let sum: f64 = (r0..r1).flat_map(|r| &h[r * w + c0..r * w + c1]).map(|&v| f64::from(v)).sum();
                let axis = [(c0 + c1 - 1) as f64 / 2.0, hh as f64 - 1.0 - (r0 + r1 - 1) as f64 / 2.0];
                (axis, sum / ((r1 - r0) * (c1 - c0)) as f64 + offset)
            })
        })
        .collect()
}

//! How much of the video's look a rendering keeps: PSNR over the RGB channels, and SSIM (Wang,
//! Bovik, Sheikh & Simoncelli 2004) on BT.601 luma with their settings: an 11×11 Gaussian
//! window of σ = 1.5, K₁ = 0.01, K₂ = 0.03, L = 255, the mean of the SSIM map over the pixels
//! whose window lies inside the image. Used against the input frame from the video's own
//! viewpoint (`raster::render_video_view`).

use crate::artifact::{RgbImage, luma_of};

/// Why two images cannot be compared.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("images of {a:?} and {b:?} pixels cannot be compared (SSIM needs 11×11 or more)")]
pub struct SizeMismatch {
    pub a: (u32, u32),
    pub b: (u32, u32),
}

fn check(a: &RgbImage, b: &RgbImage) -> Result<(), SizeMismatch> {
    let (sa, sb) = ((a.width, a.height), (b.width, b.height));
    if sa != sb || a.width < 11 || a.height < 11 {
        return Err(SizeMismatch { a: sa, b: sb });
    }
    Ok(())
}

/// 10·log₁₀(255² / MSE) over every channel of every pixel \[dB\] (infinite for equal images).
pub fn psnr(a: &RgbImage, b: &RgbImage) -> Result<f64, SizeMismatch> {
    check(a, b)?;
    let mse = a.data.iter().zip(&b.data).map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2)).sum::<f64>()
        / a.data.len() as f64;
    Ok(10.0 * (255.0 * 255.0 / mse).log10())
}

/// The mean SSIM of the two images' luma (see the module doc).
pub fn ssim(a: &RgbImage, b: &RgbImage) -> Result<f64, SizeMismatch> {
    check(a, b)?;
    let luma = |im: &RgbImage| -> Vec<f64> {
        im.data.chunks_exact(3).map(|p| 255.0 * f64::from(luma_of(p[0], p[1], p[2]))).collect()
    };
    let (x, y) = (luma(a), luma(b));
    let (w, h) = (a.width as usize, a.height as usize);
    let g: Vec<f64> = (-5..=5).map(|k: i32| (-f64::from(k * k) / (2.0 * 1.5 * 1.5)).exp()).collect();
    let norm: f64 = g.iter().sum::<f64>().powi(2);
    let (c1, c2) = ((0.01f64 * 255.0).powi(2), (0.03f64 * 255.0).powi(2));
    let mut total = 0.0;
    let mut count = 0usize;
    for r in 5..h - 5 {
        for c in 5..w - 5 {
            let (mut mx, mut my, mut xx, mut yy, mut xy) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for (i, gi) in g.iter().enumerate() {
                for (j, gj) in g.iter().enumerate() {
                    let k = (r + i - 5) * w + c + j - 5;
                    let wt = gi * gj / norm;
                    mx += wt * x[k];
                    my += wt * y[k];
                    xx += wt * x[k] * x[k];
                    yy += wt * y[k] * y[k];
                    xy += wt * x[k] * y[k];
                }
            }
            let (vx, vy, cxy) = (xx - mx * mx, yy - my * my, xy - mx * my);
            total += ((2.0 * mx * my + c1) * (2.0 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
            count += 1;
        }
    }
    Ok(total / count as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(f: impl Fn(usize, usize) -> u8) -> RgbImage {
        let (w, h) = (32u32, 24u32);
        let grey: Vec<u8> =
            (0..h as usize).flat_map(|r| (0..w as usize).map(move |c| (r, c))).map(|(r, c)| f(r, c)).collect();
        RgbImage::from_grey(w, h, &grey)
    }

    #[test]
    fn equal_images_score_perfectly_and_noise_lowers_both() {
        let a = image(|r, c| ((r * 7 + c * 13) % 200) as u8 + 20);
        assert_eq!(psnr(&a, &a).unwrap(), f64::INFINITY);
        assert!((ssim(&a, &a).unwrap() - 1.0).abs() < 1e-12);
        // A uniform offset of 10 grey levels: MSE 100, PSNR 28.13 dB.
        let b = image(|r, c| ((r * 7 + c * 13) % 200) as u8 + 30);
        assert!((psnr(&a, &b).unwrap() - 20.0 * (255.0f64 / 10.0).log10()).abs() < 1e-9);
        let s = ssim(&a, &b).unwrap();
        assert!(s < 1.0 && s > 0.9, "an offset keeps the structure: {s}");
        // A flat image has none of the structure.
        let flat = image(|_, _| 120);
        assert!(ssim(&a, &flat).unwrap() < 0.1);
        assert!(psnr(&a, &image(|_, _| 0)).is_ok() && ssim(&a, &RgbImage::from_grey(8, 8, &[0; 64])).is_err());
    }
}

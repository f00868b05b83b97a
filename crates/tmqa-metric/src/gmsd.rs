//! GMSD, the gradient magnitude similarity deviation of Xue, Zhang, Mou and Bovik
//! ("Gradient magnitude similarity deviation: a highly efficient perceptual image quality
//! index", IEEE TIP 23(2), 2014), as PyPI's `piq` 0.8.0 computes it (`piq.gmsd` with its
//! defaults, `piq/gmsd.py`).
//!
//! **Direction: higher = more different (worse); 0 for identical images.**
//!
//! The chain: luma Y = 0.299 R + 0.587 G + 0.114 B on 8-bit RGB / 255 (the Y of piq's
//! `rgb2yiq`); when a side is odd, one row and one column of zeros after the last (piq pads
//! both sides by `max(H % 2, W % 2)`); 2 x 2 average pooling; Prewitt gradients
//! ([-1 0 1] / 3 over three rows, and its transpose) with one pixel of zero padding; the
//! gradient magnitude similarity `(2 m1 m2 + T) / (m1^2 + m2^2 + T)`, T = 170 / 255^2; the
//! score is its population standard deviation over the pooled image.
//! Agreement with piq is measured by `bench/panel/piq_compare.py`
//! (`bench/panel/piq_results.md`) and held by the golden values of `tests/gmsd.rs`.

use image::RgbImage;

use crate::{MetricError, Result};

/// The reference this module follows.
pub const GMSD_VERSION: &str = "piq 0.8.0 gmsd (Xue et al. 2014)";

/// piq's stability constant `t`, for data in [0, 1].
const T: f64 = 170.0 / (255.0 * 255.0);

/// GMSD of a pair (symmetric; higher = worse, 0 when identical). Both images must have
/// the same size, at least 2 x 2 pixels.
pub fn gmsd(reference: &RgbImage, distorted: &RgbImage) -> Result<f64> {
    if reference.dimensions() != distorted.dimensions() {
        return Err(MetricError::Input(format!(
            "GMSD needs images of the same size: reference {}x{}, distorted {}x{}",
            reference.width(),
            reference.height(),
            distorted.width(),
            distorted.height()
        )));
    }
    let (w, h) = reference.dimensions();
    if w < 2 || h < 2 {
        return Err(MetricError::Input(format!(
            "GMSD needs at least 2x2 pixels: the images are {w}x{h}"
        )));
    }
    let (a, b) = rayon::join(
        || gradient_magnitude(reference),
        || gradient_magnitude(distorted),
    );
    let gms: Vec<f64> = a
        .iter()
        .zip(&b)
        .map(|(m1, m2)| (2.0 * m1 * m2 + T) / (m1 * m1 + m2 * m2 + T))
        .collect();
    let n = gms.len() as f64;
    let mean = gms.iter().sum::<f64>() / n;
    Ok((gms.iter().map(|g| (g - mean) * (g - mean)).sum::<f64>() / n).sqrt())
}

/// Luma, zero-padded to even sides as piq does, 2 x 2 average-pooled, then the Prewitt
/// gradient magnitude with zero padding: a (H + p) / 2 x (W + p) / 2 map, p = max(H % 2, W % 2).
fn gradient_magnitude(img: &RgbImage) -> Vec<f64> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let pad = (h % 2).max(w % 2);
    let (wp, hp) = ((w + pad) / 2, (h + pad) / 2);
    let luma = |x: usize, y: usize| -> f64 {
        if x >= w || y >= h {
            return 0.0;
        }
        let p = img.get_pixel(x as u32, y as u32).0;
        0.299 * (p[0] as f64 / 255.0)
            + 0.587 * (p[1] as f64 / 255.0)
            + 0.114 * (p[2] as f64 / 255.0)
    };
    let mut pooled = vec![0.0; wp * hp];
    for y in 0..hp {
        for x in 0..wp {
            pooled[y * wp + x] = (luma(2 * x, 2 * y)
                + luma(2 * x + 1, 2 * y)
                + luma(2 * x, 2 * y + 1)
                + luma(2 * x + 1, 2 * y + 1))
                / 4.0;
        }
    }
    let at = |x: isize, y: isize| -> f64 {
        if x < 0 || y < 0 || x >= wp as isize || y >= hp as isize {
            0.0
        } else {
            pooled[y as usize * wp + x as usize]
        }
    };
    let mut out = vec![0.0; wp * hp];
    for y in 0..hp as isize {
        for x in 0..wp as isize {
            let (mut gx, mut gy) = (0.0, 0.0);
            for d in -1..=1 {
                gx += at(x + 1, y + d) - at(x - 1, y + d);
                gy += at(x + d, y + 1) - at(x + d, y - 1);
            }
            let (gx, gy) = (gx / 3.0, gy / 3.0);
            out[y as usize * wp + x as usize] = (gx * gx + gy * gy).sqrt();
        }
    }
    out
}

//! Visual attention complexity (VAC, Abid et al. 2020; paper section 3.2): how dispersed the
//! saliency of a render is, as the conditional entropy of each pixel's saliency given its
//! neighbourhood's.
//!
//! The paper's saliency model, Salicon, needs trained weights that cannot be had here. We use
//! the spectral residual model of Hou and Zhang (CVPR 2007): training-free, deterministic,
//! a few lines of arithmetic, and a standard baseline in saliency benchmarks. The steps and
//! their constants follow OpenCV contrib's `StaticSaliencySpectralResidual`: a 64-pixel-wide
//! grey image, log amplitude spectrum minus its 3 x 3 mean, back with the original phase,
//! squared magnitude, 5 x 5 Gaussian (sigma 8), scaled to [0, 1], resized to the render.
//! The entropy step follows Alshawi et al. 2016: H(S(p) | mean of S over the 8 neighbours),
//! both quantised to 8 bits, in bits.

use image::imageops::{resize, FilterType};
use image::{GrayImage, ImageBuffer, Luma, RgbImage};

use crate::spatial::luma;

/// Width of the image the spectrum is computed on (Hou and Zhang's 64 pixels).
const SPECTRUM_WIDTH: u32 = 64;

type Complex = (f64, f64);

/// One-dimensional DFT (or inverse, unscaled) of `input`; sizes here are about 64, so the
/// direct O(n^2) sum costs less than pulling in an FFT library.
fn dft(input: &[Complex], inverse: bool) -> Vec<Complex> {
    let n = input.len();
    let sign = if inverse { 1.0 } else { -1.0 };
    (0..n)
        .map(|k| {
            input
                .iter()
                .enumerate()
                .fold((0.0, 0.0), |(re, im), (t, &(a, b))| {
                    let angle = sign * 2.0 * std::f64::consts::PI * ((k * t) % n) as f64 / n as f64;
                    let (s, c) = angle.sin_cos();
                    (re + a * c - b * s, im + a * s + b * c)
                })
        })
        .collect()
}

/// Two-dimensional DFT of a row-major `w` x `h` grid, rows then columns.
fn dft2(data: &[Complex], w: usize, h: usize, inverse: bool) -> Vec<Complex> {
    let mut rows: Vec<Complex> = data
        .chunks_exact(w)
        .flat_map(|row| dft(row, inverse))
        .collect();
    for x in 0..w {
        let column: Vec<Complex> = (0..h).map(|y| rows[y * w + x]).collect();
        for (y, value) in dft(&column, inverse).into_iter().enumerate() {
            rows[y * w + x] = value;
        }
    }
    rows
}

/// Separable filter with `kernel` along both axes; borders mirrored without repeating the
/// edge sample (OpenCV's default BORDER_REFLECT_101).
fn filter_separable(data: &[f64], w: usize, h: usize, kernel: &[f64]) -> Vec<f64> {
    let r = kernel.len() / 2;
    let mirror = |i: isize, n: usize| -> usize {
        let n = n as isize;
        let i = if i < 0 { -i } else { i };
        (if i >= n { 2 * (n - 1) - i } else { i }) as usize
    };
    let pass = |src: &[f64], horizontal: bool| -> Vec<f64> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as isize, (i / w) as isize);
                kernel
                    .iter()
                    .enumerate()
                    .map(|(k, weight)| {
                        let d = k as isize - r as isize;
                        let (sx, sy) = if horizontal {
                            (mirror(x + d, w), y as usize)
                        } else {
                            (x as usize, mirror(y + d, h))
                        };
                        weight * src[sy * w + sx]
                    })
                    .sum()
            })
            .collect()
    };
    pass(&pass(data, true), false)
}

/// OpenCV's 5-tap Gaussian with sigma 8: nearly flat, as in `StaticSaliencySpectralResidual`.
fn smoothing_kernel() -> Vec<f64> {
    let weights: Vec<f64> = (-2..=2)
        .map(|x: i32| (-(x * x) as f64 / (2.0 * 64.0)).exp())
        .collect();
    let total: f64 = weights.iter().sum();
    weights.iter().map(|w| w / total).collect()
}

/// Spectral residual saliency of `image`, 8-bit, at the image's size.
pub fn saliency(image: &RgbImage) -> GrayImage {
    let grey = luma(image);
    let w = SPECTRUM_WIDTH;
    let h = ((image.height() as f64 * w as f64 / image.width() as f64).round() as u32).max(1);
    let small = resize(&grey, w, h, FilterType::Triangle);
    let (w, h) = (w as usize, h as usize);
    let input: Vec<Complex> = small
        .as_raw()
        .iter()
        .map(|&v| (v as f64 / 255.0, 0.0))
        .collect();
    let spectrum = dft2(&input, w, h, false);
    // A tiny floor keeps log finite on an all-zero spectrum line.
    let log_amplitude: Vec<f64> = spectrum
        .iter()
        .map(|(re, im)| re.hypot(*im).max(1e-12).ln())
        .collect();
    let average = filter_separable(&log_amplitude, w, h, &[1.0 / 3.0; 3]);
    let residual: Vec<Complex> = spectrum
        .iter()
        .zip(log_amplitude.iter().zip(&average))
        .map(|(&(re, im), (&la, &avg))| {
            let phase = im.atan2(re);
            let amplitude = (la - avg).exp();
            (amplitude * phase.cos(), amplitude * phase.sin())
        })
        .collect();
    let back = dft2(&residual, w, h, true);
    let energy: Vec<f64> = back.iter().map(|(re, im)| re * re + im * im).collect();
    let smooth = filter_separable(&energy, w, h, &smoothing_kernel());
    let (lo, hi) = smooth
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let scale = if hi > lo { 255.0 / (hi - lo) } else { 0.0 };
    let map: GrayImage = ImageBuffer::from_fn(w as u32, h as u32, |x, y| {
        Luma([((smooth[y as usize * w + x as usize] - lo) * scale).round() as u8])
    });
    resize(&map, image.width(), image.height(), FilterType::Triangle)
}

/// Conditional entropy H(X | Y), in bits, of X = a pixel's 8-bit saliency and Y = the mean
/// of its 8 neighbours (rounded to 8 bits), over the pixels not on the border.
pub fn conditional_entropy(map: &GrayImage) -> f64 {
    let (w, h) = (map.width() as usize, map.height() as usize);
    let v = |x: usize, y: usize| map.as_raw()[y * w + x] as u32;
    let mut joint = vec![0u32; 256 * 256];
    let mut marginal = vec![0u32; 256];
    let mut total = 0u32;
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let neighbours: u32 = (y - 1..=y + 1)
                .flat_map(|ny| (x - 1..=x + 1).map(move |nx| (nx, ny)))
                .map(|(nx, ny)| v(nx, ny))
                .sum::<u32>()
                - v(x, y);
            let context = ((neighbours + 4) / 8) as usize;
            joint[context * 256 + v(x, y) as usize] += 1;
            marginal[context] += 1;
            total += 1;
        }
    }
    let entropy = |counts: &[u32]| -> f64 {
        counts
            .iter()
            .filter(|&&c| c > 0)
            .map(|&c| {
                let p = c as f64 / total as f64;
                -p * p.log2()
            })
            .sum()
    };
    entropy(&joint) - entropy(&marginal)
}

/// VAC of a full (shaded and textured) render.
pub fn visual_attention_complexity(image: &RgbImage) -> f64 {
    conditional_entropy(&saliency(image))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dft_round_trip() {
        let data: Vec<Complex> = (0..12)
            .map(|i| ((i as f64).sin(), (i as f64 * 0.3).cos()))
            .collect();
        let back = dft(&dft(&data, false), true);
        for (a, b) in data.iter().zip(back) {
            assert!((a.0 - b.0 / 12.0).abs() < 1e-9 && (a.1 - b.1 / 12.0).abs() < 1e-9);
        }
    }

    #[test]
    fn constant_map_is_fully_predictable() {
        assert_eq!(
            conditional_entropy(&GrayImage::from_pixel(10, 10, Luma([90]))),
            0.0
        );
    }

    #[test]
    fn independent_noise_is_unpredictable() {
        // Two levels at random: the neighbourhood says nothing, H(X|Y) is about 1 bit.
        let mut state = 12345u32;
        let noise = GrayImage::from_fn(200, 200, |_, _| {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            Luma([if state >> 31 == 1 { 255 } else { 0 }])
        });
        let h = conditional_entropy(&noise);
        assert!((h - 1.0).abs() < 0.02, "{h}");
    }

    #[test]
    fn one_salient_spot_is_less_complex_than_scattered_detail() {
        // Grey canvas with one bright disc versus a canvas scattered with small discs.
        let disc = |cx: f64, cy: f64, r: f64| {
            move |x: u32, y: u32| ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)) < r * r
        };
        let focused = RgbImage::from_fn(260, 220, |x, y| {
            image::Rgb(if disc(130.0, 110.0, 25.0)(x, y) {
                [250, 40, 40]
            } else {
                [128; 3]
            })
        });
        let scattered = RgbImage::from_fn(260, 220, |x, y| {
            let hit = (0..5).any(|i| {
                (0..4).any(|j| disc(26.0 + 52.0 * i as f64, 27.0 + 55.0 * j as f64, 9.0)(x, y))
            });
            image::Rgb(if hit { [250, 40, 40] } else { [128; 3] })
        });
        let (f, s) = (
            visual_attention_complexity(&focused),
            visual_attention_complexity(&scattered),
        );
        assert!(f < s, "focused {f} scattered {s}");
    }
}

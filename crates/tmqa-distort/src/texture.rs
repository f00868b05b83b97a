//! Texture distortions (paper section 3.3): Lanczos resampling to `TS` x `TS`, then baseline
//! JPEG at quality `TQ` with 4:2:0 chroma subsampling.
//!
//! The resampler reproduces Pillow's `Image.resize(size, Image.LANCZOS)` exactly
//! (`libImaging/Resample.c`): a separable filter, horizontal pass first, with the kernel
//! widened by the scale factor when shrinking (antialiasing), weights normalised per output
//! pixel and then rounded to 22-bit fixed point, and 8-bit intermediate rows. Matching it bit
//! for bit makes the only difference from the authors' pipeline the JPEG codec itself, and
//! that is libjpeg-turbo (Pillow's codec too) with the same settings as Pillow's
//! `save(quality=TQ)`: IJG quality scaling of the standard tables, 4:2:0, standard Huffman
//! tables, JFIF header.

use std::f64::consts::PI;

use image::{RgbImage, RgbaImage};

use crate::{DistortError, JpegQuality};

/// Pillow's Lanczos window: `sinc(x) sinc(x / 3)` on [-3, 3).
fn lanczos(x: f64) -> f64 {
    fn sinc(x: f64) -> f64 {
        if x == 0.0 {
            1.0
        } else {
            (PI * x).sin() / (PI * x)
        }
    }
    if (-3.0..3.0).contains(&x) {
        sinc(x) * sinc(x / 3.0)
    } else {
        0.0
    }
}

const LANCZOS_SUPPORT: f64 = 3.0;
/// Pillow's fixed-point precision for 8-bit images (`PRECISION_BITS = 32 - 8 - 2`).
const PRECISION_BITS: u32 = 22;

/// The taps of one output sample: the first input index and fixed-point weights.
struct Taps {
    first: usize,
    weights: Vec<i32>,
}

/// Filter taps for resampling a line of `in_size` samples to `out_size` (Pillow's
/// `precompute_coeffs` followed by `normalize_coeffs_8bpc`).
fn taps(in_size: usize, out_size: usize) -> Vec<Taps> {
    let scale = in_size as f64 / out_size as f64;
    let filter_scale = scale.max(1.0);
    let support = LANCZOS_SUPPORT * filter_scale;
    // Pillow multiplies by the reciprocal rather than dividing; the roundings differ.
    let inverse_filter_scale = 1.0 / filter_scale;
    (0..out_size)
        .map(|xx| {
            let center = (xx as f64 + 0.5) * scale;
            // Truncation towards zero, as the C casts do; the bounds are then clamped.
            let first = ((center - support + 0.5) as i64).max(0) as usize;
            let end = ((center + support + 0.5) as i64).min(in_size as i64) as usize;
            let raw: Vec<f64> = (first..end)
                .map(|x| lanczos((x as f64 - center + 0.5) * inverse_filter_scale))
                .collect();
            let sum: f64 = raw.iter().sum();
            let weights = raw
                .iter()
                .map(|&w| {
                    let w = if sum != 0.0 { w / sum } else { w };
                    let fixed = w * (1u32 << PRECISION_BITS) as f64;
                    (if w < 0.0 { fixed - 0.5 } else { fixed + 0.5 }) as i32
                })
                .collect();
            Taps { first, weights }
        })
        .collect()
}

/// Rounds a fixed-point accumulator (which started at one half) to an 8-bit sample.
fn clip8(acc: i32) -> u8 {
    (acc >> PRECISION_BITS).clamp(0, 255) as u8
}

/// One output sample: the fixed-point weighted sum of the inputs `sample(i)` under `taps`.
fn convolve(taps: &Taps, sample: impl Fn(usize) -> u8) -> u8 {
    let mut acc = 1i32 << (PRECISION_BITS - 1);
    for (k, &weight) in taps.weights.iter().enumerate() {
        acc += sample(taps.first + k) as i32 * weight;
    }
    clip8(acc)
}

/// Pillow's horizontal pass: each row resampled from `src`'s width to `out_w`.
fn resample_rows(src: &RgbImage, out_w: u32) -> RgbImage {
    let (w, h) = src.dimensions();
    let taps = taps(w as usize, out_w as usize);
    let stride = 3 * w as usize;
    let raw = src.as_raw();
    RgbImage::from_fn(out_w, h, |x, y| {
        let row = &raw[y as usize * stride..][..stride];
        image::Rgb(std::array::from_fn(|c| {
            convolve(&taps[x as usize], |i| row[3 * i + c])
        }))
    })
}

/// Pillow's vertical pass: each column resampled from `src`'s height to `out_h`.
fn resample_columns(src: &RgbImage, out_h: u32) -> RgbImage {
    let (w, h) = src.dimensions();
    let taps = taps(h as usize, out_h as usize);
    let stride = 3 * w as usize;
    let raw = src.as_raw();
    RgbImage::from_fn(w, out_h, |x, y| {
        image::Rgb(std::array::from_fn(|c| {
            convolve(&taps[y as usize], |i| raw[i * stride + 3 * x as usize + c])
        }))
    })
}

/// Resizes to `width` x `height` exactly as Pillow's `resize((width, height), Image.LANCZOS)`
/// does on an RGB image (the paper's textures are square: `TS` x `TS`).
pub fn resize_lanczos(rgb: &RgbImage, width: u32, height: u32) -> RgbImage {
    let (w, h) = rgb.dimensions();
    // Pillow skips a pass whose size does not change.
    let rows;
    let rgb = if w != width {
        rows = resample_rows(rgb, width);
        &rows
    } else {
        rgb
    };
    if h != height {
        resample_columns(rgb, height)
    } else {
        rgb.clone()
    }
}

pub fn rgba_to_rgb(image: &RgbaImage) -> RgbImage {
    let (w, h) = image.dimensions();
    RgbImage::from_raw(
        w,
        h,
        image
            .as_raw()
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
    )
    .expect("buffer of the right size")
}

unsafe extern "C" {
    fn tmqa_jpeg_decode_rgb(
        data: *const u8,
        len: std::ffi::c_ulong,
        out: *mut *mut u8,
        width: *mut u32,
        height: *mut u32,
        error: *mut std::ffi::c_char,
        error_len: usize,
    ) -> i32;
    fn tmqa_jpeg_encode_rgb(
        rgb: *const u8,
        width: u32,
        height: u32,
        quality: i32,
        out: *mut *mut u8,
        out_len: *mut std::ffi::c_ulong,
        error: *mut std::ffi::c_char,
        error_len: usize,
    ) -> i32;
    fn tmqa_jpeg_free(buffer: *mut u8);
}

/// Encodes an RGB image as baseline JPEG with libjpeg-turbo, as Pillow's
/// `save(..., quality=quality)` does.
pub fn encode_jpeg(image: &RgbImage, quality: JpegQuality) -> Result<Vec<u8>, DistortError> {
    let (w, h) = image.dimensions();
    let mut out: *mut u8 = std::ptr::null_mut();
    let mut len: std::ffi::c_ulong = 0;
    let mut error = [0 as std::ffi::c_char; 256];
    // SAFETY: the image buffer holds w * h * 3 bytes as the shim expects; the shim either
    // returns 0 with `out` pointing to `len` bytes it allocated, or non-zero with a message.
    unsafe {
        let status = tmqa_jpeg_encode_rgb(
            image.as_ptr(),
            w,
            h,
            quality.get() as i32,
            &mut out,
            &mut len,
            error.as_mut_ptr(),
            error.len(),
        );
        if status != 0 {
            let message = std::ffi::CStr::from_ptr(error.as_ptr())
                .to_string_lossy()
                .into_owned();
            return Err(DistortError::Codec(format!("JPEG encoder: {message}")));
        }
        let bytes = std::slice::from_raw_parts(out, len as usize).to_vec();
        tmqa_jpeg_free(out);
        Ok(bytes)
    }
}

/// Decodes a JPEG with libjpeg-turbo's default settings, as Pillow's `Image.open` does (the
/// `image` crate's decoder rounds differently by a few levels).
pub fn decode_jpeg(bytes: &[u8]) -> Result<RgbImage, DistortError> {
    let mut out: *mut u8 = std::ptr::null_mut();
    let (mut w, mut h) = (0u32, 0u32);
    let mut error = [0 as std::ffi::c_char; 256];
    // SAFETY: the shim reads `len` bytes; on success it returns a malloc'd buffer of
    // w * h * 3 bytes, copied here and freed once.
    unsafe {
        if tmqa_jpeg_decode_rgb(
            bytes.as_ptr(),
            bytes.len() as std::ffi::c_ulong,
            &mut out,
            &mut w,
            &mut h,
            error.as_mut_ptr(),
            error.len(),
        ) != 0
        {
            let message = std::ffi::CStr::from_ptr(error.as_ptr())
                .to_string_lossy()
                .into_owned();
            return Err(DistortError::Codec(format!("JPEG decoder: {message}")));
        }
        let pixels = std::slice::from_raw_parts(out, w as usize * h as usize * 3).to_vec();
        tmqa_jpeg_free(out);
        Ok(RgbImage::from_raw(w, h, pixels).expect("w * h * 3 bytes"))
    }
}

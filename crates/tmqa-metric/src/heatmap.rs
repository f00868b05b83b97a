//! Where the metric finds damage: a per-pixel distance map over the whole object, silhouettes
//! included, drawn in a perceptually uniform colour map with a legend whose bar is the colours
//! drawn.
//!
//! The score keeps only patches that are mostly object in the reference (coverage >= 0.65,
//! paper section 5), which leaves out the silhouette, where simplification shows most. The
//! map takes every patch that holds an object pixel of the reference *or* of the stimulus, so
//! that a silhouette that moved shows too, scores each with the model (distance clipped as
//! the score clips it), and blends the overlapping patches per pixel with tent weights (1 at
//! a patch's centre, falling to 0 at its border): with patches every half patch, the weights
//! interpolate the patch distances bilinearly, without the patch grid's blocks. Colours are
//! normalised to the map's own range on the object, so its extremes are the colour map's
//! ends and the legend's bar, from the lowest to the highest value, is exactly what is drawn.

use image::{Rgb, RgbImage};
use tmqa_plot::{draw_text, fill, text_width, GLYPH_ROWS};

use crate::contract::{PATCH_CLIP, PATCH_SIZE};
use crate::error::Result;
use crate::patches::{self, ObjectMask, Patch};
use crate::score::{Metric, Timings};

/// Viridis (van der Walt and Smith's perceptually uniform colour map, matplotlib's default,
/// CC0) sampled at 17 evenly spaced points; colours between them are interpolated linearly
/// in sRGB, which keeps its lightness ramp within a unit of the full table.
const VIRIDIS: [[u8; 3]; 17] = [
    [68, 1, 84],
    [72, 24, 106],
    [71, 45, 123],
    [66, 64, 134],
    [59, 82, 139],
    [51, 99, 141],
    [44, 114, 142],
    [38, 130, 142],
    [33, 145, 140],
    [31, 160, 136],
    [40, 174, 128],
    [63, 188, 115],
    [94, 201, 98],
    [132, 212, 75],
    [173, 220, 48],
    [216, 226, 25],
    [253, 231, 37],
];

/// The colour of `t` in 0..1 (clamped): viridis, dark blue-violet (0) to yellow (1).
pub fn colour_map(t: f32) -> Rgb<u8> {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f32;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    Rgb(std::array::from_fn(|c| {
        (a[c] as f32 + (b[c] as f32 - a[c] as f32) * f).round() as u8
    }))
}

/// Height of the legend strip under an image, in pixels.
const LEGEND_HEIGHT: u32 = 30;
/// Pixels per font pixel of the legend's text.
const TEXT_SCALE: i64 = 2;
/// Space between the legend's parts and around them, in pixels.
const GAP: i64 = 8;
/// Width of the legend's colour bar, in pixels.
const BAR_WIDTH: i64 = 200;
const LEGEND_BACKGROUND: Rgb<u8> = Rgb([255, 255, 255]);
const TEXT_COLOUR: Rgb<u8> = Rgb([40, 40, 40]);
/// What the map panel shows off the object: white, which viridis never reaches.
const OFF_OBJECT: Rgb<u8> = Rgb([255, 255, 255]);
/// Weight of the map's colour over the render in the overlay.
const OVERLAY_OPACITY: f32 = 0.65;

/// A distance per pixel of a render: the blended patch distances on the object (the union of
/// the reference's and the stimulus's masks), NaN off it.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceMap {
    pub width: u32,
    pub height: u32,
    pub values: Vec<f32>,
    /// The lowest and highest value on the object: the legend's ends.
    pub low: f32,
    pub high: f32,
}

impl DistanceMap {
    /// The map of `distorted` against `reference` (renders of one camera; for images without
    /// masks, full masks): every patch holding a pixel of either mask is scored by `metric`.
    pub fn compute(
        metric: &Metric,
        reference: &RgbImage,
        reference_mask: &ObjectMask,
        distorted: &RgbImage,
        distorted_mask: &ObjectMask,
        timings: &mut Timings,
    ) -> Result<Self> {
        let (w, h) = reference.dimensions();
        let union = ObjectMask::from_gray(&image::GrayImage::from_fn(w, h, |x, y| {
            let object = reference_mask.is_object(x, y) || distorted_mask.is_object(x, y);
            image::Luma([if object { 255 } else { 0 }])
        }));
        // Any patch with one object pixel: coverage of at least one pixel in PATCH_SIZE^2.
        let one_pixel = 1.0 / (PATCH_SIZE * PATCH_SIZE) as f64;
        let patches = patches::select(&union, one_pixel);
        if patches.is_empty() {
            return Ok(Self::from_patches(&union, &[], &[]));
        }
        let a = metric.features(reference, &patches, timings)?;
        let b = metric.features(distorted, &patches, timings)?;
        let distances: Vec<f32> = metric
            .distances(&a, &b, timings)?
            .into_iter()
            .map(|d| d.min(PATCH_CLIP))
            .collect();
        Ok(Self::from_patches(&union, &patches, &distances))
    }

    /// The tent-weighted blend of `distances` at `patches` on the object pixels of `object`.
    pub fn from_patches(object: &ObjectMask, patches: &[Patch], distances: &[f32]) -> Self {
        let (w, h) = (object.width(), object.height());
        let mut sum = vec![0f32; (w * h) as usize];
        let mut weight = vec![0f32; (w * h) as usize];
        let half = PATCH_SIZE as f32 / 2.0;
        // Tent weights of the pixels of one axis of a patch, from its centre; the half pixel
        // keeps the border pixels' weight above 0, so every pixel of a patch has one.
        let tent: Vec<f32> = (0..PATCH_SIZE)
            .map(|i| 1.0 - ((i as f32 + 0.5) - half).abs() / half)
            .collect();
        for (patch, &d) in patches.iter().zip(distances) {
            for (dy, wy) in tent.iter().enumerate() {
                let row = (patch.y + dy as u32) * w + patch.x;
                for (dx, wx) in tent.iter().enumerate() {
                    let i = (row + dx as u32) as usize;
                    sum[i] += wx * wy * d;
                    weight[i] += wx * wy;
                }
            }
        }
        let values: Vec<f32> = (0..(w * h) as usize)
            .map(|i| {
                let object = object.is_object(i as u32 % w, i as u32 / w);
                if object && weight[i] > 0.0 {
                    sum[i] / weight[i]
                } else {
                    f32::NAN
                }
            })
            .collect();
        let (low, high) = values
            .iter()
            .filter(|v| !v.is_nan())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        Self {
            width: w,
            height: h,
            values,
            low,
            high,
        }
    }

    fn at(&self, x: u32, y: u32) -> f32 {
        self.values[(y * self.width + x) as usize]
    }

    /// The colour of value `v`: the colour map over `low..high` (its middle when the map is
    /// flat: a span of float rounding, under 1e-6, is no range to spread colours over).
    pub fn colour(&self, v: f32) -> Rgb<u8> {
        let span = self.high - self.low;
        colour_map(if span > 1e-6 {
            (v - self.low) / span
        } else {
            0.5
        })
    }

    /// The map alone: its colours on the object, white off it.
    pub fn image(&self) -> RgbImage {
        RgbImage::from_fn(self.width, self.height, |x, y| {
            let v = self.at(x, y);
            if v.is_nan() {
                OFF_OBJECT
            } else {
                self.colour(v)
            }
        })
    }

    /// The map over `distorted` (the stimulus render it was made from), with the legend.
    pub fn overlay(&self, distorted: &RgbImage, mos: Option<f64>) -> RgbImage {
        let tinted = RgbImage::from_fn(self.width, self.height, |x, y| {
            let base = distorted.get_pixel(x, y).0;
            let v = self.at(x, y);
            if v.is_nan() {
                return Rgb(base);
            }
            let tint = self.colour(v).0;
            Rgb(std::array::from_fn(|c| {
                ((1.0 - OVERLAY_OPACITY) * base[c] as f32 + OVERLAY_OPACITY * tint[c] as f32)
                    .round() as u8
            }))
        });
        self.with_legend(&tinted, mos)
    }

    /// Reference | distorted | map side by side (each halved when the render is 1280 pixels
    /// wide or more, the map by taking every other pixel so that its colours stay the map's),
    /// with the legend.
    pub fn panel(&self, reference: &RgbImage, distorted: &RgbImage, mos: Option<f64>) -> RgbImage {
        let step = if self.width >= 1280 { 2 } else { 1 };
        let (w, h) = (self.width / step, self.height / step);
        let shrink = |image: &RgbImage| {
            if step == 1 {
                image.clone()
            } else {
                image::imageops::resize(image, w, h, image::imageops::FilterType::Triangle)
            }
        };
        let map = self.image();
        let map = RgbImage::from_fn(w, h, |x, y| *map.get_pixel(x * step, y * step));
        let mut row = RgbImage::from_pixel(3 * w, h, LEGEND_BACKGROUND);
        for (k, tile) in [shrink(reference), shrink(distorted), map]
            .iter()
            .enumerate()
        {
            image::imageops::replace(&mut row, tile, (k as u32 * w) as i64, 0);
        }
        self.with_legend(&row, mos)
    }

    /// `image` with the legend strip below it: the colour bar from the map's lowest value
    /// (left) to its highest (right), labelled with both, and the MOS in the bottom right.
    fn with_legend(&self, image: &RgbImage, mos: Option<f64>) -> RgbImage {
        let (w, h) = image.dimensions();
        let mut out = RgbImage::from_pixel(w, h + LEGEND_HEIGHT, LEGEND_BACKGROUND);
        image::imageops::replace(&mut out, image, 0, 0);
        let text_top = h as i64 + (LEGEND_HEIGHT as i64 - GLYPH_ROWS * TEXT_SCALE) / 2;
        if self.low <= self.high {
            let low_label = format!("{:.3}", self.low);
            draw_text(&mut out, GAP, text_top, &low_label, TEXT_COLOUR, TEXT_SCALE);
            let bar_left = GAP + text_width(&low_label, TEXT_SCALE) + GAP / 2;
            for i in 0..BAR_WIDTH {
                let t = i as f32 / (BAR_WIDTH - 1) as f32;
                let x = bar_left + i;
                let colour = self.colour(self.low + (self.high - self.low) * t);
                fill(
                    &mut out,
                    x,
                    h as i64 + GAP,
                    x,
                    (h + LEGEND_HEIGHT) as i64 - GAP,
                    colour,
                );
            }
            let high_label = format!("{:.3}", self.high);
            let right = bar_left + BAR_WIDTH + GAP / 2;
            draw_text(
                &mut out,
                right,
                text_top,
                &high_label,
                TEXT_COLOUR,
                TEXT_SCALE,
            );
        }
        if let Some(mos) = mos {
            let label = format!("MOS {mos:.2}");
            let left = w as i64 - GAP - text_width(&label, TEXT_SCALE);
            draw_text(&mut out, left, text_top, &label, TEXT_COLOUR, TEXT_SCALE);
        }
        out
    }

    /// The map as a NumPy `.npy` file: little-endian float32, shape (height, width), NaN off
    /// the object.
    pub fn npy(&self) -> Vec<u8> {
        let dict = format!(
            "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}), }}",
            self.height, self.width
        );
        // The header (magic, version, length, dict, padding, newline) is a multiple of 64 bytes.
        let unpadded = 10 + dict.len() + 1;
        let header_len = dict.len() + 1 + (64 - unpadded % 64) % 64;
        let mut out = Vec::with_capacity(10 + header_len + 4 * self.values.len());
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header_len as u16).to_le_bytes());
        out.extend_from_slice(dict.as_bytes());
        out.resize(10 + header_len - 1, b' ');
        out.push(b'\n');
        for v in &self.values {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full(w: u32, h: u32) -> ObjectMask {
        ObjectMask::full(w, h)
    }

    fn patch(x: u32, y: u32) -> Patch {
        Patch {
            x,
            y,
            coverage: 1.0,
        }
    }

    #[test]
    fn the_colour_map_runs_from_viridis_start_to_end_getting_lighter() {
        assert_eq!(colour_map(0.0), Rgb(VIRIDIS[0]));
        assert_eq!(colour_map(1.0), Rgb(VIRIDIS[16]));
        assert_eq!(colour_map(0.5), Rgb(VIRIDIS[8]));
        assert_eq!(colour_map(-3.0), colour_map(0.0));
        // Rec. 709 luma rises monotonically along the map.
        let luma = |c: Rgb<u8>| 0.2126 * c[0] as f32 + 0.7152 * c[1] as f32 + 0.0722 * c[2] as f32;
        let lumas: Vec<f32> = (0..=100)
            .map(|i| luma(colour_map(i as f32 / 100.0)))
            .collect();
        assert!(lumas.windows(2).all(|w| w[1] >= w[0]), "{lumas:?}");
    }

    #[test]
    fn blending_interpolates_between_patch_centres() {
        // Two patches side by side, half overlapping: 0 at the left one's centre, 1 at the right one's.
        let map =
            DistanceMap::from_patches(&full(96, 64), &[patch(0, 0), patch(32, 0)], &[0.0, 1.0]);
        assert_eq!((map.low, map.high), (0.0, 1.0));
        assert_eq!(map.at(10, 32), 0.0);
        assert_eq!(map.at(90, 32), 1.0);
        // Halfway between the centres (x = 32 and 64), the blend is one half.
        assert!((map.at(47, 32) - 0.5).abs() < 0.04, "{}", map.at(47, 32));
        let row: Vec<f32> = (0..96).map(|x| map.at(x, 32)).collect();
        assert!(row.windows(2).all(|w| w[1] >= w[0]));
    }

    #[test]
    fn off_the_object_is_nan_and_white() {
        let gray =
            image::GrayImage::from_fn(64, 64, |x, _| image::Luma([if x < 32 { 255 } else { 0 }]));
        let map = DistanceMap::from_patches(&ObjectMask::from_gray(&gray), &[patch(0, 0)], &[0.3]);
        assert_eq!(map.at(5, 5), 0.3);
        assert!(map.at(40, 5).is_nan());
        assert_eq!(*map.image().get_pixel(40, 5), OFF_OBJECT);
        // A flat map takes the colour map's middle.
        assert_eq!(*map.image().get_pixel(5, 5), colour_map(0.5));
    }

    #[test]
    fn the_legend_bar_runs_from_the_lowest_colour_drawn_to_the_highest() {
        let map = DistanceMap::from_patches(
            &full(128, 64),
            &[patch(0, 0), patch(32, 0), patch(64, 0)],
            &[0.1, 0.4, 0.2],
        );
        let render = RgbImage::from_pixel(128, 64, Rgb([90, 90, 90]));
        let out = map.panel(&render, &render, Some(3.5));
        assert_eq!(out.dimensions(), (3 * 128, 64 + LEGEND_HEIGHT));
        let row = 64 + LEGEND_HEIGHT / 2;
        let bar: Vec<u32> = (0..out.width())
            .filter(|&x| {
                let p = *out.get_pixel(x, row);
                p != LEGEND_BACKGROUND && p != TEXT_COLOUR
            })
            .collect();
        let (first, last) = (bar[0], *bar.last().unwrap());
        assert_eq!((last - first + 1) as i64, BAR_WIDTH);
        let drawn: Vec<Rgb<u8>> = map.image().pixels().copied().collect();
        assert_eq!(*out.get_pixel(first, row), colour_map(0.0));
        assert_eq!(*out.get_pixel(last, row), colour_map(1.0));
        assert!(drawn.contains(&colour_map(0.0)) && drawn.contains(&colour_map(1.0)));
        // The map tile is the map's own colours.
        assert_eq!(*out.get_pixel(2 * 128 + 10, 32), map.colour(map.at(10, 32)));
    }

    #[test]
    fn npy_header_is_aligned_and_holds_the_shape() {
        let map = DistanceMap::from_patches(&full(64, 64), &[patch(0, 0)], &[0.25]);
        let npy = map.npy();
        let header_len = u16::from_le_bytes([npy[8], npy[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&npy[10..10 + header_len]).unwrap();
        assert!(header.contains("'shape': (64, 64)") && header.ends_with('\n'));
        assert_eq!(npy.len(), 10 + header_len + 4 * 64 * 64);
        let first = f32::from_le_bytes(npy[10 + header_len..14 + header_len].try_into().unwrap());
        assert_eq!(first, 0.25);
    }
}

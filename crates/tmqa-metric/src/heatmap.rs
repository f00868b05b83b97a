//! Per-patch scores drawn over the stimulus render, to see where the metric finds damage,
//! with a legend strip below it: the colour bar over the view's patch score range, labelled
//! with its minimum and maximum, and the predicted MOS in the bottom right corner.

use image::{Rgb, RgbImage};
use tmqa_plot::{draw_text, fill, text_width, GLYPH_ROWS};

use crate::contract::{PATCH_CLIP, PATCH_SIZE};
use crate::score::ViewScore;

/// Colour of a clipped patch score: blue (0) through yellow to red (`PATCH_CLIP`).
fn colour(score: f32) -> [f32; 3] {
    let t = (score / PATCH_CLIP).clamp(0.0, 1.0);
    if t < 0.5 {
        let u = t * 2.0;
        [255.0 * u, 255.0 * u, 255.0 * (1.0 - u)]
    } else {
        let u = (t - 0.5) * 2.0;
        [255.0, 255.0 * (1.0 - u), 0.0]
    }
}

/// Height of the legend strip under the render, in pixels.
const LEGEND_HEIGHT: u32 = 30;
/// Pixels per font pixel of the legend's text.
const TEXT_SCALE: i64 = 2;
/// Space between the legend's parts and around them, in pixels.
const GAP: i64 = 8;
const LEGEND_BACKGROUND: Rgb<u8> = Rgb([255, 255, 255]);
const TEXT_COLOUR: Rgb<u8> = Rgb([40, 40, 40]);

/// The heatmap of `view` over `render` (see [`tint`]) with the legend strip below it; `mos`
/// is the stimulus's predicted MOS, written when the model predicts one.
pub fn draw(render: &RgbImage, view: &ViewScore, mos: Option<f64>) -> RgbImage {
    let tinted = tint(render, view);
    let (w, h) = tinted.dimensions();
    let mut out = RgbImage::from_pixel(w, h + LEGEND_HEIGHT, LEGEND_BACKGROUND);
    image::imageops::replace(&mut out, &tinted, 0, 0);
    let (low, high) = view
        .patch_scores
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &s| {
            (lo.min(s), hi.max(s))
        });
    let text_top = h as i64 + (LEGEND_HEIGHT as i64 - GLYPH_ROWS * TEXT_SCALE) / 2;
    if low <= high {
        let low_label = format!("{low:.3}");
        draw_text(&mut out, GAP, text_top, &low_label, TEXT_COLOUR, TEXT_SCALE);
        let bar_left = GAP + text_width(&low_label, TEXT_SCALE) + GAP / 2;
        let bar_width = (w as i64 / 3).clamp(16, 200);
        for i in 0..bar_width {
            let score = low + (high - low) * i as f32 / (bar_width - 1) as f32;
            let x = bar_left + i;
            fill(
                &mut out,
                x,
                h as i64 + GAP,
                x,
                (h + LEGEND_HEIGHT) as i64 - GAP,
                pixel(colour(score)),
            );
        }
        let high_label = format!("{high:.3}");
        draw_text(
            &mut out,
            bar_left + bar_width + GAP / 2,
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

fn pixel(colour: [f32; 3]) -> Rgb<u8> {
    Rgb(colour.map(|c| c.round() as u8))
}

/// `render` with each pixel covered by kept patches tinted by the mean score of those
/// patches (patches overlap by half); pixels of no kept patch are left as they are.
fn tint(render: &RgbImage, view: &ViewScore) -> RgbImage {
    let (w, h) = render.dimensions();
    let mut sum = vec![0f32; (w * h) as usize];
    let mut count = vec![0u16; (w * h) as usize];
    for (patch, &score) in view.patches.iter().zip(&view.patch_scores) {
        for y in patch.y..patch.y + PATCH_SIZE {
            for x in patch.x..patch.x + PATCH_SIZE {
                let i = (y * w + x) as usize;
                sum[i] += score;
                count[i] += 1;
            }
        }
    }
    RgbImage::from_fn(w, h, |x, y| {
        let i = (y * w + x) as usize;
        let base = render.get_pixel(x, y).0;
        if count[i] == 0 {
            return Rgb(base);
        }
        let tint = colour(sum[i] / count[i] as f32);
        Rgb(std::array::from_fn(|c| {
            (0.45 * base[c] as f32 + 0.55 * tint[c]).round() as u8
        }))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::RENDER_WIDTH;
    use crate::patches::Patch;

    fn view(scores: &[f32]) -> ViewScore {
        ViewScore {
            score: 1.0,
            patches: (0..scores.len() as u32)
                .map(|k| Patch {
                    x: 32 * k,
                    y: 0,
                    coverage: 1.0,
                })
                .collect(),
            patch_scores: scores.to_vec(),
            silhouette_score: None,
        }
    }

    #[test]
    fn only_kept_patches_are_tinted() {
        let render = RgbImage::from_pixel(128, 64, Rgb([100, 100, 100]));
        let out = draw(&render, &view(&[1.0]), None);
        assert_eq!(
            out.get_pixel(10, 10).0,
            [(0.45f32 * 100.0 + 0.55 * 255.0).round() as u8, 45, 45]
        );
        assert_eq!(out.get_pixel(100, 10).0, [100, 100, 100]);
    }

    /// Dark text pixels in the legend strip between columns `x0` and `x1`.
    fn text_pixels(image: &RgbImage, top: u32, x0: u32, x1: u32) -> usize {
        (top..image.height())
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| *image.get_pixel(x, y) == TEXT_COLOUR)
            .count()
    }

    #[test]
    fn legend_shows_the_score_range_and_the_mos() {
        // A strip of a render's width.
        let (width, height) = (RENDER_WIDTH, 128);
        let render = RgbImage::from_fn(width, height, |x, y| {
            Rgb([(x % 251) as u8, (y * 2) as u8, 90])
        });
        let scores = [0.2, 0.05, 0.6];
        let out = draw(&render, &view(&scores), Some(3.42));
        assert_eq!(out.dimensions(), (width, height + LEGEND_HEIGHT));
        // The heatmap itself is as before the legend existed.
        let top = image::imageops::crop_imm(&out, 0, 0, width, height).to_image();
        assert_eq!(top, tint(&render, &view(&scores)));
        // The bar runs from the colour of the lowest patch score to that of the highest, on
        // the legend's middle row.
        let row = height + LEGEND_HEIGHT / 2;
        let bar: Vec<u32> = (0..width)
            .filter(|&x| {
                *out.get_pixel(x, row) != LEGEND_BACKGROUND && *out.get_pixel(x, row) != TEXT_COLOUR
            })
            .collect();
        let (first, last) = (bar[0], *bar.last().unwrap());
        assert_eq!(last - first + 1, 200);
        assert_eq!(*out.get_pixel(first, row), pixel(colour(0.05)));
        assert_eq!(*out.get_pixel(last, row), pixel(colour(0.6)));
        assert_ne!(pixel(colour(0.05)), pixel(colour(0.6)));
        // Labels left and right of the bar, and the MOS in the corner.
        assert!(text_pixels(&out, height, 0, first) > 0);
        assert!(text_pixels(&out, height, last + 1, last + 60) > 0);
        assert!(text_pixels(&out, height, width - 90, width) > 0);
        let without_mos = draw(&render, &view(&scores), None);
        assert_eq!(text_pixels(&without_mos, height, width - 90, width), 0);
    }
}

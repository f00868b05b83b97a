//! Per-patch scores drawn over the stimulus render, to see where the metric finds damage.

use image::{Rgb, RgbImage};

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

/// `render` with each pixel covered by kept patches tinted by the mean score of those
/// patches (patches overlap by half); pixels of no kept patch are left as they are.
pub fn draw(render: &RgbImage, view: &ViewScore) -> RgbImage {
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
    use crate::patches::Patch;

    #[test]
    fn only_kept_patches_are_tinted() {
        let render = RgbImage::from_pixel(128, 64, Rgb([100, 100, 100]));
        let view = ViewScore {
            score: 1.0,
            patches: vec![Patch {
                x: 0,
                y: 0,
                coverage: 1.0,
            }],
            patch_scores: vec![1.0],
            silhouette_score: None,
        };
        let out = draw(&render, &view);
        assert_eq!(
            out.get_pixel(10, 10).0,
            [(0.45f32 * 100.0 + 0.55 * 255.0).round() as u8, 45, 45]
        );
        assert_eq!(out.get_pixel(100, 10).0, [100, 100, 100]);
    }
}

//! Mip chains built on the CPU in linear light.
//!
//! Averaging sRGB codes directly would darken every minified texture; each level is the 2x2
//! box average of the level above, computed on linear values and re-encoded to sRGB.

use rayon::prelude::*;

use crate::conditions::{linear_to_srgb, srgb_to_linear};

/// One RGBA8 sRGB level.
pub(crate) struct Level {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// The full chain from `width` x `height` down to 1 x 1, the base level included.
pub(crate) fn mip_chain(width: u32, height: u32, rgba: &[u8]) -> Vec<Level> {
    let to_linear: Vec<f32> = (0..=255u8).map(srgb_to_linear).collect();
    let mut levels = vec![Level {
        width,
        height,
        rgba: rgba.to_vec(),
    }];
    loop {
        let prev = levels.last().expect("the base level is there");
        if prev.width == 1 && prev.height == 1 {
            break;
        }
        let (w, h) = ((prev.width / 2).max(1), (prev.height / 2).max(1));
        let (pw, ph) = (prev.width as usize, prev.height as usize);
        let src = &prev.rgba;
        let mut dst = vec![0u8; (w * h * 4) as usize];
        dst.par_chunks_mut(w as usize * 4)
            .enumerate()
            .for_each(|(y, row)| {
                let y0 = (2 * y).min(ph - 1);
                let y1 = (2 * y + 1).min(ph - 1);
                for x in 0..w as usize {
                    let x0 = (2 * x).min(pw - 1);
                    let x1 = (2 * x + 1).min(pw - 1);
                    for c in 0..4 {
                        let at = |xx: usize, yy: usize| src[(yy * pw + xx) * 4 + c];
                        let texels = [at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1)];
                        row[x * 4 + c] = if c == 3 {
                            // Alpha is linear already.
                            ((texels.iter().map(|&t| t as u32).sum::<u32>() + 2) / 4) as u8
                        } else {
                            linear_to_srgb(
                                texels.iter().map(|&t| to_linear[t as usize]).sum::<f32>() * 0.25,
                            )
                        };
                    }
                }
            });
        levels.push(Level {
            width: w,
            height: h,
            rgba: dst,
        });
    }
    levels
}

//! Mip chains built on the CPU in linear light.
//!
//! Averaging sRGB codes directly would darken every minified texture; each level is the 2x2
//! box average of the level above, computed on linear values and re-encoded to sRGB.

use std::sync::OnceLock;

use rayon::prelude::*;

use crate::conditions::{linear_to_srgb, srgb_to_linear};

/// One RGBA8 sRGB level.
pub(crate) struct Level {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// The chain below the `width` x `height` base level `rgba`, down to 1 x 1 (empty for a
/// 1 x 1 base).
pub(crate) fn levels_below(width: u32, height: u32, rgba: &[u8]) -> Vec<Level> {
    let to_linear: Vec<f32> = (0..=255u8).map(srgb_to_linear).collect();
    let encoder = SrgbEncoder::get();
    let mut levels: Vec<Level> = Vec::new();
    loop {
        let (pw, ph, src) = match levels.last() {
            Some(prev) => (prev.width as usize, prev.height as usize, &prev.rgba[..]),
            None => (width as usize, height as usize, rgba),
        };
        if pw == 1 && ph == 1 {
            break;
        }
        let (w, h) = ((pw / 2).max(1), (ph / 2).max(1));
        let mut dst = vec![0u8; w * h * 4];
        dst.par_chunks_mut(w * 4).enumerate().for_each(|(y, row)| {
            let y0 = (2 * y).min(ph - 1);
            let y1 = (2 * y + 1).min(ph - 1);
            for x in 0..w {
                let x0 = (2 * x).min(pw - 1);
                let x1 = (2 * x + 1).min(pw - 1);
                for c in 0..4 {
                    let at = |xx: usize, yy: usize| src[(yy * pw + xx) * 4 + c];
                    let texels = [at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1)];
                    row[x * 4 + c] = if c == 3 {
                        // Alpha is linear already.
                        ((texels.iter().map(|&t| t as u32).sum::<u32>() + 2) / 4) as u8
                    } else {
                        encoder.encode(
                            texels.iter().map(|&t| to_linear[t as usize]).sum::<f32>() * 0.25,
                        )
                    };
                }
            }
        });
        levels.push(Level {
            width: w as u32,
            height: h as u32,
            rgba: dst,
        });
    }
    levels
}

/// [`linear_to_srgb`] of a value in [0, 1], the same code without its `powf` (most of a mip
/// chain's time): the encoding only grows with its argument, so a code is found by comparing
/// the value with the least value of each code. A table by the value's upper 16 bits gives
/// the code at the start of its range of floats, and at most a step or two follow.
struct SrgbEncoder {
    /// `least[k]`: the least f32 in [0, 1] that [`linear_to_srgb`] encodes as `k` or more.
    least: [f32; 256],
    /// The code of the first float of each run of 2^16 floats from 0 to 1.
    by_upper_bits: Vec<u8>,
}

/// The bits of 1.0: every float in [0, 1] has bits up to these.
const ONE: u32 = 0x3f80_0000;

impl SrgbEncoder {
    fn get() -> &'static SrgbEncoder {
        static ENCODER: OnceLock<SrgbEncoder> = OnceLock::new();
        ENCODER.get_or_init(|| {
            let least = std::array::from_fn(|code| {
                // Bisection over the floats of [0, 1] in the order of their bits (their order
                // as numbers).
                let (mut low, mut high) = (0u32, ONE);
                while low < high {
                    let mid = low + (high - low) / 2;
                    if usize::from(linear_to_srgb(f32::from_bits(mid))) >= code {
                        high = mid;
                    } else {
                        low = mid + 1;
                    }
                }
                f32::from_bits(low)
            });
            let code_of = |l: f32| (least.partition_point(|&t| t <= l) - 1) as u8;
            let by_upper_bits = (0..=ONE >> 16)
                .map(|upper| code_of(f32::from_bits(upper << 16)))
                .collect();
            SrgbEncoder {
                least,
                by_upper_bits,
            }
        })
    }

    fn encode(&self, l: f32) -> u8 {
        let bits = l.to_bits();
        if bits > ONE {
            // Above 1, negative or NaN: not an average of texels.
            return linear_to_srgb(l);
        }
        let mut code = self.by_upper_bits[(bits >> 16) as usize];
        while code < 255 && self.least[usize::from(code) + 1] <= l {
            code += 1;
        }
        code
    }
}

#[cfg(test)]
mod tests {
    use super::{linear_to_srgb, SrgbEncoder, ONE};

    /// The encoder gives `linear_to_srgb`'s code for every one of the 1,065,353,217 floats
    /// of [0, 1] (5 s in a release build), and for what lies outside.
    #[test]
    fn the_encoder_gives_the_codes_of_linear_to_srgb() {
        let encoder = SrgbEncoder::get();
        for bits in 0..=ONE {
            let l = f32::from_bits(bits);
            if encoder.encode(l) != linear_to_srgb(l) {
                panic!(
                    "{l:e} (bits {bits:#x}): {} instead of {}",
                    encoder.encode(l),
                    linear_to_srgb(l)
                );
            }
        }
        for l in [-0.0, -1.0, 1.5, f32::NAN, f32::INFINITY] {
            assert_eq!(encoder.encode(l), linear_to_srgb(l), "{l}");
        }
        assert_eq!(encoder.least[1..].iter().filter(|&&t| t > 0.0).count(), 255);
    }
}

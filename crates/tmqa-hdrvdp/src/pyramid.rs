//! The steerable pyramid of matlabPyrTools 1.4 (`buildSpyr.m`, `reconSpyr.m`) with the
//! `sp3Filters` filters (four orientations) and its default `reflect1` edges.
//!
//! `corrDn` (MEX `corrDn.c` / `convolve.c`) correlates and then subsamples; `upConv`
//! (`upConv.c`) zero-upsamples and then convolves. Their `reflect1` edge handler
//! (`edges.c`) folds the filter back into the image, which is the same as padding with a
//! reflection about the edge pixel (`[2 1 | 0 1 2 ...]`) — applied to the input image for
//! `corrDn` and to the zero-upsampled grid for `upConv`. Both were checked against the
//! compiled MEX files under Octave to 1e-14 on random data.

use crate::constants::{BANDS, HI0, LO, LO0};
use crate::plane::Plane;
use rayon::prelude::*;

/// Side of `lofilt`, which bounds the pyramid height (`maxPyrHt.m`).
pub(crate) const LOFILT_SIZE: usize = 17;

/// Reflection about the edge pixels of a 0..n axis (`reflect1`).
fn reflect(i: isize, n: usize) -> usize {
    let n = n as isize;
    let r = if i < 0 {
        -i
    } else if i >= n {
        2 * (n - 1) - i
    } else {
        i
    };
    r as usize
}

/// `p` padded by `pad` on each side with `reflect1`.
fn pad_reflect(p: &Plane, pad: usize) -> Plane {
    let (ph, pw) = (p.h + 2 * pad, p.w + 2 * pad);
    let cols: Vec<usize> = (0..pw)
        .map(|x| reflect(x as isize - pad as isize, p.w))
        .collect();
    let mut out = Plane::new(ph, pw, 0.0);
    for y in 0..ph {
        let sy = reflect(y as isize - pad as isize, p.h);
        let src = &p.d[sy * p.w..(sy + 1) * p.w];
        for (o, &sx) in out.d[y * pw..(y + 1) * pw].iter_mut().zip(&cols) {
            *o = src[sx];
        }
    }
    out
}

/// Correlation of a padded plane with an n x n filter, sampled every `step` pixels from the
/// origin: `out(i, j) = sum f(r, c) padded(i * step + r, j * step + c)`. Rows of `padded`
/// flagged false in `nonzero` are all zero and skipped.
fn correlate_padded(
    padded: &Plane,
    nonzero: &[bool],
    filt: &[f64],
    n: usize,
    step: usize,
    (oh, ow): (usize, usize),
) -> Plane {
    let mut out = Plane::new(oh, ow, 0.0);
    let pw = padded.w;
    let phase_len = pw.div_ceil(step);
    out.d.par_chunks_mut(ow).enumerate().for_each(|(i, row)| {
        // The padded row split into its `step` column phases, so that every tap reads a
        // contiguous run: src[j * step + c] = phases[c % step][j + c / step].
        let mut phases = vec![0.0; step * phase_len];
        for r in (0..n).filter(|&r| nonzero[i * step + r]) {
            let src = &padded.d[(i * step + r) * pw..(i * step + r + 1) * pw];
            let src = if step == 1 {
                src
            } else {
                for (x, &v) in src.iter().enumerate() {
                    phases[(x % step) * phase_len + x / step] = v;
                }
                &phases[..]
            };
            for c in 0..n {
                let k = filt[r * n + c];
                let start = (c % step) * phase_len + c / step;
                for (o, &s) in row.iter_mut().zip(&src[start..start + ow]) {
                    *o += k * s;
                }
            }
        }
    });
    out
}

/// `corrDn(im, filt, 'reflect1', [step step], [1 1])`.
fn corr_dn(im: &Plane, filt: &[f64], step: usize) -> Plane {
    let n = (filt.len() as f64).sqrt() as usize;
    let padded = pad_reflect(im, n / 2);
    let all = vec![true; padded.h];
    let size = (im.h.div_ceil(step), im.w.div_ceil(step));
    correlate_padded(&padded, &all, filt, n, step, size)
}

/// `upConv(im, filt, 'reflect1', [step step], [1 1], [h w])`: the samples of `im` placed at
/// every `step`-th pixel of an h x w zero grid, then convolved with `filt`.
fn up_conv(im: &Plane, filt: &[f64], step: usize, h: usize, w: usize) -> Plane {
    let n = (filt.len() as f64).sqrt() as usize;
    let mut grid = Plane::new(h, w, 0.0);
    for y in 0..im.h {
        for x in 0..im.w {
            grid.d[y * step * w + x * step] = im.at(y, x);
        }
    }
    // Convolution is correlation with the filter turned by 180 degrees. The reflection keeps
    // the parity of a row, so the padded rows between samples stay zero.
    let flipped: Vec<f64> = filt.iter().rev().copied().collect();
    let pad = n / 2;
    let nonzero: Vec<bool> = (0..h + 2 * pad)
        .map(|r| reflect(r as isize - pad as isize, h).is_multiple_of(step))
        .collect();
    correlate_padded(&pad_reflect(&grid, pad), &nonzero, &flipped, n, 1, (h, w))
}

fn add_into(acc: &mut Plane, other: &Plane) {
    for (a, b) in acc.d.iter_mut().zip(&other.d) {
        *a += b;
    }
}

/// `maxPyrHt(size(im), size(lofilt, 1))`.
pub(crate) fn max_height(h: usize, w: usize) -> usize {
    if h < LOFILT_SIZE || w < LOFILT_SIZE {
        0
    } else {
        1 + max_height(h / 2, w / 2)
    }
}

/// The pyramid as HDR-VDP indexes it (`bands.sz` in `hdrvdp_visual_pathway.m`): band 0 is
/// the high-pass residual, bands 1..=height hold the four orientations of each level (finest
/// first), the last band is the low-pass residual.
pub(crate) type Bands = Vec<Vec<Plane>>;

/// `buildSpyr(im, 'auto', 'sp3Filters')`; `height` is [`max_height`] of the image, at least 1.
pub(crate) fn build(im: &Plane, height: usize) -> Bands {
    let mut bands = vec![vec![corr_dn(im, &HI0, 1)]];
    let mut lo = corr_dn(im, &LO0, 1);
    for _ in 0..height {
        let level: Vec<Plane> = BANDS.par_iter().map(|f| corr_dn(&lo, f, 1)).collect();
        bands.push(level);
        lo = corr_dn(&lo, &LO, 2);
    }
    bands.push(vec![lo]);
    bands
}

/// `reconSpyr(pyr, pind, 'sp3Filters')` over all levels and bands.
pub(crate) fn reconstruct(bands: &Bands) -> Plane {
    let height = bands.len() - 2;
    let mut res = bands[height + 1][0].clone();
    for level in (1..=height).rev() {
        let (h, w) = (bands[level][0].h, bands[level][0].w);
        let mut acc = up_conv(&res, &LO, 2, h, w);
        let parts: Vec<Plane> = bands[level]
            .par_iter()
            .zip(BANDS.par_iter())
            .map(|(b, f)| up_conv(b, f, 1, h, w))
            .collect();
        for p in &parts {
            add_into(&mut acc, p);
        }
        res = acc;
    }
    let hi = &bands[0][0];
    let (mut out, hi_part) = rayon::join(
        || up_conv(&res, &LO0, 1, hi.h, hi.w),
        || up_conv(hi, &HI0, 1, hi.h, hi.w),
    );
    add_into(&mut out, &hi_part);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(h: usize, w: usize) -> Plane {
        let mut p = Plane::new(h, w, 0.0);
        for y in 0..h {
            for x in 0..w {
                p.d[y * w + x] = ((x * 7 + y * 13) % 17) as f64 / 17.0 + (y as f64 * 0.3).sin();
            }
        }
        p
    }

    #[test]
    fn reflect_mirrors_about_the_edge_pixel() {
        assert_eq!(reflect(-2, 5), 2);
        assert_eq!(reflect(5, 5), 3);
        assert_eq!(reflect(3, 5), 3);
    }

    #[test]
    fn height_follows_max_pyr_ht() {
        // 550 x 650: 550, 275, 137, 68, 34, 17 are all >= 17; 8 is not.
        assert_eq!(max_height(550, 650), 6);
        assert_eq!(max_height(16, 100), 0);
        assert_eq!(max_height(17, 17), 1);
    }

    #[test]
    fn pyramid_reconstructs_its_input() {
        // sp3Filters is not a tight frame: on this sawtooth the reference's
        // reconSpyr(buildSpyr(im, 2, 'sp3Filters')) is off by at most 0.396085 (Octave).
        let im = ramp(40, 53);
        assert_eq!(max_height(40, 53), 2);
        let bands = build(&im, 2);
        assert_eq!(bands.len(), 2 + 2);
        assert_eq!((bands[2][0].h, bands[2][0].w), (20, 27));
        let rec = reconstruct(&bands);
        let err = im.zip(&rec, |a, b| (a - b).abs()).max();
        assert!((err - 0.396085).abs() < 1e-6, "reconstruction error {err}");
    }
}

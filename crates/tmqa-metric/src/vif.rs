//! VIFp, the pixel-domain visual information fidelity of Sheikh and Bovik ("Image information
//! and visual quality", IEEE TIP 15(2), 2006; the pixel-domain version of their `vifvec`
//! release), as PyPI's `piq` 0.8.0 computes it (`piq.vif_p` with its defaults, `piq/vif.py`).
//!
//! **Direction: higher = better; about 1 for identical images** (above 1 when the distorted
//! image has more contrast than the reference). Not symmetric: the reference comes first
//! here, which is piq's *second* argument (`vif_p(distorted, reference)`).
//!
//! The chain: luma 0.299 R + 0.587 G + 0.114 B on the 8-bit values; four scales with Gaussian
//! windows of side 17, 9, 5, 3 and sigma side / 5, each scale after the first reached by that
//! scale's window ('valid') and keeping every second pixel from the first; at each scale the
//! local variances and covariance over the window positions inside the image give the gain g
//! and the distortion variance of `distorted = g reference + v`, with piq's guards (1e-8), and
//! the information ratio sum log10(1 + g^2 s_ref^2 / (s_v^2 + 2)) over sum
//! log10(1 + s_ref^2 / 2) of all scales (the visual noise variance 2).
//! Agreement with piq is measured by `bench/panel/piq_compare.py`
//! (`bench/panel/piq_results.md`) and held by the golden values of `tests/vif.rs`.

use image::RgbImage;
use rayon::prelude::*;

use crate::{MetricError, Result};

/// The reference this module follows.
pub const VIF_VERSION: &str = "piq 0.8.0 vif_p (Sheikh and Bovik 2006, pixel domain)";

/// piq's guard against empty variances.
const EPS: f64 = 1e-8;
/// The visual noise variance `sigma_n_sq`.
const SIGMA_N_SQ: f64 = 2.0;
/// piq refuses smaller images (the first scale's window and three halvings).
const MIN_SIDE: u32 = 41;

/// VIFp of a pair (higher = better). Both images must have the same size, at least 41 x 41.
pub fn vif_p(reference: &RgbImage, distorted: &RgbImage) -> Result<f64> {
    if reference.dimensions() != distorted.dimensions() {
        return Err(MetricError::Input(format!(
            "VIF needs images of the same size: reference {}x{}, distorted {}x{}",
            reference.width(),
            reference.height(),
            distorted.width(),
            distorted.height()
        )));
    }
    let (w, h) = reference.dimensions();
    if w < MIN_SIDE || h < MIN_SIDE {
        return Err(MetricError::Input(format!(
            "VIF needs at least {MIN_SIDE}x{MIN_SIDE} pixels: the images are {w}x{h}"
        )));
    }
    let luma = |img: &RgbImage| Plane {
        w: w as usize,
        h: h as usize,
        v: img
            .pixels()
            .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
            .collect(),
    };
    let (mut r, mut d) = (luma(reference), luma(distorted));
    let (mut num, mut den) = (0.0, 0.0);
    for scale in 0..4 {
        let side = (1 << (4 - scale)) + 1;
        let g = gaussian(side);
        if scale > 0 {
            r = filter_valid(&r, &g).subsample();
            d = filter_valid(&d, &g).subsample();
        }
        let planes = vec![
            r.clone(),
            d.clone(),
            r.product(&r),
            d.product(&d),
            r.product(&d),
        ];
        let f: Vec<Plane> = planes.par_iter().map(|p| filter_valid(p, &g)).collect();
        let (mu_r, mu_d, rr, dd, rd) = (&f[0].v, &f[1].v, &f[2].v, &f[3].v, &f[4].v);
        let (n, e) = (0..mu_r.len())
            .map(|i| {
                information(
                    rr[i] - mu_r[i] * mu_r[i],
                    dd[i] - mu_d[i] * mu_d[i],
                    rd[i] - mu_r[i] * mu_d[i],
                )
            })
            .fold((0.0, 0.0), |(a, b), (n, e)| (a + n, b + e));
        num += n;
        den += e;
    }
    Ok((num + EPS) / (den + EPS))
}

/// One window's terms (distorted information, reference information) from the local
/// variances of the reference and of the distorted image and their covariance, with the
/// guards of piq's vif_p in its order.
fn information(var_ref: f64, var_dist: f64, cov: f64) -> (f64, f64) {
    let var_ref = var_ref.max(0.0);
    let var_dist = var_dist.max(0.0);
    let mut g = cov / (var_ref + EPS);
    let mut var_v = var_dist - g * cov;
    let var_ref = if var_ref >= EPS {
        var_ref
    } else {
        g = 0.0;
        var_v = var_dist;
        0.0
    };
    if var_dist < EPS {
        g = 0.0;
        var_v = 0.0;
    }
    if g < 0.0 {
        var_v = var_dist;
        g = 0.0;
    }
    if var_v <= EPS {
        var_v = EPS;
    }
    (
        (1.0 + g * g * var_ref / (var_v + SIGMA_N_SQ)).log10(),
        (1.0 + var_ref / SIGMA_N_SQ).log10(),
    )
}

#[derive(Clone)]
struct Plane {
    w: usize,
    h: usize,
    v: Vec<f64>,
}

impl Plane {
    fn product(&self, other: &Plane) -> Plane {
        Plane {
            w: self.w,
            h: self.h,
            v: self.v.iter().zip(&other.v).map(|(a, b)| a * b).collect(),
        }
    }

    /// Every second row and column from the first (`[::2, ::2]`).
    fn subsample(&self) -> Plane {
        let (w, h) = (self.w.div_ceil(2), self.h.div_ceil(2));
        let mut v = Vec::with_capacity(w * h);
        for y in 0..h {
            v.extend((0..w).map(|x| self.v[2 * y * self.w + 2 * x]));
        }
        Plane { w, h, v }
    }
}

/// piq's `gaussian_filter(side, side / 5)`, which is the outer product of this normalised
/// 1-D Gaussian.
fn gaussian(side: usize) -> Vec<f64> {
    let sigma = side as f64 / 5.0;
    let c = (side as f64 - 1.0) / 2.0;
    let g: Vec<f64> = (0..side)
        .map(|i| (-(i as f64 - c).powi(2) / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f64 = g.iter().sum();
    g.iter().map(|v| v / sum).collect()
}

/// 2-D correlation with the separable window over the positions fully inside ('valid').
fn filter_valid(p: &Plane, g: &[f64]) -> Plane {
    let k = g.len();
    let (wo, ho) = (p.w + 1 - k, p.h + 1 - k);
    let mut horiz = vec![0.0; wo * p.h];
    for y in 0..p.h {
        let row = &p.v[y * p.w..(y + 1) * p.w];
        for x in 0..wo {
            horiz[y * wo + x] = g.iter().zip(&row[x..x + k]).map(|(a, b)| a * b).sum();
        }
    }
    let mut v = vec![0.0; wo * ho];
    for y in 0..ho {
        let o = &mut v[y * wo..(y + 1) * wo];
        for (j, gj) in g.iter().enumerate() {
            for (a, b) in o.iter_mut().zip(&horiz[(y + j) * wo..(y + j + 1) * wo]) {
                *a += gj * b;
            }
        }
    }
    Plane { w: wo, h: ho, v }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guards_follow_piq() {
        // A flat reference window: no information either way.
        assert_eq!(information(0.0, 5.0, 0.0), (0.0, 0.0));
        // Anti-correlated: the gain is dropped and the distortion is all noise.
        let (n, e) = information(4.0, 9.0, -3.0);
        assert_eq!(n, 0.0);
        assert!((e - (1.0f64 + 2.0).log10()).abs() < 1e-15);
        // The distorted window equal to the reference: the noise variance floors at 1e-8.
        let (n, e) = information(4.0, 4.0, 4.0);
        assert!(
            (n - (1.0 + 4.0 * (1.0f64 - 1e-8 / 4.0).powi(2) / (EPS + 2.0)).log10()).abs() < 1e-12
        );
        assert!((e - 3.0f64.log10()).abs() < 1e-15);
    }
}

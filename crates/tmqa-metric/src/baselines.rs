//! Classic full-reference image metrics computed on the same renders as the learned score:
//! PSNR, SSIM and MS-SSIM, on 8-bit RGB with data range 255, channels averaged.
//!
//! SSIM follows Wang et al. 2004 as scikit-image computes it with `gaussian_weights=True`
//! (sigma 1.5, 11 x 11 window, population covariances, K1 = 0.01, K2 = 0.03), averaging the
//! SSIM map over the pixels where the window lies fully inside the image. MS-SSIM follows
//! Wang, Simoncelli and Bovik 2003 as `pytorch-msssim` computes it: five scales with weights
//! (0.0448, 0.2856, 0.3001, 0.2363, 0.1333), contrast-structure terms at the first four and
//! SSIM at the last, negative terms clamped at 0, 2 x 2 average pooling between scales with
//! zero padding of odd sides.

use image::RgbImage;

const DATA_RANGE: f64 = 255.0;
const SIGMA: f64 = 1.5;
/// scipy's `truncate = 3.5` gives radius int(3.5 * 1.5 + 0.5) = 5, an 11-tap window.
const RADIUS: usize = 5;
const C1: f64 = (0.01 * DATA_RANGE) * (0.01 * DATA_RANGE);
const C2: f64 = (0.03 * DATA_RANGE) * (0.03 * DATA_RANGE);
const MS_SSIM_WEIGHTS: [f64; 5] = [0.0448, 0.2856, 0.3001, 0.2363, 0.1333];

/// The three baselines of one image pair.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Baselines {
    /// Infinite for identical images (serialised as null).
    pub psnr: f64,
    pub ssim: f64,
    /// None when the image is too small for five scales (shorter side <= 160).
    pub ms_ssim: Option<f64>,
}

pub fn baselines(reference: &RgbImage, distorted: &RgbImage) -> Baselines {
    ReferenceTerms::new(reference).baselines(distorted)
}

fn assert_same_size(a: &RgbImage, b: &RgbImage) {
    assert_eq!(
        a.dimensions(),
        b.dimensions(),
        "baselines compare images of one size"
    );
}

/// 10 log10(255^2 / MSE) over all samples.
pub fn psnr(reference: &RgbImage, distorted: &RgbImage) -> f64 {
    assert_same_size(reference, distorted);
    let squared: f64 = reference
        .as_raw()
        .iter()
        .zip(distorted.as_raw())
        .map(|(&a, &b)| (a as f64 - b as f64).powi(2))
        .sum();
    let mse = squared / reference.as_raw().len() as f64;
    10.0 * (DATA_RANGE * DATA_RANGE / mse).log10()
}

/// Mean SSIM over the three channels.
pub fn ssim(reference: &RgbImage, distorted: &RgbImage) -> f64 {
    ReferenceTerms::with_scales(reference, 1)
        .ssim_and_ms_ssim(distorted)
        .0
}

/// Mean MS-SSIM over the three channels.
pub fn ms_ssim(reference: &RgbImage, distorted: &RgbImage) -> Option<f64> {
    ReferenceTerms::new(reference).ssim_and_ms_ssim(distorted).1
}

/// Whether an image is large enough for MS-SSIM's five scales.
fn has_all_scales(image: &RgbImage) -> bool {
    let smallest = image.width().min(image.height()) as usize;
    smallest > 2 * RADIUS * (1 << (MS_SSIM_WEIGHTS.len() - 1))
}

/// What SSIM and MS-SSIM need of one scale of one reference channel: its samples, their
/// local mean and local mean square.
struct ReferenceScale {
    plane: Plane,
    mean: Plane,
    mean_square: Plane,
}

/// The terms of a reference image that the baselines of every stimulus compared with it
/// share, computed once: manifest scoring compares hundreds of stimuli with each reference
/// render. [`ReferenceTerms::baselines`] gives the same values, bit for bit, as
/// [`baselines`].
pub struct ReferenceTerms {
    image: RgbImage,
    /// Per channel, the scales MS-SSIM uses (only the first when the image is too small).
    channels: [Vec<ReferenceScale>; 3],
}

impl ReferenceTerms {
    pub fn new(reference: &RgbImage) -> Self {
        let scales = if has_all_scales(reference) {
            MS_SSIM_WEIGHTS.len()
        } else {
            1
        };
        Self::with_scales(reference, scales)
    }

    fn with_scales(reference: &RgbImage, scales: usize) -> Self {
        let channels = channels(reference).map(|mut plane| {
            let mut levels = Vec::with_capacity(scales);
            for level in 0..scales {
                let next = (level + 1 < scales).then(|| plane.half());
                let mean = plane.gaussian_valid();
                let mean_square = plane.map2(&plane, |a, b| a * b).gaussian_valid();
                levels.push(ReferenceScale {
                    plane,
                    mean,
                    mean_square,
                });
                match next {
                    Some(half) => plane = half,
                    None => break,
                }
            }
            levels
        });
        Self {
            image: reference.clone(),
            channels,
        }
    }

    /// The three baselines of `distorted` against this reference.
    pub fn baselines(&self, distorted: &RgbImage) -> Baselines {
        let (ssim, ms_ssim) = self.ssim_and_ms_ssim(distorted);
        Baselines {
            psnr: psnr(&self.image, distorted),
            ssim,
            ms_ssim,
        }
    }

    /// Mean SSIM and mean MS-SSIM over the channels; SSIM is MS-SSIM's first scale, computed
    /// once for both.
    fn ssim_and_ms_ssim(&self, distorted: &RgbImage) -> (f64, Option<f64>) {
        assert_same_size(&self.image, distorted);
        let all_scales = self.channels[0].len() == MS_SSIM_WEIGHTS.len();
        let per_channel: Vec<(f64, f64)> = self
            .channels
            .iter()
            .zip(channels(distorted))
            .map(|(scales, mut y)| {
                let (first_ssim, first_cs) = ssim_terms(&scales[0], &y);
                if !all_scales {
                    return (first_ssim, 0.0);
                }
                let mut product = first_cs.max(0.0).powf(MS_SSIM_WEIGHTS[0]);
                for (level, (scale, weight)) in
                    scales.iter().zip(MS_SSIM_WEIGHTS).enumerate().skip(1)
                {
                    y = y.half();
                    let (ssim, cs) = ssim_terms(scale, &y);
                    product *= if level + 1 == MS_SSIM_WEIGHTS.len() {
                        ssim.max(0.0).powf(weight)
                    } else {
                        cs.max(0.0).powf(weight)
                    };
                }
                (first_ssim, product)
            })
            .collect();
        let ssim = per_channel.iter().map(|t| t.0).sum::<f64>() / 3.0;
        let ms_ssim = all_scales.then(|| per_channel.iter().map(|t| t.1).sum::<f64>() / 3.0);
        (ssim, ms_ssim)
    }
}

/// One channel as f64 samples, row-major.
#[derive(Debug, Clone)]
struct Plane {
    width: usize,
    height: usize,
    data: Vec<f64>,
}

fn channels(image: &RgbImage) -> [Plane; 3] {
    let (width, height) = (image.width() as usize, image.height() as usize);
    std::array::from_fn(|c| Plane {
        width,
        height,
        data: image.pixels().map(|p| p.0[c] as f64).collect(),
    })
}

fn gaussian_kernel() -> [f64; 2 * RADIUS + 1] {
    let mut kernel = std::array::from_fn(|i| {
        let x = i as f64 - RADIUS as f64;
        (-0.5 * x * x / (SIGMA * SIGMA)).exp()
    });
    let total: f64 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= total);
    kernel
}

impl Plane {
    fn map2(&self, other: &Plane, f: impl Fn(f64, f64) -> f64) -> Plane {
        Plane {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(&a, &b)| f(a, b))
                .collect(),
        }
    }

    /// Separable Gaussian filter over the positions where the window fits ("valid"): the
    /// border pixels scikit-image crops after filtering are never produced. Each output sums
    /// its taps in kernel order; the loops run along rows so that they vectorize, four f64
    /// lanes wide where the CPU has AVX2 (x86-64's baseline has two). Either way each tap is a
    /// multiply and an add, rounded apart (Rust never fuses them into an FMA on its own), so
    /// the sums are the same bits on every CPU.
    fn gaussian_valid(&self) -> Plane {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.gaussian_valid_avx2() };
        }
        self.gaussian_valid_portable()
    }

    /// [`Plane::gaussian_valid`]'s loops compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn gaussian_valid_avx2(&self) -> Plane {
        self.gaussian_valid_portable()
    }

    #[inline(always)]
    fn gaussian_valid_portable(&self) -> Plane {
        const TAPS: usize = 2 * RADIUS + 1;
        let kernel = gaussian_kernel();
        let (w, h) = (self.width - TAPS + 1, self.height - TAPS + 1);
        // Each output's taps are summed in a register, in kernel order from 0.0; the loop over
        // the outputs is the one that vectorizes.
        let mut rows = vec![0.0; w * self.height];
        for (line, out) in self
            .data
            .chunks_exact(self.width)
            .zip(rows.chunks_exact_mut(w))
        {
            for (x, o) in out.iter_mut().enumerate() {
                let mut sum = 0.0;
                for (i, &k) in kernel.iter().enumerate() {
                    sum += k * line[x + i];
                }
                *o = sum;
            }
        }
        let mut out = vec![0.0; w * h];
        for (y, dst) in out.chunks_exact_mut(w).enumerate() {
            let window = &rows[y * w..(y + TAPS) * w];
            for (x, o) in dst.iter_mut().enumerate() {
                let mut sum = 0.0;
                for (i, &k) in kernel.iter().enumerate() {
                    sum += k * window[i * w + x];
                }
                *o = sum;
            }
        }
        Plane {
            width: w,
            height: h,
            data: out,
        }
    }

    /// 2 x 2 average pooling, stride 2; an odd side gets one zero sample of padding on each
    /// end, counted in the average (torch's `avg_pool2d(padding = side % 2)`).
    fn half(&self) -> Plane {
        let (pad_x, pad_y) = (self.width % 2, self.height % 2);
        let (w, h) = (
            (self.width + 2 * pad_x - 2) / 2 + 1,
            (self.height + 2 * pad_y - 2) / 2 + 1,
        );
        let sample = |x: isize, y: isize| {
            if x < 0 || y < 0 || x >= self.width as isize || y >= self.height as isize {
                0.0
            } else {
                self.data[y as usize * self.width + x as usize]
            }
        };
        let mut data = Vec::with_capacity(w * h);
        for oy in 0..h {
            for ox in 0..w {
                let (x0, y0) = (
                    (2 * ox) as isize - pad_x as isize,
                    (2 * oy) as isize - pad_y as isize,
                );
                data.push(
                    (sample(x0, y0)
                        + sample(x0 + 1, y0)
                        + sample(x0, y0 + 1)
                        + sample(x0 + 1, y0 + 1))
                        / 4.0,
                );
            }
        }
        Plane {
            width: w,
            height: h,
            data,
        }
    }
}

/// Mean SSIM and mean contrast-structure term of one channel pair, the reference's part
/// given.
fn ssim_terms(x: &ReferenceScale, y: &Plane) -> (f64, f64) {
    let (mu_x, xx) = (&x.mean, &x.mean_square);
    let mu_y = y.gaussian_valid();
    let yy = y.map2(y, |a, b| a * b).gaussian_valid();
    let xy = x.plane.map2(y, |a, b| a * b).gaussian_valid();
    let n = mu_x.data.len();
    let (mut ssim_sum, mut cs_sum) = (0.0, 0.0);
    for i in 0..n {
        let (mx, my) = (mu_x.data[i], mu_y.data[i]);
        let var_x = xx.data[i] - mx * mx;
        let var_y = yy.data[i] - my * my;
        let cov = xy.data[i] - mx * my;
        let cs = (2.0 * cov + C2) / (var_x + var_y + C2);
        ssim_sum += (2.0 * mx * my + C1) / (mx * mx + my * my + C1) * cs;
        cs_sum += cs;
    }
    (ssim_sum / n as f64, cs_sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::Plane;

    /// The Gaussian filter that runs (AVX2 where the CPU has it) gives the same bits as the
    /// portable loops, on a plane of odd size with values of every magnitude.
    #[test]
    fn the_gaussian_filter_is_the_same_bits_on_every_path() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let (width, height) = (97, 61);
        let data = (0..width * height)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 * 10f64.powi((state % 7) as i32 - 3)
            })
            .collect();
        let plane = Plane {
            width,
            height,
            data,
        };
        let (fast, portable) = (plane.gaussian_valid(), plane.gaussian_valid_portable());
        assert_eq!((fast.width, fast.height), (width - 10, height - 10));
        let bits = |p: &Plane| p.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&fast), bits(&portable));
    }
}

//! Filtering in the Fourier domain as `fast_conv_fft.m` does it: the image is padded (after
//! its last row and column) to twice its size with a constant, transformed, multiplied by a
//! real zero-phase filter given on that doubled grid, transformed back, and cropped.

use crate::plane::Plane;
use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// `create_cycdeg_image([h w], pix_per_deg)` for even h and w (HDR-VDP only asks for doubled
/// sizes): the spatial frequency in cycles per degree of each FFT coefficient, unshifted.
pub(crate) fn cycdeg(h: usize, w: usize, pix_per_deg: f64) -> Plane {
    debug_assert!(h.is_multiple_of(2) && w.is_multiple_of(2));
    let axis = |n: usize| -> Vec<f64> {
        let nyquist = 0.5 * pix_per_deg;
        let half = n / 2;
        let step = nyquist / half as f64;
        let mut v = linspace(0.0, nyquist - step, half);
        v.extend(linspace(-nyquist, -step, half));
        v
    };
    let (xx, yy) = (axis(w), axis(h));
    let mut d = Plane::new(h, w, 0.0);
    for (y, &fy) in yy.iter().enumerate() {
        for (x, &fx) in xx.iter().enumerate() {
            d.d[y * w + x] = (fx * fx + fy * fy).sqrt();
        }
    }
    d
}

/// MATLAB's `linspace(a, b, n)`.
pub(crate) fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![b],
        _ => {
            let mut v: Vec<f64> = (0..n - 1)
                .map(|i| a + i as f64 * (b - a) / (n - 1) as f64)
                .collect();
            v.push(b);
            v
        }
    }
}

/// In-place 2-D FFT (forward or inverse, unnormalised) of an h x w row-major array. Only
/// the first `rows_in` rows are transformed along x on the way in (the others must be
/// constant: their transform is the constant times w at frequency 0), and only the first
/// `rows_out` rows are transformed along x on the way out (the others are left stale).
fn fft2(
    data: &mut [Complex64],
    h: usize,
    w: usize,
    inverse: bool,
    rows_in: usize,
    rows_out: usize,
) {
    let mut planner = FftPlanner::<f64>::new();
    let (row_fft, col_fft) = if inverse {
        (planner.plan_fft_inverse(w), planner.plan_fft_inverse(h))
    } else {
        (planner.plan_fft_forward(w), planner.plan_fft_forward(h))
    };
    if inverse {
        // Columns first, so that only the wanted rows need the x transform.
        transform_columns(data, h, w, &*col_fft);
        data[..rows_out * w]
            .par_chunks_mut(w)
            .for_each(|row| row_fft.process(row));
    } else {
        data[..rows_in * w]
            .par_chunks_mut(w)
            .for_each(|row| row_fft.process(row));
        data[rows_in * w..].par_chunks_mut(w).for_each(|row| {
            let c = row[0];
            row.fill(Complex64::default());
            row[0] = c * w as f64;
        });
        transform_columns(data, h, w, &*col_fft);
    }
}

/// The FFT of every column: transpose, transform the rows, transpose back.
fn transform_columns(data: &mut [Complex64], h: usize, w: usize, col_fft: &dyn rustfft::Fft<f64>) {
    let mut t = vec![Complex64::default(); h * w];
    t.par_chunks_mut(h).enumerate().for_each(|(x, col)| {
        for (y, c) in col.iter_mut().enumerate() {
            *c = data[y * w + x];
        }
        col_fft.process(col);
    });
    data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, c) in row.iter_mut().enumerate() {
            *c = t[x * h + y];
        }
    });
}

/// `fast_conv_fft(a, filter, pad_a)` and, when given, the same for `b`: the two real images
/// travel as the real and imaginary parts of one complex transform, which the real,
/// even-symmetric filter keeps apart.
pub(crate) fn conv_fft(
    a: &Plane,
    b: Option<&Plane>,
    filter: &Plane,
    pad_a: f64,
    pad_b: f64,
) -> (Plane, Option<Plane>) {
    let (fh, fw) = (filter.h, filter.w);
    let mut z = vec![Complex64::new(pad_a, if b.is_some() { pad_b } else { 0.0 }); fh * fw];
    for y in 0..a.h {
        for x in 0..a.w {
            z[y * fw + x].re = a.at(y, x);
            if let Some(b) = b {
                z[y * fw + x].im = b.at(y, x);
            }
        }
    }
    fft2(&mut z, fh, fw, false, a.h, a.h);
    let norm = 1.0 / (fh * fw) as f64;
    z.par_iter_mut()
        .zip(filter.d.par_iter())
        .for_each(|(c, &f)| *c *= f * norm);
    fft2(&mut z, fh, fw, true, a.h, a.h);
    let crop = |part: fn(&Complex64) -> f64| {
        let mut p = Plane::new(a.h, a.w, 0.0);
        for y in 0..a.h {
            for x in 0..a.w {
                p.d[y * a.w + x] = part(&z[y * fw + x]);
            }
        }
        p
    };
    (crop(|c| c.re), b.map(|_| crop(|c| c.im)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycdeg_layout_matches_the_reference() {
        // 4 x 4 at 8 ppd: nyquist 4, axis [0 2 -4 -2].
        let d = cycdeg(4, 4, 8.0);
        assert_eq!(&d.d[0..4], &[0.0, 2.0, 4.0, 2.0]);
        assert!((d.at(1, 1) - 8f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn unit_filter_returns_both_images() {
        let a = Plane {
            h: 2,
            w: 3,
            d: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        };
        let b = a.map(|v| -2.0 * v);
        let (ra, rb) = conv_fft(&a, Some(&b), &Plane::new(4, 6, 1.0), 0.5, 7.0);
        let rb = rb.unwrap();
        for i in 0..6 {
            assert!((ra.d[i] - a.d[i]).abs() < 1e-12);
            assert!((rb.d[i] - b.d[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn dc_filter_gives_the_padded_mean() {
        // A filter passing only the zero frequency returns the mean of the padded image.
        let a = Plane::new(2, 2, 4.0);
        let mut f = Plane::new(4, 4, 0.0);
        f.d[0] = 1.0;
        let (r, _) = conv_fft(&a, None, &f, 0.0, 0.0);
        assert!(r.d.iter().all(|&v| (v - 1.0).abs() < 1e-12));
    }
}

//! `imresize(A, [rows cols])` with its defaults, as HDR-VDP calls it: bicubic (Keys,
//! a = -0.5), antialiased when shrinking (the kernel is stretched by 1/scale), half-sample
//! symmetric edges, and each output pixel's weights normalised to sum to one (MATLAB's
//! `contributions`). Octave's image package (2.14) omits that normalisation (feature
//! `octave-imresize`); the difference is below 2e-5 of the value for the pyramid's scales
//! (see bench/panel/hdrvdp_results.md).

use crate::plane::Plane;

fn cubic(x: f64) -> f64 {
    let a = x.abs();
    let (a2, a3) = (a * a, a * a * a);
    if a <= 1.0 {
        1.5 * a3 - 2.5 * a2 + 1.0
    } else if a <= 2.0 {
        -0.5 * a3 + 2.5 * a2 - 4.0 * a + 2.0
    } else {
        0.0
    }
}

/// Source indices and weights of each output sample along one axis of length `n_in`.
fn contributions(n_in: usize, n_out: usize) -> Vec<Vec<(usize, f64)>> {
    let scale = n_out as f64 / n_in as f64;
    let (kernel_width, stretch) = if scale < 1.0 {
        (4.0 / scale, scale)
    } else {
        (4.0, 1.0)
    };
    let taps = kernel_width.ceil() as isize + 2;
    (1..=n_out)
        .map(|x| {
            // Output pixel centre in input coordinates (1-based, as in MATLAB).
            let u = x as f64 / scale + 0.5 * (1.0 - 1.0 / scale);
            let left = (u - kernel_width / 2.0).floor() as isize;
            let mut w: Vec<(usize, f64)> = (0..taps)
                .map(|t| {
                    let i = left + t;
                    let weight = stretch * cubic(stretch * (u - i as f64));
                    // Half-sample symmetric padding of the 1-based index i.
                    let period = 2 * n_in as isize;
                    let m = (i - 1).rem_euclid(period);
                    let src = if m < n_in as isize { m } else { period - 1 - m };
                    (src as usize, weight)
                })
                .filter(|&(_, weight)| weight != 0.0)
                .collect();
            // MATLAB normalises each output pixel's weights. Octave's image package, which
            // the bench's reference run uses, does not: the `octave-imresize` feature follows
            // it, for that comparison only.
            if !cfg!(feature = "octave-imresize") {
                let sum: f64 = w.iter().map(|&(_, weight)| weight).sum();
                for (_, weight) in &mut w {
                    *weight /= sum;
                }
            }
            w
        })
        .collect()
}

/// `imresize(p, [h w])`; the identity when the size already matches.
pub(crate) fn imresize(p: &Plane, h: usize, w: usize) -> Plane {
    if (p.h, p.w) == (h, w) {
        return p.clone();
    }
    // Columns first, then rows, as Octave's imresize does; the order changes only rounding.
    let mut tmp = p.clone();
    if w != p.w {
        let cw = contributions(p.w, w);
        let mut out = Plane::new(p.h, w, 0.0);
        for y in 0..p.h {
            let src = &p.d[y * p.w..(y + 1) * p.w];
            for (x, c) in cw.iter().enumerate() {
                out.d[y * w + x] = c.iter().map(|&(i, k)| k * src[i]).sum();
            }
        }
        tmp = out;
    }
    if h != p.h {
        let ch = contributions(p.h, h);
        let mut out = Plane::new(h, w, 0.0);
        for (y, c) in ch.iter().enumerate() {
            let row = &mut out.d[y * w..(y + 1) * w];
            for &(i, k) in c {
                for (o, &s) in row.iter_mut().zip(&tmp.d[i * w..(i + 1) * w]) {
                    *o += k * s;
                }
            }
        }
        tmp = out;
    }
    tmp
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_constants_and_halves_a_ramp() {
        // Octave's unnormalised weights sum to 1 within 1.3e-5 at these scales (measured there).
        let tol = if cfg!(feature = "octave-imresize") {
            4e-5
        } else {
            1e-12
        };
        let c = imresize(&Plane::new(275, 325, 3.0), 138, 163);
        assert!(c.d.iter().all(|&v| (v - 3.0).abs() < tol));
        // Shrinking a linear ramp by 2 gives the ramp at the output pixel centres, away from
        // the edges: output x (0-based) sits at input 2x + 0.5.
        let mut r = Plane::new(1, 40, 0.0);
        for x in 0..40 {
            r.d[x] = x as f64;
        }
        let s = imresize(&r, 1, 20);
        for x in 4..16 {
            assert!(
                (s.d[x] - (2.0 * x as f64 + 0.5)).abs() < 1e-12,
                "{x}: {}",
                s.d[x]
            );
        }
    }

    #[test]
    fn enlarging_interpolates_samples() {
        // Doubling: output pixel 2k+1 (0-based) sits at input k + 0.75; a ramp stays a ramp.
        let mut r = Plane::new(10, 1, 0.0);
        for y in 0..10 {
            r.d[y] = y as f64;
        }
        let s = imresize(&r, 20, 1);
        assert!((s.d[9] - 4.25).abs() < 1e-12, "{}", s.d[9]);
    }
}

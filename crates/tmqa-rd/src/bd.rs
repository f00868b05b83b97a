//! The Bjontegaard delta between two rate-quality curves (G. Bjontegaard, "Calculation of
//! average PSNR differences between RD-curves", VCEG-M33, 2001), with predicted MOS as the
//! quality: BD-rate, the mean size change at equal quality, and BD-quality, the mean quality
//! change at equal size.
//!
//! Each curve is interpolated as log10(bytes) against quality (for BD-rate) or quality
//! against log10(bytes) (for BD-quality), both interpolants are integrated over the interval
//! of the interpolation variable where the curves overlap, and the mean difference of the
//! integrals is the delta (`10^d - 1` as a percentage for the rate). [`Method::Cubic`] is
//! VCEG-M33's least-squares cubic polynomial through all points; [`Method::Pchip`] is the
//! piecewise cubic Hermite interpolant with monotone (Fritsch-Carlson) slopes that later
//! practice (VCEG-AL22, JVET's common test conditions) uses because a cubic through more
//! than four points may overshoot.

use serde::Serialize;

/// At least this many points per curve: a cubic has four coefficients.
pub const MIN_POINTS: usize = 4;

/// How a curve is interpolated between its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Cubic,
    Pchip,
}

/// What cannot give a delta.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BdError {
    #[error(
        "{curve} has {points} distinct points; the Bjontegaard delta needs at least {MIN_POINTS}"
    )]
    TooFewPoints { curve: &'static str, points: usize },
    #[error("the curves do not overlap in {axis}: {anchor:?} against {test:?}")]
    NoOverlap {
        axis: &'static str,
        anchor: (f64, f64),
        test: (f64, f64),
    },
    #[error("{curve} has a size or quality that is not a positive finite number")]
    BadValue { curve: &'static str },
}

/// The delta of a test curve against an anchor curve. Each half needs the curves to overlap
/// on its axis: curves of one quality range but different sizes have a BD-rate and no
/// BD-quality (`None`), and the other way round.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Delta {
    /// Mean size change at equal quality, in percent (negative: the test is smaller).
    pub rate_percent: Option<f64>,
    /// Mean quality change at equal size (positive: the test is better).
    pub quality: Option<f64>,
    /// The quality interval BD-rate is averaged over.
    pub quality_overlap: Option<(f64, f64)>,
    /// The log10(bytes) interval BD-quality is averaged over.
    pub log_bytes_overlap: Option<(f64, f64)>,
}

/// The delta of `test` against `anchor`, each a list of (bytes, quality) points; an error
/// when the curves overlap on neither axis.
pub fn delta(anchor: &[(f64, f64)], test: &[(f64, f64)], method: Method) -> Result<Delta, BdError> {
    let log = |points: &[(f64, f64)], curve| -> Result<Vec<(f64, f64)>, BdError> {
        points
            .iter()
            .map(|&(bytes, quality)| {
                if bytes > 0.0 && bytes.is_finite() && quality.is_finite() {
                    Ok((bytes.log10(), quality))
                } else {
                    Err(BdError::BadValue { curve })
                }
            })
            .collect()
    };
    let (anchor, test) = (log(anchor, "the anchor")?, log(test, "the test")?);
    let swap = |points: &[(f64, f64)]| points.iter().map(|&(r, q)| (q, r)).collect::<Vec<_>>();
    let rate = mean_difference(&swap(&anchor), &swap(&test), method, "quality");
    let quality = mean_difference(&anchor, &test, method, "log10(bytes)");
    // A missing overlap costs only its half; any other error, or none overlapping, is the
    // whole delta's.
    for result in [&rate, &quality] {
        if let Err(e) = result {
            if !matches!(e, BdError::NoOverlap { .. }) {
                return Err(e.clone());
            }
        }
    }
    let (rate, quality) = match (rate, quality) {
        (Err(e), Err(_)) => return Err(e),
        (rate, quality) => (rate.ok(), quality.ok()),
    };
    Ok(Delta {
        rate_percent: rate.map(|(d, _)| (10f64.powf(d) - 1.0) * 100.0),
        quality: quality.map(|(d, _)| d),
        quality_overlap: rate.map(|(_, o)| o),
        log_bytes_overlap: quality.map(|(_, o)| o),
    })
}

/// The mean over the overlap of the curves' x ranges of test(x) - anchor(x), each curve
/// interpolated through its (x, y) points by `method`; and the overlap.
fn mean_difference(
    anchor: &[(f64, f64)],
    test: &[(f64, f64)],
    method: Method,
    axis: &'static str,
) -> Result<(f64, (f64, f64)), BdError> {
    let anchor_curve = Curve::fit(anchor, method, "the anchor")?;
    let test_curve = Curve::fit(test, method, "the test")?;
    let (a, b) = (anchor_curve.range(), test_curve.range());
    let (low, high) = (a.0.max(b.0), a.1.min(b.1));
    if low >= high {
        return Err(BdError::NoOverlap {
            axis,
            anchor: a,
            test: b,
        });
    }
    let mean = (test_curve.integral(low, high) - anchor_curve.integral(low, high)) / (high - low);
    Ok((mean, (low, high)))
}

/// An interpolated curve y(x).
enum Curve {
    /// Polynomial coefficients, constant first, of the cubic in the variable (x - centre) / scale.
    Cubic {
        coefficients: [f64; 4],
        centre: f64,
        scale: f64,
        range: (f64, f64),
    },
    /// Knots (x, y, slope), x increasing.
    Pchip(Vec<(f64, f64, f64)>),
}

impl Curve {
    fn fit(points: &[(f64, f64)], method: Method, curve: &'static str) -> Result<Curve, BdError> {
        let mut sorted = points.to_vec();
        sorted.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.total_cmp(&q.1)));
        let mut distinct = sorted.iter().map(|p| p.0).collect::<Vec<_>>();
        distinct.dedup();
        if distinct.len() < MIN_POINTS {
            return Err(BdError::TooFewPoints {
                curve,
                points: distinct.len(),
            });
        }
        let range = (sorted[0].0, sorted[sorted.len() - 1].0);
        Ok(match method {
            Method::Cubic => {
                let centre = (range.0 + range.1) / 2.0;
                let scale = (range.1 - range.0) / 2.0;
                let scaled: Vec<(f64, f64)> = sorted
                    .iter()
                    .map(|&(x, y)| ((x - centre) / scale, y))
                    .collect();
                Curve::Cubic {
                    coefficients: least_squares_cubic(&scaled),
                    centre,
                    scale,
                    range,
                }
            }
            Method::Pchip => {
                // One knot per x: points of equal x are averaged.
                let mut knots: Vec<(f64, f64, usize)> = Vec::new();
                for &(x, y) in &sorted {
                    match knots.last_mut() {
                        Some(last) if last.0 == x => {
                            last.1 += y;
                            last.2 += 1;
                        }
                        _ => knots.push((x, y, 1)),
                    }
                }
                let knots: Vec<(f64, f64)> = knots
                    .into_iter()
                    .map(|(x, y, n)| (x, y / n as f64))
                    .collect();
                Curve::Pchip(pchip_slopes(&knots))
            }
        })
    }

    fn range(&self) -> (f64, f64) {
        match self {
            Curve::Cubic { range, .. } => *range,
            Curve::Pchip(knots) => (knots[0].0, knots[knots.len() - 1].0),
        }
    }

    /// The integral of y over [low, high], both inside the curve's range.
    fn integral(&self, low: f64, high: f64) -> f64 {
        match self {
            Curve::Cubic {
                coefficients,
                centre,
                scale,
                ..
            } => {
                // x = centre + scale t, dx = scale dt.
                let antiderivative = |t: f64| {
                    coefficients
                        .iter()
                        .enumerate()
                        .map(|(k, c)| c * t.powi(k as i32 + 1) / (k + 1) as f64)
                        .sum::<f64>()
                };
                scale
                    * (antiderivative((high - centre) / scale)
                        - antiderivative((low - centre) / scale))
            }
            Curve::Pchip(knots) => knots
                .windows(2)
                .map(|w| {
                    let (a, b) = (low.max(w[0].0), high.min(w[1].0));
                    if a < b {
                        hermite_integral(w[0], w[1], b) - hermite_integral(w[0], w[1], a)
                    } else {
                        0.0
                    }
                })
                .sum(),
        }
    }
}

/// The least-squares cubic through `points` (at least four distinct x): coefficients,
/// constant first, from the normal equations, solved by Gaussian elimination with partial
/// pivoting (x is scaled to [-1, 1] by the caller, so they are well conditioned).
fn least_squares_cubic(points: &[(f64, f64)]) -> [f64; 4] {
    let mut m = [[0.0f64; 5]; 4];
    for &(x, y) in points {
        let powers = [1.0, x, x * x, x * x * x];
        for i in 0..4 {
            for j in 0..4 {
                m[i][j] += powers[i] * powers[j];
            }
            m[i][4] += powers[i] * y;
        }
    }
    for col in 0..4 {
        let pivot = (col..4)
            .max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))
            .expect("rows remain");
        m.swap(col, pivot);
        let pivot_row = m[col];
        for row in &mut m[col + 1..] {
            let factor = row[col] / pivot_row[col];
            for (cell, p) in row.iter_mut().zip(pivot_row).skip(col) {
                *cell -= factor * p;
            }
        }
    }
    let mut c = [0.0f64; 4];
    for row in (0..4).rev() {
        let known: f64 = (row + 1..4).map(|k| m[row][k] * c[k]).sum();
        c[row] = (m[row][4] - known) / m[row][row];
    }
    c
}

/// Slopes of the monotone piecewise cubic Hermite interpolant through `knots` (x strictly
/// increasing, at least two): at interior knots the weighted harmonic mean of the adjacent
/// secant slopes, zero where they differ in sign or one is zero (Fritsch and Carlson 1980,
/// with Brodlie's weights); at the ends the three-point one-sided estimate, limited so that
/// the curve stays monotone.
fn pchip_slopes(knots: &[(f64, f64)]) -> Vec<(f64, f64, f64)> {
    let n = knots.len();
    let h: Vec<f64> = knots.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let secant: Vec<f64> = knots
        .windows(2)
        .zip(&h)
        .map(|(w, h)| (w[1].1 - w[0].1) / h)
        .collect();
    let mut slopes = vec![0.0; n];
    if n == 2 {
        slopes = vec![secant[0]; 2];
    } else {
        for k in 1..n - 1 {
            let (s0, s1) = (secant[k - 1], secant[k]);
            if s0 * s1 > 0.0 {
                let w0 = 2.0 * h[k] + h[k - 1];
                let w1 = h[k] + 2.0 * h[k - 1];
                slopes[k] = (w0 + w1) / (w0 / s0 + w1 / s1);
            }
        }
        let end = |h0: f64, h1: f64, s0: f64, s1: f64| {
            let d = ((2.0 * h0 + h1) * s0 - h0 * s1) / (h0 + h1);
            if d.signum() != s0.signum() || s0 == 0.0 {
                0.0
            } else if s0.signum() != s1.signum() && d.abs() > 3.0 * s0.abs() {
                3.0 * s0
            } else {
                d
            }
        };
        slopes[0] = end(h[0], h[1], secant[0], secant[1]);
        slopes[n - 1] = end(h[n - 2], h[n - 3], secant[n - 2], secant[n - 3]);
    }
    knots
        .iter()
        .zip(slopes)
        .map(|(&(x, y), d)| (x, y, d))
        .collect()
}

/// The integral from the left knot to `x` of the cubic Hermite segment between two knots
/// (x, y, slope).
fn hermite_integral(left: (f64, f64, f64), right: (f64, f64, f64), x: f64) -> f64 {
    let h = right.0 - left.0;
    let s = (x - left.0) / h;
    let (s2, s3, s4) = (s * s, s * s * s, s * s * s * s);
    // Antiderivatives from 0 to s of the Hermite basis functions h00, h10, h01, h11.
    let h00 = s4 / 2.0 - s3 + s;
    let h10 = s4 / 4.0 - 2.0 * s3 / 3.0 + s2 / 2.0;
    let h01 = -s4 / 2.0 + s3;
    let h11 = s4 / 4.0 - s3 / 3.0;
    h * (left.1 * h00 + h * left.2 * h10 + right.1 * h01 + h * right.2 * h11)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(bytes: &[f64], quality: &[f64]) -> Vec<(f64, f64)> {
        bytes.iter().copied().zip(quality.iter().copied()).collect()
    }

    #[test]
    fn the_same_quality_at_half_the_size_is_minus_50_percent() {
        let anchor = curve(&[1e5, 2e5, 4e5, 8e5, 1.6e6], &[2.0, 2.9, 3.6, 4.1, 4.4]);
        let half: Vec<(f64, f64)> = anchor.iter().map(|&(b, q)| (b / 2.0, q)).collect();
        for method in [Method::Cubic, Method::Pchip] {
            let d = delta(&anchor, &half, method).unwrap();
            assert!(
                (d.rate_percent.unwrap() + 50.0).abs() < 1e-9,
                "{method:?}: {d:?}"
            );
            // Swapped, the anchor needs twice the bytes.
            let d = delta(&half, &anchor, method).unwrap();
            assert!(
                (d.rate_percent.unwrap() - 100.0).abs() < 1e-9,
                "{method:?}: {d:?}"
            );
            assert!(d.quality.unwrap() < 0.0);
        }
    }

    #[test]
    fn a_constant_quality_gain_is_the_bd_quality() {
        let anchor = curve(&[1e5, 2e5, 4e5, 8e5], &[2.0, 2.9, 3.6, 4.1]);
        let better: Vec<(f64, f64)> = anchor.iter().map(|&(b, q)| (b, q + 0.25)).collect();
        for method in [Method::Cubic, Method::Pchip] {
            let d = delta(&anchor, &better, method).unwrap();
            assert!(
                (d.quality.unwrap() - 0.25).abs() < 1e-12,
                "{method:?}: {d:?}"
            );
            assert!(d.rate_percent.unwrap() < 0.0);
        }
    }

    /// Values computed by numpy (polyfit, polyint) and scipy (PchipInterpolator) on these
    /// points by bench/rd/bd_reference.py, which also checks them against the `bjontegaard`
    /// package.
    #[test]
    fn matches_the_numpy_and_scipy_reference() {
        let anchor = curve(
            &[120_000.0, 210_000.0, 390_000.0, 700_000.0, 1_300_000.0],
            &[1.8, 2.6, 3.3, 3.9, 4.3],
        );
        let test = curve(
            &[90_000.0, 170_000.0, 260_000.0, 520_000.0, 1_000_000.0],
            &[1.9, 2.8, 3.2, 4.0, 4.5],
        );
        let cubic = delta(&anchor, &test, Method::Cubic).unwrap();
        let pchip = delta(&anchor, &test, Method::Pchip).unwrap();
        for (got, want) in [
            (cubic.rate_percent.unwrap(), -30.939566807810),
            (cubic.quality.unwrap(), 0.394880811733),
            (pchip.rate_percent.unwrap(), -31.360730044810),
            (pchip.quality.unwrap(), 0.398120813950),
        ] {
            assert!((got - want).abs() < 1e-9, "{got} against {want}");
        }
    }

    #[test]
    fn too_few_points_and_no_overlap_are_errors() {
        let three = curve(&[1e5, 2e5, 4e5], &[2.0, 3.0, 4.0]);
        let four = curve(&[1e5, 2e5, 4e5, 8e5], &[2.0, 3.0, 4.0, 4.5]);
        assert_eq!(
            delta(&four, &three, Method::Cubic),
            Err(BdError::TooFewPoints {
                curve: "the test",
                points: 3
            })
        );
        let far = curve(&[1e7, 2e7, 4e7, 8e7], &[4.6, 4.7, 4.8, 4.9]);
        assert!(matches!(
            delta(&four, &far, Method::Pchip),
            Err(BdError::NoOverlap { .. })
        ));
        // One quality range at ten times the size: a BD-rate (+900%), no BD-quality.
        let larger: Vec<(f64, f64)> = four.iter().map(|&(b, q)| (b * 10.0, q)).collect();
        let d = delta(&four, &larger, Method::Cubic).unwrap();
        assert!((d.rate_percent.unwrap() - 900.0).abs() < 1e-9);
        assert_eq!((d.quality, d.log_bytes_overlap), (None, None));
        let zero = curve(&[0.0, 2e5, 4e5, 8e5], &[2.0, 3.0, 4.0, 4.5]);
        assert!(matches!(
            delta(&four, &zero, Method::Cubic),
            Err(BdError::BadValue { .. })
        ));
    }
}

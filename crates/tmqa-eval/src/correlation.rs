//! Correlation coefficients as scipy.stats computes them: Pearson's r, Spearman's rho (Pearson
//! on average ranks, `rankdata(method="average")`) and Kendall's tau-b (`kendalltau`, Knight's
//! O(n log n) algorithm). Each returns NaN where scipy does: fewer than two values, or a
//! constant input.

/// Pearson's linear correlation coefficient, from the centred sums (as
/// `python/train/tmqa_train/metrics.py::pearson` and `scipy.stats.pearsonr`).
pub fn pearson(x: &[f64], y: &[f64]) -> f64 {
    assert_eq!(x.len(), y.len(), "pearson: inputs of different lengths");
    let n = x.len();
    if n < 2 {
        return f64::NAN;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (&a, &b) in x.iter().zip(y) {
        let (dx, dy) = (a - mx, b - my);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    let den = (sxx * syy).sqrt();
    if den > 0.0 {
        sxy / den
    } else {
        f64::NAN
    }
}

/// The 1-based ranks of `x`, tied values sharing the mean of their ranks
/// (`scipy.stats.rankdata(x, method="average")`).
pub fn ranks(x: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut out = vec![0.0; x.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && x[order[end]] == x[order[start]] {
            end += 1;
        }
        // ranks start + 1 ..= end share their mean
        let shared = (start + 1 + end) as f64 / 2.0;
        for &i in &order[start..end] {
            out[i] = shared;
        }
        start = end;
    }
    out
}

/// Spearman's rank correlation: Pearson's r of the average ranks (`scipy.stats.spearmanr`).
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    assert_eq!(x.len(), y.len(), "spearman: inputs of different lengths");
    pearson(&ranks(x), &ranks(y))
}

/// Kendall's tau-b, `(concordant - discordant) / sqrt((n0 - tx) (n0 - ty))` with n0 the
/// number of pairs and tx, ty the pairs tied in x, in y (`scipy.stats.kendalltau`, variant
/// "b"). Knight (1966): sort by (x, y), then count the discordant pairs as the swaps of a
/// merge sort by y; every count is an exact integer.
pub fn kendall(x: &[f64], y: &[f64]) -> f64 {
    assert_eq!(x.len(), y.len(), "kendall: inputs of different lengths");
    let n = x.len();
    if n < 2 {
        return f64::NAN;
    }
    // + 0.0 makes -0.0 into 0.0: they are equal, and total_cmp would part them, breaking a
    // run of ties in x into two that are each sorted by y
    let x: Vec<f64> = x.iter().map(|v| v + 0.0).collect();
    let y: Vec<f64> = y.iter().map(|v| v + 0.0).collect();
    let (x, y) = (&x[..], &y[..]);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]).then(y[a].total_cmp(&y[b])));
    // pairs tied in x (tx), and tied in both (txy)
    let (tx, txy) = (tied_pairs(&order, |i| x[i]), tied_pairs_xy(&order, x, y));
    let mut ys: Vec<f64> = order.iter().map(|&i| y[i]).collect();
    let mut buffer = vec![0.0; n];
    let swaps = merge_count(&mut ys, &mut buffer);
    // ys is now sorted: pairs tied in y
    let ty = tied_pairs_sorted(&ys);
    let n0 = (n as u64) * (n as u64 - 1) / 2;
    let (n0, tx, ty, txy, swaps) = (
        n0 as i128,
        tx as i128,
        ty as i128,
        txy as i128,
        swaps as i128,
    );
    let concordant_minus_discordant = n0 - tx - ty + txy - 2 * swaps;
    let den = (((n0 - tx) as f64) * ((n0 - ty) as f64)).sqrt();
    if den > 0.0 {
        concordant_minus_discordant as f64 / den
    } else {
        f64::NAN
    }
}

/// Pairs within runs of equal values of `key` along `order` (already sorted by that key).
fn tied_pairs(order: &[usize], key: impl Fn(usize) -> f64) -> u64 {
    let values: Vec<f64> = order.iter().map(|&i| key(i)).collect();
    tied_pairs_sorted(&values)
}

fn tied_pairs_xy(order: &[usize], x: &[f64], y: &[f64]) -> u64 {
    let mut total = 0u64;
    let mut run = 1u64;
    for w in order.windows(2) {
        if x[w[0]] == x[w[1]] && y[w[0]] == y[w[1]] {
            run += 1;
        } else {
            total += run * (run - 1) / 2;
            run = 1;
        }
    }
    total + run * (run - 1) / 2
}

fn tied_pairs_sorted(values: &[f64]) -> u64 {
    let mut total = 0u64;
    let mut run = 1u64;
    for w in values.windows(2) {
        if w[0] == w[1] {
            run += 1;
        } else {
            total += run * (run - 1) / 2;
            run = 1;
        }
    }
    total + run * (run - 1) / 2
}

/// Sorts `v` ascending (stable merge sort) and returns the number of inversions: pairs
/// i < j with v[i] > v[j] strictly (equal values are not swapped).
fn merge_count(v: &mut [f64], buffer: &mut [f64]) -> u64 {
    let n = v.len();
    if n < 2 {
        return 0;
    }
    let mid = n / 2;
    let mut swaps = {
        let (left, right) = v.split_at_mut(mid);
        let (bl, br) = buffer.split_at_mut(mid);
        merge_count(left, bl) + merge_count(right, br)
    };
    let (mut i, mut j, mut k) = (0, mid, 0);
    while i < mid && j < n {
        if v[j] < v[i] {
            buffer[k] = v[j];
            swaps += (mid - i) as u64;
            j += 1;
        } else {
            buffer[k] = v[i];
            i += 1;
        }
        k += 1;
    }
    buffer[k..k + mid - i].copy_from_slice(&v[i..mid]);
    k += mid - i;
    buffer[k..k + n - j].copy_from_slice(&v[j..n]);
    v.copy_from_slice(&buffer[..n]);
    swaps
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Kendall's tau-b by its definition, over all pairs.
    fn kendall_by_pairs(x: &[f64], y: &[f64]) -> f64 {
        let (mut s, mut nx, mut ny) = (0.0, 0.0, 0.0);
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let (dx, dy) = ((x[i] - x[j]).signum(), (y[i] - y[j]).signum());
                let (dx, dy) = (
                    if x[i] == x[j] { 0.0 } else { dx },
                    if y[i] == y[j] { 0.0 } else { dy },
                );
                s += dx * dy;
                nx += dx * dx;
                ny += dy * dy;
            }
        }
        s / (nx * ny).sqrt()
    }

    // The expected values below are scipy 1.17.1's: pearsonr, spearmanr, kendalltau.
    const X: [f64; 8] = [1.0, 2.0, 2.0, 3.0, 5.0, 5.0, 5.0, 8.0];
    const Y: [f64; 8] = [2.0, 1.0, 4.0, 4.0, 3.0, 7.0, 7.0, 6.0];

    #[test]
    fn pearson_matches_scipy() {
        // scipy.stats.pearsonr(X, Y)[0]
        assert!((pearson(&X, &Y) - 0.697_880_705_501_993_1).abs() < 1e-15);
        assert!((pearson(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]) + 1.0).abs() < 1e-15);
        assert!(pearson(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_nan());
    }

    #[test]
    fn average_ranks_share_ties() {
        assert_eq!(ranks(&X), [1.0, 2.5, 2.5, 4.0, 6.0, 6.0, 6.0, 8.0]);
        assert_eq!(ranks(&[3.0, 1.0, 2.0]), [3.0, 1.0, 2.0]);
    }

    #[test]
    fn spearman_matches_scipy() {
        // scipy.stats.spearmanr(X, Y)[0]
        assert!((spearman(&X, &Y) - 0.689_560_714_965_216_5).abs() < 1e-15);
        assert!((spearman(&[1.0, 4.0, 9.0, 16.0], &[1.0, 2.0, 3.0, 4.0]) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn kendall_tau_b_matches_scipy_and_the_pairwise_definition() {
        // scipy.stats.kendalltau(X, Y)[0]
        assert!((kendall(&X, &Y) - 0.520_416_499_866_533_3).abs() < 1e-15);
        assert!((kendall(&[1.0, 2.0, 3.0, 4.0], &[4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-15);
        assert!(kendall(&[2.0, 2.0, 2.0], &[1.0, 2.0, 3.0]).is_nan());
        // a larger tied sample, against the O(n^2) definition
        let x: Vec<f64> = (0..300).map(|i| ((i * 37) % 23) as f64).collect();
        let y: Vec<f64> = (0..300).map(|i| ((i * 11) % 17 + i % 3) as f64).collect();
        assert!((kendall(&x, &y) - kendall_by_pairs(&x, &y)).abs() < 1e-14);
        // negative zeros tie with zeros: (0, -0) and (-0, 0) tied in x, ordered in y
        let signed_zero = kendall(&[0.0, -0.0, 0.0, 1.0], &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(
            signed_zero,
            kendall(&[0.0, 0.0, 0.0, 1.0], &[1.0, 2.0, 3.0, 4.0])
        );
        // scipy.stats.kendalltau(x, y)[0]
        assert!((kendall(&x, &y) - 0.003_133_395_943_848_142_6).abs() < 1e-15);
    }
}

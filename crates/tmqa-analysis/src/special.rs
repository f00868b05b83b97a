//! The distributions the tests need: the F distribution's survival function (the ANOVA's p)
//! and Student's t (a correlation's p), both through the regularized incomplete beta
//! function. Written for relative accuracy in the far tail, where the ANOVA's p values of
//! the paper's "p << 0.0001" live: the continued fraction is evaluated on the side where it
//! converges (Numerical Recipes 3rd ed., section 6.4, `betai`/`betacf`, modified Lentz), and
//! 1 - x is passed in rather than computed when it is small.

/// ln Gamma(x) for x > 0: the recurrence up to x >= 10, then Stirling's series to x^-15
/// (Abramowitz & Stegun 6.1.40), whose next term is below 1e-17 relatively there.
pub fn ln_gamma(x: f64) -> f64 {
    debug_assert!(x > 0.0);
    let mut shift = 0.0;
    let mut z = x;
    while z < 10.0 {
        shift += z.ln();
        z += 1.0;
    }
    // Bernoulli numbers B_2k / (2k (2k - 1)), k = 1..8.
    const SERIES: [f64; 8] = [
        1.0 / 12.0,
        -1.0 / 360.0,
        1.0 / 1260.0,
        -1.0 / 1680.0,
        1.0 / 1188.0,
        -691.0 / 360360.0,
        1.0 / 156.0,
        -3617.0 / 122400.0,
    ];
    let inv2 = 1.0 / (z * z);
    let mut power = 1.0 / z;
    let mut tail = 0.0;
    for c in SERIES {
        tail += c * power;
        power *= inv2;
    }
    (z - 0.5) * z.ln() - z + 0.5 * (2.0 * std::f64::consts::PI).ln() + tail - shift
}

fn ln_beta(a: f64, b: f64) -> f64 {
    ln_gamma(a) + ln_gamma(b) - ln_gamma(a + b)
}

/// The regularized incomplete beta function I_x(a, b), given x and y = 1 - x (pass y exactly
/// when x is near 1, so that the tail I_y(b, a) keeps its relative accuracy).
pub fn beta_inc(a: f64, b: f64, x: f64, y: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if y <= 0.0 {
        return 1.0;
    }
    // The continued fraction converges fast for x < (a + 1) / (a + b + 2); on the other side
    // the symmetry I_x(a, b) = 1 - I_y(b, a) is used.
    if x < (a + 1.0) / (a + b + 2.0) {
        front(a, b, x, y) * beta_fraction(a, b, x) / a
    } else {
        1.0 - front(b, a, y, x) * beta_fraction(b, a, y) / b
    }
}

/// x^a y^b / B(a, b), in logarithms so that it underflows only when the result does.
fn front(a: f64, b: f64, x: f64, y: f64) -> f64 {
    (a * x.ln() + b * y.ln() - ln_beta(a, b)).exp()
}

/// The continued fraction of I_x(a, b) (NR 6.4.5), by the modified Lentz method.
fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    const MAX_TERMS: usize = 100_000;
    let guard = |v: f64| if v.abs() < TINY { TINY } else { v };
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 / guard(1.0 - qab * x / qap);
    let mut h = d;
    for m in 1..=MAX_TERMS {
        let m = m as f64;
        let m2 = 2.0 * m;
        let even = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 / guard(1.0 + even * d);
        c = guard(1.0 + even / c);
        h *= d * c;
        let odd = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 / guard(1.0 + odd * d);
        c = guard(1.0 + odd / c);
        let step = d * c;
        h *= step;
        if (step - 1.0).abs() <= f64::EPSILON {
            break;
        }
    }
    h
}

/// P(F > f) for F with (d1, d2) degrees of freedom: I_{d2/(d2 + d1 f)}(d2/2, d1/2).
pub fn f_survival(f: f64, d1: f64, d2: f64) -> f64 {
    if f.is_nan() {
        return f64::NAN;
    }
    if f <= 0.0 {
        return 1.0;
    }
    let denominator = d2 + d1 * f;
    beta_inc(d2 / 2.0, d1 / 2.0, d2 / denominator, d1 * f / denominator)
}

/// The two-sided p of Student's t with `df` degrees of freedom: I_{df/(df + t^2)}(df/2, 1/2).
pub fn t_two_sided(t: f64, df: f64) -> f64 {
    if t.is_nan() {
        return f64::NAN;
    }
    let denominator = df + t * t;
    beta_inc(df / 2.0, 0.5, df / denominator, t * t / denominator)
}

/// The two-sided p of a Pearson correlation r over n pairs (t = r sqrt((n - 2) / (1 - r^2))).
pub fn pearson_p(r: f64, n: usize) -> f64 {
    if n < 3 || r.is_nan() {
        return f64::NAN;
    }
    let df = (n - 2) as f64;
    if r.abs() >= 1.0 {
        return 0.0;
    }
    t_two_sided(r * (df / (1.0 - r * r)).sqrt(), df)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn ln_gamma_matches_factorials_and_half_integers() {
        // Gamma(n) = (n - 1)!, Gamma(1/2) = sqrt(pi); large arguments are checked through the
        // F tails below (d2 = 343000).
        assert!(close(ln_gamma(1.0), 0.0, 1.0) && ln_gamma(1.0).abs() < 1e-15);
        assert!(close(ln_gamma(5.0), 24f64.ln(), 1e-15));
        assert!(close(ln_gamma(20.0), 121645100408832000f64.ln(), 1e-15));
        assert!(close(
            ln_gamma(0.5),
            std::f64::consts::PI.sqrt().ln(),
            1e-14
        ));
    }

    #[test]
    fn f_and_t_tails_match_scipy() {
        // scipy.stats.f.sf / t.sf (scipy 1.x, double precision), printed with repr().
        let cases = [
            (3.0, 4.0, 20.0, 0.04320099833421409),
            (1.0, 1.0, 1.0, 0.5000000000000001),
            (250.0, 9.0, 2700.0, 0.0),
            (25.0, 9.0, 2700.0, 1.199498596803045e-41),
            (0.2, 36.0, 2700.0, 0.9999999417782576),
            (12.0, 16.0, 343000.0, 3.3399383997337236e-32),
            (80.0, 9.0, 343000.0, 5.015685302117367e-149),
        ];
        for (f, d1, d2, want) in cases {
            let got = f_survival(f, d1, d2);
            if want == 0.0 {
                assert!(got < 1e-300, "F({f}; {d1}, {d2}) = {got}");
            } else {
                assert!(
                    close(got, want, 1e-10),
                    "F({f}; {d1}, {d2}): {got} vs {want}"
                );
            }
        }
        assert!(close(t_two_sided(2.0, 10.0), 0.07338803477074037, 1e-12));
        assert!(close(pearson_p(0.5, 30), 0.004899933667068085, 1e-10));
    }
}

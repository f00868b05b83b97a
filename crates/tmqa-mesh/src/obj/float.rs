//! Decimal text to `f32`, bit for bit as `str::parse::<f32>` reads it, fast for the numbers
//! OBJ files hold (`-0.1203654`, `17.02988`, a Python `repr`'s 17 digits, `1.5e-05`).
//!
//! `str::parse` is correctly rounded (round to nearest, ties to even), and so is every result
//! here: a correctly rounded result is unique, so the two agree bit for bit. The fast case is
//! Clinger's: a decimal `m * 10^e` with `m <= 2^53` and `|e| <= 22` is one correctly rounded
//! f64 operation on two exact f64s. Rounding that f64 to f32 is the correct f32 unless the
//! f64 lies exactly on the midpoint between two f32s (double rounding; no f32 midpoint can lie
//! strictly between the decimal and its nearest f64, which would then not be nearest). A
//! longer mantissa is cut to 15 digits, and the number lies between the cut mantissa and the
//! next one up: when both round to the same f32, so does the number (rounding is monotonic).
//! Everything else (midpoints, subnormals, overflow, `inf`, `nan`, over 19 digits, what is
//! not a number) goes to `str::parse` itself.

/// `text` read as `str::parse::<f32>` reads it; `None` where that is an error.
pub(super) fn parse_f32(text: &[u8]) -> Option<f32> {
    match fast(text) {
        Some(x) => Some(x),
        None => std::str::from_utf8(text).ok()?.parse().ok(),
    }
}

/// The powers of ten that are exact in f64.
const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The largest mantissa that is exact in f64.
const EXACT_MANTISSA: u64 = 1 << 53;

/// `[+-]digits[.digits][(e|E)[+-]digits]` with at most 19 digits before the exponent, where the
/// reasoning in the module comment gives the correctly rounded f32; `None` elsewhere.
fn fast(text: &[u8]) -> Option<f32> {
    let (negative, digits) = match text.first()? {
        b'-' => (true, &text[1..]),
        b'+' => (false, &text[1..]),
        _ => (false, text),
    };
    // The integer digits, then the fraction's, into one mantissa: at most 19 digits in all, so
    // that it fits a u64 (a longer one, leading zeros included, is left to `str::parse`).
    let digit = |at: usize| {
        digits
            .get(at)
            .map(|b| b.wrapping_sub(b'0'))
            .filter(|&d| d < 10)
    };
    let mut mantissa: u64 = 0;
    let mut at = 0;
    while let Some(d) = digit(at) {
        mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
        at += 1;
    }
    let integer_digits = at;
    if digits.get(at) == Some(&b'.') {
        at += 1;
    }
    let fraction_start = at;
    while let Some(d) = digit(at) {
        mantissa = mantissa.wrapping_mul(10).wrapping_add(u64::from(d));
        at += 1;
    }
    let fraction_digits = at - fraction_start;
    if integer_digits + fraction_digits == 0 || integer_digits + fraction_digits > 19 {
        return None;
    }
    let mut exponent = -(fraction_digits as i64);
    if let Some(&marker) = digits.get(at) {
        if marker | 0x20 != b'e' {
            return None;
        }
        let rest = &digits[at + 1..];
        let (sign, rest) = match rest.first()? {
            b'-' => (-1, &rest[1..]),
            b'+' => (1, &rest[1..]),
            _ => (1, rest),
        };
        // More than 4 digits is beyond any f32's exponent: left to `str::parse`.
        if rest.is_empty() || rest.len() > 4 || !rest.iter().all(u8::is_ascii_digit) {
            return None;
        }
        let written = rest.iter().fold(0i64, |e, &d| e * 10 + i64::from(d - b'0'));
        exponent += sign * written;
    }
    let magnitude = if mantissa == 0 {
        0.0
    } else if mantissa <= EXACT_MANTISSA {
        clinger(mantissa, exponent)?
    } else {
        // Cut to 15 digits (so that the next one up is still below 2^53): the number lies in
        // [low, low + 1) * 10^(exponent + cut digits).
        let cut_digits = mantissa.ilog10() + 1 - 15;
        let low = mantissa / 10u64.pow(cut_digits);
        let scale = exponent + i64::from(cut_digits);
        let below = clinger(low, scale)?;
        let above = clinger(low + 1, scale)?;
        if below.to_bits() != above.to_bits() {
            return None;
        }
        below
    };
    Some(if negative { -magnitude } else { magnitude })
}

/// `mantissa * 10^exponent` (mantissa at most 2^53, not 0) as the correctly rounded f32, where
/// one f64 operation gives it: not a double-rounding midpoint, a normal f32.
fn clinger(mantissa: u64, exponent: i64) -> Option<f32> {
    let power = *POWERS_OF_TEN.get(exponent.unsigned_abs() as usize)?;
    let value = if exponent >= 0 {
        mantissa as f64 * power
    } else {
        mantissa as f64 / power
    };
    // The f64 bits below f32's 24-bit significand: exactly half of f32's last place is a
    // midpoint, where rounding again could differ from rounding once.
    const BELOW_F32: u64 = (1 << 29) - 1;
    let normal = (f64::from(f32::MIN_POSITIVE)..=f64::from(f32::MAX)).contains(&value);
    (normal && value.to_bits() & BELOW_F32 != 1 << 28).then_some(value as f32)
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::{fast, parse_f32};

    fn assert_as_std(text: &str) {
        let ours = parse_f32(text.as_bytes()).map(f32::to_bits);
        let std = text.parse::<f32>().ok().map(f32::to_bits);
        assert_eq!(ours, std, "{text:?}");
    }

    #[test]
    fn known_numbers_read_as_std_reads_them() {
        for text in [
            "0",
            "-0",
            "+0",
            "0.0",
            "-0.0",
            "1",
            "-1",
            "17.02988",
            "-0.1203654",
            "0.321822",
            "1.5e-05",
            "1E5",
            "1e+5",
            ".5",
            "5.",
            "-.5",
            "+.5",
            ".",
            "-",
            "",
            "e5",
            "1e",
            "1e+",
            "1.2.3",
            "1..2",
            "0x10",
            "inf",
            "-inf",
            "Infinity",
            "nan",
            "NaN",
            "1e38",
            "3.4028235e38",
            "3.4028236e38",
            "1e39",
            "1e-38",
            "1.1754944e-38",
            "1e-45",
            "1e-46",
            "123456789012",
            "0.30000001192092896",
            "16777217",
            "16777216.5",
            "33554435",
            "1.00000005960464477539",
            "0.000000000000000000000000000000000000011754943508222875",
            "99999999999999999999",
            "9007199254740993",
            "4294967296",
            "-2147483649",
            "1_0",
            " 1",
            "1 ",
            "١",
        ] {
            assert_as_std(text);
        }
    }

    #[test]
    fn the_fast_case_takes_the_usual_numbers() {
        for text in [
            "17.02988",
            "-0.1203654",
            "1.5e-05",
            "2.3456789012345678",
            "-12",
        ] {
            assert!(fast(text.as_bytes()).is_some(), "{text}");
        }
    }

    #[test]
    fn f32_midpoints_and_their_neighbours_read_as_std_reads_them() {
        // Decimals on and next to the midpoint between two adjacent f32s, where rounding
        // through f64 could go wrong: the midpoint written exactly, and cut to 17 to 9 digits
        // (just below it) and rounded up in the last digit (just above it).
        let mut runner = proptest::test_runner::TestRunner::deterministic();
        let bits = (0x0080_0000u32..0x7f7f_ffff).prop_map(f32::from_bits);
        runner
            .run(&bits, |x| {
                let midpoint = (f64::from(x) + f64::from(f32::from_bits(x.to_bits() + 1))) / 2.0;
                assert_as_std(&format!("{midpoint:e}"));
                for digits in 8..=17 {
                    let written = format!("{midpoint:.digits$e}");
                    assert_as_std(&written);
                    let (mantissa, exponent) = written.split_once('e').unwrap();
                    let last = mantissa.as_bytes()[mantissa.len() - 1];
                    if last < b'9' {
                        let up = format!(
                            "{}{}e{exponent}",
                            &mantissa[..mantissa.len() - 1],
                            (last + 1) as char
                        );
                        assert_as_std(&up);
                    }
                }
                Ok(())
            })
            .unwrap();
    }

    proptest! {
        #[test]
        fn decimals_read_as_std_reads_them(
            sign in prop::sample::select(vec!["", "-", "+"]),
            integer in "[0-9]{0,12}",
            fraction in prop::option::of("[0-9]{0,12}"),
            exponent in prop::option::of(-50i32..50),
        ) {
            let mut text = format!("{sign}{integer}");
            if let Some(fraction) = fraction {
                text += &format!(".{fraction}");
            }
            if let Some(exponent) = exponent {
                text += &format!("e{exponent}");
            }
            assert_as_std(&text);
        }

        #[test]
        fn written_floats_read_as_std_reads_them(bits in any::<u32>(), wide in any::<f64>()) {
            let x = f32::from_bits(bits);
            assert_as_std(&x.to_string());
            assert_as_std(&format!("{x:e}"));
            assert_as_std(&format!("{:.7}", x));
            // What Python's repr of a float64 writes (the shifted copies in the benchmark).
            assert_as_std(&wide.to_string());
            assert_as_std(&format!("{wide:e}"));
            assert_as_std(&(f64::from(x) * 1.1).to_string());
        }
    }
}

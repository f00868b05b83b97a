//! The rate-quality plot: predicted MOS against size on a log scale, every stimulus of each
//! series as a dot and its Pareto front as a line through larger dots, one colour per
//! series, with a legend.

use std::path::Path;

use image::Rgb;
use tmqa_plot::{Axes, Chart, CHAR_WIDTH, DARK};

use crate::front::Point;
use crate::Series;

/// Series colours, in turn (a colour-blind-safe set).
const COLOURS: [Rgb<u8>; 6] = [
    Rgb([0, 114, 178]),
    Rgb([213, 94, 0]),
    Rgb([0, 158, 115]),
    Rgb([204, 121, 167]),
    Rgb([230, 159, 0]),
    Rgb([86, 180, 233]),
];
const WIDTH: u32 = 900;
const HEIGHT: u32 = 620;

/// Draws the plot of `series` (indices into `points`) and writes it to `path` as PNG.
pub fn plot(path: &Path, points: &[Point], series: &[Series], title: &str) -> std::io::Result<()> {
    let log_bytes: Vec<f64> = points
        .iter()
        .map(|p| (p.bytes.max(1) as f64).log10())
        .collect();
    let (low, high) = log_bytes
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    // A margin of 5% of the span (or of a tenth of a decade) on each side.
    let margin = ((high - low) * 0.05).max(0.1);
    let x = (low - margin, high + margin);
    let axes = Axes {
        x,
        y: (1.0, 5.0),
        x_label: "size in bytes (log scale)",
        y_label: "predicted MOS",
        title,
        x_ticks: false,
    };
    let mut chart = Chart::new(WIDTH, HEIGHT, axes);
    size_ticks(&mut chart, x);
    for (k, s) in series.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        for &i in &s.points {
            chart.dot(log_bytes[i], points[i].mos, 2, colour);
        }
        for pair in s.front.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let (x0, y0) = (chart.px(log_bytes[a]), chart.py(points[a].mos));
            let (x1, y1) = (chart.px(log_bytes[b]), chart.py(points[b].mos));
            chart.line(x0, y0, x1, y1, colour);
        }
        for &i in &s.front {
            chart.dot(log_bytes[i], points[i].mos, 4, colour);
        }
        // Legend, top left inside the plot area.
        let (lx, ly) = (chart.px(x.0) + 16, chart.py(5.0) + 12 + 18 * k as i64);
        chart.fill(lx, ly + 2, lx + 12, ly + 7, colour);
        chart.text(lx + 20, ly, &s.name, colour);
    }
    chart.save(path)
}

/// Ticks at 1 to 9 times the powers of ten within `range` (log10 bytes), labelled with K
/// and M: every multiple over less than a decade, 1, 2 and 5 over a few, powers of ten only
/// beyond, so that they neither crowd nor leave the axis bare.
fn size_ticks(chart: &mut Chart, (low, high): (f64, f64)) {
    let multiples: &[f64] = match high - low {
        span if span > 3.0 => &[1.0],
        span if span > 1.2 => &[1.0, 2.0, 5.0],
        _ => &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
    };
    let bottom = chart.py(1.0);
    for decade in low.floor() as i32..=high.ceil() as i32 {
        for &m in multiples {
            let bytes = m * 10f64.powi(decade);
            let at = bytes.log10();
            if at < low || at > high {
                continue;
            }
            let px = chart.px(at);
            chart.line(px, bottom, px, bottom + 5, DARK);
            let label = size_label(bytes);
            chart.text(
                px - CHAR_WIDTH * label.len() as i64 / 2,
                bottom + 10,
                &label,
                DARK,
            );
        }
    }
}

/// 500, 20K, 1M, 1.5G: bytes in a few characters.
fn size_label(bytes: f64) -> String {
    let (value, unit) = match bytes {
        b if b >= 1e9 => (b / 1e9, "G"),
        b if b >= 1e6 => (b / 1e6, "M"),
        b if b >= 1e3 => (b / 1e3, "K"),
        b => (b, ""),
    };
    let number = format!("{value:.1}");
    format!("{}{unit}", number.trim_end_matches(".0"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_labelled_short() {
        assert_eq!(size_label(500.0), "500");
        assert_eq!(size_label(20_000.0), "20K");
        assert_eq!(size_label(1e6), "1M");
        assert_eq!(size_label(2.5e6), "2.5M");
    }
}

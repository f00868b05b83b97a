//! The report's figures, drawn with `tmqa-plot`: boxplots per level (mean as a circle, as the
//! paper's figures), interaction plots (one line per level of the second parameter), panels
//! of small charts, and scatter plots of a sensitivity against a content measure.

use image::{Rgb, RgbImage};
use tmqa_plot::{Axes, BoxStats, Chart, BLUE, CHAR_WIDTH, DARK};

/// Distinct line colours for up to ten series (then they repeat).
const PALETTE: [Rgb<u8>; 10] = [
    Rgb([31, 119, 180]),
    Rgb([255, 127, 14]),
    Rgb([44, 160, 44]),
    Rgb([214, 39, 40]),
    Rgb([148, 103, 189]),
    Rgb([140, 86, 75]),
    Rgb([227, 119, 194]),
    Rgb([127, 127, 127]),
    Rgb([188, 189, 34]),
    Rgb([23, 190, 207]),
];

/// A range padded by 5 % on each side (a flat range gets +-0.5).
pub fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The range of the finite values.
pub fn range(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
}

/// Labels as a figure prints a level: integers without decimals.
pub fn level_label(value: f64) -> String {
    if value.fract() == 0.0 {
        format!("{value:.0}")
    } else {
        format!("{value}")
    }
}

/// Boxplots of the quality per category.
pub fn boxes(
    size: (u32, u32),
    title: &str,
    x_label: &str,
    y_label: &str,
    categories: &[String],
    stats: &[Option<BoxStats>],
    y: (f64, f64),
) -> Chart {
    let axes = Axes {
        x: (-0.6, categories.len() as f64 - 0.4),
        y,
        x_label,
        y_label,
        title,
        x_ticks: false,
    };
    let mut chart = Chart::new(size.0, size.1, axes);
    chart.category_labels(categories);
    for (k, s) in stats.iter().enumerate() {
        if let Some(s) = s {
            chart.box_plot(k as f64, 0.3, s, BLUE);
        }
    }
    chart
}

/// One line per series over categorical x positions (NaN leaves a gap), with a legend of
/// the named series.
pub fn lines(
    size: (u32, u32),
    title: &str,
    x_label: &str,
    y_label: &str,
    categories: &[String],
    series: &[(String, Vec<f64>)],
    y: (f64, f64),
) -> Chart {
    let axes = Axes {
        x: (-0.5, categories.len() as f64 - 0.5),
        y,
        x_label,
        y_label,
        title,
        x_ticks: false,
    };
    let mut chart = Chart::new(size.0, size.1, axes);
    chart.category_labels(categories);
    for (s, (_, values)) in series.iter().enumerate() {
        let color = PALETTE[s % PALETTE.len()];
        for (k, pair) in values.windows(2).enumerate() {
            if pair[0].is_finite() && pair[1].is_finite() {
                let (x0, y0) = (chart.px(k as f64), chart.py(pair[0]));
                let (x1, y1) = (chart.px(k as f64 + 1.0), chart.py(pair[1]));
                chart.line(x0, y0, x1, y1, color);
                chart.line(x0, y0 + 1, x1, y1 + 1, color);
            }
        }
        for (k, v) in values.iter().enumerate() {
            if v.is_finite() {
                chart.dot(k as f64, *v, 3, color);
            }
        }
    }
    // The legend, in the top right corner of the plotting area.
    let right = chart.px(categories.len() as f64 - 0.5);
    let widest = series.iter().map(|(n, _)| n.len()).max().unwrap_or(0) as i64;
    let left = right - 24 - CHAR_WIDTH * widest - 8;
    let top = chart.py(y.1) + 4;
    for (s, (name, _)) in series
        .iter()
        .enumerate()
        .filter(|(_, (n, _))| !n.is_empty())
    {
        let color = PALETTE[s % PALETTE.len()];
        let row = top + 14 * s as i64;
        chart.fill(left, row + 3, left + 16, row + 6, color);
        chart.text(left + 22, row, name, DARK);
    }
    chart
}

/// Points (x, y) with the least-squares line.
pub fn scatter(
    size: (u32, u32),
    title: &str,
    x_label: &str,
    y_label: &str,
    points: &[(f64, f64)],
) -> Chart {
    let x = padded_pair(range(points.iter().map(|p| p.0)));
    let y = padded_pair(range(points.iter().map(|p| p.1)));
    let axes = Axes {
        x,
        y,
        x_label,
        y_label,
        title,
        x_ticks: true,
    };
    let mut chart = Chart::new(size.0, size.1, axes);
    if points.len() >= 2 {
        let n = points.len() as f64;
        let (mx, my) = (
            points.iter().map(|p| p.0).sum::<f64>() / n,
            points.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        if sxx > 0.0 {
            let slope = sxy / sxx;
            let at = |v: f64| my + slope * (v - mx);
            let (x0, x1) = (x.0, x.1);
            let (a, b) = (chart.px(x0), chart.px(x1));
            let (ya, yb) = (chart.py(at(x0)), chart.py(at(x1)));
            chart.line(a, ya, b, yb, tmqa_plot::GREY);
        }
    }
    for &(px, py) in points {
        chart.dot(px, py, 4, BLUE);
    }
    chart
}

fn padded_pair((lo, hi): (f64, f64)) -> (f64, f64) {
    if lo.is_finite() && hi.is_finite() {
        padded(lo, hi)
    } else {
        (0.0, 1.0)
    }
}

/// Charts side by side, `columns` to a row, as one image.
pub fn panels(charts: &[Chart], columns: usize) -> RgbImage {
    let (w, h) = charts
        .first()
        .map_or((1, 1), |c| (c.image().width(), c.image().height()));
    let rows = charts.len().div_ceil(columns.max(1)) as u32;
    let mut out = RgbImage::from_pixel(w * columns as u32, h * rows.max(1), Rgb([255, 255, 255]));
    for (k, chart) in charts.iter().enumerate() {
        let (cx, cy) = (
            (k % columns) as i64 * w as i64,
            (k / columns) as i64 * h as i64,
        );
        image::imageops::overlay(&mut out, chart.image(), cx, cy);
    }
    out
}

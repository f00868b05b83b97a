//! Scored stimuli grouped into series, and each series' Pareto front: the stimuli that no
//! other stimulus of the series beats in both size and predicted quality.

use serde::Serialize;

/// One scored stimulus of a series.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    pub series: String,
    /// The stimulus file (for the built-in grid, the OBJ its dataset holds).
    pub file: String,
    /// What the stimulus costs to ship, in bytes.
    pub bytes: u64,
    /// The metric's distance to the source (0 = identical, higher = worse).
    pub score: f64,
    /// The predicted MOS (1..5 impairment scale).
    pub mos: f64,
    /// The panel metrics asked for, by column name (`tmqa rd --metrics=LIST`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub metrics: Vec<(String, f64)>,
}

/// The indices of the points of `points` that no other point dominates (as small or
/// smaller and as good or better, strictly one of the two), sorted by bytes; of points
/// equal in both, the first.
pub fn pareto_front(points: &[Point]) -> Vec<usize> {
    let beats = |q: &Point, p: &Point| {
        q.bytes <= p.bytes && q.mos >= p.mos && (q.bytes < p.bytes || q.mos > p.mos)
    };
    let mut front: Vec<usize> = (0..points.len())
        .filter(|&i| {
            let p = &points[i];
            !points.iter().any(|q| beats(q, p))
                && !points[..i]
                    .iter()
                    .any(|q| q.bytes == p.bytes && q.mos == p.mos)
        })
        .collect();
    front.sort_by_key(|&i| points[i].bytes);
    front
}

/// The series names of `points` in order of first appearance.
pub fn series_names(points: &[Point]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for p in points {
        if !names.contains(&p.series) {
            names.push(p.series.clone());
        }
    }
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(bytes: u64, mos: f64) -> Point {
        Point {
            series: "s".into(),
            file: format!("{bytes}"),
            bytes,
            score: 0.0,
            mos,
            metrics: Vec::new(),
        }
    }

    #[test]
    fn the_front_keeps_what_nothing_beats() {
        let points = [
            point(400, 4.0),
            point(100, 2.0),
            point(200, 1.5), // beaten by the 100-byte point
            point(300, 3.5),
            point(300, 3.0), // beaten: same size, worse
            point(500, 4.0), // beaten: larger, same quality
            point(100, 2.0), // the same as an earlier one
        ];
        assert_eq!(pareto_front(&points), [1, 3, 0]);
    }
}

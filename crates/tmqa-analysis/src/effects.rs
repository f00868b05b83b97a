//! The quality per level of each parameter (the paper's boxplots, section 6.1), per LoD within
//! each (qp, qt) subset (figure 6b: the LoD trend where qp = 11 and qt = 10), and per pair of
//! levels of two parameters (the interaction plots of section 6.2).

use tmqa_plot::BoxStats;

use crate::data::{Observations, Row};

/// The quality of the stimuli at one level of a parameter.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LevelSummary {
    pub parameter: &'static str,
    pub level: f64,
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
    #[serde(skip)]
    pub stats: Option<BoxStats>,
}

fn summary(parameter: &'static str, level: f64, values: &[f64]) -> LevelSummary {
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n.max(1) as f64;
    let sd = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    LevelSummary {
        parameter,
        level,
        n,
        mean: if n > 0 { mean } else { f64::NAN },
        sd,
        stats: (n > 0).then(|| BoxStats::of(values)),
    }
}

/// The quality at each level of `factor`, over the rows that pass `keep`.
pub fn by_level(
    obs: &Observations,
    factor: usize,
    keep: impl Fn(&Row) -> bool,
) -> Vec<LevelSummary> {
    let levels = &obs.factors[factor].levels;
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); levels.len()];
    for row in obs.rows.iter().filter(|r| keep(r)) {
        values[row.levels[factor] as usize].push(row.quality);
    }
    levels
        .iter()
        .zip(&values)
        .map(|(&level, v)| summary(obs.factors[factor].name, level, v))
        .collect()
}

/// The mean quality of each cell (level of `a`, level of `b`): the interaction plot's points.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CellMean {
    pub a: &'static str,
    pub b: &'static str,
    pub level_a: f64,
    pub level_b: f64,
    pub n: usize,
    pub mean: f64,
}

/// Mean quality per (level of a, level of b), over the rows that pass `keep`; a cell without
/// stimuli has n = 0 and a NaN mean.
pub fn cell_means(
    obs: &Observations,
    a: usize,
    b: usize,
    keep: impl Fn(&Row) -> bool,
) -> Vec<CellMean> {
    let (la, lb) = (&obs.factors[a].levels, &obs.factors[b].levels);
    let mut sums = vec![(0usize, 0.0f64); la.len() * lb.len()];
    for row in obs.rows.iter().filter(|r| keep(r)) {
        let cell = &mut sums[row.levels[a] as usize * lb.len() + row.levels[b] as usize];
        cell.0 += 1;
        cell.1 += row.quality;
    }
    let mut out = Vec::with_capacity(sums.len());
    for (i, &level_a) in la.iter().enumerate() {
        for (j, &level_b) in lb.iter().enumerate() {
            let (n, sum) = sums[i * lb.len() + j];
            out.push(CellMean {
                a: obs.factors[a].name,
                b: obs.factors[b].name,
                level_a,
                level_b,
                n,
                mean: if n > 0 { sum / n as f64 } else { f64::NAN },
            });
        }
    }
    out
}

/// The LoD's mean quality within each (qp, qt) subset: qp, qt, then the means per LoD.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LodCurve {
    pub qp: f64,
    pub qt: f64,
    pub lods: Vec<f64>,
    pub n: Vec<usize>,
    pub means: Vec<f64>,
}

/// The LoD curve of every (qp, qt) subset (the parameters' indices 0, 1, 2).
pub fn lod_curves(obs: &Observations) -> Vec<LodCurve> {
    let (lod, qp, qt) = (0, 1, 2);
    let mut curves = Vec::new();
    for (i, &qp_value) in obs.factors[qp].levels.iter().enumerate() {
        for (j, &qt_value) in obs.factors[qt].levels.iter().enumerate() {
            let cells = by_level(obs, lod, |r| {
                r.levels[qp] as usize == i && r.levels[qt] as usize == j
            });
            curves.push(LodCurve {
                qp: qp_value,
                qt: qt_value,
                lods: obs.factors[lod].levels.clone(),
                n: cells.iter().map(|c| c.n).collect(),
                means: cells.iter().map(|c| c.mean).collect(),
            });
        }
    }
    curves
}

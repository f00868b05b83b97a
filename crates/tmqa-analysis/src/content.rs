//! The content's influence (paper section 6.3): how sensitive each source is to each
//! parameter, and whether that sensitivity follows the source's content measures (SI_geo,
//! SI_col, VAC, or whatever the characterisation table holds).
//!
//! The paper clusters its 55 sources by SI_geo and SI_col and compares boxplots; with a
//! handful of sources a cluster would hold one or two, so here each source gets numbers and
//! the sources' numbers are correlated with their measures. All three sensitivities are
//! oriented so that a positive value means "this source loses quality as the distortion gets
//! stronger", whatever the quality column's direction and the parameter's.

use tmqa_eval::correlation::{pearson, spearman};

use crate::data::{Content, Observations, STRONGER_WHEN_HIGHER};
use crate::linalg::Gram;
use crate::special::pearson_p;

/// One source's sensitivity to one parameter.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Sensitivity {
    pub source: String,
    pub parameter: &'static str,
    /// Stimuli of the source.
    pub n: usize,
    /// Spearman's rho between the distortion's strength (its level, stronger = higher) and
    /// the quality lost.
    pub rho: f64,
    /// Quality lost per level step towards the stronger distortion, from a least-squares fit
    /// of the source's quality on the five parameters' steps (so each is adjusted for the
    /// others, as the MOS table's stimuli are not a full grid per source).
    pub loss_per_step: f64,
    /// Mean quality at the next-to-strongest level minus at the strongest (for the LoD, L9
    /// to L10: the paper's "L10 is very degrading").
    pub last_step_loss: f64,
}

/// The strength step of a row's level of `factor`: 0 at the mildest level.
fn strength(obs: &Observations, factor: usize, level: u8) -> usize {
    let count = obs.factors[factor].levels.len();
    if STRONGER_WHEN_HIGHER[factor] {
        level as usize
    } else {
        count - 1 - level as usize
    }
}

/// Every source's sensitivity to every parameter, by source then parameter.
pub fn sensitivities(obs: &Observations) -> Vec<Sensitivity> {
    let sign = obs.quality.direction.sign();
    let mut by_source: Vec<Vec<usize>> = vec![Vec::new(); obs.sources.len()];
    for (i, row) in obs.rows.iter().enumerate() {
        by_source[row.source as usize].push(i);
    }
    let mut out = Vec::new();
    for (s, rows) in by_source.iter().enumerate() {
        // Loss = -gain; the fit is of the loss on the five strengths and an intercept.
        let mut gram = Gram::new(6);
        for &i in rows {
            let row = &obs.rows[i];
            let mut active = vec![(0, 1.0)];
            for f in 0..5 {
                let step = strength(obs, f, row.levels[f]);
                if step > 0 {
                    active.push((f + 1, step as f64));
                }
            }
            gram.add(&active, -sign * row.quality);
        }
        let coefficients = gram.coefficients();
        for (f, factor) in obs.factors.iter().enumerate() {
            let steps: Vec<f64> = rows
                .iter()
                .map(|&i| strength(obs, f, obs.rows[i].levels[f]) as f64)
                .collect();
            let losses: Vec<f64> = rows.iter().map(|&i| -sign * obs.rows[i].quality).collect();
            let strongest = factor.levels.len() - 1;
            let mean_at = |step: usize| {
                let v: Vec<f64> = steps
                    .iter()
                    .zip(&losses)
                    .filter(|(s, _)| **s as usize == step)
                    .map(|(_, l)| *l)
                    .collect();
                if v.is_empty() {
                    f64::NAN
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            };
            let varies = steps.iter().any(|&x| x != steps[0]);
            out.push(Sensitivity {
                source: obs.sources[s].clone(),
                parameter: factor.name,
                n: rows.len(),
                rho: if varies {
                    spearman(&steps, &losses)
                } else {
                    f64::NAN
                },
                loss_per_step: coefficients[f + 1],
                last_step_loss: mean_at(strongest) - mean_at(strongest - 1),
            });
        }
    }
    out
}

/// Across sources: one sensitivity against one content measure.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ContentCorrelation {
    pub parameter: &'static str,
    /// `rho`, `loss_per_step` or `last_step_loss`.
    pub sensitivity: &'static str,
    pub measure: String,
    /// Sources with both numbers.
    pub sources: usize,
    pub pearson: f64,
    /// Two-sided p of the Pearson correlation (t test, sources - 2 degrees of freedom).
    pub pearson_p: f64,
    pub spearman: f64,
}

/// The sensitivity names, in the order of [`Sensitivity`]'s fields.
pub const SENSITIVITIES: [&str; 3] = ["rho", "loss_per_step", "last_step_loss"];

fn sensitivity_value(s: &Sensitivity, name: &str) -> f64 {
    match name {
        "rho" => s.rho,
        "loss_per_step" => s.loss_per_step,
        _ => s.last_step_loss,
    }
}

/// The points (measure, sensitivity, source) of one parameter's sensitivity against one
/// measure, over the sources the content table has.
pub fn points<'a>(
    sensitivities: &'a [Sensitivity],
    content: &Content,
    parameter: &str,
    sensitivity: &str,
    measure: usize,
) -> Vec<(f64, f64, &'a str)> {
    sensitivities
        .iter()
        .filter(|s| s.parameter == parameter)
        .filter_map(|s| {
            let m = content.by_source.get(&s.source)?[measure];
            let v = sensitivity_value(s, sensitivity);
            (v.is_finite() && m.is_finite()).then_some((m, v, s.source.as_str()))
        })
        .collect()
}

/// Every parameter's every sensitivity against every measure of `content`.
pub fn correlations(
    obs: &Observations,
    sensitivities: &[Sensitivity],
    content: &Content,
) -> Vec<ContentCorrelation> {
    let mut out = Vec::new();
    for factor in &obs.factors {
        for sensitivity in SENSITIVITIES {
            for (m, measure) in content.measures.iter().enumerate() {
                let pts = points(sensitivities, content, factor.name, sensitivity, m);
                let (x, y): (Vec<f64>, Vec<f64>) = pts.iter().map(|p| (p.0, p.1)).unzip();
                let enough = x.len() >= 3;
                let r = if enough { pearson(&x, &y) } else { f64::NAN };
                out.push(ContentCorrelation {
                    parameter: factor.name,
                    sensitivity,
                    measure: measure.clone(),
                    sources: x.len(),
                    pearson: r,
                    pearson_p: pearson_p(r, x.len()),
                    spearman: if enough { spearman(&x, &y) } else { f64::NAN },
                });
            }
        }
    }
    out
}

//! Every number of one metric on one set of stimuli, as
//! `python/train/tmqa_train/metrics.py::report` computes them (the same keys in the JSON).

use serde::Serialize;

use crate::correlation::{kendall, pearson, spearman};
use crate::fit::{fit_glm_logit, fit_logistic4, glm_predict};
use crate::krasula::{krasula, Krasula};

/// The measures of distance-like scores (higher = worse) against normalised MOS.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measures {
    pub n: usize,
    /// PLCC after the VQEG 4-parameter logistic.
    #[serde(rename = "PLCC_logistic")]
    pub plcc_logistic: f64,
    /// PLCC after the authors' logistic regression (binomial GLM, logit link).
    #[serde(rename = "PLCC_glm")]
    pub plcc_glm: f64,
    /// PLCC of the scores themselves.
    #[serde(rename = "PLCC_raw")]
    pub plcc_raw: f64,
    #[serde(rename = "SROCC")]
    pub srocc: f64,
    /// Kendall's tau-b.
    #[serde(rename = "KROCC")]
    pub krocc: f64,
    /// RMSE of the 4-parameter logistic's predictions, in normalised MOS units.
    #[serde(rename = "RMSE")]
    pub rmse: f64,
    /// b1, b2, b3, b4 of `(b1 - b2) / (1 + exp(-(x - b3) / |b4|)) + b2`.
    pub logistic_params: [f64; 4],
    /// a, b of `1 / (1 + exp(-(a + b x)))`.
    pub glm_params: [f64; 2],
    /// Krasula's measures; None when a stimulus has no confidence interval.
    #[serde(flatten)]
    pub krasula: Option<Krasula>,
}

/// The measure names of the tables and figures, in order, and how to read each.
pub const MEASURES: [&str; 8] = [
    "PLCC_glm",
    "PLCC_logistic",
    "SROCC",
    "KROCC",
    "RMSE",
    "AUC_DS",
    "AUC_BW",
    "CC0",
];

impl Measures {
    /// `score` distance-like, `mos` normalised, `ci` its 95% half-widths (NaN: unknown).
    pub fn of(score: &[f64], mos: &[f64], ci: &[f64]) -> Measures {
        let logistic = fit_logistic4(score, mos);
        let mapped: Vec<f64> = score.iter().map(|&x| logistic.eval(x)).collect();
        let glm = fit_glm_logit(score, mos);
        let predicted: Vec<f64> = score.iter().map(|&x| glm_predict(glm, x)).collect();
        let n = score.len();
        let rmse = (mapped
            .iter()
            .zip(mos)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / n as f64)
            .sqrt();
        Measures {
            n,
            plcc_logistic: pearson(&mapped, mos),
            plcc_glm: pearson(&predicted, mos),
            plcc_raw: pearson(score, mos),
            srocc: spearman(score, mos),
            krocc: kendall(score, mos),
            rmse,
            logistic_params: logistic.b,
            glm_params: glm,
            krasula: ci
                .iter()
                .all(|c| c.is_finite())
                .then(|| krasula(score, mos, ci)),
        }
    }

    /// A measure by its name in [`MEASURES`]; NaN when not computed.
    pub fn get(&self, name: &str) -> f64 {
        let k = self.krasula.as_ref();
        match name {
            "PLCC_glm" => self.plcc_glm,
            "PLCC_logistic" => self.plcc_logistic,
            "PLCC_raw" => self.plcc_raw,
            "SROCC" => self.srocc,
            "KROCC" => self.krocc,
            "RMSE" => self.rmse,
            "AUC_DS" => k.map_or(f64::NAN, |k| k.auc_ds),
            "AUC_BW" => k.map_or(f64::NAN, |k| k.auc_bw),
            "CC0" => k.map_or(f64::NAN, |k| k.cc0),
            _ => f64::NAN,
        }
    }
}

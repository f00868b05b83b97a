//! Krasula, Fliegel, Le Callet and Klíma, "On the accuracy of objective image and video quality
//! models: new methodology for performance evaluation" (QoMEX 2016), the classification
//! analysis of the paper's section 5.3, as `python/train/tmqa_train/metrics.py::krasula`.
//!
//! Over all pairs of stimuli, a pair is *different* when |MOS_i - MOS_j| > sqrt(CI_i^2 + CI_j^2)
//! (a two-sample z-test at 95%, CI = 1.96 sd / sqrt(n)), else *similar*. AUC_DS is the ROC area
//! separating the different pairs from the similar ones by |score_i - score_j|; AUC_BW, over
//! the different pairs, the ROC area separating score(worse) - score(better) from its negative;
//! CC0 the fraction of different pairs the score orders correctly (ties count 1/2). Scores and
//! MOS are both distance-like here: higher = worse.

use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Krasula {
    #[serde(rename = "AUC_DS")]
    pub auc_ds: f64,
    #[serde(rename = "AUC_BW")]
    pub auc_bw: f64,
    #[serde(rename = "CC0")]
    pub cc0: f64,
    pub pairs_different: usize,
    pub pairs_similar: usize,
}

/// The ROC area P(pos > neg) + P(pos = neg) / 2 (Mann-Whitney U over the counts), NaN when a
/// side is empty. Computed from the average ranks of the pooled values in integer halves, so
/// it is exactly the value scipy's `rankdata` gives.
pub fn auc(pos: &[f64], neg: &[f64]) -> f64 {
    if pos.is_empty() || neg.is_empty() {
        return f64::NAN;
    }
    let mut pooled: Vec<(f64, bool)> = pos
        .iter()
        .map(|&v| (v, true))
        .chain(neg.iter().map(|&v| (v, false)))
        .collect();
    pooled.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    // twice the sum of the positives' average ranks
    let mut twice_rank_sum: u128 = 0;
    let mut start = 0;
    while start < pooled.len() {
        let mut end = start + 1;
        while end < pooled.len() && pooled[end].0 == pooled[start].0 {
            end += 1;
        }
        let positives = pooled[start..end].iter().filter(|p| p.1).count() as u128;
        // ranks start + 1 ..= end, twice their mean: start + 1 + end
        twice_rank_sum += positives * (start + 1 + end) as u128;
        start = end;
    }
    let (np, nn) = (pos.len() as u128, neg.len() as u128);
    let twice_u = twice_rank_sum - np * (np + 1);
    twice_u as f64 / 2.0 / (np * nn) as f64
}

/// The Krasula measures of distance-like scores against MOS (higher = worse) with their 95%
/// confidence half-widths.
pub fn krasula(score: &[f64], mos: &[f64], ci: &[f64]) -> Krasula {
    let n = mos.len();
    let (mut different_gaps, mut similar_gaps, mut signed) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        for j in i + 1..n {
            let (dmos, dscore) = (mos[i] - mos[j], score[i] - score[j]);
            if dmos.abs() > (ci[i] * ci[i] + ci[j] * ci[j]).sqrt() {
                different_gaps.push(dscore.abs());
                // score(worse) - score(better), worse = higher MOS
                signed.push(if dmos > 0.0 { dscore } else { -dscore });
            } else {
                similar_gaps.push(dscore.abs());
            }
        }
    }
    let negated: Vec<f64> = signed.iter().map(|v| -v).collect();
    let correct = signed.iter().filter(|&&v| v > 0.0).count() as f64
        + 0.5 * signed.iter().filter(|&&v| v == 0.0).count() as f64;
    Krasula {
        auc_ds: auc(&different_gaps, &similar_gaps),
        auc_bw: auc(&signed, &negated),
        cc0: correct / signed.len().max(1) as f64,
        pairs_different: signed.len(),
        pairs_similar: similar_gaps.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auc_counts_ties_as_half() {
        assert_eq!(auc(&[3.0, 4.0], &[1.0, 2.0]), 1.0);
        assert_eq!(auc(&[1.0], &[1.0]), 0.5);
        // pairs (2>1), (2=2), (2<3), (5>1), (5>2), (5>3): 4.5 of 6
        assert_eq!(auc(&[2.0, 5.0], &[1.0, 2.0, 3.0]), 0.75);
        assert!(auc(&[], &[1.0]).is_nan());
    }

    #[test]
    fn pairs_are_split_by_the_confidence_intervals() {
        // MOS 0, 0.1, 0.5 with CI 0.1: only (0, 0.1) is similar (0.1 <= sqrt(0.02))
        let k = krasula(&[0.0, 0.2, 0.9], &[0.0, 0.1, 0.5], &[0.1, 0.1, 0.1]);
        assert_eq!((k.pairs_different, k.pairs_similar), (2, 1));
        // different gaps 0.9, 0.7 against the similar 0.2; both ordered correctly
        assert_eq!((k.auc_ds, k.auc_bw, k.cc0), (1.0, 1.0, 1.0));
        // a reversed score orders every different pair wrongly
        let r = krasula(&[0.9, 0.2, 0.0], &[0.0, 0.1, 0.5], &[0.1, 0.1, 0.1]);
        assert_eq!((r.auc_bw, r.cc0), (0.0, 0.0));
    }
}

//! Participant screening (paper section 4.4, "Participants screening"): the ITU-R BT.500-13
//! procedure and the five golden-unit rules; a participant failing either is rejected.

use std::collections::{BTreeMap, HashMap};

use serde::Serialize;

use crate::formats::{Rating, TrialKind};

/// Which form of the BT.500-13 test to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Bt500 {
    /// The paper's summary (after Mantiuk et al. 2012): outside means beyond 2 sd of the
    /// stimulus' scores.
    Summary,
    /// The standard's own test: 2 sd where a stimulus' scores are normal by their kurtosis
    /// (2 <= beta2 <= 4), sqrt(20) sd otherwise.
    Full,
    Off,
}

/// One participant's ratings, reduced to what the screening and the MOS need.
#[derive(Debug, Clone)]
pub struct Participant {
    pub id: String,
    pub playlist: String,
    /// The participant's score of each rated stimulus (the kinds `stimulus` and `gu_repeat`):
    /// the mean of their ratings of it, so the repeated golden unit counts once.
    pub scores: BTreeMap<String, f64>,
    pub gu_poor: Option<u8>,
    pub gu_high: Option<u8>,
    /// The two ratings of the repeated golden unit, in file order.
    pub gu_repeat: Vec<u8>,
}

/// Groups ratings by participant, in order of first appearance.
pub fn participants(ratings: &[Rating]) -> Vec<Participant> {
    let mut order: Vec<Participant> = Vec::new();
    let mut index: HashMap<&str, usize> = HashMap::new();
    let mut sums: Vec<BTreeMap<String, (f64, usize)>> = Vec::new();
    for rating in ratings {
        let i = *index.entry(rating.participant.as_str()).or_insert_with(|| {
            order.push(Participant {
                id: rating.participant.clone(),
                playlist: rating.playlist.clone(),
                scores: BTreeMap::new(),
                gu_poor: None,
                gu_high: None,
                gu_repeat: Vec::new(),
            });
            sums.push(BTreeMap::new());
            order.len() - 1
        });
        let participant = &mut order[i];
        match rating.kind {
            TrialKind::GuPoor => participant.gu_poor = Some(rating.score),
            TrialKind::GuHigh => participant.gu_high = Some(rating.score),
            TrialKind::GuRepeat | TrialKind::Stimulus => {
                if rating.kind == TrialKind::GuRepeat {
                    participant.gu_repeat.push(rating.score);
                }
                let entry = sums[i].entry(rating.stimulus.clone()).or_insert((0.0, 0));
                entry.0 += f64::from(rating.score);
                entry.1 += 1;
            }
        }
    }
    for (participant, sums) in order.iter_mut().zip(sums) {
        participant.scores = sums
            .into_iter()
            .map(|(s, (sum, n))| (s, sum / n as f64))
            .collect();
    }
    order
}

/// The golden-unit rules (paper section 4.4), in the paper's order; a participant is
/// counted under the first rule they fail, so the counts add up to the rejections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GoldenRule {
    /// The very poor stimulus rated 4 or 5.
    PoorRatedHigh,
    /// The very high quality stimulus rated 1 or 2.
    HighRatedLow,
    /// The two showings of the repeated stimulus 3 or more apart.
    RepeatAtLeast3Apart,
    /// Both the poor and the high one rated 3.
    PoorAndHighBoth3,
    /// The poor or the high one rated 3 and the repeated one's showings exactly 2 apart.
    OneAt3AndRepeat2Apart,
}

pub const GOLDEN_RULES: [GoldenRule; 5] = [
    GoldenRule::PoorRatedHigh,
    GoldenRule::HighRatedLow,
    GoldenRule::RepeatAtLeast3Apart,
    GoldenRule::PoorAndHighBoth3,
    GoldenRule::OneAt3AndRepeat2Apart,
];

impl GoldenRule {
    pub fn describe(self) -> &'static str {
        match self {
            GoldenRule::PoorRatedHigh => "GU_poor >= 4",
            GoldenRule::HighRatedLow => "GU_high <= 2",
            GoldenRule::RepeatAtLeast3Apart => "|GU_rep1 - GU_rep2| >= 3",
            GoldenRule::PoorAndHighBoth3 => "GU_poor = 3 and GU_high = 3",
            GoldenRule::OneAt3AndRepeat2Apart => {
                "(GU_high = 3 or GU_poor = 3) and |GU_rep1 - GU_rep2| = 2"
            }
        }
    }

    fn fails(self, p: &Participant) -> bool {
        let repeat_gap = match p.gu_repeat[..] {
            [a, b] => Some(a.abs_diff(b)),
            _ => None,
        };
        match self {
            GoldenRule::PoorRatedHigh => p.gu_poor.is_some_and(|s| s >= 4),
            GoldenRule::HighRatedLow => p.gu_high.is_some_and(|s| s <= 2),
            GoldenRule::RepeatAtLeast3Apart => repeat_gap.is_some_and(|g| g >= 3),
            GoldenRule::PoorAndHighBoth3 => p.gu_poor == Some(3) && p.gu_high == Some(3),
            GoldenRule::OneAt3AndRepeat2Apart => {
                (p.gu_high == Some(3) || p.gu_poor == Some(3)) && repeat_gap == Some(2)
            }
        }
    }
}

/// The first golden-unit rule a participant fails.
pub fn golden_unit_failure(participant: &Participant) -> Option<GoldenRule> {
    GOLDEN_RULES
        .into_iter()
        .find(|rule| rule.fails(participant))
}

/// A participant's BT.500 counts: trials above (`high`) and below (`low`) the range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Bt500Counts {
    pub trials: usize,
    pub high: usize,
    pub low: usize,
}

impl Bt500Counts {
    /// More than 5% of the trials outside, and those evenly spread:
    /// |high - low| / (high + low) < 0.3 (paper section 4.4).
    pub fn rejects(&self) -> bool {
        let outside = self.high + self.low;
        outside as f64 > 0.05 * self.trials as f64
            && (self.high.abs_diff(self.low) as f64) < 0.3 * outside as f64
    }
}

/// The mean, sample standard deviation and kurtosis beta2 = m4 / m2^2 of some scores.
pub fn moments(scores: &[f64]) -> (f64, f64, f64) {
    let n = scores.len() as f64;
    let mean = scores.iter().sum::<f64>() / n;
    let m2 = scores.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n;
    let m4 = scores.iter().map(|s| (s - mean).powi(4)).sum::<f64>() / n;
    let sd = if scores.len() > 1 {
        (m2 * n / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (mean, sd, if m2 > 0.0 { m4 / (m2 * m2) } else { f64::NAN })
}

/// The BT.500-13 counts of every participant, the stimuli's statistics taken over all of
/// them. A stimulus whose scores all agree (sd 0) has no outside range.
pub fn bt500_counts(participants: &[Participant], mode: Bt500) -> Vec<Bt500Counts> {
    let mut by_stimulus: HashMap<&str, Vec<f64>> = HashMap::new();
    for p in participants {
        for (stimulus, &score) in &p.scores {
            by_stimulus.entry(stimulus).or_default().push(score);
        }
    }
    let ranges: HashMap<&str, Option<(f64, f64)>> = by_stimulus
        .into_iter()
        .map(|(stimulus, scores)| {
            let (mean, sd, beta2) = moments(&scores);
            let k = match mode {
                Bt500::Full if !(2.0..=4.0).contains(&beta2) => 20f64.sqrt(),
                _ => 2.0,
            };
            (
                stimulus,
                (sd > 0.0).then_some((mean - k * sd, mean + k * sd)),
            )
        })
        .collect();
    participants
        .iter()
        .map(|p| {
            let mut counts = Bt500Counts {
                trials: p.scores.len(),
                high: 0,
                low: 0,
            };
            for (stimulus, &score) in &p.scores {
                if let Some((low, high)) = ranges[stimulus.as_str()] {
                    counts.high += usize::from(score >= high);
                    counts.low += usize::from(score <= low);
                }
            }
            counts
        })
        .collect()
}

/// The screening's verdict on one participant.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    pub participant: String,
    pub playlist: String,
    pub bt500: Option<Bt500Counts>,
    pub bt500_rejected: bool,
    pub golden_unit_failed: Option<GoldenRule>,
    pub rejected: bool,
}

/// How many participants each test rejected, as the paper reports them.
#[derive(Debug, Clone, Serialize)]
pub struct ScreeningReport {
    pub bt500: Bt500,
    pub golden_units: bool,
    pub participants: usize,
    pub bt500_rejected: usize,
    pub golden_unit_rejected: usize,
    /// Participants rejected under each golden-unit rule (first rule failed), in the paper's order.
    pub by_golden_rule: Vec<(String, usize)>,
    /// Rejected by both tests.
    pub both: usize,
    pub rejected: usize,
    pub verdicts: Vec<Verdict>,
}

pub fn screen(participants: &[Participant], bt500: Bt500, golden_units: bool) -> ScreeningReport {
    let counts = (bt500 != Bt500::Off).then(|| bt500_counts(participants, bt500));
    let verdicts: Vec<Verdict> = participants
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let bt = counts.as_ref().map(|c| c[i]);
            let bt500_rejected = bt.is_some_and(|c| c.rejects());
            let golden_unit_failed = if golden_units {
                golden_unit_failure(p)
            } else {
                None
            };
            Verdict {
                participant: p.id.clone(),
                playlist: p.playlist.clone(),
                bt500: bt,
                bt500_rejected,
                golden_unit_failed,
                rejected: bt500_rejected || golden_unit_failed.is_some(),
            }
        })
        .collect();
    let by_golden_rule = GOLDEN_RULES
        .iter()
        .map(|&rule| {
            (
                rule.describe().to_owned(),
                verdicts
                    .iter()
                    .filter(|v| v.golden_unit_failed == Some(rule))
                    .count(),
            )
        })
        .collect();
    ScreeningReport {
        bt500,
        golden_units,
        participants: participants.len(),
        bt500_rejected: verdicts.iter().filter(|v| v.bt500_rejected).count(),
        golden_unit_rejected: verdicts
            .iter()
            .filter(|v| v.golden_unit_failed.is_some())
            .count(),
        by_golden_rule,
        both: verdicts
            .iter()
            .filter(|v| v.bt500_rejected && v.golden_unit_failed.is_some())
            .count(),
        rejected: verdicts.iter().filter(|v| v.rejected).count(),
        verdicts,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn participant(poor: u8, high: u8, repeat: [u8; 2]) -> Participant {
        Participant {
            id: "p".into(),
            playlist: "p000".into(),
            scores: BTreeMap::new(),
            gu_poor: Some(poor),
            gu_high: Some(high),
            gu_repeat: repeat.to_vec(),
        }
    }

    #[test]
    fn each_golden_rule_fires_exactly_on_its_case() {
        assert_eq!(golden_unit_failure(&participant(1, 5, [3, 3])), None);
        assert_eq!(
            golden_unit_failure(&participant(4, 5, [3, 3])),
            Some(GoldenRule::PoorRatedHigh)
        );
        assert_eq!(
            golden_unit_failure(&participant(1, 2, [3, 3])),
            Some(GoldenRule::HighRatedLow)
        );
        assert_eq!(
            golden_unit_failure(&participant(1, 5, [1, 4])),
            Some(GoldenRule::RepeatAtLeast3Apart)
        );
        assert_eq!(
            golden_unit_failure(&participant(3, 3, [3, 4])),
            Some(GoldenRule::PoorAndHighBoth3)
        );
        assert_eq!(
            golden_unit_failure(&participant(3, 5, [2, 4])),
            Some(GoldenRule::OneAt3AndRepeat2Apart)
        );
        assert_eq!(
            golden_unit_failure(&participant(1, 3, [4, 2])),
            Some(GoldenRule::OneAt3AndRepeat2Apart)
        );
        // One at 3 with the repeat only 1 apart, or the repeat 2 apart with neither at 3: kept.
        assert_eq!(golden_unit_failure(&participant(3, 5, [2, 3])), None);
        assert_eq!(golden_unit_failure(&participant(2, 4, [2, 4])), None);
    }

    #[test]
    fn bt500_rejects_only_many_and_balanced_outside_trials() {
        assert!(Bt500Counts {
            trials: 30,
            high: 1,
            low: 1
        }
        .rejects());
        assert!(
            !Bt500Counts {
                trials: 30,
                high: 1,
                low: 0
            }
            .rejects(),
            "1 of 30 is not more than 5%"
        );
        assert!(
            !Bt500Counts {
                trials: 30,
                high: 3,
                low: 1
            }
            .rejects(),
            "|3-1|/4 = 0.5 is not balanced"
        );
        assert!(Bt500Counts {
            trials: 30,
            high: 4,
            low: 3
        }
        .rejects());
    }

    #[test]
    fn moments_match_hand_computed_values() {
        let (mean, sd, beta2) = moments(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(mean, 2.5);
        assert!((sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        // m2 = (2.25 + 0.25) * 2 / 4 = 1.25, m4 = (5.0625 + 0.0625) * 2 / 4 = 2.5625
        assert!((beta2 - 2.5625 / 1.5625).abs() < 1e-15);
    }
}

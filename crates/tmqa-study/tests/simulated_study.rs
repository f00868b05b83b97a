//! Simulated studies, the truth known: honest participants (a bias, an inconsistency,
//! scores rounded to the 5-level scale) plus 5% outliers of the kinds the paper's screening
//! is for (random, inverted, constant raters, and honest raters who fail a golden unit).
//! Honest raters have a bias of sd 0.3 and an inconsistency of 0.3..0.5 on the 1..5 scale;
//! with inconsistencies up to 0.75 the BT.500 rule (2 balanced trials of 30 outside 2 sd is
//! already more than 5%) rejects 4 to 5% of them.

use tmqa_study::rng::Rng;
use tmqa_study::screening::{participants, screen, Bt500};
use tmqa_study::{mos, Rating, TrialKind};

#[derive(Clone, Copy, PartialEq, Debug)]
enum Rater {
    Honest,
    Random,
    Inverted,
    Constant(u8),
    GoldenFailure,
}

struct Study {
    ratings: Vec<Rating>,
    truth: std::collections::HashMap<String, f64>,
    outliers: std::collections::HashSet<String>,
}

fn to_scale(value: f64) -> u8 {
    value.round().clamp(1.0, 5.0) as u8
}

/// 10 playlists of 30 stimuli (true quality spread over 1.3..4.7), 45 participants each,
/// the golden units at 1.1 (poor), 4.9 (high) and the repeat one of the 30.
fn simulate(seed: u64) -> Study {
    let mut rng = Rng::new(seed);
    let (playlists, size, raters) = (10, 30, 45);
    let mut ratings = Vec::new();
    let mut truth = std::collections::HashMap::new();
    let mut outliers = std::collections::HashSet::new();
    let kinds = [
        Rater::Random,
        Rater::Inverted,
        Rater::Constant(3),
        Rater::Constant(5),
        Rater::GoldenFailure,
    ];
    for p in 0..playlists {
        let playlist = format!("p{p:03}");
        let stimuli: Vec<(String, f64)> = (0..size)
            .map(|k| (format!("{playlist}_s{k:02}"), 1.3 + 3.4 * rng.uniform()))
            .collect();
        truth.extend(stimuli.iter().cloned());
        for r in 0..raters {
            let participant = format!("{playlist}_r{r:02}");
            let rater = if rng.uniform() < 0.05 {
                kinds[rng.below(kinds.len())]
            } else {
                Rater::Honest
            };
            if rater != Rater::Honest {
                outliers.insert(participant.clone());
            }
            let bias = 0.3 * rng.normal();
            let spread = 0.3 + 0.2 * rng.uniform();
            let honest = |q: f64, rng: &mut Rng| to_scale(q + bias + spread * rng.normal());
            let mut trials: Vec<(String, TrialKind, f64)> = stimuli
                .iter()
                .map(|(s, q)| (s.clone(), TrialKind::Stimulus, *q))
                .collect();
            trials[0].1 = TrialKind::GuRepeat;
            trials.push((trials[0].0.clone(), TrialKind::GuRepeat, trials[0].2));
            trials.push((format!("{playlist}_poor"), TrialKind::GuPoor, 1.1));
            trials.push((format!("{playlist}_high"), TrialKind::GuHigh, 4.9));
            let failed_unit = rng.below(3);
            for (t, (stimulus, kind, q)) in trials.into_iter().enumerate() {
                let score = match rater {
                    Rater::Honest => honest(q, &mut rng),
                    Rater::Random => 1 + rng.below(5) as u8,
                    Rater::Inverted => 6 - honest(q, &mut rng),
                    Rater::Constant(c) => c,
                    Rater::GoldenFailure => match (kind, failed_unit) {
                        (TrialKind::GuPoor, 0) => 4 + rng.below(2) as u8,
                        (TrialKind::GuHigh, 1) => 1 + rng.below(2) as u8,
                        (TrialKind::GuRepeat, 2) if t == 0 => 1,
                        (TrialKind::GuRepeat, 2) => 5,
                        _ => honest(q, &mut rng),
                    },
                };
                ratings.push(Rating {
                    participant: participant.clone(),
                    playlist: playlist.clone(),
                    trial: format!("t{t:02}"),
                    stimulus,
                    kind,
                    score,
                    time: String::new(),
                });
            }
        }
    }
    Study {
        ratings,
        truth,
        outliers,
    }
}

fn rmse(rows: &[mos::MosRow], truth: &std::collections::HashMap<String, f64>) -> f64 {
    (rows
        .iter()
        .map(|r| (r.mos - truth[&r.stimulus]).powi(2))
        .sum::<f64>()
        / rows.len() as f64)
        .sqrt()
}

#[test]
fn screening_finds_the_injected_outliers_and_spares_honest_participants() {
    for (seed, bt500) in [(1, Bt500::Summary), (2, Bt500::Summary), (3, Bt500::Full)] {
        let study = simulate(seed);
        let people = participants(&study.ratings);
        let report = screen(&people, bt500, true);
        let rejected: std::collections::HashSet<&str> = report
            .verdicts
            .iter()
            .filter(|v| v.rejected)
            .map(|v| v.participant.as_str())
            .collect();
        let found = study
            .outliers
            .iter()
            .filter(|o| rejected.contains(o.as_str()))
            .count();
        let honest = people.len() - study.outliers.len();
        let honest_rejected = rejected.len() - found;
        println!(
            "seed {seed} ({bt500:?}): {} participants, {} outliers injected, {found} found, {honest_rejected} of {honest} honest rejected \
             (BT.500 {}, golden units {}, both {})",
            people.len(),
            study.outliers.len(),
            report.bt500_rejected,
            report.golden_unit_rejected,
            report.both
        );
        assert!(
            study.outliers.len() >= 15,
            "the simulation injects about 5% outliers"
        );
        assert!(
            found as f64 >= 0.9 * study.outliers.len() as f64,
            "found {found} of {}",
            study.outliers.len()
        );
        assert!(
            honest_rejected as f64 <= 0.02 * honest as f64,
            "{honest_rejected} honest participants rejected"
        );
        assert_eq!(
            report.by_golden_rule.iter().map(|(_, n)| n).sum::<usize>(),
            report.golden_unit_rejected
        );

        let before = rmse(&mos::mos_table(&people), &study.truth);
        let kept: Vec<_> = people
            .iter()
            .filter(|p| !rejected.contains(p.id.as_str()))
            .collect();
        let after = rmse(&mos::mos_table(kept.iter().copied()), &study.truth);
        println!("  MOS RMSE against the truth: {before:.4} before screening, {after:.4} after");
        assert!(after < before);
    }
}

#[test]
fn the_mle_subject_model_estimates_quality_at_least_as_well_as_the_mos_of_honest_raters() {
    let study = simulate(4);
    let people = participants(&study.ratings);
    let report = screen(&people, Bt500::Summary, true);
    let kept: Vec<_> = people
        .iter()
        .zip(&report.verdicts)
        .filter(|(_, v)| !v.rejected)
        .map(|(p, _)| p)
        .collect();
    let table = mos::mos_table(kept.iter().copied());
    let mle = tmqa_study::mle::solve(&kept);
    assert_eq!(mle.stimuli.len(), table.len());
    let mle_rmse = (mle
        .stimuli
        .iter()
        .map(|s| (s.quality - study.truth[&s.stimulus]).powi(2))
        .sum::<f64>()
        / table.len() as f64)
        .sqrt();
    let mos_rmse = rmse(&table, &study.truth);
    println!("RMSE against the truth: MOS {mos_rmse:.4}, MLE {mle_rmse:.4}");
    assert!(mle_rmse < mos_rmse + 0.01);
}

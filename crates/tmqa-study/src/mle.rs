//! The maximum-likelihood subject model of ITU-T P.913 (section 12.6) as Netflix's SUREAL
//! solves it ("MLE_CO"): the score of participant s on stimulus e is
//! x_es = q_e + b_s + v_s X with X ~ N(0, 1): a true quality q_e, a bias b_s and an
//! inconsistency v_s. Solved by coordinate ascent of the likelihood, each step the exact
//! maximiser of one set of parameters given the others, in SUREAL's order (biases,
//! inconsistencies, qualities) from its starting point (the MOS, no bias).
//!
//! The likelihood does not change when a constant moves from the biases to the qualities of
//! a group of participants and the stimuli they rated, so the biases of each connected group
//! (participants linked by the stimuli they share) are shifted to mean 0. With one group (every
//! participant rated everything) that is SUREAL's own zero-mean bias; in the paper's design
//! each participant rates one playlist, every playlist is a group, and SUREAL shifts only
//! the overall mean, leaving each playlist's split to its iteration path.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::screening::Participant;

#[derive(Debug, Clone, Serialize)]
pub struct MleStimulus {
    pub stimulus: String,
    pub quality: f64,
    /// The standard error of `quality`: 1 / sqrt(sum over its raters of 1 / v_s^2).
    pub std_error: f64,
    pub n: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct MleParticipant {
    pub participant: String,
    pub bias: f64,
    pub inconsistency: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct MleResult {
    pub stimuli: Vec<MleStimulus>,
    pub participants: Vec<MleParticipant>,
    pub iterations: usize,
}

/// Below this a participant's inconsistency is held (a participant whose scores the model
/// fits exactly would otherwise get an infinite weight).
const MIN_INCONSISTENCY: f64 = 1e-6;
const TOLERANCE: f64 = 1e-12;
const MAX_ITERATIONS: usize = 100_000;

pub fn solve(participants: &[&Participant]) -> MleResult {
    let mut stimulus_index: BTreeMap<&str, usize> = BTreeMap::new();
    for p in participants {
        for stimulus in p.scores.keys() {
            stimulus_index.insert(stimulus, 0);
        }
    }
    for (i, value) in stimulus_index.values_mut().enumerate() {
        *value = i;
    }
    // Observations as (stimulus, participant, score).
    let observations: Vec<(usize, usize, f64)> = participants
        .iter()
        .enumerate()
        .flat_map(|(s, p)| {
            p.scores
                .iter()
                .map(move |(stimulus, &x)| (stimulus.as_str(), s, x))
        })
        .map(|(stimulus, s, x)| (stimulus_index[stimulus], s, x))
        .collect();
    let (n_e, n_s) = (stimulus_index.len(), participants.len());
    let mut count_e = vec![0usize; n_e];
    let mut count_s = vec![0usize; n_s];
    for &(e, s, _) in &observations {
        count_e[e] += 1;
        count_s[s] += 1;
    }
    let mut quality = vec![0.0; n_e];
    for &(e, _, x) in &observations {
        quality[e] += x / count_e[e] as f64;
    }
    let mut bias = vec![0.0; n_s];
    let mut inconsistency: Vec<f64>;
    let mut iterations = 0;
    loop {
        iterations += 1;
        bias.iter_mut().for_each(|b| *b = 0.0);
        for &(e, s, x) in &observations {
            bias[s] += (x - quality[e]) / count_s[s] as f64;
        }
        inconsistency = spread(&observations, &quality, &bias, &count_s);
        let mut numerator = vec![0.0; n_e];
        let mut weight = vec![0.0; n_e];
        for &(e, s, x) in &observations {
            let w = 1.0 / (inconsistency[s] * inconsistency[s]);
            numerator[e] += (x - bias[s]) * w;
            weight[e] += w;
        }
        let mut change: f64 = 0.0;
        for e in 0..n_e {
            let new = numerator[e] / weight[e];
            change = change.max((new - quality[e]).abs());
            quality[e] = new;
        }
        if change < TOLERANCE || iterations >= MAX_ITERATIONS {
            break;
        }
    }
    let group = groups(&observations, n_e, n_s);
    let mut bias_sum: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
    for s in 0..n_s {
        let entry = bias_sum.entry(group[n_e + s]).or_insert((0.0, 0));
        entry.0 += bias[s];
        entry.1 += 1;
    }
    let shift = |node: usize| {
        bias_sum
            .get(&group[node])
            .map_or(0.0, |&(sum, n)| sum / n as f64)
    };
    let mut weight = vec![0.0; n_e];
    for &(e, s, _) in &observations {
        weight[e] += 1.0 / (inconsistency[s] * inconsistency[s]);
    }
    MleResult {
        stimuli: stimulus_index
            .iter()
            .map(|(&stimulus, &e)| MleStimulus {
                stimulus: stimulus.to_owned(),
                quality: quality[e] + shift(e),
                std_error: 1.0 / weight[e].sqrt(),
                n: count_e[e],
            })
            .collect(),
        participants: participants
            .iter()
            .enumerate()
            .map(|(s, p)| MleParticipant {
                participant: p.id.clone(),
                bias: bias[s] - shift(n_e + s),
                inconsistency: inconsistency[s],
            })
            .collect(),
        iterations,
    }
}

/// The connected group of every node (stimuli 0..n_e, then participants), linked by the
/// observations: a union-find's root.
fn groups(observations: &[(usize, usize, f64)], n_e: usize, n_s: usize) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..n_e + n_s).collect();
    fn root(parent: &mut [usize], mut node: usize) -> usize {
        while parent[node] != node {
            parent[node] = parent[parent[node]];
            node = parent[node];
        }
        node
    }
    for &(e, s, _) in observations {
        let (a, b) = (root(&mut parent, e), root(&mut parent, n_e + s));
        parent[a] = b;
    }
    (0..n_e + n_s).map(|node| root(&mut parent, node)).collect()
}

/// Each participant's residual spread sqrt(mean (x - q_e - b_s)^2): the inconsistency that
/// maximises the likelihood given q and b.
fn spread(
    observations: &[(usize, usize, f64)],
    quality: &[f64],
    bias: &[f64],
    count_s: &[usize],
) -> Vec<f64> {
    let mut sum = vec![0.0; bias.len()];
    for &(e, s, x) in observations {
        sum[s] += (x - quality[e] - bias[s]).powi(2);
    }
    sum.iter()
        .zip(count_s)
        .map(|(&v, &n)| (v / n as f64).sqrt().max(MIN_INCONSISTENCY))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn biases_and_inconsistencies_of_simulated_raters_are_recovered() {
        let mut rng = Rng::new(3);
        let truth: Vec<f64> = (0..200).map(|e| 1.5 + 3.0 * e as f64 / 199.0).collect();
        let biases = [-0.4, -0.2, 0.0, 0.0, 0.2, 0.4];
        let spreads = [0.2, 0.4, 0.6, 0.3, 0.5, 0.2];
        let participants: Vec<Participant> = (0..24)
            .map(|s| Participant {
                id: format!("s{s}"),
                playlist: "p".into(),
                scores: truth
                    .iter()
                    .enumerate()
                    .map(|(e, q)| {
                        (
                            format!("e{e:03}"),
                            q + biases[s % 6] + spreads[s % 6] * rng.normal(),
                        )
                    })
                    .collect(),
                gu_poor: None,
                gu_high: None,
                gu_repeat: vec![],
            })
            .collect();
        let refs: Vec<&Participant> = participants.iter().collect();
        let result = solve(&refs);
        let error = result
            .stimuli
            .iter()
            .zip(&truth)
            .map(|(r, q)| (r.quality - q).powi(2))
            .sum::<f64>()
            / truth.len() as f64;
        assert!(error.sqrt() < 0.1, "rmse {}", error.sqrt());
        for (s, p) in result.participants.iter().enumerate() {
            // Four standard errors of a mean of 200 scores.
            let tolerance = 4.0 * spreads[s % 6] / 200f64.sqrt() + 0.02;
            assert!(
                (p.bias - biases[s % 6]).abs() < tolerance,
                "participant {s}: bias {}",
                p.bias
            );
            assert!(
                (p.inconsistency - spreads[s % 6]).abs() < tolerance,
                "participant {s}: inconsistency {}",
                p.inconsistency
            );
        }
        let mean_bias = result.participants.iter().map(|p| p.bias).sum::<f64>() / 24.0;
        assert!(mean_bias.abs() < 1e-12);
    }

    #[test]
    fn each_group_of_participants_that_share_no_stimulus_gets_biases_of_mean_0() {
        // Two playlists, each rated by its own 3 participants: one lenient group (+1), one
        // strict (-1). Their biases cannot be told from their stimuli's quality.
        let participant = |id: &str, offset: f64, stimuli: &[(&str, f64)]| Participant {
            id: id.into(),
            playlist: "p".into(),
            scores: stimuli
                .iter()
                .map(|(s, q)| (s.to_string(), q + offset))
                .collect(),
            gu_poor: None,
            gu_high: None,
            gu_repeat: vec![],
        };
        let (a, b) = (
            [("a1", 2.0), ("a2", 3.0), ("a3", 4.0)],
            [("b1", 2.0), ("b2", 3.0), ("b3", 4.5)],
        );
        let people = [
            participant("x", 1.2, &a),
            participant("y", 1.0, &a),
            participant("z", 0.8, &a),
            participant("u", -0.8, &b),
            participant("v", -1.0, &b),
            participant("w", -1.2, &b),
        ];
        let result = solve(&people.iter().collect::<Vec<_>>());
        let biases: Vec<f64> = result.participants.iter().map(|p| p.bias).collect();
        for (got, want) in biases.iter().zip([0.2, 0.0, -0.2, 0.2, 0.0, -0.2]) {
            assert!((got - want).abs() < 1e-6, "{biases:?}");
        }
        let quality: Vec<f64> = result.stimuli.iter().map(|s| s.quality).collect();
        for (got, want) in quality.iter().zip([3.0, 4.0, 5.0, 1.0, 2.0, 3.5]) {
            assert!((got - want).abs() < 1e-6, "{quality:?}");
        }
    }
}

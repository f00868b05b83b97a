//! The order one participant sees a playlist's trials in (paper section 4.3): shuffled with a
//! seed taken from the participant id, so a reload or a restart shows the same order, and
//! never with the two showings of the repeated golden unit back to back (section 4.4).

use tmqa_study::{Trial, TrialKind};

/// Indices into `trials`, in the order shown to `participant`.
pub fn trial_order(trials: &[Trial], participant: &str) -> Vec<usize> {
    let mut random = SplitMix64(fnv1a(participant.as_bytes()));
    let mut order: Vec<usize> = (0..trials.len()).collect();
    loop {
        for i in (1..order.len()).rev() {
            order.swap(i, random.below(i + 1));
        }
        // Two repeats among three or more trials can always be separated; with fewer there is
        // nothing to choose.
        if trials.len() < 3 || !repeats_adjacent(trials, &order) {
            return order;
        }
    }
}

fn repeats_adjacent(trials: &[Trial], order: &[usize]) -> bool {
    order
        .windows(2)
        .any(|pair| pair.iter().all(|&i| trials[i].kind == TrialKind::GuRepeat))
}

/// FNV-1a, 64-bit: a stable hash (unlike std's, fixed across Rust versions) for seeds and
/// fingerprints.
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &b| {
        (hash ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Vigna's SplitMix64: small, seedable, and the same sequence on every platform.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in 0..n (Lemire's multiply-shift; the bias is below 2^-50 for playlist sizes).
    fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next()) * n as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn playlist() -> Vec<Trial> {
        (0..33)
            .map(|i| Trial {
                trial: format!("t{i:02}"),
                stimulus: format!("s{i}"),
                source: "m".into(),
                kind: match i {
                    30 | 31 => TrialKind::GuRepeat,
                    32 => TrialKind::GuPoor,
                    _ => TrialKind::Stimulus,
                },
                reference_video: "m/reference.mp4".into(),
                stimulus_video: format!("m/s{i}.mp4"),
                pseudo_mos: 3.0,
            })
            .collect()
    }

    #[test]
    fn the_order_is_a_permutation_fixed_by_the_participant() {
        let trials = playlist();
        let order = trial_order(&trials, "alice");
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..33).collect::<Vec<_>>());
        assert_eq!(trial_order(&trials, "alice"), order);
        assert_ne!(trial_order(&trials, "bob"), order);
        assert_ne!(order, (0..33).collect::<Vec<_>>());
    }

    #[test]
    fn the_repeated_golden_unit_is_never_shown_back_to_back() {
        let trials = playlist();
        let mut first_draw_adjacent = 0;
        for participant in 0..2000 {
            let id = format!("participant{participant}");
            assert!(
                !repeats_adjacent(&trials, &trial_order(&trials, &id)),
                "{id}"
            );
            // The same shuffle without the rule puts them together about 2 times in 33.
            let mut random = SplitMix64(fnv1a(id.as_bytes()));
            let mut order: Vec<usize> = (0..33).collect();
            for i in (1..33).rev() {
                order.swap(i, random.below(i + 1));
            }
            first_draw_adjacent += usize::from(repeats_adjacent(&trials, &order));
        }
        assert!(
            (60..190).contains(&first_draw_adjacent),
            "{first_draw_adjacent} of 2000 first draws adjacent"
        );
    }

    #[test]
    fn splitmix64_matches_its_reference_sequence() {
        // The first outputs for seed 1234567 in Vigna's splitmix64.c.
        let mut random = SplitMix64(1_234_567);
        assert_eq!(random.next(), 6_457_827_717_110_365_317);
        assert_eq!(random.next(), 3_203_168_211_198_807_973);
    }
}

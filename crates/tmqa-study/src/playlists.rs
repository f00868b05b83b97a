//! Splitting a selection into playlists (paper section 4.4, "Creation of test sessions"):
//! every playlist spans the whole quality range with nearly the same pseudo-MOS distribution
//! (the selection sorted by pseudo-MOS is cut into strata of one stimulus per playlist),
//! holds each source at most twice (or as few times as the number of sources allows), and
//! gets the three golden units; five training pairs of one source, outside the selection,
//! one per level of the 5-level scale, come first.

use std::collections::BTreeMap;

use serde::Serialize;
use tmqa_conditions::contract::{RENDER_HEIGHT, RENDER_WIDTH};
use tmqa_conditions::viewing::{VIDEO_BITRATE_KBPS, VIDEO_FPS, VIDEO_SECONDS};

use crate::formats::{
    Playlist, PlaylistFile, TrainingPair, Trial, TrialKind, VideoSpec, PLAYLIST_FORMAT,
    PLAYLIST_FORMAT_VERSION,
};
use crate::rng::Rng;
use crate::select::SelectionRow;

/// The paper's videos (section 4.2): the render size, one turn at the study's frame rate,
/// length and H.264 bitrate.
pub const PAPER_VIDEO: VideoSpec = VideoSpec {
    width: RENDER_WIDTH,
    height: RENDER_HEIGHT,
    fps: VIDEO_FPS,
    seconds: VIDEO_SECONDS,
    bitrate_kbps: VIDEO_BITRATE_KBPS,
};

#[derive(Debug, Clone)]
pub struct PlaylistOptions {
    /// Selected stimuli per playlist (the paper: 30).
    pub size: usize,
    pub seed: u64,
    pub video: VideoSpec,
    /// The source of the training pairs; default: the unselected source whose stimuli come
    /// nearest the five levels.
    pub training_source: Option<String>,
}

/// What the playlists came out as.
#[derive(Debug, Clone, Serialize)]
pub struct PlaylistReport {
    pub playlists: usize,
    /// The most times one source appears in one playlist's rated stimuli, and the limit.
    pub most_per_source: usize,
    pub source_limit: usize,
    /// The largest Kolmogorov-Smirnov distance between a playlist's pseudo-MOS and the whole
    /// selection's.
    pub largest_ks: f64,
    pub training_source: String,
}

fn video_of(source: &str, stimulus: &str) -> String {
    format!("{source}/{stimulus}.mp4")
}

fn reference_video(source: &str) -> String {
    format!("{source}/reference.mp4")
}

/// The Kolmogorov-Smirnov distance between two samples.
pub fn ks_distance(a: &[f64], b: &[f64]) -> f64 {
    let sorted = |v: &[f64]| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s
    };
    let (a, b) = (sorted(a), sorted(b));
    let cdf = |s: &[f64], x: f64| s.partition_point(|v| *v <= x) as f64 / s.len() as f64;
    a.iter()
        .chain(&b)
        .map(|&x| (cdf(&a, x) - cdf(&b, x)).abs())
        .fold(0.0, f64::max)
}

pub fn build(
    rows: &[SelectionRow],
    options: &PlaylistOptions,
) -> Result<(PlaylistFile, PlaylistReport), String> {
    let mut selection: Vec<&SelectionRow> = rows.iter().filter(|r| r.selected).collect();
    let pool: Vec<&SelectionRow> = rows.iter().filter(|r| !r.selected).collect();
    if selection.is_empty() {
        return Err("no stimulus is selected (column `selected`)".into());
    }
    if pool.len() < 2 {
        return Err("the golden units and the training pairs come from stimuli outside the selection, and there are fewer than 2".into());
    }
    let size = options.size.max(1);
    let count = selection.len().div_ceil(size);
    let mut sources: Vec<&str> = selection.iter().map(|r| r.model.as_str()).collect();
    sources.sort_unstable();
    sources.dedup();
    // The paper's limit is 2 per playlist with 55 sources; fewer sources cannot fill a
    // playlist that way, so the limit is the fewest repeats they allow.
    let source_limit = 2.max(size.div_ceil(sources.len()));
    selection.sort_by(|a, b| {
        a.pseudo_mos
            .total_cmp(&b.pseudo_mos)
            .then(a.stimulus.cmp(&b.stimulus))
    });
    let mut rng = Rng::new(options.seed);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
    let mut stratum_of = vec![0usize; selection.len()];
    for (stratum, chunk) in (0..selection.len())
        .collect::<Vec<_>>()
        .chunks(count)
        .enumerate()
    {
        let mut chunk = chunk.to_vec();
        rng.shuffle(&mut chunk);
        let mut free: Vec<usize> = (0..count).collect();
        for i in chunk {
            stratum_of[i] = stratum;
            let source_count = |p: usize| {
                members[p]
                    .iter()
                    .filter(|&&j| selection[j].model == selection[i].model)
                    .count()
            };
            let at = (0..free.len())
                .min_by_key(|&k| (source_count(free[k]), members[free[k]].len(), free[k]))
                .expect("a stratum has at most one stimulus per playlist");
            members[free.swap_remove(at)].push(i);
        }
    }
    repair_source_limit(&selection, &mut members, &stratum_of, source_limit)?;

    let mut poor = pool.clone();
    poor.sort_by(|a, b| {
        (a.pseudo_mos + a.pseudo_mos_other)
            .total_cmp(&(b.pseudo_mos + b.pseudo_mos_other))
            .then(a.stimulus.cmp(&b.stimulus))
    });
    let high: Vec<&SelectionRow> = poor.iter().rev().copied().collect();
    let golden_choices = count.min(pool.len() / 2).max(1);
    let all_pseudo: Vec<f64> = selection.iter().map(|r| r.pseudo_mos).collect();
    let mut playlists = Vec::with_capacity(count);
    let mut largest_ks: f64 = 0.0;
    let mut most_per_source = 0;
    for (p, member) in members.iter().enumerate() {
        let pseudo: Vec<f64> = member.iter().map(|&i| selection[i].pseudo_mos).collect();
        largest_ks = largest_ks.max(ks_distance(&pseudo, &all_pseudo));
        let mut per_source: BTreeMap<&str, usize> = BTreeMap::new();
        for &i in member {
            *per_source.entry(selection[i].model.as_str()).or_default() += 1;
        }
        most_per_source = most_per_source.max(per_source.values().copied().max().unwrap_or(0));
        // The repeated golden unit: the playlist's stimulus nearest the middle of the scale.
        let repeat = *member
            .iter()
            .min_by(|&&a, &&b| {
                (selection[a].pseudo_mos - 3.0)
                    .abs()
                    .total_cmp(&(selection[b].pseudo_mos - 3.0).abs())
                    .then(a.cmp(&b))
            })
            .expect("a playlist has stimuli");
        let trial = |row: &SelectionRow, kind: TrialKind| Trial {
            trial: String::new(),
            stimulus: row.stimulus.clone(),
            source: row.model.clone(),
            kind,
            reference_video: reference_video(&row.model),
            stimulus_video: video_of(&row.model, &row.stimulus),
            pseudo_mos: row.pseudo_mos,
        };
        let mut trials: Vec<Trial> = member
            .iter()
            .map(|&i| {
                trial(
                    selection[i],
                    if i == repeat {
                        TrialKind::GuRepeat
                    } else {
                        TrialKind::Stimulus
                    },
                )
            })
            .collect();
        trials.push(trial(selection[repeat], TrialKind::GuRepeat));
        trials.push(trial(poor[p % golden_choices], TrialKind::GuPoor));
        trials.push(trial(high[p % golden_choices], TrialKind::GuHigh));
        rng.shuffle(&mut trials);
        separate_repeats(&mut trials);
        for (k, t) in trials.iter_mut().enumerate() {
            t.trial = format!("t{k:02}");
        }
        playlists.push(Playlist {
            id: format!("p{p:03}"),
            trials,
        });
    }

    let (training_source, training) = training_pairs(&pool, options.training_source.as_deref())?;
    let mut videos: Vec<String> = playlists
        .iter()
        .flat_map(|p| {
            p.trials
                .iter()
                .flat_map(|t| [t.reference_video.clone(), t.stimulus_video.clone()])
        })
        .chain(
            training
                .iter()
                .flat_map(|t| [t.reference_video.clone(), t.stimulus_video.clone()]),
        )
        .collect();
    videos.sort();
    videos.dedup();
    let file = PlaylistFile {
        format: PLAYLIST_FORMAT.into(),
        version: PLAYLIST_FORMAT_VERSION,
        video: options.video,
        training,
        playlists,
        videos,
    };
    file.validate()?;
    Ok((
        file,
        PlaylistReport {
            playlists: count,
            most_per_source,
            source_limit,
            largest_ks,
            training_source,
        },
    ))
}

/// Swaps stimuli between playlists until no playlist holds a source more than `limit`
/// times, each with a stimulus of the same pseudo-MOS stratum when one fits, else of the
/// nearest inner stratum that does (the end strata only swap among themselves).
fn repair_source_limit(
    selection: &[&SelectionRow],
    members: &mut [Vec<usize>],
    stratum_of: &[usize],
    limit: usize,
) -> Result<(), String> {
    let count_in = |members: &[Vec<usize>], p: usize, source: &str| {
        members[p]
            .iter()
            .filter(|&&j| selection[j].model == source)
            .count()
    };
    for _ in 0..10 * selection.len() {
        let over = (0..members.len()).find_map(|p| {
            members[p]
                .iter()
                .find(|&&i| count_in(members, p, &selection[i].model) > limit)
                .map(|&i| (p, selection[i].model.as_str()))
        });
        let Some((p, source)) = over else {
            return Ok(());
        };
        let strata = stratum_of.iter().max().map_or(0, |m| m + 1);
        // The lowest and highest strata stay whole, so every playlist spans the range.
        let inner = |stratum: usize| stratum != 0 && stratum + 1 != strata;
        // Any of the playlist's stimuli of that source may go; the same stratum first, then
        // the nearest ones: the distributions move the least.
        let swap = (0..strata).find_map(|reach| {
            (0..members[p].len())
                .filter(|&k| selection[members[p][k]].model == source)
                .find_map(|k| {
                    let x = members[p][k];
                    (0..members.len()).filter(|&q| q != p).find_map(|q| {
                        members[q]
                            .iter()
                            .position(|&y| {
                                stratum_of[y].abs_diff(stratum_of[x]) == reach
                                    && (reach == 0
                                        || (inner(stratum_of[x]) && inner(stratum_of[y])))
                                    && count_in(members, q, source) < limit
                                    && count_in(members, p, &selection[y].model) < limit
                            })
                            .map(|l| (k, q, l))
                    })
                })
        });
        let Some((k, q, l)) = swap else {
            return Err(format!(
                "cannot keep each source at most {limit} times per playlist (source {source})"
            ));
        };
        let x = members[p][k];
        let y = members[q][l];
        members[p][k] = y;
        members[q][l] = x;
    }
    Err(format!(
        "cannot keep each source at most {limit} times per playlist"
    ))
}

/// Moves the second showing of the repeated golden unit away from the first when they are
/// next to each other.
fn separate_repeats(trials: &mut [Trial]) {
    let repeats: Vec<usize> = (0..trials.len())
        .filter(|&k| trials[k].kind == TrialKind::GuRepeat)
        .collect();
    if let [a, b] = repeats[..] {
        if b == a + 1 {
            let target = if b + 2 < trials.len() {
                b + 2
            } else {
                a.saturating_sub(2)
            };
            trials.swap(b, target);
        }
    }
}

/// Five pairs of one source outside the selection, nearest the levels 5, 4, 3, 2, 1 by both
/// pseudo-MOS.
fn training_pairs(
    pool: &[&SelectionRow],
    source: Option<&str>,
) -> Result<(String, Vec<TrainingPair>), String> {
    let mut by_source: BTreeMap<&str, Vec<&SelectionRow>> = BTreeMap::new();
    for r in pool {
        by_source.entry(r.model.as_str()).or_default().push(r);
    }
    let miss = |r: &SelectionRow, level: f64| {
        (r.pseudo_mos - level).abs() + (r.pseudo_mos_other - level).abs()
    };
    let pick = |rows: &[&SelectionRow]| -> Option<(f64, Vec<(u8, SelectionRow)>)> {
        let mut used: Vec<&str> = Vec::new();
        let mut total = 0.0;
        let mut pairs = Vec::new();
        for level in (1..=5u8).rev() {
            let best = rows
                .iter()
                .filter(|r| !used.contains(&r.stimulus.as_str()))
                .min_by(|a, b| {
                    miss(a, level as f64)
                        .total_cmp(&miss(b, level as f64))
                        .then(a.stimulus.cmp(&b.stimulus))
                })?;
            used.push(&best.stimulus);
            total += miss(best, level as f64);
            pairs.push((level, (*best).clone()));
        }
        Some((total, pairs))
    };
    let (name, pairs) = match source {
        Some(name) => {
            let rows = by_source.get(name).ok_or_else(|| {
                format!("no stimuli of training source {name:?} outside the selection")
            })?;
            (name.to_owned(), pick(rows).ok_or_else(|| format!("training source {name:?} has fewer than 5 stimuli outside the selection"))?.1)
        }
        None => by_source
            .iter()
            .filter_map(|(name, rows)| {
                pick(rows).map(|(miss, pairs)| (miss, name.to_string(), pairs))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
            .map(|(_, name, pairs)| (name, pairs))
            .ok_or("no source has 5 stimuli outside the selection for the training pairs")?,
    };
    let training = pairs
        .into_iter()
        .map(|(expected, r)| TrainingPair {
            stimulus_video: video_of(&r.model, &r.stimulus),
            reference_video: reference_video(&r.model),
            stimulus: r.stimulus,
            expected,
        })
        .collect();
    Ok((name, training))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::select::{select, tests::synthetic_plane, SelectOptions};

    #[test]
    fn playlists_meet_every_constraint_of_the_paper() {
        let plane = synthetic_plane();
        let chosen = select(
            &plane,
            SelectOptions {
                n: 90,
                seed: 2,
                neighbours: 24,
            },
        )
        .unwrap();
        let rows: Vec<SelectionRow> = plane
            .candidates
            .iter()
            .enumerate()
            .map(|(i, c)| SelectionRow {
                stimulus: c.stimulus.clone(),
                model: c.model.clone(),
                pseudo_mos: c.pseudo_mos,
                pseudo_mos_other: c.pseudo_mos_other,
                selected: chosen.contains(&i),
            })
            .collect();
        let options = PlaylistOptions {
            size: 30,
            seed: 4,
            video: PAPER_VIDEO,
            training_source: None,
        };
        let (file, report) = build(&rows, &options).unwrap();
        file.validate().unwrap();
        let selected: std::collections::HashSet<&str> = rows
            .iter()
            .filter(|r| r.selected)
            .map(|r| r.stimulus.as_str())
            .collect();
        let mut sorted: Vec<f64> = rows
            .iter()
            .filter(|r| r.selected)
            .map(|r| r.pseudo_mos)
            .collect();
        sorted.sort_by(f64::total_cmp);
        let all_pseudo = sorted.clone();
        // With 3 playlists the lowest 3 and the highest 3 stimuli are the end strata.
        let (lowest_stratum_top, highest_stratum_bottom) = (sorted[2], sorted[sorted.len() - 3]);
        assert_eq!(file.playlists.len(), 3);
        let mut seen = std::collections::HashSet::new();
        for playlist in &file.playlists {
            let rated: Vec<&Trial> = playlist
                .trials
                .iter()
                .filter(|t| matches!(t.kind, TrialKind::Stimulus | TrialKind::GuRepeat))
                .collect();
            let distinct: std::collections::HashSet<&str> =
                rated.iter().map(|t| t.stimulus.as_str()).collect();
            assert_eq!(
                (rated.len(), distinct.len()),
                (31, 30),
                "30 selected stimuli, one of them shown twice"
            );
            assert_eq!(playlist.trials.len(), 33, "30 stimuli and 3 golden units");
            for s in &distinct {
                assert!(selected.contains(s));
                assert!(seen.insert(s.to_string()), "{s} is in two playlists");
            }
            let mut per_source: BTreeMap<&str, usize> = BTreeMap::new();
            for s in &distinct {
                *per_source
                    .entry(
                        rows.iter()
                            .find(|r| r.stimulus == *s)
                            .unwrap()
                            .model
                            .as_str(),
                    )
                    .or_default() += 1;
            }
            assert!(
                per_source.values().all(|&c| c <= report.source_limit),
                "{per_source:?}"
            );
            assert_eq!(
                report.source_limit, 5,
                "6 sources fill 30 places with at most 5 each"
            );
            let once: BTreeMap<&str, f64> = rated
                .iter()
                .map(|t| (t.stimulus.as_str(), t.pseudo_mos))
                .collect();
            let pseudo: Vec<f64> = once.into_values().collect();
            assert!(
                pseudo.iter().any(|&p| p <= lowest_stratum_top)
                    && pseudo.iter().any(|&p| p >= highest_stratum_bottom),
                "spans the range"
            );
            assert!(ks_distance(&pseudo, &all_pseudo) <= report.largest_ks + 1e-12);
            let poor = playlist
                .trials
                .iter()
                .find(|t| t.kind == TrialKind::GuPoor)
                .unwrap();
            let high = playlist
                .trials
                .iter()
                .find(|t| t.kind == TrialKind::GuHigh)
                .unwrap();
            assert!(
                !selected.contains(poor.stimulus.as_str())
                    && !selected.contains(high.stimulus.as_str())
            );
            assert!(
                poor.pseudo_mos < 2.0 && high.pseudo_mos > 4.5,
                "poor {} high {}",
                poor.pseudo_mos,
                high.pseudo_mos
            );
            let repeats: Vec<usize> = (0..33)
                .filter(|&k| playlist.trials[k].kind == TrialKind::GuRepeat)
                .collect();
            assert_eq!(repeats.len(), 2);
            assert!(repeats[1] - repeats[0] > 1, "never back to back");
        }
        assert_eq!(seen.len(), 90, "every selected stimulus is in a playlist");
        println!("largest KS distance {:.4}", report.largest_ks);
        assert!(report.largest_ks < 0.1);
        let levels: Vec<u8> = file.training.iter().map(|t| t.expected).collect();
        assert_eq!(levels, [5, 4, 3, 2, 1]);
        assert!(file
            .training
            .iter()
            .all(|t| !selected.contains(t.stimulus.as_str())
                && t.stimulus.starts_with(&report.training_source)));
    }

    #[test]
    fn identical_samples_are_at_ks_distance_0_and_disjoint_ones_at_1() {
        assert_eq!(ks_distance(&[1.0, 2.0, 3.0], &[3.0, 1.0, 2.0]), 0.0);
        assert_eq!(ks_distance(&[1.0, 2.0], &[3.0, 4.0]), 1.0);
        assert!((ks_distance(&[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0]) - 0.5).abs() < 1e-12);
    }
}

//! Compressing to a quality target (`tmqa target`): the smallest output of an encoder whose
//! predicted MOS (or score) meets a target, or the best-scoring output under a byte budget.
//!
//! An encoder's settings are a grid: a few ordered axes (simplification ratio, position
//! bits, ...), each from its best-quality level (index 0) to its smallest. A point is one
//! level per axis. Encoding a point (which gives its bytes) is cheap next to scoring it (a
//! render and the patch features of the stimulus: 0.25 to 0.5 s on 2 cores); the search
//! therefore encodes freely and scores as few points as it can. It assumes that more
//! compression on any axis never raises the quality, which holds for the predicted MOS up
//! to small wiggles, and works in two phases (docs/target.md):
//!
//! 1. **Coordinate bisection.** From the best-quality point, each axis alone is bisected for
//!    its most compressed level that still meets the target: its limit (a combination can
//!    not go past it). Then the diagonal from the best-quality point to the limits is
//!    bisected, every axis moved by the same fraction of its limit. The smallest of those
//!    points is the start.
//! 2. **Local Pareto search.** The neighbours of the current point (one axis one level
//!    further, or one further and another one back) that are smaller than it are encoded
//!    and scored in order of size; the first that meets the target is the new point. A
//!    neighbour at least as compressed on every axis as a point known to fail is skipped
//!    unscored. It stops when no smaller neighbour meets the target.
//!
//! The budget question (`--max-bytes`) is the mirror image: bisection on bytes alone (no
//! scoring) from the most compressed point, then the local search for a better score among
//! the neighbours that fit the budget.
//!
//! The reference is rendered and its patch features computed once ([`Judge`]).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use tmqa_mesh::{LoadOptions, Mesh};
use tmqa_metric::model::MosMapping;
use tmqa_metric::{Metric, PatchRule, Timings};
use tmqa_pipeline::stimulus::{cameras, PreparedReference, ViewSet};
use tmqa_render::Renderer;

use crate::RdError;

/// One ordered axis of an encoder's settings: level 0 is the best quality, the last the
/// smallest output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axis {
    pub name: String,
    /// The levels as the encoder's option values (`"0.5"`, `"10"`; `""` leaves the option out).
    pub levels: Vec<String>,
}

impl Axis {
    pub fn new<L: Into<String>>(name: &str, levels: impl IntoIterator<Item = L>) -> Self {
        Self {
            name: name.to_owned(),
            levels: levels.into_iter().map(Into::into).collect(),
        }
    }
}

/// An encoder the search drives: it writes the stimulus of a point to a file.
pub trait Encoder: Sync {
    fn name(&self) -> &str;
    fn axes(&self) -> &[Axis];
    /// Writes the stimulus of `point` (one level index per axis) to `out`.
    fn encode(&self, point: &[usize], out: &Path) -> Result<(), RdError>;
    /// The settings of `point` as the encoder's own command line (or tmqa's options).
    fn flags(&self, point: &[usize]) -> String;
    /// The extension of the files it writes (`glb`).
    fn extension(&self) -> &str {
        "glb"
    }
}

/// Scores stimulus files against one reference, whose renders and patch features are made
/// once.
pub struct Judge<'a> {
    metric: &'a Metric,
    renderer: &'a Renderer,
    mapping: Option<MosMapping>,
    prepared: PreparedReference,
}

impl<'a> Judge<'a> {
    pub fn new(
        metric: &'a Metric,
        renderer: &'a Renderer,
        source: &Mesh,
        views: ViewSet,
        rule: PatchRule,
    ) -> Result<Self, RdError> {
        let mut timings = Timings::default();
        let cameras = cameras(renderer, source, views, &mut timings)?;
        let prepared =
            PreparedReference::new(metric, renderer, source, cameras, rule, &mut timings)?;
        Ok(Self {
            metric,
            renderer,
            mapping: metric.model.mos,
            prepared,
        })
    }

    /// The distance and predicted MOS (when the model maps to one) of the mesh in `file`.
    pub fn score(&self, file: &Path) -> Result<(f64, Option<f64>), RdError> {
        let mesh = tmqa_mesh::load_mesh(file, LoadOptions::default())?;
        let scored = self.prepared.score(
            self.metric,
            self.renderer,
            &mesh,
            false,
            &mut Timings::default(),
        )?;
        Ok((scored.score, self.mapping.map(|m| m.mos(scored.score))))
    }
}

/// What the search is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    /// The smallest output whose predicted MOS is at least `mos` + `margin`.
    Mos { mos: f64, margin: f64 },
    /// The smallest output whose distance is at most `score` - `margin`.
    Score { score: f64, margin: f64 },
    /// The best predicted MOS (or, without a MOS mapping, distance) within `bytes`.
    MaxBytes { bytes: u64 },
}

/// One encoded point, scored or not.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub point: Vec<usize>,
    /// The level of each axis, by name.
    pub settings: Vec<(String, String)>,
    pub flags: String,
    pub bytes: u64,
    pub score: Option<f64>,
    pub mos: Option<f64>,
}

/// What a search found.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The chosen point, or `None` when no point of the grid meets the goal.
    pub chosen: Option<Evaluation>,
    /// The best-quality point (index 0 on every axis), for scale.
    pub best_quality: Evaluation,
    /// Points encoded and points scored.
    pub encodes: usize,
    pub evaluations: usize,
    /// Every scored point in the order scored.
    pub scored: Vec<Evaluation>,
    pub seconds: f64,
}

/// The search's memory: every point encoded (its bytes) and scored, with their files kept
/// under `dir` so that the chosen one is copied, not encoded again.
struct Session<'e, 'j> {
    encoder: &'e dyn Encoder,
    judge: &'e Judge<'j>,
    dir: PathBuf,
    bytes: HashMap<Vec<usize>, u64>,
    scores: HashMap<Vec<usize>, (f64, Option<f64>)>,
    scored: Vec<Evaluation>,
}

impl<'e, 'j> Session<'e, 'j> {
    fn new(encoder: &'e dyn Encoder, judge: &'e Judge<'j>, dir: &Path) -> Self {
        Self {
            encoder,
            judge,
            dir: dir.to_path_buf(),
            bytes: HashMap::new(),
            scores: HashMap::new(),
            scored: Vec::new(),
        }
    }

    /// The outcome of a search that chose `chosen`, begun at `start` (the best-quality point
    /// is scored for it if it was not), and the chosen point's file.
    fn finish(
        mut self,
        chosen: Option<Vec<usize>>,
        start: Instant,
    ) -> Result<(Outcome, Option<PathBuf>), RdError> {
        let origin = vec![0; self.encoder.axes().len()];
        self.score(&origin)?;
        let outcome = Outcome {
            chosen: chosen.as_ref().map(|p| self.evaluation(p)),
            best_quality: self.evaluation(&origin),
            encodes: self.bytes.len(),
            evaluations: self.scores.len(),
            scored: self.scored.clone(),
            seconds: start.elapsed().as_secs_f64(),
        };
        Ok((outcome, chosen.map(|p| self.file(&p))))
    }

    fn file(&self, point: &[usize]) -> PathBuf {
        let name: Vec<String> = point.iter().map(usize::to_string).collect();
        self.dir
            .join(format!("p{}.{}", name.join("_"), self.encoder.extension()))
    }

    fn bytes(&mut self, point: &[usize]) -> Result<u64, RdError> {
        if let Some(&b) = self.bytes.get(point) {
            return Ok(b);
        }
        let file = self.file(point);
        self.encoder.encode(point, &file)?;
        let b = std::fs::metadata(&file)
            .map_err(|e| RdError::Write {
                path: file.display().to_string(),
                error: e,
            })?
            .len();
        self.bytes.insert(point.to_vec(), b);
        Ok(b)
    }

    fn score(&mut self, point: &[usize]) -> Result<(f64, Option<f64>), RdError> {
        if let Some(&s) = self.scores.get(point) {
            return Ok(s);
        }
        self.bytes(point)?;
        let s = self.judge.score(&self.file(point))?;
        self.scores.insert(point.to_vec(), s);
        let evaluation = self.evaluation(point);
        self.scored.push(evaluation);
        Ok(s)
    }

    fn evaluation(&self, point: &[usize]) -> Evaluation {
        let axes = self.encoder.axes();
        let scores = self.scores.get(point);
        Evaluation {
            point: point.to_vec(),
            settings: axes
                .iter()
                .zip(point)
                .map(|(a, &i)| (a.name.clone(), a.levels[i].clone()))
                .collect(),
            flags: self.encoder.flags(point),
            bytes: self.bytes[point],
            score: scores.map(|s| s.0),
            mos: scores.and_then(|s| s.1),
        }
    }
}

/// How good a scored point is, higher better: the predicted MOS, or minus the distance.
fn quality(goal: Goal, (score, mos): (f64, Option<f64>)) -> f64 {
    match (goal, mos) {
        (Goal::Score { .. }, _) | (Goal::MaxBytes { .. }, None) => -score,
        (_, Some(mos)) => mos,
        (Goal::Mos { .. }, None) => unreachable!("--mos needs a MOS mapping, checked before"),
    }
}

/// Whether a scored point meets a quality goal (margin included).
fn meets(goal: Goal, scored: (f64, Option<f64>)) -> bool {
    match goal {
        Goal::Mos { mos, margin } => quality(goal, scored) >= mos + margin,
        Goal::Score { score, margin } => scored.0 <= score - margin,
        Goal::MaxBytes { .. } => true,
    }
}

/// Searches `encoder`'s grid for `goal` (see the module's documentation); the encoded files
/// go into `dir`, which the caller owns. Returns the outcome and the chosen point's file.
pub fn search(
    encoder: &dyn Encoder,
    judge: &Judge,
    goal: Goal,
    dir: &Path,
) -> Result<(Outcome, Option<PathBuf>), RdError> {
    let start = Instant::now();
    let mut s = Session::new(encoder, judge, dir);
    let chosen = match goal {
        Goal::MaxBytes { bytes } => best_within(&mut s, goal, bytes)?,
        _ => smallest_meeting(&mut s, goal)?,
    };
    s.finish(chosen, start)
}

/// Scores every point of the grid (what the search is checked against); the outcome's
/// `scored` holds them all, `chosen` the smallest meeting `goal`.
pub fn exhaustive(
    encoder: &dyn Encoder,
    judge: &Judge,
    goal: Goal,
    dir: &Path,
    progress: &dyn Fn(usize, usize),
) -> Result<(Outcome, Option<PathBuf>), RdError> {
    let start = Instant::now();
    let mut s = Session::new(encoder, judge, dir);
    let sizes: Vec<usize> = encoder.axes().iter().map(|a| a.levels.len()).collect();
    let total: usize = sizes.iter().product();
    let mut best: Option<(Vec<usize>, u64, f64)> = None;
    for k in 0..total {
        let mut rest = k;
        let point: Vec<usize> = sizes
            .iter()
            .rev()
            .map(|&n| {
                let i = rest % n;
                rest /= n;
                i
            })
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        let scored = s.score(&point)?;
        let bytes = s.bytes[&point];
        let q = quality(goal, scored);
        let better = match (goal, &best) {
            (Goal::MaxBytes { bytes: budget }, _) if bytes > budget => false,
            (_, None) => meets(goal, scored),
            (Goal::MaxBytes { .. }, Some((_, _, best_q))) => q > *best_q,
            (_, Some((_, best_bytes, _))) => meets(goal, scored) && bytes < *best_bytes,
        };
        if better {
            best = Some((point.clone(), bytes, q));
        }
        // Files of points no longer in the running are removed as the sweep goes.
        if best.as_ref().is_none_or(|(p, _, _)| *p != point) {
            let _ = std::fs::remove_file(s.file(&point));
        }
        progress(k + 1, total);
    }
    s.finish(best.map(|(p, _, _)| p), start)
}

/// `point` with axis `a` at level `i`.
fn with(point: &[usize], a: usize, i: usize) -> Vec<usize> {
    let mut p = point.to_vec();
    p[a] = i;
    p
}

/// The largest `i` in `lo..=hi` for which `ok(i)` holds, given that `ok(lo)` holds and that
/// `ok` holds up to some level and fails past it.
fn bisect(
    mut lo: usize,
    mut hi: usize,
    ok: &mut dyn FnMut(usize) -> Result<bool, RdError>,
) -> Result<usize, RdError> {
    if lo >= hi || ok(hi)? {
        return Ok(hi.max(lo));
    }
    // ok(lo) holds and ok(hi) fails.
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if ok(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// The diagonal from `from` toward `to` at step `k` of `steps`: each axis moved by the same
/// fraction of its way, rounded.
fn diagonal(from: &[usize], to: &[usize], k: usize, steps: usize) -> Vec<usize> {
    from.iter()
        .zip(to)
        .map(|(&f, &t)| {
            let (f, t) = (f as f64, t as f64);
            (f + (t - f) * k as f64 / steps as f64).round() as usize
        })
        .collect()
}

/// The neighbours of `point` within `lower..=upper` per axis: one axis one level toward
/// `toward` (+1 more compression, -1 less), or that and another axis one level the other way.
fn neighbours(point: &[usize], lower: &[usize], upper: &[usize], toward: isize) -> Vec<Vec<usize>> {
    let step = |p: &[usize], a: usize, d: isize| -> Option<Vec<usize>> {
        let i = p[a] as isize + d;
        (i >= lower[a] as isize && i <= upper[a] as isize).then(|| with(p, a, i as usize))
    };
    let mut out = Vec::new();
    for a in 0..point.len() {
        let Some(one) = step(point, a, toward) else {
            continue;
        };
        out.push(one.clone());
        for b in (0..point.len()).filter(|&b| b != a) {
            out.extend(step(&one, b, -toward));
        }
    }
    out
}

/// The smallest point meeting a quality goal (phases of the module's documentation), `None`
/// when even the best-quality point does not.
fn smallest_meeting(s: &mut Session, goal: Goal) -> Result<Option<Vec<usize>>, RdError> {
    let axes = s.encoder.axes();
    let origin = vec![0; axes.len()];
    if !meets(goal, s.score(&origin)?) {
        return Ok(None);
    }
    let ok =
        |s: &mut Session, p: &[usize]| -> Result<bool, RdError> { Ok(meets(goal, s.score(p)?)) };
    // Phase 1: each axis's limit alone, then the diagonal to the limits.
    let mut limits = Vec::with_capacity(axes.len());
    for (a, axis) in axes.iter().enumerate() {
        let top = axis.levels.len() - 1;
        limits.push(bisect(0, top, &mut |i| ok(s, &with(&origin, a, i)))?);
    }
    let steps = limits.iter().copied().max().unwrap_or(0);
    let k = bisect(0, steps, &mut |k| {
        ok(s, &diagonal(&origin, &limits, k, steps))
    })?;
    let mut candidates: Vec<Vec<usize>> = (0..axes.len())
        .map(|a| with(&origin, a, limits[a]))
        .collect();
    candidates.push(diagonal(&origin, &limits, k, steps));
    let mut best = origin.clone();
    for c in candidates {
        if ok(s, &c)? && s.bytes(&c)? < s.bytes(&best)? {
            best = c;
        }
    }
    // Phase 2: the local search.
    let mut failed: Vec<Vec<usize>> = s
        .scores
        .iter()
        .filter(|(_, &v)| !meets(goal, v))
        .map(|(p, _)| p.clone())
        .collect();
    'moves: loop {
        let best_bytes = s.bytes(&best)?;
        let mut smaller = Vec::new();
        for n in neighbours(&best, &origin, &limits, 1) {
            let known_to_fail = failed.iter().any(|f| n.iter().zip(f).all(|(a, b)| a >= b));
            if !known_to_fail {
                let b = s.bytes(&n)?;
                if b < best_bytes {
                    smaller.push((b, n));
                }
            }
        }
        smaller.sort();
        for (_, n) in smaller {
            if ok(s, &n)? {
                best = n;
                continue 'moves;
            }
            failed.push(n);
        }
        return Ok(Some(best));
    }
}

/// The best-quality point within `budget` bytes, `None` when even the most compressed point
/// is larger.
fn best_within(s: &mut Session, goal: Goal, budget: u64) -> Result<Option<Vec<usize>>, RdError> {
    let axes = s.encoder.axes();
    let smallest: Vec<usize> = axes.iter().map(|a| a.levels.len() - 1).collect();
    let zero = vec![0; axes.len()];
    if s.bytes(&smallest)? > budget {
        return Ok(None);
    }
    // Phase 1 on bytes alone: how far back toward the best quality each axis may go, then
    // the diagonal; bisection runs on "steps back from the smallest".
    let fits =
        |s: &mut Session, p: &[usize]| -> Result<bool, RdError> { Ok(s.bytes(p)? <= budget) };
    let mut lower = Vec::with_capacity(axes.len());
    for a in 0..axes.len() {
        let top = smallest[a];
        let back = bisect(0, top, &mut |k| fits(s, &with(&smallest, a, top - k)))?;
        lower.push(top - back);
    }
    let steps = smallest
        .iter()
        .zip(&lower)
        .map(|(t, l)| t - l)
        .max()
        .unwrap_or(0);
    let k = bisect(0, steps, &mut |k| {
        fits(s, &diagonal(&smallest, &lower, k, steps))
    })?;
    let mut candidates: Vec<Vec<usize>> = (0..axes.len())
        .map(|a| with(&smallest, a, lower[a]))
        .collect();
    candidates.push(diagonal(&smallest, &lower, k, steps));
    let mut best = smallest.clone();
    let mut best_q = quality(goal, s.score(&best)?);
    for c in candidates {
        let q = quality(goal, s.score(&c)?);
        if q > best_q {
            (best, best_q) = (c, q);
        }
    }
    // Phase 2: neighbours toward quality that fit, the larger (likelier better) first.
    'moves: loop {
        let mut fitting = Vec::new();
        for n in neighbours(&best, &zero, &smallest, -1) {
            if !s.scores.contains_key(&n) && fits(s, &n)? {
                fitting.push((std::cmp::Reverse(s.bytes(&n)?), n));
            }
        }
        fitting.sort();
        for (_, n) in fitting {
            let q = quality(goal, s.score(&n)?);
            if q > best_q {
                (best, best_q) = (n, q);
                continue 'moves;
            }
        }
        return Ok(Some(best));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_finds_the_last_passing_level() {
        for last in 0..10 {
            let mut calls = 0;
            let found = bisect(0, 9, &mut |i| {
                calls += 1;
                Ok(i <= last)
            })
            .unwrap();
            assert_eq!(found, last);
            assert!(calls <= 5, "{calls} calls for 10 levels");
        }
    }

    #[test]
    fn the_diagonal_runs_from_one_corner_to_the_other() {
        assert_eq!(diagonal(&[0, 0], &[4, 2], 0, 4), [0, 0]);
        assert_eq!(diagonal(&[0, 0], &[4, 2], 2, 4), [2, 1]);
        assert_eq!(diagonal(&[0, 0], &[4, 2], 4, 4), [4, 2]);
        assert_eq!(diagonal(&[5, 3], &[1, 3], 2, 4), [3, 3]);
    }

    #[test]
    fn neighbours_stay_within_bounds() {
        let n = neighbours(&[0, 2], &[0, 0], &[3, 2], 1);
        // Axis 0 one further (and axis 1 one back); axis 1 is at its limit.
        assert_eq!(n, vec![vec![1, 2], vec![1, 1]]);
        let n = neighbours(&[1, 1], &[0, 0], &[3, 2], -1);
        assert_eq!(n, vec![vec![0, 1], vec![0, 2], vec![1, 0], vec![2, 0]]);
    }
}

//! Scoring a whole dataset from its manifest (the CSV `tmqa dataset` writes): the paper's
//! pseudo-MOS annotation of every stimulus (section 4.1).
//!
//! Each reference (`<root>/<model>/source/<model>.obj`, root being the manifest's folder) is
//! rendered and its patch features computed once; its stimuli are then scored in parallel.
//! Results go to `<manifest stem>_scores.csv` beside the manifest, rewritten atomically as
//! they come in, so a killed run loses nothing and a rerun scores only what is missing.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;
use tmqa_mesh::{atomic_write_bytes, load_mesh, LoadOptions, Mesh};
use tmqa_render::Renderer;

use crate::error::{MetricError, Result};
use crate::measures::MEASURE_NAMES;
use crate::score::{Metric, PatchRule, Timings};
use crate::stimulus::{cameras, PreparedReference, ViewSet};

/// A kept render, written atomically with fast PNG compression (thousands are written).
fn save_png(path: &Path, image: impl Into<image::DynamicImage>) -> Result<()> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let image: image::DynamicImage = image.into();
    let mut bytes = Vec::new();
    image
        .write_with_encoder(PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive))
        .map_err(|e| MetricError::Io { path: path.to_owned(), source: std::io::Error::other(e.to_string()) })?;
    atomic_write_bytes(path, &bytes).map_err(|e| MetricError::Io { path: path.to_owned(), source: std::io::Error::other(e.to_string()) })
}

/// One stimulus of the manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub stimulus: String,
    pub model: String,
    /// The stimulus mesh, resolved against the manifest's folder.
    pub path: PathBuf,
}

/// How to score.
#[derive(Debug, Clone)]
pub struct Options {
    pub views: ViewSet,
    pub rule: PatchRule,
    /// Also the baselines and whole-render measures of every view.
    pub with_measures: bool,
    /// Off only to measure what caching saves: every stimulus re-renders its reference and
    /// recomputes its features.
    pub cache_references: bool,
    /// Keep the renders here: `<model>_ref_v<k>.png` and `<model>_ref_v<k>_mask.png` per
    /// reference view, `<stimulus>_v<k>.png` per stimulus view (the transfer training set
    /// cuts its patches from them).
    pub save_renders: Option<PathBuf>,
}

/// What a run did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Summary {
    pub results: PathBuf,
    pub scored: usize,
    pub already_done: usize,
    pub timings: Timings,
}

/// Columns of the results file: the distance, each view's distance and patch score, the
/// predicted MOS (when the model maps to one), the baselines, each measure per view
/// (`;`-separated), and the metric that made the row.
fn result_header() -> String {
    let measures: Vec<&str> = MEASURE_NAMES.to_vec();
    format!("stimulus,model,score,view_scores,patches,mos,psnr,ssim,ms_ssim,{},metric", measures.join(","))
}

/// Where the results of `manifest` are written.
pub fn results_path(manifest: &Path) -> PathBuf {
    let stem = manifest.file_stem().and_then(|s| s.to_str()).unwrap_or("manifest");
    manifest.with_file_name(format!("{stem}_scores.csv"))
}

fn bad(path: &Path, message: impl std::fmt::Display) -> MetricError {
    MetricError::Input(format!("{}: {message}", path.display()))
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| MetricError::Io { path: path.to_owned(), source })
}

/// Reads the manifest's `stimulus`, `model` and `path` columns (the others are the
/// distortion parameters and sizes, not needed to score).
pub fn read_manifest(manifest: &Path) -> Result<Vec<Entry>> {
    let text = read(manifest)?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().ok_or_else(|| bad(manifest, "empty manifest"))?.split(',').map(str::trim).collect();
    let column = |name: &str| header.iter().position(|h| *h == name).ok_or_else(|| bad(manifest, format!("no `{name}` column in the header")));
    let (stimulus, model, path) = (column("stimulus")?, column("model")?, column("path")?);
    let root = manifest.parent().unwrap_or(Path::new("."));
    lines
        .enumerate()
        .map(|(i, line)| {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != header.len() {
                return Err(bad(manifest, format!("line {} has {} fields, the header {}", i + 2, fields.len(), header.len())));
            }
            Ok(Entry { stimulus: fields[stimulus].to_owned(), model: fields[model].to_owned(), path: root.join(fields[path]) })
        })
        .collect()
}

/// The reference of `model` in the authors' layout.
pub fn reference_path(manifest: &Path, model: &str) -> PathBuf {
    manifest.parent().unwrap_or(Path::new(".")).join(model).join("source").join(format!("{model}.obj"))
}

/// Result lines already written by an earlier run, by stimulus; they must come from the same
/// metric, or mixing them would make the annotation inconsistent.
fn done_rows(results: &Path, metric_id: &str) -> Result<HashMap<String, String>> {
    if !results.is_file() {
        return Ok(HashMap::new());
    }
    let text = read(results)?;
    let mut rows = HashMap::new();
    for line in text.lines().skip(1).filter(|l| !l.is_empty()) {
        let stimulus = line.split(',').next().unwrap_or_default();
        if !line.ends_with(&format!(",{metric_id}")) {
            return Err(bad(results, format!("holds scores of another metric than {metric_id}; move it away to rescore")));
        }
        rows.insert(stimulus.to_owned(), line.to_owned());
    }
    Ok(rows)
}

/// Empty when not computed; PSNR of identical renders is `inf`.
fn format_optional(value: Option<f64>) -> String {
    value.map(|v| if v.is_infinite() { "inf".to_owned() } else { format!("{v:.6}") }).unwrap_or_default()
}

/// Scores every stimulus of `manifest` not already in its results file. `progress` is
/// called with (done, total) after each stimulus.
pub fn score_manifest(
    metric: &Metric,
    renderer: &Renderer,
    manifest: &Path,
    options: Options,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Summary> {
    let entries = read_manifest(manifest)?;
    let results = results_path(manifest);
    let metric_id = format!("{} {}", metric.model.name, metric.model.version);
    let rows = Mutex::new(done_rows(&results, &metric_id)?);
    let already_done = rows.lock().unwrap().len();
    let total = entries.len();
    let timings = Mutex::new(Timings::default());

    let write = |rows: &HashMap<String, String>| -> Result<()> {
        let mut text = format!("{}\n", result_header());
        for entry in entries.iter().filter_map(|e| rows.get(&e.stimulus)) {
            text.push_str(entry);
            text.push('\n');
        }
        atomic_write_bytes(&results, text.as_bytes())
            .map_err(|e| MetricError::Io { path: results.clone(), source: std::io::Error::other(e.to_string()) })
    };

    let models: std::collections::BTreeSet<&str> = entries.iter().map(|e| e.model.as_str()).collect();
    let mut scored = 0;
    for model in models {
        let todo: Vec<&Entry> = {
            let done = rows.lock().unwrap();
            entries.iter().filter(|e| e.model == model && !done.contains_key(&e.stimulus)).collect()
        };
        if todo.is_empty() {
            continue;
        }
        let reference = load_mesh(&reference_path(manifest, model), LoadOptions::default())?;
        let prepare = |timings: &mut Timings| -> Result<PreparedReference> {
            let cameras = cameras(renderer, &reference, options.views, timings)?;
            PreparedReference::new(metric, renderer, &reference, cameras, options.rule, timings)
        };
        let cached = if options.cache_references { Some(prepare(&mut timings.lock().unwrap())?) } else { None };
        if let (Some(dir), Some(prepared)) = (&options.save_renders, &cached) {
            for (k, (render, view)) in prepared.renders.iter().zip(&prepared.views).enumerate() {
                save_png(&dir.join(format!("{model}_ref_v{k}.png")), render.clone())?;
                save_png(&dir.join(format!("{model}_ref_v{k}_mask.png")), view.mask.to_gray())?;
            }
        }
        todo.par_iter().try_for_each(|entry| -> Result<()> {
            let mut local = Timings::default();
            let stimulus: Mesh = load_mesh(&entry.path, LoadOptions::default())?;
            let uncached;
            let prepared = match &cached {
                Some(prepared) => prepared,
                None => {
                    uncached = prepare(&mut local)?;
                    &uncached
                }
            };
            let score = prepared.score(metric, renderer, &stimulus, options.with_measures, &mut local)?;
            if let Some(dir) = &options.save_renders {
                for (k, render) in score.renders.iter().enumerate() {
                    save_png(&dir.join(format!("{}_v{k}.png", entry.stimulus)), render.clone())?;
                }
            }
            let view_scores: Vec<String> = score.distances.iter().map(|d| format!("{d:.6}")).collect();
            let patches: usize = score.views.iter().map(|v| v.patches.len()).sum();
            let mean = |pick: fn(&crate::baselines::Baselines) -> Option<f64>| {
                score.baselines.as_ref().map(|b| b.iter().filter_map(pick).sum::<f64>() / b.len() as f64)
            };
            let measures: Vec<String> = (0..MEASURE_NAMES.len())
                .map(|i| match &score.measures {
                    Some(views) => views.iter().map(|m| format!("{:.6}", m.values()[i])).collect::<Vec<_>>().join(";"),
                    None => String::new(),
                })
                .collect();
            let line = format!(
                "{},{},{:.6},{},{},{},{},{},{},{},{}",
                entry.stimulus,
                entry.model,
                score.score,
                view_scores.join(";"),
                patches,
                format_optional(metric.model.mos.map(|m| m.mos(score.score))),
                format_optional(mean(|b| Some(b.psnr))),
                format_optional(mean(|b| Some(b.ssim))),
                format_optional(mean(|b| b.ms_ssim)),
                measures.join(","),
                metric_id
            );
            timings.lock().unwrap().add(&local);
            let mut rows = rows.lock().unwrap();
            rows.insert(entry.stimulus.clone(), line);
            progress(rows.len(), total);
            write(&rows)
        })?;
        scored += todo.len();
    }
    write(&rows.lock().unwrap())?;
    Ok(Summary { results, scored, already_done, timings: timings.into_inner().unwrap() })
}

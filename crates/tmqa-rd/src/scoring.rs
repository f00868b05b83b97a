//! Every stimulus scored against the source with `tmqa-metric`'s pipeline: the source is
//! rendered and its patch features computed once, then each stimulus pays only for its own
//! render and features (stimuli are scored in parallel).

use std::collections::BTreeSet;
use std::path::PathBuf;

use rayon::prelude::*;
use tmqa_mesh::{LoadOptions, Mesh};
use tmqa_metric::{Metric, PatchRule, Timings};
use tmqa_pipeline::panel::{self, PanelMetric};
use tmqa_pipeline::stimulus::{cameras, PreparedReference, ViewSet};
use tmqa_render::Renderer;

use crate::front::Point;
use crate::stimuli::Stimulus;
use crate::RdError;

/// The stimuli's points, and every file their meshes were read from (the files themselves,
/// their buffers, material libraries and textures): what the outputs must not overwrite.
pub struct Scored {
    pub points: Vec<Point>,
    pub files_read: Vec<PathBuf>,
}

/// What scores the stimuli.
pub struct Scorer<'a> {
    pub metric: &'a Metric,
    pub renderer: &'a Renderer,
    pub views: ViewSet,
    pub rule: PatchRule,
    /// Panel metrics computed beside the predicted MOS (`tmqa rd --metrics=LIST`).
    pub panel: Vec<PanelMetric>,
}

impl Scorer<'_> {
    /// Scores `stimuli` against `source`, in the order given; `progress()` is called after
    /// each. The metric must predict a MOS: the quality axis is the predicted MOS.
    pub fn score(
        &self,
        source: &Mesh,
        stimuli: &[Stimulus],
        progress: &(dyn Fn() + Sync),
    ) -> Result<Scored, RdError> {
        let model = &self.metric.model;
        let mapping = model.mos.ok_or_else(|| {
            RdError::Usage(format!(
                "model {} {} predicts no MOS; rate-quality curves need one (tmqa-fused, graphics-lpips)",
                model.name, model.version
            ))
        })?;
        let mut timings = Timings::default();
        let cameras = cameras(self.renderer, source, self.views, &mut timings)?;
        let prepared = PreparedReference::new(
            self.metric,
            self.renderer,
            source,
            cameras,
            self.rule,
            &mut timings,
        )?;
        stimuli
            .par_iter()
            .map(|stimulus| {
                let mesh = tmqa_mesh::load_mesh(&stimulus.file, LoadOptions::default())?;
                let bytes = match stimulus.bytes {
                    Some(bytes) => bytes,
                    None => files_size(&mesh.source_files),
                };
                let scored = prepared.score(
                    self.metric,
                    self.renderer,
                    &mesh,
                    false,
                    &mut Timings::default(),
                )?;
                let metrics = if self.panel.is_empty() {
                    Vec::new()
                } else {
                    let panel = panel::score_stimulus(
                        &self.panel,
                        (source, &prepared.renders),
                        (&mesh, &scored.renders),
                        &prepared.cameras,
                        false,
                    )?;
                    self.panel
                        .iter()
                        .map(|&m| (m.column().to_owned(), panel.value(m).unwrap_or(f64::NAN)))
                        .collect()
                };
                progress();
                let point = Point {
                    series: stimulus.series.clone(),
                    file: stimulus.file.display().to_string(),
                    bytes,
                    score: scored.score,
                    mos: mapping.mos(scored.score),
                    metrics,
                };
                Ok((point, mesh.source_files))
            })
            .collect::<Result<Vec<_>, RdError>>()
            .map(|scored| {
                let (points, files): (Vec<Point>, Vec<Vec<PathBuf>>) = scored.into_iter().unzip();
                Scored {
                    points,
                    files_read: files.concat(),
                }
            })
    }
}

/// The total size of the distinct files of `files`. A mesh names its embedded images
/// `<file>#image<i>`, which are no files: their bytes are in the file already. Every real
/// file was just read, so what cannot be found is such a name.
fn files_size(files: &[PathBuf]) -> u64 {
    let distinct: BTreeSet<&PathBuf> = files.iter().collect();
    distinct
        .into_iter()
        .filter_map(|path| std::fs::metadata(path).ok())
        .filter(|m| m.is_file())
        .map(|m| m.len())
        .sum()
}

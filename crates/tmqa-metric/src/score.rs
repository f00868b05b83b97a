//! Scoring renders: reference features computed once per view, distances per patch pair,
//! each clipped at `PATCH_CLIP`, mean over the view's patches, then mean over views (the
//! authors' test procedure, paper section 5.2).

use std::path::Path;
use std::time::Instant;

use image::RgbImage;

use crate::backend::{self, Backend, BackendChoice};
use crate::contract::PATCH_CLIP;
use crate::error::{MetricError, Result};
use crate::features::Features;
use crate::model::{ModelInfo, OnnxModel};
use crate::patches::{self, ObjectMask, Patch};

/// Seconds spent per stage, summed over calls.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct Timings {
    pub render_s: f64,
    pub patches_s: f64,
    pub inference_s: f64,
}

impl Timings {
    pub fn add(&mut self, other: &Timings) {
        self.render_s += other.render_s;
        self.patches_s += other.patches_s;
        self.inference_s += other.inference_s;
    }
}

/// A loaded model bound to a backend.
pub struct Metric {
    pub model: ModelInfo,
    backend: Box<dyn Backend>,
    /// Why `Auto` fell back to tract, for the user to see.
    pub backend_note: Option<String>,
}

impl Metric {
    /// `model` is a model directory (or a file in one); `None` is the embedded default.
    pub fn load(model: Option<&Path>, choice: BackendChoice) -> Result<Self> {
        let model = match model {
            Some(path) => OnnxModel::from_path(path)?,
            None => OnnxModel::embedded()?,
        };
        let (backend, backend_note) = backend::create(&model, choice)?;
        Ok(Self { model: model.info, backend, backend_note })
    }

    pub fn backend_name(&self) -> String {
        self.backend.name()
    }

    /// Features of `image` at `patches`.
    pub fn features(&self, image: &RgbImage, patches: &[Patch], timings: &mut Timings) -> Result<Features> {
        let start = Instant::now();
        let tensor = patches::to_tensor(image, patches);
        let cut = Instant::now();
        let features = self.backend.features(&tensor, patches.len())?;
        timings.patches_s += (cut - start).as_secs_f64();
        timings.inference_s += cut.elapsed().as_secs_f64();
        Ok(features)
    }

    /// Raw distance of each patch pair (not clipped).
    pub fn distances(&self, reference: &Features, distorted: &Features, timings: &mut Timings) -> Result<Vec<f32>> {
        assert_eq!(reference.count, distorted.count, "patch pairs come from one position list");
        let start = Instant::now();
        let distances = self.backend.distances(reference, distorted)?;
        timings.inference_s += start.elapsed().as_secs_f64();
        Ok(distances)
    }
}

/// One view of a reference, ready to score any number of stimuli against: the kept patch
/// positions (from the reference's mask) and their features.
pub struct ReferenceView {
    pub patches: Vec<Patch>,
    features: Features,
}

impl ReferenceView {
    pub fn new(metric: &Metric, image: &RgbImage, mask: &ObjectMask, min_coverage: f64, timings: &mut Timings) -> Result<Self> {
        if (image.width(), image.height()) != (mask.width(), mask.height()) {
            return Err(MetricError::Input(format!(
                "the mask is {}x{} but the image is {}x{}",
                mask.width(),
                mask.height(),
                image.width(),
                image.height()
            )));
        }
        let start = Instant::now();
        let patches = patches::select(mask, min_coverage);
        timings.patches_s += start.elapsed().as_secs_f64();
        if patches.is_empty() {
            return Err(MetricError::Input(format!(
                "no 64x64 patch of the {}x{} reference is at least {:.0}% object: nothing to score",
                image.width(),
                image.height(),
                min_coverage * 100.0
            )));
        }
        let features = metric.features(image, &patches, timings)?;
        Ok(Self { patches, features })
    }

    /// Scores the stimulus render `distorted` (same camera, same size) against this view.
    pub fn score(&self, metric: &Metric, distorted: &RgbImage, timings: &mut Timings) -> Result<ViewScore> {
        let features = metric.features(distorted, &self.patches, timings)?;
        let raw = metric.distances(&self.features, &features, timings)?;
        let patch_scores: Vec<f32> = raw.iter().map(|&d| d.min(PATCH_CLIP)).collect();
        let score = patch_scores.iter().map(|&s| s as f64).sum::<f64>() / patch_scores.len() as f64;
        Ok(ViewScore { score, patches: self.patches.clone(), patch_scores })
    }
}

/// Scores of one view: per patch (clipped) and their mean.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ViewScore {
    pub score: f64,
    pub patches: Vec<Patch>,
    pub patch_scores: Vec<f32>,
}

/// The stimulus score: the mean of its views' scores.
pub fn mean_over_views(views: &[ViewScore]) -> f64 {
    views.iter().map(|v| v.score).sum::<f64>() / views.len() as f64
}

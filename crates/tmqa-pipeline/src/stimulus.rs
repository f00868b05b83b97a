//! Scoring meshes: render reference and stimulus with the reference's cameras, then score the
//! renders. A [`PreparedReference`] holds a reference's renders and patch features so that
//! every stimulus of it pays only for its own render and features.

use std::time::Instant;

use image::{GrayImage, RgbImage};
use tmqa_conditions::contract::{MASK_THRESHOLD, RENDER_HEIGHT, RENDER_WIDTH};
use tmqa_conditions::viewing::AUTO_VIEW_PITCHES_DEGREES;
use tmqa_mesh::Mesh;
use tmqa_metric::baselines::{self, Baselines, ReferenceTerms};
use tmqa_metric::measures::Measures;
use tmqa_metric::patches::ObjectMask;
use tmqa_metric::score::{mean_over_views, Metric, PatchRule, ReferenceView, Timings, ViewScore};
use tmqa_render::{Camera, GpuMesh, RenderError, Renderer, View};

use crate::error::Result;

/// Which views of a reference are scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewSet {
    /// The main view (yaw 0, pitch 0), as the paper.
    Main,
    /// `n` cameras regularly placed around the vertical axis, starting at the main view (4 in
    /// the paper's view-independent variant, section 5.4).
    Around(u32),
    /// The one of `candidates` views that shows the most of the reference (see [`auto_view`]).
    Auto { candidates: u32 },
}

/// The candidates are compared on renders this many times smaller than the snapshot.
const AUTO_DOWNSCALE: u32 = 4;

/// The cameras of `views` for `reference`.
pub fn cameras(
    renderer: &Renderer,
    reference: &Mesh,
    views: ViewSet,
    timings: &mut Timings,
) -> Result<Vec<Camera>> {
    Ok(match views {
        ViewSet::Main => vec![Camera::from_reference(reference, View::MAIN)],
        ViewSet::Around(n) => View::MAIN
            .around(n.max(1))
            .into_iter()
            .map(|view| Camera::from_reference(reference, view))
            .collect(),
        ViewSet::Auto { candidates } => vec![Camera::from_reference(
            reference,
            auto_view(renderer, reference, candidates, timings)?,
        )],
    })
}

/// The view people would be shown (paper section 3.2 chose the main views by hand for the
/// most colour, geometry and semantic information): of `candidates` yaws around the vertical
/// axis at each of [`AUTO_VIEW_PITCHES_DEGREES`], the one where the reference covers the most pixels.
/// Deterministic: ties go to the earlier candidate, the main view first.
pub fn auto_view(
    renderer: &Renderer,
    reference: &Mesh,
    candidates: u32,
    timings: &mut Timings,
) -> Result<View> {
    let views: Vec<View> = AUTO_VIEW_PITCHES_DEGREES
        .iter()
        .flat_map(|&pitch| {
            View {
                pitch_degrees: pitch,
                ..View::MAIN
            }
            .around(candidates.max(1))
        })
        .collect();
    let cameras: Vec<Camera> = views
        .iter()
        .map(|&view| Camera::from_reference(reference, view))
        .collect();
    let (width, height) = (
        RENDER_WIDTH / AUTO_DOWNSCALE,
        RENDER_HEIGHT / AUTO_DOWNSCALE,
    );
    let areas = render_views(renderer, reference, &cameras, timings, |gpu, camera| {
        renderer
            .render_with_mask(gpu, camera, width, height)
            .map(|(_, mask)| mask.pixels().filter(|p| p.0[0] >= MASK_THRESHOLD).count())
    })?;
    let best = areas.iter().enumerate().fold(
        0,
        |best, (i, &area)| if area > areas[best] { i } else { best },
    );
    Ok(views[best])
}

/// One render per camera of `mesh`, uploaded once, by `draw`; the time goes to `render_s`.
fn render_views<T>(
    renderer: &Renderer,
    mesh: &Mesh,
    cameras: &[Camera],
    timings: &mut Timings,
    draw: impl Fn(&GpuMesh, &Camera) -> std::result::Result<T, RenderError>,
) -> Result<Vec<T>> {
    let gpu = upload(renderer, mesh, timings)?;
    draw_views(&gpu, cameras, timings, draw)
}

/// `mesh` uploaded to `renderer`; the time goes to `render_s`.
fn upload(renderer: &Renderer, mesh: &Mesh, timings: &mut Timings) -> Result<GpuMesh> {
    let start = Instant::now();
    let gpu = renderer.upload(mesh)?;
    timings.render_s += start.elapsed().as_secs_f64();
    Ok(gpu)
}

/// One drawing per camera of an uploaded mesh, by `draw`; the time goes to `render_s`.
fn draw_views<T>(
    gpu: &GpuMesh,
    cameras: &[Camera],
    timings: &mut Timings,
    draw: impl Fn(&GpuMesh, &Camera) -> std::result::Result<T, RenderError>,
) -> Result<Vec<T>> {
    let start = Instant::now();
    let images = cameras
        .iter()
        .map(|camera| draw(gpu, camera))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    timings.render_s += start.elapsed().as_secs_f64();
    Ok(images)
}

/// The full snapshot of each camera, with its object mask taken from the render's coverage
/// (one pass per view, not two).
fn snapshots(
    renderer: &Renderer,
    gpu: &GpuMesh,
    cameras: &[Camera],
    timings: &mut Timings,
) -> Result<Vec<(RgbImage, GrayImage)>> {
    draw_views(gpu, cameras, timings, |gpu, camera| {
        renderer.render_with_mask(gpu, camera, RENDER_WIDTH, RENDER_HEIGHT)
    })
}

/// Meshes of this many triangles or more (the two together) are worth [`score_pair`]'s
/// overlap: at 1.8M triangles (two 900k-face meshes) it took 5-17 % off the pair, at 3.2M
/// 5-9 %, while at 200k (two 100k-face scans) the reference's features, computed on every core
/// beside the other render, took longer by as much as the overlap saved (bench/speed/results.md,
/// "Stop 34").
pub const OVERLAP_FROM_TRIANGLES: usize = 1_000_000;

/// One pair's score, as [`PreparedReference::new`] then [`PreparedReference::score`] give it;
/// with `overlap`, the two meshes' work overlaps where one of them leaves a core idle:
/// `distorted` uploads (normals, vertices and mip chains: one thread) while `reference` is
/// drawn, and is drawn while the reference's patch features are computed. Same renders, same
/// features, same score either way; `timings` sums both threads' times.
#[allow(clippy::too_many_arguments)]
pub fn score_pair(
    metric: &Metric,
    renderer: &Renderer,
    reference: &Mesh,
    distorted: &Mesh,
    cameras: Vec<Camera>,
    rule: PatchRule,
    with_measures: bool,
    overlap: bool,
    timings: &mut Timings,
) -> Result<(PreparedReference, StimulusScore)> {
    if !overlap {
        let prepared = PreparedReference::new(metric, renderer, reference, cameras, rule, timings)?;
        let score = prepared.score(metric, renderer, distorted, with_measures, timings)?;
        return Ok((prepared, score));
    }
    let mut beside = Timings::default();
    let (prepared, distorted_snapshots) = std::thread::scope(|s| {
        let distorted_gpu = s.spawn(|| {
            let mut t = Timings::default();
            upload(renderer, distorted, &mut t).map(|gpu| (gpu, t))
        });
        let reference_gpu = upload(renderer, reference, timings);
        let reference_snapshots =
            reference_gpu.and_then(|gpu| snapshots(renderer, &gpu, &cameras, timings));
        let distorted_gpu = distorted_gpu
            .join()
            .expect("uploading a mesh does not panic");
        // The reference's error first, as when the two are scored one after the other.
        let reference_snapshots = reference_snapshots?;
        let (distorted_gpu, t) = distorted_gpu?;
        beside.add(&t);
        let views = &cameras;
        let distorted_snapshots = s.spawn(move || {
            let mut t = Timings::default();
            snapshots(renderer, &distorted_gpu, views, &mut t).map(|r| (r, t))
        });
        let prepared = PreparedReference::from_renders(
            metric,
            cameras.clone(),
            reference_snapshots,
            rule,
            timings,
        );
        let (distorted_snapshots, t) = distorted_snapshots
            .join()
            .expect("rendering a mesh does not panic")?;
        beside.add(&t);
        Ok::<_, crate::PipelineError>((prepared?, distorted_snapshots))
    })?;
    timings.add(&beside);
    let score = prepared.score_renders(metric, distorted_snapshots, with_measures, timings)?;
    Ok((prepared, score))
}

/// A reference rendered from its cameras, with the patch features of each view.
pub struct PreparedReference {
    pub cameras: Vec<Camera>,
    /// Full renders, one per view (what the baselines compare against).
    pub renders: Vec<RgbImage>,
    pub views: Vec<ReferenceView>,
    /// The baselines' terms of each render, made at the first stimulus that needs them.
    baseline_terms: std::sync::OnceLock<Vec<ReferenceTerms>>,
}

/// A stimulus's score with what produced it.
pub struct StimulusScore {
    /// The distance: the mean over views of [`Self::distances`].
    pub score: f64,
    /// Each view's distance (the fused measures with a fusion model, else the patch score).
    pub distances: Vec<f64>,
    pub views: Vec<ViewScore>,
    /// Full renders, one per view, and their object masks.
    pub renders: Vec<RgbImage>,
    pub masks: Vec<GrayImage>,
    /// Baselines per view, when asked for.
    pub baselines: Option<Vec<Baselines>>,
    /// Whole-render measures per view, when asked for or the model fuses them.
    pub measures: Option<Vec<Measures>>,
}

impl PreparedReference {
    pub fn new(
        metric: &Metric,
        renderer: &Renderer,
        reference: &Mesh,
        cameras: Vec<Camera>,
        rule: PatchRule,
        timings: &mut Timings,
    ) -> Result<Self> {
        let gpu = upload(renderer, reference, timings)?;
        let renders = snapshots(renderer, &gpu, &cameras, timings)?;
        Self::from_renders(metric, cameras, renders, rule, timings)
    }

    /// The reference prepared from its snapshots (`renders_and_masks`, one per camera): the
    /// patch features of each view.
    fn from_renders(
        metric: &Metric,
        cameras: Vec<Camera>,
        renders_and_masks: Vec<(RgbImage, GrayImage)>,
        rule: PatchRule,
        timings: &mut Timings,
    ) -> Result<Self> {
        let mut renders = Vec::with_capacity(cameras.len());
        let mut prepared = Vec::with_capacity(cameras.len());
        for (full, mask) in renders_and_masks {
            prepared.push(ReferenceView::new(
                metric,
                &full,
                &ObjectMask::from_gray(&mask),
                rule,
                timings,
            )?);
            renders.push(full);
        }
        Ok(Self {
            cameras,
            renders,
            views: prepared,
            baseline_terms: std::sync::OnceLock::new(),
        })
    }

    /// Renders `stimulus` with this reference's cameras and scores it; with `with_measures`
    /// also the baselines and whole-render measures of each view (always computed when the
    /// model fuses them).
    pub fn score(
        &self,
        metric: &Metric,
        renderer: &Renderer,
        stimulus: &Mesh,
        with_measures: bool,
        timings: &mut Timings,
    ) -> Result<StimulusScore> {
        let gpu = upload(renderer, stimulus, timings)?;
        let snapshots = snapshots(renderer, &gpu, &self.cameras, timings)?;
        self.score_renders(metric, snapshots, with_measures, timings)
    }

    /// Scores a stimulus from its snapshots (`renders_and_masks`, one per camera of this
    /// reference).
    fn score_renders(
        &self,
        metric: &Metric,
        renders_and_masks: Vec<(RgbImage, GrayImage)>,
        with_measures: bool,
        timings: &mut Timings,
    ) -> Result<StimulusScore> {
        let (renders, masks): (Vec<RgbImage>, Vec<GrayImage>) =
            renders_and_masks.into_iter().unzip();
        let views = self
            .views
            .iter()
            .zip(&renders)
            .map(|(view, image)| view.score(metric, image, timings))
            .collect::<tmqa_metric::Result<Vec<_>>>()?;
        let need_measures = with_measures || metric.fusion.is_some();
        let baselines: Option<Vec<Baselines>> = need_measures.then(|| {
            let terms = self
                .baseline_terms
                .get_or_init(|| self.renders.iter().map(ReferenceTerms::new).collect());
            terms
                .iter()
                .zip(&renders)
                .map(|(r, d)| r.baselines(d))
                .collect()
        });
        let measures: Option<Vec<Measures>> = baselines.as_ref().map(|baselines| {
            (0..views.len())
                .map(|k| {
                    Measures::new(
                        &views[k],
                        &baselines[k],
                        &self.views[k].mask,
                        &ObjectMask::from_gray(&masks[k]),
                    )
                })
                .collect()
        });
        let distances = metric.view_distances(&views, measures.as_deref())?;
        Ok(StimulusScore {
            score: mean_over_views(&distances),
            distances,
            views,
            renders,
            masks,
            baselines,
            measures,
        })
    }
}

/// Two images' score, as [`PreparedReference::score`] gives a stimulus's, for one view.
pub struct ImagesScore {
    /// The distance of the one view (fused with a fusion model, else the patch score).
    pub distances: Vec<f64>,
    pub views: Vec<ViewScore>,
    pub baselines: Option<Vec<Baselines>>,
    pub measures: Option<Vec<Measures>>,
}

/// Scores `distorted` against `reference`, images of one size, with the object `mask`
/// (the whole image when the caller has none); with `with_measures` also the baselines and
/// whole-render measures (always computed when the model fuses them).
pub fn score_images(
    metric: &Metric,
    reference: &RgbImage,
    distorted: &RgbImage,
    mask: &ObjectMask,
    rule: PatchRule,
    with_measures: bool,
    timings: &mut Timings,
) -> Result<ImagesScore> {
    // Nothing is reused across stimuli here: the pair is scored chunk by chunk, in memory
    // bounded by the chunk rather than by the images.
    let scored = tmqa_metric::score::score_pair(metric, reference, distorted, mask, rule, timings)?;
    let need_measures = with_measures || metric.fusion.is_some();
    let baselines = need_measures.then(|| vec![baselines::baselines(reference, distorted)]);
    // Without meshes there is no stimulus mask: the reference's stands in, so the silhouette
    // change is 0 and only the patches see the silhouette.
    let measures = baselines
        .as_ref()
        .map(|b| vec![Measures::new(&scored, &b[0], mask, mask)]);
    let distances = metric.view_distances(std::slice::from_ref(&scored), measures.as_deref())?;
    Ok(ImagesScore {
        distances,
        views: vec![scored],
        baselines,
        measures,
    })
}

//! Scoring meshes: render reference and stimulus with the reference's cameras, then score the
//! renders. A [`PreparedReference`] holds a reference's renders and patch features so that
//! every stimulus of it pays only for its own render and features.

use std::time::Instant;

use image::RgbImage;
use tmqa_mesh::Mesh;
use tmqa_render::{Camera, GpuMesh, Mode, RenderError, Renderer, View};

use crate::baselines::{self, Baselines};
use crate::contract::{RENDER_HEIGHT, RENDER_WIDTH};
use crate::error::Result;
use crate::patches::ObjectMask;
use crate::score::{mean_over_views, Metric, ReferenceView, Timings, ViewScore};

/// The paper's cameras for `reference`: the main view alone, or `views` cameras regularly
/// placed around it starting at the main view (4 in the paper's view-independent variant).
pub fn cameras(reference: &Mesh, views: u32) -> Vec<Camera> {
    View::MAIN.around(views.max(1)).into_iter().map(|view| Camera::from_reference(reference, view)).collect()
}

/// One render per camera of `mesh`, uploaded once, by `draw`; the time goes to `render_s`.
fn render_views<T>(
    renderer: &Renderer,
    mesh: &Mesh,
    cameras: &[Camera],
    timings: &mut Timings,
    draw: impl Fn(&GpuMesh, &Camera) -> std::result::Result<T, RenderError>,
) -> Result<Vec<T>> {
    let start = Instant::now();
    let gpu = renderer.upload(mesh)?;
    let images = cameras.iter().map(|camera| draw(&gpu, camera)).collect::<std::result::Result<Vec<_>, _>>()?;
    timings.render_s += start.elapsed().as_secs_f64();
    Ok(images)
}

/// A reference rendered from its cameras, with the patch features of each view.
pub struct PreparedReference {
    pub cameras: Vec<Camera>,
    /// Full renders, one per view (what the baselines compare against).
    pub renders: Vec<RgbImage>,
    pub views: Vec<ReferenceView>,
}

/// A stimulus's score with what produced it.
pub struct StimulusScore {
    pub score: f64,
    pub views: Vec<ViewScore>,
    /// Full renders, one per view.
    pub renders: Vec<RgbImage>,
    /// Baselines per view, when asked for.
    pub baselines: Option<Vec<Baselines>>,
}

impl PreparedReference {
    pub fn new(metric: &Metric, renderer: &Renderer, reference: &Mesh, views: u32, min_coverage: f64, timings: &mut Timings) -> Result<Self> {
        let cameras = cameras(reference, views);
        // The mask comes from the full render's coverage: one pass per view, not two.
        let renders_and_masks = render_views(renderer, reference, &cameras, timings, |gpu, camera| {
            renderer.render_with_mask(gpu, camera, RENDER_WIDTH, RENDER_HEIGHT)
        })?;
        let mut renders = Vec::with_capacity(cameras.len());
        let mut prepared = Vec::with_capacity(cameras.len());
        for (full, mask) in renders_and_masks {
            prepared.push(ReferenceView::new(metric, &full, &ObjectMask::from_gray(&mask), min_coverage, timings)?);
            renders.push(full);
        }
        Ok(Self { cameras, renders, views: prepared })
    }

    /// Renders `stimulus` with this reference's cameras and scores it; with `with_baselines`
    /// also PSNR, SSIM and MS-SSIM of each view's renders.
    pub fn score(&self, metric: &Metric, renderer: &Renderer, stimulus: &Mesh, with_baselines: bool, timings: &mut Timings) -> Result<StimulusScore> {
        let renders: Vec<RgbImage> =
            render_views(renderer, stimulus, &self.cameras, timings, |gpu, camera| renderer.render(gpu, camera, Mode::Full, RENDER_WIDTH, RENDER_HEIGHT))?;
        let views = self.views.iter().zip(&renders).map(|(view, image)| view.score(metric, image, timings)).collect::<Result<Vec<_>>>()?;
        let baselines = with_baselines.then(|| self.renders.iter().zip(&renders).map(|(r, d)| baselines::baselines(r, d)).collect());
        Ok(StimulusScore { score: mean_over_views(&views), views, renders, baselines })
    }
}

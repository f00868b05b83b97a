//! The paper's comparison panel: the metrics it judges Graphics-LPIPS against and selects its
//! stimuli with (paper sections 4.1, 5.3 and 5.4), by name, each with its version, its
//! direction and its parameters, computed on a stimulus's renders (the image metrics) or on
//! its meshes (CMDM).
//!
//! Image metrics are computed per view on the renders the learned score uses, and averaged
//! over the views as the score is; `cmdm` compares the whole meshes once, `cmdm-visible` only
//! the reference's vertices visible in each view (section 5.4: "CMDM was computed only over
//! the visible parts of the 3D model (visible vertices) in each viewpoint").

use std::fmt;
use std::str::FromStr;

use image::RgbImage;
use serde::Serialize;
use serde_json::{json, Value};
use tmqa_cmdm::{visible_vertices, Visible};
use tmqa_conditions::viewing::STUDY_SCREEN;
use tmqa_hdrvdp::{hdrvdp, Display};
use tmqa_mesh::Mesh;
use tmqa_metric::baselines;
use tmqa_metric::gmsd::{gmsd, GMSD_VERSION};
use tmqa_metric::icid::{icid, IcidParams, ICID_VERSION};
use tmqa_metric::vif::{vif_p, VIF_VERSION};
use tmqa_render::Camera;

use crate::error::{PipelineError, Result};

/// Which way a metric's values go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    HigherIsBetter,
    HigherIsWorse,
}

/// A metric of the panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PanelMetric {
    Psnr,
    Ssim,
    MsSsim,
    Hdrvdp2,
    Icid,
    Gmsd,
    VifP,
    Cmdm,
    CmdmVisible,
}

/// What a metric is, for the JSON and the docs.
#[derive(Debug, Clone, Serialize)]
pub struct Description {
    pub name: &'static str,
    pub version: String,
    pub direction: Direction,
    /// Where the metric comes from.
    pub reference: &'static str,
    pub parameters: Value,
}

impl PanelMetric {
    pub const ALL: [PanelMetric; 9] = [
        PanelMetric::Psnr,
        PanelMetric::Ssim,
        PanelMetric::MsSsim,
        PanelMetric::Hdrvdp2,
        PanelMetric::Icid,
        PanelMetric::Gmsd,
        PanelMetric::VifP,
        PanelMetric::Cmdm,
        PanelMetric::CmdmVisible,
    ];

    /// The name users give (`--metrics=NAME,...`).
    pub fn name(self) -> &'static str {
        match self {
            PanelMetric::Psnr => "psnr",
            PanelMetric::Ssim => "ssim",
            PanelMetric::MsSsim => "ms-ssim",
            PanelMetric::Hdrvdp2 => "hdrvdp2",
            PanelMetric::Icid => "icid",
            PanelMetric::Gmsd => "gmsd",
            PanelMetric::VifP => "vif-p",
            PanelMetric::Cmdm => "cmdm",
            PanelMetric::CmdmVisible => "cmdm-visible",
        }
    }

    /// Its column in a scores table (the baselines keep the columns they always had).
    pub fn column(self) -> &'static str {
        match self {
            PanelMetric::MsSsim => "ms_ssim",
            PanelMetric::VifP => "vif_p",
            PanelMetric::CmdmVisible => "cmdm_visible",
            other => other.name(),
        }
    }

    /// PSNR, SSIM and MS-SSIM: the baselines every scoring run can add.
    pub fn is_baseline(self) -> bool {
        matches!(
            self,
            PanelMetric::Psnr | PanelMetric::Ssim | PanelMetric::MsSsim
        )
    }

    /// CMDM works on the meshes, not on images.
    pub fn needs_meshes(self) -> bool {
        matches!(self, PanelMetric::Cmdm | PanelMetric::CmdmVisible)
    }

    pub fn direction(self) -> Direction {
        match self {
            PanelMetric::Psnr
            | PanelMetric::Ssim
            | PanelMetric::MsSsim
            | PanelMetric::Hdrvdp2
            | PanelMetric::VifP => Direction::HigherIsBetter,
            PanelMetric::Icid
            | PanelMetric::Gmsd
            | PanelMetric::Cmdm
            | PanelMetric::CmdmVisible => Direction::HigherIsWorse,
        }
    }

    pub fn describe(self) -> Description {
        let crate_version = env!("CARGO_PKG_VERSION");
        let (version, reference, parameters) = match self {
            PanelMetric::Psnr => (
                format!("tmqa {crate_version}"),
                "10 log10(255^2 / MSE) over the RGB samples",
                json!({"data_range": 255}),
            ),
            PanelMetric::Ssim => (
                format!("tmqa {crate_version}"),
                "Wang et al. 2004, as scikit-image computes it (gaussian_weights=True), channels averaged",
                json!({"sigma": 1.5, "window": 11, "k1": 0.01, "k2": 0.03, "data_range": 255}),
            ),
            PanelMetric::MsSsim => (
                format!("tmqa {crate_version}"),
                "Wang, Simoncelli and Bovik 2003, as pytorch-msssim computes it, channels averaged",
                json!({"scales": 5, "weights": [0.0448, 0.2856, 0.3001, 0.2363, 0.1333]}),
            ),
            PanelMetric::Hdrvdp2 => (
                format!("HDR-VDP {}", tmqa_hdrvdp::VERSION),
                "Mantiuk, Kim, Rempel and Heidrich, HDR-VDP-2, ACM TOG 2011; Q of the MATLAB release, the study's screen (docs/metrics.md)",
                json!(study_display().parameters()),
            ),
            PanelMetric::Icid => (
                ICID_VERSION.to_owned(),
                "Preiss, Fernandes and Urban, iCID, IEEE TIP 2014 (the authors' iCID.m)",
                json!(IcidParams::default()),
            ),
            PanelMetric::Gmsd => (
                GMSD_VERSION.to_owned(),
                "Xue, Zhang, Mou and Bovik, GMSD, IEEE TIP 2014, as piq computes it",
                json!({"luma": "Y of YIQ on RGB / 255", "t": "170 / 255^2", "pooling": "2 x 2 average"}),
            ),
            PanelMetric::VifP => (
                VIF_VERSION.to_owned(),
                "Sheikh and Bovik, VIF in the pixel domain, IEEE TIP 2006, as piq computes it",
                json!({"luma": "Y of YIQ on RGB / 255", "sigma_n_sq": 2.0, "scales": 4}),
            ),
            PanelMetric::Cmdm => (
                CMDM_VERSION.to_owned(),
                "Nehmé, Dupont, Farrugia, Le Callet and Lavoué, CMDM, IEEE TVCG 2021 (MEPP2's filter), on all vertices",
                json!(tmqa_cmdm::Options::default()),
            ),
            PanelMetric::CmdmVisible => (
                CMDM_VERSION.to_owned(),
                "CMDM pooled over the vertices each view shows (paper section 5.4, CMDM_vis), mean over views",
                json!(tmqa_cmdm::Options::default()),
            ),
        };
        Description {
            name: self.name(),
            version,
            direction: self.direction(),
            reference,
            parameters,
        }
    }
}

impl fmt::Display for PanelMetric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PanelMetric {
    type Err = String;

    fn from_str(name: &str) -> std::result::Result<Self, String> {
        PanelMetric::ALL
            .into_iter()
            .find(|m| m.name() == name || m.column() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = PanelMetric::ALL.iter().map(|m| m.name()).collect();
                format!("no metric {name:?}; the panel has {}", names.join(", "))
            })
    }
}

/// Panel metrics as a list option names them (`--metrics=hdrvdp2,icid`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PanelList(pub Vec<PanelMetric>);

impl FromStr for PanelList {
    type Err = String;

    fn from_str(list: &str) -> std::result::Result<Self, String> {
        parse_list(list).map(PanelList)
    }
}

/// A comma-separated list of metric names, in the panel's order, each once.
pub fn parse_list(list: &str) -> std::result::Result<Vec<PanelMetric>, String> {
    let mut metrics = list
        .split(',')
        .map(str::trim)
        .filter(|name| !name.is_empty())
        .map(PanelMetric::from_str)
        .collect::<std::result::Result<Vec<_>, _>>()?;
    if metrics.is_empty() {
        return Err("no metric named: give e.g. --metrics=hdrvdp2,icid".into());
    }
    metrics.sort();
    metrics.dedup();
    Ok(metrics)
}

/// One metric's value for a stimulus.
#[derive(Debug, Clone, Serialize)]
pub struct PanelScore {
    #[serde(flatten)]
    pub metric: Description,
    /// The mean over views (for `cmdm`, the one whole-mesh value).
    pub value: f64,
    /// Each view's value (empty for `cmdm`).
    pub views: Vec<f64>,
    /// What else the metric reports (HDR-VDP-2's P_det and Q_MOS, per view).
    #[serde(skip_serializing_if = "Value::is_null")]
    pub details: Value,
}

/// What the panel gives for one stimulus, with the maps when asked for.
#[derive(Debug, Clone, Default)]
pub struct PanelScores {
    pub scores: Vec<PanelScore>,
    /// HDR-VDP-2's probability-of-detection map of each view (width x height, row-major).
    pub detection_maps: Vec<Vec<f32>>,
    /// CMDM's per-vertex distortion of the reference's vertices.
    pub vertex_maps: Vec<(PanelMetric, Vec<f64>)>,
}

impl PanelScores {
    pub fn value(&self, metric: PanelMetric) -> Option<f64> {
        self.scores
            .iter()
            .find(|s| s.metric.name == metric.name())
            .map(|s| s.value)
    }
}

/// Which CMDM this is: MEPP2's filter, redone in `tmqa-cmdm`.
const CMDM_VERSION: &str = "MEPP2 CMDM (d977d05)";

/// HDR-VDP-2's display: the release's sRGB display on the screen the study assumes
/// (`tmqa_conditions::viewing::STUDY_SCREEN`).
fn study_display() -> Display {
    Display::srgb(STUDY_SCREEN.pixels_per_degree)
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The image metrics of `metrics` on each view's pair of renders.
fn image_scores(
    metrics: &[PanelMetric],
    reference: &[RgbImage],
    distorted: &[RgbImage],
    keep_maps: bool,
    scores: &mut PanelScores,
) -> Result<()> {
    for &metric in metrics.iter().filter(|m| !m.needs_meshes()) {
        let mut views = Vec::with_capacity(reference.len());
        let mut details: Vec<Value> = Vec::new();
        for (r, d) in reference.iter().zip(distorted) {
            views.push(match metric {
                PanelMetric::Psnr => baselines::psnr(r, d),
                PanelMetric::Ssim => baselines::ssim(r, d),
                PanelMetric::MsSsim => baselines::ms_ssim(r, d).ok_or_else(|| {
                    PipelineError::Input(format!(
                        "MS-SSIM needs images over 160 pixels on each side; these are {:?}",
                        r.dimensions()
                    ))
                })?,
                PanelMetric::Icid => icid(r, d)?,
                PanelMetric::Gmsd => gmsd(r, d)?,
                PanelMetric::VifP => vif_p(r, d)?,
                PanelMetric::Hdrvdp2 => {
                    let out = hdrvdp(d, r, &study_display())
                        .map_err(|e| PipelineError::Input(format!("HDR-VDP-2: {e}")))?;
                    details.push(json!({"p_det": out.p_det}));
                    if keep_maps {
                        scores.detection_maps.push(out.p_map);
                    }
                    out.q
                }
                PanelMetric::Cmdm | PanelMetric::CmdmVisible => unreachable!("filtered out"),
            });
        }
        scores.scores.push(PanelScore {
            metric: metric.describe(),
            value: mean(&views),
            views,
            details: if details.is_empty() {
                Value::Null
            } else {
                json!(details)
            },
        });
    }
    Ok(())
}

/// The panel on a pair of images (`tmqa score --images`): the image metrics only.
pub fn score_images(
    metrics: &[PanelMetric],
    reference: &RgbImage,
    distorted: &RgbImage,
    keep_maps: bool,
) -> Result<PanelScores> {
    if let Some(m) = metrics.iter().find(|m| m.needs_meshes()) {
        return Err(PipelineError::Input(format!(
            "{m} compares meshes, not images: score the meshes instead of --images"
        )));
    }
    let mut scores = PanelScores::default();
    image_scores(
        metrics,
        std::slice::from_ref(reference),
        std::slice::from_ref(distorted),
        keep_maps,
        &mut scores,
    )?;
    Ok(scores)
}

/// The panel on a stimulus: the image metrics on each view's renders (the reference's and
/// the stimulus's, made with the reference's `cameras`), the mesh metrics on the meshes.
pub fn score_stimulus(
    metrics: &[PanelMetric],
    reference: (&Mesh, &[RgbImage]),
    stimulus: (&Mesh, &[RgbImage]),
    cameras: &[Camera],
    keep_maps: bool,
) -> Result<PanelScores> {
    let mut scores = PanelScores::default();
    image_scores(metrics, reference.1, stimulus.1, keep_maps, &mut scores)?;
    let options = tmqa_cmdm::Options::default();
    let cmdm_error = |e: tmqa_cmdm::Error| PipelineError::Input(format!("CMDM: {e}"));
    for &metric in metrics.iter().filter(|m| m.needs_meshes()) {
        let (value, views, map) = if metric == PanelMetric::Cmdm {
            let cmdm = tmqa_cmdm::cmdm(reference.0, stimulus.0, &options).map_err(cmdm_error)?;
            (cmdm.score, Vec::new(), cmdm.reference_map)
        } else {
            let (width, height) = reference.1[0].dimensions();
            let mut views = Vec::with_capacity(cameras.len());
            let mut map = Vec::new();
            for camera in cameras {
                let [r, d] = [reference.0, stimulus.0]
                    .map(|mesh| visible_vertices(mesh, camera, width, height));
                let visible = Visible {
                    reference: &r,
                    distorted: &d,
                };
                let cmdm = tmqa_cmdm::cmdm_visible(reference.0, stimulus.0, &options, visible)
                    .map_err(cmdm_error)?;
                views.push(cmdm.score);
                map = cmdm.reference_map;
            }
            (mean(&views), views, map)
        };
        if keep_maps {
            scores.vertex_maps.push((metric, map));
        }
        scores.scores.push(PanelScore {
            metric: metric.describe(),
            value,
            views,
            details: Value::Null,
        });
    }
    Ok(scores)
}

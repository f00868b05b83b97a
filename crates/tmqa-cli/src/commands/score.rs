//! `tmqa score`: the perceptual score of a distorted mesh (or image) against its reference,
//! or of every stimulus of a dataset manifest.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args as ClapArgs;
use serde_json::json;
use tmqa_conditions::contract::{MASK_THRESHOLD, MIN_COVERAGE, RENDER_HEIGHT, RENDER_WIDTH};
use tmqa_conditions::viewing::{
    AUTO_VIEW_PITCHES_DEGREES, AUTO_VIEW_YAWS, CONDITIONS, MAIN_VIEW_PITCH_DEGREES,
    MAIN_VIEW_YAW_DEGREES,
};
use tmqa_io::shard::Shard;
use tmqa_metric::baselines::Baselines;
use tmqa_metric::measures::Measures;
use tmqa_metric::model::impairment_label;
use tmqa_metric::patches::ObjectMask;
use tmqa_metric::{heatmap, Metric, Timings, ViewScore};
use tmqa_pipeline::manifest;
use tmqa_pipeline::panel::{self, PanelList, PanelMetric, PanelScores};
use tmqa_pipeline::stimulus::{cameras, ViewSet};
use tmqa_render::Renderer;

use crate::commands::common::{load_mesh, write_png, LightingArgs};
use crate::commands::dataset::scheduler_shard;
use crate::commands::options::{panel_metric_names, MetricArgs, ViewsArgs};
use crate::commands::outputs::Inputs;
use crate::commands::progress;
use crate::exit::{BadInput, QualityGate, Usage};

#[derive(ClapArgs)]
#[command(
    after_help = "The score is a distance: 0 = identical, higher = worse. With a model that maps it \
(tmqa-fused and graphics-lpips do), MOS is the predicted mean opinion score on the 1..5 impairment scale \
(5 imperceptible .. 1 very annoying), printed with its ITU-R BT.500 label. Embedded models (--model NAME; model \
cards in docs/models.md): tmqa-fused (the default: LPIPS-Alex and whole-render measures fused by a head trained on \
the TMQA scores), graphics-lpips (the paper's network, trained here), lpips-alex (LPIPS v0.1, the old default). \
--model DIR runs any model exported by python/train."
)]
pub struct Args {
    /// Reference and distorted mesh (OBJ or glTF; builtin:pebble for the demo model), or images with --images
    #[arg(num_args = 0..=2, value_names = ["REF", "DIST"])]
    inputs: Vec<PathBuf>,
    /// REF and DIST are images (PNG/JPEG of one size) to score directly
    #[arg(long)]
    images: bool,
    #[arg(long, help = format!("Object mask for --images (pixel >= {MASK_THRESHOLD} is object); default: the whole image"), requires = "images")]
    mask: Option<PathBuf>,
    /// Score every stimulus of a `tmqa dataset` manifest; results go beside it
    #[arg(long, conflicts_with_all = ["inputs", "images", "heatmap"])]
    manifest: Option<PathBuf>,
    #[command(flatten)]
    views: ViewsArgs,
    #[arg(long, help = format!("Which single view: main (yaw {MAIN_VIEW_YAW_DEGREES}, pitch {MAIN_VIEW_PITCH_DEGREES}) or auto (of {AUTO_VIEW_YAWS} yaws at pitch {} and {} degrees, the one where the reference covers the most pixels; chosen on the reference)", AUTO_VIEW_PITCHES_DEGREES[0], AUTO_VIEW_PITCHES_DEGREES[1]), value_enum, default_value_t = ViewChoice::Main, conflicts_with = "views")]
    view: ViewChoice,
    /// Print JSON: score (the distance), mos, mos_label, model, per-view scores, measures and patches, baselines, timings
    #[arg(long)]
    json: bool,
    #[arg(long, help = format!("Also compute PSNR, SSIM and MS-SSIM (and the whole-render measures) on the same renders; --metrics=LIST adds the named metrics of the comparison panel too: {} (docs/metrics.md)", panel_metric_names()), num_args = 0..=1, require_equals = true, default_missing_value = "", value_name = "LIST", value_parser = metrics_list)]
    metrics: Option<PanelList>,
    /// With --metrics=LIST: write the metrics' maps into this folder (HDR-VDP-2's probability of
    /// detection per view as PNG, CMDM's per-vertex values as CSV)
    #[arg(
        long,
        value_name = "DIR",
        requires = "metrics",
        conflicts_with = "manifest"
    )]
    metric_maps: Option<PathBuf>,
    /// Write the distance map of the main view over the stimulus render to this PNG (every patch
    /// touching the object, silhouettes included, blended per pixel; viridis, legend = the map's
    /// range; parent folders are created)
    #[arg(long, value_name = "OUT.png")]
    heatmap: Option<PathBuf>,
    /// Write the same map as a panel: reference | distorted | map, with the legend
    #[arg(long, value_name = "OUT.png", conflicts_with = "manifest")]
    heatmap_panel: Option<PathBuf>,
    /// Write the same map's values as a NumPy .npy (float32, height x width, NaN off the object)
    #[arg(long, value_name = "OUT.npy", conflicts_with = "manifest")]
    heatmap_npy: Option<PathBuf>,
    /// Quality gate: exit 5 (after printing) when the predicted MOS is below this; with
    /// --manifest, when any stimulus's is
    #[arg(long, value_name = "MOS", value_parser = gate_value)]
    fail_below: Option<f64>,
    /// Quality gate: exit 5 (after printing) when the score (the distance) is above this; with
    /// --manifest, when any stimulus's is
    #[arg(long, value_name = "SCORE", value_parser = gate_value)]
    fail_above: Option<f64>,
    /// `--model` and `--backend` (the metric itself; `--metrics` names the other measures).
    #[command(flatten)]
    model: MetricArgs,
    #[arg(long, help = format!("Fraction of a patch that must be object in the reference's mask for it to count (default: the model's, else {MIN_COVERAGE})"), value_parser = fraction, allow_negative_numbers = true)]
    min_coverage: Option<f64>,
    /// With --manifest: keep every render (and each reference's mask) in this folder
    #[arg(long, value_name = "DIR", requires = "manifest")]
    save_renders: Option<PathBuf>,
    /// With --manifest: score only block i of n (0-based, balanced by cost), e.g. 0/4, into <stem>_shard<i>of<n>_scores.csv (default: from SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX with --shards; `tmqa merge` puts the shards together)
    #[arg(long, value_parser = str::parse::<Shard>, requires = "manifest")]
    shard: Option<Shard>,
    /// With --manifest under a Kubernetes Indexed Job: how many shards (its completions)
    #[arg(long, requires = "manifest", conflicts_with = "shard")]
    shards: Option<usize>,
    /// Re-render each reference for every stimulus (to measure what caching saves)
    #[arg(long, hide = true, requires = "manifest")]
    no_reference_cache: bool,
    #[command(flatten)]
    lighting: LightingArgs,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ViewChoice {
    Main,
    Auto,
}

/// `--metrics` alone is the baselines (an empty list); `--metrics=LIST` names panel metrics.
fn metrics_list(value: &str) -> Result<PanelList, String> {
    if value.is_empty() {
        Ok(PanelList::default())
    } else {
        value.parse()
    }
}

fn gate_value(value: &str) -> Result<f64, String> {
    match value.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("{value} is not a finite number")),
    }
}

fn fraction(value: &str) -> Result<f64, String> {
    let x: f64 = value.parse().map_err(|e| format!("{e}"))?;
    if (0.0..=1.0).contains(&x) {
        Ok(x)
    } else {
        Err(format!("{value} is not a fraction in [0, 1]"))
    }
}

/// The largest image `--images` scores: 4096 x 4096, six times a 1920 x 1080 render. The
/// patch features of a larger pair would take gigabytes.
const MAX_SCORED_IMAGE_PIXELS: u64 = 4096 * 4096;

impl Args {
    /// The panel metrics named by `--metrics=LIST` (none for a bare `--metrics`).
    fn panel(&self) -> &[PanelMetric] {
        self.metrics.as_ref().map_or(&[], |list| &list.0)
    }

    /// The files the heatmap options write.
    fn heatmap_outputs(&self) -> impl Iterator<Item = &Path> {
        [&self.heatmap, &self.heatmap_panel, &self.heatmap_npy]
            .into_iter()
            .flatten()
            .map(PathBuf::as_path)
    }

    fn view_set(&self) -> ViewSet {
        self.views.view_set(match self.view {
            ViewChoice::Main => ViewSet::Main,
            ViewChoice::Auto => ViewSet::Auto {
                candidates: AUTO_VIEW_YAWS,
            },
        })
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let setup = Instant::now();
    match (&args.manifest, args.inputs.as_slice()) {
        (Some(path), _) => score_manifest(&load_metric(&args)?, path, &args),
        (None, [_, _]) if args.images && args.panel().iter().any(|m| m.needs_meshes()) => {
            let metric = args.panel().iter().find(|m| m.needs_meshes()).unwrap();
            Err(anyhow::anyhow!(
                "{metric} compares meshes, not images: score the meshes instead of --images"
            )
            .context(Usage))
        }
        (None, [reference, distorted]) if args.images => {
            args.lighting
                .refuse("--images scores the images given, it renders nothing")?;
            let inputs = Inputs::new(
                [reference, distorted]
                    .into_iter()
                    .chain(&args.mask)
                    .map(PathBuf::as_path),
            );
            inputs.check_all(args.heatmap_outputs())?;
            score_images(
                &load_metric(&args)?,
                &inputs,
                reference,
                distorted,
                &args,
                setup,
            )
        }
        (None, [reference, distorted]) => score_meshes(reference, distorted, &args),
        (None, given) => {
            let what = if given.is_empty() {
                "no inputs"
            } else {
                "only REF: the distorted mesh or image (DIST) is missing"
            };
            Err(anyhow::anyhow!(
                "{what}; give REF and DIST, or --manifest MANIFEST.csv (see tmqa score --help)"
            )
            .context(Usage))
        }
    }
}

fn load_metric(args: &Args) -> anyhow::Result<Metric> {
    let metric = args.model.load()?;
    if args.fail_below.is_some() && metric.model.mos.is_none() {
        return Err(anyhow::anyhow!(
            "--fail-below gates on the predicted MOS and model {} predicts none: use --fail-above SCORE",
            metric.model.name
        )
        .context(Usage));
    }
    Ok(metric)
}

fn load_image(path: &Path) -> anyhow::Result<image::DynamicImage> {
    tmqa_mesh::read_image(path, MAX_SCORED_IMAGE_PIXELS)
        .map_err(|e| anyhow::anyhow!("cannot read image {}: {e}", path.display()).context(BadInput))
}

/// A mask image as object coverage: its alpha channel when it has one (as the Python side
/// reads masks, `contract/CONTRACT.md`), else its luminance.
fn mask_gray(mask: &image::DynamicImage) -> image::GrayImage {
    if mask.color().has_alpha() {
        let rgba = mask.to_rgba8();
        image::GrayImage::from_fn(rgba.width(), rgba.height(), |x, y| {
            image::Luma([rgba.get_pixel(x, y)[3]])
        })
    } else {
        mask.to_luma8()
    }
}

fn score_images(
    metric: &Metric,
    inputs: &Inputs,
    reference: &Path,
    distorted: &Path,
    args: &Args,
    setup: Instant,
) -> anyhow::Result<()> {
    let setup_s = setup.elapsed().as_secs_f64();
    let load = Instant::now();
    let (reference_image, distorted_image) = (
        load_image(reference)?.to_rgb8(),
        load_image(distorted)?.to_rgb8(),
    );
    if reference_image.dimensions() != distorted_image.dimensions() {
        return Err(anyhow::anyhow!(
            "{} is {:?} but {} is {:?}: images must have one size",
            reference.display(),
            reference_image.dimensions(),
            distorted.display(),
            distorted_image.dimensions()
        )
        .context(BadInput));
    }
    let mask = match &args.mask {
        Some(path) => {
            let gray = mask_gray(&load_image(path)?);
            if gray.dimensions() != reference_image.dimensions() {
                return Err(anyhow::anyhow!(
                    "mask {} is {:?} but the images are {:?}: the mask must have their size",
                    path.display(),
                    gray.dimensions(),
                    reference_image.dimensions()
                )
                .context(BadInput));
            }
            ObjectMask::from_gray(&gray)
        }
        None => ObjectMask::full(reference_image.width(), reference_image.height()),
    };
    let load_s = load.elapsed().as_secs_f64();
    let mut timings = Timings::default();
    let rule = metric.patch_rule(args.min_coverage, args.metrics.is_some());
    let s = tmqa_pipeline::stimulus::score_images(
        metric,
        &reference_image,
        &distorted_image,
        &mask,
        rule,
        args.metrics.is_some(),
        &mut timings,
    )?;
    let panel = match args.panel() {
        [] => None,
        list => Some(panel::score_images(
            list,
            &reference_image,
            &distorted_image,
            args.metric_maps.is_some(),
        )?),
    };
    let scored = Scored {
        distances: s.distances,
        views: s.views,
        baselines: s.baselines,
        measures: s.measures,
        panel,
        map: MapInputs {
            reference: reference_image.clone(),
            reference_mask: mask.clone(),
            distorted_mask: mask,
        },
    };
    report(
        inputs,
        metric,
        &scored,
        &[distorted_image],
        args,
        json!({"setup_s": setup_s, "load_s": load_s}),
        timings,
    )
}

/// The two meshes load, each on its own thread, while the model loads and the graphics
/// device starts up and compiles its first frame (a warm-up draw), each on its own thread
/// too: together they take about as long as a large scan's load (bench/notes.md). `load_s`
/// is the longer load, which overlaps `setup_s`. Large meshes' renders and features then
/// overlap too ([`tmqa_pipeline::stimulus::score_pair`]: 5-9 % off a 1M-face pair).
fn score_meshes(reference: &Path, distorted: &Path, args: &Args) -> anyhow::Result<()> {
    let timed_load = |path: &Path| {
        let start = Instant::now();
        load_mesh(path, false).map(|mesh| (mesh, start.elapsed().as_secs_f64()))
    };
    let (setup_s, started, [reference_load, distorted_load]) = std::thread::scope(|s| {
        let loads = [reference, distorted].map(|path| s.spawn(move || timed_load(path)));
        let setup = Instant::now();
        let renderer = s.spawn(|| -> anyhow::Result<Renderer> {
            let renderer = args.lighting.renderer(CONDITIONS.msaa_samples)?;
            renderer.warm_up(RENDER_WIDTH, RENDER_HEIGHT)?;
            Ok(renderer)
        });
        let metric = load_metric(args);
        let renderer = renderer
            .join()
            .expect("the renderer's start does not panic");
        let started = metric.and_then(|metric| Ok((metric, renderer?)));
        let setup_s = setup.elapsed().as_secs_f64();
        (
            setup_s,
            started,
            loads.map(|load| load.join().expect("mesh loading does not panic")),
        )
    });
    let ((reference_mesh, reference_s), (distorted_mesh, distorted_s)) =
        (reference_load?, distorted_load?);
    let mut inputs = Inputs::new([reference, distorted]);
    inputs.add_mesh(&reference_mesh);
    inputs.add_mesh(&distorted_mesh);
    inputs.check_all(args.heatmap_outputs())?;
    let (metric, renderer) = started?;
    let load_s = reference_s.max(distorted_s);
    let mut timings = Timings::default();
    let cameras = cameras(&renderer, &reference_mesh, args.view_set(), &mut timings)?;
    let rule = metric.patch_rule(args.min_coverage, args.metrics.is_some());
    let overlap = reference_mesh.triangles.len() + distorted_mesh.triangles.len()
        >= tmqa_pipeline::stimulus::OVERLAP_FROM_TRIANGLES;
    let (prepared, s) = tmqa_pipeline::stimulus::score_pair(
        &metric,
        &renderer,
        &reference_mesh,
        &distorted_mesh,
        cameras,
        rule,
        args.metrics.is_some(),
        overlap,
        &mut timings,
    )?;
    let views_json = json!(prepared.cameras.iter().map(|c| c.view).collect::<Vec<_>>());
    let panel = match args.panel() {
        [] => None,
        list => Some(panel::score_stimulus(
            list,
            (&reference_mesh, &prepared.renders),
            (&distorted_mesh, &s.renders),
            &prepared.cameras,
            args.metric_maps.is_some(),
        )?),
    };
    let scored = Scored {
        distances: s.distances,
        views: s.views,
        baselines: s.baselines,
        measures: s.measures,
        panel,
        map: MapInputs {
            reference: prepared.renders[0].clone(),
            reference_mask: prepared.views[0].mask.clone(),
            distorted_mask: ObjectMask::from_gray(&s.masks[0]),
        },
    };
    report(
        &inputs,
        &metric,
        &scored,
        &s.renders,
        args,
        json!({"setup_s": setup_s, "load_s": load_s, "cameras": views_json}),
        timings,
    )
}

/// What a scoring run produced, per view.
struct Scored {
    distances: Vec<f64>,
    views: Vec<ViewScore>,
    baselines: Option<Vec<Baselines>>,
    measures: Option<Vec<Measures>>,
    /// The panel metrics `--metrics=LIST` named.
    panel: Option<PanelScores>,
    /// What the heatmap of the main view compares.
    map: MapInputs,
}

/// The main view's reference render and mask, and the stimulus's mask (for images: the one
/// mask given, or the whole image).
struct MapInputs {
    reference: image::RgbImage,
    reference_mask: ObjectMask,
    distorted_mask: ObjectMask,
}

/// Why a stimulus fails the quality gate (`--fail-below`, `--fail-above`), if it does;
/// `what` names the stimulus.
fn gate(args: &Args, what: &str, score: f64, mos: Option<f64>) -> Vec<String> {
    let mut failures = Vec::new();
    if let (Some(min), Some(mos)) = (args.fail_below, mos) {
        if mos < min {
            failures.push(format!("{what}: MOS {mos:.3} is below --fail-below {min}"));
        }
    }
    if let Some(max) = args.fail_above {
        if score > max {
            failures.push(format!(
                "{what}: score {score:.4} is above --fail-above {max}"
            ));
        }
    }
    failures
}

/// A [`QualityGate`] error (exit 5) listing the failures of `total` stimuli, if any.
fn gate_result(failures: &[String], total: usize) -> anyhow::Result<()> {
    match failures {
        [] => Ok(()),
        _ if total == 1 => Err(anyhow::anyhow!("{}", failures.join("; ")).context(QualityGate)),
        _ => {
            let shown: Vec<&str> = failures.iter().take(10).map(String::as_str).collect();
            let more = failures.len() - shown.len();
            Err(anyhow::anyhow!(
                "{} of {total} stimuli fail the quality gate: {}{}",
                failures.len(),
                shown.join("; "),
                if more > 0 {
                    format!("; and {more} more")
                } else {
                    String::new()
                }
            )
            .context(QualityGate))
        }
    }
}

/// Writes the heatmap outputs asked for (parent folders made), returning the map's JSON.
fn write_heatmaps(
    args: &Args,
    metric: &Metric,
    map: &MapInputs,
    distorted: &image::RgbImage,
    mos: Option<f64>,
) -> anyhow::Result<Option<serde_json::Value>> {
    if args.heatmap_outputs().next().is_none() {
        return Ok(None);
    }
    let dmap = heatmap::DistanceMap::compute(
        metric,
        &map.reference,
        &map.reference_mask,
        distorted,
        &map.distorted_mask,
        &mut Timings::default(),
    )?;
    for path in args.heatmap_outputs() {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
        }
    }
    if let Some(out) = &args.heatmap {
        write_png(out, &dmap.overlay(distorted, mos))?;
    }
    if let Some(out) = &args.heatmap_panel {
        write_png(out, &dmap.panel(&map.reference, distorted, mos))?;
    }
    if let Some(out) = &args.heatmap_npy {
        tmqa_io::atomic_write_bytes(out, &dmap.npy())
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", out.display()))?;
    }
    Ok(Some(json!({
        "overlay": args.heatmap,
        "panel": args.heatmap_panel,
        "npy": args.heatmap_npy,
        "low": dmap.low,
        "high": dmap.high,
        "view": 0,
    })))
}

fn report(
    inputs: &Inputs,
    metric: &Metric,
    scored: &Scored,
    renders: &[image::RgbImage],
    args: &Args,
    mut times: serde_json::Value,
    timings: Timings,
) -> anyhow::Result<()> {
    let score = tmqa_metric::score::mean_over_views(&scored.distances);
    let views = &scored.views;
    let model = &metric.model;
    let mos = model.mos.map(|m| m.mos(score));
    let maps = match (&args.metric_maps, &scored.panel) {
        (Some(dir), Some(panel)) => metric_map_paths(dir, panel),
        _ => Vec::new(),
    };
    // Every output is checked before any is written: a map named like an input is refused.
    inputs.check_all(maps.iter().map(|(path, _)| path.as_path()))?;
    let heatmap_json = write_heatmaps(args, metric, &scored.map, &renders[0], mos)?;
    let verdict = gate_result(&gate(args, "the stimulus", score, mos), 1);
    if let Some(panel) = &scored.panel {
        write_metric_maps(&maps, panel, &renders[0])?;
    }
    let maps: Vec<PathBuf> = maps.into_iter().map(|(path, _)| path).collect();
    let cameras = times.get_mut("cameras").map(serde_json::Value::take);
    if let Some(map) = times.as_object_mut() {
        map.remove("cameras");
    }
    if args.json {
        times["render_s"] = json!(timings.render_s);
        times["patches_s"] = json!(timings.patches_s);
        times["inference_s"] = json!(timings.inference_s);
        let views_json: Vec<_> = views
            .iter()
            .enumerate()
            .map(|(k, v)| {
                let patches: Vec<_> = v
                    .patches
                    .iter()
                    .zip(&v.patch_scores)
                    .map(|(p, s)| json!({"x": p.x, "y": p.y, "coverage": p.coverage, "score": s}))
                    .collect();
                json!({
                    "score": scored.distances[k],
                    "patch_score": v.score,
                    "camera": cameras.as_ref().and_then(|c| c.get(k)),
                    "measures": scored.measures.as_ref().map(|m| m[k]),
                    "patch_count": v.patches.len(),
                    "patches": patches,
                })
            })
            .collect();
        let out = json!({
            "score": score,
            "mos": mos,
            "mos_label": mos.map(impairment_label),
            "model": model,
            "backend": metric.backend_name(),
            "views": views_json,
            "patch_count": views.iter().map(|v| v.patches.len()).sum::<usize>(),
            "baselines": scored.baselines,
            "timings": times,
        });
        let mut out = out;
        if let Some(lighting) = args.lighting.record()? {
            out["lighting"] = json!(lighting);
        }
        if let Some(panel) = &scored.panel {
            out["panel"] = json!(panel.scores);
            out["metric_maps"] = json!(maps);
        }
        if let Some(map) = heatmap_json {
            out["heatmap"] = map;
        }
        if args.fail_below.is_some() || args.fail_above.is_some() {
            out["gate"] = json!({"fail_below": args.fail_below, "fail_above": args.fail_above, "passed": verdict.is_ok()});
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
        return verdict;
    }
    println!("score {score:.4}");
    match mos {
        Some(mos) => println!(
            "mos   {mos:.2} ({}; predicted on the 1..5 impairment scale)",
            impairment_label(mos)
        ),
        None => println!("mos   n/a (the model has no MOS mapping)"),
    }
    println!(
        "model {} {} ({}), backend {}",
        model.name,
        model.version,
        model.source,
        metric.backend_name()
    );
    println!("      {}", model.description);
    for (k, v) in views.iter().enumerate() {
        println!(
            "view {k}: {:.4} over {} patches",
            scored.distances[k],
            v.patches.len()
        );
    }
    for (k, b) in scored.baselines.iter().flatten().enumerate() {
        let ms = b.ms_ssim.map_or("n/a".to_owned(), |v| format!("{v:.4}"));
        println!(
            "view {k}: PSNR {:.2} dB, SSIM {:.4}, MS-SSIM {ms}",
            b.psnr, b.ssim
        );
    }
    for s in scored.panel.iter().flat_map(|p| &p.scores) {
        let direction = match s.metric.direction {
            panel::Direction::HigherIsBetter => "higher is better",
            panel::Direction::HigherIsWorse => "higher is worse",
        };
        println!(
            "{:<13}{:.6} ({direction}; {})",
            s.metric.name, s.value, s.metric.version
        );
    }
    for path in &maps {
        println!("map   {}", path.display());
    }
    verdict
}

/// Which map a metric-maps file holds.
enum MapFile {
    /// HDR-VDP-2's probability of detection of view k.
    Detection(usize),
    /// The per-vertex values of the k-th mesh metric of the panel.
    Vertices(usize),
}

/// The files `--metric-maps DIR` writes: each view's HDR-VDP-2 probability of detection
/// (`hdrvdp2_pmap_v<k>.png`) and each CMDM variant's per-vertex values of the reference's
/// vertices (`<column>_vertices.csv`).
fn metric_map_paths(dir: &Path, panel: &PanelScores) -> Vec<(PathBuf, MapFile)> {
    let detection = (0..panel.detection_maps.len()).map(|k| {
        (
            dir.join(format!("hdrvdp2_pmap_v{k}.png")),
            MapFile::Detection(k),
        )
    });
    let vertices = panel
        .vertex_maps
        .iter()
        .enumerate()
        .map(|(k, (metric, _))| {
            (
                dir.join(format!("{}_vertices.csv", metric.column())),
                MapFile::Vertices(k),
            )
        });
    detection.chain(vertices).collect()
}

/// Writes the maps of [`metric_map_paths`]: a detection map as a grey PNG of the render's size
/// (white = certainly seen), vertex values as a CSV.
fn write_metric_maps(
    maps: &[(PathBuf, MapFile)],
    panel: &PanelScores,
    render: &image::RgbImage,
) -> anyhow::Result<()> {
    for (path, map) in maps {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
        }
        match map {
            MapFile::Detection(k) => {
                let p_map = &panel.detection_maps[*k];
                let gray = image::GrayImage::from_fn(render.width(), render.height(), |x, y| {
                    let p = p_map[(y * render.width() + x) as usize];
                    image::Luma([(p.clamp(0.0, 1.0) * 255.0).round() as u8])
                });
                write_png(path, &image::DynamicImage::ImageLuma8(gray).to_rgb8())?;
            }
            MapFile::Vertices(k) => {
                let (metric, values) = &panel.vertex_maps[*k];
                let mut text = format!("vertex,{}\n", metric.column());
                for (i, v) in values.iter().enumerate() {
                    text.push_str(&format!("{i},{v:.6}\n"));
                }
                tmqa_io::atomic_write_bytes(path, text.as_bytes())
                    .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
            }
        }
    }
    Ok(())
}

fn score_manifest(metric: &Metric, path: &Path, args: &Args) -> anyhow::Result<()> {
    if !path.is_file() {
        return Err(anyhow::anyhow!("{}: no such manifest file", path.display()).context(BadInput));
    }
    let shard = scheduler_shard(args.shard, args.shards);
    if let Some(dir) = &args.save_renders {
        match manifest::prepare_renders_folder(dir) {
            Err(e @ tmqa_pipeline::PipelineError::Input(_)) => {
                return Err(anyhow::anyhow!("--save-renders {e}").context(Usage))
            }
            other => other?,
        }
    }
    let renderer = args.lighting.renderer(CONDITIONS.msaa_samples)?;
    let bar = progress::bar(0, "scoring");
    let options = manifest::Options {
        views: args.view_set(),
        rule: metric.patch_rule(args.min_coverage, args.metrics.is_some()),
        with_measures: args.metrics.is_some(),
        panel: args.panel().to_vec(),
        cache_references: !args.no_reference_cache,
        save_renders: args.save_renders.clone(),
        shard,
    };
    let start = Instant::now();
    let summary = manifest::score_manifest(metric, &renderer, path, options, &|done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    let wall_s = start.elapsed().as_secs_f64();
    let (failures, rows) = manifest_gate(args, &summary.results)?;
    let verdict = gate_result(&failures, rows);
    if args.json {
        let mut out = json!({"summary": summary, "wall_s": wall_s, "model": metric.model, "backend": metric.backend_name()});
        if let Some(lighting) = args.lighting.record()? {
            out["lighting"] = json!(lighting);
        }
        if args.fail_below.is_some() || args.fail_above.is_some() {
            out["gate"] = json!({"fail_below": args.fail_below, "fail_above": args.fail_above, "passed": failures.is_empty(), "failures": failures});
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "scored {} stimuli ({} already done) in {wall_s:.1} s with {} {} on {}: {}",
            summary.scored,
            summary.already_done,
            metric.model.name,
            metric.model.version,
            metric.backend_name(),
            summary.results.display()
        );
    }
    verdict
}

/// The quality gate over every row of a scores table: the failures and the number of rows.
fn manifest_gate(args: &Args, results: &Path) -> anyhow::Result<(Vec<String>, usize)> {
    if args.fail_below.is_none() && args.fail_above.is_none() {
        return Ok((Vec::new(), 0));
    }
    let table = tmqa_io::table::Table::read(results).context(BadInput)?;
    let [stimulus, score, mos] = table
        .columns(["stimulus", "score", "mos"])
        .context(BadInput)?;
    let mut failures = Vec::new();
    for (i, row) in table.rows.iter().enumerate() {
        let value = table.number(i, score).context(BadInput)?;
        let predicted = row[mos].trim().parse::<f64>().ok();
        let why = gate(args, row[stimulus].trim(), value, predicted);
        if !why.is_empty() {
            failures.push(why.join(", "));
        }
    }
    Ok((failures, table.rows.len()))
}

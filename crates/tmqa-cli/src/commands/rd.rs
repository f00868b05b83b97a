//! `tmqa rd`: rate-quality curves of a source's stimuli (the built-in distortion grid, files
//! the user's encoders wrote), their Pareto fronts and the Bjontegaard delta between two
//! series (the work is in `tmqa_rd`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::anyhow;
use clap::ArgAction;
use serde_json::json;
use tmqa_distort::dataset::Source;
use tmqa_pipeline::panel::PanelList;
use tmqa_pipeline::stimulus::ViewSet;
use tmqa_rd::bd::{Method, MIN_POINTS};
use tmqa_rd::scoring::Scorer;
use tmqa_rd::{stimuli, RdError};
use tmqa_render::Renderer;

use super::dataset::GridArgs;
use super::distort::source_model_name;
use super::options::{panel_metric_names, MetricArgs, ViewsArgs};
use super::outputs::Inputs;
use super::{common, progress};
use crate::exit::{BadInput, Usage};

#[derive(clap::Args)]
#[command(
    after_help = "Sizes: the grid's stimuli count their Draco bitstream and JPEG texture \
(as `tmqa dataset`'s manifest); an encoded file counts every file its mesh is read from (a GLB: itself; \
a glTF or OBJ: also its buffers, material library and textures). Quality: the predicted MOS of the model \
(1..5). --bd A,B prints the Bjontegaard delta of B against the anchor A on their Pareto fronts: BD-rate, \
the mean size change in percent at equal MOS (negative: B is smaller), and BD-quality, the mean MOS change \
at equal size. Example: tmqa rd model.obj -o rd/ --grid draco --lod 1 --qp 7,8,9,10,11 --qt 10 --ts 2048 \
--tq 90 --encoded gltfpack a.glb b.glb c.glb d.glb --bd draco,gltfpack"
)]
pub struct Args {
    /// The source mesh every stimulus is scored against (OBJ or glTF)
    source: PathBuf,
    /// Output folder: rd.csv, rd.png, and the grid's stimuli under grid/
    #[arg(short, long)]
    output: PathBuf,
    /// Include the built-in distortion grid as a series of this name; its levels are --lod, --qp, --qt, --ts, --tq (the paper's for those not given)
    #[arg(long, value_name = "SERIES")]
    grid: Option<String>,
    #[command(flatten)]
    levels: GridArgs,
    #[command(flatten)]
    encoded: EncodedSeries,
    /// A CSV of stimuli with `series` and `file` columns (files relative to the CSV's folder)
    #[arg(long, value_name = "LIST.csv")]
    list: Option<PathBuf>,
    /// Bjontegaard delta of series B against the anchor series A, on their Pareto fronts (each needs 4 points)
    #[arg(long, value_name = "A,B")]
    bd: Option<String>,
    /// How --bd interpolates: cubic (VCEG-M33's least-squares cubic) or pchip (piecewise cubic Hermite)
    #[arg(long, value_enum, default_value_t = BdMethod::Cubic)]
    bd_method: BdMethod,
    #[command(flatten)]
    views: ViewsArgs,
    /// `--model` and `--backend`.
    #[command(flatten)]
    model: MetricArgs,
    /// Print JSON: the points, each series' Pareto front, the delta, the files written, timings
    #[arg(long)]
    json: bool,
    #[arg(long, value_name = "LIST", help = format!("Also compute these metrics of the comparison panel for every point (columns of rd.csv, fields of the JSON points): {}", panel_metric_names()))]
    metrics: Option<PanelList>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BdMethod {
    Cubic,
    Pchip,
}

/// Marks the errors the user's input caused (exit code 3) and bad usage (2).
pub(crate) fn rd_error(err: RdError) -> anyhow::Error {
    let (usage, bad_input) = (err.is_usage(), err.is_bad_input());
    let err = anyhow::Error::new(err);
    if usage {
        err.context(Usage)
    } else if bad_input {
        err.context(BadInput)
    } else {
        err
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let start = Instant::now();
    if args.grid.is_none() && args.levels.any_given() {
        return Err(anyhow!(
            "--lod, --qp, --qt, --ts and --tq choose the levels of --grid; add --grid SERIES"
        )
        .context(Usage));
    }
    let bd = args
        .bd
        .as_deref()
        .map(|spec| match spec.split_once(',') {
            Some((a, b)) if !a.is_empty() && !b.is_empty() && a != b => {
                Ok((a.to_owned(), b.to_owned()))
            }
            _ => Err(anyhow!("--bd {spec:?}: give two different series as A,B").context(Usage)),
        })
        .transpose()?;
    // Every encoded stimulus is checked before any work.
    let mut encoded = Vec::new();
    for (series, files) in &args.encoded.0 {
        encoded.extend(stimuli::encoded(series, files).map_err(rd_error)?);
    }
    if let Some(list) = &args.list {
        encoded.extend(stimuli::from_list(list).map_err(rd_error)?);
    }
    if encoded.is_empty() && args.grid.is_none() {
        return Err(anyhow!(
            "nothing to score: give --grid SERIES, --encoded SERIES FILE..., or --list LIST.csv"
        )
        .context(Usage));
    }
    let mut names: Vec<&str> = encoded.iter().map(|s| s.series.as_str()).collect();
    names.extend(args.grid.as_deref());
    if let Some((a, b)) = &bd {
        if let Some(unknown) = [a, b].into_iter().find(|n| !names.contains(&n.as_str())) {
            return Err(anyhow!(
                "--bd: no series {unknown:?} (series: {})",
                dedup(&names).join(", ")
            )
            .context(Usage));
        }
        for name in [a, b] {
            let stimuli = if args.grid.as_ref() == Some(name) {
                args.levels.levels().without_repeats().len()
            } else {
                names.iter().filter(|n| **n == name).count()
            };
            if stimuli < MIN_POINTS {
                return Err(anyhow!("--bd: series {name} has {stimuli} stimuli; the Bjontegaard delta needs at least {MIN_POINTS} on its Pareto front").context(BadInput));
            }
        }
    }
    let source_mesh = common::load_mesh(&args.source, false)?;
    let (csv_path, plot_path) = (args.output.join("rd.csv"), args.output.join("rd.png"));
    let mut inputs = Inputs::new(
        std::iter::once(args.source.as_path())
            .chain(args.list.as_deref())
            .chain(encoded.iter().map(|s| s.file.as_path())),
    );
    inputs.add_mesh(&source_mesh);
    inputs.check_all([csv_path.as_path(), plot_path.as_path()])?;

    let metric = args.model.load()?;
    if metric.model.mos.is_none() {
        return Err(anyhow!(
            "model {} predicts no MOS; rate-quality curves need one (tmqa-fused, graphics-lpips)",
            metric.model.name
        )
        .context(Usage));
    }
    let renderer = Renderer::new()?;
    std::fs::create_dir_all(&args.output)
        .map_err(|e| anyhow!("creating {}: {e}", args.output.display()))?;

    let mut all = Vec::new();
    let mut grid_s = 0.0;
    if let Some(series) = &args.grid {
        let made = Instant::now();
        let levels = args.levels.levels();
        let bar = progress::bar(levels.without_repeats().len() as u64, "grid");
        let source = Source {
            name: source_model_name(&args.source),
            mesh: source_mesh.clone(),
        };
        all.extend(
            stimuli::grid(source, series, &args.output.join("grid"), &levels, &|n| {
                bar.inc(n as u64)
            })
            .map_err(rd_error)?,
        );
        bar.finish_and_clear();
        grid_s = made.elapsed().as_secs_f64();
    }
    all.extend(encoded);

    let scoring = Instant::now();
    let bar = progress::bar(all.len() as u64, "scoring");
    let scorer = Scorer {
        metric: &metric,
        renderer: &renderer,
        views: args.views.view_set(ViewSet::Main),
        rule: metric.patch_rule(None, false),
        panel: args.metrics.clone().unwrap_or_default().0,
    };
    let scored = scorer
        .score(&source_mesh, &all, &|| bar.inc(1))
        .map_err(rd_error)?;
    bar.finish_and_clear();
    // The encoded stimuli's own files (an OBJ's textures, a glTF's buffers) are known once
    // they are read: checked again before anything is written.
    inputs.add_files(scored.files_read);
    inputs.check_all([csv_path.as_path(), plot_path.as_path()])?;
    let points = scored.points;
    let scoring_s = scoring.elapsed().as_secs_f64();

    let series = tmqa_rd::series(&points);
    tmqa_rd::write(&csv_path, tmqa_rd::csv(&points).as_bytes()).map_err(rd_error)?;
    let name = args
        .source
        .file_name()
        .unwrap_or_default()
        .to_string_lossy();
    let title = format!("{name}: predicted MOS against size");
    tmqa_rd::chart::plot(&plot_path, &points, &series, &title)
        .map_err(|e| anyhow!("cannot write {}: {e}", plot_path.display()))?;
    let method = match args.bd_method {
        BdMethod::Cubic => Method::Cubic,
        BdMethod::Pchip => Method::Pchip,
    };
    let report = bd
        .map(|(a, b)| tmqa_rd::bd_report(&points, &series, &a, &b, method))
        .transpose()
        .map_err(|e| match e {
            RdError::Input(message) => {
                let written = format!(
                    "{} and {} are written",
                    csv_path.display(),
                    plot_path.display()
                );
                rd_error(RdError::Input(format!("{message} ({written})")))
            }
            other => rd_error(other),
        })?;
    let wall_s = start.elapsed().as_secs_f64();

    if args.json {
        let out = json!({
            "points": points,
            "series": series,
            "bd": report,
            "csv": csv_path,
            "plot": plot_path,
            "model": metric.model,
            "backend": metric.backend_name(),
            "timings": {"grid_s": grid_s, "scoring_s": scoring_s, "wall_s": wall_s},
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    for s in &series {
        println!(
            "{}: {} stimuli, {} on the Pareto front",
            s.name,
            s.points.len(),
            s.front.len()
        );
        for &i in &s.front {
            println!(
                "  {:>10} bytes  MOS {:.2}  {}",
                points[i].bytes, points[i].mos, points[i].file
            );
        }
    }
    if let Some(r) = &report {
        let d = &r.delta;
        match (d.rate_percent, d.quality_overlap) {
            (Some(rate), Some((low, high))) => println!(
                "BD-rate of {} against {} ({:?}): {rate:+.2}% bytes at equal MOS (over MOS {low:.2}..{high:.2})",
                r.test, r.anchor, r.method
            ),
            _ => println!("BD-rate: n/a (the fronts do not overlap in MOS)"),
        }
        match (d.quality, d.log_bytes_overlap) {
            (Some(quality), Some((low, high))) => println!(
                "BD-quality of {} against {}: {quality:+.3} MOS at equal size (over {:.0}..{:.0} bytes)",
                r.test, r.anchor, 10f64.powf(low), 10f64.powf(high)
            ),
            _ => println!("BD-quality: n/a (the fronts do not overlap in size)"),
        }
    }
    println!(
        "wrote {} and {} ({} stimuli scored in {scoring_s:.1} s with {} {}; {wall_s:.1} s in all)",
        csv_path.display(),
        plot_path.display(),
        points.len(),
        metric.model.name,
        metric.model.version
    );
    Ok(())
}

/// `--encoded SERIES FILE...`, repeated: each occurrence is one series. Clap's derive
/// flattens the values of repeated multi-value options, so the occurrences are read from
/// the matches by hand.
#[derive(Default)]
struct EncodedSeries(Vec<(String, Vec<PathBuf>)>);

const ENCODED: &str = "encoded";

impl clap::FromArgMatches for EncodedSeries {
    fn from_arg_matches(matches: &clap::ArgMatches) -> Result<Self, clap::Error> {
        let series = matches
            .get_occurrences::<String>(ENCODED)
            .into_iter()
            .flatten()
            .map(|mut values| {
                let name = values.next().cloned().unwrap_or_default();
                (name, values.map(PathBuf::from).collect())
            })
            .collect();
        Ok(EncodedSeries(series))
    }

    fn update_from_arg_matches(&mut self, matches: &clap::ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(matches)?;
        Ok(())
    }
}

impl clap::Args for EncodedSeries {
    fn augment_args(command: clap::Command) -> clap::Command {
        command.arg(
            clap::Arg::new(ENCODED)
                .long(ENCODED)
                .num_args(2..)
                .value_names(["SERIES", "FILE"])
                .action(ArgAction::Append)
                .help("A series of files your encoder wrote: its name, then the files (repeat for more series)"),
        )
    }

    fn augment_args_for_update(command: clap::Command) -> clap::Command {
        Self::augment_args(command)
    }
}

/// `names` with each name once, in order.
fn dedup<'a>(names: &[&'a str]) -> Vec<&'a str> {
    let mut kept: Vec<&str> = Vec::new();
    for &n in names {
        if !kept.contains(&n) {
            kept.push(n);
        }
    }
    kept
}

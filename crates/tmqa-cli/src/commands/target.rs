//! `tmqa target`: the smallest output of an encoder whose predicted MOS (or score) meets a
//! target, or the best under a byte budget (the search is `tmqa_rd::target`'s; the
//! encoders `tmqa_rd::encoders`'s; docs/target.md).

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use serde_json::json;
use tmqa_metric::model::impairment_label;
use tmqa_pipeline::stimulus::ViewSet;
use tmqa_rd::encoders::{find_tool, Draco, Gltfpack, Tmqa};
use tmqa_rd::target::{self, Encoder, Goal, Judge, Outcome};
use tmqa_render::Renderer;

use super::options::{MetricArgs, ViewsArgs};
use super::outputs::Inputs;
use super::{common, progress};
use crate::commands::rd::rd_error;
use crate::exit::{QualityGate, Usage};

/// The default margin of `--mos`, in MOS units: the precision of a MOS the study measures
/// (docs/target.md: simulated studies of 45 participants recover the true MOS to an RMSE
/// of 0.08-0.09 after screening), so that a file chosen at the target is not one a study
/// could not tell from below it.
const DEFAULT_MOS_MARGIN: f64 = 0.1;

#[derive(clap::Args)]
#[command(
    group(clap::ArgGroup::new("goal").required(true).args(["mos", "score", "max_bytes"])),
    after_help = "Search (docs/target.md): each axis of the encoder is bisected alone for its most compressed \
level that meets the target, then the diagonal to those limits, then a local search among the neighbours \
(one axis one level further, or that and another one back) in order of size, skipping a neighbour at least \
as compressed as one known to fail. The reference is rendered and featured once. A file meets --mos X when \
its predicted MOS is at least X + margin (default margin 0.1). Exit 5 when no setting meets the target \
(nothing is written). Example: tmqa target model.obj --mos 4.5 --encoder gltfpack -o model.glb"
)]
pub struct Args {
    /// The source mesh (OBJ or glTF): what every output is scored against
    source: PathBuf,
    /// The output file (GLB); never one of the inputs
    #[arg(short, long)]
    output: PathBuf,
    /// The smallest output whose predicted MOS (1..5) is at least this plus the margin
    #[arg(long, value_parser = mos_value)]
    mos: Option<f64>,
    /// The smallest output whose score (the distance, lower is better) is at most this minus the margin
    #[arg(long, value_parser = non_negative)]
    score: Option<f64>,
    /// The best predicted MOS (or score) of an output of at most this many bytes
    #[arg(long, value_name = "BYTES")]
    max_bytes: Option<u64>,
    /// How far past the target a file must be, in the target's units [default: 0.1 for --mos, 0 for --score]
    #[arg(long, value_parser = non_negative)]
    margin: Option<f64>,
    /// The encoder whose settings are searched
    #[arg(long, value_enum, default_value_t = EncoderChoice::Tmqa)]
    encoder: EncoderChoice,
    /// Folder holding gltfpack / gltf-transform (default: the PATH, then where scripts/gltf-tools installs them)
    #[arg(long, value_name = "DIR")]
    tools: Option<PathBuf>,
    /// Score every setting of the encoder's grid instead of searching (to check the search), writing each
    /// setting's bytes, score and MOS to this CSV; the output is the smallest that meets the target
    #[arg(long, value_name = "GRID.csv")]
    exhaustive: Option<PathBuf>,
    #[command(flatten)]
    views: ViewsArgs,
    /// `--model` and `--backend`.
    #[command(flatten)]
    model: MetricArgs,
    /// Print JSON: the goal, the chosen settings with bytes, score and MOS, the counts, every scored setting
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum EncoderChoice {
    /// tmqa's distortions: levels of detail, position and UV bits, texture size, JPEG quality
    Tmqa,
    /// gltfpack -cc with -si, -vp, -vt
    Gltfpack,
    /// gltf-transform simplify --ratio, then gltf-transform draco with position and texture coordinate bits
    Draco,
}

fn mos_value(value: &str) -> Result<f64, String> {
    let x: f64 = value.parse().map_err(|e| format!("{e}"))?;
    if (1.0..=5.0).contains(&x) {
        Ok(x)
    } else {
        Err(format!("{value} is not a MOS on the 1..5 scale"))
    }
}

fn non_negative(value: &str) -> Result<f64, String> {
    let x: f64 = value.parse().map_err(|e| format!("{e}"))?;
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(format!("{value} is not a finite number >= 0"))
    }
}

impl Args {
    fn goal(&self) -> Goal {
        match (self.mos, self.score, self.max_bytes) {
            (Some(mos), _, _) => Goal::Mos {
                mos,
                margin: self.margin.unwrap_or(DEFAULT_MOS_MARGIN),
            },
            (_, Some(score), _) => Goal::Score {
                score,
                margin: self.margin.unwrap_or(0.0),
            },
            (_, _, Some(bytes)) => Goal::MaxBytes { bytes },
            _ => unreachable!("clap requires one of the goal's options"),
        }
    }
}

/// A folder beside the output for the encoded candidates, removed when dropped (on error too).
struct WorkDir(PathBuf);

impl WorkDir {
    fn new(output: &Path) -> anyhow::Result<Self> {
        let parent = output
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = output
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let dir = parent.join(format!(".{name}.tmqa-target-{}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .map_err(|e| anyhow!("cannot create {}: {e}", dir.display()))?;
        Ok(Self(dir))
    }
}

impl Drop for WorkDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.margin.is_some() && args.max_bytes.is_some() {
        return Err(
            anyhow!("--margin applies to --mos and --score, not --max-bytes").context(Usage),
        );
    }
    let source = common::load_mesh(&args.source, false)?;
    let mut inputs = Inputs::new([args.source.as_path()]);
    inputs.add_mesh(&source);
    inputs.check_all(std::iter::once(args.output.as_path()).chain(args.exhaustive.as_deref()))?;
    let tools = args.tools.as_deref();
    let program = match args.encoder {
        EncoderChoice::Tmqa => None,
        EncoderChoice::Gltfpack => Some(find_tool("gltfpack", tools).map_err(rd_error)?),
        EncoderChoice::Draco => Some(find_tool("gltf-transform", tools).map_err(rd_error)?),
    };
    let metric = args.model.load()?;
    if metric.model.mos.is_none() && args.mos.is_some() {
        return Err(anyhow!(
            "model {} predicts no MOS: give --score instead of --mos",
            metric.model.name
        )
        .context(Usage));
    }
    if let Some(parent) = args.output.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| anyhow!("cannot create {}: {e}", parent.display()))?;
    }
    let work = WorkDir::new(&args.output)?;
    let encoder: Box<dyn Encoder> = match (args.encoder, program) {
        (EncoderChoice::Gltfpack, Some(p)) => Box::new(Gltfpack::new(p, &args.source)),
        (EncoderChoice::Draco, Some(p)) => {
            Box::new(Draco::new(p, &source, &work.0).map_err(rd_error)?)
        }
        _ => Box::new(Tmqa::new(&source)),
    };
    let renderer = Renderer::new()?;
    let views = args.views.view_set(ViewSet::Main);
    let rule = metric.patch_rule(None, false);
    let judge = Judge::new(&metric, &renderer, &source, views, rule).map_err(rd_error)?;
    let goal = args.goal();
    let (outcome, file) = match &args.exhaustive {
        None => target::search(encoder.as_ref(), &judge, goal, &work.0),
        Some(_) => {
            let total: usize = encoder.axes().iter().map(|a| a.levels.len()).product();
            let bar = progress::bar(total as u64, "grid");
            let done = target::exhaustive(encoder.as_ref(), &judge, goal, &work.0, &|k, _| {
                bar.set_position(k as u64)
            });
            bar.finish_and_clear();
            done
        }
    }
    .map_err(rd_error)?;
    if let Some(table) = &args.exhaustive {
        write_grid(table, encoder.as_ref(), &outcome)?;
    }
    let Some(file) = file else {
        let best = &outcome.best_quality;
        let what = match goal {
            Goal::MaxBytes { bytes } => format!(
                "no setting of {} fits {bytes} bytes (the smallest has {} bytes)",
                encoder.name(),
                outcome
                    .scored
                    .iter()
                    .map(|e| e.bytes)
                    .min()
                    .unwrap_or(best.bytes)
            ),
            _ => format!(
                "no setting of {} meets the target: its best quality, {}, scores {:.4}{}",
                encoder.name(),
                if best.flags.is_empty() {
                    "no option"
                } else {
                    &best.flags
                },
                best.score.unwrap_or(f64::NAN),
                best.mos
                    .map(|m| format!(" (MOS {m:.2})"))
                    .unwrap_or_default()
            ),
        };
        if args.json {
            println!(
                "{}",
                serde_json::to_string_pretty(&report(&args, encoder.as_ref(), goal, &outcome))?
            );
        }
        return Err(anyhow!("{what}; nothing written").context(QualityGate));
    };
    let bytes = std::fs::read(&file).map_err(|e| anyhow!("cannot read {}: {e}", file.display()))?;
    tmqa_io::atomic_write_bytes(&args.output, &bytes)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report(&args, encoder.as_ref(), goal, &outcome))?
        );
        return Ok(());
    }
    let chosen = outcome.chosen.as_ref().expect("a file is a chosen point");
    println!("encoder  {}", encoder.name());
    println!(
        "chosen   {}",
        if chosen.flags.is_empty() {
            "(no option)"
        } else {
            &chosen.flags
        }
    );
    println!(
        "bytes    {} ({:.1}% of the best-quality setting's {})",
        chosen.bytes,
        100.0 * chosen.bytes as f64 / outcome.best_quality.bytes as f64,
        outcome.best_quality.bytes
    );
    let score = chosen.score.unwrap_or(f64::NAN);
    match (chosen.mos, goal) {
        (Some(mos), Goal::Mos { mos: want, margin }) => println!(
            "mos      {mos:.3} ({}), target {want} + margin {margin} = {:.2}; score {score:.4}",
            impairment_label(mos),
            want + margin
        ),
        (Some(mos), _) => println!(
            "mos      {mos:.3} ({}); score {score:.4}",
            impairment_label(mos)
        ),
        (None, _) => println!("score    {score:.4}"),
    }
    println!(
        "searched {} encodes, {} evaluations in {:.1} s{}",
        outcome.encodes,
        outcome.evaluations,
        outcome.seconds,
        if args.exhaustive.is_some() {
            " (exhaustive)"
        } else {
            ""
        }
    );
    println!("wrote    {}", args.output.display());
    Ok(())
}

fn report(args: &Args, encoder: &dyn Encoder, goal: Goal, outcome: &Outcome) -> serde_json::Value {
    json!({
        "source": args.source,
        "encoder": encoder.name(),
        "axes": encoder.axes(),
        "goal": goal,
        "exhaustive": args.exhaustive.is_some(),
        "chosen": outcome.chosen,
        "output": outcome.chosen.as_ref().map(|_| &args.output),
        "best_quality": outcome.best_quality,
        "encodes": outcome.encodes,
        "evaluations": outcome.evaluations,
        "seconds": outcome.seconds,
        "scored": outcome.scored,
    })
}

/// The grid's table: one row per setting, its levels, bytes, score and MOS.
fn write_grid(path: &Path, encoder: &dyn Encoder, outcome: &Outcome) -> anyhow::Result<()> {
    let names: Vec<&str> = encoder.axes().iter().map(|a| a.name.as_str()).collect();
    let mut text = format!("{},flags,bytes,score,mos\n", names.join(","));
    for e in &outcome.scored {
        let levels: Vec<&str> = e.settings.iter().map(|(_, v)| v.as_str()).collect();
        text.push_str(&format!(
            "{},{},{},{},{}\n",
            levels.join(","),
            e.flags.replace(',', ";"),
            e.bytes,
            e.score.map_or(String::new(), |s| format!("{s:.6}")),
            e.mos.map_or(String::new(), |m| format!("{m:.6}"))
        ));
    }
    tmqa_io::atomic_write_bytes(path, text.as_bytes())
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
}

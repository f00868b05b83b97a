//! `tmqa merge`: puts the shards of an array job back together: the shard manifests of
//! `tmqa dataset --shard` into `manifest.csv`, the shard results of `tmqa score` into
//! `manifest_scores.csv`, each checked to hold every stimulus exactly once (the work is in
//! `tmqa_distort::dataset::merge_manifests` and `tmqa_pipeline::manifest::merge_scores`).

use std::path::PathBuf;

use serde_json::json;
use tmqa_distort::dataset::merge_manifests;
use tmqa_pipeline::manifest::merge_scores;

use super::distort::distort_error;
use crate::exit::BadInput;

#[derive(clap::Args)]
pub struct Args {
    /// Dataset root: holds manifest_shard<i>of<n>.csv and/or manifest_shard<i>of<n>_scores.csv
    pub root: PathBuf,
    /// Print what was merged as JSON
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !args.root.is_dir() {
        return Err(
            anyhow::anyhow!("{}: no such dataset root", args.root.display()).context(BadInput),
        );
    }
    let manifests = merge_manifests(&args.root).map_err(distort_error)?;
    let manifest = args.root.join(tmqa_conditions::dataset::STIMULI_TABLE);
    let scores = if manifest.is_file() {
        merge_scores(&manifest)?
    } else {
        None
    };
    if manifests.is_none() && scores.is_none() && !manifest.is_file() {
        return Err(anyhow::anyhow!("{}: no shard outputs to merge (manifest_shard<i>of<n>.csv, manifest_shard<i>of<n>_scores.csv)", args.root.display()).context(BadInput));
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"manifest": manifests, "scores": scores}))?
        );
        return Ok(());
    }
    if manifests.is_none() && scores.is_none() {
        println!(
            "nothing to merge: {} is whole (made and scored in one piece)",
            manifest.display()
        );
    }
    if let Some(m) = &manifests {
        println!(
            "merged {} grid shards: {} stimuli in {}",
            m.shards,
            m.stimuli,
            m.merged.display()
        );
    }
    if let Some(s) = &scores {
        println!(
            "merged {} score shards: {} scored stimuli in {}",
            s.shards,
            s.stimuli,
            s.merged.display()
        );
    }
    Ok(())
}

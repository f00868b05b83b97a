//! `tmqa playlists`: a selection split into playlists with golden units and training pairs
//! (paper section 4.4), as the playlist file the study platform reads.

use std::path::PathBuf;

use anyhow::Context;
use tmqa_study::playlists::{build, PlaylistOptions, PAPER_VIDEO};
use tmqa_study::select::read_selection;
use tmqa_study::write_playlist_file;

use super::outputs::Inputs;
use crate::exit::BadInput;

#[derive(clap::Args)]
#[command(
    after_help = "Each playlist gets one stimulus of every pseudo-MOS stratum (so all span the whole range \
with nearly the same distribution), each source at most twice (or ceil(size / sources) times when there are too \
few sources), and 3 golden units: a very poor and a very high quality stimulus from outside the selection, and \
one of its stimuli shown twice, never back to back. 5 training pairs of one source, outside the selection, one \
per DSIS level, come first. The file format: docs/study-formats.md.\n\nExample:\n  tmqa playlists selection.csv -o playlists.json"
)]
pub struct Args {
    /// The selection CSV of `tmqa select`
    selection: PathBuf,
    /// The playlist file to write
    #[arg(short, long)]
    output: PathBuf,
    /// Selected stimuli per playlist (the paper: 30)
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..=1000))]
    size: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Source of the training pairs (default: the one whose unselected stimuli come nearest the 5 levels)
    #[arg(long)]
    training_source: Option<String>,
    /// Print the summary as JSON
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    Inputs::new([args.selection.as_path()]).check(&args.output)?;
    let rows = read_selection(&args.selection)?;
    let options = PlaylistOptions {
        size: args.size as usize,
        seed: args.seed,
        video: PAPER_VIDEO,
        training_source: args.training_source.clone(),
    };
    let (file, report) = build(&rows, &options)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.selection.display()))
        .context(BadInput)?;
    write_playlist_file(&args.output, &file)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({"output": args.output, "videos": file.videos.len(), "report": report})
            )?
        );
        return Ok(());
    }
    println!(
        "{} playlists -> {} ({} videos)",
        report.playlists,
        args.output.display(),
        file.videos.len()
    );
    println!(
        "most stimuli of one source in a playlist: {} (limit {})",
        report.most_per_source, report.source_limit
    );
    println!(
        "largest Kolmogorov-Smirnov distance of a playlist's pseudo-MOS to the selection's: {:.4}",
        report.largest_ks
    );
    println!("training pairs from {}", report.training_source);
    Ok(())
}

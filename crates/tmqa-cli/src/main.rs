//! `tmqa`: one executable for textured mesh quality assessment. Each subcommand lives in
//! its own module under `commands/` and only parses arguments (the option groups several
//! share are in `commands/options.rs`), calls the library crates and prints; exit codes are in
//! `exit.rs`. The work itself is done in the libraries (docs/ARCHITECTURE.md), bottom up:
//!
//! - `tmqa-conditions`: the paper's fixed facts (render size, viewing conditions, patch
//!   rules, the ONNX model contract, the grid, the dataset layout), held to `contract/`;
//! - `tmqa-io`: atomic writes, locks, the CSV tables and the shards of batch jobs;
//! - `tmqa-draco`: Google's Draco bitstream (a stimulus's mesh size) and decoder;
//! - `tmqa-mesh`: the textured mesh, its OBJ and glTF readers and writers;
//! - `tmqa-render`: headless wgpu renders under the viewing conditions (`render`, `videos`);
//! - `tmqa-distort`: the paper's distortions and the stimulus grid (`distort`, `dataset`);
//! - `tmqa-plot`: charts and text drawn as PNG;
//! - `tmqa-metric`: patches, the ONNX model and its backends, the score and its MOS
//!   mapping, the image measures;
//! - `tmqa-hdrvdp` and `tmqa-cmdm`: the comparison panel's HDR-VDP-2 and CMDM;
//! - `tmqa-pipeline`: the chain mesh -> render -> score, of one pair or a whole stimuli table
//!   (`score`, `merge`, `characterize`, `demo`);
//! - `tmqa-study` and `tmqa-study-server`: the subjective study's logic and its rating
//!   platform (`select`, `playlists`, `mos`, `study`);
//! - `tmqa-rd`: rate-quality curves and the target search (`rd`, `target`);
//! - `tmqa-eval`: how well a metric predicts MOS (`evaluate`);
//! - `tmqa-analysis`: what matters in a scored table, the paper's section 6 (`analyze`).

mod commands;
mod embedded_onnxruntime;
mod exit;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "tmqa", version, about = "Textured mesh quality assessment: render, distort and score textured meshes", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a textured mesh headlessly to PNG under the paper's conditions (or other lighting and materials)
    Render(commands::render::Args),
    /// Write one distorted stimulus (simplification, Draco quantization, texture resampling and JPEG) with its size
    Distort(commands::distort::Args),
    /// Write the paper's grid of distorted stimuli (or a sub-grid) in the authors' layout, with a manifest
    Dataset(commands::dataset::Args),
    /// Perceptual score of a distorted mesh or image against its reference, or of a whole manifest
    Score(commands::score::Args),
    /// Merge the shards of an array job (dataset --shard, score --shard) into one manifest and one score file
    Merge(commands::merge::Args),
    /// Content characterisation of source models: SI_geo, SI_col, VAC and sizes
    Characterize(commands::characterize::Args),
    /// Distort a built-in model at increasing strengths and score it: no input needed
    Demo(commands::demo::Args),
    /// Choose the stimuli of a subjective study from a scored dataset (pseudo-MOS plane sampling)
    Select(commands::select::Args),
    /// Split a selection into playlists with golden units and training pairs
    Playlists(commands::playlists::Args),
    /// Render the turntable videos a playlist file needs
    Videos(commands::videos::Args),
    /// Screen participants and compute the MOS table from a study's ratings
    Mos(commands::mos::Args),
    /// The subjective study: serve the DSIS rating platform, export its ratings
    Study(commands::study::Args),
    /// Rate-quality curves of a source's stimuli (built-in grid or your encoders' files), Pareto fronts, Bjontegaard delta
    Rd(commands::rd::Args),
    /// How well each metric of a scores table predicts MOS, per fold: PLCC, SROCC, KROCC, RMSE, Krasula AUCs, figures
    Evaluate(commands::evaluate::Args),
    /// What matters in a scored table (paper section 6): ANOVA of the parameters, boxplots, interactions, content influence
    Analyze(commands::analyze::Args),
    /// The smallest output of an encoder (tmqa, gltfpack, Draco) that meets a predicted MOS, or the best within a byte budget
    Target(commands::target::Args),
}

fn main() -> std::process::ExitCode {
    // Mesa's implicit Vulkan layer "device_select" opens a Wayland connection while listing
    // devices and prints an XDG_RUNTIME_DIR error on headless machines; a headless renderer
    // has nothing to select. Set before any thread exists.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    // Rust ignores SIGPIPE, so a closed stdout (`| head -1`) made every println! panic; the
    // default action ends the process quietly, as a reader that stopped reading expects.
    #[cfg(unix)]
    // SAFETY: called before any thread exists; SIG_DFL is a valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    embedded_onnxruntime::register();
    // Large meshes are mapped rather than copied (a fifth of a 1M-face pair's CPU went to
    // copying its two files); this process owns its exit, so a file truncated under it can
    // end it with an error naming the file (docs/bad-input.md). Freed memory is kept from
    // the start: the loaders' temporaries as well as Lavapipe's frames.
    tmqa_io::mapped::map_large_files();
    tmqa_io::keep_freed_memory();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => commands::render::run(args),
        Command::Distort(args) => commands::distort::run(args),
        Command::Dataset(args) => commands::dataset::run(args),
        Command::Score(args) => commands::score::run(args),
        Command::Merge(args) => commands::merge::run(args),
        Command::Characterize(args) => commands::characterize::run(args),
        Command::Demo(args) => commands::demo::run(args),
        Command::Select(args) => commands::select::run(args),
        Command::Playlists(args) => commands::playlists::run(args),
        Command::Videos(args) => commands::videos::run(args),
        Command::Mos(args) => commands::mos::run(args),
        Command::Study(args) => commands::study::run(args),
        Command::Rd(args) => commands::rd::run(args),
        Command::Evaluate(args) => commands::evaluate::run(args),
        Command::Analyze(args) => commands::analyze::run(args),
        Command::Target(args) => commands::target::run(args),
    };
    exit::report(result)
}

//! `tmqa`: one executable for textured mesh quality assessment. Each subcommand lives in
//! its own module under `commands/` and only parses arguments, calls the library crates and
//! prints; the work itself is done in `tmqa-mesh`, `tmqa-distort`, `tmqa-render` and
//! `tmqa-metric`.

mod commands;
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
    /// Render a textured mesh headlessly (Lambertian, the paper's conditions) to PNG
    Render(commands::render::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => commands::render::run(args),
    };
    exit::report(result)
}

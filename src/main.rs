//! `rockdem` command-line interface.

use anyhow::Result;
use clap::{Parser, Subcommand};

/// rockdem: bonded-particle DEM for rock specimens (PFC-style linear parallel bond).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Time the engine on a specimen file: µs per particle-step and per-stage times.
    Bench(rockdem::bench::BenchArgs),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Bench(args) => rockdem::bench::run(&args),
    }
}

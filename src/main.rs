//! `rockdem` command-line interface.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use rockdem::run::{RunConfig, format_report, run_study};
use std::path::PathBuf;

/// rockdem: bonded-particle DEM for rock specimens (PFC-style linear parallel bond).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a lab study (triaxial or UCS at one or more confinements). Without CONFIG, runs the
    /// embedded default: the paper's GPM specimen at σ3 = 3, 6, 9 MPa.
    Run {
        /// Study config (TOML). Omit for the embedded default.
        config: Option<PathBuf>,
        /// Output folder [default: results/<name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an existing output folder (only once the new results are complete).
        #[arg(long)]
        overwrite: bool,
        /// Continue the tests of an interrupted run from their checkpoints (same config).
        #[arg(long)]
        resume: bool,
        /// Geometric scale of the specimen (overrides `specimen.scale`; e.g. 0.4 for a quick look).
        #[arg(long)]
        scale: Option<f64>,
        /// Threads (overrides `engine.threads`; 0 = all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress or report on the terminal.
        #[arg(long)]
        quiet: bool,
    },
    /// Print the embedded default config (a starting point for your own).
    DefaultConfig,
    /// Time the engine on a specimen file: µs per particle-step and per-stage times.
    Bench(rockdem::bench::BenchArgs),
    /// Write a YADE or LIGGGHTS input deck for a config and its specimen.
    Deck(rockdem::decks::DeckArgs),
    /// Run the same specimen in rockdem, YADE and LIGGGHTS and compare metric by metric.
    Crossval(rockdem::crossval::CrossvalArgs),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            config,
            out,
            overwrite,
            resume,
            scale,
            threads,
            quiet,
        } => {
            let mut cfg = match &config {
                Some(p) => {
                    RunConfig::read(p).with_context(|| format!("reading {}", p.display()))?
                }
                None => RunConfig::embedded_default(),
            };
            if let Some(s) = scale {
                cfg.specimen.scale = s;
            }
            if let Some(t) = threads {
                cfg.engine.threads = t;
            }
            let out = out.unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
            let res = run_study(&cfg, &out, overwrite || resume, resume, quiet)?;
            if !quiet {
                println!("{}", format_report(&res.summary));
                println!("results in {}", res.out_dir.display());
            }
            Ok(())
        }
        Command::DefaultConfig => {
            print!("{}", rockdem::run::DEFAULT_CONFIG);
            Ok(())
        }
        Command::Bench(args) => rockdem::bench::run(&args),
        Command::Deck(args) => rockdem::decks::deck_command(&args),
        Command::Crossval(args) => rockdem::crossval::run(&args),
    }
}

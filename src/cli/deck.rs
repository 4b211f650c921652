//! `rockdem deck`: its arguments and the call of [`crate::decks::write_deck`].

use crate::decks::{DeckEngine, DeckOptions, write_deck};
use anyhow::Result;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use std::path::PathBuf;

/// Arguments of `rockdem deck`.
#[derive(Debug, clap::Args)]
pub struct DeckArgs {
    /// Engine to write the deck for.
    #[arg(long, value_parser = deck_engine())]
    pub engine: DeckEngine,
    /// Study config (TOML): a `rockdem run` config, optionally with a `[crossval]` table whose
    /// `[crossval.yade]` / `[crossval.liggghts]` sub-tables set the deck options.
    pub config: PathBuf,
    /// Output folder (created; existing deck files in it are replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// Confining stress [MPa] (default: `crossval.sigma3_mpa`, else the first of `test.confining_mpa`).
    #[arg(long)]
    pub sigma3: Option<f64>,
    /// Geometric scale of the specimen (overrides `specimen.scale`).
    #[arg(long)]
    pub scale: Option<f64>,
    /// Deck name (default: the config's `name`).
    #[arg(long)]
    pub name: Option<String>,
    /// Load the specimen from this folder (spheres.csv + specimen.json, as written by
    /// `--write-specimen` or `rockdem run`) instead of the config's specimen.
    #[arg(long)]
    pub specimen: Option<PathBuf>,
    /// Also write the rockdem specimen folder (spheres.csv + specimen.json) to this folder.
    #[arg(long)]
    pub write_specimen: Option<PathBuf>,
}

/// `--engine` values: yade or liggghts.
fn deck_engine() -> impl TypedValueParser<Value = DeckEngine> {
    PossibleValuesParser::new([DeckEngine::Yade.name(), DeckEngine::Liggghts.name()])
        .map(|s| s.parse::<DeckEngine>().expect("a listed engine"))
}

/// `rockdem deck`.
pub fn run(args: &DeckArgs) -> Result<()> {
    let w = write_deck(&DeckOptions {
        engine: args.engine,
        config: args.config.clone(),
        out: args.out.clone(),
        sigma3_mpa: args.sigma3,
        scale: args.scale,
        name: args.name.clone(),
        specimen: args.specimen.clone(),
        write_specimen: args.write_specimen.clone(),
    })?;
    println!(
        "wrote {} deck `{}` ({} spheres, {} files) to {}\nrun it with: cd {} && {}",
        args.engine.name(),
        w.name,
        w.specimen.len(),
        w.deck.files.len(),
        args.out.display(),
        args.out.display(),
        w.deck.command_line()
    );
    Ok(())
}

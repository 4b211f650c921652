//! `rockdem crossval`: its arguments, the executor for YADE and LIGGGHTS, and the call of
//! [`crate::report::crossval`].

use crate::decks::EngineName;
use crate::report::crossval::{CrossvalOptions, format_report};
use anyhow::Result;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use std::path::PathBuf;

/// Arguments of `rockdem crossval`.
#[derive(Debug, clap::Args)]
pub struct CrossvalArgs {
    /// Study config (TOML): a `rockdem run` config plus an optional `[crossval]` table.
    pub config: PathBuf,
    /// Engines to run, comma separated (default: `crossval.engines`, else all three).
    #[arg(long, value_delimiter = ',', value_parser = engine_name())]
    pub engines: Option<Vec<EngineName>>,
    /// Output folder [default: results/<name>-crossval].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Geometric scale of the specimen (overrides `specimen.scale`; e.g. 0.5 for a quick check).
    #[arg(long, value_parser = crate::cli::args::scale)]
    pub scale: Option<f64>,
    /// Confining stress [MPa] (overrides `crossval.sigma3_mpa`).
    #[arg(long, value_parser = crate::cli::args::sigma3)]
    pub sigma3: Option<f64>,
    /// Runs at once (overrides `crossval.jobs`; 0 = all cores).
    #[arg(long, value_parser = crate::cli::args::workers)]
    pub jobs: Option<usize>,
    /// Exit with an error when a comparison fails or an engine did not run.
    #[arg(long)]
    pub strict: bool,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Where YADE and LIGGGHTS run (this machine, or Slurm tasks); rockdem's own runs stay here.
    #[command(flatten)]
    pub executor: crate::cli::executor::ExecutorArgs,
}

/// `--engines` values: rockdem, yade, liggghts.
fn engine_name() -> impl TypedValueParser<Value = EngineName> {
    PossibleValuesParser::new(EngineName::ALL.map(EngineName::name))
        .map(|s| s.parse::<EngineName>().expect("a listed engine"))
}

/// `rockdem crossval`.
pub fn run(args: &CrossvalArgs) -> Result<()> {
    let plan = CrossvalOptions {
        config: args.config.clone(),
        engines: args.engines.clone(),
        out: args.out.clone(),
        scale: args.scale,
        sigma3_mpa: args.sigma3,
        jobs: args.jobs,
        quiet: args.quiet,
    }
    .plan()?;
    let executor = args.executor.build(&plan.out)?;
    let report = plan.run(executor)?;
    print!("{}", format_report(&report));
    if args.strict {
        report.check_strict()?;
    }
    Ok(())
}

//! `rockdem reproduce`: its flags, turned into [`crate::report::reproduce::ReproduceOptions`] and
//! an executor.

use crate::exec::Executor;
use crate::report::reproduce::{self, ReproduceOptions};
use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `rockdem reproduce`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ReproduceArgs {
    /// Reduced study for CI: specimens at scale 0.35 (a few hundred particles), 3 points per
    /// sweep, HPM baseline at 3 MPa only, looser calibration; a few minutes on 2 cores.
    #[arg(long)]
    pub quick: bool,
    /// Report folder [default: results/reproduce, or results/reproduce-quick with --quick].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Instead of running, write every run as a job file (RunConfig TOML) plus manifest.json and
    /// a Slurm array script into this folder.
    #[arg(long, conflicts_with = "gather")]
    pub jobs: Option<PathBuf>,
    /// Build the report from the results of a folder written by --jobs (or re-render the report
    /// of an earlier local run from its results.json and runs/, into --out, default DIR.rerendered).
    #[arg(long)]
    pub gather: Option<PathBuf>,
    /// Runs at a time (0 = all cores); each run uses one engine thread.
    #[arg(long, default_value_t = 0, value_parser = crate::cli::args::workers)]
    pub threads: usize,
    /// Points per sweep, evenly spaced over each range (default 5, or 3 with --quick).
    #[arg(long, value_parser = crate::cli::args::sweep_points)]
    pub points: Option<usize>,
    /// Scale and loading rate of every run (instead of the mode's scale, 1.0 or 0.35 with
    /// --quick, and the shipped configs' 2 /s); the report states both and the command.
    #[command(flatten)]
    pub overrides: crate::cli::lab::RunOverrides,
    /// Replace an existing report folder (only once the new one is complete).
    #[arg(long)]
    pub overwrite: bool,
    /// Where the runs go. With `slurm`, the runs are written as with --jobs into `<out>.jobs`,
    /// submitted as one job array, waited for, and gathered into the report (as --gather: the
    /// c̄ calibration is the fixed grid of --jobs).
    #[command(flatten)]
    pub executor: crate::cli::executor::ExecutorArgs,
    /// No progress display.
    #[arg(long)]
    pub quiet: bool,
}

impl ReproduceArgs {
    /// The library's options.
    pub fn options(&self) -> ReproduceOptions {
        ReproduceOptions {
            quick: self.quick,
            out: self.out.clone(),
            jobs: self.jobs.clone(),
            gather: self.gather.clone(),
            threads: self.threads,
            points: self.points,
            overrides: self.overrides.values(),
            overwrite: self.overwrite,
            quiet: self.quiet,
        }
    }
}

/// Run `rockdem reproduce` (a gathered report needs no executor).
pub fn run(args: &ReproduceArgs) -> Result<()> {
    let opts = args.options();
    let executor = if opts.gather.is_some() {
        Executor::local()
    } else {
        args.executor.build(&opts.executor_dir())?
    };
    Ok(reproduce::run(&opts, executor)?)
}

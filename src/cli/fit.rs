//! `rockdem fit PLAN.toml`: the command-line side of [`crate::fit::plan`].

use crate::fit::plan::schema::Plan;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

/// `rockdem fit` arguments.
#[derive(Debug, Clone, Args)]
pub struct FitArgs {
    /// Calibration plan (TOML): models, parameters with bounds, targets, packings, budget.
    pub plan: PathBuf,
    /// Output folder [default: results/<plan name>-fit]. Re-running the same plan into the same
    /// folder reads every finished run back from its cache (resume).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override `search.evaluations`.
    #[arg(long, value_parser = crate::cli::args::budget)]
    pub evaluations: Option<usize>,
    /// Override `search.minutes` (wall clock of the search).
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Parallel runs (0 = all cores).
    #[arg(long, default_value_t = 0, value_parser = crate::cli::args::workers)]
    pub jobs: usize,
    /// After the search, re-run the winner on every packing at this scale (1 = full size) and
    /// report the transfer error.
    #[arg(long, value_parser = crate::cli::args::scale)]
    pub check_scale: Option<f64>,
    /// Target ids the check runs (comma separated; default: every target).
    #[arg(long, value_delimiter = ',')]
    pub check_targets: Vec<String>,
    /// No progress display.
    #[arg(long)]
    pub quiet: bool,
    /// Where the runs go (this machine or a Slurm cluster).
    #[command(flatten)]
    pub executor: crate::cli::executor::ExecutorArgs,
}

/// `rockdem fit`.
pub fn fit_command(a: &FitArgs) -> Result<()> {
    let mut plan = Plan::read(&a.plan)?;
    if let Some(n) = a.evaluations {
        plan.plan.search.evaluations = n;
    }
    if let Some(m) = a.minutes {
        if !(m > 0.0 && m <= 100_000.0) {
            anyhow::bail!("--minutes {m}: allowed (0, 100000]");
        }
        plan.plan.search.minutes = m;
    }
    let plan = plan
        .plan
        .clone()
        .resolve(a.plan.parent().unwrap_or(std::path::Path::new(".")))?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}-fit", plan.plan.name)));
    crate::lab::run_dir::claim_folder(&out, "fit", &plan.plan.name)?;
    if a.check_scale.is_none() && !a.check_targets.is_empty() {
        anyhow::bail!("--check-targets needs --check-scale");
    }
    let check = a.check_scale.map(|s| (s, a.check_targets.as_slice()));
    let executor = a.executor.build(&out)?;
    let r = crate::fit::plan::run_fit_on(&plan, &out, a.jobs, check, a.quiet, executor)?;
    let command = format!(
        "rockdem fit {}{}{}{}",
        a.plan.display(),
        a.evaluations
            .map(|n| format!(" --evaluations {n}"))
            .unwrap_or_default(),
        a.minutes
            .map(|m| format!(" --minutes {m}"))
            .unwrap_or_default(),
        a.check_scale
            .map(|s| format!(" --check-scale {s}"))
            .unwrap_or_default(),
    ) + &if a.check_targets.is_empty() {
        String::new()
    } else {
        format!(" --check-targets {}", a.check_targets.join(","))
    };
    let written = crate::fit::plan::report::write(&plan, &r, &out, &command, &a.plan)?;
    if !a.quiet {
        print!("{}", crate::fit::plan::report::summary_text(&plan, &r));
        for w in written {
            println!("wrote {}", w.display());
        }
    }
    Ok(())
}

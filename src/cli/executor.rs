//! The executor options of every command that runs many simulations: `--executor` and the Slurm
//! settings, from flags or from the `[slurm]` table of `--executor-config FILE` (flags win).

use crate::bail;
use crate::error::Result;
use crate::exec::{Executor, ExecutorKind, Slurm, SlurmOptions};
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `--executor` and the Slurm settings.
#[derive(Debug, Clone, Default, Args)]
pub struct ExecutorArgs {
    /// Where the runs go: `local` (this machine) or `slurm` (one job array per batch of runs).
    #[arg(long, value_enum, default_value = "local")]
    pub executor: ExecutorKindArg,
    /// Slurm settings file (TOML with a `[slurm]` table: partition, time_limit_min,
    /// cpus_per_task, sbatch_args, work_dir, rockdem, poll_seconds, report_seconds,
    /// batch_window_ms).
    #[arg(long)]
    pub executor_config: Option<PathBuf>,
    /// Slurm partition.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm time limit of each array task, in minutes.
    #[arg(long)]
    pub time_limit_min: Option<u32>,
    /// CPUs (and worker threads) of each array task.
    #[arg(long)]
    pub cpus_per_task: Option<u32>,
    /// A further sbatch argument (repeatable), e.g. --sbatch-arg=--mem=2G.
    #[arg(long, allow_hyphen_values = true)]
    pub sbatch_arg: Vec<String>,
    /// Shared folder for specimens, tasks and logs [default: <output folder>/slurm].
    #[arg(long)]
    pub slurm_dir: Option<PathBuf>,
}

/// `--executor` values.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ExecutorKindArg {
    /// This machine.
    #[default]
    Local,
    /// A Slurm cluster.
    Slurm,
}

impl ExecutorArgs {
    /// The kind asked for.
    pub fn kind(&self) -> ExecutorKind {
        match self.executor {
            ExecutorKindArg::Local => ExecutorKind::Local,
            ExecutorKindArg::Slurm => ExecutorKind::Slurm,
        }
    }

    /// The Slurm options: the file's, then the flags'. Validated.
    pub fn slurm_options(&self) -> Result<SlurmOptions> {
        let mut o = match &self.executor_config {
            Some(p) => SlurmOptions::read(p)?,
            None => SlurmOptions::default(),
        };
        if let Some(p) = &self.partition {
            o.partition = Some(p.clone());
        }
        if let Some(t) = self.time_limit_min {
            o.time_limit_min = Some(t);
        }
        if let Some(c) = self.cpus_per_task {
            o.cpus_per_task = c;
        }
        o.sbatch_args.extend(self.sbatch_arg.iter().cloned());
        if let Some(d) = &self.slurm_dir {
            o.work_dir = Some(d.clone());
        }
        o.validate()?;
        Ok(o)
    }

    /// Build the executor; a Slurm one works below `out/slurm` unless told otherwise. Slurm
    /// options given with `--executor local` are refused rather than ignored.
    pub fn build(&self, out: &Path) -> Result<Arc<Executor>> {
        match self.kind() {
            ExecutorKind::Local => {
                if self.executor_config.is_some()
                    || self.partition.is_some()
                    || self.time_limit_min.is_some()
                    || self.cpus_per_task.is_some()
                    || !self.sbatch_arg.is_empty()
                    || self.slurm_dir.is_some()
                {
                    bail!("Slurm options were given but --executor is local; add --executor slurm");
                }
                Ok(Executor::local())
            }
            ExecutorKind::Slurm => {
                let s = Slurm::new(self.slurm_options()?, &out.join("slurm"))?;
                Ok(Arc::new(Executor::Slurm(Box::new(s))))
            }
        }
    }
}

//! Executors: where the independent simulations of a command run.
//!
//! - **`local`** (the default): in this process, one thread per run, idle cores lent to the runs
//!   still going ([`crate::fit::evaluator::Evaluator`]); `sweep` runs its studies one after another.
//! - **`slurm`**: each batch of independent runs becomes one Slurm job array (`sbatch --array`,
//!   [`slurm`]). Every array task runs `rockdem worker TASK.json` ([`task`]) on a compute node
//!   and writes its result into the shared folder; the command waits for the array (polling
//!   `squeue`), retries a failed or timed-out task once, reads the results and goes on.
//!
//! **A batch** is the runs requested together: the confinements of one model, a CMA-ES
//! generation (its candidates are evaluated concurrently when the executor is remote), the
//! packings of a replication, the studies of a sweep. A request joins the open batch; the batch
//! is submitted once no request has joined it for [`SlurmOptions::batch_window_ms`].
//!
//! **Identity.** Both executors run the same function on the same inputs: a test task carries
//! the model config and the specimen folder (written with shortest round-trip floats, checked on
//! read by its hash, [`crate::lab::simulate::specimen_key`]); the engine gives the same bits for any
//! thread count. So a result does not depend on where it ran, and the results land in the same
//! content-addressed cache (`<key>.json`, keyed by [`crate::lab::simulate::run_key`]): a command run
//! again, locally or through Slurm, reuses every finished run.

pub mod process;
pub mod slurm;
pub mod task;

use crate::error::{Context, Result};
use crate::lab::genesis::Specimen;
use crate::lab::study::RunConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub use slurm::{Slurm, SlurmOptions};
pub use task::Task;

/// Where the runs of a command go.
pub enum Executor {
    /// This process.
    Local,
    /// A Slurm cluster, through a folder every node sees.
    Slurm(Box<Slurm>),
}

/// The `kind` of executor named by `--executor`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ExecutorKind {
    /// In this process.
    #[default]
    Local,
    /// Job arrays on a Slurm cluster.
    Slurm,
}

impl Executor {
    /// The local executor, shared.
    pub fn local() -> Arc<Self> {
        Arc::new(Self::Local)
    }

    /// True for the in-process executor.
    pub fn is_local(&self) -> bool {
        matches!(self, Self::Local)
    }

    /// `local` or `slurm`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Local => "local",
            Self::Slurm(_) => "slurm",
        }
    }

    /// How many evaluations a caller should request at once so that they form one batch: 1 for
    /// the local executor (its runs are already parallel inside one evaluation), `wanted` for a
    /// remote one.
    pub fn concurrency(&self, wanted: usize) -> usize {
        if self.is_local() { 1 } else { wanted.max(1) }
    }

    /// Run one test of `model` on `specimen` at σ3 = `sigma3_mpa` remotely; its result is written
    /// to `result` (a cache file) and read back. Returns `None` (and does nothing) for the local
    /// executor: the caller then runs the test itself.
    pub fn run_test(
        &self,
        specimen: &Specimen,
        model: &RunConfig,
        sigma3_mpa: f64,
        result: &Path,
    ) -> Result<Option<crate::lab::simulate::ModelTest>> {
        let Self::Slurm(s) = self else {
            return Ok(None);
        };
        let dir = s.specimen_dir(specimen)?;
        s.run(Task::Test {
            specimen: dir,
            specimen_key: format!("{:016x}", crate::lab::simulate::specimen_key(specimen)),
            model: Box::new(model.clone()),
            confining_mpa: sigma3_mpa,
            result: absolute(result)?,
        })?;
        let text = std::fs::read_to_string(result)
            .with_context(|| format!("reading the result {} of a remote run", result.display()))?;
        let t = serde_json::from_str(&text)
            .with_context(|| format!("the result {} of a remote run", result.display()))?;
        Ok(Some(t))
    }

    /// Run an external program remotely (see [`Task::Command`]); `None` for the local executor.
    /// Returns its exit code as text, or `timeout`.
    pub fn run_command(
        &self,
        argv: &[String],
        dir: &Path,
        log: &Path,
        timeout_s: f64,
    ) -> Result<Option<String>> {
        let Self::Slurm(s) = self else {
            return Ok(None);
        };
        let exit_code = absolute(&dir.join("exit_code"))?;
        s.run(Task::Command {
            argv: argv.to_vec(),
            dir: absolute(dir)?,
            log: absolute(log)?,
            exit_code: exit_code.clone(),
            timeout_s,
        })?;
        let code = std::fs::read_to_string(&exit_code)?;
        Ok(Some(code.trim().to_string()))
    }

    /// Run `rockdem run CONFIG --out OUT --resume` for every (config, out) pair remotely and
    /// wait for all of them (one job array). Returns `None` for the local executor (the caller
    /// runs them), else the studies that failed twice, each with its log.
    pub fn run_studies(&self, studies: &[(PathBuf, PathBuf)]) -> Result<Option<Vec<String>>> {
        match self {
            Self::Local => Ok(None),
            Self::Slurm(s) => {
                let tasks = studies
                    .iter()
                    .map(|(c, o)| {
                        Ok(Task::Study {
                            config: absolute(c)?,
                            out: absolute(o)?,
                        })
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(Some(s.run_all(tasks)?))
            }
        }
    }
}

/// `p` made absolute against the working directory (compute nodes may start elsewhere).
pub fn absolute(p: &Path) -> Result<PathBuf> {
    Ok(if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()?.join(p)
    })
}

/// Cores of this machine (at least 1).
pub fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

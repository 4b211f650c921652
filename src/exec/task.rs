//! One unit of remote work, as a JSON file, and the worker that runs it
//! (`rockdem worker TASK.json`, run by every task of a Slurm array).
//!
//! - **`test`**: one triaxial (or UCS) test of a model on a specimen folder, exactly as
//!   [`crate::lab::simulate::simulate_test`] runs it here, on `SLURM_CPUS_PER_TASK` threads (the engine
//!   gives the same bits for any thread count). The result (a [`crate::lab::simulate::ModelTest`]) is
//!   written atomically to the task's `result` path, a file of the shared run cache.
//! - **`study`**: `rockdem run CONFIG --out OUT --resume`: a finished results folder is kept, an
//!   interrupted one (a timed-out task leaves checkpoints) continues.
//! - **`command`**: an external program (YADE, LIGGGHTS on a deck) in its folder, stdout and
//!   stderr to its log, killed after `timeout_s`; its exit code (or `timeout`) is written to
//!   `exit_code`, whatever it was, so a failing engine is a result, not a lost task.
//!
//! A task's file name is the hash of its text, so the same task is written once.

use crate::bail;
use crate::error::{Context, Result};
use crate::lab::study::RunConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A unit of work for `rockdem worker`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Task {
    /// One test of `model` on the specimen folder at σ3.
    Test {
        /// Specimen folder ([`crate::lab::genesis::Specimen::write`]).
        specimen: PathBuf,
        /// Its hash ([`crate::lab::simulate::specimen_key`], hex): the worker checks it after reading.
        specimen_key: String,
        /// The model.
        model: Box<RunConfig>,
        /// σ3 [MPa] (0 = UCS).
        confining_mpa: f64,
        /// Where the result goes.
        result: PathBuf,
    },
    /// One `rockdem run` study.
    Study {
        /// Study config (TOML).
        config: PathBuf,
        /// Results folder.
        out: PathBuf,
    },
    /// An external program.
    Command {
        /// Program and arguments.
        argv: Vec<String>,
        /// Working folder.
        dir: PathBuf,
        /// Log file (stdout and stderr).
        log: PathBuf,
        /// File the exit code (or `timeout`) is written to.
        exit_code: PathBuf,
        /// Seconds before the program is killed.
        timeout_s: f64,
    },
}

impl Task {
    /// The file whose existence says the task is done.
    pub fn done_marker(&self) -> PathBuf {
        match self {
            Task::Test { result, .. } => result.clone(),
            Task::Study { out, .. } => out.join("summary.json"),
            Task::Command { exit_code, .. } => exit_code.clone(),
        }
    }

    /// A short name for messages.
    pub fn label(&self) -> String {
        match self {
            Task::Test {
                model,
                confining_mpa,
                ..
            } => format!("{} at sigma3 = {confining_mpa} MPa", model.name),
            Task::Study { config, .. } => format!("study {}", config.display()),
            Task::Command { argv, dir, .. } => {
                format!("`{}` in {}", argv.join(" "), dir.display())
            }
        }
    }

    /// Write the task into `dir` (named by the hash of its text); returns the file.
    pub fn write_into(&self, dir: &Path) -> Result<PathBuf> {
        let text = serde_json::to_string_pretty(self)?;
        let file = dir.join(format!(
            "{:016x}.json",
            crate::lab::study::fnv1a(text.as_bytes())
        ));
        if !file.is_file() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            crate::lab::specimen::write_atomic(&file, text.as_bytes())?;
        }
        Ok(file)
    }

    /// Read a task file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading task {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("task {}", path.display()))
    }
}

/// Threads a worker uses: `SLURM_CPUS_PER_TASK`, else 1.
fn worker_threads() -> usize {
    std::env::var("SLURM_CPUS_PER_TASK")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n: &usize| n >= 1)
        .unwrap_or(1)
}

/// Run the task in `path` (the body of `rockdem worker`).
pub fn run_task_file(path: &Path) -> Result<()> {
    let task = Task::read(path)?;
    let t0 = std::time::Instant::now();
    eprintln!(
        "rockdem worker: {} ({} thread(s))",
        task.label(),
        worker_threads()
    );
    match &task {
        Task::Test {
            specimen,
            specimen_key,
            model,
            confining_mpa,
            result,
        } => {
            let sp = crate::lab::genesis::Specimen::read(specimen)?;
            let key = format!("{:016x}", crate::lab::simulate::specimen_key(&sp));
            if &key != specimen_key {
                bail!(
                    "the specimen in {} hashes to {key}, the task expects {specimen_key}: the \
                     folder changed after the task was written",
                    specimen.display()
                );
            }
            let t = crate::lab::simulate::simulate_test_on(
                &sp,
                model,
                *confining_mpa,
                worker_threads(),
            )?;
            if let Some(d) = result.parent() {
                std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
            }
            crate::lab::specimen::write_atomic(result, serde_json::to_string(&t)?.as_bytes())?;
        }
        Task::Study { config, out } => {
            let mut cfg =
                RunConfig::read(config).with_context(|| format!("reading {}", config.display()))?;
            cfg.engine.threads = worker_threads();
            crate::lab::study::run_study(&cfg, out, false, true, &crate::lab::observe::Silent)?;
        }
        Task::Command {
            argv,
            dir,
            log,
            exit_code,
            timeout_s,
        } => {
            let timeout =
                std::time::Duration::try_from_secs_f64(*timeout_s).unwrap_or(if *timeout_s > 0.0 {
                    std::time::Duration::MAX
                } else {
                    std::time::Duration::ZERO
                });
            let exit = super::process::run_logged(argv, dir, log, timeout)?;
            crate::lab::specimen::write_atomic(exit_code, exit.code_text().as_bytes())?;
        }
    }
    eprintln!(
        "rockdem worker: done in {:.2} s: {}",
        t0.elapsed().as_secs_f64(),
        task.done_marker().display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_task_survives_its_file_and_is_named_by_its_text() {
        let dir = tempfile::tempdir().unwrap();
        let t = Task::Test {
            specimen: "/shared/specimens/00ff".into(),
            specimen_key: "00ff".into(),
            model: Box::new(RunConfig::default()),
            confining_mpa: 0.1 + 0.2,
            result: "/shared/cache/1.json".into(),
        };
        let f = t.write_into(dir.path()).unwrap();
        assert_eq!(Task::read(&f).unwrap(), t);
        assert_eq!(t.write_into(dir.path()).unwrap(), f);
        let other = Task::Study {
            config: "a.toml".into(),
            out: "out".into(),
        };
        assert_ne!(other.write_into(dir.path()).unwrap(), f);
        assert_eq!(other.done_marker(), PathBuf::from("out/summary.json"));
    }

    #[test]
    fn a_command_task_records_its_exit_code_its_output_and_a_timeout() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let task = |argv: &[&str], timeout_s: f64| Task::Command {
            argv: argv.iter().map(|s| s.to_string()).collect(),
            dir: d.to_path_buf(),
            log: d.join("log.txt"),
            exit_code: d.join("exit_code"),
            timeout_s,
        };
        let run = |t: &Task| {
            let f = t.write_into(&d.join("tasks")).unwrap();
            run_task_file(&f).unwrap();
            std::fs::read_to_string(d.join("exit_code")).unwrap()
        };
        assert_eq!(
            run(&task(&["sh", "-c", "echo engine says hi; exit 7"], 30.0)),
            "7"
        );
        let log = std::fs::read_to_string(d.join("log.txt")).unwrap();
        assert!(log.contains("engine says hi"), "{log}");
        assert_eq!(run(&task(&["sleep", "5"], 0.3)), "timeout");
    }

    #[test]
    fn unknown_task_fields_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("t.json");
        std::fs::write(&f, r#"{"kind":"study","config":"a","out":"b","extra":1}"#).unwrap();
        let e = format!("{:#}", Task::read(&f).unwrap_err());
        assert!(e.contains("extra"), "{e}");
    }
}

//! The Slurm executor: batches of tasks as job arrays, waited for, retried once.
//!
//! - **Folder.** Everything goes below `work_dir`, which every node must see: `specimens/<hash>/`
//!   (written once per specimen), `tasks/<hash>.json`, and one `batch-<id>/` per array with
//!   `tasks.txt` (one task file per line; array task i runs line i + 1), `array.sh` and
//!   `logs/<i>.log` (`logs/<i>.retry.log` for the retry).
//! - **Submission.** `sbatch --parsable --array=0-(n−1) --job-name … --output … --chdir …
//!   --cpus-per-task c [--partition p] [--time t] [extra args] array.sh`.
//! - **Waiting.** `squeue -h -r -j <id>` every `poll_seconds`; a line says how many tasks are done,
//!   running and pending (with Slurm's reason) when the counts change and at least every
//!   `report_seconds`. An interruption (Ctrl-C, SIGTERM) cancels the array (`scancel <id>`). A
//!   failing `squeue` (a busy or restarting controller) is reported and asked again, up to
//!   [`SQUEUE_TRIES`] times in a row.
//! - **Failure.** A task is done when its result file exists. The others (failed, killed at the
//!   time limit, lost with a node) are listed with the tail of their logs and submitted once more;
//!   what fails twice is an error that names the task and shows its log.

use super::task::Task;
use crate::error::{Context, Result};
use crate::lab::genesis::Specimen;
use crate::{bail, err};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

/// The `[slurm]` table of an executor config file (and the matching flags).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlurmOptions {
    /// Partition (`--partition`); none = the cluster's default.
    pub partition: Option<String>,
    /// Time limit per array task [min] (`--time`); none = the partition's.
    pub time_limit_min: Option<u32>,
    /// CPUs per array task (`--cpus-per-task`); the worker runs that many threads.
    pub cpus_per_task: u32,
    /// Further `sbatch` arguments, e.g. `["--mem=2G", "--account=rock"]`.
    pub sbatch_args: Vec<String>,
    /// Shared folder for specimens, tasks and logs; none = `<output folder>/slurm`.
    pub work_dir: Option<PathBuf>,
    /// The rockdem binary as the compute nodes see it; none = this binary.
    pub rockdem: Option<PathBuf>,
    /// Seconds between two `squeue` polls.
    pub poll_seconds: f64,
    /// Seconds between two progress lines while the counts stay the same.
    pub report_seconds: f64,
    /// A batch is submitted once no request has joined it for this long [ms].
    pub batch_window_ms: u64,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        Self {
            partition: None,
            time_limit_min: None,
            cpus_per_task: 1,
            sbatch_args: Vec::new(),
            work_dir: None,
            rockdem: None,
            poll_seconds: 2.0,
            report_seconds: 60.0,
            batch_window_ms: 500,
        }
    }
}

/// An executor config file: `[slurm]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExecutorFile {
    /// Slurm options.
    #[serde(default)]
    pub slurm: SlurmOptions,
}

impl SlurmOptions {
    /// Read `[slurm]` from a TOML file (unknown keys are named).
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading executor config {}", path.display()))?;
        let f: ExecutorFile = toml::from_str(&text).map_err(|e| err!("{}: {e}", path.display()))?;
        Ok(f.slurm)
    }

    /// Check every field; the error names the field, its value and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let range = |field: &str, v: f64, lo: f64, hi: f64| -> Result<()> {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                bail!("slurm.{field} = {v} is out of range: allowed {lo} to {hi}")
            }
        };
        range("cpus_per_task", self.cpus_per_task as f64, 1.0, 1024.0)?;
        if let Some(t) = self.time_limit_min {
            range("time_limit_min", t as f64, 1.0, 525_600.0)?;
        }
        range("poll_seconds", self.poll_seconds, 0.1, 600.0)?;
        range("report_seconds", self.report_seconds, 1.0, 3600.0)?;
        range(
            "batch_window_ms",
            self.batch_window_ms as f64,
            0.0,
            60_000.0,
        )?;
        if let Some(p) = &self.partition
            && (p.is_empty() || p.contains(char::is_whitespace))
        {
            bail!("slurm.partition = {p:?} is not a partition name (non-empty, no spaces)");
        }
        for a in &self.sbatch_args {
            if !a.starts_with('-') {
                bail!("slurm.sbatch_args: {a:?} is not an option (each starts with `-`)");
            }
            for own in ["--array", "--output", "--parsable", "--wrap"] {
                if a.starts_with(own) {
                    bail!("slurm.sbatch_args: {a:?} is set by rockdem itself and cannot be given");
                }
            }
        }
        Ok(())
    }
}

/// A batch being filled, or being run.
#[derive(Default)]
struct Queue {
    open: Vec<Task>,
    open_id: Option<u64>,
    last_join: Option<Instant>,
    next_id: u64,
    /// Outcome per batch: the error text per failed done-marker.
    finished: HashMap<u64, HashMap<PathBuf, String>>,
}

/// Job arrays on a Slurm cluster.
pub struct Slurm {
    opts: SlurmOptions,
    work_dir: PathBuf,
    rockdem: PathBuf,
    run_tag: String,
    queue: Mutex<Queue>,
    changed: Condvar,
    specimens: Mutex<HashMap<u64, PathBuf>>,
}

impl Slurm {
    /// A Slurm executor writing below `work_dir` (unless the options name another folder).
    /// Checks that `sbatch` and `squeue` answer.
    pub fn new(opts: SlurmOptions, default_work_dir: &Path) -> Result<Self> {
        opts.validate()?;
        for tool in ["sbatch", "squeue", "scancel"] {
            let ok = Command::new(tool)
                .arg("--version")
                .output()
                .map(|o| o.status.success())
                .unwrap_or(false);
            if !ok {
                bail!(
                    "the slurm executor needs `{tool}` on PATH, and it does not answer; install a \
                     Slurm client, or start a single-node cluster here with \
                     scripts/slurm/start.sh"
                );
            }
        }
        let work_dir = super::absolute(opts.work_dir.as_deref().unwrap_or(default_work_dir))?;
        let rockdem = match &opts.rockdem {
            Some(p) => p.clone(),
            None => std::env::current_exe().context("finding the rockdem binary")?,
        };
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        Ok(Self {
            opts,
            work_dir,
            rockdem,
            run_tag: format!("{:x}-{}", nanos as u64, std::process::id()),
            queue: Mutex::new(Queue::default()),
            changed: Condvar::new(),
            specimens: Mutex::new(HashMap::new()),
        })
    }

    /// The shared folder.
    pub fn work_dir(&self) -> &Path {
        &self.work_dir
    }

    /// The folder of `specimen` below the work folder, written on first use.
    pub fn specimen_dir(&self, specimen: &Specimen) -> Result<PathBuf> {
        let key = crate::lab::simulate::specimen_key(specimen);
        let mut known = self.specimens.lock().unwrap();
        if let Some(d) = known.get(&key) {
            return Ok(d.clone());
        }
        let dir = self.work_dir.join("specimens").join(format!("{key:016x}"));
        let fresh = crate::lab::genesis::Specimen::read(&dir)
            .map(|s| crate::lab::simulate::specimen_key(&s) == key)
            .unwrap_or(false);
        if !fresh {
            specimen.write(&dir)?;
        }
        known.insert(key, dir.clone());
        Ok(dir)
    }

    /// Run one task: it joins the open batch, and this returns when that batch has finished.
    pub fn run(&self, task: Task) -> Result<()> {
        if task.done_marker().is_file() {
            return Ok(());
        }
        let marker = task.done_marker();
        let mut q = self.queue.lock().unwrap();
        let leader = q.open_id.is_none();
        let id = match q.open_id {
            Some(id) => id,
            None => {
                let id = q.next_id;
                q.next_id += 1;
                q.open_id = Some(id);
                id
            }
        };
        if !q.open.iter().any(|t| t.done_marker() == marker) {
            q.open.push(task);
        }
        q.last_join = Some(Instant::now());
        if leader {
            let window = Duration::from_millis(self.opts.batch_window_ms);
            loop {
                let since = q.last_join.map(|t| t.elapsed()).unwrap_or(window);
                if since >= window {
                    break;
                }
                drop(q);
                std::thread::sleep(window - since);
                q = self.queue.lock().unwrap();
            }
            let batch = std::mem::take(&mut q.open);
            q.open_id = None;
            drop(q);
            let outcome = self.run_batch(id, &batch);
            let mut q = self.queue.lock().unwrap();
            let failures = match outcome {
                Ok(f) => f,
                Err(e) => batch
                    .iter()
                    .map(|t| (t.done_marker(), format!("{e:#}")))
                    .collect(),
            };
            q.finished.insert(id, failures);
            self.changed.notify_all();
            return Self::outcome_of(&q, id, &marker);
        }
        while !q.finished.contains_key(&id) {
            q = self.changed.wait(q).unwrap();
        }
        Self::outcome_of(&q, id, &marker)
    }

    fn outcome_of(q: &Queue, id: u64, marker: &Path) -> Result<()> {
        match q.finished[&id].get(marker) {
            None => Ok(()),
            Some(e) => Err(err!("{e}")),
        }
    }

    /// Run these tasks as one array and wait; returns the tasks that failed twice, each with its
    /// log (sorted). Errors are the submission's or an interruption.
    pub fn run_all(&self, tasks: Vec<Task>) -> Result<Vec<String>> {
        let todo: Vec<Task> = tasks
            .into_iter()
            .filter(|t| !t.done_marker().is_file())
            .collect();
        if todo.is_empty() {
            return Ok(Vec::new());
        }
        let id = {
            let mut q = self.queue.lock().unwrap();
            q.next_id += 1;
            q.next_id - 1
        };
        let mut failed: Vec<String> = self.run_batch(id, &todo)?.into_values().collect();
        failed.sort();
        Ok(failed)
    }

    /// Submit `tasks` as an array, wait, retry what failed once; returns the failures (by done
    /// marker, with their log tails). Errors are the submission's or an interruption.
    fn run_batch(&self, id: u64, tasks: &[Task]) -> Result<HashMap<PathBuf, String>> {
        let dir = self
            .work_dir
            .join(format!("batch-{}-{id:04}", self.run_tag));
        std::fs::create_dir_all(dir.join("logs"))
            .with_context(|| format!("creating {}", dir.display()))?;
        let task_dir = self.work_dir.join("tasks");
        let mut lines = String::new();
        for t in tasks {
            lines.push_str(&t.write_into(&task_dir)?.display().to_string());
            lines.push('\n');
        }
        crate::lab::specimen::write_atomic(&dir.join("tasks.txt"), lines.as_bytes())?;
        let script = format!(
            "#!/bin/sh\n# rockdem job array: task i runs line i + 1 of tasks.txt.\n\
             task=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" '{tasks}')\n\
             exec '{rockdem}' worker \"$task\"\n",
            tasks = dir.join("tasks.txt").display(),
            rockdem = self.rockdem.display()
        );
        crate::lab::specimen::write_atomic(&dir.join("array.sh"), script.as_bytes())?;
        let all: Vec<usize> = (0..tasks.len()).collect();
        let failed = self.attempt(&dir, tasks, &all, "log")?;
        if failed.is_empty() {
            return Ok(HashMap::new());
        }
        eprintln!(
            "slurm: {} of {} task(s) left no result; retrying them once:\n{}",
            failed.len(),
            tasks.len(),
            self.describe(&dir, tasks, &failed, "log")
        );
        let again = self.attempt(&dir, tasks, &failed, "retry.log")?;
        Ok(again
            .iter()
            .map(|&i| {
                let text = self.describe(&dir, tasks, &[i], "retry.log");
                (tasks[i].done_marker(), text)
            })
            .collect())
    }

    /// "task i (label): log tail" for each index.
    fn describe(&self, dir: &Path, tasks: &[Task], idx: &[usize], log: &str) -> String {
        idx.iter()
            .map(|&i| {
                let f = dir.join("logs").join(format!("{i}.{log}"));
                let tail = log_tail(&f, 15);
                format!(
                    "  task {i} ({}), log {}:\n{}",
                    tasks[i].label(),
                    f.display(),
                    tail
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// Submit the array tasks `idx` of the batch in `dir`, wait; returns those without a result.
    fn attempt(&self, dir: &Path, tasks: &[Task], idx: &[usize], log: &str) -> Result<Vec<usize>> {
        let job = self.submit(dir, idx, log)?;
        eprintln!(
            "slurm: submitted job array {job} ({} task(s), {}); Ctrl-C cancels it",
            idx.len(),
            dir.display()
        );
        self.wait(&job, dir, tasks, idx)?;
        Ok(idx
            .iter()
            .copied()
            .filter(|&i| !tasks[i].done_marker().is_file())
            .collect())
    }

    fn submit(&self, dir: &Path, idx: &[usize], log: &str) -> Result<String> {
        let array = array_spec(idx);
        let mut cmd = Command::new("sbatch");
        cmd.arg("--parsable")
            .arg(format!("--array={array}"))
            .arg("--job-name=rockdem")
            .arg(format!(
                "--output={}",
                dir.join("logs").join(format!("%a.{log}")).display()
            ))
            .arg(format!("--chdir={}", std::env::current_dir()?.display()))
            .arg(format!("--cpus-per-task={}", self.opts.cpus_per_task));
        if let Some(p) = &self.opts.partition {
            cmd.arg(format!("--partition={p}"));
        }
        if let Some(t) = self.opts.time_limit_min {
            cmd.arg(format!("--time={t}"));
        }
        cmd.args(&self.opts.sbatch_args).arg(dir.join("array.sh"));
        let out = cmd.output().context("running sbatch")?;
        if !out.status.success() {
            bail!(
                "sbatch refused the array ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        let text = String::from_utf8_lossy(&out.stdout);
        let job = text.trim().split(';').next().unwrap_or("").to_string();
        if job.is_empty() || !job.chars().all(|c| c.is_ascii_digit()) {
            bail!("sbatch printed no job id: {:?}", text.trim());
        }
        Ok(job)
    }

    /// Poll `squeue` until the array has left the queue; cancel it on an interruption.
    fn wait(&self, job: &str, dir: &Path, tasks: &[Task], idx: &[usize]) -> Result<()> {
        let t0 = Instant::now();
        let mut last: Option<(String, Instant)> = None;
        let mut failures = 0;
        loop {
            if crate::lab::interrupt::requested() {
                let _ = Command::new("scancel").arg(job).status();
                bail!(
                    "interrupted: job array {job} was cancelled (scancel {job}); finished runs \
                     are kept in the cache, so the same command continues where this stopped"
                );
            }
            let states = match queue_states(job) {
                Ok(None) => return Ok(()),
                Ok(Some(s)) => {
                    failures = 0;
                    s
                }
                // A controller that is busy or restarting: say so, and try again.
                Err(e) if failures < SQUEUE_TRIES => {
                    failures += 1;
                    eprintln!("slurm: {e:#}; asking again ({failures} of {SQUEUE_TRIES})");
                    std::thread::sleep(Duration::from_secs_f64(self.opts.poll_seconds));
                    continue;
                }
                Err(e) => return Err(e),
            };
            let done = idx
                .iter()
                .filter(|&&i| tasks[i].done_marker().is_file())
                .count();
            let status = format!(
                "slurm: job {job}: {done} of {} done, {}",
                idx.len(),
                summarize(&states)
            );
            let due = match &last {
                None => true,
                Some((s, at)) => {
                    *s != status || at.elapsed().as_secs_f64() >= self.opts.report_seconds
                }
            };
            if due {
                eprintln!(
                    "{status} ({:.0} s, {})",
                    t0.elapsed().as_secs_f64(),
                    dir.display()
                );
                last = Some((status, Instant::now()));
            }
            std::thread::sleep(Duration::from_secs_f64(self.opts.poll_seconds));
        }
    }
}

/// Consecutive `squeue` failures tolerated before the wait gives up.
const SQUEUE_TRIES: usize = 5;

/// Slurm job states after which a task runs no more.
const ENDED: &[&str] = &[
    "COMPLETED",
    "FAILED",
    "CANCELLED",
    "TIMEOUT",
    "OUT_OF_MEMORY",
    "NODE_FAIL",
    "PREEMPTED",
    "BOOT_FAIL",
    "DEADLINE",
];

/// `0-3,7,9-10` for the indices (sorted, distinct).
pub fn array_spec(idx: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    while k < idx.len() {
        let start = idx[k];
        let mut end = start;
        while k + 1 < idx.len() && idx[k + 1] == end + 1 {
            k += 1;
            end = idx[k];
        }
        parts.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        k += 1;
    }
    parts.join(",")
}

/// The (state, reason) of every array task still queued, or `None` when the job has left the
/// queue.
fn queue_states(job: &str) -> Result<Option<Vec<(String, String)>>> {
    let out = Command::new("squeue")
        .args(["-h", "-r", "-j", job, "-o", "%T|%r"])
        .output()
        .context("running squeue")?;
    let text = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        if err.contains("Invalid job id") {
            return Ok(None);
        }
        bail!("squeue failed ({}): {}", out.status, err.trim());
    }
    let states: Vec<(String, String)> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let (s, r) = l.split_once('|').unwrap_or((l, ""));
            (s.trim().to_string(), r.trim().to_string())
        })
        .filter(|(s, _)| !ENDED.contains(&s.as_str()))
        .collect();
    Ok(if states.is_empty() {
        None
    } else {
        Some(states)
    })
}

/// "2 running, 3 pending (Resources)".
fn summarize(states: &[(String, String)]) -> String {
    let mut counts: Vec<(String, usize, String)> = Vec::new();
    for (s, r) in states {
        match counts.iter_mut().find(|(k, _, _)| k == s) {
            Some(c) => c.1 += 1,
            None => counts.push((s.clone(), 1, r.clone())),
        }
    }
    counts
        .iter()
        .map(|(s, n, r)| {
            let s = s.to_lowercase();
            if s == "pending" && !r.is_empty() && r != "None" {
                format!("{n} {s} ({r})")
            } else {
                format!("{n} {s}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// What a log says of its end: from rockdem's last `Error:` line up to its backtrace, else the
/// last `n` lines (or why there are none).
fn log_tail(path: &Path, n: usize) -> String {
    let Ok(t) = std::fs::read_to_string(path) else {
        return "    (no log: the task never started, or its node lost it)".into();
    };
    let lines: Vec<&str> = t.lines().collect();
    if lines.is_empty() {
        return "    (the log is empty)".into();
    }
    let shown: Vec<&str> = match lines.iter().rposition(|l| l.starts_with("Error:")) {
        Some(k) => lines[k..]
            .iter()
            .take_while(|l| l.trim() != "Stack backtrace:")
            .take(n)
            .copied()
            .collect(),
        None => lines[lines.len().saturating_sub(n)..].to_vec(),
    };
    shown
        .iter()
        .map(|l| format!("    | {l}"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs_compress_runs_of_indices() {
        assert_eq!(array_spec(&[0, 1, 2, 3]), "0-3");
        assert_eq!(array_spec(&[0, 2, 3, 7]), "0,2-3,7");
        assert_eq!(array_spec(&[5]), "5");
    }

    #[test]
    fn options_name_the_field_the_value_and_the_range() {
        let bad = SlurmOptions {
            cpus_per_task: 0,
            ..Default::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(
            e.contains("cpus_per_task") && e.contains('0') && e.contains("1024"),
            "{e}"
        );
        let bad = SlurmOptions {
            sbatch_args: vec!["--array=1-3".into()],
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("--array"));
        let bad = SlurmOptions {
            poll_seconds: f64::NAN,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("poll_seconds")
        );
        assert!(SlurmOptions::default().validate().is_ok());
    }

    #[test]
    fn unknown_keys_of_the_config_file_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("cluster.toml");
        std::fs::write(&f, "[slurm]\npartition = \"rock\"\ncpus = 4\n").unwrap();
        let e = format!("{:#}", SlurmOptions::read(&f).unwrap_err());
        assert!(e.contains("cpus"), "{e}");
        std::fs::write(&f, "[slurm]\npartition = \"rock\"\ntime_limit_min = 30\n").unwrap();
        let o = SlurmOptions::read(&f).unwrap();
        assert_eq!(o.partition.as_deref(), Some("rock"));
        assert_eq!(o.time_limit_min, Some(30));
        assert_eq!(o.cpus_per_task, 1);
    }

    #[test]
    fn a_log_tail_shows_the_error_and_not_the_backtrace_behind_it() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("0.log");
        let mut text =
            String::from("rockdem worker: study a.toml\nError: the test failed: NaN\n\n");
        text.push_str("Stack backtrace:\n   0: main\n   1: start\n");
        std::fs::write(&f, text).unwrap();
        let t = log_tail(&f, 15);
        assert!(
            t.contains("the test failed: NaN") && !t.contains("main"),
            "{t}"
        );
        std::fs::write(&f, "one\ntwo\nthree\n").unwrap();
        assert_eq!(log_tail(&f, 2), "    | two\n    | three");
        assert!(log_tail(&dir.path().join("none.log"), 2).contains("no log"));
    }

    #[test]
    fn queue_summaries_count_states_and_give_the_pending_reason() {
        let s = vec![
            ("RUNNING".to_string(), "None".to_string()),
            ("PENDING".to_string(), "Resources".to_string()),
            ("PENDING".to_string(), "Resources".to_string()),
        ];
        assert_eq!(summarize(&s), "1 running, 2 pending (Resources)");
    }
}

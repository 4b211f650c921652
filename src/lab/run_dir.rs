//! Output folders that rockdem owns, and the rules for replacing and resuming them.
//!
//! Every folder a command writes carries a marker file, [`MARKER`] (JSON: the command, the study
//! name, the config key of its finished results and of a run in progress). The rules follow from
//! one principle: **no command replaces or deletes what it did not create.**
//!
//! - A path that exists but is a file, or a non-empty folder without a marker, is never written
//!   into: the command stops before any work and says so.
//! - `--overwrite` replaces only a folder that carries the marker (or, for folders written before
//!   the marker existed, a `summary.json` with a `rockdem_version`). The old results stay in place
//!   until the new ones are complete.
//! - `--resume` continues only the run that was started in that folder with the same config key.
//!   The key is a hash of the resolved config with `engine.threads` left out (results do not depend
//!   on the thread count) and of the specimen file's bytes when one is loaded. A folder of another
//!   config is refused; a folder whose run already finished is reported as complete and left alone.
//!
//! A `rockdem run` folder in progress looks like this (everything inside the named folder):
//!
//! ```text
//! DIR/.rockdem-output.json     marker
//! DIR/.in-progress/results/    the new results as they are written (specimen/, sigma3_*/)
//! DIR/.in-progress/checkpoints/  one checkpoint per unfinished test (written on interruption
//!                                and every `output.checkpoint_every_s`)
//! DIR/summary.json, ...        the previous finished results, if any (replaced at commit)
//! ```
//!
//! When the run completes, [`RunDir::commit`] moves the old results aside, moves the new ones in
//! and removes `.in-progress`. A run that fails removes what it created; a run that is
//! interrupted keeps `.in-progress` so that `--resume` continues it.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Name of the marker file in every folder rockdem writes.
pub const MARKER: &str = ".rockdem-output.json";
/// Folder of a run in progress, inside the results folder.
pub const IN_PROGRESS: &str = ".in-progress";

/// Contents of [`MARKER`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Marker {
    /// `rockdem <version>`.
    pub written_by: String,
    /// Command that owns the folder (`run`, `reproduce`, `compare`, ...).
    pub command: String,
    /// Study or data-set name.
    pub name: String,
    /// Config key of the finished results in the folder, if any.
    pub complete_key: Option<String>,
    /// Config key of the run in progress (`.in-progress`), if any.
    pub in_progress_key: Option<String>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |e| Error::Io {
        path: path.display().to_string(),
        source: e,
    }
}

/// What is at a path a command is about to write.
#[derive(Debug)]
pub enum Existing {
    /// Nothing: the command creates the folder.
    Absent,
    /// An empty folder without a marker (the command may claim it).
    EmptyFolder,
    /// A folder rockdem wrote (marker, or a legacy `summary.json` with `rockdem_version`).
    Ours(Marker),
}

/// Look at `dir` before writing into it; refuse files and foreign folders with the reason.
pub fn inspect(dir: &Path) -> Result<Existing> {
    let meta = match std::fs::symlink_metadata(dir) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Existing::Absent),
        Err(e) => return Err(io(dir)(e)),
    };
    if !meta.is_dir() {
        return Err(Error::Setup(format!(
            "output {} exists and is not a folder; rockdem writes a results folder there and \
             never replaces a file it did not create: choose another --out",
            dir.display()
        )));
    }
    let marker = dir.join(MARKER);
    if marker.is_file() {
        let text = std::fs::read_to_string(&marker).map_err(io(&marker))?;
        let m: Marker = serde_json::from_str(&text).map_err(|e| {
            Error::Setup(format!(
                "{} is damaged ({e}); rockdem will not write into {} until it is fixed or the \
                 folder is moved away",
                marker.display(),
                dir.display()
            ))
        })?;
        return Ok(Existing::Ours(m));
    }
    if let Some(m) = legacy_marker(dir) {
        return Ok(Existing::Ours(m));
    }
    let empty = std::fs::read_dir(dir).map_err(io(dir))?.next().is_none();
    if empty {
        return Ok(Existing::EmptyFolder);
    }
    Err(Error::Setup(format!(
        "output folder {} exists and was not written by rockdem (it has no {MARKER}); rockdem \
         never replaces what it did not create: choose another --out",
        dir.display()
    )))
}

/// A results folder written before markers existed: its `summary.json` names the rockdem version.
fn legacy_marker(dir: &Path) -> Option<Marker> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("rockdem_version")?;
    Some(Marker {
        written_by: "rockdem (unknown version)".into(),
        command: "run".into(),
        name: v["name"].as_str().unwrap_or_default().to_string(),
        complete_key: None,
        in_progress_key: None,
    })
}

/// Write the marker of `dir` (atomically).
pub fn write_marker(dir: &Path, m: &Marker) -> Result<()> {
    let json = serde_json::to_string_pretty(m).map_err(|e| Error::Setup(e.to_string()))?;
    crate::lab::specimen::write_atomic(&dir.join(MARKER), json.as_bytes())
}

/// A fresh marker for `command` and `name`.
pub fn new_marker(command: &str, name: &str) -> Marker {
    Marker {
        written_by: format!("rockdem {}", env!("CARGO_PKG_VERSION")),
        command: command.into(),
        name: name.into(),
        complete_key: None,
        in_progress_key: None,
    }
}

/// Claim a working folder that a command fills over several invocations (`compare`, `diagnose`,
/// `calibrate` keep their evaluation cache there): create it with a marker, or accept it when it
/// already carries one of the same command. Refuses a file, a foreign folder and a folder of
/// another command.
pub fn claim_folder(dir: &Path, command: &str, name: &str) -> Result<()> {
    match inspect(dir)? {
        Existing::Absent | Existing::EmptyFolder => {
            std::fs::create_dir_all(dir).map_err(io(dir))?;
            write_marker(dir, &new_marker(command, name))
        }
        Existing::Ours(m) if m.command == command => Ok(()),
        Existing::Ours(m) => Err(Error::Setup(format!(
            "output folder {} holds the output of `rockdem {}`, not of `rockdem {command}`; \
             choose another --out",
            dir.display(),
            m.command
        ))),
    }
}

/// How a results folder was opened for a run.
#[derive(Debug)]
pub enum Opened {
    /// A new run (nothing to resume).
    Fresh(RunDir),
    /// An interrupted run of the same config continues.
    Resumed(RunDir),
    /// `--resume` on a folder whose run of this config already finished: nothing to do.
    AlreadyComplete(PathBuf),
}

/// The results folder of one `rockdem run`, opened under the rules of the module docs.
#[derive(Debug)]
pub struct RunDir {
    root: PathBuf,
    key: String,
    marker: Marker,
    created: bool,
}

impl RunDir {
    /// Open `root` for a run of config `key`, before any work. See the module docs for the rules.
    pub fn open(
        root: &Path,
        name: &str,
        key: &str,
        overwrite: bool,
        resume: bool,
    ) -> Result<Opened> {
        let existing = inspect(root)?;
        let shown = root.display();
        let (marker, created) = match existing {
            Existing::Absent => (new_marker("run", name), true),
            Existing::EmptyFolder => (new_marker("run", name), false),
            Existing::Ours(m) => {
                if m.command != "run" {
                    return Err(Error::Setup(format!(
                        "output folder {shown} holds the output of `rockdem {}`; choose another --out",
                        m.command
                    )));
                }
                let same_running =
                    m.in_progress_key.as_deref() == Some(key) && root.join(IN_PROGRESS).is_dir();
                let same_done = m.complete_key.as_deref() == Some(key);
                if resume && same_running {
                    let dir = Self::at(root, key, m, false);
                    return Ok(Opened::Resumed(dir));
                }
                if resume && same_done && !overwrite {
                    return Ok(Opened::AlreadyComplete(root.to_path_buf()));
                }
                if !overwrite {
                    return Err(Error::Setup(Self::refusal(
                        root,
                        &m,
                        key,
                        resume,
                        same_running,
                    )));
                }
                (m, false)
            }
        };
        let dir = Self::at(root, key, marker, created);
        dir.start_fresh()?;
        Ok(Opened::Fresh(dir))
    }

    fn refusal(root: &Path, m: &Marker, key: &str, resume: bool, same_running: bool) -> String {
        let shown = root.display();
        if same_running {
            return format!(
                "output folder {shown} holds an interrupted run of this config: add --resume to \
                 continue it, or --overwrite to start it again"
            );
        }
        if resume {
            let what = if m.in_progress_key.is_some() && root.join(IN_PROGRESS).is_dir() {
                "an interrupted run of another config"
            } else if m.complete_key.as_deref().is_some_and(|k| k != key) {
                "the finished results of another config"
            } else {
                "results this config did not start"
            };
            return format!(
                "output folder {shown} holds {what} (study `{}`); --resume continues only the \
                 run that was started there with the same config (the thread count may differ). \
                 Choose another --out, or pass --overwrite without --resume to replace it",
                m.name
            );
        }
        format!("output folder {shown} already exists; choose another --out or pass --overwrite")
    }

    fn at(root: &Path, key: &str, marker: Marker, created: bool) -> Self {
        Self {
            root: root.to_path_buf(),
            key: key.to_string(),
            marker,
            created,
        }
    }

    /// Create the folder (if new), discard an earlier run in progress and record this one.
    fn start_fresh(&self) -> Result<()> {
        let inp = self.root.join(IN_PROGRESS);
        if inp.exists() {
            std::fs::remove_dir_all(&inp).map_err(io(&inp))?;
        }
        std::fs::create_dir_all(self.staging()).map_err(io(&inp))?;
        let mut m = self.marker.clone();
        m.in_progress_key = Some(self.key.clone());
        m.written_by = format!("rockdem {}", env!("CARGO_PKG_VERSION"));
        write_marker(&self.root, &m)
    }

    /// The final results folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Where the new results are written until [`RunDir::commit`].
    pub fn staging(&self) -> PathBuf {
        self.root.join(IN_PROGRESS).join("results")
    }

    /// Where the checkpoints of unfinished tests live.
    pub fn checkpoints(&self) -> PathBuf {
        self.root.join(IN_PROGRESS).join("checkpoints")
    }

    /// Move the complete new results into place: old results aside, new ones in, `.in-progress`
    /// removed.
    pub fn commit(self) -> Result<PathBuf> {
        let inp = self.root.join(IN_PROGRESS);
        let old = inp.join("old");
        std::fs::create_dir_all(&old).map_err(io(&old))?;
        for e in std::fs::read_dir(&self.root).map_err(io(&self.root))? {
            let e = e.map_err(io(&self.root))?;
            let n = e.file_name();
            if n != IN_PROGRESS && n != MARKER {
                std::fs::rename(e.path(), old.join(&n)).map_err(io(&e.path()))?;
            }
        }
        let staging = self.staging();
        for e in std::fs::read_dir(&staging).map_err(io(&staging))? {
            let e = e.map_err(io(&staging))?;
            std::fs::rename(e.path(), self.root.join(e.file_name())).map_err(io(&e.path()))?;
        }
        let mut m = self.marker.clone();
        m.complete_key = Some(self.key.clone());
        m.in_progress_key = None;
        write_marker(&self.root, &m)?;
        std::fs::remove_dir_all(&inp).map_err(io(&inp))?;
        Ok(self.root.clone())
    }

    /// After a failure (not an interruption): remove what this run created. A folder the run
    /// created is removed whole; in an existing folder only `.in-progress` goes and the marker is
    /// restored, so earlier results stay as they were.
    pub fn abandon(self) -> Result<()> {
        if self.created {
            return std::fs::remove_dir_all(&self.root).map_err(io(&self.root));
        }
        let inp = self.root.join(IN_PROGRESS);
        if inp.exists() {
            std::fs::remove_dir_all(&inp).map_err(io(&inp))?;
        }
        let mut m = self.marker.clone();
        m.in_progress_key = None;
        if m.complete_key.is_none()
            && std::fs::read_dir(&self.root)
                .map_err(io(&self.root))?
                .count()
                <= 1
        {
            // The folder was empty when claimed: leave it empty.
            let p = self.root.join(MARKER);
            return std::fs::remove_file(&p).map_err(io(&p));
        }
        write_marker(&self.root, &m)
    }
}

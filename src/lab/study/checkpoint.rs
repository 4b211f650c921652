//! Checkpoints of a study's tests, and the keys that tie them (and a results folder) to one
//! config and specimen: 64-bit FNV-1a hashes, stable across runs and platforms.

use crate::error::{Error, Result};
use crate::lab::config::RunConfig;
use crate::lab::genesis::Specimen;
use crate::lab::protocol::TestRun;
use crate::lab::specimen::write_atomic;
use std::path::{Path, PathBuf};

/// 64-bit FNV-1a hash (stable across runs and platforms), used to key checkpoints.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Checkpoint files of a study: `<out>.checkpoint/<test>.bin`, keyed by config and specimen.
#[derive(Debug)]
pub struct Checkpoints {
    dir: PathBuf,
    key: u64,
    resume: bool,
}

impl Checkpoints {
    /// Checkpoints in folder `dir` for a run of `cfg` on `specimen`; `resume` makes
    /// [`Checkpoints::load`] look for them. The key leaves out the thread count (results do not
    /// depend on it), so a run may be resumed with another `--threads`.
    pub fn new(dir: &Path, cfg: &RunConfig, specimen: &Specimen, resume: bool) -> Self {
        let mut bytes = config_key(cfg).into_bytes();
        for (x, r) in specimen
            .spheres
            .positions
            .iter()
            .zip(&specimen.spheres.radii)
        {
            for v in [x[0], x[1], x[2], *r] {
                bytes.extend_from_slice(&v.to_bits().to_le_bytes());
            }
        }
        Self {
            dir: dir.to_path_buf(),
            key: fnv1a(&bytes),
            resume,
        }
    }

    /// Folder holding the checkpoint files.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn file(&self, test: &str) -> PathBuf {
        self.dir.join(format!("{test}.bin"))
    }

    /// Save one test's state (atomically).
    pub fn save(&self, test: &str, run: &TestRun) -> Result<()> {
        std::fs::create_dir_all(&self.dir).map_err(|e| Error::Io {
            path: self.dir.display().to_string(),
            source: e,
        })?;
        write_atomic(&self.file(test), &run.checkpoint(self.key)?)
    }

    /// The saved state of `test`, when resuming and one exists.
    pub fn load(&self, test: &str, threads: usize) -> Result<Option<TestRun>> {
        let f = self.file(test);
        if !self.resume || !f.exists() {
            return Ok(None);
        }
        let bytes = std::fs::read(&f).map_err(|e| Error::Io {
            path: f.display().to_string(),
            source: e,
        })?;
        TestRun::restore(&bytes, self.key, threads)
            .map(Some)
            .map_err(|e| Error::Setup(format!("{}: {e}", f.display())))
    }
}

/// Key of a study's config for [`crate::lab::run_dir`]: a hash of the resolved config without the
/// thread count, and of the specimen file's bytes when the specimen is loaded (16 hex digits).
pub fn config_key(cfg: &RunConfig) -> String {
    let mut c = cfg.clone();
    c.engine.threads = 0;
    let mut bytes = serde_json::to_vec(&c).unwrap_or_default();
    if let Some(p) = &cfg.specimen_path {
        let files = if p.is_dir() {
            vec![p.join("spheres.csv"), p.join("specimen.json")]
        } else {
            vec![p.clone()]
        };
        for f in files {
            bytes.extend(std::fs::read(&f).unwrap_or_default());
        }
    }
    format!("{:016x}", fnv1a(&bytes))
}

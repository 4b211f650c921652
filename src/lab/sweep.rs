//! Parameter sweeps: a study config plus a `[sweep]` table becomes one independent run per value.
//!
//! ```toml
//! [sweep]
//! parameter = "material.bond_cohesion_mpa"   # a parameter name (crate::lab::params)
//! values = [10, 20, 30, 40, 50]
//! also = ["material.bond_tensile_strength_mpa"]  # optional: set these to the same value
//! ```
//!
//! A sweep can run here (`rockdem sweep CONFIG`) or be written out as independent job files plus a
//! manifest (`rockdem sweep CONFIG --jobs DIR`), so a cluster batch system can run them (e.g. a
//! Slurm array: `rockdem run DIR/job_$SLURM_ARRAY_TASK_ID.toml --out DIR/results/job_$SLURM_ARRAY_TASK_ID`)
//! and `rockdem gather DIR/manifest.json` collects the results into one table.

use crate::error::{Error, Result, invalid};
use crate::lab::specimen::write_atomic;
use crate::lab::study::RunConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `[sweep]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Dotted path of the parameter, e.g. `material.bond_cohesion_mpa`.
    pub parameter: String,
    /// Values to run.
    pub values: Vec<f64>,
    /// Further parameters set to the same value in every run (e.g. Ē* with E*).
    #[serde(default)]
    pub also: Vec<String>,
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepJob {
    /// Index in the sweep.
    pub index: usize,
    /// Parameter value.
    pub value: f64,
    /// The study config of this run.
    pub config: RunConfig,
}

/// Manifest of a written-out sweep (`manifest.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The sweep.
    pub sweep: SweepSpec,
    /// Job files, relative to the manifest's folder, with their values.
    pub jobs: Vec<ManifestJob>,
}

/// One entry of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestJob {
    /// Index.
    pub index: usize,
    /// Value of the swept parameter.
    pub value: f64,
    /// Job config file (relative).
    pub config: PathBuf,
    /// Where the job writes its results (relative); `summary.json` inside is gathered.
    pub results: PathBuf,
}

/// Split a config text into the study config (without `[sweep]`) and its sweep.
pub fn parse(text: &str, origin: &str) -> Result<(RunConfig, SweepSpec)> {
    let mut root: toml::Value = toml::from_str(text).map_err(|e| Error::Config {
        path: origin.to_string(),
        message: e.to_string(),
    })?;
    let sweep = root
        .as_table_mut()
        .and_then(|t| t.remove("sweep"))
        .ok_or_else(|| Error::Config {
            path: origin.to_string(),
            message:
                "no [sweep] table (parameter = \"material.bond_cohesion_mpa\", values = [...])"
                    .into(),
        })?;
    let spec: SweepSpec = sweep
        .try_into()
        .map_err(|e: toml::de::Error| Error::Config {
            path: origin.to_string(),
            message: format!("[sweep]: {e}"),
        })?;
    if spec.values.is_empty() {
        return Err(invalid("sweep.values", "[]", "at least one value"));
    }
    let base: RunConfig = root
        .try_into()
        .map_err(|e: toml::de::Error| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
    Ok((base, spec))
}

/// Expand a sweep into validated job configs (an invalid value is reported with its field).
pub fn expand(base: &RunConfig, spec: &SweepSpec, origin: &str) -> Result<Vec<SweepJob>> {
    spec.values
        .iter()
        .enumerate()
        .map(|(index, &value)| {
            let mut config = base.clone();
            config.name = format!("{}-{index:03}", base.name);
            let names: Vec<(&str, f64)> = std::iter::once(&spec.parameter)
                .chain(&spec.also)
                .map(|p| (p.as_str(), value))
                .collect();
            crate::lab::params::set_parameters(&mut config, &names).map_err(|e| Error::Config {
                path: origin.to_string(),
                message: format!("sweep value {value} of {}: {e}", spec.parameter),
            })?;
            config.validate()?;
            Ok(SweepJob {
                index,
                value,
                config,
            })
        })
        .collect()
}

/// Write job files `job_NNN.toml` and `manifest.json` into `dir`.
pub fn write_jobs(dir: &Path, spec: &SweepSpec, jobs: &[SweepJob]) -> Result<Manifest> {
    crate::lab::run_dir::claim_folder(dir, "sweep", &spec.parameter)?;
    let mut entries = Vec::new();
    for j in jobs {
        let file = PathBuf::from(format!("job_{:03}.toml", j.index));
        let text = toml::to_string(&j.config).map_err(|e| Error::Setup(e.to_string()))?;
        write_atomic(&dir.join(&file), text.as_bytes())?;
        entries.push(ManifestJob {
            index: j.index,
            value: j.value,
            config: file,
            results: PathBuf::from(format!("results/job_{:03}", j.index)),
        });
    }
    let m = Manifest {
        sweep: spec.clone(),
        jobs: entries,
    };
    let text = serde_json::to_string_pretty(&m).map_err(|e| Error::Setup(e.to_string()))?;
    write_atomic(&dir.join("manifest.json"), text.as_bytes())?;
    Ok(m)
}

/// Swept value and the job's study summary, if it has finished.
pub type GatheredRow = (f64, Option<serde_json::Value>);

/// Read the manifest and every job's `summary.json` (missing ones are reported, not fatal).
pub fn gather(manifest_path: &Path) -> Result<(Manifest, Vec<GatheredRow>)> {
    let text = std::fs::read_to_string(manifest_path).map_err(|e| Error::Io {
        path: manifest_path.display().to_string(),
        source: e,
    })?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| Error::Config {
        path: manifest_path.display().to_string(),
        message: e.to_string(),
    })?;
    let dir = manifest_path.parent().unwrap_or(Path::new("."));
    let rows = m
        .jobs
        .iter()
        .map(|j| {
            let p = dir.join(&j.results).join("summary.json");
            let v = std::fs::read_to_string(&p)
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok());
            (j.value, v)
        })
        .collect();
    Ok((m, rows))
}

//! The error history of a model: every `compare` and `calibrate` appends one JSON line to
//! `<model>.history.jsonl` next to the model file (model hash, effects, parameters, each error), and
//! `rockdem history MODEL` prints it and draws the misfit and the per-feature errors across the
//! model versions (`<model>.history.svg`).
//!
//! One line per entry (JSON Lines) so an interrupted append can at worst leave one incomplete last
//! line, which [`read`] reports with its line number instead of losing the rest.

use crate::bail;
use crate::error::{Context, Result};
use crate::fit::misfit::Misfit;
use crate::lab::params::model_hash;
use crate::lab::study::RunConfig;
use crate::report::plot::{Plot, Series};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// One history entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Seconds since the Unix epoch.
    pub unix_time_s: u64,
    /// `compare` or `calibrate`.
    pub command: String,
    /// Model file.
    pub model_file: String,
    /// Hash of the model (all settings that change results).
    pub model_hash: String,
    /// Effects switched on (their one-line descriptions).
    pub effects: Vec<String>,
    /// Material parameters and effect parameters, flattened (`material.x`, `effects.kind.p`).
    pub parameters: BTreeMap<String, f64>,
    /// Measurement set.
    pub measured: String,
    /// Total misfit.
    pub misfit: f64,
    /// RMS error per feature.
    pub errors: BTreeMap<String, f64>,
    /// Simulations run for this entry.
    pub runs: usize,
}

/// The history file of a model file.
pub fn path_for(model_file: &Path) -> PathBuf {
    let stem = model_file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "model".into());
    model_file.with_file_name(format!("{stem}.history.jsonl"))
}

fn flatten(model: &RunConfig) -> BTreeMap<String, f64> {
    crate::lab::params::numeric_parameters(model)
        .into_iter()
        .filter(|(k, _)| k.starts_with("material.") || k.starts_with("effects."))
        .collect()
}

/// Build an entry.
pub fn entry(
    command: &str,
    model_file: &Path,
    model: &RunConfig,
    measured: &str,
    misfit: &Misfit,
    features: &[(&'static str, f64)],
    runs: usize,
) -> Entry {
    Entry {
        unix_time_s: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0),
        command: command.into(),
        model_file: model_file.display().to_string(),
        model_hash: model_hash(model),
        effects: model.effects.iter().map(|e| e.get().describe()).collect(),
        parameters: flatten(model),
        measured: measured.into(),
        misfit: misfit.total,
        errors: features.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        runs,
    }
}

/// Append an entry to the history of `model_file`.
pub fn append(model_file: &Path, e: &Entry) -> Result<PathBuf> {
    let path = path_for(model_file);
    let mut line = serde_json::to_string(e)?;
    line.push('\n');
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))?;
    f.write_all(line.as_bytes())
        .with_context(|| format!("appending to {}", path.display()))?;
    Ok(path)
}

/// Read a history file.
pub fn read(path: &Path) -> Result<Vec<Entry>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut v = Vec::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str(line) {
            Ok(e) => v.push(e),
            Err(err) => bail!("{}:{}: not a history entry: {err}", path.display(), k + 1),
        }
    }
    Ok(v)
}

/// Table of the entries.
pub fn format_table(entries: &[Entry]) -> String {
    let mut s = String::new();
    let features: Vec<String> = {
        let mut f: Vec<String> = entries
            .iter()
            .flat_map(|e| e.errors.keys().cloned())
            .collect();
        f.sort();
        f.dedup();
        f
    };
    let _ = write!(
        s,
        "{:>3} {:<10} {:<17} {:>8}",
        "#", "command", "model hash", "misfit"
    );
    for f in &features {
        let _ = write!(s, " {:>12}", truncate(f, 12));
    }
    let _ = writeln!(s, "  effects");
    for (k, e) in entries.iter().enumerate() {
        let _ = write!(
            s,
            "{:>3} {:<10} {:<17} {:>8.4}",
            k + 1,
            e.command,
            e.model_hash,
            e.misfit
        );
        for f in &features {
            match e.errors.get(f) {
                Some(v) => {
                    let _ = write!(s, " {v:>12.4}");
                }
                None => {
                    let _ = write!(s, " {:>12}", "-");
                }
            }
        }
        let eff = if e.effects.is_empty() {
            "none".to_string()
        } else {
            e.effects.join("; ")
        };
        let _ = writeln!(s, "  {eff}");
    }
    s
}

fn truncate(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}

/// Misfit and feature errors across the entries.
pub fn plot(entries: &[Entry]) -> Plot {
    let mut p = Plot::new(
        "error across model versions",
        "history entry",
        "error (RMS, relative)",
    )
    .from_zero();
    p = p.with(Series::line_markers(
        "misfit",
        entries
            .iter()
            .enumerate()
            .map(|(k, e)| ((k + 1) as f64, e.misfit))
            .collect(),
    ));
    let mut features: Vec<&String> = entries.iter().flat_map(|e| e.errors.keys()).collect();
    features.sort();
    features.dedup();
    for f in features {
        let pts: Vec<(f64, f64)> = entries
            .iter()
            .enumerate()
            .filter_map(|(k, e)| e.errors.get(f).map(|v| ((k + 1) as f64, *v)))
            .collect();
        p = p.with(Series::line(f.clone(), pts).dashed());
    }
    p
}

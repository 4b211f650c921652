//! The seed paper's numbers (`reference/paper.toml`, embedded at compile time). See
//! `reference/README.md` for the format and the rules (nothing filled from absent tables).

use serde::{Deserialize, Serialize};

/// The embedded file.
pub const PAPER_TOML: &str = include_str!("../../reference/paper.toml");

/// One number (or sweep endpoint pair) from the paper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    /// Unique key.
    pub id: String,
    /// Paper section.
    pub section: String,
    /// What it is.
    pub quantity: String,
    /// experiment | model_gpm | model_hpm | fit | process.
    pub source: String,
    /// Single value.
    pub value: Option<f64>,
    /// Sweep start value.
    pub from: Option<f64>,
    /// Sweep end value.
    pub to: Option<f64>,
    /// Unit as written.
    pub unit: String,
    /// Conditions.
    pub conditions: Option<String>,
    /// Stated trend.
    pub trend: Option<String>,
    /// Where the paper is silent or inconsistent.
    pub note: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    entry: Vec<Entry>,
}

/// All entries of the embedded file.
pub fn paper() -> Vec<Entry> {
    toml::from_str::<File>(PAPER_TOML)
        .expect("reference/paper.toml is valid (checked by tests/reference.rs)")
        .entry
}

/// The entry with this id.
pub fn get(id: &str) -> Option<Entry> {
    paper().into_iter().find(|e| e.id == id)
}

/// The single value of entry `id`.
pub fn value(id: &str) -> Option<f64> {
    get(id).and_then(|e| e.value)
}

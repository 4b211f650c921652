//! The virtual laboratory: configs become validated SI types, specimens are made and checked,
//! tests are run by protocols, and curves and measurements are reduced to rock properties.
//!
//! | module | what it holds |
//! |---|---|
//! | [`config`] | the study schema ([`config::RunConfig`]; units in every name) and its validation to SI types |
//! | [`genesis`], [`specimen`], [`specimen_check`] | packings: generated, read and written, checked |
//! | [`protocol`], [`cycles`] | triaxial and UCS tests: servo-controlled confinement, then axial loading, with unload–reload cycles |
//! | [`effects`] | the catalogue of optional physical effects (one file each) |
//! | [`curve`] | properties of a stress–strain curve (peak, E50, ν, cracks) |
//! | [`measured`] | laboratory data: format, reader, plausibility checks |
//! | [`simulate`], [`params`] | one test of a model, its cache keys; parameters addressed by name |
//! | [`study`], [`observe`], [`sweep`] | `rockdem run`: a study from one config, the observer it reports to; parameter sweeps |
//! | [`overrides`] | `--scale` / `--rate` applied like config values |
//! | [`output`], [`run_dir`], [`interrupt`] | result files, output folders, resumable interruption |
//! | [`reference`], [`stats`] | the seed paper's numbers; small statistics |
//!
//! Depends on [`crate::engine`] and [`crate::error`] only: everything above the lab builds on it.

pub mod config;
pub mod curve;
pub mod cycles;
pub mod effects;
pub mod genesis;
pub mod interrupt;
pub mod measured;
pub mod observe;
pub mod output;
pub mod overrides;
pub mod params;
pub mod protocol;
pub mod reference;
pub mod run_dir;
pub mod simulate;
pub mod specimen;
pub mod specimen_check;
pub mod stats;
pub mod study;
pub mod sweep;

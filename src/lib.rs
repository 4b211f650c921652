//! rockdem: a bonded-particle discrete-element engine for rock specimens (PFC-style linear parallel
//! bond), with lab-test protocols, cross-engine decks and measurement-driven diagnosis.
//!
//! SI units inside the engine; units are spelt out in every config and output name.
#![warn(missing_docs)]
//!
//! # Layers
//!
//! Dependencies point down only:
//!
//! ```text
//!   cli      clap and anyhow: commands, arguments, terminal output
//!    │
//!   fit      misfit, evaluator, compare, calibrate, diagnose, walk, `rockdem fit`
//!    │
//!   report   plots, cross-validation, the paper reproduction
//!    │
//!   decks    YADE and LIGGGHTS input decks of a specimen and protocol
//!    │
//!   exec     where independent runs go: this machine or a Slurm cluster
//!    │
//!   lab      configs, specimens, protocols, effects, curves, measurements, studies
//!    │
//!   engine   particles, contacts, bonds, walls, laws, the step pipeline (no I/O)
//! ```
//!
//! Beside the layers: [`error`], the library's one error type (every layer but the engine, which
//! has its own variants in it too), and [`progress`], the one progress display (used by `cli` and
//! `fit`).

pub mod cli;
pub mod decks;
pub mod engine;
pub mod error;
pub mod exec;
pub mod fit;
pub mod lab;
pub mod progress;
pub mod report;

pub use error::{Error, Result};

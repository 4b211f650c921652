//! rockdem: a bonded-particle discrete-element engine for rock specimens (PFC-style linear parallel
//! bond), with lab-test protocols, cross-engine decks and measurement-driven diagnosis.
//!
//! SI units inside the engine; units are spelt out in every config and output name.
#![warn(missing_docs)]

pub mod args;
pub mod bench;
pub mod calibrate;
pub mod compare;
pub mod config;
pub mod crossval;
pub mod decks;
pub mod diagnose;
pub mod effects;
pub mod engine;
pub mod error;
pub mod exec;
pub mod fit;
pub mod genesis;
pub mod history;
pub mod interrupt;
pub mod lab;
pub mod measure;
pub mod measured;
pub mod model;
pub mod output;
pub mod protocol;
pub mod reference;
pub mod reproduce;
pub mod run;
pub mod run_dir;
pub mod specimen;
pub mod specimen_check;
pub mod stats;
pub mod svg;
pub mod sweep;
pub mod walk;

pub use error::{Error, Result};

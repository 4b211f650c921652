//! The command line: argument structs (clap) and the glue that turns them into library calls.
//! Only this layer uses clap and anyhow.

pub mod args;
pub mod bench;
pub mod commands;
pub mod crossval;
pub mod deck;
pub mod executor;
pub mod fit;
pub mod lab;
pub mod reproduce;

pub use commands::main;

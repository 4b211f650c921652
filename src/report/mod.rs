//! Reports: the plotter every figure is drawn with, the cross-engine comparison and the
//! reproduction of the seed paper.
//!
//! - [`plot`]: x–y charts as SVG files.
//! - [`crossval`]: one specimen in rockdem, YADE and LIGGGHTS, compared metric by metric.
//! - [`reproduce`]: the seed paper's study re-run and written up against every number it states.

pub mod crossval;
pub mod plot;
pub mod reproduce;

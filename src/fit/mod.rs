//! Models held against measurements: the misfit, the evaluator, and the commands built on them.
//!
//! - [`misfit`]: how far simulated tests are from measured ones (one number, and per property).
//! - [`evaluator`]: a model run at the measured confinements on one packing, cached.
//! - [`compare`]: where a model fails, in words and plots.
//! - [`calibrate`]: Nelder–Mead on chosen parameters; [`diagnose`]: which missing effect explains
//!   what re-calibration cannot; [`walk`]: the whole loop as one report; [`history`]: the error
//!   history of a model file.
//! - [`sequence`]: the calibration sequence, E*, κ*, bond strengths and μ solved against E, ν,
//!   peak and the σ1–σ3 slope (Newton–Broyden), ahead of a calibration.
//! - [`cma`]: the CMA-ES minimiser shared by `diagnose`, `walk` and `fit`.
//! - [`plan`]: `rockdem fit`, any numeric parameters fitted to any data a study produces.

pub mod calibrate;
pub mod cma;
pub mod compare;
pub mod diagnose;
pub mod evaluator;
pub mod history;
pub mod misfit;
pub mod plan;
pub mod sequence;
pub mod walk;

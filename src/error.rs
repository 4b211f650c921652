//! Library error type. Every variant says what is wrong *and* what to change.

use thiserror::Error;

/// Errors raised by the rockdem library.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration or material value is outside its allowed range.
    #[error("invalid value for `{field}`: {value} (allowed: {allowed})")]
    InvalidParameter {
        /// Name of the field as written in the config.
        field: String,
        /// The offending value, formatted.
        value: String,
        /// Human-readable allowed range.
        allowed: String,
    },

    /// A configuration file could not be parsed (unknown key, wrong type, bad TOML).
    #[error("config {path}: {message}")]
    Config {
        /// Path of the file (or `<embedded>`).
        path: String,
        /// Parser message, which names the offending key.
        message: String,
    },

    /// A user-prescribed time step exceeds the stability estimate.
    #[error(
        "time step {given_s:.4e} s is larger than the critical time step estimate {critical_s:.4e} s \
         of this assembly; the safe step (critical x safety) is {safe_s:.4e} s. Set `timestep_s` <= {safe_s:.4e} \
         or remove it to let rockdem choose, or enable `density_scaling` for a quasi-static run"
    )]
    TimestepTooLarge {
        /// Step asked for, seconds.
        given_s: f64,
        /// Critical step estimate, seconds.
        critical_s: f64,
        /// Recommended step, seconds.
        safe_s: f64,
    },

    /// The simulation diverged (NaN, runaway velocities, step above the stability limit).
    #[error(
        "simulation became unstable at step {step}: {reason}. The time step in use is {dt_s:.4e} s; the \
         current safe estimate is {safe_s:.4e} s. Lower `timestep_safety` or `timestep_s` (or raise damping)"
    )]
    Unstable {
        /// Step count when detected.
        step: u64,
        /// What was detected.
        reason: String,
        /// Time step in use, seconds.
        dt_s: f64,
        /// Recomputed safe time step, seconds.
        safe_s: f64,
    },

    /// A specimen file is unreadable or inconsistent.
    #[error("specimen file {path}: {message}")]
    Specimen {
        /// File path.
        path: String,
        /// What is wrong, with line numbers where known.
        message: String,
    },

    /// A specimen or protocol setup cannot be built as asked.
    #[error("{0}")]
    Setup(String),

    /// The work was stopped by a signal (SIGINT/SIGTERM) before it finished.
    #[error("interrupted before the work was complete{}", if resume.is_empty() { String::new() } else { format!("; {resume}") })]
    Interrupted {
        /// How to continue (the command to resume with), or empty.
        resume: String,
    },

    /// I/O failure.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
}

/// Result alias for the library.
pub type Result<T> = std::result::Result<T, Error>;

/// Helper: an out-of-range error for `field`.
pub fn invalid(field: &str, value: impl std::fmt::Display, allowed: &str) -> Error {
    Error::InvalidParameter {
        field: field.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// Check that `value` is finite and lies in the interval described by `lo`/`hi`
/// (`lo_inclusive`, `hi_inclusive` say whether the ends are allowed).
pub fn check_range(
    field: &str,
    value: f64,
    lo: f64,
    lo_inclusive: bool,
    hi: f64,
    hi_inclusive: bool,
) -> Result<f64> {
    let lo_ok = if lo_inclusive {
        value >= lo
    } else {
        value > lo
    };
    let hi_ok = if hi_inclusive {
        value <= hi
    } else {
        value < hi
    };
    if value.is_finite() && lo_ok && hi_ok {
        Ok(value)
    } else {
        let lb = if lo_inclusive { "[" } else { "(" };
        let hb = if hi_inclusive { "]" } else { ")" };
        let hi_s = if hi.is_infinite() {
            "inf".to_string()
        } else {
            format!("{hi}")
        };
        Err(invalid(
            field,
            value,
            &format!("a finite number in {lb}{lo}, {hi_s}{hb}"),
        ))
    }
}

//! The library's one error type. Every variant says what is wrong *and* what to change.
//!
//! Work that fails deep inside is wrapped with what was being done ([`Context::context`], as
//! `reading models/m.toml`), so the message a user sees reads outside-in: `{e}` is the outermost
//! line alone, `{e:#}` the whole chain joined by `: `, and [`std::error::Error::source`] walks it
//! (the command line prints it as "Caused by"). [`crate::bail!`] and [`crate::err!`] build a
//! [`Error::Message`] from a format string.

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

    /// A failure described in words (a rule that the input breaks, a step that went wrong).
    #[error("{0}")]
    Message(String),

    /// A failure, with what was being done when it happened.
    #[error(fmt = fmt_context)]
    Context {
        /// What was being done (`reading models/m.toml`).
        context: String,
        /// What went wrong.
        #[source]
        source: Box<Error>,
    },

    /// An operating-system I/O failure whose path is given by a surrounding [`Error::Context`].
    #[error(transparent)]
    Os(#[from] std::io::Error),

    /// A JSON document could not be read or written.
    #[error(transparent)]
    Json(#[from] serde_json::Error),

    /// A TOML document could not be parsed.
    #[error(transparent)]
    Toml(#[from] toml::de::Error),

    /// A value could not be written as TOML.
    #[error(transparent)]
    TomlWrite(#[from] toml::ser::Error),

    /// A CSV file could not be read or written.
    #[error(transparent)]
    Csv(#[from] csv::Error),

    /// A binary checkpoint could not be read or written.
    #[error(transparent)]
    Bincode(#[from] bincode::Error),

    /// The worker threads could not be started.
    #[error(transparent)]
    Threads(#[from] rayon::ThreadPoolBuildError),

    /// I/O failure.
    #[error("I/O error on {path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// Underlying error.
        source: std::io::Error,
    },
}

fn fmt_context(context: &str, source: &Error, f: &mut std::fmt::Formatter) -> std::fmt::Result {
    if f.alternate() {
        write!(f, "{context}: {source:#}")
    } else {
        f.write_str(context)
    }
}

/// What was being done when a failure happened, added to any fallible result (as anyhow's
/// `Context` does, but into [`Error::Context`]).
pub trait Context<T> {
    /// Wrap the error with `context`.
    fn context<C: std::fmt::Display>(self, context: C) -> Result<T>;
    /// Wrap the error with the context `f` builds (only on failure).
    fn with_context<C: std::fmt::Display, F: FnOnce() -> C>(self, f: F) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for std::result::Result<T, E> {
    fn context<C: std::fmt::Display>(self, context: C) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: context.to_string(),
            source: Box::new(e.into()),
        })
    }
    fn with_context<C: std::fmt::Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: f().to_string(),
            source: Box::new(e.into()),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context<C: std::fmt::Display>(self, context: C) -> Result<T> {
        self.ok_or_else(|| Error::Message(context.to_string()))
    }
    fn with_context<C: std::fmt::Display, F: FnOnce() -> C>(self, f: F) -> Result<T> {
        self.ok_or_else(|| Error::Message(f().to_string()))
    }
}

impl Error {
    /// A [`Error::Message`] from any displayable text.
    pub fn msg(text: impl std::fmt::Display) -> Self {
        Error::Message(text.to_string())
    }

    /// Whether this error, or one it wraps, is [`Error::Interrupted`].
    pub fn is_interrupted(&self) -> bool {
        match self {
            Error::Interrupted { .. } => true,
            Error::Context { source, .. } => source.is_interrupted(),
            _ => false,
        }
    }
}

/// Return early with an [`Error::Message`] built like `format!`.
#[macro_export]
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::Error::Message(format!($($arg)*)).into())
    };
}

/// An [`Error::Message`] built like `format!`.
#[macro_export]
macro_rules! err {
    ($($arg:tt)*) => {
        $crate::error::Error::Message(format!($($arg)*))
    };
}

/// Return early with an [`Error::Message`] unless the condition holds.
#[macro_export]
macro_rules! ensure {
    ($cond:expr, $($arg:tt)*) => {
        if !$cond {
            $crate::bail!($($arg)*);
        }
    };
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

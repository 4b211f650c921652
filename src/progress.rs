//! The one progress display of every long command: an `indicatif` line redrawn in place when
//! standard error is a terminal, and otherwise (a log file, a batch job) one plain line every
//! `ROCKDEM_PROGRESS_EVERY_S` seconds (default 60, allowed 0.5 to 86,400), so that a log of a long
//! run always says where it is.
//!
//! indicatif draws, clears and rate-limits the terminal line and knows when standard error is not
//! one; the log mode is a few lines here because indicatif draws nothing at all off a terminal.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Seconds between two log lines unless `ROCKDEM_PROGRESS_EVERY_S` says otherwise.
pub const DEFAULT_LOG_EVERY_S: f64 = 60.0;

/// A progress display: a terminal line, a log line at an interval, or nothing (`quiet`).
pub struct Display {
    label: String,
    bar: Option<indicatif::ProgressBar>,
    log: bool,
    every_s: f64,
    t0: Instant,
    last_log: Mutex<Option<Instant>>,
}

impl Display {
    /// A display whose log lines start with `label`. With `total`, a terminal shows a bar of
    /// `position` out of `total` `unit`s before the message; without, the message alone.
    pub fn new(label: &str, total: Option<(u64, &str)>, quiet: bool) -> Self {
        let terminal = !quiet && std::io::stderr().is_terminal();
        let bar = terminal.then(|| match total {
            Some((n, unit)) => {
                let b = indicatif::ProgressBar::new(n);
                b.set_style(
                    indicatif::ProgressStyle::with_template(&format!(
                        "{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit}  {{msg}}"
                    ))
                    .expect("valid template")
                    .progress_chars("=> "),
                );
                b
            }
            None => {
                let b = indicatif::ProgressBar::new_spinner();
                b.set_style(
                    indicatif::ProgressStyle::with_template("{msg}").expect("valid template"),
                );
                b.enable_steady_tick(Duration::from_millis(500));
                b
            }
        });
        Self {
            label: label.to_string(),
            bar,
            log: !quiet && !terminal,
            every_s: log_every_s(),
            t0: Instant::now(),
            last_log: Mutex::new(None),
        }
    }

    /// Show `message` (and `position` on a bar). A log gets a line only when the interval has
    /// passed since the last one (the first update waits one interval too).
    pub fn update(&self, position: u64, message: impl FnOnce() -> String) {
        if let Some(b) = &self.bar {
            b.set_position(position);
            b.set_message(message());
        } else if self.log {
            let mut last = self.last_log.lock().unwrap();
            let since = last.unwrap_or(self.t0).elapsed().as_secs_f64();
            if since >= self.every_s {
                *last = Some(Instant::now());
                self.log_line(&message());
            }
        }
    }

    /// Show `message` now: on the terminal line, or as a log line whatever the interval.
    pub fn event(&self, position: u64, message: &str) {
        if let Some(b) = &self.bar {
            b.set_position(position);
            b.set_message(message.to_string());
        } else if self.log {
            *self.last_log.lock().unwrap() = Some(Instant::now());
            self.log_line(message);
        }
    }

    /// A line above the progress line (or in the log), e.g. a notice or a warning.
    pub fn println(&self, text: &str) {
        match &self.bar {
            Some(b) => b.println(text),
            None => {
                if self.log {
                    eprintln!("{text}");
                }
            }
        }
    }

    /// Leave the last terminal line standing.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }

    /// Remove the terminal line.
    pub fn clear(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }

    fn log_line(&self, message: &str) {
        eprintln!(
            "{} {:.0} s: {message}",
            self.label,
            self.t0.elapsed().as_secs_f64()
        );
    }
}

/// `ROCKDEM_PROGRESS_EVERY_S` when set and in range, else [`DEFAULT_LOG_EVERY_S`] (with a warning
/// naming the variable, the value and the range).
pub fn log_every_s() -> f64 {
    let Ok(v) = std::env::var("ROCKDEM_PROGRESS_EVERY_S") else {
        return DEFAULT_LOG_EVERY_S;
    };
    match v.trim().parse::<f64>() {
        Ok(s) if (0.5..=86_400.0).contains(&s) => s,
        _ => {
            eprintln!(
                "WARNING: ROCKDEM_PROGRESS_EVERY_S = {v:?} is out of range (a number of seconds \
                 from 0.5 to 86400); progress lines come every {DEFAULT_LOG_EVERY_S} s"
            );
            DEFAULT_LOG_EVERY_S
        }
    }
}

/// The display of a study ([`crate::lab::study::run_study`]): notices above one line that holds
/// every test's phase, strain, q, cracks and ETA ([`crate::lab::observe::describe_all`]).
/// Warnings are shown even when `quiet`.
pub struct StudyDisplay {
    line: Display,
    quiet: bool,
}

impl StudyDisplay {
    /// A display on standard error (nothing but warnings when `quiet`).
    pub fn new(quiet: bool) -> Self {
        Self {
            line: Display::new("progress", None, quiet),
            quiet,
        }
    }

    /// Leave the last line standing.
    pub fn finish(&self) {
        self.line.finish();
    }
}

impl crate::lab::observe::Observer for StudyDisplay {
    fn notice(&self, text: &str) {
        if self.quiet && !text.starts_with("WARNING") {
            return;
        }
        match &self.line.bar {
            Some(b) => b.println(text),
            None => eprintln!("{text}"),
        }
    }

    fn progress(&self, tests: &[crate::lab::observe::TestProgress]) {
        self.line
            .update(0, || crate::lab::observe::describe_all(tests));
    }
}

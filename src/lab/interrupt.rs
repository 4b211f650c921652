//! Cooperative interruption of long work (SIGINT, SIGTERM).
//!
//! The library installs no signal handler: an application calls [`request`] from its own handler
//! (the `rockdem` binary does, for SIGINT, SIGTERM and SIGHUP). Every long loop checks
//! [`check`] between chunks of work: a test run between chunks of steps
//! ([`crate::lab::protocol::TestRun::advance`]), specimen genesis between its stages. A study that is
//! interrupted writes a last checkpoint of each running test first, so `--resume` continues it
//! (see [`crate::lab::run_dir`]); work is never cut off in the middle of a step, so a resumed run gives
//! the same bytes as an uninterrupted one.

use crate::error::{Error, Result};
use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

/// Ask every running loop to stop at its next check.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// True once [`request`] was called (and not [`clear`]ed since).
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// Forget an earlier request (for a host that runs several jobs in one process).
pub fn clear() {
    REQUESTED.store(false, Ordering::SeqCst);
}

/// `Err(Error::Interrupted)` when a stop was requested.
pub fn check() -> Result<()> {
    if requested() {
        Err(Error::Interrupted {
            resume: String::new(),
        })
    } else {
        Ok(())
    }
}

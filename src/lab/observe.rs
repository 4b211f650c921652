//! What a running study reports: the library never prints; it calls an [`Observer`], and the
//! caller decides what to show (the command line draws [`crate::progress::Display`] lines, a
//! binding may collect curves, a test may record events).
//!
//! Events, in order for each test: [`Observer::progress`] snapshots of every test about twice a
//! second while any runs; [`Observer::curve_point`] for every new point of the stress–strain
//! record (axial strain [-], deviatoric stress q = σ1 − σ3 [MPa], volumetric strain [-]);
//! [`Observer::cracks`] whenever the broken-bond counts since the start of loading change; and
//! [`Observer::test_done`] with the test's summary. [`Observer::notice`] carries what a user should
//! read (specimen warnings, what is being prepared, a resumed run).

use crate::lab::curve::CurvePoint;
use crate::lab::study::TestSummary;

/// Where a test is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Phase {
    /// Waiting for a free core.
    #[default]
    Queued,
    /// Confining stress being reached by the servos.
    Consolidating,
    /// Axial loading at the configured strain rate.
    Loading,
    /// Finished (or read back from an earlier run).
    Done,
}

/// A snapshot of one test of a study.
#[derive(Debug, Clone, Copy, Default)]
pub struct TestProgress {
    /// Confining stress σ3 [MPa].
    pub sigma3_mpa: f64,
    /// Phase of the test.
    pub phase: Phase,
    /// Axial strain [-] (compression positive).
    pub axial_strain: f64,
    /// Deviatoric stress q [MPa].
    pub q_mpa: f64,
    /// Broken bonds since the start of loading.
    pub cracks: u64,
    /// Wall-clock seconds since the test started.
    pub elapsed_s: f64,
    /// Estimated seconds left while loading (elapsed × remaining / done fraction of the strain
    /// limit; an upper bound, as most tests stop at their peak rule first).
    pub eta_s: Option<f64>,
}

/// Receives a study's events. Every method has an empty default; calls come from the study's
/// worker threads, hence `Sync`.
pub trait Observer: Sync {
    /// Text for the user.
    fn notice(&self, _text: &str) {}
    /// The state of every test of the study (σ3 order).
    fn progress(&self, _tests: &[TestProgress]) {}
    /// A new point of the test at `sigma3_mpa`.
    fn curve_point(&self, _sigma3_mpa: f64, _point: &CurvePoint) {}
    /// Tensile and shear cracks of the test at `sigma3_mpa` since loading began.
    fn cracks(&self, _sigma3_mpa: f64, _tensile: u64, _shear: u64) {}
    /// A finished test.
    fn test_done(&self, _summary: &TestSummary) {}
}

/// An observer that ignores everything.
pub struct Silent;

impl Observer for Silent {}

/// An observer that writes notices to standard error and ignores the rest (what a library caller
/// without a display of its own gets from [`crate::lab::study::prepare_specimen`]).
pub struct Stderr;

impl Observer for Stderr {
    fn notice(&self, text: &str) {
        eprintln!("{text}");
    }
}

impl TestProgress {
    /// One line of text: `[σ3 3 MPa: ε 0.512% q 20.31 MPa cracks 12 ETA≤40s]`.
    pub fn describe(&self) -> String {
        let state = match self.phase {
            Phase::Done => "done".to_string(),
            Phase::Queued => "queued".to_string(),
            Phase::Consolidating => "consolidating".to_string(),
            Phase::Loading => format!(
                "ε {:.3}% q {:.2} MPa cracks {} ETA≤{:.0}s",
                100.0 * self.axial_strain,
                self.q_mpa,
                self.cracks,
                self.eta_s.unwrap_or(0.0)
            ),
        };
        format!("[σ3 {} MPa: {state}]", self.sigma3_mpa)
    }
}

/// The line of a whole study: every test's [`TestProgress::describe`], space-separated.
pub fn describe_all(tests: &[TestProgress]) -> String {
    tests
        .iter()
        .map(TestProgress::describe)
        .collect::<Vec<_>>()
        .join(" ")
}

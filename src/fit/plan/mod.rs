//! `rockdem fit`: calibrate any numeric model parameters to any data the model can produce.
//!
//! ```text
//!   plan.toml ──► plan (validate, resolve targets) ──► objective (packings, cases, cache, misfit)
//!                                                  └─► search (CMA-ES stages, finalists) ──► report
//! ```
//!
//! - [`plan`]: the plan file: models, parameters with bounds, targets (a value, or an entry of
//!   `reference/paper.toml`; "the model at parameter value X" via `at`), packings, loading, budget.
//! - [`objective`]: runs and misfit (equations in its docs).
//! - [`search`]: CMA-ES with reflection at the bounds, stages, budget, replicate finalists.
//! - [`report`]: `fit.json`, `report.md`, the convergence plot and one calibrated config per kind.
//!
//! Multi-fidelity: the search runs at the plan's `scale` (a reduced specimen); `--check-scale 1`
//! re-runs the winner at full size on every packing and reports the transfer error
//! (full − reduced)/|target| of every target.

pub mod objective;
pub mod report;
pub mod schema;
pub mod search;

use crate::error::{Context, Result};
use objective::{Evaluation, Objective, packings};
use schema::{Plan, Resolved};
use search::{Progress, SearchResult};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The winner re-run at another scale.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FidelityCheck {
    /// Scale of the check.
    pub scale: f64,
    /// The winner at that scale, every packing.
    pub evaluation: Evaluation,
    /// (check mean − search-scale mean)/|target| per checked target, in their order (None: missing).
    pub transfer_error: Vec<Option<f64>>,
    /// Wall clock of the check [s].
    pub wall_clock_s: f64,
    /// The winner after the plan's `[[correction]]`s, re-run at the check scale (None: no
    /// corrections).
    pub corrected: Option<Evaluation>,
}

impl FitResult {
    /// The values written to the calibrated configs: the corrected ones when a correction ran.
    pub fn final_values(&self) -> &[f64] {
        match self.check.as_ref().and_then(|c| c.corrected.as_ref()) {
            Some(e) => &e.values,
            None => &self.search.best().values,
        }
    }
}

/// Everything a fit produced.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitResult {
    /// The plan as read.
    pub plan: Plan,
    /// Start values of the parameters (plan order).
    pub start: Vec<f64>,
    /// The search.
    pub search: SearchResult,
    /// The multi-fidelity check, if asked for.
    pub check: Option<FidelityCheck>,
    /// Simulations run (cache hits excluded).
    pub runs: usize,
    /// Runs read from the cache.
    pub cache_hits: usize,
    /// Distinct runs per packing of one evaluation.
    pub cases_per_packing: usize,
    /// Total wall clock [s].
    pub wall_clock_s: f64,
    /// Parallel runs.
    pub jobs: usize,
}

/// A search's progress on [`crate::progress::Display`]: a bar of evaluations on a terminal, one
/// log line per generation otherwise.
struct Display(crate::progress::Display);

impl Display {
    fn new(total: usize, quiet: bool) -> Self {
        Self(crate::progress::Display::new(
            "fit:",
            Some((total as u64, "evaluations")),
            quiet,
        ))
    }
}

impl Progress for Display {
    fn generation(&self, stage: &str, generation: usize, used: usize, budget: usize, best: f64) {
        self.0.event(
            used as u64,
            &format!(
                "stage {stage}, generation {generation}, {used}/{budget} evaluations, best misfit {best:.4}"
            ),
        );
    }
}

struct Silent;
impl Progress for Silent {
    fn generation(&self, _: &str, _: usize, _: usize, _: usize, _: f64) {}
}

/// Run a resolved plan into `out` (the caller has claimed the folder), on this machine.
pub fn run_fit(
    plan: &Resolved,
    out: &std::path::Path,
    jobs: usize,
    check: Option<(f64, &[String])>,
    quiet: bool,
) -> Result<FitResult> {
    run_fit_on(
        plan,
        out,
        jobs,
        check,
        quiet,
        crate::exec::Executor::local(),
    )
}

/// Threads that wait for a remote executor's runs: a generation's every run at once.
const REMOTE_WAITERS: usize = 256;

/// [`run_fit`] with the runs on `executor`.
pub fn run_fit_on(
    plan: &Resolved,
    out: &std::path::Path,
    jobs: usize,
    check: Option<(f64, &[String])>,
    quiet: bool,
    executor: std::sync::Arc<crate::exec::Executor>,
) -> Result<FitResult> {
    let t0 = Instant::now();
    let jobs = if jobs == 0 {
        crate::exec::cores()
    } else {
        jobs
    };
    let threads = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("starting the worker threads")
    };
    let work = threads(jobs)?;
    // Remote runs only wait here: enough threads that a generation's runs form one batch.
    let waiters = if executor.is_local() {
        None
    } else {
        Some(threads(REMOTE_WAITERS)?)
    };
    let pool = waiters.as_ref().unwrap_or(&work);
    let packs = work.install(|| packings(plan, &out.join("specimens"), quiet))?;
    let obj = Objective::new(plan, packs, out.join("cache")).with_executor(executor.clone());
    let display = Display::new(plan.plan.search.evaluations, quiet);
    let progress: &dyn Progress = if quiet { &Silent } else { &display };
    let result = search::search(&obj, pool, progress)?;
    display.0.clear();
    let check = match check {
        Some((s, ids)) => Some(fidelity_check(
            plan,
            &result,
            (s, ids),
            out,
            [&work, pool],
            &executor,
            quiet,
        )?),
        None => None,
    };
    Ok(FitResult {
        plan: plan.plan.clone(),
        start: plan.start()?,
        search: result,
        check,
        runs: obj.runs(),
        cache_hits: obj.cache_hits(),
        cases_per_packing: obj.cases().len(),
        wall_clock_s: t0.elapsed().as_secs_f64(),
        jobs,
    })
}

fn fidelity_check(
    plan: &Resolved,
    result: &SearchResult,
    (scale, ids): (f64, &[String]),
    out: &std::path::Path,
    [work, pool]: [&rayon::ThreadPool; 2],
    executor: &std::sync::Arc<crate::exec::Executor>,
    quiet: bool,
) -> Result<FidelityCheck> {
    let targets = &plan.plan.targets;
    let active: Vec<usize> = if ids.is_empty() {
        (0..targets.len()).collect()
    } else {
        ids.iter()
            .map(|id| {
                targets
                    .iter()
                    .position(|t| &t.id == id)
                    .ok_or_else(|| crate::err!("--check-targets: `{id}` is not a target id"))
            })
            .collect::<Result<_>>()?
    };
    let t0 = Instant::now();
    let mut at = plan.clone();
    at.plan.scale = scale;
    for m in at.models.values_mut() {
        m.specimen.scale = scale;
    }
    let dir = out.join(format!("specimens-scale{scale}"));
    let packs = work.install(|| packings(&at, &dir, quiet))?;
    let obj = Objective::new(&at, packs, out.join("cache")).with_executor(executor.clone());
    let best = result.best();
    let e = pool.install(|| obj.evaluate_targets(&best.values, &at.plan.seeds, &active))?;
    let corrected = if plan.plan.corrections.is_empty() {
        None
    } else {
        let x = corrected_values(plan, &best.values, &e)?;
        Some(pool.install(|| obj.evaluate_targets(&x, &at.plan.seeds, &active))?)
    };
    let transfer_error = e
        .targets
        .iter()
        .map(|a| {
            let b = best.targets.iter().find(|b| b.id == a.id)?;
            Some((a.mean? - b.mean?) / a.target.abs())
        })
        .collect();
    Ok(FidelityCheck {
        scale,
        evaluation: e,
        transfer_error,
        wall_clock_s: t0.elapsed().as_secs_f64(),
        corrected,
    })
}

/// The plan's corrections applied to `x` with the check evaluation `e`, clamped to the bounds.
fn corrected_values(plan: &Resolved, x: &[f64], e: &Evaluation) -> Result<Vec<f64>> {
    let mut x = x.to_vec();
    for c in &plan.plan.corrections {
        let ratios: Vec<f64> = c
            .targets
            .iter()
            .map(|id| {
                let t = e.targets.iter().find(|t| &t.id == id).ok_or_else(|| {
                    crate::err!("[[correction]]: target `{id}` is not among the checked targets")
                })?;
                let m = t.mean.ok_or_else(|| {
                    crate::err!("[[correction]]: the check gave no value for `{id}`")
                })?;
                Ok(t.target / m)
            })
            .collect::<Result<_>>()?;
        let f = ratios.iter().sum::<f64>() / ratios.len() as f64;
        for n in &c.parameters {
            let k = plan
                .plan
                .parameters
                .iter()
                .position(|p| &p.name == n)
                .expect("validated");
            let p = &plan.plan.parameters[k];
            x[k] = (x[k] * f).clamp(p.lower, p.upper);
        }
    }
    Ok(x)
}

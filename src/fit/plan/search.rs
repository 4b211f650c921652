//! The search: CMA-ES over the fitted parameters in unit-cube coordinates, stage by stage, within a
//! budget of evaluations and wall-clock minutes; then the best candidates re-run on every packing.
//!
//! - **Method.** CMA-ES (Hansen 2016, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772),
//!   from the `cmaes` crate: it needs no gradient, is invariant to any monotone transform of the
//!   misfit and to rescaling the parameters, tolerates noise, and evaluates a whole generation
//!   (λ = 4 + ⌊3 ln n⌋ candidates by default) in parallel.
//! - **Bounds.** Parameter k lives in u_k ∈ [0, 1] (log scale for positive bounds spanning more than
//!   a factor 4, [`super::schema::ParameterSpec::log_scale`]); the optimiser's free coordinate y_k is
//!   folded into [0, 1] by reflection, u = y mod 2 for y mod 2 ≤ 1 and 2 − (y mod 2) otherwise, so
//!   no candidate ever leaves its bounds and the map is continuous.
//! - **Stages.** `[[stage]]` tables fit a subset of the parameters with the others held at the best
//!   values so far (e.g. elastic first, then strength, then all together), optionally on a subset
//!   of the targets (then only their runs are made); misfits are compared within a stage only.
//!   Without stages, one stage fits everything. The finalists come from the last stage.
//! - **Budget.** A generation starts only when it fits in the evaluation budget and the minutes are
//!   not spent; a finished search is re-run identically from the cache (same seed, same draws).
//! - **Replicates.** The search runs each candidate on `search.search_packings` packings; the
//!   `search.finalists` best distinct candidates are then run on every packing, and the one with
//!   the lowest misfit of the packing means wins.

use super::objective::{Evaluation, Objective};
use super::schema::Resolved;
use crate::err;
use crate::error::{Context, Result};
use cmaes::{CMAESOptions, DVector};
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::time::Instant;

/// Fold a free coordinate into [0, 1] by reflection.
pub fn fold(y: f64) -> f64 {
    let t = y.rem_euclid(2.0);
    if t <= 1.0 { t } else { 2.0 - t }
}

/// One evaluation of the search, with where it happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Stage name.
    pub stage: String,
    /// Generation within the stage (0: the stage's start point).
    pub generation: usize,
    /// The evaluation.
    pub evaluation: Evaluation,
}

/// Why the search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every stage finished within its budget (or converged).
    Completed,
    /// The evaluation budget was spent.
    Evaluations,
    /// The wall-clock budget was spent.
    Minutes,
}

/// The outcome of [`search`].
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SearchResult {
    /// Every evaluation, in (stage, generation, misfit) order.
    pub steps: Vec<Step>,
    /// The best candidates re-run on every packing, best first.
    pub finalists: Vec<Evaluation>,
    /// The start point on every packing, every target.
    pub start: Evaluation,
    /// Why the search ended.
    pub stopped_by: StopReason,
    /// Search wall-clock time [s] (without the finalists).
    pub search_s: f64,
}

impl SearchResult {
    /// The winner (lowest misfit over every packing).
    pub fn best(&self) -> &Evaluation {
        &self.finalists[0]
    }

    /// The start point on every packing, every target.
    pub fn start(&self) -> &Evaluation {
        &self.start
    }
}

/// A stage: which parameters (indices into the plan's) move, and its evaluation budget.
#[derive(Debug, Clone)]
pub struct StagePlan {
    /// Name.
    pub name: String,
    /// Indices of the free parameters.
    pub free: Vec<usize>,
    /// Evaluations for this stage.
    pub evaluations: usize,
    /// Indices of the targets it fits.
    pub active: Vec<usize>,
    /// Initial step σ₀.
    pub initial_step: f64,
}

/// Progress reports of a search.
pub trait Progress: Sync {
    /// A generation finished: evaluations used so far and the best misfit so far.
    fn generation(&self, stage: &str, generation: usize, used: usize, budget: usize, best: f64);
}

/// Stages of a plan: its `[[stage]]` tables, or one stage with every parameter.
pub fn stages(plan: &Resolved) -> Vec<StagePlan> {
    let p = &plan.plan;
    let all: Vec<usize> = (0..p.targets.len()).collect();
    if p.stages.is_empty() {
        return vec![StagePlan {
            name: "all".into(),
            free: (0..p.parameters.len()).collect(),
            evaluations: p.search.evaluations,
            active: all,
            initial_step: p.search.initial_step,
        }];
    }
    p.stages
        .iter()
        .map(|s| StagePlan {
            name: s.name.clone(),
            free: s
                .parameters
                .iter()
                .map(|n| {
                    p.parameters
                        .iter()
                        .position(|q| &q.name == n)
                        .expect("validated")
                })
                .collect(),
            evaluations: s.evaluations,
            active: match &s.targets {
                None => all.clone(),
                Some(ids) => ids
                    .iter()
                    .map(|id| {
                        p.targets
                            .iter()
                            .position(|t| &t.id == id)
                            .expect("validated")
                    })
                    .collect(),
            },
            initial_step: s.initial_step.unwrap_or(p.search.initial_step),
        })
        .collect()
}

/// Population of a stage with `dim` free parameters.
pub fn population(plan: &Resolved, dim: usize) -> usize {
    match plan.plan.search.population {
        0 => 4 + (3.0 * (dim as f64).ln()).floor() as usize,
        n => n,
    }
}

/// Run the search and the finalists' check.
pub fn search(
    obj: &Objective,
    pool: &rayon::ThreadPool,
    progress: &dyn Progress,
) -> Result<SearchResult> {
    let plan = obj.plan;
    let s = &plan.plan.search;
    let t0 = Instant::now();
    let minutes = s.minutes;
    let seeds: Vec<u64> = plan.plan.seeds[..s.search_packings].to_vec();
    let params = &plan.plan.parameters;
    let mut best_x = plan.start()?;
    let mut steps: Vec<Step> = Vec::new();
    let mut used = 0usize;
    let mut stopped_by = StopReason::Completed;
    let total = s.evaluations;
    let mut last_stage = 0;
    'stages: for st in stages(plan) {
        if used + 1 > total {
            stopped_by = StopReason::Evaluations;
            break;
        }
        last_stage = steps.len();
        let start = pool.install(|| obj.evaluate_targets(&best_x, &seeds, &st.active))?;
        used += 1;
        steps.push(Step {
            stage: st.name.clone(),
            generation: 0,
            evaluation: start,
        });
        let lambda = population(plan, st.free.len());
        let mean: Vec<f64> = st
            .free
            .iter()
            .map(|&k| params[k].to_unit(best_x[k]))
            .collect();
        let held = best_x.clone();
        let to_x = |y: &DVector<f64>| -> Vec<f64> {
            let mut x = held.clone();
            for (i, &k) in st.free.iter().enumerate() {
                x[k] = params[k].from_unit(fold(y[i]));
            }
            x
        };
        let failure: Mutex<Option<crate::Error>> = Mutex::new(None);
        let records: Mutex<Vec<Evaluation>> = Mutex::new(Vec::new());
        let f = |y: &DVector<f64>| -> f64 {
            match obj.evaluate_targets(&to_x(y), &seeds, &st.active) {
                Ok(e) => {
                    let m = e.misfit;
                    records.lock().unwrap().push(e);
                    m
                }
                Err(e) => {
                    failure.lock().unwrap().get_or_insert(e);
                    f64::NAN
                }
            }
        };
        let mut cma = CMAESOptions::new(mean, st.initial_step)
            .population_size(lambda)
            .seed(s.seed)
            .build(&f)
            .map_err(|e| err!("CMA-ES options: {e:?}"))?;
        let mut stage_used = 1usize;
        for generation in 1.. {
            if used + lambda > total || stage_used + lambda > st.evaluations {
                if used + lambda > total {
                    stopped_by = StopReason::Evaluations;
                    break 'stages;
                }
                break;
            }
            if t0.elapsed().as_secs_f64() >= minutes * 60.0 {
                stopped_by = StopReason::Minutes;
                break 'stages;
            }
            let end = pool.install(|| cma.next_parallel());
            if crate::lab::interrupt::requested() {
                return Err(crate::error::Error::Interrupted {
                    resume:
                        "run the same `rockdem fit` command again: finished runs are read back \
                             from the cache and the search continues where it stopped"
                            .into(),
                });
            }
            if let Some(e) = failure.lock().unwrap().take() {
                return Err(e).context(format!("stage `{}`, generation {generation}", st.name));
            }
            let mut gen_evals = std::mem::take(&mut *records.lock().unwrap());
            gen_evals.sort_by(|a, b| {
                a.misfit
                    .total_cmp(&b.misfit)
                    .then_with(|| cmp_values(&a.values, &b.values))
            });
            used += gen_evals.len();
            stage_used += gen_evals.len();
            for e in gen_evals {
                steps.push(Step {
                    stage: st.name.clone(),
                    generation,
                    evaluation: e,
                });
            }
            let best = best_of(&steps[last_stage..]).misfit;
            progress.generation(&st.name, generation, used, total, best);
            if end.is_some() {
                break;
            }
        }
        best_x = best_of(&steps[last_stage..]).values.clone();
    }
    let search_s = t0.elapsed().as_secs_f64();
    let mut finalists = finalists(obj, pool, &steps[last_stage..], &plan.start()?)?;
    let start = finalists.pop().expect("the start point is evaluated last");
    Ok(SearchResult {
        steps,
        finalists,
        start,
        stopped_by,
        search_s,
    })
}

fn cmp_values(a: &[f64], b: &[f64]) -> std::cmp::Ordering {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.total_cmp(y))
        .find(|o| o.is_ne())
        .unwrap_or(std::cmp::Ordering::Equal)
}

fn best_of(steps: &[Step]) -> &Evaluation {
    steps
        .iter()
        .map(|s| &s.evaluation)
        .min_by(|a, b| {
            a.misfit
                .total_cmp(&b.misfit)
                .then_with(|| cmp_values(&a.values, &b.values))
        })
        .expect("at least the start point")
}

/// The `finalists` best distinct candidates on every packing, best first, then the start point.
fn finalists(
    obj: &Objective,
    pool: &rayon::ThreadPool,
    steps: &[Step],
    start: &[f64],
) -> Result<Vec<Evaluation>> {
    let plan = obj.plan;
    let mut ranked: Vec<&Evaluation> = steps.iter().map(|s| &s.evaluation).collect();
    ranked.sort_by(|a, b| {
        a.misfit
            .total_cmp(&b.misfit)
            .then_with(|| cmp_values(&a.values, &b.values))
    });
    let mut picked: Vec<Vec<f64>> = Vec::new();
    for e in ranked {
        if picked.len() >= plan.plan.search.finalists {
            break;
        }
        if !picked.iter().any(|p| p == &e.values) {
            picked.push(e.values.clone());
        }
    }
    let seeds = plan.plan.seeds.clone();
    let n = picked.len();
    picked.push(start.to_vec());
    let mut out: Vec<Evaluation> = pool.install(|| {
        use rayon::prelude::*;
        picked
            .par_iter()
            .map(|x| obj.evaluate(x, &seeds))
            .collect::<Result<Vec<_>>>()
    })?;
    out[..n].sort_by(|a, b| {
        a.misfit
            .total_cmp(&b.misfit)
            .then_with(|| cmp_values(&a.values, &b.values))
    });
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::fold;

    #[test]
    fn folding_keeps_every_coordinate_in_the_unit_interval_and_is_continuous() {
        for k in -400..=400 {
            let y = k as f64 * 0.0137;
            let u = fold(y);
            assert!((0.0..=1.0).contains(&u), "fold({y}) = {u}");
            let d = fold(y + 1e-9) - u;
            assert!(d.abs() <= 1.1e-9, "jump at {y}");
        }
        assert_eq!(fold(0.3), 0.3);
        assert!((fold(1.3) - 0.7).abs() < 1e-12);
        assert!((fold(-0.3) - 0.3).abs() < 1e-12);
    }
}

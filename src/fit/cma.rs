//! A budgeted CMA-ES minimiser over bounded parameters, for callers with their own misfit
//! (`rockdem diagnose`, the paper-experiment walk); `rockdem fit` drives the same optimiser
//! through its stages in [`super::search`].
//!
//! Parameter k lives in u_k ∈ [0, 1] ([`ParameterSpec::to_unit`], log scale where the bounds span
//! more than a factor 4); the optimiser's free coordinate is folded into [0, 1] by reflection
//! ([`super::plan::search::fold`]). The start point is evaluated first; then whole generations of λ
//! candidates (λ = 4 + ⌊3 ln n⌋, Hansen 2016) while they fit in the evaluation budget. With
//! `concurrency` = 1 the candidates are evaluated one after another: each evaluation is itself
//! parallel (one run per confinement, [`crate::fit::evaluator::Evaluator`]). With more, a generation's
//! candidates are evaluated at once (so a remote executor gets them as one batch,
//! [`crate::exec`]) and recorded in the order of their parameter values. Either way the draws
//! and the misfits, and so the result, do not depend on the core count or the executor.

use super::plan::schema::ParameterSpec;
use super::plan::search::fold;
use crate::err;
use crate::error::Result;
use cmaes::{CMAESOptions, DVector};
use serde::Serialize;
use std::sync::Mutex;

/// One evaluated point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trial {
    /// Parameter values (in the units of their paths).
    pub values: Vec<f64>,
    /// Misfit (non-finite misfits are recorded as `f64::MAX`).
    pub misfit: f64,
}

/// Population size for `dim` free parameters.
pub fn population(dim: usize) -> usize {
    4 + (3.0 * (dim.max(1) as f64).ln()).floor() as usize
}

/// Minimise `f` over `params` from `start`, within `budget` evaluations (the start point
/// included); σ₀ = `initial_step` in unit coordinates; up to `concurrency` evaluations at once.
/// Returns every trial, generation by generation.
pub fn minimize(
    params: &[ParameterSpec],
    start: &[f64],
    budget: usize,
    initial_step: f64,
    seed: u64,
    concurrency: usize,
    f: impl Fn(&[f64]) -> Result<f64> + Sync,
) -> Result<Vec<Trial>> {
    let mut trials = vec![Trial {
        values: start.to_vec(),
        misfit: finite(f(start)?),
    }];
    let lambda = population(params.len());
    if params.is_empty() || budget < 1 + lambda {
        return Ok(trials);
    }
    let to_x = |y: &DVector<f64>| -> Vec<f64> {
        params
            .iter()
            .enumerate()
            .map(|(k, p)| p.from_unit(fold(y[k])))
            .collect()
    };
    let mean: Vec<f64> = params
        .iter()
        .zip(start)
        .map(|(p, &v)| p.to_unit(v.clamp(p.lower, p.upper)))
        .collect();
    let log: Mutex<(Vec<Trial>, Option<crate::Error>)> = Mutex::new((Vec::new(), None));
    let objective = |y: &DVector<f64>| -> f64 {
        let x = to_x(y);
        if log.lock().unwrap().1.is_some() {
            return f64::MAX;
        }
        let r = f(&x);
        let mut l = log.lock().unwrap();
        match r {
            Ok(m) => {
                let m = finite(m);
                l.0.push(Trial {
                    values: x,
                    misfit: m,
                });
                m
            }
            Err(e) => {
                l.1.get_or_insert(e);
                f64::MAX
            }
        }
    };
    let mut cma = CMAESOptions::new(mean, initial_step)
        .population_size(lambda)
        .seed(seed)
        .build(objective)
        .map_err(|e| err!("CMA-ES options: {e:?}"))?;
    let pool = match concurrency {
        0 | 1 => None,
        n => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n.min(lambda))
                .build()
                .map_err(|e| err!("threads for a CMA-ES generation: {e}"))?,
        ),
    };
    while trials.len() + lambda <= budget {
        let end = match &pool {
            None => cma.next(),
            Some(p) => p.install(|| cma.next_parallel()),
        };
        let mut l = log.lock().unwrap();
        if let Some(e) = l.1.take() {
            return Err(e);
        }
        if pool.is_some() {
            l.0.sort_by(|a, b| {
                let key = |t: &Trial| t.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                key(a).cmp(&key(b))
            });
        }
        trials.append(&mut l.0);
        if end.is_some() {
            break;
        }
    }
    Ok(trials)
}

fn finite(m: f64) -> f64 {
    if m.is_finite() { m } else { f64::MAX }
}

/// The trial with the lowest misfit (the first of equals).
pub fn best(trials: &[Trial]) -> &Trial {
    trials
        .iter()
        .reduce(|a, b| if b.misfit < a.misfit { b } else { a })
        .expect("at least the start point")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(name: &str, lower: f64, upper: f64) -> ParameterSpec {
        ParameterSpec {
            name: name.into(),
            lower,
            upper,
            log: None,
            start: None,
        }
    }

    /// A smooth bowl with its minimum inside the bounds (one on a log axis): CMA-ES reaches it
    /// within 1 % of the range in 200 evaluations, and never leaves the bounds.
    #[test]
    fn finds_the_minimum_of_a_bowl_within_bounds_and_budget() {
        let p = [spec("a", 0.0, 10.0), spec("b", 0.1, 100.0)];
        let t = minimize(&p, &[9.0, 50.0], 200, 0.3, 7, 1, |x| {
            Ok((x[0] - 3.0).powi(2) + (x[1].ln() - 2.0f64.ln()).powi(2))
        })
        .unwrap();
        assert!(t.len() <= 200);
        assert!(
            t.iter().all(
                |t| (0.0..=10.0).contains(&t.values[0]) && (0.1..=100.0).contains(&t.values[1])
            )
        );
        let b = best(&t);
        assert!((b.values[0] - 3.0).abs() < 0.1, "{b:?}");
        assert!((b.values[1] - 2.0).abs() < 0.1, "{b:?}");
    }

    #[test]
    fn same_seed_same_trials_and_errors_stop_the_search() {
        let p = [spec("a", -1.0, 1.0)];
        let run = || minimize(&p, &[0.5], 30, 0.2, 3, 1, |x| Ok(x[0].abs())).unwrap();
        assert_eq!(run(), run());
        let e = minimize(&p, &[0.5], 30, 0.2, 3, 1, |x| {
            if x[0] < 0.4 {
                crate::bail!("no run")
            } else {
                Ok(x[0])
            }
        });
        assert!(e.is_err());
        // A budget below one generation evaluates the start point only.
        assert_eq!(
            minimize(&p, &[0.5], 3, 0.2, 3, 1, |x| Ok(x[0]))
                .unwrap()
                .len(),
            1
        );
    }

    /// A generation evaluated at once (as a remote executor gets it) draws the same candidates,
    /// gets the same misfits and ends at the same best point as one evaluated in sequence; only
    /// the order inside a generation is by parameter values.
    #[test]
    fn concurrent_generations_give_the_same_search() {
        let p = [spec("a", 0.0, 10.0), spec("b", 0.1, 100.0)];
        let f = |x: &[f64]| Ok((x[0] - 3.0).powi(2) + (x[1] - 7.0).powi(2));
        let one = minimize(&p, &[9.0, 50.0], 60, 0.3, 11, 1, f).unwrap();
        let many = minimize(&p, &[9.0, 50.0], 60, 0.3, 11, 4, f).unwrap();
        assert_eq!(one.len(), many.len());
        assert_eq!(best(&one), best(&many));
        let lambda = population(p.len());
        let key = |t: &Trial| t.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(one[0], many[0]);
        for (a, b) in one[1..].chunks(lambda).zip(many[1..].chunks(lambda)) {
            let mut a = a.to_vec();
            a.sort_by_key(key);
            assert_eq!(a, b.to_vec());
        }
    }
}

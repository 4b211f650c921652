//! `rockdem calibrate`: fit micro-parameters and effect parameters of one model to measurements.
//!
//! Derivative-free: (1) a sensitivity step using the known, nearly linear micro–macro relations
//! (E ∝ E*, peak ∝ c̄ and σ̄c; Potyondy & Cundall 2004, and the paper's §4 sweeps), i.e.
//! E* ← E*·mean(E_meas/E_model) and c̄, σ̄c ← ·mean(q_meas/q_model) when those parameters are
//! being fitted; (2) Nelder–Mead (Lagarias et al. 1998 coefficients 1, 2, ½, ½) on the chosen
//! parameters in normalised coordinates (log of positive parameters), clamped to their ranges,
//! until the run budget is spent or the simplex collapses below 0.2 % in every coordinate.

use crate::bail;
use crate::error::Result;
use crate::fit::evaluator::Evaluator;
use crate::fit::misfit::misfit;
use crate::lab::measured::Measurements;
use crate::lab::params::{get_parameter, set_parameter};
use crate::lab::simulate::ModelTest;
use crate::lab::study::RunConfig;
use serde::Serialize;
use std::fmt::Write as _;
use std::time::Instant;

/// Calibration settings.
#[derive(Debug, Clone)]
pub struct CalibrateOptions {
    /// Parameters to fit (see [`crate::lab::params::get_parameter`]).
    pub parameters: Vec<String>,
    /// Maximum number of model evaluations (each = one run per confinement).
    pub budget: usize,
}

/// Default parameters: E*, c̄, σ̄c, κ*, μ, φ̄ and the first fit parameter of each enabled effect.
pub fn default_parameters(model: &RunConfig) -> Vec<String> {
    let mut v: Vec<String> = [
        "material.modulus_gpa",
        "material.bond_cohesion_mpa",
        "material.bond_tensile_strength_mpa",
        "material.stiffness_ratio",
        "material.friction",
        "material.bond_friction_angle_deg",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for e in &model.effects {
        if let Some(p) = e.get().parameters().first() {
            v.push(format!("effects.{}.{}", e.kind(), p.name));
        }
    }
    v
}

/// One step of a calibration.
#[derive(Debug, Clone, Serialize)]
pub struct CalibrationStep {
    /// Evaluation number (1-based).
    pub evaluation: usize,
    /// Parameter values.
    pub values: Vec<f64>,
    /// Misfit.
    pub misfit: f64,
}

/// Result of a calibration.
#[derive(Debug, Clone, Serialize)]
pub struct Calibration {
    /// The calibrated model.
    pub model: RunConfig,
    /// Parameter names.
    pub parameters: Vec<String>,
    /// Start and final values.
    pub start: Vec<f64>,
    /// Final values.
    pub values: Vec<f64>,
    /// Misfit of the start model.
    pub start_misfit: f64,
    /// Misfit of the calibrated model.
    pub misfit: f64,
    /// Every evaluation.
    pub history: Vec<CalibrationStep>,
    /// Simulations run.
    pub runs: usize,
    /// Wall-clock time [s].
    pub wall_clock_s: f64,
}

/// Search range of a parameter: the effect's own range, else a factor 10 around the start for
/// moduli and strengths, [0, 2] for friction, [0, 60]° for φ̄, [0.1, 10] for stiffness ratios.
pub(crate) fn range_of(model: &RunConfig, name: &str, start: f64) -> (f64, f64, bool) {
    if let Some(rest) = name.strip_prefix("effects.")
        && let Some((kind, p)) = rest.split_once('.')
        && let Some(e) = crate::lab::params::find_effect(&model.effects, kind)
        && let Some(fp) = e.get().parameters().into_iter().find(|f| f.name == p)
    {
        return (fp.lower, fp.upper, fp.log_scale && fp.lower > 0.0);
    }
    if name.ends_with("friction") {
        (0.0, 2.0, false)
    } else if name.ends_with("angle_deg") {
        (0.0, 60.0, false)
    } else if name.contains("ratio") {
        (0.1, 10.0, true)
    } else {
        let s = start.abs().max(1e-9);
        (s / 10.0, s * 10.0, true)
    }
}

/// Fit `opts.parameters` of `model` to `measured`.
pub fn calibrate(
    model: &RunConfig,
    measured: &Measurements,
    eval: &Evaluator,
    opts: &CalibrateOptions,
) -> Result<Calibration> {
    let t0 = Instant::now();
    let runs0 = eval.runs();
    let s3 = measured.confinements_mpa();
    if s3.is_empty() {
        bail!("the measurements contain no test");
    }
    let names = opts.parameters.clone();
    let start: Vec<f64> = names
        .iter()
        .map(|n| get_parameter(model, n))
        .collect::<Result<_>>()?;
    let ranges: Vec<(f64, f64, bool)> = names
        .iter()
        .zip(&start)
        .map(|(n, &v)| range_of(model, n, v))
        .collect();
    let to_u = |k: usize, v: f64| {
        let (lo, hi, log) = ranges[k];
        if log {
            (v.max(lo).ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        }
    };
    let from_u = |k: usize, u: f64| {
        let (lo, hi, log) = ranges[k];
        let u = u.clamp(0.0, 1.0);
        if log {
            (lo.ln() + u * (hi.ln() - lo.ln())).exp()
        } else {
            lo + u * (hi - lo)
        }
    };
    let build = |vals: &[f64]| -> Result<RunConfig> {
        let mut m = model.clone();
        for (n, &v) in names.iter().zip(vals) {
            set_parameter(&mut m, n, v)?;
        }
        Ok(m)
    };
    let history: std::cell::RefCell<Vec<CalibrationStep>> = Default::default();
    let used = || history.borrow().len();
    let evaluate = |vals: &[f64]| -> Result<(f64, Vec<ModelTest>)> {
        let m = build(vals)?;
        let tests = eval.evaluate(&m, &s3)?;
        let f = misfit(measured, &tests).total;
        let f = if f.is_finite() { f } else { f64::MAX };
        let mut h = history.borrow_mut();
        let evaluation = h.len() + 1;
        h.push(CalibrationStep {
            evaluation,
            values: vals.to_vec(),
            misfit: f,
        });
        Ok((f, tests))
    };
    let (f0, tests0) = evaluate(&start)?;
    let mut best = (start.clone(), f0);
    let budget = opts.budget.max(1);
    // (1) Sensitivity step.
    let stepped = sensitivity_step(&names, &start, &ranges, &tests0, measured);
    if let Some(x) = stepped.filter(|_| used() < budget) {
        let (f, _) = evaluate(&x)?;
        if f < best.1 {
            best = (x.clone(), f);
        }
    }
    // (2) Nelder–Mead in normalised coordinates around the best point so far.
    let d = names.len();
    let u0: Vec<f64> = (0..d).map(|k| to_u(k, best.0[k])).collect();
    let vals = |u: &[f64]| -> Vec<f64> { (0..d).map(|k| from_u(k, u[k])).collect() };
    let mut simplex: Vec<(Vec<f64>, f64)> = vec![(u0.clone(), best.1)];
    let vertex = |k: usize| {
        let mut u = u0.clone();
        u[k] = if u[k] + 0.1 <= 1.0 {
            u[k] + 0.1
        } else {
            u[k] - 0.1
        };
        u
    };
    if !eval.executor().is_local() {
        // The simplex's vertices are independent: one batch, read back from the cache below.
        let n = d.min(budget.saturating_sub(used()));
        let models = (0..n)
            .map(|k| build(&vals(&vertex(k))))
            .collect::<Result<Vec<_>>>()?;
        eval.evaluate_many(&models, &s3)?;
    }
    for k in 0..d {
        if used() >= budget {
            break;
        }
        let u = vertex(k);
        let (f, _) = evaluate(&vals(&u))?;
        simplex.push((u, f));
    }
    while simplex.len() == d + 1 && used() < budget {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread = (0..d)
            .map(|k| {
                simplex
                    .iter()
                    .map(|p| p.0[k])
                    .fold(f64::NEG_INFINITY, f64::max)
                    - simplex.iter().map(|p| p.0[k]).fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        if spread < 2e-3 {
            break;
        }
        let centroid: Vec<f64> = (0..d)
            .map(|k| simplex[..d].iter().map(|p| p.0[k]).sum::<f64>() / d as f64)
            .collect();
        let worst = simplex[d].clone();
        let along = |t: f64| -> Vec<f64> {
            (0..d)
                .map(|k| (centroid[k] + t * (worst.0[k] - centroid[k])).clamp(0.0, 1.0))
                .collect()
        };
        let xr = along(-1.0);
        let (fr, _) = evaluate(&vals(&xr))?;
        if fr < simplex[0].1 {
            if used() < budget {
                let xe = along(-2.0);
                let (fe, _) = evaluate(&vals(&xe))?;
                simplex[d] = if fe < fr { (xe, fe) } else { (xr, fr) };
            } else {
                simplex[d] = (xr, fr);
            }
        } else if fr < simplex[d - 1].1 {
            simplex[d] = (xr, fr);
        } else {
            if used() >= budget {
                break;
            }
            let xc = if fr < worst.1 {
                along(-0.5)
            } else {
                along(0.5)
            };
            let (fc, _) = evaluate(&vals(&xc))?;
            if fc < worst.1.min(fr) {
                simplex[d] = (xc, fc);
            } else {
                let b = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    if used() >= budget {
                        break;
                    }
                    let u: Vec<f64> = (0..d).map(|k| b[k] + 0.5 * (p.0[k] - b[k])).collect();
                    let (f, _) = evaluate(&vals(&u))?;
                    *p = (u, f);
                }
            }
        }
    }
    for (u, f) in &simplex {
        if *f < best.1 {
            best = (vals(u), *f);
        }
    }
    let calibrated = build(&best.0)?;
    Ok(Calibration {
        model: calibrated,
        parameters: names,
        start,
        values: best.0,
        start_misfit: f0,
        misfit: best.1,
        history: history.into_inner(),
        runs: eval.runs() - runs0,
        wall_clock_s: t0.elapsed().as_secs_f64(),
    })
}

/// One step of the nearly linear micro–macro relations (module docs): E* and Ē* scaled by the
/// mean measured ÷ model E, c̄ and σ̄c by the mean measured ÷ model peak, each clamped into its
/// range `(lower, upper, _)`. None when no parameter of `names` has such a relation, or the data
/// give no ratio.
pub(crate) fn sensitivity_step(
    names: &[String],
    values: &[f64],
    ranges: &[(f64, f64, bool)],
    tests: &[ModelTest],
    measured: &Measurements,
) -> Option<Vec<f64>> {
    let ratio = |get: &dyn Fn(&ModelTest) -> f64, getm: &dyn Fn(f64) -> Option<f64>| {
        let r: Vec<f64> = tests
            .iter()
            .filter_map(|t| {
                let m = getm(t.confining_mpa)?;
                let v = get(t);
                (v.is_finite() && v > 0.0 && m > 0.0).then_some(m / v)
            })
            .collect();
        (!r.is_empty()).then(|| r.iter().sum::<f64>() / r.len() as f64)
    };
    let e_ratio = ratio(&|t| t.youngs_modulus_gpa, &|s| {
        measured.summary_at(s)?.youngs_modulus_gpa
    });
    let q_ratio = ratio(&|t| t.peak_deviatoric_stress_mpa, &|s| {
        measured.summary_at(s)?.peak_deviatoric_stress_mpa
    });
    let mut x = values.to_vec();
    let mut stepped = false;
    for (k, n) in names.iter().enumerate() {
        let r = match n.as_str() {
            "material.modulus_gpa" | "material.bond_modulus_gpa" => e_ratio,
            "material.bond_cohesion_mpa" | "material.bond_tensile_strength_mpa" => q_ratio,
            _ => None,
        };
        if let Some(r) = r {
            let (lo, hi, _) = ranges[k];
            x[k] = (x[k] * r).clamp(lo, hi);
            stepped = true;
        }
    }
    stepped.then_some(x)
}

/// Plain-text report of a calibration.
pub fn format_calibration(c: &Calibration) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<44} {:>12} {:>12}",
        "parameter", "start", "calibrated"
    );
    for ((n, a), b) in c.parameters.iter().zip(&c.start).zip(&c.values) {
        let _ = writeln!(s, "{n:<44} {a:>12.5} {b:>12.5}");
    }
    let _ = writeln!(
        s,
        "misfit {:.4} -> {:.4} in {} evaluation(s), {} simulation(s), {:.0} s",
        c.start_misfit,
        c.misfit,
        c.history.len(),
        c.runs,
        c.wall_clock_s
    );
    s
}

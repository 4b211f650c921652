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
use std::cell::RefCell;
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

/// The fit problem: the parameters, their search ranges and normalised coordinates, and every
/// evaluation so far.
///
/// Normalised coordinate of a value v in [lo, hi]: u = (ln v − ln lo)/(ln hi − ln lo) for log-scaled
/// parameters, u = (v − lo)/(hi − lo) otherwise; back from u clamped into [0, 1].
struct Problem<'a> {
    model: &'a RunConfig,
    measured: &'a Measurements,
    eval: &'a Evaluator,
    /// Confining stresses of the measurements [MPa].
    s3: Vec<f64>,
    names: Vec<String>,
    ranges: Vec<(f64, f64, bool)>,
    history: RefCell<Vec<CalibrationStep>>,
    /// Evaluations allowed (at least 1).
    budget: usize,
}

impl Problem<'_> {
    /// Normalised coordinate of value `v` of parameter `k`.
    fn normalised(&self, k: usize, v: f64) -> f64 {
        let (lo, hi, log) = self.ranges[k];
        if log {
            (v.max(lo).ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        }
    }

    /// Value of parameter `k` at normalised coordinate `u` (clamped into [0, 1]).
    fn value_at(&self, k: usize, u: f64) -> f64 {
        let (lo, hi, log) = self.ranges[k];
        let u = u.clamp(0.0, 1.0);
        if log {
            (lo.ln() + u * (hi.ln() - lo.ln())).exp()
        } else {
            lo + u * (hi - lo)
        }
    }

    /// Parameter values at the normalised point `u`.
    fn values(&self, u: &[f64]) -> Vec<f64> {
        (0..self.names.len())
            .map(|k| self.value_at(k, u[k]))
            .collect()
    }

    /// The model with the parameters set to `vals`.
    fn build(&self, vals: &[f64]) -> Result<RunConfig> {
        let mut m = self.model.clone();
        for (n, &v) in self.names.iter().zip(vals) {
            set_parameter(&mut m, n, v)?;
        }
        Ok(m)
    }

    /// Evaluations so far.
    fn used(&self) -> usize {
        self.history.borrow().len()
    }

    /// Run the model at `vals`, record the evaluation; misfit (non-finite → `f64::MAX`) and tests.
    fn evaluate(&self, vals: &[f64]) -> Result<(f64, Vec<ModelTest>)> {
        let m = self.build(vals)?;
        let tests = self.eval.evaluate(&m, &self.s3)?;
        let f = misfit(self.measured, &tests).total;
        let f = if f.is_finite() { f } else { f64::MAX };
        let mut h = self.history.borrow_mut();
        let evaluation = h.len() + 1;
        h.push(CalibrationStep {
            evaluation,
            values: vals.to_vec(),
            misfit: f,
        });
        Ok((f, tests))
    }
}

/// A simplex vertex: normalised point and misfit.
type Vertex = (Vec<f64>, f64);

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
    let p = Problem {
        model,
        measured,
        eval,
        s3,
        names,
        ranges,
        history: Default::default(),
        budget: opts.budget.max(1),
    };
    let (f0, tests0) = p.evaluate(&start)?;
    let mut best = (start.clone(), f0);
    // (1) Sensitivity step.
    let stepped = sensitivity_step(&p.names, &start, &p.ranges, &tests0, measured);
    if let Some(x) = stepped.filter(|_| p.used() < p.budget) {
        let (f, _) = p.evaluate(&x)?;
        if f < best.1 {
            best = (x.clone(), f);
        }
    }
    // (2) Nelder–Mead in normalised coordinates around the best point so far.
    let simplex = nelder_mead(&p, &best)?;
    for (u, f) in &simplex {
        if *f < best.1 {
            best = (p.values(u), *f);
        }
    }
    let calibrated = p.build(&best.0)?;
    Ok(Calibration {
        model: calibrated,
        parameters: p.names,
        start,
        values: best.0,
        start_misfit: f0,
        misfit: best.1,
        history: p.history.into_inner(),
        runs: eval.runs() - runs0,
        wall_clock_s: t0.elapsed().as_secs_f64(),
    })
}

/// The starting simplex around `best`: its point, and one vertex per parameter moved by 0.1 in
/// normalised coordinates (inwards at the upper end), as far as the budget allows. With a remote
/// executor the vertices are run as one batch first.
fn initial_simplex(p: &Problem, best: &(Vec<f64>, f64)) -> Result<Vec<Vertex>> {
    let d = p.names.len();
    let u0: Vec<f64> = (0..d).map(|k| p.normalised(k, best.0[k])).collect();
    let mut simplex: Vec<Vertex> = vec![(u0.clone(), best.1)];
    let vertex = |k: usize| {
        let mut u = u0.clone();
        u[k] = if u[k] + 0.1 <= 1.0 {
            u[k] + 0.1
        } else {
            u[k] - 0.1
        };
        u
    };
    if !p.eval.executor().is_local() {
        // The simplex's vertices are independent: one batch, read back from the cache below.
        let n = d.min(p.budget.saturating_sub(p.used()));
        let models = (0..n)
            .map(|k| p.build(&p.values(&vertex(k))))
            .collect::<Result<Vec<_>>>()?;
        p.eval.evaluate_many(&models, &p.s3)?;
    }
    for k in 0..d {
        if p.used() >= p.budget {
            break;
        }
        let u = vertex(k);
        let (f, _) = p.evaluate(&p.values(&u))?;
        simplex.push((u, f));
    }
    Ok(simplex)
}

/// Nelder–Mead from the simplex around `best` until the budget is spent or the simplex spans
/// less than 2·10⁻³ in every normalised coordinate. Returns the last simplex.
fn nelder_mead(p: &Problem, best: &(Vec<f64>, f64)) -> Result<Vec<Vertex>> {
    let d = p.names.len();
    let mut simplex = initial_simplex(p, best)?;
    while simplex.len() == d + 1 && p.used() < p.budget {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if spread(&simplex, d) < 2e-3 {
            break;
        }
        if !nelder_mead_step(p, &mut simplex)? {
            break;
        }
    }
    Ok(simplex)
}

/// Largest extent of the simplex over the `d` normalised coordinates.
fn spread(simplex: &[Vertex], d: usize) -> f64 {
    (0..d)
        .map(|k| {
            simplex
                .iter()
                .map(|p| p.0[k])
                .fold(f64::NEG_INFINITY, f64::max)
                - simplex.iter().map(|p| p.0[k]).fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max)
}

/// One Nelder–Mead step on the sorted simplex (best first): reflection x_r = c − (x_w − c) about
/// the centroid c of all but the worst vertex x_w, then expansion c − 2(x_w − c), outer or inner
/// contraction c ∓ ½(x_w − c), or shrinking towards the best vertex by ½; points clamped into
/// [0, 1]. False when the budget ran out before a contraction.
fn nelder_mead_step(p: &Problem, simplex: &mut [Vertex]) -> Result<bool> {
    let d = p.names.len();
    let used = || p.used();
    let budget = p.budget;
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
    let (fr, _) = p.evaluate(&p.values(&xr))?;
    if fr < simplex[0].1 {
        if used() < budget {
            let xe = along(-2.0);
            let (fe, _) = p.evaluate(&p.values(&xe))?;
            simplex[d] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else {
            simplex[d] = (xr, fr);
        }
    } else if fr < simplex[d - 1].1 {
        simplex[d] = (xr, fr);
    } else {
        if used() >= budget {
            return Ok(false);
        }
        let xc = if fr < worst.1 {
            along(-0.5)
        } else {
            along(0.5)
        };
        let (fc, _) = p.evaluate(&p.values(&xc))?;
        if fc < worst.1.min(fr) {
            simplex[d] = (xc, fc);
        } else {
            let b = simplex[0].0.clone();
            for v in simplex.iter_mut().skip(1) {
                if used() >= budget {
                    break;
                }
                let u: Vec<f64> = (0..d).map(|k| b[k] + 0.5 * (v.0[k] - b[k])).collect();
                let (f, _) = p.evaluate(&p.values(&u))?;
                *v = (u, f);
            }
        }
    }
    Ok(true)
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

//! `rockdem diagnose` (which missing physical effect explains the misfit?) and `rockdem calibrate`
//! (fit micro-parameters and effect parameters to measurements).
//!
//! **Diagnose.** For every effect of [`Effect::catalogue`] not yet in the model: switch it on and
//! fit its first fit parameter ([`crate::effects::FitParameter`], within its documented range) by
//! a grid of `grid_points` values (cell centres, on a log scale where the parameter spans decades),
//! then `refine_rounds` rounds of bracket halving (the two half-way points around the best value so
//! far) — all candidate runs of a stage in parallel. Effects are ranked by the fraction of the base misfit
//! they remove. A bonded specimen is chaotic in its parameters (a 0.1 % change of E* reorders the
//! bond breaks and moves the misfit by several %), so the base model is also run with E* ∓ 0.1 %
//! and the smallest of the three misfits is the *reference*: an effect "helps" only when it
//! removes at least `min_improvement` (default 30 %) of the reference; when none does, the
//! diagnosis says so instead of inventing one (a fitted parameter can always land on a lucky
//! realisation, hence the reference and the threshold). For each candidate the
//! report lists which error features it reduces (modulus, peak, strain at peak, ν, curve, E–σ3
//! trend) by how much. Runs used = ((grid + 2·rounds) × effects + 3) × confinements, fewer with
//! cache hits.
//!
//! **Calibrate.** Derivative-free: (1) a sensitivity step using the known, nearly linear
//! micro–macro relations (E ∝ E*, peak ∝ c̄ and σ̄c; Potyondy & Cundall 2004, and the paper's §4
//! sweeps), i.e. E* ← E*·mean(E_meas/E_model) and c̄, σ̄c ← ·mean(q_meas/q_model) when those
//! parameters are being fitted; (2) Nelder–Mead (Lagarias et al. 1998 coefficients 1, 2, ½, ½) on
//! the chosen parameters in normalised coordinates (log of positive parameters), clamped to their
//! ranges, until the run budget is spent or the simplex collapses below 0.2 % in every coordinate.

use crate::effects::Effect;
use crate::measured::Measurements;
use crate::model::{Evaluator, Misfit, ModelTest, get_parameter, misfit, set_parameter};
use crate::run::RunConfig;
use anyhow::{Result, bail};
use serde::Serialize;
use std::fmt::Write as _;
use std::time::Instant;

/// Diagnosis settings.
#[derive(Debug, Clone)]
pub struct DiagnoseOptions {
    /// Grid points of the first search stage per effect.
    pub grid_points: usize,
    /// Bracket-halving rounds after the grid (two runs per confinement each).
    pub refine_rounds: usize,
    /// Minimum fraction of the misfit an effect must remove to count as an explanation.
    pub min_improvement: f64,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        Self {
            grid_points: 4,
            refine_rounds: 3,
            min_improvement: 0.3,
        }
    }
}

/// One error feature before and after an effect.
#[derive(Debug, Clone, Serialize)]
pub struct FeatureChange {
    /// Feature name.
    pub feature: &'static str,
    /// RMS error with the base model.
    pub before: f64,
    /// RMS error with the effect.
    pub after: f64,
}

impl FeatureChange {
    /// Fraction of the error removed (negative: made worse).
    pub fn removed(&self) -> f64 {
        if self.before > 0.0 {
            1.0 - self.after / self.before
        } else {
            0.0
        }
    }
}

/// A candidate effect after fitting.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// Effect kind.
    pub kind: String,
    /// The effect with its fitted parameter.
    pub effect: Effect,
    /// Fitted parameter name and value.
    pub parameter: (String, f64),
    /// Misfit with the effect.
    pub misfit: f64,
    /// Fraction of the reference misfit removed ([`Diagnosis::reference_misfit`]).
    pub reduction: f64,
    /// What the effect can explain (from the effect).
    pub explains: String,
    /// Error features before/after.
    pub features: Vec<FeatureChange>,
}

/// Result of a diagnosis.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    /// Misfit of the model as given.
    pub base_misfit: f64,
    /// Misfits of the model with E* perturbed by −0.1 % and +0.1 % (its run-to-run scatter).
    pub base_scatter: Vec<f64>,
    /// The smallest of the base misfit and its scatter: what an effect must improve on.
    pub reference_misfit: f64,
    /// Candidates, best first.
    pub candidates: Vec<Candidate>,
    /// True when the best candidate removes at least the minimum fraction.
    pub found: bool,
    /// Summary sentence.
    pub verdict: String,
    /// Simulations run.
    pub runs: usize,
    /// Results from the cache.
    pub cache_hits: usize,
    /// Wall-clock time [s].
    pub wall_clock_s: f64,
}

fn e_slope(measured: &Measurements, model: &[ModelTest]) -> Option<f64> {
    let rows: Vec<(f64, f64, f64)> = model
        .iter()
        .filter_map(|t| {
            let (m, s) = crate::model::summaries_at(measured, t)?;
            let (m, s) = (m.youngs_modulus_gpa?, s.youngs_modulus_gpa?);
            s.is_finite().then_some((t.confining_mpa, m, s))
        })
        .collect();
    if rows.len() < 2 {
        return None;
    }
    let x: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let ym: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let ys: Vec<f64> = rows.iter().map(|r| r.2).collect();
    let (a, _) = crate::measure::linear_fit(&x, &ym)?;
    let (b, _) = crate::measure::linear_fit(&x, &ys)?;
    // Slope difference × σ3 span ÷ mean measured E: the change of E over the tested range that the
    // model gets wrong, relative to E.
    let span = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - x.iter().cloned().fold(f64::INFINITY, f64::min);
    let mean = ym.iter().sum::<f64>() / ym.len() as f64;
    Some((b - a).abs() * span / mean.abs().max(1e-12))
}

/// Error features of a model: RMS over tests of each kind of term, plus the E–σ3 trend error
/// (difference of the E-vs-σ3 slopes × the σ3 span ÷ the mean measured E).
pub fn features(
    measured: &Measurements,
    model: &[ModelTest],
    m: &Misfit,
) -> Vec<(&'static str, f64)> {
    let mut v = Vec::new();
    let mut add = |name, x: Option<f64>| {
        if let Some(x) = x {
            v.push((name, x));
        }
    };
    add("Young's modulus", m.rms(|t| t.modulus_rel));
    add("peak strength", m.rms(|t| t.peak_rel));
    add("strain at peak", m.rms(|t| t.strain_at_peak_rel));
    add(
        "Poisson's ratio",
        m.rms(|t| t.poisson_abs.map(|d| d / crate::model::POISSON_SCALE)),
    );
    add("curve shape (RMSE)", m.rms(|t| t.curve_rmse_rel));
    add("E rising with sigma3", e_slope(measured, model));
    v
}

fn grid(lo: f64, hi: f64, n: usize, log: bool) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t = (k as f64 + 0.5) / n as f64;
            if log {
                (lo.ln() + t * (hi.ln() - lo.ln())).exp()
            } else {
                lo + t * (hi - lo)
            }
        })
        .collect()
}

fn midpoint(a: f64, b: f64, log: bool) -> f64 {
    if log { (a * b).sqrt() } else { 0.5 * (a + b) }
}

/// Run the diagnosis of `model` against `measured`.
pub fn diagnose(
    model: &RunConfig,
    measured: &Measurements,
    eval: &Evaluator,
    opts: &DiagnoseOptions,
) -> Result<Diagnosis> {
    let t0 = Instant::now();
    let (runs0, hits0) = (eval.runs(), eval.cache_hits());
    let s3 = measured.confinements_mpa();
    if s3.is_empty() {
        bail!("the measurements contain no test");
    }
    let base_tests = eval.evaluate(model, &s3)?;
    let base = misfit(measured, &base_tests);
    // The base model's own run-to-run scatter: E* perturbed by ±0.1 % (no physical change).
    let twins = crate::model::modulus_twins(model, &[0.999, 1.001])?;
    let twin_misfits: Vec<f64> = eval
        .evaluate_many(&twins, &s3)?
        .iter()
        .map(|t| misfit(measured, t).total)
        .collect();
    let reference = twin_misfits.iter().cloned().fold(base.total, f64::min);
    let base_features = features(measured, &base_tests, &base);
    let mut candidates = Vec::new();
    for proto in Effect::catalogue() {
        let kind = proto.kind();
        if model.effects.iter().any(|e| e.kind() == kind) {
            continue;
        }
        let Some(fp) = proto.get().parameters().into_iter().next() else {
            continue;
        };
        let name = format!("effects.{kind}.{}", fp.name);
        let with = |v: f64| -> Result<RunConfig> {
            let mut m = model.clone();
            m.effects.push(proto.clone());
            set_parameter(&mut m, &name, v)?;
            Ok(m)
        };
        let mut tried: Vec<(f64, f64, Vec<ModelTest>)> = Vec::new();
        let g = grid(fp.lower, fp.upper, opts.grid_points.max(2), fp.log_scale);
        let models: Vec<RunConfig> = g.iter().map(|&v| with(v)).collect::<Result<_>>()?;
        for (v, tests) in g.iter().zip(eval.evaluate_many(&models, &s3)?) {
            tried.push((*v, misfit(measured, &tests).total, tests));
        }
        // Bracket refinement: the two half-way points around the best value so far, `refine_rounds`
        // times (each round halves the bracket).
        let best_of = |tried: &[(f64, f64, Vec<ModelTest>)]| {
            tried
                .iter()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|t| t.0)
                .expect("grid not empty")
        };
        let mut centre = best_of(&tried);
        let k = g.iter().position(|&x| x == centre).expect("grid value");
        let mut lo = if k > 0 { g[k - 1] } else { fp.lower };
        let mut hi = if k + 1 < g.len() { g[k + 1] } else { fp.upper };
        for _ in 0..opts.refine_rounds {
            let pts = [
                midpoint(lo, centre, fp.log_scale),
                midpoint(centre, hi, fp.log_scale),
            ];
            let models: Vec<RunConfig> = pts.iter().map(|&v| with(v)).collect::<Result<_>>()?;
            for (v, tests) in pts.iter().zip(eval.evaluate_many(&models, &s3)?) {
                tried.push((*v, misfit(measured, &tests).total, tests));
            }
            let b = best_of(&tried);
            if b == pts[0] {
                hi = centre;
                centre = b;
            } else if b == pts[1] {
                lo = centre;
                centre = b;
            } else {
                lo = pts[0];
                hi = pts[1];
            }
        }
        let (v, mis, tests) = tried
            .into_iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("tried");
        let fitted = with(v)?;
        let effect = fitted.effects.last().cloned().expect("effect just pushed");
        let m = misfit(measured, &tests);
        let after = features(measured, &tests, &m);
        let feats = base_features
            .iter()
            .filter_map(|(f, b)| {
                after
                    .iter()
                    .find(|(g, _)| g == f)
                    .map(|(_, a)| FeatureChange {
                        feature: f,
                        before: *b,
                        after: *a,
                    })
            })
            .collect();
        candidates.push(Candidate {
            kind: kind.clone(),
            explains: effect.get().explains().to_string(),
            effect,
            parameter: (fp.name.to_string(), v),
            misfit: mis,
            reduction: if reference > 0.0 {
                1.0 - mis / reference
            } else {
                0.0
            },
            features: feats,
        });
    }
    candidates.sort_by(|a, b| a.misfit.total_cmp(&b.misfit));
    let found = candidates
        .first()
        .is_some_and(|c| c.reduction >= opts.min_improvement);
    let verdict = match candidates.first() {
        Some(c) if found => {
            let top = c
                .features
                .iter()
                .filter(|f| f.before > 0.02)
                .max_by(|a, b| a.removed().total_cmp(&b.removed()));
            let detail = top
                .map(|f| {
                    format!(
                        ", {:.0} % of the {} error removed",
                        100.0 * f.removed(),
                        f.feature
                    )
                })
                .unwrap_or_default();
            format!(
                "{}: explained by {} ({} = {:.4}){}; misfit {:.4} -> {:.4} ({:.0} % removed)",
                c.explains,
                c.kind,
                c.parameter.0,
                c.parameter.1,
                detail,
                reference,
                c.misfit,
                100.0 * c.reduction
            )
        }
        Some(c) => format!(
            "no candidate effect helps: the best, {}, removes only {:.0} % of the misfit {:.4} (threshold {:.0} %); the remaining error is not one of the catalogued effects (or is noise)",
            c.kind,
            100.0 * c.reduction,
            reference,
            100.0 * opts.min_improvement
        ),
        None => "every catalogued effect is already in the model".into(),
    };
    Ok(Diagnosis {
        base_misfit: base.total,
        base_scatter: twin_misfits,
        reference_misfit: reference,
        candidates,
        found,
        verdict,
        runs: eval.runs() - runs0,
        cache_hits: eval.cache_hits() - hits0,
        wall_clock_s: t0.elapsed().as_secs_f64(),
    })
}

/// Plain-text report of a diagnosis.
pub fn format_diagnosis(d: &Diagnosis) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "base misfit {:.4}; with E* -0.1 %/+0.1 % (run-to-run scatter) {:.4?}; reference {:.4}",
        d.base_misfit, d.base_scatter, d.reference_misfit
    );
    let _ = writeln!(
        s,
        "{:<20} {:>22} {:>9} {:>9}  features (error before -> after)",
        "effect", "fitted parameter", "misfit", "removed"
    );
    for c in &d.candidates {
        let f: Vec<String> = c
            .features
            .iter()
            .map(|f| format!("{} {:.3}->{:.3}", f.feature, f.before, f.after))
            .collect();
        let _ = writeln!(
            s,
            "{:<20} {:>22} {:>9.4} {:>8.0} %  {}",
            c.kind,
            format!("{}={:.4}", c.parameter.0, c.parameter.1),
            c.misfit,
            100.0 * c.reduction,
            f.join("; ")
        );
    }
    let _ = writeln!(s, "\n{}", d.verdict);
    let _ = writeln!(
        s,
        "{} simulation(s) run, {} from cache, {:.0} s",
        d.runs, d.cache_hits, d.wall_clock_s
    );
    s
}

/// Calibration settings.
#[derive(Debug, Clone)]
pub struct CalibrateOptions {
    /// Parameters to fit (see [`crate::model::get_parameter`]).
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
fn range_of(model: &RunConfig, name: &str, start: f64) -> (f64, f64, bool) {
    if let Some(rest) = name.strip_prefix("effects.")
        && let Some((kind, p)) = rest.split_once('.')
        && let Some(e) = crate::model::find_effect(&model.effects, kind)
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
    let mut x = start.clone();
    let ratio = |get: &dyn Fn(&ModelTest) -> f64, getm: &dyn Fn(f64) -> Option<f64>| {
        let r: Vec<f64> = tests0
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
    if stepped && used() < budget {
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
    for k in 0..d {
        if used() >= budget {
            break;
        }
        let mut u = u0.clone();
        u[k] = if u[k] + 0.1 <= 1.0 {
            u[k] + 0.1
        } else {
            u[k] - 0.1
        };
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

//! `rockdem diagnose`: which missing physical effect explains the misfit that re-calibration
//! cannot?
//!
//! 1. **Re-calibration alone.** The base parameters an effect competes with (`refit`; default
//!    E* and Ē* together, κ*, c̄ and σ̄c) are fitted by CMA-ES ([`crate::fit::cma`]) within
//!    `evaluations` evaluations on the first packing, then polished by [`POLISH_ROUNDS`] steps of
//!    the nearly linear E ∝ E*, q ∝ c̄, σ̄c relations. With `sequence_evaluations` > 0 the fit
//!    starts where a calibration sequence ([`crate::fit::sequence`]) on the first packing took
//!    the model (kept when it lowers the misfit there): the sequence makes the coordinated moves
//!    of several parameters (friction up and strengths down) that a few CMA-ES generations
//!    cannot.
//! 2. **Each candidate** (every effect of [`Effect::catalogue`] not yet in the model and
//!    compatible with it, [`crate::lab::effects::validate_all`]; at the settings of
//!    [`settings`] where the user gives them, else at the catalogue's) is switched
//!    on and its first fit parameter is fitted *together with the same base parameters*, from the
//!    same start, with the same budget, polish and seed. A fitted effect parameter can always land
//!    on a lucky realisation, and base parameters can absorb much of what an effect does: only
//!    error that the re-calibrated base keeps counts. Successive halving keeps this affordable:
//!    every candidate is screened, and the `finalists` best go on with the whole CMA-ES budget.
//!    - Without a sequence, the screening is one CMA-ES generation (the same draws as the first
//!      generation of the full fit, read back from the cache).
//!    - With one, the screening is the candidate's own sequence: the base directions plus the
//!      effect parameter as one more direction. All sequences of a diagnosis, the base's
//!      included, evaluate the same properties (mean E, ν and peak, the σ1–σ3 slope and the
//!      growth of E with σ3; the last takes part only where the candidate's effect moves it) with
//!      the same number of evaluations, and the full fit starts from the sequence's model.
//! 3. **Replicates.** The re-calibrated base and every finalist run on every packing (genesis
//!    seeds); misfits are reported as mean ± sd.
//! 4. **Judgement** of a candidate against the re-calibrated base, with m̄ the mean misfit:
//!    - the base is the better (lower mean misfit) of the re-fitted and the given model: a re-fit
//!      on one packing can fit that packing's quirks;
//!    - *gain* g = mean over packings of (m_base,k − m_effect,k) (paired: the same packings), with
//!      standard error se = max(sd(m_base,k − m_effect,k), √(sd_base² + sd_effect²))/√P (the
//!      paired and the unpaired one; three paired differences can agree by chance); beyond the
//!      noise when g/se exceeds the
//!      one-sided Student-t quantile with P − 1 degrees of freedom at α = 0.05/m, m the number of
//!      candidates judged (Bonferroni: with seven candidates one of them clears a loose threshold
//!      by chance; P ≥ 2, one packing cannot measure the noise);
//!    - *pays for its parameter*: with measurements at three or more confinements, the held-out
//!      check ([`held_out`]: base and candidate fitted on the lowest and highest σ3 alone, judged
//!      on how well they predict the tests between); with fewer, ΔAICc = AICc(effect) −
//!      AICc(base) < 0, with AICc = n·ln(m̄²) + 2k + 2k(k+1)/(n−k−1), n the number of misfit
//!      terms (data points) and k the number of fitted parameters (Hurvich & Tsai 1989; the
//!      misfit is a root-mean-square of relative errors, so n·ln(m̄²) is −2 ln L up to a constant
//!      for equal Gaussian errors). ΔAICc is reported in both cases.
//!    - *verdict*: an effect *explains* the data when both hold; when a candidate gains more than
//!      one standard error but fails either test, the question is *undecidable* at this noise
//!      level; otherwise the data are *explained by re-calibration alone*. An effect that
//!      explains is named alone only when it also beats, by the same t, every other candidate
//!      that gains more than one standard error; otherwise the effects are *not told apart*
//!      ([`outcome`]).
//! 5. **Words.** A verdict states what the winning effect measurably changed: the error features
//!    ([`features`]) it lowered and raised, relative to the re-calibrated base, never a catalogue
//!    description.
//!
//! Runs, per confinement: (1 + finalists) × (`evaluations` + polish) + candidates × (1 + λ) on the
//! first packing, plus (1 + finalists) × (P − 1) replicate runs, fewer with cache hits; with a
//! sequence, (1 + candidates) × `sequence_evaluations` on the first packing instead of the
//! screening generations. A held-out check adds, on the two fitted confinements, one fit of the
//! base and one per candidate checked, and their replicates on the held-out ones.

use crate::bail;
use crate::error::Result;
use crate::fit::cma;
use crate::fit::evaluator::Evaluator;
use crate::fit::misfit::{Misfit, misfit};
use crate::fit::plan::schema::ParameterSpec;
use crate::fit::sequence::{EffectAxis, Scope, sequence_in};
use crate::lab::effects::Effect;
use crate::lab::measured::Measurements;
use crate::lab::params::{get_parameter, set_parameter};
use crate::lab::simulate::ModelTest;
use crate::lab::stats::{mean_sd, student_t_quantile};
use crate::lab::study::RunConfig;
use serde::Serialize;
use std::fmt::Write as _;
use std::time::Instant;

/// Diagnosis settings.
#[derive(Debug, Clone)]
pub struct DiagnoseOptions {
    /// Base parameters re-fitted with every candidate (and alone).
    pub refit: Vec<String>,
    /// CMA-ES evaluations per fit (the start point included).
    pub evaluations: usize,
    /// Candidates fitted with the whole budget and replicated after the screening generation.
    pub finalists: usize,
    /// Candidate effect kinds (empty: the whole catalogue).
    pub candidates: Vec<String>,
    /// Candidates' settings that replace the catalogue's defaults of their kinds
    /// ([`settings`]): what is known of an effect, such as the printed layer thickness.
    pub settings: Vec<Effect>,
    /// CMA-ES seed.
    pub seed: u64,
    /// Evaluations of the calibration sequence that starts every fit (0: CMA-ES alone, with a
    /// one-generation screening).
    pub sequence_evaluations: usize,
}

/// The base parameters re-fitted by default: E* and Ē* together, κ*, c̄ and σ̄c.
pub const DEFAULT_REFIT: [&str; 4] = [
    "material.modulus_gpa",
    "material.stiffness_ratio",
    "material.bond_cohesion_mpa",
    "material.bond_tensile_strength_mpa",
];

impl Default for DiagnoseOptions {
    fn default() -> Self {
        Self {
            refit: DEFAULT_REFIT.iter().map(|s| s.to_string()).collect(),
            evaluations: 25,
            finalists: 2,
            candidates: Vec::new(),
            settings: Vec::new(),
            seed: 1,
            sequence_evaluations: 0,
        }
    }
}

/// One error feature before and after a change.
#[derive(Debug, Clone, Serialize)]
pub struct FeatureChange {
    /// Feature name.
    pub feature: &'static str,
    /// RMS error before (mean over packings).
    pub before: f64,
    /// RMS error after (mean over packings).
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

/// A model run on every packing.
#[derive(Debug, Clone, Serialize)]
pub struct Replicated {
    /// Misfit per packing.
    pub per_packing: Vec<f64>,
    /// Mean misfit.
    pub mean: f64,
    /// Sample standard deviation (0 with one packing).
    pub sd: f64,
    /// Misfit terms (data points) per packing.
    pub terms: usize,
    /// Error features, means over the packings.
    pub features: Vec<(&'static str, f64)>,
}

/// A fitted model (the re-calibrated base or a candidate).
#[derive(Debug, Clone, Serialize)]
pub struct Fitted {
    /// The model with its fitted values.
    pub model: RunConfig,
    /// Fitted parameters and their values.
    pub parameters: Vec<(String, f64)>,
    /// Misfit on the search packing.
    pub search_misfit: f64,
    /// Evaluations used.
    pub evaluations: usize,
    /// On every packing (for a screening fit: on the search packing only).
    pub replicated: Replicated,
}

/// What a candidate did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Removes error beyond the noise and pays for its parameter.
    Explains,
    /// Gains more than one standard error, but not beyond the noise or not enough to pay.
    Undecidable,
    /// No gain beyond one standard error.
    NoGain,
}

/// A candidate effect after fitting.
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// The held-out check, where it ran (a gain beyond the noise and three or more
    /// confinements); it then decides whether the effect pays for its parameter.
    pub held_out: Option<HeldOut>,
    /// Effect kind.
    pub kind: String,
    /// The effect with its fitted parameter.
    pub effect: Effect,
    /// The fit (effect parameter last).
    pub fitted: Fitted,
    /// Paired misfit gain over the re-calibrated base (mean over packings).
    pub gain: f64,
    /// Standard error of the gain (NaN with one packing).
    pub gain_se: f64,
    /// AICc(effect) − AICc(re-calibrated base).
    pub delta_aicc: f64,
    /// Judgement.
    pub status: Status,
    /// Gain ÷ standard error needed to count as beyond the noise.
    pub t_critical: f64,
    /// Error features: re-calibrated base → with the effect.
    pub features: Vec<FeatureChange>,
}

/// A candidate after the screening generation (search packing only).
#[derive(Debug, Clone, Serialize)]
pub struct Screened {
    /// Effect kind.
    pub kind: String,
    /// Best misfit of the generation.
    pub misfit: f64,
    /// Its parameter values.
    pub parameters: Vec<(String, f64)>,
}

/// The conclusion.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "outcome", content = "effect")]
pub enum Outcome {
    /// This effect explains what re-calibration cannot.
    Effect(String),
    /// The data are explained by re-calibration alone.
    Recalibration,
    /// An effect may help, but not beyond the noise or the cost of its parameter.
    Undecidable(String),
    /// The first effect explains what re-calibration cannot, but the data do not tell it apart
    /// from the others listed (lowest mean misfit first): each of them also gains more than one
    /// standard error over the base, and the first does not beat it beyond the noise.
    NotToldApart(Vec<String>),
    /// No candidate left: each one asked for is in the model, or an alternative to one in it.
    NoCandidate,
}

/// Result of a diagnosis.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    /// Packings (genesis seeds) of the replicates.
    pub packings: usize,
    /// Evaluations of the calibration sequence that started every fit (0: none).
    pub sequence_evaluations: usize,
    /// The model as given.
    pub given: Replicated,
    /// The base model re-fitted alone.
    pub recalibrated: Fitted,
    /// Every candidate after its screening generation, lowest misfit first.
    pub screened: Vec<Screened>,
    /// The finalists of the screening, fitted with the whole budget: lowest mean misfit first.
    pub candidates: Vec<Candidate>,
    /// The conclusion.
    pub outcome: Outcome,
    /// Summary sentence.
    pub verdict: String,
    /// Simulations run.
    pub runs: usize,
    /// Results from the cache.
    pub cache_hits: usize,
    /// Wall-clock time [s].
    pub wall_clock_s: f64,
}

impl Diagnosis {
    /// True when an effect explains the data (named alone or among others not told apart).
    pub fn found(&self) -> bool {
        matches!(self.outcome, Outcome::Effect(_) | Outcome::NotToldApart(_))
    }
}

fn e_slope(measured: &Measurements, model: &[ModelTest]) -> Option<f64> {
    let rows: Vec<(f64, f64, f64)> = model
        .iter()
        .filter_map(|t| {
            let (m, s) = crate::fit::misfit::summaries_at(measured, t)?;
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
    let (a, _) = crate::lab::curve::linear_fit(&x, &ym)?;
    let (b, _) = crate::lab::curve::linear_fit(&x, &ys)?;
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
        m.rms(|t| t.poisson_abs.map(|d| d / crate::fit::misfit::POISSON_SCALE)),
    );
    add("curve shape (RMSE)", m.rms(|t| t.curve_rmse_rel));
    add("E rising with sigma3", e_slope(measured, model));
    add(
        "tensile fraction of the cracks",
        m.rms(|t| {
            t.tensile_fraction_abs
                .map(|d| d / crate::fit::misfit::TENSILE_FRACTION_SCALE)
        }),
    );
    add("unloading modulus", m.rms(|t| t.unloading_modulus_rel));
    v
}

/// The tests of `model` on every packing, in their order: one packing after another here, all
/// at once (one batch) on a remote executor.
fn evaluate_on_all(
    model: &RunConfig,
    s3: &[f64],
    packings: &[Evaluator],
) -> Result<Vec<Vec<ModelTest>>> {
    if packings.first().is_none_or(|p| p.executor().is_local()) {
        return packings.iter().map(|e| e.evaluate(model, s3)).collect();
    }
    std::thread::scope(|s| {
        let handles: Vec<_> = packings
            .iter()
            .map(|e| s.spawn(move || e.evaluate(model, s3)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a packing's evaluation panicked"))
            .collect()
    })
}

/// Run `model` on every packing.
pub fn replicate(
    model: &RunConfig,
    measured: &Measurements,
    packings: &[Evaluator],
) -> Result<Replicated> {
    let s3 = measured.confinements_mpa();
    let mut per_packing = Vec::new();
    let mut feats: Vec<Vec<(&'static str, f64)>> = Vec::new();
    let mut terms = 0;
    for tests in evaluate_on_all(model, &s3, packings)? {
        let m = misfit(measured, &tests);
        per_packing.push(m.total);
        terms = m.terms;
        feats.push(features(measured, &tests, &m));
    }
    let (mean, sd) = mean_sd(&per_packing);
    let features = feats[0]
        .iter()
        .map(|(name, _)| {
            let v: Vec<f64> = feats
                .iter()
                .filter_map(|f| f.iter().find(|(n, _)| n == name).map(|x| x.1))
                .collect();
            (*name, mean_sd(&v).0)
        })
        .collect();
    Ok(Replicated {
        per_packing,
        mean,
        sd,
        terms,
        features,
    })
}

/// Bounds of a re-fitted base parameter: its calibration range ([`crate::fit::calibrate::range_of`]),
/// narrowed to a factor [`REFIT_SPAN`] either side of the start for positive log-scale
/// parameters (a first guess is off by tens of percent, not by decades).
pub fn parameter_spec(model: &RunConfig, name: &str) -> Result<ParameterSpec> {
    let v = get_parameter(model, name)?;
    let (mut lower, mut upper, log) = crate::fit::calibrate::range_of(model, name, v);
    if log && v > 0.0 && !name.starts_with("effects.") {
        lower = lower.max(v / REFIT_SPAN);
        upper = upper.min(v * REFIT_SPAN);
    }
    Ok(ParameterSpec {
        name: name.to_string(),
        lower,
        upper,
        log: Some(log),
        start: Some(v),
    })
}

/// Factor either side of the start that a re-fitted modulus or strength may move.
pub const REFIT_SPAN: f64 = 3.0;

/// Polishing rounds after the CMA-ES generations of a full fit (one evaluation each).
pub const POLISH_ROUNDS: usize = 2;

/// CMA-ES σ₀ in unit coordinates: a factor 1.4 on a re-fitted modulus or strength.
pub const INITIAL_STEP: f64 = 0.15;

/// Fit the parameters `names` of `model` on the first packing: CMA-ES within `evaluations`, then
/// [`POLISH_ROUNDS`] sensitivity steps of E*, c̄ and σ̄c from the best point
/// ([`crate::fit::calibrate::sensitivity_step`]; the known, nearly linear E ∝ E*, q ∝ c̄, σ̄c relations
/// that hold with or without an effect); then, with `polish` > 0, replicate the best on every
/// packing (a screening fit, `polish` = 0, is not polished and stays on the search packing).
pub fn fit_parameters(
    model: &RunConfig,
    names: &[String],
    measured: &Measurements,
    packings: &[Evaluator],
    evaluations: usize,
    seed: u64,
    polish: usize,
) -> Result<Fitted> {
    let specs: Vec<ParameterSpec> = names
        .iter()
        .map(|n| parameter_spec(model, n))
        .collect::<Result<_>>()?;
    let start: Vec<f64> = specs
        .iter()
        .map(|p| p.start.unwrap().clamp(p.lower, p.upper))
        .collect();
    let s3 = measured.confinements_mpa();
    let build = |x: &[f64]| -> Result<RunConfig> {
        let mut m = model.clone();
        for (p, &v) in specs.iter().zip(x) {
            set_parameter(&mut m, &p.name, v)?;
        }
        Ok(m)
    };
    let run = |x: &[f64]| packings[0].evaluate(&build(x)?, &s3);
    let at_once = packings[0]
        .executor()
        .concurrency(cma::population(specs.len()));
    let mut trials = cma::minimize(
        &specs,
        &start,
        evaluations,
        INITIAL_STEP,
        seed,
        at_once,
        |x| Ok(misfit(measured, &run(x)?).total),
    )?;
    let ranges: Vec<(f64, f64, bool)> = specs.iter().map(|p| (p.lower, p.upper, false)).collect();
    for _ in 0..polish {
        let b = cma::best(&trials).values.clone();
        let Some(x) =
            crate::fit::calibrate::sensitivity_step(names, &b, &ranges, &run(&b)?, measured)
        else {
            break;
        };
        let m = misfit(measured, &run(&x)?).total;
        trials.push(cma::Trial {
            values: x,
            misfit: if m.is_finite() { m } else { f64::MAX },
        });
    }
    let best = cma::best(&trials);
    let fitted = build(&best.values)?;
    let on = if polish > 0 { packings } else { &packings[..1] };
    Ok(Fitted {
        replicated: replicate(&fitted, measured, on)?,
        parameters: names.iter().cloned().zip(best.values.clone()).collect(),
        search_misfit: best.misfit,
        evaluations: trials.len(),
        model: fitted,
    })
}

fn aicc(r: &Replicated, k: usize) -> f64 {
    crate::lab::stats::aicc(r.terms, k, r.mean)
}

fn changes(before: &Replicated, after: &Replicated) -> Vec<FeatureChange> {
    before
        .features
        .iter()
        .filter_map(|(f, b)| {
            let a = after.features.iter().find(|(g, _)| g == f)?.1;
            Some(FeatureChange {
                feature: f,
                before: *b,
                after: a,
            })
        })
        .collect()
}

/// Judge a fitted candidate against the re-calibrated base.
fn judge(
    kind: String,
    effect: Effect,
    fitted: Fitted,
    base: &Fitted,
    t_critical: f64,
) -> Candidate {
    let (b, e) = (&base.replicated, &fitted.replicated);
    let (gain, gain_se) = paired_gain(b, e);
    let delta_aicc = aicc(e, fitted.parameters.len()) - aicc(b, base.parameters.len());
    let mut c = Candidate {
        held_out: None,
        kind,
        effect,
        features: changes(b, e),
        fitted,
        gain,
        gain_se,
        delta_aicc,
        status: Status::NoGain,
        t_critical,
    };
    c.status = status(&c);
    c
}

/// The gain is beyond the noise: more than `t_critical` standard errors.
fn beyond_noise(c: &Candidate) -> bool {
    c.gain_se.is_finite() && c.gain > c.t_critical * c.gain_se
}

/// A candidate's judgement: beyond the noise and paying for its parameter (the held-out check
/// where it ran, else ΔAICc < 0) explains; a gain above one standard error is undecidable.
fn status(c: &Candidate) -> Status {
    let pays = match &c.held_out {
        Some(h) => h.pays,
        None => c.delta_aicc < 0.0,
    };
    if beyond_noise(c) && pays {
        Status::Explains
    } else if c.gain > 0.0 && (c.gain > c.gain_se || c.gain_se.is_nan()) {
        Status::Undecidable
    } else {
        Status::NoGain
    }
}

/// Run the diagnosis of `model` against `measured` on `packings` (one evaluator per genesis seed,
/// the first one searched on).
pub fn diagnose(
    model: &RunConfig,
    measured: &Measurements,
    packings: &[Evaluator],
    opts: &DiagnoseOptions,
) -> Result<Diagnosis> {
    let t0 = Instant::now();
    if packings.is_empty() {
        bail!("diagnose needs at least one packing");
    }
    let count = |f: fn(&Evaluator) -> usize| packings.iter().map(f).sum::<usize>();
    let (runs0, hits0) = (count(Evaluator::runs), count(Evaluator::cache_hits));
    if measured.confinements_mpa().is_empty() {
        bail!("the measurements contain no test");
    }
    for k in &opts.candidates {
        if !Effect::catalogue().iter().any(|e| &e.kind() == k) {
            bail!("candidate effect `{k}` is not in the catalogue");
        }
    }
    // Not against the model's effects: a walk adds effects the settings may name, and those are
    // then the model's, skipped as candidates below.
    settings::check(&opts.settings, &opts.candidates, &[])?;
    let given = replicate(model, measured, packings)?;
    let fit_on = |measured: &Measurements,
                  m: &RunConfig,
                  names: &[String],
                  evaluations: usize,
                  polish: usize| {
        fit_parameters(m, names, measured, packings, evaluations, opts.seed, polish)
    };
    let fit = |m: &RunConfig, names: &[String], evaluations: usize, polish: usize| {
        fit_on(measured, m, names, evaluations, polish)
    };
    // With a sequence, every fit starts where a calibration sequence on the search packing took
    // it: the base with the base directions, a candidate with its effect parameter as one more
    // direction; all match the same properties (E growth with σ3 included).
    let start_on =
        |measured: &Measurements, m: &RunConfig, effect: Option<&str>| -> Result<RunConfig> {
            if opts.sequence_evaluations == 0 {
                return Ok(m.clone());
            }
            let scope = Scope {
                effects: effect
                    .map(|p| EffectAxis::of(m, p))
                    .into_iter()
                    .collect::<Result<_>>()?,
                every_property: true,
            };
            let search = &packings[..1];
            let s = sequence_in(m, measured, search, opts.sequence_evaluations, &scope)?;
            let on_search = |m: &RunConfig| replicate(m, measured, search).map(|r| r.mean);
            Ok(if on_search(&s.model)? < on_search(m)? {
                s.model
            } else {
                m.clone()
            })
        };
    let start = |m: &RunConfig, effect: Option<&str>| start_on(measured, m, effect);
    let base_start = start(model, None)?;
    let mut recalibrated = fit(&base_start, &opts.refit, opts.evaluations, POLISH_ROUNDS)?;
    let refit_helped = recalibrated.replicated.mean < given.mean;
    if !refit_helped {
        // The re-fit won on the search packing only: the model as given is the better base.
        recalibrated = Fitted {
            model: model.clone(),
            parameters: opts
                .refit
                .iter()
                .map(|n| Ok((n.clone(), get_parameter(model, n)?)))
                .collect::<Result<_>>()?,
            search_misfit: given.per_packing[0],
            evaluations: recalibrated.evaluations,
            replicated: given.clone(),
        };
    }
    // Screening: one CMA-ES generation per candidate (the same draws as the first generation of
    // its full fit, so the full fit reuses these runs from the cache).
    let mut screened: Vec<Screened> = Vec::new();
    let mut setups = Vec::new();
    for proto in Effect::catalogue() {
        let proto = settings::prototype(proto, &opts.settings);
        let kind = proto.kind();
        let wanted = opts.candidates.is_empty() || opts.candidates.contains(&kind);
        if !wanted || model.effects.iter().any(|e| e.kind() == kind) {
            continue;
        }
        let Some(fp) = proto.get().parameters().into_iter().next() else {
            continue;
        };
        let mut with = model.clone();
        with.effects.push(proto.clone());
        if crate::lab::effects::validate_all(&with.effects).is_err() {
            // An alternative to an effect already in the model (e.g. a second contact stiffness
            // model), not an addition.
            continue;
        }
        let mut names = opts.refit.clone();
        names.push(format!("effects.{kind}.{}", fp.name));
        let unstarted = with.clone();
        let with = start(&with, names.last().map(String::as_str))?;
        let first = if opts.sequence_evaluations > 0 {
            // The sequence screens: its result, unfitted further.
            1
        } else {
            (1 + cma::population(names.len())).min(opts.evaluations)
        };
        let f = fit(&with, &names, first, 0)?;
        screened.push(Screened {
            kind: kind.clone(),
            misfit: f.search_misfit,
            parameters: f.parameters,
        });
        setups.push((kind, with, names, unstarted));
    }
    let mut order: Vec<usize> = (0..screened.len()).collect();
    order.sort_by(|&a, &b| screened[a].misfit.total_cmp(&screened[b].misfit));
    let finalists = opts.finalists.clamp(1, order.len().max(1));
    let dof = packings.len().saturating_sub(1);
    let t_critical = student_t_quantile(1.0 - 0.05 / finalists as f64, dof);
    let mut candidates = Vec::new();
    for &k in order.iter().take(finalists) {
        let (kind, with, names, _) = &setups[k];
        let fitted = fit(with, names, opts.evaluations, POLISH_ROUNDS)?;
        let effect = crate::lab::params::find_effect(&fitted.model.effects, kind)
            .cloned()
            .expect("effect just added");
        candidates.push(judge(
            kind.clone(),
            effect,
            fitted,
            &recalibrated,
            t_critical,
        ));
    }
    // The held-out check of every candidate beyond the noise (module documentation of
    // [`held_out`]).
    if let Some(split) = held_out::split(measured) {
        let on_fitted = |m: &RunConfig, names: &[String], effect: Option<&str>| {
            let m = start_on(&split.fitted, m, effect)?;
            let f = fit_on(&split.fitted, &m, names, opts.evaluations, POLISH_ROUNDS)?;
            let predicted = replicate(&f.model, &split.held_out, packings)?;
            Ok((f, predicted))
        };
        let unstarted = |kind: &str| {
            let (_, _, names, m) = setups
                .iter()
                .find(|s| s.0 == kind)
                .expect("a finalist's setup");
            (m, names.as_slice())
        };
        let base = (model, opts.refit.as_slice());
        held_out::check_all(&mut candidates, &split, base, &unstarted, &on_fitted)?;
    }
    screened.sort_by(|a, b| a.misfit.total_cmp(&b.misfit));
    candidates.sort_by(|a, b| {
        a.fitted
            .replicated
            .mean
            .total_cmp(&b.fitted.replicated.mean)
    });
    let outcome = outcome(&candidates);
    let verdict = verdict(
        &outcome,
        &given,
        &recalibrated,
        refit_helped,
        &candidates,
        packings.len(),
    );
    Ok(Diagnosis {
        packings: packings.len(),
        sequence_evaluations: opts.sequence_evaluations,
        given,
        recalibrated,
        screened,
        candidates,
        outcome,
        verdict,
        runs: count(Evaluator::runs) - runs0,
        cache_hits: count(Evaluator::cache_hits) - hits0,
        wall_clock_s: t0.elapsed().as_secs_f64(),
    })
}

pub mod held_out;
mod outcome;
pub mod settings;
mod text;
pub use held_out::HeldOut;
use held_out::paired_gain;
use outcome::{outcome, z};
pub use text::format_diagnosis;
use text::verdict;

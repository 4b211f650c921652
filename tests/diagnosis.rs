//! The whole measurement loop on data with a hidden effect: rockdem itself plays the laboratory
//! (base model + one effect, curves at σ3 = 3 and 9 MPa, Gaussian noise of 1 % of the peak, written
//! as a curves CSV and read back through the measurement parser), the effect is hidden, and
//! `diagnose` runs from the base model with E* and c̄ re-fitted alone and with every candidate:
//! 1. no effect but the hidden one may ever be named; data with no hidden effect, and data whose
//!    only difference is a mis-set E* and c̄, must get no effect;
//! 2. when the hidden effect is named, the diagnosed model (effect and base parameters fitted
//!    together) must come within [`NOISE_FACTOR`] of the noise level.
//!
//! At this size the packing scatter of the misfit (sd 0.05–0.15 over three packings) is as large
//! as what an effect removes (0.03–0.08), so the honest verdict is often "undecidable"; each case
//! prints the outcome and the rank of the hidden effect.
//!
//! The noise level is measured, not assumed: the lab curves come from the first packing, and the
//! true model itself, run on every packing, has a mean misfit against them (the 1 % noise, plus the
//! specimen-to-specimen scatter of a 300-sphere bonded specimen, which dominates). No fitted model
//! can be expected to beat the truth, so that mean is the yardstick. The table row printed per case
//! is: effect, given and diagnosed misfit (means over the packings), noise level, diagnosed ÷
//! noise, runs.
//!
//! The cases run one at a time and share one set of packings and one run cache: every case starts
//! from the same model with the same CMA-ES seed, so the screening generation is simulated once.
//! Scale 0.35, 10/s, 3 packings, one CMA-ES generation plus two sensitivity steps per fit, every
//! candidate a finalist (replicated).

mod common;

use rockdem::fit::diagnose::{DiagnoseOptions, Diagnosis, Outcome, diagnose, format_diagnosis};
use rockdem::fit::evaluator::{Evaluator, packings};
use rockdem::lab::effects::Effect;
use rockdem::lab::effects::hertz_stiffness::HertzStiffness;
use rockdem::lab::effects::partial_bonding::PartialBonding;
use rockdem::lab::effects::rolling_resistance::RollingResistance;
use rockdem::lab::measured::Measurements;
use rockdem::lab::params::set_parameter;
use rockdem::lab::simulate::write_synthetic_curves;
use rockdem::lab::study::RunConfig;
use std::sync::OnceLock;

/// Allowed ratio of the calibrated misfit to the measured noise level (see the module docs).
const NOISE_FACTOR: f64 = 1.5;
const SIGMA3: [f64; 2] = [3.0, 9.0];

fn base_model() -> RunConfig {
    common::loop_model("gpm-text-implied.toml", "hidden-effect-base", 0.35, &SIGMA3)
}

/// One case at a time, so that each reuses the runs of the previous ones.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

const PACKINGS: usize = 3;

fn evaluators() -> &'static [Evaluator] {
    static E: OnceLock<Vec<Evaluator>> = OnceLock::new();
    E.get_or_init(|| packings(&base_model(), PACKINGS, 0, None).expect("specimens"))
}

struct Case {
    measured: Measurements,
    /// Mean misfit of the true model over the packings.
    noise_level: f64,
    _dir: tempfile::TempDir,
}

/// Synthetic lab data of `truth` on the first packing, written and parsed as a user's file would
/// be, and the truth's own misfit over every packing.
fn lab_data(truth: &RunConfig, seed: u64) -> Case {
    let evals = evaluators();
    let tests = evals[0].evaluate(truth, &SIGMA3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lab.csv");
    write_synthetic_curves(&file, &tests, 0.01, seed, 60).unwrap();
    let measured = Measurements::read(&file).unwrap();
    let noise_level = rockdem::fit::diagnose::replicate(truth, &measured, evals)
        .unwrap()
        .mean;
    Case {
        measured,
        noise_level,
        _dir: dir,
    }
}

fn with_effect(e: Effect) -> RunConfig {
    let mut m = base_model();
    m.effects.push(e);
    m
}

fn run_diagnosis(name: &str, truth: &RunConfig, seed: u64) -> (Diagnosis, f64) {
    run_diagnosis_with(name, truth, seed, 0)
}

/// [`run_diagnosis`] with every fit started by a calibration sequence of `sequence` evaluations.
fn run_diagnosis_with(
    name: &str,
    truth: &RunConfig,
    seed: u64,
    sequence: usize,
) -> (Diagnosis, f64) {
    // With a sequence each candidate costs a sequence on the search packing: the candidates are
    // the effects the other cases hide, and the one that gained most in the case without one.
    let candidates = if sequence > 0 {
        [
            "hertz_stiffness",
            "rolling_resistance",
            "partial_bonding",
            "layer_anisotropy",
        ]
        .map(String::from)
        .to_vec()
    } else {
        Vec::new()
    };
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let case = lab_data(truth, seed);
    let opts = DiagnoseOptions {
        refit: vec![
            "material.modulus_gpa".into(),
            "material.bond_cohesion_mpa".into(),
        ],
        evaluations: 8,
        finalists: usize::MAX,
        sequence_evaluations: sequence,
        candidates,
        ..DiagnoseOptions::default()
    };
    let d = diagnose(&base_model(), &case.measured, evaluators(), &opts).unwrap();
    eprintln!(
        "== {name}: noise level (true model over {PACKINGS} packings) {:.4}\n{}",
        case.noise_level,
        format_diagnosis(&d)
    );
    (d, case.noise_level)
}

/// Diagnose the hidden effect: no other effect may be named, and effects not told apart must
/// include it; when the hidden one is named, the diagnosed model must reach the noise level.
fn run_loop(name: &str, hidden: Effect, seed: u64) {
    let (d, noise_level) = run_diagnosis(name, &with_effect(hidden.clone()), seed);
    let rank = d.candidates.iter().position(|c| c.kind == hidden.kind());
    eprintln!(
        "| {name} | {:.4} | {:?} | rank {rank:?} of {} | {noise_level:.4} | {} |",
        d.given.mean,
        d.outcome,
        d.candidates.len(),
        d.runs
    );
    if let Outcome::NotToldApart(kinds) = &d.outcome {
        assert!(
            kinds.contains(&hidden.kind()),
            "{name}: the effects not told apart leave out the hidden one: {}",
            d.verdict
        );
    }
    if let Outcome::Effect(k) = &d.outcome {
        assert_eq!(
            k,
            &hidden.kind(),
            "{name}: named another effect: {}",
            d.verdict
        );
        let top = d.candidates.iter().find(|c| &c.kind == k).unwrap();
        let factor = top.fitted.replicated.mean / noise_level;
        assert!(
            factor <= NOISE_FACTOR,
            "{name}: diagnosed misfit {:.4} is {factor:.2}x the noise level {noise_level:.4}",
            top.fitted.replicated.mean
        );
    }
}

#[test]
fn hidden_hertz_stiffness_is_diagnosed_and_calibrated_to_the_noise() {
    run_loop(
        "hertz_stiffness",
        Effect::HertzStiffness(HertzStiffness {
            shear_modulus_gpa: 10.0,
            poisson_ratio: 0.25,
        }),
        11,
    );
}

#[test]
fn hidden_rolling_resistance_is_diagnosed_and_calibrated_to_the_noise() {
    run_loop(
        "rolling_resistance",
        Effect::RollingResistance(RollingResistance { coefficient: 0.3 }),
        12,
    );
}

#[test]
fn hidden_partial_bonding_is_diagnosed_and_calibrated_to_the_noise() {
    run_loop(
        "partial_bonding",
        Effect::PartialBonding(PartialBonding {
            unbonded_fraction: 0.35,
            seed: 5,
        }),
        13,
    );
}

#[test]
fn data_without_a_missing_effect_gets_no_invented_one() {
    let (d, _) = run_diagnosis("no hidden effect", &base_model(), 14);
    assert!(!d.found(), "invented an effect: {}", d.verdict);
}

/// The truth is a re-calibration, not an effect: E* 30 % higher and c̄ 20 % lower than the base.
#[test]
fn data_that_only_need_recalibration_get_no_effect() {
    let (d, _) = run_diagnosis("re-calibration only", &recalibration_truth(), 15);
    assert!(
        !d.found(),
        "reported an effect for a re-calibration: {}",
        d.verdict
    );
}

/// The same with every fit started by a calibration sequence, which moves more base parameters
/// (μ, φ̄, σ̄c) and gives each candidate's parameter a coordinated move with them: the extra
/// freedom must not turn packing scatter into an effect.
#[test]
fn data_that_only_need_recalibration_get_no_effect_from_sequence_fits() {
    let (d, _) = run_diagnosis_with(
        "re-calibration only, sequence",
        &recalibration_truth(),
        15,
        6,
    );
    assert_eq!(d.sequence_evaluations, 6);
    assert!(
        !d.found(),
        "reported an effect for a re-calibration: {}",
        d.verdict
    );
}

fn recalibration_truth() -> RunConfig {
    let mut truth = base_model();
    let (e, c) = (
        truth.material.bond_modulus_gpa,
        truth.material.bond_cohesion_mpa,
    );
    set_parameter(&mut truth, "material.modulus_gpa", 1.3 * e).unwrap();
    set_parameter(&mut truth, "material.bond_cohesion_mpa", 0.8 * c).unwrap();
    truth
}

//! The whole measurement loop on data with a hidden effect: rockdem itself plays the laboratory
//! (base model + one effect, curves at σ3 = 3 and 9 MPa, Gaussian noise of 1 % of the peak, written
//! as a curves CSV and read back through the measurement parser), the effect is hidden, and the
//! loop runs from the base model:
//! 1. `diagnose` must rank the hidden effect first (and, with no hidden effect, find none);
//! 2. after adding the diagnosed effect and calibrating, the misfit must fall to the noise level,
//!    within a factor [`NOISE_FACTOR`].
//!
//! The noise level is measured, not assumed. The true model itself has misfit 0.02–0.1 against its
//! own data (the 1 % noise, and the features a noisy plateau gives), and a bonded specimen of 300
//! spheres is chaotic in its parameters: the true Hertz model with G = 10.0048 instead of 10 GPa
//! breaks its bonds in another order and has misfit 0.06 (strain at peak and post-peak curve move
//! most). A fitted model can never be closer than this run-to-run scatter, so the noise level is the
//! mean misfit of the true model with its modulus E* perturbed by −0.1, +0.1 and +0.2 % (three runs
//! per confinement), the analogue of specimen-to-specimen scatter in a laboratory. The hidden effect
//! must be visible: the base model's misfit must exceed twice the noise level. The single true-model
//! misfit is one draw from the same scatter and is not the yardstick: a round-off-level change of the
//! contact torque formula moved the rolling case's true model from 0.043 to 0.107 while its
//! perturbed twins went from [0.098, 0.099, 0.106] to [0.037, 0.102, 0.100] (two modes, one draw
//! each). The table row printed per case is: effect, base, diagnosed and calibrated misfit,
//! true-model misfit, noise level, calibrated ÷ noise, runs.
//!
//! The cases run one at a time and share one specimen and one run cache (the candidate grids are
//! the same models in every case, so they are simulated once). Scale 0.35, 10/s, 2 cores: minutes.

use rockdem::diagnose::{CalibrateOptions, DiagnoseOptions, calibrate, diagnose};
use rockdem::effects::Effect;
use rockdem::effects::hertz_stiffness::HertzStiffness;
use rockdem::effects::partial_bonding::PartialBonding;
use rockdem::effects::rolling_resistance::RollingResistance;
use rockdem::measured::Measurements;
use rockdem::model::{Evaluator, misfit, modulus_twins, write_synthetic_curves};
use rockdem::run::RunConfig;
use std::sync::OnceLock;

/// Allowed ratio of the calibrated misfit to the measured noise level (see the module docs).
const NOISE_FACTOR: f64 = 1.5;
const SIGMA3: [f64; 2] = [3.0, 9.0];

fn base_model() -> RunConfig {
    let mut m = RunConfig::read(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/gpm-text-implied.toml"),
    )
    .expect("shipped config");
    m.name = "hidden-effect-base".into();
    m.specimen.scale = 0.35;
    m.test.confining_mpa = SIGMA3.to_vec();
    m.test.axial_strain_rate_per_s = 10.0;
    m.test.max_axial_strain = 0.025;
    m.test.post_peak_drop = 0.15;
    m
}

/// One case at a time, so that each reuses the runs of the previous ones.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn evaluator() -> &'static Evaluator {
    static E: OnceLock<Evaluator> = OnceLock::new();
    E.get_or_init(|| Evaluator::new(&base_model(), 0, None).expect("specimen"))
}

struct Case {
    measured: Measurements,
    truth_misfit: f64,
    _dir: tempfile::TempDir,
}

/// Synthetic lab data of `truth`, written and parsed as a user's file would be.
fn lab_data(truth: &RunConfig, seed: u64) -> Case {
    let eval = evaluator();
    let tests = eval.evaluate(truth, &SIGMA3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lab.csv");
    write_synthetic_curves(&file, &tests, 0.01, seed, 60).unwrap();
    let measured = Measurements::read(&file).unwrap();
    let truth_misfit = misfit(&measured, &tests).total;
    Case {
        measured,
        truth_misfit,
        _dir: dir,
    }
}

fn with_effect(e: Effect) -> RunConfig {
    let mut m = base_model();
    m.effects.push(e);
    m
}

/// Diagnose, add the top effect, calibrate its parameter with E* and c̄; print the table.
fn run_loop(name: &str, hidden: Effect, seed: u64) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let eval = evaluator();
    let truth = with_effect(hidden.clone());
    let case = lab_data(&truth, seed);
    // Noise level: the true model with E* (contact and bond) perturbed by -0.1, +0.1, +0.2 %.
    let perturbed = modulus_twins(&truth, &[0.999, 1.001, 1.002]).unwrap();
    let scatter: Vec<f64> = eval
        .evaluate_many(&perturbed, &SIGMA3)
        .unwrap()
        .iter()
        .map(|t| misfit(&case.measured, t).total)
        .collect();
    let noise_level = scatter.iter().sum::<f64>() / scatter.len() as f64;
    eprintln!(
        "== hidden {name}: true model misfit {:.4}; perturbed true models {scatter:.4?}: noise level {noise_level:.4}",
        case.truth_misfit
    );
    let base = base_model();
    let d = diagnose(&base, &case.measured, eval, &DiagnoseOptions::default()).unwrap();
    eprintln!("{}", rockdem::diagnose::format_diagnosis(&d));
    // Visible: the base model misses the data by more than twice the scatter of the true model
    // itself. The yardstick is the noise level (three perturbed true models), not the single
    // true-model misfit, which is one draw from the same bimodal scatter (see the module docs).
    assert!(
        d.base_misfit > 2.0 * noise_level,
        "the hidden {name} should be visible above the run-to-run scatter: base {:.4} vs noise level {noise_level:.4}",
        d.base_misfit
    );
    assert!(d.found, "{name}: diagnosis found nothing: {}", d.verdict);
    let top = &d.candidates[0];
    assert_eq!(
        top.kind,
        hidden.kind(),
        "{name} must rank first: {}",
        d.verdict
    );

    let mut model = base.clone();
    model.effects.push(top.effect.clone());
    let p = format!("effects.{}.{}", top.kind, top.parameter.0);
    let c = calibrate(
        &model,
        &case.measured,
        eval,
        &CalibrateOptions {
            parameters: vec![
                p,
                "material.modulus_gpa".into(),
                "material.bond_cohesion_mpa".into(),
            ],
            budget: 10,
        },
    )
    .unwrap();
    eprintln!("{}", rockdem::diagnose::format_calibration(&c));
    let factor = c.misfit / noise_level;
    eprintln!(
        "| {name} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {factor:.2} | {} + {} |",
        d.base_misfit, top.misfit, c.misfit, case.truth_misfit, noise_level, d.runs, c.runs
    );
    assert!(
        c.misfit <= top.misfit + 1e-12,
        "calibration keeps the best point"
    );
    assert!(
        factor <= NOISE_FACTOR,
        "{name}: calibrated misfit {:.4} is {factor:.2}x the noise level {noise_level:.4}",
        c.misfit
    );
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
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let eval = evaluator();
    let case = lab_data(&base_model(), 14);
    let d = diagnose(
        &base_model(),
        &case.measured,
        eval,
        &DiagnoseOptions::default(),
    )
    .unwrap();
    eprintln!(
        "== no hidden effect: truth misfit {:.4}\n{}",
        case.truth_misfit,
        rockdem::diagnose::format_diagnosis(&d)
    );
    assert!(!d.found, "invented an effect: {}", d.verdict);
    assert!(
        d.verdict.starts_with("no candidate effect helps"),
        "{}",
        d.verdict
    );
}

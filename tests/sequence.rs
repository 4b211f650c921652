//! The calibration sequence on data the engine made: a "lab" model whose E*, κ* and bond
//! strengths differ from the start by factors of 2–3, run on the same packing as the model (so
//! the packing scatter is out of the comparison), written as a curves CSV and read back as a
//! user's file would be. From the start the sequence must bring every matched property to within
//! a few percent and recover E* and κ*, the parameters that E and ν determine. (The bond
//! strengths are not asked: the peaks at two σ3 fix c̄ and σ̄c only together with φ̄ and μ.)
//!
//! Tolerances: at this size (scale 0.3, about 300 spheres) two runs of one model on one packing
//! agree exactly, but a 1 % change of E* moves the peak by up to 2–3 % (the order in which bonds
//! break changes), so the matched properties are asked to within 0.06 RMS (6 % on E and the peak,
//! 0.015 on ν) and E* and κ* to within 20 %. The start is more than 0.5 RMS away.

mod common;

use rockdem::fit::evaluator::packings;
use rockdem::fit::sequence::{Direction, format_sequence, sequence};
use rockdem::lab::measured::Measurements;
use rockdem::lab::params::{get_parameter, set_parameter};
use rockdem::lab::simulate::write_synthetic_curves;
use rockdem::lab::study::RunConfig;

const SIGMA3: [f64; 2] = [3.0, 9.0];

fn start_model() -> RunConfig {
    common::loop_model("gpm-paper.toml", "sequence-start", 0.3, &SIGMA3)
}

/// The curves of `truth` on `packing`, noise-free, written as a curves CSV and read back as a
/// user's file would be.
fn lab_data(truth: &RunConfig, packing: &rockdem::fit::evaluator::Evaluator) -> Measurements {
    let tests = packing.evaluate(truth, &SIGMA3).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lab.csv");
    write_synthetic_curves(&file, &tests, 0.0, 1, 60).unwrap();
    Measurements::read(&file).unwrap()
}

#[test]
fn the_sequence_brings_e_nu_and_the_peaks_to_data_the_engine_made() {
    let start = start_model();
    let mut truth = start.clone();
    let scale = |m: &mut RunConfig, p: &str, f: f64| {
        let v = get_parameter(m, p).unwrap();
        set_parameter(m, p, v * f).unwrap();
    };
    for (p, f) in [
        ("material.contact_modulus_gpa", 2.0),
        ("material.bond_modulus_gpa", 2.0),
        ("material.contact_stiffness_ratio", 3.0),
        ("material.bond_stiffness_ratio", 3.0),
        ("material.bond_cohesion_mpa", 1.5),
        ("material.bond_tensile_strength_mpa", 1.5),
    ] {
        scale(&mut truth, p, f);
    }
    let evals = packings(&start, 1, 0, None).unwrap();
    let measured = lab_data(&truth, &evals[0]);

    let s = sequence(&start, &measured, &evals, 14).unwrap();
    eprintln!("{}", format_sequence(&s));
    assert!(s.start_rms > 0.5, "start too close: {:.4}", s.start_rms);
    assert!(
        s.rms < 0.06,
        "RMS residual {:.4} -> {:.4}",
        s.start_rms,
        s.rms
    );
    assert!(s.directions.contains(&Direction::Modulus));
    let e = get_parameter(&s.model, "material.contact_modulus_gpa").unwrap()
        / get_parameter(&start, "material.contact_modulus_gpa").unwrap();
    assert!(
        (e / 2.0 - 1.0).abs() < 0.2,
        "E* recovered as x{e:.3} of the start, truth x2"
    );
    let kappa = get_parameter(&s.model, "material.contact_stiffness_ratio").unwrap()
        / get_parameter(&start, "material.contact_stiffness_ratio").unwrap();
    assert!(
        (kappa / 3.0 - 1.0).abs() < 0.2,
        "kappa* recovered as x{kappa:.3} of the start, truth x3"
    );
    // Every evaluated point has residuals for every matched property, and the best one is the
    // last accepted.
    assert!(s.points.iter().all(|p| {
        p.residuals
            .as_ref()
            .is_none_or(|r| r.len() == s.properties.len())
    }));
}

/// An effect parameter as one more direction: the "lab" has rolling resistance μr = 0.4 and 25 %
/// weaker bonds, the start has rolling resistance at the catalogue's μr = 0.1. Asked here is the
/// mechanism, not the identification: at about 300 spheres a change of μr by × 1.7 moves the
/// slope and the peaks less than the order in which bonds break does, so the sign of its column
/// is itself uncertain. The sequence must probe the effect alone first (half its trust radius,
/// nothing else moved); evaluate the growth of E with σ3 and leave it out exactly when the probe
/// cannot remove a quarter of it within the trust radius; report as its RMS that of the last
/// accepted point over the properties that took part, no larger than at the start; and return the
/// model of that point.
#[test]
fn an_effect_parameter_is_moved_with_the_base_directions() {
    use rockdem::fit::sequence::{EffectAxis, Property, Scope, sequence_in};
    let rolling = "effects.rolling_resistance.coefficient";
    let mut start = start_model();
    start.effects.push(
        rockdem::lab::effects::Effect::catalogue()
            .into_iter()
            .find(|e| e.kind() == "rolling_resistance")
            .expect("catalogued"),
    );
    let mu0 = get_parameter(&start, rolling).unwrap();
    let mut truth = start.clone();
    set_parameter(&mut truth, rolling, 0.4).unwrap();
    for p in [
        "material.bond_cohesion_mpa",
        "material.bond_tensile_strength_mpa",
    ] {
        let v = get_parameter(&truth, p).unwrap();
        set_parameter(&mut truth, p, 0.75 * v).unwrap();
    }
    let evals = packings(&start, 1, 0, None).unwrap();
    let measured = lab_data(&truth, &evals[0]);

    let axis = EffectAxis::of(&start, rolling).unwrap();
    assert!(axis.scale, "mu_r is a positive log-scale parameter");
    let scope = Scope {
        effects: vec![axis.clone()],
        every_property: true,
    };
    let s = sequence_in(&start, &measured, &evals, 10, &scope).unwrap();
    eprintln!("{}", format_sequence(&s));
    let k = s
        .directions
        .iter()
        .position(|d| matches!(d, Direction::Effect(a) if a.parameter == rolling))
        .expect("the effect is a direction");
    let probe = &s.points[1].coordinates;
    assert!(
        probe
            .iter()
            .enumerate()
            .all(|(i, x)| (i == k) == (*x != 0.0))
    );
    approx::assert_relative_eq!(probe[k], 0.5 * axis.trust, max_relative = 1e-12);

    let t = s
        .properties
        .iter()
        .position(|p| *p == Property::ModulusTrend)
        .expect("E growth evaluated");
    let (r0, rp) = (
        s.points[0].residuals.clone().unwrap(),
        s.points[1].residuals.clone().unwrap(),
    );
    let reach = (rp[t] - r0[t]).abs() / probe[k] * axis.trust;
    assert_eq!(
        s.left_out.contains(&Property::ModulusTrend),
        reach < 0.25 * r0[t].abs(),
        "E growth: residual {:.4}, the effect's reach {reach:.4}",
        r0[t]
    );
    assert!(s.left_out.iter().all(|p| *p == Property::ModulusTrend));

    let taking_part: Vec<usize> = (0..s.properties.len())
        .filter(|i| !s.left_out.contains(&s.properties[*i]))
        .collect();
    let rms = |r: &[f64]| {
        (taking_part.iter().map(|&i| r[i] * r[i]).sum::<f64>() / taking_part.len() as f64).sqrt()
    };
    let best = s.points.iter().rfind(|p| p.accepted).unwrap();
    approx::assert_relative_eq!(s.start_rms, rms(&r0), max_relative = 1e-12);
    approx::assert_relative_eq!(
        s.rms,
        rms(best.residuals.as_ref().unwrap()),
        max_relative = 1e-12
    );
    assert!(s.rms <= s.start_rms);
    approx::assert_relative_eq!(
        get_parameter(&s.model, rolling).unwrap(),
        mu0 * best.coordinates[k].exp(),
        max_relative = 1e-12
    );
}

/// The start with the catalogue's stress stiffening (n = 0.5, σ_s = 1 MPa) and a "lab" with
/// n = 0.8 and σ_s = 0.2 MPa: E grows more with σ3 in the lab.
fn stiffened_start_and_lab(scale: f64) -> (RunConfig, RunConfig) {
    let mut start = start_model();
    start.specimen.scale = scale;
    start.effects.push(
        rockdem::lab::effects::Effect::catalogue()
            .into_iter()
            .find(|e| e.kind() == "stress_stiffening")
            .expect("catalogued"),
    );
    let mut truth = start.clone();
    set_parameter(&mut truth, "effects.stress_stiffening.exponent", 0.8).unwrap();
    set_parameter(
        &mut truth,
        "effects.stress_stiffening.seating_stress_mpa",
        0.2,
    )
    .unwrap();
    (start, truth)
}

/// Every fit parameter of an effect as a direction: each is probed alone in turn (half its trust
/// radius, from the point the earlier probes left), and the result is the last accepted point.
#[test]
fn every_fit_parameter_of_an_effect_is_probed_alone_in_turn() {
    use rockdem::fit::sequence::{EffectAxis, Scope, sequence_in};
    assert!(EffectAxis::all_of(&start_model()).unwrap().is_empty());
    let (start, truth) = stiffened_start_and_lab(0.3);
    let axes = EffectAxis::all_of(&start).unwrap();
    let names: Vec<&str> = axes.iter().map(|a| a.parameter.as_str()).collect();
    assert_eq!(
        names,
        [
            "effects.stress_stiffening.exponent",
            "effects.stress_stiffening.seating_stress_mpa"
        ]
    );
    assert!(!axes[0].scale && axes[1].scale, "n is shifted, σ_s scaled");
    approx::assert_relative_eq!(axes[0].trust, (0.9 - 0.05) / 4.0, max_relative = 1e-12);
    approx::assert_relative_eq!(axes[1].trust, 3f64.ln(), max_relative = 1e-12);

    let evals = packings(&start, 1, 0, None).unwrap();
    let measured = lab_data(&truth, &evals[0]);
    let scope = Scope {
        effects: axes.clone(),
        every_property: true,
    };
    let s = sequence_in(&start, &measured, &evals, 4, &scope).unwrap();
    eprintln!("{}", format_sequence(&s));
    let col = |p: &str| {
        s.directions
            .iter()
            .position(|d| matches!(d, Direction::Effect(a) if a.parameter == p))
            .expect("the axis is a direction")
    };
    let (kn, ks) = (col(names[0]), col(names[1]));
    let only = |x: &[f64], k: &[usize]| {
        x.iter()
            .enumerate()
            .all(|(i, v)| k.contains(&i) || *v == 0.0)
    };
    let first = &s.points[1];
    assert!(only(&first.coordinates, &[kn]));
    approx::assert_relative_eq!(
        first.coordinates[kn],
        0.5 * axes[0].trust,
        max_relative = 1e-12
    );
    let second = &s.points[2].coordinates;
    assert!(only(second, &[kn, ks]));
    approx::assert_relative_eq!(second[ks], 0.5 * axes[1].trust, max_relative = 1e-12);
    let left = if first.accepted {
        first.coordinates[kn]
    } else {
        0.0
    };
    assert_eq!(
        second[kn], left,
        "the second probe starts where the first left"
    );
    assert!(s.rms <= s.start_rms);
    let best = s.points.iter().rfind(|p| p.accepted).unwrap();
    approx::assert_relative_eq!(
        get_parameter(&s.model, names[1]).unwrap(),
        get_parameter(&start, names[1]).unwrap() * best.coordinates[ks].exp(),
        max_relative = 1e-12
    );
}

/// The walk's finish at another scale: asked to, it re-calibrates a model with an effect with
/// every fit parameter of its effects moved and the growth of E with σ3 matched, the linear base
/// on the base directions alone; by default it holds the effect parameters. The re-calibrated
/// models, and they alone, are then run on a packing that no fit used.
#[test]
fn the_finish_at_another_scale_moves_the_effect_parameters_when_asked() {
    use rockdem::fit::evaluator::packings_from;
    use rockdem::fit::walk::{Walk, check_finish_on_fresh, finish_at_scale, step};
    let (stiffened, truth) = stiffened_start_and_lab(0.35);
    let mut linear = stiffened.clone();
    linear.effects.clear();
    let evals = packings(&stiffened, 1, 0, None).unwrap();
    let measured = lab_data(&truth, &evals[0]);
    let steps = vec![
        step("calibrated", &linear, &measured, &evals).unwrap(),
        step(
            "+ stress_stiffening, re-calibrated",
            &stiffened,
            &measured,
            &evals,
        )
        .unwrap(),
    ];
    let mut w = Walk::of_steps(&measured, 1, steps);
    let held = {
        let mut w = w.clone();
        finish_at_scale(&mut w, &measured, &evals, 0.35, 2, false, &|_| {}).unwrap();
        // On a packing no fit used: the re-calibrated models alone, run there as they are.
        let fresh = packings_from(&stiffened, 1, 1, 0, None).unwrap();
        check_finish_on_fresh(&mut w, &measured, &fresh, &|_| {}).unwrap();
        assert_eq!(w.finish_fresh.len(), 2);
        for (again, fitted) in w.finish_fresh.iter().zip(&w.finish[2..]) {
            assert_eq!(again.name, fitted.name);
            assert_eq!(again.model, fitted.model);
            let direct = step(&fitted.name, &fitted.model, &measured, &fresh).unwrap();
            assert_eq!(again.misfit.mean.to_bits(), direct.misfit.mean.to_bits());
        }
        assert_eq!(w.finish_fresh_seeds, [fresh[0].specimen().seed]);
        assert_ne!(w.finish_fresh_seeds, [evals[0].specimen().seed]);
        w.finish
    };
    let table = held[3].sequence_table.clone().expect("a sequence table");
    assert!(
        !table.contains("effects.") && !table.contains("E growth"),
        "{table}"
    );
    finish_at_scale(&mut w, &measured, &evals, 0.35, 3, true, &|_| {}).unwrap();
    assert!(w.finish_moved_effects);
    let names: Vec<&str> = w.finish.iter().map(|st| st.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "calibrated",
            "+ stress_stiffening, re-calibrated",
            "calibrated, re-calibrated at scale 0.35",
            "+ stress_stiffening, re-calibrated at scale 0.35"
        ]
    );
    let table = |k: usize| {
        w.finish[k]
            .sequence_table
            .clone()
            .expect("a sequence table")
    };
    assert!(
        !table(2).contains("effects.") && !table(2).contains("E growth"),
        "{}",
        table(2)
    );
    for p in ["exponent", "seating_stress_mpa"] {
        assert!(
            table(3).contains(&format!("effects.stress_stiffening.{p}")),
            "{}",
            table(3)
        );
    }
    assert!(table(3).contains("E growth with σ3"), "{}", table(3));
}

/// With no CMA-ES budget and no effect to add, the walk is its calibration sequence alone, with
/// no diagnosis. That sequence is the one the finish at another scale runs on the linear model:
/// with the same budget both arrive at the same model, bit for bit.
#[test]
fn a_walk_without_cma_es_or_effects_is_its_calibration_sequence_alone() {
    use rockdem::fit::diagnose::DiagnoseOptions;
    use rockdem::fit::walk::{Walk, WalkOptions, finish_at_scale, step, walk};
    let (stiffened, truth) = stiffened_start_and_lab(0.35);
    let mut linear = stiffened;
    linear.effects.clear();
    let evals = packings(&linear, 1, 0, None).unwrap();
    let measured = lab_data(&truth, &evals[0]);
    let opts = WalkOptions {
        evaluations: 0,
        diagnose: DiagnoseOptions::default(),
        sequence_evaluations: 3,
        max_effects: 0,
    };
    let w = walk(&linear, &measured, &evals, &opts, &|_| {}).unwrap();
    let names: Vec<&str> = w.steps.iter().map(|st| st.name.as_str()).collect();
    assert_eq!(names, ["as given", "calibration sequence"]);
    assert!(w.steps.iter().all(|st| st.diagnosis.is_none()));
    let mut f = Walk::of_steps(
        &measured,
        1,
        vec![step("calibrated", &linear, &measured, &evals).unwrap()],
    );
    finish_at_scale(&mut f, &measured, &evals, 0.35, 3, false, &|_| {}).unwrap();
    assert_eq!(w.steps[1].model, f.finish[1].model);
    assert_eq!(
        w.steps[1].misfit.mean.to_bits(),
        f.finish[1].misfit.mean.to_bits()
    );
    assert_ne!(w.steps[1].model, linear, "the sequence moved the model");
}

//! rockdem's number for every reference entry it can speak to ([`findings`]).

use super::{
    Data, Finding, Ours, Param, VALUE_TOLERANCE, Verdict, cyclic_targets, direction, kind_key,
    kind_upper, ranking, sensitivities, sensitivity, sig,
};
use crate::lab::genesis::SpecimenKind::{Gpm, Hpm};
use crate::lab::reference;
use std::collections::BTreeMap;

/// rockdem's number for every reference entry it can speak to.
pub fn findings(data: &Data) -> BTreeMap<String, Finding> {
    let mut f: BTreeMap<String, Finding> = BTreeMap::new();
    let quick_note = if data.plan.quick {
        "quick mode (reduced specimen)"
    } else {
        ""
    };
    baseline(data, &mut f);
    specimens(data, &mut f);
    sweeps(data, &mut f);
    rankings(data, &mut f);
    cyclic(data, &mut f);
    if !quick_note.is_empty() {
        for v in f.values_mut() {
            if matches!(v.ours, Ours::Value(_) | Ours::Sweep { .. })
                && v.verdict != Some(Verdict::Input)
            {
                v.add_note(quick_note);
            }
        }
    }
    f
}

/// GPM baseline against the experiment: peaks, moduli, Poisson ratios, their errors and the Mohr–Coulomb fit.
fn baseline(data: &Data, f: &mut BTreeMap<String, Finding>) {
    // Baseline vs experiment.
    let mut errs = Vec::new();
    for &s in &[3.0, 6.0, 9.0] {
        let k = s as i64;
        match data.baseline(Gpm, s) {
            Ok(o) => {
                f.insert(
                    format!("exp.peak.s3_{k}"),
                    Finding::value(o.peak_deviatoric_stress_mpa).note("GPM baseline"),
                );
                f.insert(
                    format!("exp.youngs.s3_{k}"),
                    Finding::value(o.youngs_modulus_gpa)
                        .note("GPM baseline; E = tangent at 50 % of peak"),
                );
                f.insert(
                    format!("exp.poisson.s3_{k}"),
                    Finding::value(o.poisson_ratio).note("GPM baseline, 40–60 % window"),
                );
                if let Some(p) = reference::value(&format!("exp.peak.s3_{k}")) {
                    errs.push((o.peak_deviatoric_stress_mpa - p).abs() / p);
                }
            }
            Err(e) => {
                for q in ["peak", "youngs", "poisson"] {
                    f.insert(
                        format!("exp.{q}.s3_{k}"),
                        Finding::new(Ours::Missing(e.clone())),
                    );
                }
            }
        }
    }
    let err_verdict = |v: f64| {
        if v <= 100.0 * VALUE_TOLERANCE {
            Verdict::Reproduced
        } else {
            Verdict::NotReproduced
        }
    };
    let err_note = "rockdem's own error against the experiment; reproduced when ≤ 10 %";
    if !errs.is_empty() {
        let m = 100.0 * errs.iter().sum::<f64>() / errs.len() as f64;
        f.insert(
            "model.gpm.mean_peak_error".into(),
            Finding::value(m)
                .verdict(err_verdict(m))
                .note(format!("{err_note}; over {} confinement(s)", errs.len())),
        );
    }
    let strains: Vec<String> = data
        .baseline_mpa(Gpm)
        .iter()
        .filter_map(|&s| {
            data.baseline(Gpm, s)
                .ok()
                .map(|o| format!("{} %", sig(100.0 * o.axial_strain_at_peak)))
        })
        .collect();
    f.insert(
        "model.gpm.mean_peak_strain_error".into(),
        Finding::new(Ours::Text(format!(
            "rockdem ε_peak: {}",
            strains.join(", ")
        )))
        .verdict(Verdict::NotComparable)
        .note("the experimental peak strains are only in Fig. 1, absent from the text"),
    );
    match data.mohr(Gpm) {
        Some(mc) => {
            let ce = reference::value("exp.cohesion").unwrap_or(f64::NAN);
            let pe = reference::value("exp.friction_angle").unwrap_or(f64::NAN);
            for id in ["exp.cohesion", "model.gpm.cohesion"] {
                f.insert(
                    id.into(),
                    Finding::value(mc.cohesion_mpa).note("GPM baseline Mohr–Coulomb fit"),
                );
            }
            for id in ["exp.friction_angle", "model.gpm.friction_angle"] {
                f.insert(
                    id.into(),
                    Finding::value(mc.friction_angle_deg).note("GPM baseline Mohr–Coulomb fit"),
                );
            }
            let e1 = 100.0 * (mc.cohesion_mpa - ce).abs() / ce;
            let e2 = 100.0 * (mc.friction_angle_deg - pe).abs() / pe;
            f.insert(
                "model.gpm.cohesion_error".into(),
                Finding::value(e1).verdict(err_verdict(e1)).note(err_note),
            );
            f.insert(
                "model.gpm.friction_angle_error".into(),
                Finding::value(e2).verdict(err_verdict(e2)).note(err_note),
            );
        }
        None => {
            for id in [
                "exp.cohesion",
                "model.gpm.cohesion",
                "exp.friction_angle",
                "model.gpm.friction_angle",
                "model.gpm.cohesion_error",
                "model.gpm.friction_angle_error",
            ] {
                f.insert(
                    id.into(),
                    Finding::new(Ours::Missing(
                        "needs GPM baseline peaks at two or more confinements".into(),
                    )),
                );
            }
        }
    }
}

/// Specimen sizes, the HPM radius, and whether the HPM is the stronger model.
fn specimens(data: &Data, f: &mut BTreeMap<String, Finding>) {
    // Specimen.
    if let Some(h) = data.specimen(Hpm) {
        f.insert(
            "model.hpm_radius".into(),
            Finding::value(h.mean_radius_mm).note("HPM specimen mean radius"),
        );
    }
    if let Some(g) = data.specimen(Gpm) {
        for (id, v) in [
            ("specimen.diameter", g.diameter_mm),
            ("specimen.height", g.height_mm),
        ] {
            f.insert(
                id.into(),
                Finding::value(v)
                    .verdict(Verdict::Input)
                    .note(format!("GPM specimen at scale {}", g.scale)),
            );
        }
    }
    // HPM vs GPM.
    let mut pairs = Vec::new();
    for s in data.baseline_mpa(Hpm) {
        if let (Ok(g), Ok(h)) = (data.baseline(Gpm, s), data.baseline(Hpm, s)) {
            pairs.push((
                format!("σ3 = {s}"),
                h.peak_deviatoric_stress_mpa / g.peak_deviatoric_stress_mpa,
            ));
        }
    }
    for sw in &data.plan.sweeps {
        let g = data.sweep(sw, Gpm).peak();
        let h = data.sweep(sw, Hpm).peak();
        for (k, (a, b)) in g.iter().zip(&h).enumerate() {
            if a.is_finite() && b.is_finite() && k > 0 {
                pairs.push((format!("{} = {}", sw.param.key(), sw.values[k]), b / a));
            }
        }
    }
    if !pairs.is_empty() {
        let stronger = pairs.iter().filter(|p| p.1 > 1.0).count();
        let mean = pairs.iter().map(|p| p.1).sum::<f64>() / pairs.len() as f64;
        f.insert(
            "hpm_vs_gpm".into(),
            Finding::new(Ours::Text(format!(
                "HPM stronger in {stronger} of {} paired runs (mean q_HPM/q_GPM = {:.3})",
                pairs.len(),
                mean
            )))
            .verdict(if 2 * stronger > pairs.len() {
                Verdict::Reproduced
            } else {
                Verdict::NotReproduced
            })
            .note("baseline and sweep runs of equal parameters; reproduced when HPM is stronger in most"),
        );
    }
}

/// The sweep entries of both models.
fn sweeps(data: &Data, f: &mut BTreeMap<String, Finding>) {
    // Sweeps.
    for sw in &data.plan.sweeps {
        let p = sw.param;
        let key = p.key();
        let (lo, hi) = (
            sw.values.iter().cloned().fold(f64::INFINITY, f64::min),
            sw.values.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        );
        f.insert(
            format!("sweep.{key}.range"),
            Finding::new(Ours::Text(format!(
                "{} to {} ({} values)",
                sig(lo),
                sig(hi),
                sw.values.len()
            )))
            .verdict(Verdict::Input),
        );
        for kind in [Gpm, Hpm] {
            let Some(d) = data.sweep_of(p, kind) else {
                continue;
            };
            let kk = kind_key(kind);
            let missing = if d.errors.is_empty() {
                String::new()
            } else {
                format!("{} run(s) missing: {}", d.errors.len(), d.errors.join("; "))
            };
            let mk = |y: Vec<f64>| Finding::sweep(d.x.clone(), y).note(missing.clone());
            let sweep_note = |n: &str| {
                format!(
                    "{} sweep at σ3 = {} MPa{}",
                    kind_upper(kind),
                    data.plan.sweep_confinement_mpa,
                    if n.is_empty() {
                        String::new()
                    } else {
                        format!("; {n}")
                    }
                )
            };
            match p {
                Param::EffectiveModulus => {
                    f.insert(
                        format!("sweep.emod.peak.{kk}"),
                        mk(d.peak()).not_comparable(
                            "the paper's value contradicts its own 22.22 MPa baseline (see reference note); trend compared",
                        ),
                    );
                    f.insert(
                        format!("sweep.emod.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("Ē* = E*")),
                    );
                    if kind == Gpm {
                        f.insert("sweep.emod.peak_strain".into(), mk(d.strain_pct()));
                    }
                }
                Param::StiffnessRatio => {
                    f.insert(
                        format!("sweep.kratio.peak.{kk}"),
                        mk(d.peak()).note(sweep_note("κ̄* = κ*")),
                    );
                    f.insert(
                        format!("sweep.kratio.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("κ̄* = κ*")),
                    );
                    let e = d.youngs();
                    if let Some(s) = sensitivity(&d.x, &e) {
                        f.insert(
                            format!("sweep.kratio.youngs_drop.{kk}"),
                            Finding::value(-100.0 * s).note("−S of E over the κ* sweep"),
                        );
                    }
                }
                Param::Friction => {
                    f.insert(
                        format!("sweep.fric.peak.{kk}"),
                        mk(d.peak()).note(sweep_note("")),
                    );
                    f.insert(
                        format!("sweep.fric.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("")),
                    );
                }
                Param::Cohesion => {
                    let sc = data
                        .plan
                        .base(kind)
                        .map(|b| b.material.bond_tensile_strength_mpa)
                        .unwrap_or(f64::NAN);
                    f.insert(
                        format!("sweep.coh.peak.{kk}"),
                        mk(d.peak()).note(sweep_note(&format!("σ̄c kept at {sc} MPa"))),
                    );
                    f.insert(
                        format!("sweep.coh.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("")),
                    );
                    if kind == Gpm {
                        let n: Vec<f64> = d
                            .runs
                            .iter()
                            .map(|r| r.map(|o| o.cracks() as f64).unwrap_or(f64::NAN))
                            .collect();
                        let crack_dir = direction(&d.x, &n)
                            .map(|x| format!("rockdem's total crack count is {}", x.words()))
                            .unwrap_or_default();
                        f.insert(
                            "sweep.coh.tensile_share.gpm".into(),
                            mk(d.tensile_pct()).note(crack_dir),
                        );
                        f.insert(
                            "sweep.coh.crack_density.gpm".into(),
                            mk(d.density()).not_comparable(
                                "the paper's per-mm³ values are implausible (more cracks than bonds); trend compared",
                            ),
                        );
                    }
                }
                Param::FrictionAngle => {
                    f.insert(
                        format!("sweep.fa.peak.{kk}"),
                        mk(d.peak()).note(sweep_note("paper's φ̄ range unknown; rockdem 10–50°")),
                    );
                    f.insert(
                        format!("sweep.fa.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("")),
                    );
                }
            }
        }
    }
}

/// The sensitivity rankings of the GPM (S over each swept range).
fn rankings(data: &Data, f: &mut BTreeMap<String, Finding>) {
    // Sensitivity rankings (GPM).
    let s_peak = sensitivities(data, Gpm, |d| d.peak());
    let s_strain = sensitivities(data, Gpm, |d| d.strain_pct());
    let fmt_s = |s: &[(String, f64)]| {
        s.iter()
            .map(|(n, v)| format!("{n} {:+.2}", v))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if s_peak.len() >= 2 {
        f.insert(
            "sensitivity.peak_ranking".into(),
            Finding::new(Ours::Ranking(ranking(&s_peak))).note(format!(
                "S = relative change of GPM peak over each swept range: {}",
                fmt_s(&s_peak)
            )),
        );
    }
    if s_strain.len() >= 2 {
        f.insert(
            "sensitivity.peak_strain_ranking".into(),
            Finding::new(Ours::Ranking(ranking(&s_strain)))
                .note(format!("S of GPM peak strain: {}", fmt_s(&s_strain))),
        );
    }
    let get = |n: &str| s_peak.iter().find(|p| p.0 == n).map(|p| p.1);
    if let (Some(c), Some(a)) = (get("cohesion"), get("friction_angle")) {
        f.insert(
            "sensitivity.cohesion_vs_friction_angle".into(),
            Finding::value(c / a).note(
                "ratio of S (relative change over each range); with the paper's own end values this metric gives 3.855/0.619 = 6.2",
            ),
        );
    }
}

/// The cyclic-saturation entries from the cohesion calibrations.
fn cyclic(data: &Data, f: &mut BTreeMap<String, Finding>) {
    // Cyclic saturation.
    if data.plan.cyclic.is_some() {
        let mut x = Vec::new();
        let mut ucs = Vec::new();
        let mut youngs = Vec::new();
        let mut notes = Vec::new();
        let mut residuals = Vec::new();
        for t in cyclic_targets() {
            let Some(c) = data.chosen_calibration(t.cycles) else {
                continue;
            };
            let o = data.calibration_outcome(c);
            x.push(t.cycles as f64);
            ucs.push(c.best().map(|p| p.ucs_mpa).unwrap_or(f64::NAN));
            youngs.push(o.map(|o| o.youngs_modulus_gpa).unwrap_or(f64::NAN));
            if let Some(r) = c.residual() {
                residuals.push(100.0 * r.abs());
            }
            notes.push(format!(
                "N = {}: {} → c̄ = {} MPa ({:?})",
                t.cycles,
                c.mode.words(),
                c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                c.search.status
            ));
        }
        if !x.is_empty() {
            let n = notes.join("; ");
            f.insert(
                "cyclic.peak".into(),
                Finding::sweep(x.clone(), ucs).note(format!("UCS of the calibrated run; {n}")),
            );
            f.insert(
                "cyclic.youngs".into(),
                Finding::sweep(x, youngs)
                    .note("E of the calibrated runs; c̄ does not set E in a bonded-particle model"),
            );
        }
        if !residuals.is_empty() {
            let m = residuals.iter().cloned().fold(0.0, f64::max);
            let tol = data
                .plan
                .cyclic
                .as_ref()
                .map(|c| c.tolerance)
                .unwrap_or(0.0);
            f.insert(
                "cyclic.fit_error".into(),
                Finding::value(m)
                    .verdict(if m <= 1.0 {
                        Verdict::Reproduced
                    } else {
                        Verdict::NotReproduced
                    })
                    .note(format!(
                        "largest calibration residual; tolerance used {} %",
                        100.0 * tol
                    )),
            );
        }
        f.insert(
            "cyclic.fit_form".into(),
            Finding::new(Ours::Text(
                "underdetermined: 2 data points (N = 0, 5) for 3 parameters; Table 2 absent".into(),
            ))
            .verdict(Verdict::NotComparable),
        );
    }
}

//! `rockdem compare MODEL.toml MEASURED`: where a model fails against measurements.
//!
//! For each measured confinement the model is run ([`crate::fit::evaluator::Evaluator`], cached) and
//! compared:
//! - **per phase of the measured curve** (RMSE of the deviatoric stress [MPa] and mean signed error,
//!   model − measured): initial/compaction (rising branch below 30 % of the measured peak), elastic
//!   (30–60 %), pre-peak (60 % to the peak), peak (the peak point), post-peak (after the peak);
//! - **per derived property**: peak, axial strain at peak, E50, ν (relative or absolute error;
//!   where a curve is measured, both sides are derived from the curves by the same procedure —
//!   secant E30 and ν30 — [`crate::fit::misfit::summaries_at`]);
//! - **across tests**: the slope of E against σ3 [GPa/MPa] (does the model's modulus rise with
//!   confinement like the data's?), and the Mohr–Coulomb c [MPa] and φ [°] of the peaks;
//! - **curve RMSE** and the misfit of [`crate::fit::misfit::misfit`];
//! - overlay plots (`compare_sigma3_<σ3>.svg`): measured and model curves with the residual shaded;
//! - a ranked list of the largest discrepancies in words.
//!
//! Outputs: `compare.md` (the report), `compare.json` (every number), the SVGs; each written via a
//! temporary file and rename.

use crate::error::Result;
use crate::fit::misfit::{Misfit, misfit};
use crate::lab::curve::{linear_fit, mohr_coulomb};
use crate::lab::measured::{MeasuredCurve, Measurements};
use crate::lab::simulate::ModelTest;
use crate::report::plot::{Plot, Series};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Error of one curve phase.
#[derive(Debug, Clone, Serialize)]
pub struct PhaseError {
    /// Phase name.
    pub phase: &'static str,
    /// Number of measured points in it.
    pub points: usize,
    /// RMSE of q [MPa].
    pub rmse_mpa: f64,
    /// Mean of model − measured q [MPa].
    pub mean_error_mpa: f64,
}

/// A property compared across the tests.
#[derive(Debug, Clone, Serialize)]
pub struct PropertyError {
    /// Property name with unit.
    pub property: String,
    /// Measured value.
    pub measured: f64,
    /// Model value.
    pub model: f64,
    /// Relative error (model − measured)/|measured| (absolute for ν and slopes, see `relative`).
    pub error: f64,
    /// True when `error` is relative.
    pub relative: bool,
}

/// The comparison of one model with one set of measurements.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Measurement set name.
    pub measured: String,
    /// Model name.
    pub model: String,
    /// Misfit terms.
    pub misfit: Misfit,
    /// Per test: σ3 and its phase errors (empty without a measured curve).
    pub phases: Vec<(f64, Vec<PhaseError>)>,
    /// Per-test and across-test property errors.
    pub properties: Vec<PropertyError>,
    /// Largest discrepancies, in words, largest first.
    pub discrepancies: Vec<String>,
}

fn phase_errors(curve: &MeasuredCurve, model: &ModelTest) -> Vec<PhaseError> {
    let pts = &curve.points;
    let (kpeak, peak) = pts
        .iter()
        .enumerate()
        .map(|(k, p)| (k, p.deviatoric_stress_mpa))
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    let phase_of = |k: usize| -> &'static str {
        let q = pts[k].deviatoric_stress_mpa;
        if k == kpeak {
            "peak"
        } else if k > kpeak {
            "post-peak"
        } else if q < 0.3 * peak {
            "initial/compaction"
        } else if q < 0.6 * peak {
            "elastic"
        } else {
            "pre-peak"
        }
    };
    [
        "initial/compaction",
        "elastic",
        "pre-peak",
        "peak",
        "post-peak",
    ]
    .into_iter()
    .map(|ph| {
        let errs: Vec<f64> = (0..pts.len())
            .filter(|&k| phase_of(k) == ph)
            .map(|k| model.stress_at(pts[k].axial_strain) - pts[k].deviatoric_stress_mpa)
            .collect();
        let n = errs.len().max(1) as f64;
        PhaseError {
            phase: ph,
            points: errs.len(),
            rmse_mpa: (errs.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            mean_error_mpa: errs.iter().sum::<f64>() / n,
        }
    })
    .collect()
}

/// Compare simulated tests with the measurements.
pub fn compare(measured: &Measurements, model_name: &str, model: &[ModelTest]) -> Comparison {
    let mis = misfit(measured, model);
    let mut phases = Vec::new();
    let mut props = Vec::new();
    for t in model {
        let s3 = t.confining_mpa;
        if let Some(c) = measured.curve_at(s3) {
            phases.push((s3, phase_errors(c, t)));
        }
        let Some((m, ms)) = crate::fit::misfit::summaries_at(measured, t) else {
            continue;
        };
        let nan = f64::NAN;
        let e_kind = if measured.curve_at(s3).is_some() {
            "E30 secant"
        } else {
            "E50 tangent"
        };
        let mut push = |name: String, meas: Option<f64>, modl: f64, relative: bool| {
            if let Some(v) = meas
                && modl.is_finite()
            {
                let error = if relative {
                    (modl - v) / v.abs()
                } else {
                    modl - v
                };
                props.push(PropertyError {
                    property: name,
                    measured: v,
                    model: modl,
                    error,
                    relative,
                });
            }
        };
        push(
            format!("peak deviatoric stress [MPa] at sigma3 = {s3} MPa"),
            m.peak_deviatoric_stress_mpa,
            ms.peak_deviatoric_stress_mpa.unwrap_or(nan),
            true,
        );
        push(
            format!("axial strain at peak [-] at sigma3 = {s3} MPa"),
            m.axial_strain_at_peak,
            ms.axial_strain_at_peak.unwrap_or(nan),
            true,
        );
        push(
            format!("Young's modulus ({e_kind}) [GPa] at sigma3 = {s3} MPa"),
            m.youngs_modulus_gpa,
            ms.youngs_modulus_gpa.unwrap_or(nan),
            true,
        );
        push(
            format!("Poisson's ratio [-] at sigma3 = {s3} MPa"),
            m.poisson_ratio,
            ms.poisson_ratio.unwrap_or(nan),
            false,
        );
        if let Some((lab, model)) = measured.curve_at(s3).and_then(|c| {
            crate::fit::misfit::tensile_fractions(t, crate::fit::misfit::up_to_peak(c))
        }) {
            push(
                format!("tensile fraction of the cracks up to the peak [-] at sigma3 = {s3} MPa"),
                Some(lab),
                model.unwrap_or(nan),
                false,
            );
        }
        for (k, lab) in measured
            .curve_at(s3)
            .map_or(&[][..], |c| &c.loops[..])
            .iter()
            .enumerate()
        {
            push(
                format!(
                    "unloading modulus (loop at axial strain {:.4}) [GPa] at sigma3 = {s3} MPa",
                    lab.top_strain
                ),
                Some(lab.unloading_modulus_gpa),
                t.loops.get(k).map_or(nan, |l| l.unloading_modulus_gpa),
                true,
            );
        }
    }
    // Across tests: E-vs-σ3 slope and Mohr–Coulomb.
    let pairs: Vec<(f64, f64, f64, f64, f64)> = model
        .iter()
        .filter_map(|t| {
            let (m, ms) = crate::fit::misfit::summaries_at(measured, t)?;
            let nan = f64::NAN;
            Some((
                t.confining_mpa,
                m.youngs_modulus_gpa.unwrap_or(nan),
                ms.youngs_modulus_gpa.unwrap_or(nan),
                m.peak_deviatoric_stress_mpa.unwrap_or(nan),
                ms.peak_deviatoric_stress_mpa.unwrap_or(nan),
            ))
        })
        .collect();
    let fit = |xs: &[f64], ys: &[f64]| -> Option<f64> {
        let ok: Vec<(f64, f64)> = xs
            .iter()
            .zip(ys)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| (*x, *y))
            .collect();
        if ok.len() < 2 {
            return None;
        }
        let (x, y): (Vec<f64>, Vec<f64>) = ok.into_iter().unzip();
        linear_fit(&x, &y).map(|(slope, _)| slope)
    };
    let s3: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let em: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    let es: Vec<f64> = pairs.iter().map(|p| p.2).collect();
    if let (Some(a), Some(b)) = (fit(&s3, &em), fit(&s3, &es)) {
        props.push(PropertyError {
            property: "slope of E vs sigma3 [GPa/MPa]".into(),
            measured: a,
            model: b,
            error: b - a,
            relative: false,
        });
    }
    let s1 = |k: usize| -> Vec<f64> {
        pairs
            .iter()
            .map(|p| p.0 + if k == 0 { p.3 } else { p.4 })
            .collect()
    };
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    if pairs.len() >= 2
        && finite(&s1(0))
        && finite(&s1(1))
        && let (Some(a), Some(b)) = (mohr_coulomb(&s3, &s1(0)), mohr_coulomb(&s3, &s1(1)))
    {
        props.push(PropertyError {
            property: "Mohr-Coulomb cohesion c [MPa]".into(),
            measured: a.cohesion_mpa,
            model: b.cohesion_mpa,
            error: (b.cohesion_mpa - a.cohesion_mpa) / a.cohesion_mpa.abs(),
            relative: true,
        });
        props.push(PropertyError {
            property: "Mohr-Coulomb friction angle phi [deg]".into(),
            measured: a.friction_angle_deg,
            model: b.friction_angle_deg,
            error: b.friction_angle_deg - a.friction_angle_deg,
            relative: false,
        });
    }
    let discrepancies = rank_discrepancies(&props, &phases);
    Comparison {
        measured: measured.name.clone(),
        model: model_name.to_string(),
        misfit: mis,
        phases,
        properties: props,
        discrepancies,
    }
}

/// How bad an error is, on one scale: relative errors as they are, ν per 0.1, φ per 10°, the E-σ3
/// slope relative to the measured slope (or per 0.1 GPa/MPa when the measured one is ~0).
fn severity(p: &PropertyError) -> f64 {
    if p.relative {
        p.error.abs()
    } else if p.property.starts_with("Poisson") {
        p.error.abs() / 0.1
    } else if p.property.starts_with("tensile fraction") {
        p.error.abs() / crate::fit::misfit::TENSILE_FRACTION_SCALE
    } else if p.property.contains("phi") {
        p.error.abs() / 10.0
    } else {
        p.error.abs() / p.measured.abs().max(0.1)
    }
}

fn rank_discrepancies(props: &[PropertyError], phases: &[(f64, Vec<PhaseError>)]) -> Vec<String> {
    let mut items: Vec<(f64, String)> = props
        .iter()
        .map(|p| {
            let text = if p.property.starts_with("slope of E") {
                let trend = |s: f64| {
                    if s > 0.02 {
                        "rises"
                    } else if s < -0.02 {
                        "falls"
                    } else {
                        "stays flat"
                    }
                };
                format!(
                    "E {} with sigma3 in the data ({:+.3} GPa/MPa) but {} in the model ({:+.3} GPa/MPa)",
                    trend(p.measured),
                    p.measured,
                    trend(p.model),
                    p.model
                )
            } else if p.relative {
                format!(
                    "{} is {:.0} % too {} (model {:.4}, measured {:.4})",
                    p.property,
                    100.0 * p.error.abs(),
                    if p.error > 0.0 { "high" } else { "low" },
                    p.model,
                    p.measured
                )
            } else {
                format!(
                    "{} is off by {:+.3} (model {:.4}, measured {:.4})",
                    p.property, p.error, p.model, p.measured
                )
            };
            (severity(p), text)
        })
        .collect();
    for (s3, ph) in phases {
        let peak_rmse = ph.iter().map(|p| p.rmse_mpa).fold(0.0, f64::max);
        if let Some(worst) = ph
            .iter()
            .filter(|p| p.points > 0)
            .max_by(|a, b| a.rmse_mpa.total_cmp(&b.rmse_mpa))
            && peak_rmse > 0.0
        {
            items.push((
                0.0,
                format!(
                    "at sigma3 = {s3} MPa the curve misfits most in the {} phase (RMSE {:.2} MPa, model {} on average)",
                    worst.phase,
                    worst.rmse_mpa,
                    if worst.mean_error_mpa > 0.0 { "above" } else { "below" }
                ),
            ));
        }
    }
    items.sort_by(|a, b| b.0.total_cmp(&a.0));
    items.into_iter().map(|(_, t)| t).take(8).collect()
}

/// Overlay of measured and model curves with the residual shaded (one SVG per σ3).
pub fn overlay_plot(curve: &MeasuredCurve, model: &ModelTest) -> Plot {
    let meas: Vec<(f64, f64)> = curve
        .points
        .iter()
        .map(|p| (100.0 * p.axial_strain, p.deviatoric_stress_mpa))
        .collect();
    let modl: Vec<(f64, f64)> = model
        .curve
        .iter()
        .map(|p| (100.0 * p.axial_strain, p.deviatoric_stress_mpa))
        .collect();
    // Residual band: closed polygon measured → model (back) at the measured strains.
    let mut band: Vec<(f64, f64)> = meas.clone();
    band.extend(
        curve
            .points
            .iter()
            .rev()
            .map(|p| (100.0 * p.axial_strain, model.stress_at(p.axial_strain))),
    );
    band.push(meas[0]);
    Plot::new(
        format!("sigma3 = {} MPa: model vs measured", curve.confining_mpa),
        "axial strain [%]",
        "deviatoric stress [MPa]",
    )
    .with(
        Series::line("residual (model - measured)", band)
            .color("#f4a582")
            .dashed(),
    )
    .with(Series::line_markers("measured", meas).color("#000000"))
    .with(Series::line("model", modl).color("#2166ac"))
    .from_zero()
}

/// Markdown report of a comparison.
pub fn format_markdown(c: &Comparison, runs_used: usize, cache_hits: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# rockdem compare: {} vs {}\n", c.model, c.measured);
    let _ = writeln!(
        s,
        "Misfit {:.4} (root-mean-square of the relative errors; {} run(s) simulated, {} from cache).\n",
        c.misfit.total, runs_used, cache_hits
    );
    let _ = writeln!(s, "## Largest discrepancies\n");
    for (k, d) in c.discrepancies.iter().enumerate() {
        let _ = writeln!(s, "{}. {d}", k + 1);
    }
    let _ = writeln!(
        s,
        "\n## Properties\n\n| property | measured | model | error |\n|---|---|---|---|"
    );
    for p in &c.properties {
        let e = if p.relative {
            format!("{:+.1} %", 100.0 * p.error)
        } else {
            format!("{:+.4}", p.error)
        };
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.4} | {e} |",
            p.property, p.measured, p.model
        );
    }
    if !c.phases.is_empty() {
        let _ = writeln!(
            s,
            "\n## Curve phases (RMSE of q [MPa], mean model − measured)\n\n| sigma3 MPa | phase | points | RMSE | mean error |\n|---|---|---|---|---|"
        );
        for (s3, ph) in &c.phases {
            for p in ph.iter().filter(|p| p.points > 0) {
                let _ = writeln!(
                    s,
                    "| {s3} | {} | {} | {:.3} | {:+.3} |",
                    p.phase, p.points, p.rmse_mpa, p.mean_error_mpa
                );
            }
        }
        let _ = writeln!(s);
        for (s3, _) in &c.phases {
            let _ = writeln!(s, "![sigma3 = {s3} MPa]({})", overlay_file_name(*s3));
        }
    }
    s
}

/// File name of the overlay plot at σ3.
pub fn overlay_file_name(sigma3: f64) -> String {
    format!("compare_sigma3_{sigma3}.svg")
}

/// Write `compare.md`, `compare.json` and the overlays into `out`. Returns the report path.
pub fn write_outputs(
    out: &Path,
    c: &Comparison,
    measured: &Measurements,
    model: &[ModelTest],
    runs_used: usize,
    cache_hits: usize,
) -> Result<PathBuf> {
    std::fs::create_dir_all(out)?;
    for t in model {
        if let Some(curve) = measured.curve_at(t.confining_mpa) {
            overlay_plot(curve, t).write(&out.join(overlay_file_name(t.confining_mpa)))?;
        }
    }
    crate::lab::specimen::write_atomic(
        &out.join("compare.json"),
        serde_json::to_string_pretty(c)?.as_bytes(),
    )?;
    let md = out.join("compare.md");
    crate::lab::specimen::write_atomic(&md, format_markdown(c, runs_used, cache_hits).as_bytes())?;
    Ok(md)
}

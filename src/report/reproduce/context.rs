//! The numbers of each report section, computed and formatted (with [`sig`] and the report's
//! fixed formats) into plain structs that the templates lay out; the figures are written on the
//! way, in the order the report shows them.

use super::differences::{Differences, differences, summary};
use super::figures::{self, Figures};
use super::{
    Data, FLAT_CHANGE, FRICTION_ANGLE_RANGE_DEG, Form, Mode, Outcome, Param, Plan, Row, SHAPE_R2,
    SweepData, SweepPlan, TensileMode, TrendFit, VALUE_TOLERANCE, base_config, best_fit, fit_trend,
    judge_trend, kind_key, kind_upper, ranking, sensitivities, sig,
};
use crate::error::Result;
use crate::lab::genesis::SpecimenKind;
use crate::lab::reference;
use serde::Serialize;
use std::collections::BTreeMap;

/// Table rows: one list of cells per row.
type Cells = Vec<Vec<String>>;

/// Everything `report.md` shows.
#[derive(Debug, Serialize)]
pub(super) struct Report {
    quick: bool,
    gathered: bool,
    version: &'static str,
    runs: usize,
    failed: usize,
    wall_clock_s: String,
    verdict_counts: Vec<String>,
    setup: Setup,
    baseline: Baseline,
    sweep_confinement: String,
    sweeps: Vec<Sweep>,
    sensitivity: Sensitivity,
    cracks: Cracks,
    cyclic: Option<Cyclic>,
    summary: Cells,
    differences: Differences,
    flags: String,
}

/// The report of `data` (its table `rows`), writing the figures into `figs`.
pub(super) fn report(
    data: &Data,
    rows: &[Row],
    wall_clock_s: f64,
    figs: &mut Figures,
) -> Result<Report> {
    let n_ok = data.records.values().filter(|r| r.result.is_ok()).count();
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for r in rows {
        *counts.entry(r.verdict.words()).or_default() += 1;
    }
    Ok(Report {
        quick: data.plan.quick,
        gathered: data.mode == Mode::Gather,
        version: env!("CARGO_PKG_VERSION"),
        runs: data.records.len(),
        failed: data.records.len() - n_ok,
        wall_clock_s: format!("{wall_clock_s:.0}"),
        verdict_counts: counts.iter().map(|(k, v)| format!("{v} {k}")).collect(),
        setup: setup(data),
        baseline: baseline(data, figs)?,
        sweep_confinement: data.plan.sweep_confinement_mpa.to_string(),
        sweeps: data
            .plan
            .sweeps
            .iter()
            .map(|sw| sweep(data, sw, figs))
            .collect::<Result<_>>()?,
        sensitivity: sensitivity(data, figs)?,
        cracks: cracks(data, figs)?,
        cyclic: cyclic(data, figs)?,
        summary: summary(rows),
        differences: differences(data, rows),
        flags: command_flags(&data.plan),
    })
}

/// Where the loading rate of a report comes from: the shipped config, or `--rate`.
pub(super) fn rate_provenance(rate_per_s: f64) -> String {
    let shipped = base_config(crate::lab::study::DEFAULT_CONFIG, "configs/gpm-paper.toml")
        .test
        .axial_strain_rate_per_s;
    if rate_per_s == shipped {
        " as configured".into()
    } else {
        format!(
            " (set with `--rate`; the shipped configs load at {} /s, and docs/benchmarks.md, \"Loading rate\", gives the rate effect)",
            sig(shipped)
        )
    }
}

/// The `rockdem reproduce` flags that give `plan` (`--quick` and any override of its scale,
/// points per sweep or loading rate), so the report names the command that made it.
pub(super) fn command_flags(plan: &Plan) -> String {
    let mode = if plan.quick {
        Plan::quick()
    } else {
        Plan::full()
    };
    let mut f = String::new();
    if plan.quick {
        f.push_str(" --quick");
    }
    if plan.gpm.specimen.scale != mode.gpm.specimen.scale {
        f.push_str(&format!(" --scale {}", sig(plan.gpm.specimen.scale)));
    }
    let points = |p: &Plan| p.sweeps.first().map(|s| s.values.len());
    if points(plan) != points(&mode) {
        f.push_str(&format!(" --points {}", points(plan).unwrap_or(0)));
    }
    let rate = plan.gpm.test.axial_strain_rate_per_s;
    if rate != mode.gpm.test.axial_strain_rate_per_s {
        f.push_str(&format!(" --rate {}", sig(rate)));
    }
    f
}

fn dash() -> String {
    "—".into()
}

pub(super) fn pct(e: Option<f64>) -> String {
    e.map(|v| format!("{:+.1} %", 100.0 * v))
        .unwrap_or_else(dash)
}

fn fit_cell(f: Option<TrendFit>) -> String {
    f.map(|f| format!("{} (R² {:.3})", f.equation(), f.r2))
        .unwrap_or_else(dash)
}

fn peak_confirmed(o: &Outcome) -> String {
    if o.peak_confirmed {
        "yes".into()
    } else {
        format!("no ({})", o.stop_reason)
    }
}

/// " (part)" after an id, or nothing.
pub(super) fn part(r: &Row) -> String {
    if r.part.is_empty() {
        String::new()
    } else {
        format!(" ({})", r.part)
    }
}

// ------------------------------------------------------------------------------------------------
// 1 Set-up

#[derive(Debug, Serialize)]
struct Setup {
    specimens: Cells,
    material: Material,
    rate: String,
    rate_provenance: String,
    max_strain: String,
    ucs_max_strain: String,
    quasi_static: Option<QuasiStatic>,
    sweep_confinement: String,
    friction_angle_range: [String; 2],
    flat_change_pct: String,
    shape_r2: String,
    tolerance_pct: String,
    quick: Option<QuickMode>,
}

/// Baseline micro-parameters.
#[derive(Debug, Serialize)]
struct Material {
    contact_modulus: String,
    bond_modulus: String,
    stiffness_ratio: String,
    friction: String,
    cohesion: String,
    tensile_strength: String,
    friction_angle: String,
    radius_multiplier: String,
    bond_gap: String,
    moment_factor: String,
    density: String,
}

#[derive(Debug, Serialize)]
struct QuasiStatic {
    runs: usize,
    ufr: String,
    inertial: String,
}

#[derive(Debug, Serialize)]
struct QuickMode {
    scale: String,
    points: usize,
    hpm_baseline: String,
    tolerance_pct: String,
    max_runs: usize,
}

fn setup(data: &Data) -> Setup {
    let plan = &data.plan;
    let m = &plan.gpm.material;
    let specimens = data
        .specimens
        .iter()
        .map(|s| {
            vec![
                kind_upper(s.kind).to_string(),
                format!("{:.2} × {:.2}", s.diameter_mm, s.height_mm),
                sig(s.scale),
                s.particles.to_string(),
                s.bonds.to_string(),
                format!("{:.3}", s.porosity),
                format!("{:.3}", s.mean_radius_mm),
            ]
        })
        .collect();
    let ok: Vec<&Outcome> = data
        .records
        .values()
        .filter_map(|r| r.result.as_ref().ok())
        .collect();
    let max_of = |f: fn(&Outcome) -> f64| {
        ok.iter()
            .map(|o| f(o))
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
    };
    let quasi_static = (!ok.is_empty()).then(|| QuasiStatic {
        runs: ok.len(),
        ufr: format!("{:.1e}", max_of(|o| o.unbalanced_force_ratio_mean_prepeak)),
        inertial: format!("{:.1e}", max_of(|o| o.inertial_number)),
    });
    let quick = plan.quick.then(|| QuickMode {
        scale: sig(plan.gpm.specimen.scale),
        points: plan.sweeps.first().map(|s| s.values.len()).unwrap_or(0),
        hpm_baseline: plan
            .hpm_baseline_mpa
            .iter()
            .map(|v| sig(*v))
            .collect::<Vec<_>>()
            .join(", "),
        tolerance_pct: format!(
            "{:.0}",
            100.0 * plan.cyclic.as_ref().map(|c| c.tolerance).unwrap_or(0.0)
        ),
        max_runs: plan.cyclic.as_ref().map(|c| c.max_runs).unwrap_or(0),
    });
    Setup {
        specimens,
        material: Material {
            contact_modulus: sig(m.contact_modulus_gpa),
            bond_modulus: sig(m.bond_modulus_gpa),
            stiffness_ratio: sig(m.contact_stiffness_ratio),
            friction: sig(m.friction),
            cohesion: sig(m.bond_cohesion_mpa),
            tensile_strength: sig(m.bond_tensile_strength_mpa),
            friction_angle: sig(m.bond_friction_angle_deg),
            radius_multiplier: sig(m.bond_radius_multiplier),
            bond_gap: sig(plan.gpm.specimen.bond_gap_mm),
            moment_factor: sig(m.moment_contribution_factor),
            density: sig(m.density_kg_m3),
        },
        rate: sig(plan.gpm.test.axial_strain_rate_per_s),
        rate_provenance: rate_provenance(plan.gpm.test.axial_strain_rate_per_s),
        max_strain: sig(plan.max_axial_strain),
        ucs_max_strain: sig(plan.ucs_max_axial_strain),
        quasi_static,
        sweep_confinement: plan.sweep_confinement_mpa.to_string(),
        friction_angle_range: [
            FRICTION_ANGLE_RANGE_DEG.0.to_string(),
            FRICTION_ANGLE_RANGE_DEG.1.to_string(),
        ],
        flat_change_pct: format!("{:.0}", 100.0 * FLAT_CHANGE),
        shape_r2: SHAPE_R2.to_string(),
        tolerance_pct: format!("{:.0}", 100.0 * VALUE_TOLERANCE),
        quick,
    }
}

// ------------------------------------------------------------------------------------------------
// 2 Baseline

#[derive(Debug, Serialize)]
struct Baseline {
    runs: Cells,
    mohr: Cells,
    curves: Vec<ModelFigure>,
    mohr_figure: Option<String>,
}

/// A figure of one model.
#[derive(Debug, Serialize)]
struct ModelFigure {
    model: &'static str,
    path: String,
}

/// A figure with its title.
#[derive(Debug, Serialize)]
struct TitledFigure {
    title: String,
    path: String,
}

fn baseline_row(kind: SpecimenKind, s: f64, o: &Outcome) -> Vec<String> {
    let paper = crate::lab::study::paper_experiment(s);
    vec![
        kind_upper(kind).into(),
        sig(s),
        sig(o.peak_deviatoric_stress_mpa),
        paper.map(|p| sig(p.0)).unwrap_or_default(),
        sig(100.0 * o.axial_strain_at_peak),
        sig(o.youngs_modulus_gpa),
        paper.map(|p| sig(p.1)).unwrap_or_default(),
        sig(o.poisson_ratio),
        paper.map(|p| sig(p.2)).unwrap_or_default(),
        format!("{}/{}", o.cracks_tensile, o.cracks_shear),
        o.cracks_during_consolidation.to_string(),
        peak_confirmed(o),
        format!("{:.1e}", o.unbalanced_force_ratio_mean_prepeak),
        format!("{:.1e}", o.inertial_number),
        format!("{:.0}", o.wall_clock_s),
    ]
}

fn baseline(data: &Data, figs: &mut Figures) -> Result<Baseline> {
    let kinds = data.plan.kinds();
    let mut runs = Vec::new();
    for &kind in &kinds {
        for s in data.baseline_mpa(kind) {
            runs.push(match data.baseline(kind, s) {
                Ok(o) => baseline_row(kind, s, o),
                Err(e) => vec![kind_upper(kind).into(), sig(s), format!("— ({e})")],
            });
        }
    }
    let mut mohr: Cells = kinds
        .iter()
        .filter_map(|&kind| {
            data.mohr(kind).map(|mc| {
                vec![
                    format!("rockdem {}", kind_upper(kind)),
                    sig(mc.cohesion_mpa),
                    sig(mc.friction_angle_deg),
                    format!(
                        "σ1 = {} + {}·σ3 (rms {} MPa)",
                        sig(mc.intercept_mpa),
                        sig(mc.slope),
                        sig(mc.rms_residual_mpa)
                    ),
                ]
            })
        })
        .collect();
    for (who, c, phi) in [
        ("paper experiment", "2.30", "41.62"),
        ("paper GPM", "2.23", "41.84"),
    ] {
        mohr.push(vec![who.into(), c.into(), phi.into(), String::new()]);
    }
    let mut curves = Vec::new();
    for &kind in &kinds {
        let name = format!("baseline_{}_curves.svg", kind_key(kind));
        if let Some(path) = figs.put_some(&name, figures::baseline_curves(data, kind))? {
            curves.push(ModelFigure {
                model: kind_upper(kind),
                path,
            });
        }
    }
    let mohr_figure = match data.mohr(SpecimenKind::Gpm) {
        Some(mc) => Some(figs.put("baseline_mohr.svg", &figures::mohr_circles(data, &mc))?),
        None => None,
    };
    Ok(Baseline {
        runs,
        mohr,
        curves,
        mohr_figure,
    })
}

// ------------------------------------------------------------------------------------------------
// 3 Sweeps

#[derive(Debug, Serialize)]
struct Sweep {
    number: usize,
    name: &'static str,
    section: &'static str,
    key: &'static str,
    path: &'static str,
    also: Vec<&'static str>,
    values: String,
    emod_low: Option<String>,
    runs: Cells,
    fits: Cells,
    curves: Vec<ModelFigure>,
    trends: Vec<TitledFigure>,
}

/// Paper's trend for a quantity of a sweep: (trend, from, to) from the reference, with the peak
/// strain trends of the §4 summary text (E*: logarithmic decrease; others: positive linear).
fn paper_trend(
    p: Param,
    quantity: &str,
    kind: SpecimenKind,
) -> Option<(String, Option<f64>, Option<f64>)> {
    if quantity == "strain" {
        return Some(match p {
            Param::EffectiveModulus => ("logarithmic_decrease".into(), None, None),
            _ => ("linear".into(), None, None),
        });
    }
    let e = reference::get(&format!("sweep.{}.{quantity}.{}", p.key(), kind_key(kind)))?;
    Some((e.trend?, e.from, e.to))
}

fn sweep_run_rows(d: &SweepData) -> Cells {
    d.x.iter()
        .zip(&d.runs)
        .map(|(x, r)| match r {
            Some(o) => vec![
                kind_upper(d.kind).into(),
                sig(*x),
                sig(o.peak_deviatoric_stress_mpa),
                sig(100.0 * o.axial_strain_at_peak),
                sig(o.youngs_modulus_gpa),
                sig(o.poisson_ratio),
                format!("{}/{}", o.cracks_tensile, o.cracks_shear),
                sig(o.tensile_percent()),
                peak_confirmed(o),
            ],
            None => vec![kind_upper(d.kind).into(), sig(*x), "— (missing)".into()],
        })
        .collect()
}

fn sweep_fit_rows(p: Param, d: &SweepData) -> Cells {
    [
        ("peak", "q_peak", d.peak()),
        ("youngs", "E", d.youngs()),
        ("strain", "ε_peak", d.strain_pct()),
    ]
    .into_iter()
    .map(|(q, label, y)| {
        let (stated, verdict) = match paper_trend(p, q, d.kind) {
            Some((t, a, b)) => {
                let j = judge_trend(&t, a, b, &d.x, &y);
                (
                    t.replace('_', " "),
                    format!("{} — {}", j.verdict.words(), j.text),
                )
            }
            None => (dash(), dash()),
        };
        vec![
            format!("{label} {}", kind_upper(d.kind)),
            fit_cell(fit_trend(Form::Linear, &d.x, &y)),
            fit_cell(fit_trend(Form::Power, &d.x, &y)),
            best_fit(&d.x, &y)
                .map(|b| format!("{:?}", b.form))
                .unwrap_or_else(dash),
            stated,
            verdict,
        ]
    })
    .collect()
}

fn sweep(data: &Data, sw: &SweepPlan, figs: &mut Figures) -> Result<Sweep> {
    let p = sw.param;
    let (path, also) = p.keys().split_first().expect("a parameter sets a key");
    let datas: Vec<SweepData> = data
        .plan
        .kinds()
        .into_iter()
        .map(|k| data.sweep(sw, k))
        .filter(|d| !d.x.is_empty())
        .collect();
    let mut curves = Vec::new();
    for d in &datas {
        let name = format!("sweep_{}_{}_curves.svg", p.key(), kind_key(d.kind));
        if let Some(path) = figs.put_some(&name, figures::sweep_curves(p, d))? {
            curves.push(ModelFigure {
                model: kind_upper(d.kind),
                path,
            });
        }
    }
    let mut trends = Vec::new();
    for (q, ylabel, title) in [
        ("peak", "peak deviatoric stress [MPa]", "peak strength"),
        ("youngs", "Young's modulus E [GPa]", "Young's modulus"),
        ("strain", "axial strain at peak [%]", "peak strain"),
    ] {
        let plot = figures::sweep_quantity(p, &datas, q, ylabel, title);
        if let Some(path) = figs.put_some(&format!("sweep_{}_{q}.svg", p.key()), plot)? {
            trends.push(TitledFigure {
                title: title.into(),
                path,
            });
        }
    }
    Ok(Sweep {
        number: 1 + Param::ALL.iter().position(|&q| q == p).unwrap_or(0),
        name: p.name(),
        section: p.section(),
        key: p.key(),
        path,
        also: also.to_vec(),
        values: format!("{:?}", sw.values),
        emod_low: (p == Param::EffectiveModulus)
            .then(|| Param::EffectiveModulus.range().0.to_string()),
        runs: datas.iter().flat_map(sweep_run_rows).collect(),
        fits: datas.iter().flat_map(|d| sweep_fit_rows(p, d)).collect(),
        curves,
        trends,
    })
}

// ------------------------------------------------------------------------------------------------
// 4 Sensitivity, 5 Cracks

#[derive(Debug, Serialize)]
struct Sensitivity {
    rows: Cells,
    figure: Option<String>,
}

fn sensitivity(data: &Data, figs: &mut Figures) -> Result<Sensitivity> {
    let mut rows = Vec::new();
    for kind in data.plan.kinds() {
        let sp = sensitivities(data, kind, |d| d.peak());
        let ss = sensitivities(data, kind, |d| d.strain_pct());
        let se = sensitivities(data, kind, |d| d.youngs());
        for (n, v) in &sp {
            let g = |s: &[(String, f64)]| {
                s.iter()
                    .find(|p| &p.0 == n)
                    .map(|p| format!("{:+.3}", p.1))
                    .unwrap_or_else(dash)
            };
            rows.push(vec![
                kind_upper(kind).into(),
                n.clone(),
                format!("{v:+.3}"),
                g(&ss),
                g(&se),
            ]);
        }
        if !sp.is_empty() {
            rows.push(vec![
                kind_upper(kind).into(),
                "**ranking**".into(),
                ranking(&sp).join(" > "),
                ranking(&ss).join(" > "),
                ranking(&se).join(" > "),
            ]);
        }
    }
    let figure = figs.put_some("sensitivity_peak.svg", figures::sensitivity_peak(data))?;
    Ok(Sensitivity { rows, figure })
}

#[derive(Debug, Serialize)]
struct Cracks {
    rows: Cells,
    figures: Vec<TitledFigure>,
    counts: Option<String>,
}

fn cracks(data: &Data, figs: &mut Figures) -> Result<Cracks> {
    let coh: Vec<SweepData> = data
        .plan
        .kinds()
        .into_iter()
        .filter_map(|k| data.sweep_of(Param::Cohesion, k))
        .collect();
    let mut rows = Vec::new();
    for d in &coh {
        for (x, o) in d.x.iter().zip(&d.runs) {
            if let Some(o) = o {
                rows.push(vec![
                    kind_upper(d.kind).into(),
                    sig(*x),
                    o.cracks_tensile.to_string(),
                    o.cracks_shear.to_string(),
                    o.cracks().to_string(),
                    sig(o.tensile_percent()),
                    sig(o.crack_density_per_mm3),
                ]);
            }
        }
    }
    let mut out = Cracks {
        rows,
        figures: Vec::new(),
        counts: None,
    };
    if out.rows.is_empty() {
        return Ok(out);
    }
    for (name, title, ylabel, density, paper) in [
        (
            "cracks_tensile_share.svg",
            "Tensile share of cracks vs c̄",
            "tensile cracks / all cracks [%]",
            false,
            (7.55, 40.63),
        ),
        (
            "cracks_density.svg",
            "Crack density vs c̄",
            "cracks per specimen volume [1/mm³]",
            true,
            (2.96, 1.71),
        ),
    ] {
        let plot = figures::cracks_vs_cohesion(&coh, title, ylabel, density, paper);
        out.figures.push(TitledFigure {
            title: title.into(),
            path: figs.put(name, &plot)?,
        });
    }
    if let Some(d) = coh.iter().find(|d| d.kind == SpecimenKind::Gpm) {
        out.counts = Some(figs.put("cracks_counts.svg", &figures::crack_counts(d))?);
    }
    Ok(out)
}

// ------------------------------------------------------------------------------------------------
// 6 Cyclic saturation

#[derive(Debug, Serialize)]
struct Cyclic {
    tolerance_pct: String,
    max_runs: usize,
    rows: Cells,
    said: Vec<String>,
    calibration_figure: String,
    curves_figure: Option<String>,
    family_figure: String,
}

fn cyclic(data: &Data, figs: &mut Figures) -> Result<Option<Cyclic>> {
    let Some(cp) = &data.plan.cyclic else {
        return Ok(None);
    };
    let rows = data
        .calibrations
        .iter()
        .map(|c| {
            let o = data.calibration_outcome(c);
            vec![
                c.target.cycles.to_string(),
                sig(c.target.ucs_mpa),
                c.mode.words().into(),
                format!("{:?}", c.search.status),
                c.cohesion().map(sig).unwrap_or_else(dash),
                c.best()
                    .map(|p| format!("{} (c̄ = {})", sig(p.ucs_mpa), sig(p.cohesion_mpa)))
                    .unwrap_or_else(dash),
                pct(c.residual()),
                o.map(|o| sig(o.youngs_modulus_gpa)).unwrap_or_else(dash),
                sig(c.target.youngs_gpa),
                c.search
                    .points
                    .iter()
                    .map(|p| format!("{}→{}", sig(p.cohesion_mpa), sig(p.ucs_mpa)))
                    .collect::<Vec<_>>()
                    .join(", "),
            ]
        })
        .collect();
    let calibration_figure = figs.put(
        "cyclic_calibration.svg",
        &figures::cyclic_calibration(&data.calibrations),
    )?;
    let curves_figure = figs.put_some("cyclic_curves.svg", figures::cyclic_curves(data))?;
    let family_figure = figs.put("cyclic_family.svg", &figures::cyclic_family())?;
    Ok(Some(Cyclic {
        tolerance_pct: format!("{:.0}", 100.0 * cp.tolerance),
        max_runs: cp.max_runs,
        rows,
        said: calibrated_cohesions(data),
        calibration_figure,
        curves_figure,
        family_figure,
    }))
}

/// c̄ at N = 0 and N = 5 of each tensile mode, as far as calibrated.
fn calibrated_cohesions(data: &Data) -> Vec<String> {
    let mut said = Vec::new();
    for mode in TensileMode::ALL {
        let at = |n: u32| {
            data.calibrations
                .iter()
                .find(|c| c.mode == mode && c.target.cycles == n)
                .and_then(|c| c.cohesion())
        };
        match (at(0), at(5)) {
            (Some(a), Some(b)) => said.push(format!(
                "{}: c̄(N=0) = {} MPa, c̄(N=5) = {} MPa, ratio {:.2}",
                mode.words(),
                sig(a),
                sig(b),
                b / a
            )),
            (Some(a), None) => said.push(format!(
                "{}: c̄(N=0) = {} MPa; N = 5 not reached",
                mode.words(),
                sig(a)
            )),
            (None, Some(b)) => said.push(format!(
                "{}: c̄(N=5) = {} MPa; N = 0 not reached",
                mode.words(),
                sig(b)
            )),
            _ => {}
        }
    }
    said
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The report names the command that made it, overrides included.
    #[test]
    fn report_command_names_the_overrides() {
        assert_eq!(command_flags(&Plan::full()), "");
        assert_eq!(command_flags(&Plan::quick()), " --quick");
        let mut p = Plan::full();
        let rate_10 = crate::lab::overrides::Overrides {
            scale: None,
            rate: Some(10.0),
        };
        p.apply_overrides(&rate_10).unwrap();
        assert_eq!(command_flags(&p), " --rate 10");
        assert!(rate_provenance(10.0).contains("--rate"));
        assert_eq!(rate_provenance(2.0), " as configured");
        let mut q = Plan::quick();
        q.set_points(4).unwrap();
        q.set_scale(0.5);
        assert_eq!(command_flags(&q), " --quick --scale 0.5 --points 4");
    }

    /// `--rate` is validated like the config field it overrides.
    #[test]
    fn bad_rate_is_rejected_by_name() {
        let bad = crate::lab::overrides::Overrides {
            scale: None,
            rate: Some(-1.0),
        };
        let e = Plan::full().apply_overrides(&bad).unwrap_err().to_string();
        assert!(e.contains("axial_strain_rate_per_s"), "{e}");
    }
}

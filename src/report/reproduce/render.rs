//! The report: `report.md`, `figures/*.svg`, `summary.csv` and `results.json` of a study.

use super::{
    Data, FLAT_CHANGE, FRICTION_ANGLE_RANGE_DEG, Form, Mode, Outcome, Param, Plan, Row, SHAPE_R2,
    SearchStatus, SweepData, TensileMode, TrendFit, VALUE_TOLERANCE, Verdict, base_config,
    best_fit, cyclic_targets, findings, fit_trend, judge_trend, kind_key, kind_upper, ranking,
    sensitivities, sensitivity, sig, summary_rows,
};
use crate::error::{Error, Result};
use crate::lab::curve::CurvePoint;
use crate::lab::genesis::SpecimenKind;
use crate::lab::reference;
use crate::lab::specimen::write_atomic;
use crate::report::plot::{Plot, Series};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Where the loading rate of a report comes from: the shipped config, or `--rate`.
fn rate_provenance(rate_per_s: f64) -> String {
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
fn command_flags(plan: &Plan) -> String {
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

/// Curve as (axial strain %, q MPa), thinned to at most `n` points.
fn curve_xy(c: &[CurvePoint], n: usize) -> Vec<(f64, f64)> {
    let step = c.len().div_ceil(n.max(1)).max(1);
    let mut v: Vec<(f64, f64)> = c
        .iter()
        .step_by(step)
        .map(|p| (100.0 * p.axial_strain, p.deviatoric_stress_mpa))
        .collect();
    if let Some(l) = c.last()
        && c.len() > 1
        && !(c.len() - 1).is_multiple_of(step)
    {
        v.push((100.0 * l.axial_strain, l.deviatoric_stress_mpa));
    }
    v
}

fn md_table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "| {} |", head.join(" | "));
    let _ = writeln!(
        o,
        "|{}|",
        head.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    for r in rows {
        let cells: Vec<String> = r.iter().map(|c| c.replace('|', "\\|")).collect();
        let _ = writeln!(o, "| {} |", cells.join(" | "));
    }
    o
}

fn pct(e: Option<f64>) -> String {
    e.map(|v| format!("{:+.1} %", 100.0 * v))
        .unwrap_or_else(|| "—".into())
}

fn fit_cell(f: Option<TrendFit>) -> String {
    f.map(|f| format!("{} (R² {:.3})", f.equation(), f.r2))
        .unwrap_or_else(|| "—".into())
}

struct Figures {
    dir: PathBuf,
    written: Vec<String>,
}

impl Figures {
    fn put(&mut self, name: &str, plot: &Plot) -> Result<String> {
        plot.write(&self.dir.join(name))?;
        self.written.push(name.to_string());
        Ok(format!("figures/{name}"))
    }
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

/// Explanation of a large difference, where one can be given.
fn explain(id: &str, data: &Data) -> Option<String> {
    use SpecimenKind::Gpm;
    let base = &data.plan.gpm.material;
    let e_base = data.baseline(Gpm, 3.0).ok().map(|o| o.youngs_modulus_gpa);
    let emod_slope = data
        .sweep_of(Param::EffectiveModulus, Gpm)
        .and_then(|d| fit_trend(Form::Linear, &d.x, &d.youngs()))
        .map(|f| f.b);
    let quick = if data.plan.quick {
        " In quick mode the specimen is only a few particles across, so strengths and moduli are not size-converged."
    } else {
        ""
    };
    let s_of = |p: Param| {
        data.sweep_of(p, Gpm)
            .and_then(|d| sensitivity(&d.x, &d.peak()))
    };
    let t = if id.starts_with("sensitivity") {
        format!(
            "S = relative change over each swept range, so it depends on the ranges: the paper gives none for φ̄ (rockdem assumes 10–50°). rockdem's GPM: S(c̄) = {}, S(κ*) = {}, S(μ) = {}, S(φ̄) = {}, S(E*) = {}. With the paper's own end values the same metric gives 3.86, 1.46, 0.50, 0.62 (c̄/φ̄ = 6.2, not the 4 the text states: its metric is undefined). Close-together S values (μ vs φ̄) swap easily with the assumed range and, in quick mode, with specimen noise.",
            s_of(Param::Cohesion).map(sig).unwrap_or_else(|| "—".into()),
            s_of(Param::StiffnessRatio)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
            s_of(Param::Friction).map(sig).unwrap_or_else(|| "—".into()),
            s_of(Param::FrictionAngle)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
            s_of(Param::EffectiveModulus)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
        )
    } else if id.starts_with("sweep.fric.youngs") {
        "μ limits only sliding contacts; before the peak most load goes through intact bonds and non-sliding contacts, so in rockdem E barely depends on μ. The paper's +19 % (5.21 → 6.21 GPa) suggests more early sliding in its model (whose Table 1 parameters are unknown).".to_string()
    } else if id.starts_with("sweep.kratio.youngs") {
        let d = data.sweep_of(Param::StiffnessRatio, Gpm);
        let e = d.as_ref().map(|d| d.youngs()).unwrap_or_default();
        format!(
            "With PFC's κ* = kn/ks, raising κ* from 0.2 to 1 lowers ks five-fold at fixed kn, so E should fall, as the paper reports (−42.6 %); rockdem's GPM gives E = {} → {} GPa. Under the other convention (κ* = ks/kn) E would rise instead. The paper's absolute E values inherit the E* discrepancy (see the E* rows).{quick}",
            e.first().map(|v| sig(*v)).unwrap_or_else(|| "—".into()),
            e.last().map(|v| sig(*v)).unwrap_or_else(|| "—".into())
        )
    } else if id.contains("youngs") && !id.starts_with("cyclic") {
        let paper_slope = (53.48 - 5.22) / 8.0;
        format!(
            "rockdem's E comes from PFC's stiffness formulas kn = πr²E*/(R1+R2) and k̄n = Ē*/(R1+R2): at E* = Ē* = {} GPa it gives E = {} GPa{}. The paper's 5.22 GPa at E* = 1 GPa (dE/dE* = {:.2}) would need contacts several times stiffer than these formulas give{}; Table 1 (absent) probably holds another E*, or the paper's E* is not PFC's emod. The experiment's E (2.93 → 6.06 GPa) also rises with σ3 (pore closure), which linear contacts do not produce.{}",
            sig(base.contact_modulus_gpa),
            e_base.map(sig).unwrap_or_else(|| "—".into()),
            emod_slope
                .map(|s| format!(" and over the E* sweep dE/dE* = {}", sig(s)))
                .unwrap_or_default(),
            paper_slope,
            match (emod_slope, e_base) {
                (Some(s), _) if s > 0.0 => format!(
                    " (with rockdem's slope, E = 5.22 GPa needs E* ≈ {} GPa)",
                    sig(5.22 / s)
                ),
                _ => String::new(),
            },
            match (data.baseline(Gpm, 3.0).ok(), data.baseline(Gpm, 9.0).ok()) {
                (Some(a), Some(b)) if b.youngs_modulus_gpa < 0.5 * a.youngs_modulus_gpa => format!(
                    " rockdem's E falls with σ3 ({} → {} GPa at 3 → 9 MPa; secant E50 {} → {} GPa): consolidation to σ3 already breaks {} → {} bonds, and the low, late peaks put the 40–60 % window of the tangent modulus on the yielding part of the curve.{quick}",
                    sig(a.youngs_modulus_gpa),
                    sig(b.youngs_modulus_gpa),
                    sig(a.youngs_modulus_secant50_gpa),
                    sig(b.youngs_modulus_secant50_gpa),
                    a.cracks_during_consolidation,
                    b.cracks_during_consolidation
                ),
                _ => quick.to_string(),
            }
        )
    } else if id.starts_with("exp.poisson") {
        let a = 1.0 / base.contact_stiffness_ratio;
        format!(
            "κ* = kn/ks = {} (the paper's sweep low end, read with PFC's convention, the only one consistent with E falling as κ* rises) means ks = {}·kn. The uniform-strain estimate for a random packing, ν = (1 − ks/kn)/(4 + ks/kn) (Liao et al. 1997), gives ν = {:.2}: a shear-stiff assembly contracts laterally. The measured 0.21–0.26 needs ks < kn. The paper reports no model Poisson's ratio.",
            sig(base.contact_stiffness_ratio),
            sig(a),
            (1.0 - a) / (4.0 + a)
        )
    } else if id.starts_with("exp.peak")
        || id.starts_with("exp.cohesion")
        || id.starts_with("exp.friction")
        || id.starts_with("model.gpm")
    {
        let mc = data.mohr(Gpm);
        format!(
            "rockdem's baseline GPM has the Mohr–Coulomb envelope c = {} MPa, φ = {}°: with μ = {} and φ̄ = {}° (the sweep low ends; Table 1 is absent) strength grows little with σ3, so the experiment's φ = 41.6° is not matched and the errors grow with σ3.{quick}",
            mc.map(|m| sig(m.cohesion_mpa))
                .unwrap_or_else(|| "—".into()),
            mc.map(|m| sig(m.friction_angle_deg))
                .unwrap_or_else(|| "—".into()),
            sig(base.friction),
            sig(base.bond_friction_angle_deg)
        )
    } else if id.starts_with("sweep.coh.peak") || id.starts_with("sweep.coh.tensile") {
        let d = data.sweep_of(Param::Cohesion, Gpm);
        let ts = d.as_ref().map(|d| d.tensile_pct()).unwrap_or_default();
        format!(
            "σ̄c is kept at {} MPa over the c̄ sweep (c̄ alone is the paper's sweep variable): once c̄ exceeds σ̄c the bonds fail in tension instead (rockdem's tensile share {} → {} %), so strength stops following c̄. The paper's near-proportional rise to 107.89 MPa implies its σ̄c was not limiting.{quick}",
            sig(base.bond_tensile_strength_mpa),
            ts.first().map(|v| sig(*v)).unwrap_or_else(|| "—".into()),
            ts.last().map(|v| sig(*v)).unwrap_or_else(|| "—".into())
        )
    } else if id.starts_with("sweep.kratio.peak") {
        format!(
            "κ* enters neither bond strength criterion (σ̄ ≥ σ̄c, τ̄ ≥ c̄ − σ tan φ̄); it only moves load between the normal and shear springs (ks = kn/κ*), and so which bonds reach their limit first. rockdem's GPM strength rises by S = {} over κ* = 0.2 → 1 against the paper's 1.46 (22.22 → 54.66 MPa); the absolute values inherit the baseline's strength deficit.{quick}",
            s_of(Param::StiffnessRatio)
                .map(sig)
                .unwrap_or_else(|| "—".into())
        )
    } else if id.starts_with("sweep.emod.peak") {
        "The paper's 66.57/77.65 MPa for the E* sweep contradict its own 22.22/24.74 MPa baseline at E* = 1 GPa; the E* sweep was evidently run with other parameters, which the text does not give.".to_string()
    } else if id.starts_with("sweep.coh.crack_density") {
        "The paper's 2.96 cracks/mm³ × 24,544 mm³ would be ~72,600 cracks, more than the bonds of a ~9,000-particle specimen; its basis is unknown, so only the trend is compared.".to_string()
    } else if id.starts_with("cyclic.peak") {
        let fixed = data
            .calibrations
            .iter()
            .find(|c| c.target.cycles == 5 && c.mode == TensileMode::Fixed);
        let tied = data
            .calibrations
            .iter()
            .find(|c| c.target.cycles == 5 && c.mode == TensileMode::Tied);
        format!(
            "With σ̄c = {} MPa, c̄ alone {}; with σ̄c = c̄, {}.",
            sig(base.bond_tensile_strength_mpa),
            match fixed {
                Some(c) if c.search.status == SearchStatus::Unreachable => format!(
                    "cannot reach 52.84 MPa: the UCS saturates near {} MPa (tensile bond failure)",
                    c.max_ucs()
                        .map(|p| sig(p.ucs_mpa))
                        .unwrap_or_else(|| "—".into())
                ),
                Some(c) => format!(
                    "gives c̄ = {} MPa for N = 5 ({:?})",
                    c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                    c.search.status
                ),
                None => "was not calibrated".into(),
            },
            match tied {
                Some(c) => format!(
                    "N = 5 needs c̄ = {} MPa ({:?})",
                    c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                    c.search.status
                ),
                None => "not calibrated".into(),
            }
        )
    } else if id.starts_with("cyclic.youngs") {
        "In a bonded-particle model E is set by the stiffnesses (E*, Ē*, κ*), not by c̄: calibrating c̄ to the UCS leaves E unchanged, while the samples' E rose 0.36 → 1.66 GPa with saturation; reproducing both would need E* to change with N as well.".to_string()
    } else {
        return None;
    };
    Some(t)
}

/// Write report.md, figures/, summary.csv and results.json into `dir`; returns the table.
pub fn write_report(data: &Data, dir: &Path, wall_clock_s: f64) -> Result<Vec<Row>> {
    use SpecimenKind::Gpm;
    let fig_dir = dir.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::Io {
        path: fig_dir.display().to_string(),
        source: e,
    })?;
    let mut figs = Figures {
        dir: fig_dir,
        written: vec![],
    };
    let entries = reference::paper();
    let found = findings(data);
    let rows = summary_rows(&entries, &found, VALUE_TOLERANCE);
    let plan = &data.plan;
    let mut md = String::new();
    let n_ok = data.records.values().filter(|r| r.result.is_ok()).count();
    let n_fail = data.records.len() - n_ok;
    let _ = writeln!(
        md,
        "# rockdem reproduce{}: the seed paper's study re-run\n",
        if plan.quick { " (quick)" } else { "" }
    );
    let _ = writeln!(
        md,
        "Paper: *Study on Optimization of 3DP Rock Elastoplastic Properties: Coupling Experimental and DEM Simulation* (5 December 2025). Its numbers come from `reference/paper.toml` (text only: Table 1, Table 2, the PSD histogram and all figure data are absent from the text).\n"
    );
    let _ = writeln!(
        md,
        "rockdem {} · {} · {} runs ({} failed) · wall clock {:.0} s{}\n",
        env!("CARGO_PKG_VERSION"),
        match data.mode {
            Mode::Local => "run locally",
            Mode::Gather => "gathered from job results",
        },
        data.records.len(),
        n_fail,
        wall_clock_s,
        if plan.quick {
            " · **quick mode: reduced specimens and sweeps — for CI, not for conclusions**"
        } else {
            ""
        }
    );
    // Verdict counts.
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &rows {
        *counts.entry(r.verdict.words()).or_default() += 1;
    }
    let _ = writeln!(
        md,
        "Summary table verdicts: {}.\n",
        counts
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md,
        "Contents: 1 Set-up and assumptions · 2 Baseline · 3 Sweeps · 4 Sensitivity · 5 Cracks · 6 Cyclic saturation · 7 Summary table · 8 Largest differences · 9 Reproducing this report\n"
    );

    // 1. Set-up.
    let _ = writeln!(md, "## 1 Set-up and assumptions\n");
    let mut srows = Vec::new();
    for s in &data.specimens {
        srows.push(vec![
            kind_upper(s.kind).to_string(),
            format!("{:.2} × {:.2}", s.diameter_mm, s.height_mm),
            sig(s.scale),
            s.particles.to_string(),
            s.bonds.to_string(),
            format!("{:.3}", s.porosity),
            format!("{:.3}", s.mean_radius_mm),
        ]);
    }
    md.push_str(&md_table(
        &[
            "specimen",
            "D × H [mm]",
            "scale",
            "particles",
            "bonds",
            "porosity",
            "mean R [mm]",
        ],
        &srows,
    ));
    let m = &plan.gpm.material;
    let _ = writeln!(
        md,
        "\nBaseline micro-parameters (`configs/gpm-paper.toml`, `configs/hpm-paper.toml`: Table 1 is absent, so the values the text states — κ*, μ and c̄ at their sweep low ends — are held and the others reconstructed by `rockdem fit reference/table1-fit.toml` from the paper's own model results; the header of each file records the fit): E* = {} GPa, Ē* = {} GPa, κ* = κ̄* = {}, μ = {}, c̄ = {} MPa, σ̄c = {} MPa, φ̄ = {}°, λ̄ = {}, bond gap {} mm, β̄ = {}, ρ = {} kg/m³. Loading: ε̇ = {} /s{} (quasi-static evidence below), stop 20 % after the peak or at ε = {} (UCS: {}).\n",
        sig(m.contact_modulus_gpa),
        sig(m.bond_modulus_gpa),
        sig(m.contact_stiffness_ratio),
        sig(m.friction),
        sig(m.bond_cohesion_mpa),
        sig(m.bond_tensile_strength_mpa),
        sig(m.bond_friction_angle_deg),
        sig(m.bond_radius_multiplier),
        sig(plan.gpm.specimen.bond_gap_mm),
        sig(m.moment_contribution_factor),
        sig(m.density_kg_m3),
        sig(plan.gpm.test.axial_strain_rate_per_s),
        rate_provenance(plan.gpm.test.axial_strain_rate_per_s),
        sig(plan.max_axial_strain),
        sig(plan.ucs_max_axial_strain)
    );
    {
        let ok: Vec<&Outcome> = data
            .records
            .values()
            .filter_map(|r| r.result.as_ref().ok())
            .collect();
        let ufr = ok
            .iter()
            .map(|o| o.unbalanced_force_ratio_mean_prepeak)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let inertial = ok
            .iter()
            .map(|o| o.inertial_number)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        if !ok.is_empty() {
            let _ = writeln!(
                md,
                "Quasi-static evidence over all {} finished runs: mean pre-peak unbalanced-force ratio ≤ {:.1e} (PFC regards ~10⁻² as equilibrium), inertial number at peak ≤ {:.1e} (quasi-static below ~10⁻³, GDR MiDi 2004).\n",
                ok.len(),
                ufr,
                inertial
            );
        }
    }
    let _ = writeln!(md, "Assumptions and definitions:\n");
    let mut a = vec![
        format!("**Sweep confinement σ3 = {} MPa.** The paper does not state it; its sweeps all start at its 3 MPa baseline (GPM 22.22 MPa ≈ the 22.39 MPa of the 3 MPa experiment).", plan.sweep_confinement_mpa),
        "**E\\* sweep** sets `material.contact_modulus_gpa` and `material.bond_modulus_gpa` to the same value (Ē\\* = E\\*, PFC practice; the paper speaks of one 'bond effective modulus').".into(),
        "**κ\\* sweep** sets the contact and the bond stiffness ratio together (κ̄\\* = κ\\*), PFC's convention κ = kn/ks.".into(),
        format!("**c̄ sweep** changes `material.bond_cohesion_mpa` only; σ̄c stays at {} MPa as configured.", sig(m.bond_tensile_strength_mpa)),
        format!("**φ̄ sweep** over {}–{}°: the paper gives no range (assumption).", FRICTION_ANGLE_RANGE_DEG.0, FRICTION_ANGLE_RANGE_DEG.1),
        "**One specimen per model**, generated once with the baseline material and reused by every run of that model (the E\\* sweep included: PFC practice assigns test micro-parameters after genesis); identical runs (each sweep's low end is the 3 MPa baseline) are run once.".into(),
        "**Young's modulus** E = tangent at 50 % of the peak (ISRM); ν over the 40–60 % window.".into(),
        format!("**Trend fits**: linear y = a + b·x and power law y = a·x^b (least squares on ln y–ln x), R² on y for both; the best is the larger R². A stated trend is *reproduced* when rockdem's direction matches (linear-fit change over the range beyond ±{:.0} % of the mean, else flat) and the stated form has R² ≥ {SHAPE_R2} with ≥ 3 points; *direction only* when the form fails or cannot be tested.", 100.0 * FLAT_CHANGE),
        "**Sensitivity** S = (y(x_hi) − y(x_lo))/y(x_lo), the relative change of a quantity over each swept range (measured end runs). Ranking by |S|. With the paper's own end values S = 3.86 (c̄), 1.46 (κ\\*), 0.62 (φ̄), 0.50 (μ): its stated order.".into(),
        format!("**Values**: relative error (rockdem − paper)/paper; within {:.0} % counts as reproduced.", 100.0 * VALUE_TOLERANCE),
    ];
    if plan.quick {
        a.push(format!("**Quick mode**: specimen scale {}, {} points per sweep, HPM baseline only at σ3 = {} MPa, calibration tolerance {:.0} % with ≤ {} runs each. Numbers are indicative only.",
            sig(plan.gpm.specimen.scale),
            plan.sweeps.first().map(|s| s.values.len()).unwrap_or(0),
            plan.hpm_baseline_mpa.iter().map(|v| sig(*v)).collect::<Vec<_>>().join(", "),
            100.0 * plan.cyclic.as_ref().map(|c| c.tolerance).unwrap_or(0.0),
            plan.cyclic.as_ref().map(|c| c.max_runs).unwrap_or(0)));
    }
    for s in a {
        let _ = writeln!(md, "- {s}");
    }
    md.push('\n');

    // 2. Baseline.
    let _ = writeln!(
        md,
        "## 2 Baseline triaxial tests (paper §2.2, §3.2, Fig. 1 and 5)\n"
    );
    let mut brows = Vec::new();
    for kind in plan.kinds() {
        for s in data.baseline_mpa(kind) {
            let paper = crate::lab::study::paper_experiment(s);
            match data.baseline(kind, s) {
                Ok(o) => brows.push(vec![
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
                    if o.peak_confirmed {
                        "yes".into()
                    } else {
                        format!("no ({})", o.stop_reason)
                    },
                    format!("{:.1e}", o.unbalanced_force_ratio_mean_prepeak),
                    format!("{:.1e}", o.inertial_number),
                    format!("{:.0}", o.wall_clock_s),
                ]),
                Err(e) => brows.push(vec![kind_upper(kind).into(), sig(s), format!("— ({e})")]),
            }
        }
    }
    md.push_str(&md_table(
        &[
            "model",
            "σ3 [MPa]",
            "q_peak [MPa]",
            "paper exp.",
            "ε_peak [%]",
            "E [GPa]",
            "paper exp.",
            "ν",
            "paper exp.",
            "cracks tens./shear",
            "breaks in consolidation",
            "peak confirmed",
            "mean UFR",
            "I",
            "wall [s]",
        ],
        &brows,
    ));
    md.push('\n');
    let mut mrows = Vec::new();
    for kind in plan.kinds() {
        if let Some(mc) = data.mohr(kind) {
            mrows.push(vec![
                format!("rockdem {}", kind_upper(kind)),
                sig(mc.cohesion_mpa),
                sig(mc.friction_angle_deg),
                format!(
                    "σ1 = {} + {}·σ3 (rms {} MPa)",
                    sig(mc.intercept_mpa),
                    sig(mc.slope),
                    sig(mc.rms_residual_mpa)
                ),
            ]);
        }
    }
    mrows.push(vec![
        "paper experiment".into(),
        "2.30".into(),
        "41.62".into(),
        "".into(),
    ]);
    mrows.push(vec![
        "paper GPM".into(),
        "2.23".into(),
        "41.84".into(),
        "".into(),
    ]);
    md.push_str(&md_table(
        &["Mohr–Coulomb", "c [MPa]", "φ [°]", "fit"],
        &mrows,
    ));
    md.push('\n');
    for kind in plan.kinds() {
        let mut plot = Plot::new(
            format!("{} baseline: stress–strain", kind_upper(kind)),
            "axial strain ε_a [%]",
            "deviatoric stress q [MPa]",
        )
        .from_zero();
        let mut any = false;
        for s in data.baseline_mpa(kind) {
            if let Ok(o) = data.baseline(kind, s) {
                plot = plot.with(Series::line(
                    format!("rockdem σ3 = {s} MPa"),
                    curve_xy(&o.curve, 400),
                ));
                any = true;
            }
            if let Some(p) = crate::lab::study::paper_experiment(s) {
                plot = plot.reference_hline(format!("paper exp. peak σ3 = {s}: {} MPa", p.0), p.0);
            }
        }
        if any {
            let path = figs.put(&format!("baseline_{}_curves.svg", kind_key(kind)), &plot)?;
            let _ = writeln!(
                md,
                "![{} baseline stress–strain curves]({path})\n",
                kind_upper(kind)
            );
        }
    }
    if let Some(mc) = data.mohr(Gpm) {
        let mut plot = Plot::new(
            "Mohr circles at peak and envelopes",
            "normal stress σ [MPa]",
            "shear stress τ [MPa]",
        );
        plot.equal_aspect = true;
        let circle = |s3: f64, s1: f64| -> Vec<(f64, f64)> {
            let (c, r) = (0.5 * (s1 + s3), 0.5 * (s1 - s3));
            (0..=60)
                .map(|k| {
                    let t = std::f64::consts::PI * k as f64 / 60.0;
                    (c + r * t.cos(), r * t.sin())
                })
                .collect()
        };
        let mut smax: f64 = 0.0;
        for s in data.baseline_mpa(Gpm) {
            if let Ok(o) = data.baseline(Gpm, s) {
                let s1 = s + o.peak_deviatoric_stress_mpa;
                smax = smax.max(s1);
                plot = plot.with(Series::line(format!("rockdem GPM σ3 = {s}"), circle(s, s1)));
            }
            if let Some(p) = crate::lab::study::paper_experiment(s) {
                smax = smax.max(s + p.0);
                plot = plot.with(
                    Series::line(format!("paper exp. σ3 = {s}"), circle(s, s + p.0))
                        .color("#7F7F7F")
                        .dashed(),
                );
            }
        }
        let env = |c: f64, phi: f64| -> Vec<(f64, f64)> {
            let t = phi.to_radians().tan();
            vec![(0.0, c), (smax, c + smax * t)]
        };
        plot = plot
            .with(
                Series::line(
                    format!(
                        "rockdem GPM: c = {} MPa, φ = {}°",
                        sig(mc.cohesion_mpa),
                        sig(mc.friction_angle_deg)
                    ),
                    env(mc.cohesion_mpa, mc.friction_angle_deg),
                )
                .color("#000000"),
            )
            .with(
                Series::line("paper exp.: c = 2.30 MPa, φ = 41.62°", env(2.30, 41.62))
                    .color("#D55E00")
                    .dashed(),
            );
        let path = figs.put("baseline_mohr.svg", &plot)?;
        let _ = writeln!(md, "![Mohr circles]({path})\n");
    }

    // 3. Sweeps.
    let _ = writeln!(md, "## 3 Micro-parameter sweeps (paper §4, Fig. 7–13)\n");
    let _ = writeln!(
        md,
        "Each sweep at σ3 = {} MPa, the other parameters at the baseline.\n",
        plan.sweep_confinement_mpa
    );
    for sw in &plan.sweeps {
        let p = sw.param;
        let _ = writeln!(
            md,
            "### 3.{} {} (paper {})\n",
            1 + Param::ALL.iter().position(|&q| q == p).unwrap_or(0),
            p.name(),
            p.section()
        );
        let (named, also) = p.keys().split_first().expect("a parameter sets a key");
        let _ = writeln!(
            md,
            "`{}`{} = {:?}{}\n",
            named,
            if also.is_empty() {
                String::new()
            } else {
                format!(" (also {})", also.join(", "))
            },
            sw.values,
            if p == Param::EffectiveModulus {
                format!(
                    " × the baseline's E* and Ē* ÷ {} GPa (the paper's values as multiples of its low end)",
                    Param::EffectiveModulus.range().0
                )
            } else {
                String::new()
            }
        );
        let mut trows = Vec::new();
        let mut fits = Vec::new();
        let datas: Vec<SweepData> = plan
            .kinds()
            .into_iter()
            .map(|k| data.sweep(sw, k))
            .filter(|d| !d.x.is_empty())
            .collect();
        for d in &datas {
            for (k, x) in d.x.iter().enumerate() {
                match d.runs[k] {
                    Some(o) => trows.push(vec![
                        kind_upper(d.kind).into(),
                        sig(*x),
                        sig(o.peak_deviatoric_stress_mpa),
                        sig(100.0 * o.axial_strain_at_peak),
                        sig(o.youngs_modulus_gpa),
                        sig(o.poisson_ratio),
                        format!("{}/{}", o.cracks_tensile, o.cracks_shear),
                        sig(o.tensile_percent()),
                        if o.peak_confirmed {
                            "yes".into()
                        } else {
                            format!("no ({})", o.stop_reason)
                        },
                    ]),
                    None => trows.push(vec![
                        kind_upper(d.kind).into(),
                        sig(*x),
                        "— (missing)".into(),
                    ]),
                }
            }
            for (q, label, y) in [
                ("peak", "q_peak", d.peak()),
                ("youngs", "E", d.youngs()),
                ("strain", "ε_peak", d.strain_pct()),
            ] {
                let lin = fit_trend(Form::Linear, &d.x, &y);
                let pow = fit_trend(Form::Power, &d.x, &y);
                let best = best_fit(&d.x, &y);
                let (stated, verdict) = match paper_trend(p, q, d.kind) {
                    Some((t, a, b)) => {
                        let j = judge_trend(&t, a, b, &d.x, &y);
                        (
                            t.replace('_', " "),
                            format!("{} — {}", j.verdict.words(), j.text),
                        )
                    }
                    None => ("—".into(), "—".into()),
                };
                fits.push(vec![
                    format!("{label} {}", kind_upper(d.kind)),
                    fit_cell(lin),
                    fit_cell(pow),
                    best.map(|b| format!("{:?}", b.form))
                        .unwrap_or_else(|| "—".into()),
                    stated,
                    verdict,
                ]);
            }
        }
        md.push_str(&md_table(
            &[
                p_model(),
                "value",
                "q_peak [MPa]",
                "ε_peak [%]",
                "E [GPa]",
                "ν",
                "cracks tens./shear",
                "tensile [%]",
                "peak confirmed",
            ],
            &trows,
        ));
        md.push('\n');
        md.push_str(&md_table(
            &[
                "quantity",
                "linear fit",
                "power-law fit",
                "best",
                "paper's trend",
                "verdict",
            ],
            &fits,
        ));
        md.push('\n');
        // Figures.
        for d in &datas {
            let mut plot = Plot::new(
                format!("{}: {} sweep, stress–strain", kind_upper(d.kind), p.name()),
                "axial strain ε_a [%]",
                "deviatoric stress q [MPa]",
            )
            .from_zero();
            let mut any = false;
            for (k, x) in d.x.iter().enumerate() {
                if let Some(o) = d.runs[k] {
                    plot = plot.with(Series::line(
                        format!("{} = {}", p.axis().split(' ').next().unwrap_or(""), sig(*x)),
                        curve_xy(&o.curve, 400),
                    ));
                    any = true;
                }
            }
            if any {
                let path = figs.put(
                    &format!("sweep_{}_{}_curves.svg", p.key(), kind_key(d.kind)),
                    &plot,
                )?;
                let _ = writeln!(md, "![{} {} curves]({path})\n", kind_upper(d.kind), p.key());
            }
        }
        for (q, ylabel, title) in [
            ("peak", "peak deviatoric stress [MPa]", "peak strength"),
            ("youngs", "Young's modulus E [GPa]", "Young's modulus"),
            ("strain", "axial strain at peak [%]", "peak strain"),
        ] {
            let mut plot =
                Plot::new(format!("{title} vs {}", p.name()), p.axis(), ylabel).from_zero();
            let mut any = false;
            for d in &datas {
                let y = match q {
                    "peak" => d.peak(),
                    "youngs" => d.youngs(),
                    _ => d.strain_pct(),
                };
                let color = if d.kind == Gpm { "#0072B2" } else { "#D55E00" };
                let pts: Vec<(f64, f64)> = d.x.iter().cloned().zip(y.iter().cloned()).collect();
                if pts.iter().any(|p| p.1.is_finite()) {
                    any = true;
                }
                plot = plot.with(
                    Series::line_markers(format!("rockdem {}", kind_upper(d.kind)), pts)
                        .color(color),
                );
                if let Some(b) = best_fit(&d.x, &y) {
                    let (lo, hi) = p.range();
                    let pts: Vec<(f64, f64)> = (0..=40)
                        .map(|k| {
                            let x = lo + (hi - lo) * k as f64 / 40.0;
                            (x, b.eval(x))
                        })
                        .collect();
                    plot = plot.with(
                        Series::line(
                            format!("{:?} fit {} (R² {:.2})", b.form, kind_upper(d.kind), b.r2),
                            pts,
                        )
                        .color(color)
                        .dashed(),
                    );
                }
                if q != "strain"
                    && let Some(e) =
                        reference::get(&format!("sweep.{}.{q}.{}", p.key(), kind_key(d.kind)))
                {
                    let (lo, hi) = p.range();
                    if let (Some(a), Some(b)) = (e.from, e.to) {
                        plot = plot.reference_point_colored(
                            format!("paper {} at {}", kind_upper(d.kind), sig(lo)),
                            lo,
                            a,
                            color,
                        );
                        plot = plot.reference_point_colored(
                            format!("paper {} at {}", kind_upper(d.kind), sig(hi)),
                            hi,
                            b,
                            color,
                        );
                    } else if let Some(v) = e.value {
                        plot = plot.reference_hline(
                            format!("paper {}: {}", kind_upper(d.kind), sig(v)),
                            v,
                        );
                    }
                }
            }
            if any {
                let path = figs.put(&format!("sweep_{}_{q}.svg", p.key()), &plot)?;
                let _ = writeln!(md, "![{title} vs {}]({path})\n", p.key());
            }
        }
    }

    // 4. Sensitivity.
    let _ = writeln!(md, "## 4 Sensitivity ranking (paper Fig. 13)\n");
    let _ = writeln!(
        md,
        "S = relative change over each swept range (see §1). Paper: peak strength cohesion > stiffness ratio > friction angle > friction (E* no effect); peak strain the same order; 'cohesion's sensitivity is four times that of the friction angle' (metric not defined).\n"
    );
    let mut srows = Vec::new();
    for kind in plan.kinds() {
        let sp = sensitivities(data, kind, |d| d.peak());
        let ss = sensitivities(data, kind, |d| d.strain_pct());
        let se = sensitivities(data, kind, |d| d.youngs());
        for (n, v) in &sp {
            let g = |s: &[(String, f64)]| {
                s.iter()
                    .find(|p| &p.0 == n)
                    .map(|p| format!("{:+.3}", p.1))
                    .unwrap_or_else(|| "—".into())
            };
            srows.push(vec![
                kind_upper(kind).into(),
                n.clone(),
                format!("{v:+.3}"),
                g(&ss),
                g(&se),
            ]);
        }
        if !sp.is_empty() {
            srows.push(vec![
                kind_upper(kind).into(),
                "**ranking**".into(),
                ranking(&sp).join(" > "),
                ranking(&ss).join(" > "),
                ranking(&se).join(" > "),
            ]);
        }
    }
    md.push_str(&md_table(
        &[
            "model",
            "parameter",
            "S peak strength",
            "S peak strain",
            "S Young's modulus",
        ],
        &srows,
    ));
    md.push('\n');
    {
        let mut plot = Plot::new(
            "Sensitivity: GPM peak strength over each sweep",
            "position in the swept range (0 = low end, 1 = high end)",
            "q_peak / q_peak(low end)",
        );
        let mut any = false;
        for sw in &plan.sweeps {
            let d = data.sweep(sw, Gpm);
            let y = d.peak();
            let (lo, hi) = sw.param.range();
            let y0 = y.first().cloned().unwrap_or(f64::NAN);
            let pts: Vec<(f64, f64)> =
                d.x.iter()
                    .zip(&y)
                    .map(|(x, v)| ((x - lo) / (hi - lo), v / y0))
                    .collect();
            if pts.iter().any(|p| p.1.is_finite()) {
                any = true;
            }
            plot = plot.with(Series::line_markers(sw.param.name(), pts));
        }
        for (n, a, b) in [
            ("c̄", 22.22, 107.89),
            ("κ*", 22.22, 54.66),
            ("φ̄", 22.22, 35.98),
            ("μ", 22.22, 33.40),
        ] {
            plot = plot.reference_point(format!("paper {n}: {:.2}", b / a), 1.0, b / a);
        }
        if any {
            let path = figs.put("sensitivity_peak.svg", &plot)?;
            let _ = writeln!(md, "![sensitivity]({path})\n");
        }
    }

    // 5. Cracks.
    let _ = writeln!(
        md,
        "## 5 Cracks against bond cohesion (paper §4.4, Fig. 11)\n"
    );
    let _ = writeln!(
        md,
        "Paper (GPM): tensile share 7.55 % → 40.63 % and crack density 2.96 → 1.71 cracks/mm³ as c̄ rises 10 → 50 MPa, with fewer cracks in total. The per-mm³ values are implausible (2.96/mm³ × 24,544 mm³ ≈ 72,600 cracks, more than the bonds of such a specimen; see the reference note), so only trends are compared. rockdem counts bond breaks during axial loading; density = breaks / specimen volume.\n"
    );
    let mut crows = Vec::new();
    let coh: Vec<SweepData> = plan
        .kinds()
        .into_iter()
        .filter_map(|k| data.sweep_of(Param::Cohesion, k))
        .collect();
    for d in &coh {
        for (k, x) in d.x.iter().enumerate() {
            if let Some(o) = d.runs[k] {
                crows.push(vec![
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
    if crows.is_empty() {
        let _ = writeln!(md, "(no c̄ sweep runs)\n");
    } else {
        md.push_str(&md_table(
            &[
                "model",
                "c̄ [MPa]",
                "tensile",
                "shear",
                "total",
                "tensile share [%]",
                "density [1/mm³]",
            ],
            &crows,
        ));
        md.push('\n');
        for (name, title, ylabel, col, paper) in [
            (
                "cracks_tensile_share.svg",
                "Tensile share of cracks vs c̄",
                "tensile cracks / all cracks [%]",
                0,
                (7.55, 40.63),
            ),
            (
                "cracks_density.svg",
                "Crack density vs c̄",
                "cracks per specimen volume [1/mm³]",
                1,
                (2.96, 1.71),
            ),
        ] {
            let mut plot = Plot::new(title, "c̄ [MPa]", ylabel).from_zero();
            for d in &coh {
                let y = if col == 0 {
                    d.tensile_pct()
                } else {
                    d.density()
                };
                plot = plot.with(Series::line_markers(
                    format!("rockdem {}", kind_upper(d.kind)),
                    d.x.iter().cloned().zip(y).collect(),
                ));
            }
            let (lo, hi) = Param::Cohesion.range();
            let tag = if col == 1 { " (unit doubtful)" } else { "" };
            plot = plot
                .reference_point(format!("paper GPM at {lo}{tag}"), lo, paper.0)
                .reference_point(format!("paper GPM at {hi}{tag}"), hi, paper.1);
            let path = figs.put(name, &plot)?;
            let _ = writeln!(md, "![{title}]({path})\n");
        }
        let mut plot = Plot::new(
            "Crack counts vs c̄ (GPM)",
            "c̄ [MPa]",
            "bond breaks during loading",
        )
        .from_zero();
        if let Some(d) = coh.iter().find(|d| d.kind == Gpm) {
            let g = |f: &dyn Fn(&Outcome) -> f64| {
                d.x.iter()
                    .cloned()
                    .zip(d.runs.iter().map(|r| r.map(f).unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>()
            };
            plot = plot
                .with(Series::line_markers(
                    "tensile",
                    g(&|o| o.cracks_tensile as f64),
                ))
                .with(Series::line_markers("shear", g(&|o| o.cracks_shear as f64)))
                .with(Series::line_markers("total", g(&|o| o.cracks() as f64)));
            let path = figs.put("cracks_counts.svg", &plot)?;
            let _ = writeln!(md, "![crack counts]({path})\n");
        }
    }

    // 6. Cyclic saturation.
    let _ = writeln!(
        md,
        "## 6 Cyclic saturation: c̄ calibrated to UCS (paper §3.3, Fig. 6, Table 2)\n"
    );
    match &plan.cyclic {
        None => {
            let _ = writeln!(md, "(not part of this run)\n");
        }
        Some(cp) => {
            let _ = writeln!(
                md,
                "The text gives the measured UCS only for N = 0 (5.70 MPa, E = 0.36 GPa) and N = 5 (52.84 MPa, E = 1.66 GPa) saturation cycles; Table 2 (N = 1, 2, 3 and the model's values) is absent, and no row of it is invented here. The paper adjusted 'the microscopic cohesion parameter' of the GPM per cycle; rockdem calibrates c̄ on the GPM in UCS ({}, tolerance {:.0} %, ≤ {} runs), once with σ̄c as configured and once with σ̄c = c̄.\n",
                match data.mode {
                    Mode::Local => "secant / regula falsi",
                    Mode::Gather => "fixed c̄ grid, inverse linear interpolation",
                },
                100.0 * cp.tolerance,
                cp.max_runs
            );
            let mut crows = Vec::new();
            for c in &data.calibrations {
                let o = data.calibration_outcome(c);
                crows.push(vec![
                    c.target.cycles.to_string(),
                    sig(c.target.ucs_mpa),
                    c.mode.words().into(),
                    format!("{:?}", c.search.status),
                    c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                    c.best()
                        .map(|p| format!("{} (c̄ = {})", sig(p.ucs_mpa), sig(p.cohesion_mpa)))
                        .unwrap_or_else(|| "—".into()),
                    pct(c.residual()),
                    o.map(|o| sig(o.youngs_modulus_gpa))
                        .unwrap_or_else(|| "—".into()),
                    sig(c.target.youngs_gpa),
                    c.search
                        .points
                        .iter()
                        .map(|p| format!("{}→{}", sig(p.cohesion_mpa), sig(p.ucs_mpa)))
                        .collect::<Vec<_>>()
                        .join(", "),
                ]);
            }
            md.push_str(&md_table(
                &[
                    "N",
                    "target UCS [MPa]",
                    "mode",
                    "status",
                    "c̄ [MPa]",
                    "best run UCS [MPa]",
                    "error",
                    "E [GPa]",
                    "paper E [GPa]",
                    "runs c̄→UCS",
                ],
                &crows,
            ));
            md.push('\n');
            let _ = writeln!(
                md,
                "Status: Converged = a run within tolerance; Bracketed = c̄ interpolated between runs below and above; Unreachable = the UCS stopped responding to c̄ before the target.\n"
            );
            let mut said = Vec::new();
            for mode in TensileMode::ALL {
                let c0 = data
                    .calibrations
                    .iter()
                    .find(|c| c.mode == mode && c.target.cycles == 0)
                    .and_then(|c| c.cohesion());
                let c5 = data
                    .calibrations
                    .iter()
                    .find(|c| c.mode == mode && c.target.cycles == 5)
                    .and_then(|c| c.cohesion());
                match (c0, c5) {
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
            let _ = writeln!(
                md,
                "**What can be said.** {}. The paper's fit σp = a1 + b1·exp(−N/c1) has three parameters and the text gives two points, so it is **underdetermined**: for every c1 > 0, b1 = (52.84 − 5.70)/(exp(−5/c1) − 1) and a1 = 5.70 − b1 pass exactly through both (the figure shows three members of this family — illustrations, not fits). The same holds for c̄(N). The text also calls the exponential a 'power law', and the sign of its exponent is garbled (a saturating form needs exp(−N/c1)). Nothing about N = 1, 2, 3 can be stated without Table 2.\n",
                if said.is_empty() {
                    "No calibration finished".to_string()
                } else {
                    said.join("; ")
                }
            );
            // Figures.
            let mut plot =
                Plot::new("UCS vs c̄ (calibration runs, GPM)", "c̄ [MPa]", "UCS [MPa]").from_zero();
            for mode in TensileMode::ALL {
                let mut pts: Vec<(f64, f64)> = data
                    .calibrations
                    .iter()
                    .filter(|c| c.mode == mode)
                    .flat_map(|c| c.search.points.iter().map(|p| (p.cohesion_mpa, p.ucs_mpa)))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                pts.dedup_by(|a, b| a.0 == b.0);
                if !pts.is_empty() {
                    plot = plot.with(Series::line_markers(mode.words(), pts));
                }
            }
            for t in cyclic_targets() {
                plot = plot.reference_hline(
                    format!("paper N = {}: {} MPa", t.cycles, t.ucs_mpa),
                    t.ucs_mpa,
                );
            }
            let path = figs.put("cyclic_calibration.svg", &plot)?;
            let _ = writeln!(md, "![calibration]({path})\n");
            let mut plot = Plot::new(
                "UCS stress–strain of the calibrated runs",
                "axial strain ε_a [%]",
                "axial stress [MPa]",
            )
            .from_zero();
            let mut any = false;
            for c in &data.calibrations {
                if let Some(o) = data.calibration_outcome(c) {
                    plot = plot.with(Series::line(
                        format!(
                            "N = {}, {} (c̄ = {})",
                            c.target.cycles,
                            c.mode.words(),
                            c.best().map(|p| sig(p.cohesion_mpa)).unwrap_or_default()
                        ),
                        curve_xy(&o.curve, 400),
                    ));
                    any = true;
                }
            }
            if any {
                let path = figs.put("cyclic_curves.svg", &plot)?;
                let _ = writeln!(md, "![calibrated UCS curves]({path})\n");
            }
            let mut plot = Plot::new("σp(N): two data points, a one-parameter family of exact 'fits'", "saturation cycles N", "UCS σp [MPa]").from_zero()
                .note("Illustration of the underdetermination: every curve passes through both points; none is a fit.");
            for c1 in [0.5, 2.0, 8.0] {
                let b1 = (52.84 - 5.70) / ((-5.0f64 / c1).exp() - 1.0);
                let a1 = 5.70 - b1;
                let pts = (0..=50)
                    .map(|k| {
                        let n = 5.0 * k as f64 / 50.0;
                        (n, a1 + b1 * (-n / c1).exp())
                    })
                    .collect();
                plot = plot.with(
                    Series::line(
                        format!("c1 = {c1}: a1 = {}, b1 = {}", sig(a1), sig(b1)),
                        pts,
                    )
                    .dashed(),
                );
            }
            for t in cyclic_targets() {
                plot = plot.reference_point(
                    format!("paper N = {}: {} MPa", t.cycles, t.ucs_mpa),
                    t.cycles as f64,
                    t.ucs_mpa,
                );
            }
            let path = figs.put("cyclic_family.svg", &plot)?;
            let _ = writeln!(md, "![underdetermined fit family]({path})\n");
        }
    }

    // 7. Summary table.
    let _ = writeln!(
        md,
        "## 7 Summary: every number of the paper against rockdem\n"
    );
    let _ = writeln!(
        md,
        "One row per entry of `reference/paper.toml` (sweeps: one row per end, plus the mean for single-value entries and one for the stated trend). Verdicts: *within 10 %* / *differs > 10 %* for values; *reproduced* / *direction only* / *not reproduced* for trends, rankings and statements; *not comparable* where the paper's number has no rockdem counterpart (note says why); *input* for process parameters and study inputs; *not run* where the runs are missing.\n"
    );
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                format!(
                    "`{}`{}",
                    r.id,
                    if r.part.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", r.part)
                    }
                ),
                r.quantity.clone(),
                r.paper.clone(),
                r.ours.clone(),
                pct(r.rel_error),
                format!("**{}**", r.verdict.words()),
                r.note.clone(),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "id",
            "quantity",
            "paper",
            "rockdem",
            "rel. error",
            "verdict",
            "note",
        ],
        &table,
    ));
    md.push('\n');

    // 8. Largest differences.
    let _ = writeln!(md, "## 8 Largest differences, explained\n");
    let mut big: Vec<&Row> = rows
        .iter()
        .filter(|r| r.rel_error.is_some() && r.verdict == Verdict::Differs)
        .collect();
    big.sort_by(|a, b| {
        b.rel_error
            .unwrap_or(0.0)
            .abs()
            .total_cmp(&a.rel_error.unwrap_or(0.0).abs())
    });
    let mut explained: Vec<String> = Vec::new();
    for r in big.iter().take(10) {
        let _ = writeln!(
            md,
            "- `{}`{}: paper {}, rockdem {} ({}).",
            r.id,
            if r.part.is_empty() {
                String::new()
            } else {
                format!(" ({})", r.part)
            },
            r.paper,
            r.ours,
            pct(r.rel_error)
        );
    }
    md.push('\n');
    let mut groups: Vec<(String, String)> = Vec::new();
    for r in big.iter().take(10).chain(
        rows.iter()
            .filter(|r| r.verdict == Verdict::NotReproduced)
            .collect::<Vec<_>>()
            .iter(),
    ) {
        if let Some(t) = explain(&r.id, data)
            && !explained.contains(&t)
        {
            explained.push(t.clone());
            groups.push((r.id.clone(), t));
        }
    }
    for (id, t) in &groups {
        let _ = writeln!(md, "**`{id}` and related.** {t}\n");
    }
    let nr: Vec<String> = rows
        .iter()
        .filter(|r| r.verdict == Verdict::NotReproduced)
        .map(|r| {
            format!(
                "`{}`{}",
                r.id,
                if r.part.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", r.part)
                }
            )
        })
        .collect();
    if !nr.is_empty() {
        let _ = writeln!(md, "Not reproduced: {}.\n", nr.join(", "));
    }

    // 9. How to reproduce.
    let _ = writeln!(md, "## 9 Reproducing this report\n");
    let _ = writeln!(
        md,
        "```sh\nrockdem reproduce{q}                      # run here, report into results/reproduce{qd}\nrockdem reproduce{q} --jobs DIR           # or: job files + manifest.json + slurm.sh for a cluster\n(cd DIR && sbatch slurm.sh)                # each job: rockdem run DIR/job_NNN.toml --out DIR/results/job_NNN\nrockdem reproduce --gather DIR             # then build this report from their results\n```\n",
        q = command_flags(plan),
        qd = if plan.quick { "-quick" } else { "" }
    );
    let _ = writeln!(
        md,
        "Files: `summary.csv` (the table of §7), `results.json` (plan, specimens, every run's numbers, calibrations, table), `figures/*.svg`{}.\n",
        if data.mode == Mode::Local {
            ", `runs/<id>/` (curve.csv, summary.json, config.toml of every run), `specimens/`"
        } else {
            ""
        }
    );

    write_atomic(&dir.join("report.md"), md.as_bytes())?;
    // summary.csv
    let mut csv = String::from("id,part,quantity,paper,rockdem,rel_error,verdict,note\n");
    let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            q(&r.id),
            q(&r.part),
            q(&r.quantity),
            q(&r.paper),
            q(&r.ours),
            r.rel_error.map(|e| format!("{e:.6}")).unwrap_or_default(),
            q(r.verdict.words()),
            q(&r.note)
        );
    }
    write_atomic(&dir.join("summary.csv"), csv.as_bytes())?;
    // results.json
    let mut runs: Vec<serde_json::Value> = data
        .records
        .values()
        .map(|r| {
            serde_json::json!({
                "id": r.spec.id,
                "kind": r.spec.kind,
                "sigma3_mpa": r.spec.sigma3(),
                "test": r.spec.config.test.kind,
                "material": r.spec.config.material,
                "config": r.spec.config,
                "outcome": r.result.as_ref().ok(),
                "error": r.result.as_ref().err(),
            })
        })
        .collect();
    runs.sort_by(|a, b| a["id"].as_str().cmp(&b["id"].as_str()));
    let json = serde_json::json!({
        "rockdem_version": env!("CARGO_PKG_VERSION"),
        "mode": data.mode,
        "wall_clock_s": wall_clock_s,
        "plan": plan,
        "specimens": data.specimens,
        "runs": runs,
        "calibrations": data.calibrations,
        "summary": rows,
        "figures": figs.written,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| Error::Setup(e.to_string()))?;
    write_atomic(&dir.join("results.json"), text.as_bytes())?;
    Ok(rows)
}

fn p_model() -> &'static str {
    "model"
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

//! The cross-validation's files: `crossval.txt` (one line per engine run, one table per
//! comparison), `crossval.json` (the whole [`CrossvalReport`]) and `curves.svg` (deviatoric stress
//! q [MPa] against axial strain from the start of loading [%] of every run with a curve; external
//! engines dashed).

use super::{CrossvalReport, EngineName, RunStatus, Verdict};
use crate::error::Result;
use crate::lab::specimen::write_atomic;
use crate::report::plot::{Plot, Series};
use std::fmt::Write as _;
use std::path::Path;

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.prec$}"),
        _ => "-".into(),
    }
}

/// Plain-text report: one line per engine run, one table per comparison.
pub fn format_report(r: &CrossvalReport) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "rockdem {} crossval — {}, sigma3 = {} MPa",
        r.rockdem_version, r.name, r.sigma3_mpa
    );
    let _ = writeln!(
        o,
        "specimen: {} particles, {} bond pairs, D {:.2} mm x H {:.2} mm (scale {}); bonded runs betabar = {}",
        r.particles,
        r.bond_pairs,
        r.diameter_mm,
        r.height_mm,
        r.scale,
        r.moment_contribution_factor
    );
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "{:<40} {:<10} {:>10} {:>8} {:>8} {:>7} {:>11} {:>9} {:>8} {:>11} {:>7}",
        "run",
        "status",
        "q_peak MPa",
        "e_pk %",
        "E50 GPa",
        "nu",
        "cracks t/s",
        "tens.frac",
        "steps",
        "dt s",
        "wall s"
    );
    for e in &r.outcomes {
        let m = e.metrics;
        let cracks = match m.and_then(|m| m.cracks_tensile.zip(m.cracks_shear)) {
            Some((t, s)) => format!("{t}/{s}"),
            None => "n/a".into(),
        };
        let _ = writeln!(
            o,
            "{:<40} {:<10} {:>10} {:>8} {:>8} {:>7} {:>11} {:>9} {:>8} {:>11} {:>7.0}",
            e.label,
            e.status.short(),
            fmt_opt(m.map(|m| m.peak_deviatoric_stress_mpa), 3),
            fmt_opt(m.map(|m| 100.0 * m.axial_strain_at_peak), 3),
            fmt_opt(m.map(|m| m.youngs_modulus_tangent50_gpa), 4),
            fmt_opt(m.map(|m| m.poisson_ratio), 3),
            cracks,
            fmt_opt(m.and_then(|m| m.tensile_crack_fraction), 3),
            e.steps.map(|s| s.to_string()).unwrap_or_else(|| "-".into()),
            if e.dt_s.is_finite() {
                format!("{:.4e}", e.dt_s)
            } else {
                "-".into()
            },
            e.wall_clock_s
        );
    }
    for e in &r.outcomes {
        match &e.status {
            RunStatus::Ok => {}
            RunStatus::Missing { message }
            | RunStatus::Failed { message }
            | RunStatus::Unparsable { message } => {
                let _ = writeln!(o, "\n{} {}: {}", e.key, e.status.short(), message);
            }
        }
    }
    for c in &r.comparisons {
        let _ = writeln!(o);
        let verdict = match c.verdict {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::NotRun => "NOT RUN (an engine produced no result)",
        };
        let _ = writeln!(
            o,
            "{}: {}{}",
            c.title,
            verdict,
            if c.diagnostic { " [diagnostic]" } else { "" }
        );
        if !c.metrics.is_empty() {
            let _ = writeln!(
                o,
                "  {:<30} {:>12} {:>12} {:>11} {:>10}  result",
                "metric", c.reference, c.engine, "difference", "tolerance"
            );
        }
        for m in &c.metrics {
            let (d, t) = if m.relative {
                (
                    format!("{:+.1} %", 100.0 * m.difference),
                    m.tolerance
                        .map(|t| format!("±{:.0} %", 100.0 * t))
                        .unwrap_or_else(|| "-".into()),
                )
            } else {
                (
                    format!("{:+.3}", m.difference),
                    m.tolerance
                        .map(|t| format!("±{t:.2}"))
                        .unwrap_or_else(|| "-".into()),
                )
            };
            let res = match m.pass {
                Some(true) => "pass",
                Some(false) => "FAIL",
                None => "(info)",
            };
            let _ = writeln!(
                o,
                "  {:<30} {:>12.5} {:>12.5} {:>11} {:>10}  {}",
                m.metric, m.reference, m.value, d, t, res
            );
        }
        for l in &c.limitations {
            let _ = writeln!(o, "  - {l}");
        }
    }
    let _ = writeln!(
        o,
        "\nwall clock {:.0} s ({} run(s) at a time); files in {}",
        r.wall_clock_s,
        r.jobs,
        r.out_dir.display()
    );
    o
}

/// q against axial strain for every run with a curve.
pub fn curves_plot(r: &CrossvalReport) -> Plot {
    let mut plot = Plot::new(
        format!(
            "{}: deviatoric stress vs axial strain, sigma3 = {} MPa ({} particles)",
            r.name, r.sigma3_mpa, r.particles
        ),
        "axial strain [%]",
        "deviatoric stress q [MPa]",
    )
    .from_zero();
    for o in r.outcomes.iter().filter(|o| !o.curve.is_empty()) {
        let e0 = o.curve[0].axial_strain;
        let points = o
            .curve
            .iter()
            .map(|p| (100.0 * (p.axial_strain - e0), p.deviatoric_stress_mpa))
            .collect();
        let s = Series::line(o.label.clone(), points);
        plot = plot.with(if o.engine == EngineName::Rockdem {
            s
        } else {
            s.dashed()
        });
    }
    plot
}

/// Write `crossval.txt`, `crossval.json` and `curves.svg` into `out`.
pub(super) fn write_outputs(r: &CrossvalReport, out: &Path) -> Result<()> {
    write_atomic(&out.join("crossval.txt"), format_report(r).as_bytes())?;
    let json = serde_json::to_string_pretty(r)?;
    write_atomic(&out.join("crossval.json"), json.as_bytes())?;
    write_atomic(&out.join("curves.svg"), curves_plot(r).render().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::crossval::EngineOutcome;

    fn run(key: &str, engine: EngineName, curve: &[(f64, f64)]) -> EngineOutcome {
        EngineOutcome {
            key: key.into(),
            label: key.into(),
            engine,
            bonded: false,
            status: RunStatus::Ok,
            metrics: None,
            curve: curve
                .iter()
                .map(|&(e, q)| crate::lab::curve::CurvePoint {
                    step: 0,
                    time_s: 0.0,
                    axial_strain: e,
                    lateral_strain: 0.0,
                    volumetric_strain: e,
                    deviatoric_stress_mpa: q,
                    axial_stress_mpa: q + 3.0,
                    confining_stress_mpa: 3.0,
                    cracks_tensile: 0,
                    cracks_shear: 0,
                    unbalanced_force_ratio: 0.0,
                })
                .collect(),
            curve_points: curve.len(),
            steps: None,
            consolidation_steps: None,
            dt_s: f64::NAN,
            wall_clock_s: 0.0,
            dir: "x".into(),
        }
    }

    #[test]
    fn the_plot_has_one_series_per_curve_from_the_start_of_loading() {
        let r = CrossvalReport {
            rockdem_version: "0".into(),
            name: "t".into(),
            sigma3_mpa: 3.0,
            particles: 10,
            bond_pairs: 0,
            diameter_mm: 1.0,
            height_mm: 2.0,
            scale: 1.0,
            moment_contribution_factor: 0.0,
            jobs: 1,
            outcomes: vec![
                run(
                    "rockdem-unbonded",
                    EngineName::Rockdem,
                    &[(0.25, 0.0), (0.5, 1.0)],
                ),
                run("liggghts", EngineName::Liggghts, &[(0.0, 0.0), (0.01, 2.0)]),
                run("yade", EngineName::Yade, &[]),
            ],
            comparisons: Vec::new(),
            wall_clock_s: 0.0,
            out_dir: "x".into(),
        };
        let p = curves_plot(&r);
        assert_eq!(p.series.len(), 2);
        assert_eq!(p.series[0].points, [(0.0, 0.0), (25.0, 1.0)]);
        assert!(!p.series[0].dashed && p.series[1].dashed);
        let svg = p.render();
        assert_eq!(svg.matches("<path class=\"series\"").count(), 2);
    }
}

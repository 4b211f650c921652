//! `rockdem reproduce`: the analysis pieces (trend fits, verdicts, sensitivity ranking, cohesion
//! calibration), the SVG helper, the job-file export and gather, and one tiny end-to-end run.

use rockdem::lab::reference;
use rockdem::lab::study::RunConfig;
use rockdem::report::plot::{Plot, Series};
use rockdem::report::reproduce::{
    self, Finding, Form, Ours, Param, Plan, RunOptions, SearchStatus, SweepPlan, Verdict, best_fit,
    calibrate, fit_trend, judge_trend, parse_ranking, ranking, ranking_agreement, sensitivity,
    summary_rows, value_verdict,
};
use std::collections::BTreeMap;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1e-12)
}

#[test]
fn linear_data_fit_linear_best() {
    let x = [1.0, 2.0, 3.0, 4.0, 5.0];
    let y: Vec<f64> = x.iter().map(|v| 2.0 + 3.0 * v).collect();
    let f = fit_trend(Form::Linear, &x, &y).unwrap();
    assert!(close(f.a, 2.0, 1e-12) && close(f.b, 3.0, 1e-12));
    assert!(close(f.r2, 1.0, 1e-12));
    let p = fit_trend(Form::Power, &x, &y).unwrap();
    assert!(p.r2 < 1.0 - 1e-6, "power cannot be exact on an offset line");
    assert_eq!(best_fit(&x, &y).unwrap().form, Form::Linear);
}

#[test]
fn power_data_fit_power_best() {
    let x = [10.0, 20.0, 30.0, 40.0, 50.0];
    let y: Vec<f64> = x.iter().map(|v: &f64| 5.0 * v.powf(0.35)).collect();
    let p = fit_trend(Form::Power, &x, &y).unwrap();
    assert!(close(p.a, 5.0, 1e-9) && close(p.b, 0.35, 1e-9), "{p:?}");
    assert!(close(p.r2, 1.0, 1e-12));
    let l = fit_trend(Form::Linear, &x, &y).unwrap();
    assert!(l.r2 < p.r2);
    assert_eq!(best_fit(&x, &y).unwrap().form, Form::Power);
    // Power law impossible with non-positive values: linear only.
    assert!(fit_trend(Form::Power, &[0.0, 1.0, 2.0], &[1.0, 2.0, 3.0]).is_none());
    assert_eq!(
        best_fit(&[0.0, 1.0, 2.0], &[1.0, 2.0, 3.0]).unwrap().form,
        Form::Linear
    );
}

#[test]
fn r_squared_matches_hand_computation_and_skips_nan() {
    let x = [1.0, 2.0, 3.0, 4.0, f64::NAN];
    let y = [1.0, 3.0, 2.0, 4.0, 7.0];
    let f = fit_trend(Form::Linear, &x, &y).unwrap();
    // slope 0.8, intercept 0.5; residuals 0.3, 0.7, -1.1, 0.1 -> SSres 1.8, SStot 5.
    assert!(close(f.b, 0.8, 1e-12) && close(f.a, 0.5, 1e-12));
    assert!(close(f.r2, 1.0 - 1.8 / 5.0, 1e-12));
    assert_eq!(f.n, 4);
}

#[test]
fn trend_judgements() {
    let x = [0.2, 0.4, 0.6, 0.8, 1.0];
    let up: Vec<f64> = x.iter().map(|v| 10.0 + 40.0 * v).collect();
    assert_eq!(
        judge_trend("linear", Some(22.0), Some(55.0), &x, &up).verdict,
        Verdict::Reproduced
    );
    assert_eq!(
        judge_trend("none", None, None, &x, &up).verdict,
        Verdict::NotReproduced
    );
    let flat = [5.0, 5.1, 4.95, 5.05, 5.0];
    assert_eq!(
        judge_trend("none", None, None, &x, &flat).verdict,
        Verdict::Reproduced
    );
    let down: Vec<f64> = x.iter().map(|v: &f64| 3.0 * v.powf(-0.3)).collect();
    assert_eq!(
        judge_trend("negative_power_law", Some(5.2), Some(3.0), &x, &down).verdict,
        Verdict::Reproduced
    );
    // Increasing but not linear at all (R² < 0.9): direction only.
    let zig = [10.0, 30.0, 12.0, 31.0, 40.0];
    assert_eq!(
        judge_trend("linear", Some(1.0), Some(2.0), &x, &zig).verdict,
        Verdict::DirectionOnly
    );
    // Two points: the form cannot be tested.
    assert_eq!(
        judge_trend("linear", Some(1.0), Some(2.0), &[0.2, 1.0], &[1.0, 2.0]).verdict,
        Verdict::DirectionOnly
    );
    // Decreasing data against an increasing statement.
    assert_eq!(
        judge_trend("increasing", None, None, &x, &down).verdict,
        Verdict::NotReproduced
    );
    assert_eq!(
        judge_trend("linear", None, None, &[1.0], &[1.0]).verdict,
        Verdict::NotRun
    );
}

#[test]
fn sensitivity_ranking_of_the_papers_own_numbers() {
    // The paper's end values (§4.2–4.5): S = relative change over each range.
    let s = |a: f64, b: f64| sensitivity(&[0.0, 1.0], &[a, b]).unwrap();
    let list = vec![
        ("friction".to_string(), s(22.22, 33.40)),
        ("cohesion".to_string(), s(22.22, 107.89)),
        ("friction_angle".to_string(), s(22.22, 35.98)),
        ("stiffness_ratio".to_string(), s(22.22, 54.66)),
        ("effective_modulus".to_string(), 0.01),
    ];
    assert!(close(list[1].1, 3.8555, 1e-3));
    let r = ranking(&list);
    assert_eq!(
        r,
        [
            "cohesion",
            "stiffness_ratio",
            "friction_angle",
            "friction",
            "effective_modulus"
        ]
    );
    let paper = parse_ranking(
        &reference::get("sensitivity.peak_ranking")
            .unwrap()
            .trend
            .unwrap(),
    );
    assert_eq!(ranking_agreement(&paper, &r), (true, 6, 6));
    let swapped: Vec<String> = ["stiffness_ratio", "cohesion", "friction_angle", "friction"]
        .map(String::from)
        .to_vec();
    assert_eq!(ranking_agreement(&paper, &swapped), (false, 5, 6));
    // Sensitivity uses the runs at the extreme x, in any order; a negative change ranks by size.
    assert!(close(
        sensitivity(&[50.0, 10.0, 30.0], &[100.0, 20.0, 60.0]).unwrap(),
        4.0,
        1e-12
    ));
    assert_eq!(
        ranking(&[("a".into(), 0.5), ("b".into(), -0.9)]),
        ["b", "a"]
    );
}

#[test]
fn value_verdicts() {
    assert_eq!(value_verdict(22.39, 22.0, 0.1).1, Verdict::Within);
    let (e, v) = value_verdict(22.39, 30.0, 0.1);
    assert_eq!(v, Verdict::Differs);
    assert!(close(e.unwrap(), (30.0 - 22.39) / 22.39, 1e-12));
    assert_eq!(value_verdict(22.39, f64::NAN, 0.1).1, Verdict::NotRun);
}

#[test]
fn summary_rows_against_reference_entries() {
    let entries = reference::paper();
    let mut f = BTreeMap::new();
    f.insert("exp.peak.s3_3".to_string(), Finding::value(22.0));
    f.insert("exp.peak.s3_6".to_string(), Finding::value(20.0));
    f.insert(
        "sweep.coh.peak.gpm".to_string(),
        Finding::sweep(vec![10.0, 30.0, 50.0], vec![22.0, 65.0, 108.5]),
    );
    f.insert(
        "sweep.coh.crack_density.gpm".to_string(),
        Finding::sweep(vec![10.0, 30.0, 50.0], vec![0.9, 0.7, 0.5]).not_comparable("unit"),
    );
    f.insert(
        "sweep.coh.youngs.gpm".to_string(),
        Finding::sweep(vec![10.0, 30.0, 50.0], vec![5.2, 5.3, 5.25]),
    );
    f.insert(
        "exp.peak.s3_9".to_string(),
        Finding::new(Ours::Missing("not run".into())),
    );
    f.insert(
        "sensitivity.peak_ranking".to_string(),
        Finding::new(Ours::Ranking(
            ["cohesion", "stiffness_ratio", "friction_angle", "friction"]
                .map(String::from)
                .to_vec(),
        )),
    );
    f.insert(
        "model.gpm.mean_peak_error".to_string(),
        Finding::value(35.0).verdict(Verdict::NotReproduced),
    );
    let rows = summary_rows(&entries, &f, 0.1);
    // Every reference entry has at least one row.
    for e in &entries {
        assert!(rows.iter().any(|r| r.id == e.id), "no row for {}", e.id);
    }
    let get = |id: &str, part: &str| {
        rows.iter()
            .find(|r| r.id == id && r.part == part)
            .unwrap_or_else(|| panic!("row {id} ({part})"))
            .verdict
    };
    assert_eq!(get("exp.peak.s3_3", ""), Verdict::Within);
    assert_eq!(get("exp.peak.s3_6", ""), Verdict::Differs);
    assert_eq!(get("exp.peak.s3_9", ""), Verdict::NotRun);
    assert_eq!(get("sweep.coh.peak.gpm", "from"), Verdict::Within);
    assert_eq!(get("sweep.coh.peak.gpm", "to"), Verdict::Within);
    assert_eq!(get("sweep.coh.peak.gpm", "trend"), Verdict::Reproduced);
    assert_eq!(
        get("sweep.coh.crack_density.gpm", "from"),
        Verdict::NotComparable
    );
    assert_eq!(
        get("sweep.coh.crack_density.gpm", "trend"),
        Verdict::Reproduced
    );
    assert_eq!(get("sweep.coh.youngs.gpm", "mean"), Verdict::Within);
    assert_eq!(get("sweep.coh.youngs.gpm", "trend"), Verdict::Reproduced);
    assert_eq!(get("sensitivity.peak_ranking", ""), Verdict::Reproduced);
    assert_eq!(get("model.gpm.mean_peak_error", ""), Verdict::NotReproduced);
    assert_eq!(get("process.print_resolution", ""), Verdict::Input);
    assert_eq!(get("sweep.fa.peak.gpm", ""), Verdict::NotComparable);
    let r = rows
        .iter()
        .find(|r| r.id == "sweep.coh.peak.gpm" && r.part == "to")
        .unwrap();
    assert!(close(r.rel_error.unwrap(), (108.5 - 107.89) / 107.89, 1e-9));
}

#[test]
fn calibration_converges_and_detects_saturation() {
    // Linear response with an offset: reaches both targets within a few runs.
    for target in [5.70, 52.84] {
        let mut n = 0;
        let s = calibrate(target, 10.0, 0.01, 8, |c| {
            n += 1;
            Some(1.0 + 0.4 * c)
        });
        assert_eq!(s.status, SearchStatus::Converged, "{target}: {s:?}");
        assert!(n <= 4, "{target}: {n} runs");
        let best = s.points.last().unwrap();
        assert!((best.ucs_mpa - target).abs() <= 0.01 * target);
    }
    // Saturating response (tensile-limited): unreachable, not an endless search.
    let s = calibrate(52.84, 10.0, 0.01, 10, |c| Some((1.0 + 0.4 * c).min(25.0)));
    assert_eq!(s.status, SearchStatus::Unreachable, "{s:?}");
    assert!(s.points.len() <= 5);
    // Budget spent with a bracket: interpolated.
    // (10 -> 25 below, proportional step 12 -> 36 above.)
    let s = calibrate(30.0, 10.0, 1e-6, 2, |c| Some(c * c / 4.0));
    assert_eq!(s.status, SearchStatus::Bracketed, "{s:?}");
    let c = reproduce::interpolate_cohesion(&s.points, 30.0).unwrap();
    assert!(close(c, 10.0 + 5.0 * 2.0 / 11.0, 1e-9), "{c}");
    // A failed run stops the calibration.
    let s = calibrate(30.0, 10.0, 0.01, 5, |_| None);
    assert_eq!(s.status, SearchStatus::Failed);
}

#[test]
fn svg_is_well_formed_with_one_path_per_series() {
    let plot = Plot::new("A & B <test>", "x [-]", "y [MPa]")
        .with(Series::line(
            "line",
            vec![(0.0, 0.0), (1.0, 2.0), (2.0, 1.5)],
        ))
        .with(Series::scatter(
            "dots",
            vec![(0.5, 1.0), (1.5, f64::NAN), (1.8, 2.2)],
        ))
        .with(Series::line_markers("marked", vec![(0.0, 1.0), (2.0, 3.0)]).dashed())
        .with(Series::line("empty", vec![]))
        .reference_point("paper", 1.0, 2.5)
        .reference_hline("paper line", 0.5)
        .note("note");
    let svg = plot.render();
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(svg.trim_end().ends_with("</svg>"));
    assert_eq!(svg.matches("<svg").count(), 1);
    assert_eq!(svg.matches("</svg>").count(), 1);
    assert_eq!(svg.matches("<path class=\"series\"").count(), 4);
    assert_eq!(svg.matches("<path class=\"reference\"").count(), 2);
    assert!(svg.contains("A &amp; B &lt;test&gt;"));
    assert!(!svg.contains("NaN") && !svg.contains("inf"));
    // Every element is closed: paths self-closing, open/close counts of containers balance.
    for tag in ["defs", "text", "title", "clipPath", "marker"] {
        assert_eq!(
            svg.matches(&format!("<{tag}")).count(),
            svg.matches(&format!("</{tag}>")).count(),
            "{tag}"
        );
    }
    for p in svg.split("<path").skip(1) {
        let end = p.find('>').unwrap();
        assert!(p[..end].ends_with('/'), "unclosed path");
    }
    // Deterministic.
    assert_eq!(svg, plot.render());
    // Degenerate ranges still render.
    let one = Plot::new("t", "x", "y")
        .with(Series::scatter("p", vec![(1.0, 1.0)]))
        .render();
    assert!(one.contains("<path class=\"series\""));
}

fn tiny_plan() -> Plan {
    let mut p = Plan::quick();
    p.set_scale(0.3);
    p.hpm = None;
    p.gpm_baseline_mpa = vec![3.0];
    p.hpm_baseline_mpa = vec![];
    p.sweeps = vec![SweepPlan {
        param: Param::Cohesion,
        values: vec![10.0, 20.0],
    }];
    p
}

#[test]
fn job_export_lists_every_job_and_each_parses() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("jobs");
    let mut plan = tiny_plan();
    // σ̄c = c̄ in the base, so the run at c̄ = 10 MPa is the same in both tensile modes.
    plan.gpm.material.bond_tensile_strength_mpa = plan.gpm.material.bond_cohesion_mpa;
    plan.sweeps.push(SweepPlan {
        param: Param::EffectiveModulus,
        values: vec![1.0, 9.0],
    });
    if let Some(c) = &mut plan.cyclic {
        c.grid_mpa = vec![5.0, 10.0, 50.0];
    }
    let opts = RunOptions {
        quiet: true,
        ..Default::default()
    };
    let m = reproduce::export_jobs(&plan, &dir, &opts).unwrap();
    // base (= c̄ 10 = E* 1), c̄ 20, E* 9; grid: 3 fixed + 3 tied, c̄ = 10 shared by both modes.
    let fixed = plan.fixed_runs().unwrap();
    let grid = plan.grid_runs();
    assert_eq!(fixed.len(), 3);
    assert_eq!(grid.len(), 5);
    assert_eq!(m.jobs.len(), fixed.len() + grid.len());
    let back = reproduce::read_manifest(&dir).unwrap();
    assert_eq!(back, m);
    let mut keys = std::collections::HashSet::new();
    for (k, j) in m.jobs.iter().enumerate() {
        assert_eq!(j.index, k);
        let path = dir.join(&j.config);
        let cfg = RunConfig::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        cfg.validate().unwrap();
        assert_eq!(cfg.engine.threads, 1);
        let sp = cfg.specimen_path.clone().unwrap();
        assert!(sp.join("specimen.json").is_file(), "{}", sp.display());
        assert!(
            keys.insert(reproduce::run_key(j.kind, &cfg)),
            "duplicate job"
        );
    }
    let slurm = std::fs::read_to_string(dir.join("slurm.sh")).unwrap();
    assert!(slurm.contains(&format!("#SBATCH --array=0-{}", m.jobs.len() - 1)));
    // Gathering before any job ran: a complete report, every run "not run".
    let out = tmp.path().join("report");
    let r = reproduce::gather(&dir, &out, &opts).unwrap();
    assert_eq!(r.runs_with_results, 0);
    assert!(out.join("report.md").is_file());
    assert!(
        r.rows
            .iter()
            .filter(|r| r.id.starts_with("exp.peak"))
            .all(|r| r.verdict == Verdict::NotRun)
    );
}

#[test]
fn tiny_end_to_end_run_writes_report_and_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("repro");
    let mut plan = tiny_plan();
    plan.cyclic = None;
    let opts = RunOptions {
        threads: 2,
        quiet: true,
        ..Default::default()
    };
    let r = reproduce::run_plan(&plan, &out, &opts).unwrap();
    assert_eq!(r.runs_with_results, 2, "base (= c̄ 10) and c̄ 20");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for s in [
        "## 2 Baseline",
        "## 7 Summary",
        "figures/baseline_gpm_curves.svg",
        "figures/sweep_coh_peak.svg",
    ] {
        assert!(md.contains(s), "report lacks {s}");
    }
    for f in [
        "baseline_gpm_curves.svg",
        "sweep_coh_peak.svg",
        "sweep_coh_gpm_curves.svg",
        "cracks_tensile_share.svg",
    ] {
        let svg = std::fs::read_to_string(out.join("figures").join(f)).unwrap();
        assert!(svg.trim_end().ends_with("</svg>"), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), r.rows.len() + 1);
    assert!(out.join("results.json").is_file());
    assert!(out.join("runs/gpm-base-s3_3/curve.csv").is_file());
    let q = r
        .rows
        .iter()
        .find(|r| r.id == "exp.peak.s3_3")
        .unwrap()
        .verdict;
    assert!(matches!(q, Verdict::Within | Verdict::Differs));
    // Re-rendering from results.json + runs/ gives the same table (nothing re-run).
    let again = tmp.path().join("again");
    let r2 = reproduce::rerender(&out, &again, &opts).unwrap();
    assert_eq!(r2.rows, r.rows);
    assert_eq!(
        std::fs::read_to_string(again.join("summary.csv")).unwrap(),
        csv
    );
}

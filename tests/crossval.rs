//! Cross-validation on the reduced GPM specimen (scale 0.5, ~900 spheres) at σ3 = 3 MPa:
//! rockdem vs YADE JCFpm (bonded, exact mapping: β̄ = 0 and no bond moment stiffness) and rockdem unbonded vs LIGGGHTS-PUBLIC.
//!
//! Why scale 0.5: on the 309-sphere specimen of scale 0.35 the same comparison gave E50 −5.1 %
//! (tolerance ±5 %), peak −1.8 %; on scale 0.5, E50 −4.3 %, peak −8.2 %: the sample-to-sample
//! scatter of a few hundred spheres is of the order of the tolerance, so the larger reduced
//! specimen is used (both numbers and the full-size comparison are in docs/guide.md).
//!
//! The engines run once (shared by the tests below, in parallel on the available cores; about a
//! minute on 2 cores). Tests that need YADE or LIGGGHTS **fail** when `CI=true` and the engine is
//! missing, and are skipped locally with the install command printed.
//!
//! The tolerances are the crossval defaults (src/report/crossval/): YADE E50 ±5 %, peak ±10 %,
//! tensile-crack fraction ±0.10; LIGGGHTS peak and E50 ±10 %. They are asserted as they are: a
//! comparison that does not agree fails with the measured table and the documented reason.

use rockdem::lab::study::RunConfig;
use rockdem::report::crossval::{
    self, CrossvalConfig, CrossvalReport, EngineName, RunStatus, Verdict, find_executable,
};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn config_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src/decks/configs/crossval-gpm.toml")
}

fn reduced_config() -> (RunConfig, CrossvalConfig) {
    let (mut cfg, mut xv) = crossval::read_config(&config_path()).unwrap();
    cfg.specimen.scale = 0.5;
    xv.sigma3_mpa = Some(3.0);
    (cfg, xv)
}

fn in_ci() -> bool {
    std::env::var("CI").map(|v| v == "true").unwrap_or(false)
}

/// True when the engine can run; otherwise fails in CI and returns false (skip) locally.
fn engine_available(command: &str) -> bool {
    if find_executable(command).is_some() {
        return true;
    }
    let msg = format!("`{command}` is not installed: {}", crossval::INSTALL_HINT);
    if in_ci() {
        panic!("CI=true and {msg}");
    }
    eprintln!("skipping: {msg}");
    false
}

struct Shared {
    report: CrossvalReport,
    text: String,
    _dir: tempfile::TempDir,
}

/// One cross-validation with every installed engine, shared by the tests of this binary.
fn shared() -> &'static Shared {
    static S: OnceLock<Shared> = OnceLock::new();
    S.get_or_init(|| {
        let (cfg, xv) = reduced_config();
        let mut engines = vec![EngineName::Rockdem];
        if find_executable(&xv.yade.command).is_some() {
            engines.push(EngineName::Yade);
        }
        if find_executable(&xv.liggghts.command).is_some() {
            engines.push(EngineName::Liggghts);
        }
        let dir = tempfile::tempdir().unwrap();
        let keep = std::env::var_os("ROCKDEM_CROSSVAL_KEEP").map(PathBuf::from);
        let out = keep.clone().unwrap_or_else(|| dir.path().join("crossval"));
        let report = crossval::run_crossval(&cfg, &xv, &engines, &out, true).unwrap();
        let text = crossval::format_report(&report);
        eprintln!("{text}");
        Shared {
            report,
            text,
            _dir: dir,
        }
    })
}

fn assert_comparison(engine_key: &str, why: &str) {
    let s = shared();
    let o = s
        .report
        .outcome(engine_key)
        .unwrap_or_else(|| panic!("{engine_key} did not run:\n{}", s.text));
    assert_eq!(
        o.status,
        RunStatus::Ok,
        "{engine_key} did not produce results:\n{}",
        s.text
    );
    let c = s
        .report
        .comparisons
        .iter()
        .find(|c| c.engine == engine_key && !c.diagnostic)
        .unwrap_or_else(|| panic!("no comparison for {engine_key}:\n{}", s.text));
    let failed: Vec<String> = c
        .metrics
        .iter()
        .filter(|m| m.pass == Some(false))
        .map(|m| format!("{} ({:+.3})", m.metric, m.difference))
        .collect();
    assert_eq!(
        c.verdict,
        Verdict::Pass,
        "{}: outside tolerance: {}.\n{why}\n{}",
        c.title,
        failed.join(", "),
        s.text
    );
}

#[test]
fn yade_jcfpm_agrees_with_rockdem_bonded() {
    let (_, xv) = reduced_config();
    if !engine_available(&xv.yade.command) {
        return;
    }
    assert_comparison(
        "yade",
        "The crossval config maps exactly onto JCFpm (betabar = 0, bond_moment_stiffness = false); \
         the remaining documented differences are the friction of rockdem's sliding linear part \
         beside an intact bond, the polygonal sleeve and YADE's damping variant.",
    );
}

/// PFC's bond bending/twisting stiffness (present also for β̄ = 0) is what JCFpm cannot represent:
/// switching it on in rockdem (the diagnostic run) must move every judged metric away from YADE,
/// i.e. the exact mapping agrees better than the PFC-default bond.
#[test]
fn pfc_bond_moment_stiffness_is_what_jcfpm_lacks() {
    let (cfg, xv) = reduced_config();
    if !engine_available(&xv.yade.command) {
        return;
    }
    assert!(
        !cfg.material.bond_moment_stiffness,
        "the crossval config is the exact JCFpm mapping"
    );
    let s = shared();
    let main = s
        .report
        .comparisons
        .iter()
        .find(|c| c.engine == "yade" && !c.diagnostic)
        .unwrap_or_else(|| panic!("no YADE comparison:\n{}", s.text));
    let diag = s
        .report
        .comparisons
        .iter()
        .find(|c| c.engine == "yade" && c.diagnostic)
        .unwrap_or_else(|| panic!("no diagnostic comparison:\n{}", s.text));
    for name in [
        "youngs_modulus_secant50_gpa",
        "peak_deviatoric_stress_mpa",
        "tensile_crack_fraction",
    ] {
        let (a, b) = (main.metric(name).unwrap(), diag.metric(name).unwrap());
        assert!(
            a.difference.abs() < b.difference.abs(),
            "{name}: adding PFC's bond moment stiffness should increase the difference to YADE \
             ({:+.3} -> {:+.3}):\n{}",
            a.difference,
            b.difference,
            s.text
        );
    }
}

/// One ~900-sphere granular specimen is too small for a ±10 % judgement of a modulus. Over ten
/// specimens (seeds 1–5, each built by the engine before and after the block-wise force sums,
/// which changed the rounding and so the packings) the rockdem − LIGGGHTS difference
/// had a mean of +5 % and a standard deviation of 6 % for the tangent E50 and 4.5 % for the
/// secant E50: a single specimen misses ±10 % about one time in five with neither engine in
/// error. So the judged metrics are compared on the mean over three specimens (seeds 1, 2, 3;
/// standard error ≈ 3.6 %), with the crossval config's own tolerances.
#[test]
fn liggghts_agrees_with_rockdem_unbonded() {
    let (cfg, xv) = reduced_config();
    if !engine_available(&xv.liggghts.command) {
        return;
    }
    let first = shared();
    let mut comparisons = vec![liggghts_comparison(&first.report, &first.text)];
    // Seeds 2 and 3 at once (LIGGGHTS and the rockdem unbonded reference only).
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<(CrossvalReport, String)> = std::thread::scope(|scope| {
        let handles: Vec<_> = [2, 3]
            .map(|seed| {
                let mut c = cfg.clone();
                c.specimen.seed = seed;
                let (xv, out) = (&xv, dir.path().join(format!("seed{seed}")));
                scope.spawn(move || {
                    let report =
                        crossval::run_crossval(&c, xv, &[EngineName::Liggghts], &out, true)
                            .unwrap();
                    let text = crossval::format_report(&report);
                    (report, text)
                })
            })
            .into_iter()
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (report, text) in &runs {
        eprintln!("{text}");
        comparisons.push(liggghts_comparison(report, text));
    }
    let mut table = String::new();
    let mut failed = Vec::new();
    for m in comparisons[0]
        .metrics
        .iter()
        .filter(|m| m.tolerance.is_some())
    {
        let values: Vec<(f64, f64)> = comparisons
            .iter()
            .map(|c| {
                let x = c.metric(&m.metric).expect("same metrics for every seed");
                (x.reference, x.value)
            })
            .collect();
        let mean = |f: fn(&(f64, f64)) -> f64| values.iter().map(f).sum::<f64>() / 3.0;
        let (rockdem, liggghts) = (mean(|v| v.0), mean(|v| v.1));
        let diff = if m.relative {
            (liggghts - rockdem) / rockdem.abs()
        } else {
            liggghts - rockdem
        };
        let tol = m.tolerance.unwrap();
        let ok = diff.abs() <= tol;
        table.push_str(&format!(
            "  {:<30} rockdem {rockdem:.5} liggghts {liggghts:.5} difference {diff:+.3} (tolerance ±{tol}) {}\n  per seed: {values:?}\n",
            m.metric,
            if ok { "pass" } else { "FAIL" }
        ));
        if !ok {
            failed.push(m.metric.clone());
        }
    }
    eprintln!("LIGGGHTS vs rockdem (unbonded), mean of seeds 1, 2, 3:\n{table}");
    assert!(
        failed.is_empty(),
        "LIGGGHTS vs rockdem (unbonded), mean of three specimens: outside tolerance: {}.\n\
         LIGGGHTS cannot check bonds, cracks or Cundall local damping (viscous contact damping \
         instead).\n{table}",
        failed.join(", ")
    );
}

fn liggghts_comparison(report: &CrossvalReport, text: &str) -> crossval::Comparison {
    let o = report
        .outcome("liggghts")
        .unwrap_or_else(|| panic!("liggghts did not run:\n{text}"));
    assert_eq!(
        o.status,
        RunStatus::Ok,
        "liggghts did not produce results:\n{text}"
    );
    report
        .comparisons
        .iter()
        .find(|c| c.engine == "liggghts" && !c.diagnostic)
        .unwrap_or_else(|| panic!("no comparison for liggghts:\n{text}"))
        .clone()
}

#[test]
fn rockdem_reference_runs_use_one_fixed_time_step() {
    let s = shared();
    let b = s.report.outcome("rockdem-bonded").unwrap();
    let u = s.report.outcome("rockdem-unbonded");
    assert_eq!(b.status, RunStatus::Ok, "{}", s.text);
    assert!(b.dt_s > 0.0);
    if let Some(y) = s.report.outcome("yade") {
        assert_eq!(y.dt_s, b.dt_s, "YADE runs with rockdem's time step");
    }
    if let (Some(u), Some(l)) = (u, s.report.outcome("liggghts")) {
        assert_eq!(
            l.dt_s, u.dt_s,
            "LIGGGHTS runs with rockdem's (unbonded) time step"
        );
    }
    let svg = std::fs::read_to_string(s.report.out_dir.join("curves.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<path class=\"series\""));
    assert!(s.report.out_dir.join("crossval.json").exists());
}

/// Missing and crashing engines get a clear line; the other results are kept. Quick: a short
/// test on the reduced specimen with fake engine commands.
#[test]
fn missing_or_crashing_engine_is_reported_and_others_kept() {
    let (mut cfg, mut xv) = reduced_config();
    cfg.test.max_axial_strain = 0.002;
    cfg.test.record_every_strain = 0.0001;
    xv.diagnose_bond_moments = false;
    xv.yade.command = "/nonexistent/yade".into();
    xv.liggghts.command = "false".into();
    if find_executable("false").is_none() {
        eprintln!("skipping: no `false` executable");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let report = crossval::run_crossval(
        &cfg,
        &xv,
        &[EngineName::Rockdem, EngineName::Yade, EngineName::Liggghts],
        dir.path(),
        true,
    )
    .unwrap();
    let text = crossval::format_report(&report);
    let y = report.outcome("yade").unwrap();
    match &y.status {
        RunStatus::Missing { message } => {
            assert!(
                message.contains("apt-get install -y yade liggghts"),
                "{message}"
            )
        }
        s => panic!("yade should be missing, got {s:?}\n{text}"),
    }
    let l = report.outcome("liggghts").unwrap();
    match &l.status {
        RunStatus::Failed { message } => assert!(message.contains("exited"), "{message}"),
        s => panic!("liggghts should have failed, got {s:?}\n{text}"),
    }
    for k in ["rockdem-bonded", "rockdem-unbonded"] {
        let o = report.outcome(k).unwrap();
        assert_eq!(o.status, RunStatus::Ok, "{text}");
        assert!(o.metrics.is_some(), "{k} keeps its results:\n{text}");
    }
    assert!(
        report
            .comparisons
            .iter()
            .all(|c| c.verdict == Verdict::NotRun),
        "{text}"
    );
    assert!(
        text.contains("yade MISSING") && text.contains("liggghts FAILED"),
        "{text}"
    );
}

#[test]
fn unparsable_outputs_are_reported_with_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let curve = dir.path().join("curve.csv");
    std::fs::write(&curve, "step,time_s\n1,garbage\n").unwrap();
    let e = format!("{:#}", crossval::parse_curve(&curve).unwrap_err());
    assert!(e.contains("curve.csv"), "{e}");
    let cracks = dir.path().join("cracks_yade.txt");
    std::fs::write(
        &cracks,
        "iter time p0 p1 p2 type size norm0 norm1 norm2 nrg onJnt\n10 0 0 0 0 1 0 0 0 1 0 0\n12 0 0 0 0 2 0 0 0 1 0 0\n5 0 0 0 0 1 0 0 0 1 0 0\n",
    )
    .unwrap();
    assert_eq!(crossval::parse_yade_cracks(&cracks, 6).unwrap(), (1, 1));
    std::fs::write(&cracks, "iter time\n10 0 0 0 0 7\n").unwrap();
    let e = format!("{:#}", crossval::parse_yade_cracks(&cracks, 0).unwrap_err());
    assert!(e.contains("not a crack record"), "{e}");
}

/// The GPM of the text-implied config at scale 0.3 (184 spheres), σ3 = 3 MPa, as the YADE
/// laboratory runs it.
fn yade_lab_model(effect: Option<rockdem::lab::effects::Effect>) -> RunConfig {
    let mut m = RunConfig::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/gpm-text-implied.toml"),
    )
    .unwrap();
    m.specimen.scale = 0.3;
    // The model both engines run: JCFpm's bonds carry no moment.
    m.material.bond_moment_stiffness = false;
    m.material.moment_contribution_factor = 0.0;
    m.test.confining_mpa = vec![3.0];
    m.test.axial_strain_rate_per_s = 10.0;
    m.effects.extend(effect);
    m
}

/// YADE plays the laboratory (`rockdem synthesize --engine yade`): its curves are written and
/// read back as a user's measurement file, and a hidden effect travels in YADE's own terms.
/// Physical check: with 30 % of the bonds left out the YADE specimen is weaker. Measured at this
/// size: 6.80 MPa without, 5.30 MPa with (−22 %); asked: at least 10 % weaker.
#[test]
fn yade_plays_the_laboratory_with_a_hidden_effect() {
    if !engine_available("yade") {
        return;
    }
    use rockdem::lab::effects::{Effect, partial_bonding::PartialBonding};
    use rockdem::report::crossval::synthesize::yade_tests;
    let dir = tempfile::tempdir().unwrap();
    let mut peaks = Vec::new();
    for (name, effect) in [
        ("clean", None),
        (
            "partial",
            Some(Effect::PartialBonding(PartialBonding {
                unbonded_fraction: 0.3,
                ..PartialBonding::default()
            })),
        ),
    ] {
        let model = yade_lab_model(effect);
        let work = dir.path().join(format!("{name}.yade"));
        let tests = yade_tests(&model, &[3.0], &work, &rockdem::exec::Executor::Local).unwrap();
        let file = dir.path().join(format!("{name}.csv"));
        rockdem::lab::simulate::write_synthetic_curves_of(
            &file,
            &tests,
            0.0,
            1,
            60,
            "YADE JCFpm curves",
            true,
        )
        .unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.starts_with("# synthetic measurements written by rockdem (YADE JCFpm curves"));
        let measured = rockdem::lab::measured::Measurements::read(&file).unwrap();
        let q = measured
            .summary_at(3.0)
            .and_then(|s| s.peak_deviatoric_stress_mpa)
            .expect("a peak from the YADE curve");
        assert!(q.is_finite() && q > 1.0, "{name}: YADE peak {q} MPa");
        // The crack counts are YADE's bond breaks since the start of loading: cumulative, the
        // tensile ones a part of all (the reader checks that), and some by the end of the test.
        let counts: Vec<(f64, f64)> = measured.curves[0]
            .points
            .iter()
            .map(|p| (p.cracks.unwrap(), p.tensile_cracks.unwrap()))
            .collect();
        assert!(
            counts
                .windows(2)
                .all(|w| w[1].0 >= w[0].0 && w[1].1 >= w[0].1),
            "{name}: crack counts fall along the curve"
        );
        assert!(
            counts[counts.len() - 1].0 > 0.0,
            "{name}: YADE broke no bond"
        );
        assert!(
            work.join("s3-3").join("yade").is_dir(),
            "{name}: the YADE run folder"
        );
        peaks.push(q);
    }
    eprintln!(
        "YADE peaks: clean {:.3} MPa, 30 % bonds left out {:.3} MPa",
        peaks[0], peaks[1]
    );
    assert!(
        peaks[1] < 0.9 * peaks[0],
        "bonds left out did not weaken the YADE specimen: {peaks:?}"
    );
}

/// The YADE deck runs rockdem's unload–reload cycles: one loop at the given strain, unloaded to
/// the given fraction of q, and its unloading modulus survives the trip through a lab file.
/// Physical check: the specimen unloads stiffer than its loading secant to the reversal point.
#[test]
fn yade_runs_the_unload_reload_cycles_of_the_protocol() {
    if !engine_available("yade") {
        return;
    }
    use rockdem::report::crossval::synthesize::yade_tests;
    let dir = tempfile::tempdir().unwrap();
    let mut model = yade_lab_model(None);
    model.test.max_axial_strain = 0.008;
    model.test.unload_reload = Some(rockdem::lab::cycles::UnloadReload {
        at_axial_strain: vec![0.004],
        to_fraction: 0.3,
    });
    let work = dir.path().join("cycles.yade");
    let tests = yade_tests(&model, &[3.0], &work, &rockdem::exec::Executor::Local).unwrap();
    let l = match &tests[0].loops[..] {
        [l] => *l,
        other => panic!("one loop expected, YADE gave {other:?}"),
    };
    assert!(
        l.top_strain >= 0.004 && l.top_strain < 0.004 + 1e-6,
        "{l:?}"
    );
    assert!(l.bottom_q_mpa <= 0.3 * l.top_q_mpa, "{l:?}");
    // The cross-validation beside it reports both engines' unloading moduli.
    let report = std::fs::read_to_string(work.join("s3-3").join("crossval.txt")).unwrap();
    assert!(report.contains("unloading_modulus_gpa_loop1"), "{report}");
    let secant = l.top_q_mpa / l.top_strain / 1e3;
    eprintln!("YADE loop: {l:?}; loading secant {secant:.4} GPa");
    assert!(l.unloading_modulus_gpa > secant, "{l:?}, secant {secant}");
    let file = dir.path().join("cycles.csv");
    rockdem::lab::simulate::write_synthetic_curves_of(&file, &tests, 0.0, 1, 60, "YADE", true)
        .unwrap();
    let measured = rockdem::lab::measured::Measurements::read(&file).unwrap();
    let read = measured.curves[0].loops[0].unloading_modulus_gpa;
    assert!(
        (read - l.unloading_modulus_gpa).abs() <= 1e-6 * l.unloading_modulus_gpa,
        "{read} read back, {} run",
        l.unloading_modulus_gpa
    );
}

/// `yade_tests` on `model` must fail before any run: returns its error, after checking that the
/// work folder was not created.
fn refused_yade_laboratory(model: &RunConfig) -> String {
    let dir = tempfile::tempdir().unwrap();
    let work = dir.path().join("lab.yade");
    let e = rockdem::report::crossval::synthesize::yade_tests(
        model,
        &[3.0],
        &work,
        &rockdem::exec::Executor::Local,
    )
    .unwrap_err()
    .to_string();
    assert!(
        !work.exists(),
        "a refused synthesis left {}",
        work.display()
    );
    e
}

/// An effect the YADE deck does not carry is refused by name before any run, and nothing is
/// written.
#[test]
fn yade_laboratory_refuses_an_effect_its_deck_lacks() {
    use rockdem::lab::effects::{Effect, rolling_resistance::RollingResistance};
    let model = yade_lab_model(Some(
        Effect::RollingResistance(RollingResistance::default()),
    ));
    let e = refused_yade_laboratory(&model);
    assert!(
        e.contains("rolling_resistance") && e.contains("does not carry"),
        "{e}"
    );
}

/// A model whose bonds carry moments is refused by name before any run, and nothing is written:
/// YADE's curves would be those of the moment-free model, not of this one.
#[test]
fn yade_laboratory_refuses_a_model_with_bond_moments() {
    let mut model = yade_lab_model(None);
    model.material.bond_moment_stiffness = true;
    model.material.moment_contribution_factor = 1.0;
    let e = refused_yade_laboratory(&model);
    assert!(
        e.contains("material.bond_moment_stiffness = true") && e.contains("allowed"),
        "{e}"
    );
}

/// A folder whose cases were made before the base had moment-free bonds is not resumed: its
/// truths carried moments that YADE dropped, and a mixed matrix would compare two laboratories.
#[test]
fn yade_laboratory_does_not_resume_a_folder_of_moment_carrying_truths() {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/yade_laboratory.sh");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lab");
    std::fs::create_dir_all(out.join("clean")).unwrap();
    std::fs::write(out.join(".yade-laboratory"), "").unwrap();
    std::fs::write(out.join("clean").join("truth.toml"), "name = \"old\"\n").unwrap();
    let o = std::process::Command::new("bash")
        .arg(script)
        .arg(&out)
        .args(["--resume", "--cases", "clean"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "resumed: {err}");
    assert!(
        err.contains("base.toml") && err.contains("new folder"),
        "{err}"
    );
    assert!(!out.join("base.toml").exists(), "wrote into the old folder");
}

/// A case's lab noise has the same seed whichever cases run with it, and `--plan` writes nothing
/// and needs no YADE.
#[test]
fn yade_laboratory_seeds_a_case_by_its_name_not_its_place_in_the_list() {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/yade_laboratory.sh");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lab");
    let plan = |cases: &str| {
        let o = std::process::Command::new("bash")
            .arg(script)
            .arg(&out)
            .args(["--cases", cases, "--plan"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let alone = plan("bond_stiffness_scatter");
    let second = plan("layer_anisotropy bond_stiffness_scatter");
    assert_eq!(alone.trim(), "bond_stiffness_scatter noise seed 14");
    assert_eq!(second.lines().nth(1), Some(alone.trim()));
    assert!(!out.exists(), "--plan wrote {}", out.display());
}

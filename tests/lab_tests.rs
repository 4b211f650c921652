//! The lab-test protocols on reduced specimens: servo confinement during loading, loading-rate
//! independence of the modulus, thread-count and save/reload invariance, checkpoint/resume, UCS,
//! and bad input.

use rockdem::fit::evaluator::Evaluator;
use rockdem::lab::config::{EngineConfig, EngineParams, Material, MaterialConfig};
use rockdem::lab::genesis::{Specimen, SpecimenConfig};
use rockdem::lab::observe::{Observer, Phase, Silent, TestProgress};
use rockdem::lab::protocol::{TestConfig, TestKind, TestRun};
use rockdem::lab::study::{RunConfig, run_study};
use std::sync::OnceLock;

mod common;

fn material() -> Material {
    MaterialConfig::default().validate().unwrap()
}

fn engine(threads: usize) -> EngineParams {
    EngineConfig {
        threads,
        ..Default::default()
    }
    .validate()
    .unwrap()
}

/// A reduced GPM specimen (scale 0.35: ≈ 9 × 18 mm, ~300 particles), generated once per binary.
fn specimen() -> &'static Specimen {
    static S: OnceLock<Specimen> = OnceLock::new();
    S.get_or_init(|| common::reduced_gpm(0.35, 5))
}

fn test_config(rate: f64, max_strain: f64) -> TestConfig {
    TestConfig {
        axial_strain_rate_per_s: rate,
        max_axial_strain: max_strain,
        record_every_strain: max_strain / 50.0,
        ..Default::default()
    }
}

fn run_to_end(run: &mut TestRun) {
    while !run.is_done() {
        run.advance(10_000).unwrap();
    }
}

#[test]
fn servo_holds_sigma3_within_two_percent_during_triaxial_loading() {
    let mut run = TestRun::new(
        specimen(),
        &material(),
        &engine(2),
        &test_config(2.0, 0.006),
        3.0,
    )
    .unwrap();
    run_to_end(&mut run);
    assert!(run.curve.len() > 40);
    let worst = run
        .curve
        .iter()
        .map(|c| (c.confining_stress_mpa - 3.0).abs() / 3.0)
        .fold(0.0, f64::max);
    // The servo corrects a relative error in ~1/α = 5 steps; at 2/s the sleeve stress moves by far
    // less than 1 % per step, so a 2 % band is a real check of the control loop.
    assert!(worst < 0.02, "σ3 strayed by {:.2} %", 100.0 * worst);
    let last = run.curve.last().unwrap();
    assert!(
        last.deviatoric_stress_mpa > 1.0,
        "the specimen must be loaded: q = {}",
        last.deviatoric_stress_mpa
    );
}

/// Secant modulus q/ε_a at 0.1 % axial strain (elastic range: few bonds broken), GPa.
fn modulus_at_strain(rate: f64) -> f64 {
    let mut run = TestRun::new(
        specimen(),
        &material(),
        &engine(2),
        &test_config(rate, 0.0012),
        3.0,
    )
    .unwrap();
    run_to_end(&mut run);
    let c = run
        .curve
        .iter()
        .find(|c| c.axial_strain >= 0.001)
        .expect("reached 0.1 %");
    c.deviatoric_stress_mpa / c.axial_strain / 1e3
}

#[test]
fn elastic_modulus_does_not_depend_on_loading_rate_once_quasi_static() {
    let e2 = modulus_at_strain(2.0);
    let e1 = modulus_at_strain(1.0);
    assert!(e1 > 0.1, "modulus {e1} GPa");
    // Halving a quasi-static rate must not change the modulus by more than 2 %.
    let rel = (e2 - e1).abs() / e1;
    assert!(
        rel < 0.02,
        "E = {e1:.4} GPa at 1/s, {e2:.4} GPa at 2/s ({:.2} %)",
        100.0 * rel
    );
}

#[test]
fn results_do_not_change_with_thread_count() {
    let cfg = test_config(4.0, 0.004);
    let mut a = TestRun::new(specimen(), &material(), &engine(1), &cfg, 6.0).unwrap();
    let mut b = TestRun::new(specimen(), &material(), &engine(2), &cfg, 6.0).unwrap();
    run_to_end(&mut a);
    run_to_end(&mut b);
    assert_eq!(a.curve, b.curve);
    assert_eq!(a.sim.breaks.len(), b.sim.breaks.len());
}

#[test]
fn saved_and_reloaded_specimen_reproduces_the_run() {
    let dir = tempfile::tempdir().unwrap();
    specimen().write(dir.path()).unwrap();
    let back = Specimen::read(dir.path()).unwrap();
    assert_eq!(back.spheres, specimen().spheres);
    assert_eq!(back.bonds, specimen().bonds);
    let cfg = test_config(4.0, 0.002);
    let mut a = TestRun::new(specimen(), &material(), &engine(2), &cfg, 3.0).unwrap();
    let mut b = TestRun::new(&back, &material(), &engine(2), &cfg, 3.0).unwrap();
    run_to_end(&mut a);
    run_to_end(&mut b);
    assert_eq!(a.curve, b.curve);
}

#[test]
fn checkpoint_and_resume_give_the_uninterrupted_result() {
    let cfg = test_config(4.0, 0.004);
    let mut whole = TestRun::new(specimen(), &material(), &engine(2), &cfg, 3.0).unwrap();
    run_to_end(&mut whole);
    let mut first = TestRun::new(specimen(), &material(), &engine(2), &cfg, 3.0).unwrap();
    // Interrupt in the middle of axial loading (after consolidation).
    let stop = whole.sim.step_count / 2;
    first.advance(stop).unwrap();
    assert!(first.load_start.is_some() && !first.is_done());
    let bytes = first.checkpoint(42).unwrap();
    drop(first);
    assert!(
        TestRun::restore(&bytes, 43, 1).is_err(),
        "a checkpoint of another setup must be refused"
    );
    let mut resumed = TestRun::restore(&bytes, 42, 1).unwrap();
    run_to_end(&mut resumed);
    assert_eq!(resumed.curve, whole.curve);
    assert_eq!(resumed.sim.step_count, whole.sim.step_count);
    let bits = |r: &TestRun| -> Vec<u64> {
        r.sim
            .particles
            .position
            .iter()
            .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    assert_eq!(bits(&resumed), bits(&whole));
}

#[test]
fn ucs_runs_without_a_sleeve_and_reaches_a_peak() {
    let cfg = TestConfig {
        kind: TestKind::Ucs,
        ..test_config(4.0, 0.02)
    };
    let mut run = TestRun::new(specimen(), &material(), &engine(2), &cfg, 0.0).unwrap();
    assert_eq!(run.sim.walls.len(), 2, "UCS has no lateral boundary");
    run_to_end(&mut run);
    let p = rockdem::lab::curve::curve_properties(&run.curve).unwrap();
    assert!(
        p.peak_deviatoric_stress_mpa > 0.5,
        "UCS peak {} MPa",
        p.peak_deviatoric_stress_mpa
    );
    assert!(run.curve.iter().all(|c| c.confining_stress_mpa == 0.0));
    assert!(
        p.peak_confirmed,
        "a UCS test of a bonded specimen must fail within 2 % strain"
    );
}

#[test]
fn unknown_config_key_is_rejected_by_name() {
    let err = RunConfig::from_toml(
        "[test]\nconfining_mpa = [3.0]\nconfinig_pressure = 3\n",
        "x.toml",
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("confinig_pressure") && msg.contains("x.toml"),
        "{msg}"
    );
}

/// A 0.3-scale study at `sigma3` [MPa], loaded at 10/s to 0.3 % strain, without VTK files.
fn short_study(sigma3: &[f64]) -> RunConfig {
    let mut cfg = RunConfig {
        specimen: SpecimenConfig {
            scale: 0.3,
            ..Default::default()
        },
        ..RunConfig::default()
    };
    cfg.test.confining_mpa = sigma3.to_vec();
    cfg.test.axial_strain_rate_per_s = 10.0;
    cfg.test.max_axial_strain = 0.003;
    cfg.output.vtk_at_peak_and_end = false;
    cfg
}

/// Three tests on two cores: the test that starts last takes over the core of the worker that
/// found the queue empty. The study's curves must equal those of the same study on one thread.
#[test]
fn study_handing_cores_to_the_last_test_matches_the_serial_study() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = short_study(&[1.0, 2.0, 3.0]);
    let mut studies = Vec::new();
    for threads in [1, 2] {
        cfg.engine.threads = threads;
        let out = tmp.path().join(format!("t{threads}"));
        let r = run_study(&cfg, &out, false, false, &Silent).unwrap();
        studies.push((out, r.summary));
    }
    let (serial, parallel) = (&studies[0], &studies[1]);
    assert!(serial.1.tests.iter().all(|t| t.threads_at_end == 1));
    assert!(
        parallel.1.tests.iter().any(|t| t.threads_at_end == 2),
        "no test took over the spare core: {:?}",
        parallel
            .1
            .tests
            .iter()
            .map(|t| t.threads_at_end)
            .collect::<Vec<_>>()
    );
    for dir in ["sigma3_1mpa", "sigma3_2mpa", "sigma3_3mpa"] {
        let curve =
            |root: &std::path::Path| std::fs::read(root.join(dir).join("curve.csv")).unwrap();
        assert!(
            curve(&serial.0) == curve(&parallel.0),
            "{dir}: curve.csv differs between the serial and the hand-off study"
        );
    }
}

/// The evaluator behind `measure`/`diagnose`/`calibrate` hands idle cores to running simulations
/// the same way; its results must not depend on the number of jobs.
#[test]
fn evaluator_results_do_not_depend_on_the_number_of_jobs() {
    let mut model = RunConfig {
        specimen: SpecimenConfig {
            scale: 0.3,
            ..Default::default()
        },
        ..RunConfig::default()
    };
    model.test.axial_strain_rate_per_s = 10.0;
    model.test.max_axial_strain = 0.003;
    let sigma3 = [1.0, 2.0, 3.0];
    let run = |jobs| {
        let tests = Evaluator::new(&model, jobs, None)
            .unwrap()
            .evaluate(&model, &sigma3)
            .unwrap();
        assert!(tests.iter().all(|t| t.peak_deviatoric_stress_mpa > 0.0));
        serde_json::to_string(&tests).unwrap()
    };
    assert!(run(1) == run(2), "1 and 2 jobs gave different curves");
}

#[test]
fn unreachable_confinement_fails_clearly_and_leaves_no_partial_results() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let mut cfg = RunConfig {
        specimen: SpecimenConfig {
            scale: 0.3,
            ..Default::default()
        },
        ..RunConfig::default()
    };
    cfg.test.confining_mpa = vec![3.0];
    cfg.test.consolidation_max_steps = 300; // far too few to reach 3 MPa
    let err = run_study(&cfg, &out, false, false, &Silent)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("could not bring the specimen to 3.000 MPa"),
        "{err}"
    );
    assert!(
        err.contains("consolidation_max_steps"),
        "the message must name the fix: {err}"
    );
    assert!(!out.exists(), "no results folder after a failed run");
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
    assert!(leftovers.is_empty(), "no partial files: {leftovers:?}");
}

#[test]
fn unreadable_specimen_file_is_reported_with_its_path() {
    let cfg = RunConfig {
        specimen_path: Some("/nonexistent/specimen".into()),
        ..RunConfig::default()
    };
    let tmp = tempfile::tempdir().unwrap();
    let err = run_study(&cfg, &tmp.path().join("o"), false, false, &Silent)
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nonexistent/specimen"), "{err}");
}

#[test]
fn out_of_range_protocol_values_name_the_field() {
    let mut cfg = RunConfig::default();
    cfg.test.confining_mpa = vec![3.0, -1.0];
    let err = cfg.validate().unwrap_err().to_string();
    assert!(
        err.contains("test.confining_mpa") && err.contains("-1"),
        "{err}"
    );
    let mut cfg = RunConfig::default();
    cfg.test.axial_strain_rate_per_s = 0.0;
    assert!(
        cfg.validate()
            .unwrap_err()
            .to_string()
            .contains("axial_strain_rate_per_s")
    );
}

#[test]
fn a_plain_sphere_csv_loads_as_a_specimen_with_the_same_bonds() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("spheres.csv");
    specimen().spheres.write_csv(&csv).unwrap();
    let back = Specimen::from_spheres(
        rockdem::lab::specimen::Spheres::read_csv(&csv).unwrap(),
        &specimen().config,
    )
    .unwrap();
    assert_eq!(back.len(), specimen().len());
    assert_eq!(
        back.bonds,
        specimen().bonds,
        "the gap rule on the same spheres gives the same bonds"
    );
    // Geometry from the sphere extents: the genesis walls are known only through the particles
    // touching them (and the x–y bounding-box centre need not be the genesis axis), so allow 0.5 %.
    let d = specimen().diameter_m;
    assert!(
        (back.diameter_m - d).abs() < 5e-3 * d,
        "{} vs {}",
        back.diameter_m,
        d
    );
    assert!((back.height_m - specimen().height_m).abs() < 5e-3 * specimen().height_m);
    let run = TestRun::new(
        &back,
        &material(),
        &engine(1),
        &test_config(4.0, 0.001),
        3.0,
    )
    .unwrap();
    assert_eq!(run.sim.bonds.bonds().len(), specimen().bonds.len());
}

/// Everything an observer was told by a study.
#[derive(Default)]
struct Recorder {
    events: std::sync::Mutex<Recorded>,
}

#[derive(Default)]
struct Recorded {
    points: Vec<(f64, rockdem::lab::curve::CurvePoint)>,
    cracks: Vec<(f64, u64, u64)>,
    phases: Vec<Phase>,
    done: Vec<f64>,
    notices: usize,
}

impl Observer for Recorder {
    fn notice(&self, _: &str) {
        self.events.lock().unwrap().notices += 1;
    }
    fn progress(&self, tests: &[TestProgress]) {
        let mut e = self.events.lock().unwrap();
        e.phases.extend(tests.iter().map(|t| t.phase));
    }
    fn curve_point(&self, sigma3_mpa: f64, point: &rockdem::lab::curve::CurvePoint) {
        let p = (sigma3_mpa, *point);
        self.events.lock().unwrap().points.push(p);
    }
    fn cracks(&self, sigma3_mpa: f64, tensile: u64, shear: u64) {
        let c = (sigma3_mpa, tensile, shear);
        self.events.lock().unwrap().cracks.push(c);
    }
    fn test_done(&self, s: &rockdem::lab::study::TestSummary) {
        self.events.lock().unwrap().done.push(s.confining_mpa);
    }
}

/// The library facade prints nothing and tells an observer everything: every point of each
/// written curve in order, crack counts that only grow and end at the summary's, one finished
/// event per test. The observed run gives the same results as an unobserved one.
#[test]
fn a_study_tells_its_observer_the_curves_cracks_and_finished_tests() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = short_study(&[1.0, 2.0]);
    let rec = Recorder::default();
    let r = run_study(&cfg, &tmp.path().join("o"), false, false, &rec).unwrap();
    let quiet = run_study(&cfg, &tmp.path().join("q"), false, false, &Silent).unwrap();
    let e = rec.events.into_inner().unwrap();
    let mut done = e.done.clone();
    done.sort_by(f64::total_cmp);
    assert_eq!(done, vec![1.0, 2.0]);
    assert!(e.notices >= 2, "preparing and specimen notices");
    for (t, q) in r.summary.tests.iter().zip(&quiet.summary.tests) {
        let s3 = t.confining_mpa;
        assert_eq!(t.peak_deviatoric_stress_mpa, q.peak_deviatoric_stress_mpa);
        let dir = r.out_dir.join(format!("sigma3_{}mpa", s3));
        let curve = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
        let written: Vec<u64> = curve
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        let seen: Vec<u64> = e
            .points
            .iter()
            .filter(|p| p.0 == s3)
            .map(|p| p.1.step)
            .collect();
        assert!(!seen.is_empty());
        assert_eq!(
            seen, written,
            "observed points are the written curve, in order"
        );
        let c: Vec<_> = e.cracks.iter().filter(|c| c.0 == s3).collect();
        assert!(c.windows(2).all(|w| w[1].1 >= w[0].1 && w[1].2 >= w[0].2));
        if let Some(last) = c.last() {
            assert_eq!((last.1, last.2), (t.cracks_tensile, t.cracks_shear));
        } else {
            assert_eq!(t.cracks_tensile + t.cracks_shear, 0);
        }
    }
}

/// No NaN or infinity reaches a summary: the guard names the quantity and the test.
#[test]
fn a_non_finite_summary_value_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = short_study(&[1.0]);
    let r = run_study(&cfg, &tmp.path().join("o"), false, false, &Silent).unwrap();
    r.summary.check_finite().unwrap();
    let mut s = r.summary.clone();
    s.tests[0].youngs_modulus_tangent50_gpa = f64::NAN;
    let e = s.check_finite().unwrap_err().to_string();
    assert!(
        e.contains("youngs_modulus_tangent50_gpa") && e.contains("σ3 = 1 MPa"),
        "{e}"
    );
    let mut s = r.summary.clone();
    s.tests[0].poisson_ratio = f64::INFINITY;
    assert!(
        s.check_finite()
            .unwrap_err()
            .to_string()
            .contains("poisson_ratio")
    );
    let mut s = r.summary;
    s.specimen.porosity = f64::NAN;
    assert!(
        s.check_finite()
            .unwrap_err()
            .to_string()
            .contains("specimen.porosity")
    );
}

/// Regression: with stderr not a terminal (a log file, a batch job), `rockdem run` printed
/// nothing between the specimen line and the report. It must say where each test is.
#[test]
fn a_run_logged_to_a_file_reports_its_progress() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = short_study(&[1.0]);
    cfg.test.max_axial_strain = 0.01;
    let path = tmp.path().join("study.toml");
    std::fs::write(&path, toml::to_string(&cfg).unwrap()).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_rockdem"))
        .args(["run", path.to_str().unwrap(), "--out"])
        .arg(tmp.path().join("out"))
        .env("ROCKDEM_PROGRESS_EVERY_S", "0.5")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("progress ") && l.contains("σ3 1 MPa"))
        .unwrap_or_else(|| panic!("no progress line in the log:\n{err}"));
    assert!(
        !line.contains('\x1b'),
        "no terminal control codes in a log: {line:?}"
    );
}

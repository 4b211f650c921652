//! Unload–reload cycles on a reduced bonded specimen: the protocol turns where it is told, the
//! loop unloads the specimen stiffer than it loaded, a checkpoint inside a loop resumes to the
//! same bits, and measured loops reach the misfit.

use rockdem::lab::config::{EngineParams, Material};
use rockdem::lab::curve::CurvePoint;
use rockdem::lab::cycles::{UnloadReload, loops};
use rockdem::lab::genesis::Specimen;
use rockdem::lab::protocol::{TestConfig, TestRun};
use std::sync::OnceLock;

mod common;

fn material() -> Material {
    common::material(|_| {})
}

fn engine() -> EngineParams {
    common::engine(|e| e.threads = 2)
}

/// The reduced GPM specimen of `tests/lab_tests.rs`, generated once per binary.
fn specimen() -> &'static Specimen {
    static S: OnceLock<Specimen> = OnceLock::new();
    S.get_or_init(|| common::reduced_gpm(0.35, 5))
}

const AT: f64 = 0.0015;
const TO: f64 = 0.3;

fn cycled(max_strain: f64) -> TestConfig {
    TestConfig {
        axial_strain_rate_per_s: 2.0,
        max_axial_strain: max_strain,
        record_every_strain: 5e-5,
        unload_reload: Some(UnloadReload {
            at_axial_strain: vec![AT],
            to_fraction: TO,
        }),
        ..Default::default()
    }
}

fn run(cfg: &TestConfig) -> Vec<CurvePoint> {
    let mut r = TestRun::new(specimen(), &material(), &engine(), cfg, 3.0).unwrap();
    while !r.is_done() {
        r.advance(10_000).unwrap();
    }
    r.curve
}

fn curve() -> &'static [CurvePoint] {
    static C: OnceLock<Vec<CurvePoint>> = OnceLock::new();
    C.get_or_init(|| run(&cycled(0.003)))
}

#[test]
fn the_specimen_unloads_at_the_given_strain_to_the_given_fraction_and_reloads_past_it() {
    let c = curve();
    let l = loops(c);
    assert_eq!(l.len(), 1, "one cycle, one loop");
    let l = l[0];
    // The platens turn at the first step past the strain: one step moves it by ε̇·dt ≪ 1e-6.
    assert!(
        l.top_strain >= AT && l.top_strain < AT + 1e-6,
        "{}",
        l.top_strain
    );
    // Unloading stops at the first step with q ≤ f·q_top, and that point is recorded.
    assert!(l.bottom_q_mpa <= TO * l.top_q_mpa, "{l:?}");
    assert!(l.bottom_q_mpa > 0.0, "σ1 stays above σ3: {l:?}");
    // Reloading goes back past the reversal strain and loading goes on to the strain limit.
    let last = c.last().unwrap();
    assert!(last.axial_strain >= 0.003 - 1e-6, "{}", last.axial_strain);
    // Inside the loop a point every 5e-5 of strain travelled: unloading and reloading each
    // cover ε_top − ε_bot.
    let inside = c.iter().filter(|p| p.axial_strain < l.top_strain).count()
        - c.iter()
            .take(l.top_index)
            .filter(|p| p.axial_strain < l.top_strain)
            .count();
    let travel = 2.0 * (l.top_strain - l.bottom_strain);
    assert!(
        (inside as f64 - travel / 5e-5).abs() <= 3.0,
        "{inside} points for a travel of {travel:e}"
    );
}

#[test]
fn the_specimen_unloads_stiffer_than_its_loading_secant() {
    let l = loops(curve())[0];
    let c = curve();
    // Strains and q from the start of loading: the loading secant to the top of the loop.
    let secant =
        (l.top_q_mpa - c[0].deviatoric_stress_mpa) / (l.top_strain - c[0].axial_strain) / 1e3;
    // Loading stores elastic strain and spends the rest on sliding and breakage, which unloading
    // does not give back: the unloading branch is the steeper one (here by about 10 %).
    assert!(
        l.unloading_modulus_gpa > secant,
        "E_ur {} GPa, loading secant {secant} GPa",
        l.unloading_modulus_gpa
    );
}

#[test]
fn a_loop_does_not_change_the_test_before_it() {
    let plain = run(&TestConfig {
        unload_reload: None,
        ..cycled(0.003)
    });
    let c = curve();
    let top = loops(c)[0].top_index;
    // Up to the reversal the two runs are the same run: bit for bit.
    for (a, b) in plain.iter().zip(&c[..top]) {
        assert_eq!(a.step, b.step);
        assert_eq!(
            a.deviatoric_stress_mpa.to_bits(),
            b.deviatoric_stress_mpa.to_bits()
        );
    }
    assert!(loops(&plain).is_empty());
}

#[test]
fn a_checkpoint_inside_a_loop_resumes_to_the_same_bits() {
    let cfg = cycled(0.0025);
    let mut first = TestRun::new(specimen(), &material(), &engine(), &cfg, 3.0).unwrap();
    // Advance until the strain has fallen: the test is inside its loop.
    while loops(&first.curve).is_empty() {
        first.advance(200).unwrap();
    }
    let bytes = first.checkpoint(7).unwrap();
    let mut resumed = TestRun::restore(&bytes, 7, 1).unwrap();
    for r in [&mut first, &mut resumed] {
        while !r.is_done() {
            r.advance(10_000).unwrap();
        }
    }
    assert_eq!(first.curve.len(), resumed.curve.len());
    for (a, b) in first.curve.iter().zip(&resumed.curve) {
        assert_eq!(a.axial_strain.to_bits(), b.axial_strain.to_bits());
        assert_eq!(
            a.deviatoric_stress_mpa.to_bits(),
            b.deviatoric_stress_mpa.to_bits()
        );
    }
    assert_eq!(loops(&resumed.curve).len(), 1);
}

#[test]
fn cycles_in_a_config_are_checked_by_name_before_any_run() {
    use rockdem::lab::study::RunConfig;
    let read = |extra: &str| {
        RunConfig::from_toml(
            &format!("[test]\nconfining_mpa = [3.0]\n\n[test.unload_reload]\n{extra}\n"),
            "c.toml",
        )
        .and_then(|c| c.validate().map(|_| c))
    };
    let cfg = read("at_axial_strain = [0.004, 0.01]").unwrap();
    let u = cfg.test.unload_reload.as_ref().unwrap();
    assert_eq!((u.at_axial_strain.len(), u.to_fraction), (2, 0.3));
    let unknown = read("at_axial_strain = [0.004]\nto_fracton = 0.2")
        .unwrap_err()
        .to_string();
    assert!(unknown.contains("to_fracton"), "{unknown}");
    // Beyond the strain at which loading stops (max_axial_strain, 0.03 by default).
    let beyond = read("at_axial_strain = [0.05]").unwrap_err().to_string();
    assert!(
        beyond.contains("test.unload_reload.at_axial_strain") && beyond.contains("0.05"),
        "{beyond}"
    );
    let down = read("at_axial_strain = [0.004]\nto_fraction = -0.1")
        .unwrap_err()
        .to_string();
    assert!(
        down.contains("to_fraction") && down.contains("-0.1"),
        "{down}"
    );
    // A config without cycles serialises without the key, so its run keys and summaries are
    // those of a config written before cycles existed.
    let plain = RunConfig::default();
    assert!(
        !serde_json::to_string(&plain)
            .unwrap()
            .contains("unload_reload")
    );
}

/// `rockdem run` with cycles: the loop is in `curve.csv`, its unloading modulus in the test's
/// `summary.json` and in `report.txt`; a study without cycles writes no such key.
#[test]
fn a_study_reports_each_loop_and_a_study_without_cycles_does_not_mention_them() {
    use rockdem::lab::observe::Silent;
    use rockdem::lab::study::{RunConfig, run_study};
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = RunConfig::default();
    cfg.specimen.scale = 0.3;
    cfg.test = TestConfig {
        confining_mpa: vec![3.0],
        axial_strain_rate_per_s: 10.0,
        ..cycled(0.003)
    };
    cfg.output.vtk_at_peak_and_end = false;
    let out = tmp.path().join("cycled");
    let r = run_study(&cfg, &out, false, false, &Silent).unwrap();
    let l = &r.summary.tests[0].unload_reload;
    assert_eq!(l.len(), 1);
    assert!(l[0].unloading_modulus_gpa.is_finite() && l[0].unloading_modulus_gpa > 0.0);
    let json = std::fs::read_to_string(out.join("sigma3_3mpa/summary.json")).unwrap();
    assert!(json.contains("\"unloading_modulus_gpa\""), "{json}");
    let report = std::fs::read_to_string(out.join("report.txt")).unwrap();
    assert!(
        report.contains("unload–reload at σ3 = 3.00 MPa"),
        "{report}"
    );
    let curve = std::fs::read_to_string(out.join("sigma3_3mpa/curve.csv")).unwrap();
    let strains: Vec<f64> = curve
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert!(
        strains.windows(2).any(|w| w[1] < w[0]),
        "the loop is in curve.csv"
    );

    cfg.test.unload_reload = None;
    let plain = tmp.path().join("plain");
    run_study(&cfg, &plain, false, false, &Silent).unwrap();
    for f in ["summary.json", "sigma3_3mpa/summary.json", "report.txt"] {
        let text = std::fs::read_to_string(plain.join(f)).unwrap();
        assert!(!text.contains("unload"), "{f} mentions cycles");
    }
}

/// A model's loops travel through a lab file (`synthesize`): read back, each loop has the
/// model's unloading modulus, and the model misfits its own noise-free curves by nothing in that
/// term.
#[test]
fn loops_written_as_lab_curves_read_back_with_their_moduli() {
    use rockdem::lab::simulate::{ModelTest, write_synthetic_curves};
    let model = ModelTest::from_curve(3.0, curve().to_vec(), (0, 0));
    assert_eq!(model.loops.len(), 1);
    assert!(
        model
            .curve
            .windows(2)
            .all(|w| w[1].axial_strain > w[0].axial_strain),
        "the model's curve is its envelope"
    );
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("lab.csv");
    write_synthetic_curves(&file, std::slice::from_ref(&model), 0.0, 1, 40).unwrap();
    let lab = rockdem::lab::measured::Measurements::read(&file).unwrap();
    let read = lab.curves[0].loops[0].unloading_modulus_gpa;
    let made = model.loops[0].unloading_modulus_gpa;
    // The file keeps 10 significant digits.
    assert!(
        (read - made).abs() <= 1e-8 * made,
        "{read} read, {made} made"
    );
    let m = rockdem::fit::misfit::misfit(&lab, std::slice::from_ref(&model));
    assert!(m.tests[0].unloading_modulus_rel.unwrap() < 1e-8);
}

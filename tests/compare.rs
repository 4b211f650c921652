//! `compare` and the history file on hand-made curves (no simulation): the misfit is zero for a
//! model equal to the data, the phase errors and the ranked discrepancies point at the phase and
//! the property that differ, and the history round-trips and reports a damaged line by number.
//! One command-line case simulates: `compare --packings` on the model's own noise-free curves.

use rockdem::fit::compare::compare;
use rockdem::fit::misfit::misfit;
use rockdem::lab::curve::CurvePoint;
use rockdem::lab::measured::Measurements;
use rockdem::lab::simulate::ModelTest;
use rockdem::lab::study::RunConfig;

/// (axial strain, q [MPa], lateral strain) points.
type Points = Vec<(f64, f64, f64)>;

/// q(ε) = E·ε up to ε_p, then a linear drop; lateral strain −ν·ε.
fn curve(e_gpa: f64, eps_peak: f64, nu: f64) -> Points {
    (1..=60)
        .map(|k| {
            let e = 0.0005 * k as f64;
            let q = if e <= eps_peak {
                e_gpa * 1e3 * e
            } else {
                e_gpa * 1e3 * eps_peak * (1.0 - 5.0 * (e - eps_peak))
            };
            (e, q, -nu * e)
        })
        .collect()
}

fn model_test(s3: f64, pts: &[(f64, f64, f64)]) -> ModelTest {
    let curve: Vec<CurvePoint> = std::iter::once((0.0, 0.0, 0.0))
        .chain(pts.iter().copied())
        .map(|(e, q, l)| CurvePoint {
            step: 0,
            time_s: 0.0,
            axial_strain: e,
            lateral_strain: l,
            volumetric_strain: e + 2.0 * l,
            deviatoric_stress_mpa: q,
            axial_stress_mpa: q + s3,
            confining_stress_mpa: s3,
            cracks_tensile: 0,
            cracks_shear: 0,
            unbalanced_force_ratio: 0.0,
        })
        .collect();
    ModelTest {
        confining_mpa: s3,
        curve,
        peak_deviatoric_stress_mpa: f64::NAN,
        axial_strain_at_peak: f64::NAN,
        youngs_modulus_gpa: f64::NAN,
        poisson_ratio: f64::NAN,
        cracks: (0, 0),
        loops: Vec::new(),
    }
}

fn measured(dir: &std::path::Path, rows: &[(f64, Points)]) -> Measurements {
    let mut text =
        String::from("test_id,confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain\n");
    for (s3, pts) in rows {
        for (e, q, l) in pts {
            text.push_str(&format!("t{s3},{s3},{e},{q},{l}\n"));
        }
    }
    let f = dir.join("lab.csv");
    std::fs::write(&f, text).unwrap();
    Measurements::read(&f).unwrap()
}

#[test]
fn identical_model_has_zero_misfit_and_a_stiffer_one_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let lab = curve(2.0, 0.01, 0.2);
    let m = measured(dir.path(), &[(3.0, lab.clone())]);
    let same = model_test(3.0, &lab);
    let f = misfit(&m, std::slice::from_ref(&same));
    assert!(f.total < 1e-12, "{f:?}");

    // 20 % stiffer, same peak strain: every pre-peak phase is above the data.
    let stiff = model_test(3.0, &curve(2.4, 0.01, 0.2));
    let c = compare(&m, "stiff", &[stiff]);
    let e = c
        .properties
        .iter()
        .find(|p| p.property.starts_with("Young's modulus"))
        .unwrap();
    assert!((e.error - 0.2).abs() < 1e-6, "{e:?}");
    let (_, phases) = &c.phases[0];
    for ph in phases
        .iter()
        .filter(|p| p.points > 0 && p.phase != "post-peak")
    {
        assert!(ph.mean_error_mpa > 0.0, "{ph:?}");
    }
    assert!(
        c.discrepancies
            .iter()
            .any(|d| d.contains("peak deviatoric stress") && d.contains("20 % too high")),
        "{:?}",
        c.discrepancies
    );
}

#[test]
fn a_modulus_trend_missing_from_the_model_is_reported_in_words() {
    let dir = tempfile::tempdir().unwrap();
    let m = measured(
        dir.path(),
        &[(3.0, curve(2.0, 0.01, 0.2)), (9.0, curve(4.0, 0.01, 0.2))],
    );
    let flat = [
        model_test(3.0, &curve(3.0, 0.01, 0.2)),
        model_test(9.0, &curve(3.0, 0.01, 0.2)),
    ];
    let c = compare(&m, "flat", &flat);
    assert!(
        c.discrepancies[0].starts_with("E rises with sigma3 in the data")
            && c.discrepancies[0].contains("stays flat in the model"),
        "{:?}",
        c.discrepancies
    );
}

#[test]
fn history_round_trips_and_names_a_damaged_line() {
    let dir = tempfile::tempdir().unwrap();
    let model_file = dir.path().join("model.toml");
    let cfg = RunConfig::default();
    let lab = curve(2.0, 0.01, 0.2);
    let m = measured(dir.path(), &[(3.0, lab.clone())]);
    let f = misfit(&m, &[model_test(3.0, &curve(2.2, 0.01, 0.2))]);
    let e = rockdem::fit::history::entry("compare", &model_file, &cfg, "lab", &f, &[("x", 0.1)], 3);
    let path = rockdem::fit::history::append(&model_file, &e).unwrap();
    rockdem::fit::history::append(&model_file, &e).unwrap();
    assert_eq!(path, dir.path().join("model.history.jsonl"));
    let back = rockdem::fit::history::read(&path).unwrap();
    assert_eq!(back, vec![e.clone(), e]);
    assert!(rockdem::fit::history::format_table(&back).contains("compare"));
    let svg = rockdem::fit::history::plot(&back).render();
    assert!(svg.starts_with("<svg"));
    // An interrupted append leaves a partial last line: named, not silently dropped.
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("{\"unix_time_s\": 1, \"comm");
    std::fs::write(&path, text).unwrap();
    let err = rockdem::fit::history::read(&path).unwrap_err().to_string();
    assert!(err.contains(":3:"), "{err}");
}

/// Run the rockdem binary in `dir`; its standard output (the command must succeed).
fn rockdem_in(dir: &std::path::Path, args: &[&str]) -> String {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_rockdem"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{args:?}: {err}");
    out.into_owned()
}

/// Noise-free curves of `config` at σ3 = 3 MPa, written to `dir/lab.csv` with the run settings
/// `small`.
fn synthesize_lab(dir: &std::path::Path, config: &str, small: &[&str]) {
    let lab = [
        "synthesize",
        config,
        "--sigma3",
        "3",
        "--noise",
        "0",
        "--out",
        "lab.csv",
    ];
    rockdem_in(dir, &[&lab[..], small].concat());
}

/// Per-packing misfits of a `compare --out DIR` run.
fn per_packing(dir: &std::path::Path) -> Vec<f64> {
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("replicates.json")).unwrap())
            .unwrap();
    r["per_packing"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// `compare --packings 2` on noise-free curves of the model's own first specimen: that packing
/// matches them exactly (misfit 0), the second, another genesis seed of the same material, does
/// not (the specimen-to-specimen scatter a difference must beat).
#[test]
fn compare_over_packings_measures_the_specimen_scatter() {
    let tmp = tempfile::tempdir().unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/gpm-text-implied.toml");
    let rockdem = |args: &[&str]| rockdem_in(tmp.path(), args);
    let small = ["--scale", "0.3", "--rate", "10"];
    synthesize_lab(tmp.path(), config, &small);
    let out = rockdem(
        &[
            &[
                "compare",
                config,
                "lab.csv",
                "--packings",
                "2",
                "--no-history",
                "--out",
                "out",
            ][..],
            &small,
        ]
        .concat(),
    );
    assert!(out.contains("misfit over 2 packings"), "{out}");
    let per = per_packing(&tmp.path().join("out"));
    assert_eq!(per.len(), 2);
    assert!(per[0] < 1e-6, "the lab's own specimen: misfit {}", per[0]);
    // A bonded specimen of a few hundred spheres differs from the next by several percent in E
    // and peak.
    assert!(per[1] > 0.01, "another packing: misfit {}", per[1]);
    let r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("out/replicates.json")).unwrap(),
    )
    .unwrap();
    approx::assert_relative_eq!(r["mean"].as_f64().unwrap(), (per[0] + per[1]) / 2.0);
}

/// A calibrated model runs on the packings it was fitted on. Genesis installs the locked-in
/// stress at the contact modulus, so a packing made at the fitted modulus is another packing; the
/// written model names the start's modulus (`specimen.genesis_modulus_gpa`), and `compare` of it
/// gives the calibration's own misfit, to the last bit.
#[test]
fn a_calibrated_model_reproduces_its_misfit() {
    let tmp = tempfile::tempdir().unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/gpm-text-implied.toml");
    let text = std::fs::read_to_string(config).unwrap();
    let soft = text
        .replace("contact_modulus_gpa = 1.0", "contact_modulus_gpa = 0.5")
        .replace("bond_modulus_gpa = 1.0", "bond_modulus_gpa = 0.5");
    assert_ne!(soft, text, "the config names its moduli");
    std::fs::write(tmp.path().join("soft.toml"), soft).unwrap();
    let rockdem = |args: &[&str]| rockdem_in(tmp.path(), args);
    let small = ["--scale", "0.3", "--rate", "10"];
    synthesize_lab(tmp.path(), config, &small);
    let calibrate = [
        "calibrate",
        "soft.toml",
        "lab.csv",
        "--params",
        "material.modulus_gpa",
        "--budget",
        "3",
        "--no-history",
        "--out",
        "cal",
        "--write",
        "fitted.toml",
    ];
    rockdem(&[&calibrate[..], &small].concat());
    let c: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(tmp.path().join("cal/calibration.json")).unwrap(),
    )
    .unwrap();
    let fitted = RunConfig::from_toml(
        &std::fs::read_to_string(tmp.path().join("fitted.toml")).unwrap(),
        "fitted.toml",
    )
    .unwrap();
    assert_eq!(fitted.specimen.genesis_modulus_gpa, Some(0.5));
    assert_ne!(fitted.material.contact_modulus_gpa, 0.5, "the fit moved E*");
    let again = [
        "compare",
        "fitted.toml",
        "lab.csv",
        "--packings",
        "2",
        "--no-history",
        "--out",
        "cmp",
    ];
    rockdem(&again);
    let per = per_packing(&tmp.path().join("cmp"));
    assert_eq!(per[0], c["misfit"].as_f64().unwrap(), "the fitted packing");
}

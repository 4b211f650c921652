//! The measured-data format (`rockdem::measured`): examples and templates parse, every bad-data
//! case names file, line and column, and values derived from curves are exact on known curves.

use std::path::{Path, PathBuf};

use rockdem::measured::{Manifest, MeasuredCurve, MeasuredErrorKind, MeasuredPoint, Measurements};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Read `text` as file `name` and expect an error of `kind` naming the file, `line` and `column`.
#[track_caller]
fn expect_err(
    name: &str,
    text: &str,
    kind: MeasuredErrorKind,
    line: usize,
    column: &str,
) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), name, text);
    let err = Measurements::read(&path).expect_err("bad data must be rejected");
    let msg = err.to_string();
    assert_eq!(err.kind, kind, "{msg}");
    assert_eq!(err.line, Some(line), "{msg}");
    assert_eq!(err.column.as_deref(), Some(column), "{msg}");
    assert!(msg.contains(name), "file name missing: {msg}");
    assert!(msg.contains(&format!(":{line}:")), "line missing: {msg}");
    assert!(
        msg.contains(&format!("`{column}`")),
        "column missing: {msg}"
    );
    msg
}

const HEAD: &str = "# comment line 1\n\ntest_id,confining_mpa,axial_strain,deviatoric_stress_mpa\n";

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1e-300)
}

// ---------------------------------------------------------------------- examples and templates

#[test]
fn paper_example_matches_reference() {
    let dir = repo("measurements/paper-3dp-experiment");
    for m in [
        Measurements::read(&dir).unwrap(),
        Measurements::read(&dir.join("measured.toml")).unwrap(),
    ] {
        assert_eq!(m.name, "paper-3dp-experiment");
        assert!(m.curves.is_empty());
        assert_eq!(m.summary.len(), 3);
        assert_eq!(m.confinements_mpa(), vec![3.0, 6.0, 9.0]);
        assert_eq!(m.sources.len(), 2);
        for (s3, tag) in [(3.0, "s3_3"), (6.0, "s3_6"), (9.0, "s3_9")] {
            let s = m.summary_at(s3).unwrap();
            let r = |q: &str| rockdem::reference::value(&format!("exp.{q}.{tag}")).unwrap();
            assert_eq!(s.peak_deviatoric_stress_mpa, Some(r("peak")));
            assert_eq!(s.youngs_modulus_gpa, Some(r("youngs")));
            assert_eq!(s.poisson_ratio, Some(r("poisson")));
            assert_eq!(
                s.axial_strain_at_peak, None,
                "the paper gives no peak strain"
            );
            assert!(m.curve_at(s3).is_none());
        }
    }
    let csv = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    for id in ["exp.peak.s3_3", "exp.youngs.s3_6", "exp.poisson.s3_9"] {
        assert!(csv.contains(id), "summary.csv cites {id}");
    }
    let manifest = Manifest::read(&dir.join("measured.toml")).unwrap();
    assert!(manifest.notes.unwrap().contains("no stress-strain curves"));
    assert!(manifest.curves.is_empty());
    // The single CSV alone reads too (name = file stem).
    let single = Measurements::read(&dir.join("summary.csv")).unwrap();
    assert_eq!(single.name, "summary");
    assert_eq!(single.summary.len(), 3);
}

/// The templates are header-only (rejected as such); with their example rows uncommented they
/// are valid files.
#[test]
fn templates_parse() {
    for (name, rows) in [("template-curves.csv", 3), ("template-summary.csv", 2)] {
        let text = std::fs::read_to_string(repo("measurements").join(name)).unwrap();
        let err = Measurements::read(&repo("measurements").join(name)).unwrap_err();
        assert_eq!(err.kind, MeasuredErrorKind::Empty, "{err}");
        assert!(err.to_string().contains("header-only"), "{err}");
        let header = text.lines().find(|l| !l.starts_with('#')).unwrap();
        let uncommented: String = text
            .lines()
            .map(|l| match l.strip_prefix("# ") {
                Some(rest) if rest.split(',').count() == header.split(',').count() => rest,
                _ => l,
            })
            .collect::<Vec<_>>()
            .join("\n");
        let dir = tempfile::tempdir().unwrap();
        let m = Measurements::read(&write(dir.path(), name, &uncommented)).unwrap();
        if name.contains("curves") {
            assert_eq!(m.curves.len(), 1);
            assert_eq!(m.curves[0].points.len(), rows);
            assert_eq!(m.curves[0].test_id, "T1");
            let p = &m.curves[0].points[2];
            assert_eq!(p.lateral_strain, Some(-0.00117));
            assert_eq!(p.cracks, Some(2.0));
            // Volumetric strain in the template is consistent: ε_a + 2 ε_l.
            for p in &m.curves[0].points {
                let v = p.axial_strain + 2.0 * p.lateral_strain.unwrap();
                assert!((v - p.volumetric_strain.unwrap()).abs() < 1e-12);
            }
        } else {
            assert_eq!(m.summary.len(), rows);
            assert_eq!(
                m.summary[1].poisson_ratio, None,
                "empty cell = not measured"
            );
            assert_eq!(m.summary[1].youngs_modulus_gpa, Some(4.73));
        }
    }
}

// ---------------------------------------------------------------------- bad data

#[test]
fn missing_required_column() {
    let msg = expect_err(
        "t3.csv",
        "# c\n\ntest_id,confining_mpa,axial_strain\nA,3,0\nA,3,0.001\nA,3,0.002\n",
        MeasuredErrorKind::MissingColumn,
        3,
        "deviatoric_stress_mpa",
    );
    assert!(msg.contains("missing required column"), "{msg}");
    expect_err(
        "s.csv",
        "test_id,peak_deviatoric_stress_mpa\nA,22\n",
        MeasuredErrorKind::MissingColumn,
        1,
        "confining_mpa",
    );
    let msg = expect_err(
        "s.csv",
        "test_id,confining_mpa\nA,3\n",
        MeasuredErrorKind::MissingColumn,
        1,
        "peak_deviatoric_stress_mpa|youngs_modulus_gpa|poisson_ratio|axial_strain_at_peak",
    );
    assert!(msg.contains("at least one of"), "{msg}");
}

#[test]
fn unknown_column_suggests_closest() {
    let msg = expect_err(
        "t3.csv",
        "test_id,confining_mpa,axial_strain,devitoric_stress_mpa\n",
        MeasuredErrorKind::UnknownColumn,
        1,
        "devitoric_stress_mpa",
    );
    assert!(
        msg.contains("did you mean `deviatoric_stress_mpa`"),
        "{msg}"
    );
    let msg = expect_err(
        "t3.csv",
        "# x\nsigma3,axial_strain,deviatoric_stress_mpa\n",
        MeasuredErrorKind::UnknownColumn,
        2,
        "sigma3",
    );
    assert!(msg.contains("did you mean `confining_mpa`"), "{msg}");
    let msg = expect_err(
        "s.csv",
        "confining_mpa,youngs_modulus_gp\n3,2\n",
        MeasuredErrorKind::UnknownColumn,
        1,
        "youngs_modulus_gp",
    );
    assert!(msg.contains("did you mean `youngs_modulus_gpa`"), "{msg}");
    // A column of the other file kind.
    let msg = expect_err(
        "t3.csv",
        "confining_mpa,axial_strain,deviatoric_stress_mpa,youngs_modulus_gpa\n",
        MeasuredErrorKind::WrongFileKind,
        1,
        "youngs_modulus_gpa",
    );
    assert!(msg.contains("summary column"), "{msg}");
}

#[test]
fn wrong_units_in_header() {
    for (header, col, want) in [
        (
            "test_id,confining_mpa,axial_strain,deviatoric_stress_kpa",
            "deviatoric_stress_kpa",
            "deviatoric_stress_mpa",
        ),
        (
            "test_id,confining_psi,axial_strain,deviatoric_stress_mpa",
            "confining_psi",
            "confining_mpa",
        ),
        (
            "test_id,confining_mpa,axial_strain_percent,deviatoric_stress_mpa",
            "axial_strain_percent",
            "axial_strain",
        ),
        (
            "test_id,confining_mpa,axial_strain (%),deviatoric_stress_mpa",
            "axial_strain (%)",
            "axial_strain",
        ),
        (
            "test_id,confining,axial_strain,deviatoric_stress_mpa",
            "confining",
            "confining_mpa",
        ),
    ] {
        let text = format!("# header on line 2\n{header}\nA,3,0,0\n");
        let msg = expect_err("t3.csv", &text, MeasuredErrorKind::UnsupportedUnit, 2, col);
        assert!(msg.contains("mixed/unsupported units: use"), "{msg}");
        assert!(msg.contains(&format!("`{want}`")), "{msg}");
        if want == "axial_strain" {
            assert!(msg.contains("strain as a fraction"), "{msg}");
        }
    }
    let msg = expect_err(
        "s.csv",
        "confining_mpa,youngs_modulus_mpa\n3,2930\n",
        MeasuredErrorKind::UnsupportedUnit,
        1,
        "youngs_modulus_mpa",
    );
    assert!(msg.contains("`youngs_modulus_gpa`"), "{msg}");
}

#[test]
fn non_numeric_and_non_finite_cells() {
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,abc\nA,3,0.002,2\n"),
        MeasuredErrorKind::NotANumber,
        5,
        "deviatoric_stress_mpa",
    );
    assert!(msg.contains("`abc` is not a number"), "{msg}");
    for bad in ["NaN", "nan", "inf", "-inf", "infinity"] {
        let msg = expect_err(
            "t3.csv",
            &format!("{HEAD}A,3,0,0\n# comment in the data\nA,3,{bad},1\nA,3,0.002,2\n"),
            MeasuredErrorKind::NotFinite,
            6,
            "axial_strain",
        );
        assert!(msg.contains("not a finite number"), "{msg}");
    }
    expect_err(
        "s.csv",
        "confining_mpa,poisson_ratio\n3,0.2\n6,NaN\n",
        MeasuredErrorKind::NotFinite,
        3,
        "poisson_ratio",
    );
}

#[test]
fn empty_and_header_only_files() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, line) in [("empty.csv", "", 1), ("comments.csv", "# a\n\n# b\n", 3)] {
        let path = write(dir.path(), name, text);
        let err = Measurements::read(&path).unwrap_err();
        assert_eq!(err.kind, MeasuredErrorKind::Empty);
        assert_eq!(err.line, Some(line));
        let msg = err.to_string();
        assert!(
            msg.contains(name) && msg.contains(&format!(":{line}:")),
            "{msg}"
        );
        assert!(
            msg.contains("empty file") && msg.contains("confining_mpa"),
            "{msg}"
        );
    }
    let path = write(dir.path(), "head.csv", HEAD);
    let err = Measurements::read(&path).unwrap_err();
    assert_eq!(err.kind, MeasuredErrorKind::Empty);
    assert_eq!(err.line, Some(3));
    let msg = err.to_string();
    assert!(
        msg.contains("head.csv:3:") && msg.contains("header-only"),
        "{msg}"
    );
    assert!(msg.contains("deviatoric_stress_mpa"), "{msg}");
    // Rows of empty cells are blank lines.
    let path = write(dir.path(), "blank.csv", &format!("{HEAD},,,\n , , , \n"));
    let err = Measurements::read(&path).unwrap_err();
    assert_eq!(err.kind, MeasuredErrorKind::Empty);
}

#[test]
fn axial_strain_must_increase() {
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,1\nB,6,0,0\nA,3,0.001,2\nA,3,0.0005,3\n"),
        MeasuredErrorKind::NotIncreasing,
        7,
        "axial_strain",
    );
    assert!(
        msg.contains("on line 5") && msg.contains("test `A`"),
        "{msg}"
    );
    assert!(msg.contains("strictly increasing"), "{msg}");
}

#[test]
fn strain_in_percent_is_rejected() {
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.6,1\nA,3,1.2,2\n"),
        MeasuredErrorKind::LooksLikePercent,
        5,
        "axial_strain",
    );
    assert!(msg.contains("percent") && msg.contains("fraction"), "{msg}");
    expect_err(
        "t3.csv",
        "confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain\n3,0,0,0\n3,0.1,1,-0.8\n",
        MeasuredErrorKind::LooksLikePercent,
        3,
        "lateral_strain",
    );
    expect_err(
        "s.csv",
        "confining_mpa,axial_strain_at_peak\n3,1.1\n",
        MeasuredErrorKind::LooksLikePercent,
        2,
        "axial_strain_at_peak",
    );
}

#[test]
fn confining_must_be_constant_within_a_test() {
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,1\nA,3.5,0.002,2\n"),
        MeasuredErrorKind::ConfiningVaries,
        6,
        "confining_mpa",
    );
    assert!(msg.contains("on line 4"), "{msg}");
}

#[test]
fn curve_needs_three_points() {
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,1\nA,3,0.002,2\nB,6,0,0\nB,6,0.001,1\n"),
        MeasuredErrorKind::TooFewPoints,
        7,
        "axial_strain",
    );
    assert!(
        msg.contains("test `B`") && msg.contains("2 points"),
        "{msg}"
    );
}

#[test]
fn negative_confining() {
    expect_err(
        "t3.csv",
        &format!("{HEAD}A,-3,0,0\nA,-3,0.001,1\nA,-3,0.002,2\n"),
        MeasuredErrorKind::NegativeConfining,
        4,
        "confining_mpa",
    );
    expect_err(
        "s.csv",
        "# x\nconfining_mpa,peak_deviatoric_stress_mpa\n3,22\n-1,20\n",
        MeasuredErrorKind::NegativeConfining,
        4,
        "confining_mpa",
    );
}

#[test]
fn duplicate_test_id_across_files() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "a.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,1\nA,3,0.002,2\n"),
    );
    write(
        dir.path(),
        "b.csv",
        &format!("{HEAD}B,6,0,0\nB,6,0.001,1\nB,6,0.002,2\nA,9,0,0\nA,9,0.001,1\nA,9,0.002,2\n"),
    );
    let err = Measurements::read(dir.path()).unwrap_err();
    let msg = err.to_string();
    assert_eq!(err.kind, MeasuredErrorKind::DuplicateTestId, "{msg}");
    assert!(
        msg.contains("b.csv:7:") && msg.contains("`test_id`"),
        "{msg}"
    );
    assert!(msg.contains("a.csv:4"), "names the first use: {msg}");

    // Files without a test_id column are named after their stem: a.csv in two directories.
    let d2 = tempfile::tempdir().unwrap();
    std::fs::create_dir(d2.path().join("x")).unwrap();
    std::fs::create_dir(d2.path().join("y")).unwrap();
    let body = "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0,0\n3,0.001,1\n3,0.002,2\n";
    write(&d2.path().join("x"), "t.csv", body);
    write(&d2.path().join("y"), "t.csv", body);
    let manifest = write(
        d2.path(),
        "measured.toml",
        "curves = [\"x/t.csv\", \"y/t.csv\"]\n",
    );
    let err = Measurements::read(&manifest).unwrap_err();
    assert_eq!(err.kind, MeasuredErrorKind::DuplicateTestId, "{err}");
    assert!(err.to_string().contains("file stem"), "{err}");

    // Duplicate ids among summary rows, in one file and across files.
    expect_err(
        "s.csv",
        "test_id,confining_mpa,poisson_ratio\nA,3,0.2\nA,6,0.2\n",
        MeasuredErrorKind::DuplicateTestId,
        3,
        "test_id",
    );
    let d3 = tempfile::tempdir().unwrap();
    write(
        d3.path(),
        "s1.csv",
        "test_id,confining_mpa,poisson_ratio\nA,3,0.2\n",
    );
    write(
        d3.path(),
        "s2.csv",
        "# x\ntest_id,confining_mpa,poisson_ratio\nA,6,0.2\n",
    );
    let err = Measurements::read(d3.path()).unwrap_err();
    assert!(
        err.to_string().contains("s2.csv:3: column `test_id`"),
        "{err}"
    );
}

#[test]
fn other_bad_cases() {
    // Ragged row.
    expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001\n"),
        MeasuredErrorKind::RowLength,
        5,
        "deviatoric_stress_mpa",
    );
    // Empty required cell.
    expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,,0.001,1\nA,3,0.002,2\n"),
        MeasuredErrorKind::EmptyCell,
        5,
        "confining_mpa",
    );
    // Duplicate column.
    expect_err(
        "t3.csv",
        "confining_mpa,axial_strain,deviatoric_stress_mpa,axial_strain\n",
        MeasuredErrorKind::DuplicateColumn,
        1,
        "axial_strain",
    );
    // Summary row without any value; out-of-range Poisson's ratio.
    expect_err(
        "s.csv",
        "confining_mpa,poisson_ratio,youngs_modulus_gpa\n3,0.2,\n6,,\n",
        MeasuredErrorKind::EmptyCell,
        3,
        "youngs_modulus_gpa|poisson_ratio",
    );
    expect_err(
        "s.csv",
        "confining_mpa,poisson_ratio\n3,0.7\n",
        MeasuredErrorKind::OutOfRange,
        2,
        "poisson_ratio",
    );
    // A summary row and a curve of the same test at different σ3.
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "c.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,1\nA,3,0.002,2\n"),
    );
    write(
        dir.path(),
        "s.csv",
        "test_id,confining_mpa,poisson_ratio\nA,6,0.2\n",
    );
    let err = Measurements::read(dir.path()).unwrap_err();
    assert_eq!(err.kind, MeasuredErrorKind::ConfiningVaries);
    assert!(
        err.to_string().contains("s.csv:2: column `confining_mpa`"),
        "{err}"
    );
}

#[test]
fn manifest_errors() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "s.csv", "confining_mpa,poisson_ratio\n3,0.2\n");
    let m = write(
        dir.path(),
        "measured.toml",
        "name = \"x\"\n\ncurve = [\"s.csv\"]\n",
    );
    let err = Measurements::read(&m).unwrap_err();
    let msg = err.to_string();
    assert_eq!(err.kind, MeasuredErrorKind::Manifest, "{msg}");
    assert!(msg.contains("measured.toml:3: column `curve`"), "{msg}");
    // A summary file listed as curves.
    write(dir.path(), "measured.toml", "curves = [\"s.csv\"]\n");
    let err = Measurements::read(dir.path()).unwrap_err();
    assert!(
        err.to_string().contains("measured.toml:1: column `curves`"),
        "{err}"
    );
    // A missing file.
    write(
        dir.path(),
        "measured.toml",
        "# data\nsummary = \"nope.csv\"\n",
    );
    let err = Measurements::read(dir.path()).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("measured.toml:2: column `summary`") && msg.contains("nope.csv"),
        "{msg}"
    );
    // Nothing listed.
    write(dir.path(), "measured.toml", "name = \"x\"\n");
    assert_eq!(
        Measurements::read(dir.path()).unwrap_err().kind,
        MeasuredErrorKind::Manifest
    );
    // Empty directory.
    let empty = tempfile::tempdir().unwrap();
    assert_eq!(
        Measurements::read(empty.path()).unwrap_err().kind,
        MeasuredErrorKind::NoFiles
    );
}

// ---------------------------------------------------------------------- derivation

/// σ = E1·ε up to 75 % of peak, then a softer branch E2 up to the peak, then a drop. The 40–60 %
/// window lies on the first branch, so the tangent modulus is E1 exactly (a secant to the peak
/// would be lower); ν from ε_l = −ν·ε_a likewise.
#[test]
fn derived_summary_on_piecewise_linear_curve() {
    let (e1, e2, nu) = (10_000.0, 2_000.0, 0.2); // MPa, MPa, -
    let eps1 = 0.003; // 30 MPa
    let mut pts = Vec::new();
    let mut text = String::from(
        "# synthetic\ntest_id,confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain\n",
    );
    for i in 0..=90 {
        let eps = i as f64 * 1e-4;
        let q = if eps <= eps1 {
            e1 * eps
        } else if eps <= 0.008 {
            e1 * eps1 + e2 * (eps - eps1)
        } else {
            40.0 - 8_000.0 * (eps - 0.008)
        };
        let lat = -nu * eps.min(eps1) - 0.4 * (eps - eps1).max(0.0);
        pts.push(MeasuredPoint {
            axial_strain: eps,
            deviatoric_stress_mpa: q,
            lateral_strain: Some(lat),
            volumetric_strain: None,
            cracks: None,
        });
        text.push_str(&format!("P,6,{eps:e},{q:e},{lat:e}\n"));
    }
    let curve = MeasuredCurve {
        test_id: "P".into(),
        confining_mpa: 6.0,
        points: pts,
        source: PathBuf::from("synthetic"),
    };
    let s = curve.derived_summary();
    let peak = s.peak_deviatoric_stress_mpa.unwrap();
    assert!(rel_close(peak, 40.0, 1e-12), "{peak}");
    assert!(rel_close(s.axial_strain_at_peak.unwrap(), 0.008, 1e-12));
    let e = s.youngs_modulus_gpa.unwrap();
    assert!(rel_close(e, e1 / 1e3, 1e-9), "E = {e}");
    let n = s.poisson_ratio.unwrap();
    assert!(rel_close(n, nu, 1e-9), "nu = {n}");

    // Same through the file reader and summary_at, with a summary row that gives only E: the
    // given value wins, the others are derived.
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "curves.csv", &text);
    write(
        dir.path(),
        "summary.csv",
        "test_id,confining_mpa,youngs_modulus_gpa,poisson_ratio\nP,6,9.5,\n",
    );
    let m = Measurements::read(dir.path()).unwrap();
    assert_eq!(m.curves.len(), 1);
    assert_eq!(m.curves[0].points.len(), 91);
    let s = m.summary_at(6.0).unwrap();
    assert_eq!(s.test_id.as_deref(), Some("P"));
    assert_eq!(s.youngs_modulus_gpa, Some(9.5), "given value wins");
    assert!(
        rel_close(s.poisson_ratio.unwrap(), nu, 1e-9),
        "missing value derived"
    );
    assert!(rel_close(
        s.peak_deviatoric_stress_mpa.unwrap(),
        40.0,
        1e-12
    ));
    assert!(m.summary_at(3.0).is_none());
    assert!(m.curve_at(6.0 + 1e-12).is_some());
}

/// σ = E·ε up to the peak (no post-peak): E from the fit over the window, ν None without
/// lateral strain.
#[test]
fn derived_linear_to_peak_without_lateral() {
    let e = 2_930.0;
    let mut text = String::from("confining_mpa,axial_strain,deviatoric_stress_mpa\n");
    for i in 0..=50 {
        let eps = i as f64 * 1.5e-4;
        text.push_str(&format!("0,{eps:e},{:e}\n", e * eps));
    }
    let dir = tempfile::tempdir().unwrap();
    let m = Measurements::read(&write(dir.path(), "ucs.csv", &text)).unwrap();
    assert_eq!(m.name, "ucs");
    assert_eq!(
        m.curves[0].test_id, "ucs",
        "no test_id column: id = file stem"
    );
    let s = m.summary_at(0.0).unwrap();
    assert!(rel_close(s.youngs_modulus_gpa.unwrap(), e / 1e3, 1e-9));
    assert!(rel_close(
        s.peak_deviatoric_stress_mpa.unwrap(),
        e * 50.0 * 1.5e-4,
        1e-12
    ));
    assert!(rel_close(
        s.axial_strain_at_peak.unwrap(),
        50.0 * 1.5e-4,
        1e-12
    ));
    assert_eq!(s.poisson_ratio, None);
}

/// A coarse curve with no point inside 40–60 % of peak: the chord between the interpolated
/// crossings, exact for a piecewise-linear curve.
#[test]
fn derived_coarse_curve_uses_crossings() {
    let text = "test_id,confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain\n\
                C,9,0,0,0\nC,9,0.001,2,-0.0002\nC,9,0.003,10,-0.0008\nC,9,0.004,12,-0.0012\n\
                C,9,0.005,8,-0.002\n";
    let dir = tempfile::tempdir().unwrap();
    let m = Measurements::read(&write(dir.path(), "c.csv", text)).unwrap();
    let s = m.summary_at(9.0).unwrap();
    assert_eq!(s.peak_deviatoric_stress_mpa, Some(12.0));
    assert_eq!(s.axial_strain_at_peak, Some(0.004));
    // 40 % and 60 % of 12 MPa (4.8, 7.2) both fall on the segment (0.001, 2)–(0.003, 10).
    assert!(
        rel_close(s.youngs_modulus_gpa.unwrap(), 8.0 / 2.0, 1e-9),
        "{s:?}"
    );
    assert!(
        rel_close(s.poisson_ratio.unwrap(), 0.0006 / 0.002, 1e-9),
        "{s:?}"
    );
}

// ---------------------------------------------------------------------- directories, σ3 list

#[test]
fn directory_reading_merges_files_in_name_order() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "b-curves.csv",
        "# two tests, columns in another order, quoted id\n\
         deviatoric_stress_mpa,axial_strain,\"test_id\",confining_mpa,cracks\n\
         0,0,\"B, dry\",6,0\n1,0.001,\"B, dry\",6,\n2,0.002,\"B, dry\",6,3\n\
         \n0,0,U,0,0\n1,0.001,U,0,1\n\n# end\n2,0.002,U,0,2\n",
    );
    write(
        dir.path(),
        "a-curves.csv",
        "Test_ID,Confining_MPa,Axial_Strain,Deviatoric_Stress_MPa\r\nA,3,0,0\r\nA,3,0.001,1\r\nA,3,0.002,2\r\n",
    );
    write(
        dir.path(),
        "c-summary.csv",
        "confining_mpa,peak_deviatoric_stress_mpa\n9,46.14\n6.0000000000001,33.82\n",
    );
    write(dir.path(), "notes.txt", "not read");
    let m = Measurements::read(dir.path()).unwrap();
    let ids: Vec<&str> = m.curves.iter().map(|c| c.test_id.as_str()).collect();
    assert_eq!(ids, ["A", "B, dry", "U"]);
    let names: Vec<String> = m
        .sources
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["a-curves.csv", "b-curves.csv", "c-summary.csv"]);
    assert_eq!(m.summary.len(), 2);
    assert_eq!(m.curves[1].points[1].cracks, None);
    assert_eq!(m.curves[1].points[2].cracks, Some(3.0));
    assert_eq!(m.curves[2].points.len(), 3);
    assert_eq!(m.confinements_mpa(), vec![0.0, 3.0, 6.0, 9.0]);
    assert_eq!(m.name, dir.path().file_name().unwrap().to_string_lossy());
    // Given peak at 6 MPa wins over the curve's; E from the curve.
    let s6 = m.summary_at(6.0).unwrap();
    assert_eq!(s6.peak_deviatoric_stress_mpa, Some(33.82));
    assert!(rel_close(s6.youngs_modulus_gpa.unwrap(), 1.0, 1e-9));
    assert_eq!(s6.test_id.as_deref(), Some("B, dry"));
    // Summary only at 9 MPa.
    assert_eq!(m.summary_at(9.0).unwrap().youngs_modulus_gpa, None);
}

#[test]
fn confinements_sorted_and_deduplicated() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "s.csv",
        "confining_mpa,poisson_ratio\n9,0.2\n3,0.2\n0,0.2\n3.0000000001,0.2\n6,0.2\n9,0.25\n",
    );
    let m = Measurements::read(dir.path()).unwrap();
    assert_eq!(m.confinements_mpa(), vec![0.0, 3.0, 6.0, 9.0]);
    // Replicates at one σ3: the first in reading order is used.
    assert_eq!(m.summary_at(9.0).unwrap().poisson_ratio, Some(0.2));
}

#[test]
fn errors_convert_to_the_library_error() {
    let err = Measurements::read(Path::new("/nonexistent/measured-dir")).unwrap_err();
    assert_eq!(err.kind, MeasuredErrorKind::Io);
    let lib: rockdem::Error = err.into();
    assert!(lib.to_string().contains("/nonexistent/measured-dir"));
}

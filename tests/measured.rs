//! The measured-data format (`rockdem::lab::measured`): examples and templates parse, every bad-data
//! case names file, line and column, and values derived from curves are exact on known curves.

use std::path::{Path, PathBuf};

use rockdem::lab::measured::{
    MAX_CONFINING_MPA, MODULUS_RATIO_WARN, Manifest, MeasuredCurve, MeasuredErrorKind,
    MeasuredPoint, Measurements, WARN_CONFINING_MPA,
};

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
            let r = |q: &str| rockdem::lab::reference::value(&format!("exp.{q}.{tag}")).unwrap();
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
fn axial_strain_must_change_from_point_to_point() {
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,1\nB,6,0,0\nA,3,0.001,2\nA,3,0.0005,3\n"),
        MeasuredErrorKind::NotIncreasing,
        7,
        "axial_strain",
    );
    assert!(
        msg.contains("of line 5") && msg.contains("test `A`"),
        "{msg}"
    );
    assert!(msg.contains("repeats"), "{msg}");
}

#[test]
fn falling_strain_is_an_unload_reload_loop_only_when_the_stress_falls_too() {
    // The strain falls after line 5 while q rises: misordered rows, not a loop.
    let msg = expect_err(
        "t4.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,10\nA,3,0.0008,11\nA,3,0.002,12\n"),
        MeasuredErrorKind::NotIncreasing,
        6,
        "axial_strain",
    );
    assert!(
        msg.contains("after line 5") && msg.contains("unloads"),
        "{msg}"
    );
}

/// Regression: the point count was checked before the loops were cut out, so a curve of two
/// points and a loop was read as a curve of two points.
#[test]
fn a_curve_needs_three_points_outside_its_loops() {
    let msg = expect_err(
        "t5.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.002,10\nA,3,0.001,2\n"),
        MeasuredErrorKind::TooFewPoints,
        4,
        "axial_strain",
    );
    assert!(
        msg.contains("2 points outside its unload–reload loops"),
        "{msg}"
    );
}

#[test]
fn an_unload_reload_loop_gives_its_unloading_modulus_and_leaves_the_envelope() {
    let dir = tempfile::tempdir().unwrap();
    // Loading at 10 GPa to 20 MPa, unloading at 25 GPa to 5 MPa, reloading, loading on.
    let text = format!(
        "{HEAD}A,3,0,0\nA,3,0.001,10\nA,3,0.002,20\nA,3,0.0014,5\nA,3,0.0018,15\n\
         A,3,0.0025,23\nA,3,0.003,25\n"
    );
    let m = Measurements::read(&write(dir.path(), "loop.csv", &text)).unwrap();
    let c = &m.curves[0];
    let strains: Vec<f64> = c.points.iter().map(|p| p.axial_strain).collect();
    assert_eq!(strains, vec![0.0, 0.001, 0.002, 0.0025, 0.003]);
    assert_eq!(c.loops.len(), 1);
    let l = c.loops[0];
    assert!(rel_close(l.unloading_modulus_gpa, 25.0, 1e-12), "{l:?}");
    assert_eq!((l.top_strain, l.bottom_strain), (0.002, 0.0014));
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

/// `tensile_cracks` is read beside `cracks`, and is refused above the row's crack count, below
/// zero, or without a crack count on its row; a common other name is pointed to it.
#[test]
fn tensile_cracks_are_a_part_of_the_cracks() {
    let msg = expect_err(
        "t.csv",
        "confining_mpa,axial_strain,deviatoric_stress_mpa,cracks,cracks_tensile\n",
        MeasuredErrorKind::UnknownColumn,
        1,
        "cracks_tensile",
    );
    assert!(msg.contains("did you mean `tensile_cracks`"), "{msg}");
    let head = "test_id,confining_mpa,axial_strain,deviatoric_stress_mpa,cracks,tensile_cracks\n";
    let dir = tempfile::tempdir().unwrap();
    let ok = write(
        dir.path(),
        "ok.csv",
        &format!("{head}A,3,0,0,0,0\nA,3,0.001,1,4,1\nA,3,0.002,2,10,\n"),
    );
    let m = Measurements::read(&ok).unwrap();
    let p = &m.curves[0].points;
    assert_eq!((p[1].cracks, p[1].tensile_cracks), (Some(4.0), Some(1.0)));
    assert_eq!((p[2].cracks, p[2].tensile_cracks), (Some(10.0), None));
    let msg = expect_err(
        "t.csv",
        &format!("{head}A,3,0,0,0,0\nA,3,0.001,1,4,5\nA,3,0.002,2,10,5\n"),
        MeasuredErrorKind::OutOfRange,
        3,
        "tensile_cracks",
    );
    assert!(
        msg.contains("tensile_cracks 5") && msg.contains("0 to the row's cracks (4)"),
        "{msg}"
    );
    expect_err(
        "t.csv",
        &format!("{head}A,3,0,0,0,-1\nA,3,0.001,1,4,1\nA,3,0.002,2,10,5\n"),
        MeasuredErrorKind::OutOfRange,
        2,
        "tensile_cracks",
    );
    let msg = expect_err(
        "t.csv",
        &format!("{head}A,3,0,0,0,0\nA,3,0.001,1,,1\nA,3,0.002,2,10,5\n"),
        MeasuredErrorKind::OutOfRange,
        3,
        "tensile_cracks",
    );
    assert!(msg.contains("without a cracks value"), "{msg}");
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
            tensile_cracks: None,
        });
        text.push_str(&format!("P,6,{eps:e},{q:e},{lat:e}\n"));
    }
    let curve = MeasuredCurve {
        test_id: "P".into(),
        confining_mpa: 6.0,
        points: pts,
        loops: Vec::new(),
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

// ---------------------------------------------------------------------- plausibility

/// `msg` contains every one of `parts`.
#[track_caller]
fn has_all(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "`{p}` missing from: {msg}");
    }
}

/// Read `text` as file `name`, which must be accepted; its warnings.
#[track_caller]
fn warnings_of(name: &str, text: &str) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), name, text);
    Measurements::read(&path)
        .unwrap_or_else(|e| panic!("must be accepted: {e}"))
        .warnings
}

/// Exactly one warning, naming `name:line` and `column`; returned for further checks.
#[track_caller]
fn one_warning(warnings: &[String], name: &str, line: usize, column: &str) -> String {
    assert_eq!(warnings.len(), 1, "{warnings:#?}");
    let w = warnings[0].clone();
    has_all(&w, &[&format!("{name}:{line}:"), &format!("`{column}`")]);
    w
}

/// A template with its example rows uncommented.
fn uncommented_template(name: &str) -> String {
    let text = std::fs::read_to_string(repo("measurements").join(name)).unwrap();
    let header = text.lines().find(|l| !l.starts_with('#')).unwrap();
    text.lines()
        .map(|l| match l.strip_prefix("# ") {
            Some(rest) if rest.split(',').count() == header.split(',').count() => rest,
            _ => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// σ3 in [0, 500] MPa, the bound of `test.confining_mpa`: 3000 (kPa) and 1e6 (Pa) are refused with
/// the conversion; above 100 MPa a warning.
#[test]
fn confining_above_the_model_bound_is_refused() {
    assert_eq!(MAX_CONFINING_MPA, 500.0);
    // The kPa case: 3 MPa written as 3000.
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3000,0,0\nA,3000,0.001,1\nA,3000,0.002,2\n"),
        MeasuredErrorKind::Implausible,
        4,
        "confining_mpa",
    );
    has_all(
        &msg,
        &[
            "3000 MPa",
            "0 to 500 MPa",
            "test.confining_mpa",
            "kPa: divide by 1000",
            "3000 kPa = 3 MPa",
        ],
    );
    let msg = expect_err(
        "s.csv",
        "confining_mpa,peak_deviatoric_stress_mpa\n3,22.39\n3000,22.39\n",
        MeasuredErrorKind::Implausible,
        3,
        "confining_mpa",
    );
    has_all(&msg, &["3000 MPa", "divide by 1000"]);
    // σ3 = 1e6: not even kPa; Pa.
    let msg = expect_err(
        "s.csv",
        "confining_mpa,peak_deviatoric_stress_mpa\n1e6,22.39\n",
        MeasuredErrorKind::Implausible,
        2,
        "confining_mpa",
    );
    has_all(
        &msg,
        &[
            "1000000 MPa",
            "0 to 500 MPa",
            "Pa: divide by 1e6",
            "= 1 MPa",
        ],
    );
    expect_err(
        "s.csv",
        "confining_mpa,poisson_ratio\n500.001,0.2\n",
        MeasuredErrorKind::Implausible,
        2,
        "confining_mpa",
    );
    // 500 is accepted, with a warning (above 100 MPa); 100 without.
    let w = warnings_of(
        "s.csv",
        "confining_mpa,peak_deviatoric_stress_mpa\n100,500\n500,900\n",
    );
    let w = one_warning(&w, "s.csv", 3, "confining_mpa");
    has_all(&w, &["500 MPa", "above 100 MPa", "divide by 1000"]);
    // In a curve: one warning per test, on its first line.
    let w = warnings_of(
        "t3.csv",
        &format!("{HEAD}A,200,0,0\nA,200,0.001,10\nA,200,0.002,20\n"),
    );
    one_warning(&w, "t3.csv", 4, "confining_mpa");
}

/// |q| ≤ 2000 MPa at every point and at the peak: a kPa file gives 22390; above 1000 a warning.
#[test]
fn deviatoric_stress_above_bound_is_refused() {
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.005,14650\nA,3,0.0112,22390\n"),
        MeasuredErrorKind::Implausible,
        5,
        "deviatoric_stress_mpa",
    );
    has_all(
        &msg,
        &[
            "14650 MPa",
            "2000 MPa",
            "divide by 1000",
            "14650 kPa = 14.65 MPa",
        ],
    );
    expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.005,-2500\nA,3,0.0112,20\n"),
        MeasuredErrorKind::Implausible,
        5,
        "deviatoric_stress_mpa",
    );
    let msg = expect_err(
        "s.csv",
        "confining_mpa,peak_deviatoric_stress_mpa,youngs_modulus_gpa\n3,22390,2.93\n",
        MeasuredErrorKind::Implausible,
        2,
        "peak_deviatoric_stress_mpa",
    );
    has_all(
        &msg,
        &["22390 MPa", "up to 2000 MPa", "22390 kPa = 22.39 MPa"],
    );
    let w = warnings_of(
        "s.csv",
        "confining_mpa,peak_deviatoric_stress_mpa\n300,1500\n",
    );
    assert_eq!(w.len(), 2, "σ3 and peak: {w:#?}");
    has_all(
        &w[1],
        &[
            "s.csv:2:",
            "`peak_deviatoric_stress_mpa`",
            "above 1000 MPa",
            "1.5 MPa",
        ],
    );
}

/// Young's modulus, given or derived, in [0.001, 1000] GPa; below 0.1 GPa a warning.
#[test]
fn youngs_modulus_bounds() {
    let msg = expect_err(
        "s.csv",
        "confining_mpa,youngs_modulus_gpa\n3,2930\n",
        MeasuredErrorKind::OutOfRange,
        2,
        "youngs_modulus_gpa",
    );
    has_all(
        &msg,
        &["2930 GPa", "1000 GPa", "divide by 1000", "= 2.93 GPa"],
    );
    let msg = expect_err(
        "s.csv",
        "confining_mpa,youngs_modulus_gpa\n3,0.0005\n",
        MeasuredErrorKind::Implausible,
        2,
        "youngs_modulus_gpa",
    );
    has_all(
        &msg,
        &["0.0005 GPa", "0.001 to 1000 GPa", "multiply by 1000"],
    );
    let w = warnings_of("s.csv", "confining_mpa,youngs_modulus_gpa\n3,0.029\n");
    let w = one_warning(&w, "s.csv", 2, "youngs_modulus_gpa");
    has_all(
        &w,
        &["0.029 GPa", "below 0.1 GPa", "multiply by 100 (2.9 GPa)"],
    );
    // Derived from a curve: stresses in kPa make it 1000 times too stiff.
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,0,0,0\nA,0,0.0005,750\nA,0,0.001,1500\nA,0,0.0012,1200\n"),
        MeasuredErrorKind::Implausible,
        5,
        "deviatoric_stress_mpa",
    );
    has_all(
        &msg,
        &[
            "1500 GPa",
            "lines 5-6",
            "0.001 to 1000 GPa",
            "kPa (divide by 1000",
        ],
    );
    // Derived, far too soft: refused; soil-like: a warning.
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,0,0,0\nA,0,0.02,0.01\nA,0,0.04,0.02\nA,0,0.05,0.018\n"),
        MeasuredErrorKind::Implausible,
        5,
        "axial_strain",
    );
    has_all(&msg, &["0.0005 GPa", "in percent: divide by 100"]);
    let w = warnings_of(
        "t3.csv",
        &format!("{HEAD}A,0,0,0\nA,0,0.02,1\nA,0,0.04,2\nA,0,0.05,1.8\n"),
    );
    let w = one_warning(&w, "t3.csv", 5, "axial_strain");
    has_all(
        &w,
        &[
            "0.05 GPa",
            "below 0.1 GPa",
            "divide every axial_strain by 100",
        ],
    );
}

/// Strain at peak (summary, or the peak of a curve) ≤ 0.2; above 0.1 a warning.
#[test]
fn strain_at_peak_bounds() {
    let msg = expect_err(
        "s.csv",
        "confining_mpa,axial_strain_at_peak\n3,0.45\n",
        MeasuredErrorKind::Implausible,
        2,
        "axial_strain_at_peak",
    );
    has_all(
        &msg,
        &[
            "= 0.45",
            "(0, 0.2]",
            "percent: divide by 100",
            "0.45 % = 0.0045",
        ],
    );
    let w = warnings_of("s.csv", "confining_mpa,axial_strain_at_peak\n3,0.15\n");
    let w = one_warning(&w, "s.csv", 2, "axial_strain_at_peak");
    has_all(&w, &["0.15", "above 0.1", "divide by 100"]);
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.1,10\nA,3,0.2,20\nA,3,0.3,25\nA,3,0.35,20\n"),
        MeasuredErrorKind::Implausible,
        7,
        "axial_strain",
    );
    has_all(
        &msg,
        &[
            "axial_strain = 0.3 at the peak of test `A`",
            "≤ 0.2",
            "divide every axial_strain by 100",
        ],
    );
    assert!(!msg.contains("last point"), "{msg}");
    let w = warnings_of(
        "t3.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.05,10\nA,3,0.1,20\nA,3,0.15,25\nA,3,0.16,20\n"),
    );
    let w = one_warning(&w, "t3.csv", 7, "axial_strain");
    has_all(
        &w,
        &["0.15", "above 0.1", "divide every axial_strain by 100"],
    );
}

/// Strains in percent that all stay ≤ 0.5 (which the |strain| > 0.5 rule misses): a curve 0–0.45
/// with q up to 22 MPa beside a summary E of 2.9 GPa; the same curve stopping at 0.18; a summary
/// row of a stiff rock with its peak strain in percent.
#[test]
fn percent_strains_at_most_half_are_refused() {
    let mut curve = String::from("test_id,confining_mpa,axial_strain,deviatoric_stress_mpa\n");
    for k in 0..=9 {
        let eps = 0.05 * k as f64;
        curve.push_str(&format!("P,3,{eps},{}\n", 22.0 * eps / 0.45));
    }
    let summary = "test_id,confining_mpa,youngs_modulus_gpa\nP,3,2.9\n";
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "curves.csv", &curve);
    write(dir.path(), "summary.csv", summary);
    let err = Measurements::read(dir.path()).unwrap_err();
    let msg = err.to_string();
    assert_eq!(err.kind, MeasuredErrorKind::Implausible, "{msg}");
    assert_eq!(err.column.as_deref(), Some("axial_strain"), "{msg}");
    has_all(
        &msg,
        &[
            "curves.csv:11:",
            "axial_strain = 0.45 at the peak of test `P` (q = 22 MPa)",
            "probably in percent: divide every axial_strain by 100",
            "0.45 % = 0.0045",
        ],
    );
    // Stopping at 0.18 (a warning alone) the curve's modulus disagrees with the summary's.
    let short: String = curve.lines().take(5).collect::<Vec<_>>().join("\n") + "\nP,3,0.18,8.8\n";
    write(dir.path(), "curves.csv", &short);
    let err = Measurements::read(dir.path()).unwrap_err();
    let msg = err.to_string();
    assert_eq!(err.kind, MeasuredErrorKind::Inconsistent, "{msg}");
    assert_eq!(err.column.as_deref(), Some("youngs_modulus_gpa"), "{msg}");
    has_all(
        &msg,
        &[
            "summary.csv:2:",
            "youngs_modulus_gpa = 2.9 GPa here",
            "curves.csv:2-6",
            "within a factor 3",
            "a factor 59.32 (probably the curve's axial_strain in percent: divide it by 100)",
        ],
    );
    // Granite: 200 MPa, 60 GPa, peak strain 0.2 % written as 0.2.
    let msg = expect_err(
        "s.csv",
        "confining_mpa,peak_deviatoric_stress_mpa,youngs_modulus_gpa,axial_strain_at_peak\n\
         10,200,60,0.2\n",
        MeasuredErrorKind::Inconsistent,
        2,
        "peak_deviatoric_stress_mpa|youngs_modulus_gpa|axial_strain_at_peak",
    );
    has_all(
        &msg,
        &["= 60", "in percent, divide it by 100 (ratio -> 0.6)"],
    );
}

/// E·ε_peak/q_peak in [0.5, 20] (warning outside [0.8, 10]), on a summary row, on a curve and on
/// a summary row combined with its curve; without ε_peak, q_peak/E ≤ 0.4.
#[test]
fn modulus_ratio_must_be_plausible() {
    let head = "confining_mpa,peak_deviatoric_stress_mpa,youngs_modulus_gpa,axial_strain_at_peak\n";
    let all = "peak_deviatoric_stress_mpa|youngs_modulus_gpa|axial_strain_at_peak";
    // A weak rock with its peak in kPa: ratio 1/750.
    let msg = expect_err(
        "s.csv",
        &format!("{head}3,1500,0.5,0.004\n"),
        MeasuredErrorKind::Inconsistent,
        2,
        all,
    );
    has_all(
        &msg,
        &[
            "0.5 GPa x 0.004 / 1500 MPa = 0.001333",
            "[0.5, 20]",
            "in kPa, divide it by 1000 (ratio -> 1.333)",
        ],
    );
    // Without the strain at peak: q/E = 3 would put the peak beyond 20 % strain.
    let msg = expect_err(
        "s.csv",
        &format!("{head}3,1500,0.5,\n"),
        MeasuredErrorKind::Inconsistent,
        2,
        "peak_deviatoric_stress_mpa|youngs_modulus_gpa",
    );
    has_all(&msg, &["q_peak/E = 1500 MPa / 0.5 GPa = 3", "≤ 0.4", "kPa"]);
    // A curve whose strain is not zeroed: ratio 26; subtracting the offset gives 1.
    let msg = expect_err(
        "t3.csv",
        &format!("{HEAD}O,3,0.05,0\nO,3,0.051,10\nO,3,0.052,20\nO,3,0.053,15\n"),
        MeasuredErrorKind::Inconsistent,
        6,
        "axial_strain",
    );
    has_all(
        &msg,
        &[
            "= 26",
            "test `O`",
            "subtract 0.05 from every axial_strain (ratio -> 1)",
        ],
    );
    // A summary row giving E only, combined with its curve (same test): ratio 100.
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "c.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,1\nA,3,0.002,2\nA,3,0.2,1.5\n"),
    );
    write(
        dir.path(),
        "s.csv",
        "test_id,confining_mpa,peak_deviatoric_stress_mpa,axial_strain_at_peak\nA,3,2,0.2\n",
    );
    let err = Measurements::read(dir.path()).unwrap_err();
    let msg = err.to_string();
    assert_eq!(err.kind, MeasuredErrorKind::Inconsistent, "{msg}");
    // (The strain-at-peak factor 100 is caught first.)
    has_all(
        &msg,
        &[
            "s.csv:2:",
            "`axial_strain_at_peak`",
            "a factor 100",
            "percent",
        ],
    );
    write(
        dir.path(),
        "s.csv",
        "test_id,confining_mpa,youngs_modulus_gpa\nA,3,2.5\n",
    );
    let m = Measurements::read(dir.path()).unwrap();
    assert!(m.warnings.is_empty(), "ratio 2.5: {:#?}", m.warnings);
    // Warning band.
    let w = warnings_of("s.csv", &format!("{head}3,20,10,0.024\n"));
    let w = one_warning(&w, "s.csv", 2, all);
    has_all(&w, &["= 12", "outside the usual [0.8, 10]"]);
    let w = warnings_of("s.csv", &format!("{head}3,20,10,0.0013\n"));
    has_all(&one_warning(&w, "s.csv", 2, all), &["= 0.65"]);
    assert!(warnings_of("s.csv", &format!("{head}3,22.39,2.93,0.0112\n")).is_empty());
}

/// A curve and a summary row of one test (same test_id): peak within 1.5x, E within 3x, strain
/// at peak refused beyond 10x (warning beyond 3x). The same pair tied only by σ3: warnings.
#[test]
fn curve_and_summary_of_one_test_must_agree() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "c.csv",
        &format!("{HEAD}A,3,0,0\nA,3,0.001,1\nA,3,0.002,2\nA,3,0.0025,1.8\n"),
    );
    let read_with = |summary: &str| {
        write(dir.path(), "s.csv", summary);
        Measurements::read(dir.path())
    };
    let refused = |summary: &str, column: &str| {
        let err = read_with(summary).unwrap_err();
        let msg = err.to_string();
        assert_eq!(err.kind, MeasuredErrorKind::Inconsistent, "{msg}");
        assert_eq!(err.column.as_deref(), Some(column), "{msg}");
        has_all(&msg, &["s.csv:2:", "c.csv:4-7", "test `A`"]);
        msg
    };
    let msg = refused(
        "test_id,confining_mpa,peak_deviatoric_stress_mpa\nA,3,3.5\n",
        "peak_deviatoric_stress_mpa",
    );
    has_all(
        &msg,
        &[
            "3.5 MPa here",
            "peaks at 2 MPa (",
            "c.csv:6)",
            "a factor 1.75",
            "within a factor 1.5",
        ],
    );
    let msg = refused(
        "test_id,confining_mpa,youngs_modulus_gpa\nA,3,4\n",
        "youngs_modulus_gpa",
    );
    has_all(
        &msg,
        &["4 GPa here", "E = 1 GPa", "a factor 4", "within a factor 3"],
    );
    let msg = refused(
        "test_id,confining_mpa,axial_strain_at_peak\nA,3,0.03\n",
        "axial_strain_at_peak",
    );
    has_all(&msg, &["0.03 here", "axial_strain = 0.002", "a factor 15"]);
    let msg = refused(
        "test_id,confining_mpa,axial_strain_at_peak\nA,3,0.2\n",
        "axial_strain_at_peak",
    );
    has_all(
        &msg,
        &["a factor 100 (probably this value in percent: divide it by 100)"],
    );
    // Within the factors: accepted; a strain factor of 4: a warning.
    let m = read_with(
        "test_id,confining_mpa,peak_deviatoric_stress_mpa,youngs_modulus_gpa\nA,3,2.9,2.9\n",
    )
    .unwrap();
    assert!(m.warnings.is_empty(), "{:#?}", m.warnings);
    let m = read_with("test_id,confining_mpa,axial_strain_at_peak\nA,3,0.008\n").unwrap();
    let w = one_warning(&m.warnings, "s.csv", 2, "axial_strain_at_peak");
    has_all(&w, &["a factor 4"]);
    // No test_id: another test at the same σ3, combined by summary_at: warnings only.
    let m = read_with("confining_mpa,peak_deviatoric_stress_mpa,youngs_modulus_gpa\n3,3.5,4\n")
        .unwrap();
    assert!(m.warnings.len() >= 2, "{:#?}", m.warnings);
    has_all(
        &m.warnings[0],
        &[
            "s.csv:2:",
            "`peak_deviatoric_stress_mpa`",
            "summary_at combines",
            "replicates",
        ],
    );
    has_all(&m.warnings[1], &["s.csv:2:", "`youngs_modulus_gpa`"]);
}

/// ε_v = ε_a + 2ε_l within 0.3·|ε_a| + 1e-4 (warning beyond 0.1·|ε_a| + 1e-4), with the likely
/// mix-up named.
#[test]
fn volumetric_strain_must_match_axial_and_lateral() {
    let head = "test_id,confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain,\
                volumetric_strain\n";
    let msg = expect_err(
        "t3.csv",
        &format!(
            "{head}A,3,0,0,0,0\nA,3,0.001,3,0.0003,0.0004\nA,3,0.002,6,0.0006,0.0008\n\
             A,3,0.003,8,0.0009,0.0012\n"
        ),
        MeasuredErrorKind::Inconsistent,
        3,
        "volumetric_strain",
    );
    has_all(
        &msg,
        &[
            "volumetric_strain = 0.0004",
            "ε_a + 2ε_l = 0.001 + 2 x (0.0003) = 0.0016",
            "0.3 x |ε_a| + 0.0001",
            "lateral_strain has the opposite sign: negate it",
        ],
    );
    let msg = expect_err(
        "t3.csv",
        &format!("{head}A,3,0,0,0,0\nA,3,0.001,3,-0.0003,0.04\nA,3,0.002,6,-0.0006,0.08\n"),
        MeasuredErrorKind::Inconsistent,
        3,
        "volumetric_strain",
    );
    has_all(&msg, &["volumetric_strain is in percent: divide it by 100"]);
    let msg = expect_err(
        "t3.csv",
        &format!("{head}A,3,0,0,0,0\nA,3,0.001,3,-0.0003,-0.0004\nA,3,0.002,6,-0.0006,-0.0008\n"),
        MeasuredErrorKind::Inconsistent,
        3,
        "volumetric_strain",
    );
    has_all(
        &msg,
        &["volumetric_strain has the opposite sign: negate it"],
    );
    let w = warnings_of(
        "t3.csv",
        &format!(
            "{head}A,3,0,0,0,0\nA,3,0.005,10,-0.00125,0.0025\nA,3,0.01,20,-0.0025,0.0065\n\
             A,3,0.012,18,-0.004,0.004\n"
        ),
    );
    let w = one_warning(&w, "t3.csv", 4, "volumetric_strain");
    has_all(&w, &["0.0065", "first such point"]);
}

/// Poisson's ratio derived from a curve: |ν| > 5 refused (lateral strain in percent beside axial
/// strain as a fraction); outside (-1, 0.5] a warning.
#[test]
fn derived_poisson_ratio_bounds() {
    let head = "test_id,confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain\n";
    let msg = expect_err(
        "t3.csv",
        &format!("{head}A,3,0,0,0\nA,3,0.001,3,-0.025\nA,3,0.002,6,-0.05\nA,3,0.003,8,-0.075\n"),
        MeasuredErrorKind::Implausible,
        3,
        "lateral_strain",
    );
    has_all(
        &msg,
        &[
            "= 25",
            "|ν| ≤ 5",
            "divide every lateral_strain by 100 (ν = 0.25)",
        ],
    );
    let w = warnings_of(
        "t3.csv",
        &format!(
            "{head}A,3,0,0,0\nA,3,0.001,3,-0.0007\nA,3,0.002,6,-0.0014\nA,3,0.003,8,-0.0021\n"
        ),
    );
    let w = one_warning(&w, "t3.csv", 3, "lateral_strain");
    has_all(&w, &["= 0.7", "outside (-1, 0.5]"]);
}

/// The paper's experiment and the templates pass with no error and no warning; their ratios are
/// well inside the bands (paper: q_peak/E only, the paper gives no strain at peak).
#[test]
fn real_data_and_templates_pass_without_warnings() {
    let dir = repo("measurements/paper-3dp-experiment");
    for path in [
        dir.clone(),
        dir.join("measured.toml"),
        dir.join("summary.csv"),
    ] {
        let m = Measurements::read(&path).unwrap();
        assert!(
            m.warnings.is_empty(),
            "{}: {:#?}",
            path.display(),
            m.warnings
        );
        for s in &m.summary {
            let q_over_e =
                s.peak_deviatoric_stress_mpa.unwrap() / (s.youngs_modulus_gpa.unwrap() * 1e3);
            assert!((0.007..0.008).contains(&q_over_e), "{q_over_e}");
            assert!(s.confining_mpa <= WARN_CONFINING_MPA);
        }
    }
    let tmp = tempfile::tempdir().unwrap();
    let ratio = |s: &rockdem::lab::measured::MeasuredSummary| {
        s.youngs_modulus_gpa.unwrap() * 1e3 * s.axial_strain_at_peak.unwrap()
            / s.peak_deviatoric_stress_mpa.unwrap()
    };
    let curves = write(
        tmp.path(),
        "c.csv",
        &uncommented_template("template-curves.csv"),
    );
    let m = Measurements::read(&curves).unwrap();
    assert!(m.warnings.is_empty(), "{:#?}", m.warnings);
    let r = ratio(&m.curves[0].derived_summary());
    assert!((r - 1.0).abs() < 0.01, "template curve: {r}");
    let summary = write(
        tmp.path(),
        "s.csv",
        &uncommented_template("template-summary.csv"),
    );
    let m = Measurements::read(&summary).unwrap();
    assert!(m.warnings.is_empty(), "{:#?}", m.warnings);
    let r = ratio(&m.summary[0]);
    assert!((r - 1.466).abs() < 0.001, "template summary T1: {r}");
    let (lo, hi) = MODULUS_RATIO_WARN;
    assert!(lo < 1.0 && hi > 1.466);
}

/// A curve that ends at its highest point may stop before the peak: a higher peak in the summary
/// row of the same test is then a warning up to a factor 10 and refused beyond. The two templates
/// read together are such a pair (the curve template's rows stop at 14.65 MPa, T1's peak is 22.39).
#[test]
fn a_curve_that_may_stop_before_the_peak_gives_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "c.csv",
        &uncommented_template("template-curves.csv"),
    );
    write(
        dir.path(),
        "s.csv",
        &uncommented_template("template-summary.csv"),
    );
    let m = Measurements::read(dir.path()).unwrap();
    let w = one_warning(&m.warnings, "s.csv", 6, "peak_deviatoric_stress_mpa");
    has_all(
        &w,
        &[
            "22.39 MPa here",
            "test `T1`",
            "peaks at 14.65 MPa",
            "c.csv:10)",
            "may stop before the peak",
        ],
    );
    // A factor 100 is refused all the same.
    write(
        dir.path(),
        "s.csv",
        "test_id,confining_mpa,peak_deviatoric_stress_mpa\nT1,3,1465\n",
    );
    let err = Measurements::read(dir.path()).unwrap_err();
    assert_eq!(err.kind, MeasuredErrorKind::Inconsistent, "{err}");
    has_all(
        &err.to_string(),
        &["s.csv:2:", "`peak_deviatoric_stress_mpa`", "a factor 100"],
    );
    write(
        dir.path(),
        "s.csv",
        "test_id,confining_mpa,peak_deviatoric_stress_mpa\nT1,3,0.01465\n",
    );
    let err = Measurements::read(dir.path()).unwrap_err();
    has_all(
        &err.to_string(),
        &["a factor 1000 (probably the curve's deviatoric_stress_mpa in kPa: divide it by 1000)"],
    );
}

//! Malformed input, tried as a user would: configs, sphere files, lab measurements, command-line
//! options and output paths. Every case must be refused before any simulation starts, with a
//! message that names what is wrong and how to fix it, without a panic, and without changing a
//! single file in the sandbox (no file outside `--out`, previous results intact).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A small study that is valid as it stands; cases change one thing in it.
const BASE: &str = r#"name = "tiny"

[specimen]
kind = "gpm"
scale = 0.3
seed = 1

[material]
contact_modulus_gpa = 1.0
contact_stiffness_ratio = 0.2
friction = 0.2
bond_modulus_gpa = 1.0
bond_stiffness_ratio = 0.2
bond_tensile_strength_mpa = 10.0
bond_cohesion_mpa = 10.0
bond_friction_angle_deg = 10.0

[engine]
threads = 1

[test]
kind = "triaxial"
confining_mpa = [1.0, 2.0]
axial_strain_rate_per_s = 10.0
max_axial_strain = 0.004
"#;

/// One malformed input: files to create in the sandbox, the arguments, and the words the message
/// must contain (each alternative list: at least one of its words).
struct Case {
    name: String,
    files: Vec<(String, Vec<u8>)>,
    args: Vec<String>,
    expect: Vec<Vec<String>>,
}

fn case(name: &str, args: &[&str], expect: &[&[&str]]) -> Case {
    Case {
        name: name.into(),
        files: Vec::new(),
        args: args.iter().map(|s| s.to_string()).collect(),
        expect: expect
            .iter()
            .map(|alts| alts.iter().map(|s| s.to_string()).collect())
            .collect(),
    }
}

impl Case {
    fn file(mut self, path: &str, body: impl Into<Vec<u8>>) -> Self {
        self.files.push((path.into(), body.into()));
        self
    }
}

/// Replace `key = ...` in `table` of [`BASE`] (or add it there) with `key = value`.
fn with_value(table: &str, key: &str, value: &str) -> String {
    let mut out = String::new();
    let mut in_table = table.is_empty();
    let mut done = false;
    for line in BASE.lines() {
        if line.starts_with('[') {
            if in_table && !done {
                out.push_str(&format!("{key} = {value}\n"));
                done = true;
            }
            in_table = line == format!("[{table}]");
        }
        if in_table && !done && line.split('=').next().map(str::trim) == Some(key) {
            out.push_str(&format!("{key} = {value}\n"));
            done = true;
            continue;
        }
        out.push_str(line);
        out.push('\n');
    }
    if !done {
        out.push_str(&format!("{key} = {value}\n"));
    }
    out
}

fn config_case(name: &str, toml: String, expect: &[&[&str]]) -> Case {
    case(
        name,
        &["run", "bad.toml", "--out", "out", "--quiet"],
        expect,
    )
    .file("bad.toml", toml)
}

/// Every numeric config field with values outside its range (and of the wrong type).
fn config_cases() -> Vec<Case> {
    let fields: &[(&str, &str, &[&str])] = &[
        ("material", "density_kg_m3", &["0", "-2650", "1e9", "nan"]),
        (
            "material",
            "contact_modulus_gpa",
            &["0", "-1", "1e300", "inf"],
        ),
        (
            "material",
            "contact_stiffness_ratio",
            &["0", "-0.2", "1e300", "nan"],
        ),
        ("material", "friction", &["-0.1", "1e6", "nan"]),
        ("material", "bond_modulus_gpa", &["-1", "1e300", "nan"]),
        ("material", "bond_stiffness_ratio", &["0", "1e300", "-1"]),
        ("material", "bond_radius_multiplier", &["0", "-1", "50"]),
        (
            "material",
            "bond_tensile_strength_mpa",
            &["0", "-10", "1e300"],
        ),
        ("material", "bond_cohesion_mpa", &["0", "-10", "inf"]),
        ("material", "bond_friction_angle_deg", &["90", "-5", "400"]),
        ("material", "moment_contribution_factor", &["-0.5", "2"]),
        ("material", "wall_friction", &["-1", "1e9"]),
        ("engine", "local_damping", &["1", "-0.1", "nan"]),
        ("engine", "timestep_safety", &["0", "1.5"]),
        ("engine", "timestep_s", &["0", "-1e-7", "10"]),
        ("engine", "verlet_skin_fraction", &["0", "5"]),
        ("engine", "threads", &["-1", "5000"]),
        ("specimen", "scale", &["0", "-1", "1000"]),
        ("specimen", "diameter_mm", &["0", "-25", "1e9"]),
        ("specimen", "height_mm", &["0", "1e9"]),
        ("specimen", "target_porosity", &["0.1", "0.9"]),
        ("specimen", "locked_in_stress_mpa", &["0", "1e6"]),
        ("specimen", "hpm_radius_mm", &["0", "500"]),
        ("specimen", "bond_gap_mm", &["-0.1", "100"]),
        ("specimen", "min_contacts_floater", &["13"]),
        ("test", "axial_strain_rate_per_s", &["0", "-1", "1e6"]),
        ("test", "max_axial_strain", &["0", "0.0008", "0.9"]),
        ("test", "post_peak_drop", &["0", "2"]),
        ("test", "record_every_strain", &["0", "0.1"]),
        ("test", "consolidation_max_steps", &["0"]),
        ("test", "servo_relaxation", &["0", "5"]),
        ("test", "servo_max_speed_m_s", &["0", "1e6"]),
        ("test", "ucs_seating_stress_mpa", &["0", "1e6"]),
    ];
    let mut cases = Vec::new();
    for (table, key, values) in fields {
        for v in *values {
            cases.push(config_case(
                &format!("{table}.{key} = {v}"),
                with_value(table, key, v),
                &[&[key], &["allowed", "invalid", "range", "expected"]],
            ));
        }
        cases.push(config_case(
            &format!("{table}.{key} as text"),
            with_value(table, key, "\"ten\""),
            &[&[key], &["invalid type", "expected"]],
        ));
    }
    for v in ["[]", "[3.0, -1.0]", "[3000.0]", "[1e6]", "[nan]"] {
        cases.push(config_case(
            &format!("test.confining_mpa = {v}"),
            with_value("test", "confining_mpa", v),
            &[&["confining_mpa"], &["allowed", "at least one"]],
        ));
    }
    for (table, key) in [
        ("", "nmae"),
        ("material", "frction"),
        ("engine", "thread"),
        ("specimen", "seeds"),
        ("test", "confinig_mpa"),
        ("output", "vtk_every"),
    ] {
        cases.push(config_case(
            &format!("unknown key {key}"),
            with_value(table, key, "1"),
            &[&[key], &["unknown field"]],
        ));
    }
    for name in ["../../x", "a/b", "", ".hidden", "x y", "..", "a\\\\b"] {
        cases.push(config_case(
            &format!("name {name:?}"),
            with_value("", "name", &format!("\"{name}\"")),
            &[&["name"], &["folder name"]],
        ));
    }
    cases.push(config_case(
        "bonded with zero bond modulus",
        with_value("material", "bond_modulus_gpa", "0"),
        &[&["bond_modulus_gpa"], &["bonded"]],
    ));
    cases.push(config_case(
        "density scaling without a step",
        with_value("engine", "density_scaling", "true"),
        &[&["timestep_s"], &["density_scaling"]],
    ));
    cases.push(config_case(
        "vtk strain beyond the test",
        format!("{BASE}\n[output]\nvtk_at_strains = [0.5]\n"),
        &[&["vtk_at_strains"], &["allowed"]],
    ));
    cases.push(config_case(
        "unknown effect kind",
        format!("{BASE}\n[[effects]]\nkind = \"magic\"\n"),
        &[&["magic"], &["unknown variant", "expected"]],
    ));
    cases.push(config_case(
        "TOML syntax error",
        format!("{BASE}\n[material\n"),
        &[&["bad.toml"], &["invalid", "expected"]],
    ));
    cases.push(config_case(
        "not UTF-8",
        String::from_utf8_lossy(&[0xff, 0xfe, 0x00, 0x41]).into_owned(),
        &[&["bad.toml"]],
    ));
    cases.push(case(
        "missing config file",
        &["run", "nope.toml", "--out", "out"],
        &[&["nope.toml"]],
    ));
    cases
}

/// A lattice of `n`³ touching spheres (radius 0.5 mm), as CSV lines.
fn lattice(n: usize) -> Vec<String> {
    let r = 0.5e-3;
    let mut rows = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = |i: usize| i as f64 * 2.0 * r;
                rows.push(format!("{:e},{:e},{:e},{:e}", p(x), p(y), p(z), r));
            }
        }
    }
    rows
}

fn spheres_file(rows: &[String]) -> String {
    format!("x,y,z,radius\n{}\n", rows.join("\n"))
}

fn specimen_case(name: &str, body: String, expect: &[&[&str]]) -> Case {
    let cfg = format!("specimen_path = \"spheres.csv\"\n{BASE}");
    case(
        name,
        &["run", "cfg.toml", "--out", "out", "--quiet"],
        expect,
    )
    .file("cfg.toml", cfg)
    .file("spheres.csv", body)
}

/// Implausible packings and broken sphere files.
fn specimen_cases() -> Vec<Case> {
    let good = lattice(6);
    let mut cases = Vec::new();
    let mut dup = good.clone();
    dup.push("1e-9,0,0,5e-4".into());
    cases.push(specimen_case(
        "two spheres 1 nm apart",
        spheres_file(&dup),
        &[&["lines 2 and 218"], &["twice", "duplicate"]],
    ));
    let mut deep = good.clone();
    deep.push("3e-4,0,0,5e-4".into());
    cases.push(specimen_case(
        "a deep overlap",
        spheres_file(&deep),
        &[&["line"], &["overlap", "duplicate"]],
    ));
    cases.push(specimen_case(
        "too few particles",
        spheres_file(&lattice(2)),
        &[&["8"], &["particles", "spheres"]],
    ));
    let sparse: Vec<String> = (0..100)
        .map(|k| format!("{:e},0,0,5e-4", k as f64 * 5e-3))
        .collect();
    cases.push(specimen_case(
        "isolated particles",
        spheres_file(&sparse),
        &[&["no other sphere"], &["lines 2, 3"]],
    ));
    let mm: Vec<String> = good
        .iter()
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            format!(
                "{},{},{},{}",
                v[0] * 1e3,
                v[1] * 1e3,
                v[2] * 1e3,
                v[3] * 1e3
            )
        })
        .collect();
    cases.push(specimen_case(
        "radii in mm",
        spheres_file(&mm),
        &[&["radius"], &["metres", "mm"]],
    ));
    let pos_mm: Vec<String> = good
        .iter()
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            format!("{},{},{},{}", v[0] * 1e3, v[1] * 1e3, v[2] * 1e3, v[3])
        })
        .collect();
    cases.push(specimen_case(
        "positions in mm, radii in m",
        spheres_file(&pos_mm),
        &[&["mm", "units", "isolated"]],
    ));
    let tiny: Vec<String> = good.iter().map(|l| l.replace("5e-4", "5e-8")).collect();
    cases.push(specimen_case(
        "radii in km",
        spheres_file(&tiny),
        &[&["radius", "radii"], &["metres", "µm", "micro"]],
    ));
    for (what, row, words) in [
        ("NaN radius", "0,0,0,nan", &["radius", "finite"][..]),
        ("negative radius", "0,0,0,-5e-4", &["radius", "> 0"][..]),
        ("zero radius", "0,0,0,0", &["radius", "> 0"][..]),
        (
            "text cell",
            "0,zero,0,5e-4",
            &["`zero`", "not a number"][..],
        ),
        ("inf coordinate", "inf,0,0,5e-4", &["finite", "x"][..]),
        ("short row", "0,0,5e-4", &["line", "field"][..]),
    ] {
        let mut rows = good.clone();
        rows.push(row.into());
        cases.push(specimen_case(
            what,
            spheres_file(&rows),
            &[&[words[0]], &[words[1]]],
        ));
    }
    cases.push(specimen_case(
        "missing radius column",
        "x,y,z\n0,0,0\n".into(),
        &[&["radius"], &["column"]],
    ));
    cases.push(specimen_case(
        "empty file",
        String::new(),
        &[&["spheres.csv"]],
    ));
    cases.push(specimen_case(
        "header only",
        "x,y,z,radius\n".into(),
        &[&["no spheres"]],
    ));
    cases
}

fn measured_case(name: &str, file: &str, body: String, expect: &[&[&str]]) -> Case {
    case(
        name,
        &[
            "compare",
            "model.toml",
            file,
            "--out",
            "out",
            "--no-history",
        ],
        expect,
    )
    .file("model.toml", BASE)
    .file(file, body)
}

fn curve(rows: &[(f64, f64, f64)]) -> String {
    let mut s = String::from("confining_mpa,axial_strain,deviatoric_stress_mpa\n");
    for (c, e, q) in rows {
        s.push_str(&format!("{c},{e},{q}\n"));
    }
    s
}

/// A plausible curve at σ3 (MPa) rising to q_peak at 1.5 % strain, then softening.
fn plausible(sigma3: f64, q_peak: f64, strain_scale: f64, q_scale: f64) -> Vec<(f64, f64, f64)> {
    (1..=20)
        .map(|k| {
            let e = 0.001 * k as f64;
            let q = q_peak * (1.0 - (1.0 - e / 0.015).powi(2)).max(0.3);
            (sigma3, e * strain_scale, q * q_scale)
        })
        .collect()
}

/// Implausible and malformed lab data.
fn measured_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    let kpa: Vec<_> = plausible(3.0, 22.0, 1.0, 1.0)
        .into_iter()
        .map(|(c, e, q)| (c * 1e3, e, q * 1e3))
        .collect();
    cases.push(measured_case(
        "kPa in _mpa columns",
        "lab.csv",
        curve(&kpa),
        &[
            &["confining_mpa", "deviatoric_stress_mpa"],
            &["kPa", "1000"],
        ],
    ));
    let huge: Vec<_> = plausible(1e6, 22.0, 1.0, 1.0);
    cases.push(measured_case(
        "σ3 = 1e6 MPa",
        "lab.csv",
        curve(&huge),
        &[&["confining_mpa"], &["500"]],
    ));
    let pct: Vec<_> = (1..=20)
        .map(|k| (3.0, 0.0225 * k as f64, 22.0 * (k as f64 / 20.0)))
        .collect();
    cases.push(
        case(
            "percent strains, all ≤ 0.5",
            &[
                "compare",
                "model.toml",
                "lab",
                "--out",
                "out",
                "--no-history",
            ],
            &[&["axial_strain", "strain"], &["percent", "100"]],
        )
        .file("model.toml", BASE)
        .file("lab/curve.csv", curve(&pct))
        .file(
            "lab/summary.csv",
            "confining_mpa,youngs_modulus_gpa\n3,2.93\n",
        ),
    );
    cases.push(measured_case(
        "q in kPa only",
        "lab.csv",
        curve(&plausible(3.0, 22.0, 1.0, 1e3)),
        &[&["deviatoric_stress_mpa"], &["kPa", "1000", "2000"]],
    ));
    for (what, body, words) in [
        (
            "NaN stress",
            "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.001,1\n3,0.002,nan\n3,0.003,3\n",
            &["deviatoric_stress_mpa", "finite"][..],
        ),
        (
            "kPa header",
            "confining_kpa,axial_strain,deviatoric_stress_mpa\n3,0.001,1\n",
            &["confining_kpa", "MPa"][..],
        ),
        (
            "percent header",
            "confining_mpa,axial_strain_percent,deviatoric_stress_mpa\n3,0.1,1\n",
            &["axial_strain_percent", "fraction"][..],
        ),
        (
            "strain in percent > 0.5",
            "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.5,1\n3,1.0,2\n3,1.5,3\n",
            &["axial_strain", "percent"][..],
        ),
        (
            "strain not increasing",
            "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.002,1\n3,0.001,2\n3,0.003,3\n",
            &["axial_strain", "increasing"][..],
        ),
        (
            "negative confining",
            "confining_mpa,axial_strain,deviatoric_stress_mpa\n-3,0.001,1\n-3,0.002,2\n-3,0.003,3\n",
            &["confining", "negative"][..],
        ),
        (
            "too few points",
            "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.001,1\n",
            &["axial_strain", "at least 3"][..],
        ),
        (
            "semicolons",
            "confining_mpa;axial_strain;deviatoric_stress_mpa\n3;0.001;1\n",
            &["comma", ";"][..],
        ),
        ("empty file", "", &["empty", "header"][..]),
        (
            "modulus in MPa",
            "confining_mpa,youngs_modulus_gpa\n3,2930\n",
            &["youngs_modulus_gpa", "MPa"][..],
        ),
        (
            "Poisson's ratio above 0.5",
            "confining_mpa,poisson_ratio\n3,0.7\n",
            &["poisson_ratio", "0.5"][..],
        ),
        (
            "summary peak in kPa",
            "confining_mpa,peak_deviatoric_stress_mpa\n3,22390\n",
            &["peak_deviatoric_stress_mpa", "kPa"][..],
        ),
        (
            "summary σ3 in kPa",
            "confining_mpa,peak_deviatoric_stress_mpa\n3000,22.39\n",
            &["confining_mpa", "500"][..],
        ),
        (
            "peak strain in percent ≤ 0.5",
            "confining_mpa,peak_deviatoric_stress_mpa,youngs_modulus_gpa,axial_strain_at_peak\n3,22.39,2.93,0.45\n",
            &["axial_strain_at_peak", "percent"][..],
        ),
        (
            "unknown column",
            "confining_mpa,axial_strain,deviatoric_stress_mpa,colour\n3,0.001,1,red\n",
            &["colour", "column"][..],
        ),
        (
            "row too long",
            "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.001,1,9\n",
            &["fields", "columns"][..],
        ),
    ] {
        cases.push(measured_case(
            what,
            "lab.csv",
            body.into(),
            &[&[words[0]], &[words[1]]],
        ));
    }
    cases.push(
        case(
            "missing measurements",
            &["compare", "model.toml", "nothing.csv", "--out", "out"],
            &[&["nothing.csv"]],
        )
        .file("model.toml", BASE),
    );
    cases.push(measured_case(
        "manifest with unknown key",
        "m/measured.toml",
        "curves = [\"a.csv\"]\ncolour = 1\n".into(),
        &[&["colour"], &["unknown"]],
    ));
    cases.push(measured_case(
        "manifest naming a missing file",
        "m/measured.toml",
        "curves = [\"absent.csv\"]\n".into(),
        &[&["absent.csv"]],
    ));
    cases
}

/// Command-line options out of range, or in combinations that cannot apply.
fn cli_cases() -> Vec<Case> {
    let mut cases = cli_flag_cases();
    cases.extend(lab_command_cases());
    cases.extend(loaded_specimen_cases());
    for c in cases.iter_mut() {
        if c.args[0] == "synthesize" {
            c.files.push(("model.toml".into(), BASE.into()));
        }
    }
    cases
}

/// Options of `run`, `reproduce`, `crossval` and the other commands that take no lab data.
fn cli_flag_cases() -> Vec<Case> {
    vec![
        case(
            "run --jobs-like threads 100000",
            &["run", "--threads", "100000", "--out", "o"],
            &[&["--threads"], &["core"]],
        ),
        case(
            "run --threads -1",
            &["run", "--threads=-1", "--out", "o"],
            &[&["--threads"]],
        ),
        case(
            "run --scale 0",
            &["run", "--scale", "0", "--out", "o"],
            &[&["--scale"], &["(0, 4]"]],
        ),
        case(
            "run --scale -1",
            &["run", "--scale=-1", "--out", "o"],
            &[&["--scale"]],
        ),
        case(
            "run --scale 100",
            &["run", "--scale", "100", "--out", "o"],
            &[&["--scale"], &["(0, 4]"]],
        ),
        case(
            "run --scale NaN",
            &["run", "--scale", "NaN", "--out", "o"],
            &[&["--scale"], &["finite"]],
        ),
        case(
            "run unknown option",
            &["run", "--scael", "0.5"],
            &[&["--scael"]],
        ),
        case(
            "bench --steps 0",
            &["bench", "--steps", "0"],
            &[&["--steps"], &["1 or more"]],
        ),
        case(
            "bench --repeats 0",
            &["bench", "--repeats", "0"],
            &[&["--repeats"]],
        ),
        case(
            "bench --strain-rate -1",
            &["bench", "--strain-rate=-1"],
            &[&["--strain-rate"]],
        ),
        case(
            "bench --skin-fraction 9",
            &["bench", "--skin-fraction", "9"],
            &[&["--skin-fraction"]],
        ),
        case(
            "bench --target-coordination 0",
            &["bench", "--target-coordination", "0"],
            &[&["--target-coordination"]],
        ),
        case(
            "reproduce --threads 5000",
            &["reproduce", "--threads", "5000"],
            &[&["--threads"], &["core"]],
        ),
        case(
            "reproduce --points 1",
            &["reproduce", "--points", "1"],
            &[&["--points"], &["2 to 100"]],
        ),
        case(
            "reproduce --rate 0",
            &["reproduce", "--rate", "0"],
            &[&["--rate"]],
        ),
        case(
            "crossval --sigma3 1e6",
            &["crossval", "x.toml", "--sigma3", "1e6"],
            &[&["--sigma3"], &["500"]],
        ),
        case(
            "crossval --jobs 9999",
            &["crossval", "x.toml", "--jobs", "9999"],
            &[&["--jobs"], &["core"]],
        ),
        case(
            "synthesize --points 0",
            &[
                "synthesize",
                "model.toml",
                "--points",
                "0",
                "--out",
                "s.csv",
            ],
            &[&["--points"], &["3 to"]],
        ),
        case(
            "synthesize --work without --engine yade",
            &["synthesize", "model.toml", "--out", "s.csv", "--work", "w"],
            &[&["--work"], &["--engine yade"]],
        ),
        case(
            "synthesize --engine liggghts",
            &[
                "synthesize",
                "model.toml",
                "--engine",
                "liggghts",
                "--out",
                "s.csv",
            ],
            &[&["--engine"], &["liggghts"], &["rockdem"], &["yade"]],
        ),
        case(
            "synthesize --noise -1",
            &["synthesize", "model.toml", "--noise=-1", "--out", "s.csv"],
            &[&["--noise"], &["[0, 0.5]"]],
        ),
        case(
            "synthesize --noise NaN",
            &[
                "synthesize",
                "model.toml",
                "--noise",
                "NaN",
                "--out",
                "s.csv",
            ],
            &[&["--noise"]],
        ),
        case(
            "synthesize --sigma3 -3",
            &["synthesize", "model.toml", "--sigma3=-3", "--out", "s.csv"],
            &[&["--sigma3"]],
        ),
        case(
            "synthesize --sigma3 3000",
            &[
                "synthesize",
                "model.toml",
                "--sigma3",
                "3000",
                "--out",
                "s.csv",
            ],
            &[&["--sigma3"], &["500"]],
        ),
    ]
}

/// Options of the commands that take a model and lab data.
fn lab_command_cases() -> Vec<Case> {
    let lab = "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.001,1\n3,0.002,2\n3,0.003,3\n";
    let with_lab = |c: Case| c.file("model.toml", BASE).file("lab.csv", lab);
    let mut cases = Vec::new();
    for c in [
        case(
            "compare --jobs 1103",
            &["compare", "model.toml", "lab.csv", "--jobs", "1103"],
            &[&["--jobs"], &["core"]],
        ),
        case(
            "compare --scale 0",
            &["compare", "model.toml", "lab.csv", "--scale", "0"],
            &[&["--scale"]],
        ),
        case(
            "compare --rate 1e6",
            &["compare", "model.toml", "lab.csv", "--rate", "1e6"],
            &[&["--rate"]],
        ),
        case(
            "compare --packings 0",
            &["compare", "model.toml", "lab.csv", "--packings", "0"],
            &[&["--packings"]],
        ),
        case(
            "diagnose --evaluations 0",
            &["diagnose", "model.toml", "lab.csv", "--evaluations", "0"],
            &[&["--evaluations"], &["1 to"]],
        ),
        case(
            "diagnose --packings 0",
            &["diagnose", "model.toml", "lab.csv", "--packings", "0"],
            &[&["--packings"]],
        ),
        case(
            "diagnose --finalists NaN",
            &["diagnose", "model.toml", "lab.csv", "--finalists", "NaN"],
            &[&["--finalists"]],
        ),
        case(
            "walk --calibration-evaluations 100001",
            &[
                "walk",
                "model.toml",
                "lab.csv",
                "--calibration-evaluations",
                "100001",
            ],
            &[&["--calibration-evaluations"], &["1 to 100000"]],
        ),
        case(
            "walk --finish-scale 0",
            &["walk", "model.toml", "lab.csv", "--finish-scale", "0"],
            &[&["--finish-scale"], &["(0, 4]"]],
        ),
        case(
            "walk --finish-evaluations 1",
            &["walk", "model.toml", "lab.csv", "--finish-evaluations", "1"],
            &[&["--finish-evaluations"], &["2 to 100000"], &["or 0"]],
        ),
        case(
            "walk --finish-effects without --finish-scale",
            &["walk", "model.toml", "lab.csv", "--finish-effects"],
            &[&["--finish-effects"], &["--finish-scale"]],
        ),
        case(
            "walk --finish-scale too small for the particles",
            &["walk", "model.toml", "lab.csv", "--finish-scale", "0.05"],
            &[&["--finish-scale 0.05"], &["diameter_mm"], &["scale 0.05"]],
        ),
        case(
            "walk --sequence-evaluations 1",
            &[
                "walk",
                "model.toml",
                "lab.csv",
                "--sequence-evaluations",
                "1",
            ],
            &[
                &["--sequence-evaluations"],
                &["1 is out of range"],
                &["2 to 100000"],
                &["or 0"],
            ],
        ),
        case(
            "diagnose --effect-sequence-evaluations 1",
            &[
                "diagnose",
                "model.toml",
                "lab.csv",
                "--effect-sequence-evaluations",
                "1",
            ],
            &[
                &["--effect-sequence-evaluations"],
                &["1 is out of range"],
                &["2 to 100000"],
            ],
        ),
        case(
            "diagnose --candidate-settings with a misspelt key",
            &[
                "diagnose",
                "model.toml",
                "lab.csv",
                "--candidate-settings",
                "known.toml",
            ],
            &[&["known.toml"], &["layer_thikness_mm"]],
        )
        .file(
            "known.toml",
            "[[effects]]\nkind = \"layer_anisotropy\"\nlayer_thikness_mm = 1.5\n",
        ),
        case(
            "diagnose --candidate-settings out of range",
            &[
                "diagnose",
                "model.toml",
                "lab.csv",
                "--candidate-settings",
                "known.toml",
            ],
            &[&["known.toml"], &["layer_thickness_mm"], &["-2"]],
        )
        .file(
            "known.toml",
            "[[effects]]\nkind = \"layer_anisotropy\"\nlayer_thickness_mm = -2.0\n",
        ),
        case(
            "diagnose --candidate-settings for a kind left out by --effects",
            &[
                "diagnose",
                "model.toml",
                "lab.csv",
                "--effects",
                "partial_bonding",
                "--candidate-settings",
                "known.toml",
            ],
            &[&["layer_anisotropy"], &["not among the candidates"]],
        )
        .file(
            "known.toml",
            "[[effects]]\nkind = \"layer_anisotropy\"\nlayer_thickness_mm = 1.5\n",
        ),
        case(
            "diagnose --candidate-settings for an effect the model has",
            &[
                "diagnose",
                "layered.toml",
                "lab.csv",
                "--candidate-settings",
                "known.toml",
            ],
            &[&["layer_anisotropy"], &["already has"]],
        )
        .file(
            "layered.toml",
            format!("{BASE}\n[[effects]]\nkind = \"layer_anisotropy\"\n"),
        )
        .file(
            "known.toml",
            "[[effects]]\nkind = \"layer_anisotropy\"\nlayer_thickness_mm = 1.5\n",
        ),
        case(
            "diagnose --candidate-settings missing",
            &[
                "diagnose",
                "model.toml",
                "lab.csv",
                "--candidate-settings",
                "nowhere.toml",
            ],
            &[&["nowhere.toml"]],
        ),
        case(
            "calibrate --budget 0",
            &["calibrate", "model.toml", "lab.csv", "--budget", "0"],
            &[&["--budget"], &["1 to"]],
        ),
        case(
            "calibrate --budget 2 for 3 params",
            &[
                "calibrate",
                "model.toml",
                "lab.csv",
                "--budget",
                "2",
                "--params",
                "material.friction,material.bond_cohesion_mpa,material.contact_modulus_gpa",
                "--out",
                "cal",
            ],
            &[&["--budget"], &["at least 4"]],
        ),
        case(
            "calibrate unknown parameter",
            &[
                "calibrate",
                "model.toml",
                "lab.csv",
                "--params",
                "material.colour",
                "--out",
                "cal",
            ],
            &[&["colour"]],
        ),
    ] {
        cases.push(with_lab(c));
    }
    cases
}

/// `--scale` and the walk's checks at other scales or packings where the config loads its
/// specimen from a file.
fn loaded_specimen_cases() -> Vec<Case> {
    let lab = "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.001,1\n3,0.002,2\n3,0.003,3\n";
    let loaded = format!("specimen_path = \"spheres.csv\"\n{BASE}");
    let with_files = |c: Case| {
        c.file("cfg.toml", loaded.clone())
            .file("spheres.csv", spheres_file(&lattice(6)))
            .file("lab.csv", lab)
    };
    [
        case(
            "--scale with a loaded specimen",
            &["run", "cfg.toml", "--scale", "0.5", "--out", "o"],
            &[&["--scale"], &["specimen_path"]],
        ),
        case(
            "compare --scale with a loaded specimen",
            &[
                "compare", "cfg.toml", "lab.csv", "--scale", "0.5", "--out", "o",
            ],
            &[&["--scale"], &["specimen_path"]],
        ),
        case(
            "walk --finish-scale with a loaded specimen",
            &[
                "walk",
                "cfg.toml",
                "lab.csv",
                "--finish-scale",
                "1",
                "--out",
                "o",
            ],
            &[&["--finish-scale 1"], &["specimen_path"]],
        ),
        case(
            "walk --fresh-packings with a loaded specimen",
            &[
                "walk",
                "cfg.toml",
                "lab.csv",
                "--fresh-packings",
                "2",
                "--out",
                "o",
            ],
            &[&["--fresh-packings 2"], &["specimen_path"]],
        ),
    ]
    .into_iter()
    .map(with_files)
    .collect()
}

/// Output paths that must never be written: files, foreign folders, results of other configs.
fn output_cases() -> Vec<Case> {
    let mut cases = run_output_cases();
    cases.extend(lab_output_cases());
    cases
}

/// Output paths of `run` and the other commands without lab data that must never be written.
fn run_output_cases() -> Vec<Case> {
    let lab = "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.001,1\n3,0.002,2\n3,0.003,3\n";
    let other = with_value("material", "friction", "0.5");
    let finished = |dir: &str, key: &str| {
        (
            format!("{dir}/.rockdem-output.json"),
            format!(
                "{{\"written_by\":\"rockdem 0.1.0\",\"command\":\"run\",\"name\":\"tiny\",\"complete_key\":\"{key}\",\"in_progress_key\":null}}"
            ),
        )
    };
    let (m, body) = finished("prev", "0123456789abcdef");
    vec![
        case(
            "--out an existing file",
            &["run", "cfg.toml", "--out", "f.txt"],
            &[&["f.txt"], &["not a folder"]],
        )
        .file("cfg.toml", BASE)
        .file("f.txt", "user data\n"),
        case(
            "--out an existing file --overwrite",
            &["run", "cfg.toml", "--out", "f.txt", "--overwrite"],
            &[&["f.txt"], &["not a folder"]],
        )
        .file("cfg.toml", BASE)
        .file("f.txt", "user data\n"),
        case(
            "--out a foreign folder --overwrite",
            &["run", "cfg.toml", "--out", "mine", "--overwrite"],
            &[&["mine"], &["not written by rockdem"]],
        )
        .file("cfg.toml", BASE)
        .file("mine/thesis.tex", "\\chapter{}\n"),
        case(
            "--out a foreign folder --resume",
            &["run", "cfg.toml", "--out", "mine", "--resume"],
            &[&["mine"], &["not written by rockdem"]],
        )
        .file("cfg.toml", BASE)
        .file("mine/thesis.tex", "\\chapter{}\n"),
        case(
            "--resume onto another config's results",
            &["run", "cfg.toml", "--out", "prev", "--resume"],
            &[&["prev"], &["another config"]],
        )
        .file("cfg.toml", other)
        .file(&m, body.clone())
        .file("prev/summary.json", "{}\n"),
        case(
            "rerun into finished results without --overwrite",
            &["run", "cfg.toml", "--out", "prev"],
            &[&["prev"], &["--overwrite"]],
        )
        .file("cfg.toml", BASE)
        .file(&m, body.clone())
        .file("prev/summary.json", "{}\n"),
        case(
            "damaged marker",
            &["run", "cfg.toml", "--out", "prev", "--overwrite"],
            &[&["damaged"]],
        )
        .file("cfg.toml", BASE)
        .file("prev/.rockdem-output.json", "{not json"),
        case(
            "compare into a run's results folder",
            &[
                "compare",
                "model.toml",
                "lab.csv",
                "--out",
                "prev",
                "--no-history",
            ],
            &[&["prev"], &["rockdem run"]],
        )
        .file("model.toml", BASE)
        .file("lab.csv", lab)
        .file(&m, body.clone()),
        case(
            "compare into a foreign folder",
            &[
                "compare",
                "model.toml",
                "lab.csv",
                "--out",
                "mine",
                "--no-history",
            ],
            &[&["mine"], &["not written by rockdem"]],
        )
        .file("model.toml", BASE)
        .file("lab.csv", lab)
        .file("mine/notes.txt", "x"),
    ]
}

/// Output paths of the lab commands that must never be written.
fn lab_output_cases() -> Vec<Case> {
    let lab = "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.001,1\n3,0.002,2\n3,0.003,3\n";
    vec![
        case(
            "calibrate --write over a user file",
            &[
                "calibrate",
                "model.toml",
                "lab.csv",
                "--write",
                "my.toml",
                "--out",
                "cal",
            ],
            &[&["my.toml"], &["not written by rockdem"]],
        )
        .file("model.toml", BASE)
        .file("lab.csv", lab)
        .file("my.toml", "# my own model\n"),
        case(
            "calibrate default target is a user file",
            &["calibrate", "model.toml", "lab.csv", "--out", "cal"],
            &[&["model-calibrated.toml"], &["not written by rockdem"]],
        )
        .file("model.toml", BASE)
        .file("lab.csv", lab)
        .file("model-calibrated.toml", "# hand-tuned\n"),
        case(
            "synthesize --out over a user file",
            &["synthesize", "model.toml", "--out", "lab.csv"],
            &[&["lab.csv"], &["not written by rockdem"]],
        )
        .file("model.toml", BASE)
        .file("lab.csv", lab),
        case(
            "synthesize --out a folder",
            &["synthesize", "model.toml", "--out", "d"],
            &[&["d"], &["folder"]],
        )
        .file("model.toml", BASE)
        .file("d/x", "x"),
        case(
            "reproduce --out a foreign folder --overwrite",
            &[
                "reproduce",
                "--quick",
                "--out",
                "mine",
                "--overwrite",
                "--quiet",
            ],
            &[&["mine"], &["not written by rockdem"]],
        )
        .file("mine/a.txt", "x"),
        case(
            "reproduce --out an existing file",
            &["reproduce", "--quick", "--out", "f.txt", "--quiet"],
            &[&["f.txt"], &["not a folder"]],
        )
        .file("f.txt", "x"),
        case(
            "sweep --jobs into a foreign folder",
            &["sweep", "sw.toml", "--jobs", "mine"],
            &[&["mine"], &["not written by rockdem"]],
        )
        .file(
            "sw.toml",
            format!("{BASE}\n[sweep]\nparameter = \"material.friction\"\nvalues = [0.2, 0.4]\n"),
        )
        .file("mine/job_000.toml", "# mine\n"),
        case(
            "crossval --out a file",
            &["crossval", "cfg.toml", "--out", "f.txt"],
            &[&["f.txt"], &["not a folder"]],
        )
        .file("cfg.toml", BASE)
        .file("f.txt", "x"),
    ]
}

/// Every file below `root` with its bytes.
fn snapshot(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    b"<dir>".to_vec(),
                );
                stack.push(p);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                out.insert(p.strip_prefix(root).unwrap().to_path_buf(), bytes);
            }
        }
    }
    out
}

/// Run one case in a fresh sandbox; return a description of what went wrong, if anything.
fn check(c: &Case) -> Option<String> {
    let tmp = tempfile::tempdir().unwrap();
    for (path, body) in &c.files {
        let p = tmp.path().join(path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, body).unwrap();
    }
    let before = snapshot(tmp.path());
    let out = Command::new(env!("CARGO_BIN_EXE_rockdem"))
        .args(&c.args)
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let after = snapshot(tmp.path());
    let mut problems = Vec::new();
    if out.status.success() {
        problems.push("exit code 0 (accepted)".to_string());
    }
    if out.status.code() == Some(101) || stderr.contains("panicked") {
        problems.push("panic".to_string());
    }
    for alts in &c.expect {
        if !alts.iter().any(|w| stderr.contains(w.as_str())) {
            problems.push(format!("message lacks any of {alts:?}"));
        }
    }
    if before != after {
        let changed: Vec<_> = after
            .keys()
            .chain(before.keys())
            .filter(|k| before.get(*k) != after.get(*k))
            .collect();
        problems.push(format!("files changed: {changed:?}"));
    }
    (!problems.is_empty()).then(|| {
        format!(
            "{}: {}\n    stderr: {}",
            c.name,
            problems.join("; "),
            stderr.trim()
        )
    })
}

#[test]
fn every_malformed_input_is_refused_before_work_with_a_clear_message() {
    let classes = [
        ("config", config_cases()),
        ("specimen", specimen_cases()),
        ("measurements", measured_cases()),
        ("cli", cli_cases()),
        ("output", output_cases()),
    ];
    let total: usize = classes.iter().map(|(_, c)| c.len()).sum();
    let mut failures = Vec::new();
    for (class, cases) in &classes {
        let bad: Vec<String> = cases.iter().filter_map(check).collect();
        eprintln!("{class}: {} cases, {} failed", cases.len(), bad.len());
        for b in &bad {
            eprintln!("  {b}");
        }
        failures.extend(bad.into_iter().map(|b| format!("[{class}] {b}")));
    }
    eprintln!("{total} malformed cases in all");
    assert!(total >= 150, "only {total} cases");
    assert!(
        failures.is_empty(),
        "{} of {total} cases failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

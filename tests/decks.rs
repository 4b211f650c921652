//! Deck generators: snapshot of the generated YADE and LIGGGHTS decks for a small fixed specimen
//! (so any change of a deck is a reviewed diff), plus checks that the per-pair constants written for
//! YADE are rockdem's own, and that impossible decks are refused with a clear message.
//!
//! Review snapshot changes with `cargo insta review` (or accept with `INSTA_UPDATE=always`).

use rockdem::decks::{
    self, DeckSetup, LiggghtsOptions, SpecimenView, YadeOptions, liggghts::size_classes,
    yade::TEMPLATE,
};
use rockdem::engine::V3;
use rockdem::engine::assign;
use rockdem::lab::config::{Material, MaterialConfig};
use rockdem::lab::genesis::SpecimenKind;
use rockdem::lab::protocol::{TestConfig, TestKind};
use rockdem::lab::specimen::Spheres;

/// 12 spheres on a jitter-free 2 x 2 x 3 arrangement inside a 4.6 mm x 6.2 mm cylinder, radii
/// 0.9-1.1 mm, and 10 bond pairs (touching, overlapping and gapped ones).
fn tiny_spheres() -> (Spheres, Vec<(u32, u32)>) {
    let mut positions = Vec::new();
    let mut radii = Vec::new();
    for k in 0..3 {
        for j in 0..2 {
            for i in 0..2 {
                let r = 0.9e-3 + 0.1e-3 * ((i + 2 * j + k) % 3) as f64;
                positions.push(V3::new(
                    (i as f64 - 0.5) * 2.0e-3,
                    (j as f64 - 0.5) * 2.0e-3,
                    1.1e-3 + k as f64 * 2.0e-3,
                ));
                radii.push(r);
            }
        }
    }
    let bonds = vec![
        (0, 1),
        (0, 2),
        (1, 3),
        (2, 3),
        (0, 4),
        (1, 5),
        (4, 5),
        (4, 8),
        (6, 7),
        (9, 11),
    ];
    (Spheres { positions, radii }, bonds)
}

fn view<'a>(sp: &'a Spheres, bonds: &'a [(u32, u32)]) -> SpecimenView<'a> {
    SpecimenView {
        kind: SpecimenKind::Gpm,
        spheres: sp,
        bonds,
        diameter_m: 4.6e-3,
        height_m: 6.2e-3,
        porosity: 0.5,
        seed: 7,
        scale: 0.2,
        bond_gap_m: 3.75e-5,
        locked_in_stress_pa: 1e5,
    }
}

fn material(bonded: bool) -> Material {
    MaterialConfig {
        bonded,
        moment_contribution_factor: 0.0,
        ..Default::default()
    }
    .validate()
    .unwrap()
}

fn test_config() -> TestConfig {
    TestConfig {
        confining_mpa: vec![3.0],
        axial_strain_rate_per_s: 10.0,
        ..Default::default()
    }
}

fn setup<'a>(sp: SpecimenView<'a>, m: &'a Material, t: &'a TestConfig) -> DeckSetup<'a> {
    DeckSetup {
        name: "tiny",
        specimen: sp,
        material: m,
        local_damping: 0.7,
        test: t,
        sigma3_mpa: 3.0,
        dt_s: 1e-7,
        skin_m: 1.5e-4,
        effects: &[],
    }
}

/// Snapshot text: every non-data file in full, data files too (the specimen is tiny), with the
/// version string neutralised so a version bump alone is not a deck change.
fn snapshot_text(deck: &decks::Deck, with_data: bool) -> String {
    let mut s = format!("command: {}\n", deck.command_line());
    for f in &deck.files {
        if f.data && !with_data {
            s.push_str(&format!(
                "==== {} ({} lines, not shown)\n",
                f.name,
                f.text.lines().count()
            ));
            continue;
        }
        s.push_str(&format!("==== {}\n{}", f.name, f.text));
        if !f.text.ends_with('\n') {
            s.push('\n');
        }
    }
    s.replace(env!("CARGO_PKG_VERSION"), "<version>")
}

#[test]
fn yade_deck_snapshot() {
    let (spheres, bonds) = tiny_spheres();
    let sp = view(&spheres, &bonds);
    let m = material(true);
    let t = test_config();
    let deck = decks::yade::deck(&setup(sp, &m, &t), &YadeOptions::default()).unwrap();
    assert_eq!(deck.main, "triax.py");
    insta::assert_snapshot!("yade_tiny", snapshot_text(&deck, true));
}

#[test]
fn liggghts_deck_snapshot() {
    let (spheres, bonds) = tiny_spheres();
    let sp = view(&spheres, &bonds);
    let m = material(false);
    let t = test_config();
    let opts = LiggghtsOptions {
        size_classes: 3,
        staves: 8,
        ..Default::default()
    };
    let deck = decks::liggghts::deck(&setup(sp, &m, &t), &opts).unwrap();
    // the 8 stave meshes are one shape rotated: show the first, name the others
    let mut d = deck.clone();
    let others: Vec<String> = d
        .files
        .iter()
        .filter(|f| f.name.starts_with("mesh_stave_") && f.name != "mesh_stave_00.stl")
        .map(|f| f.name.clone())
        .collect();
    d.files.retain(|f| !others.contains(&f.name));
    let text = format!(
        "{}==== also: {}\n",
        snapshot_text(&d, true),
        others.join(" ")
    );
    insta::assert_snapshot!("liggghts_tiny", text);
}

#[test]
fn yade_bond_constants_are_rockdems_own() {
    let (spheres, bonds) = tiny_spheres();
    let sp = view(&spheres, &bonds);
    let m = material(true);
    let t = test_config();
    let deck = decks::yade::deck(&setup(sp, &m, &t), &YadeOptions::default()).unwrap();
    let bonds = deck.file("bonds.txt").unwrap();
    let rows: Vec<Vec<&str>> = bonds
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), sp.bonds.len(), "one line per rockdem bond pair");
    for (row, &(i, j)) in rows.iter().zip(sp.bonds) {
        assert_eq!(row[0].parse::<u32>().unwrap(), i);
        assert_eq!(row[1].parse::<u32>().unwrap(), j);
        let (ri, rj) = (sp.spheres.radii[i as usize], sp.spheres.radii[j as usize]);
        let b = assign::parallel_bond(&m, ri, rj);
        let c = assign::sphere_contact(&m, ri, rj);
        let v: Vec<f64> = row[2..].iter().map(|x| x.parse().unwrap()).collect();
        // shortest round-trip formatting: bit-identical
        assert_eq!(
            v,
            vec![
                b.kn_area,
                b.ks_area,
                c.kn,
                c.ks,
                b.area,
                b.tensile_strength,
                b.cohesion
            ]
        );
    }
    let spheres = deck.file("spheres.txt").unwrap();
    let first: Vec<f64> = spheres
        .lines()
        .find(|l| !l.starts_with('#'))
        .unwrap()
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    let p = sp.spheres.positions[0];
    assert_eq!(first, vec![p[0], p[1], p[2], sp.spheres.radii[0]]);
}

#[test]
fn yade_script_is_valid_python() {
    let Ok(py) = which_python() else {
        eprintln!("python3 not found: skipping the syntax check of the YADE deck");
        return;
    };
    let (spheres, bonds) = tiny_spheres();
    let sp = view(&spheres, &bonds);
    let m = material(true);
    let t = test_config();
    let deck = decks::yade::deck(&setup(sp, &m, &t), &YadeOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("triax.py");
    std::fs::write(&path, deck.file("triax.py").unwrap()).unwrap();
    let out = std::process::Command::new(py)
        .args([
            "-c",
            "import ast,sys; ast.parse(open(sys.argv[1]).read(), sys.argv[1])",
        ])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the YADE deck is not valid Python:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!TEMPLATE.contains("@@") || deck.file("triax.py").unwrap().find("@@").is_none());
}

fn which_python() -> Result<std::path::PathBuf, ()> {
    rockdem::report::crossval::find_executable("python3").ok_or(())
}

#[test]
fn decks_refuse_what_they_cannot_express() {
    let (spheres, bonds) = tiny_spheres();
    let sp = view(&spheres, &bonds);
    let t = test_config();
    let bonded = material(true);
    let e = decks::liggghts::deck(&setup(sp, &bonded, &t), &LiggghtsOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no bond model"), "{e}");
    let ucs = TestConfig {
        kind: TestKind::Ucs,
        ..test_config()
    };
    let e = decks::yade::deck(&setup(sp, &bonded, &ucs), &YadeOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("triaxial"), "{e}");
    let bad = YadeOptions {
        sleeve_segments: 3,
        ..Default::default()
    };
    let e = decks::yade::deck(&setup(sp, &bonded, &t), &bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("sleeve_segments"), "{e}");
    let cycled = TestConfig {
        unload_reload: Some(rockdem::lab::cycles::UnloadReload {
            at_axial_strain: vec![0.004],
            to_fraction: 0.3,
        }),
        ..test_config()
    };
    let unbonded = material(false);
    let e = decks::liggghts::deck(&setup(sp, &unbonded, &cycled), &LiggghtsOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("test.unload_reload"), "{e}");
}

#[test]
fn yade_header_warns_when_betabar_is_not_zero() {
    let (spheres, bonds) = tiny_spheres();
    let sp = view(&spheres, &bonds);
    let t = test_config();
    let m = MaterialConfig::default().validate().unwrap(); // betabar = 1
    let deck = decks::yade::deck(&setup(sp, &m, &t), &YadeOptions::default()).unwrap();
    assert!(
        deck.file("triax.py")
            .unwrap()
            .contains("WARNING: betabar = 1 > 0")
    );
}

#[test]
fn size_classes_are_equal_count_and_keep_ties() {
    let radii: Vec<f64> = (0..100).map(|k| 1.0 + (k % 10) as f64).collect();
    let c = size_classes(&radii, 5);
    assert_eq!(c.range.len(), 5);
    for (k, &r) in radii.iter().enumerate() {
        let (lo, hi) = c.range[c.of[k]];
        assert!(lo <= r && r <= hi);
    }
    let mono = size_classes(&[7.5e-4; 40], 6);
    assert_eq!(
        mono.range.len(),
        1,
        "a monodisperse specimen is one class (exact)"
    );
}

#[test]
fn config_with_crossval_table_is_split_and_checked() {
    let text = r#"
name = "x"
[test]
confining_mpa = [4.0]
[crossval]
sigma3_mpa = 2.5
[crossval.yade]
sleeve_segments = 48
[crossval.tolerance.yade]
peak_rel = 0.2
poisson_abs = 0.05
crack_count_rel = nan
"#;
    let (cfg, xv) =
        rockdem::report::crossval::parse_config(text, "<test>", std::path::Path::new(".")).unwrap();
    assert_eq!(cfg.name, "x");
    assert_eq!(xv.sigma3(&cfg).unwrap(), 2.5);
    assert_eq!(xv.yade.sleeve_segments, 48);
    assert_eq!(xv.tolerance.yade.peak_rel, Some(0.2));
    assert_eq!(xv.tolerance.yade.poisson_abs, Some(0.05));
    assert_eq!(
        xv.tolerance.yade.crack_count_rel, None,
        "nan = informational"
    );
    assert_eq!(
        xv.tolerance.yade.youngs_modulus_rel,
        Some(0.05),
        "metrics left out keep the engine default"
    );
    assert_eq!(xv.tolerance.liggghts.peak_rel, Some(0.10));
    let e = rockdem::report::crossval::parse_config(
        "[crossval]\nsigma3 = 2\n",
        "<test>",
        std::path::Path::new("."),
    )
    .unwrap_err();
    assert!(format!("{e:#}").contains("sigma3"), "{e:#}");
    let e =
        rockdem::report::crossval::parse_config("[tset]\n", "<test>", std::path::Path::new("."))
            .unwrap_err();
    assert!(format!("{e:#}").contains("tset"), "{e:#}");
}

/// Bond effects reach the YADE deck through its per-bond list: the rows are exactly the bonds a
/// rockdem simulation with the same effects installs, with their scattered strengths; the header
/// states each effect's mapping.
#[test]
fn yade_deck_carries_rockdems_bond_effects() {
    use rockdem::engine::SimulationBuilder;
    use rockdem::engine::step::BondRule;
    use rockdem::lab::effects::Effect;
    use rockdem::lab::effects::partial_bonding::PartialBonding;
    use rockdem::lab::effects::strength_scatter::StrengthScatter;
    let (spheres, bonds) = tiny_spheres();
    let sp = view(&spheres, &bonds);
    let m = material(true);
    let t = test_config();
    let effects = vec![
        Effect::PartialBonding(PartialBonding {
            unbonded_fraction: 0.3,
            seed: 2,
        }),
        Effect::StrengthScatter(StrengthScatter::default()),
    ];
    let mut s = setup(sp, &m, &t);
    s.effects = &effects;
    let deck = decks::yade::deck(&s, &YadeOptions::default()).unwrap();
    let rows: Vec<Vec<f64>> = deck
        .file("bonds.txt")
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    let sim = SimulationBuilder::new(
        m,
        rockdem::lab::config::EngineConfig::default()
            .validate()
            .unwrap(),
        spheres.positions.clone(),
        spheres.radii.clone(),
    )
    .bonds(BondRule::Pairs(bonds.clone()))
    .effects(&effects)
    .build()
    .unwrap();
    assert!(rows.len() < bonds.len(), "partial bonding removed some");
    assert_eq!(rows.len(), sim.bonds.bonds().len());
    let mut rows = rows;
    rows.sort_by(|a, b| (a[0], a[1]).partial_cmp(&(b[0], b[1])).unwrap());
    for (r, b) in rows.iter().zip(sim.bonds.bonds()) {
        assert_eq!((r[0] as u32, r[1] as u32), (b.i, b.j));
        assert_eq!(r[7], b.params.tensile_strength);
        assert_eq!(r[8], b.params.cohesion);
    }
    let script = deck.file("triax.py").unwrap();
    assert!(
        script.contains("Physical effect partial_bonding"),
        "header names the effect"
    );
    assert!(script.contains("Physical effect strength_scatter"));
}

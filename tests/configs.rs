//! The shipped configs parse and validate (so `rockdem run configs/….toml` cannot fail on input).

use rockdem::lab::study::RunConfig;

#[test]
fn shipped_configs_are_valid() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/configs");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let cfg = RunConfig::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            cfg.validate()
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 2);
}

#[test]
fn embedded_default_is_the_papers_gpm_triaxial_study() {
    let cfg = RunConfig::embedded_default();
    assert_eq!(cfg.test.confining_mpa, vec![3.0, 6.0, 9.0]);
    assert_eq!(cfg.specimen.diameter_mm, 25.0);
    assert_eq!(cfg.specimen.height_mm, 50.0);
    assert_eq!(format!("{:?}", cfg.specimen.kind), "Gpm");
}

fn repo_file(p: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn the_table1_plan_is_valid_and_holds_what_the_text_states() {
    let plan =
        rockdem::fit::plan::schema::Plan::read(&repo_file("reference/table1-fit.toml")).unwrap();
    let fitted: Vec<&str> = plan
        .plan
        .parameters
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    for stated in [
        "material.contact_stiffness_ratio",
        "material.bond_stiffness_ratio",
        "material.stiffness_ratio",
        "material.friction",
        "material.bond_cohesion_mpa",
    ] {
        assert!(
            !fitted.contains(&stated),
            "{stated} is stated by the text, not fitted"
        );
    }
    assert!(plan.plan.seeds.len() >= 3, "replicates need three packings");
}

#[test]
fn the_reconstructed_configs_record_their_fit_and_keep_the_stated_values() {
    let implied = RunConfig::read(&repo_file("configs/gpm-text-implied.toml")).unwrap();
    let mut materials = Vec::new();
    for (kind, f) in [
        ("Gpm", "configs/gpm-paper.toml"),
        ("Hpm", "configs/hpm-paper.toml"),
    ] {
        let text = std::fs::read_to_string(repo_file(f)).unwrap();
        assert!(
            text.starts_with(rockdem::fit::plan::report::FIT_HEADER),
            "{f} does not start with the fit header"
        );
        for must in [
            "Data (",
            "Misfit",
            "single packings",
            "Fitted (reconstructed)",
            "Stated by the text",
        ] {
            assert!(text.contains(must), "{f}: header lacks `{must}`");
        }
        let cfg = RunConfig::read(&repo_file(f)).unwrap();
        cfg.validate().unwrap();
        assert_eq!(format!("{:?}", cfg.specimen.kind), kind);
        assert_eq!(cfg.specimen.scale, 1.0, "{f} is the full-size specimen");
        let (m, i) = (&cfg.material, &implied.material);
        assert_eq!(m.contact_stiffness_ratio, i.contact_stiffness_ratio);
        assert_eq!(m.bond_stiffness_ratio, i.bond_stiffness_ratio);
        assert_eq!(m.friction, i.friction);
        assert_eq!(m.bond_cohesion_mpa, i.bond_cohesion_mpa);
        materials.push(cfg.material.clone());
    }
    assert_eq!(materials[0], materials[1], "GPM and HPM share one Table 1");
    assert_eq!(
        RunConfig::embedded_default(),
        RunConfig::read(&repo_file("configs/gpm-paper.toml")).unwrap(),
        "`rockdem run` without a config runs the reconstructed GPM"
    );
}

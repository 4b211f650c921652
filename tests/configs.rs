//! The shipped configs parse and validate (so `rockdem run configs/….toml` cannot fail on input).

use rockdem::run::RunConfig;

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

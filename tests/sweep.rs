//! Sweep configs expand into independent, valid job files with a manifest; bad sweeps are named.

use rockdem::lab::study::RunConfig;
use rockdem::lab::sweep::{expand, gather, parse, write_jobs};

const BASE: &str = r#"
name = "coh"
[specimen]
scale = 0.3
[test]
confining_mpa = [3.0]
[sweep]
parameter = "material.bond_cohesion_mpa"
values = [10.0, 30.0]
also = ["material.bond_tensile_strength_mpa"]
"#;

#[test]
fn sweep_expands_into_job_files_and_a_manifest() {
    let (base, spec) = parse(BASE, "coh.toml").unwrap();
    let jobs = expand(&base, &spec, "coh.toml").unwrap();
    assert_eq!(jobs.len(), 2);
    assert_eq!(jobs[1].config.material.bond_cohesion_mpa, 30.0);
    assert_eq!(jobs[1].config.material.bond_tensile_strength_mpa, 30.0);
    assert_eq!(
        jobs[1].config.specimen.scale, 0.3,
        "the rest of the config is kept"
    );
    assert_eq!(jobs[0].config.name, "coh-000");
    let dir = tempfile::tempdir().unwrap();
    let m = write_jobs(dir.path(), &spec, &jobs).unwrap();
    for (j, job) in m.jobs.iter().zip(&jobs) {
        let back = RunConfig::read(&dir.path().join(&j.config)).unwrap();
        assert_eq!(back, job.config, "a job file reads back as the same config");
    }
    let (_, rows) = gather(&dir.path().join("manifest.json")).unwrap();
    assert!(rows.iter().all(|(_, s)| s.is_none()), "no results yet");
}

#[test]
fn a_misspelt_parameter_is_rejected_by_name() {
    let text = BASE.replace("material.bond_cohesion_mpa", "material.bond_cohesionn_mpa");
    let (base, spec) = parse(&text, "coh.toml").unwrap();
    let err = expand(&base, &spec, "coh.toml").unwrap_err().to_string();
    assert!(err.contains("bond_cohesionn_mpa"), "{err}");
}

#[test]
fn an_out_of_range_sweep_value_names_the_field() {
    let text = BASE.replace("values = [10.0, 30.0]", "values = [10.0, -5.0]");
    let (base, spec) = parse(&text, "coh.toml").unwrap();
    let err = expand(&base, &spec, "coh.toml").unwrap_err().to_string();
    // Both swept fields get -5; whichever is validated first is named.
    let named = err.contains("bond_cohesion_mpa") || err.contains("bond_tensile_strength_mpa");
    assert!(named && err.contains("-5"), "{err}");
}

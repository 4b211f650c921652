//! The Slurm executor on a real (single-node) Slurm cluster: a sweep and a calibration give the
//! same bits through Slurm as on this machine; a failed task is retried once, one that fails twice
//! is an error with its log; an interruption cancels the array.
//!
//! The cluster is started by `scripts/slurm/start.sh` (Debian's slurm-wlm and munge; slurmctld
//! and slurmd on this machine), which the test command `scripts/test.sh` runs first. Without a
//! cluster these tests **fail** when `CI=true` and are skipped otherwise, with a message.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const ROCKDEM: &str = env!("CARGO_BIN_EXE_rockdem");

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// True when a Slurm cluster answers; otherwise fails in CI and returns false (skip) locally.
fn cluster_up() -> bool {
    let up = Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .map(|o| {
            o.status.success()
                && String::from_utf8_lossy(&o.stdout)
                    .lines()
                    .any(|l| ["idle", "mixed", "allocated"].contains(&l.trim()))
        })
        .unwrap_or(false);
    if !up {
        let msg = "no Slurm cluster answers (sinfo); start a single-node one with \
                   scripts/slurm/start.sh (as root: installs slurm-wlm and munge)";
        if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
            panic!("CI=true and {msg}");
        }
        eprintln!("SKIPPED: {msg}");
    }
    up
}

fn rockdem(args: &[&str], cwd: &Path) -> Output {
    Command::new(ROCKDEM)
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("rockdem starts")
}

fn ok(o: Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        o.status.success(),
        "rockdem failed: {err}\n{}",
        String::from_utf8_lossy(&o.stdout)
    );
    err
}

const SWEEP: &str = r#"
name = "coh"
[specimen]
scale = 0.3
[test]
confining_mpa = [3.0]
axial_strain_rate_per_s = 10.0
[output]
vtk_at_strains = []
vtk_at_peak_and_end = false
[sweep]
parameter = "material.bond_cohesion_mpa"
values = [10.0, 30.0]
also = ["material.bond_tensile_strength_mpa"]
"#;

/// JSON with the fields that say how and where a run went (wall clocks, thread counts) removed.
fn physics_of(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| {
                !(k.starts_with("wall_clock") || k.starts_with("threads") || k == "search_s")
            });
            m.values_mut().for_each(physics_of);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(physics_of),
        _ => {}
    }
}

fn json(p: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    physics_of(&mut v);
    v
}

/// Every file below `a` has its twin below `b`: byte-identical, or for `*.json` identical but for
/// wall clocks and thread counts. Text reports (which print the wall clock) are skipped.
fn same_tree(a: &Path, b: &Path) -> usize {
    let mut n = 0;
    for e in std::fs::read_dir(a).unwrap() {
        let p = e.unwrap().path();
        let q = b.join(p.file_name().unwrap());
        if p.is_dir() {
            n += same_tree(&p, &q);
        } else if p.extension().is_some_and(|x| x == "json") {
            assert_eq!(json(&p), json(&q), "{} vs {}", p.display(), q.display());
            n += 1;
        } else if p.extension().is_some_and(|x| x == "csv" || x == "toml") {
            assert_eq!(
                std::fs::read(&p).unwrap(),
                std::fs::read(&q).unwrap(),
                "{} vs {}",
                p.display(),
                q.display()
            );
            n += 1;
        }
    }
    n
}

#[test]
fn a_sweep_through_slurm_gives_the_local_bits() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("sweep.toml"), SWEEP).unwrap();
    let local = ok(rockdem(
        &["sweep", "sweep.toml", "--out", "local"],
        dir.path(),
    ));
    assert!(!local.contains("slurm:"), "{local}");
    let remote = ok(rockdem(
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "slurm",
            "--executor",
            "slurm",
        ],
        dir.path(),
    ));
    assert!(remote.contains("submitted job array"), "{remote}");
    let files = same_tree(
        &dir.path().join("local/results"),
        &dir.path().join("slurm/results"),
    );
    assert!(
        files >= 8,
        "curves, cracks, specimens and summaries compared: {files}"
    );
    // Submitted again, the finished studies are kept: no array is submitted.
    let again = ok(rockdem(
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "slurm",
            "--executor",
            "slurm",
        ],
        dir.path(),
    ));
    assert!(!again.contains("submitted job array"), "{again}");
}

fn calibrate(out: &str, extra: &[&str], cwd: &Path) -> Output {
    let model = repo().join("configs/gpm-text-implied.toml");
    let measured = repo().join("measurements/paper-3dp-experiment");
    let write = format!("{out}/calibrated.toml");
    let mut args = vec![
        "calibrate",
        model.to_str().unwrap(),
        measured.to_str().unwrap(),
        "--scale",
        "0.3",
        "--rate",
        "10",
        "--params",
        "material.bond_cohesion_mpa,material.modulus_gpa",
        "--budget",
        "5",
        "--no-history",
        "--out",
        out,
        "--write",
        &write,
    ];
    args.extend_from_slice(extra);
    rockdem(&args, cwd)
}

#[test]
fn a_calibration_through_slurm_gives_the_local_bits_and_reuses_its_cache() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    ok(calibrate("local", &[], dir.path()));
    let remote = ok(calibrate("slurm", &["--executor", "slurm"], dir.path()));
    assert!(remote.contains("submitted job array"), "{remote}");
    let (l, s) = (dir.path().join("local"), dir.path().join("slurm"));
    assert_eq!(
        json(&l.join("calibration.json")),
        json(&s.join("calibration.json"))
    );
    assert_eq!(
        std::fs::read_to_string(l.join("calibrated.toml")).unwrap(),
        std::fs::read_to_string(s.join("calibrated.toml")).unwrap()
    );
    let cached = same_tree(&l.join("cache"), &s.join("cache"));
    assert!(
        cached >= 9,
        "every run of the calibration compared: {cached}"
    );
    // The same command again finds every run in the shared cache.
    let again = ok(calibrate("slurm", &["--executor", "slurm"], dir.path()));
    assert!(!again.contains("submitted job array"), "{again}");
}

/// A `rockdem` stand-in for the compute nodes: `body` runs first (it may exit), then the binary.
fn wrapper(dir: &Path, body: &str) -> PathBuf {
    let p = dir.join("rockdem-wrapper.sh");
    std::fs::write(&p, format!("#!/bin/sh\n{body}\nexec '{ROCKDEM}' \"$@\"\n")).unwrap();
    Command::new("chmod").arg("+x").arg(&p).status().unwrap();
    p
}

#[test]
fn a_failed_task_is_retried_once_and_a_twice_failed_one_is_named_with_its_log() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("sweep.toml"), SWEEP).unwrap();
    let marks = dir.path().join("marks");
    std::fs::create_dir(&marks).unwrap();
    // First attempt of every task fails; the retry succeeds.
    let flaky = wrapper(
        dir.path(),
        &format!(
            "m='{}'/$(basename \"$2\")\nif [ ! -e \"$m\" ]; then touch \"$m\"; echo 'node lost the task' >&2; exit 3; fi",
            marks.display()
        ),
    );
    std::fs::write(
        dir.path().join("cluster.toml"),
        format!(
            "[slurm]\nrockdem = \"{}\"\npoll_seconds = 0.5\n",
            flaky.display()
        ),
    )
    .unwrap();
    let cfg = ["--executor", "slurm", "--executor-config", "cluster.toml"];
    let mut args = vec!["sweep", "sweep.toml", "--out", "flaky"];
    args.extend_from_slice(&cfg);
    let err = ok(rockdem(&args, dir.path()));
    assert!(err.contains("retrying them once"), "{err}");
    assert!(
        err.contains("node lost the task"),
        "the log tail is shown: {err}"
    );
    assert!(
        dir.path()
            .join("flaky/results/job_001/summary.json")
            .is_file()
    );

    // Every attempt fails: an error that names the task and shows its log.
    wrapper(dir.path(), "echo 'no licence for this node' >&2; exit 1");
    let mut args = vec!["sweep", "sweep.toml", "--out", "broken"];
    args.extend_from_slice(&cfg);
    let o = rockdem(&args, dir.path());
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("failed twice"), "{err}");
    assert!(err.contains("no licence for this node"), "{err}");
    assert!(err.contains("study"), "the task is named: {err}");
}

#[test]
fn an_interrupt_cancels_the_submitted_array() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A wrapper that sleeps stands for a long run.
    let slow = wrapper(dir.path(), "sleep 120");
    std::fs::write(dir.path().join("sweep.toml"), SWEEP).unwrap();
    std::fs::write(
        dir.path().join("cluster.toml"),
        format!(
            "[slurm]\nrockdem = \"{}\"\npoll_seconds = 0.5\n",
            slow.display()
        ),
    )
    .unwrap();
    let mut child = Command::new(ROCKDEM)
        .args([
            "sweep",
            "sweep.toml",
            "--out",
            "slow",
            "--executor",
            "slurm",
            "--executor-config",
            "cluster.toml",
        ])
        .current_dir(dir.path())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(stderr));
    let job = loop {
        let l = lines.next().expect("a submission line").unwrap();
        if let Some(rest) = l.strip_prefix("slurm: submitted job array ") {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
    let status = child.wait().unwrap();
    assert!(!status.success());
    let text = rest.join("\n");
    assert!(text.contains(&format!("scancel {job}")), "{text}");
    // The array has left the queue (or is leaving it).
    let mut gone = false;
    for _ in 0..40 {
        let q = Command::new("squeue")
            .args(["-h", "-j", &job, "-o", "%T"])
            .output()
            .unwrap();
        let s = String::from_utf8_lossy(&q.stdout);
        if s.trim().is_empty() || s.lines().all(|l| l.trim() == "COMPLETING") {
            gone = true;
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(250));
    }
    assert!(gone, "job {job} still queued after the interrupt");
}

#[test]
fn a_crossval_engine_run_through_slurm_gives_the_local_numbers() {
    if !cluster_up() {
        return;
    }
    if Command::new("liggghts").arg("-h").output().is_err() {
        let msg = "`liggghts` is not installed (scripts/setup.sh installs it)";
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true and {msg}"
        );
        eprintln!("SKIPPED: {msg}");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = repo().join("src/decks/configs/crossval-gpm.toml");
    let args = |out: &'static str| {
        vec![
            "crossval".to_string(),
            cfg.display().to_string(),
            "--engines".into(),
            "liggghts".into(),
            "--scale".into(),
            "0.35".into(),
            "--sigma3".into(),
            "3".into(),
            "--quiet".into(),
            "--out".into(),
            out.into(),
        ]
    };
    let a = args("local");
    ok(rockdem(
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
        dir.path(),
    ));
    let mut b = args("slurm");
    b.extend(["--executor".into(), "slurm".into()]);
    let err = ok(rockdem(
        &b.iter().map(String::as_str).collect::<Vec<_>>(),
        dir.path(),
    ));
    assert!(err.contains("submitted job array"), "{err}");
    let strip = |p: &Path| {
        let mut v = json(p);
        let m = v.as_object_mut().unwrap();
        m.remove("out_dir");
        for o in m["outcomes"].as_array_mut().unwrap() {
            o.as_object_mut().unwrap().remove("dir");
        }
        v
    };
    let (l, s) = (
        strip(&dir.path().join("local/crossval.json")),
        strip(&dir.path().join("slurm/crossval.json")),
    );
    let liggghts = l["outcomes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["key"] == "liggghts")
        .expect("a LIGGGHTS outcome");
    assert_eq!(liggghts["status"]["state"], "ok", "{liggghts}");
    assert_eq!(l, s);
}

const FIT_PLAN: &str = r#"
name = "tiny"
scale = 0.3
seeds = [1, 2]
[models]
gpm = "MODEL"
[loading]
axial_strain_rate_per_s = 10.0
max_axial_strain = 0.02
post_peak_drop = 0.1
[search]
evaluations = 13
search_packings = 1
finalists = 1
[[parameter]]
name = "material.modulus_gpa"
lower = 0.5
upper = 4.0
start = 1.0
[[parameter]]
name = "material.bond_cohesion_mpa"
lower = 5.0
upper = 40.0
start = 10.0
[[target]]
id = "q3"
quantity = "peak_deviatoric_stress_mpa"
confining_mpa = [3.0]
value = 12.0
[[target]]
id = "e3"
quantity = "youngs_modulus_gpa"
confining_mpa = [3.0]
value = 1.5
"#;

#[test]
fn a_cma_es_fit_through_slurm_gives_the_local_search() {
    if !cluster_up() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let model = repo().join("configs/gpm-text-implied.toml");
    let plan = FIT_PLAN.replace("MODEL", model.to_str().unwrap());
    std::fs::write(dir.path().join("plan.toml"), plan).unwrap();
    ok(rockdem(
        &["fit", "plan.toml", "--out", "local", "--quiet"],
        dir.path(),
    ));
    let err = ok(rockdem(
        &[
            "fit",
            "plan.toml",
            "--out",
            "slurm",
            "--quiet",
            "--executor",
            "slurm",
        ],
        dir.path(),
    ));
    // One array per generation: the start point, two generations of six, the finalist packings.
    let arrays = err.matches("submitted job array").count();
    assert!((3..=5).contains(&arrays), "{arrays} arrays:\n{err}");
    assert_eq!(
        json(&dir.path().join("local/fit.json")),
        json(&dir.path().join("slurm/fit.json"))
    );
}

//! Interruption and resume through the `rockdem` binary: SIGINT or SIGTERM at several points of a
//! study (during genesis, consolidation and loading, with tests finished or not) leaves a
//! resumable run inside the named folder only, and `--resume` (here with another thread count)
//! gives results byte-identical to an uninterrupted run.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Instant;

const CONFIG: &str = r#"name = "interrupted"

[specimen]
kind = "gpm"
scale = 0.3
seed = 3

[engine]
threads = 2

[test]
kind = "triaxial"
confining_mpa = [1.0, 2.0, 3.0]
axial_strain_rate_per_s = 10.0
max_axial_strain = 0.008

[output]
vtk_at_strains = [0.001, 0.003]
checkpoint_every_s = 0.0
"#;

fn rockdem(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rockdem"));
    c.args(args).current_dir(dir).stderr(Stdio::piped());
    c
}

/// Every file below `root` (relative path, bytes), except the wall-clock dependent summaries.
fn files(root: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// A summary without the fields that record wall-clock time and thread counts.
fn stable_summary(bytes: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                for k in ["wall_clock_s", "threads_at_end", "parallelism", "threads"] {
                    m.remove(k);
                }
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

fn assert_same_results(reference: &Path, resumed: &Path, label: &str) {
    let a = files(reference);
    let b = files(resumed);
    let names = |f: &[(PathBuf, Vec<u8>)]| f.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b), "{label}: different file sets");
    for ((p, x), (_, y)) in a.iter().zip(&b) {
        let name = p.file_name().unwrap().to_string_lossy();
        if name == "summary.json" {
            assert_eq!(
                stable_summary(x),
                stable_summary(y),
                "{label}: {}",
                p.display()
            );
        } else if name == "report.txt" {
            // Wall-clock columns differ; the Mohr–Coulomb line must not.
            let mc = |t: &[u8]| {
                String::from_utf8_lossy(t)
                    .lines()
                    .filter(|l| l.starts_with("Mohr"))
                    .map(str::to_string)
                    .collect::<Vec<_>>()
            };
            assert_eq!(mc(x), mc(y), "{label}: report");
        } else {
            assert!(
                x == y,
                "{label}: {} differs from the uninterrupted run",
                p.display()
            );
        }
    }
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig} failed");
}

#[test]
fn interrupted_runs_resume_to_byte_identical_results() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("cfg.toml"), CONFIG).unwrap();
    let t0 = Instant::now();
    let st = rockdem(dir, &["run", "cfg.toml", "--out", "ref", "--quiet"])
        .status()
        .unwrap();
    assert!(st.success());
    let full = t0.elapsed();
    // Points spread over the run: genesis, first tests, a finished test, near the end.
    let points = [0.05, 0.2, 0.45, 0.7, 0.9];
    let mut interrupted = 0;
    for (k, frac) in points.iter().enumerate() {
        let out = format!("int{k}");
        let sig = if k % 2 == 0 { "-INT" } else { "-TERM" };
        let child = rockdem(dir, &["run", "cfg.toml", "--out", &out, "--quiet"])
            .spawn()
            .unwrap();
        std::thread::sleep(full.mul_f64(*frac));
        signal(&child, sig);
        let res = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&res.stderr);
        let root = dir.join(&out);
        if res.status.success() {
            // The run ended before the signal arrived: nothing to resume.
            assert!(!root.join(".in-progress").exists());
            assert_same_results(&dir.join("ref"), &root, &out);
            continue;
        }
        interrupted += 1;
        assert_eq!(res.status.code(), Some(130), "{out}: {stderr}");
        assert!(
            stderr.contains("--resume"),
            "{out}: the message says how to resume: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
        // Nothing outside the named folder: the sandbox holds only the config and the folders.
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        names.sort();
        assert!(
            names
                .iter()
                .all(|n| n == "cfg.toml" || n == "ref" || n.starts_with("int")),
            "files outside --out: {names:?}"
        );
        // Without --resume the run is refused, and the state is kept.
        let again = rockdem(dir, &["run", "cfg.toml", "--out", &out, "--quiet"])
            .output()
            .unwrap();
        assert!(!again.status.success());
        assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
        assert!(root.join(".in-progress").is_dir());
        let resumed = rockdem(
            dir,
            &[
                "run",
                "cfg.toml",
                "--out",
                &out,
                "--quiet",
                "--resume",
                "--threads",
                "1",
            ],
        )
        .output()
        .unwrap();
        assert!(
            resumed.status.success(),
            "{out}: {}",
            String::from_utf8_lossy(&resumed.stderr)
        );
        assert!(
            !root.join(".in-progress").exists(),
            "{out}: run state not cleaned"
        );
        assert_same_results(&dir.join("ref"), &root, &out);
        // A second --resume finds the run complete and changes nothing.
        let before = files(&root);
        let done = rockdem(
            dir,
            &["run", "cfg.toml", "--out", &out, "--quiet", "--resume"],
        )
        .output()
        .unwrap();
        assert!(done.status.success());
        assert!(
            before == files(&root),
            "{out}: --resume of a finished run changed files"
        );
    }
    assert!(
        interrupted >= 3,
        "only {interrupted} of the runs were interrupted"
    );
}

#[test]
fn resume_refuses_the_finished_results_of_another_config() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let fast = CONFIG.replace("confining_mpa = [1.0, 2.0, 3.0]", "confining_mpa = [1.0]");
    std::fs::write(dir.join("a.toml"), &fast).unwrap();
    std::fs::write(dir.join("b.toml"), fast.replace("seed = 3", "seed = 4")).unwrap();
    assert!(
        rockdem(dir, &["run", "a.toml", "--out", "res", "--quiet"])
            .status()
            .unwrap()
            .success()
    );
    let before = files(&dir.join("res"));
    let r = rockdem(
        dir,
        &["run", "b.toml", "--out", "res", "--quiet", "--resume"],
    )
    .output()
    .unwrap();
    let stderr = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "B must not replace A's results");
    assert!(stderr.contains("another config"), "{stderr}");
    assert!(before == files(&dir.join("res")), "A's results changed");
    // With --overwrite the user asks for the replacement, and gets it.
    assert!(
        rockdem(
            dir,
            &["run", "b.toml", "--out", "res", "--quiet", "--overwrite"]
        )
        .status()
        .unwrap()
        .success()
    );
    assert!(before != files(&dir.join("res")));
}

//! `rockdem bench` on a small specimen file: the JSON report carries the fields the speed issue
//! names, the thread counts agree bit for bit, and bad options are rejected by name.

mod common;

use rockdem::lab::specimen::Spheres;
use std::path::Path;
use std::process::Command;

/// Writes a 7×7×7 jittered block and returns the number of pairs the bench's bonding rule
/// d < 1.2·(R1 + R2) must bond, counted by brute force over all pairs.
fn write_specimen(path: &Path) -> usize {
    let (pos, rad) = common::jittered_block(7, 1e-3, 5);
    Spheres {
        positions: pos.clone(),
        radii: rad.clone(),
    }
    .write_csv(path)
    .unwrap();
    let mut pairs = 0;
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            if (pos[j] - pos[i]).norm() < 1.2 * (rad[i] + rad[j]) {
                pairs += 1;
            }
        }
    }
    pairs
}

/// The block specimen in a fresh temporary folder: (folder guard, file path, expected bonds).
fn block_specimen() -> (tempfile::TempDir, String, usize) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("block.csv");
    let expected_bonds = write_specimen(&file);
    let file = file.to_str().unwrap().to_string();
    (dir, file, expected_bonds)
}

fn bench(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rockdem"))
        .arg("bench")
        .args(args)
        .output()
        .expect("run rockdem bench")
}

/// `rockdem bench --json` with 10 warm-up steps, `steps` timed steps, one repeat, the thread counts
/// `threads` and the `extra` options; asserts success and returns the JSON report.
fn bench_json(file: &str, steps: &str, threads: &[&str], extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "--specimen",
        file,
        "--steps",
        steps,
        "--warmup",
        "10",
        "--repeats",
        "1",
        "--json",
        "--threads",
    ];
    args.extend_from_slice(threads);
    args.extend_from_slice(extra);
    let out = bench(&args);
    assert!(
        out.status.success(),
        "{extra:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// [`bench_json`] for `--unbonded` on one thread.
fn unbonded_json(file: &str, steps: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["--unbonded"];
    args.extend_from_slice(extra);
    bench_json(file, steps, &["1"], &args)
}

#[test]
fn bench_json_reports_the_named_fields_and_identical_thread_counts() {
    let (_dir, file, expected_bonds) = block_specimen();
    let file = file.as_str();
    for (mode, skin) in [("--bonded", None), ("--unbonded", Some("0.1"))] {
        let mut args = vec![mode];
        if mode == "--unbonded" {
            args.extend(["--target-coordination", "1.0"]);
        }
        if let Some(s) = skin {
            args.extend(["--skin-fraction", s]);
        }
        let v = bench_json(file, "60", &["1", "2"], &args);
        for key in [
            "us_per_particle_step",
            "particles",
            "bonds_per_particle",
            "contacts_per_particle",
            "threads",
            "steps",
            "stages",
            "skin_fraction",
        ] {
            assert!(v.get(key).is_some(), "{mode}: no `{key}` in {v}");
        }
        assert_eq!(v["particles"], 343);
        assert_eq!(v["steps"], 60);
        assert!(v["us_per_particle_step"].as_f64().unwrap() > 0.0);
        assert_eq!(v["deterministic"], true, "{mode}: threads disagree");
        for run in v["runs"].as_array().unwrap() {
            let fastest = run["fastest_us_per_particle_step"].as_f64().unwrap();
            let median = run["us_per_particle_step"].as_f64().unwrap();
            assert!(fastest > 0.0 && fastest <= median, "{mode}: {run}");
        }
        assert!(v["speedup_fastest"].as_f64().unwrap() > 0.0, "{mode}: {v}");
        // A stage's tasks run inside its wall time on its threads: busy ≤ threads × wall.
        for run in v["runs"].as_array().unwrap() {
            for stage in ["contacts", "walls", "integrate"] {
                let e = run["stages"][stage]["parallel_efficiency"]
                    .as_f64()
                    .unwrap();
                assert!(e > 0.0 && e <= 1.0, "{mode}, {stage}: efficiency {e}");
            }
        }
        let scaling = &v["scaling"];
        assert_eq!(scaling["threads"], 2, "{mode}: {v}");
        let e = scaling["efficiency"].as_f64().unwrap();
        assert!(e > 0.0 && e <= 1.0, "{mode}: {scaling}");
        assert!(
            scaling["work_inflation"].as_f64().unwrap() > 0.0,
            "{mode}: {scaling}"
        );
        let bonds = v["bonds_per_particle"].as_f64().unwrap();
        if mode == "--bonded" {
            assert_eq!(v["bonds"], expected_bonds);
            assert_eq!(bonds, expected_bonds as f64 / 343.0);
            assert_eq!(v["skin_fraction"], 0.2);
        } else {
            assert_eq!(bonds, 0.0);
            assert_eq!(v["skin_fraction"], 0.1);
        }
    }
}

#[test]
fn bench_rejects_a_skin_outside_its_range_by_name() {
    let (_dir, file, _) = block_specimen();
    let out = bench(&["--specimen", &file, "--steps", "5", "--skin-fraction", "3"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--skin-fraction") && err.contains('3') && err.contains("(0, 2]"),
        "{err}"
    );
}

/// `--contact-kernel`: every SIMD path this CPU runs (and `auto`) gives the per-pair reference's
/// final state (same state hash) after N bonded steps and after N steps of the pre-compressed
/// granular specimen, and the report names the path that ran and the paths the CPU runs. Paths
/// the CPU lacks are named as not tested.
#[test]
fn bench_contact_kernels_give_the_same_state_hash() {
    use rockdem::engine::contact_batch::BatchLanes;
    let (_dir, file, _) = block_specimen();
    let file = file.as_str();
    let (here, missing) = BatchLanes::on_this_cpu();
    if let Some(m) = missing {
        eprintln!("{m}");
    }
    let names: Vec<&str> = here.iter().map(|l| l.name()).collect();
    let mut kernels = vec!["per_pair"];
    kernels.extend(&names);
    kernels.push("auto");
    for mode in ["--bonded", "--unbonded"] {
        let mut hashes = Vec::new();
        for &kernel in &kernels {
            let v = bench_json(file, "300", &["1"], &[mode, "--contact-kernel", kernel]);
            let ran = v["contact_kernel"].as_str().unwrap().to_string();
            if kernel == "auto" {
                assert!(names.contains(&ran.as_str()), "auto ran {ran}");
            } else {
                assert_eq!(ran, kernel);
            }
            let paths: Vec<&str> = v["simd_paths"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p.as_str().unwrap())
                .collect();
            assert_eq!(paths, names);
            if mode == "--unbonded" {
                assert!(v["contacts_per_particle"].as_f64().unwrap() > 1.0);
            } else {
                assert!(v["bonds_per_particle"].as_f64().unwrap() > 1.0);
            }
            hashes.push((kernel, v["runs"][0]["state_hash"].clone()));
        }
        for h in &hashes[1..] {
            assert_eq!(
                h.1, hashes[0].1,
                "{mode}: {} differs from {}",
                h.0, hashes[0].0
            );
        }
    }
}

/// `--target-coordination`: the pre-compression stops at the first check at or above the target
/// (every 25 steps, so close to it) and the timed run starts from that packing, so its
/// coordination is near the target too: the side-by-side script relies on this to compare
/// rockdem and LIGGGHTS at the same contacts.
#[test]
fn unbonded_bench_times_the_packing_at_the_target_coordination() {
    let (_dir, file, _) = block_specimen();
    for target in [3.0, 3.5] {
        let t = format!("{target}");
        let v = unbonded_json(&file, "100", &["--target-coordination", &t]);
        let pre = &v["precompression"];
        assert_eq!(pre["reached_target"], true, "{pre}");
        let z_pre = pre["coordination"].as_f64().unwrap();
        let z_timed = v["coordination"].as_f64().unwrap();
        assert!(
            (target..target + 0.15).contains(&z_pre),
            "target {target}: pre-compression stopped at {z_pre}"
        );
        assert!(
            (z_timed - target).abs() < 0.3,
            "target {target}: timed at coordination {z_timed}"
        );
    }
}

/// `ROCKDEM_SIMD` fixes the path that `auto` runs (the report names it and the state hash is the
/// same); an unknown name is refused with the valid ones.
#[test]
fn rockdem_simd_fixes_the_auto_path_and_a_wrong_name_is_refused() {
    let (_dir, file, _) = block_specimen();
    let run = |simd: &str| {
        Command::new(env!("CARGO_BIN_EXE_rockdem"))
            .env("ROCKDEM_SIMD", simd)
            .args(["bench", "--json", "--specimen", &file, "--steps", "50"])
            .args(["--warmup", "10", "--repeats", "1", "--threads", "1"])
            .output()
            .expect("run rockdem bench")
    };
    let mut hashes = Vec::new();
    for path in ["portable", "avx2", "avx512"] {
        let out = run(path);
        let supported = rockdem::engine::contact_batch::BatchLanes::ALL
            .into_iter()
            .any(|l| l.name() == path && l.runs_here());
        if !supported {
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success() && err.contains(path), "{err}");
            eprintln!("not tested on this CPU: {path}");
            continue;
        }
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["contact_kernel"], path);
        hashes.push(v["runs"][0]["state_hash"].clone());
    }
    assert!(hashes.windows(2).all(|w| w[0] == w[1]), "{hashes:?}");
    let out = run("sse");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("ROCKDEM_SIMD") && err.contains("avx2"),
        "{err}"
    );
}

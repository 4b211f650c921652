//! Unit tests of the plausibility checks: synthetic lattices with one defect each, the cell
//! search against brute force, and the bench packing.

use super::pairs::for_each_close_pair;
use super::*;
use crate::engine::V3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Radius of the synthetic spheres and the default genesis bond gap, in metres.
const R: f64 = 0.5e-3;
const GAP: f64 = 3.75e-5;

/// nx·ny·nz spheres of radius `r` on a cubic lattice of spacing `a`, x fastest.
fn lattice(nx: usize, ny: usize, nz: usize, a: f64, r: f64) -> Spheres {
    let mut s = Spheres::default();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                s.positions.push(V3::new(i as f64, j as f64, k as f64) * a);
                s.radii.push(r);
            }
        }
    }
    s
}

/// 125 touching spheres of radius 0.5 mm.
fn cube() -> Spheres {
    lattice(5, 5, 5, 2.0 * R, R)
}

/// File lines of a CSV with a header and no comments: sphere k on line k + 2.
fn lines(s: &Spheres) -> Vec<u64> {
    (0..s.len() as u64).map(|k| k + 2).collect()
}

fn add(s: &mut Spheres, p: V3, r: f64) {
    s.positions.push(p);
    s.radii.push(r);
}

fn errors(f: &[SpecimenFinding]) -> Vec<&str> {
    f.iter()
        .filter(|f| f.is_error())
        .map(|f| f.message.as_str())
        .collect()
}

fn warnings(f: &[SpecimenFinding]) -> Vec<&str> {
    f.iter()
        .filter(|f| !f.is_error())
        .map(|f| f.message.as_str())
        .collect()
}

#[test]
fn touching_cubic_lattice_has_no_findings() {
    let s = cube();
    let l = lines(&s);
    assert_eq!(check_spheres(&s, Some(&l), GAP), vec![]);
    assert_eq!(check_spheres(&s, None, 0.0), vec![]);
    assert_eq!(
        validate_spheres(&s, Some(&l), GAP, "c.csv").unwrap(),
        Vec::<String>::new()
    );
}

#[test]
fn forty_nine_spheres_are_too_few_and_fifty_are_enough() {
    let s = lattice(7, 7, 1, 2.0 * R, R);
    let f = check_spheres(&s, Some(&lines(&s)), GAP);
    assert_eq!(f.len(), 1, "{f:?}");
    assert!(f[0].is_error());
    assert!(
        f[0].message.contains("only 49 sphere(s)") && f[0].message.contains("at least 50"),
        "{}",
        f[0].message
    );
    let s = lattice(5, 5, 2, 2.0 * R, R);
    assert_eq!(check_spheres(&s, Some(&lines(&s)), GAP), vec![]);
}

#[test]
fn two_spheres_1_nm_apart_are_a_duplicate_naming_both_lines() {
    let mut s = cube();
    let p = s.positions[6] + V3::new(1e-9, 0.0, 0.0);
    add(&mut s, p, R);
    // A comment line after the 60th sphere shifts the later ones by one line.
    let l: Vec<u64> = (0..s.len() as u64)
        .map(|k| if k < 60 { k + 2 } else { k + 3 })
        .collect();
    let f = check_spheres(&s, Some(&l), GAP);
    let e = errors(&f);
    assert_eq!(e.len(), 1, "only the duplicate, not also an overlap: {f:?}");
    assert!(
        e[0].starts_with("lines 8 and 128: centres 1.000e-9 m apart"),
        "{}",
        e[0]
    );
    assert!(e[0].contains("delete one of the two lines"), "{}", e[0]);
    assert!(warnings(&f).is_empty(), "{f:?}");
    // Without lines: positions in the set.
    let f = check_spheres(&s, None, GAP);
    assert!(errors(&f)[0].starts_with("spheres 7 and 126:"), "{f:?}");
}

#[test]
fn overlap_of_30_percent_is_an_error_naming_both_lines() {
    let mut s = cube();
    s.positions[1][0] = 2.0 * R - 0.3 * R;
    let f = check_spheres(&s, Some(&lines(&s)), GAP);
    let e = errors(&f);
    assert_eq!(e.len(), 1, "{f:?}");
    assert!(
        e[0].starts_with("lines 2 and 3: overlap 1.500e-4 m = 30.0 %"),
        "{}",
        e[0]
    );
    assert!(e[0].contains("relax the packing"), "{}", e[0]);
}

#[test]
fn overlaps_below_the_limit_pass_and_above_it_fail() {
    for (frac, flagged) in [(0.003, false), (0.153, false), (0.24, false), (0.26, true)] {
        let mut s = cube();
        // Sphere 7 (line 9) shrinks its distance to sphere 12 (line 14), its +y neighbour.
        s.positions[7][1] += frac * R;
        let f = check_spheres(&s, Some(&lines(&s)), GAP);
        assert_eq!(!f.is_empty(), flagged, "overlap {frac}: {f:?}");
        if flagged {
            assert!(f[0].message.starts_with("lines 9 and 14: overlap"), "{f:?}");
        }
    }
}

#[test]
fn a_few_isolated_spheres_are_a_warning_listing_their_lines() {
    let mut s = cube();
    add(&mut s, V3::new(30.0 * R, 0.0, 0.0), R);
    add(&mut s, V3::new(0.0, 30.0 * R, 0.0), R);
    let l = lines(&s);
    let f = check_spheres(&s, Some(&l), GAP);
    assert!(errors(&f).is_empty(), "{f:?}");
    let w = warnings(&f);
    assert_eq!(w.len(), 1, "{f:?}");
    assert!(
        w[0].starts_with("2 of 127 spheres (1.6 %) have no other sphere within the bond gap 3.750e-5 m (lines 127 and 128)"),
        "{}",
        w[0]
    );
    assert!(
        w[0].contains("delete them or raise bond_gap_mm"),
        "{}",
        w[0]
    );
    let ok = validate_spheres(&s, Some(&l), GAP, "p.csv").unwrap();
    assert_eq!(ok, vec![w[0].to_string()]);
    // A sphere within the gap of its neighbour is not isolated.
    let mut s = cube();
    add(&mut s, V3::new(10.0 * R + 0.9 * GAP, 0.0, 0.0), R);
    assert_eq!(check_spheres(&s, None, GAP), vec![]);
}

#[test]
fn mostly_isolated_spheres_are_an_error() {
    let s = lattice(5, 5, 5, 2.0 * R + 2.0 * GAP, R);
    let f = check_spheres(&s, Some(&lines(&s)), GAP);
    let e = errors(&f);
    assert_eq!(e.len(), 1, "{f:?}");
    assert!(
        e[0].starts_with(
            "125 of 125 spheres (100.0 %) have no other sphere within the bond gap 3.750e-5 m \
             (lines 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 and 115 more), more than 10 %"
        ),
        "{}",
        e[0]
    );
    // The same lattice is a packing for a larger gap.
    assert_eq!(check_spheres(&s, None, 3.0 * GAP), vec![]);
}

#[test]
fn positions_in_millimetres_with_radii_in_metres_are_an_error() {
    let mut s = cube();
    for p in &mut s.positions {
        *p *= 1000.0;
    }
    let f = check_spheres(&s, Some(&lines(&s)), GAP);
    let e = errors(&f);
    assert!(
        e[0].contains("8002 mean radii") && e[0].contains("look like mm while the radii are in m"),
        "{f:?}"
    );
    assert!(e.iter().any(|m| m.contains("125 of 125 spheres")), "{f:?}");
    // A long but real packing stays below the limit: 1000 spheres in a row, 2000 radii.
    let s = lattice(999, 1, 1, 2.0 * R, R);
    assert_eq!(check_spheres(&s, None, GAP), vec![]);
}

#[test]
fn micrometre_radii_are_an_error_naming_the_lines() {
    let mut s = cube();
    for p in &mut s.positions {
        *p *= 1e-3;
    }
    for r in &mut s.radii {
        *r *= 1e-3;
    }
    let f = check_spheres(&s, Some(&lines(&s)), GAP * 1e-3);
    assert_eq!(f.len(), 1, "{f:?}");
    assert!(
        f[0].message.starts_with(
            "125 of 125 radii are below 1.000e-6 m (lines 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 and 115 \
             more; line 2 has 5.000e-7 m)"
        ),
        "{}",
        f[0].message
    );
    assert!(
        f[0].message.contains("must be in metres"),
        "{}",
        f[0].message
    );
}

#[test]
fn radius_ratio_above_50_is_a_warning() {
    let mut s = cube();
    let rs = R / 60.0;
    // Touching sphere 0 from outside the lattice.
    add(&mut s, V3::new(-(R + rs), 0.0, 0.0), rs);
    let f = check_spheres(&s, Some(&lines(&s)), GAP);
    assert!(errors(&f).is_empty(), "{f:?}");
    let w = warnings(&f);
    assert_eq!(w.len(), 1, "{f:?}");
    assert!(
        w[0].starts_with(
            "radius ratio 60 (smallest 8.333e-6 m at line 127, largest 5.000e-4 m at line 2)"
        ),
        "{}",
        w[0]
    );
    // Ratio 40: no warning.
    let mut s = cube();
    add(&mut s, V3::new(-(R + R / 40.0), 0.0, 0.0), R / 40.0);
    assert_eq!(check_spheres(&s, None, GAP), vec![]);
}

#[test]
fn non_finite_values_are_errors_and_the_rest_is_still_checked() {
    let mut s = cube();
    s.radii[3] = f64::NAN;
    s.positions[4][2] = f64::INFINITY;
    {
        let p = s.positions[0];
        add(&mut s, p, R);
    }
    let f = check_spheres(&s, Some(&lines(&s)), GAP);
    let e = errors(&f);
    assert_eq!(e.len(), 3, "{f:?}");
    assert!(
        e[0].starts_with("lines 2 and 127: centres 0.000e0 m apart"),
        "{}",
        e[0]
    );
    assert!(
        e[1].starts_with("line 5: centre") && e[1].contains("NaN"),
        "{}",
        e[1]
    );
    assert!(
        e[2].starts_with("line 6: centre") && e[2].contains("inf"),
        "{}",
        e[2]
    );
}

#[test]
fn validate_quotes_ten_errors_then_counts_the_rest() {
    let mut s = cube();
    for k in 0..15 {
        let p = s.positions[k] + V3::new(0.0, 0.0, 1e-9);
        add(&mut s, p, R);
    }
    let err = validate_spheres(&s, Some(&lines(&s)), GAP, "dir/spheres.csv").unwrap_err();
    let Error::Specimen { path, message } = &err else {
        panic!("{err:?}")
    };
    assert_eq!(path, "dir/spheres.csv");
    assert!(message.starts_with("15 problem(s)"), "{message}");
    assert_eq!(message.matches("\n  - ").count(), 10, "{message}");
    assert!(message.contains("\n  - lines 2 and 127:"), "{message}");
    assert!(message.contains("\n  - lines 11 and 136:"), "{message}");
    assert!(!message.contains("lines 12 and 137"), "{message}");
    assert!(message.ends_with("\n  and 5 more"), "{message}");
    assert!(
        err.to_string()
            .starts_with("specimen file dir/spheres.csv: 15 problem(s)")
    );
}

#[test]
fn many_duplicates_are_listed_up_to_the_cap_then_counted() {
    let mut s = lattice(10, 10, 5, 2.0 * R, R);
    let n = s.len();
    for k in 0..n {
        {
            let p = s.positions[k];
            add(&mut s, p, R);
        }
    }
    let f = check_spheres(&s, None, GAP);
    assert_eq!(f.len(), MAX_LISTED_PAIRS + 1, "{}", f.len());
    assert!(
        f[0].message.starts_with("spheres 1 and 501:"),
        "{}",
        f[0].message
    );
    assert!(
        f[MAX_LISTED_PAIRS]
            .message
            .starts_with("and 400 more near-duplicate pairs"),
        "{}",
        f[MAX_LISTED_PAIRS].message
    );
}

/// Every pair within the gap, by brute force.
fn brute_pairs(s: &Spheres, gap: f64) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..s.len() {
        for j in i + 1..s.len() {
            if (s.positions[j] - s.positions[i]).norm() <= s.radii[i] + s.radii[j] + gap {
                out.push((i, j));
            }
        }
    }
    out
}

fn cell_pairs(s: &Spheres, gap: f64) -> Vec<(usize, usize)> {
    let idx: Vec<usize> = (0..s.len()).collect();
    let mut out = Vec::new();
    for_each_close_pair(&s.positions, &s.radii, &idx, gap, |i, j, _| {
        out.push((i.min(j), i.max(j)))
    });
    let visits = out.len();
    out.sort_unstable();
    out.dedup();
    assert_eq!(out.len(), visits, "every pair is visited once");
    out
}

#[test]
fn cell_search_finds_the_brute_force_pairs_also_for_wide_radius_ratios() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // (spheres, large spheres, their radius / R, box side [m]): the large spheres of the last case
    // scan the cells of their box, those of the two before scan the occupied cells.
    for (n, big, ratio, side) in [
        (600, 0, 2.0, 0.012),
        (600, 5, 20.0, 0.012),
        (400, 40, 8.0, 0.012),
        (3000, 30, 8.0, 0.03),
    ] {
        let mut s = Spheres::default();
        for k in 0..n {
            let r = if k < big {
                R * ratio
            } else {
                R * rng.random_range(0.5..1.0)
            };
            let p = V3::new(
                rng.random_range(0.0..side),
                rng.random_range(0.0..side),
                rng.random_range(0.0..side),
            );
            add(&mut s, p, r);
        }
        let want = brute_pairs(&s, GAP);
        assert!(want.len() > 100, "{}", want.len());
        assert_eq!(
            cell_pairs(&s, GAP),
            want,
            "n {n}, big {big}, ratio {ratio}, side {side}"
        );
    }
}

#[test]
fn hundred_thousand_spheres_are_checked_quickly() {
    let s = lattice(47, 47, 47, 2.0 * R, R);
    assert!(s.len() > 100_000);
    let l = lines(&s);
    let t = std::time::Instant::now();
    let f = check_spheres(&s, Some(&l), GAP);
    let dt = t.elapsed().as_secs_f64();
    assert_eq!(f, vec![]);
    eprintln!("{} spheres checked in {dt:.3} s", s.len());
    assert!(dt < 5.0, "{dt} s for {} spheres", s.len());
}

#[test]
fn the_bench_packing_of_rockdem_passes() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/data/gpm-9551.csv");
    let (s, l) = crate::lab::specimen::read_csv_with_lines(&path).unwrap();
    assert_eq!(s.len(), 9551);
    assert_eq!((l[0], l[9550]), (2, 9552));
    let w = validate_spheres(&s, Some(&l), GAP, &path.display().to_string()).unwrap();
    // Its only finding: 21 spheres without a neighbour within the default genesis gap.
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].starts_with("21 of 9551 spheres (0.2 %)"), "{}", w[0]);
}

#[test]
fn read_csv_with_lines_counts_comment_and_blank_lines() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.csv");
    let text = "# packing\nx,y,z,radius\n0,0,0,1e-3\n# moved\n\n2e-3,0,0,1e-3\r\n\r\n4e-3, 0, 0, \
                1e-3\n#a\n#b\n6e-3,0,0,1e-3\n";
    std::fs::write(&path, text).unwrap();
    let (s, l) = crate::lab::specimen::read_csv_with_lines(&path).unwrap();
    assert_eq!(l, vec![3, 6, 8, 11]);
    assert_eq!(s, Spheres::read_csv(&path).unwrap());
    assert_eq!(s.radii, vec![1e-3; 4]);
    // Reader errors name the same physical lines.
    std::fs::write(&path, text.replace("6e-3,0,0,1e-3", "6e-3,0,0,-1")).unwrap();
    let e = Spheres::read_csv(&path).unwrap_err().to_string();
    assert!(e.contains("line 11, column `radius`"), "{e}");
    std::fs::write(&path, text.replace("4e-3, 0, 0,", "4e-3, 0,")).unwrap();
    let e = Spheres::read_csv(&path).unwrap_err().to_string();
    assert!(e.contains("line 8:"), "{e}");
}

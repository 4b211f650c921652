//! Specimen genesis (`rockdem::lab::genesis`) on reduced specimens (scale 0.4: 10 mm × 20 mm, ~450 GPM
//! or ~530 HPM particles), each generated once per test binary.
//!
//! Stated tolerances:
//! - drawn GPM radii: sample mean within (r_max − r_min)/N of the PSD's number-mean (stratified
//!   sampling bound), and the PSD's number-mean within 10⁻⁴ mm of 0.75 mm;
//! - final GPM mean radius within 2 % of 0.75 mm (floater removal takes out small rattlers);
//! - porosity within 0.05 of the target: the porosity reached is the jamming porosity of
//!   frictionless spheres in the vessel, not the target (which sets the particle count); at scale 0.4
//!   the wall layers make it ~0.02–0.04 higher than the 0.40 target (see the module docs);
//! - particles inside the vessel and pair overlaps below 0.5 % of the smaller radius (at 0.1 MPa
//!   overlaps are ~10⁻⁴ R).

use rockdem::engine::SimulationBuilder;
use rockdem::engine::step::BondRule;
use rockdem::error::Error;
use rockdem::lab::config::{EngineConfig, EngineParams, Material, MaterialConfig};
use rockdem::lab::genesis::*;
use std::sync::OnceLock;

const SCALE: f64 = 0.4;

fn material() -> Material {
    MaterialConfig::default().validate().unwrap()
}

fn engine(threads: usize) -> EngineParams {
    EngineConfig {
        threads,
        ..Default::default()
    }
    .validate()
    .unwrap()
}

fn config(kind: SpecimenKind, seed: u64) -> SpecimenConfig {
    SpecimenConfig {
        kind,
        scale: SCALE,
        seed,
        ..Default::default()
    }
}

fn gpm() -> &'static Specimen {
    static S: OnceLock<Specimen> = OnceLock::new();
    S.get_or_init(|| generate(&config(SpecimenKind::Gpm, 11), &material(), &engine(2)).unwrap())
}

fn hpm() -> &'static Specimen {
    static S: OnceLock<Specimen> = OnceLock::new();
    S.get_or_init(|| generate(&config(SpecimenKind::Hpm, 12), &material(), &engine(2)).unwrap())
}

fn field_of(e: &Error) -> &str {
    match e {
        Error::InvalidParameter { field, .. } => field,
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

/// All pairs (i < j) with surface gap ≤ g, by brute force.
fn brute_pairs(s: &Specimen, g: f64) -> Vec<(u32, u32)> {
    let (x, r) = (&s.spheres.positions, &s.spheres.radii);
    let mut out = Vec::new();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            if (x[j] - x[i]).norm() - r[i] - r[j] <= g {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

#[test]
fn hpm_has_exactly_one_radius() {
    let s = hpm();
    assert!(s.len() > 400, "{} particles", s.len());
    assert!(s.spheres.radii.iter().all(|&r| r == 0.75e-3));
    assert_eq!(s.kind, SpecimenKind::Hpm);
}

#[test]
fn default_psd_has_the_paper_mean_radius() {
    let psd = Psd::default();
    let mean = psd.number_mean_radius_mm();
    assert!((mean - 0.75).abs() < 1e-4, "number-mean {mean} mm");
    let (lo, hi) = (psd.min_radius_mm(), psd.max_radius_mm());
    assert_eq!((lo, hi), (0.50, 1.18));
    let sd = psd.number_std_radius_mm();
    assert!((0.14..0.16).contains(&sd), "std {sd} mm");
    // Stratified sampling: |sample mean − mean| < (r_max − r_min)/N, for any seed.
    for n in [50usize, 250, 500, 7442] {
        for seed in 0..5 {
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
            let r = psd.sample_radii_mm(n, &mut rng);
            assert!(r.iter().all(|&x| (lo..=hi).contains(&x)));
            let m = r.iter().sum::<f64>() / n as f64;
            assert!(
                (m - mean).abs() < (hi - lo) / n as f64,
                "n {n} seed {seed}: sample mean {m} mm"
            );
        }
    }
}

#[test]
fn gpm_mean_radius_is_close_to_0_75_mm() {
    let s = gpm();
    let drawn = s.report.drawn_mean_radius_m;
    let n = s.report.particles_generated as f64;
    assert!(
        (drawn - 0.75e-3).abs() < 0.68e-3 / n + 1e-7,
        "drawn {drawn}"
    );
    let m = s.spheres.radii.iter().sum::<f64>() / s.len() as f64;
    assert!((m / 0.75e-3 - 1.0).abs() < 0.02, "final mean radius {m}");
    assert_eq!(m, s.report.mean_radius_m);
    let distinct = {
        let mut r = s.spheres.radii.clone();
        r.sort_by(f64::total_cmp);
        r.dedup();
        r.len()
    };
    assert!(distinct > s.len() / 2, "graded: {distinct} distinct radii");
}

#[test]
fn porosity_is_reported_and_near_the_target() {
    for s in [gpm(), hpm()] {
        let solid: f64 = s
            .spheres
            .radii
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum();
        let n = 1.0 - solid / s.volume_m3();
        assert!((n - s.porosity).abs() < 1e-12);
        assert_eq!(s.target_porosity, 0.40);
        assert!(
            (s.porosity - s.target_porosity).abs() < 0.05,
            "porosity {} vs target {}",
            s.porosity,
            s.target_porosity
        );
    }
}

#[test]
fn floater_removal_is_reported_when_it_unloads_a_wall() {
    // Regression (found when an engine change reshuffled a packing): removing floaters after the
    // lock-in unloaded the bottom platen to 0.84·σ0. The final wall stresses are measured and
    // reported; they are positive and at most the servo's.
    for s in [gpm(), hpm()] {
        let r = &s.report;
        for k in 0..3 {
            assert!(r.final_wall_stress_pa[k] > 0.0);
            assert!(r.final_wall_stress_pa[k] <= r.wall_stress_pa[k] * (1.0 + STRESS_TOLERANCE));
        }
    }
}

#[test]
fn genesis_converges_to_the_locked_in_stress() {
    for s in [gpm(), hpm()] {
        let r = &s.report;
        assert!(r.converged && r.compaction_converged, "{r:#?}");
        assert!(r.unbalanced_force_ratio <= EQUILIBRIUM_RATIO);
        for w in r.wall_stress_pa {
            assert!(
                (w / s.locked_in_stress_pa - 1.0).abs() <= STRESS_TOLERANCE,
                "{r:#?}"
            );
        }
        assert_eq!(s.locked_in_stress_pa, 0.1e6);
        assert!(r.density_scaling && r.max_mass_scale >= 1.0);
    }
}

#[test]
fn particles_are_inside_the_vessel() {
    for s in [gpm(), hpm()] {
        let (rc, h) = (0.5 * s.diameter_m, s.height_m);
        // Recorded geometry = final wall positions, close to the scaled vessel.
        assert!((s.diameter_m / (25e-3 * SCALE) - 1.0).abs() < 0.05);
        assert!((s.height_m / (50e-3 * SCALE) - 1.0).abs() < 0.05);
        for (x, &r) in s.spheres.positions.iter().zip(&s.spheres.radii) {
            let tol = 0.005 * r;
            assert!(x[2] - r >= -tol && x[2] + r <= h + tol, "z {} r {r}", x[2]);
            assert!(x[0].hypot(x[1]) + r <= rc + tol, "rho {}", x[0].hypot(x[1]));
        }
        // Axis at x = y = 0, bottom at z = 0: the particle cloud touches all walls.
        let zmin = s
            .spheres
            .positions
            .iter()
            .zip(&s.spheres.radii)
            .map(|(x, r)| x[2] - r)
            .fold(f64::INFINITY, f64::min);
        assert!(zmin.abs() < 0.01e-3, "lowest particle bottom {zmin}");
    }
}

#[test]
fn no_large_overlaps() {
    for s in [gpm(), hpm()] {
        let (x, r) = (&s.spheres.positions, &s.spheres.radii);
        let mut worst: f64 = 0.0;
        for (i, j) in brute_pairs(s, 0.0) {
            let (i, j) = (i as usize, j as usize);
            let overlap = r[i] + r[j] - (x[j] - x[i]).norm();
            worst = worst.max(overlap / r[i].min(r[j]));
        }
        assert!(
            worst < 0.005,
            "largest overlap {worst} of the smaller radius"
        );
    }
}

#[test]
fn bonds_are_exactly_the_pairs_within_the_gap() {
    for s in [gpm(), hpm()] {
        let g = s.bond_gap_m;
        assert_eq!(g, 0.0375e-3);
        assert!(s.bonds.windows(2).all(|p| p[0] < p[1]), "sorted, unique");
        assert!(s.bonds.iter().all(|&(i, j)| i < j));
        assert_eq!(s.bonds, brute_pairs(s, g));
        // The engine's own gap rule on the same coordinates gives the same set.
        let sim = SimulationBuilder::new(
            material(),
            engine(1),
            s.spheres.positions.clone(),
            s.spheres.radii.clone(),
        )
        .bonds(BondRule::GapTolerance(g))
        .build()
        .unwrap();
        let engine_pairs: Vec<(u32, u32)> = sim.bonds.bonds().iter().map(|b| (b.i, b.j)).collect();
        assert_eq!(engine_pairs, s.bonds);
        let bpp = 2.0 * s.bonds.len() as f64 / s.len() as f64;
        assert!((bpp - s.report.bonds_per_particle).abs() < 1e-12);
        assert!((4.5..8.0).contains(&bpp), "bonds per particle {bpp}");
    }
}

#[test]
fn every_particle_has_at_least_min_contacts_bonds() {
    for s in [gpm(), hpm()] {
        let mut count = vec![0usize; s.len()];
        for &(i, j) in &s.bonds {
            count[i as usize] += 1;
            count[j as usize] += 1;
        }
        let min = *count.iter().min().unwrap();
        assert!(min >= s.config.min_contacts_floater, "min bonds {min}");
        assert_eq!(
            s.len() + s.report.floaters_removed,
            s.report.particles_generated
        );
    }
}

#[test]
fn floaters_are_kept_when_asked() {
    let cfg = SpecimenConfig {
        remove_floaters: false,
        ..config(SpecimenKind::Gpm, 11)
    };
    let s = generate(&cfg, &material(), &engine(2)).unwrap();
    assert_eq!(s.report.floaters_removed, 0);
    assert_eq!(s.len(), s.report.particles_generated);
    // Same genesis as the default specimen up to the floater step.
    assert_eq!(
        s.report.particles_generated,
        gpm().report.particles_generated
    );
    assert_eq!(s.len(), gpm().len() + gpm().report.floaters_removed);
}

#[test]
fn same_seed_is_bit_identical_for_any_thread_count_and_other_seeds_differ() {
    let a = gpm();
    let b = generate(&config(SpecimenKind::Gpm, 11), &material(), &engine(1)).unwrap();
    assert_eq!(*a, b, "same seed, 1 vs 2 threads");
    let c = generate(&config(SpecimenKind::Gpm, 12), &material(), &engine(2)).unwrap();
    assert_ne!(a.spheres.positions, c.spheres.positions);
    assert_ne!(a.spheres.radii, c.spheres.radii);
}

/// A named genesis modulus fixes the packing whatever the material: a material twice as stiff
/// with `genesis_modulus_gpa` at the default material's modulus gives the default's specimen bit
/// for bit; without it genesis runs at the stiffer modulus and gives another packing.
#[test]
fn a_named_genesis_modulus_fixes_the_packing_whatever_the_material() {
    let a = gpm();
    let stiff = Material {
        contact_modulus: 2.0 * material().contact_modulus,
        ..material()
    };
    let pinned = SpecimenConfig {
        genesis_modulus_gpa: Some(MaterialConfig::default().contact_modulus_gpa),
        ..config(SpecimenKind::Gpm, 11)
    };
    let b = generate(&pinned, &stiff, &engine(2)).unwrap();
    assert_eq!(b.spheres, a.spheres);
    assert_eq!(b.bonds, a.bonds);
    assert_eq!(b.config, pinned, "the specimen records its genesis modulus");
    let c = generate(&config(SpecimenKind::Gpm, 11), &stiff, &engine(2)).unwrap();
    assert_ne!(c.spheres.positions, a.spheres.positions);
    for bad in [0.0, -1.0, f64::NAN, 2000.0] {
        let cfg = SpecimenConfig {
            genesis_modulus_gpa: Some(bad),
            ..config(SpecimenKind::Gpm, 11)
        };
        let e = generate(&cfg, &material(), &engine(1)).unwrap_err();
        assert_eq!(field_of(&e), "specimen.genesis_modulus_gpa", "{bad}");
    }
}

#[test]
fn bad_input_names_the_field() {
    // Unknown key, at the top level and in the [psd] table.
    let e = SpecimenConfig::from_toml_str("diameter_mm = 25\nporosty = 0.4\n").unwrap_err();
    assert!(
        matches!(&e, Error::Config { message, .. } if message.contains("porosty")),
        "{e}"
    );
    let e = SpecimenConfig::from_toml_str(
        "[psd]\nkind = \"uniform\"\nmin_radius_mm = 0.5\nmax_radius_m = 1.0\n",
    )
    .unwrap_err();
    assert!(e.to_string().contains("max_radius_m"), "{e}");
    // Negative and unreachable porosity.
    for n in [-0.1, 0.2, 0.8, f64::NAN] {
        let cfg = SpecimenConfig {
            target_porosity: n,
            ..Default::default()
        };
        let e = cfg.validate().unwrap_err();
        assert_eq!(field_of(&e), "target_porosity");
        assert!(e.to_string().contains("0.26, 0.70"), "{e}");
    }
    // Particles larger than the specimen.
    let cfg = SpecimenConfig {
        kind: SpecimenKind::Hpm,
        hpm_radius_mm: 5.0,
        bond_gap_mm: 0.1,
        ..Default::default()
    };
    let e = cfg.validate().unwrap_err();
    assert_eq!(field_of(&e), "diameter_mm");
    assert!(e.to_string().contains("raise diameter_mm or scale"), "{e}");
    let cfg = SpecimenConfig {
        scale: 0.05,
        ..Default::default()
    };
    assert_eq!(field_of(&cfg.validate().unwrap_err()), "diameter_mm");
    // PSD errors.
    let cfg = SpecimenConfig {
        psd: Psd::Bins {
            radius_edges_mm: vec![0.5, 0.7, 1.0],
            volume_fractions: vec![0.5, 0.4],
        },
        ..Default::default()
    };
    assert_eq!(
        field_of(&cfg.validate().unwrap_err()),
        "psd.volume_fractions"
    );
    let cfg = SpecimenConfig {
        psd: Psd::Bins {
            radius_edges_mm: vec![0.5, 1.0, 0.7],
            volume_fractions: vec![0.5, 0.5],
        },
        ..Default::default()
    };
    assert_eq!(
        field_of(&cfg.validate().unwrap_err()),
        "psd.radius_edges_mm"
    );
    let cfg = SpecimenConfig {
        psd: Psd::Uniform {
            min_radius_mm: 1.0,
            max_radius_mm: 0.5,
        },
        ..Default::default()
    };
    assert_eq!(field_of(&cfg.validate().unwrap_err()), "psd.max_radius_mm");
    // Other fields.
    for (cfg, field) in [
        (
            SpecimenConfig {
                bond_gap_mm: -0.01,
                ..Default::default()
            },
            "bond_gap_mm",
        ),
        (
            SpecimenConfig {
                locked_in_stress_mpa: 0.0,
                ..Default::default()
            },
            "specimen.locked_in_stress_mpa",
        ),
        (
            SpecimenConfig {
                height_mm: -50.0,
                ..Default::default()
            },
            "specimen.height_mm",
        ),
        (
            SpecimenConfig {
                min_contacts_floater: 13,
                ..Default::default()
            },
            "min_contacts_floater",
        ),
    ] {
        assert_eq!(field_of(&cfg.validate().unwrap_err()), field);
    }
    // Material-dependent check in generate: σ0 above 0.2 % of E*.
    let cfg = SpecimenConfig {
        locked_in_stress_mpa: 50.0,
        ..config(SpecimenKind::Gpm, 1)
    };
    let e = generate(&cfg, &material(), &engine(1)).unwrap_err();
    assert_eq!(field_of(&e), "specimen.locked_in_stress_mpa");
}

#[test]
fn toml_round_trip_and_documented_form() {
    let cfg = SpecimenConfig::default();
    let text = toml::to_string(&cfg).unwrap();
    assert_eq!(SpecimenConfig::from_toml_str(&text).unwrap(), cfg);
    let cfg = SpecimenConfig::from_toml_str(
        r#"
kind = "hpm"
scale = 0.5
target_porosity = 0.38
seed = 9
[psd]
kind = "bins"
radius_edges_mm = [0.5, 0.75, 1.0]
volume_fractions = [0.4, 0.6]
"#,
    )
    .unwrap();
    assert_eq!(cfg.kind, SpecimenKind::Hpm);
    assert_eq!(cfg.scale, 0.5);
    assert_eq!(cfg.diameter_mm, 25.0);
    assert!(matches!(cfg.psd, Psd::Bins { .. }));
}

#[test]
fn write_and_read_back() {
    let s = gpm();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spec");
    s.write(&path).unwrap();
    let t = Specimen::read(&path).unwrap();
    assert_eq!(t.spheres, s.spheres, "CSV round trip is bit-exact");
    assert_eq!(t.bonds, s.bonds);
    assert_eq!(t.kind, s.kind);
    assert_eq!(t.seed, s.seed);
    assert_eq!(t.config, s.config);
    assert!((t.porosity - s.porosity).abs() < 1e-15);
    assert!((t.diameter_m - s.diameter_m).abs() < 1e-18);
    // A corrupted bond list is rejected.
    let meta = path.join(META_FILE);
    let text = std::fs::read_to_string(&meta).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["bonds"][0] = serde_json::json!([5, 5]);
    std::fs::write(&meta, json.to_string()).unwrap();
    let e = Specimen::read(&path).unwrap_err();
    assert!(e.to_string().contains("i < j"), "{e}");
}

#[test]
fn locked_in_stress_survives_the_rebuild_with_the_real_material() {
    // The test protocols rebuild from positions and radii with the full material (friction,
    // κ* = 0.2, bonds): the normal contact forces, hence the wall stresses, are the genesis ones.
    let s = gpm();
    let mut sim = SimulationBuilder::new(
        material(),
        engine(2),
        s.spheres.positions.clone(),
        s.spheres.radii.clone(),
    )
    .walls(s.walls())
    .bonds(s.bond_rule())
    .build()
    .unwrap();
    assert_eq!(sim.bonds.bonds().len(), s.bonds.len());
    sim.run(1).unwrap();
    // Against the stresses of the final packing (floater removal can unload a wall; the report
    // records both the servo's end state and this one).
    for (k, w) in sim.walls.iter().enumerate() {
        let ratio = w.stress() / s.report.final_wall_stress_pa[k];
        assert!((0.85..1.15).contains(&ratio), "{}: {ratio}", w.name);
    }
    // Bonded and at rest between the walls, the specimen stays put and keeps its locked-in state.
    sim.run(200).unwrap();
    for (k, w) in sim.walls.iter().enumerate() {
        let ratio = w.stress() / s.report.final_wall_stress_pa[k];
        assert!(
            (0.85..1.15).contains(&ratio),
            "after 200 steps, {}: {ratio}",
            w.name
        );
    }
    assert!(sim.unbalanced_force_ratio() < 0.05);
    let moved = sim
        .particles
        .position
        .iter()
        .zip(&s.spheres.positions)
        .zip(&s.spheres.radii)
        .map(|((x, x0), r)| (x - x0).norm() / r)
        .fold(0.0, f64::max);
    assert!(moved < 2e-3, "largest displacement {moved} radii");
}

/// Full-size numbers for the report: `cargo test --release --test genesis -- --ignored --nocapture`.
#[test]
#[ignore]
fn full_size_report() {
    for kind in [SpecimenKind::Gpm, SpecimenKind::Hpm] {
        let cfg = SpecimenConfig {
            kind,
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let s = generate(&cfg, &material(), &engine(2)).unwrap();
        let wall = t.elapsed().as_secs_f64();
        let r = &s.report;
        println!(
            "{kind:?}: {} particles ({} generated, {} floaters), porosity {:.4} (target {}), \
             D {:.3} mm H {:.3} mm, {} bonds = {:.2}/particle, {:.2} contacts/particle, \
             mean radius {:.4} mm, steps {} + {} + {} + {} = {}, ratio {:.4}, walls {:.0?} Pa, \
             converged {}, {:.1} s",
            s.len(),
            r.particles_generated,
            r.floaters_removed,
            s.porosity,
            s.target_porosity,
            s.diameter_m * 1e3,
            s.height_m * 1e3,
            s.bonds.len(),
            r.bonds_per_particle,
            r.contacts_per_particle,
            r.mean_radius_m * 1e3,
            r.growth_steps,
            r.relax_steps,
            r.compaction_steps,
            r.lock_in_steps,
            r.growth_steps + r.relax_steps + r.compaction_steps + r.lock_in_steps,
            r.unbalanced_force_ratio,
            r.wall_stress_pa,
            r.converged,
            wall
        );
        let gaps_mm = [0.0, 0.01, 0.02, 0.0375, 0.075, 0.15, 0.3];
        let per_particle: Vec<String> = gaps_mm
            .iter()
            .map(|g| {
                let b = brute_pairs(&s, g * 1e-3).len();
                format!("{g} mm: {:.2}", 2.0 * b as f64 / s.len() as f64)
            })
            .collect();
        println!("  bonds per particle by gap: {}", per_particle.join(", "));
    }
}

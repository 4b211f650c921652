//! The physical effects of `src/lab/effects/`, each against a closed form or an invariant:
//! Hertz–Mindlin force law and elastic rebound, the crack-closure force law, rolling-resistance stiffness and limit (and no
//! moment for equal spins), the unbonded fraction of partial bonding, the mean and spread of the
//! strength scatter, the weakened break load of a bond across a print layer, and config handling.

mod common;

use approx::assert_relative_eq;
use rockdem::engine::laws::BreakMode;
use rockdem::engine::particles::{FIX_SPIN, FIX_VELOCITY};
use rockdem::engine::step::BondRule;
use rockdem::engine::{Simulation, SimulationBuilder, V3};
use rockdem::lab::effects::Effect;
use rockdem::lab::effects::crack_closure::CrackClosure;
use rockdem::lab::effects::hertz_stiffness::HertzStiffness;
use rockdem::lab::effects::layer_anisotropy::LayerAnisotropy;
use rockdem::lab::effects::partial_bonding::PartialBonding;
use rockdem::lab::effects::rolling_resistance::RollingResistance;
use rockdem::lab::effects::strength_scatter::{StrengthDistribution, StrengthScatter, gamma};
use rockdem::lab::study::RunConfig;
use std::f64::consts::PI;

const R: f64 = 1e-3;

/// Two unbonded spheres of radius R, centres 2R − δ apart on x, both held fixed.
fn touching_pair(overlap: f64, effects: &[Effect], damping: f64) -> Simulation {
    let mat = common::material(|m| {
        m.bonded = false;
        m.friction = 0.5;
    });
    let eng = common::engine(|e| e.local_damping = damping);
    SimulationBuilder::new(
        mat,
        eng,
        vec![V3::zeros(), V3::new(2.0 * R - overlap, 0.0, 0.0)],
        vec![R, R],
    )
    .effects(effects)
    .build()
    .unwrap()
}

fn hertz() -> HertzStiffness {
    HertzStiffness {
        shear_modulus_gpa: 20.0,
        poisson_ratio: 0.2,
    }
}

fn h_n(g: f64, nu: f64, r_eff: f64) -> f64 {
    2.0 * g * (2.0 * r_eff).sqrt() / (3.0 * (1.0 - nu))
}

#[test]
fn hertz_normal_force_is_h_n_times_overlap_to_the_three_halves() {
    let h = hertz();
    let hn = h_n(20e9, 0.2, 0.5 * R);
    for overlap in [1e-6, 4e-6] {
        let mut sim = touching_pair(overlap, &[Effect::HertzStiffness(h.clone())], 0.0);
        for p in 0..2 {
            sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
        }
        sim.step().unwrap();
        // Two particles, no walls: particle 1's resultant is the pair's force on it.
        let f = sim.particles.force[1];
        assert_relative_eq!(f.x, hn * overlap.powf(1.5), max_relative = 1e-12);
        assert!(f.y.abs() < 1e-12 && f.z.abs() < 1e-12);
    }
}

#[test]
fn hertz_shear_stiffness_follows_mindlin() {
    let h = hertz();
    let (g, nu, r_eff) = (20e9, 0.2, 0.5 * R);
    let overlap = 2e-6;
    let mut sim = touching_pair(overlap, &[Effect::HertzStiffness(h)], 0.0);
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
    }
    let v = 1e-4;
    sim.particles.velocity[1] = V3::new(0.0, v, 0.0);
    sim.step().unwrap();
    let fn_ = h_n(g, nu, r_eff) * overlap.powf(1.5);
    let ks = 2.0 * (3.0 * g * g * (1.0 - nu) * r_eff).cbrt() / (2.0 - nu) * fn_.cbrt();
    let fs = sim.particles.force[1].y;
    // The particles moved by v·dt within the step; the shear force is −ks·v·dt.
    assert_relative_eq!(fs, -ks * v * sim.dt, max_relative = 1e-3);
}

/// Normal force on particle 1 of a held pair after one step, and its shear force when it moves
/// sideways at 10⁻⁴ m/s.
fn pair_forces(overlap: f64, effects: &[Effect]) -> (f64, f64, f64) {
    let mut sim = touching_pair(overlap, effects, 0.0);
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
    }
    sim.particles.velocity[1] = V3::new(0.0, 1e-4, 0.0);
    sim.step().unwrap();
    let f = sim.particles.force[1];
    (f.x, f.y, sim.dt)
}

/// Fn = α·kn·δ up to δ_c = c·R̃, then α·kn·δ_c + kn·(δ − δ_c); ks = α·ks while open. The linear
/// law on the same pair gives kn·δ and ks.
#[test]
fn crack_closure_force_is_soft_until_the_closure_overlap_then_linear() {
    let c = CrackClosure {
        closure_overlap_ratio: 0.004,
        open_stiffness_ratio: 0.25,
    };
    let dc = 0.004 * 0.5 * R;
    let effects = [Effect::CrackClosure(c)];
    for overlap in [0.3 * dc, 0.9 * dc, 1.5 * dc, 4.0 * dc] {
        let (lin, lin_shear, lin_dt) = pair_forces(overlap, &[]);
        let kn = lin / overlap;
        let (f, shear, dt) = pair_forces(overlap, &effects);
        let expected = if overlap <= dc {
            0.25 * kn * overlap
        } else {
            0.25 * kn * dc + kn * (overlap - dc)
        };
        assert_relative_eq!(f, expected, max_relative = 1e-12);
        // Shear force −ks·v·dt: α·ks while open, ks once closed (same time step: the estimate
        // uses the closed stiffness).
        assert_eq!(dt, lin_dt);
        let ratio = if overlap <= dc { 0.25 } else { 1.0 };
        assert_relative_eq!(shear, ratio * lin_shear, max_relative = 1e-9);
    }
    // α = 1 is the linear law.
    let one = [Effect::CrackClosure(CrackClosure {
        closure_overlap_ratio: 0.004,
        open_stiffness_ratio: 1.0,
    })];
    assert_relative_eq!(
        pair_forces(dc, &one).0,
        pair_forces(dc, &[]).0,
        max_relative = 1e-12
    );
}

/// Relative kinetic-energy change of a head-on Hertz collision without damping, at a time step
/// `safety` × the critical estimate.
fn collision_energy_error(safety: f64) -> f64 {
    let mat = common::material(|m| m.bonded = false);
    let eng = common::engine(|e| {
        e.local_damping = 0.0;
        e.timestep_safety = safety;
    });
    let mut sim = SimulationBuilder::new(
        mat,
        eng,
        vec![V3::zeros(), V3::new(2.0 * R + 1e-6, 0.0, 0.0)],
        vec![R, R],
    )
    .effects(&[Effect::HertzStiffness(hertz())])
    .build()
    .unwrap();
    let v = 0.05;
    sim.particles.velocity[0] = V3::new(v, 0.0, 0.0);
    sim.particles.velocity[1] = V3::new(-v, 0.0, 0.0);
    let ke0 = sim.kinetic_energy();
    let mut touched = false;
    for _ in 0..2_000_000 {
        sim.step().unwrap();
        let gap = sim.particles.position[1].x - sim.particles.position[0].x - 2.0 * R;
        touched |= gap < 0.0;
        if touched && gap > 1e-6 {
            break;
        }
    }
    assert!(touched, "the spheres never met");
    assert!(sim.particles.velocity[1].x > 0.0, "j rebounds");
    (sim.kinetic_energy() - ke0) / ke0
}

/// Head-on collision without damping: a Hertz contact is elastic, so the spheres separate with
/// the approach kinetic energy up to the integrator's error, which is second order in Δt
/// (central differences): below 0.5 % at the default step, and ≥ 8× smaller at a quarter of it.
#[test]
fn hertz_collision_without_damping_is_elastic() {
    let coarse = collision_energy_error(0.8);
    let fine = collision_energy_error(0.2);
    assert!(coarse.abs() < 5e-3, "energy error {coarse}");
    assert!(
        fine.abs() < coarse.abs() / 8.0,
        "{fine} vs {coarse}: not second order"
    );
}

#[test]
fn rolling_moment_is_kr_times_rotation_until_mu_r_r_fn() {
    let mu_r = 0.05;
    let overlap = 2e-6;
    let mut sim = touching_pair(
        overlap,
        &[Effect::RollingResistance(RollingResistance {
            coefficient: mu_r,
        })],
        0.0,
    );
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
    }
    let w = 1e-2; // rad/s about z: rolling of j on i (normal along x)
    sim.particles.angular_velocity[1] = V3::new(0.0, 0.0, w);
    let mat = sim.material;
    let kn = PI * R * R * mat.contact_modulus / (2.0 * R);
    let ks = kn / mat.contact_stiffness_ratio;
    let r_eff = 0.5 * R;
    let kr = ks * r_eff * r_eff;
    let limit = mu_r * r_eff * kn * overlap;
    let steps_to_limit = (limit / (kr * w * sim.dt)).floor() as u64;
    assert!(steps_to_limit > 10, "{steps_to_limit}");
    for k in 1..=steps_to_limit / 2 {
        sim.step().unwrap();
        if k == steps_to_limit / 2 {
            let m = sim.contacts.aux[0].rolling_moment;
            assert_relative_eq!(m.z, -kr * w * sim.dt * k as f64, max_relative = 1e-9);
        }
    }
    for _ in 0..steps_to_limit {
        sim.step().unwrap();
    }
    let m = sim.contacts.aux[0].rolling_moment;
    assert_relative_eq!(m.norm(), limit, max_relative = 1e-9);
    // Newton's third law for the moment: the torques of the pair sum to the moment of the force
    // (two particles, no walls: the resultants are the pair's force and torques).
    let p = &sim.particles;
    assert_eq!(p.force[0], -p.force[1]);
    let arm = p.position[1] - p.position[0];
    let total = p.torque[0] + p.torque[1] + arm.cross(&p.force[1]);
    assert!(total.norm() < 1e-9 * limit.max(1e-30), "{total:?}");
}

/// Regression (the rolling moment moved out of the contact's hot history into its own
/// store): when the spheres separate the moment is cleared, and a new contact of the same pair
/// starts from zero, so its first step's moment is exactly −k_r·ω·Δt again.
#[test]
fn rolling_moment_is_cleared_when_the_contact_ends_and_restarts_from_zero() {
    let overlap = 2e-6;
    let mut sim = touching_pair(
        overlap,
        &[Effect::RollingResistance(RollingResistance {
            coefficient: 1.0,
        })],
        0.0,
    );
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
    }
    let w = 1e-2;
    sim.particles.angular_velocity[1] = V3::new(0.0, 0.0, w);
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let built = sim.contacts.aux[0].rolling_moment;
    assert!(built.z < 0.0, "{built:?}");
    // Apart by a gap smaller than the Verlet skin: the pair stays a candidate, not touching.
    sim.particles.position[1].x = 2.0 * R + 1e-7;
    sim.step().unwrap();
    assert!(!sim.contacts.slots[0].state.touching);
    assert_eq!(sim.contacts.aux[0].rolling_moment, V3::zeros());
    sim.particles.position[1].x = 2.0 * R - overlap;
    sim.step().unwrap();
    assert!(sim.contacts.slots[0].state.touching);
    let mat = sim.material;
    let kn = PI * R * R * mat.contact_modulus / (2.0 * R);
    let kr = kn / mat.contact_stiffness_ratio * (0.5 * R) * (0.5 * R);
    assert_relative_eq!(
        sim.contacts.aux[0].rolling_moment.z,
        -kr * w * sim.dt,
        max_relative = 1e-9
    );
}

#[test]
fn equal_spins_create_no_rolling_moment() {
    let mut sim = touching_pair(
        2e-6,
        &[Effect::RollingResistance(RollingResistance {
            coefficient: 0.1,
        })],
        0.0,
    );
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
        sim.particles.angular_velocity[p] = V3::new(0.0, 0.3, 0.2);
    }
    for _ in 0..100 {
        sim.step().unwrap();
    }
    assert_eq!(sim.contacts.aux[0].rolling_moment, V3::zeros());
}

fn block_bonds(effects: &[Effect], threads: usize) -> Vec<(u32, u32)> {
    let (pos, rad) = common::jittered_block(12, R, 3);
    let sim = SimulationBuilder::new(
        common::material(|_| {}),
        common::engine(|e| e.threads = threads),
        pos,
        rad,
    )
    .bonds(BondRule::DistanceFactor(1.2))
    .effects(effects)
    .build()
    .unwrap();
    sim.bonds.bonds().iter().map(|b| (b.i, b.j)).collect()
}

#[test]
fn partial_bonding_leaves_the_drawn_fraction_unbonded_deterministically() {
    let f = 0.3;
    let eff = [Effect::PartialBonding(PartialBonding {
        unbonded_fraction: f,
        seed: 7,
    })];
    let all = block_bonds(&[], 1);
    let kept = block_bonds(&eff, 1);
    assert_eq!(kept, block_bonds(&eff, 2), "independent of thread count");
    assert!(kept.iter().all(|p| all.contains(p)));
    let n = all.len() as f64;
    let frac = 1.0 - kept.len() as f64 / n;
    let sd = (f * (1.0 - f) / n).sqrt();
    assert!(
        (frac - f).abs() < 4.0 * sd,
        "unbonded {frac} of {n} vs {f} (4 sd = {})",
        4.0 * sd
    );
}

fn factors(s: &StrengthScatter) -> (f64, f64) {
    let v: Vec<f64> = (0..200u32)
        .flat_map(|i| (i + 1..i + 101).map(move |j| (i, j)))
        .map(|(i, j)| s.factor(i, j))
        .collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt() / mean)
}

#[test]
fn gamma_function_matches_known_values() {
    assert_relative_eq!(gamma(5.0), 24.0, max_relative = 1e-12);
    assert_relative_eq!(gamma(0.5), PI.sqrt(), max_relative = 1e-12);
    assert_relative_eq!(gamma(1.25), 0.906_402_477_055_477, max_relative = 1e-12);
}

#[test]
fn strength_scatter_has_mean_one_and_the_stated_spread() {
    // 20,000 draws: the mean is within 4 standard errors of 1.
    let normal = StrengthScatter {
        cov: 0.2,
        ..Default::default()
    };
    let (m, cov) = factors(&normal);
    assert!((m - 1.0).abs() < 4.0 * 0.2 / 20_000f64.sqrt(), "mean {m}");
    assert_relative_eq!(cov, 0.2, max_relative = 0.03);
    let wb = StrengthScatter {
        distribution: StrengthDistribution::Weibull,
        weibull_modulus: 5.0,
        ..Default::default()
    };
    let expected_cov = (gamma(1.0 + 2.0 / 5.0) / gamma(1.0 + 1.0 / 5.0).powi(2) - 1.0).sqrt();
    let (m, cov) = factors(&wb);
    assert!(
        (m - 1.0).abs() < 4.0 * expected_cov / 20_000f64.sqrt(),
        "mean {m}"
    );
    assert_relative_eq!(cov, expected_cov, max_relative = 0.03);
    // Seeded: another seed gives other draws, the same seed the same.
    let other = StrengthScatter {
        seed: 2,
        ..normal.clone()
    };
    assert_ne!(normal.factor(3, 9), other.factor(3, 9));
    assert_eq!(normal.factor(3, 9), normal.clone().factor(3, 9));
}

/// Two bonded spheres pulled apart along `dir`, centres at `x0` and `x0 + 2R·dir`.
fn pulled_pair(x0: V3, dir: V3, effects: &[Effect]) -> (Simulation, f64) {
    let mat = common::material(|m| {
        m.bond_tensile_strength_mpa = 5.0;
        m.bond_cohesion_mpa = 1e3;
    });
    let eng = common::engine(|e| e.local_damping = 0.0);
    let mut sim = SimulationBuilder::new(mat, eng, vec![x0, x0 + dir * 2.0 * R], vec![R, R])
        .bonds(BondRule::Pairs(vec![(0, 1)]))
        .effects(effects)
        .build()
        .unwrap();
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
    }
    let v = 1e-3;
    sim.particles.velocity[1] = dir * v;
    let df = sim.bonds.bonds()[0].params.kn_area * v * sim.dt;
    (sim, df)
}

fn break_force(sim: &mut Simulation) -> f64 {
    for _ in 0..10_000_000 {
        sim.step().unwrap();
        if let Some(b) = sim.breaks.first() {
            assert_eq!(b.mode, BreakMode::Tensile);
            return b.normal_force_n;
        }
    }
    panic!("no break");
}

#[test]
fn a_bond_across_a_print_layer_breaks_at_the_weakened_strength() {
    let layers = LayerAnisotropy {
        layer_thickness_mm: 0.1,
        strength_factor: 0.6,
        ..Default::default()
    };
    let eff = [Effect::LayerAnisotropy(layers)];
    let strength = 5e6 * PI * R * R;
    // Across the planes z = k·0.1 mm.
    let (mut sim, df) = pulled_pair(V3::new(0.0, 0.0, 0.05e-3), V3::z(), &eff);
    let f = break_force(&mut sim);
    assert!(f >= 0.6 * strength * (1.0 - 1e-12) && f - 0.6 * strength <= df * 1.000001);
    // Within one layer (both centres at z = 0.05 mm): full strength.
    let (mut sim, df) = pulled_pair(V3::new(0.0, 0.0, 0.05e-3), V3::x(), &eff);
    let f = break_force(&mut sim);
    assert!(f >= strength * (1.0 - 1e-12) && f - strength <= df * 1.000001);
}

#[test]
fn effects_in_a_config_round_trip_and_bad_ones_are_named() {
    let text = r#"
[[effects]]
kind = "strength_scatter"
distribution = "weibull"
weibull_modulus = 4.0

[[effects]]
kind = "hertz_stiffness"
shear_modulus_gpa = 15.0
"#;
    let cfg = RunConfig::from_toml(text, "t.toml").unwrap();
    assert_eq!(cfg.effects.len(), 2);
    assert_eq!(cfg.effects[0].kind(), "strength_scatter");
    let back = RunConfig::from_toml(&toml::to_string(&cfg).unwrap(), "back").unwrap();
    assert_eq!(back, cfg);

    let bad_kind = "[[effects]]\nkind = \"moisture\"\n";
    let e = RunConfig::from_toml(bad_kind, "t.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("moisture"), "{e}");
    let bad_key = "[[effects]]\nkind = \"rolling_resistance\"\ncoefficent = 0.1\n";
    let e = RunConfig::from_toml(bad_key, "t.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("coefficent"), "{e}");
    let mut cfg = RunConfig {
        effects: vec![Effect::RollingResistance(RollingResistance {
            coefficient: -1.0,
        })],
        ..Default::default()
    };
    let e = cfg.validate().unwrap_err().to_string();
    assert!(
        e.contains("rolling_resistance.coefficient") && e.contains("-1"),
        "{e}"
    );
    cfg.effects = vec![
        Effect::PartialBonding(PartialBonding::default()),
        Effect::PartialBonding(PartialBonding::default()),
    ];
    let e = cfg.validate().unwrap_err().to_string();
    assert!(e.contains("partial_bonding"), "{e}");
    // Two replacements of the contact stiffness model would leave one silently unused.
    cfg.effects = vec![
        Effect::HertzStiffness(hertz()),
        Effect::CrackClosure(CrackClosure::default()),
    ];
    let e = cfg.validate().unwrap_err().to_string();
    assert!(
        e.contains("hertz_stiffness + crack_closure") && e.contains("at most one"),
        "{e}"
    );
}

#[test]
fn every_catalogued_effect_validates_describes_itself_and_has_a_fit_parameter() {
    for mut e in Effect::catalogue() {
        e.get().validate().unwrap();
        assert!(!e.get().describe().is_empty());
        let p = e.get().parameters();
        assert!(!p.is_empty(), "{}", e.kind());
        let mid = 0.5 * (p[0].lower + p[0].upper);
        e.get_mut().set_parameter(p[0].name, mid).unwrap();
        assert_eq!(e.get().parameters()[0].value, mid);
        assert!(e.get_mut().set_parameter("no_such", 1.0).is_err());
        // Every fit parameter's whole search range is valid, and a log-scale one is positive.
        for (k, fp) in p.iter().enumerate() {
            assert!(fp.lower < fp.upper, "{}.{}", e.kind(), fp.name);
            assert!(!fp.log_scale || fp.lower > 0.0, "{}.{}", e.kind(), fp.name);
            for v in [fp.lower, fp.upper] {
                let mut at = e.clone();
                at.get_mut().set_parameter(fp.name, v).unwrap();
                assert_eq!(
                    at.get().parameters()[k].value,
                    v,
                    "{}.{}",
                    e.kind(),
                    fp.name
                );
            }
        }
    }
}

#[test]
fn bond_stiffness_scatter_keeps_the_mean_and_has_the_stated_spread() {
    use rockdem::lab::effects::bond_stiffness_scatter::BondStiffnessScatter;
    let cov = 0.4;
    let plain = {
        let (pos, rad) = common::jittered_block(18, R, 5);
        SimulationBuilder::new(common::material(|_| {}), common::engine(|_| {}), pos, rad)
            .bonds(BondRule::DistanceFactor(1.2))
            .build()
            .unwrap()
    };
    let scattered = {
        let (pos, rad) = common::jittered_block(18, R, 5);
        SimulationBuilder::new(common::material(|_| {}), common::engine(|_| {}), pos, rad)
            .bonds(BondRule::DistanceFactor(1.2))
            .effects(&[Effect::BondStiffnessScatter(BondStiffnessScatter {
                cov,
                seed: 3,
            })])
            .build()
            .unwrap()
    };
    let ratios: Vec<f64> = plain
        .bonds
        .bonds()
        .iter()
        .zip(scattered.bonds.bonds())
        .map(|(a, b)| {
            assert_eq!((a.i, a.j), (b.i, b.j));
            assert_relative_eq!(
                b.params.ks_area / a.params.ks_area,
                b.params.kn_area / a.params.kn_area,
                max_relative = 1e-12
            );
            assert_eq!(a.params.tensile_strength, b.params.tensile_strength);
            b.params.kn_area / a.params.kn_area
        })
        .collect();
    let n = ratios.len() as f64;
    let mean = ratios.iter().sum::<f64>() / n;
    let sd = (ratios.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(n > 7000.0, "{n} bonds");
    assert!((mean - 1.0).abs() < 4.0 * cov / n.sqrt(), "mean {mean}");
    assert_relative_eq!(sd, cov, max_relative = 0.06);
}

/// The walkthrough in docs/engine.md cannot rot: each of its code blocks is in the shipped files.
#[test]
fn walkthrough_code_is_the_shipped_code() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/engine.md")).unwrap();
    let start = doc
        .find("## Adding a physical effect (walkthrough)")
        .expect("walkthrough section");
    let section = &doc[start..];
    let end = section[4..]
        .find("\n## ")
        .map(|k| k + 4)
        .unwrap_or(section.len());
    let section = &section[..end];
    let effect =
        std::fs::read_to_string(root.join("src/lab/effects/bond_stiffness_scatter.rs")).unwrap();
    let registry = std::fs::read_to_string(root.join("src/lab/effects/mod.rs")).unwrap();
    let mut blocks = 0;
    let mut rest = section;
    while let Some(k) = rest.find("```") {
        let after = &rest[k + 3..];
        let nl = after.find('\n').unwrap();
        let lang = &after[..nl];
        let body_end = after[nl + 1..].find("```").unwrap();
        let body = &after[nl + 1..nl + 1 + body_end];
        match lang {
            "rust" => {
                assert!(
                    effect.contains(body) || registry.contains(body),
                    "walkthrough block not in the sources:\n{body}"
                );
            }
            "toml" => {
                let cfg = RunConfig::from_toml(body, "docs/engine.md").unwrap();
                assert_eq!(cfg.effects[0].kind(), "bond_stiffness_scatter");
            }
            other => panic!("unexpected block language {other:?}"),
        }
        blocks += 1;
        rest = &after[nl + 1 + body_end + 3..];
    }
    assert_eq!(blocks, 3, "the walkthrough has three code blocks");
}

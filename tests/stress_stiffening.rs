//! The stress-stiffening effect against its closed form: the normal force of a held contact, the
//! shear stiffness factor, a compressed and a stretched bond, and the energy of a free bonded pair
//! ringing without damping (the closed-form energy and the re-estimated time step together).

mod common;

use approx::assert_relative_eq;
use rockdem::engine::particles::{FIX_SPIN, FIX_VELOCITY};
use rockdem::engine::step::BondRule;
use rockdem::engine::{Simulation, SimulationBuilder, V3};
use rockdem::lab::effects::Effect;
use rockdem::lab::effects::stress_stiffening::StressStiffening;
use std::f64::consts::PI;

const R: f64 = 1e-3;

fn law() -> StressStiffening {
    StressStiffening {
        exponent: 0.7,
        seating_stress_mpa: 0.5,
        matched_stress_mpa: 8.0,
    }
}

/// F(δ) = F_s·((1 + (1−n)·k₀δ/F_s)^{1/(1−n)} − 1), k₀ = k_b·(σ_s/(σ_s+σ_m))^n, F_s = σ_s·A,
/// written out here independently of the engine.
fn closed_form(k_b: f64, area: f64, delta: f64) -> (f64, f64) {
    let (n, s, m): (f64, f64, f64) = (0.7, 0.5e6, 8e6);
    let c0 = (s / (s + m)).powf(n);
    let f_s = s * area;
    let u = (1.0 + (1.0 - n) * c0 * k_b * delta / f_s).powf(1.0 / (1.0 - n));
    (f_s * (u - 1.0), c0 * u.powf(n))
}

/// Two spheres of radius R, centres 2R − δ apart on x, held, j moving sideways at 10⁻⁴ m/s:
/// (normal force on j, shear force on j ÷ Δt) after one step.
fn held_pair(overlap: f64, effects: &[Effect]) -> (f64, f64) {
    let mat = common::material(|m| {
        m.bonded = false;
        m.friction = 0.5;
    });
    let eng = common::engine(|e| e.local_damping = 0.0);
    let mut sim = SimulationBuilder::new(
        mat,
        eng,
        vec![V3::zeros(), V3::new(2.0 * R - overlap, 0.0, 0.0)],
        vec![R, R],
    )
    .effects(effects)
    .build()
    .unwrap();
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
    }
    sim.particles.velocity[1] = V3::new(0.0, 1e-4, 0.0);
    sim.step().unwrap();
    let f = sim.particles.force[1];
    (f.x, f.y / sim.dt)
}

/// A contact follows the closed form from below the seating stress to far above it, and its
/// shear stiffness is the linear one times the same factor.
#[test]
fn contact_force_and_shear_stiffness_follow_the_closed_form() {
    let effects = [Effect::StressStiffening(law())];
    let area = PI * R * R;
    for overlap in [1e-8, 1e-7, 1e-6, 5e-6] {
        let (lin, lin_shear) = held_pair(overlap, &[]);
        let kn = lin / overlap;
        let (f, shear) = held_pair(overlap, &effects);
        let (expected, factor) = closed_form(kn, area, overlap);
        assert_relative_eq!(f, expected, max_relative = 1e-10);
        assert_relative_eq!(shear, factor * lin_shear, max_relative = 1e-9);
    }
    // At the matched stress the contact has the base stiffness: a small step of overlap there
    // adds kn·Δδ.
    let (lin, _) = held_pair(1e-6, &[]);
    let kn = lin / 1e-6;
    let delta_m = bisect(|d| closed_form(kn, area, d).0 - 8e6 * area);
    let (f1, _) = held_pair(delta_m, &effects);
    let (f2, _) = held_pair(delta_m * 1.001, &effects);
    assert_relative_eq!((f2 - f1) / (delta_m * 0.001), kn, max_relative = 2e-3);
}

fn bisect(f: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1e-3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

/// Two free spheres bonded at contact along x, bonds too strong to break, no damping, time-step
/// safety `safety`.
fn bonded_pair(effects: &[Effect], safety: f64) -> Simulation {
    let mat = common::material(|m| {
        m.bond_tensile_strength_mpa = 1e3;
        m.bond_cohesion_mpa = 1e3;
    });
    let eng = common::engine(|e| {
        e.local_damping = 0.0;
        e.timestep_safety = safety;
    });
    SimulationBuilder::new(
        mat,
        eng,
        vec![V3::zeros(), V3::new(2.0 * R, 0.0, 0.0)],
        vec![R, R],
    )
    .bonds(BondRule::Pairs(vec![(0, 1)]))
    .effects(effects)
    .build()
    .unwrap()
}

/// A bonded pair created at contact, j driven along x at `v` [m/s], both spins held.
fn driven_bond(v: f64, effects: &[Effect]) -> Simulation {
    let mut sim = bonded_pair(effects, 0.8);
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
    }
    sim.particles.velocity[1] = V3::new(v, 0.0, 0.0);
    sim
}

/// (bond shortening d₀ − d at the start of the last step, bond normal force after it).
fn drive(sim: &mut Simulation, steps: usize) -> (f64, f64) {
    let mut shortening = 0.0;
    for _ in 0..steps {
        shortening = 2.0 * R - (sim.particles.position[1].x - sim.particles.position[0].x);
        sim.step().unwrap();
    }
    (shortening, sim.bonds.bonds()[0].state.normal_force)
}

/// A compressed bond follows the closed form with k_b = k̄nĀ and A = Ā; a stretched one is
/// linear at the zero-stress stiffness k₀.
#[test]
fn a_bond_stiffens_in_compression_and_is_linear_at_k0_in_tension() {
    let effects = [Effect::StressStiffening(law())];
    let mut sim = driven_bond(-0.1, &effects);
    let p = sim.bonds.bonds()[0].params;
    let (delta, f) = drive(&mut sim, 2000);
    assert!(delta > 1e-7, "shortening {delta}");
    let (expected, _) = closed_form(p.kn_area, p.area, delta);
    assert_relative_eq!(-f, expected, max_relative = 1e-10);
    assert!(
        expected > 3.0 * 0.5e6 * p.area,
        "well past the seating stress"
    );
    // Past twice the matched stress the time step follows the stiffer junction.
    let dt0 = sim.dt;
    let (delta, f) = drive(&mut sim, 20_000);
    assert!(-f > 4.0 * 8e6 * p.area, "{f} {delta}");
    assert_relative_eq!(
        -f,
        closed_form(p.kn_area, p.area, delta).0,
        max_relative = 1e-10
    );
    assert!(
        sim.dt < 0.8 * dt0,
        "time step re-estimated: {} vs {dt0}",
        sim.dt
    );

    let mut sim = driven_bond(0.01, &effects);
    let (delta, f) = drive(&mut sim, 200);
    let c0 = (0.5f64 / 8.5).powf(0.7);
    assert_relative_eq!(f, -c0 * p.kn_area * delta, max_relative = 1e-10);
}

/// Largest relative change of kinetic + strain energy of a free bonded pair ringing without
/// damping for `steps` steps at time-step safety `safety`, and the largest compressive bond
/// force ÷ F_s.
fn ringing(safety: f64, steps: usize) -> (f64, f64) {
    let seating = 0.02e6;
    let law = StressStiffening {
        seating_stress_mpa: seating * 1e-6,
        ..law()
    };
    let mut sim = bonded_pair(&[Effect::StressStiffening(law)], safety);
    sim.particles.velocity[0] = V3::new(1.0, 0.0, 0.0);
    sim.particles.velocity[1] = V3::new(-1.0, 0.0, 0.0);
    let e0 = sim.kinetic_energy() + sim.strain_energy();
    let (mut max_force, mut worst) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        sim.step().unwrap();
        max_force = max_force.max(-sim.bonds.bonds()[0].state.normal_force);
        let e = sim.kinetic_energy() + sim.strain_energy();
        worst = worst.max(((e - e0) / e0).abs());
    }
    let f_s = seating * sim.bonds.bonds()[0].params.area;
    (worst, max_force / f_s)
}

/// A free bonded pair ringing without damping (compressed first: through the stiffening
/// branch, the contact, and the linear tension branch) keeps its energy to the integrator's
/// error, which falls as the square of the time step.
#[test]
fn a_free_bonded_pair_ringing_without_damping_keeps_its_energy() {
    let (coarse, force) = ringing(0.4, 20_000);
    let (fine, _) = ringing(0.1, 80_000);
    assert!(force > 20.0, "stiffening branch reached: F/F_s = {force}");
    // The energy is read with the half-step velocities of central differences, so it carries an
    // error of order (ω·Δt)² even for an exact law: ~2 % at safety 0.1 here. What a wrong force
    // law or stored energy would break is the fall with the step: second order, ×16 for ×4.
    assert!(fine < 3e-2, "energy error {fine}");
    assert!(
        fine < coarse / 6.0,
        "{fine} vs {coarse}: not second order in the time step"
    );
}

/// Out-of-range parameters are named with their value and range, and the effect cannot be
/// combined with another contact-stiffness model.
#[test]
fn bad_parameters_are_named() {
    use rockdem::lab::study::RunConfig;
    for (key, value) in [
        ("exponent", "1.2"),
        ("seating_stress_mpa", "0.0"),
        ("matched_stress_mpa", "-1.0"),
    ] {
        let text = format!("[[effects]]\nkind = \"stress_stiffening\"\n{key} = {value}\n");
        let e = RunConfig::from_toml(&text, "t.toml")
            .and_then(|c| c.validate().map(|_| c))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&format!("stress_stiffening.{key}"))
                && e.contains(value.trim_end_matches(".0")),
            "{e}"
        );
    }
    let text =
        "[[effects]]\nkind = \"stress_stiffening\"\n[[effects]]\nkind = \"hertz_stiffness\"\n";
    let e = RunConfig::from_toml(text, "t.toml")
        .and_then(|c| c.validate().map(|_| c))
        .unwrap_err()
        .to_string();
    assert!(e.contains("at most one"), "{e}");
}

/// The time step of a sphere pressed onto a platen follows the stiffened wall contact: the
/// estimate √(m/k) with k at twice the contact's force, from the force itself (a wall contact's
/// overlap is only known as F/kn, which would overstate a stiffened one's many times over).
#[test]
fn the_time_step_follows_a_stiffened_wall_contact() {
    use rockdem::engine::walls::{Wall, WallShape};
    let mat = common::material(|m| m.contact_stiffness_ratio = 1.3);
    let eng = common::engine(|e| e.local_damping = 0.0);
    let overlap = 2e-5;
    let floor = Wall::new(
        "floor",
        WallShape::Plane {
            point: V3::zeros(),
            normal: V3::z(),
        },
    );
    let mut sim = SimulationBuilder::new(mat, eng, vec![V3::new(0.0, 0.0, R - overlap)], vec![R])
        .walls(vec![floor])
        .effects(&[Effect::StressStiffening(law())])
        .build()
        .unwrap();
    sim.particles.fixed[0] = FIX_VELOCITY | FIX_SPIN;
    sim.run(60).unwrap();
    let (kn, area) = (PI * R * mat.contact_modulus, PI * R * R);
    let (f, _) = closed_form(kn, area, overlap);
    assert_relative_eq!(
        sim.walls[0].slots[0].state.normal_force,
        f,
        max_relative = 1e-10
    );
    let factor = closed_form_factor(2.0 * f / area).max(1.0);
    assert!(factor > 2.0, "stiffened: {factor}");
    let (kn, ks) = (kn * factor, kn / 1.3 * factor);
    let (m, i) = (sim.particles.mass[0], sim.particles.inertia[0]);
    let expected = (m / (kn + ks)).sqrt().min((i / (ks * R * R)).sqrt());
    assert_relative_eq!(sim.critical_dt, expected, max_relative = 1e-9);
}

/// k/k_b = ((σ_s + σ)/(σ_s + σ_m))^n at stress σ [Pa].
fn closed_form_factor(stress: f64) -> f64 {
    ((0.5e6 + stress) / 8.5e6).powf(0.7)
}

/// A bonded block of two engine blocks (1,331 spheres) thrown together: with stress-stiffened
/// junctions (bonds on the per-bond path, time step re-estimated as they stiffen) the state is
/// the same bit for bit on one and two threads.
#[test]
fn the_same_state_bit_for_bit_on_one_and_two_threads() {
    let run = |threads: usize| {
        let (pos, rad) = common::jittered_block(11, R, 21);
        let mat = common::material(|m| {
            m.bond_tensile_strength_mpa = 2.0;
            m.bond_cohesion_mpa = 2.0;
        });
        let eng = common::engine(|e| {
            e.threads = threads;
            e.local_damping = 0.1;
        });
        let mut sim = SimulationBuilder::new(mat, eng, pos, rad)
            .bonds(BondRule::GapTolerance(0.6 * R))
            .effects(&[Effect::StressStiffening(law())])
            .build()
            .unwrap();
        let (v, w) = common::random_velocities(sim.particles.len(), 5.0, 3000.0, 9);
        sim.particles.velocity = v;
        sim.particles.angular_velocity = w;
        sim.run(400).unwrap();
        let p = &sim.particles;
        let bits: Vec<u64> = (p
            .position
            .iter()
            .chain(&p.velocity)
            .chain(&p.angular_velocity))
        .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
        .collect();
        (bits, sim.breaks.len(), sim.dt.to_bits())
    };
    let (one, two) = (run(1), run(2));
    assert!(one.1 > 0, "some bonds broke");
    assert_eq!(one, two);
}

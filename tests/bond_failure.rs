//! Closed-form failure of one parallel bond between two spheres (Potyondy & Cundall 2004 criteria):
//! tension at σ̄c·Ā, shear at c̄ − σ tan φ̄, bending with β̄ = 1 and β̄ = 0, twisting.
//!
//! Loading is displacement-controlled: both particles have prescribed velocities and spins, so the
//! bond load grows by a known increment per step and the break must happen in the first step where
//! the criterion is met: the load at break exceeds the strength by less than one increment.

mod common;

use approx::assert_relative_eq;
use rockdem::engine::laws::BreakMode;
use rockdem::engine::particles::{FIX_SPIN, FIX_VELOCITY};
use rockdem::engine::step::BondRule;
use rockdem::engine::{Simulation, SimulationBuilder, V3};
use std::f64::consts::PI;

const R: f64 = 1e-3;

fn pair(beta: f64, phi_deg: f64, sigma_c_mpa: f64, coh_mpa: f64) -> Simulation {
    let mat = common::material(|m| {
        m.moment_contribution_factor = beta;
        m.bond_friction_angle_deg = phi_deg;
        m.bond_tensile_strength_mpa = sigma_c_mpa;
        m.bond_cohesion_mpa = coh_mpa;
        m.bond_stiffness_ratio = 1.0;
        m.contact_stiffness_ratio = 1.0;
    });
    let eng = common::engine(|e| e.local_damping = 0.0);
    let mut sim = SimulationBuilder::new(
        mat,
        eng,
        vec![V3::zeros(), V3::new(2.0 * R, 0.0, 0.0)],
        vec![R, R],
    )
    .bonds(BondRule::Pairs(vec![(0, 1)]))
    .build()
    .unwrap();
    for p in 0..2 {
        sim.particles.fixed[p] = FIX_VELOCITY | FIX_SPIN;
    }
    sim
}

fn run_until_break(sim: &mut Simulation, max_steps: u64) -> u64 {
    for k in 0..max_steps {
        sim.step().unwrap();
        if !sim.breaks.is_empty() {
            return k;
        }
    }
    panic!("bond did not break in {max_steps} steps");
}

// Bond constants for R1 = R2 = R, λ̄ = 1.
fn area() -> f64 {
    PI * R * R
}
fn inertia() -> f64 {
    PI * R.powi(4) / 4.0
}

#[test]
fn tension_breaks_at_tensile_strength_times_area() {
    let mut sim = pair(1.0, 30.0, 5.0, 1e3);
    let v = 1e-3; // m/s
    sim.particles.velocity[1] = V3::new(v, 0.0, 0.0);
    let kn_a = sim.bonds.bonds()[0].params.kn_area;
    let df = kn_a * v * sim.dt; // load increment per step [N]
    let strength = 5e6 * area();
    run_until_break(&mut sim, 10_000_000);
    let b = sim.breaks[0];
    assert_eq!(b.mode, BreakMode::Tensile);
    assert!(
        b.normal_force_n >= strength * (1.0 - 1e-12),
        "{} < {}",
        b.normal_force_n,
        strength
    );
    assert!(
        b.normal_force_n - strength <= df * (1.0 + 1e-6),
        "overshoot {} N > one load step {} N",
        b.normal_force_n - strength,
        df
    );
    assert_relative_eq!(b.bond_radius_m, R, max_relative = 1e-15);
    assert_relative_eq!(b.normal[0], 1.0, max_relative = 1e-12);
    // After the break nothing is transmitted: the spheres are apart, so no contact either.
    sim.step().unwrap();
    assert_eq!(sim.particles.force[1], V3::zeros());
}

#[test]
fn force_before_break_pulls_back_with_bond_stiffness() {
    let mut sim = pair(1.0, 30.0, 5.0, 1e3);
    let v = 1e-3;
    sim.particles.velocity[1] = V3::new(v, 0.0, 0.0);
    sim.run(100).unwrap();
    let kn_a = sim.bonds.bonds()[0].params.kn_area;
    let stretch = sim.particles.position[1][0] - 2.0 * R;
    // The force at step k uses the positions at the start of that step (one step less of stretch).
    let expect = -kn_a * (stretch - v * sim.dt);
    assert_relative_eq!(sim.particles.force[1][0], expect, max_relative = 1e-9);
    assert_relative_eq!(sim.particles.force[0][0], -expect, max_relative = 1e-9);
}

fn shear_case(phi_deg: f64, precompress_m: f64) {
    let coh_mpa = 2.0;
    let mut sim = pair(1.0, phi_deg, 1e4, coh_mpa);
    let v = 1e-3;
    if precompress_m > 0.0 {
        sim.particles.position[1][0] -= precompress_m;
    }
    // Rebuild the bond at the pre-compressed position would make it stress-free; instead keep the
    // bond installed at 2R so it carries F̄n = −k̄nĀ·δ (compression).
    sim.particles.velocity[1] = V3::new(0.0, v, 0.0);
    let ks_a = sim.bonds.bonds()[0].params.ks_area;
    let dtau = ks_a * v * sim.dt / area();
    run_until_break(&mut sim, 10_000_000);
    let b = sim.breaks[0];
    assert_eq!(b.mode, BreakMode::Shear, "{b:?}");
    let sigma = b.normal_force_n / area();
    let tau_c = coh_mpa * 1e6 - sigma * phi_deg.to_radians().tan();
    let tau = b.shear_force_n / area();
    assert_relative_eq!(tau, b.max_shear_stress_pa, max_relative = 1e-12);
    assert!(tau >= tau_c * (1.0 - 1e-12), "τ̄ {tau} < τ̄c {tau_c}");
    assert!(
        tau - tau_c <= dtau * (1.0 + 1e-6) + 1e-9 * tau_c,
        "overshoot {} > {}",
        tau - tau_c,
        dtau
    );
    if precompress_m > 0.0 {
        assert!(sigma < 0.0, "bond should be in compression, σ = {sigma}");
        assert!(
            tau_c > coh_mpa * 1e6,
            "compression must raise the shear strength"
        );
    }
}

#[test]
fn shear_breaks_at_cohesion_without_normal_stress() {
    shear_case(30.0, 0.0);
}

#[test]
fn shear_strength_rises_with_compression_by_tan_phi() {
    shear_case(30.0, 2e-6);
}

#[test]
fn bending_with_beta_one_breaks_in_tension_at_analytic_moment() {
    let mut sim = pair(1.0, 30.0, 5.0, 1e3);
    // Opposite spins about z: pure relative bending, no shear displacement at the contact point.
    let w = 1.0;
    sim.particles.angular_velocity[0] = V3::new(0.0, 0.0, -w);
    sim.particles.angular_velocity[1] = V3::new(0.0, 0.0, w);
    let kb = sim.bonds.bonds()[0].params.kn_inertia;
    let dm = kb * 2.0 * w * sim.dt;
    run_until_break(&mut sim, 10_000_000);
    let b = sim.breaks[0];
    assert_eq!(b.mode, BreakMode::Tensile);
    let m_break = 5e6 * inertia() / R; // σ̄c·Ī/R̄
    assert!(b.bending_moment_nm >= m_break * (1.0 - 1e-9));
    assert!(
        b.bending_moment_nm - m_break <= dm * (1.0 + 1e-6),
        "overshoot"
    );
    assert!(
        b.shear_force_n < 1e-9 * 5e6 * area(),
        "no shear expected, got {}",
        b.shear_force_n
    );
}

#[test]
fn bending_with_beta_zero_never_breaks_and_tension_alone_decides() {
    let mut sim = pair(0.0, 30.0, 5.0, 1e3);
    let w = 1.0;
    sim.particles.angular_velocity[0] = V3::new(0.0, 0.0, -w);
    sim.particles.angular_velocity[1] = V3::new(0.0, 0.0, w);
    let kb = sim.bonds.bonds()[0].params.kn_inertia;
    let m_beta1 = 5e6 * inertia() / R;
    let steps = (3.0 * m_beta1 / (kb * 2.0 * w * sim.dt)).ceil() as u64;
    sim.run(steps).unwrap();
    assert!(sim.breaks.is_empty(), "β̄ = 0: the moment must not enter σ̄");
    assert!(sim.bonds.bonds()[0].state.bending_moment.norm() > 2.9 * m_beta1);
    // Now pull: it breaks when F̄n alone reaches σ̄c·Ā, whatever the moment.
    for p in 0..2 {
        sim.particles.angular_velocity[p] = V3::zeros();
    }
    let v = 1e-3;
    sim.particles.velocity[1] = V3::new(v, 0.0, 0.0);
    let df = sim.bonds.bonds()[0].params.kn_area * v * sim.dt;
    run_until_break(&mut sim, 10_000_000);
    let b = sim.breaks[0];
    assert_eq!(b.mode, BreakMode::Tensile);
    let strength = 5e6 * area();
    assert!(b.normal_force_n >= strength * (1.0 - 1e-9));
    // The bent pair rotates slightly as it is pulled; allow one load step plus 1e-6 of strength.
    assert!(b.normal_force_n - strength <= df * (1.0 + 1e-6) + 1e-6 * strength);
}

#[test]
fn twisting_with_beta_one_breaks_in_shear_at_cohesion() {
    let coh = 3.0;
    let mut sim = pair(1.0, 30.0, 1e4, coh);
    let w = 1.0;
    sim.particles.angular_velocity[0] = V3::new(-w, 0.0, 0.0);
    sim.particles.angular_velocity[1] = V3::new(w, 0.0, 0.0);
    let kt = sim.bonds.bonds()[0].params.ks_polar;
    let dm = kt * 2.0 * w * sim.dt;
    run_until_break(&mut sim, 10_000_000);
    let b = sim.breaks[0];
    assert_eq!(b.mode, BreakMode::Shear);
    let polar = PI * R.powi(4) / 2.0;
    let m_break = coh * 1e6 * polar / R; // c̄·J̄/R̄
    assert!(b.twisting_moment_nm >= m_break * (1.0 - 1e-9));
    assert!(b.twisting_moment_nm - m_break <= dm * (1.0 + 1e-6));
}

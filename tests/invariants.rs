//! Invariants of the engine: energy conservation without damping, rest with damping, objectivity
//! under rigid motion, Newton's third law, sliding at μ·Fn, time-step stability, determinism.

#![allow(clippy::needless_range_loop)] // index loops over particles read clearer here

mod common;

use approx::assert_relative_eq;
use rockdem::engine::particles::{FIX_SPIN, FIX_VELOCITY};
use rockdem::engine::step::BondRule;
use rockdem::engine::walls::{Wall, WallShape};
use rockdem::engine::{Simulation, SimulationBuilder, V3};
use rockdem::error::Error;

/// A bonded, initially stress-free jittered block of 4³ spheres with small gaps (bonded across
/// gaps up to 0.3·r), given random velocities small enough that no gap closes.
fn bonded_block(alpha: f64, safety: f64, threads: usize) -> Simulation {
    let r = 1e-3;
    let (pos, rad) = common::jittered_block(4, r, 7);
    let mat = common::material(|m| {
        m.bond_tensile_strength_mpa = 1e6;
        m.bond_cohesion_mpa = 1e6;
        m.contact_stiffness_ratio = 1.5;
        m.bond_stiffness_ratio = 1.5;
    });
    let eng = common::engine(|e| {
        e.local_damping = alpha;
        e.timestep_safety = safety;
        e.threads = threads;
    });
    let mut sim = SimulationBuilder::new(mat, eng, pos, rad)
        .bonds(BondRule::GapTolerance(0.5 * r))
        .build()
        .unwrap();
    let (v, w) = common::random_velocities(sim.particles.len(), 1e-4, 0.1, 11);
    sim.particles.velocity = v;
    sim.particles.angular_velocity = w;
    sim
}

/// Total energy with the on-step velocity estimate (v(t−Δt/2) + v(t+Δt/2))/2 and the strain energy
/// of time t (bond states are updated at t during the step).
fn step_energy(sim: &mut Simulation) -> f64 {
    let v0 = sim.particles.velocity.clone();
    let w0 = sim.particles.angular_velocity.clone();
    sim.step().unwrap();
    let p = &sim.particles;
    let ke: f64 = (0..p.len())
        .map(|k| {
            let v = (v0[k] + p.velocity[k]) * 0.5;
            let w = (w0[k] + p.angular_velocity[k]) * 0.5;
            0.5 * p.mass[k] * v.norm_squared() + 0.5 * p.inertia[k] * w.norm_squared()
        })
        .sum();
    ke + sim.strain_energy()
}

#[test]
fn undamped_bonded_cluster_conserves_energy_over_20000_steps() {
    // Central differences on a linear system conserve a shadow energy: the on-step energy oscillates
    // with relative amplitude ~ (ω·Δt)²/4 and has no secular drift. At safety 0.2 (ω·Δt ≤ 0.2·√2·…
    // ≈ 0.3 for the stiffest mode) that amplitude is ≤ 2.5 %; the drift of the running mean over
    // 2·10⁴ steps must stay below 1e-3 (round-off and the second-order frame rotation only).
    let mut sim = bonded_block(0.0, 0.2, 1);
    assert!(
        sim.bonds.bonds().len() > 100,
        "{} bonds",
        sim.bonds.bonds().len()
    );
    let n = 20_000;
    let e: Vec<f64> = (0..n).map(|_| step_energy(&mut sim)).collect();
    assert!(sim.breaks.is_empty());
    assert_eq!(sim.contacts.touching(), 0, "test assumes no contact forms");
    let e0 = e[0];
    let max_dev = e.iter().map(|x| (x - e0).abs()).fold(0.0, f64::max) / e0;
    assert!(
        max_dev < 0.025,
        "energy oscillation {max_dev:.3e} above the (ωΔt)²/4 bound"
    );
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let drift = (mean(&e[n - 2000..]) - mean(&e[..2000])) / e0;
    assert!(drift.abs() < 1e-3, "secular energy drift {drift:.3e}");
}

#[test]
fn damped_bonded_cluster_comes_to_rest() {
    let mut sim = bonded_block(0.7, 0.8, 1);
    let ke0 = sim.kinetic_energy();
    sim.run(20_000).unwrap();
    let ke = sim.kinetic_energy();
    assert!(
        ke < 1e-8 * ke0,
        "kinetic energy {ke:.3e} J vs initial {ke0:.3e} J"
    );
}

#[test]
fn rigid_rotation_carries_bond_forces_and_moments_unchanged() {
    // Pre-load one bond (tension, shear, bending and twist) by prescribed motion, then rotate the
    // pair rigidly by 90° about an oblique axis with exact kinematics. The stored force and moment
    // magnitudes must not change, and their directions must follow the body rotation.
    let r = 1e-3;
    let mat = common::material(|m| {
        m.bond_tensile_strength_mpa = 1e6;
        m.bond_cohesion_mpa = 1e6;
    });
    let eng = common::engine(|e| e.local_damping = 0.0);
    let mut sim = SimulationBuilder::new(
        mat,
        eng,
        vec![V3::zeros(), V3::new(2.0 * r, 0.0, 0.0)],
        vec![r, r],
    )
    .bonds(BondRule::Pairs(vec![(0, 1)]))
    .build()
    .unwrap();
    sim.particles.fixed = vec![FIX_VELOCITY | FIX_SPIN; 2];
    sim.particles.velocity[1] = V3::new(1e-3, 2e-3, -1e-3);
    sim.particles.angular_velocity[1] = V3::new(0.5, 1.0, -0.7);
    sim.run(200).unwrap();
    // One step at rest so the stored state belongs to the current positions.
    sim.particles.velocity = vec![V3::zeros(); 2];
    sim.particles.angular_velocity = vec![V3::zeros(); 2];
    sim.step().unwrap();
    let s0 = sim.bonds.bonds()[0].state;
    assert!(s0.normal_force.abs() > 0.0 && s0.shear_force.norm() > 0.0);
    assert!(s0.bending_moment.norm() > 0.0 && s0.twisting_moment.abs() > 0.0);

    let axis = V3::new(1.0, -2.0, 0.5).normalize();
    let steps = 10_000u64;
    let dt = 0.5 * sim.critical_dt;
    let omega = std::f64::consts::FRAC_PI_2 / (dt * steps as f64); // quarter turn in `steps`
    // Fixed-step mode, so a neighbour rebuild does not re-estimate the step.
    sim.params.timestep = Some(dt);
    sim.dt = dt;
    let center = (sim.particles.position[0] + sim.particles.position[1]) * 0.5;
    let x0 = [
        sim.particles.position[0] - center,
        sim.particles.position[1] - center,
    ];
    let rot = |t: f64| {
        nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), omega * t)
    };
    for k in 0..steps {
        // Positions exactly on the rotation, velocities the instantaneous rigid field Ω × (x − c).
        // (Half-step velocities of a discrete rotation differ from it by O(Ω²Δt·L), a
        // discretisation error of the time integration, not of the law, that vanishes with Δt.)
        let t = k as f64 * dt;
        for p in 0..2 {
            let xr = rot(t) * x0[p];
            sim.particles.position[p] = center + xr;
            sim.request_rebuild();
            sim.particles.velocity[p] = (axis * omega).cross(&xr);
            sim.particles.angular_velocity[p] = axis * omega;
        }
        sim.step().unwrap();
    }
    let s1 = sim.bonds.bonds()[0].state;
    let q = rot(steps as f64 * dt);
    assert_relative_eq!(s1.normal_force, s0.normal_force, max_relative = 1e-9);
    assert_relative_eq!(
        s1.shear_force.norm(),
        s0.shear_force.norm(),
        max_relative = 1e-9
    );
    assert_relative_eq!(
        s1.bending_moment.norm(),
        s0.bending_moment.norm(),
        max_relative = 1e-9
    );
    assert_relative_eq!(s1.twisting_moment, s0.twisting_moment, max_relative = 1e-9);
    // Direction error: per step O((ωΔt)²), over N steps ≈ (π/2)·ωΔt ≈ 2.5e-4; allow 1e-3.
    let dir = |a: V3, b: V3| (a.normalize() - b.normalize()).norm();
    let e_fs = dir(s1.shear_force, q * s0.shear_force);
    let e_mb = dir(s1.bending_moment, q * s0.bending_moment);
    assert!(
        e_fs < 1e-3,
        "shear force direction error {e_fs:.3e} (bending {e_mb:.3e})"
    );
    assert!(e_mb < 1e-3, "bending moment direction error {e_mb:.3e}");
}

#[test]
fn rigid_translation_and_spin_of_a_free_cluster_create_no_bond_force() {
    let mut sim = bonded_block(0.0, 0.5, 1);
    let n = sim.particles.len();
    // Uniform translation plus uniform spin about each centre does not deform a pair only if the
    // spin is zero (spin of spheres at rest relative to each other rolls their contact points), so
    // test translation with free integration, and rotation kinematically above.
    sim.particles.velocity = vec![V3::new(0.3, -0.2, 0.1); n];
    sim.particles.angular_velocity = vec![V3::zeros(); n];
    sim.run(2000).unwrap();
    let fmax = sim
        .bonds
        .bonds()
        .iter()
        .map(|b| (b.state.normal_force.powi(2) + b.state.shear_force.norm_squared()).sqrt())
        .fold(0.0, f64::max);
    let scale = sim.bonds.bonds()[0].params.kn_area * 1e-3; // force of a 1 µm stretch
    assert!(
        fmax < 1e-6 * scale,
        "max bond force {fmax:.3e} N under pure translation"
    );
}

#[test]
fn newtons_third_law_forces_and_moments_sum_to_zero() {
    // Compressed random block: bonds, touching contacts and sliding all active.
    let r = 1e-3;
    let (pos, rad) = common::jittered_block(5, r, 3);
    let mat = common::material(|m| m.bond_tensile_strength_mpa = 1.0);
    let eng = common::engine(|e| e.local_damping = 0.0);
    let mut sim = SimulationBuilder::new(mat, eng, pos, rad)
        .bonds(BondRule::GapTolerance(0.2 * r))
        .build()
        .unwrap();
    let (v, w) = common::random_velocities(sim.particles.len(), 5.0, 5000.0, 5);
    sim.particles.velocity = v;
    sim.particles.angular_velocity = w;
    let mut checked = 0;
    let mut touching = 0;
    for _ in 0..400 {
        // Forces of this step act at the positions it starts from.
        let x = sim.particles.position.clone();
        sim.step().unwrap();
        let p = &sim.particles;
        let mut f = V3::zeros();
        let mut m = V3::zeros();
        let mut scale = 0.0;
        let mut mscale = 0.0;
        for k in 0..p.len() {
            f += p.force[k];
            m += x[k].cross(&p.force[k]) + p.torque[k];
            scale += p.force[k].norm();
            mscale += x[k].norm() * p.force[k].norm() + p.torque[k].norm();
        }
        touching = touching.max(sim.contacts.touching());
        if scale > 0.0 {
            assert!(
                f.norm() <= 1e-12 * scale,
                "step {}: net force {f:?} vs Σ|F| {scale}",
                sim.step_count
            );
            assert!(
                m.norm() <= 1e-12 * mscale,
                "net moment {m:?} vs scale {mscale}"
            );
            checked += 1;
        }
    }
    assert!(touching > 0, "test must exercise contacts");
    assert!(!sim.breaks.is_empty(), "test must exercise bond breaks");
    assert!(checked > 300);
}

#[test]
fn sphere_on_wall_starts_sliding_at_mu_times_normal_force() {
    let r = 1e-3;
    let mu = 0.35;
    let mat = common::material(|m| {
        m.wall_friction = mu;
        m.contact_stiffness_ratio = 1.3;
    });
    let eng = common::engine(|e| e.local_damping = 0.0);
    let overlap = 1e-6;
    let wall = Wall::new(
        "floor",
        WallShape::Plane {
            point: V3::zeros(),
            normal: V3::z(),
        },
    );
    let mut sim = SimulationBuilder::new(mat, eng, vec![V3::new(0.0, 0.0, r - overlap)], vec![r])
        .walls(vec![wall])
        .build()
        .unwrap();
    sim.particles.fixed[0] = FIX_VELOCITY | FIX_SPIN;
    let v = 1e-4;
    sim.particles.velocity[0] = V3::new(v, 0.0, 0.0);
    let kn = std::f64::consts::PI * r * mat.contact_modulus;
    let ks = kn / 1.3;
    let fn_ = kn * overlap;
    let mut first_slip = None;
    for k in 0..100_000u64 {
        sim.step().unwrap();
        let s = sim.walls[0].slots[0].state;
        assert_relative_eq!(s.normal_force, fn_, max_relative = 1e-9);
        let ft = s.shear_force.norm();
        assert!(
            ft <= mu * fn_ * (1.0 + 1e-12),
            "shear force above the Coulomb limit"
        );
        if s.sliding {
            first_slip = Some(k);
            assert_relative_eq!(ft, mu * fn_, max_relative = 1e-12);
            // Force on the sphere opposes the motion.
            assert!(sim.particles.force[0][0] < 0.0);
            break;
        } else {
            // Stick: elastic shear force ks·u, u = slip distance so far.
            assert_relative_eq!(ft, ks * v * sim.dt * (k + 1) as f64, max_relative = 1e-9);
        }
    }
    let k = first_slip.expect("sphere never slid") as f64;
    // Sliding starts in the first step where ks·u would exceed μ·Fn.
    let k_expected = (mu * fn_ / (ks * v * sim.dt)).ceil() - 1.0;
    assert!(
        (k - k_expected).abs() <= 1.0,
        "slid at step {k}, expected {k_expected}"
    );
    // The sphere pushes the floor down with Fn; the floor pushes it up with the same force.
    assert_relative_eq!(sim.walls[0].force_on_wall[2], -fn_, max_relative = 1e-9);
    assert_relative_eq!(sim.particles.force[0][2], fn_, max_relative = 1e-9);
}

fn stiff_chain(timestep: Option<f64>) -> rockdem::Result<Simulation> {
    let r = 0.5e-3;
    let n = 20;
    let pos: Vec<V3> = (0..n)
        .map(|k| V3::new(k as f64 * 2.0 * r, 0.0, 0.0))
        .collect();
    let mat = common::material(|m| {
        m.bond_modulus_gpa = 100.0;
        m.contact_modulus_gpa = 100.0;
        m.bond_tensile_strength_mpa = 1e6;
        m.bond_cohesion_mpa = 1e6;
    });
    let eng = common::engine(|e| {
        e.local_damping = 0.0;
        e.timestep_s = timestep;
    });
    SimulationBuilder::new(mat, eng, pos, vec![r; n])
        .bonds(BondRule::GapTolerance(1e-9))
        .build()
}

#[test]
fn estimated_timestep_keeps_a_stiff_bonded_chain_stable() {
    let mut sim = stiff_chain(None).unwrap();
    assert_eq!(sim.bonds.bonds().len(), 19);
    let (v, w) = common::random_velocities(sim.particles.len(), 0.01, 10.0, 2);
    sim.particles.velocity = v;
    sim.particles.angular_velocity = w;
    let e0 = sim.kinetic_energy();
    sim.run(20_000).unwrap();
    let e = sim.kinetic_energy() + sim.strain_energy();
    assert!(e < 2.0 * e0, "energy grew from {e0:.3e} to {e:.3e} J");
}

#[test]
fn too_large_timestep_is_rejected_with_the_safe_step_named() {
    let crit = stiff_chain(None).unwrap().critical_dt;
    let err = stiff_chain(Some(3.0 * crit)).unwrap_err();
    match &err {
        Error::TimestepTooLarge {
            safe_s, given_s, ..
        } => {
            assert_relative_eq!(*safe_s, 0.8 * crit, max_relative = 1e-12);
            assert_relative_eq!(*given_s, 3.0 * crit, max_relative = 1e-12);
        }
        e => panic!("wrong error {e:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("timestep_s") && msg.contains(&format!("{:.4e}", 0.8 * crit)),
        "{msg}"
    );
}

#[test]
fn runaway_from_an_oversized_step_stops_the_run_with_a_message() {
    // Fixed-step mode (automatic mode would re-estimate the step at the next neighbour rebuild).
    let crit = stiff_chain(None).unwrap().critical_dt;
    let mut sim = stiff_chain(Some(0.8 * crit)).unwrap();
    let (v, w) = common::random_velocities(sim.particles.len(), 0.01, 10.0, 2);
    sim.particles.velocity = v;
    sim.particles.angular_velocity = w;
    sim.dt *= 4.0; // beyond 2/ω_max: central differences diverge exponentially
    let err = (0..100_000).try_for_each(|_| sim.step()).unwrap_err();
    match &err {
        Error::Unstable { safe_s, dt_s, .. } => assert!(safe_s < dt_s, "{err}"),
        e => panic!("wrong error {e:?}"),
    }
    assert!(err.to_string().contains("timestep_safety"), "{err}");
}

fn state_bits(sim: &Simulation) -> Vec<u64> {
    let p = &sim.particles;
    p.position
        .iter()
        .chain(&p.velocity)
        .chain(&p.angular_velocity)
        .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
        .collect()
}

fn crushed_block(threads: usize) -> Simulation {
    crushed_block_bonded(threads, true)
}

fn crushed_block_bonded(threads: usize, bonded: bool) -> Simulation {
    crushed_block_of(8, threads, bonded.then_some(0.2))
}

/// A jittered cubic block of side³ spheres (radius r = 1 mm), with bonds across surface gaps up
/// to `bond_gap`·r (or none), thrown together with random velocities and spins.
fn crushed_block_of(side: usize, threads: usize, bond_gap: Option<f64>) -> Simulation {
    let r = 1e-3;
    let (pos, rad) = common::jittered_block(side, r, 21);
    let mat = common::material(|m| {
        m.bond_tensile_strength_mpa = 2.0;
        m.bond_cohesion_mpa = 2.0;
        m.friction = 0.5;
    });
    let eng = common::engine(|e| {
        e.threads = threads;
        e.local_damping = 0.1;
    });
    let mut builder = SimulationBuilder::new(mat, eng, pos, rad);
    if let Some(gap) = bond_gap {
        builder = builder.bonds(BondRule::GapTolerance(gap * r));
    }
    let mut sim = builder.build().unwrap();
    let (v, w) = common::random_velocities(sim.particles.len(), 5.0, 3000.0, 9);
    sim.particles.velocity = v;
    sim.particles.angular_velocity = w;
    sim
}

#[test]
fn same_state_bit_for_bit_with_one_and_two_threads() {
    let mut a = crushed_block(1);
    let mut b = crushed_block(2);
    assert_eq!(b.threads(), 2);
    for _ in 0..1500 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert!(!a.breaks.is_empty() && a.contacts.touching() > 0);
    assert_eq!(state_bits(&a), state_bits(&b));
    assert_eq!(a.breaks.len(), b.breaks.len());
    for (x, y) in a.breaks.iter().zip(&b.breaks) {
        assert_eq!((x.step, x.bond_id, x.mode), (y.step, y.bond_id, y.mode));
    }
}

/// The engine sums each particle's forces block by block (`engine::blocks`); pairs whose
/// particles lie in different blocks go through per-slot records. On a specimen of several
/// blocks the state must still be the same for any thread count and any contact kernel, and
/// Newton's third law must hold for the pairs that cross blocks (a lost or doubled record would
/// leave a net force).
#[test]
fn pairs_across_blocks_give_the_same_state_for_any_thread_count_and_kernel() {
    use rockdem::engine::contact_batch::ContactKernel;
    let side = 11; // 1,331 spheres: two blocks
    let runs = [
        (1, ContactKernel::Auto),
        (2, ContactKernel::Auto),
        (1, ContactKernel::PerPair),
        (2, ContactKernel::Portable),
    ];
    let mut states = Vec::new();
    for (threads, kernel) in runs {
        let mut sim = crushed_block_of(side, threads, Some(0.6));
        sim.set_contact_kernel(kernel).unwrap();
        let n = sim.particles.len();
        assert!(
            n > rockdem::engine::blocks::block_len(n),
            "{n} spheres make one block"
        );
        let (bonds, crossing) = (sim.bonds.bonds().len(), sim.bonds.incidence.cross_slots());
        assert!(
            crossing > 100,
            "bonds must cross blocks: {crossing} of {bonds}"
        );
        let mut crossing_touching = 0;
        for _ in 0..80 {
            sim.run(10).unwrap();
            crossing_touching += sim
                .contacts
                .cross_records
                .iter()
                .filter(|f| f.force_on_j != V3::zeros())
                .count();
            let p = &sim.particles;
            let net: V3 = p.force.iter().sum();
            let scale: f64 = p.force.iter().map(|f| f.norm()).sum();
            assert!(
                net.norm() <= 1e-12 * scale,
                "net force {net:?} vs Σ|F| {scale}"
            );
        }
        assert!(
            crossing_touching > 50,
            "touching contacts must cross blocks: {crossing_touching} (touching now {}, breaks {})",
            sim.contacts.touching(),
            sim.breaks.len()
        );
        assert!(!sim.breaks.is_empty(), "test must exercise bond breaks");
        states.push((threads, kernel, state_bits(&sim), sim.breaks.len()));
    }
    for (threads, kernel, bits, breaks) in &states[1..] {
        assert!(
            *bits == states[0].2 && *breaks == states[0].3,
            "{threads} thread(s), kernel {kernel:?} differ from 1 thread, auto"
        );
    }
}

/// A study hands the cores of a finished test to a running one (`Simulation::set_threads`
/// between chunks): switching 1 → 2 → 1 threads mid-run must give the serial run's state.
#[test]
fn switching_threads_mid_run_keeps_the_serial_state() {
    let mut serial = crushed_block(1);
    let mut switched = crushed_block(1);
    serial.run(1500).unwrap();
    switched.run(500).unwrap();
    switched.set_threads(2).unwrap();
    assert_eq!(switched.threads(), 2);
    switched.run(500).unwrap();
    switched.set_threads(1).unwrap();
    switched.run(500).unwrap();
    assert!(!serial.breaks.is_empty());
    assert_eq!(state_bits(&serial), state_bits(&switched));
    assert_eq!(serial.breaks.len(), switched.breaks.len());
}

/// Regression for the contact stage that no longer rewrites the force of pairs that stay apart:
/// a pair that touched and then separated must contribute exactly zero to the particle forces
/// from the step it separates on (its stored force is zeroed once), and nothing stale afterwards.
#[test]
fn separated_contact_leaves_no_stale_force() {
    let mat = common::material(|m| {
        m.bonded = false;
        m.friction = 0.5;
    });
    let eng = common::engine(|e| e.local_damping = 0.0);
    let r = 1e-3;
    let mut sim = SimulationBuilder::new(
        mat,
        eng,
        vec![V3::zeros(), V3::new(2.0 * r - 2e-6, 0.0, 0.0)],
        vec![r, r],
    )
    .build()
    .unwrap();
    // Sliding approach: the pair is pushed apart by its own overlap, with a tangential velocity
    // so that the shear force (history) is non-zero when it separates.
    sim.particles.velocity[1] = V3::new(0.0, 0.01, 0.0);
    sim.step().unwrap();
    assert!(sim.contacts.slots[0].state.touching);
    assert!(sim.particles.force[1].norm() > 0.0);
    let mut separated_at = None;
    for k in 0..20_000 {
        sim.step().unwrap();
        if !sim.contacts.slots[0].state.touching {
            separated_at = Some(k);
            break;
        }
    }
    assert!(
        separated_at.is_some(),
        "the overlap should push the pair apart"
    );
    for _ in 0..3 {
        // (One block here, so the pair has no cross record; any record must be zero.)
        let records = &sim.contacts.cross_records;
        assert!(records.iter().all(|r| r.force_on_j == V3::zeros()));
        assert_eq!(sim.particles.force[0], V3::zeros());
        assert_eq!(sim.particles.force[1], V3::zeros());
        assert_eq!(sim.particles.torque[0], V3::zeros());
        assert_eq!(sim.particles.torque[1], V3::zeros());
        sim.step().unwrap();
    }
}

/// The contact stage's implementations (the per-pair reference, then every SIMD path this CPU
/// runs: portable, AVX2, AVX-512 eight-lane batches) give the same simulation bit for bit: a
/// bonded block crushed by random velocities (bonds break, contacts form, slide and separate) and
/// the same block unbonded. Paths the CPU lacks are named as not tested.
#[test]
fn every_contact_kernel_gives_the_same_state() {
    use rockdem::engine::contact_batch::{BatchLanes, ContactKernel};
    let (here, missing) = BatchLanes::on_this_cpu();
    if let Some(m) = missing {
        eprintln!("{m}");
    }
    let mut kernels = vec![ContactKernel::PerPair];
    kernels.extend(
        here.iter()
            .map(|l| l.name().parse::<ContactKernel>().unwrap()),
    );
    for bonded in [true, false] {
        let mut results = Vec::new();
        for &k in &kernels {
            let mut sim = crushed_block_bonded(1, bonded);
            sim.set_contact_kernel(k).unwrap();
            assert_eq!(sim.contact_kernel(), k);
            let (mut touching, mut sliding) = (0, 0);
            for _ in 0..30 {
                sim.run(50).unwrap();
                touching += sim.contacts.touching();
                sliding += sim
                    .contacts
                    .slots
                    .iter()
                    .filter(|s| s.state.sliding)
                    .count();
            }
            assert!(
                touching > 200 && sliding > 100,
                "{touching} touching, {sliding} sliding"
            );
            results.push((
                k,
                state_bits(&sim),
                bincode::serialize(&(&sim.contacts.slots, &sim.contacts.aux)).unwrap(),
            ));
        }
        for r in &results[1..] {
            assert!(
                r.1 == results[0].1 && r.2 == results[0].2,
                "{:?} differs from {:?} (bonded: {bonded})",
                r.0,
                results[0].0
            );
        }
    }
}

/// The wall stage keeps each task's wall slices in fixed arrays: a ninth wall is refused at build
/// time with the count, not by a panic in the first step.
#[test]
fn more_than_eight_walls_are_refused_with_the_limit() {
    let walls: Vec<Wall> = (0..9)
        .map(|k| {
            Wall::new(
                "plane",
                WallShape::Plane {
                    point: V3::new(0.0, 0.0, -1.0 - k as f64),
                    normal: V3::z(),
                },
            )
        })
        .collect();
    let build = |walls: Vec<Wall>| {
        SimulationBuilder::new(
            common::material(|_| {}),
            common::engine(|_| {}),
            vec![V3::zeros()],
            vec![1e-3],
        )
        .walls(walls)
        .build()
    };
    let err = match build(walls.clone()) {
        Ok(_) => panic!("nine walls must be refused"),
        Err(e) => e.to_string(),
    };
    assert!(
        err.contains("9 walls") && err.contains("at most 8"),
        "{err}"
    );
    assert!(build(walls[..8].to_vec()).is_ok());
}

//! Compaction and the isotropic locked-in stress σ₀, with stress servos on all three vessel walls
//! (step 4 of the genesis procedure, see [`super`]; PFC isotropic stress installation, Potyondy &
//! Cundall 2004, IJRMMS 41:1329, §3.1).
//!
//! - Wall stress σ = F/A [Pa] (compression positive): platen area A = π(D/2)², sleeve area πDH [m²].
//! - Servo ([`crate::engine::walls`]): wall speed v = G·(σ* − σ) [m/s] towards the specimen, G = α·A/(Σkn·Δt), α = [`SERVO_RELAXATION`], |v| at
//!   most [`SERVO_MAX_SPEED_RADII_PER_STEP`]·R̄/Δt; the set point σ* gets integral action every
//!   check, σ* ← clamp(σ* + [`SERVO_INTEGRAL_GAIN`]·(σ_target − σ), 0.5·σ_target, 2·σ_target).
//! - Compaction stress σc = max(σ₀, min([`COMPACTION_STRESS_FACTOR`]·σ₀, 0.01·E*)) [Pa], E* the
//!   contact modulus.
//! - Unloading in [`LOCK_IN_RAMP_STAGES`] = K geometric steps σc·(σ₀/σc)^(k/K), k = 1…K; the
//!   compaction and the last step also require the unbalanced force ratio ≤ [`EQUILIBRIUM_RATIO`].
//!
//! The servo phases run density-scaled at [`GENESIS_TIMESTEP_FACTOR`] × the automatic step after
//! growth.

use super::{CHECK_EVERY, EQUILIBRIUM_RATIO, GENESIS_TIMESTEP_FACTOR, rebuild};
use crate::engine::walls::{Wall, WallMotion, WallShape};
use crate::engine::{Simulation, V3};
use crate::error::Result;
use crate::lab::config::{EngineParams, Material};

/// Step cap of the compaction to σc.
pub const COMPACTION_STEPS: u64 = 12_000;
/// Step cap of the locked-in stress phase (unloading from σc to σ₀ and equilibrium).
pub const LOCK_IN_STEPS: u64 = 12_000;
/// Unloading stages from σc to σ₀ (geometric), the last one with the equilibrium criterion.
pub const LOCK_IN_RAMP_STAGES: u32 = 5;
/// Relative tolerance on each wall stress at the end of a servo phase [-].
pub const STRESS_TOLERANCE: f64 = 0.05;
/// Servo relaxation factor α (wall speed G·Δσ, G = α·A/(Σkn·Δt)) [-].
pub const SERVO_RELAXATION: f64 = 0.2;
/// Integral gain on the servo set points, per check [-] (see the servo phases in the module docs).
pub const SERVO_INTEGRAL_GAIN: f64 = 0.5;
/// Servo speed limit as a fraction of the mean radius per time step [-].
pub const SERVO_MAX_SPEED_RADII_PER_STEP: f64 = 1e-3;
/// Compaction stress σc as a multiple of σ₀ (capped at 1 % of E*, at least σ₀) [-].
pub const COMPACTION_STRESS_FACTOR: f64 = 50.0;

/// The packing after the servo phases: step counts, convergence and the end state of walls and
/// particles.
pub(super) struct Locked {
    /// Compaction stress σc [Pa].
    pub compaction_stress_pa: f64,
    /// Steps of the compaction to σc.
    pub compaction_steps: u64,
    /// The compaction met its tolerances within its step cap.
    pub compaction_converged: bool,
    /// Steps of the locked-in stress phase.
    pub lock_in_steps: u64,
    /// The last unloading step met its stress and equilibrium tolerances.
    pub converged: bool,
    /// Stresses on bottom, top and lateral wall [Pa].
    pub wall_stress_pa: [f64; 3],
    /// Mean unbalanced force ratio [-].
    pub unbalanced: f64,
    /// Bottom platen position [m].
    pub z_bottom: f64,
    /// Top platen position [m].
    pub z_top: f64,
    /// Sleeve radius [m].
    pub r_final: f64,
    /// Time step [s].
    pub dt: f64,
    /// Largest inertial mass scale factor [-].
    pub max_mass_scale: f64,
    /// Particle centres [m].
    pub positions: Vec<V3>,
    /// Particle radii [m].
    pub radii: Vec<f64>,
}

/// Rebuild the grown `sim` with full `radii` [m] under density scaling, compact it to σc and
/// unload it to σ₀ = `s0` [Pa] (see the module docs). `modulus` is E* [Pa], `mean_radius` R̄ [m].
pub(super) fn lock_in(
    sim: Simulation,
    mat: Material,
    params: EngineParams,
    radii: &[f64],
    s0: f64,
    modulus: f64,
    mean_radius: f64,
) -> Result<Locked> {
    let scaled_params = EngineParams {
        timestep: Some(GENESIS_TIMESTEP_FACTOR * sim.dt),
        density_scaling: true,
        ..params
    };
    let mut sim = rebuild(sim, mat, scaled_params, radii.to_vec())?;
    let sc = (COMPACTION_STRESS_FACTOR * s0).min(0.01 * modulus).max(s0);
    let vmax = SERVO_MAX_SPEED_RADII_PER_STEP * mean_radius / sim.dt;
    let (compaction_steps, compaction_converged) = if sc > s0 {
        servo_to(&mut sim, sc, vmax, COMPACTION_STEPS, true)?
    } else {
        (0, true)
    };
    // Unloading in geometric steps σc·(σ0/σc)^(k/K), stress only, then σ0 with equilibrium.
    let mut lock_in_steps = 0;
    for k in 1..LOCK_IN_RAMP_STAGES {
        let t = sc * (s0 / sc).powf(k as f64 / LOCK_IN_RAMP_STAGES as f64);
        let left = LOCK_IN_STEPS.saturating_sub(lock_in_steps);
        lock_in_steps += servo_to(&mut sim, t, vmax, left, false)?.0;
    }
    let left = LOCK_IN_STEPS.saturating_sub(lock_in_steps);
    let (last_steps, converged) = servo_to(&mut sim, s0, vmax, left, true)?;
    lock_in_steps += last_steps;
    let wall_stress_pa = [
        sim.walls[0].stress(),
        sim.walls[1].stress(),
        sim.walls[2].stress(),
    ];
    let unbalanced = sim.unbalanced_force_ratio();
    let z_bottom = plane_z(&sim.walls[0]);
    let z_top = plane_z(&sim.walls[1]);
    let r_final = match sim.walls[2].shape {
        WallShape::Cylinder { radius, .. } => radius,
        WallShape::Plane { .. } => unreachable!("wall 2 is the sleeve"),
    };
    let dt = sim.dt;
    let max_mass_scale = sim.max_mass_scale;
    let Simulation { particles, .. } = sim;
    Ok(Locked {
        compaction_stress_pa: sc,
        compaction_steps,
        compaction_converged,
        lock_in_steps,
        converged,
        wall_stress_pa,
        unbalanced,
        z_bottom,
        z_top,
        r_final,
        dt,
        max_mass_scale,
        positions: particles.position,
        radii: particles.radius,
    })
}

/// Bring every wall stress within [`STRESS_TOLERANCE`] of `target` [Pa] and, if `equilibrium`,
/// the packing to equilibrium (ratio ≤ [`EQUILIBRIUM_RATIO`]), both on two consecutive checks
/// [`CHECK_EVERY`] steps apart, at most `cap` steps. Each wall runs a stress servo whose set point
/// gets integral action from this loop: every check, set point += [`SERVO_INTEGRAL_GAIN`]·(target −
/// measured) (kept within [0.5, 2]·target). A frictionless packing creeps (compacts slowly) at low
/// stress, and the proportional servo then lags the target by a steady few per cent; the integral
/// term removes that lag. Returns (steps, converged); walls are left at rest.
fn servo_to(
    sim: &mut Simulation,
    target: f64,
    vmax: f64,
    cap: u64,
    equilibrium: bool,
) -> Result<(u64, bool)> {
    let mut set_points = vec![target; sim.walls.len()];
    let mut steps = 0;
    let mut good = 0;
    let mut converged = false;
    while steps < cap {
        for (w, &t) in sim.walls.iter_mut().zip(&set_points) {
            w.motion = WallMotion::Servo {
                target_stress_pa: t,
                relaxation: SERVO_RELAXATION,
                max_speed_m_s: vmax,
            };
        }
        crate::lab::interrupt::check()?;
        sim.run(CHECK_EVERY)?;
        steps += CHECK_EVERY;
        let stress_ok = sim
            .walls
            .iter()
            .all(|w| (w.stress() - target).abs() <= STRESS_TOLERANCE * target);
        good = if stress_ok && (!equilibrium || sim.unbalanced_force_ratio() <= EQUILIBRIUM_RATIO) {
            good + 1
        } else {
            0
        };
        if good >= 2 {
            converged = true;
            break;
        }
        for (t, w) in set_points.iter_mut().zip(&sim.walls) {
            if w.contacts > 0 {
                *t = (*t + SERVO_INTEGRAL_GAIN * (target - w.stress()))
                    .clamp(0.5 * target, 2.0 * target);
            }
        }
    }
    for w in &mut sim.walls {
        w.motion = WallMotion::Fixed;
        w.speed = 0.0;
    }
    Ok((steps, converged))
}

/// Plane position along z of wall `k` [m].
fn plane_z(w: &Wall) -> f64 {
    match w.shape {
        WallShape::Plane { point, .. } => point[2],
        WallShape::Cylinder { .. } => unreachable!("walls 0 and 1 are the platens"),
    }
}

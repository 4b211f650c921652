//! Material genesis of cylindrical rock specimens, after PFC practice (Potyondy & Cundall 2004,
//! IJRMMS 41:1329, §3.1 "material genesis"): the seed paper's 25 mm × 50 mm graded (GPM) and
//! homogeneous (HPM) particle models (its §3.2).
//!
//! # Procedure ([`generate`])
//! 1. **Count and draw.** The particle count is N = round((1 − n₀)·V / v̄), with V the vessel volume
//!    π(D/2)²H, n₀ = [`SpecimenConfig::target_porosity`] and v̄ the PSD's mean sphere volume. Radii are
//!    drawn by *stratified inverse-CDF sampling* of the number distribution: the k-th radius is
//!    F⁻¹((k + u_k)/N), u_k uniform in [0, 1) (ChaCha8 seeded by [`SpecimenConfig::seed`]). Each of
//!    the N equal-probability strata gets exactly one radius, so the sample mean differs from the
//!    PSD's number-mean by less than (r_max − r_min)/N (0.0027 mm for 250 particles of the default
//!    PSD), against σ/√N ≈ 0.01 mm for independent draws.
//! 2. **Place.** Random sequential addition (largest first) of non-overlapping spheres at reduced
//!    radii f₀·R inside the vessel, f₀ = min(0.9, (0.25/(1 − n₀))^⅓) (solid fraction 0.25 at f₀,
//!    which random addition fills easily; f₀ ≈ 0.75 at n₀ = 0.40).
//! 3. **Grow** (frictionless, fixed walls: planes z = 0 and z = H, a cylinder of radius D/2). Radii
//!    are raised to f₀ + (1 − f₀)·k/K, k = 1…K = [`GROWTH_STAGES`]. Each stage rebuilds the
//!    [`Simulation`] with the new radii, carrying positions and velocities over, and cycles until the
//!    largest overlap is below [`STAGE_OVERLAP_TOLERANCE`]·R̄ or the mean unbalanced force ratio is
//!    below [`EQUILIBRIUM_RATIO`] (at most [`STEPS_PER_STAGE`] steps); the full-size assembly is then
//!    cycled to the ratio (at most [`RELAX_STEPS`]).
//! 4. **Compact, then lock in σ₀** with stress servos on all three walls ([`WallMotion::Servo`](crate::engine::walls::WallMotion::Servo),
//!    platen area π(D/2)², sleeve area πDH): first to the compaction stress σc = [`COMPACTION_STRESS_FACTOR`]·σ₀
//!    (at most 1 % of E*; σ₀ itself at most 0.2 % of E*), then down to σ₀ = [`SpecimenConfig::locked_in_stress_mpa`] in
//!    [`LOCK_IN_RAMP_STAGES`] geometric steps σc·(σ₀/σc)^(k/K). The compaction and the last
//!    unloading step cycle until every wall stress is within [`STRESS_TOLERANCE`] of its target and
//!    the ratio is below [`EQUILIBRIUM_RATIO`] on two consecutive checks [`CHECK_EVERY`] steps apart
//!    (the intermediate steps need the stresses only; step caps [`COMPACTION_STEPS`],
//!    [`LOCK_IN_STEPS`]; outcome in [`GenesisReport::converged`]). The servo set points get
//!    integral action ([`SERVO_INTEGRAL_GAIN`]): a frictionless packing creeps at low stress and a
//!    purely proportional servo would lag the target by a steady few per cent.
//!    *Why the detour through σc*: the relaxation time of a packing in time steps grows like
//!    √(E*/σ) (E*/σ₀ = 10⁴ here), and frictionless packings near jamming relax slowly; compacting at
//!    σc (E*/σc = 200) is several times faster, and unloading a jammed packing moves particles by a
//!    fraction of the compaction overlaps (≲ 1 % of R). Unloading in steps rather than at once
//!    halves the lock-in cost (less elastic energy released at a time). A loose assembly (n₀ above the jamming porosity) is compacted by the walls; an
//!    over-dense one (n₀ below it) pushes them out. Either way the final porosity is the jamming
//!    porosity of frictionless spheres in this vessel, set mostly by the PSD and by the
//!    vessel-to-particle size ratio (wall layers are looser): **n₀ fixes the particle count, not the
//!    porosity**. Measured with the default PSD: ≈ 0.38 at full size, 0.42–0.44 at scale 0.4.
//! 5. **Floaters** (if [`SpecimenConfig::remove_floaters`]): particles with fewer than
//!    [`SpecimenConfig::min_contacts_floater`] neighbours within the bond gap are removed, repeatedly
//!    (removing one can make a neighbour a floater) until none is left, so every particle of the
//!    specimen ends with at least that many bonds. Wall contacts are not counted (the walls of the
//!    test protocols are not bonded). Floaters are mostly the small "rattlers" of the packing
//!    (1.5 % of the particles of a full-size GPM, 0.2 % of an HPM, ~5 % at scale 0.4), so this
//!    raises the mean radius slightly (reported).
//! 6. **Recentre and bond.** The specimen is shifted so that its axis is x = y = 0 and it spans
//!    z ∈ [0, H] with the final wall positions (recorded as [`Specimen::diameter_m`] and
//!    [`Specimen::height_m`]), reordered spatially ([`Spheres::sort_spatially`](crate::lab::specimen::Spheres::sort_spatially)) and the pairs with
//!    surface gap d − (R₁ + R₂) ≤ [`SpecimenConfig::bond_gap_mm`] are listed as bonds (i < j, the rule
//!    of PFC `contact method bond gap` and of [`BondRule::GapTolerance`](crate::engine::step::BondRule::GapTolerance), evaluated on the final
//!    coordinates, so both give the same set).
//!
//! # Genesis contact model and integration
//! The material's contact modulus E* sets the normal stiffness kn = πr²E*/(R₁+R₂) (and the wall
//! stiffness), as in PFC genesis, so the overlaps left at σ₀ are those the test protocols' contacts
//! see (the locked-in stress survives the rebuild). Friction (particle and wall) is zero, as P&C
//! 2004 prescribe, so particles rearrange into a dense, isotropic packing. With μ = 0 the shear
//! force of the linear law is identically zero whatever ks is, so ks only enters the critical
//! time-step estimate; genesis therefore uses κ* = [`GENESIS_STIFFNESS_RATIO`] (ks ≈ 0) instead of
//! the material's κ*, which would only shorten the step (κ* = 0.2 means ks = 5kn, ~3.5× more steps)
//! without changing any force. Local damping is [`GENESIS_DAMPING`] (PFC default). Growth uses the
//! automatic step (critical estimate × the caller's safety factor); from stage 4 on, **density
//! scaling** (PFC `timestep scale`; allowed because only the static end state is kept) runs at
//! [`GENESIS_TIMESTEP_FACTOR`] × that step, masses raised where needed (recorded in
//! [`GenesisReport::density_scaling`] and [`GenesisReport::max_mass_scale`]); it shortens genesis by
//! ~1.4×. Threads, Verlet skin and safety come from the caller's [`EngineParams`]; the result is
//! bit-identical for any thread count.
//!
//! Porosity is 1 − Σ(4/3)πR³ / (π(D/2)²H) with the final wall positions (overlaps, ~10⁻⁴ R at
//! 0.1 MPa, are not subtracted).

//!
//! # Files
//! | module | what it holds |
//! |---|---|
//! | `psd` | the size distribution [`Psd`] and the drawing of radii (step 1) |
//! | `config` | [`SpecimenConfig`], its validation and the particle count (step 1) |
//! | `placement` | random sequential addition at reduced radii (step 2) |
//! | `growth` | radius expansion and relaxation inside fixed walls (step 3) |
//! | `servo` | compaction and the locked-in stress with wall servos (step 4) |
//! | `floaters` | floater elimination (step 5) |
//! | `bonding` | recentring, bonds and the measured end state (step 6) |
//! | `specimen` | the [`Specimen`] type, its [`GenesisReport`] and its folder format |

mod bonding;
mod config;
mod floaters;
mod growth;
mod placement;
mod psd;
mod servo;
mod specimen;

pub use config::{
    MAX_LOCKED_IN_FRACTION_OF_MODULUS, SpecimenConfig, SpecimenKind, check_locked_in_stress,
};
pub use growth::{GROWTH_STAGES, RELAX_STEPS, STAGE_OVERLAP_TOLERANCE, STEPS_PER_STAGE};
pub use psd::Psd;
pub use servo::{
    COMPACTION_STEPS, COMPACTION_STRESS_FACTOR, LOCK_IN_RAMP_STAGES, LOCK_IN_STEPS,
    SERVO_INTEGRAL_GAIN, SERVO_MAX_SPEED_RADII_PER_STEP, SERVO_RELAXATION, STRESS_TOLERANCE,
};
pub use specimen::{GenesisReport, META_FILE, SPHERES_FILE, Specimen};

use crate::engine::walls::Wall;
use crate::engine::{Simulation, SimulationBuilder, V3};
use crate::error::{Result, invalid};
use crate::lab::config::{EngineParams, Material};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Steps between equilibrium checks.
pub const CHECK_EVERY: u64 = 50;
/// Mean unbalanced force ratio ([`Simulation::unbalanced_force_ratio`], the PFC "mechanical ratio
/// average") regarded as static equilibrium [-]. 2·10⁻² rather than PFC's customary 10⁻² because
/// frictionless packings at E*/σ₀ = 10⁴ creep towards it slowly (measured: 10⁻² costs ~2× the
/// steps); at σ₀ = 0.1 MPa the residual forces are a few mN, ~3·10⁻⁴ of a bond's tensile strength
/// with the default material.
pub const EQUILIBRIUM_RATIO: f64 = 2e-2;
/// Local damping during genesis [-] (PFC default 0.7).
pub const GENESIS_DAMPING: f64 = 0.7;
/// Contact stiffness ratio κ* = kn/ks used during genesis [-] (shear is inactive at μ = 0).
pub const GENESIS_STIFFNESS_RATIO: f64 = 1e6;
/// Density-scaled time step of stages 4 on, as a multiple of the automatic step after growth [-].
pub const GENESIS_TIMESTEP_FACTOR: f64 = 2.0;

/// Build a simulation over `pos`/`radii` with `walls`, carrying velocities.
pub(super) fn build(
    mat: Material,
    params: EngineParams,
    pos: Vec<V3>,
    radii: Vec<f64>,
    vel: Option<Vec<V3>>,
    walls: Vec<Wall>,
) -> Result<Simulation> {
    let mut sim = SimulationBuilder::new(mat, params, pos, radii)
        .walls(walls)
        .build()?;
    if let Some(v) = vel {
        sim.particles.velocity = v;
    }
    Ok(sim)
}

/// Rebuild `sim` with new radii and/or parameters, carrying positions, velocities and walls.
pub(super) fn rebuild(
    sim: Simulation,
    mat: Material,
    params: EngineParams,
    radii: Vec<f64>,
) -> Result<Simulation> {
    let Simulation {
        particles, walls, ..
    } = sim;
    build(
        mat,
        params,
        particles.position,
        radii,
        Some(particles.velocity),
        walls,
    )
}

/// The contact model of genesis: the caller's material, frictionless (particles and walls), with
/// contact stiffness ratio [`GENESIS_STIFFNESS_RATIO`].
fn genesis_material(material: &Material) -> Material {
    Material {
        friction: 0.0,
        wall_friction: 0.0,
        contact_stiffness_ratio: GENESIS_STIFFNESS_RATIO,
        ..*material
    }
}

/// The engine settings of genesis: the caller's threads, skin and safety, with local damping
/// [`GENESIS_DAMPING`], the automatic time step and no density scaling.
fn genesis_params(engine: &EngineParams) -> EngineParams {
    EngineParams {
        local_damping: GENESIS_DAMPING,
        timestep: None,
        density_scaling: false,
        ..*engine
    }
}

/// Generate a specimen (see the module docs for the procedure). `material` supplies the density
/// and the contact modulus (unless `cfg.genesis_modulus_gpa` is set); `engine` the threads,
/// Verlet skin and time-step safety.
pub fn generate(
    cfg: &SpecimenConfig,
    material: &Material,
    engine: &EngineParams,
) -> Result<Specimen> {
    cfg.validate()?;
    check_locked_in_stress(cfg, material.contact_modulus)?;
    let material = &Material {
        contact_modulus: cfg.genesis_modulus_pa(material.contact_modulus),
        ..*material
    };
    let rc = 0.5 * cfg.vessel_diameter_m();
    let h = cfg.vessel_height_m();
    let n = cfg.particle_count();
    if n < 2 {
        return Err(invalid(
            "scale",
            cfg.scale,
            "a vessel holding at least 2 particles; raise scale or the vessel size",
        ));
    }
    // 1.–2. Draw the radii, place them at reduced size.
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let radii = cfg.draw_radii_m(n, &mut rng);
    let drawn_mean = radii.iter().sum::<f64>() / n as f64;
    let f0 = placement::radius_factor(cfg.target_porosity);
    let pos = placement::place_random(&growth::scaled(&radii, f0), rc, h, &mut rng)?;

    // 3. Growth inside fixed walls, then relaxation at full size.
    let mat = genesis_material(material);
    let params = genesis_params(engine);
    let grown = growth::grow(mat, params, pos, &radii, f0, drawn_mean, rc, h)?;

    // 4. Density-scaled servo phases: compaction at σc, then the locked-in stress σ0.
    let s0 = cfg.locked_in_stress_mpa * 1e6;
    let locked = servo::lock_in(
        grown.sim,
        mat,
        params,
        &radii,
        s0,
        material.contact_modulus,
        drawn_mean,
    )?;

    // 5. Floaters: fewer than min_contacts neighbours within the bond gap, removed until none is left.
    let gap = cfg.bond_gap_mm * 1e-3;
    let (pos, rad, removed) = if cfg.remove_floaters && cfg.min_contacts_floater > 0 {
        floaters::remove_floaters(
            locked.positions,
            locked.radii,
            gap,
            cfg.min_contacts_floater,
        )?
    } else {
        (locked.positions, locked.radii, 0)
    };

    // 6. Recentre (the sleeve axis is already x = y = 0), sort spatially, bond.
    let b = bonding::recentre_and_bond(
        pos,
        rad,
        locked.z_bottom,
        locked.z_top,
        locked.r_final,
        gap,
        mat,
        params,
    )?;
    let np = b.spheres.len();
    let report = GenesisReport {
        particles_generated: n,
        floaters_removed: removed,
        drawn_mean_radius_m: drawn_mean,
        mean_radius_m: b.spheres.radii.iter().sum::<f64>() / np as f64,
        initial_radius_factor: f0,
        growth_steps: grown.growth_steps,
        relax_steps: grown.relax_steps,
        compaction_steps: locked.compaction_steps,
        lock_in_steps: locked.lock_in_steps,
        compaction_stress_pa: locked.compaction_stress_pa,
        compaction_converged: locked.compaction_converged,
        timestep_s: locked.dt,
        density_scaling: true,
        max_mass_scale: locked.max_mass_scale,
        genesis_contact_stiffness_ratio: GENESIS_STIFFNESS_RATIO,
        genesis_damping: GENESIS_DAMPING,
        wall_stress_pa: locked.wall_stress_pa,
        final_wall_stress_pa: b.final_wall_stress_pa,
        unbalanced_force_ratio: locked.unbalanced,
        converged: locked.converged,
        contacts_per_particle: 2.0 * b.contacts as f64 / np as f64,
        bonds_per_particle: 2.0 * b.bonds.len() as f64 / np as f64,
    };
    Ok(Specimen {
        kind: cfg.kind,
        spheres: b.spheres,
        bonds: b.bonds,
        porosity: b.porosity,
        target_porosity: cfg.target_porosity,
        diameter_m: 2.0 * locked.r_final,
        height_m: b.height,
        seed: cfg.seed,
        locked_in_stress_pa: s0,
        bond_gap_m: gap,
        config: cfg.clone(),
        report,
    })
}

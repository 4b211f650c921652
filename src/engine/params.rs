//! The validated inputs of a simulation, SI units throughout: the material micro-parameters
//! ([`Material`]) and the engine settings ([`EngineParams`]).
//!
//! The parameters are those of PFC's `linearpbond` contact model (Itasca PFC 6/7 documentation;
//! Potyondy & Cundall 2004, IJRMMS 41:1329); [`crate::engine::assign`] turns them into pair
//! stiffnesses and strengths and [`crate::engine::laws`] holds the equations. The engine trusts
//! every value: the layer that reads a config file checks the ranges and converts the units.

use serde::{Deserialize, Serialize};

/// Micro-parameters of the linear parallel-bond material, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Parallel bonds installed.
    pub bonded: bool,
    /// Particle density ρ [kg/m³].
    pub density: f64,
    /// Effective modulus E* of the linear contact [Pa]: kn = π r² E*/(R1+R2).
    pub contact_modulus: f64,
    /// Normal-to-shear stiffness ratio κ* = kn/ks of the linear contact [-].
    pub contact_stiffness_ratio: f64,
    /// Friction coefficient μ of particle–particle contacts [-].
    pub friction: f64,
    /// Effective modulus Ē* of the parallel bond [Pa]: k̄n = Ē*/(R1+R2).
    pub bond_modulus: f64,
    /// Normal-to-shear stiffness ratio κ̄* = k̄n/k̄s of the parallel bond [-].
    pub bond_stiffness_ratio: f64,
    /// Bond radius multiplier λ̄: R̄ = λ̄·min(R1,R2) [-].
    pub bond_radius_multiplier: f64,
    /// Bond tensile strength σ̄c [Pa].
    pub bond_tensile_strength: f64,
    /// Bond cohesion c̄ [Pa].
    pub bond_cohesion: f64,
    /// Bond friction angle φ̄ [rad].
    pub bond_friction_angle: f64,
    /// Moment-contribution factor β̄ in [0, 1] [-].
    pub moment_contribution_factor: f64,
    /// Bonds resist relative rotation (bending stiffness k̄n·Ī, twisting stiffness k̄s·J̄).
    pub bond_moment_stiffness: bool,
    /// Friction coefficient μ_w of particle–wall contacts [-].
    pub wall_friction: f64,
}

/// Integrator, time-step, neighbour-search and thread settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EngineParams {
    /// Cundall local damping coefficient α in [0, 1) [-].
    pub local_damping: f64,
    /// Safety factor applied to the critical time-step estimate, in (0, 1] [-].
    pub timestep_safety: f64,
    /// Fixed time step [s], if any (otherwise safety × critical estimate; with density scaling,
    /// the target step).
    pub timestep: Option<f64>,
    /// Density (inertial mass) scaling on/off.
    pub density_scaling: bool,
    /// Verlet skin as a fraction of the mean particle radius [-].
    pub verlet_skin_fraction: f64,
    /// Worker threads (resolved: ≥ 1; results do not depend on it).
    pub threads: usize,
}

impl Material {
    /// The default material of a config file (E* = 1 GPa, κ* = 0.2, μ = 0.2, Ē* = 1 GPa,
    /// κ̄* = 0.2, λ̄ = 1, σ̄c = c̄ = 10 MPa, φ̄ = 10°, β̄ = 1, ρ = 2650 kg/m³), for unit tests and
    /// the SIMD speed probe.
    pub(crate) fn reference() -> Self {
        Self {
            bonded: true,
            density: 2650.0,
            contact_modulus: 1.0 * 1e9,
            contact_stiffness_ratio: 0.2,
            friction: 0.2,
            bond_modulus: 1.0 * 1e9,
            bond_stiffness_ratio: 0.2,
            bond_radius_multiplier: 1.0,
            bond_tensile_strength: 10.0 * 1e6,
            bond_cohesion: 10.0 * 1e6,
            bond_friction_angle: 10.0_f64.to_radians(),
            moment_contribution_factor: 1.0,
            bond_moment_stiffness: true,
            wall_friction: 0.0,
        }
    }
}

#[cfg(test)]
impl EngineParams {
    /// The default engine settings of a config file on one thread, for unit tests.
    pub(crate) fn reference() -> Self {
        Self {
            local_damping: 0.7,
            timestep_safety: 0.8,
            timestep: None,
            density_scaling: false,
            verlet_skin_fraction: 0.2,
            threads: 1,
        }
    }
}

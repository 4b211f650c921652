//! Flat per-particle arrays (struct of arrays, as Rapier's solver bodies): spheres with
//! translational and rotational degrees of freedom.
//!
//! Mass m = ρ·(4/3)πR³ [kg]; moment of inertia of a solid sphere I = (2/5)·m·R² [kg·m²].
//! `inv_mass`/`inv_inertia` are the *inertial* values used by the integrator: they differ from
//! 1/m, 1/I only when density scaling is on (see [`crate::engine::timestep`]).

use super::V3;
use serde::{Deserialize, Serialize};

/// Bit flag: translational velocity is prescribed (forces do not change it).
pub const FIX_VELOCITY: u8 = 1;
/// Bit flag: angular velocity is prescribed.
pub const FIX_SPIN: u8 = 2;

/// All particle state, indexed by particle id (0..n).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Centre position [m].
    pub position: Vec<V3>,
    /// Translational velocity at the half step t − Δt/2 [m/s].
    pub velocity: Vec<V3>,
    /// Angular velocity at the half step [rad/s].
    pub angular_velocity: Vec<V3>,
    /// Resultant force at time t [N] (after gather, before damping).
    pub force: Vec<V3>,
    /// Resultant torque at time t [N·m].
    pub torque: Vec<V3>,
    /// Radius [m].
    pub radius: Vec<f64>,
    /// Physical mass [kg].
    pub mass: Vec<f64>,
    /// Physical moment of inertia [kg·m²].
    pub inertia: Vec<f64>,
    /// 1 / inertial mass used by the integrator [1/kg].
    pub inv_mass: Vec<f64>,
    /// 1 / inertial moment of inertia used by the integrator [1/(kg·m²)].
    pub inv_inertia: Vec<f64>,
    /// Fix flags ([`FIX_VELOCITY`], [`FIX_SPIN`]).
    pub fixed: Vec<u8>,
}

impl Particles {
    /// Particles at rest from centres [m] and radii [m] with density ρ [kg/m³].
    pub fn new(positions: &[V3], radii: &[f64], density: f64) -> Self {
        assert_eq!(positions.len(), radii.len());
        let n = positions.len();
        let mass: Vec<f64> = radii
            .iter()
            .map(|&r| density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .collect();
        let inertia: Vec<f64> = mass
            .iter()
            .zip(radii)
            .map(|(&m, &r)| 0.4 * m * r * r)
            .collect();
        Self {
            position: positions.to_vec(),
            velocity: vec![V3::zeros(); n],
            angular_velocity: vec![V3::zeros(); n],
            force: vec![V3::zeros(); n],
            torque: vec![V3::zeros(); n],
            radius: radii.to_vec(),
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            inv_inertia: inertia.iter().map(|i| 1.0 / i).collect(),
            mass,
            inertia,
            fixed: vec![0; n],
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Translational + rotational kinetic energy [J] from the stored (half-step) velocities,
    /// with physical (unscaled) masses.
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|p| {
                0.5 * self.mass[p] * self.velocity[p].norm_squared()
                    + 0.5 * self.inertia[p] * self.angular_velocity[p].norm_squared()
            })
            .sum()
    }

    /// Mean radius [m] (0 for an empty set).
    pub fn mean_radius(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.radius.iter().sum::<f64>() / self.len() as f64
        }
    }
}

//! Parameter assignment (the "Ip2" stage): material pair → contact and bond parameters.
//!
//! Equations (PFC `linear` / `linearpbond` deformability methods, 3D; Itasca PFC 6 docs,
//! `cmlinearpbond`; Potyondy & Cundall 2004), with r = min(R1,R2), L = R1 + R2:
//! - linear contact: kn = π r² E*/L [N/m], ks = kn/κ* [N/m], friction μ;
//!   ball–wall: r = R_ball and L = R_ball (a wall has zero curvature);
//! - parallel bond: R̄ = λ̄ r [m], Ā = πR̄² [m²], Ī = πR̄⁴/4 [m⁴], J̄ = πR̄⁴/2 [m⁴];
//!   k̄n = Ē*/L [Pa/m], k̄s = k̄n/κ̄* [Pa/m]; the law uses the spring constants
//!   k̄nĀ, k̄sĀ [N/m], bending k̄nĪ and twisting k̄sJ̄ [N·m/rad].
//!
//! Per-bond constants (reciprocals included) are computed once here so the hot loop does no
//! division by geometry.

use super::params::Material;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Stiffness and friction of one linear contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactParams {
    /// Normal stiffness [N/m].
    pub kn: f64,
    /// Shear stiffness [N/m].
    pub ks: f64,
    /// Friction coefficient [-].
    pub friction: f64,
    /// Effective radius R̃ = R1R2/(R1+R2) [m] (ball–wall: R_ball), used by the Hertz–Mindlin and
    /// rolling-resistance laws.
    pub effective_radius: f64,
    /// Contact area πr² [m²] (the area in kn), used by the stress-stiffening law.
    pub area: f64,
}

/// Linear contact between two spheres.
#[inline]
pub fn sphere_contact(mat: &Material, ri: f64, rj: f64) -> ContactParams {
    let r = ri.min(rj);
    // One division per pair (shared by kn and R̃).
    let inv_l = 1.0 / (ri + rj);
    let area = PI * r * r;
    let kn = area * mat.contact_modulus * inv_l;
    ContactParams {
        kn,
        // Written as a product so the loop-invariant 1/κ* is hoisted out of the contact loop.
        ks: kn * (1.0 / mat.contact_stiffness_ratio),
        friction: mat.friction,
        effective_radius: ri * rj * inv_l,
        area,
    }
}

/// Linear contact between a sphere and a wall.
#[inline]
pub fn wall_contact(mat: &Material, r: f64) -> ContactParams {
    let kn = PI * r * mat.contact_modulus;
    ContactParams {
        kn,
        ks: kn / mat.contact_stiffness_ratio,
        friction: mat.wall_friction,
        effective_radius: r,
        area: PI * r * r,
    }
}

/// Constants of one parallel bond, precomputed at installation. `repr(C)`: the batched bond stage
/// reads the fields in declaration order as a row of f64 ([`crate::engine::bond_batch`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct BondParams {
    /// Bond radius R̄ [m].
    pub radius: f64,
    /// Cross-section area Ā [m²].
    pub area: f64,
    /// k̄nĀ [N/m].
    pub kn_area: f64,
    /// k̄sĀ [N/m].
    pub ks_area: f64,
    /// Bending stiffness k̄nĪ [N·m/rad].
    pub kn_inertia: f64,
    /// Twisting stiffness k̄sJ̄ [N·m/rad].
    pub ks_polar: f64,
    /// 1/Ā [1/m²].
    pub inv_area: f64,
    /// β̄·R̄/Ī [1/m³] (bending term of σ̄).
    pub beta_r_over_i: f64,
    /// β̄·R̄/J̄ [1/m³] (twisting term of τ̄).
    pub beta_r_over_j: f64,
    /// σ̄c [Pa].
    pub tensile_strength: f64,
    /// c̄ [Pa].
    pub cohesion: f64,
    /// tan φ̄ [-].
    pub tan_friction_angle: f64,
}

/// Parallel bond between spheres of radii `ri`, `rj` [m].
pub fn parallel_bond(mat: &Material, ri: f64, rj: f64) -> BondParams {
    let radius = mat.bond_radius_multiplier * ri.min(rj);
    let area = PI * radius * radius;
    let inertia = 0.25 * PI * radius.powi(4);
    let polar = 2.0 * inertia;
    let kn = mat.bond_modulus / (ri + rj);
    let ks = kn / mat.bond_stiffness_ratio;
    let beta = mat.moment_contribution_factor;
    let moments = if mat.bond_moment_stiffness { 1.0 } else { 0.0 };
    BondParams {
        radius,
        area,
        kn_area: kn * area,
        ks_area: ks * area,
        kn_inertia: moments * kn * inertia,
        ks_polar: moments * ks * polar,
        inv_area: 1.0 / area,
        beta_r_over_i: beta * radius / inertia,
        beta_r_over_j: beta * radius / polar,
        tensile_strength: mat.bond_tensile_strength,
        cohesion: mat.bond_cohesion,
        tan_friction_angle: mat.bond_friction_angle.tan(),
    }
}

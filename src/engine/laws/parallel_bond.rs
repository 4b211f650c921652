//! PFC `linearpbond` parallel bond (Potyondy & Cundall 2004, IJRMMS 41:1329, §2.2; Itasca PFC 6
//! documentation `cmlinearpbond`, functions `pbSMax`/`pbShearStrength`).
//!
//! State per bond (all on particle j, tension positive): normal force F̄n [N], shear force F̄s [N],
//! twisting moment M̄t [N·m] about n, bending moment M̄b [N·m]. Bonds are stress-free at creation.
//! Each step, with Δus = shear part of v_rel·Δt, Δθ = ω_rel·Δt split into twist Δθt = (Δθ·n) and
//! bend Δθb = Δθ − Δθt·n:
//! - F̄n = k̄nĀ·(d − d₀), d₀ the centre distance at creation (the total form of F̄n += k̄nĀ·Δδn,
//!   exact under rigid rotation);
//! - F̄s ← R·F̄s − k̄sĀ·Δus;  M̄t ← M̄t − k̄sJ̄·Δθt;  M̄b ← R·M̄b − k̄nĪ·Δθb
//!   (R: frame rotation of the pair, [`crate::engine::geom::FrameRotation`]).
//!
//! Maximum stresses: σ̄ = F̄n/Ā + β̄|M̄b|R̄/Ī,  τ̄ = |F̄s|/Ā + β̄|M̄t|R̄/J̄ [Pa].
//! Strength: tensile σ̄c; shear τ̄c = c̄ − σ·tan φ̄ with σ = F̄n/Ā (tension positive), σ capped at σ̄c.
//! Failure: σ̄ ≥ σ̄c → tensile break; otherwise τ̄ ≥ τ̄c → shear break. A broken bond transmits
//! nothing from the step it breaks; the linear contact of the pair carries on.

use crate::engine::assign::BondParams;
use crate::engine::geom::{FrameRotation, PairGeom, rotate_with_pair};
use crate::engine::{PairForce, V3};
use serde::{Deserialize, Serialize};

/// How a bond failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BreakMode {
    /// σ̄ reached σ̄c.
    Tensile,
    /// τ̄ reached τ̄c.
    Shear,
}

/// Force/moment history of one bond. `repr(C)`: the batched bond stage reads and writes the
/// fields in declaration order as rows of f64 ([`crate::engine::bond_batch`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct BondState {
    /// F̄n [N], tension positive.
    pub normal_force: f64,
    /// F̄s on j [N].
    pub shear_force: V3,
    /// M̄t on j about n [N·m].
    pub twisting_moment: f64,
    /// M̄b on j [N·m].
    pub bending_moment: V3,
    /// Normal at the previous step.
    pub normal_prev: V3,
    /// Centre distance at creation d₀ [m].
    pub rest_distance: f64,
}

impl BondState {
    /// Stress-free state for a bond created at centre distance `rest_distance` with normal `n`.
    pub fn new(n: V3, rest_distance: f64) -> Self {
        Self {
            normal_force: 0.0,
            shear_force: V3::zeros(),
            twisting_moment: 0.0,
            bending_moment: V3::zeros(),
            normal_prev: n,
            rest_distance,
        }
    }

    /// The peak stresses of the last update, (σ̄, τ̄) [Pa]: σ̄ = F̄n/Ā + β̄R̄|M̄b|/Ī and
    /// τ̄ = |F̄s|/Ā + β̄R̄|M̄t|/J̄ (Potyondy & Cundall 2004, eqs. 9–10), from the stored forces and
    /// moments with the operations of [`update`], so they equal the values it tested bit for bit.
    /// Not stored: recomputing them at a break is cheaper than writing them every step.
    pub fn peak_stresses(&self, p: &BondParams) -> (f64, f64) {
        peak_stresses(
            p,
            self.normal_force,
            &self.shear_force,
            self.twisting_moment,
            &self.bending_moment,
        )
    }

    /// Elastic energy F̄n²/(2k̄nĀ) + |F̄s|²/(2k̄sĀ) + M̄t²/(2k̄sJ̄) + |M̄b|²/(2k̄nĪ) [J].
    pub fn stored_energy(&self, p: &BondParams) -> f64 {
        0.5 * (self.normal_force * self.normal_force / p.kn_area
            + self.shear_force.norm_squared() / p.ks_area
            + self.twisting_moment * self.twisting_moment / p.ks_polar
            + self.bending_moment.norm_squared() / p.kn_inertia)
    }
}

/// Shear strength τ̄c = c̄ − σ tan φ̄ for the average normal stress σ = F̄n/Ā (capped at σ̄c) [Pa].
#[inline]
pub fn shear_strength(p: &BondParams, normal_force: f64) -> f64 {
    let sigma = (normal_force * p.inv_area).min(p.tensile_strength);
    p.cohesion - sigma * p.tan_friction_angle
}

/// (σ̄, τ̄) [Pa] of a bond carrying F̄n, F̄s, M̄t and M̄b ([`BondState::peak_stresses`]).
#[inline(always)]
fn peak_stresses(p: &BondParams, fn_: f64, fs: &V3, mt: f64, mb: &V3) -> (f64, f64) {
    (
        fn_ * p.inv_area + p.beta_r_over_i * mb.norm(),
        fs.norm() * p.inv_area + p.beta_r_over_j * mt.abs(),
    )
}

/// How a bond's normal force depends on its stretch d − d₀ [m], and the factor on its other
/// stiffnesses: the linear bond of this file ([`LinearBond`]) or a stress-dependent one
/// ([`crate::engine::laws::stress_stiffening`]).
pub trait BondResponse {
    /// (F̄n [N], tension positive; factor on k̄sĀ, k̄nĪ and k̄sJ̄ [-]) at stretch `stretch` [m].
    fn normal(&self, p: &BondParams, stretch: f64) -> (f64, f64);
}

/// The linear parallel bond: F̄n = k̄nĀ·(d − d₀), factor 1.
#[derive(Debug, Clone, Copy, Default)]
pub struct LinearBond;

impl BondResponse for LinearBond {
    #[inline(always)]
    fn normal(&self, p: &BondParams, stretch: f64) -> (f64, f64) {
        (p.kn_area * stretch, 1.0)
    }
}

/// Update one linear bond; returns its force (zero if it broke this step) and the break mode,
/// if any.
#[inline(always)]
pub fn update(
    g: &PairGeom,
    p: &BondParams,
    dt: f64,
    s: &mut BondState,
) -> (PairForce, Option<BreakMode>) {
    update_with(g, p, dt, s, &LinearBond)
}

/// Update one bond whose normal response is `r`: the shear force, twisting and bending moments
/// are incremented with k̄sĀ, k̄sJ̄ and k̄nĪ times `r`'s factor (exactly the linear bond for
/// [`LinearBond`], whose factor 1 leaves every product unchanged).
#[inline(always)]
pub fn update_with<R: BondResponse>(
    g: &PairGeom,
    p: &BondParams,
    dt: f64,
    s: &mut BondState,
    r: &R,
) -> (PairForce, Option<BreakMode>) {
    let n = g.normal;
    let rot = FrameRotation::new(&s.normal_prev, &n, g.mean_spin_about_normal * dt);
    let vrel = g.relative_velocity;
    let du_s = (vrel - n * vrel.dot(&n)) * dt;
    let dtheta = g.relative_angular_velocity * dt;
    let dtheta_t = dtheta.dot(&n);
    let dtheta_b = dtheta - n * dtheta_t;

    let (fn_, k) = r.normal(p, g.distance - s.rest_distance);
    let fs = rotate_with_pair(&s.shear_force, &rot) - du_s * (p.ks_area * k);
    let mt = s.twisting_moment - (p.ks_polar * k) * dtheta_t;
    let mb = rotate_with_pair(&s.bending_moment, &rot) - dtheta_b * (p.kn_inertia * k);

    let (sigma_max, tau_max) = peak_stresses(p, fn_, &fs, mt, &mb);
    s.normal_force = fn_;
    s.shear_force = fs;
    s.twisting_moment = mt;
    s.bending_moment = mb;
    s.normal_prev = n;

    let mode = if sigma_max >= p.tensile_strength {
        Some(BreakMode::Tensile)
    } else if tau_max >= shear_strength(p, fn_) {
        Some(BreakMode::Shear)
    } else {
        None
    };
    if mode.is_some() {
        return (PairForce::default(), mode);
    }
    (g.pair_force(fs - n * fn_, n * mt + mb), mode)
}

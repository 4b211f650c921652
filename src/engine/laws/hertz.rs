//! Hertz–Mindlin contact (pressure-dependent stiffness; PFC `hertz` model without damping, Itasca
//! PFC 6 documentation "Hertz Model"; Mindlin & Deresiewicz 1953 in the no-slip simplification).
//!
//! With shear modulus G [Pa], Poisson's ratio ν [-] of the grains, effective radius
//! R̃ = R1R2/(R1+R2) [m] (ball–wall: R_ball) and overlap δ > 0 [m]:
//! - normal force Fn = h_n·δ^{3/2} [N], h_n = 2G√(2R̃) / (3(1−ν)) [N/m^{3/2}];
//!   tangent normal stiffness k_n = dFn/dδ = (3/2)·h_n·√δ [N/m];
//! - shear stiffness k_s = 2·(3G²(1−ν)R̃)^{1/3} / (2−ν) · Fn^{1/3} [N/m], used incrementally
//!   (Fs ← R·Fs − k_s·Δus) with the Coulomb limit μ·Fn, as the linear law.
//!
//! So both stiffnesses grow with the contact force: a packing under higher confinement is stiffer
//! (macro E rising with σ3).
//!
//! Time step: the stiffness estimate ([`HertzMindlin::tangent_stiffness`]) uses the larger of the
//! current overlap and [`ESTIMATE_OVERLAP_FRACTION`]·R̃, so a contact that is just closing does not
//! give an unsafe step once it is loaded.

use crate::engine::PairForce;
use crate::engine::assign::ContactParams;
use crate::engine::geom::PairGeom;
use crate::engine::laws::linear::{ContactState, normal_and_shear_update};
use serde::{Deserialize, Serialize};

/// The overlap (as a fraction of R̃) below which the time-step estimate does not go.
pub const ESTIMATE_OVERLAP_FRACTION: f64 = 0.02;

/// Hertz–Mindlin law parameters (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HertzMindlin {
    /// Grain shear modulus G [Pa].
    pub shear_modulus_pa: f64,
    /// Grain Poisson's ratio ν [-], in [0, 0.5).
    pub poisson_ratio: f64,
}

impl HertzMindlin {
    /// h_n [N/m^{3/2}] for effective radius `r_eff` [m].
    #[inline(always)]
    fn h_n(&self, r_eff: f64) -> f64 {
        2.0 * self.shear_modulus_pa * (2.0 * r_eff).sqrt() / (3.0 * (1.0 - self.poisson_ratio))
    }

    /// Coefficient of Fn^{1/3} in k_s [N^{2/3}/m].
    #[inline(always)]
    fn shear_coefficient(&self, r_eff: f64) -> f64 {
        let g = self.shear_modulus_pa;
        let nu = self.poisson_ratio;
        2.0 * (3.0 * g * g * (1.0 - nu) * r_eff).cbrt() / (2.0 - nu)
    }

    /// Update the contact for one step (friction from `p`; `p.kn`, `p.ks` are not used).
    #[inline]
    pub fn force(
        &self,
        g: &PairGeom,
        p: &ContactParams,
        dt: f64,
        s: &mut ContactState,
    ) -> PairForce {
        let r = p.effective_radius;
        normal_and_shear_update(g, dt, s, p.friction, |overlap| {
            let fn_ = self.h_n(r) * overlap * overlap.sqrt();
            (fn_, self.shear_coefficient(r) * fn_.cbrt())
        })
    }

    /// Current shear stiffness k_s [N/m] at normal force `fn_` [N].
    #[inline]
    pub fn shear_stiffness(&self, p: &ContactParams, fn_: f64) -> f64 {
        self.shear_coefficient(p.effective_radius) * fn_.max(0.0).cbrt()
    }

    /// Tangent (k_n, k_s) [N/m] at `overlap` (floored for the time-step estimate).
    pub fn tangent_stiffness(&self, p: &ContactParams, overlap: f64) -> (f64, f64) {
        let r = p.effective_radius;
        let d = overlap.max(ESTIMATE_OVERLAP_FRACTION * r);
        let fn_ = self.h_n(r) * d * d.sqrt();
        (
            1.5 * self.h_n(r) * d.sqrt(),
            self.shear_coefficient(r) * fn_.cbrt(),
        )
    }

    /// Elastic energy ∫Fn dδ + |Fs|²/(2k_s) = (2/5)·Fn·δ + |Fs|²/(2k_s) [J].
    pub fn stored_energy(&self, p: &ContactParams, s: &ContactState) -> f64 {
        if !s.touching || s.normal_force <= 0.0 {
            return 0.0;
        }
        let r = p.effective_radius;
        let delta = (s.normal_force / self.h_n(r)).powf(2.0 / 3.0);
        let ks = self.shear_coefficient(r) * s.normal_force.cbrt();
        0.4 * s.normal_force * delta + 0.5 * s.shear_force.norm_squared() / ks
    }
}

//! Crack-closure contact: a linear contact whose first δ_c of overlap is soft, as a grain contact
//! across an open microcrack or a partial binder bridge seats before the skeleton carries load
//! (the grain-scale picture of crack closure, Walsh 1965, J. Geophys. Res. 70, 381–389). With the
//! linear law's k_n, k_s ([`crate::engine::assign`]),
//! effective radius R̃ [m], closure overlap δ_c = c·R̃ [m] (c [-]) and open-stiffness ratio α [-]:
//! - normal force Fn(δ) = α·k_n·δ for 0 < δ ≤ δ_c, and α·k_n·δ_c + k_n·(δ − δ_c) beyond [N];
//! - shear stiffness α·k_s while δ ≤ δ_c, k_s beyond, used incrementally with the Coulomb limit
//!   μ·Fn, as the linear law.
//!
//! So a specimen is soft until confinement has closed its contacts: Young's modulus rises with
//! σ3 and the start of a stress–strain curve is concave up. α = 1 is the linear law.
//!
//! Time step: the stiffest branch, (k_n, k_s), whatever the overlap.

use crate::engine::PairForce;
use crate::engine::assign::ContactParams;
use crate::engine::geom::PairGeom;
use crate::engine::laws::linear::{ContactState, normal_and_shear_update};
use serde::{Deserialize, Serialize};

/// Crack-closure law parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CrackClosure {
    /// Closure overlap as a fraction of the effective radius, c = δ_c/R̃ [-].
    pub closure_overlap_ratio: f64,
    /// Stiffness of the open contact ÷ the closed one, α [-], in (0, 1].
    pub open_stiffness_ratio: f64,
}

impl CrackClosure {
    /// δ_c [m] of a contact.
    #[inline(always)]
    fn closure(&self, p: &ContactParams) -> f64 {
        self.closure_overlap_ratio * p.effective_radius
    }

    /// (Fn [N], k_s [N/m]) at overlap δ [m].
    #[inline(always)]
    pub fn normal_force(&self, p: &ContactParams, overlap: f64) -> (f64, f64) {
        let (dc, a) = (self.closure(p), self.open_stiffness_ratio);
        if overlap <= dc {
            (a * p.kn * overlap, a * p.ks)
        } else {
            (a * p.kn * dc + p.kn * (overlap - dc), p.ks)
        }
    }

    /// Update the contact for one step.
    #[inline]
    pub fn force(
        &self,
        g: &PairGeom,
        p: &ContactParams,
        dt: f64,
        s: &mut ContactState,
    ) -> PairForce {
        normal_and_shear_update(g, dt, s, p.friction, |overlap| {
            self.normal_force(p, overlap)
        })
    }

    /// Current shear stiffness k_s [N/m] at normal force `fn_` [N].
    #[inline]
    pub fn shear_stiffness(&self, p: &ContactParams, fn_: f64) -> f64 {
        let a = self.open_stiffness_ratio;
        if fn_ <= a * p.kn * self.closure(p) {
            a * p.ks
        } else {
            p.ks
        }
    }

    /// Elastic energy ∫Fn dδ + |Fs|²/(2k_s) [J], the overlap recovered from Fn.
    pub fn stored_energy(&self, p: &ContactParams, s: &ContactState) -> f64 {
        if !s.touching || s.normal_force <= 0.0 {
            return 0.0;
        }
        let (a, dc, f) = (self.open_stiffness_ratio, self.closure(p), s.normal_force);
        let f_c = a * p.kn * dc;
        let normal = if f <= f_c {
            0.5 * f * f / (a * p.kn)
        } else {
            0.5 * f_c * dc + 0.5 * (f * f - f_c * f_c) / p.kn
        };
        normal + 0.5 * s.shear_force.norm_squared() / self.shear_stiffness(p, f)
    }
}

//! Rolling resistance at particle–particle contacts (PFC `rrlinear` model, Itasca PFC 6
//! documentation "Rolling Resistance Linear Model"; Iwashita & Oda 1998; Ai et al. 2011, "type A").
//!
//! Added to the contact's force law while the spheres overlap, with R̃ = R1R2/(R1+R2) [m]:
//! - rolling stiffness k_r = k_s·R̃² [N·m/rad] (k_s of the contact law);
//! - rolling moment on j: M_r ← R·M_r − k_r·Δθ_b, with Δθ_b the bending (rolling) part of the
//!   relative rotation (ω_j − ω_i)·Δt, i.e. its component in the contact plane, and R the frame
//!   rotation of the pair (as for the shear force);
//! - limit |M_r| ≤ μ_r·R̃·Fn (μ_r: rolling-resistance coefficient [-]); at the limit the moment
//!   keeps its direction (rolling slip).
//!
//! Moment on i: −M_r (equal and opposite; no force). Walls get no rolling resistance.
//! Twisting is not resisted (as PFC's rrlinear).

use crate::engine::PairForce;
use crate::engine::V3;
use crate::engine::assign::ContactParams;
use crate::engine::geom::{FrameRotation, PairGeom, rotate_with_pair};
use crate::engine::laws::ContactAuxState;
use crate::engine::laws::linear::ContactState;
use serde::{Deserialize, Serialize};

/// Rolling-resistance parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RollingResistance {
    /// Rolling-resistance coefficient μ_r [-].
    pub coefficient: f64,
}

impl RollingResistance {
    /// k_r = k_s·R̃² [N·m/rad] for a contact with shear stiffness `ks` [N/m].
    #[inline(always)]
    pub fn stiffness(&self, p: &ContactParams, ks: f64) -> f64 {
        ks * p.effective_radius * p.effective_radius
    }

    /// Update the rolling moment `aux.rolling_moment` of a touching contact (after its force law
    /// ran, so `s.normal_force` is this step's Fn and `ks` the shear stiffness used; `normal_prev`
    /// is the normal before this step) and add it to `out`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn apply(
        &self,
        g: &PairGeom,
        p: &ContactParams,
        ks: f64,
        dt: f64,
        normal_prev: &V3,
        s: &ContactState,
        aux: &mut ContactAuxState,
        out: &mut PairForce,
    ) {
        if !s.touching {
            return;
        }
        let n = g.normal;
        let dtheta = g.relative_angular_velocity * dt;
        let dtheta_b = dtheta - n * dtheta.dot(&n);
        let mut m = if aux.rolling_moment == V3::zeros() {
            V3::zeros()
        } else {
            let rot = FrameRotation::new(normal_prev, &n, g.mean_spin_about_normal * dt);
            rotate_with_pair(&aux.rolling_moment, &rot)
        };
        m -= dtheta_b * self.stiffness(p, ks);
        let limit = self.coefficient * p.effective_radius * s.normal_force;
        let m2 = m.norm_squared();
        if m2 > limit * limit {
            m *= limit / m2.sqrt();
        }
        aux.rolling_moment = m;
        out.torque_on_j += m;
        out.torque_on_i -= m;
    }
}

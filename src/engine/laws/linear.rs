//! PFC `linear` contact model (absolute normal force, incremental shear, Coulomb slip).
//!
//! With overlap δ = R1 + R2 − d > 0 [m] and the parameters of [`crate::engine::assign`]:
//! - normal force Fn = kn·δ [N], compressive, zero when δ ≤ 0 (no tension, reference gap 0);
//! - shear force (on j) Fs ← R·Fs − ks·Δus, with R the frame rotation of the pair
//!   ([`crate::engine::geom::rotate_with_pair`]) and Δus = (v_rel − (v_rel·n)n)·Δt [m];
//! - slip: if |Fs| > μ·Fn then Fs ← μ·Fn·Fs/|Fs|.
//!
//! Force on j: Fn·n + Fs (n from i to j); torques bi × F_i, bj × F_j about the centres.
//! Source: Itasca PFC 6 documentation, "Linear Model" (cmlinear); Cundall & Strack 1979.

use crate::engine::assign::ContactParams;
use crate::engine::geom::{FrameRotation, PairGeom, rotate_with_pair};
use crate::engine::{PairForce, V3};
use serde::{Deserialize, Serialize};

/// History of one contact (also used for particle–wall contacts): 58 bytes of data, 64 with
/// padding, so that with [`crate::engine::contacts::ContactSlot`]'s alignment one contact's
/// history is one cache line. History that only an optional effect needs lives in
/// [`crate::engine::laws::ContactAuxState`] instead.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactState {
    /// Shear force on j [N], in the contact plane.
    pub shear_force: V3,
    /// Normal at the previous step.
    pub normal_prev: V3,
    /// Normal force at the last update [N] (compression positive).
    pub normal_force: f64,
    /// True while the spheres overlap.
    pub touching: bool,
    /// True when the last update hit the Coulomb limit.
    pub sliding: bool,
}

/// The linear contact law (stateless; parameters come from [`ContactParams`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct LinearContact;

impl LinearContact {
    /// Update the contact for one step and return its force and torques.
    #[inline(always)]
    pub fn force(
        &self,
        g: &PairGeom,
        p: &ContactParams,
        dt: f64,
        s: &mut ContactState,
    ) -> PairForce {
        normal_and_shear_update(g, dt, s, p.friction, |overlap| (p.kn * overlap, p.ks))
    }

    /// Elastic energy Fn²/(2kn) + |Fs|²/(2ks) [J].
    #[inline]
    pub fn stored_energy(&self, p: &ContactParams, s: &ContactState) -> f64 {
        if !s.touching {
            return 0.0;
        }
        0.5 * s.normal_force * s.normal_force / p.kn + 0.5 * s.shear_force.norm_squared() / p.ks
    }
}

/// The update shared by the absolute-normal, incremental-shear contact laws (linear, Hertz–Mindlin):
/// `normal(δ)` gives the normal force Fn(δ) [N] and the current shear stiffness ks [N/m]; the shear
/// force is carried with the pair, incremented by −ks·Δus and capped at μ·Fn (Coulomb).
#[inline(always)]
pub(crate) fn normal_and_shear_update(
    g: &PairGeom,
    dt: f64,
    s: &mut ContactState,
    friction: f64,
    normal: impl FnOnce(f64) -> (f64, f64),
) -> PairForce {
    if g.overlap <= 0.0 {
        if s.touching {
            *s = ContactState::default();
        }
        return PairForce::default();
    }
    let n = g.normal;
    if !s.touching {
        s.touching = true;
        s.shear_force = V3::zeros();
        s.normal_prev = n;
    }
    let vrel = g.relative_velocity;
    let du_s = (vrel - n * vrel.dot(&n)) * dt;
    let mut fs = if s.shear_force == V3::zeros() {
        V3::zeros()
    } else {
        let rot = FrameRotation::new(&s.normal_prev, &n, g.mean_spin_about_normal * dt);
        rotate_with_pair(&s.shear_force, &rot)
    };
    let (fn_, ks) = normal(g.overlap);
    fs -= du_s * ks;
    let limit = friction * fn_;
    let fs2 = fs.norm_squared();
    s.sliding = fs2 > limit * limit;
    if s.sliding {
        fs *= limit / fs2.sqrt();
    }
    s.shear_force = fs;
    s.normal_prev = n;
    s.normal_force = fn_;
    g.pair_force(n * fn_ + fs, V3::zeros())
}

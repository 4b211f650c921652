//! Pair geometry and kinematics (the "Ig2" stage): nothing here knows about stiffness or strength.
//!
//! For spheres i, j with centres xi, xj and radii Ri, Rj:
//! - distance d = |xj − xi|, unit normal n = (xj − xi)/d (from i to j) [m, -];
//! - overlap δ = Ri + Rj − d (positive when touching; negative = gap) [m];
//! - contact point xc = xi + n·(d + Ri − Rj)/2: the middle of the overlap or of the gap, as PFC uses
//!   for both the linear part and the parallel bond;
//! - branch vectors bi = xc − xi, bj = xc − xj;
//! - relative velocity of j's material point at xc with respect to i's:
//!   v_rel = (vj + ωj × bj) − (vi + ωi × bi) [m/s];
//! - relative angular velocity ω_rel = ωj − ωi [rad/s] (twist = its component along n, bend = rest);
//! - mean spin about the normal ((ωi + ωj)/2)·n, used to rotate stored shear vectors with the pair.
//!
//! Rigid-body motion of a pair gives v_rel = 0 and ω_rel = 0 exactly (objectivity), so incremental
//! laws see no deformation. Stored tangential vectors are carried with the pair by
//! [`rotate_with_pair`]: an exact rotation taking the previous normal to the current one, then a
//! rotation about the new normal by the mean spin angle (after Potyondy & Cundall 2004 §2.2 and YADE
//! `ScGeom::rotate`, here with a magnitude-preserving rotation instead of a first-order update).

use super::V3;

/// Kinematics of one pair at time t (velocities at t − Δt/2).
#[derive(Debug, Clone, Copy)]
pub struct PairGeom {
    /// Unit normal from i to j.
    pub normal: V3,
    /// Centre distance [m].
    pub distance: f64,
    /// Overlap Ri + Rj − d [m] (negative = gap).
    pub overlap: f64,
    /// xc − xi [m].
    pub branch_i: V3,
    /// xc − xj [m].
    pub branch_j: V3,
    /// Relative velocity at the contact point, j with respect to i [m/s].
    pub relative_velocity: V3,
    /// ωj − ωi [rad/s].
    pub relative_angular_velocity: V3,
    /// ((ωi + ωj)/2)·n [rad/s].
    pub mean_spin_about_normal: f64,
}

/// Compute [`PairGeom`] for two spheres. `delta = xj − xi` must be non-zero.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn pair_geom(
    delta: V3,
    distance: f64,
    ri: f64,
    rj: f64,
    vi: &V3,
    vj: &V3,
    wi: &V3,
    wj: &V3,
) -> PairGeom {
    let normal = delta * (1.0 / distance);
    let overlap = ri + rj - distance;
    let a = 0.5 * (distance + ri - rj);
    let branch_i = normal * a;
    let branch_j = branch_i - delta;
    let relative_velocity = (vj + wj.cross(&branch_j)) - (vi + wi.cross(&branch_i));
    PairGeom {
        normal,
        distance,
        overlap,
        branch_i,
        branch_j,
        relative_velocity,
        relative_angular_velocity: wj - wi,
        mean_spin_about_normal: 0.5 * (wi + wj).dot(&normal),
    }
}

/// Rotation carrying a pair's stored tangential vectors from the previous frame to the current one:
/// the rotation by the vector θ = n_old × n_new + φ·n_new, i.e. the minimal rotation taking the old
/// normal to the new one combined with the twist φ [rad] of the pair about its normal (mean spin ×
/// Δt). Rodrigues' formula without normalising the axis,
///   v' = v + f₁·(θ × v) + f₂·(θ × (θ × v)),  f₁ = sin|θ|/|θ|,  f₂ = (1 − cos|θ|)/|θ|²,
/// preserves |v| exactly; f₁, f₂ come from their Taylor series for the tiny angles of a DEM step.
/// (Using sin|θ| = |n_old × n_new| as the angle of the minimal rotation is exact to O(|θ|³) per
/// step, below round-off for |θ| < 1e-5.) Built once per pair and step, applied to each vector.
#[derive(Debug, Clone, Copy)]
pub struct FrameRotation {
    theta: V3,
    f1: f64,
    f2: f64,
    n_new: V3,
}

impl FrameRotation {
    /// Build the rotation (no trigonometric calls for the small angles of a DEM step).
    #[inline(always)]
    pub fn new(n_old: &V3, n_new: &V3, twist_angle: f64) -> Self {
        let theta = n_old.cross(n_new) + n_new * twist_angle;
        let t2 = theta.norm_squared();
        let (f1, f2) = if t2 < 1e-8 {
            // Truncation error below |θ|⁴/5040 ≈ 2e-20 relative for |θ| < 1e-4.
            const S3: f64 = 1.0 / 6.0;
            const S5: f64 = 1.0 / 120.0;
            const C2: f64 = 1.0 / 24.0;
            const C4: f64 = 1.0 / 720.0;
            (1.0 - t2 * S3 + t2 * t2 * S5, 0.5 - t2 * C2 + t2 * t2 * C4)
        } else {
            let t = t2.sqrt();
            let (s, c) = t.sin_cos();
            (s / t, (1.0 - c) / t2)
        };
        Self {
            theta,
            f1,
            f2,
            n_new: *n_new,
        }
    }
}

/// Rotate a stored tangential vector with the pair ([`FrameRotation`]) and remove any round-off
/// component along the new normal, so the result lies in the new contact plane.
#[inline(always)]
pub fn rotate_with_pair(v: &V3, rot: &FrameRotation) -> V3 {
    let tv = rot.theta.cross(v);
    let w = v + tv * rot.f1 + rot.theta.cross(&tv) * rot.f2;
    let n = &rot.n_new;
    w - n * n.dot(&w)
}

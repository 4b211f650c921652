//! Pair geometry and kinematics (the "Ig2" stage): nothing here knows about stiffness or strength.
//!
//! For spheres i, j with centres xi, xj and radii Ri, Rj:
//! - distance d = |xj − xi|, unit normal n = (xj − xi)/d (from i to j) [m, -];
//! - overlap δ = Ri + Rj − d (positive when touching; negative = gap) [m];
//! - contact point xc = xi + n·(d + Ri − Rj)/2: the middle of the overlap or of the gap, as PFC uses
//!   for both the linear part and the parallel bond;
//! - branch vectors bi = xc − xi = aᵢ·n, bj = xc − xj = aⱼ·n with the signed arms
//!   aᵢ = (d + Ri − Rj)/2 and aⱼ = aᵢ − d [m] (both along n, so only the two scalars are kept);
//! - relative velocity of j's material point at xc with respect to i's:
//!   v_rel = (vj + ωj × bj) − (vi + ωi × bi) = (vj − vi) + (aⱼ·ωj − aᵢ·ωi) × n [m/s]
//!   (one cross product);
//! - relative angular velocity ω_rel = ωj − ωi [rad/s] (twist = its component along n, bend = rest);
//! - mean spin about the normal ((ωi + ωj)/2)·n, used to rotate stored shear vectors with the pair.
//!
//! Rigid-body motion of a pair gives v_rel = 0 and ω_rel = 0 exactly (objectivity), so incremental
//! laws see no deformation. Stored tangential vectors are carried with the pair by
//! [`rotate_with_pair`]: an exact rotation taking the previous normal to the current one, then a
//! rotation about the new normal by the mean spin angle (after Potyondy & Cundall 2004 §2.2 and YADE
//! `ScGeom::rotate`, here with a magnitude-preserving rotation instead of a first-order update).

use super::{PairForce, V3};

/// Kinematics of one pair at time t (velocities at t − Δt/2).
#[derive(Debug, Clone, Copy)]
pub struct PairGeom {
    /// Unit normal from i to j.
    pub normal: V3,
    /// Centre distance [m].
    pub distance: f64,
    /// Overlap Ri + Rj − d [m] (negative = gap).
    pub overlap: f64,
    /// Arm aᵢ of i: xc − xi = aᵢ·n [m].
    pub arm_i: f64,
    /// Arm aⱼ of j: xc − xj = aⱼ·n [m] (negative for a sphere pair: j lies beyond xc).
    pub arm_j: f64,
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
    let arm_i = 0.5 * (distance + ri - rj);
    let arm_j = arm_i - distance;
    let relative_velocity = (vj - vi) + (wj * arm_j - wi * arm_i).cross(&normal);
    PairGeom {
        normal,
        distance,
        overlap,
        arm_i,
        arm_j,
        relative_velocity,
        relative_angular_velocity: wj - wi,
        mean_spin_about_normal: 0.5 * (wi + wj).dot(&normal),
    }
}

impl PairGeom {
    /// Branch vector bi = xc − xi [m].
    pub fn branch_i(&self) -> V3 {
        self.normal * self.arm_i
    }

    /// Branch vector bj = xc − xj [m].
    pub fn branch_j(&self) -> V3 {
        self.normal * self.arm_j
    }

    /// The pair's output for force `force_on_j` [N] acting at the contact point plus a couple
    /// `couple_on_j` [N·m] on j (and −couple on i): torques bi × (−f) − m and bj × f + m, computed
    /// as −aᵢ·(n × f) − m and aⱼ·(n × f) + m (one cross product).
    #[inline(always)]
    pub fn pair_force(&self, force_on_j: V3, couple_on_j: V3) -> PairForce {
        let n_cross_f = self.normal.cross(&force_on_j);
        PairForce {
            force_on_j,
            torque_on_i: -(n_cross_f * self.arm_i) - couple_on_j,
            torque_on_j: n_cross_f * self.arm_j + couple_on_j,
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-cross-product forms equal the textbook branch-vector forms
    /// v_rel = (vj + ωj × bj) − (vi + ωi × bi), τi = bi × (−f) − m, τj = bj × f + m.
    #[test]
    fn arm_forms_equal_branch_vector_forms() {
        let (xi, xj) = (V3::new(0.1, -0.2, 0.3), V3::new(1.2, 0.4, -0.1));
        let (ri, rj) = (0.7, 0.5);
        let (vi, vj) = (V3::new(0.3, 0.1, -0.2), V3::new(-0.4, 0.2, 0.5));
        let (wi, wj) = (V3::new(2.0, -1.0, 0.5), V3::new(-0.3, 0.8, 1.1));
        let delta = xj - xi;
        let g = pair_geom(delta, delta.norm(), ri, rj, &vi, &vj, &wi, &wj);
        let xc = xi + g.normal * (0.5 * (g.distance + ri - rj));
        let (bi, bj) = (xc - xi, xc - xj);
        let v_rel = (vj + wj.cross(&bj)) - (vi + wi.cross(&bi));
        assert!((g.relative_velocity - v_rel).norm() <= 1e-14 * v_rel.norm());
        assert!((g.branch_i() - bi).norm() <= 1e-15);
        assert!((g.branch_j() - bj).norm() <= 1e-15);
        let (f, m) = (V3::new(3.0, -2.0, 1.0), V3::new(0.2, 0.1, -0.4));
        let out = g.pair_force(f, m);
        let (ti, tj) = (bi.cross(&(-f)) - m, bj.cross(&f) + m);
        assert!((out.torque_on_i - ti).norm() <= 1e-14 * ti.norm());
        assert!((out.torque_on_j - tj).norm() <= 1e-14 * tj.norm());
        assert_eq!(out.force_on_j, f);
    }
}

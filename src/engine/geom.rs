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
    /// Contact point [m].
    pub contact_point: V3,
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
    xi: &V3,
    ri: f64,
    rj: f64,
    vi: &V3,
    vj: &V3,
    wi: &V3,
    wj: &V3,
) -> PairGeom {
    let normal = delta / distance;
    let overlap = ri + rj - distance;
    let a = 0.5 * (distance + ri - rj);
    let branch_i = normal * a;
    let branch_j = branch_i - delta;
    let contact_point = xi + branch_i;
    let relative_velocity = (vj + wj.cross(&branch_j)) - (vi + wi.cross(&branch_i));
    PairGeom {
        normal,
        distance,
        overlap,
        contact_point,
        branch_i,
        branch_j,
        relative_velocity,
        relative_angular_velocity: wj - wi,
        mean_spin_about_normal: 0.5 * (wi + wj).dot(&normal),
    }
}

/// Rotation carrying a pair's stored tangential vectors from the previous frame to the current one:
/// the minimal rotation taking `n_old` to `n_new`, followed by a rotation by `twist_angle` [rad]
/// about `n_new`. Built once per pair and step, applied to each stored vector.
#[derive(Debug, Clone, Copy)]
pub struct FrameRotation {
    axis: V3,
    cos: f64,
    inv_one_plus_cos: f64,
    n_new: V3,
    twist_cos: f64,
    twist_sin: f64,
}

impl FrameRotation {
    /// Build the rotation (no trigonometric calls for the small angles of a DEM step).
    #[inline(always)]
    pub fn new(n_old: &V3, n_new: &V3, twist_angle: f64) -> Self {
        let axis = n_old.cross(n_new);
        let cos = n_old.dot(n_new);
        let t2 = twist_angle * twist_angle;
        let (twist_sin, twist_cos) = if t2 < 1e-6 {
            // Taylor series; truncation error < θ⁷/5040 relative, below 1e-19 for θ < 1e-3.
            const S3: f64 = 1.0 / 6.0;
            const S5: f64 = 1.0 / 120.0;
            const C4: f64 = 1.0 / 24.0;
            (
                twist_angle * (1.0 - t2 * S3 + t2 * t2 * S5),
                1.0 - 0.5 * t2 + t2 * t2 * C4,
            )
        } else {
            twist_angle.sin_cos()
        };
        // A flipped normal (cos ≈ −1) never happens for a physical pair; it maps to a reflection.
        let inv_one_plus_cos = if cos > -0.999_999 {
            1.0 / (1.0 + cos)
        } else {
            0.0
        };
        Self {
            axis,
            cos,
            inv_one_plus_cos,
            n_new: *n_new,
            twist_cos,
            twist_sin,
        }
    }
}

/// Rotate a stored tangential vector with the pair: Rodrigues' formula for the minimal rotation,
/// written without normalising the axis (v' = c·v + a×v + (a·v)/(1 + c)·a with a = n_old × n_new,
/// c = n_old·n_new), removal of any round-off component along the new normal, then the twist
/// w·cos θ + (n × w)·sin θ about the new normal. The result lies in the new contact plane.
#[inline(always)]
pub fn rotate_with_pair(v: &V3, rot: &FrameRotation) -> V3 {
    let a = &rot.axis;
    let w = if rot.inv_one_plus_cos != 0.0 {
        v * rot.cos + a.cross(v) + a * (a.dot(v) * rot.inv_one_plus_cos)
    } else {
        -v
    };
    let n = &rot.n_new;
    let w = w - n * n.dot(&w);
    w * rot.twist_cos + n.cross(&w) * rot.twist_sin
}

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
/// about `n_new`.
#[derive(Debug, Clone, Copy)]
pub struct FrameRotation {
    axis: V3,
    cos: f64,
    n_new: V3,
    twist_cos: f64,
    twist_sin: f64,
}

impl FrameRotation {
    /// Build the rotation (no trigonometric calls for the small angles of a DEM step).
    #[inline]
    pub fn new(n_old: &V3, n_new: &V3, twist_angle: f64) -> Self {
        let axis = n_old.cross(n_new);
        let cos = n_old.dot(n_new);
        let t2 = twist_angle * twist_angle;
        let (twist_sin, twist_cos) = if t2 < 1e-6 {
            // Taylor series; truncation error < θ⁵/120 ≈ 1e-17 relative at θ = 1e-3.
            (
                twist_angle * (1.0 - t2 / 6.0 * (1.0 - t2 / 20.0)),
                1.0 - 0.5 * t2 * (1.0 - t2 / 12.0),
            )
        } else {
            twist_angle.sin_cos()
        };
        Self {
            axis,
            cos,
            n_new: *n_new,
            twist_cos,
            twist_sin,
        }
    }

    /// Rotate `v`. Rodrigues' formula written without normalising the axis:
    /// v' = c·v + a×v + (a·v)/(1 + c)·a, with a = n_old × n_new, c = n_old·n_new.
    #[inline]
    pub fn apply(&self, v: &V3) -> V3 {
        let a = &self.axis;
        let w = if self.cos > -0.999_999 {
            v * self.cos + a.cross(v) + a * (a.dot(v) / (1.0 + self.cos))
        } else {
            // Normal flipped (never happens for a physical contact): reflect through the plane.
            -v
        };
        let n = &self.n_new;
        let along = n * n.dot(&w);
        let perp = w - along;
        along + perp * self.twist_cos + n.cross(&perp) * self.twist_sin
    }
}

/// Rotate a stored tangential vector with the pair and remove any round-off component along the
/// new normal.
#[inline]
pub fn rotate_with_pair(v: &V3, rot: &FrameRotation, n_new: &V3) -> V3 {
    let w = rot.apply(v);
    w - n_new * n_new.dot(&w)
}

//! The eight-lane linear contact law: gathering eight pairs' kinematics from the particle arrays
//! ([`ParticleSource`], [`PairLanes`]), their relative motion ([`pair_kinematics`]), the rotation
//! of the shear history into the new contact frame ([`FrameRotationLanes`]) and the law itself
//! ([`linear_kernel`]).
//!
//! These are deliberate lane-wise twins of the scalar code — [`crate::engine::geom::pair_geom`],
//! [`crate::engine::geom::FrameRotation`], [`crate::engine::assign::sphere_contact`] and
//! `crate::engine::laws::linear::normal_and_shear_update` (equations there) — operation for
//! operation, in the same order. The bit-identity tests
//! `contact_batch::tests::batched_linear_contacts_equal_the_per_pair_law_bit_for_bit` and
//! `bond_batch::tests::batched_parallel_bonds_equal_the_per_bond_law_bit_for_bit` (which shares the
//! kinematics and frame rotation) guard them: a change to one twin must be made to the other.

use super::LinearConstants;
use crate::engine::V3;
use crate::engine::lanes::{LANES, Lanes, V3Lanes};
use crate::engine::particles::Particles;
use std::f64::consts::PI;

/// Kinematics of eight pairs (i, j), one per lane, gathered from the particle arrays (SI units);
/// the input both batched laws share.
#[derive(Debug, Clone, Copy)]
pub struct PairLanes<L> {
    /// Centre of i [m].
    pub xi: V3Lanes<L>,
    /// Centre of j [m].
    pub xj: V3Lanes<L>,
    /// Velocity of i [m/s].
    pub vi: V3Lanes<L>,
    /// Velocity of j [m/s].
    pub vj: V3Lanes<L>,
    /// Angular velocity of i [rad/s].
    pub wi: V3Lanes<L>,
    /// Angular velocity of j [rad/s].
    pub wj: V3Lanes<L>,
    /// Radius of i [m].
    pub ri: L,
    /// Radius of j [m].
    pub rj: L,
}

/// Lane indices of eight pairs into the particle arrays (`3·i` for the 3-vectors, `i` for the
/// radii), each checked against the particle count when set.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PairIndex {
    pub(super) i3: [i32; LANES],
    pub(super) j3: [i32; LANES],
    pub(super) i1: [i32; LANES],
    pub(super) j1: [i32; LANES],
    /// The largest particle index of any lane (0 when none is set: the default lanes hold
    /// particle 0).
    pub(super) top: u32,
}

/// The particle arrays as flat f64 pointers for lane gathers; built once per chunk, after checking
/// that all arrays have the same length and that 32-bit lane indices reach every entry.
pub(crate) struct ParticleSource<'a> {
    pos: *const f64,
    vel: *const f64,
    spin: *const f64,
    radius: *const f64,
    pub(super) n: usize,
    _particles: std::marker::PhantomData<&'a Particles>,
}

impl<'a> ParticleSource<'a> {
    #[inline(always)]
    pub(crate) fn new(p: &'a Particles) -> Self {
        let n = p.len();
        assert!(
            n * 3 <= i32::MAX as usize,
            "particle arrays too long for 32-bit lane indices"
        );
        assert!(
            p.velocity.len() == n && p.angular_velocity.len() == n && p.radius.len() == n,
            "particle arrays of different lengths"
        );
        let flat = |v: &[V3]| v.as_ptr().cast::<f64>();
        Self {
            pos: flat(&p.position),
            vel: flat(&p.velocity),
            spin: flat(&p.angular_velocity),
            radius: p.radius.as_ptr(),
            n,
            _particles: std::marker::PhantomData,
        }
    }

    /// Put pair (i, j) in lane l of `idx`; panics if i or j is not a particle.
    #[inline(always)]
    pub(crate) fn set(&self, idx: &mut PairIndex, l: usize, i: u32, j: u32) {
        assert!(
            (i as usize) < self.n && (j as usize) < self.n,
            "pair ({i}, {j}) outside the particle arrays"
        );
        (idx.i1[l], idx.j1[l]) = (i as i32, j as i32);
        (idx.i3[l], idx.j3[l]) = (3 * i as i32, 3 * j as i32);
        idx.top = idx.top.max(i).max(j);
    }

    /// The lane indices of eight pairs (i, j), lane l from `pairs[l]`; panics if one is not a pair
    /// of particles.
    #[inline(always)]
    pub(crate) fn index_of(&self, pairs: &[[u32; 2]; LANES]) -> PairIndex {
        let top = pairs.iter().fold(0, |m, &[i, j]| m.max(i).max(j));
        assert!((top as usize) < self.n, "pair outside the particle arrays");
        let mut idx = PairIndex {
            top,
            ..Default::default()
        };
        for (l, &[i, j]) in pairs.iter().enumerate() {
            (idx.i1[l], idx.j1[l]) = (i as i32, j as i32);
            (idx.i3[l], idx.j3[l]) = (3 * i as i32, 3 * j as i32);
        }
        idx
    }

    /// Whether the 3-vectors of `idx` can be read as whole rows: a whole-row load reads the
    /// 3-vector and the next particle's first component, so only when no lane holds the last
    /// particle.
    #[inline(always)]
    fn wide<L: Lanes>(&self, idx: &PairIndex) -> bool {
        L::WHOLE_ROWS && (idx.top as usize) + 1 < self.n
    }

    /// Bit l set when lane l's pair overlaps: d² < (Ri + Rj)², with d = xj − xi and d² summed as
    /// nalgebra sums it (the test of the overlap pass, `overlap_pass_scalar`).
    #[inline(always)]
    pub(super) fn overlapping<L: Lanes>(&self, idx: &PairIndex) -> u8 {
        assert!(self.n > 0, "no particles to gather from");
        let wide = self.wide::<L>(idx);
        // SAFETY: as in `gather`.
        unsafe {
            let d = v3_rows::<L>(self.pos, &idx.j3, wide) - v3_rows::<L>(self.pos, &idx.i3, wide);
            let rsum = L::gather(self.radius, &idx.i1) + L::gather(self.radius, &idx.j1);
            L::lt(d.norm_squared(), rsum * rsum)
        }
    }

    /// Gather the kinematics of the eight pairs of `idx`.
    #[inline(always)]
    pub(crate) fn gather<L: Lanes>(&self, idx: &PairIndex) -> PairLanes<L> {
        // An index only holds values checked by `set`, or the default 0, which is a particle
        // whenever there is one.
        assert!(self.n > 0, "no particles to gather from");
        let wide = self.wide::<L>(idx);
        // SAFETY: every index is below `n` (above), and the arrays hold n V3s and n radii; with
        // `wide`, every index is below n − 1, so four f64 from 3·index are inside the array.
        unsafe {
            PairLanes {
                xi: v3_rows(self.pos, &idx.i3, wide),
                xj: v3_rows(self.pos, &idx.j3, wide),
                vi: v3_rows(self.vel, &idx.i3, wide),
                vj: v3_rows(self.vel, &idx.j3, wide),
                wi: v3_rows(self.spin, &idx.i3, wide),
                wj: v3_rows(self.spin, &idx.j3, wide),
                ri: L::gather(self.radius, &idx.i1),
                rj: L::gather(self.radius, &idx.j1),
            }
        }
    }
}

/// The 3-vectors at `base.add(at[l])`: whole rows of four f64 when `wide`, else three gathers.
/// (A function with `inline(always)`, not a closure: a closure is not always inlined, and the SIMD
/// intrinsics in its body would then be calls.)
///
/// # Safety
/// As [`V3Lanes::gather`]; with `wide`, four f64 from each index must be readable.
#[inline(always)]
unsafe fn v3_rows<L: Lanes>(base: *const f64, at: &[i32; LANES], wide: bool) -> V3Lanes<L> {
    // SAFETY: the caller's contract.
    unsafe {
        if wide {
            let [x, y, z, _] = L::gather_rows::<4>(base, at);
            V3Lanes { x, y, z }
        } else {
            V3Lanes::gather(base, at)
        }
    }
}

/// Inputs of eight contacts (one per lane), SI units.
#[derive(Debug, Clone, Copy)]
pub struct LinearLanes<L> {
    /// Kinematics of the pairs.
    pub pair: PairLanes<L>,
    /// Stored shear force on j [N].
    pub shear: V3Lanes<L>,
    /// Stored previous normal.
    pub normal_prev: V3Lanes<L>,
    /// Bit l set when lane l's pair was already touching.
    pub touching: u8,
}

/// Results for eight pairs.
#[derive(Debug, Clone, Copy)]
pub struct LinearLanesOut<L> {
    /// Force on j [N].
    pub force_on_j: V3Lanes<L>,
    /// Torque on i [N·m].
    pub torque_on_i: V3Lanes<L>,
    /// Torque on j [N·m].
    pub torque_on_j: V3Lanes<L>,
    /// New shear force on j [N] (the history).
    pub shear: V3Lanes<L>,
    /// Current normal (the next step's previous normal).
    pub normal: V3Lanes<L>,
    /// Normal force [N].
    pub normal_force: L,
    /// Bit l set when lane l hit the Coulomb limit.
    pub sliding: u8,
    /// Bit l set when lane l's rounded overlap is not positive (the per-pair code must handle it).
    pub not_overlapping: u8,
}

/// [`crate::engine::geom::PairGeom`] for eight pairs (the fields the batched laws use).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairGeomLanes<L> {
    pub normal: V3Lanes<L>,
    pub distance: L,
    pub arm_i: L,
    pub arm_j: L,
    pub vrel: V3Lanes<L>,
    pub spin: L,
}

/// [`crate::engine::geom::pair_geom`], lane by lane, with d = √(0 + |xj − xi|²).
#[inline(always)]
pub(crate) fn pair_kinematics<L: Lanes>(b: &PairLanes<L>) -> PairGeomLanes<L> {
    let PairLanes {
        xi,
        xj,
        vi,
        vj,
        wi,
        wj,
        ri,
        rj,
    } = *b;
    let half = L::splat(0.5);
    let delta = xj - xi;
    let distance = delta.norm();
    let normal = delta.scale(L::splat(1.0) / distance);
    let arm_i = half * (distance + ri - rj);
    let arm_j = arm_i - distance;
    PairGeomLanes {
        normal,
        distance,
        arm_i,
        arm_j,
        vrel: (vj - vi) + (wj.scale(arm_j) - wi.scale(arm_i)).cross(normal),
        spin: half * (wi + wj).dot(normal),
    }
}

/// [`crate::engine::geom::FrameRotation`] for eight pairs: the Taylor factors in the lanes, and
/// `sin_cos` per lane for the rare lanes beyond the Taylor range (|θ|² ≥ 1e-8).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FrameRotationLanes<L> {
    theta: V3Lanes<L>,
    f1: L,
    f2: L,
    n_new: V3Lanes<L>,
}

impl<L: Lanes> FrameRotationLanes<L> {
    #[inline(always)]
    pub(crate) fn new(n_old: V3Lanes<L>, n_new: V3Lanes<L>, twist_angle: L) -> Self {
        let theta = n_old.cross(n_new) + n_new.scale(twist_angle);
        let t2 = theta.norm_squared();
        let t4 = t2 * t2;
        let mut f1 = L::splat(1.0) - t2 * L::splat(1.0 / 6.0) + t4 * L::splat(1.0 / 120.0);
        let mut f2 = L::splat(0.5) - t2 * L::splat(1.0 / 24.0) + t4 * L::splat(1.0 / 720.0);
        let small = L::lt(t2, L::splat(1e-8));
        if small != u8::MAX {
            let (mut t2a, mut f1a, mut f2a) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
            t2.store(&mut t2a);
            f1.store(&mut f1a);
            f2.store(&mut f2a);
            for l in (0..LANES).filter(|l| small >> l & 1 == 0) {
                let t = t2a[l].sqrt();
                let (s, co) = t.sin_cos();
                f1a[l] = s / t;
                f2a[l] = (1.0 - co) / t2a[l];
            }
            f1 = L::load(&f1a);
            f2 = L::load(&f2a);
        }
        Self {
            theta,
            f1,
            f2,
            n_new,
        }
    }

    /// [`crate::engine::geom::rotate_with_pair`], lane by lane.
    #[inline(always)]
    pub(crate) fn rotate(&self, v: V3Lanes<L>) -> V3Lanes<L> {
        let tv = self.theta.cross(v);
        let w = v + tv.scale(self.f1) + self.theta.cross(tv).scale(self.f2);
        w - self.n_new.scale(self.n_new.dot(w))
    }
}

/// The linear law for eight pairs (module documentation).
#[inline(always)]
pub fn linear_kernel<L: Lanes>(b: &LinearLanes<L>, c: &LinearConstants) -> LinearLanesOut<L> {
    let (ri, rj) = (b.pair.ri, b.pair.rj);
    let zero = V3Lanes::<L>::zeros();

    // pair_geom
    let g = pair_kinematics(&b.pair);
    let (n, distance, arm_i, arm_j, vrel) = (g.normal, g.distance, g.arm_i, g.arm_j, g.vrel);
    let rsum = ri + rj;
    let overlap = rsum - distance;

    // sphere_contact
    let r = ri.min(rj);
    let inv_l = L::splat(1.0) / rsum;
    let kn = L::splat(PI) * r * r * L::splat(c.contact_modulus) * inv_l;
    let ks = kn * L::splat(c.inv_stiffness_ratio);

    // normal_and_shear_update
    let touching = b.touching;
    let shear = V3Lanes::select(touching, b.shear, zero);
    let n_prev = V3Lanes::select(touching, b.normal_prev, n);
    let dt = L::splat(c.dt);
    let du_s = (vrel - n.scale(vrel.dot(n))).scale(dt);

    let rot = FrameRotationLanes::new(n_prev, n, g.spin * dt);
    let rotated = rot.rotate(shear);
    let mut fs = V3Lanes::select(shear.eq(zero), zero, rotated);

    let fn_ = kn * overlap;
    fs = fs - du_s.scale(ks);
    let limit = L::splat(c.friction) * fn_;
    let fs2 = fs.norm_squared();
    let sliding = L::lt(limit * limit, fs2);
    fs = V3Lanes::select(sliding, fs.scale(limit / fs2.sqrt()), fs);

    // PairForce::pair_force with a zero couple
    let force = n.scale(fn_) + fs;
    let n_cross_f = n.cross(force);
    LinearLanesOut {
        force_on_j: force,
        torque_on_i: -n_cross_f.scale(arm_i) - zero,
        torque_on_j: n_cross_f.scale(arm_j) + zero,
        shear: fs,
        normal: n,
        normal_force: fn_,
        sliding,
        not_overlapping: L::le(overlap, L::splat(0.0)),
    }
}

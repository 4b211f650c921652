//! The contact stage for PFC's `linear` law without rolling resistance (the default law and the
//! unbonded yardstick), run eight touching pairs at a time in [`Lanes`].
//!
//! Per chunk of candidate slots:
//! 1. a scalar pass tests every candidate for overlap (d² < (Ri + Rj)²), resets the history of pairs
//!    that separated and lists the touching ones (a branch-free append);
//! 2. the touching pairs go through the kernel eight at a time: their kinematics and history are
//!    gathered into a structure-of-arrays batch, [`linear_kernel`] computes all eight, the results
//!    are scattered back (a short last batch repeats its last pair; repeats are not written back).
//!
//! The kernel is the lane-wise transcription of [`crate::engine::geom::pair_geom`],
//! [`crate::engine::assign::sphere_contact`] and
//! [`crate::engine::laws::linear::normal_and_shear_update`] (equations there), operation for
//! operation, so its results equal the per-pair code bit for bit; the three branches of the scalar
//! code become lane selects:
//! - a new contact starts from zero shear force and takes the current normal as its previous one;
//! - a zero stored shear force is not rotated (the result is +0 either way, but the scalar code
//!   skips the rotation, which also maps a stored −0 to +0);
//! - Coulomb slip scales the shear force by μFn/|Fs| only in the lanes that slide.
//!
//! Two rare cases leave the lanes for the scalar code, so nothing is approximated: a frame rotation
//! larger than 1e-4 rad in one step (the Taylor series of the rotation factors is replaced by
//! `sin_cos` for that lane), and a pair with d² < (Ri + Rj)² whose rounded overlap Ri + Rj − √d² is
//! not positive (that pair goes through the per-pair path, which ends the contact).
//!
//! Other contact laws (Hertz–Mindlin, rolling resistance, any law added later) use the per-pair
//! path in [`crate::engine::step`]; a batched kernel is an optional speed-up for one law, never a
//! requirement for adding one. `ContactKernel` picks the path; the engine's tests run the same
//! simulation through every path and require identical states.

use super::contacts::ContactSlot;
use super::lanes::{LANES, Lanes, Portable, V3Lanes, avx512_available};
use super::particles::Particles;
use super::{PairForce, V3};
use crate::config::Material;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Which implementation runs the contact stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKernel {
    /// The fastest available: AVX-512 lanes when the CPU has them and the law is the plain linear
    /// law, else the per-pair code.
    #[default]
    Auto,
    /// Always the per-pair code (every contact law).
    PerPair,
    /// Eight-lane batches with portable element loops (plain linear law only).
    Portable,
    /// Eight-lane batches in AVX-512 registers (plain linear law and AVX-512F CPUs only).
    Avx512,
}

impl ContactKernel {
    /// The batched implementation this choice runs for a law that has a batched kernel, or `None`
    /// for the per-pair code. Errors name the choice that this CPU cannot run.
    pub fn resolve(self) -> Result<Option<BatchLanes>, String> {
        match self {
            ContactKernel::Auto => Ok(avx512_available().then_some(BatchLanes::Avx512)),
            ContactKernel::PerPair => Ok(None),
            ContactKernel::Portable => Ok(Some(BatchLanes::Portable)),
            ContactKernel::Avx512 if avx512_available() => Ok(Some(BatchLanes::Avx512)),
            ContactKernel::Avx512 => {
                Err("contact kernel `avx512` needs a CPU with AVX-512F, which this one lacks; use `auto`, `portable` or `per_pair`".into())
            }
        }
    }
}

/// A resolved batched implementation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BatchLanes {
    /// [`Portable`] lanes.
    Portable,
    /// AVX-512 lanes (only constructed after the CPU check).
    Avx512,
}

/// Loop-invariant inputs of the linear law.
#[derive(Debug, Clone, Copy)]
pub struct LinearConstants {
    /// Contact effective modulus E* [Pa].
    pub contact_modulus: f64,
    /// 1/κ* [-], as the per-pair code hoists it.
    pub inv_stiffness_ratio: f64,
    /// Friction coefficient μ [-].
    pub friction: f64,
    /// Time step [s].
    pub dt: f64,
}

impl LinearConstants {
    /// From the material and the time step.
    pub fn new(mat: &Material, dt: f64) -> Self {
        Self {
            contact_modulus: mat.contact_modulus,
            inv_stiffness_ratio: 1.0 / mat.contact_stiffness_ratio,
            friction: mat.friction,
            dt,
        }
    }
}

/// Inputs of eight pairs (one per lane), SI units.
#[derive(Debug, Clone, Copy)]
pub struct LinearLanes<L> {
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

/// The linear law for eight pairs (module documentation).
#[inline(always)]
pub fn linear_kernel<L: Lanes>(b: &LinearLanes<L>, c: &LinearConstants) -> LinearLanesOut<L> {
    let (ri, rj) = (b.ri, b.rj);
    let half = L::splat(0.5);
    let zero = V3Lanes::<L>::zeros();

    // pair_geom
    let delta = b.xj.sub(b.xi);
    let distance = delta.norm_squared().sqrt();
    let n = delta.scale(L::splat(1.0) / distance);
    let rsum = ri + rj;
    let overlap = rsum - distance;
    let arm_i = half * (distance + ri - rj);
    let arm_j = arm_i - distance;
    let (wi, wj) = (b.wi, b.wj);
    let vrel = b
        .vj
        .sub(b.vi)
        .add(wj.scale(arm_j).sub(wi.scale(arm_i)).cross(n));
    let spin = half * wi.add(wj).dot(n);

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
    let du_s = vrel.sub(n.scale(vrel.dot(n))).scale(dt);

    // FrameRotation::new + rotate_with_pair
    let theta = n_prev.cross(n).add(n.scale(spin * dt));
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
    let tv = theta.cross(shear);
    let w = shear.add(tv.scale(f1)).add(theta.cross(tv).scale(f2));
    let rotated = w.sub(n.scale(n.dot(w)));
    let mut fs = V3Lanes::select(shear.eq(zero), zero, rotated);

    let fn_ = kn * overlap;
    fs = fs.sub(du_s.scale(ks));
    let limit = L::splat(c.friction) * fn_;
    let fs2 = fs.norm_squared();
    let sliding = L::lt(limit * limit, fs2);
    fs = V3Lanes::select(sliding, fs.scale(limit / fs2.sqrt()), fs);

    // PairForce::pair_force with a zero couple
    let force = n.scale(fn_).add(fs);
    let n_cross_f = n.cross(force);
    LinearLanesOut {
        force_on_j: force,
        torque_on_i: n_cross_f.scale(arm_i).neg().sub(zero),
        torque_on_j: n_cross_f.scale(arm_j).add(zero),
        shear: fs,
        normal: n,
        normal_force: fn_,
        sliding,
        not_overlapping: L::le(overlap, L::splat(0.0)),
    }
}

/// Number of candidate slots handled per chunk (the unit of parallel work).
pub const CHUNK: usize = 1024;

/// One chunk of the contact stage (at most [`CHUNK`] slots; all slices the same length).
/// `per_pair` is the per-pair code, called for the pairs the lanes hand back.
#[allow(clippy::too_many_arguments)]
pub fn run_chunk(
    lanes: BatchLanes,
    p: &Particles,
    c: &LinearConstants,
    slots: &mut [ContactSlot],
    forces: &mut [PairForce],
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    per_pair: &(dyn Fn(&mut ContactSlot, &mut PairForce, &mut bool, [u32; 2]) + Sync),
) {
    match lanes {
        BatchLanes::Portable => {
            run_chunk_in::<Portable>(p, c, slots, forces, overlapping, pairs, per_pair)
        }
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `BatchLanes::Avx512` is only built by `ContactKernel::resolve` after the CPU
        // check.
        BatchLanes::Avx512 => unsafe {
            run_chunk_avx512(p, c, slots, forces, overlapping, pairs, per_pair)
        },
        #[cfg(not(target_arch = "x86_64"))]
        BatchLanes::Avx512 => unreachable!("AVX-512 lanes are never resolved off x86-64"),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn run_chunk_avx512(
    p: &Particles,
    c: &LinearConstants,
    slots: &mut [ContactSlot],
    forces: &mut [PairForce],
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    per_pair: &(dyn Fn(&mut ContactSlot, &mut PairForce, &mut bool, [u32; 2]) + Sync),
) {
    run_chunk_in::<super::lanes::Avx512>(p, c, slots, forces, overlapping, pairs, per_pair)
}

/// Offset of a field in f64 units.
macro_rules! f64_offset {
    ($t:ty, $($f:tt).+) => {{
        let bytes = std::mem::offset_of!($t, $($f).+);
        assert!(bytes % 8 == 0);
        (bytes / 8) as i32
    }};
}

#[inline(always)]
fn run_chunk_in<L: Lanes>(
    p: &Particles,
    c: &LinearConstants,
    slots: &mut [ContactSlot],
    forces: &mut [PairForce],
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    per_pair: &(dyn Fn(&mut ContactSlot, &mut PairForce, &mut bool, [u32; 2]) + Sync),
) {
    let len = slots.len();
    assert!(len <= CHUNK && forces.len() == len && overlapping.len() == len && pairs.len() == len);
    let n = p.len();
    assert!(
        n * 3 <= i32::MAX as usize,
        "particle arrays too long for 32-bit lane indices"
    );
    // 1. Overlap test; lists of touching and of separated slots, both appended without a branch
    //    (whether a candidate touches is unpredictable).
    let mut touching = [0u32; CHUNK];
    let mut separated = [0u32; CHUNK];
    let (mut n_touching, mut n_separated) = (0usize, 0usize);
    for k in 0..len {
        let [i, j] = pairs[k];
        let (i, j) = (i as usize, j as usize);
        let rsum = p.radius[i] + p.radius[j];
        let d2 = (p.position[j] - p.position[i]).norm_squared();
        let now = d2 < rsum * rsum;
        separated[n_separated] = k as u32;
        n_separated += (!now & overlapping[k]) as usize;
        overlapping[k] = now;
        touching[n_touching] = k as u32;
        n_touching += now as usize;
    }
    for &k in &separated[..n_separated] {
        slots[k as usize].state = Default::default();
        forces[k as usize] = PairForce::default();
    }
    // 2. Eight touching pairs at a time: gather, kernel, masked scatter.
    let slot_stride = (std::mem::size_of::<ContactSlot>() / 8) as i32;
    let force_stride = (std::mem::size_of::<PairForce>() / 8) as i32;
    assert!(std::mem::size_of::<ContactSlot>() % 8 == 0 && std::mem::size_of::<PairForce>() % 8 == 0);
    let shear_at = f64_offset!(ContactSlot, state.shear_force);
    let normal_prev_at = f64_offset!(ContactSlot, state.normal_prev);
    let normal_force_at = f64_offset!(ContactSlot, state.normal_force);
    let f_at = f64_offset!(PairForce, force_on_j);
    let ti_at = f64_offset!(PairForce, torque_on_i);
    let tj_at = f64_offset!(PairForce, torque_on_j);
    let flat = |v: &[V3]| v.as_ptr().cast::<f64>();
    let (pos, vel, spin) = (
        flat(&p.position),
        flat(&p.velocity),
        flat(&p.angular_velocity),
    );
    let radius = p.radius.as_ptr();
    for group in touching[..n_touching].chunks(LANES) {
        let (mut i3, mut j3, mut i1, mut j1) = ([0i32; LANES], [0i32; LANES], [0i32; LANES], [0i32; LANES]);
        let (mut slot_idx, mut force_idx) = ([0i32; LANES], [0i32; LANES]);
        let mut was_touching = 0u8;
        for l in 0..LANES {
            let k = group[l.min(group.len() - 1)] as usize;
            let [i, j] = pairs[k];
            assert!((i as usize) < n && (j as usize) < n, "pair ({i}, {j}) outside the particle arrays");
            (i1[l], j1[l]) = (i as i32, j as i32);
            (i3[l], j3[l]) = (3 * i as i32, 3 * j as i32);
            slot_idx[l] = k as i32 * slot_stride;
            force_idx[l] = k as i32 * force_stride;
            was_touching |= (slots[k].state.touching as u8) << l;
        }
        let slot_base = slots.as_mut_ptr().cast::<f64>();
        let force_base = forces.as_mut_ptr().cast::<f64>();
        // SAFETY: i, j < n (checked above) index the particle arrays (3 f64 per V3, 1 per radius);
        // k < len indexes this chunk's slots, and the offsets are those of f64 fields.
        let input = unsafe {
            LinearLanes {
                xi: V3Lanes::gather(pos, &i3),
                xj: V3Lanes::gather(pos, &j3),
                vi: V3Lanes::gather(vel, &i3),
                vj: V3Lanes::gather(vel, &j3),
                wi: V3Lanes::gather(spin, &i3),
                wj: V3Lanes::gather(spin, &j3),
                ri: L::gather(radius, &i1),
                rj: L::gather(radius, &j1),
                shear: V3Lanes::gather(slot_base.add(shear_at as usize), &slot_idx),
                normal_prev: V3Lanes::gather(slot_base.add(normal_prev_at as usize), &slot_idx),
                touching: was_touching,
            }
        };
        let out = linear_kernel::<L>(&input, c);
        let valid = (((1u16 << group.len()) - 1) as u8) & !out.not_overlapping;
        // SAFETY: as for the gather; the slices are borrowed mutably by this function and the
        // masked lanes are distinct slots (a short group's repeats are masked out).
        unsafe {
            out.shear.scatter(slot_base.add(shear_at as usize), &slot_idx, valid);
            out.normal.scatter(slot_base.add(normal_prev_at as usize), &slot_idx, valid);
            out.normal_force.scatter(slot_base.add(normal_force_at as usize), &slot_idx, valid);
            out.force_on_j.scatter(force_base.add(f_at as usize), &force_idx, valid);
            out.torque_on_i.scatter(force_base.add(ti_at as usize), &force_idx, valid);
            out.torque_on_j.scatter(force_base.add(tj_at as usize), &force_idx, valid);
        }
        for (l, &k) in group.iter().enumerate() {
            let k = k as usize;
            if valid >> l & 1 == 1 {
                let s = &mut slots[k].state;
                s.touching = true;
                s.sliding = out.sliding >> l & 1 == 1;
            } else {
                per_pair(&mut slots[k], &mut forces[k], &mut overlapping[k], pairs[k]);
            }
        }
    }
}

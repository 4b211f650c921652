//! The contact stage for PFC's `linear` law without rolling resistance (the default law and the
//! unbonded yardstick), run eight touching pairs at a time in [`Lanes`].
//!
//! Per chunk of candidate slots:
//! 1. an overlap pass (`ChunkSetup`: eight candidates per iteration with AVX-512, one at a time
//!    otherwise, both without a branch) tests every candidate (d² < (Ri + Rj)²) and lists the
//!    touching ones and those that separated ([`ChunkLists`]); the separated ones get their
//!    history reset;
//! 2. the touching pairs go through the kernel eight at a time: their indices are set up (in
//!    vector registers with AVX-512), their kinematics and history gathered into a
//!    structure-of-arrays batch, [`linear_kernel`] computes all eight, the history is scattered
//!    back (a short last batch repeats its last pair; repeats are not written back) and the
//!    forces are stored as eight lanes in [`ChunkForces`], in the order of the touching list.
//!
//! The caller ([`crate::engine::contacts::contact_block`]) then adds the forces to the particles.
//!
//! The kernel is the lane-wise transcription of [`crate::engine::geom::pair_geom`],
//! [`crate::engine::assign::sphere_contact`] and
//! `crate::engine::laws::linear::normal_and_shear_update` (equations there), operation for
//! operation, so its results equal the per-pair code bit for bit; the three branches of the scalar
//! code become lane selects:
//! - a new contact starts from zero shear force and takes the current normal as its previous one;
//! - a zero stored shear force is not rotated (for finite inputs the rotation of a zero vector is
//!   +0 too, even from a stored −0; the select also keeps the scalar result for non-finite ones);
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

use super::blocks::{BlockResultants, CrossRecords};
use super::bonds::Bond;
use super::contacts::ContactSlot;
use super::lanes::{LANES, Lanes, Portable, V3Lanes, avx512_available};
use super::laws::ContactAuxState;
use super::params::Material;
use super::particles::Particles;
use super::{PairForce, V3};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Which implementation runs the contact stage and the bond stage (the bond stage has a batched
/// kernel for its one law, [`crate::engine::bond_batch`], used with the same lanes), and the
/// particle update of the integrate stage (eight particles at a time with AVX-512 lanes,
/// [`crate::engine::integrate`]; the scalar code otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKernel {
    /// The fastest available for the plain linear law: AVX-512 lanes when the CPU has them, else
    /// portable lanes (both faster than the per-pair code); other laws run per pair.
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
    /// Every choice with its name (`auto`, `per_pair`, `portable`, `avx512`).
    pub const ALL: [(ContactKernel, &'static str); 4] = [
        (ContactKernel::Auto, "auto"),
        (ContactKernel::PerPair, "per_pair"),
        (ContactKernel::Portable, "portable"),
        (ContactKernel::Avx512, "avx512"),
    ];
}

impl std::str::FromStr for ContactKernel {
    type Err = String;

    /// Parse a name of [`ContactKernel::ALL`]; the error lists the valid names.
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .find(|(_, name)| *name == s)
            .map(|(k, _)| *k)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|(_, n)| *n).collect();
                format!("`{s}` is not a contact kernel: one of {}", names.join(", "))
            })
    }
}

impl ContactKernel {
    /// The batched implementation this choice runs for a law that has a batched kernel, or `None`
    /// for the per-pair code. Errors name the choice that this CPU cannot run.
    pub fn resolve(self) -> Result<Option<BatchLanes>, String> {
        match self {
            ContactKernel::Auto => Ok(Some(if avx512_available() {
                BatchLanes::Avx512
            } else {
                BatchLanes::Portable
            })),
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
    i3: [i32; LANES],
    j3: [i32; LANES],
    i1: [i32; LANES],
    j1: [i32; LANES],
}

/// The particle arrays as flat f64 pointers for lane gathers; built once per chunk, after checking
/// that all arrays have the same length and that 32-bit lane indices reach every entry.
pub(crate) struct ParticleSource<'a> {
    pos: *const f64,
    vel: *const f64,
    spin: *const f64,
    radius: *const f64,
    n: usize,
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
    }

    /// Gather the kinematics of the eight pairs of `idx`.
    #[inline(always)]
    pub(crate) fn gather<L: Lanes>(&self, idx: &PairIndex) -> PairLanes<L> {
        // An index only holds values checked by `set`, or the default 0, which is a particle
        // whenever there is one.
        assert!(self.n > 0, "no particles to gather from");
        // SAFETY: every index is below `n` (above), and the arrays hold n V3s and n radii.
        unsafe {
            PairLanes {
                xi: V3Lanes::gather(self.pos, &idx.i3),
                xj: V3Lanes::gather(self.pos, &idx.j3),
                vi: V3Lanes::gather(self.vel, &idx.i3),
                vj: V3Lanes::gather(self.vel, &idx.j3),
                wi: V3Lanes::gather(self.spin, &idx.i3),
                wj: V3Lanes::gather(self.spin, &idx.j3),
                ri: L::gather(self.radius, &idx.i1),
                rj: L::gather(self.radius, &idx.j1),
            }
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

/// The per-pair contact code for one slot (its history and effect history, its force, its overlap
/// flag, its pair), which the batched stage calls for the pairs the lanes hand back.
pub type PerPair<'a> = dyn Fn((&mut ContactSlot, &mut ContactAuxState), &mut PairForce, &mut bool, [u32; 2])
    + Sync
    + 'a;

/// Number of candidate slots handled per chunk (the unit of parallel work).
pub const CHUNK: usize = 1024;

/// The slots of one chunk that touch after the contact stage and those that stopped touching in it,
/// as increasing indices into the chunk (for the bond stage: the bonds intact at the start of the
/// step and those broken before).
pub struct ChunkLists {
    pub(crate) touching: [u32; CHUNK],
    pub(crate) separated: [u32; CHUNK],
    pub(crate) n_touching: usize,
    pub(crate) n_separated: usize,
}

impl Default for ChunkLists {
    fn default() -> Self {
        Self {
            touching: [0; CHUNK],
            separated: [0; CHUNK],
            n_touching: 0,
            n_separated: 0,
        }
    }
}

impl ChunkLists {
    /// Slots that touch; entry t's force is entry t of the chunk's [`ChunkForces`].
    pub fn touching(&self) -> &[u32] {
        &self.touching[..self.n_touching]
    }

    /// Slots that stopped touching in this step (their force is zero).
    pub fn separated(&self) -> &[u32] {
        &self.separated[..self.n_separated]
    }
}

/// Eight pair forces in structure-of-arrays form (one lane each, SI units).
#[derive(Clone, Copy, Default)]
#[repr(C, align(64))]
pub struct ForceGroup {
    force_on_j: [[f64; LANES]; 3],
    torque_on_i: [[f64; LANES]; 3],
    torque_on_j: [[f64; LANES]; 3],
}

/// The pair forces of one chunk's active pairs (touching contacts, intact bonds) in the order of
/// their list ([`ChunkLists::touching`]): entry t holds the force of slot `touching()[t]`. Eight
/// lanes are written with plain vector stores, not scatters.
pub struct ChunkForces {
    groups: [ForceGroup; CHUNK / LANES],
}

impl ChunkForces {
    /// Force of list entry `t`.
    #[inline(always)]
    pub fn get(&self, t: usize) -> PairForce {
        let g = &self.groups[t / LANES];
        let l = t % LANES;
        let v = |a: &[[f64; LANES]; 3]| V3::new(a[0][l], a[1][l], a[2][l]);
        PairForce {
            force_on_j: v(&g.force_on_j),
            torque_on_i: v(&g.torque_on_i),
            torque_on_j: v(&g.torque_on_j),
        }
    }

    /// Set list entry `t`.
    #[inline(always)]
    pub fn set(&mut self, t: usize, f: &PairForce) {
        let g = &mut self.groups[t / LANES];
        let l = t % LANES;
        for c in 0..3 {
            g.force_on_j[c][l] = f.force_on_j[c];
            g.torque_on_i[c][l] = f.torque_on_i[c];
            g.torque_on_j[c][l] = f.torque_on_j[c];
        }
    }

    /// Store eight lanes as group `g` (entries 8g … 8g + 7).
    #[inline(always)]
    pub(crate) fn store_group<L: Lanes>(
        &mut self,
        g: usize,
        force_on_j: V3Lanes<L>,
        torque_on_i: V3Lanes<L>,
        torque_on_j: V3Lanes<L>,
    ) {
        let dst = &mut self.groups[g];
        force_on_j.store(&mut dst.force_on_j);
        torque_on_i.store(&mut dst.torque_on_i);
        torque_on_j.store(&mut dst.torque_on_j);
    }
}

/// Per-thread scratch of the contact and bond stages: one chunk's forces and lists (kept between
/// steps; entries are always written before they are read).
pub struct ChunkScratch {
    /// Forces of the active pairs.
    pub forces: ChunkForces,
    /// Lists of active and inactive slots.
    pub lists: ChunkLists,
}

impl ChunkScratch {
    /// Start the lists of a chunk that a per-pair path fills entry by entry.
    pub fn clear_lists(&mut self) {
        (self.lists.n_touching, self.lists.n_separated) = (0, 0);
    }

    /// Append slot `k` (chunk-relative) with force `f` to the active list.
    #[inline(always)]
    pub fn push_active(&mut self, k: usize, f: &PairForce) {
        let t = self.lists.n_touching;
        self.forces.set(t, f);
        self.lists.touching[t] = k as u32;
        self.lists.n_touching += 1;
    }

    /// Append slot `k` (chunk-relative) to the inactive list (zero force).
    #[inline(always)]
    pub fn push_inactive(&mut self, k: usize) {
        self.lists.separated[self.lists.n_separated] = k as u32;
        self.lists.n_separated += 1;
    }

    /// Add the chunk's active pairs' forces to `resultants` in list order and zero the cross
    /// records of its inactive ones; `pair(k)` is the (i, j) of chunk slot k and `records` the
    /// chunk's records.
    #[inline(always)]
    pub fn sum_into(
        &self,
        resultants: &mut BlockResultants<'_>,
        pair: impl Fn(usize) -> [u32; 2],
        records: &mut CrossRecords<'_>,
    ) {
        let (active, inactive) = (self.lists.touching(), self.lists.separated());
        resultants.add_in_order(
            active.len(),
            |t| {
                let k = active[t] as usize;
                (k, pair(k), self.forces.get(t))
            },
            records,
        );
        resultants.clear(
            inactive.len(),
            |t| {
                let k = inactive[t] as usize;
                (k, pair(k))
            },
            records,
        );
    }
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Option<Box<ChunkScratch>>> = const { std::cell::RefCell::new(None) };
}

/// Run `f` with this thread's chunk scratch (allocated on first use).
pub fn with_chunk_scratch<R>(f: impl FnOnce(&mut ChunkScratch) -> R) -> R {
    SCRATCH.with(|cell| {
        let mut slot = cell.borrow_mut();
        let scratch = slot.get_or_insert_with(|| {
            Box::new(ChunkScratch {
                forces: ChunkForces {
                    groups: [ForceGroup::default(); CHUNK / LANES],
                },
                lists: ChunkLists::default(),
            })
        });
        f(scratch)
    })
}

/// One chunk of the contact stage (at most [`CHUNK`] slots; all slices the same length).
/// `history` is the slots' history and effect history. `per_pair` is the per-pair code, called for
/// the pairs the lanes hand back. The touching slots and those that separated are listed in
/// `lists`, and the touching ones' forces are in `forces` in list order.
#[allow(clippy::too_many_arguments)]
pub fn run_chunk(
    lanes: BatchLanes,
    p: &Particles,
    c: &LinearConstants,
    history: (&mut [ContactSlot], &mut [ContactAuxState]),
    forces: &mut ChunkForces,
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    per_pair: &PerPair<'_>,
    lists: &mut ChunkLists,
) {
    match lanes {
        BatchLanes::Portable => {
            run_chunk_in::<Portable>(p, c, history, forces, overlapping, pairs, per_pair, lists)
        }
        #[cfg(target_arch = "x86_64")]
        BatchLanes::Avx512 => {
            // `ContactKernel::resolve` only gives `Avx512` after the CPU check; checked again here
            // (a cached flag) because `BatchLanes` can be named by any caller.
            assert!(
                avx512_available(),
                "AVX-512 lanes on a CPU without AVX-512F"
            );
            // SAFETY: the CPU has AVX-512F.
            unsafe { run_chunk_avx512(p, c, history, forces, overlapping, pairs, per_pair, lists) }
        }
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
    history: (&mut [ContactSlot], &mut [ContactAuxState]),
    forces: &mut ChunkForces,
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    per_pair: &PerPair<'_>,
    lists: &mut ChunkLists,
) {
    run_chunk_in::<super::lanes::Avx512>(p, c, history, forces, overlapping, pairs, per_pair, lists)
}

/// The index work of a chunk around the kernels: the overlap pass and the set-up of each batch of
/// eight lanes (scalar by default, vectorised for [`super::lanes::Avx512`]).
pub(crate) trait ChunkSetup {
    /// Step 1 of a contact chunk: for every candidate k, `overlapping[k] = d² < (Ri + Rj)²`; the
    /// slots that touch and the slots that stopped touching are listed in increasing order
    /// (counts returned). `overlapping` and `pairs` have the same length ≤ [`CHUNK`].
    fn overlap_pass(
        p: &Particles,
        overlapping: &mut [bool],
        pairs: &[[u32; 2]],
        touching: &mut [u32; CHUNK],
        separated: &mut [u32; CHUNK],
    ) -> (usize, usize);

    /// Step 2 set-up of the lanes for entries `8g .. 8g + len` of the touching list (`len` ≤ 8;
    /// a short group repeats its last entry): the pairs' particle indices, each slot's offset in
    /// f64 units (k · size of a slot / 8) and the mask of lanes whose slot touched before this
    /// step (`state.touching`).
    fn group_setup(
        source: &ParticleSource<'_>,
        touching: &[u32; CHUNK],
        g: usize,
        len: usize,
        pairs: &[[u32; 2]],
        slots: &[ContactSlot],
    ) -> (PairIndex, [i32; LANES], u8) {
        let mut idx = PairIndex::default();
        let mut slot_idx = [0i32; LANES];
        let mut was_touching = 0u8;
        let slot_stride = (std::mem::size_of::<ContactSlot>() / 8) as i32;
        for l in 0..LANES {
            let k = touching[g * LANES + l.min(len - 1)] as usize;
            let [i, j] = pairs[k];
            source.set(&mut idx, l, i, j);
            slot_idx[l] = k as i32 * slot_stride;
            was_touching |= (slots[k].state.touching as u8) << l;
        }
        (idx, slot_idx, was_touching)
    }

    /// Lane set-up of the bond stage for entries `8g .. 8g + len` of the list of intact bonds
    /// (`len` ≤ 8; a short group repeats its last entry): the pairs' particle indices and each
    /// bond's offset in f64 units (k · size of a bond / 8).
    fn bond_group_setup(
        source: &ParticleSource<'_>,
        intact: &[u32; CHUNK],
        g: usize,
        len: usize,
        bonds: &[Bond],
    ) -> (PairIndex, [i32; LANES]) {
        let mut idx = PairIndex::default();
        let mut bond_idx = [0i32; LANES];
        let bond_stride = std::mem::size_of::<Bond>() / 8;
        for l in 0..LANES {
            let k = intact[g * LANES + l.min(len - 1)] as usize;
            source.set(&mut idx, l, bonds[k].i, bonds[k].j);
            bond_idx[l] = (k * bond_stride) as i32;
        }
        (idx, bond_idx)
    }
}

/// The overlap test of candidates `from..overlapping.len()`, one at a time; both lists are
/// appended without a branch (whether a candidate touches is unpredictable).
#[inline(always)]
fn overlap_pass_scalar(
    p: &Particles,
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    touching: &mut [u32; CHUNK],
    separated: &mut [u32; CHUNK],
    from: usize,
    (mut n_touching, mut n_separated): (usize, usize),
) -> (usize, usize) {
    for k in from..overlapping.len() {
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
    (n_touching, n_separated)
}

impl ChunkSetup for Portable {
    #[inline(always)]
    fn overlap_pass(
        p: &Particles,
        overlapping: &mut [bool],
        pairs: &[[u32; 2]],
        touching: &mut [u32; CHUNK],
        separated: &mut [u32; CHUNK],
    ) -> (usize, usize) {
        overlap_pass_scalar(p, overlapping, pairs, touching, separated, 0, (0, 0))
    }
}

/// The pieces both AVX-512 lane set-ups share. Only called from `Avx512` methods, which run
/// inside `#[target_feature(enable = "avx512f")]` code after the CPU check.
#[cfg(target_arch = "x86_64")]
mod avx512_setup {
    use super::{CHUNK, LANES, PairIndex, ParticleSource};
    use std::arch::x86_64::*;

    /// Entries 8g .. 8g + len of `list` (`len` in 1..=8; the last one repeated in the remaining
    /// lanes), each checked below `count`.
    ///
    /// # Safety
    /// AVX-512F must be available.
    #[inline(always)]
    pub(super) unsafe fn list_group(
        list: &[u32; CHUNK],
        g: usize,
        len: usize,
        count: usize,
        what: &str,
    ) -> __m256i {
        assert!((1..=LANES).contains(&len) && (g + 1) * LANES <= CHUNK);
        // SAFETY: the masked load reads entries 8g .. 8g + len, inside `list` (above).
        unsafe {
            let valid = ((1u32 << len) - 1) as u16;
            let last = list[g * LANES + len - 1] as i32;
            let ks = _mm512_mask_loadu_epi32(
                _mm512_set1_epi32(last),
                valid,
                list.as_ptr().add(g * LANES).cast(),
            );
            let bad = _mm512_mask_cmpge_epu32_mask(0xff, ks, _mm512_set1_epi32(count as i32));
            assert!(bad == 0, "{what} list entry outside the chunk");
            _mm512_castsi512_si256(ks)
        }
    }

    /// The lane indices of pairs (i, j), each checked below the particle count.
    ///
    /// # Safety
    /// AVX-512F must be available.
    #[inline(always)]
    pub(super) unsafe fn pair_index(
        source: &ParticleSource<'_>,
        i: __m256i,
        j: __m256i,
        what: &str,
    ) -> PairIndex {
        // SAFETY: register operations and stores into local arrays of eight i32.
        unsafe {
            let n = _mm512_set1_epi32(source.n as i32);
            let out_of_range = _mm512_mask_cmpge_epu32_mask(0xff, _mm512_castsi256_si512(i), n)
                | _mm512_mask_cmpge_epu32_mask(0xff, _mm512_castsi256_si512(j), n);
            assert!(out_of_range == 0, "{what} pair outside the particle arrays");
            let mut idx = PairIndex::default();
            let times3 = |v: __m256i| _mm256_add_epi32(_mm256_slli_epi32::<1>(v), v);
            store(&mut idx.i1, i);
            store(&mut idx.j1, j);
            store(&mut idx.i3, times3(i));
            store(&mut idx.j3, times3(j));
            idx
        }
    }

    /// `ks · factor` per lane (offsets in f64 units).
    ///
    /// # Safety
    /// AVX-512F must be available.
    #[inline(always)]
    pub(super) unsafe fn scaled(ks: __m256i, factor: usize) -> [i32; LANES] {
        let mut out = [0i32; LANES];
        // SAFETY: register operations and a store into a local array of eight i32.
        unsafe {
            store(
                &mut out,
                _mm256_mullo_epi32(ks, _mm256_set1_epi32(factor as i32)),
            )
        };
        out
    }

    #[inline(always)]
    unsafe fn store(dst: &mut [i32; LANES], v: __m256i) {
        // SAFETY: `dst` holds exactly eight i32.
        unsafe { _mm256_storeu_si256(dst.as_mut_ptr().cast(), v) }
    }
}

/// Eight candidates per iteration: positions and radii gathered by index, the comparison
/// d² < (Ri + Rj)² in one register (d² as the scalar code sums it; the scalar code's extra `0 +`
/// cannot change the comparison), the two index lists written with compress-stores. The tail of
/// fewer than eight candidates uses the scalar loop.
#[cfg(target_arch = "x86_64")]
impl ChunkSetup for super::lanes::Avx512 {
    /// The set-up in vector registers (no per-lane scalar stores that the gathers would then
    /// have to wait for): slot numbers loaded eight at a time, the pairs gathered as 64-bit
    /// (i, j) words and split, `state.touching` gathered as the low byte of a 32-bit word.
    #[inline(always)]
    fn group_setup(
        source: &ParticleSource<'_>,
        touching: &[u32; CHUNK],
        g: usize,
        len: usize,
        pairs: &[[u32; 2]],
        slots: &[ContactSlot],
    ) -> (PairIndex, [i32; LANES], u8) {
        use std::arch::x86_64::*;
        const SLOT_BYTES: usize = std::mem::size_of::<ContactSlot>();
        const TOUCHING_AT: usize = std::mem::offset_of!(ContactSlot, state.touching);
        const { assert!(TOUCHING_AT + 4 <= SLOT_BYTES && SLOT_BYTES.is_multiple_of(8)) };
        assert!(slots.len() == pairs.len() && slots.len() * SLOT_BYTES < i32::MAX as usize);
        // SAFETY: only reached through `Avx512` (CPU checked, avx512f code). `list_group` checks
        // every slot number below the slot count before the gathers of `pairs` and of the slots'
        // bytes (4 bytes from `state.touching`, inside the slot by the assertion above);
        // `pair_index` checks every particle index.
        unsafe {
            let ks = avx512_setup::list_group(touching, g, len, slots.len(), "touching");
            let pr = _mm512_i32gather_epi64::<8>(ks, pairs.as_ptr().cast());
            let i = _mm512_cvtepi64_epi32(pr);
            let j = _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(pr));
            let idx = avx512_setup::pair_index(source, i, j, "contact");
            let bytes = _mm256_mullo_epi32(ks, _mm256_set1_epi32(SLOT_BYTES as i32));
            let flag = _mm256_i32gather_epi32::<1>(
                slots.as_ptr().cast::<u8>().add(TOUCHING_AT).cast(),
                bytes,
            );
            let flag = _mm256_and_si256(flag, _mm256_set1_epi32(0xff));
            let was = _mm512_mask_cmpneq_epi32_mask(
                0xff,
                _mm512_castsi256_si512(flag),
                _mm512_setzero_si512(),
            ) as u8;
            (idx, avx512_setup::scaled(ks, SLOT_BYTES / 8), was)
        }
    }

    /// The bond set-up in vector registers: bond numbers loaded eight at a time, `i` and `j`
    /// gathered as 32-bit words from the bonds.
    #[inline(always)]
    fn bond_group_setup(
        source: &ParticleSource<'_>,
        intact: &[u32; CHUNK],
        g: usize,
        len: usize,
        bonds: &[Bond],
    ) -> (PairIndex, [i32; LANES]) {
        use std::arch::x86_64::*;
        const BOND_BYTES: usize = std::mem::size_of::<Bond>();
        const I_AT: usize = std::mem::offset_of!(Bond, i);
        const J_AT: usize = std::mem::offset_of!(Bond, j);
        const { assert!(BOND_BYTES.is_multiple_of(8)) };
        assert!(bonds.len() * BOND_BYTES < i32::MAX as usize);
        // SAFETY: as in `group_setup`: bond numbers checked below the bond count before the
        // gathers of the u32 fields `i` and `j`; particle indices checked by `pair_index`.
        unsafe {
            let ks = avx512_setup::list_group(intact, g, len, bonds.len(), "intact");
            let bytes = _mm256_mullo_epi32(ks, _mm256_set1_epi32(BOND_BYTES as i32));
            let base = bonds.as_ptr().cast::<u8>();
            let i = _mm256_i32gather_epi32::<1>(base.add(I_AT).cast(), bytes);
            let j = _mm256_i32gather_epi32::<1>(base.add(J_AT).cast(), bytes);
            let idx = avx512_setup::pair_index(source, i, j, "bond");
            (idx, avx512_setup::scaled(ks, BOND_BYTES / 8))
        }
    }

    #[inline(always)]
    fn overlap_pass(
        p: &Particles,
        overlapping: &mut [bool],
        pairs: &[[u32; 2]],
        touching: &mut [u32; CHUNK],
        separated: &mut [u32; CHUNK],
    ) -> (usize, usize) {
        use std::arch::x86_64::*;
        let len = overlapping.len();
        assert!(pairs.len() == len && len <= CHUNK);
        let n = p.len();
        let flat = |v: &[V3]| v.as_ptr().cast::<f64>();
        let pos = flat(&p.position);
        let radius = p.radius.as_ptr();
        let (mut n_touching, mut n_separated) = (0usize, 0usize);
        let mut k0 = 0;
        // SAFETY (whole block): only reached through `Avx512`, which exists after the CPU check
        // and is used inside `#[target_feature(enable = "avx512f")]` code; every pair index is
        // checked against the particle count before the gathers; the compress-stores write at most
        // 8 entries at offsets below k0 + 8 ≤ len ≤ CHUNK.
        unsafe {
            let even = _mm512_set_epi32(0, 0, 0, 0, 0, 0, 0, 0, 14, 12, 10, 8, 6, 4, 2, 0);
            let odd = _mm512_set_epi32(0, 0, 0, 0, 0, 0, 0, 0, 15, 13, 11, 9, 7, 5, 3, 1);
            let lane = _mm512_set_epi32(0, 0, 0, 0, 0, 0, 0, 0, 7, 6, 5, 4, 3, 2, 1, 0);
            let limit = _mm512_set1_epi32(n as i32);
            while k0 + 8 <= len {
                let pr = _mm512_loadu_si512(pairs.as_ptr().add(k0).cast());
                let out_of_range = _mm512_mask_cmpge_epu32_mask(0xffff, pr, limit);
                assert!(
                    out_of_range == 0,
                    "contact pair outside the particle arrays"
                );
                let i = _mm512_castsi512_si256(_mm512_permutexvar_epi32(even, pr));
                let j = _mm512_castsi512_si256(_mm512_permutexvar_epi32(odd, pr));
                let i3 = _mm256_add_epi32(_mm256_slli_epi32::<1>(i), i);
                let j3 = _mm256_add_epi32(_mm256_slli_epi32::<1>(j), j);
                let g =
                    |idx: __m256i, off: usize| _mm512_i32gather_pd::<8>(idx, pos.add(off).cast());
                let dx = _mm512_sub_pd(g(j3, 0), g(i3, 0));
                let dy = _mm512_sub_pd(g(j3, 1), g(i3, 1));
                let dz = _mm512_sub_pd(g(j3, 2), g(i3, 2));
                let d2 = _mm512_add_pd(
                    _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                    _mm512_mul_pd(dz, dz),
                );
                let rsum = _mm512_add_pd(
                    _mm512_i32gather_pd::<8>(i, radius.cast()),
                    _mm512_i32gather_pd::<8>(j, radius.cast()),
                );
                let now = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(d2, _mm512_mul_pd(rsum, rsum));
                let was_bytes = u64::from_le_bytes(*overlapping.as_ptr().add(k0).cast::<[u8; 8]>());
                let was = (was_bytes.wrapping_mul(0x0102_0408_1020_4080) >> 56) as u8;
                let sep = !now & was;
                let ks = _mm512_add_epi32(_mm512_set1_epi32(k0 as i32), lane);
                _mm512_mask_compressstoreu_epi32(
                    touching.as_mut_ptr().add(n_touching).cast(),
                    now as u16,
                    ks,
                );
                _mm512_mask_compressstoreu_epi32(
                    separated.as_mut_ptr().add(n_separated).cast(),
                    sep as u16,
                    ks,
                );
                n_touching += now.count_ones() as usize;
                n_separated += sep.count_ones() as usize;
                *overlapping.as_mut_ptr().add(k0).cast::<[u8; 8]>() =
                    BITS_TO_BOOL_BYTES[now as usize].to_le_bytes();
                k0 += 8;
            }
        }
        overlap_pass_scalar(
            p,
            overlapping,
            pairs,
            touching,
            separated,
            k0,
            (n_touching, n_separated),
        )
    }
}

/// Byte l of entry m is 1 when bit l of m is set (eight `bool`s from a lane mask).
#[cfg(target_arch = "x86_64")]
const BITS_TO_BOOL_BYTES: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut m = 0;
    while m < 256 {
        let mut l = 0;
        while l < 8 {
            if m >> l & 1 == 1 {
                t[m] |= 1 << (8 * l);
            }
            l += 1;
        }
        m += 1;
    }
    t
};

/// Offset of a field in f64 units (the batched stages gather and scatter f64 fields of their
/// stores by it).
macro_rules! f64_offset {
    ($t:ty, $($f:tt).+) => {{
        let bytes = std::mem::offset_of!($t, $($f).+);
        assert!(bytes.is_multiple_of(8));
        bytes / 8
    }};
}
pub(crate) use f64_offset;

/// Groups of eight touching pairs ahead of the kernel whose slot history is prefetched.
const PREFETCH_GROUPS: usize = 2;

/// Ask for the cache line of the history of the eight slots `list[from..from + 8]` (those that
/// exist; a slot is one aligned 64-byte line); a hint only, it changes no value.
#[inline(always)]
fn prefetch_slots(slots: &[ContactSlot], list: &[u32], from: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let end = list.len().min(from + LANES);
        for &k in list.get(from..end).unwrap_or(&[]) {
            if let Some(slot) = slots.get(k as usize) {
                // SAFETY: prefetching never faults; the address is the slot's.
                unsafe { _mm_prefetch::<_MM_HINT_T0>((slot as *const ContactSlot).cast::<i8>()) };
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (slots, list, from);
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn run_chunk_in<L: Lanes + ChunkSetup>(
    p: &Particles,
    c: &LinearConstants,
    (slots, aux): (&mut [ContactSlot], &mut [ContactAuxState]),
    forces: &mut ChunkForces,
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    per_pair: &PerPair<'_>,
    lists: &mut ChunkLists,
) {
    let len = slots.len();
    assert!(len <= CHUNK && overlapping.len() == len && pairs.len() == len && aux.len() == len);
    let source = ParticleSource::new(p);
    // 1. Overlap test; lists of touching and of separated slots.
    let ChunkLists {
        touching,
        separated,
        n_touching,
        n_separated,
    } = lists;
    (*n_touching, *n_separated) = L::overlap_pass(p, overlapping, pairs, touching, separated);
    let (n_touching, n_separated) = (*n_touching, *n_separated);
    for &k in &separated[..n_separated] {
        slots[k as usize].state = Default::default();
        aux[k as usize] = Default::default();
    }
    // 2. Eight touching pairs at a time: gather, kernel, masked scatter.
    assert!(std::mem::size_of::<ContactSlot>().is_multiple_of(8));
    let shear_at = f64_offset!(ContactSlot, state.shear_force);
    let normal_prev_at = f64_offset!(ContactSlot, state.normal_prev);
    let normal_force_at = f64_offset!(ContactSlot, state.normal_force);
    for (g, group) in touching[..n_touching].chunks(LANES).enumerate() {
        prefetch_slots(
            slots,
            &touching[..n_touching],
            (g + PREFETCH_GROUPS) * LANES,
        );
        let (idx, slot_idx, was_touching) =
            L::group_setup(&source, touching, g, group.len(), pairs, slots);
        let slot_base = slots.as_mut_ptr().cast::<f64>();
        // SAFETY: k < len indexes this chunk's slots, and the offsets are those of f64 fields.
        let input = unsafe {
            LinearLanes {
                pair: source.gather(&idx),
                shear: V3Lanes::gather(slot_base.add(shear_at), &slot_idx),
                normal_prev: V3Lanes::gather(slot_base.add(normal_prev_at), &slot_idx),
                touching: was_touching,
            }
        };
        let out = linear_kernel::<L>(&input, c);
        let valid = (((1u16 << group.len()) - 1) as u8) & !out.not_overlapping;
        // SAFETY: as for the gather; the slices are borrowed mutably by this function and the
        // masked lanes are distinct slots (a short group's repeats are masked out).
        unsafe {
            out.shear.scatter(slot_base.add(shear_at), &slot_idx, valid);
            out.normal
                .scatter(slot_base.add(normal_prev_at), &slot_idx, valid);
            out.normal_force
                .scatter(slot_base.add(normal_force_at), &slot_idx, valid);
        }
        forces.store_group(g, out.force_on_j, out.torque_on_i, out.torque_on_j);
        for (l, &k) in group.iter().enumerate() {
            let k = k as usize;
            if valid >> l & 1 == 1 {
                let s = &mut slots[k].state;
                s.touching = true;
                s.sliding = out.sliding >> l & 1 == 1;
            } else {
                let mut pf = PairForce::default();
                per_pair(
                    (&mut slots[k], &mut aux[k]),
                    &mut pf,
                    &mut overlapping[k],
                    pairs[k],
                );
                forces.set(g * LANES + l, &pf);
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::engine::contacts::update_contact_pair;
    use crate::engine::laws::{ContactLaw, ContactState};
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Every kernel name parses back to its choice, as serde names it; a wrong one lists them.
    #[test]
    fn kernel_names_round_trip_and_a_wrong_one_lists_the_valid_ones() {
        for (k, name) in ContactKernel::ALL {
            assert_eq!(name.parse::<ContactKernel>(), Ok(k));
            assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{name}\""));
        }
        let e = "sse".parse::<ContactKernel>().unwrap_err();
        assert!(
            e.contains("sse") && e.contains("per_pair") && e.contains("avx512"),
            "{e}"
        );
    }

    /// Independent pairs (2m, 2m+1) covering every branch of the scalar law.
    #[derive(Clone)]
    struct Case {
        particles: Particles,
        slots: Vec<ContactSlot>,
        aux: Vec<ContactAuxState>,
        forces: Vec<PairForce>,
        overlapping: Vec<bool>,
        pairs: Vec<[u32; 2]>,
    }

    #[derive(Default, Debug)]
    struct Coverage {
        new_contacts: usize,
        continuing: usize,
        at_rest_with_negative_zero_shear: usize,
        separating: usize,
        apart: usize,
        large_rotation: usize,
        rounded_overlap_not_positive: usize,
    }

    /// A random unit vector (rejection sampling in the unit ball).
    pub(crate) fn unit(rng: &mut ChaCha8Rng) -> V3 {
        loop {
            let v = V3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            if v.norm() > 0.1 && v.norm() < 1.0 {
                return v.normalize();
            }
        }
    }

    fn case(n_pairs: usize, seed: u64, mat: &Material, dt: f64) -> (Case, Coverage) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        let (mut vel, mut spin) = (Vec::new(), Vec::new());
        let (mut slots, mut pairs) = (Vec::new(), Vec::new());
        let mut cov = Coverage::default();
        for m in 0..n_pairs {
            let (mut ri, mut rj) = (rng.random_range(4e-4..7e-4), rng.random_range(4e-4..7e-4));
            let kind = rng.random_range(0..7u32);
            let (xi, xj) = if kind == 6 {
                // d² < (Ri + Rj)² but Ri + Rj − √d² rounds to ≤ 0 (searched for; about one draw
                // in ten qualifies).
                loop {
                    (ri, rj) = (rng.random_range(4e-4..7e-4), rng.random_range(4e-4..7e-4));
                    let rsum = ri + rj;
                    let x = rsum * (1.0 - rng.random_range(0.0..3e-16));
                    let y = rsum * rng.random_range(0.0..3e-8);
                    let d2 = V3::new(x, y, 0.0).norm_squared();
                    if d2 < rsum * rsum && ri + rj - d2.sqrt() <= 0.0 {
                        cov.rounded_overlap_not_positive += 1;
                        break (V3::zeros(), V3::new(x, y, 0.0));
                    }
                }
            } else {
                let base = V3::new(m as f64 * 0.01, 0.0, 0.0);
                let gap = if kind == 4 || kind == 5 {
                    1.0 + 1e-3
                } else {
                    1.0 - 0.01
                };
                (base, base + unit(&mut rng) * ((ri + rj) * gap))
            };
            let n = (xj - xi).normalize();
            let fast = kind == 3;
            let w_max = if fast { 2e3 / dt.sqrt() } else { 1e2 };
            for _ in 0..2 {
                // Pairs at rest for the stored −0 shear: with no increment the sign of a zero
                // survives into the history.
                let still = if kind == 2 { 0.0 } else { 1.0 };
                vel.push(unit(&mut rng) * rng.random_range(0.0..0.1) * still);
                spin.push(unit(&mut rng) * rng.random_range(0.0..w_max) * still);
            }
            pos.extend([xi, xj]);
            rad.extend([ri, rj]);
            let mut state = ContactState::default();
            if kind != 0 && kind != 5 {
                // A contact carried from earlier steps: tilted previous normal, shear up to twice
                // the Coulomb limit, so some lanes slide.
                let n_prev = (n + unit(&mut rng) * 1e-3).normalize();
                let t = unit(&mut rng).cross(&n_prev).normalize();
                let fn_est = mat.contact_modulus * ri.min(rj) * 0.01 * 3.0;
                state.touching = true;
                state.normal_prev = n_prev;
                state.normal_force = fn_est;
                state.shear_force = t * (rng.random_range(0.0..2.0) * mat.friction * fn_est);
                if kind == 2 {
                    state.shear_force = V3::new(-0.0, 0.0, -0.0);
                    cov.at_rest_with_negative_zero_shear += 1;
                }
            }
            match kind {
                0 => cov.new_contacts += 1,
                4 => cov.separating += 1,
                5 => cov.apart += 1,
                3 => cov.large_rotation += 1,
                _ => cov.continuing += 1,
            }
            slots.push(ContactSlot { state });
            pairs.push([2 * m as u32, 2 * m as u32 + 1]);
        }
        let mut particles = Particles::new(&pos, &rad, 2600.0);
        particles.velocity = vel;
        particles.angular_velocity = spin;
        let overlapping = slots.iter().map(|s| s.state.touching).collect();
        let aux = vec![ContactAuxState::default(); slots.len()];
        let forces = (0..slots.len())
            .map(|_| PairForce {
                force_on_j: unit(&mut rng),
                torque_on_i: unit(&mut rng),
                torque_on_j: unit(&mut rng),
            })
            .collect();
        (
            Case {
                particles,
                slots,
                aux,
                forces,
                overlapping,
                pairs,
            },
            cov,
        )
    }

    fn bits(c: &Case) -> (Vec<u8>, Vec<u64>, Vec<bool>) {
        let forces = c
            .forces
            .iter()
            .flat_map(|f| {
                [f.force_on_j, f.torque_on_i, f.torque_on_j]
                    .into_iter()
                    .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            })
            .collect();
        (
            bincode::serialize(&(&c.slots, &c.aux)).unwrap(),
            forces,
            c.overlapping.clone(),
        )
    }

    fn per_pair_stage(c: &mut Case, mat: &Material, dt: f64) {
        let law = ContactLaw::LINEAR;
        for k in 0..c.slots.len() {
            update_contact_pair(
                &c.particles,
                mat,
                &law,
                dt,
                (&mut c.slots[k], &mut c.aux[k]),
                &mut c.forces[k],
                &mut c.overlapping[k],
                c.pairs[k],
            );
        }
    }

    fn batched_stage(c: &mut Case, mat: &Material, dt: f64, lanes: BatchLanes) {
        let law = ContactLaw::LINEAR;
        let p = &c.particles;
        let per_pair =
            |s: (&mut ContactSlot, &mut ContactAuxState),
             f: &mut PairForce,
             o: &mut bool,
             pair: [u32; 2]| { update_contact_pair(p, mat, &law, dt, s, f, o, pair) };
        let constants = LinearConstants::new(mat, dt);
        with_chunk_scratch(|scratch| {
            let ChunkScratch { forces, lists } = scratch;
            for ((((s, a), f), o), pr) in c
                .slots
                .chunks_mut(CHUNK)
                .zip(c.aux.chunks_mut(CHUNK))
                .zip(c.forces.chunks_mut(CHUNK))
                .zip(c.overlapping.chunks_mut(CHUNK))
                .zip(c.pairs.chunks(CHUNK))
            {
                let was: Vec<bool> = o.to_vec();
                run_chunk(
                    lanes,
                    p,
                    &constants,
                    (s, a),
                    forces,
                    o,
                    pr,
                    &per_pair,
                    lists,
                );
                // The per-pair code's outputs: this step's force for touching pairs, zero for
                // pairs that separated, untouched for the rest.
                for (t, &k) in lists.touching().iter().enumerate() {
                    f[k as usize] = forces.get(t);
                }
                for &k in lists.separated() {
                    f[k as usize] = PairForce::default();
                }
                let touching: Vec<u32> = (0..o.len() as u32).filter(|&k| o[k as usize]).collect();
                let separated: Vec<u32> = (0..o.len() as u32)
                    .filter(|&k| was[k as usize] && !o[k as usize])
                    .collect();
                assert_eq!(lists.touching(), touching.as_slice());
                assert_eq!(lists.separated(), separated.as_slice());
            }
        });
    }

    /// The eight-lane kernels give the per-pair law's slots, forces and flags bit for bit, over
    /// new, continuing, sliding, separating and apart pairs, a stored −0 shear force, frame
    /// rotations beyond the Taylor range and rounded overlaps that are not positive; several
    /// chunks and a short last batch.
    #[test]
    fn batched_linear_contacts_equal_the_per_pair_law_bit_for_bit() {
        let mat = Material {
            bonded: false,
            ..Material::reference()
        };
        let dt = 2e-8;
        let (reference, cov) = case(2 * CHUNK + 333, 11, &mat, dt);
        assert!(
            cov.new_contacts > 50
                && cov.continuing > 50
                && cov.at_rest_with_negative_zero_shear > 50
                && cov.separating > 50
                && cov.apart > 50
                && cov.large_rotation > 50
                && cov.rounded_overlap_not_positive > 50,
            "{cov:?}"
        );
        let mut expected = reference.clone();
        per_pair_stage(&mut expected, &mat, dt);
        let sliding = expected.slots.iter().filter(|s| s.state.sliding).count();
        let touching = expected.slots.iter().filter(|s| s.state.touching).count();
        assert!(
            sliding > 100 && touching - sliding > 100,
            "{sliding} of {touching}"
        );
        let mut lanes = vec![BatchLanes::Portable];
        if avx512_available() {
            lanes.push(BatchLanes::Avx512);
        } else {
            eprintln!("this CPU has no AVX-512F: only the portable lanes are compared");
        }
        let mut twice = expected.clone();
        per_pair_stage(&mut twice, &mat, dt);
        for l in lanes {
            let mut got = reference.clone();
            batched_stage(&mut got, &mat, dt, l);
            assert!(
                bits(&got) == bits(&expected),
                "{l:?} lanes differ from the per-pair law"
            );
            // A second step sees the first one's history (and the pairs it ended).
            batched_stage(&mut got, &mat, dt, l);
            assert!(
                bits(&got) == bits(&twice),
                "{l:?} lanes differ in the second step"
            );
        }
    }

    #[test]
    fn avx512_kernel_is_refused_by_name_on_a_cpu_without_it() {
        match ContactKernel::Avx512.resolve() {
            Ok(l) => assert!(avx512_available() && l == Some(BatchLanes::Avx512)),
            Err(e) => assert!(!avx512_available() && e.contains("avx512"), "{e}"),
        }
        assert_eq!(ContactKernel::PerPair.resolve(), Ok(None));
        assert_eq!(
            ContactKernel::Portable.resolve(),
            Ok(Some(BatchLanes::Portable))
        );
    }
}

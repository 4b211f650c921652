//! One chunk of candidate slots through the batched contact stage ([`run_chunk`]): the overlap
//! pass, the touching pairs eight at a time through [`super::linear_kernel`], the history scattered
//! back, and the forces stored in list order ([`ChunkForces`], [`ChunkLists`]) in a per-thread
//! scratch ([`with_chunk_scratch`]) that the bond stage uses too.

use super::setup::ChunkSetup;
use super::{BatchLanes, LinearConstants, LinearLanes, ParticleSource, linear_kernel};
use crate::engine::PairForce;
use crate::engine::V3;
use crate::engine::blocks::{BlockResultants, CrossRecords};
use crate::engine::contacts::ContactSlot;
use crate::engine::lanes::{
    LANES, Lanes, Portable, V3Lanes, avx2_available, avx512_available, simd_entries,
};
use crate::engine::laws::ContactAuxState;
use crate::engine::particles::Particles;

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
        #[cfg(target_arch = "x86_64")]
        BatchLanes::Avx2 => {
            assert!(avx2_available(), "AVX2 lanes on a CPU without AVX2");
            // SAFETY: the CPU has AVX2.
            unsafe { run_chunk_avx2(p, c, history, forces, overlapping, pairs, per_pair, lists) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        BatchLanes::Avx512 | BatchLanes::Avx2 => {
            unreachable!("x86-64 lanes are never resolved off x86-64")
        }
    }
}

simd_entries!(#[allow(clippy::too_many_arguments)] [run_chunk_avx2, run_chunk_avx512] (
    p: &Particles,
    c: &LinearConstants,
    history: (&mut [ContactSlot], &mut [ContactAuxState]),
    forces: &mut ChunkForces,
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    per_pair: &PerPair<'_>,
    lists: &mut ChunkLists,
) => run_chunk_in);

/// Offset of a field in f64 units (the batched stages gather and scatter f64 fields of their
/// stores by it).
macro_rules! f64_offset {
    ($t:ty, $($f:tt).+) => {{
        let bytes = std::mem::offset_of!($t, $($f).+);
        assert!(bytes.is_multiple_of(8));
        bytes / 8
    }};
}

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

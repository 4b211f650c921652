//! Store of particle–particle contact candidates with persistent history keyed by the sorted pair
//! (i < j). The candidate list is the Verlet list (pairs closer than Ri + Rj + skin); only the pairs
//! that overlap carry force. On every neighbour-list rebuild the history of pairs that are still
//! candidates is carried over by a merge of the two sorted lists.
//!
//! The store is a set of parallel arrays, one entry per candidate, so that the contact stage only
//! loads what it uses: the compact pair list (8 bytes) for every candidate, and the hot history
//! ([`ContactSlot`], one 64-byte cache line) only for the pairs that touch. The history of
//! optional effects ([`ContactAuxState`]) is a separate array, loaded only by laws that use it.

use super::PairForce;
use super::assign;
use super::blocks::{Block, BlockIncidence, CrossRecords};
use super::contact_batch::{
    BatchLanes, CHUNK, ChunkScratch, LinearConstants, PerPair, run_chunk, with_chunk_scratch,
};
use super::geom::pair_geom;
use super::laws::{ContactAuxState, ContactLaw, ContactState};
use super::params::Material;
use super::particles::Particles;
use serde::{Deserialize, Serialize};

/// The hot history of one candidate pair, aligned to a 64-byte cache line (its pair is the entry
/// of [`ContactStore::pairs`] with the same index).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[repr(C, align(64))]
pub struct ContactSlot {
    /// History.
    pub state: ContactState,
}

const _: () = assert!(std::mem::size_of::<ContactSlot>() == 64);

/// Contact candidates, their cross-block force records and the block structure.
#[derive(Debug, Clone, Default)]
pub struct ContactStore {
    /// History of the candidate pairs, in the order of `pairs`.
    pub slots: Vec<ContactSlot>,
    /// History of optional effects, one per slot ([`ContactAuxState`]; all zero unless the contact
    /// law has such an effect).
    pub aux: Vec<ContactAuxState>,
    /// Cross records, one per slot whose j lies in a later block than i, in slot order
    /// ([`crate::engine::blocks`]): the last force of the pair while it touches, zero while it is
    /// apart (zeroed once when it separates). Pairs inside one block add their force to the
    /// particles directly and have no record.
    pub cross_records: Vec<PairForce>,
    /// Whether the pair overlapped in the last step; equals the slot's `state.touching` between
    /// steps.
    pub overlapping: Vec<bool>,
    /// `(i, j)` of every slot (i < j), sorted; the contact stage streams through it so that the
    /// history of pairs that do not touch is never loaded.
    pub pairs: Vec<[u32; 2]>,
    /// Blocks of the owner-block force sums and the per-particle lists of cross records.
    pub incidence: BlockIncidence,
}

impl ContactStore {
    /// Replace the candidate list by `pairs` (sorted by (i, j), i < j), keeping the history of
    /// pairs present in both lists.
    pub fn rebuild(&mut self, pairs: &[(u32, u32)], n_particles: usize) {
        let old_pairs = std::mem::take(&mut self.pairs);
        let old_slots = std::mem::take(&mut self.slots);
        let old_aux = std::mem::take(&mut self.aux);
        let mut slots = Vec::with_capacity(pairs.len());
        let mut aux = Vec::with_capacity(pairs.len());
        let mut k = 0usize;
        for &(i, j) in pairs {
            while k < old_pairs.len() && (old_pairs[k][0], old_pairs[k][1]) < (i, j) {
                k += 1;
            }
            if k < old_pairs.len() && old_pairs[k] == [i, j] {
                slots.push(old_slots[k]);
                aux.push(old_aux[k]);
            } else {
                slots.push(ContactSlot::default());
                aux.push(ContactAuxState::default());
            }
        }
        let pairs = pairs.iter().map(|&(i, j)| [i, j]).collect();
        *self = Self::from_parts(pairs, slots, aux, n_particles);
    }

    /// Store with exactly these candidates (sorted pairs), their history and their effect
    /// history (a restored checkpoint); cross records zero, incidence rebuilt. Panics if the
    /// three lists differ in length.
    pub fn from_parts(
        pairs: Vec<[u32; 2]>,
        slots: Vec<ContactSlot>,
        aux: Vec<ContactAuxState>,
        n_particles: usize,
    ) -> Self {
        assert!(
            slots.len() == pairs.len() && aux.len() == pairs.len(),
            "contact store lists of different lengths"
        );
        let incidence = BlockIncidence::build(n_particles, pairs.iter().map(|&[i, j]| (i, j)));
        Self {
            cross_records: vec![PairForce::default(); incidence.cross_slots()],
            overlapping: slots.iter().map(|s| s.state.touching).collect(),
            pairs,
            slots,
            aux,
            incidence,
        }
    }

    /// Number of pairs currently touching.
    pub fn touching(&self) -> usize {
        self.slots.iter().filter(|s| s.state.touching).count()
    }
}

/// The contact stage for one candidate slot (the per-pair path, any contact law): overlap test
/// d² < (Ri + Rj)², history reset and force zeroed once when the pair separates, else
/// [`pair_geom`] → [`assign::sphere_contact`] → [`ContactLaw::force`]. `overlapping` is the slot's
/// flag in [`ContactStore::overlapping`] and `out` receives its force (written when the pair
/// touches or has just separated).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn update_contact_pair(
    p: &Particles,
    mat: &Material,
    law: &ContactLaw,
    dt: f64,
    (slot, aux): (&mut ContactSlot, &mut ContactAuxState),
    out: &mut PairForce,
    overlapping: &mut bool,
    [i, j]: [u32; 2],
) {
    let (i, j) = (i as usize, j as usize);
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let delta = p.position[j] - p.position[i];
    let d2 = delta.norm_squared();
    let rsum = ri + rj;
    let was_touching = *overlapping;
    *overlapping = d2 < rsum * rsum;
    if !*overlapping {
        // The force of a pair that stopped touching is zeroed once; it stays zero (untouched)
        // while the pair is apart.
        if was_touching {
            slot.state = Default::default();
            *aux = Default::default();
            *out = PairForce::default();
        }
        return;
    }
    let g = pair_geom(
        delta,
        d2.sqrt(),
        ri,
        rj,
        &p.velocity[i],
        &p.velocity[j],
        &p.angular_velocity[i],
        &p.angular_velocity[j],
    );
    let cp = assign::sphere_contact(mat, ri, rj);
    *out = law.force(&g, &cp, dt, &mut slot.state, aux);
}

/// Slot data of one block of the contact store: history, effect history, overlap flags, pairs,
/// cross records.
pub type ContactBlockSlots<'a> = (
    &'a mut [ContactSlot],
    &'a mut [ContactAuxState],
    &'a mut [bool],
    &'a [[u32; 2]],
    CrossRecords<'a>,
);

/// The contact stage for one block ([`crate::engine::blocks`]): its particles' resultants are
/// set to zero, then chunk by chunk its slots go through the law (the eight-lane kernel when
/// `lanes` is given, else [`update_contact_pair`]) and every touching pair's force is added in
/// slot order; a cross pair that separated gets its record zeroed.
pub fn contact_block(
    lanes: Option<BatchLanes>,
    p: &Particles,
    constants: &LinearConstants,
    per_pair: &PerPair<'_>,
    block: Block<'_, ContactBlockSlots<'_>>,
) {
    let Block {
        slots: (slots, aux, overlapping, pairs, mut records),
        mut resultants,
    } = block;
    resultants.zero();
    with_chunk_scratch(|scratch| {
        for start in (0..slots.len()).step_by(CHUNK) {
            let r = start..(start + CHUNK).min(slots.len());
            let (s, o) = (&mut slots[r.clone()], &mut overlapping[r.clone()]);
            let (pr, mut rec) = (&pairs[r.clone()], records.range(r.clone()));
            let a = &mut aux[r.clone()];
            match lanes {
                Some(lanes) => {
                    let ChunkScratch { forces, lists } = &mut *scratch;
                    run_chunk(lanes, p, constants, (s, a), forces, o, pr, per_pair, lists)
                }
                None => {
                    // The per-pair code fills the same lists and forces.
                    scratch.clear_lists();
                    for k in 0..r.len() {
                        let was_touching = o[k];
                        let mut pf = PairForce::default();
                        per_pair((&mut s[k], &mut a[k]), &mut pf, &mut o[k], pr[k]);
                        if o[k] {
                            scratch.push_active(k, &pf);
                        } else if was_touching {
                            scratch.push_inactive(k);
                        }
                    }
                }
            }
            scratch.sum_into(&mut resultants, |k| pr[k], &mut rec);
        }
    });
}

//! Store of particle–particle contact candidates with persistent history keyed by the sorted pair
//! (i < j). The candidate list is the Verlet list (pairs closer than Ri + Rj + skin); only the pairs
//! that overlap carry force. On every neighbour-list rebuild the history of pairs that are still
//! candidates is carried over by a merge of the two sorted lists.

use super::PairForce;
use super::adjacency::Adjacency;
use super::assign;
use super::geom::pair_geom;
use super::laws::{ContactLaw, ContactState};
use super::particles::Particles;
use crate::config::Material;
use serde::{Deserialize, Serialize};

/// One candidate pair and its contact history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactSlot {
    /// Lower particle index.
    pub i: u32,
    /// Higher particle index.
    pub j: u32,
    /// History.
    pub state: ContactState,
}

/// Contact candidates, per-slot force output and per-particle incidence.
#[derive(Debug, Clone, Default)]
pub struct ContactStore {
    /// Candidate pairs sorted by (i, j).
    pub slots: Vec<ContactSlot>,
    /// Force output of the last step, one per slot (zero for pairs apart: the contact stage
    /// zeroes it once when a pair separates and then leaves it alone).
    pub forces: Vec<PairForce>,
    /// Whether the pair overlapped in the last step; equals the slot's `state.touching` between
    /// steps.
    pub overlapping: Vec<bool>,
    /// `(i, j)` of every slot, a compact copy the contact stage streams through so that the
    /// history of pairs that do not touch is never loaded.
    pub pairs: Vec<[u32; 2]>,
    /// Incidence lists for the gather.
    pub adjacency: Adjacency,
}

impl ContactStore {
    /// Replace the candidate list by `pairs` (sorted by (i, j), i < j), keeping the history of
    /// pairs present in both lists.
    pub fn rebuild(&mut self, pairs: &[(u32, u32)], n_particles: usize) {
        let old = std::mem::take(&mut self.slots);
        let mut slots = Vec::with_capacity(pairs.len());
        let mut k = 0usize;
        for &(i, j) in pairs {
            while k < old.len() && (old[k].i, old[k].j) < (i, j) {
                k += 1;
            }
            let state = if k < old.len() && (old[k].i, old[k].j) == (i, j) {
                old[k].state
            } else {
                ContactState::default()
            };
            slots.push(ContactSlot { i, j, state });
        }
        self.slots = slots;
        self.forces.clear();
        self.forces.resize(self.slots.len(), PairForce::default());
        self.overlapping.clear();
        self.overlapping
            .extend(self.slots.iter().map(|s| s.state.touching));
        self.pairs.clear();
        self.pairs.extend(self.slots.iter().map(|s| [s.i, s.j]));
        self.adjacency = Adjacency::build(n_particles, self.slots.iter().map(|s| (s.i, s.j)));
    }

    /// Store with exactly these slots (a restored checkpoint), incidence rebuilt.
    pub fn from_slots(slots: Vec<ContactSlot>, n_particles: usize) -> Self {
        let adjacency = Adjacency::build(n_particles, slots.iter().map(|s| (s.i, s.j)));
        Self {
            forces: vec![PairForce::default(); slots.len()],
            overlapping: slots.iter().map(|s| s.state.touching).collect(),
            pairs: slots.iter().map(|s| [s.i, s.j]).collect(),
            slots,
            adjacency,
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
/// flag in [`ContactStore::overlapping`] and `out` its force.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn update_contact_pair(
    p: &Particles,
    mat: &Material,
    law: &ContactLaw,
    dt: f64,
    slot: &mut ContactSlot,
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
    *out = law.force(&g, &cp, dt, &mut slot.state);
}

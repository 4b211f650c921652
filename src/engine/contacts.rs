//! Store of particle–particle contact candidates with persistent history keyed by the sorted pair
//! (i < j). The candidate list is the Verlet list (pairs closer than Ri + Rj + skin); only the pairs
//! that overlap carry force. On every neighbour-list rebuild the history of pairs that are still
//! candidates is carried over by a merge of the two sorted lists.

use super::PairForce;
use super::adjacency::Adjacency;
use super::laws::ContactState;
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

//! Per-particle incidence (CSR) over an interaction store whose pairs are sorted by (i, j), used to
//! gather pair forces into particle resultants in a fixed order. Particle p first sums the
//! contiguous block of slots where it is `i` (a sequential read), then the slots where it is `j`
//! in increasing slot order, so the floating-point result is the same whatever the number of
//! threads.

use super::{PairForce, V3};

/// Incidence lists: `i_start[p]..i_start[p+1]` are the slots with i = p (contiguous because the
/// store is sorted by i); `j_slots[j_start[p]..j_start[p+1]]` the slots with j = p, ascending.
#[derive(Debug, Clone, Default)]
pub struct Adjacency {
    i_start: Vec<u32>,
    j_start: Vec<u32>,
    j_slots: Vec<u32>,
}

impl Adjacency {
    /// Build from the pair list `(i, j)` of a store over `n` particles. Panics if the pairs are not
    /// sorted by `i` (every store keeps them sorted by (i, j)).
    pub fn build(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Self {
        let mut i_start = vec![0u32; n + 1];
        let mut j_start = vec![0u32; n + 1];
        let mut last_i = 0u32;
        for (i, j) in pairs.clone() {
            assert!(i >= last_i, "interaction store not sorted by i");
            last_i = i;
            i_start[i as usize + 1] += 1;
            j_start[j as usize + 1] += 1;
        }
        for p in 0..n {
            i_start[p + 1] += i_start[p];
            j_start[p + 1] += j_start[p];
        }
        let mut fill = j_start.clone();
        let mut j_slots = vec![0u32; j_start[n] as usize];
        for (k, (_, j)) in pairs.enumerate() {
            j_slots[fill[j as usize] as usize] = k as u32;
            fill[j as usize] += 1;
        }
        Self {
            i_start,
            j_start,
            j_slots,
        }
    }

    /// Add this store's contributions to particle `p`'s force and torque.
    #[inline(always)]
    pub fn accumulate(&self, p: usize, forces: &[PairForce], force: &mut V3, torque: &mut V3) {
        let (a, b) = (self.i_start[p] as usize, self.i_start[p + 1] as usize);
        for pf in &forces[a..b] {
            *force -= pf.force_on_j;
            *torque += pf.torque_on_i;
        }
        let (a, b) = (self.j_start[p] as usize, self.j_start[p + 1] as usize);
        for &k in &self.j_slots[a..b] {
            let pf = &forces[k as usize];
            *force += pf.force_on_j;
            *torque += pf.torque_on_j;
        }
    }

    /// Number of interactions of particle `p` in this store.
    pub fn degree(&self, p: usize) -> usize {
        (self.i_start[p + 1] - self.i_start[p] + self.j_start[p + 1] - self.j_start[p]) as usize
    }
}

//! Per-particle incidence lists (CSR) over an interaction store, used to gather pair forces into
//! particle resultants in a fixed order. Each particle sums its interactions in increasing slot
//! index, so the floating-point result is the same whatever the number of threads.

use super::{PairForce, V3};

/// Compressed incidence: for particle p, `entries[start[p]..start[p+1]]` lists `(slot << 1) | side`
/// with side 0 when p is the pair's `i`, 1 when it is `j`, in increasing slot order.
#[derive(Debug, Clone, Default)]
pub struct Adjacency {
    start: Vec<u32>,
    entries: Vec<u32>,
}

impl Adjacency {
    /// Build from the pair list `(i, j)` of an interaction store over `n` particles.
    pub fn build(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Self {
        let mut start = vec![0u32; n + 1];
        for (i, j) in pairs.clone() {
            start[i as usize + 1] += 1;
            start[j as usize + 1] += 1;
        }
        for p in 0..n {
            start[p + 1] += start[p];
        }
        let mut fill = start.clone();
        let mut entries = vec![0u32; start[n] as usize];
        for (k, (i, j)) in pairs.enumerate() {
            let k = k as u32;
            entries[fill[i as usize] as usize] = k << 1;
            fill[i as usize] += 1;
            entries[fill[j as usize] as usize] = (k << 1) | 1;
            fill[j as usize] += 1;
        }
        Self { start, entries }
    }

    /// Add this store's contributions to particle `p`'s force and torque.
    #[inline]
    pub fn accumulate(&self, p: usize, forces: &[PairForce], force: &mut V3, torque: &mut V3) {
        let (a, b) = (self.start[p] as usize, self.start[p + 1] as usize);
        for &e in &self.entries[a..b] {
            let pf = &forces[(e >> 1) as usize];
            if e & 1 == 0 {
                *force -= pf.force_on_j;
                *torque += pf.torque_on_i;
            } else {
                *force += pf.force_on_j;
                *torque += pf.torque_on_j;
            }
        }
    }

    /// Slots incident to particle `p` (with side bit), in increasing slot order.
    pub fn incident(&self, p: usize) -> &[u32] {
        &self.entries[self.start[p] as usize..self.start[p + 1] as usize]
    }
}

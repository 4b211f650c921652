//! Owner-block force accumulation: the resultant force and torque of every particle summed in one
//! fixed order, in parallel, without atomics and without streaming a per-pair force array through
//! memory.
//!
//! Particles are cut into blocks of consecutive indices, block b = [b·L, (b+1)·L), with the block
//! length L = [`block_len`]\(n) a function of the particle count n alone (never of the thread
//! count). A pair (i < j) of a store sorted by (i, j) belongs to the block of i, so each block owns
//! one contiguous range of slots. One task per block runs its slots through the interaction law and
//! adds each pair's force F_ij on j [N] and torques T_i, T_j [N·m] at once, in slot order:
//!
//! - F_i −= F_ij and T_i += T_i (i is always in the block),
//! - F_j += F_ij and T_j += T_j when j is in the same block,
//! - otherwise (j in a later block) the pair's force is written to the slot's *cross record*, and
//!   the integrate stage adds the records of particle j in increasing slot order.
//!
//! Only cross slots have a record: the records form one compact array in slot order (slot k's is
//! entry `cross_rank[k]`, the number of cross slots before k), so a block owns a contiguous range
//! of it and the integrate stage reads a small array (on the bench specimen 14 % of the contact
//! candidates cross, 72 B each) instead of picking lines out of one record per slot.
//!
//! The resultant of particle p is therefore, in exactly this order: the contacts of p's block, the
//! bonds of p's block (each in slot order), the walls, then the contact records and the bond
//! records from earlier blocks (each in slot order). The order depends only on n and the pair
//! lists, so the sums are bit-identical whatever the number of threads. With particles sorted
//! spatially (genesis and the bench sort them) most pairs stay inside their block and few records
//! are written and read. This is the owner-computes force decomposition of domain-decomposed MD
//! codes (LAMMPS with `newton on` sends ghost forces back to their owner), with the ghost exchange
//! replaced by records summed in a fixed order.
//!
//! Scheduling: the blocks are of equal length and their number is even (so that two threads can
//! take equal halves), and the fork–join over a block range splits it at the boundary nearest to
//! half of its slots. On two threads this took the contact stage from 1.77× to 1.94× its
//! one-thread speed on the bench specimen (nine blocks of 1,024 particles and one of 335 had
//! left one thread 5 blocks' work against 4.3). Which thread runs a block never changes a sum.

use super::{PairForce, V3};
use std::ops::Range;

/// Target block length [particles]. On the spatially sorted 9,551-sphere bench specimen about
/// 1,000 gives 10 blocks (enough for two threads to share) with 14 % of the contact candidates
/// crossing into a later block (28 % with 512).
pub const TARGET_BLOCK_PARTICLES: usize = 1024;
/// Largest number of blocks: bounds the task count on large specimens.
pub const MAX_BLOCKS: usize = 64;

/// Number of blocks for n particles: B = ⌈n / max(1024, ⌈n / 64⌉)⌉, rounded up to an even number
/// when B > 1, so that two threads can take equal halves.
pub fn block_count(n: usize) -> usize {
    let b = n.div_ceil(TARGET_BLOCK_PARTICLES.max(n.div_ceil(MAX_BLOCKS)));
    if b > 1 { b + b % 2 } else { b }
}

/// Block length L [particles] for n particles: ⌈n / B⌉ with B = [`block_count`]\(n), so the
/// blocks are of equal length (the last one up to B − 1 shorter).
pub fn block_len(n: usize) -> usize {
    n.div_ceil(block_count(n).max(1)).max(1)
}

/// The block structure of one interaction store over n particles.
#[derive(Debug, Clone, Default)]
pub struct BlockIncidence {
    block_len: usize,
    particles: usize,
    /// First slot of each block; `blocks() + 1` entries.
    block_start: Vec<u32>,
    /// `cross_records[cross_start[p]..cross_start[p + 1]]`: the records of the slots with j = p
    /// and i in an earlier block, in ascending slot order.
    cross_start: Vec<u32>,
    cross_records: Vec<u32>,
    /// `cross_rank[k]`: number of cross slots before slot k, `slots + 1` entries; the record of a
    /// cross slot k is entry `cross_rank[k]` of the store's record array.
    cross_rank: Vec<u32>,
}

impl BlockIncidence {
    /// The block at which to split `blocks` (at least two) into two tasks of about equal work:
    /// the inner block boundary nearest to half of the range's slots. The split decides only
    /// which thread runs which block, never the sums.
    fn balanced_split(&self, blocks: Range<usize>) -> usize {
        let first = self.block_start[blocks.start];
        let half = first + (self.block_start[blocks.end] - first) / 2;
        let inner = blocks.start + 1..blocks.end;
        let past = inner.start + self.block_start[inner.clone()].partition_point(|&s| s < half);
        // The boundaries on either side of half, kept inside the range; the nearer one wins.
        let (below, above) = (
            past.saturating_sub(1).max(inner.start),
            past.min(inner.end - 1),
        );
        let distance = |b: usize| self.block_start[b].abs_diff(half);
        if distance(below) <= distance(above) {
            below
        } else {
            above
        }
    }

    /// Build from the pair list `(i, j)`, i < j, of a store over `n` particles. Panics if the pairs
    /// are not sorted by `i` (every store keeps them sorted by (i, j)).
    pub fn build(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Self {
        let block_len = block_len(n);
        let blocks = n.div_ceil(block_len);
        let mut block_start = vec![0u32; blocks + 1];
        let mut cross_start = vec![0u32; n + 1];
        let mut last_i = 0u32;
        let mut slots = 0u32;
        for (i, j) in pairs.clone() {
            assert!(i >= last_i, "interaction store not sorted by i");
            assert!(
                i < j && (j as usize) < n,
                "pair ({i}, {j}) outside 0 ≤ i < j < {n}"
            );
            last_i = i;
            block_start[i as usize / block_len + 1] += 1;
            if j as usize / block_len != i as usize / block_len {
                cross_start[j as usize + 1] += 1;
            }
            slots += 1;
        }
        for b in 0..blocks {
            block_start[b + 1] += block_start[b];
        }
        for p in 0..n {
            cross_start[p + 1] += cross_start[p];
        }
        debug_assert_eq!(block_start[blocks], slots);
        let mut fill = cross_start.clone();
        let mut cross_records = vec![0u32; cross_start[n] as usize];
        let mut cross_rank = Vec::with_capacity(slots as usize + 1);
        let mut rank = 0u32;
        for (i, j) in pairs {
            cross_rank.push(rank);
            if j as usize / block_len != i as usize / block_len {
                cross_records[fill[j as usize] as usize] = rank;
                fill[j as usize] += 1;
                rank += 1;
            }
        }
        cross_rank.push(rank);
        Self {
            block_len,
            particles: n,
            block_start,
            cross_start,
            cross_records,
            cross_rank,
        }
    }

    /// Number of blocks.
    pub fn blocks(&self) -> usize {
        self.block_start.len().saturating_sub(1)
    }

    /// Particle range of block `b`.
    pub fn particle_range(&self, b: usize) -> Range<usize> {
        b * self.block_len..((b + 1) * self.block_len).min(self.particles)
    }

    /// Slot range of block `b`.
    pub fn slot_range(&self, b: usize) -> Range<usize> {
        self.block_start[b] as usize..self.block_start[b + 1] as usize
    }

    /// Number of slots whose j lies in a later block than i (their forces go through records):
    /// the length of the store's record array.
    pub fn cross_slots(&self) -> usize {
        self.cross_records.len()
    }

    /// The record array of a store with this structure, as the block stages write it (`records`
    /// has one entry per cross slot).
    pub fn records<'a>(&'a self, records: &'a mut [PairForce]) -> CrossRecords<'a> {
        assert_eq!(
            records.len(),
            self.cross_records.len(),
            "record array does not match the store's cross slots"
        );
        CrossRecords {
            records,
            rank: &self.cross_rank,
        }
    }

    /// Add the cross records of particle `p` (slots with j = p from earlier blocks) to its
    /// resultant, in increasing slot order.
    #[inline(always)]
    pub fn gather_cross(&self, p: usize, records: &[PairForce], force: &mut V3, torque: &mut V3) {
        let (a, b) = (
            self.cross_start[p] as usize,
            self.cross_start[p + 1] as usize,
        );
        for &r in &self.cross_records[a..b] {
            let pf = &records[r as usize];
            *force += pf.force_on_j;
            *torque += pf.torque_on_j;
        }
    }
}

/// The cross records of a range of slots (contiguous in the store's record array), addressed by
/// slot: [`BlockIncidence::records`], split with the range's other slot data.
pub struct CrossRecords<'a> {
    records: &'a mut [PairForce],
    /// `cross_rank` of the range's slots and of the slot after it.
    rank: &'a [u32],
}

impl<'a> CrossRecords<'a> {
    #[inline(always)]
    fn index(&self, k: usize) -> usize {
        (self.rank[k] - self.rank[0]) as usize
    }

    /// The record of slot k of the range (which must be a cross slot: the record of another
    /// slot is its next cross slot's).
    #[inline(always)]
    pub fn set(&mut self, k: usize, pf: PairForce) {
        let r = self.index(k);
        self.records[r] = pf;
    }

    /// The records of the sub-range `slots` of this range.
    #[inline(always)]
    pub fn range(&mut self, slots: Range<usize>) -> CrossRecords<'_> {
        let (a, b) = (self.index(slots.start), self.index(slots.end));
        CrossRecords {
            records: &mut self.records[a..b],
            rank: &self.rank[slots.start..=slots.end],
        }
    }
}

/// Per-slot data of a store that a block range can be split into (slices of the slot arrays).
pub trait SlotSplit: Sized + Send {
    /// Split at slot `k` (relative to the start of `self`).
    fn split_slots(self, k: usize) -> (Self, Self);
}

impl<T: Send> SlotSplit for &mut [T] {
    fn split_slots(self, k: usize) -> (Self, Self) {
        self.split_at_mut(k)
    }
}

impl<T: Sync> SlotSplit for &[T] {
    fn split_slots(self, k: usize) -> (Self, Self) {
        self.split_at(k)
    }
}

impl SlotSplit for CrossRecords<'_> {
    fn split_slots(self, k: usize) -> (Self, Self) {
        let at = (self.rank[k] - self.rank[0]) as usize;
        let (r0, r1) = self.records.split_at_mut(at);
        (
            CrossRecords {
                records: r0,
                rank: &self.rank[..=k],
            },
            CrossRecords {
                records: r1,
                rank: &self.rank[k..],
            },
        )
    }
}

impl<A: SlotSplit, B: SlotSplit> SlotSplit for (A, B) {
    fn split_slots(self, k: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_slots(k);
        let (b0, b1) = self.1.split_slots(k);
        ((a0, b0), (a1, b1))
    }
}

impl<A: SlotSplit, B: SlotSplit, C: SlotSplit> SlotSplit for (A, B, C) {
    fn split_slots(self, k: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_slots(k);
        let (b0, b1) = self.1.split_slots(k);
        let (c0, c1) = self.2.split_slots(k);
        ((a0, b0, c0), (a1, b1, c1))
    }
}

impl<A: SlotSplit, B: SlotSplit, C: SlotSplit, D: SlotSplit> SlotSplit for (A, B, C, D) {
    fn split_slots(self, k: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_slots(k);
        let (b0, b1) = self.1.split_slots(k);
        let (c0, c1) = self.2.split_slots(k);
        let (d0, d1) = self.3.split_slots(k);
        ((a0, b0, c0, d0), (a1, b1, c1, d1))
    }
}

impl<A: SlotSplit, B: SlotSplit, C: SlotSplit, D: SlotSplit, E: SlotSplit> SlotSplit
    for (A, B, C, D, E)
{
    fn split_slots(self, k: usize) -> (Self, Self) {
        let ((a0, b0), (a1, b1)) = (self.0, self.1).split_slots(k);
        let ((c0, d0, e0), (c1, d1, e1)) = (self.2, self.3, self.4).split_slots(k);
        ((a0, b0, c0, d0, e0), (a1, b1, c1, d1, e1))
    }
}

/// A range of blocks: its slot data and its particles' resultants.
pub struct Block<'a, S> {
    /// Per-slot data of the range's slots.
    pub slots: S,
    /// Resultants accumulated for the range's particles.
    pub resultants: BlockResultants<'a>,
}

/// Force and torque of one block's particles while its pairs are summed.
pub struct BlockResultants<'a> {
    first: usize,
    force: &'a mut [V3],
    torque: &'a mut [V3],
}

impl<'a> BlockResultants<'a> {
    fn split_at(self, at: usize) -> (Self, Self) {
        let (f0, f1) = self.force.split_at_mut(at);
        let (t0, t1) = self.torque.split_at_mut(at);
        (
            Self {
                first: self.first,
                force: f0,
                torque: t0,
            },
            Self {
                first: self.first + at,
                force: f1,
                torque: t1,
            },
        )
    }

    /// Set all resultants to zero (the first stage of a step does this).
    pub fn zero(&mut self) {
        self.force.fill(V3::zeros());
        self.torque.fill(V3::zeros());
    }

    /// Add `n` pair forces, in slot order: entry t is `entry(t) = (slot k, pair (i, j), force)`.
    /// The force goes to i, and to j if j is in this block; otherwise into slot k's record.
    ///
    /// All pairs (i, ·) of one particle i are consecutive, so their i-side terms are summed in
    /// registers and stored once when the run of i ends. The sequence of operations on every
    /// resultant is the same as adding each term in memory: the j-side terms of particle i all
    /// come from earlier slots (they have a smaller i), and within a run j > i.
    #[inline(always)]
    pub fn add_in_order(
        &mut self,
        n: usize,
        entry: impl Fn(usize) -> (usize, [u32; 2], PairForce),
        records: &mut CrossRecords<'_>,
    ) {
        let (first, block) = (self.first, self.force.len());
        let mut run = usize::MAX;
        let (mut run_force, mut run_torque) = (V3::zeros(), V3::zeros());
        for t in 0..n {
            let (k, [i, j], pf) = entry(t);
            let i = i as usize - first;
            if i != run {
                if run != usize::MAX {
                    self.force[run] = run_force;
                    self.torque[run] = run_torque;
                }
                run = i;
                run_force = self.force[i];
                run_torque = self.torque[i];
            }
            run_force -= pf.force_on_j;
            run_torque += pf.torque_on_i;
            let j = (j as usize).wrapping_sub(first);
            if j < block {
                self.force[j] += pf.force_on_j;
                self.torque[j] += pf.torque_on_j;
            } else {
                records.set(k, pf);
            }
        }
        if run != usize::MAX {
            self.force[run] = run_force;
            self.torque[run] = run_torque;
        }
    }

    /// Pairs that stopped interacting: zero the cross records of those that have one (pairs
    /// inside the block have nothing stored). `entry(t) = (slot k, pair (i, j))`.
    #[inline(always)]
    pub fn clear(
        &mut self,
        n: usize,
        entry: impl Fn(usize) -> (usize, [u32; 2]),
        records: &mut CrossRecords<'_>,
    ) {
        for t in 0..n {
            let (k, [_, j]) = entry(t);
            if (j as usize).wrapping_sub(self.first) >= self.force.len() {
                records.set(k, PairForce::default());
            }
        }
    }
}

/// Run `task` once per block of `incidence`, in parallel (fork–join over halves of the block
/// range), each call with its block's slots and resultants; returns the sum of the tasks' results.
/// `slots` covers all slots of the store, `force` and `torque` all particles.
pub fn for_each_block<'a, S: SlotSplit + 'a>(
    incidence: &BlockIncidence,
    slots: S,
    force: &'a mut [V3],
    torque: &'a mut [V3],
    task: &(impl Fn(Block<'a, S>) -> u32 + Sync),
) -> u32 {
    assert!(
        force.len() == incidence.particles && torque.len() == incidence.particles,
        "resultant arrays do not match the store's particle count"
    );
    let whole = Block {
        slots,
        resultants: BlockResultants {
            first: 0,
            force,
            torque,
        },
    };
    split_run(incidence, whole, 0..incidence.blocks(), task)
}

fn split_run<'a, S: SlotSplit + 'a>(
    incidence: &BlockIncidence,
    block: Block<'a, S>,
    blocks: Range<usize>,
    task: &(impl Fn(Block<'a, S>) -> u32 + Sync),
) -> u32 {
    match blocks.len() {
        0 => 0,
        1 => task(block),
        _ => {
            let mid = incidence.balanced_split(blocks.clone());
            let slot_at =
                incidence.slot_range(mid).start - incidence.slot_range(blocks.start).start;
            let particle_at = incidence.particle_range(mid).start - block.resultants.first;
            let (s0, s1) = block.slots.split_slots(slot_at);
            let (r0, r1) = block.resultants.split_at(particle_at);
            let lower = Block {
                slots: s0,
                resultants: r0,
            };
            let upper = Block {
                slots: s1,
                resultants: r1,
            };
            let (a, b) = rayon::join(
                || split_run(incidence, lower, blocks.start..mid, task),
                || split_run(incidence, upper, mid..blocks.end, task),
            );
            a + b
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pf(x: f64) -> PairForce {
        PairForce {
            force_on_j: V3::new(x, 2.0 * x, -x),
            torque_on_i: V3::new(0.5 * x, 0.0, x),
            torque_on_j: V3::new(-x, x, 0.25 * x),
        }
    }

    /// Summing through blocks and records gives every particle exactly the forces of its pairs
    /// (integer-valued forces, so every order of summation is exact), with Newton's third law:
    /// Σ F = 0 over all particles.
    #[test]
    fn block_sums_and_records_give_each_particle_its_pair_forces() {
        let n = 2600; // four blocks of 650 particles (three would be rounded up to an even count)
        let mut pairs = Vec::new();
        for i in 0..n as u32 {
            for d in [1u32, 7, 700, 1400] {
                if i + d < n as u32 {
                    pairs.push([i, i + d]);
                }
            }
        }
        let inc = BlockIncidence::build(n, pairs.iter().map(|&[i, j]| (i, j)));
        assert_eq!(inc.blocks(), 4);
        assert!(inc.cross_slots() > 0);
        let forces: Vec<PairForce> = (0..pairs.len()).map(|k| pf(1.0 + k as f64)).collect();
        let mut records = vec![PairForce::default(); inc.cross_slots()];
        let mut force = vec![V3::repeat(f64::NAN); n];
        let mut torque = vec![V3::repeat(f64::NAN); n];
        let slots = (
            pairs.as_slice(),
            forces.as_slice(),
            inc.records(&mut records),
        );
        let ran = for_each_block(&inc, slots, &mut force, &mut torque, &|b| {
            let Block {
                slots: (pairs, forces, mut records),
                mut resultants,
            } = b;
            resultants.zero();
            resultants.add_in_order(pairs.len(), |k| (k, pairs[k], forces[k]), &mut records);
            1
        });
        assert_eq!(ran, 4);
        for p in 0..n {
            inc.gather_cross(p, &records, &mut force[p], &mut torque[p]);
        }
        let mut f_ref = vec![V3::zeros(); n];
        let mut t_ref = vec![V3::zeros(); n];
        for (k, &[i, j]) in pairs.iter().enumerate() {
            f_ref[i as usize] -= forces[k].force_on_j;
            t_ref[i as usize] += forces[k].torque_on_i;
            f_ref[j as usize] += forces[k].force_on_j;
            t_ref[j as usize] += forces[k].torque_on_j;
        }
        assert_eq!(force, f_ref);
        assert_eq!(torque, t_ref);
        assert_eq!(force.iter().sum::<V3>(), V3::zeros());
    }

    /// The fork point of a block range follows the work (slots), not the block count, and always
    /// leaves at least one block on each side.
    #[test]
    fn forks_split_block_ranges_at_half_of_their_slots() {
        let n = 8000; // 8 blocks of 1,000 particles
        // Block b holds (b + 1)² · 10 slots: work grows along the specimen.
        let mut pairs = Vec::new();
        for b in 0..8u32 {
            for k in 0..(b + 1) * (b + 1) * 10 {
                pairs.push((b * 1000 + k % 1000, b * 1000 + 999 + (k >= 999) as u32));
            }
        }
        pairs.sort_unstable();
        let inc = BlockIncidence::build(n, pairs.iter().copied());
        assert_eq!(inc.blocks(), 8);
        // Slots 10, 40, 90, 160, 250, 360, 490, 640: blocks 0–5 hold 910 of 2,040, 0–6 hold 1,400.
        assert_eq!(inc.balanced_split(0..8), 6);
        assert_eq!(inc.balanced_split(0..2), 1);
        assert_eq!(inc.balanced_split(6..8), 7);
        // Work all in the last block: the split still leaves a block on each side.
        let last: Vec<(u32, u32)> = (0..50).map(|k| (7000 + k, 7999)).collect();
        let inc = BlockIncidence::build(n, last.iter().copied());
        assert_eq!(inc.balanced_split(0..8), 7);
        assert!(
            (1..7).contains(&inc.balanced_split(0..7)),
            "no work: any inner boundary"
        );
    }

    #[test]
    fn block_length_depends_on_the_particle_count_only() {
        assert_eq!(block_len(100), 100);
        assert_eq!(block_count(100), 1);
        assert_eq!(block_len(9551), 956);
        assert_eq!(block_count(9551), 10);
        // 3 blocks of 1,024 would leave one thread of two with twice the other's work.
        assert_eq!(block_count(2100), 4);
        assert_eq!(block_len(2100), 525);
        assert_eq!(block_len(1_000_000), 15_625);
        assert_eq!(block_count(1_000_000), 64);
        for n in [1, 2, 1023, 1025, 9551, 65_537, 1_000_001] {
            let (b, l) = (block_count(n), block_len(n));
            assert_eq!(n.div_ceil(l), b, "n = {n}: every block holds particles");
        }
        let inc = BlockIncidence::build(0, std::iter::empty());
        assert_eq!(inc.blocks(), 0);
    }
}

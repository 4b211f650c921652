//! Busy time of the parallel stages: the time their tasks run, summed over all threads.
//!
//! For one stage on T threads with wall time W and busy time B (the sum of its tasks' run
//! times), the parallel efficiency is B / (T·W): the rest is threads waiting, for the other
//! threads' last task (imbalance) or for a fork to be picked up (synchronisation). The busy time
//! of the same steps on 1 thread, B₁, gives the work inflation B / B₁: the same arithmetic taking
//! longer when more threads share the caches, the memory bus or a virtual machine's host. With
//! e₁ = B₁/W₁ (close to 1) the speed-up is W₁/W = T · (B/(T·W)) / (e₁ · B/B₁): efficiency and
//! inflation are its two losses.
//!
//! Each task adds its run time to one relaxed atomic counter per stage, a handful of additions per
//! step; which thread ran a task never enters a result.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// A stage whose tasks are timed.
#[derive(Debug, Clone, Copy)]
pub enum BusyStage {
    /// Contact law per particle block.
    Contacts = 0,
    /// Bond law per particle block.
    Bonds = 1,
    /// Particle–wall contacts per particle range.
    Walls = 2,
    /// Cross-block records, damping and integration per particle chunk.
    Integrate = 3,
}

/// Busy nanoseconds per stage since the last [`BusyClock::take`].
#[derive(Debug, Default)]
pub struct BusyClock {
    ns: [AtomicU64; 4],
}

impl BusyClock {
    /// Run `task` and add its run time to `stage`.
    #[inline]
    pub fn time<R>(&self, stage: BusyStage, task: impl FnOnce() -> R) -> R {
        let t0 = Instant::now();
        let r = task();
        let ns = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.ns[stage as usize].fetch_add(ns, Ordering::Relaxed);
        r
    }

    /// Busy seconds per stage (in [`BusyStage`] order) since the last call; resets them.
    pub fn take(&self) -> [f64; 4] {
        self.ns
            .each_ref()
            .map(|n| n.swap(0, Ordering::Relaxed) as f64 * 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    /// Tasks on several threads add up, each stage on its own, and a take starts again at zero.
    #[test]
    fn busy_time_is_summed_over_tasks_and_threads_per_stage() {
        let clock = BusyClock::default();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let wall = Instant::now();
        pool.install(|| {
            (0..4).into_par_iter().for_each(|_| {
                clock.time(BusyStage::Walls, || {
                    std::thread::sleep(std::time::Duration::from_millis(20))
                })
            })
        });
        let wall = wall.elapsed().as_secs_f64();
        let busy = clock.take();
        assert!(busy[BusyStage::Walls as usize] >= 4.0 * 0.020, "{busy:?}");
        assert!(
            busy[BusyStage::Walls as usize] <= 2.0 * wall + 1e-3,
            "{busy:?}, wall {wall}"
        );
        assert_eq!(busy[BusyStage::Contacts as usize], 0.0);
        assert_eq!(clock.take(), [0.0; 4]);
    }
}

//! Keeping a simulation's worker threads awake across the parallel stages of many steps.
//!
//! A step has several short parallel stages (contacts, bonds, walls, integration), each a few tens
//! of microseconds on the 9,551-sphere bench specimen, with short serial parts in between. Between
//! two stages rayon's idle workers yield for a while and then sleep on a futex; the next stage must
//! wake them. On the 2-core virtual machine this project is measured on a wake-up costs about
//! 40–50 µs of critical path per stage (an inter-processor interrupt to a halted virtual CPU):
//! the unbonded bench step took 0.620 ms on two threads against 0.896 ms on one, and `perf` put
//! 12 % of the two-thread samples in the kernel's wake-up and futex paths.
//!
//! [`keep_workers_warm`] runs a closure (the step loop) on the current worker while every other
//! worker of the pool runs a *helper* that polls for pending work with [`rayon::yield_now`] and
//! executes it, so the halves of each stage's fork are picked up within a microsecond. Helpers
//! never touch simulation data: which thread runs which block never changes a result (the
//! summation order is fixed by [`super::blocks`]), so this is purely a scheduling change.
//!
//! Safety against deadlock: a helper may start on a worker that is itself waiting inside a fork
//! (rayon lets a waiting worker run other jobs). There it would block the job beneath it, which
//! the closure may be waiting for. Helpers therefore leave after [`IDLE_LIMIT`] without finding
//! work (the closure is then waiting on something only they can unblock, or it is in a long
//! serial part such as a neighbour rebuild), and [`WarmWorkers::rearm`], called once per step,
//! spawns new ones. A helper also leaves at once when it lands on the closure's own worker or on
//! a worker that already runs a helper.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// A helper that finds no work for this long returns, and [`WarmWorkers::rearm`] replaces it.
/// Serial gaps between stages are 10–20 µs; a neighbour rebuild takes milliseconds.
pub const IDLE_LIMIT: Duration = Duration::from_micros(500);

thread_local! {
    static HELPING: Cell<bool> = const { Cell::new(false) };
}

/// Handle passed to the closure of [`keep_workers_warm`].
pub struct WarmWorkers<'a, 'scope> {
    scope: Option<&'a rayon::Scope<'scope>>,
    shared: &'scope Shared,
}

struct Shared {
    done: AtomicBool,
    /// Helpers spawned and not yet returned.
    active: AtomicUsize,
    /// Pool workers other than the closure's.
    wanted: usize,
    /// Index of the closure's worker.
    main: usize,
}

impl WarmWorkers<'_, '_> {
    /// Spawn helpers until every other worker has one again (cheap when none has left: one
    /// atomic load). Call it between steps.
    pub fn rearm(&self) {
        let Some(scope) = self.scope else {
            return;
        };
        let shared = self.shared;
        while shared.active.load(Ordering::Acquire) < shared.wanted {
            shared.active.fetch_add(1, Ordering::AcqRel);
            scope.spawn(move |_| {
                help(shared);
                shared.active.fetch_sub(1, Ordering::AcqRel);
            });
        }
    }
}

fn help(shared: &Shared) {
    if rayon::current_thread_index() == Some(shared.main) || HELPING.get() {
        return;
    }
    HELPING.set(true);
    let mut idle_since = Instant::now();
    while !shared.done.load(Ordering::Acquire) {
        if rayon::yield_now() == Some(rayon::Yield::Executed) {
            idle_since = Instant::now();
        } else if idle_since.elapsed() > IDLE_LIMIT {
            break;
        } else {
            // Gives the core away when other processes want it; returns at once otherwise.
            std::thread::yield_now();
        }
    }
    HELPING.set(false);
}

/// Run `f` on the current rayon worker while the pool's other workers stay awake (see the module
/// docs). Outside a pool, or in a one-thread pool, `f` simply runs.
pub fn keep_workers_warm<R: Send>(f: impl FnOnce(&WarmWorkers) -> R + Send) -> R {
    let Some(main) = rayon::current_thread_index() else {
        return f(&WarmWorkers {
            scope: None,
            shared: &Shared {
                done: AtomicBool::new(true),
                active: AtomicUsize::new(0),
                wanted: 0,
                main: 0,
            },
        });
    };
    let shared = Shared {
        done: AtomicBool::new(false),
        active: AtomicUsize::new(0),
        wanted: rayon::current_num_threads().saturating_sub(1),
        main,
    };
    let shared = &shared;
    rayon::scope(|s| {
        let warm = WarmWorkers {
            scope: (shared.wanted > 0).then_some(s),
            shared,
        };
        warm.rearm();
        let r = f(&warm);
        shared.done.store(true, Ordering::Release);
        r
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;
    use std::sync::mpsc;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    /// Many short forks, nested, as a step loop makes them; sums must be exact and the loop must
    /// end (a helper that blocked a job beneath it would hang it: the watchdog turns that into a
    /// failure instead of a stuck test).
    fn nested_forks_finish(threads: usize) {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let p = pool(threads);
            let total: u64 = p.install(|| {
                keep_workers_warm(|warm| {
                    let mut total = 0u64;
                    for step in 0..2_000u64 {
                        warm.rearm();
                        let s: u64 = (0..4096usize)
                            .into_par_iter()
                            .with_min_len(64)
                            .map(|k| {
                                let k = k as u64;
                                let (a, b) = rayon::join(|| k * step, || k + 1);
                                a + b
                            })
                            .sum();
                        total += s;
                    }
                    total
                })
            });
            tx.send(total).unwrap();
        });
        let total = rx
            .recv_timeout(Duration::from_secs(120))
            .unwrap_or_else(|_| panic!("{threads} threads: the warm step loop did not finish"));
        let expected: u64 = (0..2_000u64)
            .map(|step| (0..4096u64).map(|k| k * step + k + 1).sum::<u64>())
            .sum();
        assert_eq!(total, expected);
    }

    #[test]
    fn warm_workers_run_nested_forks_to_the_end_on_2_and_5_threads() {
        nested_forks_finish(2);
        // More workers than the 2 cores of CI: helpers may land inside nested waits.
        nested_forks_finish(5);
    }

    #[test]
    fn warm_workers_outside_a_pool_or_alone_just_run_the_closure() {
        assert_eq!(
            keep_workers_warm(|w| {
                w.rearm();
                7
            }),
            7
        );
        let p = pool(1);
        assert_eq!(p.install(|| keep_workers_warm(|_| 8)), 8);
    }

    #[test]
    fn rearm_spawns_one_helper_per_other_worker() {
        let p = pool(3);
        let active = p.install(|| {
            let mut seen = 0;
            keep_workers_warm(|w| {
                w.rearm();
                seen = w.shared.active.load(Ordering::Acquire);
            });
            seen
        });
        assert_eq!(active, 2);
    }
}

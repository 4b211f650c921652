//! The timing core of `rockdem bench`: timed repeats on freshly built simulations, the stage
//! timers' differences over the timed steps, the state hash, and the process's CPU and memory
//! figures from `/proc` (Linux).
//!
//! The state hash is FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3) over the
//! little-endian bytes of the bit patterns of every position, velocity and angular velocity
//! component.

use super::setup::Setup;
use super::{BenchArgs, Mode};
use crate::engine::{Simulation, StageTimers};
use anyhow::{Context, Result, bail};
use std::time::Instant;

/// All timed repeats of all thread counts.
pub(super) struct Timed {
    /// Per thread count (in the order given), every repeat's wall time [s] and measurement.
    pub(super) times: Vec<Vec<(f64, Measurement)>>,
    /// Per thread count, the state hash after its first repeat.
    pub(super) hashes: Vec<u64>,
    /// Time step [s].
    pub(super) dt: f64,
    /// Contact-stage implementation that ran.
    pub(super) kernel_in_use: &'static str,
}

/// Run `args.repeats` repeats of every thread count of `threads` on fresh builds of `setup`,
/// interleaving the thread counts. `rss_per_particle` is filled after the first build if it is
/// still empty and `rss0` (resident memory before) is known. Fails when the platen would move
/// half the smallest radius `r_min` [m] per step at `platen_speed` [m/s].
#[allow(clippy::too_many_arguments)]
pub(super) fn time_repeats(
    setup: &Setup,
    threads: &[usize],
    args: &BenchArgs,
    mode: Mode,
    platen_speed: f64,
    r_min: f64,
    rss0: Option<u64>,
    rss_per_particle: &mut Option<f64>,
) -> Result<Timed> {
    let n = setup.positions.len();
    let mut times: Vec<Vec<(f64, Measurement)>> = vec![Vec::new(); threads.len()];
    let mut hashes: Vec<u64> = vec![0; threads.len()];
    let mut dt = 0.0;
    let mut kernel_in_use = "";
    for rep in 0..args.repeats {
        // Interleave thread counts so slow drifts of the shared machine hit all of them alike.
        for (ti, &t) in threads.iter().enumerate() {
            let mut sim = setup.build(t)?;
            if rss_per_particle.is_none() && rss0.is_some() {
                *rss_per_particle = vm_rss_bytes()
                    .zip(rss0)
                    .map(|(a, b)| (a as f64 - b as f64) / n as f64);
            }
            dt = sim.dt;
            kernel_in_use = sim.contact_kernel_in_use();
            let step_frac = platen_speed * sim.dt / r_min;
            if step_frac >= 0.5 {
                bail!(
                    "the platen would move {step_frac:.3} of the smallest radius per step (limit 0.5); \
                     lower --strain-rate (now {} 1/s)",
                    args.strain_rate
                );
            }
            eprintln!(
                "bench: {mode:?}, {t} thread(s), repeat {}/{}: {} warm-up + {} timed steps",
                rep + 1,
                args.repeats,
                args.warmup,
                args.steps
            );
            let m = measure(&mut sim, args.warmup, args.steps)
                .with_context(|| format!("bench run with {t} thread(s), repeat {}", rep + 1))?;
            if rep == 0 {
                hashes[ti] = state_hash(&sim);
            }
            times[ti].push((m.wall_s, m));
        }
    }
    Ok(Timed {
        times,
        hashes,
        dt,
        kernel_in_use,
    })
}

/// One timed repeat.
#[derive(Debug, Clone, Copy)]
pub(super) struct Measurement {
    pub(super) wall_s: f64,
    pub(super) sched: Option<SchedTimes>,
    pub(super) timers: StageTimers,
    pub(super) bonds: usize,
    pub(super) touching: usize,
    pub(super) candidates: usize,
    pub(super) cross_candidates: usize,
    pub(super) cross_bonds: usize,
    pub(super) all_bonds: usize,
}

pub(super) fn measure(sim: &mut Simulation, warmup: u64, steps: u64) -> Result<Measurement> {
    sim.run(warmup).context("warm-up steps")?;
    let before = sim.timers;
    let sched0 = sched_times();
    let t0 = Instant::now();
    sim.run(steps).context("timed steps")?;
    let wall_s = t0.elapsed().as_secs_f64();
    let sched = sched_times().zip(sched0).map(|(a, b)| SchedTimes {
        on_cpu_s: a.on_cpu_s - b.on_cpu_s,
        runqueue_wait_s: a.runqueue_wait_s - b.runqueue_wait_s,
    });
    let after = sim.timers;
    let timers = StageTimers {
        neighbor_search_s: after.neighbor_search_s - before.neighbor_search_s,
        contacts_s: after.contacts_s - before.contacts_s,
        bonds_s: after.bonds_s - before.bonds_s,
        walls_s: after.walls_s - before.walls_s,
        integrate_s: after.integrate_s - before.integrate_s,
        contacts_busy_s: after.contacts_busy_s - before.contacts_busy_s,
        bonds_busy_s: after.bonds_busy_s - before.bonds_busy_s,
        walls_busy_s: after.walls_busy_s - before.walls_busy_s,
        integrate_busy_s: after.integrate_busy_s - before.integrate_busy_s,
        steps: after.steps - before.steps,
        rebuilds: after.rebuilds - before.rebuilds,
    };
    if !sim.breaks.is_empty() {
        eprintln!(
            "bench: warning: {} bond(s) broke; the timing includes failure handling",
            sim.breaks.len()
        );
    }
    Ok(Measurement {
        wall_s,
        sched,
        timers,
        bonds: sim.bonds.intact(),
        touching: sim.contacts.touching(),
        candidates: sim.contacts.slots.len(),
        cross_candidates: sim.contacts.incidence.cross_slots(),
        cross_bonds: sim.bonds.incidence.cross_slots(),
        all_bonds: sim.bonds.len(),
    })
}

/// FNV-1a over the bit patterns of every position, velocity and angular velocity component.
pub(super) fn state_hash(sim: &Simulation) -> u64 {
    let p = &sim.particles;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in p
        .position
        .iter()
        .chain(&p.velocity)
        .chain(&p.angular_velocity)
    {
        for c in v.iter() {
            for b in c.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    h
}

/// CPU time of all threads of this process, from /proc/self/task/*/schedstat (Linux).
#[derive(Debug, Clone, Copy)]
pub(super) struct SchedTimes {
    pub(super) on_cpu_s: f64,
    pub(super) runqueue_wait_s: f64,
}

pub(super) fn sched_times() -> Option<SchedTimes> {
    let mut t = SchedTimes {
        on_cpu_s: 0.0,
        runqueue_wait_s: 0.0,
    };
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let Ok(s) = std::fs::read_to_string(entry.ok()?.path().join("schedstat")) else {
            continue; // thread exited meanwhile
        };
        let mut f = s
            .split_whitespace()
            .map(|x| x.parse::<f64>().unwrap_or(0.0));
        t.on_cpu_s += f.next()? * 1e-9;
        t.runqueue_wait_s += f.next()? * 1e-9;
    }
    Some(t)
}

/// Resident set size of this process [bytes], from /proc/self/status (None elsewhere).
pub(super) fn vm_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

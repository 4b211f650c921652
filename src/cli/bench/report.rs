//! The reporting of `rockdem bench`: the report types (the `--json` object), their figures from
//! the timed repeats, and the printed tables.
//!
//! Figures of a run (N particles, S timed steps, wall time t [s] of the median repeat):
//! µs per particle-step = t/(S·N)·10⁶; particle-steps per second = S·N/t; stage share =
//! stage time / t [-]; "other" = t − Σ stage times (≥ 0); coordination = 2·touching/N [-];
//! run-queue wait share = wait time/(t·threads) [-]; speed-up = (µs/p-step at 1 thread) /
//! (µs/p-step at the largest thread count).
//!
//! The parallel stages (contacts, bonds, walls, integrate) also report their busy time B, the
//! run time of their tasks summed over the T threads ([`crate::engine::busy`]), against their
//! wall time W: parallel efficiency e = B/(T·W), and between the largest thread count and 1
//! thread the work inflation B_T/B_1, so that their speed-up W_1/W_T = T·e_T/(e_1·B_T/B_1).

use super::timing::{Measurement, Timed};
use super::{BenchArgs, Mode};
use crate::engine::contact_batch::BatchLanes;
use serde::Serialize;

/// Time spent in one pipeline stage during the timed steps of a run.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StageTime {
    /// Seconds over the timed steps.
    pub seconds: f64,
    /// µs per particle-step.
    pub us_per_particle_step: f64,
    /// Fraction of the wall time of the timed steps [-].
    pub share: f64,
    /// Run time of the stage's tasks summed over threads, µs per particle-step (parallel
    /// stages only).
    pub busy_us_per_particle_step: Option<f64>,
    /// Busy time ÷ (threads × stage time) [-] (parallel stages only).
    pub parallel_efficiency: Option<f64>,
}

/// How the parallel stages together scale from 1 thread to the largest thread count.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Scaling {
    /// Threads of the compared run.
    pub threads: usize,
    /// Stage time with 1 thread ÷ with `threads` [-].
    pub speedup: f64,
    /// Parallel efficiency B/(T·W) with `threads` [-].
    pub efficiency: f64,
    /// Parallel efficiency with 1 thread [-] (below 1 by the fork–join bookkeeping).
    pub efficiency_one_thread: f64,
    /// Busy time with `threads` ÷ with 1 thread: the same work taking longer [-].
    pub work_inflation: f64,
}

/// Per-stage times of the timed steps (from [`Simulation::timers`](crate::engine::Simulation::timers)).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Stages {
    /// Neighbour search and store rebuilds.
    pub neighbor_search: StageTime,
    /// Contact law, with each block's in-block force sums.
    pub contacts: StageTime,
    /// Bond law, with each block's in-block force sums.
    pub bonds: StageTime,
    /// Particle–wall contacts.
    pub walls: StageTime,
    /// Cross-block force records added per particle, damping, integration and wall motion.
    pub integrate: StageTime,
    /// Wall time not covered by the stage timers (step loop, thread-pool entry).
    pub other: StageTime,
    /// Neighbour-list rebuilds during the timed steps.
    pub rebuilds: u64,
}

/// Result for one thread count (the median repeat).
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// Worker threads.
    pub threads: usize,
    /// Timed steps.
    pub steps: u64,
    /// Particles.
    pub particles: usize,
    /// Intact bonds at the end of the timed steps.
    pub bonds: usize,
    /// Bonds ÷ particles (YADE's `bonds_per_particle` is twice this: bonded partners per particle).
    pub bonds_per_particle: f64,
    /// Touching particle–particle contacts ÷ particles, at the end of the timed steps.
    pub contacts_per_particle: f64,
    /// Mean coordination 2 × touching contacts ÷ particles (bonds not counted) [-].
    pub coordination: f64,
    /// Contact candidates (Verlet pairs) ÷ particles.
    pub candidates_per_particle: f64,
    /// Fraction of contact candidates whose particles lie in different accumulation blocks
    /// (their forces go through per-slot records, `crate::engine::blocks`) [-].
    pub cross_block_candidates: f64,
    /// Fraction of bonds whose particles lie in different accumulation blocks [-].
    pub cross_block_bonds: f64,
    /// Time step [s].
    pub dt_s: f64,
    /// Wall time of the timed steps of the median repeat [s].
    pub wall_s: f64,
    /// Median µs per particle-step.
    pub us_per_particle_step: f64,
    /// µs per particle-step of every repeat, in run order.
    pub repeats_us_per_particle_step: Vec<f64>,
    /// µs per particle-step of the fastest repeat: the least disturbed one on a shared machine
    /// (interference only ever adds time; Chen & Revels 2016, "Robust benchmarking in noisy
    /// environments").
    pub fastest_us_per_particle_step: f64,
    /// Particle-steps per second (median repeat).
    pub particle_steps_per_second: f64,
    /// Per-stage times of the median repeat.
    pub stages: Stages,
    /// On-CPU time of all threads during the timed steps of the median repeat [s] (idle rayon
    /// workers spin, so this can exceed the useful work).
    pub cpu_s: Option<f64>,
    /// Time threads were runnable but waiting for a core during the timed steps of the median
    /// repeat, ÷ (wall time × threads) [-]: the share stolen by other processes on a shared machine.
    pub runqueue_wait_share: Option<f64>,
    /// FNV-1a hash of the bit patterns of positions, velocities and spins after the first repeat.
    pub state_hash: String,
}

/// What the unbonded pre-compression did.
#[derive(Debug, Clone, Serialize)]
pub struct PrecompressionReport {
    /// Steps run.
    pub steps: u64,
    /// Wall time [s] (not part of any timing).
    pub wall_s: f64,
    /// Final servo target stress [Pa].
    pub target_stress_pa: f64,
    /// Top platen stress at the end [Pa].
    pub top_stress_pa: f64,
    /// Sleeve stress at the end [Pa].
    pub sleeve_stress_pa: f64,
    /// Coordination reached [-].
    pub coordination: f64,
    /// True when the target coordination was reached.
    pub reached_target: bool,
    /// Axial strain applied [-].
    pub axial_strain: f64,
    /// Sleeve radius at the end [m].
    pub sleeve_radius_m: f64,
}

/// The whole benchmark report (the `--json` object).
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Specimen file.
    pub specimen: String,
    /// Bonded or unbonded.
    pub mode: Mode,
    /// Particles.
    pub particles: usize,
    /// Intact bonds (first run).
    pub bonds: usize,
    /// Bonds ÷ particles (first run).
    pub bonds_per_particle: f64,
    /// Touching contacts ÷ particles (first run, end of the timed steps).
    pub contacts_per_particle: f64,
    /// Mean coordination 2 × touching contacts ÷ particles (first run) [-].
    pub coordination: f64,
    /// Threads of the first run (see `runs` for all).
    pub threads: usize,
    /// Timed steps per repeat.
    pub steps: u64,
    /// Untimed warm-up steps per repeat.
    pub warmup: u64,
    /// Repeats per thread count.
    pub repeats: usize,
    /// Time step [s].
    pub dt_s: f64,
    /// Verlet skin ÷ mean radius [-].
    pub skin_fraction: f64,
    /// Contact-stage implementation that ran: `avx512`, `avx2`, `portable` or `per_pair`.
    pub contact_kernel: &'static str,
    /// The CPU's model name (`/proc/cpuinfo`; "unknown" elsewhere).
    pub cpu: String,
    /// The SIMD lanes this CPU runs (`avx512`, `avx2`, `portable`); `auto` picks the fastest.
    pub simd_paths: Vec<&'static str>,
    /// Loading platen speed [m/s].
    pub platen_speed_m_s: f64,
    /// Platen displacement per step ÷ smallest radius [-] (must stay below 0.5).
    pub platen_step_over_min_radius: f64,
    /// Median µs per particle-step of the first run.
    pub us_per_particle_step: f64,
    /// Per-stage times of the first run.
    pub stages: Stages,
    /// One entry per thread count, in the order given.
    pub runs: Vec<RunReport>,
    /// µs/particle-step with 1 thread ÷ with the largest thread count, medians of the repeats
    /// (absent without both).
    pub speedup: Option<f64>,
    /// The same ratio of the fastest repeats.
    pub speedup_fastest: Option<f64>,
    /// The parallel stages' speed-up split into efficiency and work inflation (median repeats).
    pub scaling: Option<Scaling>,
    /// True when every thread count gave bit-identical states.
    pub deterministic: bool,
    /// Resident memory added by building the first simulation, per particle [bytes].
    pub rss_bytes_per_particle: Option<f64>,
    /// Pre-compression (unbonded mode).
    pub precompression: Option<PrecompressionReport>,
}

/// What [`bench_report`] needs besides the timings: the specimen and the loading.
pub(super) struct BenchContext {
    /// Specimen file.
    pub(super) specimen: String,
    /// Bonded or unbonded.
    pub(super) mode: Mode,
    /// Particles.
    pub(super) particles: usize,
    /// Thread counts, in the order given.
    pub(super) threads: Vec<usize>,
    /// Loading platen speed [m/s].
    pub(super) platen_speed: f64,
    /// Smallest radius [m].
    pub(super) r_min: f64,
}

/// The whole report from the timed repeats.
pub(super) fn bench_report(
    cx: &BenchContext,
    args: &BenchArgs,
    timed: &Timed,
    rss_per_particle: Option<f64>,
    precompression: Option<PrecompressionReport>,
) -> BenchReport {
    let (n, dt, hashes, times) = (cx.particles, timed.dt, &timed.hashes, &timed.times);
    let platen_speed = cx.platen_speed;
    let r_min = cx.r_min;
    let runs: Vec<RunReport> = cx
        .threads
        .iter()
        .enumerate()
        .map(|(ti, &t)| summarize(t, n, args.steps, dt, &times[ti], hashes[ti]))
        .collect();
    let deterministic = hashes.iter().all(|&h| h == hashes[0]);
    let one = runs.iter().find(|r| r.threads == 1);
    let most = runs.iter().max_by_key(|r| r.threads).expect("non-empty");
    let ratio = |f: fn(&RunReport) -> f64| match one {
        Some(o) if most.threads > 1 => Some(f(o) / f(most)),
        _ => None,
    };
    let speedup = ratio(|r| r.us_per_particle_step);
    let speedup_fastest = ratio(|r| r.fastest_us_per_particle_step);
    let scaling = match one {
        Some(o) if most.threads > 1 => Some(scaling(o, most)),
        _ => None,
    };
    let first = &runs[0];
    BenchReport {
        specimen: cx.specimen.clone(),
        mode: cx.mode,
        particles: n,
        bonds: first.bonds,
        bonds_per_particle: first.bonds_per_particle,
        contacts_per_particle: first.contacts_per_particle,
        coordination: first.coordination,
        threads: first.threads,
        steps: args.steps,
        warmup: args.warmup,
        repeats: args.repeats,
        dt_s: dt,
        skin_fraction: args.skin_fraction(),
        contact_kernel: timed.kernel_in_use,
        cpu: cpu_model(),
        simd_paths: BatchLanes::ALL
            .into_iter()
            .filter(|l| l.runs_here())
            .map(BatchLanes::name)
            .collect(),
        platen_speed_m_s: platen_speed,
        platen_step_over_min_radius: platen_speed * dt / r_min,
        us_per_particle_step: first.us_per_particle_step,
        stages: first.stages,
        speedup,
        speedup_fastest,
        scaling,
        deterministic,
        rss_bytes_per_particle: rss_per_particle,
        precompression,
        runs,
    }
}

/// The report of one thread count from its repeats `reps` (the median repeat by wall time; the
/// lower median for an even count).
fn summarize(
    threads: usize,
    n: usize,
    steps: u64,
    dt: f64,
    reps: &[(f64, Measurement)],
    hash: u64,
) -> RunReport {
    let mut order: Vec<usize> = (0..reps.len()).collect();
    order.sort_by(|&a, &b| reps[a].0.total_cmp(&reps[b].0));
    let m = reps[order[(reps.len() - 1) / 2]].1;
    let ps = steps as f64 * n as f64;
    let us = |s: f64| s / ps * 1e6;
    let timed = |s: f64, busy: Option<f64>| StageTime {
        seconds: s,
        us_per_particle_step: us(s),
        share: if m.wall_s > 0.0 { s / m.wall_s } else { 0.0 },
        busy_us_per_particle_step: busy.map(us),
        parallel_efficiency: busy
            .filter(|&b| b > 0.0 && s > 0.0)
            .map(|b| b / (threads as f64 * s)),
    };
    let st = |s: f64| timed(s, None);
    let t = &m.timers;
    let covered = t.neighbor_search_s + t.contacts_s + t.bonds_s + t.walls_s + t.integrate_s;
    RunReport {
        threads,
        steps,
        particles: n,
        bonds: m.bonds,
        bonds_per_particle: m.bonds as f64 / n as f64,
        contacts_per_particle: m.touching as f64 / n as f64,
        coordination: 2.0 * m.touching as f64 / n as f64,
        candidates_per_particle: m.candidates as f64 / n as f64,
        cross_block_candidates: m.cross_candidates as f64 / m.candidates.max(1) as f64,
        cross_block_bonds: m.cross_bonds as f64 / m.all_bonds.max(1) as f64,
        dt_s: dt,
        wall_s: m.wall_s,
        us_per_particle_step: us(m.wall_s),
        repeats_us_per_particle_step: reps.iter().map(|r| us(r.0)).collect(),
        fastest_us_per_particle_step: us(reps[order[0]].0),
        particle_steps_per_second: ps / m.wall_s,
        stages: Stages {
            neighbor_search: st(t.neighbor_search_s),
            contacts: timed(t.contacts_s, Some(t.contacts_busy_s)),
            bonds: timed(t.bonds_s, Some(t.bonds_busy_s)),
            walls: timed(t.walls_s, Some(t.walls_busy_s)),
            integrate: timed(t.integrate_s, Some(t.integrate_busy_s)),
            other: st((m.wall_s - covered).max(0.0)),
            rebuilds: t.rebuilds,
        },
        cpu_s: m.sched.map(|x| x.on_cpu_s),
        runqueue_wait_share: m
            .sched
            .map(|x| x.runqueue_wait_s / (m.wall_s * threads as f64)),
        state_hash: format!("{hash:016x}"),
    }
}

/// The parallel stages of `run` against those of `one` (1 thread): see the module docs.
fn scaling(one: &RunReport, run: &RunReport) -> Scaling {
    let sum = |r: &RunReport, f: fn(&StageTime) -> f64| {
        let s = &r.stages;
        [s.contacts, s.bonds, s.walls, s.integrate]
            .iter()
            .map(f)
            .sum::<f64>()
    };
    let busy = |r: &RunReport| sum(r, |s| s.busy_us_per_particle_step.unwrap_or(0.0));
    let us = |r: &RunReport| sum(r, |s| s.us_per_particle_step);
    let efficiency = |r: &RunReport| busy(r) / (r.threads as f64 * us(r));
    Scaling {
        threads: run.threads,
        speedup: us(one) / us(run),
        efficiency: efficiency(run),
        efficiency_one_thread: efficiency(one),
        work_inflation: busy(run) / busy(one),
    }
}

fn rockdem_block_len(n: usize) -> usize {
    crate::engine::blocks::block_len(n)
}

/// Print the report as tables: set-up, one row per thread count, per-stage times, summary.
pub(super) fn print_report(r: &BenchReport) {
    print_header(r);
    println!();
    print_runs(r);
    println!();
    print_stages(r);
    println!();
    print_summary(r);
}

/// The CPU's model name, from `/proc/cpuinfo` where there is one.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// Specimen, contacts, blocks, time step and loading, pre-compression and memory.
fn print_header(r: &BenchReport) {
    println!("rockdem bench: {:?}, specimen {}", r.mode, r.specimen);
    println!(
        "  CPU {}; SIMD paths it runs: {}; path used: {}",
        r.cpu,
        r.simd_paths.join(", "),
        r.contact_kernel
    );
    println!(
        "  particles {}, bonds {} ({:.2} per particle), touching contacts {:.2} per particle, coordination {:.2}, contact candidates {:.2} per particle",
        r.particles,
        r.bonds,
        r.bonds_per_particle,
        r.contacts_per_particle,
        r.coordination,
        r.runs[0].candidates_per_particle
    );
    println!(
        "  accumulation blocks of {} particles: {:.1} % of candidates and {:.1} % of bonds cross into a later block",
        rockdem_block_len(r.particles),
        100.0 * r.runs[0].cross_block_candidates,
        100.0 * r.runs[0].cross_block_bonds
    );
    println!(
        "  dt {:.4e} s, platen {:.3e} m/s ({:.2e} of r_min per step), {} warm-up + {} timed steps, median of {} repeat(s), contact kernel {}",
        r.dt_s,
        r.platen_speed_m_s,
        r.platen_step_over_min_radius,
        r.warmup,
        r.steps,
        r.repeats,
        r.contact_kernel
    );
    if let Some(p) = &r.precompression {
        println!(
            "  pre-compression (untimed): {} steps, {:.1} s, servo {:.2} MPa (top {:.2}, sleeve {:.2} MPa), axial strain {:.2e}, coordination {:.2}{}",
            p.steps,
            p.wall_s,
            p.target_stress_pa / 1e6,
            p.top_stress_pa / 1e6,
            p.sleeve_stress_pa / 1e6,
            p.axial_strain,
            p.coordination,
            if p.reached_target {
                ""
            } else {
                " (target NOT reached)"
            }
        );
    }
    if let Some(m) = r.rss_bytes_per_particle {
        println!(
            "  resident memory of the built simulation: {:.0} bytes per particle",
            m
        );
    }
}

/// One row per thread count: µs per particle-step, repeats, throughput, rebuilds, CPU figures.
fn print_runs(r: &BenchReport) {
    println!(
        "{:>7} {:>12} {:>22} {:>16} {:>10} {:>8} {:>10} {:>12}",
        "threads",
        "us/p-step",
        "repeats",
        "p-steps/s",
        "ms/step",
        "rebuilds",
        "stolen",
        "cpu-us/p-st"
    );
    for run in &r.runs {
        let reps: Vec<String> = run
            .repeats_us_per_particle_step
            .iter()
            .map(|x| format!("{x:.3}"))
            .collect();
        println!(
            "{:>7} {:>12.4} {:>22} {:>16.3e} {:>10.3} {:>8} {:>10} {:>12}",
            run.threads,
            run.us_per_particle_step,
            reps.join(" "),
            run.particle_steps_per_second,
            run.wall_s / run.steps as f64 * 1e3,
            run.stages.rebuilds,
            run.runqueue_wait_share
                .map(|x| format!("{:.1}%", 100.0 * x))
                .unwrap_or_else(|| "-".into()),
            run.cpu_s
                .map(|c| format!("{:.4}", c / (run.steps as f64 * run.particles as f64) * 1e6))
                .unwrap_or_else(|| "-".into())
        );
    }
    if r.runs
        .iter()
        .any(|x| x.runqueue_wait_share.unwrap_or(0.0) > 0.05)
    {
        println!(
            "(stolen = share of the time the bench threads waited for a core: other processes were running, timings are inflated;\n cpu-us/p-st = on-CPU time of all threads per particle-step, the less noisy figure for 1 thread)"
        );
    }
}

/// Per-stage µs per particle-step and share of the wall time, one column per thread count.
fn print_stages(r: &BenchReport) {
    print!("{:<16}", "stage");
    for run in &r.runs {
        print!(" {:>26}", format!("{} thr: us/p-step % eff", run.threads));
    }
    println!();
    type Getter = fn(&Stages) -> StageTime;
    let rows: [(&str, Getter); 6] = [
        ("neighbor_search", |s| s.neighbor_search),
        ("contacts", |s| s.contacts),
        ("bonds", |s| s.bonds),
        ("walls", |s| s.walls),
        ("integrate", |s| s.integrate),
        ("other", |s| s.other),
    ];
    for (name, get) in rows {
        print!("{name:<16}");
        for run in &r.runs {
            let s = get(&run.stages);
            let eff = s
                .parallel_efficiency
                .map_or("–".into(), |e| format!("{:.0}%", 100.0 * e));
            print!(
                " {:>13.4} {:>5.1}% {eff:>5}",
                s.us_per_particle_step,
                100.0 * s.share
            );
        }
        println!();
    }
}

/// Speed-up and the determinism verdict.
fn print_summary(r: &BenchReport) {
    if let Some(s) = r.speedup {
        let most = r.runs.iter().map(|x| x.threads).max().unwrap_or(1);
        let fastest = r
            .speedup_fastest
            .map(|f| format!(", {f:.2}x (fastest repeats)"))
            .unwrap_or_default();
        println!("speedup {most} threads vs 1: {s:.2}x (medians){fastest}");
        if let Some(c) = r.scaling {
            println!(
                "parallel stages: {:.2}x = {} threads x efficiency {:.3} / (1-thread efficiency {:.3} x work inflation {:.3})",
                c.speedup, c.threads, c.efficiency, c.efficiency_one_thread, c.work_inflation
            );
        }
    }
    if r.deterministic {
        println!(
            "determinism: all thread counts gave bit-identical states (hash {})",
            r.runs[0].state_hash
        );
    } else {
        println!("DETERMINISM FAILURE: thread counts gave DIFFERENT states:");
        for run in &r.runs {
            println!("  {} thread(s): {}", run.threads, run.state_hash);
        }
    }
}

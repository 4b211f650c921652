//! The one fixed step pipeline (after Rapier's `PhysicsPipeline::step`), with per-stage timers.
//!
//! Each step, at time t with positions x(t) and half-step velocities v(t − Δt/2):
//! 1. **neighbour search**, only when some particle moved more than skin/2 (or a wall plus a
//!    particle more than the skin) since the last build; also compacts broken bonds and, in automatic
//!    time-step mode, re-estimates Δt;
//! 2. **contacts**: contact law on every Verlet candidate, one task per particle block
//!    ([`super::blocks`]): the block's resultants start at zero and take each touching pair's
//!    force in slot order (the plain linear law runs eight touching pairs at a time,
//!    [`super::contact_batch`], bit-identical to the per-pair code);
//! 3. **bonds**: parallel-bond law and failure, block by block in the same way (eight bonds at a
//!    time, [`super::bond_batch`], bit-identical to the per-bond code); breaks recorded;
//! 4. **walls**: particle–wall contacts in parallel over particle ranges, each particle taking its
//!    walls' forces in wall order ([`super::wall_stage`]); then the wall load sums in slot order;
//! 5. **integrate**: first the forces of pairs that cross into a later block, kept as per-slot
//!    records, are added to their particle j in slot order (contacts, then bonds). Steps 2–5 sum
//!    every resultant in an order fixed by the particle count and the pair lists: no atomics, and
//!    bit-identical for any thread count. Then Cundall local damping F_d = −α·|F|·sign(v) per
//!    component (translation and rotation; Cundall 1987, PFC `damp`), and central differences
//!    v(t+Δt/2) = v(t−Δt/2) + (F + F_d)/m·Δt, x(t+Δt) = x(t) + v(t+Δt/2)·Δt (same for ω with I);
//! 6. **wall motion** (prescribed velocity or servo, [`super::walls::move_walls`]);
//! 7. stability checks: non-finite state, or a particle moving more than half its radius in a step.
//!
//! Files: this one holds [`Simulation`] and the step loop; `build.rs` the [`SimulationBuilder`],
//! `rebuild.rs` stage 1, `stages.rs` stages 2–5, `breaks.rs` the break records, `state.rs`
//! checkpoints ([`SimulationState`]) and `energy.rs` the energies and the unbalanced force ratio.

mod breaks;
mod build;
mod energy;
mod rebuild;
mod stages;
mod state;

pub use breaks::BondBreak;
pub use build::{BondRule, SimulationBuilder};
pub use state::SimulationState;

use super::V3;
use super::bonds::BondStore;
use super::busy::BusyClock;
use super::contact_batch::{BatchLanes, ContactKernel};
use super::contacts::ContactStore;
use super::grid::NeighborGrid;
use super::laws::{ContactLaw, stress_stiffening};
use super::params::{EngineParams, Material};
use super::particles::Particles;
use super::timestep;
use super::walls::{self, Wall};
use super::warm;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// Wall-clock seconds spent in each pipeline stage, summed over steps.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct StageTimers {
    /// Neighbour search and store rebuilds.
    pub neighbor_search_s: f64,
    /// Contact law and the blocks' in-block force sums.
    pub contacts_s: f64,
    /// Bond law, the blocks' in-block force sums and break recording.
    pub bonds_s: f64,
    /// Wall contacts.
    pub walls_s: f64,
    /// Cross-block force records, damping and integration (with wall motion).
    pub integrate_s: f64,
    /// Busy time of the contact stage's tasks, summed over threads ([`super::busy`]).
    #[serde(default)]
    pub contacts_busy_s: f64,
    /// Busy time of the bond stage's tasks, summed over threads.
    #[serde(default)]
    pub bonds_busy_s: f64,
    /// Busy time of the wall stage's tasks, summed over threads.
    #[serde(default)]
    pub walls_busy_s: f64,
    /// Busy time of the integrate stage's tasks, summed over threads (without wall motion).
    #[serde(default)]
    pub integrate_busy_s: f64,
    /// Steps timed.
    pub steps: u64,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
}

/// The whole simulation state plus the pipeline's scratch buffers.
#[derive(Debug)]
pub struct Simulation {
    /// Material (SI).
    pub material: Material,
    /// Engine parameters.
    pub params: EngineParams,
    /// Particles.
    pub particles: Particles,
    /// Contact store.
    pub contacts: ContactStore,
    /// Bond store.
    pub bonds: BondStore,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Contact law.
    pub contact_law: ContactLaw,
    /// Time step [s].
    pub dt: f64,
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub step_count: u64,
    /// Every bond break so far.
    pub breaks: Vec<BondBreak>,
    /// Stage timers.
    pub timers: StageTimers,
    /// Last critical step estimate [s].
    pub critical_dt: f64,
    /// Largest inertial mass scale factor (1 without density scaling).
    pub max_mass_scale: f64,
    grid: NeighborGrid,
    pairs_scratch: Vec<(u32, u32)>,
    pos_at_build: Vec<V3>,
    max_disp_since_build: f64,
    skin: f64,
    pool: Arc<rayon::ThreadPool>,
    contact_kernel: ContactKernel,
    batch_lanes: Option<BatchLanes>,
    busy: BusyClock,
}

impl Simulation {
    /// Verlet skin [m].
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Threads used by the pipeline.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Continue with `threads` worker threads (a new pool). Results do not depend on the thread
    /// count, so a running test can take over cores that another test has finished with. Call it
    /// between steps, not from inside the pool.
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        let threads = threads.max(1);
        if threads != self.threads() {
            self.pool = new_pool(threads)?;
            self.params.threads = threads;
        }
        Ok(())
    }

    /// Choose the implementation of the contact stage ([`ContactKernel`]; the default is `Auto`).
    /// Results do not depend on it; an implementation this CPU cannot run is an error.
    pub fn set_contact_kernel(&mut self, kernel: ContactKernel) -> Result<()> {
        self.batch_lanes = kernel.resolve().map_err(Error::Setup)?;
        self.contact_kernel = kernel;
        Ok(())
    }

    /// The implementation chosen with [`Simulation::set_contact_kernel`] (`Auto` unless changed).
    pub fn contact_kernel(&self) -> ContactKernel {
        self.contact_kernel
    }

    /// The contact-stage implementation that runs for this simulation's contact law: "avx512",
    /// "avx2", "portable" (eight-lane batches) or "per_pair".
    pub fn contact_kernel_in_use(&self) -> &'static str {
        self.batched_lanes().map_or("per_pair", BatchLanes::name)
    }

    /// Advance `n` steps (entering the worker pool once).
    pub fn run(&mut self, n: u64) -> Result<()> {
        let pool = Arc::clone(&self.pool);
        pool.install(|| {
            warm::keep_workers_warm(|warm| {
                for _ in 0..n {
                    warm.rearm();
                    self.step_inner()?;
                }
                Ok(())
            })
        })
    }

    /// Advance one step through the fixed pipeline.
    pub fn step(&mut self) -> Result<()> {
        if self.pool.current_thread_index().is_some() {
            return self.step_inner();
        }
        let pool = Arc::clone(&self.pool);
        pool.install(|| self.step_inner())
    }

    /// The simulation's worker pool: callers that step many times with their own logic in between
    /// can enter it once (`pool.install(|| …)`); [`Simulation::step`] then runs without re-entering.
    pub fn pool(&self) -> Arc<rayon::ThreadPool> {
        Arc::clone(&self.pool)
    }

    fn step_inner(&mut self) -> Result<()> {
        let t0 = Instant::now();
        if self.needs_rebuild() {
            self.rebuild();
            self.update_timestep()?;
        } else if self.contact_law.bond_law().is_some()
            && self
                .step_count
                .is_multiple_of(stress_stiffening::RECHECK_STEPS)
        {
            // Junctions that stiffen under load: re-estimate without a rebuild.
            self.update_timestep()?;
        }
        let t1 = Instant::now();
        self.contact_stage();
        let t2 = Instant::now();
        self.bond_stage();
        let t3 = Instant::now();
        self.wall_stage();
        let t4 = Instant::now();
        let stats = self.integrate_stage();
        self.max_disp_since_build = stats.max_disp2.sqrt();
        walls::move_walls(&mut self.walls, self.dt);
        let t5 = Instant::now();
        self.time += self.dt;
        self.step_count += 1;
        let tm = &mut self.timers;
        tm.neighbor_search_s += (t1 - t0).as_secs_f64();
        tm.contacts_s += (t2 - t1).as_secs_f64();
        tm.bonds_s += (t3 - t2).as_secs_f64();
        tm.walls_s += (t4 - t3).as_secs_f64();
        tm.integrate_s += (t5 - t4).as_secs_f64();
        let [c, b, w, i] = self.busy.take();
        tm.contacts_busy_s += c;
        tm.bonds_busy_s += b;
        tm.walls_busy_s += w;
        tm.integrate_busy_s += i;
        tm.steps += 1;
        if !stats.finite {
            return Err(self.unstable("a particle position or velocity became NaN or infinite"));
        }
        if stats.too_fast {
            let p = &self.particles;
            let (k, m) = (0..p.len())
                .map(|k| (k, p.velocity[k].norm() * self.dt / p.radius[k]))
                .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            return Err(self.unstable(&format!(
                "particle {k} moved {m:.2} of its radius in one step (limit 0.5): runaway velocities"
            )));
        }
        Ok(())
    }

    /// After a rebuild (or a recheck): choose Δt anew in automatic mode, else check the fixed one.
    fn update_timestep(&mut self) -> Result<()> {
        if self.params.timestep.is_some() || self.params.density_scaling {
            self.check_timestep()
        } else {
            self.choose_timestep()
        }
    }

    fn unstable(&self, reason: &str) -> Error {
        let (kt, kr) = self.stiffness();
        let crit = timestep::critical_timestep(&self.particles, &kt, &kr);
        Error::Unstable {
            step: self.step_count,
            reason: reason.to_string(),
            dt_s: self.dt,
            safe_s: crit * self.params.timestep_safety,
        }
    }
}

/// A worker pool for one simulation. Each simulation owns its pool: concurrent simulations (one
/// test per core) must not queue on a shared pool.
fn new_pool(threads: usize) -> Result<Arc<rayon::ThreadPool>> {
    let threads = threads.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Setup(format!("cannot start {threads} threads: {e}")))?;
    Ok(Arc::new(pool))
}

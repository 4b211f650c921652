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
//! 6. **wall motion** (prescribed velocity or servo);
//! 7. stability checks: non-finite state, or a particle moving more than half its radius in a step.
use super::assign;
use super::blocks;
use super::bonds::{Bond, BondStore, bond_block, update_bond};
use super::contact_batch::{BatchLanes, ContactKernel, LinearConstants};
use super::contacts::{ContactSlot, ContactStore, contact_block, update_contact_pair};
use super::effect::{BondSite, EffectHooks, EffectList};
use super::grid::NeighborGrid;
use super::integrate::{ChunkState, IntegrateInputs, IntegrateStats, integrate_chunk};
use super::laws::{BondState, BreakMode, ContactAuxState, ContactLaw};
use super::params::{EngineParams, Material};
use super::particles::{FIX_VELOCITY, Particles};
use super::timestep;
use super::wall_stage;
use super::walls::{Wall, WallArea, WallMotion, WallShape, WallSlot};
use super::warm;
use super::{PairForce, V3};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// Particles per task of the integrate stage (a multiple of the eight lanes).
const INTEGRATE_CHUNK: usize = 256;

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
    /// Steps timed.
    pub steps: u64,
    /// Neighbour-list rebuilds.
    pub rebuilds: u64,
}

/// One bond break ("crack"), as recorded at the step it happened.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct BondBreak {
    /// Step number.
    pub step: u64,
    /// Simulated time [s].
    pub time_s: f64,
    /// Bond id.
    pub bond_id: u32,
    /// First particle.
    pub particle_i: u32,
    /// Second particle.
    pub particle_j: u32,
    /// Bond centre (contact point) [m].
    pub position: [f64; 3],
    /// Bond normal (i → j).
    pub normal: [f64; 3],
    /// Failure mode.
    pub mode: BreakMode,
    /// Bond radius R̄ [m].
    pub bond_radius_m: f64,
    /// F̄n at failure [N] (tension positive).
    pub normal_force_n: f64,
    /// |F̄s| at failure [N].
    pub shear_force_n: f64,
    /// |M̄b| at failure [N·m].
    pub bending_moment_nm: f64,
    /// |M̄t| at failure [N·m].
    pub twisting_moment_nm: f64,
    /// σ̄ at failure [Pa].
    pub max_normal_stress_pa: f64,
    /// τ̄ at failure [Pa].
    pub max_shear_stress_pa: f64,
}

/// Which particle pairs receive a parallel bond at installation.
#[derive(Debug, Clone, PartialEq)]
pub enum BondRule {
    /// No bonds (granular material).
    None,
    /// Pairs whose surface gap d − (R1+R2) is at most this [m] (PFC `bond gap`).
    GapTolerance(f64),
    /// Pairs with centre distance below factor·(R1+R2) (YADE `interactionDetectionFactor` rule).
    DistanceFactor(f64),
    /// Exactly these pairs (i < j).
    Pairs(Vec<(u32, u32)>),
}

/// Assembles a [`Simulation`].
#[derive(Debug, Clone)]
pub struct SimulationBuilder {
    material: Material,
    params: EngineParams,
    positions: Vec<V3>,
    radii: Vec<f64>,
    walls: Vec<Wall>,
    bond_rule: BondRule,
    contact_law: ContactLaw,
    effects: EffectList,
}

impl SimulationBuilder {
    /// Start from particle centres and radii [m].
    pub fn new(
        material: Material,
        params: EngineParams,
        positions: Vec<V3>,
        radii: Vec<f64>,
    ) -> Self {
        Self {
            material,
            params,
            positions,
            radii,
            walls: Vec::new(),
            bond_rule: BondRule::None,
            contact_law: ContactLaw::LINEAR,
            effects: EffectList::default(),
        }
    }

    /// Add walls.
    pub fn walls(mut self, walls: Vec<Wall>) -> Self {
        self.walls = walls;
        self
    }

    /// Choose which pairs are bonded.
    pub fn bonds(mut self, rule: BondRule) -> Self {
        self.bond_rule = rule;
        self
    }

    /// Choose the contact law.
    pub fn contact_law(mut self, law: ContactLaw) -> Self {
        self.contact_law = law;
        self
    }

    /// Switch on physical effects ([`super::effect`]): their material, contact-law and bond hooks are applied in [`SimulationBuilder::build`].
    pub fn effects<E>(mut self, effects: &[E]) -> Self
    where
        E: EffectHooks + Clone + std::fmt::Debug + Send + Sync + 'static,
    {
        self.effects = EffectList::new(effects);
        self
    }

    /// Build: install bonds (stress-free), find contacts, choose the time step.
    pub fn build(mut self) -> Result<Simulation> {
        self.effects.validate()?;
        self.material = self.effects.material(&self.material);
        self.contact_law = self.effects.contact_law(self.contact_law);
        let n = self.positions.len();
        if self.radii.len() != n {
            return Err(Error::Setup(format!(
                "{} positions but {} radii",
                n,
                self.radii.len()
            )));
        }
        for (p, (&r, x)) in self.radii.iter().zip(&self.positions).enumerate() {
            if !(r.is_finite() && r > 0.0 && x.iter().all(|c| c.is_finite())) {
                return Err(Error::Setup(format!(
                    "particle {p}: radius {r} m and position {x:?} must be finite, radius > 0"
                )));
            }
        }
        if self.walls.len() > wall_stage::MAX_WALLS {
            return Err(Error::Setup(format!(
                "{} walls: at most {} are supported",
                self.walls.len(),
                wall_stage::MAX_WALLS
            )));
        }
        if n > u32::MAX as usize / 2 {
            return Err(Error::Setup(format!(
                "{n} particles is more than supported"
            )));
        }
        let particles = Particles::new(&self.positions, &self.radii, self.material.density);
        let mut grid = NeighborGrid::default();
        let r_max = self.radii.iter().cloned().fold(0.0, f64::max);
        let mut pairs = Vec::new();
        let bond_pairs: Vec<(u32, u32)> = match &self.bond_rule {
            BondRule::None => Vec::new(),
            BondRule::GapTolerance(g) => {
                if !(g.is_finite() && *g >= 0.0) {
                    return Err(crate::error::invalid("bond_gap_m", g, "a finite gap >= 0"));
                }
                grid.find_pairs(&self.positions, &self.radii, *g, &mut pairs);
                pairs
                    .iter()
                    .copied()
                    .filter(|&(i, j)| {
                        let (i, j) = (i as usize, j as usize);
                        (self.positions[j] - self.positions[i]).norm()
                            - self.radii[i]
                            - self.radii[j]
                            <= *g
                    })
                    .collect()
            }
            BondRule::DistanceFactor(f) => {
                if !(f.is_finite() && *f >= 1.0) {
                    return Err(crate::error::invalid(
                        "bond_distance_factor",
                        f,
                        "a finite factor >= 1",
                    ));
                }
                grid.find_pairs(
                    &self.positions,
                    &self.radii,
                    (f - 1.0) * 2.0 * r_max,
                    &mut pairs,
                );
                pairs
                    .iter()
                    .copied()
                    .filter(|&(i, j)| {
                        let (i, j) = (i as usize, j as usize);
                        (self.positions[j] - self.positions[i]).norm()
                            < f * (self.radii[i] + self.radii[j])
                    })
                    .collect()
            }
            BondRule::Pairs(p) => {
                for &(i, j) in p {
                    if i >= j || j as usize >= n {
                        return Err(Error::Setup(format!(
                            "bond pair ({i}, {j}) must satisfy i < j < {n}"
                        )));
                    }
                }
                // The store keeps bonds sorted by (i, j); ids follow that order.
                let mut sorted = p.clone();
                sorted.sort_unstable();
                sorted.dedup();
                sorted
            }
        };
        let mut bonds = Vec::with_capacity(bond_pairs.len());
        for &(i, j) in &bond_pairs {
            let (iu, ju) = (i as usize, j as usize);
            let delta = self.positions[ju] - self.positions[iu];
            let d = delta.norm();
            if d == 0.0 {
                return Err(Error::Setup(format!(
                    "particles {i} and {j} share a centre"
                )));
            }
            let site = BondSite {
                i,
                j,
                position_i: self.positions[iu],
                position_j: self.positions[ju],
                radius_i: self.radii[iu],
                radius_j: self.radii[ju],
            };
            let base = assign::parallel_bond(&self.material, self.radii[iu], self.radii[ju]);
            let Some(params) = self.effects.assign_bond(&site, base) else {
                continue;
            };
            bonds.push(Bond {
                id: bonds.len() as u32,
                i,
                j,
                params,
                state: BondState::new(delta / d, d),
                broken: false,
                break_mode: None,
                pending_record: false,
            });
        }
        let pool = new_pool(self.params.threads)?;
        let skin =
            self.params.verlet_skin_fraction * particles.mean_radius().max(f64::MIN_POSITIVE);
        let mut sim = Simulation {
            material: self.material,
            params: self.params,
            bonds: BondStore::new(bonds, n),
            particles,
            contacts: ContactStore::default(),
            walls: self.walls,
            contact_law: self.contact_law,
            dt: 0.0,
            time: 0.0,
            step_count: 0,
            breaks: Vec::new(),
            timers: StageTimers::default(),
            critical_dt: 0.0,
            max_mass_scale: 1.0,
            grid,
            pairs_scratch: Vec::new(),
            pos_at_build: Vec::new(),
            max_disp_since_build: 0.0,
            skin,
            pool,
            contact_kernel: ContactKernel::Auto,
            batch_lanes: ContactKernel::Auto.resolve().unwrap_or(None),
        };
        sim.update_wall_areas();
        sim.rebuild();
        // Count contacts that already overlap so the first estimate sees them.
        let contacts = &mut sim.contacts;
        for (s, &[i, j]) in contacts.slots.iter_mut().zip(&contacts.pairs) {
            let (i, j) = (i as usize, j as usize);
            let d = (sim.particles.position[j] - sim.particles.position[i]).norm();
            s.state.touching = d < sim.particles.radius[i] + sim.particles.radius[j];
        }
        sim.choose_timestep()?;
        for s in &mut sim.contacts.slots {
            s.state = Default::default();
        }
        Ok(sim)
    }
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
}

/// Everything needed to continue a simulation bit-identically (a checkpoint). Scratch buffers and
/// per-particle incidence lists are rebuilt on restore.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimulationState {
    material: Material,
    params: EngineParams,
    particles: Particles,
    contact_pairs: Vec<[u32; 2]>,
    contact_slots: Vec<super::contacts::ContactSlot>,
    contact_aux: Vec<ContactAuxState>,
    bonds: Vec<Bond>,
    bonds_installed: usize,
    bonds_need_compaction: bool,
    walls: Vec<Wall>,
    contact_law: ContactLaw,
    dt: f64,
    time: f64,
    step_count: u64,
    breaks: Vec<BondBreak>,
    timers: StageTimers,
    critical_dt: f64,
    max_mass_scale: f64,
    pos_at_build: Vec<V3>,
    max_disp_since_build: f64,
    skin: f64,
}

impl Simulation {
    /// Capture the full state (see [`SimulationState`]).
    pub fn save_state(&self) -> SimulationState {
        SimulationState {
            material: self.material,
            params: self.params,
            particles: self.particles.clone(),
            contact_pairs: self.contacts.pairs.clone(),
            contact_slots: self.contacts.slots.clone(),
            contact_aux: self.contacts.aux.clone(),
            bonds: self.bonds.bonds.clone(),
            bonds_installed: self.bonds.installed,
            bonds_need_compaction: self.bonds.needs_compaction,
            walls: self.walls.clone(),
            contact_law: self.contact_law,
            dt: self.dt,
            time: self.time,
            step_count: self.step_count,
            breaks: self.breaks.clone(),
            timers: self.timers,
            critical_dt: self.critical_dt,
            max_mass_scale: self.max_mass_scale,
            pos_at_build: self.pos_at_build.clone(),
            max_disp_since_build: self.max_disp_since_build,
            skin: self.skin,
        }
    }

    /// Continue from a saved state with `threads` worker threads (results do not depend on it).
    pub fn from_state(s: SimulationState, threads: usize) -> Result<Self> {
        let n = s.particles.len();
        if s.pos_at_build.len() != n {
            return Err(Error::Setup(
                "checkpoint is inconsistent (particle arrays differ in length)".into(),
            ));
        }
        let m = s.contact_pairs.len();
        if s.contact_slots.len() != m || s.contact_aux.len() != m {
            return Err(Error::Setup(
                "checkpoint is inconsistent (contact arrays differ in length)".into(),
            ));
        }
        let pool = new_pool(threads)?;
        let mut params = s.params;
        params.threads = threads.max(1);
        Ok(Self {
            material: s.material,
            params,
            contacts: ContactStore::from_parts(s.contact_pairs, s.contact_slots, s.contact_aux, n),
            bonds: BondStore::restore(s.bonds, s.bonds_installed, s.bonds_need_compaction, n),
            particles: s.particles,
            walls: s.walls,
            contact_law: s.contact_law,
            dt: s.dt,
            time: s.time,
            step_count: s.step_count,
            breaks: s.breaks,
            timers: s.timers,
            critical_dt: s.critical_dt,
            max_mass_scale: s.max_mass_scale,
            grid: NeighborGrid::default(),
            pairs_scratch: Vec::new(),
            pos_at_build: s.pos_at_build,
            max_disp_since_build: s.max_disp_since_build,
            skin: s.skin,
            pool,
            contact_kernel: ContactKernel::Auto,
            batch_lanes: ContactKernel::Auto.resolve().unwrap_or(None),
        })
    }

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
    /// "portable" (eight-lane batches) or "per_pair".
    pub fn contact_kernel_in_use(&self) -> &'static str {
        match self.batched_lanes() {
            Some(BatchLanes::Avx512) => "avx512",
            Some(BatchLanes::Portable) => "portable",
            None => "per_pair",
        }
    }

    /// The batched lanes to use this step, if the contact law has a batched kernel.
    fn batched_lanes(&self) -> Option<BatchLanes> {
        if self.contact_law == ContactLaw::LINEAR {
            self.batch_lanes
        } else {
            None
        }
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
            if self.params.timestep.is_some() || self.params.density_scaling {
                self.check_timestep()?;
            } else {
                self.choose_timestep()?;
            }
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
        self.move_walls();
        let t5 = Instant::now();
        self.time += self.dt;
        self.step_count += 1;
        let tm = &mut self.timers;
        tm.neighbor_search_s += (t1 - t0).as_secs_f64();
        tm.contacts_s += (t2 - t1).as_secs_f64();
        tm.bonds_s += (t3 - t2).as_secs_f64();
        tm.walls_s += (t4 - t3).as_secs_f64();
        tm.integrate_s += (t5 - t4).as_secs_f64();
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

    fn unstable(&self, reason: &str) -> Error {
        let (kt, kr) = timestep::stiffness_sums(
            &self.material,
            &self.contact_law,
            &self.particles,
            &self.contacts,
            &self.bonds,
            &self.walls,
        );
        let crit = timestep::critical_timestep(&self.particles, &kt, &kr);
        Error::Unstable {
            step: self.step_count,
            reason: reason.to_string(),
            dt_s: self.dt,
            safe_s: crit * self.params.timestep_safety,
        }
    }

    /// Force a neighbour-list rebuild before the next step. Call it after moving particles by hand
    /// (the step pipeline tracks displacements only through its own integration).
    pub fn request_rebuild(&mut self) {
        self.max_disp_since_build = f64::INFINITY;
    }

    fn needs_rebuild(&self) -> bool {
        let half = 0.5 * self.skin;
        let max_d = self.max_disp_since_build;
        let wall_moved = self
            .walls
            .iter()
            .map(|w| w.moved_since_build)
            .fold(0.0, f64::max);
        max_d > half || max_d + wall_moved > self.skin
    }

    /// Rebuild the Verlet list, wall candidate lists and compact broken bonds.
    fn rebuild(&mut self) {
        let n = self.particles.len();
        self.grid.find_pairs(
            &self.particles.position,
            &self.particles.radius,
            self.skin,
            &mut self.pairs_scratch,
        );
        self.contacts.rebuild(&self.pairs_scratch, n);
        self.bonds.compact(n);
        for w in &mut self.walls {
            let old = std::mem::take(&mut w.slots);
            let mut k = 0;
            for p in 0..n {
                let (gap, _, _) = w.gap(&self.particles.position[p], self.particles.radius[p]);
                if gap < self.skin {
                    while k < old.len() && (old[k].particle as usize) < p {
                        k += 1;
                    }
                    let state = if k < old.len() && old[k].particle as usize == p {
                        old[k].state
                    } else {
                        Default::default()
                    };
                    w.slots.push(WallSlot {
                        particle: p as u32,
                        state,
                    });
                }
            }
            w.moved_since_build = 0.0;
        }
        self.pos_at_build.clear();
        self.pos_at_build
            .extend_from_slice(&self.particles.position);
        self.max_disp_since_build = 0.0;
        self.timers.rebuilds += 1;
    }

    fn stiffness(&self) -> (Vec<f64>, Vec<f64>) {
        timestep::stiffness_sums(
            &self.material,
            &self.contact_law,
            &self.particles,
            &self.contacts,
            &self.bonds,
            &self.walls,
        )
    }

    /// Initial choice (and automatic-mode update) of Δt.
    fn choose_timestep(&mut self) -> Result<()> {
        let (kt, kr) = self.stiffness();
        if self.params.density_scaling {
            let dt = self
                .params
                .timestep
                .expect("validated: density scaling needs timestep_s");
            self.max_mass_scale = timestep::apply_density_scaling(
                &mut self.particles,
                &kt,
                &kr,
                dt,
                self.params.timestep_safety,
            );
            self.critical_dt = timestep::critical_timestep(&self.particles, &kt, &kr);
            self.dt = dt;
            return Ok(());
        }
        let crit = timestep::critical_timestep(&self.particles, &kt, &kr);
        self.critical_dt = crit;
        let safe = crit * self.params.timestep_safety;
        match self.params.timestep {
            Some(given) if given > crit => Err(Error::TimestepTooLarge {
                given_s: given,
                critical_s: crit,
                safe_s: safe,
            }),
            Some(given) => {
                self.dt = given;
                Ok(())
            }
            None => {
                self.dt = safe;
                Ok(())
            }
        }
    }

    /// Fixed-step mode: after contacts changed, stop if Δt now exceeds the critical estimate.
    fn check_timestep(&mut self) -> Result<()> {
        if self.params.density_scaling {
            return self.choose_timestep();
        }
        let (kt, kr) = self.stiffness();
        let crit = timestep::critical_timestep(&self.particles, &kt, &kr);
        self.critical_dt = crit;
        if self.dt > crit {
            return Err(Error::Unstable {
                step: self.step_count,
                reason: format!(
                    "new contacts raised the stiffness: the fixed time step exceeds the critical estimate {crit:.4e} s"
                ),
                dt_s: self.dt,
                safe_s: crit * self.params.timestep_safety,
            });
        }
        Ok(())
    }

    /// Contacts, block by block ([`crate::engine::blocks`]): each block's resultants start at zero
    /// and take its touching pairs' forces in slot order.
    fn contact_stage(&mut self) {
        let batched = self.batched_lanes();
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let p = &self.particles;
        let mat = &self.material;
        let law = self.contact_law;
        let dt = self.dt;
        let per_pair = |slot: (&mut ContactSlot, &mut ContactAuxState),
                        out: &mut PairForce,
                        overlapping: &mut bool,
                        pair: [u32; 2]| {
            update_contact_pair(p, mat, &law, dt, slot, out, overlapping, pair)
        };
        let constants = LinearConstants::new(mat, dt);
        let c = &mut self.contacts;
        let slots = (
            c.slots.as_mut_slice(),
            c.aux.as_mut_slice(),
            c.overlapping.as_mut_slice(),
            c.pairs.as_slice(),
            c.incidence.records(&mut c.cross_records),
        );
        blocks::for_each_block(&c.incidence, slots, &mut force, &mut torque, &|block| {
            contact_block(batched, p, &constants, &per_pair, block);
            0
        });
        self.particles.force = force;
        self.particles.torque = torque;
    }

    /// Bonds, block by block, added after the block's contacts.
    fn bond_stage(&mut self) {
        if self.bonds.bonds.is_empty() {
            return;
        }
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let p = &self.particles;
        let dt = self.dt;
        let per_bond = |b: &mut Bond, out: &mut PairForce| update_bond(p, dt, b, out);
        let lanes = self.batch_lanes;
        let store = &mut self.bonds;
        let slots = (
            store.bonds.as_mut_slice(),
            store.incidence.records(&mut store.cross_records),
        );
        let newly_broken =
            blocks::for_each_block(&store.incidence, slots, &mut force, &mut torque, &|block| {
                bond_block(lanes, p, dt, &per_bond, block)
            });
        self.particles.force = force;
        self.particles.torque = torque;
        if newly_broken > 0 {
            self.record_breaks();
        }
    }

    /// Serial scan (only in steps with breaks) so records come in bond order.
    fn record_breaks(&mut self) {
        let p = &self.particles;
        for b in self
            .bonds
            .bonds
            .iter_mut()
            .filter(|b| b.break_mode.is_some() && b.pending_record)
        {
            b.pending_record = false;
            let s = &b.state;
            let (i, j) = (b.i as usize, b.j as usize);
            let delta = p.position[j] - p.position[i];
            let d = delta.norm();
            let n = delta / d;
            let c = p.position[i] + n * (0.5 * (d + p.radius[i] - p.radius[j]));
            self.breaks.push(BondBreak {
                step: self.step_count,
                time_s: self.time,
                bond_id: b.id,
                particle_i: b.i,
                particle_j: b.j,
                position: [c[0], c[1], c[2]],
                normal: [n[0], n[1], n[2]],
                mode: b.break_mode.expect("filtered"),
                bond_radius_m: b.params.radius,
                normal_force_n: s.normal_force,
                shear_force_n: s.shear_force.norm(),
                bending_moment_nm: s.bending_moment.norm(),
                twisting_moment_nm: s.twisting_moment.abs(),
                max_normal_stress_pa: s.max_normal_stress,
                max_shear_stress_pa: s.max_shear_stress,
            });
        }
        self.bonds.needs_compaction = true;
    }

    /// Particle–wall contacts in parallel over particle ranges, applied in wall and slot order
    /// ([`super::wall_stage`]).
    fn wall_stage(&mut self) {
        wall_stage::wall_stage(
            &mut self.walls,
            &mut self.particles,
            &self.material,
            self.contact_law,
            self.dt,
        );
    }

    fn integrate_stage(&mut self) -> IntegrateStats {
        let lanes = self.batch_lanes;
        let p = &mut self.particles;
        let inputs = IntegrateInputs {
            dt: self.dt,
            alpha: self.params.local_damping,
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            fixed: &p.fixed,
            pos_at_build: &self.pos_at_build,
        };
        let (contacts, bonds) = (&self.contacts, &self.bonds);
        p.position
            .par_chunks_mut(INTEGRATE_CHUNK)
            .zip(p.velocity.par_chunks_mut(INTEGRATE_CHUNK))
            .zip(p.angular_velocity.par_chunks_mut(INTEGRATE_CHUNK))
            .zip(
                p.force
                    .par_chunks_mut(INTEGRATE_CHUNK)
                    .zip(p.torque.par_chunks_mut(INTEGRATE_CHUNK)),
            )
            .enumerate()
            .map(|(c, (((x, v), w), (f, t)))| {
                let first = c * INTEGRATE_CHUNK;
                for (l, (f, t)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
                    let k = first + l;
                    contacts
                        .incidence
                        .gather_cross(k, &contacts.cross_records, f, t);
                    bonds.incidence.gather_cross(k, &bonds.cross_records, f, t);
                }
                let chunk = ChunkState {
                    first,
                    x,
                    v,
                    w,
                    f,
                    t,
                };
                integrate_chunk(lanes, &inputs, chunk)
            })
            .reduce(|| IntegrateStats::NONE, IntegrateStats::merge)
    }

    fn update_wall_areas(&mut self) {
        for k in 0..self.walls.len() {
            let shape = |i: usize| self.walls.get(i).map(|w| w.shape);
            let area = match self.walls[k].area {
                WallArea::Fixed(a) => a,
                WallArea::CylinderSection(c) => match shape(c) {
                    Some(WallShape::Cylinder { radius, .. }) => {
                        std::f64::consts::PI * radius * radius
                    }
                    _ => 0.0,
                },
                WallArea::CylinderLateral { bottom, top } => {
                    let r = match self.walls[k].shape {
                        WallShape::Cylinder { radius, .. } => radius,
                        _ => 0.0,
                    };
                    match (shape(bottom), shape(top)) {
                        (
                            Some(WallShape::Plane { point: a, normal }),
                            Some(WallShape::Plane { point: b, .. }),
                        ) => 2.0 * std::f64::consts::PI * r * (b - a).dot(&normal).abs(),
                        _ => 0.0,
                    }
                }
            };
            self.walls[k].current_area = area;
        }
    }

    fn move_walls(&mut self) {
        self.update_wall_areas();
        let dt = self.dt;
        for w in &mut self.walls {
            let speed = match w.motion {
                WallMotion::Fixed => 0.0,
                WallMotion::Velocity(v) => match w.shape {
                    WallShape::Plane { normal, .. } => v.dot(&normal),
                    WallShape::Cylinder { .. } => v[0],
                },
                WallMotion::Servo {
                    target_stress_pa,
                    relaxation,
                    max_speed_m_s,
                } => {
                    let inward = if w.stiffness > 0.0 {
                        let gain = relaxation * w.current_area / (w.stiffness * dt);
                        (gain * (target_stress_pa - w.stress()))
                            .clamp(-max_speed_m_s, max_speed_m_s)
                    } else {
                        max_speed_m_s
                    };
                    match w.shape {
                        WallShape::Plane { .. } => inward,
                        WallShape::Cylinder { .. } => -inward,
                    }
                }
            };
            w.speed = speed;
            match &mut w.shape {
                WallShape::Plane { point, normal } => {
                    let v = match w.motion {
                        WallMotion::Velocity(v) => v,
                        _ => *normal * speed,
                    };
                    *point += v * dt;
                    w.moved_since_build += v.norm() * dt;
                }
                WallShape::Cylinder { radius, .. } => {
                    *radius += speed * dt;
                    w.moved_since_build += speed.abs() * dt;
                }
            }
        }
    }

    /// Elastic energy in bonds, contacts and wall contacts [J].
    pub fn strain_energy(&self) -> f64 {
        let p = &self.particles;
        let bonds: f64 = self
            .bonds
            .bonds
            .iter()
            .filter(|b| !b.broken)
            .map(|b| b.state.stored_energy(&b.params))
            .sum();
        let c = &self.contacts;
        let contacts: f64 = (c.slots.iter().zip(&c.aux).zip(&c.pairs))
            .map(|((s, aux), &[i, j])| {
                let cp = assign::sphere_contact(
                    &self.material,
                    p.radius[i as usize],
                    p.radius[j as usize],
                );
                self.contact_law.stored_energy(&cp, &s.state, aux)
            })
            .sum();
        let walls: f64 = self
            .walls
            .iter()
            .flat_map(|w| w.slots.iter())
            .map(|s| {
                let cp = assign::wall_contact(&self.material, p.radius[s.particle as usize]);
                self.contact_law
                    .stored_energy(&cp, &s.state, &ContactAuxState::default())
            })
            .sum();
        bonds + contacts + walls
    }

    /// Kinetic energy [J] (physical masses, half-step velocities).
    pub fn kinetic_energy(&self) -> f64 {
        self.particles.kinetic_energy()
    }

    /// Mean resultant force on free particles divided by the mean interaction force magnitude
    /// √(Fn² + |Fs|²) over touching contacts and intact bonds: the PFC "mean unbalanced force
    /// ratio" (0 at static equilibrium) [-].
    pub fn unbalanced_force_ratio(&self) -> f64 {
        let p = &self.particles;
        let (mut free, mut unbalanced) = (0usize, 0.0);
        for k in (0..p.len()).filter(|&k| p.fixed[k] & FIX_VELOCITY == 0) {
            free += 1;
            unbalanced += p.force[k].norm();
        }
        if free == 0 {
            return 0.0;
        }
        let unbalanced = unbalanced / free as f64;
        let mut sum = 0.0;
        let mut count = 0usize;
        for s in self.contacts.slots.iter().filter(|s| s.state.touching) {
            let s = &s.state;
            sum += (s.normal_force * s.normal_force + s.shear_force.norm_squared()).sqrt();
            count += 1;
        }
        for b in self.bonds.bonds.iter().filter(|b| !b.broken) {
            let s = &b.state;
            sum += (s.normal_force * s.normal_force + s.shear_force.norm_squared()).sqrt();
            count += 1;
        }
        if count == 0 || sum == 0.0 {
            return if unbalanced == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
        }
        unbalanced / (sum / count as f64)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint whose contact arrays differ in length (a damaged or hand-edited file) is
    /// refused with a message, not a panic inside the contact store.
    #[test]
    fn checkpoint_with_contact_arrays_of_different_lengths_is_refused() {
        let mat = Material {
            bonded: false,
            ..Material::reference()
        };
        let eng = EngineParams::reference();
        let r = 1e-3;
        let sim = SimulationBuilder::new(
            mat,
            eng,
            vec![V3::zeros(), V3::new(1.9 * r, 0.0, 0.0)],
            vec![r, r],
        )
        .build()
        .unwrap();
        let good = sim.save_state();
        assert_eq!(good.contact_pairs.len(), 1);
        assert!(Simulation::from_state(good.clone(), 1).is_ok());
        let mut bad = good;
        bad.contact_aux.clear();
        let err = Simulation::from_state(bad, 1).err().map(|e| e.to_string());
        assert!(
            err.as_deref()
                .is_some_and(|e| e.contains("contact arrays differ in length")),
            "{err:?}"
        );
    }
}

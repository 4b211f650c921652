//! The DEM core: particles, walls, bonds and contacts, and the one fixed step pipeline. It uses
//! no other layer of the crate, does no I/O and knows no config file: its inputs are validated SI
//! values ([`params`]) and, optionally, physical effects through the hooks of [`effect`].
//!
//! Layout follows the functor split of YADE and the separate bond store of LAMMPS BPM.
//!
//! ```text
//!  SimulationBuilder::build (step/build.rs)
//!    effects: validate → material → contact law      effect.rs   (EffectHooks)
//!    bond rule → pairs → assign::parallel_bond → effects' bond hook → BondStore
//!    first neighbour search, first Δt                 step/rebuild.rs, timestep.rs
//!          │
//!          ▼
//!  Simulation::step (step/mod.rs), each step:
//!   1. neighbour search if moved > skin/2              step/rebuild.rs, grid.rs, contacts.rs
//!   2. contacts, block by block                        step/stages.rs → blocks.rs
//!        per pair: geom.rs → assign.rs → laws/{linear,hertz,closure,stress_stiffening,rolling}.rs
//!        plain linear law, eight at a time:            contact_batch/ (lanes.rs)
//!   3. bonds, block by block; breaks recorded          step/stages.rs, step/breaks.rs
//!        per bond: laws/parallel_bond.rs               (bonds.rs; stress_stiffening.rs's bond)
//!        eight at a time (linear bonds):               bond_batch.rs
//!   4. particle–wall contacts                          wall_stage.rs (same contact laws)
//!   5. cross-block sums, damping, central differences  step/stages.rs → integrate.rs
//!   6. wall motion and stress servo                    walls.rs (move_walls)
//!   7. stability checks                                step/mod.rs
//! ```
//!
//! Where each piece lives:
//! - the state: [`particles`] (flat per-particle arrays), [`contacts`] and [`bonds`] (the two
//!   interaction stores, each with its own history), [`walls`];
//! - inputs: [`params`] (validated material and engine settings, SI), [`effect`] (hooks of
//!   optional physics, applied once at build);
//! - geometry and assignment: [`grid`] (cell-grid neighbour search with a Verlet skin), [`geom`]
//!   (pair kinematics, frame rotation), [`assign`] (material pair → contact and bond parameters);
//! - **the bond law**: [`laws::parallel_bond`] (PFC `linearpbond`, Potyondy & Cundall 2004), run
//!   per bond by [`bonds::update_bond`] and eight bonds at a time by [`bond_batch`]; with the
//!   stress-stiffening contact law its bonds stiffen in compression too
//!   ([`laws::ContactLaw::bond_law`], per bond only);
//! - **the contact law**: [`laws`] ([`laws::linear`], [`laws::hertz`], [`laws::closure`],
//!   [`laws::stress_stiffening`], [`laws::rolling`]; [`laws::ContactLaw`] picks one), run per pair by
//!   [`contacts::update_contact_pair`] and, for the plain linear law, eight pairs at a time by
//!   [`contact_batch`];
//! - **walls and their servo**: [`walls`] (shapes, motion, the servo law and [`walls::move_walls`]),
//!   [`wall_stage`] (their contacts, in parallel over particle ranges);
//! - **the integrator**: [`integrate`] (Cundall local damping and central differences, scalar and
//!   eight-lane), [`timestep`] (critical time step and density scaling);
//! - summation and threads: [`blocks`] (block-wise sums of the pair forces in a fixed order for any
//!   thread count), [`warm`] (keeps the worker threads awake across the short parallel stages);
//! - [`step`]: the pipeline itself ([`Simulation`], [`SimulationBuilder`], checkpoints).
//!
//! The eight-lane code ([`lanes`], [`contact_batch`], [`bond_batch`], the lane path of
//! [`integrate`]) consists of deliberate twins of the scalar laws, operation for operation; each
//! module names the bit-identity tests that guard its twin.

pub mod assign;
pub mod blocks;
pub mod bond_batch;
pub mod bond_columns;
pub mod bonds;
pub mod busy;
pub mod contact_batch;
pub mod contacts;
pub mod effect;
pub mod geom;
pub mod grid;
pub mod integrate;
pub mod lanes;
pub mod laws;
pub mod params;
pub mod particles;
pub mod step;
pub mod timestep;
pub mod wall_stage;
pub mod walls;
pub mod warm;

/// Version of the engine's arithmetic: raised whenever a change alters results bit for bit
/// (summation order, block layout, law arithmetic). It keys the run caches and matches the
/// checkpoint magic `rockdem-v3-ckpt3` (with the state layout), so neither is reused across
/// such a change.
/// 3: equal blocks in even number; 2: block-wise sums; 1: per-pair force array.
pub const RESULTS_VERSION: u32 = 3;

/// 3-vector of f64 used everywhere in the engine (SI units).
pub type V3 = nalgebra::Vector3<f64>;

pub use params::{EngineParams, Material};
pub use step::{Simulation, SimulationBuilder, StageTimers};

/// Force and torques produced by one pair interaction in one step, added to the particles' resultants
/// by [`blocks`] (deterministic, no atomics). The force on `i` is `-force_on_j`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairForce {
    /// Force exerted on particle j [N].
    pub force_on_j: V3,
    /// Torque exerted on particle i about its centre [N·m].
    pub torque_on_i: V3,
    /// Torque exerted on particle j about its centre [N·m].
    pub torque_on_j: V3,
}

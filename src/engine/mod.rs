//! The DEM core: no I/O, no CLI.
//!
//! Layout follows the functor split of YADE and the separate bond store of LAMMPS BPM:
//! - [`particles`]: flat per-particle arrays (struct of arrays);
//! - [`grid`]: cell-grid neighbour search with a Verlet skin;
//! - [`geom`]: pair kinematics (normal, overlap, contact point, relative motion, frame rotation);
//! - [`assign`]: material pair → contact and bond parameters;
//! - [`laws`]: force/moment updates and failure criteria (one file per law);
//! - [`contacts`], [`bonds`]: the two interaction stores, each with its own history;
//! - [`blocks`]: block-wise summation of the pair forces into particle resultants, in a fixed
//!   order for any thread count;
//! - [`lanes`], [`contact_batch`], [`bond_batch`]: eight-lane (AVX-512 or portable) batches for the
//!   contact stage of the plain linear law and for the bond stage, bit-identical to the per-pair
//!   code;
//! - [`walls`]: platens and the servo-controlled cylindrical sleeve; [`wall_stage`]: their contacts,
//!   in parallel over particle ranges;
//! - [`timestep`]: critical time step estimate and density scaling;
//! - [`step`]: the one fixed pipeline ([`Simulation::step`]);
//! - [`warm`]: keeps the worker threads awake across the short parallel stages of a step loop.

pub mod assign;
pub mod blocks;
pub mod bond_batch;
pub mod bonds;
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
/// checkpoint magic `rockdem-v3-ckpt2` (with the state layout), so neither is reused across
/// such a change.
/// 3: equal blocks in even number; 2: block-wise sums; 1: per-pair force array.
pub const RESULTS_VERSION: u32 = 3;

/// 3-vector of f64 used everywhere in the engine (SI units).
pub type V3 = nalgebra::Vector3<f64>;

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

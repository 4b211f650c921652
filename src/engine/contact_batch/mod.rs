//! The contact stage for PFC's `linear` law without rolling resistance (the default law and the
//! unbonded yardstick), run eight touching pairs at a time in [`crate::engine::lanes::Lanes`].
//!
//! Files: `kernel.rs` holds the lane law and its gathers, `chunk.rs` one chunk of slots through
//! it, `setup.rs` the index work (overlap pass, lane set-up) for portable and AVX-512 lanes.
//!
//! Per chunk of candidate slots:
//! 1. an overlap pass (`ChunkSetup`: eight candidates per iteration with AVX-512, one at a time
//!    otherwise, both without a branch) tests every candidate (d² < (Ri + Rj)²) and lists the
//!    touching ones and those that separated ([`ChunkLists`]); the separated ones get their
//!    history reset;
//! 2. the touching pairs go through the kernel eight at a time: their indices are set up (in
//!    vector registers with AVX-512), their kinematics and history gathered into a
//!    structure-of-arrays batch, [`linear_kernel`] computes all eight, the history is scattered
//!    back (a short last batch repeats its last pair; repeats are not written back) and the
//!    forces are stored as eight lanes in [`ChunkForces`], in the order of the touching list.
//!
//! The caller ([`crate::engine::contacts::contact_block`]) then adds the forces to the particles.
//!
//! The kernel is the lane-wise transcription of [`crate::engine::geom::pair_geom`],
//! [`crate::engine::assign::sphere_contact`] and
//! `crate::engine::laws::linear::normal_and_shear_update` (equations there), operation for
//! operation, so its results equal the per-pair code bit for bit; the three branches of the scalar
//! code become lane selects:
//! - a new contact starts from zero shear force and takes the current normal as its previous one;
//! - a zero stored shear force is not rotated (for finite inputs the rotation of a zero vector is
//!   +0 too, even from a stored −0; the select also keeps the scalar result for non-finite ones);
//! - Coulomb slip scales the shear force by μFn/|Fs| only in the lanes that slide.
//!
//! The scalar law and this batch are deliberate twins: the scalar one is the reference and serves
//! every law, the batch is the fast path of one. The bit-identity test
//! `contact_batch::tests::batched_linear_contacts_equal_the_per_pair_law_bit_for_bit` runs both on
//! pairs that cover every branch and requires identical bits; `every_contact_kernel_gives_the_same_state`
//! and `pairs_across_blocks_give_the_same_state_for_any_thread_count_and_kernel`
//! (`tests/invariants.rs`) and `bench_contact_kernels_give_the_same_state_hash` (`tests/bench.rs`)
//! run whole simulations through every [`ContactKernel`] and require identical states. A change
//! to one twin is a change to both.
//!
//! Two rare cases leave the lanes for the scalar code, so nothing is approximated: a frame rotation
//! larger than 1e-4 rad in one step (the Taylor series of the rotation factors is replaced by
//! `sin_cos` for that lane), and a pair with d² < (Ri + Rj)² whose rounded overlap Ri + Rj − √d² is
//! not positive (that pair goes through the per-pair path, which ends the contact).
//!
//! Other contact laws (Hertz–Mindlin, rolling resistance, any law added later) use the per-pair
//! path ([`crate::engine::contacts::update_contact_pair`]); a batched kernel is an optional speed-up for one law, never a
//! requirement for adding one. `ContactKernel` picks the path; the engine's tests run the same
//! simulation through every path and require identical states.

mod chunk;
mod kernel;
mod probe;
mod setup;
#[cfg(test)]
pub(crate) mod tests;

pub use chunk::{
    CHUNK, ChunkForces, ChunkLists, ChunkScratch, ForceGroup, PerPair, run_chunk,
    with_chunk_scratch,
};
pub(crate) use kernel::{FrameRotationLanes, PairIndex, ParticleSource, pair_kinematics};
pub use kernel::{LinearLanes, LinearLanesOut, PairLanes, linear_kernel};
pub(crate) use setup::ChunkSetup;

use super::lanes::{avx2_available, avx512_available};
use super::params::Material;
use serde::{Deserialize, Serialize};

/// Which implementation runs the contact stage and the bond stage (the bond stage has a batched
/// kernel for its one law, [`crate::engine::bond_batch`], used with the same lanes), and the
/// particle update of the integrate stage (eight particles at a time in SIMD lanes,
/// [`crate::engine::integrate`]; the scalar code with portable lanes or per pair).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKernel {
    /// The fastest batched lanes this CPU runs ([`BatchLanes::best`]) for the plain linear law
    /// and the parallel bond; other laws run per pair.
    #[default]
    Auto,
    /// Always the per-pair code (every contact law).
    PerPair,
    /// Eight-lane batches with portable element loops (plain linear law only).
    Portable,
    /// Eight-lane batches in two AVX2 registers per value (AVX2 CPUs only).
    Avx2,
    /// Eight-lane batches in AVX-512 registers (AVX-512F CPUs only).
    Avx512,
}

impl ContactKernel {
    /// Every choice with its name (`auto`, `per_pair`, `portable`, `avx2`, `avx512`).
    pub const ALL: [(ContactKernel, &'static str); 5] = [
        (ContactKernel::Auto, "auto"),
        (ContactKernel::PerPair, "per_pair"),
        (ContactKernel::Portable, "portable"),
        (ContactKernel::Avx2, "avx2"),
        (ContactKernel::Avx512, "avx512"),
    ];
}

impl std::str::FromStr for ContactKernel {
    type Err = String;

    /// Parse a name of [`ContactKernel::ALL`]; the error lists the valid names.
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .find(|(_, name)| *name == s)
            .map(|(k, _)| *k)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|(_, n)| *n).collect();
                format!("`{s}` is not a contact kernel: one of {}", names.join(", "))
            })
    }
}

impl ContactKernel {
    /// The batched implementation this choice runs for a law that has a batched kernel, or `None`
    /// for the per-pair code. Errors name the choice that this CPU cannot run.
    pub fn resolve(self) -> Result<Option<BatchLanes>, String> {
        let forced = |l: BatchLanes| {
            if l.runs_here() {
                Ok(Some(l))
            } else {
                Err(format!(
                    "contact kernel `{}` needs a CPU with {}, which this one lacks; use `auto`, `portable` or `per_pair`",
                    l.name(),
                    l.instruction_set()
                ))
            }
        };
        match self {
            ContactKernel::Auto => Ok(Some(BatchLanes::best())),
            ContactKernel::PerPair => Ok(None),
            ContactKernel::Portable => forced(BatchLanes::Portable),
            ContactKernel::Avx2 => forced(BatchLanes::Avx2),
            ContactKernel::Avx512 => forced(BatchLanes::Avx512),
        }
    }
}

/// The lanes `auto` runs in this process, fixed at first use.
static AUTO_LANES: std::sync::OnceLock<BatchLanes> = std::sync::OnceLock::new();

impl ContactKernel {
    /// The forced choice of one batched implementation.
    pub fn from_lanes(lanes: BatchLanes) -> Self {
        match lanes {
            BatchLanes::Portable => ContactKernel::Portable,
            BatchLanes::Avx2 => ContactKernel::Avx2,
            BatchLanes::Avx512 => ContactKernel::Avx512,
        }
    }
}

/// A resolved batched implementation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BatchLanes {
    /// [`crate::engine::lanes::Portable`] lanes.
    Portable,
    /// AVX2 lanes (only constructed after the CPU check).
    Avx2,
    /// AVX-512 lanes (only constructed after the CPU check).
    Avx512,
}

impl BatchLanes {
    /// Every implementation.
    pub const ALL: [BatchLanes; 3] = [BatchLanes::Avx512, BatchLanes::Avx2, BatchLanes::Portable];

    /// The name `rockdem bench` prints and `--contact-kernel` takes.
    pub fn name(self) -> &'static str {
        match self {
            BatchLanes::Portable => "portable",
            BatchLanes::Avx2 => "avx2",
            BatchLanes::Avx512 => "avx512",
        }
    }

    /// The instruction set the implementation needs.
    pub fn instruction_set(self) -> &'static str {
        match self {
            BatchLanes::Portable => "none beyond the target's baseline",
            BatchLanes::Avx2 => "AVX2",
            BatchLanes::Avx512 => "AVX-512F",
        }
    }

    /// Whether this CPU runs it.
    pub fn runs_here(self) -> bool {
        match self {
            BatchLanes::Portable => true,
            BatchLanes::Avx2 => avx2_available(),
            BatchLanes::Avx512 => avx512_available(),
        }
    }

    /// The implementations this CPU runs (in [`BatchLanes::ALL`] order), and a line naming
    /// those it lacks, if any, for tests to print ("not tested on this CPU: …").
    pub fn on_this_cpu() -> (Vec<BatchLanes>, Option<String>) {
        let (here, missing): (Vec<_>, Vec<_>) = Self::ALL.into_iter().partition(|l| l.runs_here());
        let note = (!missing.is_empty()).then(|| {
            let names: Vec<String> = missing
                .iter()
                .map(|l| format!("{} (needs {})", l.name(), l.instruction_set()))
                .collect();
            format!("not tested on this CPU: {}", names.join(", "))
        });
        (here, note)
    }

    /// The implementation `auto` picks: the one given to [`BatchLanes::prefer`], else the fastest
    /// on this CPU of those it runs, measured once per process (`probe.rs`; all give the same
    /// bits).
    pub fn best() -> BatchLanes {
        *AUTO_LANES.get_or_init(|| {
            let here: Vec<BatchLanes> = Self::ALL.into_iter().filter(|l| l.runs_here()).collect();
            probe::fastest(&here)
        })
    }

    /// Make `auto` run `lanes` in this process (e.g. to check that every path gives the same
    /// results). Refused, naming the instruction set, on a CPU that lacks it, and once `auto` has
    /// been resolved to another implementation.
    pub fn prefer(lanes: BatchLanes) -> Result<(), String> {
        ContactKernel::from_lanes(lanes).resolve()?;
        match AUTO_LANES.get_or_init(|| lanes) {
            l if *l == lanes => Ok(()),
            l => Err(format!(
                "the SIMD path is already `{}` in this process; choose it before any simulation",
                l.name()
            )),
        }
    }
}

/// Loop-invariant inputs of the linear law.
#[derive(Debug, Clone, Copy)]
pub struct LinearConstants {
    /// Contact effective modulus E* [Pa].
    pub contact_modulus: f64,
    /// 1/κ* [-], as the per-pair code hoists it.
    pub inv_stiffness_ratio: f64,
    /// Friction coefficient μ [-].
    pub friction: f64,
    /// Time step [s].
    pub dt: f64,
}

impl LinearConstants {
    /// From the material and the time step.
    pub fn new(mat: &Material, dt: f64) -> Self {
        Self {
            contact_modulus: mat.contact_modulus,
            inv_stiffness_ratio: 1.0 / mat.contact_stiffness_ratio,
            friction: mat.friction,
            dt,
        }
    }
}

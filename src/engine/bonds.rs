//! Store of parallel bonds, kept apart from contacts (as LAMMPS BPM): created once at specimen
//! installation, only ever removed. Broken bonds stay in place (transmitting nothing) until the next
//! neighbour-list rebuild compacts the store.

use super::PairForce;
use super::assign::BondParams;
use super::blocks::{Block, BlockIncidence, CrossRecords};
use super::bond_batch::{PerBond, run_chunk};
use super::bond_columns::{BondColumns, ColumnsMut};
use super::contact_batch::{BatchLanes, CHUNK, ChunkScratch, with_chunk_scratch};
use super::geom::pair_geom;
use super::laws::{BondState, BreakMode, parallel_bond};
use super::particles::Particles;
use serde::{Deserialize, Serialize};

/// One intact bond.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// Stable bond id (index at installation), used in crack records and for seeding.
    pub id: u32,
    /// Lower particle index.
    pub i: u32,
    /// Higher particle index.
    pub j: u32,
    /// Constants.
    pub params: BondParams,
    /// History.
    pub state: BondState,
    /// Set in the step the bond breaks; broken bonds are removed at the next compaction.
    pub broken: bool,
    /// How it broke (set once, in the step it breaks).
    pub break_mode: Option<BreakMode>,
    /// True until the break has been written to the crack log.
    pub pending_record: bool,
}

/// Bonds, their cross-block force records and the block structure.
#[derive(Debug, Clone, Default)]
pub struct BondStore {
    /// Bonds (intact, plus those broken since the last compaction).
    pub bonds: Vec<Bond>,
    /// Cross records, one per bond whose j lies in a later block than i, in bond order: its last
    /// force ([`crate::engine::blocks`]).
    pub cross_records: Vec<PairForce>,
    /// Blocks of the owner-block force sums and the per-particle lists of cross records.
    pub incidence: BlockIncidence,
    /// Bonds installed at creation.
    pub installed: usize,
    /// True when broken bonds await compaction.
    pub needs_compaction: bool,
    /// The kernel's copy of the bonds' constants and history ([`crate::engine::bond_columns`]),
    /// rebuilt with the incidence lists.
    pub columns: BondColumns,
}

impl BondStore {
    /// Store with the given bonds, all intact.
    pub fn new(bonds: Vec<Bond>, n_particles: usize) -> Self {
        let mut s = Self {
            installed: bonds.len(),
            bonds,
            ..Default::default()
        };
        s.reindex(n_particles);
        s
    }

    /// Store restored from a checkpoint (broken bonds awaiting compaction included).
    pub fn restore(
        bonds: Vec<Bond>,
        installed: usize,
        needs_compaction: bool,
        n_particles: usize,
    ) -> Self {
        let mut s = Self {
            installed,
            bonds,
            needs_compaction,
            ..Default::default()
        };
        s.reindex(n_particles);
        s
    }

    /// Drop broken bonds and rebuild the incidence lists.
    pub fn compact(&mut self, n_particles: usize) {
        if self.needs_compaction {
            self.bonds.retain(|b| !b.broken);
            self.reindex(n_particles);
            self.needs_compaction = false;
        }
    }

    fn reindex(&mut self, n_particles: usize) {
        self.columns = BondColumns::from_bonds(&self.bonds);
        self.incidence = BlockIncidence::build(n_particles, self.bonds.iter().map(|b| (b.i, b.j)));
        self.cross_records.clear();
        self.cross_records
            .resize(self.incidence.cross_slots(), PairForce::default());
    }

    /// Number of intact bonds.
    pub fn intact(&self) -> usize {
        self.bonds.iter().filter(|b| !b.broken).count()
    }
}

/// The bond stage for one bond (the per-bond path): a broken bond gets a zero force; an intact
/// one goes through [`pair_geom`] → [`parallel_bond::update`], and a break is flagged for the crack
/// log. Returns 1 if the bond broke in this step.
#[inline(always)]
pub fn update_bond(p: &Particles, dt: f64, b: &mut Bond, out: &mut PairForce) -> u32 {
    if b.broken {
        *out = PairForce::default();
        return 0;
    }
    let (i, j) = (b.i as usize, b.j as usize);
    let delta = p.position[j] - p.position[i];
    let g = pair_geom(
        delta,
        delta.norm(),
        p.radius[i],
        p.radius[j],
        &p.velocity[i],
        &p.velocity[j],
        &p.angular_velocity[i],
        &p.angular_velocity[j],
    );
    let (f, mode) = parallel_bond::update(&g, &b.params, dt, &mut b.state);
    *out = f;
    if mode.is_some() {
        b.broken = true;
        b.break_mode = mode;
        b.pending_record = true;
        1
    } else {
        0
    }
}

/// The bond stage for one block ([`crate::engine::blocks`]), after its contacts: chunk by chunk
/// its bonds go through the law (the eight-lane kernel when `lanes` is given, else `per_bond`,
/// which is [`update_bond`]) and the force of every bond intact at the start of the step is added
/// in bond order; a cross bond broken earlier gets its record zeroed. Returns the number of bonds
/// that broke.
pub fn bond_block(
    lanes: Option<BatchLanes>,
    p: &Particles,
    dt: f64,
    per_bond: &PerBond<'_>,
    block: Block<'_, (&mut [Bond], CrossRecords<'_>, ColumnsMut<'_>)>,
) -> u32 {
    let Block {
        slots: (bonds, mut records, mut columns),
        mut resultants,
    } = block;
    assert_eq!(
        columns.len(),
        bonds.len(),
        "bond columns out of step with the bonds"
    );
    with_chunk_scratch(|scratch| {
        let mut broke = 0;
        for start in (0..bonds.len()).step_by(CHUNK) {
            let r = start..(start + CHUNK).min(bonds.len());
            let (b, mut rec) = (&mut bonds[r.clone()], records.range(r.clone()));
            let mut cols = columns.range(r.clone());
            match lanes {
                Some(lanes) => {
                    let ChunkScratch { forces, lists } = &mut *scratch;
                    broke += run_chunk(lanes, p, dt, b, &mut cols, forces, lists, per_bond);
                }
                None => {
                    // The per-bond code fills the same lists and forces.
                    scratch.clear_lists();
                    for (k, bond) in b.iter_mut().enumerate() {
                        let was_broken = bond.broken;
                        let mut pf = PairForce::default();
                        broke += per_bond(bond, &mut pf);
                        if !bond.broken {
                            cols.write_history(k, &bond.state);
                        }
                        if was_broken {
                            scratch.push_inactive(k);
                        } else {
                            scratch.push_active(k, &pf);
                        }
                    }
                }
            }
            scratch.sum_into(&mut resultants, |k| [b[k].i, b[k].j], &mut rec);
        }
        broke
    })
}

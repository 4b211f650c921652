//! Store of parallel bonds, kept apart from contacts (as LAMMPS BPM): created once at specimen
//! installation, only ever removed. Broken bonds stay in place (transmitting nothing) until the next
//! neighbour-list rebuild compacts the store. While the simulation steps, the intact bonds'
//! history lives in columns ([`crate::engine::bond_columns`]) and the rows are brought up to date
//! when read ([`BondStore::bonds`]).

use super::PairForce;
use super::assign::BondParams;
use super::blocks::{Block, BlockIncidence, CrossRecords};
use super::bond_batch::{PerBond, run_chunk};
use super::bond_columns::{BondColumns, ColumnsMut};
use super::contact_batch::{BatchLanes, CHUNK, ChunkScratch, with_chunk_scratch};
use super::geom::pair_geom;
use super::laws::parallel_bond::{BondResponse, LinearBond};
use super::laws::{BondState, BreakMode, parallel_bond};
use super::particles::Particles;
use serde::{Deserialize, Serialize};
use std::cell::UnsafeCell;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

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
///
/// The history of the intact bonds is kept in [`BondColumns`] while the simulation steps: the
/// bond stage reads and writes only the columns, and the rows' history is brought up to date
/// from them when the rows are next read ([`BondStore::bonds`]). Constants, flags and the broken
/// bonds' rows are always current in the rows.
#[derive(Default)]
pub struct BondStore {
    /// Bonds (intact, plus those broken since the last compaction).
    rows: UnsafeCell<Vec<Bond>>,
    /// True when the intact bonds' history in `rows` is older than in `columns`.
    stale: AtomicBool,
    /// Held while stale rows are brought up to date.
    sync: Mutex<()>,
    /// Cross records, one per bond whose j lies in a later block than i, in bond order: its last
    /// force ([`crate::engine::blocks`]).
    pub cross_records: Vec<PairForce>,
    /// Blocks of the owner-block force sums and the per-particle lists of cross records.
    pub incidence: BlockIncidence,
    /// Bonds installed at creation.
    pub installed: usize,
    /// True when broken bonds await compaction.
    pub needs_compaction: bool,
    /// The bonds' constants and history as the kernel reads them ([`crate::engine::bond_columns`]),
    /// rebuilt with the incidence lists.
    columns: BondColumns,
}

// SAFETY: `rows` is only written through `&mut self`, or under `sync` while `stale` is set; while
// it is set no reference to the rows exists (every `&[Bond]` is handed out after the rows are up
// to date, and `stale` is only set through `&mut self`, which ends those borrows).
unsafe impl Sync for BondStore {}

impl Clone for BondStore {
    fn clone(&self) -> Self {
        Self {
            rows: UnsafeCell::new(self.bonds().to_vec()),
            stale: AtomicBool::new(false),
            sync: Mutex::new(()),
            cross_records: self.cross_records.clone(),
            incidence: self.incidence.clone(),
            installed: self.installed,
            needs_compaction: self.needs_compaction,
            columns: self.columns.clone(),
        }
    }
}

impl std::fmt::Debug for BondStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BondStore")
            .field("bonds", &self.bonds())
            .field("cross_records", &self.cross_records)
            .field("incidence", &self.incidence)
            .field("installed", &self.installed)
            .field("needs_compaction", &self.needs_compaction)
            .finish()
    }
}

impl BondStore {
    /// Store with the given bonds, all intact.
    pub fn new(bonds: Vec<Bond>, n_particles: usize) -> Self {
        let mut s = Self {
            installed: bonds.len(),
            rows: UnsafeCell::new(bonds),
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
            rows: UnsafeCell::new(bonds),
            needs_compaction,
            ..Default::default()
        };
        s.reindex(n_particles);
        s
    }

    /// The bonds (intact, plus those broken since the last compaction), their history up to date.
    pub fn bonds(&self) -> &[Bond] {
        if self.stale.load(Ordering::Acquire) {
            let _held = self.sync.lock().unwrap_or_else(|e| e.into_inner());
            if self.stale.load(Ordering::Acquire) {
                // SAFETY: see `impl Sync`: while `stale` is set nobody holds a reference to the
                // rows, and `sync` makes this the only writer.
                let rows = unsafe { &mut *self.rows.get() };
                self.columns.write_rows(rows);
                self.stale.store(false, Ordering::Release);
            }
        }
        // SAFETY: the rows are up to date and only change through `&mut self`.
        unsafe { &*self.rows.get() }
    }

    /// The bonds for changing their flags, without bringing the intact bonds' history up to
    /// date (for the rows of broken bonds, which are always current, and for the flags).
    pub fn flags_mut(&mut self) -> &mut [Bond] {
        self.rows.get_mut()
    }

    /// The incidence, and the rows (history possibly older than the columns'), cross records and
    /// columns, for the bond stage, which updates the history in the columns only.
    pub fn stage_parts(
        &mut self,
    ) -> (
        &BlockIncidence,
        (&mut [Bond], CrossRecords<'_>, ColumnsMut<'_>),
    ) {
        *self.stale.get_mut() = true;
        (
            &self.incidence,
            (
                self.rows.get_mut().as_mut_slice(),
                self.incidence.records(&mut self.cross_records),
                self.columns.view(),
            ),
        )
    }

    /// Drop broken bonds and rebuild the incidence lists.
    pub fn compact(&mut self, n_particles: usize) {
        if self.needs_compaction {
            self.bonds();
            self.rows.get_mut().retain(|b| !b.broken);
            self.reindex(n_particles);
            self.needs_compaction = false;
        }
    }

    fn reindex(&mut self, n_particles: usize) {
        self.bonds();
        let rows = self.rows.get_mut();
        self.columns = BondColumns::from_bonds(rows);
        self.incidence = BlockIncidence::build(n_particles, rows.iter().map(|b| (b.i, b.j)));
        self.cross_records.clear();
        self.cross_records
            .resize(self.incidence.cross_slots(), PairForce::default());
    }

    /// Number of bonds (intact, plus those broken since the last compaction).
    pub fn len(&self) -> usize {
        self.columns.len()
    }

    /// Whether there are no bonds.
    pub fn is_empty(&self) -> bool {
        self.columns.is_empty()
    }

    /// Number of intact bonds.
    pub fn intact(&self) -> usize {
        self.bonds().iter().filter(|b| !b.broken).count()
    }
}

/// The bond stage for one bond (the per-bond path): a broken bond gets a zero force; an intact
/// one goes through [`pair_geom`] → [`parallel_bond::update`], and a break is flagged for the crack
/// log. Returns 1 if the bond broke in this step.
#[inline(always)]
pub fn update_bond(p: &Particles, dt: f64, b: &mut Bond, out: &mut PairForce) -> u32 {
    update_bond_with(p, dt, b, out, &LinearBond)
}

/// [`update_bond`] for a bond whose normal response is `r` ([`parallel_bond::update_with`]).
#[inline(always)]
pub fn update_bond_with<R: BondResponse>(
    p: &Particles,
    dt: f64,
    b: &mut Bond,
    out: &mut PairForce,
    r: &R,
) -> u32 {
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
    let (f, mode) = parallel_bond::update_with(&g, &b.params, dt, &mut b.state, r);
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
                        if !was_broken {
                            cols.read_history(k, &mut bond.state);
                        }
                        let mut pf = PairForce::default();
                        broke += per_bond(bond, &mut pf);
                        cols.set_broken(k, bond.broken);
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
            let pairs = cols.pairs();
            scratch.sum_into(&mut resultants, |k| pairs[k], &mut rec);
        }
        broke
    })
}

//! The bond constants and history that the eight-lane bond kernel reads, as columns: one f64
//! array per field, in bond order, next to the bonds' own rows ([`Bond`]).
//!
//! Eight consecutive bonds then give each field as two plain vector loads (no transposes), and
//! their new history goes back as plain vector stores. The columns are a copy: the rows of
//! [`Bond`] stay the store of record, and every update of an intact bond's history writes both
//! (the batched kernel, the per-bond path and the bonds that the batch hands to the per-bond code),
//! so at the start of each step the columns of every intact bond equal its rows. They are rebuilt
//! from the rows whenever the bond list changes ([`crate::engine::bonds::BondStore`]). Broken bonds
//! are never read from the columns.
//!
//! Layout: tiles of [`TILE`] bonds; inside a tile, field f of bond k lies at `f · COLUMN + k`, so
//! the kernel addresses every field from one pointer with a constant offset. A column is one cache
//! line longer than the tile ([`COLUMN`]), so that the lines of one bond's fields fall into
//! different sets of a set-associative cache (with a power-of-two stride, all 21 would compete for
//! one set of the L1 cache). A group of eight bonds that crosses a tile boundary takes the row
//! path.

use super::blocks::SlotSplit;
use super::bonds::Bond;
use super::laws::BondState;
use std::marker::PhantomData;

/// Bonds per tile.
pub const TILE: usize = 1024;
/// Fields per bond.
pub const FIELDS: usize = 21;
/// Distance between two columns of a tile, in f64.
pub const COLUMN: usize = TILE + 8;
/// f64 per tile.
const TILE_LEN: usize = FIELDS * COLUMN;

/// Field numbers (column f of a tile).
pub mod field {
    /// k̄nĀ.
    pub const KN_AREA: usize = 0;
    /// k̄sĀ.
    pub const KS_AREA: usize = 1;
    /// k̄nĪ.
    pub const KN_INERTIA: usize = 2;
    /// k̄sJ̄.
    pub const KS_POLAR: usize = 3;
    /// 1/Ā.
    pub const INV_AREA: usize = 4;
    /// β̄R̄/Ī.
    pub const BETA_R_OVER_I: usize = 5;
    /// β̄R̄/J̄.
    pub const BETA_R_OVER_J: usize = 6;
    /// σ̄c.
    pub const TENSILE_STRENGTH: usize = 7;
    /// c̄.
    pub const COHESION: usize = 8;
    /// tan φ̄.
    pub const TAN_FRICTION_ANGLE: usize = 9;
    /// d₀.
    pub const REST_DISTANCE: usize = 10;
    /// F̄s x, y, z (history from here on).
    pub const SHEAR: usize = 11;
    /// M̄t.
    pub const TWIST: usize = 14;
    /// M̄b x, y, z.
    pub const BENDING: usize = 15;
    /// Previous normal x, y, z.
    pub const NORMAL_PREV: usize = 18;
}

/// The columns of a bond list and the bonds' particle pairs.
#[derive(Debug, Clone, Default)]
pub struct BondColumns {
    data: Vec<f64>,
    pairs: Vec<[u32; 2]>,
}

impl BondColumns {
    /// The columns of `bonds` (every bond, broken or not).
    pub fn from_bonds(bonds: &[Bond]) -> Self {
        let tiles = bonds.len().div_ceil(TILE);
        let mut c = Self {
            data: vec![0.0; tiles * TILE_LEN],
            pairs: bonds.iter().map(|b| [b.i, b.j]).collect(),
        };
        for (k, b) in bonds.iter().enumerate() {
            let p = &b.params;
            let at = (k / TILE) * TILE_LEN + k % TILE;
            let consts = [
                p.kn_area,
                p.ks_area,
                p.kn_inertia,
                p.ks_polar,
                p.inv_area,
                p.beta_r_over_i,
                p.beta_r_over_j,
                p.tensile_strength,
                p.cohesion,
                p.tan_friction_angle,
                b.state.rest_distance,
            ];
            for (f, v) in consts.into_iter().enumerate() {
                c.data[at + f * COLUMN] = v;
            }
            c.view().write_history(k, &b.state);
        }
        c
    }

    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Whether there are no bonds.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// All bonds' columns, for writing.
    pub fn view(&mut self) -> ColumnsMut<'_> {
        ColumnsMut {
            data: self.data.as_mut_ptr(),
            start: 0,
            len: self.pairs.len(),
            pairs: &self.pairs,
            _columns: PhantomData,
        }
    }
}

/// The columns of a range of bonds, borrowed for writing (split like the bond slice itself).
#[derive(Debug)]
pub struct ColumnsMut<'a> {
    data: *mut f64,
    start: usize,
    len: usize,
    pairs: &'a [[u32; 2]],
    _columns: PhantomData<&'a mut [f64]>,
}

// SAFETY: a view only reaches the entries of its own bond range, which no other view covers
// (views are made by splitting one exclusive borrow of the columns), like a `&mut [f64]`.
unsafe impl Send for ColumnsMut<'_> {}

impl SlotSplit for ColumnsMut<'_> {
    fn split_slots(self, k: usize) -> (Self, Self) {
        assert!(k <= self.len);
        let (p0, p1) = self.pairs.split_at(k);
        (
            ColumnsMut {
                len: k,
                pairs: p0,
                ..self
            },
            ColumnsMut {
                start: self.start + k,
                len: self.len - k,
                pairs: p1,
                ..self
            },
        )
    }
}

impl ColumnsMut<'_> {
    /// Bonds `r` of this view.
    pub fn range(&mut self, r: std::ops::Range<usize>) -> ColumnsMut<'_> {
        assert!(r.start <= r.end && r.end <= self.len);
        ColumnsMut {
            data: self.data,
            start: self.start + r.start,
            len: r.end - r.start,
            pairs: &self.pairs[r],
            _columns: PhantomData,
        }
    }

    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the view holds no bond.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The particle pairs (i, j) of the view's bonds.
    pub fn pairs(&self) -> &[[u32; 2]] {
        self.pairs
    }

    /// Pointer to field 0 of bond `k` when bonds `k .. k + 8` lie in one tile (field f at
    /// `+ f · COLUMN`, the next bonds at `+ 1 …`), else `None`.
    #[inline(always)]
    pub fn group(&mut self, k: usize) -> Option<*mut f64> {
        assert!(k + 8 <= self.len);
        let g = self.start + k;
        let (tile, at) = (g / TILE, g % TILE);
        (at + 8 <= TILE).then(|| {
            // SAFETY: tile `tile` exists (bond g does), so the offset is inside the data.
            unsafe { self.data.add(tile * TILE_LEN + at) }
        })
    }

    /// Ask for the cache lines of every field of bond `k`, if it is in the view (a hint only).
    #[inline(always)]
    pub fn prefetch(&self, k: usize) {
        #[cfg(target_arch = "x86_64")]
        if k < self.len {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let g = self.start + k;
            let at = self.data.wrapping_add((g / TILE) * TILE_LEN + g % TILE);
            for f in 0..FIELDS {
                // SAFETY: prefetching never faults.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(at.wrapping_add(f * COLUMN).cast::<i8>()) };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = k;
    }

    /// Write the history of bond `k` (after an update outside the batched kernel).
    #[inline]
    pub fn write_history(&mut self, k: usize, s: &BondState) {
        self.write_history_values(
            k,
            [
                s.shear_force.x,
                s.shear_force.y,
                s.shear_force.z,
                s.twisting_moment,
                s.bending_moment.x,
                s.bending_moment.y,
                s.bending_moment.z,
                s.normal_prev.x,
                s.normal_prev.y,
                s.normal_prev.z,
            ],
        );
    }

    /// Write the history fields of bond `k`: F̄s, M̄t, M̄b and the previous normal, in field
    /// order.
    #[inline]
    pub fn write_history_values(&mut self, k: usize, values: [f64; 10]) {
        assert!(k < self.len);
        let g = self.start + k;
        let at = (g / TILE) * TILE_LEN + g % TILE;
        for (f, v) in values.into_iter().enumerate() {
            // SAFETY: bond g is inside this view, so its tile exists.
            unsafe { *self.data.add(at + (field::SHEAR + f) * COLUMN) = v };
        }
    }
}

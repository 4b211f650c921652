//! The bond constants and history that the eight-lane bond kernel reads, as columns: one f64
//! array per field, in bond order, next to the bonds' own rows ([`Bond`]).
//!
//! Eight consecutive bonds then give each field as two plain vector loads (no transposes), and
//! their new history goes back as plain vector stores. While the simulation steps, the columns
//! hold the intact bonds' history: the bond stage reads and writes only them (the per-bond code
//! copies a bond's history from its columns into its row and back), and the rows are brought up
//! to date from them when they are read ([`crate::engine::bonds::BondStore::bonds`]). The
//! columns are rebuilt from the rows whenever the bond list changes. A broken bond's row holds
//! its last history; its columns are never read again.
//!
//! Layout: tiles of [`TILE`] bonds; inside a tile, field f of bond k lies at `f · COLUMN + k`, so
//! the kernel addresses every field from one pointer with a constant offset. A column is one cache
//! line longer than the tile ([`COLUMN`]), so that the lines of one bond's fields fall into
//! different sets of a set-associative cache (with a power-of-two stride, all 21 would compete for
//! one set of the L1 cache). A group of eight bonds that crosses a tile boundary reads its fields
//! bond by bond.

use super::V3;
use super::blocks::SlotSplit;
use super::bonds::Bond;
use super::laws::BondState;
use std::marker::PhantomData;

/// Bonds per tile.
pub const TILE: usize = 1024;
/// Fields per bond.
pub const FIELDS: usize = 22;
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
    /// F̄n (written by the kernel, not read).
    pub const NORMAL_FORCE: usize = 21;
}

/// History fields per bond (fields [`field::SHEAR`] ..= [`field::NORMAL_FORCE`]).
pub const HISTORY: usize = 11;

/// The columns of a bond list, the bonds' particle pairs and their broken flags.
#[derive(Debug, Clone, Default)]
pub struct BondColumns {
    data: Vec<f64>,
    pairs: Vec<[u32; 2]>,
    broken: Vec<bool>,
}

impl BondColumns {
    /// The columns of `bonds` (every bond, broken or not).
    pub fn from_bonds(bonds: &[Bond]) -> Self {
        let tiles = bonds.len().div_ceil(TILE);
        assert!(
            tiles * TILE_LEN <= i32::MAX as usize,
            "too many bonds for 32-bit column offsets"
        );
        let mut c = Self {
            data: vec![0.0; tiles * TILE_LEN],
            pairs: bonds.iter().map(|b| [b.i, b.j]).collect(),
            broken: bonds.iter().map(|b| b.broken).collect(),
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

    /// Bring the history of the intact bonds among `rows` (the bonds these columns were built
    /// from) up to date from the columns.
    pub fn write_rows(&self, rows: &mut [Bond]) {
        assert_eq!(rows.len(), self.len(), "columns of another bond list");
        for (k, b) in rows.iter_mut().enumerate().filter(|(_, b)| !b.broken) {
            let at = (k / TILE) * TILE_LEN + k % TILE;
            read_state(|f| self.data[at + f * COLUMN], &mut b.state);
        }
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
            broken: &mut self.broken,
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
    broken: &'a mut [bool],
    _columns: PhantomData<&'a mut [f64]>,
}

// SAFETY: a view only reaches the entries of its own bond range, which no other view covers
// (views are made by splitting one exclusive borrow of the columns), like a `&mut [f64]`.
unsafe impl Send for ColumnsMut<'_> {}

impl SlotSplit for ColumnsMut<'_> {
    fn split_slots(self, k: usize) -> (Self, Self) {
        assert!(k <= self.len);
        let (p0, p1) = self.pairs.split_at(k);
        let (b0, b1) = self.broken.split_at_mut(k);
        (
            ColumnsMut {
                data: self.data,
                start: self.start,
                len: k,
                pairs: p0,
                broken: b0,
                _columns: PhantomData,
            },
            ColumnsMut {
                data: self.data,
                start: self.start + k,
                len: self.len - k,
                pairs: p1,
                broken: b1,
                _columns: PhantomData,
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
            pairs: &self.pairs[r.clone()],
            broken: &mut self.broken[r],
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

    /// Whether each of the view's bonds is broken.
    #[inline(always)]
    pub fn broken(&self) -> &[bool] {
        self.broken
    }

    /// Record whether bond `k` is broken (after the per-bond code ran on it).
    #[inline]
    pub fn set_broken(&mut self, k: usize, broken: bool) {
        self.broken[k] = broken;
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

    /// Offset of bond `k`'s field 0 from [`ColumnsMut::base`] (field f at `+ f · COLUMN`).
    #[inline(always)]
    pub fn offset(&self, k: usize) -> usize {
        assert!(k < self.len);
        let g = self.start + k;
        (g / TILE) * TILE_LEN + g % TILE
    }

    /// Pointer that [`ColumnsMut::offset`] counts from.
    #[inline(always)]
    pub fn base(&mut self) -> *mut f64 {
        self.data
    }

    /// Copy the history of bond `k` from the columns into `s` (d₀ included).
    #[inline]
    pub fn read_history(&self, k: usize, s: &mut BondState) {
        let at = self.offset(k);
        // SAFETY: bond k is inside this view, so its tile exists.
        read_state(|f| unsafe { *self.data.add(at + f * COLUMN) }, s);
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
                s.normal_force,
            ],
        );
    }

    /// Write the history fields of bond `k`: F̄s, M̄t, M̄b, the previous normal and F̄n, in field
    /// order.
    #[inline]
    pub fn write_history_values(&mut self, k: usize, values: [f64; HISTORY]) {
        let at = self.offset(k);
        for (f, v) in values.into_iter().enumerate() {
            // SAFETY: bond k is inside this view, so its tile exists.
            unsafe { *self.data.add(at + (field::SHEAR + f) * COLUMN) = v };
        }
    }
}

/// A bond's history from its fields (`get(f)`, f a field number).
#[inline]
fn read_state(get: impl Fn(usize) -> f64, s: &mut BondState) {
    let v3 = |f: usize| V3::new(get(f), get(f + 1), get(f + 2));
    s.normal_force = get(field::NORMAL_FORCE);
    s.shear_force = v3(field::SHEAR);
    s.twisting_moment = get(field::TWIST);
    s.bending_moment = v3(field::BENDING);
    s.normal_prev = v3(field::NORMAL_PREV);
    s.rest_distance = get(field::REST_DISTANCE);
}

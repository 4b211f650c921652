//! The bond stage eight intact bonds at a time, in [`Lanes`].
//!
//! Per chunk of bonds: broken bonds get a zero force; the intact ones are listed without a branch
//! and go through [`parallel_bond_kernel`] eight at a time, each group as soon as the list holds
//! it, while the cache lines of the bonds ahead are requested. The constants and history come from
//! the bond columns ([`crate::engine::bond_columns`]): a group of eight consecutive bonds inside
//! one tile (the common case: almost all bonds are intact) reads each field with plain vector
//! loads where the kernel uses it ([`ColumnGroup`]) and stores its new history with plain vector
//! stores; any other group (a short last group, which repeats its last bond, a gap left by a
//! broken bond, a tile boundary) reads the constants as whole rows of the `repr(C)`
//! [`crate::engine::assign::BondParams`] transposed into lanes ([`Lanes::gather_rows`]) and the
//! history element by element from the columns, and writes its history bond by bond. The
//! particles' kinematics are gathered by index. The kernel is the lane-wise transcription of
//! [`crate::engine::geom::pair_geom`] and [`crate::engine::laws::parallel_bond::update`]
//! (equations there), operation for operation, so its results equal the per-bond code bit for bit.
//! A bond that breaks in this step keeps its history in the columns: it goes through the per-bond
//! code (its history first copied from the columns into its row), which records the break (mode,
//! flags) exactly as the scalar stage does.
//!
//! The per-bond law ([`crate::engine::bonds::update_bond`]) and this batch are deliberate twins:
//! the per-bond code is the reference, the batch its fast path. The bit-identity test
//! `bond_batch::tests::batched_parallel_bonds_equal_the_per_bond_law_bit_for_bit` runs both on
//! bonds that stretch, shear, bend, twist, break and spin past the Taylor range and requires
//! identical bits, and `every_contact_kernel_gives_the_same_state` (`tests/invariants.rs`) runs
//! whole bonded simulations through both. A change to one twin is a change to both.

use super::PairForce;
use super::bond_columns::field::{
    self, BENDING, BETA_R_OVER_I, BETA_R_OVER_J, COHESION, INV_AREA, KN_AREA, KN_INERTIA, KS_AREA,
    KS_POLAR, NORMAL_PREV, REST_DISTANCE, SHEAR, TAN_FRICTION_ANGLE, TENSILE_STRENGTH, TWIST,
};
use super::bond_columns::{COLUMN, ColumnsMut, FIELDS, HISTORY};
use super::bonds::Bond;
use super::contact_batch::{
    BatchLanes, CHUNK, ChunkForces, ChunkLists, ChunkSetup, FrameRotationLanes, PairLanes,
    ParticleSource, pair_kinematics,
};
use super::lanes::{
    LANES, Lanes, Portable, V3Lanes, avx2_available, avx512_available, simd_entries,
};
use super::particles::Particles;

/// Inputs of eight bonds (one per lane), SI units.
#[derive(Debug, Clone, Copy)]
pub struct BondLanes<L> {
    /// Kinematics of the bonded pairs.
    pub pair: PairLanes<L>,
    /// k̄nĀ [N/m].
    pub kn_area: L,
    /// k̄sĀ [N/m].
    pub ks_area: L,
    /// k̄nĪ [N·m/rad].
    pub kn_inertia: L,
    /// k̄sJ̄ [N·m/rad].
    pub ks_polar: L,
    /// 1/Ā [1/m²].
    pub inv_area: L,
    /// β̄R̄/Ī [1/m³].
    pub beta_r_over_i: L,
    /// β̄R̄/J̄ [1/m³].
    pub beta_r_over_j: L,
    /// σ̄c [Pa].
    pub tensile_strength: L,
    /// c̄ [Pa].
    pub cohesion: L,
    /// tan φ̄ [-].
    pub tan_friction_angle: L,
    /// d₀ [m].
    pub rest_distance: L,
    /// F̄s on j [N].
    pub shear: V3Lanes<L>,
    /// M̄t [N·m].
    pub twist: L,
    /// M̄b [N·m].
    pub bending: V3Lanes<L>,
    /// Previous normal.
    pub normal_prev: V3Lanes<L>,
}

/// Results for eight bonds.
#[derive(Debug, Clone, Copy)]
pub struct BondLanesOut<L> {
    /// Force on j [N].
    pub force_on_j: V3Lanes<L>,
    /// Torque on i [N·m].
    pub torque_on_i: V3Lanes<L>,
    /// Torque on j [N·m].
    pub torque_on_j: V3Lanes<L>,
    /// F̄n [N].
    pub normal_force: L,
    /// F̄s [N].
    pub shear: V3Lanes<L>,
    /// M̄t [N·m].
    pub twist: L,
    /// M̄b [N·m].
    pub bending: V3Lanes<L>,
    /// Current normal.
    pub normal: V3Lanes<L>,
    /// σ̄ [Pa].
    pub max_normal_stress: L,
    /// τ̄ [Pa].
    pub max_shear_stress: L,
    /// Bit l set when lane l's bond breaks this step (tensile or shear).
    pub breaking: u8,
}

/// A group's constants and history as the kernel reads them, each where it is used: values
/// already in lanes ([`BondLanes`]) or the columns of eight consecutive bonds ([`ColumnGroup`]).
pub trait BondSource<L: Lanes> {
    /// Field `f` of the eight bonds ([`crate::engine::bond_columns::field`]; always a constant
    /// once inlined).
    fn get(&self, f: usize) -> L;
}

impl<L: Lanes> BondSource<L> for BondLanes<L> {
    #[inline(always)]
    fn get(&self, f: usize) -> L {
        match f {
            field::KN_AREA => self.kn_area,
            field::KS_AREA => self.ks_area,
            field::KN_INERTIA => self.kn_inertia,
            field::KS_POLAR => self.ks_polar,
            field::INV_AREA => self.inv_area,
            field::BETA_R_OVER_I => self.beta_r_over_i,
            field::BETA_R_OVER_J => self.beta_r_over_j,
            field::TENSILE_STRENGTH => self.tensile_strength,
            field::COHESION => self.cohesion,
            field::TAN_FRICTION_ANGLE => self.tan_friction_angle,
            field::REST_DISTANCE => self.rest_distance,
            field::SHEAR => self.shear.x,
            12 => self.shear.y,
            13 => self.shear.z,
            field::TWIST => self.twist,
            field::BENDING => self.bending.x,
            16 => self.bending.y,
            17 => self.bending.z,
            field::NORMAL_PREV => self.normal_prev.x,
            19 => self.normal_prev.y,
            20 => self.normal_prev.z,
            _ => unreachable!("no bond field {f}"),
        }
    }
}

/// The columns of eight consecutive bonds inside one tile: field f of lane l at
/// `at + f · COLUMN + l`.
#[derive(Clone, Copy)]
pub struct ColumnGroup {
    at: *mut f64,
}

impl ColumnGroup {
    /// Field `f` of the eight bonds, as an array.
    ///
    /// # Safety
    /// `at` must come from [`ColumnsMut::group`] of a live view, and `f` < [`FIELDS`].
    #[inline(always)]
    unsafe fn row(&self, f: usize) -> *mut [f64; LANES] {
        // SAFETY: the caller's contract (eight consecutive f64 of one column).
        unsafe { self.at.add(f * COLUMN).cast::<[f64; LANES]>() }
    }
}

impl<L: Lanes> BondSource<L> for ColumnGroup {
    #[inline(always)]
    fn get(&self, f: usize) -> L {
        assert!(f < FIELDS);
        // SAFETY: made by `run_group` from `ColumnsMut::group` of the chunk's live view.
        L::load(unsafe { &*self.row(f) })
    }
}

/// Three consecutive fields from `f` as a vector.
#[inline(always)]
fn v3_field<L: Lanes, S: BondSource<L>>(b: &S, f: usize) -> V3Lanes<L> {
    V3Lanes {
        x: b.get(f),
        y: b.get(f + 1),
        z: b.get(f + 2),
    }
}

/// The parallel-bond law for eight bonds (module documentation).
#[inline(always)]
pub fn parallel_bond_kernel<L: Lanes>(b: &BondLanes<L>, dt: f64) -> BondLanesOut<L> {
    bond_kernel_from(&b.pair, b, dt)
}

/// [`parallel_bond_kernel`] with the constants and history read from `b` where they are used.
#[inline(always)]
fn bond_kernel_from<L: Lanes, S: BondSource<L>>(
    pair: &PairLanes<L>,
    b: &S,
    dt: f64,
) -> BondLanesOut<L> {
    let g = pair_kinematics(pair);
    let n = g.normal;
    let dt = L::splat(dt);
    let rot = FrameRotationLanes::new(v3_field(b, NORMAL_PREV), n, g.spin * dt);
    let vrel = g.vrel;
    let du_s = (vrel - n.scale(vrel.dot(n))).scale(dt);
    let dtheta = (pair.wj - pair.wi).scale(dt);
    let dtheta_t = dtheta.dot(n);
    let dtheta_b = dtheta - n.scale(dtheta_t);

    let fn_ = b.get(KN_AREA) * (g.distance - b.get(REST_DISTANCE));
    let fs = rot.rotate(v3_field(b, SHEAR)) - du_s.scale(b.get(KS_AREA));
    let mt = b.get(TWIST) - b.get(KS_POLAR) * dtheta_t;
    let mb = rot.rotate(v3_field(b, BENDING)) - dtheta_b.scale(b.get(KN_INERTIA));

    let sigma_max = fn_ * b.get(INV_AREA) + b.get(BETA_R_OVER_I) * mb.norm();
    let tau_max = fs.norm() * b.get(INV_AREA) + b.get(BETA_R_OVER_J) * mt.abs();
    let tensile = L::le(b.get(TENSILE_STRENGTH), sigma_max);
    let sigma = (fn_ * b.get(INV_AREA)).min(b.get(TENSILE_STRENGTH));
    let shear_strength = b.get(COHESION) - sigma * b.get(TAN_FRICTION_ANGLE);
    let shear_break = L::le(shear_strength, tau_max);

    let force = fs - n.scale(fn_);
    let couple = n.scale(mt) + mb;
    let n_cross_f = n.cross(force);
    BondLanesOut {
        force_on_j: force,
        torque_on_i: -n_cross_f.scale(g.arm_i) - couple,
        torque_on_j: n_cross_f.scale(g.arm_j) + couple,
        normal_force: fn_,
        shear: fs,
        twist: mt,
        bending: mb,
        normal: n,
        max_normal_stress: sigma_max,
        max_shear_stress: tau_max,
        breaking: tensile | shear_break,
    }
}

/// f64 offset of a bond's constants and the length of the row read from there: the whole
/// [`crate::engine::assign::BondParams`] (R̄, Ā, then the ten constants of [`BondLanes`] in order).
const PARAMS_AT: usize = std::mem::offset_of!(Bond, params) / 8;
const PARAMS_ROW: usize = 12;
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(offset_of!(Bond, params).is_multiple_of(8));
    assert!(size_of::<crate::engine::assign::BondParams>() == PARAMS_ROW * 8);
    type P = crate::engine::assign::BondParams;
    assert!(offset_of!(P, kn_area) == 16 && offset_of!(P, tan_friction_angle) == 88);
};

/// The per-bond code for one intact bond (its force slot), returning 1 if it broke; the batched
/// stage calls it for the bonds that break in this step.
pub type PerBond<'a> = dyn Fn(&mut Bond, &mut PairForce) -> u32 + Sync + 'a;

/// One chunk of the bond stage (at most [`CHUNK`] bonds): returns the number of bonds that broke.
/// The bonds intact at the start of the step are listed in `lists.touching()` and their forces
/// are in `forces` in list order; the bonds already broken (zero force) in `lists.separated()`.
#[allow(clippy::too_many_arguments)]
pub fn run_chunk(
    lanes: BatchLanes,
    p: &Particles,
    dt: f64,
    bonds: &mut [Bond],
    columns: &mut ColumnsMut<'_>,
    forces: &mut ChunkForces,
    lists: &mut ChunkLists,
    per_bond: &PerBond<'_>,
) -> u32 {
    match lanes {
        BatchLanes::Portable => {
            run_chunk_in::<Portable>(p, dt, bonds, columns, forces, lists, per_bond)
        }
        #[cfg(target_arch = "x86_64")]
        BatchLanes::Avx512 => {
            assert!(
                avx512_available(),
                "AVX-512 lanes on a CPU without AVX-512F"
            );
            // SAFETY: the CPU has AVX-512F.
            unsafe { run_chunk_avx512(p, dt, bonds, columns, forces, lists, per_bond) }
        }
        #[cfg(target_arch = "x86_64")]
        BatchLanes::Avx2 => {
            assert!(avx2_available(), "AVX2 lanes on a CPU without AVX2");
            // SAFETY: the CPU has AVX2.
            unsafe { run_chunk_avx2(p, dt, bonds, columns, forces, lists, per_bond) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        BatchLanes::Avx512 | BatchLanes::Avx2 => {
            unreachable!("x86-64 lanes are never resolved off x86-64")
        }
    }
}

simd_entries!([run_chunk_avx2, run_chunk_avx512] (
    p: &Particles,
    dt: f64,
    bonds: &mut [Bond],
    columns: &mut ColumnsMut<'_>,
    forces: &mut ChunkForces,
    lists: &mut ChunkLists,
    per_bond: &PerBond<'_>,
) -> u32 => run_chunk_in);

/// Bonds ahead of the current group whose column lines are requested (one group's worth of lines
/// per group).
const COLUMNS_AHEAD: usize = 32;

#[inline(always)]
fn run_chunk_in<L: Lanes + ChunkSetup>(
    p: &Particles,
    dt: f64,
    bonds: &mut [Bond],
    columns: &mut ColumnsMut<'_>,
    forces: &mut ChunkForces,
    lists: &mut ChunkLists,
    per_bond: &PerBond<'_>,
) -> u32 {
    let len = bonds.len();
    assert!(len <= CHUNK && columns.len() == len);
    let source = ParticleSource::new(p);
    let ChunkLists {
        touching: intact,
        separated: broken,
        n_touching: n_intact,
        n_separated: n_broken,
    } = lists;
    assert!(std::mem::size_of::<Bond>().is_multiple_of(8));
    // The listing and the groups are interleaved, so that the lines of the bonds ahead arrive
    // while the kernel works (listed first, the chunk's bonds were fetched one after another
    // and then read again from a farther cache). The groups are those of the finished list, in
    // order: entries 8g .. 8g + 8 of the intact bonds.
    // Eight intact bonds in a row (almost every stretch of a chunk) are listed at once; a stretch
    // with a broken bond, and the chunk's last few bonds, one at a time. Listing adds at most
    // eight entries, so at most one group is complete after each stretch, and a group only
    // changes the broken flags of its own bonds, which are listed already.
    let (mut ni, mut nb, mut g, mut broke) = (0, 0, 0, 0);
    let mut k = 0;
    while k < len {
        let stretch: Option<&[bool; LANES]> = columns
            .broken()
            .get(k..k + LANES)
            .map(|b| b.try_into().expect("a range of LANES flags is LANES flags"));
        match stretch {
            Some(b) if u64::from_le_bytes(b.map(u8::from)) == 0 => {
                for (l, e) in intact[ni..ni + LANES].iter_mut().enumerate() {
                    *e = (k + l) as u32;
                }
                ni += LANES;
                k += LANES;
            }
            _ => {
                let is_broken = columns.broken()[k];
                intact[ni] = k as u32;
                broken[nb] = k as u32;
                ni += !is_broken as usize;
                nb += is_broken as usize;
                k += 1;
            }
        }
        if ni >= (g + 1) * LANES {
            columns.prefetch(k + COLUMNS_AHEAD);
            broke += run_group::<L, true>(
                &source, dt, bonds, columns, forces, intact, g, LANES, per_bond,
            );
            g += 1;
        }
    }
    if ni > g * LANES {
        broke += run_group::<L, false>(
            &source,
            dt,
            bonds,
            columns,
            forces,
            intact,
            g,
            ni - g * LANES,
            per_bond,
        );
    }
    (*n_intact, *n_broken) = (ni, nb);
    broke
}

/// Entries `8g .. 8g + len` of the intact list through the kernel (module documentation);
/// returns the number of bonds that broke. With `COLUMNS`, a full group of eight consecutive
/// bonds inside one tile reads its constants and history from the columns
/// ([`crate::engine::bond_columns`]); any other group reads the bonds' rows.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn run_group<L: Lanes + ChunkSetup, const COLUMNS: bool>(
    source: &ParticleSource<'_>,
    dt: f64,
    bonds: &mut [Bond],
    columns: &mut ColumnsMut<'_>,
    forces: &mut ChunkForces,
    intact: &[u32; CHUNK],
    g: usize,
    len: usize,
    per_bond: &PerBond<'_>,
) -> u32 {
    let group = &intact[g * LANES..g * LANES + len];
    let mut broke = 0;
    let k0 = group[0] as usize;
    // The list is increasing, so its first and last entries decide whether the eight are
    // consecutive.
    let at = if COLUMNS && len == LANES && group[LANES - 1] as usize == k0 + LANES - 1 {
        columns.group(k0)
    } else {
        None
    };
    let bond_base = bonds.as_mut_ptr().cast::<f64>();
    let out = match at {
        Some(at) => {
            let pairs: &[[u32; 2]; LANES] = columns.pairs()[k0..k0 + LANES].try_into().unwrap();
            let idx = L::pair_index(source, pairs);
            let cols = ColumnGroup { at };
            let out = bond_kernel_from::<L, _>(&source.gather(&idx), &cols, dt);
            if out.breaking == 0 {
                for (f, v) in history_of(&out).into_iter().enumerate() {
                    // SAFETY: eight consecutive f64 of a column of the chunk's view (`group`),
                    // which this function borrows mutably.
                    v.store(unsafe { &mut *cols.row(SHEAR + f) });
                }
            } else {
                write_history_lanes(columns, group, !out.breaking, &out);
            }
            out
        }
        None => {
            let (idx, bond_idx) = L::bond_group_setup(source, intact, g, group.len(), bonds);
            let col_idx: [i32; LANES] =
                std::array::from_fn(|l| columns.offset(group[l.min(len - 1)] as usize) as i32);
            let base = columns.base();
            // SAFETY: k < len indexes this chunk's bonds, and each row is a whole `repr(C)`
            // struct of f64 fields (the const assertions of `PARAMS_AT`); every column offset
            // is that of a bond of the view, whose tile holds all fields.
            let (prm, col) = unsafe {
                let at = |off: usize| bond_base.add(off) as *const f64;
                (
                    L::gather_rows::<PARAMS_ROW>(at(PARAMS_AT), &bond_idx),
                    |f: usize| L::gather(base.add(f * COLUMN), &col_idx),
                )
            };
            let v3 = |f: usize| V3Lanes {
                x: col(f),
                y: col(f + 1),
                z: col(f + 2),
            };
            let input = BondLanes {
                pair: source.gather(&idx),
                kn_area: prm[2],
                ks_area: prm[3],
                kn_inertia: prm[4],
                ks_polar: prm[5],
                inv_area: prm[6],
                beta_r_over_i: prm[7],
                beta_r_over_j: prm[8],
                tensile_strength: prm[9],
                cohesion: prm[10],
                tan_friction_angle: prm[11],
                shear: v3(SHEAR),
                twist: col(TWIST),
                bending: v3(BENDING),
                normal_prev: v3(NORMAL_PREV),
                rest_distance: col(REST_DISTANCE),
            };
            let out = parallel_bond_kernel::<L>(&input, dt);
            let keep = (((1u16 << group.len()) - 1) as u8) & !out.breaking;
            write_history_lanes(columns, group, keep, &out);
            out
        }
    };
    forces.store_group(g, out.force_on_j, out.torque_on_i, out.torque_on_j);
    if out.breaking != 0 {
        for (l, &k) in group.iter().enumerate() {
            if out.breaking >> l & 1 == 1 {
                let mut pf = PairForce::default();
                let bond = &mut bonds[k as usize];
                columns.read_history(k as usize, &mut bond.state);
                broke += per_bond(bond, &mut pf);
                columns.set_broken(k as usize, bond.broken);
                if !bond.broken {
                    columns.write_history(k as usize, &bond.state);
                }
                forces.set(g * LANES + l, &pf);
            }
        }
    }
    broke
}

/// The new history of the eight lanes, in column order (fields [`SHEAR`] ..= `NORMAL_FORCE`).
#[inline(always)]
fn history_of<L: Lanes>(out: &BondLanesOut<L>) -> [L; HISTORY] {
    let (fs, mb, n) = (out.shear, out.bending, out.normal);
    [
        fs.x,
        fs.y,
        fs.z,
        out.twist,
        mb.x,
        mb.y,
        mb.z,
        n.x,
        n.y,
        n.z,
        out.normal_force,
    ]
}

/// The new history of the group's lanes whose bit is set in `mask`, bond by bond.
#[inline(always)]
fn write_history_lanes<L: Lanes>(
    columns: &mut ColumnsMut<'_>,
    group: &[u32],
    mask: u8,
    out: &BondLanesOut<L>,
) {
    let mut lanes = [[0.0; LANES]; HISTORY];
    for (a, v) in lanes.iter_mut().zip(history_of(out)) {
        v.store(a);
    }
    for (l, &k) in group.iter().enumerate() {
        if mask >> l & 1 == 1 {
            columns.write_history_values(k as usize, lanes.map(|a| a[l]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::V3;
    use crate::engine::assign;
    use crate::engine::bond_columns::BondColumns;
    use crate::engine::bonds::update_bond;
    use crate::engine::contact_batch::tests::unit;
    use crate::engine::contact_batch::{ChunkScratch, with_chunk_scratch};
    use crate::engine::laws::{BondState, parallel_bond};
    use crate::engine::params::Material;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Independent bonds (2m, 2m+1): stretched, compressed, sheared, bent and twisted, some far
    /// enough to break in tension or shear, some spinning beyond the rotation's Taylor range, some
    /// already broken.
    fn case(n_bonds: usize, seed: u64) -> (Particles, Vec<Bond>, Vec<PairForce>) {
        let mat = Material {
            bond_tensile_strength: 5.0 * 1e6,
            bond_cohesion: 5.0 * 1e6,
            ..Material::reference()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut pos, mut rad, mut vel, mut spin) = (vec![], vec![], vec![], vec![]);
        let mut bonds = Vec::new();
        for m in 0..n_bonds {
            let (ri, rj) = (rng.random_range(4e-4..7e-4), rng.random_range(4e-4..7e-4));
            let base = V3::new(m as f64 * 0.01, 0.0, 0.0);
            let n0 = unit(&mut rng);
            let d0 = (ri + rj) * rng.random_range(0.95..1.1);
            let strain = rng.random_range(-2e-3..2e-3);
            pos.extend([base, base + n0 * (d0 * (1.0 + strain))]);
            rad.extend([ri, rj]);
            let w_max = if m % 5 == 0 { 1e7 } else { 1e2 };
            for _ in 0..2 {
                vel.push(unit(&mut rng) * rng.random_range(0.0..0.1));
                spin.push(unit(&mut rng) * rng.random_range(0.0..w_max));
            }
            let params = assign::parallel_bond(&mat, ri, rj);
            let mut state = BondState::new((n0 + unit(&mut rng) * 1e-3).normalize(), d0);
            let load = rng.random_range(0.0..1.5);
            state.shear_force = unit(&mut rng) * (load * mat.bond_cohesion * params.area);
            state.bending_moment =
                unit(&mut rng) * (load * 0.1 * mat.bond_tensile_strength * params.area * ri);
            state.twisting_moment =
                rng.random_range(-1.0..1.0) * load * mat.bond_cohesion * params.area * ri * 0.1;
            bonds.push(Bond {
                id: m as u32,
                i: 2 * m as u32,
                j: 2 * m as u32 + 1,
                params,
                state,
                broken: m % 11 == 3,
                break_mode: None,
                pending_record: false,
            });
        }
        let mut p = Particles::new(&pos, &rad, 2600.0);
        p.velocity = vel;
        p.angular_velocity = spin;
        let forces = (0..n_bonds)
            .map(|_| PairForce {
                force_on_j: unit(&mut rng),
                torque_on_i: unit(&mut rng),
                torque_on_j: unit(&mut rng),
            })
            .collect();
        (p, bonds, forces)
    }

    fn bits(bonds: &[Bond], forces: &[PairForce]) -> (Vec<u8>, Vec<u64>) {
        let f = forces
            .iter()
            .flat_map(|f| {
                [f.force_on_j, f.torque_on_i, f.torque_on_j]
                    .into_iter()
                    .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            })
            .collect();
        (bincode::serialize(bonds).unwrap(), f)
    }

    /// The eight-lane kernels give the per-bond law's states, forces and breaks bit for bit, over
    /// two steps (the second sees the first one's history and breaks), several chunks and a short
    /// last batch.
    #[test]
    fn batched_parallel_bonds_equal_the_per_bond_law_bit_for_bit() {
        let dt = 2e-8;
        let (p, bonds0, forces0) = case(2 * CHUNK + 333, 7);
        let per_bond = |b: &mut Bond, f: &mut PairForce| update_bond(&p, dt, b, f);
        let mut expected = (bonds0.clone(), forces0.clone());
        let mut expected_broke = Vec::new();
        for _ in 0..2 {
            let mut broke = 0;
            for (b, f) in expected.0.iter_mut().zip(expected.1.iter_mut()) {
                broke += per_bond(b, f);
            }
            expected_broke.push(broke);
        }
        let tensile = expected
            .0
            .iter()
            .filter(|b| b.break_mode == Some(parallel_bond::BreakMode::Tensile))
            .count();
        let shear = expected
            .0
            .iter()
            .filter(|b| b.break_mode == Some(parallel_bond::BreakMode::Shear))
            .count();
        let intact = expected.0.iter().filter(|b| !b.broken).count();
        assert!(
            tensile > 50 && shear > 50 && intact > 500,
            "{tensile} tensile, {shear} shear, {intact} intact"
        );
        let (lanes, missing) = BatchLanes::on_this_cpu();
        if let Some(m) = missing {
            eprintln!("{m}");
        }
        // Chunks aligned with the column tiles, and chunks that start inside a tile (some
        // groups then cross a tile boundary).
        for (l, skew) in lanes.into_iter().flat_map(|l| [(l, 0), (l, 45)]) {
            let (mut bonds, mut forces) = (bonds0.clone(), forces0.clone());
            let mut columns = BondColumns::from_bonds(&bonds);
            let mut got_broke = Vec::new();
            for _ in 0..2 {
                let mut broke = 0;
                let mut view = columns.view();
                let (head, tail) = (&mut bonds[..], &mut forces[..]);
                let (b0, b1) = head.split_at_mut(skew);
                let (f0, f1) = tail.split_at_mut(skew);
                let chunks = b1.chunks_mut(CHUNK).zip(f1.chunks_mut(CHUNK));
                let mut start = 0;
                with_chunk_scratch(|scratch| {
                    let ChunkScratch { forces: out, lists } = scratch;
                    for (b, f) in std::iter::once((b0, f0)).chain(chunks) {
                        let mut cols = view.range(start..start + b.len());
                        start += b.len();
                        broke += run_chunk(l, &p, dt, b, &mut cols, out, lists, &per_bond);
                        // The per-bond code's outputs: this step's force for the bonds intact
                        // at its start, zero for those broken before.
                        for (t, &k) in lists.touching().iter().enumerate() {
                            f[k as usize] = out.get(t);
                        }
                        for &k in lists.separated() {
                            f[k as usize] = PairForce::default();
                        }
                    }
                });
                got_broke.push(broke);
            }
            columns.write_rows(&mut bonds);
            assert_eq!(got_broke, expected_broke, "{l:?}");
            assert!(
                bits(&bonds, &forces) == bits(&expected.0, &expected.1),
                "{l:?} lanes differ from the per-bond law"
            );
        }
    }
}

//! The bond stage eight intact bonds at a time, in [`Lanes`].
//!
//! Per chunk of bonds: broken bonds get a zero force; the intact ones are listed without a branch
//! and go through [`parallel_bond_kernel`] eight at a time (their kinematics, constants and history
//! gathered into lanes, results scattered back; a short last batch repeats its last bond and the
//! repeats are not written back). The kernel is the lane-wise transcription of
//! [`crate::engine::geom::pair_geom`] and [`crate::engine::laws::parallel_bond::update`]
//! (equations there), operation for operation, so its results equal the per-bond code bit for bit.
//! A bond that breaks in this step is not written back from the lanes: it goes through the per-bond
//! code, which records the break (mode, flags) exactly as the scalar stage does.
//!
//! The per-bond law ([`crate::engine::bonds::update_bond`]) and this batch are deliberate twins:
//! the per-bond code is the reference, the batch its fast path. The bit-identity test
//! `bond_batch::tests::batched_parallel_bonds_equal_the_per_bond_law_bit_for_bit` runs both on
//! bonds that stretch, shear, bend, twist, break and spin past the Taylor range and requires
//! identical bits, and `every_contact_kernel_gives_the_same_state` (`tests/invariants.rs`) runs
//! whole bonded simulations through both. A change to one twin is a change to both.

use super::PairForce;
use super::bonds::Bond;
use super::contact_batch::{
    BatchLanes, CHUNK, ChunkForces, ChunkLists, ChunkSetup, FrameRotationLanes, PairLanes,
    ParticleSource, f64_offset, pair_kinematics,
};
use super::lanes::{LANES, Lanes, Portable, V3Lanes, avx512_available};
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

/// The parallel-bond law for eight bonds (module documentation).
#[inline(always)]
pub fn parallel_bond_kernel<L: Lanes>(b: &BondLanes<L>, dt: f64) -> BondLanesOut<L> {
    let g = pair_kinematics(&b.pair);
    let n = g.normal;
    let dt = L::splat(dt);
    let rot = FrameRotationLanes::new(b.normal_prev, n, g.spin * dt);
    let vrel = g.vrel;
    let du_s = (vrel - n.scale(vrel.dot(n))).scale(dt);
    let dtheta = (b.pair.wj - b.pair.wi).scale(dt);
    let dtheta_t = dtheta.dot(n);
    let dtheta_b = dtheta - n.scale(dtheta_t);

    let fn_ = b.kn_area * (g.distance - b.rest_distance);
    let fs = rot.rotate(b.shear) - du_s.scale(b.ks_area);
    let mt = b.twist - b.ks_polar * dtheta_t;
    let mb = rot.rotate(b.bending) - dtheta_b.scale(b.kn_inertia);

    let sigma_max = fn_ * b.inv_area + b.beta_r_over_i * mb.norm();
    let tau_max = fs.norm() * b.inv_area + b.beta_r_over_j * mt.abs();
    let tensile = L::le(b.tensile_strength, sigma_max);
    let sigma = (fn_ * b.inv_area).min(b.tensile_strength);
    let shear_strength = b.cohesion - sigma * b.tan_friction_angle;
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

/// The per-bond code for one intact bond (its force slot), returning 1 if it broke; the batched
/// stage calls it for the bonds that break in this step.
pub type PerBond<'a> = dyn Fn(&mut Bond, &mut PairForce) -> u32 + Sync + 'a;

/// One chunk of the bond stage (at most [`CHUNK`] bonds): returns the number of bonds that broke.
/// The bonds intact at the start of the step are listed in `lists.touching()` and their forces
/// are in `forces` in list order; the bonds already broken (zero force) in `lists.separated()`.
pub fn run_chunk(
    lanes: BatchLanes,
    p: &Particles,
    dt: f64,
    bonds: &mut [Bond],
    forces: &mut ChunkForces,
    lists: &mut ChunkLists,
    per_bond: &PerBond<'_>,
) -> u32 {
    match lanes {
        BatchLanes::Portable => run_chunk_in::<Portable>(p, dt, bonds, forces, lists, per_bond),
        #[cfg(target_arch = "x86_64")]
        BatchLanes::Avx512 => {
            assert!(
                avx512_available(),
                "AVX-512 lanes on a CPU without AVX-512F"
            );
            // SAFETY: the CPU has AVX-512F.
            unsafe { run_chunk_avx512(p, dt, bonds, forces, lists, per_bond) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        BatchLanes::Avx512 => unreachable!("AVX-512 lanes are never resolved off x86-64"),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn run_chunk_avx512(
    p: &Particles,
    dt: f64,
    bonds: &mut [Bond],
    forces: &mut ChunkForces,
    lists: &mut ChunkLists,
    per_bond: &PerBond<'_>,
) -> u32 {
    run_chunk_in::<super::lanes::Avx512>(p, dt, bonds, forces, lists, per_bond)
}

#[inline(always)]
fn run_chunk_in<L: Lanes + ChunkSetup>(
    p: &Particles,
    dt: f64,
    bonds: &mut [Bond],
    forces: &mut ChunkForces,
    lists: &mut ChunkLists,
    per_bond: &PerBond<'_>,
) -> u32 {
    let len = bonds.len();
    assert!(len <= CHUNK);
    let source = ParticleSource::new(p);
    let ChunkLists {
        touching: intact,
        separated: broken,
        n_touching: n_intact,
        n_separated: n_broken,
    } = lists;
    (*n_intact, *n_broken) = (0, 0);
    for (k, b) in bonds.iter().enumerate() {
        intact[*n_intact] = k as u32;
        broken[*n_broken] = k as u32;
        *n_intact += !b.broken as usize;
        *n_broken += b.broken as usize;
    }
    assert!(std::mem::size_of::<Bond>().is_multiple_of(8));
    let mut broke = 0;
    for (g, group) in intact[..*n_intact].chunks(LANES).enumerate() {
        let (idx, bond_idx) = L::bond_group_setup(&source, intact, g, group.len(), bonds);
        let bond_base = bonds.as_mut_ptr().cast::<f64>();
        // SAFETY: k < len indexes this chunk's bonds, and every offset is that of an f64 field.
        let input = unsafe {
            let at = |off: usize| bond_base.add(off) as *const f64;
            let s = |off: usize| L::gather(at(off), &bond_idx);
            let v = |off: usize| V3Lanes::gather(at(off), &bond_idx);
            BondLanes {
                pair: source.gather(&idx),
                kn_area: s(f64_offset!(Bond, params.kn_area)),
                ks_area: s(f64_offset!(Bond, params.ks_area)),
                kn_inertia: s(f64_offset!(Bond, params.kn_inertia)),
                ks_polar: s(f64_offset!(Bond, params.ks_polar)),
                inv_area: s(f64_offset!(Bond, params.inv_area)),
                beta_r_over_i: s(f64_offset!(Bond, params.beta_r_over_i)),
                beta_r_over_j: s(f64_offset!(Bond, params.beta_r_over_j)),
                tensile_strength: s(f64_offset!(Bond, params.tensile_strength)),
                cohesion: s(f64_offset!(Bond, params.cohesion)),
                tan_friction_angle: s(f64_offset!(Bond, params.tan_friction_angle)),
                rest_distance: s(f64_offset!(Bond, state.rest_distance)),
                shear: v(f64_offset!(Bond, state.shear_force)),
                twist: s(f64_offset!(Bond, state.twisting_moment)),
                bending: v(f64_offset!(Bond, state.bending_moment)),
                normal_prev: v(f64_offset!(Bond, state.normal_prev)),
            }
        };
        let out = parallel_bond_kernel::<L>(&input, dt);
        let keep = (((1u16 << group.len()) - 1) as u8) & !out.breaking;
        // SAFETY: as for the gather; the slices are borrowed mutably by this function and the
        // masked lanes are distinct bonds (a short group's repeats and breaking bonds are masked
        // out).
        unsafe {
            let at = |off: usize| bond_base.add(off);
            out.normal_force
                .scatter(at(f64_offset!(Bond, state.normal_force)), &bond_idx, keep);
            out.shear
                .scatter(at(f64_offset!(Bond, state.shear_force)), &bond_idx, keep);
            out.twist.scatter(
                at(f64_offset!(Bond, state.twisting_moment)),
                &bond_idx,
                keep,
            );
            out.bending
                .scatter(at(f64_offset!(Bond, state.bending_moment)), &bond_idx, keep);
            out.normal
                .scatter(at(f64_offset!(Bond, state.normal_prev)), &bond_idx, keep);
            out.max_normal_stress.scatter(
                at(f64_offset!(Bond, state.max_normal_stress)),
                &bond_idx,
                keep,
            );
            out.max_shear_stress.scatter(
                at(f64_offset!(Bond, state.max_shear_stress)),
                &bond_idx,
                keep,
            );
        }
        forces.store_group(g, out.force_on_j, out.torque_on_i, out.torque_on_j);
        if out.breaking != 0 {
            for (l, &k) in group.iter().enumerate() {
                if out.breaking >> l & 1 == 1 {
                    let mut pf = PairForce::default();
                    broke += per_bond(&mut bonds[k as usize], &mut pf);
                    forces.set(g * LANES + l, &pf);
                }
            }
        }
    }
    broke
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::V3;
    use crate::engine::assign;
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
        let mut lanes = vec![BatchLanes::Portable];
        if avx512_available() {
            lanes.push(BatchLanes::Avx512);
        } else {
            eprintln!("this CPU has no AVX-512F: only the portable lanes are compared");
        }
        for l in lanes {
            let (mut bonds, mut forces) = (bonds0.clone(), forces0.clone());
            let mut got_broke = Vec::new();
            for _ in 0..2 {
                let mut broke = 0;
                with_chunk_scratch(|scratch| {
                    let ChunkScratch { forces: out, lists } = scratch;
                    for (b, f) in bonds.chunks_mut(CHUNK).zip(forces.chunks_mut(CHUNK)) {
                        broke += run_chunk(l, &p, dt, b, out, lists, &per_bond);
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
            assert_eq!(got_broke, expected_broke, "{l:?}");
            assert!(
                bits(&bonds, &forces) == bits(&expected.0, &expected.1),
                "{l:?} lanes differ from the per-bond law"
            );
        }
    }
}

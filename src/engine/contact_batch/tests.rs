use super::*;
use crate::engine::contacts::ContactSlot;
use crate::engine::contacts::update_contact_pair;
use crate::engine::laws::ContactAuxState;
use crate::engine::laws::{ContactLaw, ContactState};
use crate::engine::particles::Particles;
use crate::engine::{PairForce, V3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Every kernel name parses back to its choice, as serde names it; a wrong one lists them.
#[test]
fn kernel_names_round_trip_and_a_wrong_one_lists_the_valid_ones() {
    for (k, name) in ContactKernel::ALL {
        assert_eq!(name.parse::<ContactKernel>(), Ok(k));
        assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{name}\""));
    }
    let e = "sse".parse::<ContactKernel>().unwrap_err();
    assert!(
        e.contains("sse") && e.contains("per_pair") && e.contains("avx512"),
        "{e}"
    );
}

/// Independent pairs (2m, 2m+1) covering every branch of the scalar law.
#[derive(Clone)]
struct Case {
    particles: Particles,
    slots: Vec<ContactSlot>,
    aux: Vec<ContactAuxState>,
    forces: Vec<PairForce>,
    overlapping: Vec<bool>,
    pairs: Vec<[u32; 2]>,
}

#[derive(Default, Debug)]
struct Coverage {
    new_contacts: usize,
    continuing: usize,
    at_rest_with_negative_zero_shear: usize,
    separating: usize,
    apart: usize,
    large_rotation: usize,
    rounded_overlap_not_positive: usize,
}

/// A random unit vector (rejection sampling in the unit ball).
pub(crate) fn unit(rng: &mut ChaCha8Rng) -> V3 {
    loop {
        let v = V3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm() > 0.1 && v.norm() < 1.0 {
            return v.normalize();
        }
    }
}

fn case(n_pairs: usize, seed: u64, mat: &Material, dt: f64) -> (Case, Coverage) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut pos, mut rad) = (Vec::new(), Vec::new());
    let (mut vel, mut spin) = (Vec::new(), Vec::new());
    let (mut slots, mut pairs) = (Vec::new(), Vec::new());
    let mut cov = Coverage::default();
    for m in 0..n_pairs {
        let (mut ri, mut rj) = (rng.random_range(4e-4..7e-4), rng.random_range(4e-4..7e-4));
        let kind = rng.random_range(0..7u32);
        let (xi, xj) = if kind == 6 {
            // d² < (Ri + Rj)² but Ri + Rj − √d² rounds to ≤ 0 (searched for; about one draw
            // in ten qualifies).
            loop {
                (ri, rj) = (rng.random_range(4e-4..7e-4), rng.random_range(4e-4..7e-4));
                let rsum = ri + rj;
                let x = rsum * (1.0 - rng.random_range(0.0..3e-16));
                let y = rsum * rng.random_range(0.0..3e-8);
                let d2 = V3::new(x, y, 0.0).norm_squared();
                if d2 < rsum * rsum && ri + rj - d2.sqrt() <= 0.0 {
                    cov.rounded_overlap_not_positive += 1;
                    break (V3::zeros(), V3::new(x, y, 0.0));
                }
            }
        } else {
            let base = V3::new(m as f64 * 0.01, 0.0, 0.0);
            let gap = if kind == 4 || kind == 5 {
                1.0 + 1e-3
            } else {
                1.0 - 0.01
            };
            (base, base + unit(&mut rng) * ((ri + rj) * gap))
        };
        let n = (xj - xi).normalize();
        let fast = kind == 3;
        let w_max = if fast { 2e3 / dt.sqrt() } else { 1e2 };
        for _ in 0..2 {
            // Pairs at rest for the stored −0 shear: with no increment the sign of a zero
            // survives into the history.
            let still = if kind == 2 { 0.0 } else { 1.0 };
            vel.push(unit(&mut rng) * rng.random_range(0.0..0.1) * still);
            spin.push(unit(&mut rng) * rng.random_range(0.0..w_max) * still);
        }
        pos.extend([xi, xj]);
        rad.extend([ri, rj]);
        let mut state = ContactState::default();
        if kind != 0 && kind != 5 {
            // A contact carried from earlier steps: tilted previous normal, shear up to twice
            // the Coulomb limit, so some lanes slide.
            let n_prev = (n + unit(&mut rng) * 1e-3).normalize();
            let t = unit(&mut rng).cross(&n_prev).normalize();
            let fn_est = mat.contact_modulus * ri.min(rj) * 0.01 * 3.0;
            state.touching = true;
            state.normal_prev = n_prev;
            state.normal_force = fn_est;
            state.shear_force = t * (rng.random_range(0.0..2.0) * mat.friction * fn_est);
            if kind == 2 {
                state.shear_force = V3::new(-0.0, 0.0, -0.0);
                cov.at_rest_with_negative_zero_shear += 1;
            }
        }
        match kind {
            0 => cov.new_contacts += 1,
            4 => cov.separating += 1,
            5 => cov.apart += 1,
            3 => cov.large_rotation += 1,
            _ => cov.continuing += 1,
        }
        slots.push(ContactSlot { state });
        pairs.push([2 * m as u32, 2 * m as u32 + 1]);
    }
    let mut particles = Particles::new(&pos, &rad, 2600.0);
    particles.velocity = vel;
    particles.angular_velocity = spin;
    let overlapping = slots.iter().map(|s| s.state.touching).collect();
    let aux = vec![ContactAuxState::default(); slots.len()];
    let forces = (0..slots.len())
        .map(|_| PairForce {
            force_on_j: unit(&mut rng),
            torque_on_i: unit(&mut rng),
            torque_on_j: unit(&mut rng),
        })
        .collect();
    (
        Case {
            particles,
            slots,
            aux,
            forces,
            overlapping,
            pairs,
        },
        cov,
    )
}

fn bits(c: &Case) -> (Vec<u8>, Vec<u64>, Vec<bool>) {
    let forces = c
        .forces
        .iter()
        .flat_map(|f| {
            [f.force_on_j, f.torque_on_i, f.torque_on_j]
                .into_iter()
                .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        })
        .collect();
    (
        bincode::serialize(&(&c.slots, &c.aux)).unwrap(),
        forces,
        c.overlapping.clone(),
    )
}

fn per_pair_stage(c: &mut Case, mat: &Material, dt: f64) {
    let law = ContactLaw::LINEAR;
    for k in 0..c.slots.len() {
        update_contact_pair(
            &c.particles,
            mat,
            &law,
            dt,
            (&mut c.slots[k], &mut c.aux[k]),
            &mut c.forces[k],
            &mut c.overlapping[k],
            c.pairs[k],
        );
    }
}

fn batched_stage(c: &mut Case, mat: &Material, dt: f64, lanes: BatchLanes) {
    let law = ContactLaw::LINEAR;
    let p = &c.particles;
    let per_pair =
        |s: (&mut ContactSlot, &mut ContactAuxState),
         f: &mut PairForce,
         o: &mut bool,
         pair: [u32; 2]| { update_contact_pair(p, mat, &law, dt, s, f, o, pair) };
    let constants = LinearConstants::new(mat, dt);
    with_chunk_scratch(|scratch| {
        let ChunkScratch { forces, lists } = scratch;
        for ((((s, a), f), o), pr) in c
            .slots
            .chunks_mut(CHUNK)
            .zip(c.aux.chunks_mut(CHUNK))
            .zip(c.forces.chunks_mut(CHUNK))
            .zip(c.overlapping.chunks_mut(CHUNK))
            .zip(c.pairs.chunks(CHUNK))
        {
            let was: Vec<bool> = o.to_vec();
            run_chunk(
                lanes,
                p,
                &constants,
                (s, a),
                forces,
                o,
                pr,
                &per_pair,
                lists,
            );
            // The per-pair code's outputs: this step's force for touching pairs, zero for
            // pairs that separated, untouched for the rest.
            for (t, &k) in lists.touching().iter().enumerate() {
                f[k as usize] = forces.get(t);
            }
            for &k in lists.separated() {
                f[k as usize] = PairForce::default();
            }
            let touching: Vec<u32> = (0..o.len() as u32).filter(|&k| o[k as usize]).collect();
            let separated: Vec<u32> = (0..o.len() as u32)
                .filter(|&k| was[k as usize] && !o[k as usize])
                .collect();
            assert_eq!(lists.touching(), touching.as_slice());
            assert_eq!(lists.separated(), separated.as_slice());
        }
    });
}

/// The eight-lane kernels give the per-pair law's slots, forces and flags bit for bit, over
/// new, continuing, sliding, separating and apart pairs, a stored −0 shear force, frame
/// rotations beyond the Taylor range and rounded overlaps that are not positive; several
/// chunks and a short last batch.
#[test]
fn batched_linear_contacts_equal_the_per_pair_law_bit_for_bit() {
    let mat = Material {
        bonded: false,
        ..Material::reference()
    };
    let dt = 2e-8;
    let (reference, cov) = case(2 * CHUNK + 333, 11, &mat, dt);
    assert!(
        cov.new_contacts > 50
            && cov.continuing > 50
            && cov.at_rest_with_negative_zero_shear > 50
            && cov.separating > 50
            && cov.apart > 50
            && cov.large_rotation > 50
            && cov.rounded_overlap_not_positive > 50,
        "{cov:?}"
    );
    let mut expected = reference.clone();
    per_pair_stage(&mut expected, &mat, dt);
    let sliding = expected.slots.iter().filter(|s| s.state.sliding).count();
    let touching = expected.slots.iter().filter(|s| s.state.touching).count();
    assert!(
        sliding > 100 && touching - sliding > 100,
        "{sliding} of {touching}"
    );
    let (lanes, missing) = BatchLanes::on_this_cpu();
    if let Some(m) = missing {
        eprintln!("{m}");
    }
    let mut twice = expected.clone();
    per_pair_stage(&mut twice, &mat, dt);
    for l in lanes {
        let mut got = reference.clone();
        batched_stage(&mut got, &mat, dt, l);
        assert!(
            bits(&got) == bits(&expected),
            "{l:?} lanes differ from the per-pair law"
        );
        // A second step sees the first one's history (and the pairs it ended).
        batched_stage(&mut got, &mat, dt, l);
        assert!(
            bits(&got) == bits(&twice),
            "{l:?} lanes differ in the second step"
        );
    }
}

/// A forced SIMD path runs where the CPU has it and is refused by name, with the instruction set
/// it needs, where it does not; `auto` resolves to one the CPU runs.
#[test]
fn simd_kernels_are_refused_by_name_on_a_cpu_without_them() {
    for (kernel, lanes, available) in [
        (
            ContactKernel::Avx512,
            BatchLanes::Avx512,
            avx512_available(),
        ),
        (ContactKernel::Avx2, BatchLanes::Avx2, avx2_available()),
    ] {
        match kernel.resolve() {
            Ok(l) => assert!(available && l == Some(lanes)),
            Err(e) => assert!(
                !available && e.contains(lanes.name()) && e.contains(lanes.instruction_set()),
                "{e}"
            ),
        }
    }
    let auto = ContactKernel::Auto.resolve().unwrap().unwrap();
    assert!(auto.runs_here() && BatchLanes::on_this_cpu().0.contains(&auto));
    assert_eq!(ContactKernel::PerPair.resolve(), Ok(None));
    assert_eq!(
        ContactKernel::Portable.resolve(),
        Ok(Some(BatchLanes::Portable))
    );
}

/// The SIMD split of eight consecutive pairs gives the scalar indices, up to the last particle,
/// and refuses an index past it.
#[cfg(target_arch = "x86_64")]
#[test]
fn simd_pair_indices_equal_the_scalar_ones() {
    use crate::engine::lanes::{Avx2, Avx512, LANES};
    let n = 1000;
    let particles = Particles::new(&vec![V3::zeros(); n], &vec![1e-3; n], 2650.0);
    let source = ParticleSource::new(&particles);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let same = |a: &PairIndex, b: &PairIndex| {
        a.i1 == b.i1 && a.j1 == b.j1 && a.i3 == b.i3 && a.j3 == b.j3 && a.top == b.top
    };
    for round in 0..200 {
        let mut pairs: [[u32; 2]; LANES] =
            std::array::from_fn(|_| [rng.random_range(0..n as u32), rng.random_range(0..n as u32)]);
        if round == 0 {
            pairs[7] = [0, n as u32 - 1];
        }
        let scalar = source.index_of(&pairs);
        if avx2_available() {
            assert!(
                same(&Avx2::pair_index(&source, &pairs), &scalar),
                "{pairs:?}"
            );
        }
        if avx512_available() {
            assert!(
                same(&Avx512::pair_index(&source, &pairs), &scalar),
                "{pairs:?}"
            );
        }
    }
    if avx2_available() {
        let mut pairs = [[0u32, 1]; LANES];
        pairs[3][1] = n as u32;
        let r = std::panic::catch_unwind(|| Avx2::pair_index(&source, &pairs));
        assert!(r.is_err(), "an index past the last particle is refused");
    }
}

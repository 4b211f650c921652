//! Which SIMD lanes are fastest on this CPU, measured once per process.
//!
//! Every implementation gives the same bits (`crate::engine::lanes`), so the choice
//! changes only the speed, never a result. The wider registers are not always the faster ones:
//! on an Intel Xeon Ice Lake-SP (family 6, model 106) the AVX-512 lanes ran the 9,551-sphere bonded
//! yardstick about 25 % slower than the AVX2 lanes. So `auto` times each implementation the CPU
//! runs on the bond stage of synthetic bonds (the largest cost of a bonded step) and keeps the
//! fastest: 8 chunks (about 1.8 MB of bonds, more than a core's L2 cache, as in a real specimen),
//! five interleaved rounds, the best time of each; some 20 ms in all.

use super::{BatchLanes, CHUNK, ChunkScratch, with_chunk_scratch};
use crate::engine::V3;
use crate::engine::assign;
use crate::engine::bond_batch::run_chunk;
use crate::engine::bond_columns::BondColumns;
use crate::engine::bonds::{Bond, update_bond};
use crate::engine::laws::BondState;
use crate::engine::params::Material;
use crate::engine::particles::Particles;
use std::time::{Duration, Instant};

/// The fastest of `candidates` (all of which this CPU runs) on the probe; the first one when
/// there is only one.
pub(crate) fn fastest(candidates: &[BatchLanes]) -> BatchLanes {
    if candidates.len() < 2 {
        return candidates.first().copied().unwrap_or(BatchLanes::Portable);
    }
    let (p, bonds) = probe_bonds(8 * CHUNK);
    let dt = 1e-8;
    let per_bond = |b: &mut Bond, f: &mut _| update_bond(&p, dt, b, f);
    let mut best = vec![Duration::MAX; candidates.len()];
    with_chunk_scratch(|scratch| {
        let ChunkScratch { forces, lists } = scratch;
        for _round in 0..5 {
            for (c, &lanes) in candidates.iter().enumerate() {
                let mut b = bonds.clone();
                let mut columns = BondColumns::from_bonds(&b);
                let t0 = Instant::now();
                for _ in 0..2 {
                    let mut view = columns.view();
                    for (k, chunk) in b.chunks_mut(CHUNK).enumerate() {
                        let mut cols = view.range(k * CHUNK..k * CHUNK + chunk.len());
                        run_chunk(lanes, &p, dt, chunk, &mut cols, forces, lists, &per_bond);
                    }
                }
                best[c] = best[c].min(t0.elapsed());
            }
        }
    });
    let k = (0..candidates.len())
        .min_by_key(|&c| best[c])
        .expect("two or more candidates");
    candidates[k]
}

/// `n` intact bonds, slightly stretched and sheared, between random pairs of `n` spheres spread
/// over a cylinder-sized box: the particle reads jump about the arrays as in a real specimen (no
/// bond breaks, so every bond stays in the lanes). A fixed linear congruential sequence places
/// them, so the probe is the same in every process.
fn probe_bonds(n: usize) -> (Particles, Vec<Bond>) {
    let mat = Material::reference();
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let pos: Vec<V3> = (0..n)
        .map(|_| V3::new(0.025 * next(), 0.025 * next(), 0.05 * next()))
        .collect();
    let rad: Vec<f64> = (0..n).map(|_| 4e-4 + 3e-4 * next()).collect();
    let bonds = (0..n)
        .map(|m| {
            let (i, j) = (m, ((next() * n as f64) as usize).min(n - 1));
            let j = if j == i { (i + 1) % n } else { j };
            let (i, j) = (i.min(j), i.max(j));
            let delta = pos[j] - pos[i];
            let params = assign::parallel_bond(&mat, rad[i], rad[j]);
            let mut state = BondState::new(delta.normalize(), delta.norm() * 0.9999);
            state.shear_force = V3::new(1e-3, -2e-3, 5e-4);
            Bond {
                id: m as u32,
                i: i as u32,
                j: j as u32,
                params,
                state,
                broken: false,
                break_mode: None,
                pending_record: false,
            }
        })
        .collect();
    let mut p = Particles::new(&pos, &rad, mat.density);
    for (k, v) in p.velocity.iter_mut().enumerate() {
        *v = V3::new(1e-4, -2e-4, 3e-4) * (k % 7) as f64;
    }
    (p, bonds)
}

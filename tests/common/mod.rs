//! Shared builders for the physics tests: small assemblies with known geometry.
#![allow(dead_code)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rockdem::engine::V3;
use rockdem::lab::config::{EngineConfig, EngineParams, Material, MaterialConfig};

/// Material with the given overrides applied to the defaults.
pub fn material(f: impl FnOnce(&mut MaterialConfig)) -> Material {
    let mut m = MaterialConfig::default();
    f(&mut m);
    m.validate().expect("test material is valid")
}

/// Engine parameters with the given overrides.
pub fn engine(f: impl FnOnce(&mut EngineConfig)) -> EngineParams {
    let mut e = EngineConfig {
        threads: 1,
        ..Default::default()
    };
    f(&mut e);
    e.validate().expect("test engine config is valid")
}

/// A jittered cubic block of `n`³ spheres with radii uniform in [0.8, 1.2]·r, centres on a lattice
/// of spacing 2.1·r with ±0.05·r jitter (so neighbours are separated by small gaps), seeded.
pub fn jittered_block(n: usize, r: f64, seed: u64) -> (Vec<V3>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pos = Vec::new();
    let mut rad = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let j = V3::new(
                    rng.random_range(-0.05..0.05),
                    rng.random_range(-0.05..0.05),
                    rng.random_range(-0.05..0.05),
                ) * r;
                pos.push(V3::new(x as f64, y as f64, z as f64) * 2.1 * r + j);
                rad.push(r * rng.random_range(0.8..0.95));
            }
        }
    }
    (pos, rad)
}

/// Random velocities (uniform in a cube of half-width `v` [m/s]) and spins (half-width `w` [rad/s]).
pub fn random_velocities(n: usize, v: f64, w: f64, seed: u64) -> (Vec<V3>, Vec<V3>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut vel = Vec::new();
    let mut spin = Vec::new();
    for _ in 0..n {
        vel.push(V3::new(
            rng.random_range(-v..v),
            rng.random_range(-v..v),
            rng.random_range(-v..v),
        ));
        spin.push(V3::new(
            rng.random_range(-w..w),
            rng.random_range(-w..w),
            rng.random_range(-w..w),
        ));
    }
    (vel, spin)
}

/// Jittered lattice of spheres (as [`jittered_block`]) cut to a cylinder of the given diameter and
/// height [m], axis z, bottom at z = 0; returns positions, radii.
pub fn lattice_cylinder(diameter: f64, height: f64, r: f64, seed: u64) -> (Vec<V3>, Vec<f64>) {
    let n = ((diameter.max(height)) / (2.1 * r)).ceil() as usize + 1;
    let (pos, rad) = jittered_block(n, r, seed);
    let c = V3::new(0.5 * diameter, 0.5 * diameter, 0.0);
    let mut out = (Vec::new(), Vec::new());
    for (p, r) in pos.into_iter().zip(rad) {
        let q = p - c + V3::new(0.0, 0.0, 1.2 * r);
        if (q[0] * q[0] + q[1] * q[1]).sqrt() + 1.2 * r < 0.5 * diameter && q[2] + 1.2 * r < height
        {
            out.0.push(q);
            out.1.push(r);
        }
    }
    out
}

/// A shipped config (`configs/<file>`) reduced for the measurement-loop tests: renamed, at
/// `scale`, tested at `sigma3` [MPa] and 10 /s, to at most 2.5 % axial strain or 15 % below the
/// peak.
pub fn loop_model(
    file: &str,
    name: &str,
    scale: f64,
    sigma3: &[f64],
) -> rockdem::lab::study::RunConfig {
    let mut m = rockdem::lab::study::RunConfig::read(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs")
            .join(file),
    )
    .expect("shipped config");
    m.name = name.into();
    m.specimen.scale = scale;
    m.test.confining_mpa = sigma3.to_vec();
    m.test.axial_strain_rate_per_s = 10.0;
    m.test.max_axial_strain = 0.025;
    m.test.post_peak_drop = 0.15;
    m
}

/// The reduced GPM specimen of the lab-protocol tests: `scale` of the 25 × 50 mm cylinder (0.35:
/// ≈ 9 × 18 mm, ~300 particles), genesis `seed`, the default material, made on 2 threads.
pub fn reduced_gpm(scale: f64, seed: u64) -> rockdem::lab::genesis::Specimen {
    let cfg = rockdem::lab::genesis::SpecimenConfig {
        scale,
        seed,
        ..Default::default()
    };
    rockdem::lab::genesis::generate(&cfg, &material(|_| {}), &engine(|e| e.threads = 2))
        .expect("the reduced specimen generates")
}

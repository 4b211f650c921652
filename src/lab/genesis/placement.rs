//! Packing fill: random sequential addition of non-overlapping spheres at reduced radii f₀·R
//! inside the vessel (step 2 of the genesis procedure, see [`super`]).
//!
//! f₀ = min(0.9, (φ₀/(1 − n₀))^⅓) [-], with φ₀ = 0.25 the solid fraction at the reduced radii
//! (which random addition fills easily) and n₀ the target porosity; f₀ ≈ 0.75 at n₀ = 0.40.
//! Centres are drawn uniformly over the cylinder's cross-section: ρ = (r_c − R)·√u₁,
//! θ = 2π·u₂, z uniform in [R, H − R] [m] (r_c the vessel radius, H its height).

use crate::engine::V3;
use crate::error::{Error, Result};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Solid fraction of the random placement at reduced radii [-].
const PLACEMENT_SOLID_FRACTION: f64 = 0.25;

/// Radius factor f₀ of the placement for the target porosity `n0` [-].
pub(super) fn radius_factor(n0: f64) -> f64 {
    (PLACEMENT_SOLID_FRACTION / (1.0 - n0)).cbrt().min(0.9)
}

/// Random sequential addition of spheres of radii `radii` [m] (placed in the given order) inside the
/// cylinder of radius `rc`, height `h`, without overlap.
pub(super) fn place_random(
    radii: &[f64],
    rc: f64,
    h: f64,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<V3>> {
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let cell = 2.0 * r_max;
    let dims = [
        ((2.0 * rc / cell).floor() as usize).max(1),
        ((2.0 * rc / cell).floor() as usize).max(1),
        ((h / cell).floor() as usize).max(1),
    ];
    let index = |x: &V3| -> [usize; 3] {
        let c = [(x[0] + rc) / cell, (x[1] + rc) / cell, x[2] / cell];
        [0, 1, 2].map(|a| (c[a].max(0.0) as usize).min(dims[a] - 1))
    };
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let mut pos: Vec<V3> = Vec::with_capacity(radii.len());
    const ATTEMPTS: usize = 100_000;
    for (p, &r) in radii.iter().enumerate() {
        let mut placed = false;
        for _ in 0..ATTEMPTS {
            let rho_max = rc - r;
            let rho = rho_max * rng.random_range(0.0f64..1.0).sqrt();
            let theta = rng.random_range(0.0..2.0 * PI);
            let z = rng.random_range(r..h - r);
            let x = V3::new(rho * theta.cos(), rho * theta.sin(), z);
            let c = index(&x);
            let mut free = true;
            'search: for dz in c[2].saturating_sub(1)..=(c[2] + 1).min(dims[2] - 1) {
                for dy in c[1].saturating_sub(1)..=(c[1] + 1).min(dims[1] - 1) {
                    for dx in c[0].saturating_sub(1)..=(c[0] + 1).min(dims[0] - 1) {
                        for &q in &cells[dx + dims[0] * (dy + dims[1] * dz)] {
                            let q = q as usize;
                            let s = r + radii[q];
                            if (pos[q] - x).norm_squared() < s * s {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if free {
                cells[c[0] + dims[0] * (c[1] + dims[1] * c[2])].push(p as u32);
                pos.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(Error::Setup(format!(
                "genesis: could not place particle {p} of {} without overlap after {ATTEMPTS} attempts; \
                 raise target_porosity or the vessel size",
                radii.len()
            )));
        }
    }
    Ok(pos)
}

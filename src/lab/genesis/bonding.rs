//! Recentring, bonding and the measured end state of the specimen (step 6 of the genesis
//! procedure, see [`super`]).
//!
//! - Bonds: pairs i < j with surface gap ‖xⱼ − xᵢ‖ − (Rᵢ + Rⱼ) ≤ g [m] (PFC `contact method bond
//!   gap`, Potyondy & Cundall 2004, IJRMMS 41:1329, §3.1), on the final coordinates.
//! - Contacts: pairs with ‖xⱼ − xᵢ‖ < Rᵢ + Rⱼ (strict overlap).
//! - Porosity n = 1 − Σ(4/3)πR³ / (π r_c² H) [-], r_c the final sleeve radius and H the final
//!   platen distance [m] (overlaps are not subtracted).
//! - Final wall stresses: one force evaluation with every particle fixed between the final walls
//!   (after floater removal, which can unload a wall that a removed particle touched).

use super::build;
use super::specimen::vessel_walls;
use crate::engine::V3;
use crate::error::Result;
use crate::lab::config::{EngineParams, Material};
use crate::lab::specimen::Spheres;
use std::f64::consts::PI;

/// Pairs (i < j, sorted) with surface gap ≤ `gap` [m].
pub(super) fn gap_pairs(pos: &[V3], radii: &[f64], gap: f64) -> Vec<(u32, u32)> {
    let mut pairs = Vec::new();
    crate::engine::grid::NeighborGrid::default().find_pairs(pos, radii, gap, &mut pairs);
    pairs.retain(|&(i, j)| {
        let (i, j) = (i as usize, j as usize);
        (pos[j] - pos[i]).norm() - radii[i] - radii[j] <= gap
    });
    pairs
}

/// The final specimen's spheres, bonds and measured state.
pub(super) struct Bonded {
    /// Spheres, recentred to z ∈ [0, H] and spatially sorted [m].
    pub spheres: Spheres,
    /// Bonded pairs (i < j, sorted).
    pub bonds: Vec<(u32, u32)>,
    /// Overlapping particle–particle pairs.
    pub contacts: usize,
    /// Porosity [-].
    pub porosity: f64,
    /// Platen distance H [m].
    pub height: f64,
    /// Stresses on bottom, top and lateral wall exerted by these spheres [Pa].
    pub final_wall_stress_pa: [f64; 3],
}

/// Shift `pos` down by `z_bottom` [m], sort spatially, list the bonds for gap `gap` [m] and
/// measure contacts, porosity and wall stresses with the sleeve radius `r_final` and the platens
/// at `z_bottom`, `z_top` [m] (see the module docs).
#[allow(clippy::too_many_arguments)]
pub(super) fn recentre_and_bond(
    mut pos: Vec<V3>,
    rad: Vec<f64>,
    z_bottom: f64,
    z_top: f64,
    r_final: f64,
    gap: f64,
    mat: Material,
    params: EngineParams,
) -> Result<Bonded> {
    for x in &mut pos {
        x[2] -= z_bottom;
    }
    let height = z_top - z_bottom;
    let mut spheres = Spheres {
        positions: pos,
        radii: rad,
    };
    let r_max = spheres.radii.iter().cloned().fold(0.0, f64::max);
    spheres.sort_spatially(2.0 * r_max);
    let bonds = gap_pairs(&spheres.positions, &spheres.radii, gap);
    let contacts = gap_pairs(&spheres.positions, &spheres.radii, 0.0)
        .iter()
        .filter(|&&(i, j)| {
            let (i, j) = (i as usize, j as usize);
            (spheres.positions[j] - spheres.positions[i]).norm()
                < spheres.radii[i] + spheres.radii[j]
        })
        .count();
    let np = spheres.len();
    let solid: f64 = spheres
        .radii
        .iter()
        .map(|r| 4.0 / 3.0 * PI * r * r * r)
        .sum();
    let porosity = 1.0 - solid / (PI * r_final * r_final * height);
    // Wall stresses of the final packing (after floater removal, which can unload a wall that a
    // removed particle touched): one force evaluation at rest between the final walls.
    let final_wall_stress_pa = {
        let mut probe = build(
            mat,
            params,
            spheres.positions.clone(),
            spheres.radii.clone(),
            None,
            vessel_walls(r_final, height),
        )?;
        probe.particles.fixed =
            vec![crate::engine::particles::FIX_VELOCITY | crate::engine::particles::FIX_SPIN; np];
        probe.step()?;
        [
            probe.walls[0].stress(),
            probe.walls[1].stress(),
            probe.walls[2].stress(),
        ]
    };
    Ok(Bonded {
        spheres,
        bonds,
        contacts,
        porosity,
        height,
        final_wall_stress_pa,
    })
}

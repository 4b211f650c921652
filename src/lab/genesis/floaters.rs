//! Floater elimination (step 5 of the genesis procedure, see [`super`]; PFC floater elimination,
//! Potyondy & Cundall 2004, IJRMMS 41:1329, §3.1).
//!
//! A floater is a particle with fewer than c_min neighbours j with surface gap
//! ‖xⱼ − xᵢ‖ − (Rᵢ + Rⱼ) ≤ g [m] (g the bond gap, c_min =
//! [`super::SpecimenConfig::min_contacts_floater`]). Floaters are removed all at once, repeatedly
//! (removing one can make a neighbour a floater), until none is left, so every remaining particle
//! ends with at least c_min bonds. Wall contacts are not counted.

use super::bonding::gap_pairs;
use crate::engine::V3;
use crate::error::{Result, invalid};

/// Remove floaters from the particles `pos`/`rad` [m] for bond gap `gap` [m] and threshold
/// `min_contacts` until none is left. Returns the remaining particles and the count removed.
pub(super) fn remove_floaters(
    mut pos: Vec<V3>,
    mut rad: Vec<f64>,
    gap: f64,
    min_contacts: usize,
) -> Result<(Vec<V3>, Vec<f64>, usize)> {
    let mut removed = 0;
    loop {
        let mut count = vec![0usize; pos.len()];
        for (i, j) in gap_pairs(&pos, &rad, gap) {
            count[i as usize] += 1;
            count[j as usize] += 1;
        }
        let keep: Vec<bool> = count.iter().map(|&c| c >= min_contacts).collect();
        let drop_now = keep.iter().filter(|k| !**k).count();
        if drop_now == 0 {
            break;
        }
        if drop_now == pos.len() {
            return Err(invalid(
                "min_contacts_floater",
                min_contacts,
                "a threshold the packing can meet: every particle would be removed as a floater; \
                 lower min_contacts_floater, raise bond_gap_mm, or set remove_floaters = false",
            ));
        }
        removed += drop_now;
        (pos, rad) = pos
            .iter()
            .zip(&rad)
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|((x, r), _)| (*x, *r))
            .unzip();
    }
    Ok((pos, rad, removed))
}

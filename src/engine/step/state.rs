//! Checkpoints: [`SimulationState`] holds everything needed to continue a simulation bit for bit
//! (particles, both interaction stores with their history, walls, material, contact law, time
//! step, break records); scratch buffers, per-particle incidence lists and the worker pool are
//! rebuilt on restore. Physical effects are not stored: their hooks acted when the simulation was
//! built, and their results (material, contact law, bond parameters) are part of the state.

use super::{BondBreak, Simulation, StageTimers, new_pool};
use crate::engine::V3;
use crate::engine::bonds::{Bond, BondStore};
use crate::engine::contact_batch::ContactKernel;
use crate::engine::contacts::{ContactSlot, ContactStore};
use crate::engine::grid::NeighborGrid;
use crate::engine::laws::{ContactAuxState, ContactLaw};
use crate::engine::params::{EngineParams, Material};
use crate::engine::particles::Particles;
use crate::engine::walls::Wall;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Everything needed to continue a simulation bit-identically (a checkpoint). Scratch buffers and
/// per-particle incidence lists are rebuilt on restore.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimulationState {
    material: Material,
    params: EngineParams,
    particles: Particles,
    contact_pairs: Vec<[u32; 2]>,
    contact_slots: Vec<ContactSlot>,
    contact_aux: Vec<ContactAuxState>,
    bonds: Vec<Bond>,
    bonds_installed: usize,
    bonds_need_compaction: bool,
    walls: Vec<Wall>,
    contact_law: ContactLaw,
    dt: f64,
    time: f64,
    step_count: u64,
    breaks: Vec<BondBreak>,
    timers: StageTimers,
    critical_dt: f64,
    max_mass_scale: f64,
    pos_at_build: Vec<V3>,
    max_disp_since_build: f64,
    skin: f64,
}

impl Simulation {
    /// Capture the full state (see [`SimulationState`]).
    pub fn save_state(&self) -> SimulationState {
        SimulationState {
            material: self.material,
            params: self.params,
            particles: self.particles.clone(),
            contact_pairs: self.contacts.pairs.clone(),
            contact_slots: self.contacts.slots.clone(),
            contact_aux: self.contacts.aux.clone(),
            bonds: self.bonds.bonds().to_vec(),
            bonds_installed: self.bonds.installed,
            bonds_need_compaction: self.bonds.needs_compaction,
            walls: self.walls.clone(),
            contact_law: self.contact_law,
            dt: self.dt,
            time: self.time,
            step_count: self.step_count,
            breaks: self.breaks.clone(),
            timers: self.timers,
            critical_dt: self.critical_dt,
            max_mass_scale: self.max_mass_scale,
            pos_at_build: self.pos_at_build.clone(),
            max_disp_since_build: self.max_disp_since_build,
            skin: self.skin,
        }
    }

    /// Continue from a saved state with `threads` worker threads (results do not depend on it).
    pub fn from_state(s: SimulationState, threads: usize) -> Result<Self> {
        let n = s.particles.len();
        if s.pos_at_build.len() != n {
            return Err(Error::Setup(
                "checkpoint is inconsistent (particle arrays differ in length)".into(),
            ));
        }
        let m = s.contact_pairs.len();
        if s.contact_slots.len() != m || s.contact_aux.len() != m {
            return Err(Error::Setup(
                "checkpoint is inconsistent (contact arrays differ in length)".into(),
            ));
        }
        let pool = new_pool(threads)?;
        let mut params = s.params;
        params.threads = threads.max(1);
        Ok(Self {
            material: s.material,
            params,
            contacts: ContactStore::from_parts(s.contact_pairs, s.contact_slots, s.contact_aux, n),
            bonds: BondStore::restore(s.bonds, s.bonds_installed, s.bonds_need_compaction, n),
            particles: s.particles,
            walls: s.walls,
            contact_law: s.contact_law,
            dt: s.dt,
            time: s.time,
            step_count: s.step_count,
            breaks: s.breaks,
            timers: s.timers,
            critical_dt: s.critical_dt,
            max_mass_scale: s.max_mass_scale,
            grid: NeighborGrid::default(),
            pairs_scratch: Vec::new(),
            pos_at_build: s.pos_at_build,
            max_disp_since_build: s.max_disp_since_build,
            skin: s.skin,
            pool,
            contact_kernel: ContactKernel::Auto,
            batch_lanes: ContactKernel::Auto.resolve().unwrap_or(None),
            busy: Default::default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::V3;
    use crate::engine::params::{EngineParams, Material};
    use crate::engine::step::SimulationBuilder;

    /// A checkpoint whose contact arrays differ in length (a damaged or hand-edited file) is
    /// refused with a message, not a panic inside the contact store.
    #[test]
    fn checkpoint_with_contact_arrays_of_different_lengths_is_refused() {
        let mat = Material {
            bonded: false,
            ..Material::reference()
        };
        let eng = EngineParams::reference();
        let r = 1e-3;
        let sim = SimulationBuilder::new(
            mat,
            eng,
            vec![V3::zeros(), V3::new(1.9 * r, 0.0, 0.0)],
            vec![r, r],
        )
        .build()
        .unwrap();
        let good = sim.save_state();
        assert_eq!(good.contact_pairs.len(), 1);
        assert!(Simulation::from_state(good.clone(), 1).is_ok());
        let mut bad = good;
        bad.contact_aux.clear();
        let err = Simulation::from_state(bad, 1).err().map(|e| e.to_string());
        assert!(
            err.as_deref()
                .is_some_and(|e| e.contains("contact arrays differ in length")),
            "{err:?}"
        );
    }
}

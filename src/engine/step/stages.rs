//! Stages 2–5 of the pipeline: the contact and bond stages block by block
//! ([`crate::engine::blocks`]), the wall stage ([`crate::engine::wall_stage`]) and the integrate
//! stage (cross-block records, damping, central differences: [`crate::engine::integrate`]).

use super::Simulation;
use crate::engine::PairForce;
use crate::engine::blocks;
use crate::engine::bonds::{Bond, bond_block, update_bond, update_bond_with};
use crate::engine::busy::BusyStage;
use crate::engine::contact_batch::{BatchLanes, LinearConstants};
use crate::engine::contacts::{ContactSlot, contact_block, update_contact_pair};
use crate::engine::integrate::{ChunkState, IntegrateInputs, IntegrateStats, integrate_chunk};
use crate::engine::laws::{ContactAuxState, ContactLaw};
use crate::engine::wall_stage;
use rayon::prelude::*;

/// Particles per task of the integrate stage (a multiple of the eight lanes).
const INTEGRATE_CHUNK: usize = 256;

impl Simulation {
    /// The batched lanes to use this step, if the contact law has a batched kernel.
    pub(super) fn batched_lanes(&self) -> Option<BatchLanes> {
        if self.contact_law == ContactLaw::LINEAR {
            self.batch_lanes
        } else {
            None
        }
    }

    /// Contacts, block by block ([`crate::engine::blocks`]): each block's resultants start at zero
    /// and take its touching pairs' forces in slot order.
    pub(super) fn contact_stage(&mut self) {
        let batched = self.batched_lanes();
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let p = &self.particles;
        let mat = &self.material;
        let law = self.contact_law;
        let dt = self.dt;
        let per_pair = |slot: (&mut ContactSlot, &mut ContactAuxState),
                        out: &mut PairForce,
                        overlapping: &mut bool,
                        pair: [u32; 2]| {
            update_contact_pair(p, mat, &law, dt, slot, out, overlapping, pair)
        };
        let constants = LinearConstants::new(mat, dt);
        let busy = &self.busy;
        let c = &mut self.contacts;
        let slots = (
            c.slots.as_mut_slice(),
            c.aux.as_mut_slice(),
            c.overlapping.as_mut_slice(),
            c.pairs.as_slice(),
            c.incidence.records(&mut c.cross_records),
        );
        blocks::for_each_block(&c.incidence, slots, &mut force, &mut torque, &|block| {
            busy.time(BusyStage::Contacts, || {
                contact_block(batched, p, &constants, &per_pair, block)
            });
            0
        });
        self.particles.force = force;
        self.particles.torque = torque;
    }

    /// Bonds, block by block, added after the block's contacts.
    pub(super) fn bond_stage(&mut self) {
        if self.bonds.is_empty() {
            return;
        }
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let p = &self.particles;
        let dt = self.dt;
        let busy = &self.busy;
        let store = &mut self.bonds;
        let (incidence, slots) = store.stage_parts();
        let newly_broken = match self.contact_law.bond_law() {
            None => {
                let per_bond = |b: &mut Bond, out: &mut PairForce| update_bond(p, dt, b, out);
                let lanes = self.batch_lanes;
                blocks::for_each_block(incidence, slots, &mut force, &mut torque, &|block| {
                    busy.time(BusyStage::Bonds, || {
                        bond_block(lanes, p, dt, &per_bond, block)
                    })
                })
            }
            Some(law) => {
                // Stress-dependent bonds run on the per-bond path only.
                let per_bond =
                    |b: &mut Bond, out: &mut PairForce| update_bond_with(p, dt, b, out, law);
                blocks::for_each_block(incidence, slots, &mut force, &mut torque, &|block| {
                    busy.time(BusyStage::Bonds, || {
                        bond_block(None, p, dt, &per_bond, block)
                    })
                })
            }
        };
        self.particles.force = force;
        self.particles.torque = torque;
        if newly_broken > 0 {
            self.record_breaks();
        }
    }

    /// Particle–wall contacts in parallel over particle ranges, applied in wall and slot order
    /// ([`super::wall_stage`]).
    pub(super) fn wall_stage(&mut self) {
        wall_stage::wall_stage(
            &mut self.walls,
            &mut self.particles,
            &self.material,
            self.contact_law,
            self.dt,
            &self.busy,
        );
    }

    pub(super) fn integrate_stage(&mut self) -> IntegrateStats {
        let lanes = self.batch_lanes;
        let p = &mut self.particles;
        let inputs = IntegrateInputs {
            dt: self.dt,
            alpha: self.params.local_damping,
            radius: &p.radius,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            fixed: &p.fixed,
            pos_at_build: &self.pos_at_build,
        };
        let (contacts, bonds, busy) = (&self.contacts, &self.bonds, &self.busy);
        p.position
            .par_chunks_mut(INTEGRATE_CHUNK)
            .zip(p.velocity.par_chunks_mut(INTEGRATE_CHUNK))
            .zip(p.angular_velocity.par_chunks_mut(INTEGRATE_CHUNK))
            .zip(
                p.force
                    .par_chunks_mut(INTEGRATE_CHUNK)
                    .zip(p.torque.par_chunks_mut(INTEGRATE_CHUNK)),
            )
            .enumerate()
            .map(|(c, (((x, v), w), (f, t)))| {
                busy.time(BusyStage::Integrate, || {
                    let first = c * INTEGRATE_CHUNK;
                    for (l, (f, t)) in f.iter_mut().zip(t.iter_mut()).enumerate() {
                        let k = first + l;
                        contacts
                            .incidence
                            .gather_cross(k, &contacts.cross_records, f, t);
                        bonds.incidence.gather_cross(k, &bonds.cross_records, f, t);
                    }
                    let chunk = ChunkState {
                        first,
                        x,
                        v,
                        w,
                        f,
                        t,
                    };
                    integrate_chunk(lanes, &inputs, chunk)
                })
            })
            .reduce(|| IntegrateStats::NONE, IntegrateStats::merge)
    }
}

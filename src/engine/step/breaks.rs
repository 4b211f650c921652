//! Bond breaks ("cracks"): one [`BondBreak`] record per bond at the step it failed, in bond order
//! within a step.

use super::Simulation;
use crate::engine::laws::BreakMode;
use serde::{Deserialize, Serialize};

/// One bond break ("crack"), as recorded at the step it happened.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct BondBreak {
    /// Step number.
    pub step: u64,
    /// Simulated time [s].
    pub time_s: f64,
    /// Bond id.
    pub bond_id: u32,
    /// First particle.
    pub particle_i: u32,
    /// Second particle.
    pub particle_j: u32,
    /// Bond centre (contact point) [m].
    pub position: [f64; 3],
    /// Bond normal (i → j).
    pub normal: [f64; 3],
    /// Failure mode.
    pub mode: BreakMode,
    /// Bond radius R̄ [m].
    pub bond_radius_m: f64,
    /// F̄n at failure [N] (tension positive).
    pub normal_force_n: f64,
    /// |F̄s| at failure [N].
    pub shear_force_n: f64,
    /// |M̄b| at failure [N·m].
    pub bending_moment_nm: f64,
    /// |M̄t| at failure [N·m].
    pub twisting_moment_nm: f64,
    /// σ̄ at failure [Pa].
    pub max_normal_stress_pa: f64,
    /// τ̄ at failure [Pa].
    pub max_shear_stress_pa: f64,
}

impl Simulation {
    /// Serial scan (only in steps with breaks) so records come in bond order.
    pub(super) fn record_breaks(&mut self) {
        let p = &self.particles;
        for b in self
            .bonds
            .flags_mut()
            .iter_mut()
            .filter(|b| b.break_mode.is_some() && b.pending_record)
        {
            b.pending_record = false;
            let s = &b.state;
            let (i, j) = (b.i as usize, b.j as usize);
            let delta = p.position[j] - p.position[i];
            let d = delta.norm();
            let n = delta / d;
            let c = p.position[i] + n * (0.5 * (d + p.radius[i] - p.radius[j]));
            let (sigma, tau) = s.peak_stresses(&b.params);
            self.breaks.push(BondBreak {
                step: self.step_count,
                time_s: self.time,
                bond_id: b.id,
                particle_i: b.i,
                particle_j: b.j,
                position: [c[0], c[1], c[2]],
                normal: [n[0], n[1], n[2]],
                mode: b.break_mode.expect("filtered"),
                bond_radius_m: b.params.radius,
                normal_force_n: s.normal_force,
                shear_force_n: s.shear_force.norm(),
                bending_moment_nm: s.bending_moment.norm(),
                twisting_moment_nm: s.twisting_moment.abs(),
                max_normal_stress_pa: sigma,
                max_shear_stress_pa: tau,
            });
        }
        self.bonds.needs_compaction = true;
    }
}

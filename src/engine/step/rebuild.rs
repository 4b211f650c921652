//! Stage 1 of the pipeline: the Verlet-list rebuild (particle pairs, wall candidates, compaction
//! of broken bonds) when some particle moved more than half the skin since the last one, and the
//! time-step choice that follows it ([`crate::engine::timestep`]).

use super::Simulation;
use crate::engine::timestep;
use crate::engine::walls::WallSlot;
use crate::error::{Error, Result};

impl Simulation {
    /// Force a neighbour-list rebuild before the next step. Call it after moving particles by hand
    /// (the step pipeline tracks displacements only through its own integration).
    pub fn request_rebuild(&mut self) {
        self.max_disp_since_build = f64::INFINITY;
    }

    pub(super) fn needs_rebuild(&self) -> bool {
        let half = 0.5 * self.skin;
        let max_d = self.max_disp_since_build;
        let wall_moved = self
            .walls
            .iter()
            .map(|w| w.moved_since_build)
            .fold(0.0, f64::max);
        max_d > half || max_d + wall_moved > self.skin
    }

    /// Rebuild the Verlet list, wall candidate lists and compact broken bonds.
    pub(super) fn rebuild(&mut self) {
        let n = self.particles.len();
        self.grid.find_pairs(
            &self.particles.position,
            &self.particles.radius,
            self.skin,
            &mut self.pairs_scratch,
        );
        self.contacts.rebuild(&self.pairs_scratch, n);
        self.bonds.compact(n);
        for w in &mut self.walls {
            let old = std::mem::take(&mut w.slots);
            let mut k = 0;
            for p in 0..n {
                let (gap, _, _) = w.gap(&self.particles.position[p], self.particles.radius[p]);
                if gap < self.skin {
                    while k < old.len() && (old[k].particle as usize) < p {
                        k += 1;
                    }
                    let state = if k < old.len() && old[k].particle as usize == p {
                        old[k].state
                    } else {
                        Default::default()
                    };
                    w.slots.push(WallSlot {
                        particle: p as u32,
                        state,
                    });
                }
            }
            w.moved_since_build = 0.0;
        }
        self.pos_at_build.clear();
        self.pos_at_build
            .extend_from_slice(&self.particles.position);
        self.max_disp_since_build = 0.0;
        self.timers.rebuilds += 1;
    }

    pub(super) fn stiffness(&self) -> (Vec<f64>, Vec<f64>) {
        timestep::stiffness_sums(
            &self.material,
            &self.contact_law,
            &self.particles,
            &self.contacts,
            &self.bonds,
            &self.walls,
        )
    }

    /// Initial choice (and automatic-mode update) of Δt.
    pub(super) fn choose_timestep(&mut self) -> Result<()> {
        let (kt, kr) = self.stiffness();
        if self.params.density_scaling {
            let dt = self
                .params
                .timestep
                .expect("validated: density scaling needs timestep_s");
            self.max_mass_scale = timestep::apply_density_scaling(
                &mut self.particles,
                &kt,
                &kr,
                dt,
                self.params.timestep_safety,
            );
            self.critical_dt = timestep::critical_timestep(&self.particles, &kt, &kr);
            self.dt = dt;
            return Ok(());
        }
        let crit = timestep::critical_timestep(&self.particles, &kt, &kr);
        self.critical_dt = crit;
        let safe = crit * self.params.timestep_safety;
        match self.params.timestep {
            Some(given) if given > crit => Err(Error::TimestepTooLarge {
                given_s: given,
                critical_s: crit,
                safe_s: safe,
            }),
            Some(given) => {
                self.dt = given;
                Ok(())
            }
            None => {
                self.dt = safe;
                Ok(())
            }
        }
    }

    /// Fixed-step mode: after contacts changed (or junctions stiffened), stop if Δt now exceeds
    /// the critical estimate.
    pub(super) fn check_timestep(&mut self) -> Result<()> {
        if self.params.density_scaling {
            return self.choose_timestep();
        }
        let (kt, kr) = self.stiffness();
        let crit = timestep::critical_timestep(&self.particles, &kt, &kr);
        self.critical_dt = crit;
        if self.dt > crit {
            return Err(Error::Unstable {
                step: self.step_count,
                reason: format!(
                    "new contacts or stiffening junctions raised the stiffness: the fixed time step exceeds the critical estimate {crit:.4e} s"
                ),
                dt_s: self.dt,
                safe_s: crit * self.params.timestep_safety,
            });
        }
        Ok(())
    }
}

//! Energies and the equilibrium measure of a simulation: elastic energy in bonds, contacts and
//! wall contacts, kinetic energy, and PFC's mean unbalanced force ratio.

use super::Simulation;
use crate::engine::assign;
use crate::engine::laws::ContactAuxState;
use crate::engine::particles::FIX_VELOCITY;

impl Simulation {
    /// Elastic energy in bonds, contacts and wall contacts [J].
    pub fn strain_energy(&self) -> f64 {
        let p = &self.particles;
        let bonds: f64 = self
            .bonds
            .bonds()
            .iter()
            .filter(|b| !b.broken)
            .map(|b| match self.contact_law.bond_law() {
                None => b.state.stored_energy(&b.params),
                Some(law) => law.bond_energy(&b.params, &b.state),
            })
            .sum();
        let c = &self.contacts;
        let contacts: f64 = (c.slots.iter().zip(&c.aux).zip(&c.pairs))
            .map(|((s, aux), &[i, j])| {
                let cp = assign::sphere_contact(
                    &self.material,
                    p.radius[i as usize],
                    p.radius[j as usize],
                );
                self.contact_law.stored_energy(&cp, &s.state, aux)
            })
            .sum();
        let walls: f64 = self
            .walls
            .iter()
            .flat_map(|w| w.slots.iter())
            .map(|s| {
                let cp = assign::wall_contact(&self.material, p.radius[s.particle as usize]);
                self.contact_law
                    .stored_energy(&cp, &s.state, &ContactAuxState::default())
            })
            .sum();
        bonds + contacts + walls
    }

    /// Kinetic energy [J] (physical masses, half-step velocities).
    pub fn kinetic_energy(&self) -> f64 {
        self.particles.kinetic_energy()
    }

    /// Mean resultant force on free particles divided by the mean interaction force magnitude
    /// √(Fn² + |Fs|²) over touching contacts and intact bonds: the PFC "mean unbalanced force
    /// ratio" (0 at static equilibrium) [-].
    pub fn unbalanced_force_ratio(&self) -> f64 {
        let p = &self.particles;
        let (mut free, mut unbalanced) = (0usize, 0.0);
        for k in (0..p.len()).filter(|&k| p.fixed[k] & FIX_VELOCITY == 0) {
            free += 1;
            unbalanced += p.force[k].norm();
        }
        if free == 0 {
            return 0.0;
        }
        let unbalanced = unbalanced / free as f64;
        let mut sum = 0.0;
        let mut count = 0usize;
        for s in self.contacts.slots.iter().filter(|s| s.state.touching) {
            let s = &s.state;
            sum += (s.normal_force * s.normal_force + s.shear_force.norm_squared()).sqrt();
            count += 1;
        }
        for b in self.bonds.bonds().iter().filter(|b| !b.broken) {
            let s = &b.state;
            sum += (s.normal_force * s.normal_force + s.shear_force.norm_squared()).sqrt();
            count += 1;
        }
        if count == 0 || sum == 0.0 {
            return if unbalanced == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
        }
        unbalanced / (sum / count as f64)
    }
}

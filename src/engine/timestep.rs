//! Critical time step estimate and density (inertial mass) scaling.
//!
//! For each particle p, translational and rotational stiffness sums over its bonds, touching
//! contacts and wall contacts:
//!   k_t = Σ (k_n + k_s) [N/m],   k_r = Σ (k_s·b² + k_bend + k_twist + k_roll) [N·m/rad],
//! with the contact law's tangent stiffnesses ([`ContactLaw::tangent_stiffness`]: constant for the
//! linear law, at the current overlap with a floor for Hertz–Mindlin; bonds with the factor of
//! [`crate::engine::laws::stress_stiffening`] when that law is in use)
//! with b the branch length to the contact point. The estimate is
//!   Δt_crit = min_p min( √(m_p/k_t), √(I_p/k_r) ),
//! PFC's per-body rule (Itasca PFC docs, "timestep constraints"). For central differences the exact
//! limit is 2/ω_max; by Gershgorin's theorem ω_max² ≤ 2·max(k/m) for springs shared by two bodies,
//! so √(m/k) is below the true limit by a factor ≥ √2 for translation (and ≈1.4 for the rotational
//! modes of a shear spring between two spheres). A particle with no stiffness yet is given one
//! nominal contact with an equal sphere (kn = πR·E*/2) so a loose packing still gets a finite step.
//!
//! Density scaling (PFC `timestep scale`, YADE `densityScaling`): inertial masses are raised to
//! m' = max(m, k_t·(Δt/s)²), I' = max(I, k_r·(Δt/s)²), s the safety factor, so a chosen Δt is stable.
//! It slows wave propagation; use it only for quasi-static loading, and it is recorded in outputs.

use super::assign;
use super::bonds::BondStore;
use super::contacts::ContactStore;
use super::laws::ContactLaw;
use super::params::Material;
use super::particles::Particles;
use super::walls::Wall;

/// Per-particle stiffness sums (k_t, k_r).
pub fn stiffness_sums(
    mat: &Material,
    law: &ContactLaw,
    particles: &Particles,
    contacts: &ContactStore,
    bonds: &BondStore,
    walls: &[Wall],
) -> (Vec<f64>, Vec<f64>) {
    let n = particles.len();
    let mut kt = vec![0.0; n];
    let mut kr = vec![0.0; n];
    let pos = &particles.position;
    let rad = &particles.radius;
    let branch = |i: usize, j: usize| -> (f64, f64) {
        let d = (pos[j] - pos[i]).norm();
        (0.5 * (d + rad[i] - rad[j]), 0.5 * (d + rad[j] - rad[i]))
    };
    let touching = contacts.slots.iter().zip(&contacts.pairs);
    for (s, &[i, j]) in touching.filter(|(s, _)| s.state.touching) {
        let (i, j) = (i as usize, j as usize);
        let p = assign::sphere_contact(mat, rad[i], rad[j]);
        let d = (pos[j] - pos[i]).norm();
        let (kn, ks, k_roll) =
            law.tangent_stiffness(&p, rad[i] + rad[j] - d, s.state.normal_force, true);
        let (bi, bj) = branch(i, j);
        kt[i] += kn + ks;
        kt[j] += kn + ks;
        kr[i] += ks * bi * bi + k_roll;
        kr[j] += ks * bj * bj + k_roll;
    }
    for b in bonds.bonds().iter().filter(|b| !b.broken) {
        let (i, j) = (b.i as usize, b.j as usize);
        let p = &b.params;
        let (bi, bj) = branch(i, j);
        let f = law
            .bond_law()
            .map_or(1.0, |l| l.bond_estimate_factor(p, &b.state));
        kt[i] += (p.kn_area + p.ks_area) * f;
        kt[j] += (p.kn_area + p.ks_area) * f;
        kr[i] += (p.ks_area * bi * bi + p.kn_inertia + p.ks_polar) * f;
        kr[j] += (p.ks_area * bj * bj + p.kn_inertia + p.ks_polar) * f;
    }
    for w in walls {
        for s in w.slots.iter().filter(|s| s.state.touching) {
            let i = s.particle as usize;
            let p = assign::wall_contact(mat, rad[i]);
            let f = s.state.normal_force;
            let (kn, ks, _) = law.tangent_stiffness(&p, f / p.kn, f, false);
            kt[i] += kn + ks;
            kr[i] += ks * rad[i] * rad[i];
        }
    }
    for i in 0..n {
        if kt[i] == 0.0 {
            let p = assign::sphere_contact(mat, rad[i], rad[i]);
            let (kn, ks, k_roll) = law.tangent_stiffness(&p, 0.0, 0.0, true);
            kt[i] = kn + ks;
            kr[i] = ks * rad[i] * rad[i] + k_roll;
        }
    }
    (kt, kr)
}

/// Critical time step estimate [s] with the current inertial masses.
pub fn critical_timestep(particles: &Particles, kt: &[f64], kr: &[f64]) -> f64 {
    let mut dt = f64::INFINITY;
    for p in 0..particles.len() {
        let t = (1.0 / (particles.inv_mass[p] * kt[p])).sqrt();
        let r = (1.0 / (particles.inv_inertia[p] * kr[p])).sqrt();
        dt = dt.min(t).min(r);
    }
    dt
}

/// Raise inertial masses so that `dt` is stable with safety factor `safety`. Returns the largest
/// mass scale factor applied.
pub fn apply_density_scaling(
    particles: &mut Particles,
    kt: &[f64],
    kr: &[f64],
    dt: f64,
    safety: f64,
) -> f64 {
    let t2 = (dt / safety).powi(2);
    let mut max_factor: f64 = 1.0;
    for p in 0..particles.len() {
        let m = particles.mass[p].max(kt[p] * t2);
        let i = particles.inertia[p].max(kr[p] * t2);
        max_factor = max_factor
            .max(m / particles.mass[p])
            .max(i / particles.inertia[p]);
        particles.inv_mass[p] = 1.0 / m;
        particles.inv_inertia[p] = 1.0 / i;
    }
    max_factor
}

//! Force/moment laws and failure criteria (the "Law2" stage). One file per law:
//! - [`linear`]: PFC `linear` contact (no tension, incremental shear, Coulomb limit);
//! - [`parallel_bond`]: PFC `linearpbond` bond (Potyondy & Cundall 2004) with tensile and
//!   Mohr–Coulomb shear failure.
//!
//! Laws are pure functions of the pair kinematics ([`crate::engine::geom::PairGeom`]), the
//! parameters built by [`crate::engine::assign`], and their own history state.
//!
//! - [`hertz`]: Hertz–Mindlin contact (stiffness grows with the contact force);
//! - [`closure`]: crack-closure contact (soft until an initial overlap has closed);
//! - [`rolling`]: rolling resistance added to any contact law;
//! - [`stress_stiffening`]: contacts, and bonds in compression, stiffening with their stress.
//!
//! The contact law in use is a [`ContactLaw`]: a normal/shear stiffness model
//! ([`ContactStiffness`]) plus optional rolling resistance. To add a contact law: write one file
//! here with a `force` method of the shape of [`linear::LinearContact::force`] (the shared
//! `linear::normal_and_shear_update` does the shear history), add one variant to
//! [`ContactStiffness`] and its arms below, and expose it to configs as a physical effect
//! (`src/lab/effects/`). History beyond [`ContactState`] (as the rolling moment) goes in
//! [`ContactAuxState`], which the stores carry and reset for every law. The step loop, stores and
//! CLI do not change. A new law runs in the per-pair contact stage; the eight-pair batched stage
//! ([`crate::engine::contact_batch`]) is a speed-up for the plain linear law only and is not needed
//! to add a law.

pub mod closure;
pub mod hertz;
pub mod linear;
pub mod parallel_bond;
pub mod rolling;
pub mod stress_stiffening;

use super::PairForce;
use super::assign::ContactParams;
use super::geom::PairGeom;
use serde::{Deserialize, Serialize};

pub use closure::CrackClosure;
pub use hertz::HertzMindlin;
pub use linear::{ContactState, LinearContact};
pub use parallel_bond::{BondState, BreakMode};
pub use rolling::RollingResistance;
pub use stress_stiffening::StressStiffening;

/// History of a particle–particle contact that only optional effects use (rolling resistance
/// today), kept apart from the hot [`ContactState`] so that the default law loads one 64-byte
/// cache line of history per touching pair ([`crate::engine::contacts::ContactStore::aux`]).
/// A new effect that needs per-contact history adds its field here. All zero while the pair is
/// apart; a contact starts from zero.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactAuxState {
    /// Rolling-resistance moment on j [N·m] ([`rolling`]; zero without rolling resistance).
    pub rolling_moment: super::V3,
}

/// Normal/shear stiffness model of the contacts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContactStiffness {
    /// PFC `linear`: kn = πr²E*/L, ks = kn/κ*, Coulomb friction.
    #[default]
    Linear,
    /// Hertz–Mindlin ([`hertz`]): stiffness grows with the contact force.
    HertzMindlin(HertzMindlin),
    /// Crack closure ([`closure`]): soft until an initial overlap has closed.
    CrackClosure(CrackClosure),
    /// Stress stiffening ([`stress_stiffening`]): contacts and compressed bonds stiffen with
    /// their stress (the one contact law that also changes the bonds: [`ContactLaw::bond_law`]).
    StressStiffening(StressStiffening),
}

/// The particle–particle (and particle–wall) contact law in use.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ContactLaw {
    /// Normal and shear force model.
    pub stiffness: ContactStiffness,
    /// Rolling resistance at particle–particle contacts ([`rolling`]); none by default.
    pub rolling: Option<RollingResistance>,
}

impl ContactLaw {
    /// PFC's `linear` contact, no rolling resistance.
    pub const LINEAR: ContactLaw = ContactLaw {
        stiffness: ContactStiffness::Linear,
        rolling: None,
    };

    /// The stress-dependent bond response that goes with this contact law, if any: the
    /// stress-stiffening law stiffens the compressed bonds as it does the contacts (the binder
    /// bridge and the grain contact are one junction). None: the linear parallel bond.
    #[inline]
    pub fn bond_law(&self) -> Option<&StressStiffening> {
        match &self.stiffness {
            ContactStiffness::StressStiffening(s) => Some(s),
            _ => None,
        }
    }

    /// Contact force for one particle–particle pair this step; updates the pair's history
    /// (`aux` only when an effect uses it: it is reset when a contact ends).
    #[inline]
    pub fn force(
        &self,
        g: &PairGeom,
        p: &ContactParams,
        dt: f64,
        state: &mut ContactState,
        aux: &mut ContactAuxState,
    ) -> PairForce {
        match &self.rolling {
            None => self.wall_force(g, p, dt, state),
            Some(r) => {
                // `aux` is zero while the pair is apart (reset below, and by the stores when a
                // pair separates or is new), so a contact starts from zero.
                let normal_prev = state.normal_prev;
                let mut out = self.wall_force(g, p, dt, state);
                if state.touching {
                    let ks = self.shear_stiffness(p, state);
                    r.apply(g, p, ks, dt, &normal_prev, state, aux, &mut out);
                } else {
                    *aux = ContactAuxState::default();
                }
                out
            }
        }
    }

    /// Contact force without rolling resistance (particle–wall contacts).
    #[inline(always)]
    pub fn wall_force(
        &self,
        g: &PairGeom,
        p: &ContactParams,
        dt: f64,
        state: &mut ContactState,
    ) -> PairForce {
        match &self.stiffness {
            ContactStiffness::Linear => LinearContact.force(g, p, dt, state),
            ContactStiffness::HertzMindlin(h) => h.force(g, p, dt, state),
            ContactStiffness::CrackClosure(c) => c.force(g, p, dt, state),
            ContactStiffness::StressStiffening(s) => s.force(g, p, dt, state),
        }
    }

    /// Current shear stiffness of a contact [N/m].
    #[inline]
    fn shear_stiffness(&self, p: &ContactParams, state: &ContactState) -> f64 {
        match &self.stiffness {
            ContactStiffness::Linear => p.ks,
            ContactStiffness::HertzMindlin(h) => h.shear_stiffness(p, state.normal_force),
            ContactStiffness::CrackClosure(c) => c.shear_stiffness(p, state.normal_force),
            ContactStiffness::StressStiffening(s) => s.shear_stiffness(p, state.normal_force),
        }
    }

    /// Stiffness for the time-step estimate of a contact at `overlap` [m] carrying normal force
    /// `normal_force` [N] (its last update): (k_n, k_s [N/m], k_roll [N·m/rad]). `with_rolling`
    /// is false for wall contacts.
    pub fn tangent_stiffness(
        &self,
        p: &ContactParams,
        overlap: f64,
        normal_force: f64,
        with_rolling: bool,
    ) -> (f64, f64, f64) {
        let (kn, ks) = match &self.stiffness {
            ContactStiffness::Linear | ContactStiffness::CrackClosure(_) => (p.kn, p.ks),
            ContactStiffness::HertzMindlin(h) => h.tangent_stiffness(p, overlap),
            ContactStiffness::StressStiffening(s) => s.tangent_stiffness(p, normal_force),
        };
        let kr = match (&self.rolling, with_rolling) {
            (Some(r), true) => r.stiffness(p, ks),
            _ => 0.0,
        };
        (kn, ks, kr)
    }

    /// Elastic energy stored in one contact [J] (rolling spring included; wall contacts pass
    /// `ContactAuxState::default()`).
    #[inline]
    pub fn stored_energy(
        &self,
        p: &ContactParams,
        state: &ContactState,
        aux: &ContactAuxState,
    ) -> f64 {
        let base = match &self.stiffness {
            ContactStiffness::Linear => LinearContact.stored_energy(p, state),
            ContactStiffness::HertzMindlin(h) => h.stored_energy(p, state),
            ContactStiffness::CrackClosure(c) => c.stored_energy(p, state),
            ContactStiffness::StressStiffening(s) => s.stored_energy(p, state),
        };
        match &self.rolling {
            Some(r) if state.touching && aux.rolling_moment != super::V3::zeros() => {
                let kr = r.stiffness(p, self.shear_stiffness(p, state));
                base + 0.5 * aux.rolling_moment.norm_squared() / kr
            }
            _ => base,
        }
    }
}

//! Force/moment laws and failure criteria (the "Law2" stage). One file per law:
//! - [`linear`]: PFC `linear` contact (no tension, incremental shear, Coulomb limit);
//! - [`parallel_bond`]: PFC `linearpbond` bond (Potyondy & Cundall 2004) with tensile and
//!   Mohr–Coulomb shear failure.
//!
//! Laws are pure functions of the pair kinematics ([`crate::engine::geom::PairGeom`]), the
//! parameters built by [`crate::engine::assign`], and their own history state.
//!
//! To add a contact law: write one file with a struct that has a `force` method of the same shape as
//! [`linear::LinearContact::force`], and add one variant to [`ContactLaw`] (and its `match` arm).
//! The step loop, stores and CLI do not change.

pub mod linear;
pub mod parallel_bond;

use super::PairForce;
use super::assign::ContactParams;
use super::geom::PairGeom;
use serde::{Deserialize, Serialize};

pub use linear::{ContactState, LinearContact};
pub use parallel_bond::{BondState, BreakMode};

/// The particle–particle (and particle–wall) contact law in use.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ContactLaw {
    /// PFC `linear`: kn = πr²E*/L, ks = kn/κ*, Coulomb friction.
    #[default]
    Linear,
}

impl ContactLaw {
    /// Contact force for one pair this step; updates the pair's history.
    #[inline]
    pub fn force(
        &self,
        g: &PairGeom,
        p: &ContactParams,
        dt: f64,
        state: &mut ContactState,
    ) -> PairForce {
        match self {
            ContactLaw::Linear => LinearContact.force(g, p, dt, state),
        }
    }

    /// Elastic energy stored in one contact [J].
    #[inline]
    pub fn stored_energy(&self, p: &ContactParams, state: &ContactState) -> f64 {
        match self {
            ContactLaw::Linear => LinearContact.stored_energy(p, state),
        }
    }
}

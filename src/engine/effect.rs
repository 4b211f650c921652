//! The hooks through which optional physics (a catalogue of physical effects kept outside the
//! engine) changes a simulation, all applied once when it is built
//! ([`crate::engine::SimulationBuilder::build`]), never inside the step loop:
//! 1. [`EffectHooks::validate`] (each effect, or [`EffectHooks::validate_list`] for the list);
//! 2. [`EffectHooks::material`]: the material constants, before anything is assigned;
//! 3. [`EffectHooks::contact_law`]: the contact law;
//! 4. [`EffectHooks::assign_bond`]: the parameters of one parallel bond at its [`BondSite`] (or no
//!    bond at all), after [`crate::engine::assign::parallel_bond`].
//!
//! The hooks run in list order, and each sees the result of the ones before it. Their results
//! (material, contact law, bond parameters) are part of the simulation state, so a checkpoint
//! holds them and not the effects. A hook that draws random numbers must derive them from the
//! pair (i, j) and its own seed, so the same pair gets the same parameters whatever the thread
//! count or the order of installation.

use super::V3;
use super::assign::BondParams;
use super::laws::ContactLaw;
use super::params::Material;
use crate::error::Result;
use std::fmt::Debug;
use std::sync::Arc;

/// One parallel bond about to be installed.
#[derive(Debug, Clone, Copy)]
pub struct BondSite {
    /// Lower particle index.
    pub i: u32,
    /// Higher particle index.
    pub j: u32,
    /// Centre of i [m].
    pub position_i: V3,
    /// Centre of j [m].
    pub position_j: V3,
    /// Radius of i [m].
    pub radius_i: f64,
    /// Radius of j [m].
    pub radius_j: f64,
}

/// What one physical effect does to a simulation (see the module docs). Every hook but
/// [`EffectHooks::validate`] defaults to leaving its input unchanged.
pub trait EffectHooks {
    /// Check the parameters (errors name the field, value and range).
    fn validate(&self) -> Result<()>;
    /// Check a list of effects switched on together; by default each one.
    fn validate_list(effects: &[Self]) -> Result<()>
    where
        Self: Sized,
    {
        effects.iter().try_for_each(Self::validate)
    }
    /// Change material constants (before contact and bond parameters are assigned).
    fn material(&self, _material: &mut Material) {}
    /// Change the contact law.
    fn contact_law(&self, _law: &mut ContactLaw) {}
    /// Change one bond's parameters; return false to leave the pair unbonded.
    fn assign_bond(&self, _site: &BondSite, _params: &mut BondParams) -> bool {
        true
    }
}

/// The material after every effect's [`EffectHooks::material`] hook, in list order.
pub fn material_with<E: EffectHooks>(effects: &[E], base: &Material) -> Material {
    let mut m = *base;
    for e in effects {
        e.material(&mut m);
    }
    m
}

/// `base` after every effect's [`EffectHooks::contact_law`] hook, in list order.
pub fn contact_law_with<E: EffectHooks>(effects: &[E], base: ContactLaw) -> ContactLaw {
    let mut law = base;
    for e in effects {
        e.contact_law(&mut law);
    }
    law
}

/// Apply every effect to one bond, in list order; None when an effect removes it.
pub fn assign_bond_with<E: EffectHooks>(
    effects: &[E],
    site: &BondSite,
    mut params: BondParams,
) -> Option<BondParams> {
    for e in effects {
        if !e.assign_bond(site, &mut params) {
            return None;
        }
    }
    Some(params)
}

/// A list of effects of any one type implementing [`EffectHooks`], as the simulation builder
/// holds it (empty by default).
#[derive(Debug, Clone, Default)]
pub struct EffectList(Option<Arc<dyn HookList>>);

/// [`EffectHooks`] over a whole list, object safe.
trait HookList: Debug + Send + Sync {
    fn validate(&self) -> Result<()>;
    fn material(&self, base: &Material) -> Material;
    fn contact_law(&self, base: ContactLaw) -> ContactLaw;
    fn assign_bond(&self, site: &BondSite, params: BondParams) -> Option<BondParams>;
}

impl<E: EffectHooks + Debug + Send + Sync> HookList for Vec<E> {
    fn validate(&self) -> Result<()> {
        E::validate_list(self)
    }
    fn material(&self, base: &Material) -> Material {
        material_with(self, base)
    }
    fn contact_law(&self, base: ContactLaw) -> ContactLaw {
        contact_law_with(self, base)
    }
    fn assign_bond(&self, site: &BondSite, params: BondParams) -> Option<BondParams> {
        assign_bond_with(self, site, params)
    }
}

impl EffectList {
    /// The list `effects`, in this order.
    pub fn new<E: EffectHooks + Clone + Debug + Send + Sync + 'static>(effects: &[E]) -> Self {
        Self(Some(Arc::new(effects.to_vec())))
    }

    /// Validate the list ([`EffectHooks::validate_list`]).
    pub fn validate(&self) -> Result<()> {
        self.0.as_ref().map_or(Ok(()), |l| l.validate())
    }

    /// [`material_with`].
    pub fn material(&self, base: &Material) -> Material {
        self.0.as_ref().map_or(*base, |l| l.material(base))
    }

    /// [`contact_law_with`].
    pub fn contact_law(&self, base: ContactLaw) -> ContactLaw {
        self.0.as_ref().map_or(base, |l| l.contact_law(base))
    }

    /// [`assign_bond_with`].
    pub fn assign_bond(&self, site: &BondSite, params: BondParams) -> Option<BondParams> {
        self.0
            .as_ref()
            .map_or(Some(params), |l| l.assign_bond(site, params))
    }
}

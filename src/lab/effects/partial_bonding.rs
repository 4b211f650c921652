//! Partial bonding: a seeded fraction of the pairs that the bond rule would bond is left unbonded
//! (unglued grain contacts and initial gaps in a binder-jetted specimen), so those grains can slide,
//! rotate and close gaps from the first load step. A pair is unbonded when
//! `pair_uniform(seed, i, j) < unbonded_fraction` ([`super::pair_uniform`]).
//! Signature: lower modulus and strength at every σ3, more compaction at the start of loading
//! (curve concave-up, larger volumetric strain before dilation), more shear cracks.
//!
//! Source: rockdem's own formulation — the random removal of a fraction of the bonds that PFC's
//! gap-tolerance rule would install.
//!
//! Decks: exact in YADE (the deck's bond list is rockdem's installed bonds); LIGGGHTS has no bonds.

use super::{
    BondSite, DeckSupport, EffectHooks, FitParameter, PhysicalEffect, pair_uniform,
    unknown_parameter,
};
use crate::engine::assign::BondParams;
use crate::error::{Result, check_range};
use serde::{Deserialize, Serialize};

/// Unbonded fraction of the bondable pairs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PartialBonding {
    /// Fraction of bondable pairs left unbonded [-], in [0, 1).
    pub unbonded_fraction: f64,
    /// Seed of the draw.
    pub seed: u64,
}

impl Default for PartialBonding {
    fn default() -> Self {
        Self {
            unbonded_fraction: 0.2,
            seed: 1,
        }
    }
}

impl EffectHooks for PartialBonding {
    fn validate(&self) -> Result<()> {
        check_range(
            "partial_bonding.unbonded_fraction",
            self.unbonded_fraction,
            0.0,
            true,
            1.0,
            false,
        )?;
        Ok(())
    }

    fn assign_bond(&self, site: &BondSite, _params: &mut BondParams) -> bool {
        pair_uniform(self.seed, 0, site.i, site.j) >= self.unbonded_fraction
    }
}

impl PhysicalEffect for PartialBonding {
    fn describe(&self) -> String {
        format!(
            "partial bonding: {:.1} % of bondable pairs unbonded (seed {})",
            100.0 * self.unbonded_fraction,
            self.seed
        )
    }

    fn explains(&self) -> &'static str {
        "early compaction and a softer, weaker specimen (unbonded grain contacts)"
    }

    fn parameters(&self) -> Vec<FitParameter> {
        vec![FitParameter {
            name: "unbonded_fraction",
            value: self.unbonded_fraction,
            lower: 0.0,
            upper: 0.8,
            log_scale: false,
        }]
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        match name {
            "unbonded_fraction" => self.unbonded_fraction = value,
            _ => {
                return Err(unknown_parameter(
                    "partial_bonding",
                    name,
                    &["unbonded_fraction"],
                ));
            }
        }
        self.validate()
    }

    fn deck_support(&self) -> DeckSupport {
        DeckSupport {
            yade: "exact: the deck bonds exactly rockdem's installed bonds",
            liggghts: "not applicable: LIGGGHTS-PUBLIC has no bonds",
        }
    }
}

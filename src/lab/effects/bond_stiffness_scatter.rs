//! Bond-stiffness heterogeneity: each bond's stiffnesses (k̄n, k̄s, bending, twisting) are
//! multiplied by one seeded log-normal factor X = exp(s·Z − s²/2), s² = ln(1 + CoV²), so that
//! E[X] = 1 and CoV[X] = `cov` (Z standard normal per pair, [`super::pair_normal`]).
//! Signature: a softer, more gradual pre-peak curve at the same mean stiffness, earlier cracking.
//! Decks: exact in YADE (per-contact kn, ks from rockdem's installed bonds); LIGGGHTS has no bonds.
//! (This is the worked example of "Adding a physical effect" in docs/engine.md.)

use super::{
    BondSite, DeckSupport, EffectHooks, FitParameter, PhysicalEffect, pair_normal,
    unknown_parameter,
};
use crate::engine::assign::BondParams;
use crate::error::{Result, check_range};
use serde::{Deserialize, Serialize};

/// Log-normal scatter of bond stiffness.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BondStiffnessScatter {
    /// Coefficient of variation of the stiffness factor [-].
    pub cov: f64,
    /// Seed of the draw.
    pub seed: u64,
}

impl Default for BondStiffnessScatter {
    fn default() -> Self {
        Self { cov: 0.3, seed: 1 }
    }
}

impl EffectHooks for BondStiffnessScatter {
    fn validate(&self) -> Result<()> {
        check_range("bond_stiffness_scatter.cov", self.cov, 0.0, true, 3.0, true)?;
        Ok(())
    }

    fn assign_bond(&self, site: &BondSite, params: &mut BondParams) -> bool {
        let s2 = (1.0 + self.cov * self.cov).ln();
        let x = (s2.sqrt() * pair_normal(self.seed, site.i, site.j) - 0.5 * s2).exp();
        params.kn_area *= x;
        params.ks_area *= x;
        params.kn_inertia *= x;
        params.ks_polar *= x;
        true
    }
}

impl PhysicalEffect for BondStiffnessScatter {
    fn describe(&self) -> String {
        format!(
            "bond-stiffness scatter: log-normal, CoV {} (seed {})",
            self.cov, self.seed
        )
    }

    fn explains(&self) -> &'static str {
        "a more gradual pre-peak curve at the same mean stiffness (stiffness heterogeneity)"
    }

    fn parameters(&self) -> Vec<FitParameter> {
        vec![FitParameter {
            name: "cov",
            value: self.cov,
            lower: 0.0,
            upper: 1.5,
            log_scale: false,
        }]
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        match name {
            "cov" => self.cov = value,
            _ => return Err(unknown_parameter("bond_stiffness_scatter", name, &["cov"])),
        }
        self.validate()
    }

    fn deck_support(&self) -> DeckSupport {
        DeckSupport {
            yade: "exact: per-contact kn, ks from rockdem's installed bonds",
            liggghts: "not applicable: LIGGGHTS-PUBLIC has no bonds",
        }
    }
}

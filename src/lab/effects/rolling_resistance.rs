//! Rolling resistance at particle–particle contacts: a rolling moment M_r ← M_r − k_r·Δθ_b with
//! k_r = k_s·R̃², capped at μ_r·R̃·Fn ([`crate::engine::laws::rolling`]; PFC `rrlinear`; Iwashita &
//! Oda 1998). Stands for grain angularity and binder necks that resist rolling.
//! Signature: higher peak strength and friction angle, more dilation, later peak; small effect on E.
//!
//! Decks: YADE — not mapped (JCFpm has no rolling resistance); LIGGGHTS — `rolling_friction epsd2`
//! is the counterpart (coefficient μ_r); the generated deck does not switch it on and says so.

use super::{DeckSupport, EffectHooks, FitParameter, PhysicalEffect, unknown_parameter};
use crate::engine::laws::{ContactLaw, RollingResistance as RollingLaw};
use crate::error::{Result, check_range};
use serde::{Deserialize, Serialize};

/// Rolling resistance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RollingResistance {
    /// Rolling-resistance coefficient μ_r [-].
    pub coefficient: f64,
}

impl Default for RollingResistance {
    fn default() -> Self {
        Self { coefficient: 0.1 }
    }
}

impl EffectHooks for RollingResistance {
    fn validate(&self) -> Result<()> {
        check_range(
            "rolling_resistance.coefficient",
            self.coefficient,
            0.0,
            true,
            10.0,
            true,
        )?;
        Ok(())
    }

    fn contact_law(&self, law: &mut ContactLaw) {
        law.rolling = Some(RollingLaw {
            coefficient: self.coefficient,
        });
    }
}

impl PhysicalEffect for RollingResistance {
    fn describe(&self) -> String {
        format!("rolling resistance: mu_r = {}", self.coefficient)
    }

    fn explains(&self) -> &'static str {
        "peak strength and friction angle above the model's, with little change in modulus"
    }

    fn parameters(&self) -> Vec<FitParameter> {
        vec![FitParameter {
            name: "coefficient",
            value: self.coefficient,
            lower: 0.005,
            upper: 1.0,
            log_scale: true,
        }]
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        match name {
            "coefficient" => self.coefficient = value,
            _ => {
                return Err(unknown_parameter(
                    "rolling_resistance",
                    name,
                    &["coefficient"],
                ));
            }
        }
        self.validate()
    }

    fn deck_support(&self) -> DeckSupport {
        DeckSupport {
            yade: "not mapped: JCFpm has no rolling resistance",
            liggghts: "not mapped by the generator (counterpart: rolling_friction epsd2 with coefficientRollingFriction = mu_r)",
        }
    }
}

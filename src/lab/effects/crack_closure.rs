//! Crack closure: every contact (also the contact part of a bonded pair, and the particle–wall
//! contacts, where it is the seating of the platens) is soft for its first δ_c = c·R̃ of overlap,
//! with stiffness α·k_n, α·k_s, and linear beyond ([`crate::engine::laws::closure`]): the initial
//! microcracks and partial binder bridges of a weakly cemented rock that close under load before
//! the grain skeleton carries it.
//! Signature in a triaxial series: Young's modulus rising with σ3 (confinement closes the contacts
//! before the axial loading starts), concave-up start of the curve.
//!
//! Decks: YADE — not mapped (JCFpm contacts are linear); LIGGGHTS — not mapped (no bilinear
//! normal law in `pair gran`); the decks keep linear contacts and say so.

use super::{DeckSupport, EffectHooks, FitParameter, PhysicalEffect, unknown_parameter};
use crate::engine::laws::{ContactLaw, ContactStiffness, CrackClosure as Law};
use crate::error::{Result, check_range};
use serde::{Deserialize, Serialize};

/// Crack-closure contacts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrackClosure {
    /// Closure overlap ÷ effective radius, c = δ_c/R̃ [-].
    pub closure_overlap_ratio: f64,
    /// Stiffness of an open contact ÷ a closed one, α [-].
    pub open_stiffness_ratio: f64,
}

impl Default for CrackClosure {
    /// c = 0.002 (about the contact overlap at 3 MPa confinement for E* = 2 GPa: δ/R̃ ≈ σ/E*),
    /// α = 0.2.
    fn default() -> Self {
        Self {
            closure_overlap_ratio: 0.002,
            open_stiffness_ratio: 0.2,
        }
    }
}

impl EffectHooks for CrackClosure {
    fn validate(&self) -> Result<()> {
        check_range(
            "crack_closure.closure_overlap_ratio",
            self.closure_overlap_ratio,
            0.0,
            true,
            0.5,
            true,
        )?;
        check_range(
            "crack_closure.open_stiffness_ratio",
            self.open_stiffness_ratio,
            0.0,
            false,
            1.0,
            true,
        )?;
        Ok(())
    }

    fn contact_law(&self, law: &mut ContactLaw) {
        law.stiffness = ContactStiffness::CrackClosure(Law {
            closure_overlap_ratio: self.closure_overlap_ratio,
            open_stiffness_ratio: self.open_stiffness_ratio,
        });
    }
}

impl PhysicalEffect for CrackClosure {
    fn describe(&self) -> String {
        format!(
            "crack closure: contacts at {} x stiffness for their first {} x R_eff of overlap",
            self.open_stiffness_ratio, self.closure_overlap_ratio
        )
    }

    fn explains(&self) -> &'static str {
        "Young's modulus rising with confinement (initial cracks closing under load)"
    }

    fn parameters(&self) -> Vec<FitParameter> {
        vec![
            FitParameter {
                name: "closure_overlap_ratio",
                value: self.closure_overlap_ratio,
                lower: 1e-4,
                upper: 2e-2,
                log_scale: true,
            },
            FitParameter {
                name: "open_stiffness_ratio",
                value: self.open_stiffness_ratio,
                lower: 0.02,
                upper: 1.0,
                log_scale: true,
            },
        ]
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        match name {
            "closure_overlap_ratio" => self.closure_overlap_ratio = value,
            "open_stiffness_ratio" => self.open_stiffness_ratio = value,
            _ => {
                return Err(unknown_parameter(
                    "crack_closure",
                    name,
                    &["closure_overlap_ratio", "open_stiffness_ratio"],
                ));
            }
        }
        self.validate()
    }

    fn deck_support(&self) -> DeckSupport {
        DeckSupport {
            yade: "not mapped: the JCFpm deck keeps linear contacts",
            liggghts: "not mapped: the deck keeps hooke/stiffness (pair gran has no bilinear normal law)",
        }
    }
}

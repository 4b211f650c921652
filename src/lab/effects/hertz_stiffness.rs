//! Pressure-dependent contact stiffness: the linear contact of every pair (also the linear part of
//! a bonded pair) becomes Hertz–Mindlin, Fn = (2G√(2R̃)/(3(1−ν)))·δ^{3/2}, k_s ∝ Fn^{1/3}
//! ([`crate::engine::laws::hertz`]; PFC `hertz` model; Mindlin & Deresiewicz 1953). The contact's
//! E* and κ* are then unused (the time step still starts from them for particles with no contact).
//! Signature in a triaxial series: Young's modulus rising with σ3, concave-up start of the curve.
//!
//! Decks: YADE — not mapped (JCFpm is linear; YADE has `Law2_ScGeom_MindlinPhys_Mindlin` but not
//! with JCFpm bonds); LIGGGHTS — `pair gran model hertz` would map it, the generated deck keeps
//! `hooke/stiffness` and says so.

use super::{DeckSupport, EffectHooks, FitParameter, PhysicalEffect, unknown_parameter};
use crate::engine::laws::{ContactLaw, ContactStiffness, HertzMindlin};
use crate::error::{Result, check_range};
use serde::{Deserialize, Serialize};

/// Hertz–Mindlin contacts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HertzStiffness {
    /// Grain shear modulus G [GPa].
    pub shear_modulus_gpa: f64,
    /// Grain Poisson's ratio ν [-].
    pub poisson_ratio: f64,
}

impl Default for HertzStiffness {
    /// G = 10 GPa, ν = 0.25: at 3 MPa confinement about the stiffness of the paper's baseline
    /// linear contact (E* = 1 GPa) for 0.75 mm grains.
    fn default() -> Self {
        Self {
            shear_modulus_gpa: 10.0,
            poisson_ratio: 0.25,
        }
    }
}

impl EffectHooks for HertzStiffness {
    fn validate(&self) -> Result<()> {
        let inf = f64::INFINITY;
        check_range(
            "hertz_stiffness.shear_modulus_gpa",
            self.shear_modulus_gpa,
            0.0,
            false,
            inf,
            false,
        )?;
        check_range(
            "hertz_stiffness.poisson_ratio",
            self.poisson_ratio,
            0.0,
            true,
            0.5,
            false,
        )?;
        Ok(())
    }

    fn contact_law(&self, law: &mut ContactLaw) {
        law.stiffness = ContactStiffness::HertzMindlin(HertzMindlin {
            shear_modulus_pa: self.shear_modulus_gpa * 1e9,
            poisson_ratio: self.poisson_ratio,
        });
    }
}

impl PhysicalEffect for HertzStiffness {
    fn describe(&self) -> String {
        format!(
            "Hertz-Mindlin contacts: G = {} GPa, nu = {}",
            self.shear_modulus_gpa, self.poisson_ratio
        )
    }

    fn explains(&self) -> &'static str {
        "Young's modulus rising with confinement (pressure-dependent contact stiffness)"
    }

    fn parameters(&self) -> Vec<FitParameter> {
        vec![FitParameter {
            name: "shear_modulus_gpa",
            value: self.shear_modulus_gpa,
            lower: 1.0,
            upper: 60.0,
            log_scale: true,
        }]
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        match name {
            "shear_modulus_gpa" => self.shear_modulus_gpa = value,
            "poisson_ratio" => self.poisson_ratio = value,
            _ => {
                return Err(unknown_parameter(
                    "hertz_stiffness",
                    name,
                    &["shear_modulus_gpa", "poisson_ratio"],
                ));
            }
        }
        self.validate()
    }

    fn deck_support(&self) -> DeckSupport {
        DeckSupport {
            yade: "not mapped: the JCFpm deck keeps linear contacts",
            liggghts: "not mapped: the deck keeps hooke/stiffness (LIGGGHTS' hertz model would be the counterpart)",
        }
    }
}

//! Stress stiffening: every grain junction — the contact of each pair, the parallel bond in
//! compression and the particle–wall contacts — stiffens with the compressive stress it carries,
//! k = k_b·((σ_s + σ)/(σ_s + σ_m))^n ([`crate::engine::laws::stress_stiffening`], after Janbu's
//! modulus law E ∝ σ3^n). The configured moduli (E*, Ē*) are those of a junction at the matched
//! stress σ_m, so switching the effect on keeps the model's stiffness near that stress.
//! The porous binder bridges of a weakly cemented rock compact as they are loaded. Unlike
//! Hertz–Mindlin contacts (n = 1/3, bonds linear), the bonds that carry most of the load stiffen
//! too, and n is free.
//! Signature in a triaxial series: Young's modulus rising with σ3 as a power of the mean stress,
//! concave-up start of the curve; peaks and friction angle little changed (strengths are stresses).
//!
//! Fit parameters: the exponent first (the one the diagnosis fits beside the base), then σ_s.
//! σ_m only rescales the stiffness, which the base moduli already fit. σ_s does not: between two
//! junction stresses σa < σb the stiffness grows by ((σ_s + σb)/(σ_s + σa))^n, the full power law
//! (σb/σa)^n only for σ_s ≪ σa. So with n at the top of its range a lower σ_s still raises the
//! growth of E with σ3, up to where σ_s no longer matters (the GPM at full size, one packing,
//! n = 0.9: E(9)/E(3) 1.82 at σ_s = 1 MPa, 1.91 at 0.25 and at 0.05 MPa, with ν at 3 MPa
//! 0.24 → 0.28, presumably as the lightly loaded lateral junctions soften most). Its range,
//! 0.02–5 MPa (log scale), runs from a fifth of the genesis' locked-in stress of 0.1 MPa to below
//! the junction stresses of a confined test.
//!
//! Decks: YADE — not mapped (JCFpm contacts and bonds are linear); LIGGGHTS — not mapped (no
//! stress-dependent bond in the deck); the decks keep linear junctions and say so.

use super::{DeckSupport, EffectHooks, FitParameter, PhysicalEffect, unknown_parameter};
use crate::engine::laws::{ContactLaw, ContactStiffness, StressStiffening as Law};
use crate::error::{Result, check_range};
use serde::{Deserialize, Serialize};

/// Stress-stiffening junctions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StressStiffening {
    /// Exponent n [-] of the stiffness–stress law.
    pub exponent: f64,
    /// Seating stress σ_s [MPa]: where the stiffening sets in.
    pub seating_stress_mpa: f64,
    /// Matched stress σ_m [MPa]: where a junction has the configured stiffness.
    pub matched_stress_mpa: f64,
}

impl Default for StressStiffening {
    /// n = 0.5 (Janbu's exponent of a medium sand), σ_s = 1 MPa (below the junction stresses
    /// of a test at σ3 ≥ 1 MPa), σ_m = 10 MPa (about the junction stress of a test at
    /// σ3 = 6 MPa near half its peak).
    fn default() -> Self {
        Self {
            exponent: 0.5,
            seating_stress_mpa: 1.0,
            matched_stress_mpa: 10.0,
        }
    }
}

const NAMES: [&str; 3] = ["exponent", "seating_stress_mpa", "matched_stress_mpa"];

impl EffectHooks for StressStiffening {
    fn validate(&self) -> Result<()> {
        let field = |name: &str| format!("stress_stiffening.{name}");
        check_range(&field(NAMES[0]), self.exponent, 0.0, true, 0.95, true)?;
        check_range(
            &field(NAMES[1]),
            self.seating_stress_mpa,
            0.0,
            false,
            1e3,
            true,
        )?;
        check_range(
            &field(NAMES[2]),
            self.matched_stress_mpa,
            0.0,
            true,
            1e3,
            true,
        )?;
        Ok(())
    }

    fn contact_law(&self, law: &mut ContactLaw) {
        law.stiffness = ContactStiffness::StressStiffening(Law::new(
            self.seating_stress_mpa * 1e6,
            self.matched_stress_mpa * 1e6,
            self.exponent,
        ));
    }
}

impl PhysicalEffect for StressStiffening {
    fn describe(&self) -> String {
        format!(
            "stress-stiffening junctions: k ~ (sigma_s + sigma)^{}, sigma_s = {} MPa, base stiffness at {} MPa",
            self.exponent, self.seating_stress_mpa, self.matched_stress_mpa
        )
    }

    fn explains(&self) -> &'static str {
        "Young's modulus rising with confinement (contacts and cement stiffening with stress)"
    }

    fn parameters(&self) -> Vec<FitParameter> {
        vec![
            FitParameter {
                name: "exponent",
                value: self.exponent,
                lower: 0.05,
                upper: 0.9,
                log_scale: false,
            },
            FitParameter {
                name: "seating_stress_mpa",
                value: self.seating_stress_mpa,
                lower: 0.02,
                upper: 5.0,
                log_scale: true,
            },
        ]
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        match name {
            "exponent" => self.exponent = value,
            "seating_stress_mpa" => self.seating_stress_mpa = value,
            "matched_stress_mpa" => self.matched_stress_mpa = value,
            _ => return Err(unknown_parameter("stress_stiffening", name, &NAMES)),
        }
        self.validate()
    }

    fn deck_support(&self) -> DeckSupport {
        DeckSupport {
            yade: "not mapped: the JCFpm deck keeps linear contacts and bonds",
            liggghts: "not mapped: the deck keeps hooke/stiffness and linear bonds",
        }
    }
}

//! Bond-strength heterogeneity: each bond's tensile strength σ̄c and cohesion c̄ are multiplied by
//! one seeded factor X with mean 1 (the same X for both, so a weak neck is weak in tension and in
//! shear), drawn per pair from
//! - `normal`: X = max(1 + cov·Z, 0.05), Z standard normal (PFC's `pb_ten_sd`/`pb_coh_sd` practice,
//!   Potyondy & Cundall 2004 §3), or
//! - `weibull`: X = λ·(−ln U)^{1/m} with λ = 1/Γ(1 + 1/m) so E[X] = 1 (Weibull modulus m; a
//!   weakest-link neck strength), U uniform per pair ([`super::pair_uniform`]).
//!
//! Signature: cracking starts earlier, the pre-peak curve bends sooner, the peak is lower, and
//! more of the cracks are tensile; the modulus barely changes.
//!
//! Decks: exact in YADE (per-contact FnMax, FsMax come from rockdem's installed bonds); LIGGGHTS has
//! no bonds.

use super::{
    BondSite, DeckSupport, EffectHooks, FitParameter, PhysicalEffect, pair_normal, pair_uniform,
    unknown_parameter,
};
use crate::engine::assign::BondParams;
use crate::error::{Result, check_range};
use serde::{Deserialize, Serialize};

/// Scatter distribution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StrengthDistribution {
    /// Truncated normal with coefficient of variation `cov`.
    #[default]
    Normal,
    /// Weibull with modulus `weibull_modulus`.
    Weibull,
}

/// Per-bond strength scatter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrengthScatter {
    /// Distribution of the strength factor.
    pub distribution: StrengthDistribution,
    /// Coefficient of variation of the normal factor [-].
    pub cov: f64,
    /// Weibull modulus m [-] (larger = less scatter; CoV ≈ 1.2/m).
    pub weibull_modulus: f64,
    /// Seed of the draw.
    pub seed: u64,
}

impl Default for StrengthScatter {
    fn default() -> Self {
        Self {
            distribution: StrengthDistribution::Normal,
            cov: 0.3,
            weibull_modulus: 4.0,
            seed: 1,
        }
    }
}

/// Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; relative error < 1e-13).
pub fn gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (x + k as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

impl StrengthScatter {
    /// The strength factor of the pair (i, j).
    pub fn factor(&self, i: u32, j: u32) -> f64 {
        match self.distribution {
            StrengthDistribution::Normal => {
                (1.0 + self.cov * pair_normal(self.seed, i, j)).max(0.05)
            }
            StrengthDistribution::Weibull => {
                let m = self.weibull_modulus;
                let lambda = 1.0 / gamma(1.0 + 1.0 / m);
                let u = pair_uniform(self.seed, 0, i, j);
                lambda * (-u.ln()).powf(1.0 / m)
            }
        }
    }
}

impl EffectHooks for StrengthScatter {
    fn validate(&self) -> Result<()> {
        check_range("strength_scatter.cov", self.cov, 0.0, true, 2.0, true)?;
        check_range(
            "strength_scatter.weibull_modulus",
            self.weibull_modulus,
            0.5,
            true,
            100.0,
            true,
        )?;
        Ok(())
    }

    fn assign_bond(&self, site: &BondSite, params: &mut BondParams) -> bool {
        let x = self.factor(site.i, site.j);
        params.tensile_strength *= x;
        params.cohesion *= x;
        true
    }
}

impl PhysicalEffect for StrengthScatter {
    fn describe(&self) -> String {
        match self.distribution {
            StrengthDistribution::Normal => format!(
                "bond-strength scatter: normal, CoV {} (seed {})",
                self.cov, self.seed
            ),
            StrengthDistribution::Weibull => format!(
                "bond-strength scatter: Weibull, modulus {} (seed {})",
                self.weibull_modulus, self.seed
            ),
        }
    }

    fn explains(&self) -> &'static str {
        "early cracking, pre-peak softening and a lower peak at an unchanged modulus (strength heterogeneity)"
    }

    fn parameters(&self) -> Vec<FitParameter> {
        match self.distribution {
            StrengthDistribution::Normal => vec![FitParameter {
                name: "cov",
                value: self.cov,
                lower: 0.0,
                upper: 1.0,
                log_scale: false,
            }],
            StrengthDistribution::Weibull => vec![FitParameter {
                name: "weibull_modulus",
                value: self.weibull_modulus,
                lower: 1.0,
                upper: 30.0,
                log_scale: true,
            }],
        }
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        match name {
            "cov" => self.cov = value,
            "weibull_modulus" => self.weibull_modulus = value,
            _ => {
                return Err(unknown_parameter(
                    "strength_scatter",
                    name,
                    &["cov", "weibull_modulus"],
                ));
            }
        }
        self.validate()
    }

    fn deck_support(&self) -> DeckSupport {
        DeckSupport {
            yade: "exact: per-contact FnMax and FsMax from rockdem's installed bonds",
            liggghts: "not applicable: LIGGGHTS-PUBLIC has no bonds",
        }
    }
}

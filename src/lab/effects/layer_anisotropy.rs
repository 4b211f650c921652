//! Print-layer anisotropy: a binder-jetted specimen is built in layers of thickness t (0.1 mm by
//! default) normal to n (default the specimen axis z, i.e. layers parallel to the platens). Bonds whose
//! two particle centres lie in different layers — bonds that cross an inter-layer plane
//! x·n = offset + k·t — get their strengths σ̄c, c̄ multiplied by `strength_factor` and their
//! stiffnesses by `stiffness_factor`.
//! Signature: strength (and with `stiffness_factor` < 1 modulus) lower than the isotropic model,
//! dependent on the loading direction relative to n; more tensile cracks along the layers.
//!
//! Source: rockdem's own formulation (no published PFC model is followed); the 0.1 mm default is
//! a typical binder-jetting layer thickness, not a number from the seed paper.
//!
//! Decks: exact in YADE (per-contact kn, ks, FnMax, FsMax from rockdem's installed bonds);
//! LIGGGHTS has no bonds.

use super::{BondSite, DeckSupport, EffectHooks, FitParameter, PhysicalEffect, unknown_parameter};
use crate::engine::V3;
use crate::engine::assign::BondParams;
use crate::error::{Result, check_range, invalid};
use serde::{Deserialize, Serialize};

/// Weak inter-layer bonds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LayerAnisotropy {
    /// Layer thickness t [mm].
    pub layer_thickness_mm: f64,
    /// Layer normal n (any length, normalised) [-].
    pub layer_normal: [f64; 3],
    /// Position of one inter-layer plane along n [mm].
    pub offset_mm: f64,
    /// Strength factor for bonds crossing a plane [-], in (0, 1].
    pub strength_factor: f64,
    /// Stiffness factor for bonds crossing a plane [-], in (0, 1].
    pub stiffness_factor: f64,
}

impl Default for LayerAnisotropy {
    fn default() -> Self {
        Self {
            layer_thickness_mm: 0.1,
            layer_normal: [0.0, 0.0, 1.0],
            offset_mm: 0.0,
            strength_factor: 0.7,
            stiffness_factor: 1.0,
        }
    }
}

impl LayerAnisotropy {
    fn normal(&self) -> V3 {
        V3::from(self.layer_normal).normalize()
    }

    /// Layer index of a point [m].
    fn layer(&self, n: &V3, x: &V3) -> f64 {
        ((x.dot(n) * 1e3 - self.offset_mm) / self.layer_thickness_mm).floor()
    }

    /// True when the bond between centres `xi`, `xj` [m] crosses an inter-layer plane.
    pub fn crosses(&self, xi: &V3, xj: &V3) -> bool {
        let n = self.normal();
        self.layer(&n, xi) != self.layer(&n, xj)
    }
}

impl EffectHooks for LayerAnisotropy {
    fn validate(&self) -> Result<()> {
        let inf = f64::INFINITY;
        check_range(
            "layer_anisotropy.layer_thickness_mm",
            self.layer_thickness_mm,
            0.0,
            false,
            inf,
            false,
        )?;
        let len = V3::from(self.layer_normal).norm();
        if !(len.is_finite() && len > 0.0) {
            return Err(invalid(
                "layer_anisotropy.layer_normal",
                format!("{:?}", self.layer_normal),
                "a finite non-zero vector",
            ));
        }
        check_range(
            "layer_anisotropy.offset_mm",
            self.offset_mm,
            -inf,
            false,
            inf,
            false,
        )?;
        check_range(
            "layer_anisotropy.strength_factor",
            self.strength_factor,
            0.0,
            false,
            1.0,
            true,
        )?;
        check_range(
            "layer_anisotropy.stiffness_factor",
            self.stiffness_factor,
            0.0,
            false,
            1.0,
            true,
        )?;
        Ok(())
    }

    fn assign_bond(&self, site: &BondSite, params: &mut BondParams) -> bool {
        if self.crosses(&site.position_i, &site.position_j) {
            params.tensile_strength *= self.strength_factor;
            params.cohesion *= self.strength_factor;
            let k = self.stiffness_factor;
            params.kn_area *= k;
            params.ks_area *= k;
            params.kn_inertia *= k;
            params.ks_polar *= k;
        }
        true
    }
}

impl PhysicalEffect for LayerAnisotropy {
    fn describe(&self) -> String {
        format!(
            "print layers: t = {} mm, normal {:?}, bonds across layers x{} strength, x{} stiffness",
            self.layer_thickness_mm, self.layer_normal, self.strength_factor, self.stiffness_factor
        )
    }

    fn explains(&self) -> &'static str {
        "strength below the isotropic model's (weak inter-layer bonds)"
    }

    fn parameters(&self) -> Vec<FitParameter> {
        vec![FitParameter {
            name: "strength_factor",
            value: self.strength_factor,
            lower: 0.1,
            upper: 1.0,
            log_scale: false,
        }]
    }

    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        match name {
            "strength_factor" => self.strength_factor = value,
            "stiffness_factor" => self.stiffness_factor = value,
            "layer_thickness_mm" => self.layer_thickness_mm = value,
            _ => {
                return Err(unknown_parameter(
                    "layer_anisotropy",
                    name,
                    &["strength_factor", "stiffness_factor", "layer_thickness_mm"],
                ));
            }
        }
        self.validate()
    }

    fn deck_support(&self) -> DeckSupport {
        DeckSupport {
            yade: "exact: per-contact kn, ks, FnMax, FsMax from rockdem's installed bonds",
            liggghts: "not applicable: LIGGGHTS-PUBLIC has no bonds",
        }
    }
}

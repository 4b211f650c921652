//! Specimen genesis settings as written in a config file (units in every name), their validation,
//! and the particle count they imply.
//!
//! Particle count N = round((1 − n₀)·V / v̄) [-], with V = π(D·s/2)²·H·s the scaled vessel volume
//! [mm³] (D, H the vessel size [mm], s the scale factor), n₀ the target porosity and v̄ the mean
//! sphere volume of the size distribution [mm³] (PFC material genesis, Potyondy & Cundall 2004,
//! IJRMMS 41:1329, §3.1).

use super::psd::Psd;
use crate::error::{Error, Result, check_range, invalid};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Largest particle count accepted.
const MAX_PARTICLES: usize = 5_000_000;
/// Smallest vessel size in largest-particle diameters.
const MIN_DIAMETERS_ACROSS: f64 = 3.0;

/// Which of the paper's two specimen models to build.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum SpecimenKind {
    /// Graded particle model: radii from [`SpecimenConfig::psd`].
    #[default]
    Gpm,
    /// Homogeneous particle model: every radius equals [`SpecimenConfig::hpm_radius_mm`].
    Hpm,
}

/// Specimen genesis settings, as written in a config file (units in every name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpecimenConfig {
    /// `"gpm"` (graded, radii from `psd`) or `"hpm"` (homogeneous, radius `hpm_radius_mm`).
    pub kind: SpecimenKind,
    /// Vessel diameter before scaling [mm] (paper: 25).
    pub diameter_mm: f64,
    /// Vessel height before scaling [mm] (paper: 50).
    pub height_mm: f64,
    /// Geometric scale factor [-]: diameter and height are multiplied by it, particle sizes are not
    /// (so the particle count scales with scale³). 1 = the paper's specimen; ~0.4 for fast tests.
    pub scale: f64,
    /// Size distribution of the GPM (default: see [`Psd::default`], an assumption).
    pub psd: Psd,
    /// Radius of every HPM particle [mm] (paper: 0.75, the GPM's mean radius).
    pub hpm_radius_mm: f64,
    /// Target porosity n₀ [-], in [0.26, 0.70]: sets the particle count. Assumption: 0.40, the
    /// porosity of the speed-yardstick packing (solid fraction 0.60); the paper does not give one.
    /// The porosity reached is the packing's own (≈ 0.38 at full size, see the module docs) and is
    /// reported in [`Specimen::porosity`](super::Specimen::porosity).
    pub target_porosity: f64,
    /// Isotropic locked-in stress σ₀ applied by the servo walls at the end of genesis [MPa].
    /// Default 0.1 MPa (PFC practice: ~1 % of the UCS, low enough not to affect strength).
    pub locked_in_stress_mpa: f64,
    /// Remove floaters (particles with fewer than `min_contacts_floater` bonded neighbours).
    pub remove_floaters: bool,
    /// Floater threshold [-] (PFC: fewer than 3 contacts). At most 12.
    pub min_contacts_floater: usize,
    /// Bond installation gap g [mm]: pairs with surface gap d − (R₁+R₂) ≤ g are bonded (PFC
    /// `contact method bond gap`). Default 0.0375 mm = 0.05 × the mean radius (an assumption; the
    /// paper gives none): every contact (overlap ~10⁻⁴ R at 0.1 MPa) plus the near-contacts a
    /// frictionless packing leaves open by a hair, where a binder bridge would form. Measured on the
    /// full-size GPM: 5.2 contacts per particle (g = 0) → 6.5 bonds per particle (g = 0.0375 mm),
    /// 7.1 at 0.075 mm, 8.0 at 0.15 mm; HPM 5.4 → 6.7. At most the smallest radius.
    pub bond_gap_mm: f64,
    /// Random seed (placement and radii); same seed and config → bit-identical specimen.
    pub seed: u64,
    /// Contact modulus E* the packing is made with [GPa]: genesis installs the locked-in stress
    /// at this stiffness, which sets the contact overlaps and, through the dynamics of genesis,
    /// the whole packing. Absent (the default): the material's `contact_modulus_gpa`. A
    /// calibration writes its start model's modulus here, so that the model it writes runs on
    /// the packings it was fitted on; the locked-in stress under the fitted material is then
    /// σ₀ · E*_material / E*_genesis.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub genesis_modulus_gpa: Option<f64>,
}

impl Default for SpecimenConfig {
    fn default() -> Self {
        Self {
            kind: SpecimenKind::Gpm,
            diameter_mm: 25.0,
            height_mm: 50.0,
            scale: 1.0,
            psd: Psd::default(),
            hpm_radius_mm: 0.75,
            target_porosity: 0.40,
            locked_in_stress_mpa: 0.1,
            remove_floaters: true,
            min_contacts_floater: 3,
            bond_gap_mm: 0.0375,
            seed: 1,
            genesis_modulus_gpa: None,
        }
    }
}

/// Largest locked-in stress genesis accepts, as a fraction of the contact modulus E*: at 1 % of
/// E* the largest contact overlap of a full-size GPM packing reaches 22.5 % of the smaller radius
/// (at 0.1 %, 4.9 %), close to the 25 % that [`crate::lab::specimen_check`] refuses as implausible.
pub const MAX_LOCKED_IN_FRACTION_OF_MODULUS: f64 = 0.002;

/// The locked-in stress must stay below [`MAX_LOCKED_IN_FRACTION_OF_MODULUS`] of E* [Pa].
pub fn check_locked_in_stress(cfg: &SpecimenConfig, contact_modulus_pa: f64) -> Result<()> {
    let limit_mpa =
        MAX_LOCKED_IN_FRACTION_OF_MODULUS * cfg.genesis_modulus_pa(contact_modulus_pa) * 1e-6;
    if cfg.locked_in_stress_mpa > limit_mpa {
        return Err(invalid(
            "specimen.locked_in_stress_mpa",
            cfg.locked_in_stress_mpa,
            &format!(
                "at most 0.2 % of the genesis contact modulus (specimen.genesis_modulus_gpa, else \
                 material.contact_modulus_gpa; {limit_mpa} MPa here): above it the \
                 packing is pressed so hard that contact overlaps approach a quarter of a radius"
            ),
        ));
    }
    Ok(())
}

impl SpecimenConfig {
    /// Parse a TOML table (unknown keys are rejected by name) and validate it.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let cfg: SpecimenConfig = toml::from_str(text).map_err(|e| Error::Config {
            path: "<specimen>".into(),
            message: e.to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Contact modulus E* of genesis [Pa]: `genesis_modulus_gpa` when set, else the material's
    /// `contact_modulus_pa`.
    pub fn genesis_modulus_pa(&self, contact_modulus_pa: f64) -> f64 {
        self.genesis_modulus_gpa
            .map_or(contact_modulus_pa, |g| g * 1e9)
    }

    /// Vessel diameter after scaling [m].
    pub fn vessel_diameter_m(&self) -> f64 {
        self.diameter_mm * self.scale * 1e-3
    }

    /// Vessel height after scaling [m].
    pub fn vessel_height_m(&self) -> f64 {
        self.height_mm * self.scale * 1e-3
    }

    /// Number-mean radius of the particles to draw [mm].
    pub fn mean_radius_mm(&self) -> f64 {
        match self.kind {
            SpecimenKind::Gpm => self.psd.number_mean_radius_mm(),
            SpecimenKind::Hpm => self.hpm_radius_mm,
        }
    }

    /// (smallest, largest) radius [mm].
    pub fn radius_range_mm(&self) -> (f64, f64) {
        match self.kind {
            SpecimenKind::Gpm => (self.psd.min_radius_mm(), self.psd.max_radius_mm()),
            SpecimenKind::Hpm => (self.hpm_radius_mm, self.hpm_radius_mm),
        }
    }

    /// Mean sphere volume [mm³].
    pub fn mean_sphere_volume_mm3(&self) -> f64 {
        match self.kind {
            SpecimenKind::Gpm => self.psd.mean_sphere_volume_mm3(),
            SpecimenKind::Hpm => 4.0 / 3.0 * PI * self.hpm_radius_mm.powi(3),
        }
    }

    /// `n` radii [m], largest first (the order of the random addition): stratified samples of the
    /// PSD for the GPM ([`Psd::sample_radii_mm`]), all equal for the HPM.
    pub(super) fn draw_radii_m(&self, n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let mut radii: Vec<f64> = match self.kind {
            SpecimenKind::Gpm => self.psd.sample_radii_mm(n, rng),
            SpecimenKind::Hpm => vec![self.hpm_radius_mm; n],
        }
        .into_iter()
        .map(|r| r * 1e-3)
        .collect();
        radii.reverse();
        radii
    }

    /// Particle count N = round((1 − n₀)·V/v̄) (before floater removal).
    pub fn particle_count(&self) -> usize {
        let v = PI * 0.25 * (self.diameter_mm * self.scale).powi(2) * self.height_mm * self.scale;
        ((1.0 - self.target_porosity) * v / self.mean_sphere_volume_mm3()).round() as usize
    }

    /// Check every field; errors name the field, its value, the allowed range and what to change.
    pub fn validate(&self) -> Result<()> {
        check_range(
            "specimen.diameter_mm",
            self.diameter_mm,
            0.0,
            false,
            1000.0,
            true,
        )?;
        check_range(
            "specimen.height_mm",
            self.height_mm,
            0.0,
            false,
            2000.0,
            true,
        )?;
        check_range("specimen.scale", self.scale, 0.0, false, 4.0, true)?;
        if let Some(g) = self.genesis_modulus_gpa {
            check_range("specimen.genesis_modulus_gpa", g, 0.0, false, 1000.0, true)?;
        }
        self.psd.validate()?;
        check_range("hpm_radius_mm", self.hpm_radius_mm, 0.0, false, 100.0, true)?;
        let n0 = self.target_porosity;
        if !(n0.is_finite() && (0.26..=0.70).contains(&n0)) {
            return Err(invalid(
                "target_porosity",
                n0,
                "[0.26, 0.70]: a random sphere packing cannot be denser than the densest packing of \
                 spheres (porosity 0.26) nor stay a connected solid above ~0.70; set target_porosity \
                 in that range (0.40 is typical)",
            ));
        }
        check_range(
            "specimen.locked_in_stress_mpa",
            self.locked_in_stress_mpa,
            0.0,
            false,
            100.0,
            true,
        )?;
        if self.min_contacts_floater > 12 {
            return Err(invalid(
                "min_contacts_floater",
                self.min_contacts_floater,
                "0 to 12 (PFC uses 3)",
            ));
        }
        let (r_min, r_max) = self.radius_range_mm();
        check_range("bond_gap_mm", self.bond_gap_mm, 0.0, true, r_min, true).map_err(|_| {
            invalid(
                "bond_gap_mm",
                self.bond_gap_mm,
                &format!("[0, {r_min}] mm (at most the smallest particle radius)"),
            )
        })?;
        let dmax = 2.0 * r_max;
        for (field, size) in [
            ("diameter_mm", self.diameter_mm * self.scale),
            ("height_mm", self.height_mm * self.scale),
        ] {
            if size < MIN_DIAMETERS_ACROSS * dmax {
                return Err(invalid(
                    field,
                    format!("{} (× scale {} = {size} mm)", size / self.scale, self.scale),
                    &format!(
                        "a scaled size of at least {MIN_DIAMETERS_ACROSS} largest particle diameters \
                         ({} mm); raise {field} or scale, or use smaller particles (psd / hpm_radius_mm)",
                        MIN_DIAMETERS_ACROSS * dmax
                    ),
                ));
            }
        }
        let n = self.particle_count();
        if n > MAX_PARTICLES {
            return Err(invalid(
                "scale",
                self.scale,
                &format!(
                    "a specimen of at most {MAX_PARTICLES} particles (this one needs {n}); lower scale \
                     or the vessel size"
                ),
            ));
        }
        Ok(())
    }
}

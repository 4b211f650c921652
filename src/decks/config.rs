//! The `[crossval]` table of a study config: which engines run, at which confining stress, with
//! which deck options and time-step factor, and the per-metric tolerances of every comparison
//! (`[crossval.tolerance.yade]`, `[crossval.tolerance.liggghts]`), plus the reader that splits a
//! config file into its [`RunConfig`] and this table.
//!
//! **Default tolerances** (relative to rockdem unless marked absolute):
//! - YADE JCFpm: E50 ±5 %, judged on the **secant** E50 (the per-contact mapping makes every
//!   pre-failure normal stiffness equal to rockdem's, so a 5 % band leaves room only for the
//!   documented differences: sliding-friction share, polygonal sleeve, damping variant; the secant
//!   because the tangent at 50 % of a bonded curve of a few hundred spheres follows stick-slip
//!   events: a last-bit change of the contact stiffness moved rockdem's tangent E50 on the scale-0.5
//!   specimen from −4.3 % to −7.3 % of YADE's while the secant stayed at −3.9 %/−3.3 %; the tangent
//!   is reported), peak ±10 % (strength is mapped exactly only for β̄ = 0 and
//!   depends on the post-failure laws), tensile-crack fraction ±0.10 absolute (a fraction, and a few
//!   tens of cracks on a reduced specimen);
//! - LIGGGHTS: peak ±10 %, tangent E50 ±10 % (an unbonded granular curve is strongly non-linear, so its E50
//!   is sensitive to the peak and to the damping type; stiffnesses are per size class).

use super::{LiggghtsOptions, YadeOptions};
use crate::error::{Context, Result};
use crate::lab::study::RunConfig;
use crate::{bail, err};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// An engine that crossval can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EngineName {
    /// rockdem itself.
    Rockdem,
    /// YADE (JCFpm).
    Yade,
    /// LIGGGHTS-PUBLIC.
    Liggghts,
}

/// Which Young's modulus a comparison judges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ModulusDefinition {
    /// Tangent at 50 % of peak.
    #[default]
    Tangent50,
    /// Secant from the start of loading to 50 % of peak.
    Secant50,
}

/// Per-metric tolerances of one comparison. `None` = reported, not judged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tolerance {
    /// Young's modulus ([`Tolerance::youngs_modulus`]), relative.
    pub youngs_modulus_rel: Option<f64>,
    /// Which modulus is judged (the other is reported); `None` in a config = the engine's default.
    pub youngs_modulus: Option<ModulusDefinition>,
    /// Peak deviatoric stress, relative.
    pub peak_rel: Option<f64>,
    /// Tensile share of cracks, absolute.
    pub tensile_fraction_abs: Option<f64>,
    /// Axial strain at peak, relative.
    pub strain_at_peak_rel: Option<f64>,
    /// Poisson's ratio, absolute.
    pub poisson_abs: Option<f64>,
    /// Total crack count, relative.
    pub crack_count_rel: Option<f64>,
}

impl Tolerance {
    fn none() -> Self {
        Self {
            youngs_modulus_rel: None,
            youngs_modulus: None,
            peak_rel: None,
            tensile_fraction_abs: None,
            strain_at_peak_rel: None,
            poisson_abs: None,
            crack_count_rel: None,
        }
    }

    /// YADE default: E 5 %, peak 10 %, tensile fraction 0.10.
    pub fn yade_default() -> Self {
        Self {
            youngs_modulus_rel: Some(0.05),
            youngs_modulus: Some(ModulusDefinition::Secant50),
            peak_rel: Some(0.10),
            tensile_fraction_abs: Some(0.10),
            ..Self::none()
        }
    }

    /// LIGGGHTS default: peak and E 10 %.
    pub fn liggghts_default() -> Self {
        Self {
            youngs_modulus_rel: Some(0.10),
            youngs_modulus: Some(ModulusDefinition::Tangent50),
            peak_rel: Some(0.10),
            ..Self::none()
        }
    }
}

impl Default for Tolerance {
    fn default() -> Self {
        Self::none()
    }
}

/// Tolerances per comparison (`[crossval.tolerance.yade]`, `[crossval.tolerance.liggghts]`). A
/// metric left out keeps the engine's default; `nan` makes it informational (reported, not judged).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawTolerances")]
pub struct Tolerances {
    /// YADE vs rockdem (bonded).
    pub yade: Tolerance,
    /// LIGGGHTS vs rockdem (unbonded).
    pub liggghts: Tolerance,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            yade: Tolerance::yade_default(),
            liggghts: Tolerance::liggghts_default(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTolerances {
    #[serde(default)]
    yade: Option<Tolerance>,
    #[serde(default)]
    liggghts: Option<Tolerance>,
}

impl Tolerance {
    fn merged_over(&self, base: &Tolerance) -> std::result::Result<Tolerance, String> {
        let pick = |name: &str, given: Option<f64>, default: Option<f64>| match given {
            None => Ok(default),
            Some(v) if v.is_nan() => Ok(None),
            Some(v) if v >= 0.0 => Ok(Some(v)),
            Some(v) => Err(format!(
                "tolerance {name} must be >= 0 (or nan for informational), got {v}"
            )),
        };
        Ok(Tolerance {
            youngs_modulus_rel: pick(
                "youngs_modulus_rel",
                self.youngs_modulus_rel,
                base.youngs_modulus_rel,
            )?,
            youngs_modulus: self.youngs_modulus.or(base.youngs_modulus),
            peak_rel: pick("peak_rel", self.peak_rel, base.peak_rel)?,
            tensile_fraction_abs: pick(
                "tensile_fraction_abs",
                self.tensile_fraction_abs,
                base.tensile_fraction_abs,
            )?,
            strain_at_peak_rel: pick(
                "strain_at_peak_rel",
                self.strain_at_peak_rel,
                base.strain_at_peak_rel,
            )?,
            poisson_abs: pick("poisson_abs", self.poisson_abs, base.poisson_abs)?,
            crack_count_rel: pick(
                "crack_count_rel",
                self.crack_count_rel,
                base.crack_count_rel,
            )?,
        })
    }
}

impl TryFrom<RawTolerances> for Tolerances {
    type Error = String;
    fn try_from(r: RawTolerances) -> std::result::Result<Self, String> {
        let d = Tolerances::default();
        Ok(Tolerances {
            yade: match r.yade {
                Some(t) => t.merged_over(&d.yade)?,
                None => d.yade,
            },
            liggghts: match r.liggghts {
                Some(t) => t.merged_over(&d.liggghts)?,
                None => d.liggghts,
            },
        })
    }
}

/// The `[crossval]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrossvalConfig {
    /// Confining stress [MPa]; default: the first of `test.confining_mpa`.
    pub sigma3_mpa: Option<f64>,
    /// Engines to run when `--engines` is not given.
    pub engines: Vec<EngineName>,
    /// Engine runs at once (0 = all cores).
    pub jobs: usize,
    /// Wall-clock limit per external engine run [s].
    pub timeout_s: f64,
    /// Also run rockdem with `bond_moment_stiffness` flipped next to YADE (diagnostic).
    pub diagnose_bond_moments: bool,
    /// Fixed time step of every engine = rockdem's step at installation × this factor, in (0, 1]
    /// (see [`super::rockdem_reference`]).
    pub timestep_factor: f64,
    /// YADE deck and run options.
    pub yade: YadeOptions,
    /// LIGGGHTS deck and run options.
    pub liggghts: LiggghtsOptions,
    /// Tolerances.
    pub tolerance: Tolerances,
}

impl Default for CrossvalConfig {
    fn default() -> Self {
        Self {
            sigma3_mpa: None,
            engines: vec![EngineName::Rockdem, EngineName::Yade, EngineName::Liggghts],
            jobs: 0,
            timeout_s: 3600.0,
            diagnose_bond_moments: true,
            timestep_factor: 0.8,
            yade: YadeOptions::default(),
            liggghts: LiggghtsOptions::default(),
            tolerance: Tolerances::default(),
        }
    }
}

impl CrossvalConfig {
    /// The confining stress of the comparison [MPa].
    pub fn sigma3(&self, cfg: &RunConfig) -> Result<f64> {
        match self.sigma3_mpa {
            Some(s) => Ok(s),
            None => cfg
                .test
                .confining_mpa
                .first()
                .copied()
                .context("no confining stress: set crossval.sigma3_mpa or test.confining_mpa"),
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.timestep_factor.is_finite()
            && self.timestep_factor > 0.0
            && self.timestep_factor <= 1.0)
        {
            bail!(
                "crossval.timestep_factor must be in (0, 1], got {}",
                self.timestep_factor
            );
        }
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0) {
            bail!("crossval.timeout_s must be > 0, got {}", self.timeout_s);
        }
        self.yade.validate()?;
        self.liggghts.validate()?;
        Ok(())
    }
}

/// Split a config text into the [`RunConfig`] (without `[crossval]`) and the [`CrossvalConfig`].
/// `dir` resolves a relative `specimen_path` (the config file's folder).
pub fn parse_config(text: &str, origin: &str, dir: &Path) -> Result<(RunConfig, CrossvalConfig)> {
    let mut table: toml::Table =
        toml::from_str(text).with_context(|| format!("config {origin}: not valid TOML"))?;
    let xv = match table.remove("crossval") {
        Some(v) => v
            .try_into::<CrossvalConfig>()
            .map_err(|e| err!("config {origin}: [crossval]: {e}"))?,
        None => CrossvalConfig::default(),
    };
    let rest = toml::to_string(&table).context("re-serialising the config")?;
    let mut cfg = RunConfig::from_toml(&rest, origin)?;
    if let Some(p) = &cfg.specimen_path
        && p.is_relative()
    {
        cfg.specimen_path = Some(dir.join(p));
    }
    xv.validate()
        .with_context(|| format!("config {origin}: [crossval]"))?;
    Ok((cfg, xv))
}

/// Read a config file: see [`parse_config`].
pub fn read_config(path: &Path) -> Result<(RunConfig, CrossvalConfig)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    parse_config(
        &text,
        &path.display().to_string(),
        path.parent().unwrap_or(Path::new(".")),
    )
}

impl EngineName {
    /// Every engine, in the order crossval reports them.
    pub const ALL: [EngineName; 3] = [EngineName::Rockdem, EngineName::Yade, EngineName::Liggghts];

    /// Lower-case name (as in `--engines` and `[crossval] engines`).
    pub fn name(self) -> &'static str {
        match self {
            EngineName::Rockdem => "rockdem",
            EngineName::Yade => "yade",
            EngineName::Liggghts => "liggghts",
        }
    }
}

impl std::str::FromStr for EngineName {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self> {
        EngineName::ALL
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| err!("unknown engine {s:?}: expected rockdem, yade or liggghts"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn engine_names_parse_back_and_unknown_ones_are_named() {
        for e in EngineName::ALL {
            assert_eq!(e.name().parse::<EngineName>().unwrap(), e);
        }
        let e = "lammps".parse::<EngineName>().unwrap_err();
        assert!(e.to_string().contains("lammps"), "{e}");
    }

    #[test]
    fn a_negative_tolerance_is_refused_and_nan_is_informational() {
        let e = parse_config(
            "[crossval.tolerance.liggghts]\npeak_rel = -0.1\n",
            "<test>",
            Path::new("."),
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("peak_rel"), "{e:#}");
        let (_, xv) = parse_config(
            "[crossval.tolerance.liggghts]\npeak_rel = nan\n",
            "<test>",
            Path::new("."),
        )
        .unwrap();
        assert_eq!(xv.tolerance.liggghts.peak_rel, None);
        assert_eq!(xv.tolerance.liggghts.youngs_modulus_rel, Some(0.10));
    }
}

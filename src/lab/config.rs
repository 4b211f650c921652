//! The config schema: a whole study as written in TOML ([`RunConfig`]: name, `[specimen]`,
//! `[material]`, `[engine]`, `[test]`, `[output]`, `[[effects]]`; units in every name) and the
//! conversion of its material and engine tables to the engine's validated SI types
//! ([`crate::engine::params`], re-exported here). The specimen and test tables are
//! [`crate::lab::genesis::SpecimenConfig`] and [`crate::lab::protocol::TestConfig`].
//!
//! Two stages, as in ripgrep's low/high args: [`MaterialConfig`]/[`EngineConfig`] mirror the file
//! (serde, `deny_unknown_fields`, so a misspelt key is rejected by name); [`MaterialConfig::validate`]
//! and [`EngineConfig::validate`] check every range and convert to SI ([`Material`], [`EngineParams`]).
//!
//! Parameter meanings follow PFC's `linearpbond` contact model (Itasca PFC 6/7 documentation;
//! Potyondy & Cundall 2004, IJRMMS 41:1329): see [`crate::engine::laws`] for the equations.

pub use crate::engine::params::{EngineParams, Material};
use crate::error::{Error, Result, check_range, invalid};
use crate::lab::genesis::SpecimenConfig;
use crate::lab::protocol::TestConfig;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Micro-parameters of the linear parallel-bond material, as written in a config file.
///
/// Defaults: the seed paper omits its Table 1. The values below are the baseline its §4 implies
/// (the low end of each sweep reproduces its 3 MPa GPM result: E* = 1 GPa, κ* = 0.2, μ = 0.2,
/// c̄ = 10 MPa) plus documented assumptions for what the text never states (σ̄c, φ̄, λ̄, β̄, density).
/// See `reference/` for provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialConfig {
    /// Install parallel bonds (false: the same specimen as an unbonded granular material, e.g. to
    /// compare with LIGGGHTS, which has no bond model).
    pub bonded: bool,
    /// Particle (grain) density ρ [kg/m³]. Assumption: quartz, 2650.
    pub density_kg_m3: f64,
    /// Effective modulus E* of the linear contact [GPa]: kn = π r² E*/(R1+R2).
    pub contact_modulus_gpa: f64,
    /// Normal-to-shear stiffness ratio κ* = kn/ks of the linear contact [-].
    pub contact_stiffness_ratio: f64,
    /// Friction coefficient μ of particle–particle contacts [-].
    pub friction: f64,
    /// Effective modulus Ē* of the parallel bond [GPa]: k̄n = Ē*/(R1+R2).
    pub bond_modulus_gpa: f64,
    /// Normal-to-shear stiffness ratio κ̄* = k̄n/k̄s of the parallel bond [-].
    pub bond_stiffness_ratio: f64,
    /// Bond radius multiplier λ̄: R̄ = λ̄·min(R1,R2) [-].
    pub bond_radius_multiplier: f64,
    /// Bond tensile strength σ̄c [MPa].
    pub bond_tensile_strength_mpa: f64,
    /// Bond cohesion c̄ [MPa].
    pub bond_cohesion_mpa: f64,
    /// Bond friction angle φ̄ [degrees], in [0, 90).
    pub bond_friction_angle_deg: f64,
    /// Moment-contribution factor β̄ in [0, 1] (1 = Potyondy & Cundall 2004).
    pub moment_contribution_factor: f64,
    /// Bonds resist relative rotation: bending stiffness k̄n·Ī and twisting stiffness k̄s·J̄
    /// (true: PFC's parallel bond, also for β̄ = 0). false: the bond transmits force only, like
    /// YADE's JCFpm and LAMMPS' `bpm/spring` — the exact cross-validation mapping to JCFpm needs it
    /// (src/decks/yade.rs). β̄ is then irrelevant (the bond moments stay zero).
    pub bond_moment_stiffness: bool,
    /// Friction coefficient of particle–wall contacts [-] (0: frictionless platens and sleeve).
    pub wall_friction: f64,
}

impl Default for MaterialConfig {
    fn default() -> Self {
        Self {
            bonded: true,
            density_kg_m3: 2650.0,
            contact_modulus_gpa: 1.0,
            contact_stiffness_ratio: 0.2,
            friction: 0.2,
            bond_modulus_gpa: 1.0,
            bond_stiffness_ratio: 0.2,
            bond_radius_multiplier: 1.0,
            bond_tensile_strength_mpa: 10.0,
            bond_cohesion_mpa: 10.0,
            bond_friction_angle_deg: 10.0,
            moment_contribution_factor: 1.0,
            bond_moment_stiffness: true,
            wall_friction: 0.0,
        }
    }
}

impl MaterialConfig {
    /// Check every range and convert to SI. The error names the field, the value and the range.
    pub fn validate(&self) -> Result<Material> {
        let density = check_range(
            "material.density_kg_m3",
            self.density_kg_m3,
            100.0,
            true,
            30000.0,
            true,
        )?;
        let e = check_range(
            "material.contact_modulus_gpa",
            self.contact_modulus_gpa,
            0.0,
            false,
            1000.0,
            true,
        )?;
        let kr = check_range(
            "material.contact_stiffness_ratio",
            self.contact_stiffness_ratio,
            0.01,
            true,
            100.0,
            true,
        )?;
        let mu = check_range("material.friction", self.friction, 0.0, true, 10.0, true)?;
        let eb = check_range(
            "material.bond_modulus_gpa",
            self.bond_modulus_gpa,
            0.0,
            true,
            1000.0,
            true,
        )?;
        let kbr = check_range(
            "material.bond_stiffness_ratio",
            self.bond_stiffness_ratio,
            0.01,
            true,
            100.0,
            true,
        )?;
        let lam = check_range(
            "material.bond_radius_multiplier",
            self.bond_radius_multiplier,
            0.0,
            false,
            2.0,
            true,
        )?;
        // Strengths up to 1e6 MPa: far above any rock, which is how a model asks for bonds that
        // never break (closed-form tests do); 1e300 and the like are refused.
        let sc = check_range(
            "material.bond_tensile_strength_mpa",
            self.bond_tensile_strength_mpa,
            0.0,
            false,
            1e6,
            true,
        )?;
        let coh = check_range(
            "material.bond_cohesion_mpa",
            self.bond_cohesion_mpa,
            0.0,
            false,
            1e6,
            true,
        )?;
        let phi = check_range(
            "material.bond_friction_angle_deg",
            self.bond_friction_angle_deg,
            0.0,
            true,
            90.0,
            false,
        )?;
        let beta = check_range(
            "material.moment_contribution_factor",
            self.moment_contribution_factor,
            0.0,
            true,
            1.0,
            true,
        )?;
        let muw = check_range(
            "material.wall_friction",
            self.wall_friction,
            0.0,
            true,
            10.0,
            true,
        )?;
        if self.bonded && eb == 0.0 {
            return Err(invalid(
                "material.bond_modulus_gpa",
                0,
                "(0, 1000] GPa when `bonded = true` (a bond without stiffness carries nothing and \
                 never breaks); set `bonded = false` for an unbonded granular model",
            ));
        }
        Ok(Material {
            bonded: self.bonded,
            density,
            contact_modulus: e * 1e9,
            contact_stiffness_ratio: kr,
            friction: mu,
            bond_modulus: eb * 1e9,
            bond_stiffness_ratio: kbr,
            bond_radius_multiplier: lam,
            bond_tensile_strength: sc * 1e6,
            bond_cohesion: coh * 1e6,
            bond_friction_angle: phi.to_radians(),
            moment_contribution_factor: beta,
            bond_moment_stiffness: self.bond_moment_stiffness,
            wall_friction: muw,
        })
    }
}

/// Engine (integrator, time step, neighbour search, threads) settings as written in a config file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineConfig {
    /// Cundall local damping coefficient α in [0, 1). PFC default 0.7.
    pub local_damping: f64,
    /// Safety factor applied to the critical time step estimate, in (0, 1].
    pub timestep_safety: f64,
    /// Fixed time step [s]; when absent, safety × critical estimate is used. A value above the
    /// critical estimate is rejected (unless density scaling is on, where it is the target step).
    pub timestep_s: Option<f64>,
    /// Density (inertial mass) scaling for quasi-static runs: masses are raised so that
    /// `timestep_s` is stable. Changes the dynamics; recorded in every output. Off by default.
    pub density_scaling: bool,
    /// Verlet skin as a fraction of the mean particle radius, in (0, 2].
    pub verlet_skin_fraction: f64,
    /// Worker threads for force computation (results are bit-identical for any count). 0 = all cores.
    pub threads: usize,
}

impl Default for EngineConfig {
    fn default() -> Self {
        Self {
            local_damping: 0.7,
            timestep_safety: 0.8,
            timestep_s: None,
            density_scaling: false,
            verlet_skin_fraction: 0.2,
            threads: 0,
        }
    }
}

impl EngineConfig {
    /// Check ranges; resolve `threads = 0` to the number of available cores.
    pub fn validate(&self) -> Result<EngineParams> {
        let alpha = check_range("local_damping", self.local_damping, 0.0, true, 1.0, false)?;
        let safety = check_range(
            "timestep_safety",
            self.timestep_safety,
            0.0,
            false,
            1.0,
            true,
        )?;
        let dt = match self.timestep_s {
            Some(v) => Some(check_range("engine.timestep_s", v, 0.0, false, 1.0, true)?),
            None => None,
        };
        if self.density_scaling && dt.is_none() {
            return Err(invalid(
                "timestep_s",
                "(unset)",
                "a target step in seconds is required when `density_scaling = true`",
            ));
        }
        let skin = check_range(
            "verlet_skin_fraction",
            self.verlet_skin_fraction,
            0.0,
            false,
            2.0,
            true,
        )?;
        let threads = if self.threads == 0 {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        } else {
            self.threads
        };
        if threads > 1024 {
            return Err(invalid("threads", threads, "0 (all cores) to 1024"));
        }
        Ok(EngineParams {
            local_damping: alpha,
            timestep_safety: safety,
            timestep: dt,
            density_scaling: self.density_scaling,
            verlet_skin_fraction: skin,
            threads,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The engine's unit tests use [`Material::reference`] and [`EngineParams::reference`] for the
    /// defaults of a config file: they are the same values, bit for bit (threads aside).
    #[test]
    fn engine_reference_values_are_the_config_defaults() {
        let m = MaterialConfig::default().validate().unwrap();
        assert_eq!(m, Material::reference());
        let bits = |m: &Material| {
            [
                m.density,
                m.contact_modulus,
                m.bond_modulus,
                m.bond_tensile_strength,
                m.bond_cohesion,
                m.bond_friction_angle,
            ]
            .map(f64::to_bits)
        };
        assert_eq!(bits(&m), bits(&Material::reference()));
        let e = EngineConfig {
            threads: 1,
            ..Default::default()
        }
        .validate()
        .unwrap();
        assert_eq!(e, EngineParams::reference());
    }
}

/// The embedded default study (the paper's GPM baseline).
pub const DEFAULT_CONFIG: &str = include_str!("../../configs/gpm-paper.toml");

/// Output options (`[output]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Axial strains at which VTK files are written [-].
    pub vtk_at_strains: Vec<f64>,
    /// Also write VTK files at the end of each test.
    pub vtk_at_peak_and_end: bool,
    /// Write a checkpoint of each running test this often (wall clock) [s]; 0 = never.
    pub checkpoint_every_s: f64,
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            vtk_at_strains: vec![],
            vtk_at_peak_and_end: true,
            checkpoint_every_s: 60.0,
        }
    }
}

/// A whole study as written in a TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Name of the study (output folder name).
    pub name: String,
    /// Specimen genesis settings (used unless `specimen_path` is given).
    pub specimen: SpecimenConfig,
    /// Load the specimen instead of generating it: a folder written by rockdem (`specimen/` of a
    /// results folder: spheres.csv + specimen.json with its bonds), or a plain sphere CSV file
    /// (`x,y,z,radius` in metres), bonded with `specimen.bond_gap_mm`. Relative paths are relative
    /// to the config file.
    pub specimen_path: Option<PathBuf>,
    /// Micro-parameters.
    pub material: MaterialConfig,
    /// Engine settings.
    pub engine: EngineConfig,
    /// Test protocol.
    pub test: TestConfig,
    /// Output options.
    pub output: OutputConfig,
    /// Physical effects switched on (`[[effects]]` tables, `kind = ...`; none by default), see
    /// [`crate::lab::effects`].
    pub effects: Vec<crate::lab::effects::Effect>,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            name: "study".into(),
            specimen: SpecimenConfig::default(),
            specimen_path: None,
            material: MaterialConfig::default(),
            engine: EngineConfig::default(),
            test: TestConfig::default(),
            output: OutputConfig::default(),
            effects: Vec::new(),
        }
    }
}

impl RunConfig {
    /// Parse TOML text; `origin` names the file in errors. Unknown keys are rejected by name.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self> {
        let cfg: RunConfig = toml::from_str(text).map_err(|e| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        Ok(cfg)
    }

    /// Read a config file (relative `specimen_path` resolved against its folder).
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        let mut cfg = Self::from_toml(&text, &path.display().to_string())?;
        if let Some(p) = &cfg.specimen_path
            && p.is_relative()
        {
            cfg.specimen_path = Some(path.parent().unwrap_or(Path::new(".")).join(p));
        }
        Ok(cfg)
    }

    /// Tie the packing to this model's present contact modulus: set
    /// `specimen.genesis_modulus_gpa` to `material.contact_modulus_gpa` when it is absent (a
    /// loaded specimen is left alone). A fit calls this on its start model before it varies the
    /// material, so every model it derives, and writes, names the packings it ran on.
    pub fn pin_genesis_modulus(&mut self) {
        if self.specimen_path.is_none() && self.specimen.genesis_modulus_gpa.is_none() {
            self.specimen.genesis_modulus_gpa = Some(self.material.contact_modulus_gpa);
        }
    }

    /// The embedded default.
    pub fn embedded_default() -> Self {
        Self::from_toml(DEFAULT_CONFIG, "<embedded gpm-paper.toml>")
            .expect("embedded config is valid")
    }

    /// Validate everything before any work is done.
    pub fn validate(&self) -> Result<(Material, EngineParams)> {
        validate_name(&self.name)?;
        let m = self.material.validate()?;
        let e = self.engine.validate()?;
        crate::lab::effects::validate_all(&self.effects)?;
        if self.specimen_path.is_none() {
            self.specimen.validate()?;
            crate::lab::genesis::check_locked_in_stress(&self.specimen, m.contact_modulus)?;
        }
        self.test.validate()?;
        // A study's summary reads the secant modulus at 0.1 % axial strain: stopping earlier would
        // leave it undefined after all the work, so it is refused here.
        if self.test.max_axial_strain < MIN_STUDY_STRAIN {
            return Err(crate::error::invalid(
                "test.max_axial_strain",
                self.test.max_axial_strain,
                &format!(
                    "[{MIN_STUDY_STRAIN}, 0.5] for a study: its summary reads the modulus at \
                     0.1 % axial strain"
                ),
            ));
        }
        check_range(
            "output.checkpoint_every_s",
            self.output.checkpoint_every_s,
            0.0,
            true,
            1e6,
            true,
        )?;
        for &s in &self.output.vtk_at_strains {
            check_range(
                "output.vtk_at_strains",
                s,
                0.0,
                false,
                self.test.max_axial_strain,
                true,
            )?;
        }
        Ok((m, e))
    }
}

/// Smallest `test.max_axial_strain` of a study (twice the 0.1 % of the small-strain modulus).
pub const MIN_STUDY_STRAIN: f64 = 0.002;

/// A study name becomes a folder name (`results/<name>`): one path component, so that output
/// never lands outside the folder meant for it.
pub fn validate_name(name: &str) -> Result<()> {
    let ok_char = |c: char| c.is_alphanumeric() || "-_.+".contains(c);
    let ok = !name.is_empty()
        && name.chars().count() <= 120
        && !name.starts_with('.')
        && name.chars().all(ok_char);
    if ok {
        Ok(())
    } else {
        Err(crate::error::invalid(
            "name",
            format!("{name:?}"),
            "a folder name of 1 to 120 letters, digits, `-`, `_`, `.` or `+`, not starting with \
             `.` (no `/`, `\\`, spaces or `..`; it names the results folder results/<name>)",
        ))
    }
}

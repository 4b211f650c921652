//! What the report needs from one finished run ([`Outcome`]), read from a run, a `rockdem run`
//! summary or a stored `results.json`, and the facts of a specimen ([`SpecimenInfo`]).

use super::RunSpec;
use crate::error::{Error, Result};
use crate::lab::curve::CurvePoint;
use crate::lab::genesis::Specimen;
use crate::lab::genesis::SpecimenKind;
use crate::lab::protocol::TestRun;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the report needs from one finished test (field names as in [`crate::lab::study::TestSummary`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Peak deviatoric stress [MPa].
    pub peak_deviatoric_stress_mpa: f64,
    /// Axial strain at peak [-].
    pub axial_strain_at_peak: f64,
    /// Young's modulus, tangent at 50 % of peak [GPa].
    pub youngs_modulus_gpa: f64,
    /// Secant modulus at 50 % of peak [GPa].
    pub youngs_modulus_secant50_gpa: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
    /// Tensile bond breaks during loading.
    pub cracks_tensile: u64,
    /// Shear bond breaks during loading.
    pub cracks_shear: u64,
    /// Tensile share [-].
    pub tensile_crack_fraction: f64,
    /// Loading cracks per specimen volume [1/mm³].
    pub crack_density_per_mm3: f64,
    /// Bond breaks during consolidation (before loading; not in the counts above).
    #[serde(default)]
    pub cracks_during_consolidation: u64,
    /// The curve fell below 95 % of the peak afterwards.
    pub peak_confirmed: bool,
    /// Why loading stopped.
    pub stop_reason: String,
    /// Mean unbalanced-force ratio before the peak [-].
    pub unbalanced_force_ratio_mean_prepeak: f64,
    /// Inertial number at peak [-].
    pub inertial_number: f64,
    /// Steps.
    pub steps: u64,
    /// Wall-clock time [s].
    pub wall_clock_s: f64,
    /// The loading curve (not serialised: written to `curve.csv`).
    #[serde(skip)]
    pub curve: Vec<CurvePoint>,
}

impl Outcome {
    /// From a finished test.
    pub fn from_run(run: &TestRun, specimen: &Specimen, wall_clock_s: f64) -> Self {
        let t = crate::lab::study::summarize_test(run, specimen, wall_clock_s);
        Self {
            peak_deviatoric_stress_mpa: t.peak_deviatoric_stress_mpa,
            axial_strain_at_peak: t.axial_strain_at_peak,
            youngs_modulus_gpa: t.youngs_modulus_tangent50_gpa,
            youngs_modulus_secant50_gpa: t.youngs_modulus_secant50_gpa,
            poisson_ratio: t.poisson_ratio,
            cracks_tensile: t.cracks_tensile,
            cracks_shear: t.cracks_shear,
            tensile_crack_fraction: t.tensile_crack_fraction.unwrap_or(f64::NAN),
            crack_density_per_mm3: t.crack_density_per_mm3,
            cracks_during_consolidation: t.cracks_during_consolidation as u64,
            peak_confirmed: t.peak_confirmed,
            stop_reason: match t.stop_reason {
                Some(r) => serde_json::to_value(r)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                None => "unfinished".into(),
            },
            unbalanced_force_ratio_mean_prepeak: t.unbalanced_force_ratio_mean_prepeak,
            inertial_number: t.inertial_number,
            steps: t.steps,
            wall_clock_s,
            curve: run.curve.clone(),
        }
    }

    /// From the first test of a `rockdem run` study summary (`summary.json`, as JSON).
    pub fn from_summary_json(v: &serde_json::Value) -> Option<Self> {
        Self::from_json(v.get("tests")?.as_array()?.first()?)
    }

    /// From a JSON object with the fields of [`Outcome`] (missing or null numbers become NaN).
    pub fn from_json(t: &serde_json::Value) -> Option<Self> {
        if !t.is_object() {
            return None;
        }
        let f = |k: &str| t.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
        let u = |k: &str| t.get(k).and_then(|x| x.as_u64()).unwrap_or(0);
        Some(Self {
            peak_deviatoric_stress_mpa: f("peak_deviatoric_stress_mpa"),
            axial_strain_at_peak: f("axial_strain_at_peak"),
            youngs_modulus_gpa: f("youngs_modulus_gpa"),
            youngs_modulus_secant50_gpa: f("youngs_modulus_secant50_gpa"),
            poisson_ratio: f("poisson_ratio"),
            cracks_tensile: u("cracks_tensile"),
            cracks_shear: u("cracks_shear"),
            tensile_crack_fraction: f("tensile_crack_fraction"),
            crack_density_per_mm3: f("crack_density_per_mm3"),
            cracks_during_consolidation: u("cracks_during_consolidation"),
            peak_confirmed: t
                .get("peak_confirmed")
                .and_then(|x| x.as_bool())
                .unwrap_or(false),
            stop_reason: t
                .get("stop_reason")
                .and_then(|x| x.as_str())
                .unwrap_or("")
                .to_string(),
            unbalanced_force_ratio_mean_prepeak: f("unbalanced_force_ratio_mean_prepeak"),
            inertial_number: f("inertial_number"),
            steps: u("steps"),
            wall_clock_s: f("wall_clock_s"),
            curve: Vec::new(),
        })
    }

    /// Tensile share [%].
    pub fn tensile_percent(&self) -> f64 {
        100.0 * self.tensile_crack_fraction
    }

    /// Loading cracks.
    pub fn cracks(&self) -> u64 {
        self.cracks_tensile + self.cracks_shear
    }
}

/// Parse a `curve.csv` written by [`crate::lab::output::write_curve`].
pub fn read_curve(path: &Path) -> Result<Vec<CurvePoint>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = || {
            Error::Setup(format!(
                "{}: line {}: not a curve row",
                path.display(),
                n + 1
            ))
        };
        if f.len() < 11 {
            return Err(bad());
        }
        let g = |k: usize| f[k].trim().parse::<f64>().map_err(|_| bad());
        let i = |k: usize| f[k].trim().parse::<u64>().map_err(|_| bad());
        out.push(CurvePoint {
            step: i(0)?,
            time_s: g(1)?,
            axial_strain: g(2)?,
            lateral_strain: g(3)?,
            volumetric_strain: g(4)?,
            deviatoric_stress_mpa: g(5)?,
            axial_stress_mpa: g(6)?,
            confining_stress_mpa: g(7)?,
            cracks_tensile: i(8)?,
            cracks_shear: i(9)?,
            unbalanced_force_ratio: g(10)?,
        });
    }
    Ok(out)
}

/// A run and its result (an error message if it failed or has no results).
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// The run.
    pub spec: RunSpec,
    /// Its outcome.
    pub result: std::result::Result<Outcome, String>,
}

/// Facts of one specimen for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpecimenInfo {
    /// Kind.
    pub kind: SpecimenKind,
    /// Particles.
    pub particles: usize,
    /// Bonds.
    pub bonds: usize,
    /// Porosity [-].
    pub porosity: f64,
    /// Diameter [mm].
    pub diameter_mm: f64,
    /// Height [mm].
    pub height_mm: f64,
    /// Mean radius [mm].
    pub mean_radius_mm: f64,
    /// Scale [-].
    pub scale: f64,
    /// Genesis time [s] (0 when loaded).
    pub genesis_s: f64,
}

impl SpecimenInfo {
    pub(super) fn of(s: &Specimen, genesis_s: f64) -> Self {
        let r = &s.spheres.radii;
        Self {
            kind: s.kind,
            particles: s.len(),
            bonds: s.bonds.len(),
            porosity: s.porosity,
            diameter_mm: s.diameter_m * 1e3,
            height_mm: s.height_m * 1e3,
            mean_radius_mm: r.iter().sum::<f64>() / r.len().max(1) as f64 * 1e3,
            scale: s.config.scale,
            genesis_s,
        }
    }
}

//! The result summaries of a study (`summary.json` of each test and of the whole study), and the
//! guard that no NaN or infinity reaches them.

use super::RunConfig;
use crate::error::{Error, Result};
use crate::lab::curve::MohrCoulombFit;
use crate::lab::cycles::UnloadLoop;
use crate::lab::protocol::{StopReason, TestKind};
use serde::{Deserialize, Serialize};

/// Results of one test, as written to its `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TestSummary {
    /// Test kind.
    pub test: TestKind,
    /// Target confining stress [MPa].
    pub confining_mpa: f64,
    /// Peak deviatoric stress [MPa].
    pub peak_deviatoric_stress_mpa: f64,
    /// σ1 at peak [MPa].
    pub peak_axial_stress_mpa: f64,
    /// Axial strain at peak [-].
    pub axial_strain_at_peak: f64,
    /// Young's modulus, tangent at 50 % of peak [GPa] (same as `youngs_modulus_tangent50_gpa`).
    pub youngs_modulus_gpa: f64,
    /// Tangent modulus at 50 % of peak [GPa].
    pub youngs_modulus_tangent50_gpa: f64,
    /// Secant modulus at 50 % of peak [GPa].
    pub youngs_modulus_secant50_gpa: f64,
    /// Secant modulus at 0.1 % axial strain (small-strain stiffness) [GPa].
    pub youngs_modulus_secant_0p1pct_strain_gpa: f64,
    /// Poisson's ratio (40–60 % window) [-].
    pub poisson_ratio: f64,
    /// Unload–reload loops with their unloading moduli ([`crate::lab::cycles`]); absent without
    /// cycles.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unload_reload: Vec<UnloadLoop>,
    /// Tensile bond breaks during loading.
    pub cracks_tensile: u64,
    /// Shear bond breaks during loading.
    pub cracks_shear: u64,
    /// Tensile share of loading cracks [-]; `null` when no bond broke during loading.
    pub tensile_crack_fraction: Option<f64>,
    /// Loading cracks per specimen volume [1/mm³].
    pub crack_density_per_mm3: f64,
    /// Bond breaks during consolidation (not in the counts above).
    pub cracks_during_consolidation: usize,
    /// True when the curve fell below 95 % of the peak afterwards.
    pub peak_confirmed: bool,
    /// Why loading stopped.
    pub stop_reason: Option<StopReason>,
    /// Particles.
    pub particles: usize,
    /// Bonds installed.
    pub bonds: usize,
    /// Specimen porosity [-].
    pub porosity: f64,
    /// Steps of consolidation.
    pub consolidation_steps: u64,
    /// Total steps.
    pub steps: u64,
    /// Time step [s].
    pub timestep_s: f64,
    /// Density scaling on.
    pub density_scaling: bool,
    /// Largest inertial mass factor [-].
    pub max_mass_scale: f64,
    /// Axial strain rate [1/s].
    pub axial_strain_rate_per_s: f64,
    /// Mean unbalanced force ratio over pre-peak loading [-].
    pub unbalanced_force_ratio_mean_prepeak: f64,
    /// Maximum unbalanced force ratio over pre-peak loading [-].
    pub unbalanced_force_ratio_max_prepeak: f64,
    /// Inertial number at peak [-].
    pub inertial_number: f64,
    /// Wall-clock time of this test [s].
    pub wall_clock_s: f64,
    /// Worker threads the test had when it ended (more than it started with when it took over the
    /// cores of finished tests; results do not depend on it).
    pub threads_at_end: usize,
}

/// Whole-study summary (`summary.json` at the top of the output folder).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudySummary {
    /// rockdem version.
    pub rockdem_version: String,
    /// Study name.
    pub name: String,
    /// Specimen facts.
    pub specimen: SpecimenSummary,
    /// One entry per test.
    pub tests: Vec<TestSummary>,
    /// Mohr–Coulomb fit to the peaks (two or more confinements).
    pub mohr_coulomb: Option<MohrCoulombFit>,
    /// Wall-clock time of the whole study [s].
    pub wall_clock_s: f64,
    /// Threads per test and tests run at once.
    pub parallelism: Parallelism,
    /// The fully resolved configuration.
    pub config: RunConfig,
}

/// How work was spread over cores.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Parallelism {
    /// Tests run concurrently.
    pub concurrent_tests: usize,
    /// Threads each test starts with; when the queue is empty, running tests take over the
    /// cores of finished ones (results do not depend on the thread count).
    pub threads_per_test: usize,
}

/// Specimen facts for the summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SpecimenSummary {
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
    /// Smallest radius [mm].
    pub radius_min_mm: f64,
    /// Largest radius [mm].
    pub radius_max_mm: f64,
    /// Mean radius [mm].
    pub radius_mean_mm: f64,
    /// Seed.
    pub seed: u64,
}

impl TestSummary {
    /// Every number of the summary must be finite: a NaN or an infinity stops the study with the
    /// quantity, the test and the likely cause, so none reaches a result file.
    pub fn check_finite(&self) -> Result<()> {
        let hint_window = "fewer than two recorded points lie between 40 and 60 % of the peak \
                           (lower test.record_every_strain, or check that the curve rises)";
        let fields: [(&str, f64, &str); 14] = [
            (
                "peak_deviatoric_stress_mpa",
                self.peak_deviatoric_stress_mpa,
                "the test recorded fewer than 3 loading points or no positive deviatoric stress (check the material and test.max_axial_strain)",
            ),
            (
                "peak_axial_stress_mpa",
                self.peak_axial_stress_mpa,
                "as for the peak",
            ),
            (
                "axial_strain_at_peak",
                self.axial_strain_at_peak,
                "as for the peak",
            ),
            (
                "youngs_modulus_tangent50_gpa",
                self.youngs_modulus_tangent50_gpa,
                hint_window,
            ),
            (
                "youngs_modulus_secant50_gpa",
                self.youngs_modulus_secant50_gpa,
                "the curve never crosses 50 % of its peak after the start",
            ),
            (
                "youngs_modulus_secant_0p1pct_strain_gpa",
                self.youngs_modulus_secant_0p1pct_strain_gpa,
                "the test stopped before 0.1 % axial strain (raise test.max_axial_strain)",
            ),
            ("poisson_ratio", self.poisson_ratio, hint_window),
            (
                "crack_density_per_mm3",
                self.crack_density_per_mm3,
                "the specimen volume is zero",
            ),
            ("porosity", self.porosity, "the specimen volume is zero"),
            (
                "timestep_s",
                self.timestep_s,
                "the stiffness or mass of some particle is not finite",
            ),
            (
                "max_mass_scale",
                self.max_mass_scale,
                "density scaling gave an infinite mass",
            ),
            (
                "unbalanced_force_ratio_mean_prepeak",
                self.unbalanced_force_ratio_mean_prepeak,
                "no pre-peak points were recorded",
            ),
            (
                "unbalanced_force_ratio_max_prepeak",
                self.unbalanced_force_ratio_max_prepeak,
                "forces became infinite",
            ),
            (
                "inertial_number",
                self.inertial_number,
                "no peak was reached",
            ),
        ];
        for (name, v, why) in fields {
            if !v.is_finite() {
                return Err(Error::Setup(format!(
                    "test at σ3 = {} MPa: `{name}` came out as {v}, so no summary is written: \
                     {why}. Values far outside the usual ranges (stiffness ratios, moduli) cause \
                     this too; check the config",
                    self.confining_mpa
                )));
            }
        }
        for l in &self.unload_reload {
            let v = l.unloading_modulus_gpa;
            if !v.is_finite() {
                return Err(Error::Setup(format!(
                    "test at σ3 = {} MPa: the unloading modulus of the loop at axial strain {} \
                     came out as {v}: the loop did not unload",
                    self.confining_mpa, l.top_strain
                )));
            }
        }
        if let Some(f) = self.tensile_crack_fraction
            && !f.is_finite()
        {
            return Err(Error::Setup(format!(
                "test at σ3 = {} MPa: `tensile_crack_fraction` came out as {f}",
                self.confining_mpa
            )));
        }
        Ok(())
    }
}

impl StudySummary {
    /// [`TestSummary::check_finite`] for every test, and the specimen facts and the
    /// Mohr–Coulomb fit.
    pub fn check_finite(&self) -> Result<()> {
        for t in &self.tests {
            t.check_finite()?;
        }
        let sp = &self.specimen;
        for (name, v) in [
            ("specimen.porosity", sp.porosity),
            ("specimen.diameter_mm", sp.diameter_mm),
            ("specimen.height_mm", sp.height_mm),
            ("specimen.radius_mean_mm", sp.radius_mean_mm),
        ] {
            if !v.is_finite() {
                return Err(Error::Setup(format!(
                    "`{name}` came out as {v}; the specimen is degenerate (no particles or zero \
                     volume)"
                )));
            }
        }
        if let Some(mc) = &self.mohr_coulomb {
            for (name, v) in [
                ("cohesion_mpa", mc.cohesion_mpa),
                ("friction_angle_deg", mc.friction_angle_deg),
                ("rms_residual_mpa", mc.rms_residual_mpa),
            ] {
                if !v.is_finite() {
                    return Err(Error::Setup(format!(
                        "Mohr–Coulomb fit: `{name}` came out as {v}; the peaks do not rise with \
                         σ3 in a way a straight line can fit"
                    )));
                }
            }
        }
        Ok(())
    }
}

//! Everything the report is built from ([`Data`]): the plan, the run records, the calibrations
//! and the specimens, with look-ups of baselines, sweeps and calibrated runs.

use super::{
    Calibration, Outcome, Param, Plan, RunRecord, RunSpec, SearchStatus, SpecimenInfo, SweepPlan,
    TensileMode, fmt_id, kind_key, kind_upper, sensitivity,
};
use crate::lab::config::MaterialConfig;
use crate::lab::curve::{MohrCoulombFit, mohr_coulomb};
use crate::lab::genesis::SpecimenKind;
use serde::Serialize;
use std::collections::HashMap;
use std::sync::Arc;

/// Where the results came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Run here.
    Local,
    /// Gathered from job results.
    Gather,
}

/// Everything the report is built from.
#[derive(Debug)]
pub struct Data {
    /// The plan.
    pub plan: Plan,
    /// Runs by [`RunSpec::key`].
    pub records: HashMap<String, Arc<RunRecord>>,
    /// Cohesion calibrations.
    pub calibrations: Vec<Calibration>,
    /// Specimens.
    pub specimens: Vec<SpecimenInfo>,
    /// Local or gathered.
    pub mode: Mode,
}

/// One sweep's runs for one kind.
#[derive(Debug)]
pub struct SweepData<'a> {
    /// Parameter.
    pub param: Param,
    /// Kind.
    pub kind: SpecimenKind,
    /// Values.
    pub x: Vec<f64>,
    /// Outcomes (None: missing or failed).
    pub runs: Vec<Option<&'a Outcome>>,
    /// Messages of missing/failed runs.
    pub errors: Vec<String>,
}

impl SweepData<'_> {
    fn col(&self, f: impl Fn(&Outcome) -> f64) -> Vec<f64> {
        self.runs
            .iter()
            .map(|r| r.map(&f).unwrap_or(f64::NAN))
            .collect()
    }
    /// Peak q [MPa].
    pub fn peak(&self) -> Vec<f64> {
        self.col(|o| o.peak_deviatoric_stress_mpa)
    }
    /// Peak strain [%].
    pub fn strain_pct(&self) -> Vec<f64> {
        self.col(|o| 100.0 * o.axial_strain_at_peak)
    }
    /// E [GPa].
    pub fn youngs(&self) -> Vec<f64> {
        self.col(|o| o.youngs_modulus_gpa)
    }
    /// Tensile share [%].
    pub fn tensile_pct(&self) -> Vec<f64> {
        self.col(|o| o.tensile_percent())
    }
    /// Crack density [1/mm³].
    pub fn density(&self) -> Vec<f64> {
        self.col(|o| o.crack_density_per_mm3)
    }
    /// Any finished run.
    pub fn any(&self) -> bool {
        self.runs.iter().any(|r| r.is_some())
    }
}

impl Data {
    /// Collect.
    pub fn new(
        plan: &Plan,
        records: Vec<Arc<RunRecord>>,
        calibrations: Vec<Calibration>,
        specimens: Vec<SpecimenInfo>,
        mode: Mode,
    ) -> Self {
        Self {
            plan: plan.clone(),
            records: records.into_iter().map(|r| (r.spec.key(), r)).collect(),
            calibrations,
            specimens,
            mode,
        }
    }

    /// Outcome of `spec`, or why there is none.
    pub fn get(&self, spec: &RunSpec) -> std::result::Result<&Outcome, String> {
        match self.records.get(&spec.key()) {
            Some(r) => r
                .result
                .as_ref()
                .map_err(|e| format!("{} failed: {e}", r.spec.id)),
            None => Err(format!("{} not run", spec.id)),
        }
    }

    pub(super) fn base_material(&self, kind: SpecimenKind) -> Option<MaterialConfig> {
        self.plan.base(kind).map(|b| b.material.clone())
    }

    /// Baseline outcome of `kind` at σ3.
    pub fn baseline(&self, kind: SpecimenKind, s3: f64) -> std::result::Result<&Outcome, String> {
        let m = self
            .base_material(kind)
            .ok_or_else(|| format!("no {} in the plan", kind_upper(kind)))?;
        let spec = self
            .plan
            .triaxial(
                kind,
                &m,
                s3,
                format!("{}-base-s3_{}", kind_key(kind), fmt_id(s3)),
            )
            .expect("kind in plan");
        self.get(&spec)
    }

    /// Baseline confinements of a kind.
    pub fn baseline_mpa(&self, kind: SpecimenKind) -> Vec<f64> {
        if self.plan.base(kind).is_none() {
            return vec![];
        }
        self.plan.baseline_mpa(kind).to_vec()
    }

    /// Mohr–Coulomb fit over the baseline peaks of a kind.
    pub fn mohr(&self, kind: SpecimenKind) -> Option<MohrCoulombFit> {
        let (s3, s1): (Vec<f64>, Vec<f64>) = self
            .baseline_mpa(kind)
            .iter()
            .filter_map(|&s| {
                self.baseline(kind, s)
                    .ok()
                    .filter(|o| o.peak_deviatoric_stress_mpa.is_finite())
                    .map(|o| (s, s + o.peak_deviatoric_stress_mpa))
            })
            .unzip();
        if s3.len() < 2 {
            return None;
        }
        mohr_coulomb(&s3, &s1)
    }

    /// The runs of one sweep of one kind.
    pub fn sweep(&self, sw: &SweepPlan, kind: SpecimenKind) -> SweepData<'_> {
        let specs = self.plan.sweep_runs(sw, kind).unwrap_or_default();
        let mut runs = Vec::new();
        let mut errors = Vec::new();
        for s in &specs {
            match self.get(s) {
                Ok(o) => runs.push(Some(o)),
                Err(e) => {
                    runs.push(None);
                    errors.push(e);
                }
            }
        }
        SweepData {
            param: sw.param,
            kind,
            x: if specs.is_empty() {
                vec![]
            } else {
                sw.values.clone()
            },
            runs,
            errors,
        }
    }

    pub(super) fn sweep_of(&self, p: Param, kind: SpecimenKind) -> Option<SweepData<'_>> {
        let sw = self.plan.sweeps.iter().find(|s| s.param == p)?;
        let d = self.sweep(sw, kind);
        (!d.x.is_empty()).then_some(d)
    }

    pub(super) fn specimen(&self, kind: SpecimenKind) -> Option<&SpecimenInfo> {
        self.specimens.iter().find(|s| s.kind == kind)
    }

    /// The calibration used for a target: σ̄c fixed when that reaches it, else σ̄c tied.
    pub fn chosen_calibration(&self, cycles: u32) -> Option<&Calibration> {
        let of = |m: TensileMode| {
            self.calibrations
                .iter()
                .find(|c| c.target.cycles == cycles && c.mode == m)
        };
        let ok = |c: &&Calibration| {
            matches!(
                c.search.status,
                SearchStatus::Converged | SearchStatus::Bracketed
            )
        };
        of(TensileMode::Fixed)
            .filter(ok)
            .or_else(|| of(TensileMode::Tied).filter(ok))
            .or_else(|| of(TensileMode::Fixed))
            .or_else(|| of(TensileMode::Tied))
    }

    /// Outcome of the best run of a calibration.
    pub fn calibration_outcome(&self, c: &Calibration) -> Option<&Outcome> {
        let p = c.best()?;
        self.get(&self.plan.ucs(p.cohesion_mpa, c.mode)).ok()
    }
}

/// Sensitivities S of one quantity to every swept parameter of one kind.
pub(super) fn sensitivities(
    data: &Data,
    kind: SpecimenKind,
    q: impl Fn(&SweepData) -> Vec<f64>,
) -> Vec<(String, f64)> {
    data.plan
        .sweeps
        .iter()
        .filter_map(|sw| {
            let d = data.sweep(sw, kind);
            sensitivity(&d.x, &q(&d)).map(|s| (sw.param.ranking_name().to_string(), s))
        })
        .collect()
}

//! The fit's objective: a parameter set → every run its targets need, on every packing → target
//! values (mean ± sd over packings) → one misfit.
//!
//! - **Packings.** One specimen per (kind, genesis seed), generated once from the base model at the
//!   plan's scale and kept in `OUT/specimens/`; every candidate runs on the same packings (common
//!   random numbers, as PFC calibrations reuse one packing), so candidates differ by their
//!   parameters, not by packing luck. A fitted bond gap re-lists the bonds on the packing
//!   ([`crate::lab::genesis::Specimen::with_bond_gap`]).
//! - **Cases.** Targets that share (kind, `at` overrides, σ3) share one run.
//! - **Runs** are cached in `OUT/cache/` by a hash of (model, specimen, σ3, engine results
//!   version) ([`crate::lab::simulate::run_key`]), so a repeated or resumed fit re-runs nothing.
//! - **Misfit.** With ȳ_i the mean of target i over the packings, y_i its value and w_i its weight:
//!   e_i = (ȳ_i − y_i)/|y_i| (ν: (ȳ_i − y_i)/[`crate::fit::misfit::POISSON_SCALE`]), and
//!   misfit = √(Σ w_i e_i² / Σ w_i) (dimensionless; 0.05 ≈ "5 % off on average"). A quantity the
//!   runs cannot give (no peak, no envelope) counts as e_i = [`MISSING_ERROR`].

use super::schema::{Quantity, Resolved, Target, kind_name};
use crate::err;
use crate::error::{Context, Result};
use crate::fit::misfit::POISSON_SCALE;
use crate::lab::genesis::{Specimen, SpecimenKind};
use crate::lab::params::set_parameter;
use crate::lab::simulate::{ModelTest, run_key, simulate_test, specimen_key};
use crate::lab::study::RunConfig;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Error assigned to a target whose quantity the runs could not give.
pub const MISSING_ERROR: f64 = 1.0;

/// One run shared by targets: specimen kind, parameter overrides and σ3.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// Specimen kind.
    pub kind: SpecimenKind,
    /// Parameter overrides (`at`).
    pub at: BTreeMap<String, f64>,
    /// σ3 [MPa].
    pub confining_mpa: f64,
}

impl Case {
    /// Readable label.
    pub fn label(&self) -> String {
        let at: Vec<String> = self.at.iter().map(|(k, v)| format!("{k}={v}")).collect();
        format!(
            "{} σ3={} MPa{}",
            kind_name(self.kind),
            self.confining_mpa,
            if at.is_empty() {
                String::new()
            } else {
                format!(" at {}", at.join(", "))
            }
        )
    }
}

/// A target's value over the packings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetValue {
    /// Target id.
    pub id: String,
    /// Value wanted.
    pub target: f64,
    /// Mean over the packings (None: no packing gave it).
    pub mean: Option<f64>,
    /// Sample standard deviation over the packings (None with fewer than two).
    pub sd: Option<f64>,
    /// Per packing, in seed order (None where that packing could not give it).
    pub per_packing: Vec<Option<f64>>,
    /// Error term e_i (see the module docs).
    pub error: f64,
}

/// One evaluated parameter set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Parameter values, in plan order.
    pub values: Vec<f64>,
    /// Packings used (seeds).
    pub seeds: Vec<u64>,
    /// Misfit of the packing means.
    pub misfit: f64,
    /// Misfit of each packing alone (its scatter is the noise floor).
    pub misfit_per_packing: Vec<f64>,
    /// Every target.
    pub targets: Vec<TargetValue>,
}

/// Runs a plan's cases on its packings, with caching.
pub struct Objective<'a> {
    /// The plan.
    pub plan: &'a Resolved,
    cases: Vec<Case>,
    /// (kind, seed) → packing.
    packings: BTreeMap<(SpecimenKind, u64), Specimen>,
    cache_dir: PathBuf,
    executor: std::sync::Arc<crate::exec::Executor>,
    memory: Mutex<HashMap<u64, ModelTest>>,
    runs: AtomicUsize,
    hits: AtomicUsize,
}

/// The distinct cases the targets need, in first-use order.
pub fn cases_of(plan: &Resolved) -> Vec<Case> {
    let mut out: Vec<Case> = Vec::new();
    for t in &plan.plan.targets {
        for &s in &t.confining_mpa {
            let c = Case {
                kind: plan.kind_of(t),
                at: t.at.clone(),
                confining_mpa: s,
            };
            if !out.contains(&c) {
                out.push(c);
            }
        }
    }
    out
}

/// Generate (or read back) one packing per (kind, seed) into `dir`, in parallel.
pub fn packings(
    plan: &Resolved,
    dir: &Path,
    quiet: bool,
) -> Result<BTreeMap<(SpecimenKind, u64), Specimen>> {
    let jobs: Vec<(SpecimenKind, u64)> = plan
        .models
        .keys()
        .flat_map(|&k| plan.plan.seeds.iter().map(move |&s| (k, s)))
        .collect();
    let made: Vec<Result<((SpecimenKind, u64), Specimen)>> = jobs
        .par_iter()
        .map(|&(kind, seed)| {
            let sub = dir.join(format!("{}-seed{seed}", kind_name(kind)));
            let mut m = plan.models[&kind].clone();
            m.specimen.seed = seed;
            if let Ok(s) = Specimen::read(&sub)
                && s.config == m.specimen
            {
                return Ok(((kind, seed), s));
            }
            let (mat, eng) = m.validate()?;
            let s = crate::lab::genesis::generate(&m.specimen, &mat, &eng).with_context(|| {
                format!("genesis of the {} packing, seed {seed}", kind_name(kind))
            })?;
            s.write(&sub)?;
            if !quiet {
                eprintln!(
                    "packing {} seed {seed}: {} particles, {} bonds, porosity {:.3}",
                    kind_name(kind),
                    s.len(),
                    s.bonds.len(),
                    s.porosity
                );
            }
            Ok(((kind, seed), s))
        })
        .collect();
    made.into_iter().collect()
}

impl<'a> Objective<'a> {
    /// An objective over prepared packings, caching runs in `cache_dir`.
    pub fn new(
        plan: &'a Resolved,
        packings: BTreeMap<(SpecimenKind, u64), Specimen>,
        cache_dir: PathBuf,
    ) -> Self {
        Self {
            plan,
            cases: cases_of(plan),
            packings,
            cache_dir,
            executor: crate::exec::Executor::local(),
            memory: Mutex::new(HashMap::new()),
            runs: AtomicUsize::new(0),
            hits: AtomicUsize::new(0),
        }
    }

    /// Run the cases through `executor` (their results come back through the cache folder).
    pub fn with_executor(mut self, executor: std::sync::Arc<crate::exec::Executor>) -> Self {
        self.executor = executor;
        self
    }

    /// The distinct runs per packing of one evaluation.
    pub fn cases(&self) -> &[Case] {
        &self.cases
    }

    /// Simulations run so far (cache hits excluded).
    pub fn runs(&self) -> usize {
        self.runs.load(Ordering::Relaxed)
    }

    /// Runs served from the cache so far.
    pub fn cache_hits(&self) -> usize {
        self.hits.load(Ordering::Relaxed)
    }

    /// The model of a case at parameter values `x`.
    pub fn case_model(&self, case: &Case, x: &[f64]) -> Result<RunConfig> {
        let mut m = self.plan.model_at(case.kind, x)?;
        for (name, &v) in &case.at {
            set_parameter(&mut m, name, v)?;
        }
        Ok(m)
    }

    /// Evaluate `x` on the packings `seeds`, every target.
    pub fn evaluate(&self, x: &[f64], seeds: &[u64]) -> Result<Evaluation> {
        let all: Vec<usize> = (0..self.plan.plan.targets.len()).collect();
        self.evaluate_targets(x, seeds, &all)
    }

    /// Evaluate `x` on the packings `seeds` for the targets `active` (indices): only their runs.
    pub fn evaluate_targets(
        &self,
        x: &[f64],
        seeds: &[u64],
        active: &[usize],
    ) -> Result<Evaluation> {
        let targets = &self.plan.plan.targets;
        let needed: Vec<usize> = (0..self.cases.len())
            .filter(|&c| {
                active.iter().any(|&t| {
                    let t = &targets[t];
                    self.plan.kind_of(t) == self.cases[c].kind
                        && t.at == self.cases[c].at
                        && t.confining_mpa.contains(&self.cases[c].confining_mpa)
                })
            })
            .collect();
        let jobs: Vec<(usize, usize)> = (0..seeds.len())
            .flat_map(|p| needed.iter().map(move |&c| (p, c)))
            .collect();
        let tests: Vec<Result<ModelTest>> = jobs
            .par_iter()
            .map(|&(p, c)| self.run_case(&self.cases[c], x, seeds[p]))
            .collect();
        let mut grid: Vec<Vec<Option<ModelTest>>> = vec![vec![None; self.cases.len()]; seeds.len()];
        for (&(p, c), t) in jobs.iter().zip(tests) {
            grid[p][c] = Some(t?);
        }
        Ok(self.score(x, seeds, active, &grid))
    }

    fn run_case(&self, case: &Case, x: &[f64], seed: u64) -> Result<ModelTest> {
        let model = self.case_model(case, x)?;
        let base = self
            .packings
            .get(&(case.kind, seed))
            .ok_or_else(|| err!("no packing for {} seed {seed}", kind_name(case.kind)))?;
        let gap = model.specimen.bond_gap_mm * 1e-3;
        let rebonded;
        let specimen = if gap.to_bits() == base.bond_gap_m.to_bits() {
            base
        } else {
            rebonded = base.with_bond_gap(gap);
            &rebonded
        };
        let key = run_key(&model, specimen_key(specimen), case.confining_mpa);
        if let Some(t) = self.memory.lock().unwrap().get(&key) {
            self.hits.fetch_add(1, Ordering::Relaxed);
            return Ok(t.clone());
        }
        let file = self.cache_dir.join(format!("{key:016x}.json"));
        if let Ok(text) = std::fs::read_to_string(&file)
            && let Ok(t) = serde_json::from_str::<ModelTest>(&text)
        {
            self.hits.fetch_add(1, Ordering::Relaxed);
            self.memory.lock().unwrap().insert(key, t.clone());
            return Ok(t);
        }
        let remote = self
            .executor
            .run_test(specimen, &model, case.confining_mpa, &file)
            .with_context(|| format!("{} (seed {seed})", case.label()))?;
        let t = if let Some(t) = remote {
            t
        } else {
            let t = simulate_test(specimen, &model, case.confining_mpa)
                .with_context(|| format!("{} (seed {seed})", case.label()))?;
            std::fs::create_dir_all(&self.cache_dir)
                .with_context(|| format!("creating {}", self.cache_dir.display()))?;
            crate::lab::specimen::write_atomic(&file, serde_json::to_string(&t)?.as_bytes())?;
            t
        };
        self.runs.fetch_add(1, Ordering::Relaxed);
        self.memory.lock().unwrap().insert(key, t.clone());
        Ok(t)
    }

    /// Target values and misfits from the tests (`grid[packing][case]`).
    fn score(
        &self,
        x: &[f64],
        seeds: &[u64],
        active: &[usize],
        grid: &[Vec<Option<ModelTest>>],
    ) -> Evaluation {
        let targets: Vec<Target> = active
            .iter()
            .map(|&k| self.plan.plan.targets[k].clone())
            .collect();
        let wants: Vec<f64> = active.iter().map(|&k| self.plan.values[k]).collect();
        let targets = &targets[..];
        let per: Vec<Vec<Option<f64>>> = targets
            .iter()
            .map(|t| grid.iter().map(|tests| self.observe(t, tests)).collect())
            .collect();
        let mut out = Vec::with_capacity(targets.len());
        for ((t, &want), vals) in targets.iter().zip(&wants).zip(&per) {
            let ok: Vec<f64> = vals.iter().flatten().copied().collect();
            let mean = (!ok.is_empty()).then(|| ok.iter().sum::<f64>() / ok.len() as f64);
            let sd = (ok.len() >= 2).then(|| {
                let m = mean.unwrap_or(0.0);
                (ok.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (ok.len() - 1) as f64).sqrt()
            });
            out.push(TargetValue {
                id: t.id.clone(),
                target: want,
                mean,
                sd,
                per_packing: vals.clone(),
                error: error_term(t.quantity, mean, want),
            });
        }
        let misfit = weighted_rms(targets, out.iter().map(|v| v.error));
        let misfit_per_packing = (0..seeds.len())
            .map(|p| {
                weighted_rms(
                    targets,
                    targets
                        .iter()
                        .zip(&wants)
                        .zip(&per)
                        .map(|((t, &w), v)| error_term(t.quantity, v[p], w)),
                )
            })
            .collect();
        Evaluation {
            values: x.to_vec(),
            seeds: seeds.to_vec(),
            misfit,
            misfit_per_packing,
            targets: out,
        }
    }

    /// The target's quantity from one packing's tests.
    fn observe(&self, t: &Target, tests: &[Option<ModelTest>]) -> Option<f64> {
        let kind = self.plan.kind_of(t);
        let find = |s3: f64| {
            let c = Case {
                kind,
                at: t.at.clone(),
                confining_mpa: s3,
            };
            let k = self.cases.iter().position(|x| *x == c)?;
            tests.get(k)?.as_ref()
        };
        let v = match t.quantity {
            Quantity::PeakDeviatoricStressMpa => {
                find(t.confining_mpa[0])?.peak_deviatoric_stress_mpa
            }
            Quantity::YoungsModulusGpa => find(t.confining_mpa[0])?.youngs_modulus_gpa,
            Quantity::PoissonRatio => find(t.confining_mpa[0])?.poisson_ratio,
            Quantity::AxialStrainAtPeak => find(t.confining_mpa[0])?.axial_strain_at_peak,
            Quantity::TensileCrackPercent => {
                let (tensile, shear) = find(t.confining_mpa[0])?.cracks;
                if tensile + shear == 0 {
                    return None;
                }
                100.0 * tensile as f64 / (tensile + shear) as f64
            }
            Quantity::CohesionMpa | Quantity::FrictionAngleDeg => {
                let mut s3 = Vec::new();
                let mut s1 = Vec::new();
                for &s in &t.confining_mpa {
                    let q = find(s)?.peak_deviatoric_stress_mpa;
                    s3.push(s);
                    s1.push(s + q);
                }
                let f = crate::lab::curve::mohr_coulomb(&s3, &s1)?;
                if t.quantity == Quantity::CohesionMpa {
                    f.cohesion_mpa
                } else {
                    f.friction_angle_deg
                }
            }
        };
        v.is_finite().then_some(v)
    }
}

/// e_i of the module docs.
pub fn error_term(q: Quantity, model: Option<f64>, want: f64) -> f64 {
    match model {
        Some(v) if q.relative() => (v - want) / want.abs(),
        Some(v) => (v - want) / POISSON_SCALE,
        None => MISSING_ERROR,
    }
}

fn weighted_rms(targets: &[Target], errors: impl Iterator<Item = f64>) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for (t, e) in targets.iter().zip(errors) {
        num += t.weight * e * e;
        den += t.weight;
    }
    (num / den).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_relative_except_poissons_ratio_and_a_missing_value_counts_fully() {
        let q = Quantity::PeakDeviatoricStressMpa;
        assert!((error_term(q, Some(11.0), 10.0) - 0.1).abs() < 1e-12);
        assert!((error_term(q, Some(9.0), 10.0) + 0.1).abs() < 1e-12);
        let nu = Quantity::PoissonRatio;
        assert!((error_term(nu, Some(0.30), 0.25) - 0.05 / POISSON_SCALE).abs() < 1e-12);
        assert_eq!(error_term(q, None, 10.0), MISSING_ERROR);
    }
}

//! Running a model against measurements: the evaluator behind `compare`, `diagnose` and
//! `calibrate`.
//!
//! - **One specimen per study.** The specimen is generated once from the starting model (or loaded)
//!   and reused for every candidate model, as a PFC calibration reuses one packing: differences
//!   between candidates are then the micro-parameters and effects, not packing scatter.
//! - **Runs** are triaxial (or UCS at σ3 = 0) tests at the measured confinements, spread over the
//!   cores (one thread each; results are bit-identical for any thread count), and cached by a hash
//!   of (model, specimen, σ3) — in memory, and on disk when a cache folder is given — so repeated
//!   evaluations cost nothing and [`Evaluator::runs`] counts only real simulations. With a remote
//!   executor ([`Evaluator::with_executor`], [`crate::exec`]) the runs missing from the cache go
//!   to the cluster as one batch and come back through the cache folder.
//! - **Misfit.** Per test, with measured (m) and model values: curve RMSE of the deviatoric stress
//!   over the measured points up to the measured peak (model curve interpolated; beyond the model's
//!   last point its last value is held) divided by the measured peak; relative errors of peak,
//!   axial strain at peak (× [`STRAIN_AT_PEAK_WEIGHT`]) and
//!   E; absolute error of ν divided by [`POISSON_SCALE`]. Where a curve is measured, peak, secant
//!   E30 and ν30 of measurement and model are derived by the same procedure ([`curve_summary`]) from
//!   the measured curve and from the model curve sampled at the measured strains, so a model equal
//!   to the truth differs only by the measurement noise ([`summaries_at`]). Each available term is squared; the misfit is the root of their mean over
//!   terms and tests (dimensionless; 0.05 ≈ "5 % off on average").

use crate::effects::Effect;
use crate::exec::Executor;
use crate::genesis::Specimen;
use crate::measure::{CurvePoint, curve_properties};
use crate::measured::{MeasuredSummary, Measurements};
use crate::protocol::{TestKind, TestRun};
use crate::run::{RunConfig, SpareCores, prepare_specimen};
use anyhow::{Context, Result, anyhow, bail};
use serde::Serialize;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// One simulated test.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct ModelTest {
    /// Confining stress [MPa].
    pub confining_mpa: f64,
    /// Stress–strain curve from the start of axial loading.
    pub curve: Vec<CurvePoint>,
    /// Peak deviatoric stress [MPa] (NaN without a curve).
    pub peak_deviatoric_stress_mpa: f64,
    /// Axial strain at peak [-].
    pub axial_strain_at_peak: f64,
    /// Tangent Young's modulus at 50 % of peak [GPa].
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
    /// Tensile and shear cracks during loading.
    pub cracks: (u64, u64),
}

impl ModelTest {
    /// Summary numbers in the measurement format (for uniform comparisons).
    pub fn summary(&self) -> MeasuredSummary {
        let f = |x: f64| x.is_finite().then_some(x);
        MeasuredSummary {
            test_id: None,
            confining_mpa: self.confining_mpa,
            peak_deviatoric_stress_mpa: f(self.peak_deviatoric_stress_mpa),
            youngs_modulus_gpa: f(self.youngs_modulus_gpa),
            poisson_ratio: f(self.poisson_ratio),
            axial_strain_at_peak: f(self.axial_strain_at_peak),
        }
    }

    /// Lateral strain at axial strain `e` (linear interpolation; held after the last point).
    pub fn lateral_at(&self, e: f64) -> f64 {
        interpolate(&self.curve, e, |p| p.lateral_strain)
    }

    /// Deviatoric stress at axial strain `e` (linear interpolation; held after the last point).
    pub fn stress_at(&self, e: f64) -> f64 {
        interpolate(&self.curve, e, |p| p.deviatoric_stress_mpa)
    }
}

fn interpolate(c: &[CurvePoint], e: f64, f: impl Fn(&CurvePoint) -> f64) -> f64 {
    if c.is_empty() {
        return f64::NAN;
    }
    if e <= c[0].axial_strain {
        return f(&c[0]);
    }
    let k = c.partition_point(|p| p.axial_strain < e);
    if k >= c.len() {
        return f(&c[c.len() - 1]);
    }
    let (a, b) = (&c[k - 1], &c[k]);
    let t = (e - a.axial_strain) / (b.axial_strain - a.axial_strain).max(f64::MIN_POSITIVE);
    f(a) + t * (f(b) - f(a))
}

/// Weight of the strain-at-peak term: a flat-topped peak makes its arg-max move by 10–20 % between
/// runs that differ by 0.1 % in one stiffness, so it counts half.
pub const STRAIN_AT_PEAK_WEIGHT: f64 = 0.5;

/// A Poisson's-ratio difference of this size counts like a 100 % relative error in the misfit (ν is
/// a small ratio of small strains, the least certain of the derived properties).
pub const POISSON_SCALE: f64 = 0.25;

/// Errors of one test (None where the measurement lacks the quantity).
#[derive(Debug, Clone, Default, Serialize)]
pub struct TestErrors {
    /// σ3 [MPa].
    pub confining_mpa: f64,
    /// Curve RMSE [MPa].
    pub curve_rmse_mpa: Option<f64>,
    /// Curve RMSE ÷ measured peak [-].
    pub curve_rmse_rel: Option<f64>,
    /// (model − measured)/measured peak [-].
    pub peak_rel: Option<f64>,
    /// (model − measured)/measured strain at peak [-].
    pub strain_at_peak_rel: Option<f64>,
    /// (model − measured)/measured E [-].
    pub modulus_rel: Option<f64>,
    /// model − measured ν [-].
    pub poisson_abs: Option<f64>,
}

impl TestErrors {
    /// The squared misfit terms of this test.
    fn terms(&self) -> Vec<f64> {
        [
            self.curve_rmse_rel,
            self.peak_rel,
            self.strain_at_peak_rel.map(|x| x * STRAIN_AT_PEAK_WEIGHT),
            self.modulus_rel,
            self.poisson_abs.map(|d| d / POISSON_SCALE),
        ]
        .into_iter()
        .flatten()
        .filter(|x| x.is_finite())
        .map(|x| x * x)
        .collect()
    }
}

/// Errors of a model against a set of measurements.
#[derive(Debug, Clone, Serialize)]
pub struct Misfit {
    /// Root-mean-square of all terms [-].
    pub total: f64,
    /// Number of terms (data points) in the total.
    pub terms: usize,
    /// Per test.
    pub tests: Vec<TestErrors>,
}

impl Misfit {
    /// RMS of one kind of term over the tests (None when no test has it).
    pub fn rms(&self, f: impl Fn(&TestErrors) -> Option<f64>) -> Option<f64> {
        let v: Vec<f64> = self
            .tests
            .iter()
            .filter_map(&f)
            .filter(|x| x.is_finite())
            .collect();
        (!v.is_empty()).then(|| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt())
    }
}

fn rel(model: f64, measured: Option<f64>) -> Option<f64> {
    let m = measured?;
    (m != 0.0 && model.is_finite()).then(|| (model - m) / m.abs())
}

/// The model's test seen through the measurement: its curve sampled at the measured axial
/// strains (deviatoric stress and, where measured, lateral strain), so that peak, E and ν are
/// derived from model and measurement by the same procedure
/// ([`crate::measured::MeasuredCurve::derived_summary`]) at the same resolution.
pub fn as_measured(
    model: &ModelTest,
    like: &crate::measured::MeasuredCurve,
) -> crate::measured::MeasuredCurve {
    let points = like
        .points
        .iter()
        .map(|p| crate::measured::MeasuredPoint {
            axial_strain: p.axial_strain,
            deviatoric_stress_mpa: model.stress_at(p.axial_strain),
            lateral_strain: p.lateral_strain.map(|_| model.lateral_at(p.axial_strain)),
            volumetric_strain: None,
            cracks: None,
        })
        .collect();
    crate::measured::MeasuredCurve {
        test_id: format!("model {}", like.test_id),
        confining_mpa: like.confining_mpa,
        points,
        source: like.source.clone(),
    }
}

/// Fraction of the peak at which [`curve_summary`] takes its secant modulus and Poisson's ratio.
pub const SECANT_LEVEL: f64 = 0.3;

/// Robust summary of a curve for the misfit: peak (largest q) and its strain; **secant** modulus
/// E30 = (q30 − q0)/(ε30 − ε0) at the first crossing of [`SECANT_LEVEL`] × peak on the rising
/// branch (interpolated; 0 = first point); secant ν30 = −(ε_lat(ε30) − ε_lat,0)/(ε30 − ε0) when the
/// lateral strain is known. Why not the tangent at 50 %: bonded specimens under 9 MPa yield near
/// half their peak (a bond-breakage plateau, then frictional hardening), so the 50 % point sits on
/// the plateau and its tangent (and even its secant) jumped by 50 % between two runs differing by
/// 15 % in one stiffness; at 30 % of peak the curve is still on its first, elastic branch.
pub fn curve_summary(c: &crate::measured::MeasuredCurve) -> MeasuredSummary {
    let mut out = MeasuredSummary {
        test_id: Some(c.test_id.clone()),
        confining_mpa: c.confining_mpa,
        peak_deviatoric_stress_mpa: None,
        youngs_modulus_gpa: None,
        poisson_ratio: None,
        axial_strain_at_peak: None,
    };
    let pts = &c.points;
    let Some((ip, peak)) = pts
        .iter()
        .enumerate()
        .map(|(k, p)| (k, p.deviatoric_stress_mpa))
        .fold(None, |a: Option<(usize, f64)>, b| match a {
            Some(a) if a.1 >= b.1 => Some(a),
            _ => Some(b),
        })
    else {
        return out;
    };
    out.peak_deviatoric_stress_mpa = Some(peak);
    out.axial_strain_at_peak = Some(pts[ip].axial_strain);
    let p0 = &pts[0];
    let half = p0.deviatoric_stress_mpa.min(SECANT_LEVEL * peak) * (1.0 - SECANT_LEVEL)
        + SECANT_LEVEL * peak;
    let Some(k) = (1..=ip).find(|&k| pts[k].deviatoric_stress_mpa >= half) else {
        return out;
    };
    let (a, b) = (&pts[k - 1], &pts[k]);
    let dq = b.deviatoric_stress_mpa - a.deviatoric_stress_mpa;
    let t = if dq > 0.0 {
        ((half - a.deviatoric_stress_mpa) / dq).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let e50 = a.axial_strain + t * (b.axial_strain - a.axial_strain);
    let de = e50 - p0.axial_strain;
    if de > 0.0 {
        out.youngs_modulus_gpa = Some((half - p0.deviatoric_stress_mpa) / de * 1e-3);
        if let (Some(la), Some(lb), Some(l0)) =
            (a.lateral_strain, b.lateral_strain, p0.lateral_strain)
        {
            let lat = la + t * (lb - la);
            out.poisson_ratio = Some(-(lat - l0) / de);
        }
    }
    out
}

/// The measured and the model summary compared at σ3: with a measured curve, [`curve_summary`] of
/// the measured curve and of the model curve sampled at the measured strains ([`as_measured`]);
/// otherwise the summary table's values and the model's own curve properties (tangent E50, as in
/// `rockdem run` reports).
pub fn summaries_at(
    measured: &Measurements,
    t: &ModelTest,
) -> Option<(MeasuredSummary, MeasuredSummary)> {
    match measured.curve_at(t.confining_mpa) {
        Some(c) => Some((curve_summary(c), curve_summary(&as_measured(t, c)))),
        None => Some((measured.summary_at(t.confining_mpa)?, t.summary())),
    }
}

/// Errors of simulated tests against the measurements (matched by σ3).
pub fn misfit(measured: &Measurements, model: &[ModelTest]) -> Misfit {
    let mut tests = Vec::new();
    let mut terms = Vec::new();
    for t in model {
        let s3 = t.confining_mpa;
        let pair = summaries_at(measured, t);
        let mut e = TestErrors {
            confining_mpa: s3,
            ..Default::default()
        };
        if let Some(c) = measured.curve_at(s3) {
            let peak = c
                .points
                .iter()
                .map(|p| p.deviatoric_stress_mpa)
                .fold(f64::NEG_INFINITY, f64::max);
            // Up to the measured peak: the post-peak branch of a small bonded specimen is chaotic
            // (it follows the order in which bonds break), so it is reported by `compare` per
            // phase but kept out of the misfit that diagnosis and calibration minimise.
            let kpeak = c
                .points
                .iter()
                .position(|p| p.deviatoric_stress_mpa == peak)
                .unwrap_or(c.points.len() - 1);
            let pre = &c.points[..=kpeak];
            let rmse = (pre
                .iter()
                .map(|p| (t.stress_at(p.axial_strain) - p.deviatoric_stress_mpa).powi(2))
                .sum::<f64>()
                / pre.len() as f64)
                .sqrt();
            e.curve_rmse_mpa = Some(rmse);
            e.curve_rmse_rel = (peak > 0.0).then(|| rmse / peak);
        }
        if let Some((s, ms)) = pair {
            let nan = f64::NAN;
            e.peak_rel = rel(
                ms.peak_deviatoric_stress_mpa.unwrap_or(nan),
                s.peak_deviatoric_stress_mpa,
            );
            e.strain_at_peak_rel = rel(
                ms.axial_strain_at_peak.unwrap_or(nan),
                s.axial_strain_at_peak,
            );
            e.modulus_rel = rel(ms.youngs_modulus_gpa.unwrap_or(nan), s.youngs_modulus_gpa);
            e.poisson_abs = match (s.poisson_ratio, ms.poisson_ratio) {
                (Some(m), Some(v)) if v.is_finite() => Some(v - m),
                _ => None,
            };
        }
        terms.extend(e.terms());
        tests.push(e);
    }
    let total = if terms.is_empty() {
        f64::NAN
    } else {
        (terms.iter().sum::<f64>() / terms.len() as f64).sqrt()
    };
    Misfit {
        total,
        terms: terms.len(),
        tests,
    }
}

/// Runs models on one specimen, in parallel, with caching.
pub struct Evaluator {
    specimen: Specimen,
    jobs: usize,
    cache_dir: Option<PathBuf>,
    memory: Mutex<HashMap<u64, ModelTest>>,
    runs: AtomicUsize,
    cache_hits: AtomicUsize,
    executor: Arc<Executor>,
}

/// One evaluator per packing: genesis seeds `model.specimen.seed`, +1, … (`count` of them), all
/// caching in `cache_dir` (run keys include the specimen). A model that loads its specimen from
/// a file has one packing.
pub fn packings(
    model: &RunConfig,
    count: usize,
    jobs: usize,
    cache_dir: Option<PathBuf>,
) -> Result<Vec<Evaluator>> {
    if count > 1 && model.specimen_path.is_some() {
        bail!(
            "{count} packings were asked for, but the model loads its one specimen from a file \
             (`specimen_path`); use one packing, or remove `specimen_path` to generate packings"
        );
    }
    (0..count.max(1) as u64)
        .map(|k| {
            let mut m = model.clone();
            m.specimen.seed = model.specimen.seed.wrapping_add(k);
            Evaluator::new(&m, jobs, cache_dir.clone())
        })
        .collect()
}

/// Hash of a specimen's spheres and bonds (part of every run key).
pub fn specimen_key(specimen: &Specimen) -> u64 {
    let s = &specimen.spheres;
    let mut bytes = Vec::with_capacity(s.radii.len() * 32);
    for (p, r) in s.positions.iter().zip(&s.radii) {
        for c in p.iter().chain(std::iter::once(r)) {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for &(i, j) in &specimen.bonds {
        bytes.extend_from_slice(&i.to_le_bytes());
        bytes.extend_from_slice(&j.to_le_bytes());
    }
    crate::run::fnv1a(&bytes)
}

/// Hash of everything that decides a run's result, including the engine's
/// [`crate::engine::RESULTS_VERSION`]: a cache written by an engine that sums in another order
/// is not reused.
pub fn run_key(model: &RunConfig, specimen_key: u64, sigma3: f64) -> u64 {
    run_key_for_engine(model, specimen_key, sigma3, crate::engine::RESULTS_VERSION)
}

fn run_key_for_engine(
    model: &RunConfig,
    specimen_key: u64,
    sigma3: f64,
    engine_results_version: u32,
) -> u64 {
    let mut m = model.clone();
    m.name = String::new();
    m.output = Default::default();
    m.engine.threads = 1;
    let text = serde_json::to_string(&(
        m,
        specimen_key,
        sigma3.to_bits(),
        env!("CARGO_PKG_VERSION"),
        engine_results_version,
    ))
    .expect("configs serialise");
    crate::run::fnv1a(text.as_bytes())
}

#[cfg(test)]
mod key_tests {
    use super::*;

    /// Regression: the run cache was keyed by the package version only, so results cached by an
    /// engine with another summation order (same package version) were reused.
    #[test]
    fn model_cache_key_changes_with_the_engine_results_version() {
        let m = RunConfig::default();
        let v = crate::engine::RESULTS_VERSION;
        assert_eq!(run_key(&m, 1, 3e6), run_key_for_engine(&m, 1, 3e6, v));
        assert_ne!(
            run_key_for_engine(&m, 1, 3e6, v),
            run_key_for_engine(&m, 1, 3e6, v + 1)
        );
        // Threads never change a result, so they never change the key.
        let mut two = m.clone();
        two.engine.threads = 2;
        assert_eq!(run_key(&m, 1, 3e6), run_key(&two, 1, 3e6));
    }
}

impl Evaluator {
    /// Prepare the specimen of `model` (generated or loaded) once.
    pub fn new(model: &RunConfig, jobs: usize, cache_dir: Option<PathBuf>) -> Result<Self> {
        let (m, e) = model.validate()?;
        let e = crate::config::EngineParams { threads: 1, ..e };
        let specimen = prepare_specimen(model, &m, &e).context("preparing the specimen")?;
        Ok(Self::with_specimen(specimen, jobs, cache_dir))
    }

    /// Use this specimen for every run.
    pub fn with_specimen(specimen: Specimen, jobs: usize, cache_dir: Option<PathBuf>) -> Self {
        let jobs = if jobs == 0 {
            crate::args::cores()
        } else {
            jobs
        };
        Self {
            specimen,
            jobs,
            cache_dir,
            memory: Mutex::new(HashMap::new()),
            runs: AtomicUsize::new(0),
            cache_hits: AtomicUsize::new(0),
            executor: Executor::local(),
        }
    }

    /// Run the tests through `executor` (a remote one needs a cache folder: the results come
    /// back through it).
    pub fn with_executor(mut self, executor: Arc<Executor>) -> Result<Self> {
        if !executor.is_local() && self.cache_dir.is_none() {
            bail!(
                "the {} executor needs a cache folder for its results",
                executor.name()
            );
        }
        self.executor = executor;
        Ok(self)
    }

    /// The executor the tests run on.
    pub fn executor(&self) -> &Executor {
        &self.executor
    }

    /// The specimen every run uses.
    pub fn specimen(&self) -> &Specimen {
        &self.specimen
    }

    /// Simulations actually run so far.
    pub fn runs(&self) -> usize {
        self.runs.load(Ordering::Relaxed)
    }

    /// Results served from the cache so far.
    pub fn cache_hits(&self) -> usize {
        self.cache_hits.load(Ordering::Relaxed)
    }

    fn specimen_key(&self) -> u64 {
        specimen_key(&self.specimen)
    }

    /// Run every (model, σ3) pair; results in the same order as `models`, then σ3.
    pub fn evaluate_many(
        &self,
        models: &[RunConfig],
        sigma3_mpa: &[f64],
    ) -> Result<Vec<Vec<ModelTest>>> {
        let skey = self.specimen_key();
        let jobs: Vec<(usize, usize, u64)> = models
            .iter()
            .enumerate()
            .flat_map(|(mi, m)| {
                sigma3_mpa
                    .iter()
                    .enumerate()
                    .map(move |(si, &s3)| (mi, si, run_key(m, skey, s3)))
            })
            .collect();
        let next = AtomicUsize::new(0);
        let results: Mutex<HashMap<(usize, usize), Result<ModelTest, String>>> =
            Mutex::new(HashMap::new());
        // A remote executor gets every run at once (one batch); here, one worker per core.
        let workers = if self.executor.is_local() {
            self.jobs.min(jobs.len()).max(1)
        } else {
            jobs.len().max(1)
        };
        // One core per worker; idle cores (and those of workers that run out of jobs) go to the
        // runs still going, so a model at 3 confinements on 2 cores does not end on one core.
        let spare = SpareCores::new(self.jobs.saturating_sub(workers));
        std::thread::scope(|s| {
            for _ in 0..workers {
                s.spawn(|| {
                    let mut cores_held = 1;
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&(mi, si, key)) = jobs.get(k) else {
                            break;
                        };
                        let r = self
                            .cached_or_run(
                                &models[mi],
                                sigma3_mpa[si],
                                key,
                                (&spare, &mut cores_held),
                            )
                            .map_err(|e| format!("{e:#}"));
                        results.lock().unwrap().insert((mi, si), r);
                    }
                    spare.give(cores_held);
                });
            }
        });
        let mut results = results.into_inner().unwrap();
        let mut out = Vec::with_capacity(models.len());
        for (mi, m) in models.iter().enumerate() {
            let mut row = Vec::with_capacity(sigma3_mpa.len());
            for (si, s3) in sigma3_mpa.iter().enumerate() {
                let r = results.remove(&(mi, si)).expect("every job ran");
                row.push(
                    r.map_err(|e| anyhow!("model `{}` at sigma3 = {s3} MPa failed: {e}", m.name))?,
                );
            }
            out.push(row);
        }
        Ok(out)
    }

    /// Run one model at every σ3.
    pub fn evaluate(&self, model: &RunConfig, sigma3_mpa: &[f64]) -> Result<Vec<ModelTest>> {
        Ok(self
            .evaluate_many(std::slice::from_ref(model), sigma3_mpa)?
            .remove(0))
    }

    fn cached_or_run(
        &self,
        model: &RunConfig,
        sigma3: f64,
        key: u64,
        cores: (&SpareCores, &mut usize),
    ) -> Result<ModelTest> {
        if let Some(t) = self.memory.lock().unwrap().get(&key) {
            self.cache_hits.fetch_add(1, Ordering::Relaxed);
            return Ok(t.clone());
        }
        let file = self
            .cache_dir
            .as_ref()
            .map(|d| d.join(format!("{key:016x}.json")));
        if let Some(f) = &file
            && let Ok(text) = std::fs::read_to_string(f)
            && let Ok(t) = serde_json::from_str::<ModelTest>(&text)
        {
            self.cache_hits.fetch_add(1, Ordering::Relaxed);
            self.memory.lock().unwrap().insert(key, t.clone());
            return Ok(t);
        }
        if let Some(f) = &file
            && let Some(t) = self.executor.run_test(&self.specimen, model, sigma3, f)?
        {
            self.runs.fetch_add(1, Ordering::Relaxed);
            self.memory.lock().unwrap().insert(key, t.clone());
            return Ok(t);
        }
        let t = self.simulate(model, sigma3, cores)?;
        self.runs.fetch_add(1, Ordering::Relaxed);
        if let Some(f) = &file {
            if let Some(d) = f.parent() {
                std::fs::create_dir_all(d)
                    .with_context(|| format!("creating cache folder {}", d.display()))?;
            }
            crate::specimen::write_atomic(f, serde_json::to_string(&t)?.as_bytes())?;
        }
        self.memory.lock().unwrap().insert(key, t.clone());
        Ok(t)
    }

    fn simulate(
        &self,
        model: &RunConfig,
        sigma3: f64,
        (spare, cores_held): (&SpareCores, &mut usize),
    ) -> Result<ModelTest> {
        simulate_with(&self.specimen, model, sigma3, *cores_held, |run| {
            spare.top_up(&mut run.sim, cores_held)?;
            Ok(())
        })
    }
}

/// One test of `model` on `specimen` at σ3 (UCS at σ3 = 0) on one thread.
pub fn simulate_test(specimen: &Specimen, model: &RunConfig, sigma3: f64) -> Result<ModelTest> {
    simulate_with(specimen, model, sigma3, 1, |_| Ok(()))
}

/// [`simulate_test`] on `threads` threads (the same bits for any thread count).
pub fn simulate_test_on(
    specimen: &Specimen,
    model: &RunConfig,
    sigma3: f64,
    threads: usize,
) -> Result<ModelTest> {
    simulate_with(specimen, model, sigma3, threads.max(1), |_| Ok(()))
}

/// One test, calling `between` after every chunk of steps (e.g. to add idle cores).
fn simulate_with(
    specimen: &Specimen,
    model: &RunConfig,
    sigma3: f64,
    threads: usize,
    mut between: impl FnMut(&mut TestRun) -> Result<()>,
) -> Result<ModelTest> {
    let (material, engine) = model.validate()?;
    let engine = crate::config::EngineParams { threads, ..engine };
    let mut test = model.test.clone();
    if sigma3 == 0.0 {
        test.kind = TestKind::Ucs;
    } else if test.kind == TestKind::Ucs {
        bail!("the model's test is UCS but a measurement has sigma3 = {sigma3} MPa");
    }
    let mut run =
        TestRun::with_effects(specimen, &material, &engine, &test, sigma3, &model.effects)?;
    while !run.is_done() {
        run.advance(5_000)?;
        between(&mut run)?;
    }
    let props = curve_properties(&run.curve);
    let nan = f64::NAN;
    Ok(ModelTest {
        confining_mpa: sigma3,
        curve: run.curve.clone(),
        peak_deviatoric_stress_mpa: props.map(|p| p.peak_deviatoric_stress_mpa).unwrap_or(nan),
        axial_strain_at_peak: props.map(|p| p.axial_strain_at_peak).unwrap_or(nan),
        youngs_modulus_gpa: props.map(|p| p.youngs_modulus_tangent50_gpa).unwrap_or(nan),
        poisson_ratio: props.map(|p| p.poisson_ratio).unwrap_or(nan),
        cracks: run.loading_cracks(),
    })
}

/// Names of the model parameters that can be set by [`set_parameter`] besides every numeric
/// `material.*` key: tied moduli and stiffness ratios as the paper sweeps them.
pub const TIED_PARAMETERS: &[(&str, &str)] = &[
    (
        "material.modulus_gpa",
        "E* of the contact and Ē* of the bond together (the paper's E*)",
    ),
    (
        "material.stiffness_ratio",
        "κ* of the contact and κ̄* of the bond together (the paper's κ*)",
    ),
];

/// Read a model parameter: `material.<key>` (any numeric key of `[material]`), a tied parameter
/// ([`TIED_PARAMETERS`]) or `effects.<kind>.<parameter>`.
pub fn get_parameter(model: &RunConfig, name: &str) -> Result<f64> {
    match name {
        "material.modulus_gpa" => return Ok(model.material.bond_modulus_gpa),
        "material.stiffness_ratio" => return Ok(model.material.bond_stiffness_ratio),
        "specimen.bond_gap_mm" => return Ok(model.specimen.bond_gap_mm),
        _ => {}
    }
    if let Some(key) = name.strip_prefix("material.") {
        let v = serde_json::to_value(&model.material)?;
        return v
            .get(key)
            .and_then(|x| x.as_f64())
            .ok_or_else(|| anyhow!("unknown model parameter `{name}`: no numeric material.{key}"));
    }
    if let Some(rest) = name.strip_prefix("effects.") {
        let (kind, p) = rest
            .split_once('.')
            .ok_or_else(|| anyhow!("`{name}`: expected effects.<kind>.<parameter>"))?;
        let e = find_effect(&model.effects, kind)
            .ok_or_else(|| anyhow!("`{name}`: the model has no effect `{kind}`"))?;
        let v = serde_json::to_value(e)?;
        return v
            .get(p)
            .and_then(|x| x.as_f64())
            .ok_or_else(|| anyhow!("`{name}`: effect `{kind}` has no numeric parameter `{p}`"));
    }
    bail!(
        "unknown model parameter `{name}` (use material.<key>, material.modulus_gpa, material.stiffness_ratio, specimen.bond_gap_mm or effects.<kind>.<parameter>)"
    )
}

/// `model` with E* and Ē* together (`material.modulus_gpa`) scaled by each of `factors`: twins
/// with no physical difference, whose misfits measure a bonded specimen's run-to-run scatter
/// (used by [`crate::diagnose::diagnose`] and the hidden-effect tests).
pub fn modulus_twins(model: &RunConfig, factors: &[f64]) -> Result<Vec<RunConfig>> {
    let e0 = get_parameter(model, "material.modulus_gpa")?;
    factors
        .iter()
        .map(|f| {
            let mut m = model.clone();
            set_parameter(&mut m, "material.modulus_gpa", e0 * f)?;
            Ok(m)
        })
        .collect()
}

/// Set a model parameter (see [`get_parameter`]); the result is validated.
pub fn set_parameter(model: &mut RunConfig, name: &str, value: f64) -> Result<()> {
    match name {
        "material.modulus_gpa" => {
            model.material.bond_modulus_gpa = value;
            model.material.contact_modulus_gpa = value;
        }
        "material.stiffness_ratio" => {
            model.material.bond_stiffness_ratio = value;
            model.material.contact_stiffness_ratio = value;
        }
        // The one specimen setting that does not change the packing: bonds are re-listed on it
        // (crate::genesis::Specimen::with_bond_gap).
        "specimen.bond_gap_mm" => {
            model.specimen.bond_gap_mm = value;
            model.specimen.validate()?;
        }
        _ => {
            if let Some(key) = name.strip_prefix("material.") {
                let mut v = serde_json::to_value(&model.material)?;
                match v.get_mut(key) {
                    Some(x) if x.is_number() => *x = serde_json::json!(value),
                    _ => bail!("unknown model parameter `{name}`: no numeric material.{key}"),
                }
                model.material = serde_json::from_value(v)?;
            } else if let Some(rest) = name.strip_prefix("effects.") {
                let (kind, p) = rest
                    .split_once('.')
                    .ok_or_else(|| anyhow!("`{name}`: expected effects.<kind>.<parameter>"))?;
                let e = model
                    .effects
                    .iter_mut()
                    .find(|e| e.kind() == kind)
                    .ok_or_else(|| anyhow!("`{name}`: the model has no effect `{kind}`"))?;
                e.get_mut().set_parameter(p, value)?;
            } else {
                bail!("unknown model parameter `{name}`");
            }
        }
    }
    model.validate()?;
    Ok(())
}

/// The effect of this kind in a list.
pub fn find_effect<'a>(effects: &'a [Effect], kind: &str) -> Option<&'a Effect> {
    effects.iter().find(|e| e.kind() == kind)
}

/// A short stable hash of a model (for the history file).
pub fn model_hash(model: &RunConfig) -> String {
    let mut m = model.clone();
    m.name = String::new();
    m.output = Default::default();
    m.engine.threads = 1;
    format!(
        "{:016x}",
        crate::run::fnv1a(serde_json::to_string(&m).expect("serialise").as_bytes())
    )
}

/// Synthetic "lab" curves from simulated tests: each curve resampled at `points` evenly spaced
/// axial strains from the first to the last simulated strain, with independent Gaussian noise of
/// standard deviation `noise_rel` × the test's peak on the deviatoric stress and `noise_rel` × the
/// local magnitude on the lateral strain (a gauge of relative accuracy), seeded. Written as a curves CSV ([`crate::measured`] format)
/// via a temporary file. Used by the hidden-effect tests and `rockdem synthesize`.
pub fn write_synthetic_curves(
    path: &std::path::Path,
    tests: &[ModelTest],
    noise_rel: f64,
    seed: u64,
    points: usize,
) -> Result<()> {
    use rand::SeedableRng;
    use rand_distr_free::normal;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = String::from(
        "# synthetic measurements written by rockdem (model curves + Gaussian noise)\n\
         test_id,confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain\n",
    );
    for t in tests {
        if t.curve.len() < 2 {
            bail!("no curve at sigma3 = {} MPa", t.confining_mpa);
        }
        let e0 = t.curve[0].axial_strain.max(0.0);
        let e1 = t.curve[t.curve.len() - 1].axial_strain;
        let peak = t.peak_deviatoric_stress_mpa;
        for k in 1..=points {
            let e = e0 + (e1 - e0) * k as f64 / points as f64;
            let q = t.stress_at(e) + noise_rel * peak * normal(&mut rng);
            let lat = t.lateral_at(e);
            let lat = lat + noise_rel * lat.abs() * normal(&mut rng);
            out.push_str(&format!(
                "s3_{},{},{:.9e},{:.9e},{:.9e}\n",
                t.confining_mpa, t.confining_mpa, e, q, lat
            ));
        }
    }
    crate::specimen::write_atomic(path, out.as_bytes())?;
    Ok(())
}

/// A standard normal draw (Box–Muller) from any RNG, without an extra crate.
mod rand_distr_free {
    use rand::RngExt;

    pub fn normal(rng: &mut impl rand::Rng) -> f64 {
        let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = rng.random_range(0.0..1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

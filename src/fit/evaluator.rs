//! The evaluator behind `compare`, `diagnose` and `calibrate`: models run on one specimen, in
//! parallel, cached (the misfit itself is in [`crate::fit::plan::misfit`]).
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

use crate::error::{Context, Result};
use crate::exec::Executor;
use crate::lab::genesis::Specimen;
use crate::lab::simulate::{ModelTest, run_key, simulate_with, specimen_key};
use crate::lab::study::{RunConfig, SpareCores, prepare_specimen};
use crate::{bail, err};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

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
    packings_from(model, 0, count, jobs, cache_dir)
}

/// [`packings`] from genesis seed `model.specimen.seed + first` on: `first` = the number of
/// packings a fit used gives packings it never saw.
pub fn packings_from(
    model: &RunConfig,
    first: u64,
    count: usize,
    jobs: usize,
    cache_dir: Option<PathBuf>,
) -> Result<Vec<Evaluator>> {
    if first > 0 && model.specimen_path.is_some() {
        bail!(
            "packings after the first were asked for (e.g. --fresh-packings), but the model loads \
             its one specimen from a file (`specimen_path`): remove `specimen_path` to generate \
             packings"
        );
    }
    if count > 1 && model.specimen_path.is_some() {
        bail!(
            "{count} packings were asked for, but the model loads its one specimen from a file \
             (`specimen_path`); use one packing, or remove `specimen_path` to generate packings"
        );
    }
    (first..first + count.max(1) as u64)
        .map(|k| {
            let mut m = model.clone();
            m.specimen.seed = model.specimen.seed.wrapping_add(k);
            Evaluator::new(&m, jobs, cache_dir.clone())
        })
        .collect()
}

impl Evaluator {
    /// Prepare the specimen of `model` (generated or loaded) once.
    pub fn new(model: &RunConfig, jobs: usize, cache_dir: Option<PathBuf>) -> Result<Self> {
        let (m, e) = model.validate()?;
        let e = crate::lab::config::EngineParams { threads: 1, ..e };
        let specimen = prepare_specimen(model, &m, &e).context("preparing the specimen")?;
        Ok(Self::with_specimen(specimen, jobs, cache_dir))
    }

    /// Use this specimen for every run.
    pub fn with_specimen(specimen: Specimen, jobs: usize, cache_dir: Option<PathBuf>) -> Self {
        let jobs = if jobs == 0 {
            crate::exec::cores()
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
        let results: Mutex<HashMap<(usize, usize), std::result::Result<ModelTest, String>>> =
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
                    r.map_err(|e| err!("model `{}` at sigma3 = {s3} MPa failed: {e}", m.name))?,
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
            crate::lab::specimen::write_atomic(f, serde_json::to_string(&t)?.as_bytes())?;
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

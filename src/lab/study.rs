//! `rockdem run`: a whole lab study from one config file: specimen (generated or loaded), one test
//! per confining stress (run in parallel across cores), macro properties, Mohr–Coulomb fit, result
//! files and a report. [`run_study`] is the library's entry point for a whole study: it prints
//! nothing and tells an [`Observer`] what happens (progress, curve points, cracks, finished tests).
//!
//! The embedded default config ([`DEFAULT_CONFIG`], `configs/gpm-paper.toml`) is the paper's GPM
//! specimen at σ3 = 3, 6, 9 MPa with its Table 1 reconstructed by `rockdem fit
//! reference/table1-fit.toml` (the header of the file records how); the values the text alone
//! implies are `configs/gpm-text-implied.toml`.

use crate::error::{Error, Result};
use crate::lab::config::{EngineParams, Material};
use crate::lab::curve::{CurveProperties, curve_properties, mohr_coulomb};
use crate::lab::genesis::{Specimen, generate};
use crate::lab::observe::{Observer, TestProgress};
use crate::lab::output::{write_cracks, write_curve, write_vtk};
use crate::lab::protocol::{Phase, TestKind, TestRun};
use crate::lab::run_dir::{Opened, RunDir};
use crate::lab::specimen::write_atomic;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

pub use crate::lab::config::{
    DEFAULT_CONFIG, MIN_STUDY_STRAIN, OutputConfig, RunConfig, validate_name,
};
pub use checkpoint::{Checkpoints, config_key, fnv1a};

mod checkpoint;

mod summary;
pub use summary::{Parallelism, SpecimenSummary, StudySummary, TestSummary};

/// Obtain the specimen: load it, or generate it. Either way the packing is checked for
/// plausibility first ([`crate::lab::specimen_check`]): an implausible one is refused with the lines
/// of the file at fault, and warnings go to standard error ([`prepare_specimen_with`] gives them to
/// an observer instead).
pub fn prepare_specimen(
    cfg: &RunConfig,
    material: &Material,
    engine: &EngineParams,
) -> Result<Specimen> {
    prepare_specimen_with(cfg, material, engine, &crate::lab::observe::Stderr)
}

/// [`prepare_specimen`], with its warnings given to `observer` as notices.
pub fn prepare_specimen_with(
    cfg: &RunConfig,
    material: &Material,
    engine: &EngineParams,
    observer: &dyn Observer,
) -> Result<Specimen> {
    use crate::lab::specimen_check::validate_spheres;
    let gap = cfg.specimen.bond_gap_mm * 1e-3;
    let (specimen, warnings) = match &cfg.specimen_path {
        Some(p) if p.is_file() => {
            let (spheres, lines) = crate::lab::specimen::read_csv_with_lines(p)?;
            let w = validate_spheres(&spheres, Some(&lines), gap, &p.display().to_string())?;
            (Specimen::from_spheres(spheres, &cfg.specimen)?, w)
        }
        Some(p) => {
            let csv = p.join("spheres.csv");
            let w = match crate::lab::specimen::read_csv_with_lines(&csv) {
                Ok((raw, lines)) => {
                    validate_spheres(&raw, Some(&lines), gap, &csv.display().to_string())?
                }
                Err(_) => Vec::new(), // Specimen::read reports the unreadable folder.
            };
            (Specimen::read(p)?, w)
        }
        None => {
            let sp = generate(&cfg.specimen, material, engine)?;
            let w = validate_spheres(&sp.spheres, None, gap, "generated specimen")?;
            (sp, w)
        }
    };
    for w in warnings {
        observer.notice(&format!("WARNING (specimen): {w}"));
    }
    Ok(specimen)
}

/// Macro properties, crack statistics and run facts of a finished (or stopped) test: the one place
/// where a test's summary numbers are derived (`rockdem run`, `reproduce`).
pub fn summarize_test(run: &TestRun, specimen: &Specimen, wall_clock_s: f64) -> TestSummary {
    let envelope = crate::lab::cycles::envelope(&run.curve);
    let props: Option<CurveProperties> = curve_properties(&envelope);
    let nan = f64::NAN;
    let (t, s) = run.loading_cracks();
    let total = t + s;
    let pre = props
        .map(|p| &envelope[..=p.peak_index])
        .unwrap_or(&envelope[..]);
    let ufr_mean = if pre.is_empty() {
        nan
    } else {
        pre.iter().map(|c| c.unbalanced_force_ratio).sum::<f64>() / pre.len() as f64
    };
    let ufr_max = pre
        .iter()
        .map(|c| c.unbalanced_force_ratio)
        .fold(0.0, f64::max);
    let e_t = props.map(|p| p.youngs_modulus_tangent50_gpa).unwrap_or(nan);
    TestSummary {
        test: run.config.kind,
        confining_mpa: run.sigma3_pa / 1e6,
        peak_deviatoric_stress_mpa: props.map(|p| p.peak_deviatoric_stress_mpa).unwrap_or(nan),
        peak_axial_stress_mpa: props
            .map(|p| envelope[p.peak_index].axial_stress_mpa)
            .unwrap_or(nan),
        axial_strain_at_peak: props.map(|p| p.axial_strain_at_peak).unwrap_or(nan),
        youngs_modulus_gpa: e_t,
        youngs_modulus_tangent50_gpa: e_t,
        youngs_modulus_secant50_gpa: props.map(|p| p.youngs_modulus_secant50_gpa).unwrap_or(nan),
        youngs_modulus_secant_0p1pct_strain_gpa: props
            .map(|p| p.youngs_modulus_secant_0p1pct_strain_gpa)
            .unwrap_or(nan),
        poisson_ratio: props.map(|p| p.poisson_ratio).unwrap_or(nan),
        unload_reload: crate::lab::cycles::loops(&run.curve),
        cracks_tensile: t,
        cracks_shear: s,
        tensile_crack_fraction: (total > 0).then(|| t as f64 / total as f64),
        crack_density_per_mm3: total as f64 / (specimen.volume_m3() * 1e9),
        cracks_during_consolidation: run.load_start.map(|l| l.breaks_before).unwrap_or(0),
        peak_confirmed: props.map(|p| p.peak_confirmed).unwrap_or(false),
        stop_reason: match run.phase {
            Phase::Done(r) => Some(r),
            _ => None,
        },
        particles: specimen.len(),
        bonds: run.sim.bonds.len(),
        porosity: specimen.porosity,
        consolidation_steps: run.consolidation_steps,
        steps: run.sim.step_count,
        timestep_s: run.sim.dt,
        density_scaling: run.sim.params.density_scaling,
        max_mass_scale: run.sim.max_mass_scale,
        axial_strain_rate_per_s: run.config.axial_strain_rate_per_s,
        unbalanced_force_ratio_mean_prepeak: ufr_mean,
        unbalanced_force_ratio_max_prepeak: ufr_max,
        inertial_number: run.inertial_number(),
        wall_clock_s,
        threads_at_end: run.sim.threads(),
    }
}

/// Live progress of one test, shared with the thread that reports it.
#[derive(Debug, Clone, Copy, Default)]
struct Live {
    now: TestProgress,
    started: Option<Instant>,
}

impl Live {
    fn snapshot(&self, max_strain: f64) -> TestProgress {
        use crate::lab::observe::Phase;
        let mut p = self.now;
        if let Some(t0) = self.started {
            p.elapsed_s = t0.elapsed().as_secs_f64();
            if p.phase == Phase::Loading {
                let frac = (p.axial_strain / max_strain).clamp(1e-6, 1.0);
                p.eta_s = Some(p.elapsed_s * (1.0 - frac) / frac);
            }
        }
        p
    }
}

fn test_dir_name(kind: TestKind, sigma3: f64) -> String {
    match kind {
        TestKind::Ucs => "ucs".into(),
        TestKind::Triaxial => format!("sigma3_{}mpa", format!("{sigma3}").replace('.', "p")),
    }
}

/// Cores of a batch of simulations that no running simulation holds: the remainder of the initial
/// split, then the cores of every worker that finds the queue empty. A running simulation takes
/// them over between chunks of steps ([`SpareCores::top_up`]); results do not depend on the thread
/// count, so only the wall clock changes (3 tests on 2 cores: the last one finishes on 2 threads
/// instead of alone on one core).
pub(crate) struct SpareCores(Mutex<usize>);

impl SpareCores {
    pub(crate) fn new(cores: usize) -> Self {
        Self(Mutex::new(cores))
    }

    /// Return `cores` to the pool.
    pub(crate) fn give(&self, cores: usize) {
        *self.0.lock().unwrap() += cores;
    }

    /// Give `sim` every spare core; `held` counts the cores it holds.
    pub(crate) fn top_up(
        &self,
        sim: &mut crate::engine::Simulation,
        held: &mut usize,
    ) -> Result<()> {
        let extra = std::mem::take(&mut *self.0.lock().unwrap());
        if extra > 0 {
            *held += extra;
            sim.set_threads(*held)?;
        }
        Ok(())
    }
}

/// Run one test to the end, writing its files into `dir`; `cores_held` grows when it takes over
/// spare cores.
#[allow(clippy::too_many_arguments)]
fn run_one(
    specimen: &Specimen,
    material: &Material,
    engine: &EngineParams,
    cfg: &RunConfig,
    sigma3: f64,
    dir: &Path,
    (progress, slot, observer): (&Mutex<Vec<Live>>, usize, &dyn Observer),
    ckpt: &Checkpoints,
    (spare, cores_held): (&SpareCores, &mut usize),
) -> Result<TestSummary> {
    use crate::lab::observe::Phase;
    let t0 = Instant::now();
    let done_file = dir.join("summary.json");
    if done_file.is_file() {
        // Finished before an interruption: its files are complete; keep them.
        let summary: TestSummary = read_summary(&done_file)?;
        progress.lock().unwrap()[slot].now.phase = Phase::Done;
        observer.test_done(&summary);
        return Ok(summary);
    }
    std::fs::create_dir_all(dir.join("vtk")).map_err(|e| Error::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let mut run = match ckpt.load(&name, *cores_held)? {
        Some(r) => r,
        None => TestRun::with_effects(specimen, material, engine, &cfg.test, sigma3, &cfg.effects)?,
    };
    run.sim.set_threads(*cores_held)?;
    let mut last_ckpt = Instant::now();
    let mut vtk_targets: Vec<f64> = cfg.output.vtk_at_strains.clone();
    vtk_targets.sort_by(f64::total_cmp);
    // Targets passed before a checkpoint were written then (their files are in `dir`).
    let passed = run.load_start.map_or(0, |_| {
        let ea = run.axial_strain();
        vtk_targets.iter().filter(|&&t| ea >= t).count()
    });
    let mut next_vtk = passed;
    {
        let mut p = progress.lock().unwrap();
        p[slot].started = Some(t0);
        p[slot].now.phase = Phase::Consolidating;
    }
    let mut points_seen = run.curve.len();
    let mut cracks_seen = (0, 0);
    while !run.is_done() {
        match run.advance(500) {
            Err(Error::Interrupted { .. }) => {
                ckpt.save(&name, &run)?;
                return Err(Error::Interrupted {
                    resume: String::new(),
                });
            }
            r => {
                r?;
            }
        }
        spare.top_up(&mut run.sim, cores_held)?;
        let ea = run.axial_strain();
        while next_vtk < vtk_targets.len()
            && ea >= vtk_targets[next_vtk]
            && run.load_start.is_some()
        {
            write_vtk(
                &dir.join("vtk"),
                &format!("strain_{:.4}", vtk_targets[next_vtk]),
                &run.sim,
            )?;
            next_vtk += 1;
        }
        if cfg.output.checkpoint_every_s > 0.0
            && last_ckpt.elapsed().as_secs_f64() >= cfg.output.checkpoint_every_s
        {
            ckpt.save(&name, &run)?;
            last_ckpt = Instant::now();
        }
        for point in &run.curve[points_seen..] {
            observer.curve_point(sigma3, point);
        }
        points_seen = run.curve.len();
        let (t, s) = run.loading_cracks();
        if run.load_start.is_some() && (t, s) != cracks_seen {
            cracks_seen = (t, s);
            observer.cracks(sigma3, t, s);
        }
        let mut p = progress.lock().unwrap();
        p[slot].now.axial_strain = ea;
        p[slot].now.q_mpa = run.deviatoric_stress_mpa();
        p[slot].now.cracks = if run.load_start.is_some() { t + s } else { 0 };
        p[slot].now.phase = if run.load_start.is_none() {
            Phase::Consolidating
        } else {
            Phase::Loading
        };
    }
    if cfg.output.vtk_at_peak_and_end {
        write_vtk(&dir.join("vtk"), "end", &run.sim)?;
    }
    write_curve(&dir.join("curve.csv"), &run.curve)?;
    let from = run.load_start.map(|l| l.breaks_before).unwrap_or(0);
    write_cracks(&dir.join("cracks.csv"), &run.sim.breaks, from)?;
    let summary = summarize_test(&run, specimen, t0.elapsed().as_secs_f64());
    summary.check_finite()?;
    let json = serde_json::to_string_pretty(&summary).map_err(|e| Error::Setup(e.to_string()))?;
    write_atomic(&dir.join("summary.json"), json.as_bytes())?;
    progress.lock().unwrap()[slot].now.phase = Phase::Done;
    observer.test_done(&summary);
    Ok(summary)
}

/// Everything a finished study produced.
#[derive(Debug)]
pub struct StudyResult {
    /// The summary (also written to `summary.json`).
    pub summary: StudySummary,
    /// Final output folder.
    pub out_dir: PathBuf,
}

/// Run a study and write its folder `out_dir` (the rules for existing folders, `overwrite` and
/// `resume` are in [`crate::lab::run_dir`]). With `resume`, an interrupted run of the same config
/// continues from its checkpoints; finished tests are kept. An interruption
/// ([`crate::lab::interrupt`]) checkpoints every running test and returns [`Error::Interrupted`].
/// Nothing is printed: `observer` gets the notices, progress, curves, cracks and summaries
/// ([`crate::lab::observe::Silent`] for none).
pub fn run_study(
    cfg: &RunConfig,
    out_dir: &Path,
    overwrite: bool,
    resume: bool,
    observer: &dyn Observer,
) -> Result<StudyResult> {
    let t0 = Instant::now();
    let (material, engine) = cfg.validate()?;
    let key = config_key(cfg);
    let (dir, resumed) = match RunDir::open(out_dir, &cfg.name, &key, overwrite, resume)? {
        Opened::AlreadyComplete(p) => return read_finished(&p),
        Opened::Fresh(d) => (d, false),
        Opened::Resumed(d) => (d, true),
    };
    if resumed {
        observer.notice(&format!(
            "resuming the interrupted run in {} (finished tests are kept, running ones continue from their checkpoints)",
            out_dir.display()
        ));
    }
    match study_in(cfg, &dir, (&material, &engine), resumed, observer, t0) {
        Ok(summary) => {
            let out_dir = dir.commit()?;
            Ok(StudyResult { summary, out_dir })
        }
        Err(Error::Interrupted { .. }) => Err(Error::Interrupted {
            resume: format!(
                "the finished tests and a checkpoint of each running test are kept in {}; run \
                 the same command with --resume (same config and --out; the thread count may \
                 differ) to continue, or delete {} to discard the run",
                dir.root().join(crate::lab::run_dir::IN_PROGRESS).display(),
                dir.root().display()
            ),
        }),
        Err(e) => {
            dir.abandon()?;
            Err(e)
        }
    }
}

/// The summary of a finished results folder (`--resume` when there is nothing left to do).
fn read_finished(out_dir: &Path) -> Result<StudyResult> {
    Ok(StudyResult {
        summary: read_summary(&out_dir.join("summary.json"))?,
        out_dir: out_dir.to_path_buf(),
    })
}

/// A `summary.json` that rockdem wrote, read back.
fn read_summary<T: serde::de::DeserializeOwned>(f: &Path) -> Result<T> {
    let text = std::fs::read_to_string(f).map_err(|e| Error::Io {
        path: f.display().to_string(),
        source: e,
    })?;
    serde_json::from_str(&text)
        .map_err(|e| Error::Setup(format!("{}: cannot read it back: {e}", f.display())))
}

/// The body of [`run_study`]: every file goes below `dir.staging()`.
fn study_in(
    cfg: &RunConfig,
    dir: &RunDir,
    (material, engine): (&Material, &EngineParams),
    resume: bool,
    observer: &dyn Observer,
    t0: Instant,
) -> Result<StudySummary> {
    let staging = dir.staging();
    let cores = engine.threads.max(1);
    let sigmas = cfg.test.confinements_mpa();
    let concurrent = cores.min(sigmas.len()).max(1);
    let per_test = (cores / concurrent).max(1);
    let mut eng_test = *engine;
    eng_test.threads = per_test;
    let spare = SpareCores::new(cores - concurrent * per_test);
    observer.notice(&format!(
        "rockdem {}: {} — preparing the specimen…",
        env!("CARGO_PKG_VERSION"),
        cfg.name
    ));
    let specimen = prepare_specimen_with(cfg, material, engine, observer)?;
    specimen.write(&staging.join("specimen"))?;
    let ckpt = Checkpoints::new(&dir.checkpoints(), cfg, &specimen, resume);
    observer.notice(&format!(
        "specimen: {} particles, {} bonds, porosity {:.3}; running {} test(s), {} at a time",
        specimen.len(),
        specimen.bonds.len(),
        specimen.porosity,
        sigmas.len(),
        concurrent
    ));
    let progress = Mutex::new(
        sigmas
            .iter()
            .map(|&s| Live {
                now: TestProgress {
                    sigma3_mpa: s,
                    ..Default::default()
                },
                started: None,
            })
            .collect::<Vec<_>>(),
    );
    let next = Mutex::new(0usize);
    let results: Mutex<Vec<Option<Result<TestSummary>>>> =
        Mutex::new((0..sigmas.len()).map(|_| None).collect());
    let finished = std::sync::atomic::AtomicBool::new(false);
    std::thread::scope(|scope| {
        scope.spawn(|| {
            let max_strain = cfg.test.max_axial_strain;
            while !finished.load(std::sync::atomic::Ordering::Relaxed) {
                std::thread::sleep(std::time::Duration::from_millis(500));
                let now: Vec<TestProgress> = progress
                    .lock()
                    .unwrap()
                    .iter()
                    .map(|l| l.snapshot(max_strain))
                    .collect();
                observer.progress(&now);
            }
        });
        let workers: Vec<_> = (0..concurrent)
            .map(|_| {
                scope.spawn(|| {
                    let mut cores_held = per_test;
                    loop {
                        let k = {
                            let mut n = next.lock().unwrap();
                            let k = *n;
                            *n += 1;
                            k
                        };
                        if k >= sigmas.len() || crate::lab::interrupt::requested() {
                            break;
                        }
                        let test_dir = staging.join(test_dir_name(cfg.test.kind, sigmas[k]));
                        let r = run_one(
                            &specimen,
                            material,
                            &eng_test,
                            cfg,
                            sigmas[k],
                            &test_dir,
                            (&progress, k, observer),
                            &ckpt,
                            (&spare, &mut cores_held),
                        );
                        let failed = r.is_err();
                        results.lock().unwrap()[k] = Some(r);
                        if failed {
                            break;
                        }
                    }
                    spare.give(cores_held);
                })
            })
            .collect();
        for w in workers {
            let _ = w.join();
        }
        finished.store(true, std::sync::atomic::Ordering::Relaxed);
    });
    let tests = collect_tests(results.into_inner().unwrap(), &sigmas)?;
    let summary = study_summary(cfg, &specimen, tests, t0, (concurrent, per_test));
    summary.check_finite()?;
    let json = serde_json::to_string_pretty(&summary).map_err(|e| Error::Setup(e.to_string()))?;
    write_atomic(&staging.join("summary.json"), json.as_bytes())?;
    let report = format_report(&summary);
    write_atomic(&staging.join("report.txt"), report.as_bytes())?;
    Ok(summary)
}

/// The tests' summaries in σ3 order, or the first failure (an interruption before any other).
fn collect_tests(
    results: Vec<Option<Result<TestSummary>>>,
    sigmas: &[f64],
) -> Result<Vec<TestSummary>> {
    if crate::lab::interrupt::requested()
        || results
            .iter()
            .any(|r| matches!(r, Some(Err(Error::Interrupted { .. }))))
    {
        return Err(Error::Interrupted {
            resume: String::new(),
        });
    }
    let mut tests = Vec::new();
    for (k, r) in results.into_iter().enumerate() {
        match r {
            Some(Ok(s)) => tests.push(s),
            Some(Err(e)) => {
                return Err(Error::Setup(format!(
                    "test at σ3 = {} MPa failed: {e}",
                    sigmas[k]
                )));
            }
            None => {
                return Err(Error::Setup(format!(
                    "test at σ3 = {} MPa did not run because another test failed",
                    sigmas[k]
                )));
            }
        }
    }
    Ok(tests)
}

/// The whole-study summary: specimen facts, tests, Mohr–Coulomb fit over their peaks.
fn study_summary(
    cfg: &RunConfig,
    specimen: &Specimen,
    tests: Vec<TestSummary>,
    t0: Instant,
    (concurrent, per_test): (usize, usize),
) -> StudySummary {
    let mc = if tests.len() >= 2 {
        let s3: Vec<f64> = tests.iter().map(|t| t.confining_mpa).collect();
        let s1: Vec<f64> = tests
            .iter()
            .map(|t| t.confining_mpa + t.peak_deviatoric_stress_mpa)
            .collect();
        mohr_coulomb(&s3, &s1)
    } else {
        None
    };
    let radii = &specimen.spheres.radii;
    StudySummary {
        rockdem_version: env!("CARGO_PKG_VERSION").to_string(),
        name: cfg.name.clone(),
        specimen: SpecimenSummary {
            particles: specimen.len(),
            bonds: specimen.bonds.len(),
            porosity: specimen.porosity,
            diameter_mm: specimen.diameter_m * 1e3,
            height_mm: specimen.height_m * 1e3,
            radius_min_mm: radii.iter().cloned().fold(f64::INFINITY, f64::min) * 1e3,
            radius_max_mm: radii.iter().cloned().fold(0.0, f64::max) * 1e3,
            radius_mean_mm: radii.iter().sum::<f64>() / radii.len() as f64 * 1e3,
            seed: specimen.seed,
        },
        tests,
        mohr_coulomb: mc,
        wall_clock_s: t0.elapsed().as_secs_f64(),
        parallelism: Parallelism {
            concurrent_tests: concurrent,
            threads_per_test: per_test,
        },
        config: cfg.clone(),
    }
}

/// The paper's experiment at this σ3 (from `reference/paper.toml`): peak q [MPa], E [GPa], ν.
pub fn paper_experiment(sigma3_mpa: f64) -> Option<(f64, f64, f64)> {
    if (sigma3_mpa - sigma3_mpa.round()).abs() > 1e-9 {
        return None;
    }
    let k = sigma3_mpa.round() as i64;
    let v = |q: &str| crate::lab::reference::value(&format!("exp.{q}.s3_{k}"));
    Some((v("peak")?, v("youngs")?, v("poisson")?))
}

/// Plain-text lab report of a study, with the paper's experiment next to it where σ3 matches.
pub fn format_report(s: &StudySummary) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let sp = &s.specimen;
    let _ = writeln!(o, "rockdem {} — {}", s.rockdem_version, s.name);
    let _ = writeln!(
        o,
        "specimen: {:.1} mm × {:.1} mm, {} particles (R {:.3}–{:.3} mm, mean {:.3} mm), {} bonds, porosity {:.3}, seed {}",
        sp.diameter_mm,
        sp.height_mm,
        sp.particles,
        sp.radius_min_mm,
        sp.radius_max_mm,
        sp.radius_mean_mm,
        sp.bonds,
        sp.porosity,
        sp.seed
    );
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "{:>8} {:>11} {:>9} {:>8} {:>8} {:>9} {:>7} {:>7} {:>7} {:>8} {:>9} {:>8}  paper exp. (q, E, ν)",
        "σ3 MPa",
        "q_peak MPa",
        "ε_peak %",
        "E50t GPa",
        "E50s GPa",
        "E0.1% GPa",
        "ν",
        "tens.",
        "shear",
        "tens.frac",
        "mean UFR",
        "wall s"
    );
    for t in &s.tests {
        let paper = paper_experiment(t.confining_mpa)
            .map(|p| format!("{:.2} MPa, {:.2} GPa, {:.3}", p.0, p.1, p.2))
            .unwrap_or_default();
        let _ = writeln!(
            o,
            "{:>8.2} {:>10.2}{} {:>9.3} {:>8.2} {:>8.2} {:>9.3} {:>7.3} {:>7} {:>7} {:>8.3} {:>9.1e} {:>8.0}  {}",
            t.confining_mpa,
            t.peak_deviatoric_stress_mpa,
            if t.peak_confirmed { ' ' } else { '*' },
            100.0 * t.axial_strain_at_peak,
            t.youngs_modulus_tangent50_gpa,
            t.youngs_modulus_secant50_gpa,
            t.youngs_modulus_secant_0p1pct_strain_gpa,
            t.poisson_ratio,
            t.cracks_tensile,
            t.cracks_shear,
            t.tensile_crack_fraction.unwrap_or(0.0),
            t.unbalanced_force_ratio_mean_prepeak,
            t.wall_clock_s,
            paper
        );
    }
    if s.tests.iter().any(|t| !t.peak_confirmed) {
        let _ = writeln!(
            o,
            "* no post-peak drop below 95 %: q_peak is the largest q reached before the test stopped, and E50 refers to it"
        );
    }
    let _ = writeln!(
        o,
        "E50t / E50s: tangent / secant at 50 % of q_peak; E0.1%: secant at 0.1 % axial strain (small-strain stiffness)"
    );
    for t in s.tests.iter().filter(|t| !t.unload_reload.is_empty()) {
        let loops: Vec<String> = t
            .unload_reload
            .iter()
            .map(|l| {
                format!(
                    "at ε = {:.3} % from q = {:.2} to {:.2} MPa: E_ur = {:.3} GPa",
                    100.0 * l.top_strain,
                    l.top_q_mpa,
                    l.bottom_q_mpa,
                    l.unloading_modulus_gpa
                )
            })
            .collect();
        let _ = writeln!(
            o,
            "unload–reload at σ3 = {:.2} MPa: {}",
            t.confining_mpa,
            loops.join("; ")
        );
    }
    if let Some(mc) = &s.mohr_coulomb {
        let _ = writeln!(
            o,
            "\nMohr–Coulomb fit (σ1 = {:.2} + {:.3}·σ3 MPa): c = {:.2} MPa, φ = {:.2}°, rms residual {:.2} MPa  (paper exp.: c = 2.30 MPa, φ = 41.62°; paper GPM: 2.23 MPa, 41.84°)",
            mc.intercept_mpa, mc.slope, mc.cohesion_mpa, mc.friction_angle_deg, mc.rms_residual_mpa
        );
    }
    let _ = writeln!(
        o,
        "\nwall clock {:.0} s ({} test(s) at a time, {} thread(s) each, more once the queue empties)",
        s.wall_clock_s, s.parallelism.concurrent_tests, s.parallelism.threads_per_test
    );
    o
}

//! Local execution: the specimens generated once, then a work queue over `concurrency` threads
//! (one engine thread per run) in which identical runs are computed once and the cohesion
//! calibrations run as sequential chains.

use super::{
    Calibration, CyclicTarget, Data, Mode, Outcome, Plan, ReproduceResult, RunOptions, RunRecord,
    RunSpec, SpecimenInfo, TensileMode, calibrate, cyclic_targets, kind_key, kind_upper,
};
use crate::error::{Error, Result};
use crate::lab::config::EngineParams;
use crate::lab::genesis::{Specimen, SpecimenKind};
use crate::lab::output::{StagedDir, write_curve};
use crate::lab::protocol::{TestKind, TestRun};
use crate::lab::specimen::write_atomic;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

/// Generate the specimens of the plan (concurrently, one thread each).
pub(super) fn make_specimens(plan: &Plan, quiet: bool) -> Result<Vec<(Specimen, f64)>> {
    let kinds = plan.kinds();
    if !quiet {
        eprintln!(
            "rockdem reproduce: generating {} specimen(s) at scale {}…",
            kinds
                .iter()
                .map(|&k| kind_upper(k))
                .collect::<Vec<_>>()
                .join(" and "),
            plan.gpm.specimen.scale
        );
    }
    let results: Vec<Result<(Specimen, f64)>> = std::thread::scope(|s| {
        let hs: Vec<_> = kinds
            .iter()
            .map(|&k| {
                s.spawn(move || {
                    let t0 = Instant::now();
                    let cfg = plan.base(k).expect("kind in plan");
                    let (m, e) = cfg.validate()?;
                    let e = EngineParams { threads: 1, ..e };
                    let sp = crate::lab::study::prepare_specimen(cfg, &m, &e)?;
                    Ok((sp, t0.elapsed().as_secs_f64()))
                })
            })
            .collect();
        hs.into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(Error::Setup("specimen genesis panicked".into())))
            })
            .collect()
    });
    results.into_iter().collect()
}

// ------------------------------------------------------------------------------------------------
// Local execution: a work queue over `concurrency` threads, identical runs computed once.

#[derive(Debug, Clone)]
struct Live {
    label: String,
    strain: f64,
    q: f64,
    consolidating: bool,
}

struct Exec<'a> {
    specimens: &'a [(Specimen, f64)],
    memo: Mutex<HashMap<String, Arc<OnceLock<Arc<RunRecord>>>>>,
    live: Mutex<Vec<Option<Live>>>,
    done: Mutex<(usize, usize)>,
    planned: Mutex<usize>,
    runs_dir: PathBuf,
    log_lines: bool,
    t0: Instant,
}

impl Exec<'_> {
    fn specimen(&self, kind: SpecimenKind) -> Option<&Specimen> {
        self.specimens.iter().map(|s| &s.0).find(|s| s.kind == kind)
    }

    /// The record of `spec`, running it (once) if needed.
    fn get(&self, spec: &RunSpec, slot: usize) -> Arc<RunRecord> {
        let cell = {
            let mut m = self.memo.lock().unwrap();
            m.entry(spec.key()).or_default().clone()
        };
        cell.get_or_init(|| Arc::new(self.execute(spec, slot)))
            .clone()
    }

    fn execute(&self, spec: &RunSpec, slot: usize) -> RunRecord {
        let t0 = Instant::now();
        self.live.lock().unwrap()[slot] = Some(Live {
            label: spec.id.clone(),
            strain: 0.0,
            q: 0.0,
            consolidating: true,
        });
        let result = self.execute_inner(spec, slot, t0);
        self.live.lock().unwrap()[slot] = None;
        {
            let mut d = self.done.lock().unwrap();
            d.0 += 1;
            if result.is_err() {
                d.1 += 1;
            }
            if self.log_lines {
                let planned = *self.planned.lock().unwrap();
                match &result {
                    Ok(o) => eprintln!(
                        "[{}/{}{}] {}: q_peak {:.2} MPa at ε {:.3} %, E {:.2} GPa ({:.0} s)",
                        d.0,
                        if planned >= d.0 { "" } else { "+" },
                        planned.max(d.0),
                        spec.id,
                        o.peak_deviatoric_stress_mpa,
                        100.0 * o.axial_strain_at_peak,
                        o.youngs_modulus_gpa,
                        o.wall_clock_s
                    ),
                    Err(e) => eprintln!("[{}/{}] {}: FAILED: {e}", d.0, planned.max(d.0), spec.id),
                }
            }
        }
        RunRecord {
            spec: spec.clone(),
            result,
        }
    }

    fn execute_inner(
        &self,
        spec: &RunSpec,
        slot: usize,
        t0: Instant,
    ) -> std::result::Result<Outcome, String> {
        let specimen = self
            .specimen(spec.kind)
            .ok_or_else(|| format!("no {} specimen", kind_upper(spec.kind)))?;
        let (material, engine) = spec.config.validate().map_err(|e| e.to_string())?;
        let engine = EngineParams {
            threads: 1,
            ..engine
        };
        let mut run = TestRun::with_effects(
            specimen,
            &material,
            &engine,
            &spec.config.test,
            spec.sigma3(),
            &spec.config.effects,
        )
        .map_err(|e| e.to_string())?;
        while !run.is_done() {
            run.advance(500).map_err(|e| e.to_string())?;
            if let Some(l) = self.live.lock().unwrap()[slot].as_mut() {
                l.strain = run.axial_strain();
                l.q = run.deviatoric_stress_mpa();
                l.consolidating = run.load_start.is_none();
            }
        }
        let o = Outcome::from_run(&run, specimen, t0.elapsed().as_secs_f64());
        let dir = self.runs_dir.join(&spec.id);
        let write = || -> Result<()> {
            std::fs::create_dir_all(&dir).map_err(|e| Error::Io {
                path: dir.display().to_string(),
                source: e,
            })?;
            write_curve(&dir.join("curve.csv"), &o.curve)?;
            let json = serde_json::to_string_pretty(&serde_json::json!({
                "id": spec.id,
                "outcome": &o,
                "config": &spec.config,
            }))
            .map_err(|e| Error::Setup(e.to_string()))?;
            write_atomic(&dir.join("summary.json"), json.as_bytes())?;
            let toml = toml::to_string(&spec.config).map_err(|e| Error::Setup(e.to_string()))?;
            write_atomic(&dir.join("config.toml"), toml.as_bytes())
        };
        write().map_err(|e| e.to_string())?;
        Ok(o)
    }

    fn progress_line(&self) -> String {
        let (done, failed) = *self.done.lock().unwrap();
        let planned = (*self.planned.lock().unwrap()).max(done);
        let el = self.t0.elapsed().as_secs_f64();
        let mut s = format!(
            "reproduce {done}/~{planned} runs{} {:.0}m{:02.0}s",
            if failed > 0 {
                format!(" ({failed} failed)")
            } else {
                String::new()
            },
            (el / 60.0).floor(),
            el % 60.0
        );
        for l in self.live.lock().unwrap().iter().flatten() {
            if l.consolidating {
                let _ = write!(s, " | {}: consolidating", l.label);
            } else {
                let _ = write!(s, " | {}: ε {:.2}% q {:.1}", l.label, 100.0 * l.strain, l.q);
            }
        }
        s
    }
}

enum Task {
    Fixed(Box<RunSpec>),
    Calibrate(CyclicTarget, TensileMode),
}

/// Run the plan locally and write the report into `out` (staged, then moved into place).
pub fn run_plan(plan: &Plan, out: &Path, opts: &RunOptions) -> Result<ReproduceResult> {
    let t0 = Instant::now();
    let fixed = plan.fixed_runs()?;
    for r in &fixed {
        r.config.validate()?;
    }
    let staged = StagedDir::new(out, opts.overwrite)?;
    let specimens = make_specimens(plan, opts.quiet)?;
    for (s, _) in &specimens {
        s.write(&staged.path().join("specimens").join(kind_key(s.kind)))?;
    }
    let concurrency = opts.concurrency().max(1);
    let show = !opts.quiet && std::io::stderr().is_terminal();
    let mut tasks: Vec<Task> = Vec::new();
    let targets = cyclic_targets();
    let mut chains = 0;
    if let Some(c) = &plan.cyclic {
        // The calibrations are sequential chains: start them first.
        for &mode in &c.modes {
            for t in &targets {
                tasks.push(Task::Calibrate(*t, mode));
                chains += 1;
            }
        }
    }
    tasks.extend(fixed.iter().cloned().map(|r| Task::Fixed(Box::new(r))));
    let exec = Exec {
        specimens: &specimens,
        memo: Mutex::new(HashMap::new()),
        live: Mutex::new(vec![None; concurrency]),
        done: Mutex::new((0, 0)),
        planned: Mutex::new(fixed.len() + 3 * chains),
        runs_dir: staged.path().join("runs"),
        log_lines: !opts.quiet && !show,
        t0,
    };
    if !opts.quiet {
        let sp: Vec<String> = specimens
            .iter()
            .map(|(s, t)| {
                format!(
                    "{} {} particles, {} bonds ({:.0} s)",
                    kind_upper(s.kind),
                    s.len(),
                    s.bonds.len(),
                    t
                )
            })
            .collect();
        eprintln!(
            "specimens: {}; {} fixed runs + {} calibration(s), {} at a time",
            sp.join("; "),
            fixed.len(),
            chains,
            concurrency
        );
    }
    let next = Mutex::new(0usize);
    let calibrations: Mutex<Vec<Calibration>> = Mutex::new(Vec::new());
    let finished = AtomicBool::new(false);
    std::thread::scope(|scope| {
        if show {
            scope.spawn(|| {
                let display = crate::progress::Display::new("reproduce", None, false);
                while !finished.load(Ordering::Relaxed) {
                    std::thread::sleep(std::time::Duration::from_millis(500));
                    display.update(0, || exec.progress_line().chars().take(200).collect());
                }
                display.finish();
            });
        }
        let workers: Vec<_> = (0..concurrency)
            .map(|slot| {
                let exec = &exec;
                let tasks = &tasks;
                let next = &next;
                let calibrations = &calibrations;
                scope.spawn(move || {
                    work(plan, exec, tasks, next, calibrations, slot);
                })
            })
            .collect();
        for w in workers {
            let _ = w.join();
        }
        finished.store(true, Ordering::Relaxed);
    });
    let records: Vec<Arc<RunRecord>> = {
        let m = exec.memo.into_inner().unwrap();
        let mut v: Vec<Arc<RunRecord>> = m.into_values().filter_map(|c| c.get().cloned()).collect();
        v.sort_by(|a, b| a.spec.id.cmp(&b.spec.id));
        v
    };
    let mut calibrations = calibrations.into_inner().unwrap();
    calibrations.sort_by_key(|c| (c.mode.tag(), c.target.cycles));
    let infos: Vec<SpecimenInfo> = specimens
        .iter()
        .map(|(s, t)| SpecimenInfo::of(s, *t))
        .collect();
    let planned = fixed.len()
        + records
            .iter()
            .filter(|r| r.spec.config.test.kind == TestKind::Ucs)
            .count();
    let data = Data::new(plan, records, calibrations, infos, Mode::Local);
    let wall = t0.elapsed().as_secs_f64();
    let with = data.records.values().filter(|r| r.result.is_ok()).count();
    super::render::publish(&data, staged, wall, (planned, with))
}

/// One worker: take the next task until none is left; a calibration runs its chain here.
fn work(
    plan: &Plan,
    exec: &Exec,
    tasks: &[Task],
    next: &Mutex<usize>,
    calibrations: &Mutex<Vec<Calibration>>,
    slot: usize,
) {
    loop {
        let k = {
            let mut n = next.lock().unwrap();
            let k = *n;
            *n += 1;
            k
        };
        let Some(task) = tasks.get(k) else { break };
        match task {
            Task::Fixed(spec) => {
                exec.get(spec, slot);
            }
            Task::Calibrate(target, mode) => {
                let c = plan.cyclic.as_ref().expect("cyclic plan");
                let start = plan.gpm.material.bond_cohesion_mpa;
                let mut extra = 0usize;
                let cal = calibrate(target.ucs_mpa, start, c.tolerance, c.max_runs, |x| {
                    extra += 1;
                    if extra > 3 {
                        *exec.planned.lock().unwrap() += 1;
                    }
                    let rec = exec.get(&plan.ucs(x, *mode), slot);
                    rec.result
                        .as_ref()
                        .ok()
                        .map(|o| o.peak_deviatoric_stress_mpa)
                });
                calibrations.lock().unwrap().push(Calibration {
                    target: *target,
                    mode: *mode,
                    method: "secant / regula falsi on c̄".into(),
                    search: cal,
                });
            }
        }
    }
}

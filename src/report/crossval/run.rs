//! The engine runs of a cross-validation: rockdem's reference runs in this process through
//! [`TestRun`] with the fixed time step of the comparison, YADE and LIGGGHTS on the decks of
//! [`crate::decks`], on this machine or as tasks of a remote executor; a pool of threads takes the
//! runs one at a time.

use super::parse::{ParseError, last_lines, parse_liggghts_outputs, parse_yade_outputs};
use super::{EngineOutcome, INSTALL_HINT, RunStatus, compare::metrics_of};
use crate::bail;
use crate::decks::{self, CrossvalConfig, Deck, DeckEngine, DeckSetup, EngineName};
use crate::error::{Context, Result};
use crate::exec::Executor;
use crate::exec::process::{Exit, find_executable, run_logged};
use crate::lab::config::{EngineParams, Material};
use crate::lab::curve::CurvePoint;
use crate::lab::genesis::Specimen;
use crate::lab::output::write_curve;
use crate::lab::protocol::TestRun;
use crate::lab::study::RunConfig;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// One engine run of a cross-validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Job {
    /// rockdem, bonded material (YADE's reference).
    RockdemBonded,
    /// rockdem, bonded, `bond_moment_stiffness` flipped (diagnostic).
    RockdemMomentsFlipped,
    /// rockdem, unbonded material (LIGGGHTS' reference).
    RockdemUnbonded,
    /// YADE on its deck.
    Yade,
    /// LIGGGHTS on its deck.
    Liggghts,
}

impl Job {
    /// Key of its outcome and name of its folder.
    pub(super) fn key(self) -> &'static str {
        match self {
            Job::RockdemBonded => "rockdem-bonded",
            Job::RockdemMomentsFlipped => "rockdem-moments-flipped",
            Job::RockdemUnbonded => "rockdem-unbonded",
            Job::Yade => "yade",
            Job::Liggghts => "liggghts",
        }
    }
}

/// A material as rockdem runs it, its engine parameters, and the fixed time step [s] and Verlet
/// skin [m] of every engine on it (NaN when no run needs them).
pub(super) type Reference = (Material, EngineParams, f64, f64);

/// What every run shares.
pub(super) struct Prepared<'a> {
    pub cfg: &'a RunConfig,
    pub xv: &'a CrossvalConfig,
    pub specimen: &'a Specimen,
    pub sigma3: f64,
    pub bonded: Reference,
    pub unbonded: Reference,
    pub out: &'a Path,
    pub executor: &'a Executor,
}

/// The validated material (bonded or not) and engine parameters of `cfg`, on one thread.
fn material_and_engine(cfg: &RunConfig, bonded: bool) -> Result<(Material, EngineParams)> {
    let mut c = cfg.clone();
    c.material.bonded = bonded;
    let (m, mut e) = c.validate()?;
    e.threads = 1;
    Ok((m, e))
}

/// The jobs that `engines` need: each external engine with its rockdem reference, the diagnostic
/// run next to YADE if `diagnose`, and rockdem alone on the model's own material (`bonded`).
pub(super) fn plan_jobs(engines: &[EngineName], bonded: bool, diagnose: bool) -> Result<Vec<Job>> {
    let want = |e: EngineName| engines.contains(&e);
    let mut jobs = Vec::new();
    if want(EngineName::Yade) {
        jobs.push(Job::Yade);
    }
    if want(EngineName::Yade) || (want(EngineName::Rockdem) && bonded) {
        jobs.push(Job::RockdemBonded);
    }
    if want(EngineName::Yade) && diagnose {
        jobs.push(Job::RockdemMomentsFlipped);
    }
    if want(EngineName::Liggghts) {
        jobs.push(Job::Liggghts);
    }
    if want(EngineName::Liggghts) || (want(EngineName::Rockdem) && !bonded) {
        jobs.push(Job::RockdemUnbonded);
    }
    if jobs.is_empty() {
        bail!("no engine to run: give --engines rockdem,yade,liggghts (or a subset)");
    }
    Ok(jobs)
}

/// The bonded and the unbonded [`Reference`] of `cfg` on `specimen`; the time step is computed
/// only for the side a job in `jobs` runs.
pub(super) fn references(
    cfg: &RunConfig,
    xv: &CrossvalConfig,
    specimen: &Specimen,
    sigma3: f64,
    jobs: &[Job],
) -> Result<(Reference, Reference)> {
    let needs_bonded = jobs.iter().any(|j| {
        matches!(
            j,
            Job::Yade | Job::RockdemBonded | Job::RockdemMomentsFlipped
        )
    });
    let needs_unbonded = jobs
        .iter()
        .any(|j| matches!(j, Job::Liggghts | Job::RockdemUnbonded));
    let reference = |bonded: bool, needed: bool| -> Result<Reference> {
        let (m, e) = material_and_engine(cfg, bonded)?;
        if !needed {
            return Ok((m, e, f64::NAN, f64::NAN));
        }
        let (dt, skin) =
            decks::rockdem_reference(specimen, &m, &e, &cfg.test, sigma3, xv.timestep_factor)?;
        Ok((m, e, dt, skin))
    };
    Ok((
        reference(true, needs_bonded)?,
        reference(false, needs_unbonded)?,
    ))
}

/// Run `jobs` on `njobs` threads (each job on one), in the report's order: rockdem bonded, the
/// diagnostic run, YADE, rockdem unbonded, LIGGGHTS.
pub(super) fn run_jobs(
    p: &Prepared<'_>,
    jobs: &[Job],
    njobs: usize,
    quiet: bool,
) -> Vec<EngineOutcome> {
    let queue = Mutex::new(jobs.to_vec());
    let results: Mutex<Vec<EngineOutcome>> = Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..njobs {
            s.spawn(|| {
                loop {
                    let job = {
                        let mut q = queue.lock().unwrap();
                        if q.is_empty() {
                            break;
                        }
                        q.remove(0)
                    };
                    let o = match job {
                        Job::Yade | Job::Liggghts => run_external(p, job),
                        _ => run_rockdem(p, job),
                    };
                    if !quiet {
                        eprintln!("  {} {} ({:.0} s)", o.key, o.status.short(), o.wall_clock_s);
                    }
                    results.lock().unwrap().push(o);
                }
            });
        }
    });
    let mut outcomes = results.into_inner().unwrap();
    let order = [
        Job::RockdemBonded,
        Job::RockdemMomentsFlipped,
        Job::Yade,
        Job::RockdemUnbonded,
        Job::Liggghts,
    ];
    outcomes.sort_by_key(|o| order.iter().position(|j| j.key() == o.key));
    outcomes
}

/// Run a deck's command in `dir` on this machine, with a timeout; stdout and stderr go to the
/// deck's log file.
fn run_deck_process(deck: &Deck, dir: &Path, timeout: Duration) -> RunStatus {
    let exe = &deck.command[0];
    if find_executable(exe).is_none() {
        return RunStatus::Missing {
            message: format!(
                "`{exe}` not found (PATH or path given in crossval.{}.command); {INSTALL_HINT}",
                deck.engine.name()
            ),
        };
    }
    let log_path = dir.join(&deck.log);
    match run_logged(&deck.command, dir, &log_path, timeout) {
        Ok(exit) if exit.success() => RunStatus::Ok,
        Ok(Exit::Exited(status)) => RunStatus::Failed {
            message: format!(
                "`{}` exited with {status}; last lines of {}:\n{}",
                deck.command.join(" "),
                log_path.display(),
                last_lines(&log_path, 12)
            ),
        },
        Ok(Exit::Timeout) => RunStatus::Failed {
            message: format!(
                "timed out after {:.0} s (crossval.timeout_s); last lines of {}:\n{}",
                timeout.as_secs_f64(),
                log_path.display(),
                last_lines(&log_path, 6)
            ),
        },
        Err(e) => RunStatus::Failed {
            message: format!("{e:#}"),
        },
    }
}

/// [`run_deck_process`] as a task of a remote executor (the worker enforces the timeout).
fn run_deck_remotely(deck: &Deck, dir: &Path, timeout: Duration, executor: &Executor) -> RunStatus {
    let log_path = dir.join(&deck.log);
    let failed = |message: String| RunStatus::Failed { message };
    match executor.run_command(&deck.command, dir, &log_path, timeout.as_secs_f64()) {
        Ok(Some(c)) if c == "0" => RunStatus::Ok,
        Ok(Some(c)) if c == "timeout" => failed(format!(
            "timed out after {:.0} s (crossval.timeout_s) on {}; last lines of {}:\n{}",
            timeout.as_secs_f64(),
            executor.name(),
            log_path.display(),
            last_lines(&log_path, 6)
        )),
        Ok(Some(c)) => failed(format!(
            "`{}` exited with {c} on {}; last lines of {}:\n{}",
            deck.command.join(" "),
            executor.name(),
            log_path.display(),
            last_lines(&log_path, 12)
        )),
        Ok(None) => run_deck_process(deck, dir, timeout),
        Err(e) => failed(format!("{} task failed: {e:#}", executor.name())),
    }
}

fn outcome(job: Job, label: &str, engine: EngineName, bonded: bool, dir: &Path) -> EngineOutcome {
    EngineOutcome {
        key: job.key().into(),
        label: label.into(),
        engine,
        bonded,
        status: RunStatus::Ok,
        metrics: None,
        curve: Vec::new(),
        curve_points: 0,
        steps: None,
        consolidation_steps: None,
        dt_s: f64::NAN,
        wall_clock_s: 0.0,
        dir: dir.to_path_buf(),
    }
}

fn clear_dir(dir: &Path) -> Result<()> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).with_context(|| format!("removing {}", dir.display()))?;
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))
}

/// A rockdem reference run, in this process.
fn run_rockdem(p: &Prepared<'_>, job: Job) -> EngineOutcome {
    let t0 = Instant::now();
    let (bonded, flip_moments) = match job {
        Job::RockdemBonded => (true, false),
        Job::RockdemMomentsFlipped => (true, true),
        _ => (false, false),
    };
    let (mut mat, eng, dt, _) = if bonded { p.bonded } else { p.unbonded };
    if flip_moments {
        mat.bond_moment_stiffness = !mat.bond_moment_stiffness;
    }
    let label = match job {
        Job::RockdemBonded => format!(
            "rockdem (bonded, betabar = {})",
            mat.moment_contribution_factor
        ),
        Job::RockdemMomentsFlipped if mat.bond_moment_stiffness => {
            "rockdem with PFC bond moment stiffness (diagnostic)".into()
        }
        Job::RockdemMomentsFlipped => "rockdem without bond moment stiffness (diagnostic)".into(),
        _ => "rockdem (unbonded)".into(),
    };
    let dir = p.out.join(job.key());
    let mut o = outcome(job, &label, EngineName::Rockdem, bonded, &dir);
    o.dt_s = dt;
    type RunResult = (Vec<CurvePoint>, (u64, u64), u64, u64);
    let res = (|| -> Result<RunResult> {
        let mut e = eng;
        e.timestep = Some(dt);
        let mut run =
            TestRun::with_effects(p.specimen, &mat, &e, &p.cfg.test, p.sigma3, &p.cfg.effects)?;
        clear_dir(&dir)?;
        while !run.is_done() {
            run.advance(10_000)?;
        }
        write_curve(&dir.join("curve.csv"), &run.curve)?;
        let from = run.load_start.map(|l| l.breaks_before).unwrap_or(0);
        crate::lab::output::write_cracks(&dir.join("cracks.csv"), &run.sim.breaks, from)?;
        Ok((
            run.curve.clone(),
            run.loading_cracks(),
            run.sim.step_count,
            run.consolidation_steps,
        ))
    })();
    match res {
        Ok((curve, cracks, steps, cons)) => {
            o.steps = Some(steps);
            o.consolidation_steps = Some(cons);
            match metrics_of(&curve, bonded.then_some(cracks)) {
                Ok(m) => o.metrics = Some(m),
                Err(e) => {
                    o.status = RunStatus::Unparsable {
                        message: e.to_string(),
                    }
                }
            }
            o.curve_points = curve.len();
            o.curve = curve;
        }
        Err(e) => {
            o.status = RunStatus::Failed {
                message: format!("{e:#}"),
            }
        }
    }
    o.wall_clock_s = t0.elapsed().as_secs_f64();
    o
}

/// A YADE or LIGGGHTS run: its deck written into a fresh folder, run, and its outputs parsed.
fn run_external(p: &Prepared<'_>, job: Job) -> EngineOutcome {
    let t0 = Instant::now();
    let (engine, name, label) = match job {
        Job::Yade => (DeckEngine::Yade, EngineName::Yade, "yade JCFpm"),
        _ => (
            DeckEngine::Liggghts,
            EngineName::Liggghts,
            "liggghts (unbonded)",
        ),
    };
    let bonded = engine.bonded();
    let (mat, eng, dt, skin) = if bonded { p.bonded } else { p.unbonded };
    let dir = p.out.join(job.key());
    let mut o = outcome(job, label, name, bonded, &dir);
    o.dt_s = dt;
    let setup = DeckSetup {
        name: &p.cfg.name,
        specimen: p.specimen.into(),
        material: &mat,
        local_damping: eng.local_damping,
        test: &p.cfg.test,
        sigma3_mpa: p.sigma3,
        dt_s: dt,
        skin_m: skin,
        effects: &p.cfg.effects,
    };
    // a fresh folder: results of an earlier run must never be parsed as this run's
    let deck = clear_dir(&dir)
        .and_then(|_| match engine {
            DeckEngine::Yade => decks::yade::deck(&setup, &p.xv.yade),
            DeckEngine::Liggghts => decks::liggghts::deck(&setup, &p.xv.liggghts),
        })
        .and_then(|d| d.write(&dir).map(|_| d));
    let deck = match deck {
        Ok(d) => d,
        Err(e) => {
            o.status = RunStatus::Failed {
                message: format!("writing the deck failed: {e:#}"),
            };
            return o;
        }
    };
    let timeout = Duration::from_secs_f64(p.xv.timeout_s);
    let status = if p.executor.is_local() {
        run_deck_process(&deck, &dir, timeout)
    } else {
        run_deck_remotely(&deck, &dir, timeout, p.executor)
    };
    o.wall_clock_s = t0.elapsed().as_secs_f64();
    if status != RunStatus::Ok {
        o.status = status;
        return o;
    }
    let parsed = match job {
        Job::Yade => parse_yade_outputs(&dir, &deck),
        _ => parse_liggghts_outputs(&dir, &deck),
    };
    match parsed {
        Ok((curve, cracks, steps, cons)) => {
            o.steps = steps;
            o.consolidation_steps = cons;
            o.curve_points = curve.len();
            match metrics_of(&curve, cracks) {
                Ok(m) => o.metrics = Some(m),
                Err(e) => {
                    o.status = RunStatus::Unparsable {
                        message: format!("{}: {e}", dir.join("curve.csv").display()),
                    }
                }
            }
            o.curve = curve;
        }
        Err(ParseError::Failed(m)) => o.status = RunStatus::Failed { message: m },
        Err(ParseError::Unparsable(m)) => o.status = RunStatus::Unparsable { message: m },
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_external_engine_brings_its_rockdem_reference() {
        use EngineName::*;
        assert_eq!(
            plan_jobs(&[Yade], true, true).unwrap(),
            [Job::Yade, Job::RockdemBonded, Job::RockdemMomentsFlipped]
        );
        assert_eq!(
            plan_jobs(&[Yade], false, false).unwrap(),
            [Job::Yade, Job::RockdemBonded]
        );
        assert_eq!(
            plan_jobs(&[Liggghts], true, true).unwrap(),
            [Job::Liggghts, Job::RockdemUnbonded]
        );
        assert_eq!(
            plan_jobs(&[Rockdem], true, true).unwrap(),
            [Job::RockdemBonded]
        );
        assert_eq!(
            plan_jobs(&[Rockdem], false, true).unwrap(),
            [Job::RockdemUnbonded]
        );
        let e = plan_jobs(&[], true, true).unwrap_err();
        assert!(e.to_string().contains("--engines"), "{e}");
    }
}

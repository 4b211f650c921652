//! Cross-validation: the same specimen and protocol in rockdem, YADE (JCFpm, bonded) and
//! LIGGGHTS-PUBLIC (granular, unbonded), compared metric by metric.
//!
//! `rockdem crossval CONFIG --engines rockdem,yade,liggghts [--out DIR]`:
//! 1. reads CONFIG twice ([`read_config`]): as a [`RunConfig`] after removing its `[crossval]`
//!    table (RunConfig rejects unknown keys), and the `[crossval]` table as a [`CrossvalConfig`];
//! 2. prepares the specimen once (as `rockdem run`) and rockdem's fixed time step for the bonded and
//!    the unbonded material ([`crate::decks::rockdem_reference`]);
//! 3. runs every requested engine that is installed, in parallel (`jobs`, default: all cores; one
//!    thread each): rockdem itself through [`TestRun`] (bonded for the YADE comparison, unbonded
//!    for the LIGGGHTS one, both with that fixed time step), YADE and LIGGGHTS from the decks of
//!    [`crate::decks`];
//! 4. parses every engine's `curve.csv` into [`CurvePoint`]s, derives the same metrics with
//!    [`curve_properties`] (peak deviatoric stress, axial strain at peak, E tangent at 50 %,
//!    Poisson's ratio) plus crack counts where the engine has them, and compares each engine with
//!    its rockdem reference against per-metric tolerances (`[crossval.tolerance.yade]`,
//!    `[crossval.tolerance.liggghts]`);
//! 5. prints and writes `crossval.txt`, `crossval.json` and `curves.svg` (q–ε_a of every engine).
//!
//! An engine that is missing, crashes, times out or writes unparsable output gets one clear line
//! (install command, or its last log lines) and the other engines' results are kept.
//!
//! **Default tolerances** (relative to rockdem unless marked absolute):
//! - YADE JCFpm: E50 ±5 %, judged on the **secant** E50 (the per-contact mapping makes every
//!   pre-failure normal stiffness equal to rockdem's, so a 5 % band leaves room only for the
//!   documented differences: sliding-friction share, polygonal sleeve, damping variant; the secant
//!   because the tangent at 50 % of a bonded curve of a few hundred spheres follows stick-slip
//!   events: a last-bit change of the contact stiffness moved rockdem's tangent E50 on the scale-0.5
//!   specimen from −4.3 % to −7.3 % of YADE's while the secant stayed at −3.9 %/−3.3 %; the tangent
//!   is reported), peak ±10 % (strength is mapped exactly only for β̄ = 0 and
//!   depends on the post-failure laws), tensile-crack fraction ±0.10 absolute (a fraction, and a few
//!   tens of cracks on a reduced specimen);
//! - LIGGGHTS: peak ±10 %, tangent E50 ±10 % (an unbonded granular curve is strongly non-linear, so its E50
//!   is sensitive to the peak and to the damping type; stiffnesses are per size class).
//!
//! **Bond moments.** JCFpm transmits no bond moment, whereas PFC's parallel bond always has k̄nĪ and
//! k̄sJ̄, also for β̄ = 0. The exact mapping therefore needs rockdem's `bond_moment_stiffness = false`
//! (the shipped crossval configs set it). **Diagnostic run** (`diagnose_bond_moments`, default on
//! when YADE runs): rockdem once more with `bond_moment_stiffness` flipped, reported next to the
//! YADE comparison, so that the share of the difference due to bond moments is measured, not guessed.

use crate::decks::{self, Deck, DeckEngine, DeckSetup, LiggghtsOptions, YadeOptions};
use crate::error::{Context, Result};
use crate::lab::config::{EngineParams, Material};
use crate::lab::curve::{CurvePoint, curve_properties};
use crate::lab::genesis::Specimen;
use crate::lab::output::write_curve;
use crate::lab::protocol::TestRun;
use crate::lab::specimen::write_atomic;
use crate::lab::study::{RunConfig, prepare_specimen};
use crate::{bail, err};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Install hint printed for a missing engine.
pub const INSTALL_HINT: &str =
    "install with `apt-get install -y yade liggghts` (Debian packages) or run scripts/setup.sh";

/// An engine that crossval can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum EngineName {
    /// rockdem itself.
    Rockdem,
    /// YADE (JCFpm).
    Yade,
    /// LIGGGHTS-PUBLIC.
    Liggghts,
}

/// Which Young's modulus a comparison judges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ModulusDefinition {
    /// Tangent at 50 % of peak.
    #[default]
    Tangent50,
    /// Secant from the start of loading to 50 % of peak.
    Secant50,
}

/// Per-metric tolerances of one comparison. `None` = reported, not judged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Tolerance {
    /// Young's modulus ([`Tolerance::youngs_modulus`]), relative.
    pub youngs_modulus_rel: Option<f64>,
    /// Which modulus is judged (the other is reported); `None` in a config = the engine's default.
    pub youngs_modulus: Option<ModulusDefinition>,
    /// Peak deviatoric stress, relative.
    pub peak_rel: Option<f64>,
    /// Tensile share of cracks, absolute.
    pub tensile_fraction_abs: Option<f64>,
    /// Axial strain at peak, relative.
    pub strain_at_peak_rel: Option<f64>,
    /// Poisson's ratio, absolute.
    pub poisson_abs: Option<f64>,
    /// Total crack count, relative.
    pub crack_count_rel: Option<f64>,
}

impl Tolerance {
    fn none() -> Self {
        Self {
            youngs_modulus_rel: None,
            youngs_modulus: None,
            peak_rel: None,
            tensile_fraction_abs: None,
            strain_at_peak_rel: None,
            poisson_abs: None,
            crack_count_rel: None,
        }
    }

    /// YADE default: E 5 %, peak 10 %, tensile fraction 0.10.
    pub fn yade_default() -> Self {
        Self {
            youngs_modulus_rel: Some(0.05),
            youngs_modulus: Some(ModulusDefinition::Secant50),
            peak_rel: Some(0.10),
            tensile_fraction_abs: Some(0.10),
            ..Self::none()
        }
    }

    /// LIGGGHTS default: peak and E 10 %.
    pub fn liggghts_default() -> Self {
        Self {
            youngs_modulus_rel: Some(0.10),
            youngs_modulus: Some(ModulusDefinition::Tangent50),
            peak_rel: Some(0.10),
            ..Self::none()
        }
    }
}

impl Default for Tolerance {
    fn default() -> Self {
        Self::none()
    }
}

/// Tolerances per comparison (`[crossval.tolerance.yade]`, `[crossval.tolerance.liggghts]`). A
/// metric left out keeps the engine's default; `nan` makes it informational (reported, not judged).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawTolerances")]
pub struct Tolerances {
    /// YADE vs rockdem (bonded).
    pub yade: Tolerance,
    /// LIGGGHTS vs rockdem (unbonded).
    pub liggghts: Tolerance,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            yade: Tolerance::yade_default(),
            liggghts: Tolerance::liggghts_default(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTolerances {
    #[serde(default)]
    yade: Option<Tolerance>,
    #[serde(default)]
    liggghts: Option<Tolerance>,
}

impl Tolerance {
    fn merged_over(&self, base: &Tolerance) -> std::result::Result<Tolerance, String> {
        let pick = |name: &str, given: Option<f64>, default: Option<f64>| match given {
            None => Ok(default),
            Some(v) if v.is_nan() => Ok(None),
            Some(v) if v >= 0.0 => Ok(Some(v)),
            Some(v) => Err(format!(
                "tolerance {name} must be >= 0 (or nan for informational), got {v}"
            )),
        };
        Ok(Tolerance {
            youngs_modulus_rel: pick(
                "youngs_modulus_rel",
                self.youngs_modulus_rel,
                base.youngs_modulus_rel,
            )?,
            youngs_modulus: self.youngs_modulus.or(base.youngs_modulus),
            peak_rel: pick("peak_rel", self.peak_rel, base.peak_rel)?,
            tensile_fraction_abs: pick(
                "tensile_fraction_abs",
                self.tensile_fraction_abs,
                base.tensile_fraction_abs,
            )?,
            strain_at_peak_rel: pick(
                "strain_at_peak_rel",
                self.strain_at_peak_rel,
                base.strain_at_peak_rel,
            )?,
            poisson_abs: pick("poisson_abs", self.poisson_abs, base.poisson_abs)?,
            crack_count_rel: pick(
                "crack_count_rel",
                self.crack_count_rel,
                base.crack_count_rel,
            )?,
        })
    }
}

impl TryFrom<RawTolerances> for Tolerances {
    type Error = String;
    fn try_from(r: RawTolerances) -> std::result::Result<Self, String> {
        let d = Tolerances::default();
        Ok(Tolerances {
            yade: match r.yade {
                Some(t) => t.merged_over(&d.yade)?,
                None => d.yade,
            },
            liggghts: match r.liggghts {
                Some(t) => t.merged_over(&d.liggghts)?,
                None => d.liggghts,
            },
        })
    }
}

/// The `[crossval]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrossvalConfig {
    /// Confining stress [MPa]; default: the first of `test.confining_mpa`.
    pub sigma3_mpa: Option<f64>,
    /// Engines to run when `--engines` is not given.
    pub engines: Vec<EngineName>,
    /// Engine runs at once (0 = all cores).
    pub jobs: usize,
    /// Wall-clock limit per external engine run [s].
    pub timeout_s: f64,
    /// Also run rockdem with `bond_moment_stiffness` flipped next to YADE (diagnostic).
    pub diagnose_bond_moments: bool,
    /// Fixed time step of every engine = rockdem's step at installation × this factor, in (0, 1]
    /// (see [`decks::rockdem_reference`]).
    pub timestep_factor: f64,
    /// YADE deck and run options.
    pub yade: YadeOptions,
    /// LIGGGHTS deck and run options.
    pub liggghts: LiggghtsOptions,
    /// Tolerances.
    pub tolerance: Tolerances,
}

impl Default for CrossvalConfig {
    fn default() -> Self {
        Self {
            sigma3_mpa: None,
            engines: vec![EngineName::Rockdem, EngineName::Yade, EngineName::Liggghts],
            jobs: 0,
            timeout_s: 3600.0,
            diagnose_bond_moments: true,
            timestep_factor: 0.8,
            yade: YadeOptions::default(),
            liggghts: LiggghtsOptions::default(),
            tolerance: Tolerances::default(),
        }
    }
}

impl CrossvalConfig {
    /// The confining stress of the comparison [MPa].
    pub fn sigma3(&self, cfg: &RunConfig) -> Result<f64> {
        match self.sigma3_mpa {
            Some(s) => Ok(s),
            None => cfg
                .test
                .confining_mpa
                .first()
                .copied()
                .context("no confining stress: set crossval.sigma3_mpa or test.confining_mpa"),
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.timestep_factor.is_finite()
            && self.timestep_factor > 0.0
            && self.timestep_factor <= 1.0)
        {
            bail!(
                "crossval.timestep_factor must be in (0, 1], got {}",
                self.timestep_factor
            );
        }
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0) {
            bail!("crossval.timeout_s must be > 0, got {}", self.timeout_s);
        }
        self.yade.validate()?;
        self.liggghts.validate()?;
        Ok(())
    }
}

/// Split a config text into the [`RunConfig`] (without `[crossval]`) and the [`CrossvalConfig`].
/// `dir` resolves a relative `specimen_path` (the config file's folder).
pub fn parse_config(text: &str, origin: &str, dir: &Path) -> Result<(RunConfig, CrossvalConfig)> {
    let mut table: toml::Table =
        toml::from_str(text).with_context(|| format!("config {origin}: not valid TOML"))?;
    let xv = match table.remove("crossval") {
        Some(v) => v
            .try_into::<CrossvalConfig>()
            .map_err(|e| err!("config {origin}: [crossval]: {e}"))?,
        None => CrossvalConfig::default(),
    };
    let rest = toml::to_string(&table).context("re-serialising the config")?;
    let mut cfg = RunConfig::from_toml(&rest, origin)?;
    if let Some(p) = &cfg.specimen_path
        && p.is_relative()
    {
        cfg.specimen_path = Some(dir.join(p));
    }
    xv.validate()
        .with_context(|| format!("config {origin}: [crossval]"))?;
    Ok((cfg, xv))
}

/// Read a config file: see [`parse_config`].
pub fn read_config(path: &Path) -> Result<(RunConfig, CrossvalConfig)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    parse_config(
        &text,
        &path.display().to_string(),
        path.parent().unwrap_or(Path::new(".")),
    )
}

/// How an engine run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum RunStatus {
    /// Finished and parsed.
    Ok,
    /// Executable not found.
    Missing {
        /// What was looked for and how to install it.
        message: String,
    },
    /// Crashed, timed out, or reported a failure.
    Failed {
        /// Reason and the engine's last log lines.
        message: String,
    },
    /// Ran but its output could not be parsed.
    Unparsable {
        /// Reason.
        message: String,
    },
}

impl RunStatus {
    fn short(&self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::Missing { .. } => "MISSING",
            RunStatus::Failed { .. } => "FAILED",
            RunStatus::Unparsable { .. } => "UNPARSABLE",
        }
    }
}

/// Metrics of one run (rockdem's summary quantities).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Peak deviatoric stress [MPa].
    pub peak_deviatoric_stress_mpa: f64,
    /// Axial strain at peak [-].
    pub axial_strain_at_peak: f64,
    /// Young's modulus, tangent at 50 % of peak [GPa].
    pub youngs_modulus_tangent50_gpa: f64,
    /// Secant modulus at 50 % [GPa].
    pub youngs_modulus_secant50_gpa: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
    /// True when the curve fell 5 % below the peak afterwards.
    pub peak_confirmed: bool,
    /// Tensile cracks during loading (None: the engine has no cracks).
    pub cracks_tensile: Option<u64>,
    /// Shear cracks during loading.
    pub cracks_shear: Option<u64>,
    /// Tensile share of loading cracks.
    pub tensile_crack_fraction: Option<f64>,
}

/// One engine run.
#[derive(Debug, Clone, Serialize)]
pub struct EngineOutcome {
    /// Key ("rockdem-bonded", "rockdem-moments-flipped", "yade", "rockdem-unbonded", "liggghts").
    pub key: String,
    /// Label in tables and plots.
    pub label: String,
    /// Engine.
    pub engine: EngineName,
    /// Bonded run.
    pub bonded: bool,
    /// Status.
    pub status: RunStatus,
    /// Derived metrics (when parsed).
    pub metrics: Option<Metrics>,
    /// Curve points.
    #[serde(skip)]
    pub curve: Vec<CurvePoint>,
    /// Points in the curve.
    pub curve_points: usize,
    /// Total steps (consolidation + loading), when known.
    pub steps: Option<u64>,
    /// Consolidation steps, when known.
    pub consolidation_steps: Option<u64>,
    /// Time step [s].
    pub dt_s: f64,
    /// Wall clock [s].
    pub wall_clock_s: f64,
    /// Folder with its files.
    pub dir: PathBuf,
}

/// One metric of one comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricComparison {
    /// Metric name.
    pub metric: String,
    /// Reference (rockdem) value.
    pub reference: f64,
    /// Engine value.
    pub value: f64,
    /// Difference: relative ((value − reference)/|reference|) or absolute.
    pub difference: f64,
    /// True for relative differences.
    pub relative: bool,
    /// Tolerance (None: informational).
    pub tolerance: Option<f64>,
    /// Pass/fail (None: informational or not computable).
    pub pass: Option<bool>,
}

/// Verdict of one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Every judged metric within tolerance.
    Pass,
    /// At least one judged metric outside tolerance (or not computable).
    Fail,
    /// One side did not produce results.
    NotRun,
}

/// Engine vs its rockdem reference.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Title.
    pub title: String,
    /// Key of the engine outcome.
    pub engine: String,
    /// Key of the reference outcome.
    pub reference: String,
    /// True for diagnostic comparisons (not part of the pass/fail of the study).
    pub diagnostic: bool,
    /// Verdict.
    pub verdict: Verdict,
    /// Metrics.
    pub metrics: Vec<MetricComparison>,
    /// What this comparison cannot check, or where the models differ.
    pub limitations: Vec<String>,
}

impl Comparison {
    /// The metric named `name`.
    pub fn metric(&self, name: &str) -> Option<&MetricComparison> {
        self.metrics.iter().find(|m| m.metric == name)
    }
}

/// Everything a cross-validation produced.
#[derive(Debug, Clone, Serialize)]
pub struct CrossvalReport {
    /// rockdem version.
    pub rockdem_version: String,
    /// Study name.
    pub name: String,
    /// σ3 [MPa].
    pub sigma3_mpa: f64,
    /// Particles.
    pub particles: usize,
    /// Bond pairs of the specimen.
    pub bond_pairs: usize,
    /// Specimen diameter and height [mm].
    pub diameter_mm: f64,
    /// Height [mm].
    pub height_mm: f64,
    /// Specimen scale.
    pub scale: f64,
    /// β̄ of the bonded runs.
    pub moment_contribution_factor: f64,
    /// Runs at once.
    pub jobs: usize,
    /// Engine runs.
    pub outcomes: Vec<EngineOutcome>,
    /// Comparisons.
    pub comparisons: Vec<Comparison>,
    /// Wall clock of the whole cross-validation [s].
    pub wall_clock_s: f64,
    /// Output folder.
    pub out_dir: PathBuf,
}

impl CrossvalReport {
    /// The outcome with this key.
    pub fn outcome(&self, key: &str) -> Option<&EngineOutcome> {
        self.outcomes.iter().find(|o| o.key == key)
    }

    /// The comparison of the engine outcome `engine` (first match).
    pub fn comparison(&self, engine: &str) -> Option<&Comparison> {
        self.comparisons.iter().find(|c| c.engine == engine)
    }
}

// ------------------------------------------------------------------------------------------------
// engine runs

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Job {
    RockdemBonded,
    RockdemMomentsFlipped,
    RockdemUnbonded,
    Yade,
    Liggghts,
}

impl Job {
    fn key(self) -> &'static str {
        match self {
            Job::RockdemBonded => "rockdem-bonded",
            Job::RockdemMomentsFlipped => "rockdem-moments-flipped",
            Job::RockdemUnbonded => "rockdem-unbonded",
            Job::Yade => "yade",
            Job::Liggghts => "liggghts",
        }
    }
}

struct Prepared<'a> {
    cfg: &'a RunConfig,
    xv: &'a CrossvalConfig,
    specimen: &'a Specimen,
    sigma3: f64,
    bonded: (Material, EngineParams, f64, f64),
    unbonded: (Material, EngineParams, f64, f64),
    out: &'a Path,
    executor: &'a crate::exec::Executor,
}

fn material_and_engine(cfg: &RunConfig, bonded: bool) -> Result<(Material, EngineParams)> {
    let mut c = cfg.clone();
    c.material.bonded = bonded;
    let (m, mut e) = c.validate()?;
    e.threads = 1;
    Ok((m, e))
}

/// Find an executable: a path, or a name on PATH.
pub fn find_executable(name: &str) -> Option<PathBuf> {
    let p = Path::new(name);
    if p.components().count() > 1 {
        return p.is_file().then(|| p.to_path_buf());
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|c| c.is_file())
}

fn last_lines(path: &Path, n: usize) -> String {
    let text = std::fs::read(path)
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let start = lines.len().saturating_sub(n);
    lines[start..].join("\n")
}

/// Run a deck's command in `dir` with a timeout; stdout and stderr go to the deck's log file.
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
    let log = match std::fs::File::create(&log_path) {
        Ok(f) => f,
        Err(e) => {
            return RunStatus::Failed {
                message: format!("cannot create {}: {e}", log_path.display()),
            };
        }
    };
    let err = match log.try_clone() {
        Ok(f) => f,
        Err(e) => {
            return RunStatus::Failed {
                message: format!("cannot duplicate the log handle: {e}"),
            };
        }
    };
    let mut child = match Command::new(exe)
        .args(&deck.command[1..])
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err)
        .spawn()
    {
        Ok(c) => c,
        Err(e) => {
            return RunStatus::Failed {
                message: format!("cannot start `{}`: {e}", deck.command.join(" ")),
            };
        }
    };
    let t0 = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(status)) => {
                if status.success() {
                    return RunStatus::Ok;
                }
                return RunStatus::Failed {
                    message: format!(
                        "`{}` exited with {status}; last lines of {}:\n{}",
                        deck.command.join(" "),
                        log_path.display(),
                        last_lines(&log_path, 12)
                    ),
                };
            }
            Ok(None) => {
                if t0.elapsed() > timeout {
                    let _ = child.kill();
                    let _ = child.wait();
                    return RunStatus::Failed {
                        message: format!(
                            "timed out after {:.0} s (crossval.timeout_s); last lines of {}:\n{}",
                            timeout.as_secs_f64(),
                            log_path.display(),
                            last_lines(&log_path, 6)
                        ),
                    };
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            Err(e) => {
                let _ = child.kill();
                return RunStatus::Failed {
                    message: format!("waiting for `{exe}` failed: {e}"),
                };
            }
        }
    }
}

/// [`run_deck_process`] as a task of a remote executor (the worker enforces the timeout).
fn run_deck_remotely(
    deck: &Deck,
    dir: &Path,
    timeout: Duration,
    executor: &crate::exec::Executor,
) -> RunStatus {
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

/// Parse a `curve.csv` with rockdem's columns ([`crate::lab::output::CURVE_HEADER`]).
pub fn parse_curve(path: &Path) -> Result<Vec<CurvePoint>> {
    let mut rd =
        csv::Reader::from_path(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut out = Vec::new();
    for (k, row) in rd.deserialize::<CurvePoint>().enumerate() {
        let p =
            row.with_context(|| format!("{}: row {} is not a curve point", path.display(), k + 2))?;
        out.push(p);
    }
    if out.len() < 3 {
        bail!(
            "{}: {} curve point(s); at least 3 are needed",
            path.display(),
            out.len()
        );
    }
    Ok(out)
}

/// Count JCFpm crack-file entries (tensile, shear) at iteration ≥ `from_iter`.
/// File: header `iter time p0 p1 p2 type size norm0 norm1 norm2 nrg onJnt`, type 1 tensile, 2 shear.
pub fn parse_yade_cracks(path: &Path, from_iter: u64) -> Result<(u64, u64)> {
    if !path.exists() {
        return Ok((0, 0));
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let (mut t, mut s) = (0, 0);
    for (k, line) in text.lines().enumerate() {
        let v: Vec<&str> = line.split_whitespace().collect();
        if v.is_empty() || v[0] == "iter" {
            continue;
        }
        let bad = || {
            err!(
                "{}: line {} is not a crack record: {line:?}",
                path.display(),
                k + 1
            )
        };
        if v.len() < 6 {
            return Err(bad());
        }
        let iter: u64 = v[0].parse().map_err(|_| bad())?;
        if iter < from_iter {
            continue;
        }
        match v[5] {
            "1" => t += 1,
            "2" => s += 1,
            _ => return Err(bad()),
        }
    }
    Ok((t, s))
}

/// Parse LIGGGHTS' `status.txt` (key=value lines).
pub fn parse_status_txt(path: &Path) -> Result<std::collections::BTreeMap<String, String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(text
        .lines()
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect())
}

fn metrics_of(curve: &[CurvePoint], cracks: Option<(u64, u64)>) -> Result<Metrics> {
    let p =
        curve_properties(curve).ok_or_else(|| err!("the curve has no positive deviatoric peak"))?;
    let (ct, cs, tf) = match cracks {
        Some((t, s)) => (
            Some(t),
            Some(s),
            if t + s > 0 {
                Some(t as f64 / (t + s) as f64)
            } else {
                None
            },
        ),
        None => (None, None, None),
    };
    Ok(Metrics {
        peak_deviatoric_stress_mpa: p.peak_deviatoric_stress_mpa,
        axial_strain_at_peak: p.axial_strain_at_peak,
        youngs_modulus_tangent50_gpa: p.youngs_modulus_tangent50_gpa,
        youngs_modulus_secant50_gpa: p.youngs_modulus_secant50_gpa,
        poisson_ratio: p.poisson_ratio,
        peak_confirmed: p.peak_confirmed,
        cracks_tensile: ct,
        cracks_shear: cs,
        tensile_crack_fraction: tf,
    })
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

enum ParseError {
    Failed(String),
    Unparsable(String),
}

type Parsed = (
    Vec<CurvePoint>,
    Option<(u64, u64)>,
    Option<u64>,
    Option<u64>,
);

fn parse_yade_outputs(dir: &Path, deck: &Deck) -> std::result::Result<Parsed, ParseError> {
    let status_path = dir.join("status.json");
    let status: serde_json::Value = std::fs::read_to_string(&status_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| {
            ParseError::Failed(format!(
                "YADE wrote no readable {}; last lines of {}:\n{}",
                status_path.display(),
                deck.log,
                last_lines(&dir.join(&deck.log), 12)
            ))
        })?;
    if status["state"] != "done" {
        return Err(ParseError::Failed(format!(
            "YADE run ended in state {} ({}); last lines of {}:\n{}",
            status["state"],
            status["error"].as_str().unwrap_or("no error message"),
            deck.log,
            last_lines(&dir.join(&deck.log), 8)
        )));
    }
    let curve = parse_curve(&dir.join("curve.csv"))
        .map_err(|e| ParseError::Unparsable(format!("{e:#}")))?;
    let from = status["load_start_iter"].as_u64().unwrap_or(0);
    let cracks = parse_yade_cracks(&dir.join("cracks_yade.txt"), from)
        .map_err(|e| ParseError::Unparsable(format!("{e:#}")))?;
    Ok((
        curve,
        Some(cracks),
        status["steps"].as_u64(),
        status["consolidation_steps"].as_u64(),
    ))
}

fn parse_liggghts_outputs(dir: &Path, deck: &Deck) -> std::result::Result<Parsed, ParseError> {
    let status_path = dir.join("status.txt");
    let st = parse_status_txt(&status_path).map_err(|_| {
        ParseError::Failed(format!(
            "LIGGGHTS wrote no {}; last lines of {}:\n{}",
            status_path.display(),
            deck.log,
            last_lines(&dir.join(&deck.log), 12)
        ))
    })?;
    if st.get("state").map(String::as_str) != Some("done") {
        return Err(ParseError::Failed(format!(
            "LIGGGHTS run ended in state {} ({}); last lines of {}:\n{}",
            st.get("state").map(String::as_str).unwrap_or("?"),
            st.get("error")
                .map(String::as_str)
                .unwrap_or("no error message"),
            deck.log,
            last_lines(&dir.join(&deck.log), 8)
        )));
    }
    let curve = parse_curve(&dir.join("curve.csv"))
        .map_err(|e| ParseError::Unparsable(format!("{e:#}")))?;
    let num = |k: &str| {
        st.get(k)
            .and_then(|v| v.parse::<f64>().ok())
            .map(|v| v as u64)
    };
    Ok((curve, None, num("steps"), num("consolidation_steps")))
}

// ------------------------------------------------------------------------------------------------
// comparisons

fn compare(
    title: &str,
    eng: &EngineOutcome,
    reference: &EngineOutcome,
    tol: &Tolerance,
    diagnostic: bool,
    limitations: Vec<String>,
) -> Comparison {
    let mut c = Comparison {
        title: title.into(),
        engine: eng.key.clone(),
        reference: reference.key.clone(),
        diagnostic,
        verdict: Verdict::NotRun,
        metrics: Vec::new(),
        limitations,
    };
    let (Some(a), Some(r)) = (eng.metrics, reference.metrics) else {
        return c;
    };
    let rel = |name: &str, rv: f64, v: f64, t: Option<f64>| {
        let d = (v - rv) / rv.abs();
        MetricComparison {
            metric: name.into(),
            reference: rv,
            value: v,
            difference: d,
            relative: true,
            tolerance: t,
            pass: t.map(|t| d.is_finite() && d.abs() <= t),
        }
    };
    let abs = |name: &str, rv: f64, v: f64, t: Option<f64>| {
        let d = v - rv;
        MetricComparison {
            metric: name.into(),
            reference: rv,
            value: v,
            difference: d,
            relative: false,
            tolerance: t,
            pass: t.map(|t| d.is_finite() && d.abs() <= t),
        }
    };
    let secant = tol.youngs_modulus == Some(ModulusDefinition::Secant50);
    c.metrics.push(rel(
        "youngs_modulus_tangent50_gpa",
        r.youngs_modulus_tangent50_gpa,
        a.youngs_modulus_tangent50_gpa,
        tol.youngs_modulus_rel.filter(|_| !secant),
    ));
    c.metrics.push(rel(
        "youngs_modulus_secant50_gpa",
        r.youngs_modulus_secant50_gpa,
        a.youngs_modulus_secant50_gpa,
        tol.youngs_modulus_rel.filter(|_| secant),
    ));
    c.metrics.push(rel(
        "peak_deviatoric_stress_mpa",
        r.peak_deviatoric_stress_mpa,
        a.peak_deviatoric_stress_mpa,
        tol.peak_rel,
    ));
    c.metrics.push(rel(
        "axial_strain_at_peak",
        r.axial_strain_at_peak,
        a.axial_strain_at_peak,
        tol.strain_at_peak_rel,
    ));
    c.metrics.push(abs(
        "poisson_ratio",
        r.poisson_ratio,
        a.poisson_ratio,
        tol.poisson_abs,
    ));
    if let (Some(rt), Some(at)) = (r.cracks_tensile, a.cracks_tensile) {
        let (rs, as_) = (r.cracks_shear.unwrap_or(0), a.cracks_shear.unwrap_or(0));
        let tf = |t: u64, s: u64| {
            if t + s > 0 {
                t as f64 / (t + s) as f64
            } else {
                f64::NAN
            }
        };
        c.metrics.push(abs(
            "tensile_crack_fraction",
            tf(rt, rs),
            tf(at, as_),
            tol.tensile_fraction_abs,
        ));
        c.metrics.push(rel(
            "crack_count",
            (rt + rs) as f64,
            (at + as_) as f64,
            tol.crack_count_rel,
        ));
    }
    let judged: Vec<bool> = c.metrics.iter().filter_map(|m| m.pass).collect();
    c.verdict = if judged.iter().all(|&p| p) {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    c
}

/// What the YADE comparison cannot check (the deck header's list, short form).
pub fn yade_limitations(o: &YadeOptions, mat: &Material) -> Vec<String> {
    let beta = mat.moment_contribution_factor;
    let mut v = Vec::new();
    if mat.bond_moment_stiffness {
        v.push("JCFpm transmits no bond moment: rockdem's bond bending/twisting stiffness (bond_moment_stiffness = true, present also for betabar = 0) has no counterpart; set bond_moment_stiffness = false for the exact mapping".to_string());
    }
    v.extend([
        "one normal spring: rockdem's bonded pair is kb + kl in compression and kb in tension; JCFpm uses the compression value for overlapping pairs".into(),
        "one shear spring and one Mohr-Coulomb limit: the friction mu Fn_l of rockdem's sliding linear part beside an intact bond is absent".into(),
        "rockdem's linear part is absolute (genesis overlaps carry force at the start); JCFpm bonds start stress-free".into(),
        format!("lateral boundary: a polygon of {} segments (rockdem: a cylinder); YADE's damping variant uses v + a dt/2", o.sleeve_segments),
    ]);
    if beta > 0.0 && mat.bond_moment_stiffness {
        v.push(format!(
            "betabar = {beta} > 0: rockdem adds bond moments to the bond stresses; JCFpm cannot, so the strength mapping is not exact"
        ));
    }
    v
}

/// What the LIGGGHTS comparison cannot check.
pub fn liggghts_limitations(o: &LiggghtsOptions) -> Vec<String> {
    vec![
        "LIGGGHTS-PUBLIC has no bond model: bonds, bond breakage and cracks are not checked (unbonded specimen only)".to_string(),
        "LIGGGHTS-PUBLIC has no Cundall local damping: viscous contact damping (zeta = alpha/pi by default) replaces it, so dynamics differ".into(),
        "consolidation ends on the stress criterion only (no unbalanced-force ratio in an input script)".into(),
        format!(
            "stiffness per atom-type pair: {} size classes approximate rockdem's per-pair kn of a continuous size distribution",
            o.size_classes
        ),
        format!("lateral boundary: a polygon of {} staves (rockdem: a cylinder); Coulomb limit uses |Fn| incl. damping", o.staves),
    ]
}

// ------------------------------------------------------------------------------------------------
// driver

/// Run the cross-validation of `cfg` with `xv` for `engines`, writing into `out` (created).
pub fn run_crossval(
    cfg: &RunConfig,
    xv: &CrossvalConfig,
    engines: &[EngineName],
    out: &Path,
    quiet: bool,
) -> Result<CrossvalReport> {
    run_crossval_on(cfg, xv, engines, out, quiet, &crate::exec::Executor::Local)
}

/// [`run_crossval`] with the external engines (YADE, LIGGGHTS) run on `executor`; rockdem's own
/// reference runs stay in this process.
pub fn run_crossval_on(
    cfg: &RunConfig,
    xv: &CrossvalConfig,
    engines: &[EngineName],
    out: &Path,
    quiet: bool,
    executor: &crate::exec::Executor,
) -> Result<CrossvalReport> {
    let t0 = Instant::now();
    xv.validate()?;
    let sigma3 = xv.sigma3(cfg)?;
    decks::check_protocol(&cfg.test, sigma3)?;
    let (mat_cfg, eng_cfg) = cfg.validate()?;
    crate::lab::run_dir::claim_folder(out, "crossval", &cfg.name)?;
    if !quiet {
        eprintln!("crossval {}: preparing the specimen…", cfg.name);
    }
    let mut eng1 = eng_cfg;
    eng1.threads = 1;
    let specimen = prepare_specimen(cfg, &mat_cfg, &eng1).context("preparing the specimen")?;
    specimen.write(&out.join("specimen"))?;

    let want = |e: EngineName| engines.contains(&e);
    let mut jobs = Vec::new();
    if want(EngineName::Yade) {
        jobs.push(Job::Yade);
    }
    if want(EngineName::Yade) || (want(EngineName::Rockdem) && mat_cfg.bonded) {
        jobs.push(Job::RockdemBonded);
    }
    if want(EngineName::Yade) && xv.diagnose_bond_moments {
        jobs.push(Job::RockdemMomentsFlipped);
    }
    if want(EngineName::Liggghts) {
        jobs.push(Job::Liggghts);
    }
    if want(EngineName::Liggghts) || (want(EngineName::Rockdem) && !mat_cfg.bonded) {
        jobs.push(Job::RockdemUnbonded);
    }
    if jobs.is_empty() {
        bail!("no engine to run: give --engines rockdem,yade,liggghts (or a subset)");
    }
    let needs_bonded = jobs.iter().any(|j| {
        matches!(
            j,
            Job::Yade | Job::RockdemBonded | Job::RockdemMomentsFlipped
        )
    });
    let needs_unbonded = jobs
        .iter()
        .any(|j| matches!(j, Job::Liggghts | Job::RockdemUnbonded));
    let reference = |bonded: bool, needed: bool| -> Result<(Material, EngineParams, f64, f64)> {
        let (m, e) = material_and_engine(cfg, bonded)?;
        if !needed {
            return Ok((m, e, f64::NAN, f64::NAN));
        }
        let (dt, skin) =
            decks::rockdem_reference(&specimen, &m, &e, &cfg.test, sigma3, xv.timestep_factor)?;
        Ok((m, e, dt, skin))
    };
    let prepared = Prepared {
        cfg,
        xv,
        specimen: &specimen,
        sigma3,
        bonded: reference(true, needs_bonded)?,
        unbonded: reference(false, needs_unbonded)?,
        out,
        executor,
    };
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let njobs = if xv.jobs == 0 { cores } else { xv.jobs }
        .min(jobs.len())
        .max(1);
    if !quiet {
        eprintln!(
            "crossval {}: {} particles, {} bond pairs; running {} ({} at a time)…",
            cfg.name,
            specimen.len(),
            specimen.bonds.len(),
            jobs.iter().map(|j| j.key()).collect::<Vec<_>>().join(", "),
            njobs
        );
    }
    let queue = Mutex::new(jobs.clone());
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
                        Job::Yade | Job::Liggghts => run_external(&prepared, job),
                        _ => run_rockdem(&prepared, job),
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

    let find = |k: &str| outcomes.iter().find(|o| o.key == k);
    let mut comparisons = Vec::new();
    let beta = prepared.bonded.0.moment_contribution_factor;
    if let (Some(y), Some(r)) = (find("yade"), find("rockdem-bonded")) {
        comparisons.push(compare(
            "YADE JCFpm vs rockdem (bonded)",
            y,
            r,
            &xv.tolerance.yade,
            false,
            yade_limitations(&xv.yade, &prepared.bonded.0),
        ));
    }
    if let (Some(y), Some(r)) = (find("yade"), find("rockdem-moments-flipped")) {
        let (title, note) = if prepared.bonded.0.bond_moment_stiffness {
            (
                "YADE JCFpm vs rockdem without bond moment stiffness (diagnostic: isolates the bond-moment share)",
                "rockdem run with bond_moment_stiffness = false (JCFpm's force-only bond); the model under study keeps PFC's bending/twisting stiffness",
            )
        } else {
            (
                "YADE JCFpm vs rockdem with PFC bond moment stiffness (diagnostic: what JCFpm cannot represent)",
                "rockdem run with bond_moment_stiffness = true (PFC linearpbond, bending k_n I and twisting k_s J also for betabar = 0); JCFpm has no counterpart",
            )
        };
        comparisons.push(compare(
            title,
            y,
            r,
            &xv.tolerance.yade,
            true,
            vec![note.into()],
        ));
    }
    if let (Some(l), Some(r)) = (find("liggghts"), find("rockdem-unbonded")) {
        comparisons.push(compare(
            "LIGGGHTS vs rockdem (unbonded)",
            l,
            r,
            &xv.tolerance.liggghts,
            false,
            liggghts_limitations(&xv.liggghts),
        ));
    }
    let report = CrossvalReport {
        rockdem_version: env!("CARGO_PKG_VERSION").into(),
        name: cfg.name.clone(),
        sigma3_mpa: sigma3,
        particles: specimen.len(),
        bond_pairs: specimen.bonds.len(),
        diameter_mm: specimen.diameter_m * 1e3,
        height_mm: specimen.height_m * 1e3,
        scale: specimen.config.scale,
        moment_contribution_factor: beta,
        jobs: njobs,
        outcomes,
        comparisons,
        wall_clock_s: t0.elapsed().as_secs_f64(),
        out_dir: out.to_path_buf(),
    };
    let text = format_report(&report);
    write_atomic(&out.join("crossval.txt"), text.as_bytes())?;
    let json = serde_json::to_string_pretty(&report)?;
    write_atomic(&out.join("crossval.json"), json.as_bytes())?;
    write_atomic(&out.join("curves.svg"), curves_svg(&report).as_bytes())?;
    Ok(report)
}

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.prec$}"),
        _ => "-".into(),
    }
}

/// Plain-text report: one line per engine run, one table per comparison.
pub fn format_report(r: &CrossvalReport) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "rockdem {} crossval — {}, sigma3 = {} MPa",
        r.rockdem_version, r.name, r.sigma3_mpa
    );
    let _ = writeln!(
        o,
        "specimen: {} particles, {} bond pairs, D {:.2} mm x H {:.2} mm (scale {}); bonded runs betabar = {}",
        r.particles,
        r.bond_pairs,
        r.diameter_mm,
        r.height_mm,
        r.scale,
        r.moment_contribution_factor
    );
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "{:<40} {:<10} {:>10} {:>8} {:>8} {:>7} {:>11} {:>9} {:>8} {:>11} {:>7}",
        "run",
        "status",
        "q_peak MPa",
        "e_pk %",
        "E50 GPa",
        "nu",
        "cracks t/s",
        "tens.frac",
        "steps",
        "dt s",
        "wall s"
    );
    for e in &r.outcomes {
        let m = e.metrics;
        let cracks = match m.and_then(|m| m.cracks_tensile.zip(m.cracks_shear)) {
            Some((t, s)) => format!("{t}/{s}"),
            None => "n/a".into(),
        };
        let _ = writeln!(
            o,
            "{:<40} {:<10} {:>10} {:>8} {:>8} {:>7} {:>11} {:>9} {:>8} {:>11} {:>7.0}",
            e.label,
            e.status.short(),
            fmt_opt(m.map(|m| m.peak_deviatoric_stress_mpa), 3),
            fmt_opt(m.map(|m| 100.0 * m.axial_strain_at_peak), 3),
            fmt_opt(m.map(|m| m.youngs_modulus_tangent50_gpa), 4),
            fmt_opt(m.map(|m| m.poisson_ratio), 3),
            cracks,
            fmt_opt(m.and_then(|m| m.tensile_crack_fraction), 3),
            e.steps.map(|s| s.to_string()).unwrap_or_else(|| "-".into()),
            if e.dt_s.is_finite() {
                format!("{:.4e}", e.dt_s)
            } else {
                "-".into()
            },
            e.wall_clock_s
        );
    }
    for e in &r.outcomes {
        match &e.status {
            RunStatus::Ok => {}
            RunStatus::Missing { message }
            | RunStatus::Failed { message }
            | RunStatus::Unparsable { message } => {
                let _ = writeln!(o, "\n{} {}: {}", e.key, e.status.short(), message);
            }
        }
    }
    for c in &r.comparisons {
        let _ = writeln!(o);
        let verdict = match c.verdict {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::NotRun => "NOT RUN (an engine produced no result)",
        };
        let _ = writeln!(
            o,
            "{}: {}{}",
            c.title,
            verdict,
            if c.diagnostic { " [diagnostic]" } else { "" }
        );
        if !c.metrics.is_empty() {
            let _ = writeln!(
                o,
                "  {:<30} {:>12} {:>12} {:>11} {:>10}  result",
                "metric", c.reference, c.engine, "difference", "tolerance"
            );
        }
        for m in &c.metrics {
            let (d, t) = if m.relative {
                (
                    format!("{:+.1} %", 100.0 * m.difference),
                    m.tolerance
                        .map(|t| format!("±{:.0} %", 100.0 * t))
                        .unwrap_or_else(|| "-".into()),
                )
            } else {
                (
                    format!("{:+.3}", m.difference),
                    m.tolerance
                        .map(|t| format!("±{t:.2}"))
                        .unwrap_or_else(|| "-".into()),
                )
            };
            let res = match m.pass {
                Some(true) => "pass",
                Some(false) => "FAIL",
                None => "(info)",
            };
            let _ = writeln!(
                o,
                "  {:<30} {:>12.5} {:>12.5} {:>11} {:>10}  {}",
                m.metric, m.reference, m.value, d, t, res
            );
        }
        for l in &c.limitations {
            let _ = writeln!(o, "  - {l}");
        }
    }
    let _ = writeln!(
        o,
        "\nwall clock {:.0} s ({} run(s) at a time); files in {}",
        r.wall_clock_s,
        r.jobs,
        r.out_dir.display()
    );
    o
}

/// Hand-written SVG: q against axial strain for every run with a curve.
pub fn curves_svg(r: &CrossvalReport) -> String {
    let (w, h) = (760.0, 480.0);
    let (l, rt, t, b) = (70.0, 230.0, 40.0, 55.0);
    let pw = w - l - rt;
    let ph = h - t - b;
    let runs: Vec<&EngineOutcome> = r.outcomes.iter().filter(|o| !o.curve.is_empty()).collect();
    let xmax = runs
        .iter()
        .flat_map(|o| {
            o.curve
                .iter()
                .map(|c| c.axial_strain - o.curve[0].axial_strain)
        })
        .fold(0.0f64, f64::max)
        .max(1e-6)
        * 100.0;
    let ymax = runs
        .iter()
        .flat_map(|o| o.curve.iter().map(|c| c.deviatoric_stress_mpa))
        .fold(0.0f64, f64::max)
        .max(1e-6);
    let nice = |v: f64| -> f64 {
        let e = 10f64.powf(v.log10().floor());
        let m = v / e;
        let s = if m <= 1.0 {
            1.0
        } else if m <= 2.0 {
            2.0
        } else if m <= 5.0 {
            5.0
        } else {
            10.0
        };
        s * e
    };
    let (xs, ys) = (nice(xmax / 5.0), nice(ymax / 5.0));
    let (xtop, ytop) = ((xmax / xs).ceil() * xs, (ymax / ys).ceil() * ys);
    let px = |x: f64| l + x / xtop * pw;
    let py = |y: f64| t + ph - y.max(0.0) / ytop * ph;
    let colors = [
        "#1f77b4", "#9467bd", "#d62728", "#2ca02c", "#ff7f0e", "#8c564b",
    ];
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"12\">"
    );
    let _ = writeln!(s, "<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>");
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"22\" font-size=\"14\">{}: deviatoric stress vs axial strain, sigma3 = {} MPa ({} particles)</text>",
        l,
        xml(&r.name),
        r.sigma3_mpa,
        r.particles
    );
    let mut x = 0.0;
    while x <= xtop + 1e-12 {
        let _ = writeln!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{0:.1}\" y2=\"{2:.1}\" stroke=\"#ddd\"/><text x=\"{0:.1}\" y=\"{3:.1}\" text-anchor=\"middle\">{4}</text>",
            px(x),
            t,
            t + ph,
            t + ph + 16.0,
            trim_num(x)
        );
        x += xs;
    }
    let mut y = 0.0;
    while y <= ytop + 1e-12 {
        let _ = writeln!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{1:.1}\" x2=\"{2:.1}\" y2=\"{1:.1}\" stroke=\"#ddd\"/><text x=\"{3:.1}\" y=\"{4:.1}\" text-anchor=\"end\">{5}</text>",
            l,
            py(y),
            l + pw,
            l - 6.0,
            py(y) + 4.0,
            trim_num(y)
        );
        y += ys;
    }
    let _ = writeln!(
        s,
        "<rect x=\"{l}\" y=\"{t}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"black\"/>"
    );
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">axial strain [%]</text>",
        l + pw / 2.0,
        h - 12.0
    );
    let _ = writeln!(
        s,
        "<text x=\"18\" y=\"{:.1}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {:.1})\">deviatoric stress q [MPa]</text>",
        t + ph / 2.0,
        t + ph / 2.0
    );
    for (k, o) in runs.iter().enumerate() {
        let c = colors[k % colors.len()];
        let e0 = o.curve[0].axial_strain;
        let pts: Vec<String> = o
            .curve
            .iter()
            .map(|p| {
                format!(
                    "{:.2},{:.2}",
                    px(100.0 * (p.axial_strain - e0)),
                    py(p.deviatoric_stress_mpa)
                )
            })
            .collect();
        let dash = if o.engine == EngineName::Rockdem {
            ""
        } else {
            " stroke-dasharray=\"6 3\""
        };
        let _ = writeln!(
            s,
            "<polyline fill=\"none\" stroke=\"{c}\" stroke-width=\"1.6\"{dash} points=\"{}\"/>",
            pts.join(" ")
        );
        let ly = t + 14.0 + 20.0 * k as f64;
        let _ = writeln!(
            s,
            "<line x1=\"{:.1}\" y1=\"{ly:.1}\" x2=\"{:.1}\" y2=\"{ly:.1}\" stroke=\"{c}\" stroke-width=\"2\"{dash}/><text x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            l + pw + 12.0,
            l + pw + 40.0,
            l + pw + 46.0,
            ly + 4.0,
            xml(&o.label)
        );
    }
    s.push_str("</svg>\n");
    s
}

fn trim_num(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() { "0".into() } else { s.into() }
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Arguments of `rockdem crossval`.
#[derive(Debug, clap::Args)]
pub struct CrossvalArgs {
    /// Study config (TOML): a `rockdem run` config plus an optional `[crossval]` table.
    pub config: PathBuf,
    /// Engines to run, comma separated (default: `crossval.engines`, else all three).
    #[arg(long, value_delimiter = ',', value_enum)]
    pub engines: Option<Vec<EngineName>>,
    /// Output folder [default: results/<name>-crossval].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Geometric scale of the specimen (overrides `specimen.scale`; e.g. 0.5 for a quick check).
    #[arg(long, value_parser = crate::cli::args::scale)]
    pub scale: Option<f64>,
    /// Confining stress [MPa] (overrides `crossval.sigma3_mpa`).
    #[arg(long, value_parser = crate::cli::args::sigma3)]
    pub sigma3: Option<f64>,
    /// Runs at once (overrides `crossval.jobs`; 0 = all cores).
    #[arg(long, value_parser = crate::cli::args::workers)]
    pub jobs: Option<usize>,
    /// Exit with an error when a comparison fails or an engine did not run.
    #[arg(long)]
    pub strict: bool,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Where YADE and LIGGGHTS run (this machine, or Slurm tasks); rockdem's own runs stay here.
    #[command(flatten)]
    pub executor: crate::cli::executor::ExecutorArgs,
}

/// `rockdem crossval`.
pub fn run(args: &CrossvalArgs) -> Result<()> {
    let (mut cfg, mut xv) = read_config(&args.config)?;
    crate::lab::overrides::refuse_scale_of_loaded_specimen(args.scale, &cfg)?;
    if let Some(s) = args.scale {
        cfg.specimen.scale = s;
    }
    if let Some(s) = args.sigma3 {
        xv.sigma3_mpa = Some(s);
    }
    if let Some(j) = args.jobs {
        xv.jobs = j;
    }
    let engines = args.engines.clone().unwrap_or_else(|| xv.engines.clone());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}-crossval", cfg.name)));
    let executor = args.executor.build(&out)?;
    let report = run_crossval_on(&cfg, &xv, &engines, &out, args.quiet, &executor)?;
    print!("{}", format_report(&report));
    if args.strict {
        let failed: Vec<&str> = report
            .comparisons
            .iter()
            .filter(|c| !c.diagnostic && c.verdict != Verdict::Pass)
            .map(|c| c.title.as_str())
            .collect();
        let missing: Vec<&str> = report
            .outcomes
            .iter()
            .filter(|o| o.status != RunStatus::Ok)
            .map(|o| o.key.as_str())
            .collect();
        if !failed.is_empty() || !missing.is_empty() {
            bail!(
                "crossval --strict: failed comparisons [{}], runs without results [{}]",
                failed.join("; "),
                missing.join(", ")
            );
        }
    }
    Ok(())
}

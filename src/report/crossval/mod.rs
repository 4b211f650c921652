//! Cross-validation: the same specimen and protocol in rockdem, YADE (JCFpm, bonded) and
//! LIGGGHTS-PUBLIC (granular, unbonded), compared metric by metric.
//!
//! `rockdem crossval CONFIG --engines rockdem,yade,liggghts [--out DIR]`:
//! 1. reads CONFIG twice ([`read_config`]): as a [`RunConfig`] after removing its `[crossval]`
//!    table (RunConfig rejects unknown keys), and the `[crossval]` table as a [`CrossvalConfig`]
//!    ([`crate::decks::config`]);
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
//! 5. prints and writes `crossval.txt`, `crossval.json` and `curves.svg` (q–ε_a of every engine,
//!    [`write`]).
//!
//! An engine that is missing, crashes, times out or writes unparsable output gets one clear line
//! (install command, or its last log lines) and the other engines' results are kept.
//!
//! **Default tolerances** and their reasons: [`crate::decks::config`] (YADE secant E50 ±5 %, peak
//! ±10 %, tensile-crack fraction ±0.10; LIGGGHTS tangent E50 and peak ±10 %).
//!
//! **Bond moments.** JCFpm transmits no bond moment, whereas PFC's parallel bond always has k̄nĪ and
//! k̄sJ̄, also for β̄ = 0. The exact mapping therefore needs rockdem's `bond_moment_stiffness = false`
//! (the shipped crossval configs set it). **Diagnostic run** (`diagnose_bond_moments`, default on
//! when YADE runs): rockdem once more with `bond_moment_stiffness` flipped, reported next to the
//! YADE comparison, so that the share of the difference due to bond moments is measured, not guessed.

mod compare;
mod parse;
mod run;
pub mod synthesize;
pub mod write;

pub use crate::decks::config::{
    CrossvalConfig, EngineName, ModulusDefinition, Tolerance, Tolerances, parse_config, read_config,
};
pub use crate::exec::process::find_executable;
pub use compare::{liggghts_limitations, yade_limitations};
pub use parse::{parse_curve, parse_status_txt, parse_yade_cracks};
pub use write::{curves_plot, format_report};

use crate::bail;
use crate::decks;
use crate::error::{Context, Result};
use crate::exec::Executor;
use crate::lab::curve::CurvePoint;
use crate::lab::study::{RunConfig, prepare_specimen};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Install hint printed for a missing engine.
pub const INSTALL_HINT: &str =
    "install with `apt-get install -y yade liggghts` (Debian packages) or run scripts/setup.sh";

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
    /// One word for tables: ok, MISSING, FAILED, UNPARSABLE.
    pub fn short(&self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::Missing { .. } => "MISSING",
            RunStatus::Failed { .. } => "FAILED",
            RunStatus::Unparsable { .. } => "UNPARSABLE",
        }
    }

    /// The word and, for a run without results, its message.
    pub fn message(&self) -> String {
        match self {
            RunStatus::Ok => "ok".into(),
            RunStatus::Missing { message }
            | RunStatus::Failed { message }
            | RunStatus::Unparsable { message } => format!("{}: {message}", self.short()),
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
    /// Unloading modulus of the first unload–reload loop [GPa] ([`crate::lab::cycles`]); None
    /// without cycles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unloading_modulus_gpa: Option<f64>,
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

/// What `rockdem crossval` asks for: a config file and the values that override it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CrossvalOptions {
    /// Study config (TOML): a `rockdem run` config plus an optional `[crossval]` table.
    pub config: PathBuf,
    /// Engines to run (default: `crossval.engines`).
    pub engines: Option<Vec<EngineName>>,
    /// Output folder [default: results/<name>-crossval].
    pub out: Option<PathBuf>,
    /// Geometric scale of the specimen (overrides `specimen.scale`).
    pub scale: Option<f64>,
    /// Confining stress [MPa] (overrides `crossval.sigma3_mpa`).
    pub sigma3_mpa: Option<f64>,
    /// Runs at once (overrides `crossval.jobs`; 0 = all cores).
    pub jobs: Option<usize>,
    /// No progress lines.
    pub quiet: bool,
}

/// A cross-validation with its config read and its overrides applied, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossvalPlan {
    /// The study config without its `[crossval]` table.
    pub cfg: RunConfig,
    /// The `[crossval]` table.
    pub xv: CrossvalConfig,
    /// Engines to run.
    pub engines: Vec<EngineName>,
    /// Output folder.
    pub out: PathBuf,
    /// No progress lines.
    pub quiet: bool,
}

impl CrossvalOptions {
    /// Read the config and apply the overrides.
    pub fn plan(&self) -> Result<CrossvalPlan> {
        let (mut cfg, mut xv) = read_config(&self.config)?;
        crate::lab::overrides::refuse_scale_of_loaded_specimen(self.scale, &cfg)?;
        if let Some(s) = self.scale {
            cfg.specimen.scale = s;
        }
        if let Some(s) = self.sigma3_mpa {
            xv.sigma3_mpa = Some(s);
        }
        if let Some(j) = self.jobs {
            xv.jobs = j;
        }
        let engines = self.engines.clone().unwrap_or_else(|| xv.engines.clone());
        let out = self
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("results").join(format!("{}-crossval", cfg.name)));
        Ok(CrossvalPlan {
            cfg,
            xv,
            engines,
            out,
            quiet: self.quiet,
        })
    }
}

impl CrossvalPlan {
    /// Run it, the external engines on `executor` ([`run_crossval_on`]).
    pub fn run(&self, executor: Arc<Executor>) -> Result<CrossvalReport> {
        run_crossval_on(
            &self.cfg,
            &self.xv,
            &self.engines,
            &self.out,
            self.quiet,
            &executor,
        )
    }
}

impl CrossvalReport {
    /// An error naming every failed comparison (diagnostic ones aside) and every run without
    /// results, if there is one (`rockdem crossval --strict`).
    pub fn check_strict(&self) -> Result<()> {
        let failed: Vec<&str> = self
            .comparisons
            .iter()
            .filter(|c| !c.diagnostic && c.verdict != Verdict::Pass)
            .map(|c| c.title.as_str())
            .collect();
        let missing: Vec<&str> = self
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
        Ok(())
    }
}

/// Run the cross-validation of `cfg` with `xv` for `engines`, writing into `out` (created).
pub fn run_crossval(
    cfg: &RunConfig,
    xv: &CrossvalConfig,
    engines: &[EngineName],
    out: &Path,
    quiet: bool,
) -> Result<CrossvalReport> {
    run_crossval_on(cfg, xv, engines, out, quiet, &Executor::Local)
}

/// [`run_crossval`] with the external engines (YADE, LIGGGHTS) run on `executor`; rockdem's own
/// reference runs stay in this process.
pub fn run_crossval_on(
    cfg: &RunConfig,
    xv: &CrossvalConfig,
    engines: &[EngineName],
    out: &Path,
    quiet: bool,
    executor: &Executor,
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

    let jobs = run::plan_jobs(engines, mat_cfg.bonded, xv.diagnose_bond_moments)?;
    let (bonded, unbonded) = run::references(cfg, xv, &specimen, sigma3, &jobs)?;
    let prepared = run::Prepared {
        cfg,
        xv,
        specimen: &specimen,
        sigma3,
        bonded,
        unbonded,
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
    let outcomes = run::run_jobs(&prepared, &jobs, njobs, quiet);
    let comparisons = compare::comparisons(&outcomes, xv, &prepared.bonded.0);
    let report = CrossvalReport {
        rockdem_version: env!("CARGO_PKG_VERSION").into(),
        name: cfg.name.clone(),
        sigma3_mpa: sigma3,
        particles: specimen.len(),
        bond_pairs: specimen.bonds.len(),
        diameter_mm: specimen.diameter_m * 1e3,
        height_mm: specimen.height_m * 1e3,
        scale: specimen.config.scale,
        moment_contribution_factor: prepared.bonded.0.moment_contribution_factor,
        jobs: njobs,
        outcomes,
        comparisons,
        wall_clock_s: t0.elapsed().as_secs_f64(),
        out_dir: out.to_path_buf(),
    };
    write::write_outputs(&report, out)?;
    Ok(report)
}

//! `rockdem reproduce`: the seed paper's study re-run with rockdem, written up as a Markdown report
//! with SVG figures that compares every number of the paper (`reference/paper.toml`) with rockdem's.
//!
//! # What is run ([`Plan`])
//! - **Baseline** GPM and HPM triaxial tests at σ3 = 3, 6, 9 MPa with the reconstructed baseline
//!   configs (`configs/gpm-paper.toml`, `configs/hpm-paper.toml`): stress–strain curves against the
//!   paper's experiment and the Mohr–Coulomb fit (the paper's Fig. 5).
//! - **Five sweeps** for GPM and HPM at σ3 = [`SWEEP_CONFINEMENT_MPA`] (the paper does not state its
//!   sweep confinement; its sweeps all start at its 3 MPa baseline, 22.22 MPa ≈ the 22.39 MPa of the
//!   3 MPa experiment, so 3 MPa is assumed): E* 1–9 GPa read as multiples 1–9 of the baseline's
//!   `material.contact_modulus_gpa` and `material.bond_modulus_gpa` (the paper's E* is not PFC's), κ* 0.2–1.0 (contact and bond stiffness
//!   ratios together), μ 0.2–1.0 (`material.friction`), c̄ 10–50 MPa (`material.bond_cohesion_mpa`,
//!   σ̄c kept as configured), φ̄ 10–50° (`material.bond_friction_angle_deg`; the paper gives no
//!   range — an assumption). Every sweep is expanded with [`crate::lab::sweep::expand`].
//! - **Cyclic saturation**: UCS tests ([`TestKind::Ucs`]) on the GPM with c̄ calibrated (secant /
//!   regula falsi, [`calibrate`]) to the two measured UCS peaks that the text gives (N = 0: 5.70 MPa,
//!   N = 5: 52.84 MPa; its Table 2 is absent and no row of it is invented), once with σ̄c as
//!   configured ([`TensileMode::Fixed`], c̄ alone, the paper's wording) and once with σ̄c = c̄
//!   ([`TensileMode::Tied`], the baseline's own ratio carried along). With two points the paper's
//!   three-parameter fit σp = a + b·exp(−N/c) is underdetermined; the report says so.
//!
//! One specimen per kind is generated (with the baseline material) and reused by every run of that
//! kind (PFC practice: test micro-parameters are assigned after genesis). Identical runs (the sweep
//! low ends are the 3 MPa baseline) are run once. Runs are independent and spread over cores, one
//! engine thread each (rockdem's results do not depend on the thread count).
//!
//! # Modes
//! - local (default): run everything, write the report into `--out` (default `results/reproduce`,
//!   or `results/reproduce-quick` with `--quick`), assembled under a temporary name and renamed
//!   into place when complete ([`StagedDir`]);
//! - `--jobs DIR`: generate the specimens into `DIR/specimens/`, write every run as an independent
//!   `rockdem run` config `DIR/job_NNN.toml` plus `DIR/manifest.json` ([`JobManifest`]) and a Slurm
//!   array script `DIR/slurm.sh`; the cyclic calibration becomes a fixed c̄ grid
//!   ([`CyclicPlan::grid_mpa`]) inverted by interpolation;
//! - `--gather DIR`: build the same report from the results of such a folder (missing results are
//!   reported as "not run"); given the folder of an earlier local run instead (it has
//!   `results.json` and `runs/`), re-render its report into `--out` without re-running
//!   ([`rerender`]).
//!
//! Outputs: `report.md` (readable on its own: set-up and assumptions, baseline, sweeps, sensitivity,
//! cracks, cyclic saturation, the summary table of every reference entry, the largest differences
//! explained), `figures/*.svg` ([`crate::report::plot`]), `summary.csv`, `results.json`, and for local runs
//! `runs/<id>/` (curve, summary, config of every run) and `specimens/`.
//!
//! # Definitions used by the report
//! - Young's modulus E: tangent at 50 % of peak (ISRM), as in every rockdem summary.
//! - Trend fits: linear y = a + b·x and power law y = a·x^b (least squares on ln y vs ln x); R² is
//!   computed on y for both so they can be compared; "best" is the larger R² ([`best_fit`]).
//! - A stated trend is *reproduced* when rockdem's direction matches (relative change of the linear
//!   fit over the swept range beyond ±[`FLAT_CHANGE`] of the mean, else "flat") and the stated form
//!   fits with R² ≥ [`SHAPE_R2`] ([`judge_trend`]).
//! - Sensitivity of a quantity to a parameter: its relative change over the swept range,
//!   S = (y(x_hi) − y(x_lo)) / y(x_lo), from the measured end points ([`sensitivity`]).
//! - Values: relative error (rockdem − paper)/paper; "within 10 %" when |error| ≤ [`VALUE_TOLERANCE`].

use crate::error::{Error, Result};
use crate::lab::config::{EngineParams, MaterialConfig};
use crate::lab::curve::{CurvePoint, MohrCoulombFit, linear_fit, mohr_coulomb};
use crate::lab::genesis::{Specimen, SpecimenKind};
use crate::lab::output::{StagedDir, write_curve};
use crate::lab::protocol::{TestKind, TestRun};
use crate::lab::reference::{self, Entry};
use crate::lab::specimen::write_atomic;
use crate::lab::study::RunConfig;
use crate::lab::sweep::{SweepSpec, expand};
use crate::report::plot::{Plot, Series};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

/// The HPM baseline config (shipped next to the GPM one, which is [`crate::lab::study::DEFAULT_CONFIG`]).
pub const HPM_CONFIG: &str = include_str!("../../configs/hpm-paper.toml");
/// Confining stress of every sweep [MPa] (assumption, see the module docs).
pub const SWEEP_CONFINEMENT_MPA: f64 = 3.0;
/// Friction-angle sweep range [deg] (assumption: the paper gives none).
pub const FRICTION_ANGLE_RANGE_DEG: (f64, f64) = (10.0, 50.0);
/// Specimen scale of `--quick`.
pub const QUICK_SCALE: f64 = 0.35;
/// Relative tolerance for "within" verdicts on values [-].
pub const VALUE_TOLERANCE: f64 = 0.10;
/// R² a stated form must reach to count as reproduced [-].
pub const SHAPE_R2: f64 = 0.9;
/// Relative change over a sweep (of the mean) below which a quantity counts as flat [-].
pub const FLAT_CHANGE: f64 = 0.10;
/// Largest axial strain of the triaxial runs (raised from the configs' 0.03 so the strong sweep
/// variants reach their peak) [-].
pub const MAX_AXIAL_STRAIN: f64 = 0.05;
/// Largest axial strain of the UCS calibration runs (the N = 5 strength needs ≈ 4–5 %) [-].
pub const UCS_MAX_AXIAL_STRAIN: f64 = 0.10;
/// Format tag of [`JobManifest`].
pub const MANIFEST_FORMAT: &str = "rockdem-reproduce-jobs-1";

/// Arguments of `rockdem reproduce`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ReproduceArgs {
    /// Reduced study for CI: specimens at scale 0.35 (a few hundred particles), 3 points per
    /// sweep, HPM baseline at 3 MPa only, looser calibration; a few minutes on 2 cores.
    #[arg(long)]
    pub quick: bool,
    /// Report folder [default: results/reproduce, or results/reproduce-quick with --quick].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Instead of running, write every run as a job file (RunConfig TOML) plus manifest.json and
    /// a Slurm array script into this folder.
    #[arg(long, conflicts_with = "gather")]
    pub jobs: Option<PathBuf>,
    /// Build the report from the results of a folder written by --jobs (or re-render the report
    /// of an earlier local run from its results.json and runs/, into --out, default DIR.rerendered).
    #[arg(long)]
    pub gather: Option<PathBuf>,
    /// Runs at a time (0 = all cores); each run uses one engine thread.
    #[arg(long, default_value_t = 0, value_parser = crate::cli::args::workers)]
    pub threads: usize,
    /// Points per sweep, evenly spaced over each range (default 5, or 3 with --quick).
    #[arg(long, value_parser = crate::cli::args::sweep_points)]
    pub points: Option<usize>,
    /// Scale and loading rate of every run (instead of the mode's scale, 1.0 or 0.35 with
    /// --quick, and the shipped configs' 2 /s); the report states both and the command.
    #[command(flatten)]
    pub overrides: crate::cli::lab::RunOverrides,
    /// Replace an existing report folder (only once the new one is complete).
    #[arg(long)]
    pub overwrite: bool,
    /// Where the runs go. With `slurm`, the runs are written as with --jobs into `<out>.jobs`,
    /// submitted as one job array, waited for, and gathered into the report (as --gather: the
    /// c̄ calibration is the fixed grid of --jobs).
    #[command(flatten)]
    pub executor: crate::cli::executor::ExecutorArgs,
    /// No progress display.
    #[arg(long)]
    pub quiet: bool,
}

/// Where the loading rate of a report comes from: the shipped config, or `--rate`.
fn rate_provenance(rate_per_s: f64) -> String {
    let shipped = base_config(crate::lab::study::DEFAULT_CONFIG, "configs/gpm-paper.toml")
        .test
        .axial_strain_rate_per_s;
    if rate_per_s == shipped {
        " as configured".into()
    } else {
        format!(
            " (set with `--rate`; the shipped configs load at {} /s, and docs/benchmarks.md, \"Loading rate\", gives the rate effect)",
            sig(shipped)
        )
    }
}

/// The `rockdem reproduce` flags that give `plan` (`--quick` and any override of its scale,
/// points per sweep or loading rate), so the report names the command that made it.
fn command_flags(plan: &Plan) -> String {
    let mode = if plan.quick {
        Plan::quick()
    } else {
        Plan::full()
    };
    let mut f = String::new();
    if plan.quick {
        f.push_str(" --quick");
    }
    if plan.gpm.specimen.scale != mode.gpm.specimen.scale {
        f.push_str(&format!(" --scale {}", sig(plan.gpm.specimen.scale)));
    }
    let points = |p: &Plan| p.sweeps.first().map(|s| s.values.len());
    if points(plan) != points(&mode) {
        f.push_str(&format!(" --points {}", points(plan).unwrap_or(0)));
    }
    let rate = plan.gpm.test.axial_strain_rate_per_s;
    if rate != mode.gpm.test.axial_strain_rate_per_s {
        f.push_str(&format!(" --rate {}", sig(rate)));
    }
    f
}

/// Run `rockdem reproduce`.
pub fn run(args: &ReproduceArgs) -> crate::Result<()> {
    let default_out = || {
        PathBuf::from(if args.quick {
            "results/reproduce-quick"
        } else {
            "results/reproduce"
        })
    };
    let opts = RunOptions {
        threads: args.threads,
        overwrite: args.overwrite,
        quiet: args.quiet,
    };
    if let Some(dir) = &args.gather
        && !dir.join("manifest.json").is_file()
        && dir.join("results.json").is_file()
    {
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| dir.with_extension("rerendered"));
        let r = rerender(dir, &out, &opts)?;
        println!(
            "report: {} (re-rendered from {} runs of {})",
            r.report.display(),
            r.runs_with_results,
            dir.display()
        );
        return Ok(());
    }
    if let Some(dir) = &args.gather {
        let m = read_manifest(dir)?;
        let out = args.out.clone().unwrap_or_else(|| {
            PathBuf::from(if m.plan.quick {
                "results/reproduce-quick"
            } else {
                "results/reproduce"
            })
        });
        let r = gather(dir, &out, &opts)?;
        println!(
            "report: {} ({} of {} jobs had results)",
            r.report.display(),
            r.runs_with_results,
            r.runs_planned
        );
        return Ok(());
    }
    let mut plan = if args.quick {
        Plan::quick()
    } else {
        Plan::full()
    };
    plan.apply_overrides(&args.overrides.values())?;
    if let Some(n) = args.points {
        plan.set_points(n)?;
    }
    if args.executor.kind() != crate::exec::ExecutorKind::Local {
        if args.jobs.is_some() {
            crate::bail!(
                "--jobs writes job files for you to submit; --executor slurm submits them itself: \
                 give one of the two"
            );
        }
        let out = args.out.clone().unwrap_or_else(default_out);
        return run_on_executor(&plan, &out, &opts, &args.executor);
    }
    if let Some(dir) = &args.jobs {
        let m = export_jobs(&plan, dir, &opts)?;
        println!(
            "wrote {} job files, {} and {}",
            m.jobs.len(),
            dir.join("manifest.json").display(),
            dir.join("slurm.sh").display()
        );
        println!(
            "run each with: rockdem run {d}/job_NNN.toml --out {d}/results/job_NNN --threads 1 --resume",
            d = dir.display()
        );
        println!("  (Slurm: cd {} && sbatch slurm.sh)", dir.display());
        println!("then: rockdem reproduce --gather {}", dir.display());
        return Ok(());
    }
    let out = args.out.clone().unwrap_or_else(default_out);
    let r = run_plan(&plan, &out, &opts)?;
    println!(
        "report: {} ({} runs, {:.0} s wall clock)",
        r.report.display(),
        r.runs_with_results,
        r.wall_clock_s
    );
    Ok(())
}

/// Execution options.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Runs at a time (0 = all cores).
    pub threads: usize,
    /// Replace an existing output folder.
    pub overwrite: bool,
    /// No progress display.
    pub quiet: bool,
}

impl RunOptions {
    fn concurrency(&self) -> usize {
        if self.threads == 0 {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        } else {
            self.threads
        }
    }
}

/// What a finished `reproduce` produced.
#[derive(Debug, Clone)]
pub struct ReproduceResult {
    /// The report folder.
    pub out_dir: PathBuf,
    /// `report.md` inside it.
    pub report: PathBuf,
    /// Runs planned (fixed runs plus calibration runs made).
    pub runs_planned: usize,
    /// Runs with results.
    pub runs_with_results: usize,
    /// Wall-clock time [s].
    pub wall_clock_s: f64,
    /// The summary table.
    pub rows: Vec<Row>,
}

// ------------------------------------------------------------------------------------------------
// Plan

/// A swept micro-parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// Effective modulus E* (contact and bond).
    EffectiveModulus,
    /// Stiffness ratio κ* (contact and bond).
    StiffnessRatio,
    /// Friction coefficient μ.
    Friction,
    /// Bond cohesion c̄.
    Cohesion,
    /// Bond friction angle φ̄.
    FrictionAngle,
}

impl Param {
    /// All five, in the paper's section order (4.1–4.5).
    pub const ALL: [Param; 5] = [
        Param::EffectiveModulus,
        Param::StiffnessRatio,
        Param::Friction,
        Param::Cohesion,
        Param::FrictionAngle,
    ];

    /// Key used by the reference ids (`sweep.<key>.…`) and file names.
    pub fn key(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "emod",
            Param::StiffnessRatio => "kratio",
            Param::Friction => "fric",
            Param::Cohesion => "coh",
            Param::FrictionAngle => "fa",
        }
    }

    /// Name in the paper's sensitivity ranking (`sensitivity.peak_ranking`).
    pub fn ranking_name(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "effective_modulus",
            Param::StiffnessRatio => "stiffness_ratio",
            Param::Friction => "friction",
            Param::Cohesion => "cohesion",
            Param::FrictionAngle => "friction_angle",
        }
    }

    /// Words.
    pub fn name(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "effective modulus E*",
            Param::StiffnessRatio => "stiffness ratio κ*",
            Param::Friction => "friction coefficient μ",
            Param::Cohesion => "bond cohesion c̄",
            Param::FrictionAngle => "bond friction angle φ̄",
        }
    }

    /// Symbol with unit, for axes.
    pub fn axis(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "E* [GPa]",
            Param::StiffnessRatio => "κ* = kn/ks [-]",
            Param::Friction => "μ [-]",
            Param::Cohesion => "c̄ [MPa]",
            Param::FrictionAngle => "φ̄ [deg]",
        }
    }

    /// Paper section.
    pub fn section(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "4.1, Fig. 7",
            Param::StiffnessRatio => "4.2, Fig. 8",
            Param::Friction => "4.3, Fig. 9",
            Param::Cohesion => "4.4, Fig. 10–11",
            Param::FrictionAngle => "4.5, Fig. 12",
        }
    }

    /// The sweep as a `[sweep]` table: parameter path and the paths set to the same value.
    pub fn spec(self, values: Vec<f64>) -> SweepSpec {
        let (p, also): (&str, Vec<&str>) = match self {
            Param::EffectiveModulus => (
                "material.contact_modulus_gpa",
                vec!["material.bond_modulus_gpa"],
            ),
            Param::StiffnessRatio => (
                "material.contact_stiffness_ratio",
                vec!["material.bond_stiffness_ratio"],
            ),
            Param::Friction => ("material.friction", vec![]),
            Param::Cohesion => ("material.bond_cohesion_mpa", vec![]),
            Param::FrictionAngle => ("material.bond_friction_angle_deg", vec![]),
        };
        SweepSpec {
            parameter: p.into(),
            values,
            also: also.into_iter().map(String::from).collect(),
        }
    }

    /// Swept range: the paper's (`sweep.<key>.range`), or [`FRICTION_ANGLE_RANGE_DEG`] for φ̄.
    pub fn range(self) -> (f64, f64) {
        reference::get(&format!("sweep.{}.range", self.key()))
            .and_then(|e| Some((e.from?, e.to?)))
            .unwrap_or(FRICTION_ANGLE_RANGE_DEG)
    }

    /// `n` values evenly spaced over [`Param::range`] (rounded to 6 significant digits).
    pub fn values(self, n: usize) -> Vec<f64> {
        let (a, b) = self.range();
        linspace(a, b, n)
    }
}

/// `n` evenly spaced values from `a` to `b` (n ≥ 2), rounded to 6 significant digits.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n)
        .map(|k| round_sig(a + (b - a) * k as f64 / (n - 1) as f64, 6))
        .collect()
}

/// Round to `d` significant digits.
pub fn round_sig(v: f64, d: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let m = 10f64.powi(d - 1 - v.abs().log10().floor() as i32);
    (v * m).round() / m
}

/// One sweep of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// The parameter.
    pub param: Param,
    /// Its values.
    pub values: Vec<f64>,
}

/// How σ̄c moves during the cohesion calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TensileMode {
    /// σ̄c as configured (c̄ alone is adjusted: the paper's wording).
    Fixed,
    /// σ̄c = c̄ × (configured σ̄c / configured c̄).
    Tied,
}

impl TensileMode {
    /// Both.
    pub const ALL: [TensileMode; 2] = [TensileMode::Fixed, TensileMode::Tied];

    fn tag(self) -> &'static str {
        match self {
            TensileMode::Fixed => "tfix",
            TensileMode::Tied => "ttied",
        }
    }

    fn words(self) -> &'static str {
        match self {
            TensileMode::Fixed => "c̄ alone (σ̄c as configured)",
            TensileMode::Tied => "c̄ with σ̄c = c̄",
        }
    }
}

/// The cyclic-saturation part of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CyclicPlan {
    /// Calibration tolerance on the UCS [-].
    pub tolerance: f64,
    /// Largest number of UCS runs per calibration (target × mode).
    pub max_runs: usize,
    /// c̄ values [MPa] run by `--jobs` instead of the iterative calibration (both modes).
    pub grid_mpa: Vec<f64>,
    /// Tensile modes to calibrate.
    pub modes: Vec<TensileMode>,
}

/// A calibration target: the measured UCS after N saturation cycles (from the reference).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CyclicTarget {
    /// Saturation cycles.
    pub cycles: u32,
    /// Measured UCS [MPa].
    pub ucs_mpa: f64,
    /// Measured Young's modulus [GPa].
    pub youngs_gpa: f64,
}

/// The two targets the text gives (N = 0 and N = 5, `cyclic.peak`/`cyclic.youngs`).
pub fn cyclic_targets() -> Vec<CyclicTarget> {
    let p = reference::get("cyclic.peak");
    let e = reference::get("cyclic.youngs");
    let (Some(p), Some(e)) = (p, e) else {
        return vec![];
    };
    let mut out = Vec::new();
    if let (Some(u), Some(y)) = (p.from, e.from) {
        out.push(CyclicTarget {
            cycles: 0,
            ucs_mpa: u,
            youngs_gpa: y,
        });
    }
    if let (Some(u), Some(y)) = (p.to, e.to) {
        out.push(CyclicTarget {
            cycles: 5,
            ucs_mpa: u,
            youngs_gpa: y,
        });
    }
    out
}

/// Everything `reproduce` runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Quick mode.
    pub quick: bool,
    /// GPM base config.
    pub gpm: RunConfig,
    /// HPM base config (None: no HPM runs).
    pub hpm: Option<RunConfig>,
    /// Baseline confinements of the GPM [MPa].
    pub gpm_baseline_mpa: Vec<f64>,
    /// Baseline confinements of the HPM [MPa].
    pub hpm_baseline_mpa: Vec<f64>,
    /// Sweep confinement [MPa].
    pub sweep_confinement_mpa: f64,
    /// The sweeps (run for the GPM and, if present, the HPM).
    pub sweeps: Vec<SweepPlan>,
    /// Cyclic-saturation calibration (None: skipped).
    pub cyclic: Option<CyclicPlan>,
    /// Largest axial strain of the triaxial runs [-].
    pub max_axial_strain: f64,
    /// Largest axial strain of the UCS runs [-].
    pub ucs_max_axial_strain: f64,
}

fn base_config(text: &str, origin: &str) -> RunConfig {
    RunConfig::from_toml(text, origin).expect("shipped configs are valid (tests/configs.rs)")
}

impl Plan {
    /// The full study: the paper's specimens (scale 1), 5 points per sweep, both models at 3/6/9 MPa.
    pub fn full() -> Self {
        Self {
            quick: false,
            gpm: base_config(crate::lab::study::DEFAULT_CONFIG, "configs/gpm-paper.toml"),
            hpm: Some(base_config(HPM_CONFIG, "configs/hpm-paper.toml")),
            gpm_baseline_mpa: vec![3.0, 6.0, 9.0],
            hpm_baseline_mpa: vec![3.0, 6.0, 9.0],
            sweep_confinement_mpa: SWEEP_CONFINEMENT_MPA,
            sweeps: Param::ALL
                .iter()
                .map(|&p| SweepPlan {
                    param: p,
                    values: p.values(5),
                })
                .collect(),
            cyclic: Some(CyclicPlan {
                tolerance: 0.01,
                max_runs: 8,
                grid_mpa: vec![
                    2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.5, 15.0, 20.0, 30.0, 50.0, 75.0,
                    100.0, 125.0, 150.0, 200.0,
                ],
                modes: TensileMode::ALL.to_vec(),
            }),
            max_axial_strain: MAX_AXIAL_STRAIN,
            ucs_max_axial_strain: UCS_MAX_AXIAL_STRAIN,
        }
    }

    /// `--quick`: scale [`QUICK_SCALE`], 3 points per sweep, HPM baseline at 3 MPa only, 3 %
    /// calibration tolerance with at most 5 runs per calibration.
    pub fn quick() -> Self {
        let mut p = Self::full();
        p.quick = true;
        p.set_scale(QUICK_SCALE);
        p.set_points(3).expect("3 points");
        p.hpm_baseline_mpa = vec![3.0];
        if let Some(c) = &mut p.cyclic {
            c.tolerance = 0.03;
            c.max_runs = 5;
            c.grid_mpa = vec![3.0, 5.0, 7.5, 10.0, 15.0, 25.0, 50.0, 100.0, 150.0];
        }
        p
    }

    /// Set the specimen scale of both models.
    pub fn set_scale(&mut self, s: f64) {
        self.gpm.specimen.scale = s;
        if let Some(h) = &mut self.hpm {
            h.specimen.scale = s;
        }
    }

    /// Apply `--scale` / `--rate` to both models (validated like config values).
    pub fn apply_overrides(&mut self, o: &crate::lab::overrides::Overrides) -> Result<()> {
        o.apply(&mut self.gpm)?;
        if let Some(h) = &mut self.hpm {
            o.apply(h)?;
        }
        Ok(())
    }

    /// Set the number of points of every sweep (≥ 2).
    pub fn set_points(&mut self, n: usize) -> Result<()> {
        if n < 2 {
            return Err(crate::error::invalid(
                "--points",
                n,
                "at least 2 points per sweep",
            ));
        }
        for s in &mut self.sweeps {
            s.values = s.param.values(n);
        }
        Ok(())
    }

    /// Kinds in the plan (GPM, then HPM if present).
    pub fn kinds(&self) -> Vec<SpecimenKind> {
        let mut k = vec![SpecimenKind::Gpm];
        if self.hpm.is_some() {
            k.push(SpecimenKind::Hpm);
        }
        k
    }

    /// Base config of a kind.
    pub fn base(&self, kind: SpecimenKind) -> Option<&RunConfig> {
        match kind {
            SpecimenKind::Gpm => Some(&self.gpm),
            SpecimenKind::Hpm => self.hpm.as_ref(),
        }
    }

    fn baseline_mpa(&self, kind: SpecimenKind) -> &[f64] {
        match kind {
            SpecimenKind::Gpm => &self.gpm_baseline_mpa,
            SpecimenKind::Hpm => &self.hpm_baseline_mpa,
        }
    }

    /// One triaxial run of `kind` with `material` at σ3.
    pub fn triaxial(
        &self,
        kind: SpecimenKind,
        material: &MaterialConfig,
        sigma3: f64,
        id: String,
    ) -> Option<RunSpec> {
        let mut cfg = self.base(kind)?.clone();
        cfg.material = material.clone();
        cfg.test.kind = TestKind::Triaxial;
        cfg.test.confining_mpa = vec![sigma3];
        cfg.test.max_axial_strain = self.max_axial_strain;
        cfg.engine.threads = 1;
        cfg.name = id.clone();
        Some(RunSpec {
            id,
            kind,
            config: cfg,
        })
    }

    /// One GPM UCS run with bond cohesion `c` [MPa].
    pub fn ucs(&self, c: f64, mode: TensileMode) -> RunSpec {
        let mut cfg = self.gpm.clone();
        let ratio = cfg.material.bond_tensile_strength_mpa / cfg.material.bond_cohesion_mpa;
        cfg.material.bond_cohesion_mpa = c;
        if mode == TensileMode::Tied {
            cfg.material.bond_tensile_strength_mpa = round_sig(c * ratio, 6);
        }
        cfg.test.kind = TestKind::Ucs;
        cfg.test.confining_mpa = vec![];
        cfg.test.max_axial_strain = self.ucs_max_axial_strain;
        cfg.engine.threads = 1;
        let id = format!("gpm-ucs-coh_{}-{}", fmt_id(c), mode.tag());
        cfg.name = id.clone();
        RunSpec {
            id,
            kind: SpecimenKind::Gpm,
            config: cfg,
        }
    }

    /// The runs of one sweep for one kind (values in order).
    pub fn sweep_runs(&self, sweep: &SweepPlan, kind: SpecimenKind) -> Result<Vec<RunSpec>> {
        let Some(base) = self.triaxial(
            kind,
            &self
                .base(kind)
                .map(|b| b.material.clone())
                .unwrap_or_default(),
            self.sweep_confinement_mpa,
            String::new(),
        ) else {
            return Ok(vec![]);
        };
        let spec = sweep.param.spec(sweep.values.clone());
        let jobs = expand(&base.config, &spec, "reproduce")?;
        // The paper's E* is not PFC's (its macro E is ~5 GPa per GPa of E*): its sweep values are
        // read as multiples of its low end, the baseline, applied to the model's own E* and Ē*.
        let (ec, eb) = (
            base.config.material.contact_modulus_gpa,
            base.config.material.bond_modulus_gpa,
        );
        let low = Param::EffectiveModulus.range().0;
        Ok(jobs
            .into_iter()
            .map(|mut j| {
                if sweep.param == Param::EffectiveModulus {
                    j.config.material.contact_modulus_gpa = ec * j.value / low;
                    j.config.material.bond_modulus_gpa = eb * j.value / low;
                }
                let id = format!(
                    "{}-{}_{}-s3_{}",
                    kind_key(kind),
                    sweep.param.key(),
                    fmt_id(j.value),
                    fmt_id(self.sweep_confinement_mpa)
                );
                let mut config = j.config;
                config.name = id.clone();
                RunSpec { id, kind, config }
            })
            .collect())
    }

    /// Every run with a fixed config (baselines and sweeps), identical runs merged (first id kept).
    pub fn fixed_runs(&self) -> Result<Vec<RunSpec>> {
        let mut out: Vec<RunSpec> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut push = |r: RunSpec, out: &mut Vec<RunSpec>| {
            if seen.insert(r.key()) {
                out.push(r);
            }
        };
        for kind in self.kinds() {
            let m = self.base(kind).expect("kind in plan").material.clone();
            for &s in self.baseline_mpa(kind) {
                let id = format!("{}-base-s3_{}", kind_key(kind), fmt_id(s));
                if let Some(r) = self.triaxial(kind, &m, s, id) {
                    push(r, &mut out);
                }
            }
        }
        for kind in self.kinds() {
            for s in &self.sweeps {
                for r in self.sweep_runs(s, kind)? {
                    push(r, &mut out);
                }
            }
        }
        Ok(out)
    }

    /// The UCS grid of `--jobs` (both modes), identical runs merged.
    pub fn grid_runs(&self) -> Vec<RunSpec> {
        let Some(c) = &self.cyclic else {
            return vec![];
        };
        let mut out: Vec<RunSpec> = Vec::new();
        for &mode in &c.modes {
            for &v in &c.grid_mpa {
                let r = self.ucs(v, mode);
                if !out.iter().any(|o| o.key() == r.key()) {
                    out.push(r);
                }
            }
        }
        out
    }
}

/// "gpm" / "hpm".
pub fn kind_key(k: SpecimenKind) -> &'static str {
    match k {
        SpecimenKind::Gpm => "gpm",
        SpecimenKind::Hpm => "hpm",
    }
}

fn kind_upper(k: SpecimenKind) -> &'static str {
    match k {
        SpecimenKind::Gpm => "GPM",
        SpecimenKind::Hpm => "HPM",
    }
}

/// Shortest text of a value for ids ("0.2", "10", "12.5").
fn fmt_id(v: f64) -> String {
    format!("{}", round_sig(v, 6))
}

/// One run: a study config with a single test.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Readable unique id (also the run's folder name).
    pub id: String,
    /// Specimen kind.
    pub kind: SpecimenKind,
    /// The config (one confinement, engine threads 1).
    pub config: RunConfig,
}

impl RunSpec {
    /// Identity of the run: kind, material and test protocol (two runs with the same key give the
    /// same result on the same specimen).
    pub fn key(&self) -> String {
        run_key(self.kind, &self.config)
    }

    /// The test's σ3 [MPa] (0 for UCS).
    pub fn sigma3(&self) -> f64 {
        self.config.test.confinements_mpa()[0]
    }
}

/// See [`RunSpec::key`].
pub fn run_key(kind: SpecimenKind, cfg: &RunConfig) -> String {
    serde_json::to_string(&(kind, &cfg.material, &cfg.test)).unwrap_or_default()
}

// ------------------------------------------------------------------------------------------------
// Runs and their outcomes

/// What the report needs from one finished test (field names as in [`crate::lab::study::TestSummary`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Peak deviatoric stress [MPa].
    pub peak_deviatoric_stress_mpa: f64,
    /// Axial strain at peak [-].
    pub axial_strain_at_peak: f64,
    /// Young's modulus, tangent at 50 % of peak [GPa].
    pub youngs_modulus_gpa: f64,
    /// Secant modulus at 50 % of peak [GPa].
    pub youngs_modulus_secant50_gpa: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
    /// Tensile bond breaks during loading.
    pub cracks_tensile: u64,
    /// Shear bond breaks during loading.
    pub cracks_shear: u64,
    /// Tensile share [-].
    pub tensile_crack_fraction: f64,
    /// Loading cracks per specimen volume [1/mm³].
    pub crack_density_per_mm3: f64,
    /// Bond breaks during consolidation (before loading; not in the counts above).
    #[serde(default)]
    pub cracks_during_consolidation: u64,
    /// The curve fell below 95 % of the peak afterwards.
    pub peak_confirmed: bool,
    /// Why loading stopped.
    pub stop_reason: String,
    /// Mean unbalanced-force ratio before the peak [-].
    pub unbalanced_force_ratio_mean_prepeak: f64,
    /// Inertial number at peak [-].
    pub inertial_number: f64,
    /// Steps.
    pub steps: u64,
    /// Wall-clock time [s].
    pub wall_clock_s: f64,
    /// The loading curve (not serialised: written to `curve.csv`).
    #[serde(skip)]
    pub curve: Vec<CurvePoint>,
}

impl Outcome {
    /// From a finished test.
    pub fn from_run(run: &TestRun, specimen: &Specimen, wall_clock_s: f64) -> Self {
        let t = crate::lab::study::summarize_test(run, specimen, wall_clock_s);
        Self {
            peak_deviatoric_stress_mpa: t.peak_deviatoric_stress_mpa,
            axial_strain_at_peak: t.axial_strain_at_peak,
            youngs_modulus_gpa: t.youngs_modulus_tangent50_gpa,
            youngs_modulus_secant50_gpa: t.youngs_modulus_secant50_gpa,
            poisson_ratio: t.poisson_ratio,
            cracks_tensile: t.cracks_tensile,
            cracks_shear: t.cracks_shear,
            tensile_crack_fraction: t.tensile_crack_fraction.unwrap_or(f64::NAN),
            crack_density_per_mm3: t.crack_density_per_mm3,
            cracks_during_consolidation: t.cracks_during_consolidation as u64,
            peak_confirmed: t.peak_confirmed,
            stop_reason: match t.stop_reason {
                Some(r) => serde_json::to_value(r)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                None => "unfinished".into(),
            },
            unbalanced_force_ratio_mean_prepeak: t.unbalanced_force_ratio_mean_prepeak,
            inertial_number: t.inertial_number,
            steps: t.steps,
            wall_clock_s,
            curve: run.curve.clone(),
        }
    }

    /// From the first test of a `rockdem run` study summary (`summary.json`, as JSON).
    pub fn from_summary_json(v: &serde_json::Value) -> Option<Self> {
        Self::from_json(v.get("tests")?.as_array()?.first()?)
    }

    /// From a JSON object with the fields of [`Outcome`] (missing or null numbers become NaN).
    pub fn from_json(t: &serde_json::Value) -> Option<Self> {
        if !t.is_object() {
            return None;
        }
        let f = |k: &str| t.get(k).and_then(|x| x.as_f64()).unwrap_or(f64::NAN);
        let u = |k: &str| t.get(k).and_then(|x| x.as_u64()).unwrap_or(0);
        Some(Self {
            peak_deviatoric_stress_mpa: f("peak_deviatoric_stress_mpa"),
            axial_strain_at_peak: f("axial_strain_at_peak"),
            youngs_modulus_gpa: f("youngs_modulus_gpa"),
            youngs_modulus_secant50_gpa: f("youngs_modulus_secant50_gpa"),
            poisson_ratio: f("poisson_ratio"),
            cracks_tensile: u("cracks_tensile"),
            cracks_shear: u("cracks_shear"),
            tensile_crack_fraction: f("tensile_crack_fraction"),
            crack_density_per_mm3: f("crack_density_per_mm3"),
            cracks_during_consolidation: u("cracks_during_consolidation"),
            peak_confirmed: t
                .get("peak_confirmed")
                .and_then(|x| x.as_bool())
                .unwrap_or(false),
            stop_reason: t
                .get("stop_reason")
                .and_then(|x| x.as_str())
                .unwrap_or("")
                .to_string(),
            unbalanced_force_ratio_mean_prepeak: f("unbalanced_force_ratio_mean_prepeak"),
            inertial_number: f("inertial_number"),
            steps: u("steps"),
            wall_clock_s: f("wall_clock_s"),
            curve: Vec::new(),
        })
    }

    /// Tensile share [%].
    pub fn tensile_percent(&self) -> f64 {
        100.0 * self.tensile_crack_fraction
    }

    /// Loading cracks.
    pub fn cracks(&self) -> u64 {
        self.cracks_tensile + self.cracks_shear
    }
}

/// Parse a `curve.csv` written by [`crate::lab::output::write_curve`].
pub fn read_curve(path: &Path) -> Result<Vec<CurvePoint>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let bad = || {
            Error::Setup(format!(
                "{}: line {}: not a curve row",
                path.display(),
                n + 1
            ))
        };
        if f.len() < 11 {
            return Err(bad());
        }
        let g = |k: usize| f[k].trim().parse::<f64>().map_err(|_| bad());
        let i = |k: usize| f[k].trim().parse::<u64>().map_err(|_| bad());
        out.push(CurvePoint {
            step: i(0)?,
            time_s: g(1)?,
            axial_strain: g(2)?,
            lateral_strain: g(3)?,
            volumetric_strain: g(4)?,
            deviatoric_stress_mpa: g(5)?,
            axial_stress_mpa: g(6)?,
            confining_stress_mpa: g(7)?,
            cracks_tensile: i(8)?,
            cracks_shear: i(9)?,
            unbalanced_force_ratio: g(10)?,
        });
    }
    Ok(out)
}

/// A run and its result (an error message if it failed or has no results).
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// The run.
    pub spec: RunSpec,
    /// Its outcome.
    pub result: std::result::Result<Outcome, String>,
}

/// Facts of one specimen for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpecimenInfo {
    /// Kind.
    pub kind: SpecimenKind,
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
    /// Mean radius [mm].
    pub mean_radius_mm: f64,
    /// Scale [-].
    pub scale: f64,
    /// Genesis time [s] (0 when loaded).
    pub genesis_s: f64,
}

impl SpecimenInfo {
    fn of(s: &Specimen, genesis_s: f64) -> Self {
        let r = &s.spheres.radii;
        Self {
            kind: s.kind,
            particles: s.len(),
            bonds: s.bonds.len(),
            porosity: s.porosity,
            diameter_mm: s.diameter_m * 1e3,
            height_mm: s.height_m * 1e3,
            mean_radius_mm: r.iter().sum::<f64>() / r.len().max(1) as f64 * 1e3,
            scale: s.config.scale,
            genesis_s,
        }
    }
}

/// Generate the specimens of the plan (concurrently, one thread each).
fn make_specimens(plan: &Plan, quiet: bool) -> Result<Vec<(Specimen, f64)>> {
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
                while !finished.load(Ordering::Relaxed) {
                    std::thread::sleep(std::time::Duration::from_millis(500));
                    let mut line = exec.progress_line();
                    let width = 200;
                    if line.chars().count() > width {
                        line = line.chars().take(width).collect();
                    }
                    eprint!("\r\x1b[2K{line}");
                }
                eprintln!();
            });
        }
        let workers: Vec<_> = (0..concurrency)
            .map(|slot| {
                let exec = &exec;
                let tasks = &tasks;
                let next = &next;
                let calibrations = &calibrations;
                scope.spawn(move || {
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
                                let cal = calibrate(
                                    target.ucs_mpa,
                                    start,
                                    c.tolerance,
                                    c.max_runs,
                                    |x| {
                                        extra += 1;
                                        if extra > 3 {
                                            *exec.planned.lock().unwrap() += 1;
                                        }
                                        let rec = exec.get(&plan.ucs(x, *mode), slot);
                                        rec.result
                                            .as_ref()
                                            .ok()
                                            .map(|o| o.peak_deviatoric_stress_mpa)
                                    },
                                );
                                calibrations.lock().unwrap().push(Calibration {
                                    target: *target,
                                    mode: *mode,
                                    method: "secant / regula falsi on c̄".into(),
                                    search: cal,
                                });
                            }
                        }
                    }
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
    let rows = write_report(&data, staged.path(), wall)?;
    let with = data.records.values().filter(|r| r.result.is_ok()).count();
    let out_dir = staged.commit()?;
    Ok(ReproduceResult {
        report: out_dir.join("report.md"),
        out_dir,
        runs_planned: planned,
        runs_with_results: with,
        wall_clock_s: wall,
        rows,
    })
}

// ------------------------------------------------------------------------------------------------
// Cohesion calibration

/// One calibration run: c̄ and the UCS it gave.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalPoint {
    /// Bond cohesion [MPa].
    pub cohesion_mpa: f64,
    /// UCS peak [MPa].
    pub ucs_mpa: f64,
}

/// How a calibration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchStatus {
    /// A run is within the tolerance.
    Converged,
    /// The target lies between two runs but the run budget is spent (c̄ interpolated).
    Bracketed,
    /// The UCS stops responding to c̄ before the target (or c̄ would leave its bounds).
    Unreachable,
    /// Budget spent without a bracket.
    Budget,
    /// A run failed.
    Failed,
}

/// The runs of one calibration and how it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Search {
    /// Runs in the order made.
    pub points: Vec<CalPoint>,
    /// Outcome.
    pub status: SearchStatus,
}

/// Smallest and largest c̄ the calibration may try [MPa].
pub const COHESION_BOUNDS_MPA: (f64, f64) = (0.1, 2000.0);

fn bracket(points: &[CalPoint], target: f64) -> (Option<CalPoint>, Option<CalPoint>) {
    let lo = points
        .iter()
        .filter(|p| p.ucs_mpa < target)
        .max_by(|a, b| a.ucs_mpa.total_cmp(&b.ucs_mpa))
        .copied();
    let hi = points
        .iter()
        .filter(|p| p.ucs_mpa >= target)
        .min_by(|a, b| a.ucs_mpa.total_cmp(&b.ucs_mpa))
        .copied();
    (lo, hi)
}

/// c̄ interpolated linearly between the runs bracketing `target` (closest from below and above).
pub fn interpolate_cohesion(points: &[CalPoint], target: f64) -> Option<f64> {
    let (Some(lo), Some(hi)) = bracket(points, target) else {
        return None;
    };
    if hi.ucs_mpa == lo.ucs_mpa {
        return Some(0.5 * (lo.cohesion_mpa + hi.cohesion_mpa));
    }
    Some(
        lo.cohesion_mpa
            + (target - lo.ucs_mpa) * (hi.cohesion_mpa - lo.cohesion_mpa)
                / (hi.ucs_mpa - lo.ucs_mpa),
    )
}

/// Status of a finished set of runs (no further runs possible).
pub fn grid_status(points: &[CalPoint], target: f64, tol: f64) -> SearchStatus {
    if points
        .iter()
        .any(|p| (p.ucs_mpa - target).abs() <= tol * target)
    {
        SearchStatus::Converged
    } else if interpolate_cohesion(points, target).is_some() {
        SearchStatus::Bracketed
    } else if points.is_empty() {
        SearchStatus::Failed
    } else {
        SearchStatus::Unreachable
    }
}

/// Find c̄ with UCS(c̄) = `target` within `tol` (relative), starting at `start`, with at most
/// `max_runs` evaluations of `eval` (None = the run failed).
///
/// Step rule: with a bracket, regula falsi between the closest runs below and above the target
/// (bisection when that lands outside the bracket or on a c̄ already run); without one, a secant
/// through the two runs nearest the target side (first step: proportional, c̄·target/UCS), the step
/// limited to a factor 4 (8 for the first). The target is declared unreachable when c̄ was raised
/// (lowered) by ≥ 50 % without the UCS moving 5 % towards it, or when c̄ would leave
/// [`COHESION_BOUNDS_MPA`]. Trial values are rounded to 4 significant digits.
pub fn calibrate(
    target: f64,
    start: f64,
    tol: f64,
    max_runs: usize,
    mut eval: impl FnMut(f64) -> Option<f64>,
) -> Search {
    let mut points: Vec<CalPoint> = Vec::new();
    let mut x = round_sig(start, 4);
    loop {
        let Some(y) = eval(x) else {
            return Search {
                points,
                status: SearchStatus::Failed,
            };
        };
        points.push(CalPoint {
            cohesion_mpa: x,
            ucs_mpa: y,
        });
        if (y - target).abs() <= tol * target {
            return Search {
                points,
                status: SearchStatus::Converged,
            };
        }
        let out_of_budget = |points: Vec<CalPoint>| {
            let status = if interpolate_cohesion(&points, target).is_some() {
                SearchStatus::Bracketed
            } else {
                SearchStatus::Budget
            };
            Search { points, status }
        };
        if points.len() >= max_runs {
            return out_of_budget(points);
        }
        let tried = |v: f64, points: &[CalPoint]| {
            points
                .iter()
                .any(|p| (p.cohesion_mpa - v).abs() <= 0.005 * v.abs())
        };
        let next = match bracket(&points, target) {
            (Some(lo), Some(hi)) => {
                let (a, b) = (
                    lo.cohesion_mpa.min(hi.cohesion_mpa),
                    lo.cohesion_mpa.max(hi.cohesion_mpa),
                );
                let mut v = interpolate_cohesion(&points, target).unwrap_or(0.5 * (a + b));
                v = round_sig(v, 4);
                if !(v > a && v < b) || tried(v, &points) {
                    v = round_sig(0.5 * (a + b), 4);
                }
                if tried(v, &points) {
                    return out_of_budget(points);
                }
                v
            }
            (lo, hi) => {
                let up = hi.is_none() && lo.is_some();
                let mut side: Vec<CalPoint> = points.clone();
                side.sort_by(|a, b| a.cohesion_mpa.total_cmp(&b.cohesion_mpa));
                if !up {
                    side.reverse();
                }
                // side: ordered so that the last element is the furthest run in the needed direction.
                let n = side.len();
                let last = side[n - 1];
                let guess = if n >= 2 {
                    let prev = side[n - 2];
                    let dx = last.cohesion_mpa - prev.cohesion_mpa;
                    let dy = last.ucs_mpa - prev.ucs_mpa;
                    let moved_x = (last.cohesion_mpa / prev.cohesion_mpa).ln().abs() >= 1.5f64.ln();
                    let gain = if up { dy } else { -dy };
                    if moved_x && gain < 0.05 * (target - prev.ucs_mpa).abs() {
                        return Search {
                            points,
                            status: SearchStatus::Unreachable,
                        };
                    }
                    if dx != 0.0 && dy / dx > 0.0 {
                        last.cohesion_mpa + (target - last.ucs_mpa) * dx / dy
                    } else {
                        last.cohesion_mpa * if up { 2.0 } else { 0.5 }
                    }
                } else if last.ucs_mpa > 0.0 {
                    last.cohesion_mpa * target / last.ucs_mpa
                } else {
                    last.cohesion_mpa * 2.0
                };
                let f = if n >= 2 { 4.0 } else { 8.0 };
                let c = last.cohesion_mpa;
                let v = if up {
                    guess.clamp(c * 1.05, c * f)
                } else {
                    guess.clamp(c / f, c / 1.05)
                };
                let v = round_sig(v, 4);
                if !(COHESION_BOUNDS_MPA.0..=COHESION_BOUNDS_MPA.1).contains(&v) {
                    return Search {
                        points,
                        status: SearchStatus::Unreachable,
                    };
                }
                v
            }
        };
        x = next;
    }
}

/// One calibration: its target, tensile mode and runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Target.
    pub target: CyclicTarget,
    /// How σ̄c moves.
    pub mode: TensileMode,
    /// "secant / regula falsi on c̄" or "grid + interpolation".
    pub method: String,
    /// Runs and status.
    pub search: Search,
}

impl Calibration {
    /// The run closest to the target.
    pub fn best(&self) -> Option<CalPoint> {
        self.search
            .points
            .iter()
            .min_by(|a, b| {
                (a.ucs_mpa - self.target.ucs_mpa)
                    .abs()
                    .total_cmp(&(b.ucs_mpa - self.target.ucs_mpa).abs())
            })
            .copied()
    }

    /// Calibrated c̄: the best run's when converged, else interpolated between bracketing runs.
    pub fn cohesion(&self) -> Option<f64> {
        match self.search.status {
            SearchStatus::Converged => self.best().map(|p| p.cohesion_mpa),
            _ => interpolate_cohesion(&self.search.points, self.target.ucs_mpa),
        }
    }

    /// Relative error of the best run [-].
    pub fn residual(&self) -> Option<f64> {
        self.best()
            .map(|p| (p.ucs_mpa - self.target.ucs_mpa) / self.target.ucs_mpa)
    }

    /// Largest UCS reached [MPa].
    pub fn max_ucs(&self) -> Option<CalPoint> {
        self.search
            .points
            .iter()
            .max_by(|a, b| a.ucs_mpa.total_cmp(&b.ucs_mpa))
            .copied()
    }
}

// ------------------------------------------------------------------------------------------------
// Trend fits, trend verdicts, sensitivity

/// Functional form of a trend fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Form {
    /// y = a + b·x.
    Linear,
    /// y = a·x^b (fitted as ln y = ln a + b·ln x).
    Power,
    /// y = a + b·ln x.
    Logarithmic,
}

/// A fitted trend; R² on y (not on ln y), so forms are comparable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrendFit {
    /// Form.
    pub form: Form,
    /// a.
    pub a: f64,
    /// b.
    pub b: f64,
    /// Coefficient of determination on y [-].
    pub r2: f64,
    /// Points used.
    pub n: usize,
}

impl TrendFit {
    /// Evaluate at x.
    pub fn eval(&self, x: f64) -> f64 {
        match self.form {
            Form::Linear => self.a + self.b * x,
            Form::Power => self.a * x.powf(self.b),
            Form::Logarithmic => self.a + self.b * x.ln(),
        }
    }

    /// The equation as text.
    pub fn equation(&self) -> String {
        match self.form {
            Form::Linear => format!(
                "y = {} {} {}·x",
                sig(self.a),
                sign(self.b),
                sig(self.b.abs())
            ),
            Form::Power => format!("y = {}·x^{}", sig(self.a), sig(self.b)),
            Form::Logarithmic => format!(
                "y = {} {} {}·ln x",
                sig(self.a),
                sign(self.b),
                sig(self.b.abs())
            ),
        }
    }
}

fn sign(v: f64) -> &'static str {
    if v < 0.0 { "−" } else { "+" }
}

/// Coefficient of determination of predictions `yhat` for `y`.
pub fn r_squared(y: &[f64], yhat: &[f64]) -> f64 {
    let n = y.len() as f64;
    let m = y.iter().sum::<f64>() / n;
    let ss_tot: f64 = y.iter().map(|v| (v - m).powi(2)).sum();
    let ss_res: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b).powi(2)).sum();
    if ss_tot <= 1e-300 {
        if ss_res <= 1e-300 { 1.0 } else { 0.0 }
    } else {
        1.0 - ss_res / ss_tot
    }
}

fn finite_pairs(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    x.iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip()
}

/// Least-squares fit of `form` to the finite (x, y) pairs; None when impossible (fewer than two
/// distinct x, or non-positive values for a logarithm).
pub fn fit_trend(form: Form, x: &[f64], y: &[f64]) -> Option<TrendFit> {
    let (x, y) = finite_pairs(x, y);
    let (tx, ty): (Vec<f64>, Vec<f64>) = match form {
        Form::Linear => (x.clone(), y.clone()),
        Form::Power => {
            if x.iter().chain(&y).any(|v| *v <= 0.0) {
                return None;
            }
            (
                x.iter().map(|v| v.ln()).collect(),
                y.iter().map(|v| v.ln()).collect(),
            )
        }
        Form::Logarithmic => {
            if x.iter().any(|v| *v <= 0.0) {
                return None;
            }
            (x.iter().map(|v| v.ln()).collect(), y.clone())
        }
    };
    let (slope, icpt) = linear_fit(&tx, &ty)?;
    let a = if form == Form::Power {
        icpt.exp()
    } else {
        icpt
    };
    let mut f = TrendFit {
        form,
        a,
        b: slope,
        r2: 0.0,
        n: x.len(),
    };
    let yhat: Vec<f64> = x.iter().map(|&v| f.eval(v)).collect();
    f.r2 = r_squared(&y, &yhat);
    Some(f)
}

/// The better (larger R²) of the linear and power-law fits.
pub fn best_fit(x: &[f64], y: &[f64]) -> Option<TrendFit> {
    let l = fit_trend(Form::Linear, x, y);
    let p = fit_trend(Form::Power, x, y);
    match (l, p) {
        (Some(l), Some(p)) => Some(if p.r2 > l.r2 { p } else { l }),
        (l, p) => l.or(p),
    }
}

/// Direction of a trend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Increasing.
    Up,
    /// Decreasing.
    Down,
    /// Change within ±[`FLAT_CHANGE`] of the mean.
    Flat,
}

impl Direction {
    fn words(self) -> &'static str {
        match self {
            Direction::Up => "increasing",
            Direction::Down => "decreasing",
            Direction::Flat => "flat",
        }
    }
}

/// Change of the linear fit over the swept range relative to the mean |y| [-].
pub fn relative_change(x: &[f64], y: &[f64]) -> Option<f64> {
    let (x, y) = finite_pairs(x, y);
    let f = fit_trend(Form::Linear, &x, &y)?;
    let lo = x.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let m = y.iter().map(|v| v.abs()).sum::<f64>() / y.len() as f64;
    if m <= 0.0 {
        return None;
    }
    Some(f.b * (hi - lo) / m)
}

/// Direction of rockdem's data ([`relative_change`] against ±[`FLAT_CHANGE`]).
pub fn direction(x: &[f64], y: &[f64]) -> Option<Direction> {
    let c = relative_change(x, y)?;
    Some(if c > FLAT_CHANGE {
        Direction::Up
    } else if c < -FLAT_CHANGE {
        Direction::Down
    } else {
        Direction::Flat
    })
}

/// Direction the paper states: from its trend word, else from its end values.
pub fn paper_direction(trend: &str, from: Option<f64>, to: Option<f64>) -> Direction {
    match trend {
        "none" => Direction::Flat,
        "increasing" => Direction::Up,
        "linear_decrease" | "logarithmic_decrease" | "negative_power_law" => Direction::Down,
        _ => match (from, to) {
            (Some(a), Some(b)) if b < a => Direction::Down,
            _ => Direction::Up,
        },
    }
}

/// The form a stated trend names (None: direction only).
pub fn stated_form(trend: &str) -> Option<Form> {
    match trend {
        "linear" | "linear_decrease" => Some(Form::Linear),
        "power_law" | "negative_power_law" => Some(Form::Power),
        "logarithmic_decrease" => Some(Form::Logarithmic),
        _ => None,
    }
}

/// A verdict of the summary table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// |relative error| ≤ [`VALUE_TOLERANCE`].
    Within,
    /// |relative error| > [`VALUE_TOLERANCE`].
    Differs,
    /// Stated trend (direction and form) reproduced, or a qualitative statement holds.
    Reproduced,
    /// Direction reproduced, but the stated form does not fit (R² < [`SHAPE_R2`]) or cannot be
    /// tested (two points).
    DirectionOnly,
    /// Not reproduced.
    NotReproduced,
    /// No meaningful comparison (see the note).
    NotComparable,
    /// A process parameter or an input of the study, not a result.
    Input,
    /// The runs needed are missing or failed.
    NotRun,
}

impl Verdict {
    /// Table text.
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Within => "within 10 %",
            Verdict::Differs => "differs > 10 %",
            Verdict::Reproduced => "reproduced",
            Verdict::DirectionOnly => "direction only",
            Verdict::NotReproduced => "not reproduced",
            Verdict::NotComparable => "not comparable",
            Verdict::Input => "input",
            Verdict::NotRun => "not run",
        }
    }
}

/// Verdict on a value: relative error and within/differs.
pub fn value_verdict(paper: f64, ours: f64, tol: f64) -> (Option<f64>, Verdict) {
    if !(paper.is_finite() && ours.is_finite()) {
        return (None, Verdict::NotRun);
    }
    if paper == 0.0 {
        return (None, Verdict::NotComparable);
    }
    let e = (ours - paper) / paper;
    (
        Some(e),
        if e.abs() <= tol {
            Verdict::Within
        } else {
            Verdict::Differs
        },
    )
}

/// Outcome of [`judge_trend`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrendJudgement {
    /// Verdict.
    pub verdict: Verdict,
    /// Paper's direction.
    pub paper: Direction,
    /// rockdem's direction.
    pub ours: Option<Direction>,
    /// Fit of the stated form, if it names one.
    pub stated_fit: Option<TrendFit>,
    /// Best of linear/power.
    pub best: Option<TrendFit>,
    /// Explanation.
    pub text: String,
}

/// Does rockdem's (x, y) reproduce the stated trend? Reproduced: same direction and, when the
/// trend names a form, that form fits with R² ≥ [`SHAPE_R2`] (three or more points). Direction
/// only: same direction, form not met or untestable. Not reproduced: other direction.
pub fn judge_trend(
    trend: &str,
    from: Option<f64>,
    to: Option<f64>,
    x: &[f64],
    y: &[f64],
) -> TrendJudgement {
    let paper = paper_direction(trend, from, to);
    let (fx, fy) = finite_pairs(x, y);
    let best = best_fit(&fx, &fy);
    let form = stated_form(trend);
    let stated_fit = form.and_then(|f| fit_trend(f, &fx, &fy));
    let Some(ours) = direction(&fx, &fy) else {
        return TrendJudgement {
            verdict: Verdict::NotRun,
            paper,
            ours: None,
            stated_fit,
            best,
            text: format!("{} valid point(s): no trend", fx.len()),
        };
    };
    let change = relative_change(&fx, &fy).unwrap_or(f64::NAN);
    let mut text = format!(
        "rockdem {} ({:+.0} % of the mean over the range); paper {}",
        ours.words(),
        100.0 * change,
        trend.replace('_', " ")
    );
    let verdict = if ours != paper {
        Verdict::NotReproduced
    } else if let Some(f) = form {
        match stated_fit {
            Some(sf) if fx.len() >= 3 && sf.r2 >= SHAPE_R2 => {
                let _ = write!(text, "; {:?} R² = {:.3}", f, sf.r2);
                Verdict::Reproduced
            }
            Some(sf) if fx.len() >= 3 => {
                let _ = write!(text, "; {:?} R² = {:.3} < {SHAPE_R2}", f, sf.r2);
                Verdict::DirectionOnly
            }
            _ => {
                let _ = write!(text, "; form not testable with {} points", fx.len());
                Verdict::DirectionOnly
            }
        }
    } else {
        Verdict::Reproduced
    };
    TrendJudgement {
        verdict,
        paper,
        ours: Some(ours),
        stated_fit,
        best,
        text,
    }
}

/// Relative change over the swept range, S = (y(x_hi) − y(x_lo)) / y(x_lo), from the measured
/// runs at the lowest and highest x (non-finite points skipped).
pub fn sensitivity(x: &[f64], y: &[f64]) -> Option<f64> {
    let (x, y) = finite_pairs(x, y);
    if x.len() < 2 {
        return None;
    }
    let lo = (0..x.len()).min_by(|&a, &b| x[a].total_cmp(&x[b]))?;
    let hi = (0..x.len()).max_by(|&a, &b| x[a].total_cmp(&x[b]))?;
    if lo == hi || y[lo] == 0.0 {
        return None;
    }
    Some((y[hi] - y[lo]) / y[lo])
}

/// Names ordered by |S|, largest first (ties keep input order).
pub fn ranking(s: &[(String, f64)]) -> Vec<String> {
    let mut v: Vec<&(String, f64)> = s.iter().filter(|p| p.1.is_finite()).collect();
    v.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    v.into_iter().map(|p| p.0.clone()).collect()
}

/// Parse a ranking written as "a > b > c".
pub fn parse_ranking(s: &str) -> Vec<String> {
    s.split('>')
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

/// Compare rockdem's ranking with the paper's over the paper's items: (same order, concordant
/// pairs, pairs compared).
pub fn ranking_agreement(paper: &[String], ours: &[String]) -> (bool, usize, usize) {
    let pos = |n: &String| ours.iter().position(|o| o == n);
    let items: Vec<(usize, usize)> = paper
        .iter()
        .enumerate()
        .filter_map(|(i, n)| pos(n).map(|j| (i, j)))
        .collect();
    let mut good = 0;
    let mut total = 0;
    for a in 0..items.len() {
        for b in a + 1..items.len() {
            total += 1;
            if (items[a].0 < items[b].0) == (items[a].1 < items[b].1) {
                good += 1;
            }
        }
    }
    (items.len() == paper.len() && good == total, good, total)
}

// ------------------------------------------------------------------------------------------------
// Summary table

/// rockdem's side of one comparison.
#[derive(Debug, Clone, PartialEq)]
pub enum Ours {
    /// A single value (in the entry's unit).
    Value(f64),
    /// A sweep (x in the sweep's unit, y in the entry's unit): compared at its ends, by its mean
    /// (single-value entries) and by its trend.
    Sweep {
        /// Swept values.
        x: Vec<f64>,
        /// rockdem's values.
        y: Vec<f64>,
    },
    /// A ranking of names.
    Ranking(Vec<String>),
    /// A statement (needs an explicit verdict).
    Text(String),
    /// Nothing to compare: the runs are missing or failed.
    Missing(String),
}

/// rockdem's number for a reference entry, with how to judge it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The number(s).
    pub ours: Ours,
    /// False: values are shown but not judged (the note says why).
    pub comparable: bool,
    /// Verdict that replaces the automatic one of the value rows.
    pub verdict: Option<Verdict>,
    /// Note for the table.
    pub note: String,
}

impl Finding {
    /// A comparable finding.
    pub fn new(ours: Ours) -> Self {
        Self {
            ours,
            comparable: true,
            verdict: None,
            note: String::new(),
        }
    }

    /// A value.
    pub fn value(v: f64) -> Self {
        Self::new(Ours::Value(v))
    }

    /// A sweep.
    pub fn sweep(x: Vec<f64>, y: Vec<f64>) -> Self {
        Self::new(Ours::Sweep { x, y })
    }

    /// Values not judged.
    pub fn not_comparable(mut self, note: impl Into<String>) -> Self {
        self.comparable = false;
        self.add_note(note);
        self
    }

    /// Fixed verdict.
    pub fn verdict(mut self, v: Verdict) -> Self {
        self.verdict = Some(v);
        self
    }

    /// Add a note.
    pub fn note(mut self, n: impl Into<String>) -> Self {
        self.add_note(n);
        self
    }

    fn add_note(&mut self, n: impl Into<String>) {
        let n = n.into();
        if n.is_empty() {
            return;
        }
        if !self.note.is_empty() {
            self.note.push_str("; ");
        }
        self.note.push_str(&n);
    }
}

/// One row of the summary table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Reference id.
    pub id: String,
    /// "", "from", "to", "mean" or "trend".
    pub part: String,
    /// Quantity (from the reference).
    pub quantity: String,
    /// The paper's number.
    pub paper: String,
    /// rockdem's.
    pub ours: String,
    /// (rockdem − paper)/paper.
    pub rel_error: Option<f64>,
    /// Verdict.
    pub verdict: Verdict,
    /// Note.
    pub note: String,
}

/// Value as text with about 4 significant digits ("—" if not finite).
pub fn sig(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.3e}");
    }
    let d = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let t = format!("{v:.d$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

fn with_unit(v: String, unit: &str) -> String {
    match unit {
        "-" | "" => v,
        "%" => format!("{v} %"),
        "deg" => format!("{v}°"),
        u => format!("{v} {u}"),
    }
}

fn paper_text(e: &Entry) -> String {
    match (e.value, e.from, e.to) {
        (Some(v), _, _) => with_unit(sig(v), &e.unit),
        (None, Some(a), Some(b)) => format!("{} → {}", sig(a), with_unit(sig(b), &e.unit)),
        _ => e
            .trend
            .clone()
            .map(|t| t.replace('_', " "))
            .unwrap_or_else(|| "(no value in the text)".into()),
    }
}

/// One or more table rows per reference entry (see [`Ours`]); entries without a finding get a
/// row saying why (process parameters: "input").
pub fn summary_rows(entries: &[Entry], findings: &BTreeMap<String, Finding>, tol: f64) -> Vec<Row> {
    let mut rows = Vec::new();
    for e in entries {
        let base = |part: &str, paper: String, ours: String, err, verdict, note: &str| Row {
            id: e.id.clone(),
            part: part.into(),
            quantity: e.quantity.clone(),
            paper,
            ours,
            rel_error: err,
            verdict,
            note: note.to_string(),
        };
        let Some(f) = findings.get(&e.id) else {
            let (v, note) = if e.source == "process" {
                (
                    Verdict::Input,
                    "process parameter of the printed samples; not simulated",
                )
            } else {
                (Verdict::NotComparable, "not simulated by rockdem reproduce")
            };
            rows.push(base("", paper_text(e), "—".into(), None, v, note));
            continue;
        };
        let judged = |v: Verdict| {
            if let Some(o) = f.verdict {
                o
            } else if f.comparable {
                v
            } else {
                Verdict::NotComparable
            }
        };
        match &f.ours {
            Ours::Missing(why) => {
                rows.push(base(
                    "",
                    paper_text(e),
                    "—".into(),
                    None,
                    Verdict::NotRun,
                    &format!(
                        "{why}{}{}",
                        if f.note.is_empty() { "" } else { "; " },
                        f.note
                    ),
                ));
            }
            Ours::Value(v) => {
                let (err, verdict) = match e.value {
                    Some(p) => value_verdict(p, *v, tol),
                    None => (None, Verdict::NotComparable),
                };
                rows.push(base(
                    "",
                    paper_text(e),
                    with_unit(sig(*v), &e.unit),
                    err,
                    judged(verdict),
                    &f.note,
                ));
            }
            Ours::Sweep { x, y } => {
                let (fx, fy) = finite_pairs(x, y);
                let n0 = rows.len();
                if fx.is_empty() {
                    rows.push(base(
                        "",
                        paper_text(e),
                        "—".into(),
                        None,
                        Verdict::NotRun,
                        &format!(
                            "no finished runs{}",
                            if f.note.is_empty() { "" } else { "; " }
                        )
                        .to_string()
                        .chars()
                        .chain(f.note.chars())
                        .collect::<String>(),
                    ));
                    continue;
                }
                let lo = (0..fx.len())
                    .min_by(|&a, &b| fx[a].total_cmp(&fx[b]))
                    .expect("non-empty");
                let hi = (0..fx.len())
                    .max_by(|&a, &b| fx[a].total_cmp(&fx[b]))
                    .expect("non-empty");
                if let (Some(pf), Some(pt)) = (e.from, e.to) {
                    for (part, p, k) in [("from", pf, lo), ("to", pt, hi)] {
                        let (err, verdict) = value_verdict(p, fy[k], tol);
                        rows.push(base(
                            part,
                            with_unit(sig(p), &e.unit),
                            format!("{} (at x = {})", with_unit(sig(fy[k]), &e.unit), sig(fx[k])),
                            err,
                            judged(verdict),
                            &f.note,
                        ));
                    }
                }
                if let Some(p) = e.value {
                    let m = fy.iter().sum::<f64>() / fy.len() as f64;
                    let (err, verdict) = value_verdict(p, m, tol);
                    rows.push(base(
                        "mean",
                        with_unit(sig(p), &e.unit),
                        format!("{} (mean of {})", with_unit(sig(m), &e.unit), fy.len()),
                        err,
                        judged(verdict),
                        &f.note,
                    ));
                }
                if let Some(t) = &e.trend {
                    let j = judge_trend(t, e.from, e.to, &fx, &fy);
                    let best = j
                        .best
                        .map(|b| format!(" [best {:?}, R² = {:.3}]", b.form, b.r2))
                        .unwrap_or_default();
                    rows.push(base(
                        "trend",
                        t.replace('_', " "),
                        format!("{}{best}", j.text),
                        None,
                        j.verdict,
                        &f.note,
                    ));
                }
                if rows.len() == n0 {
                    rows.push(base(
                        "",
                        paper_text(e),
                        format!("{} → {}", sig(fy[lo]), with_unit(sig(fy[hi]), &e.unit)),
                        None,
                        f.verdict.unwrap_or(Verdict::NotComparable),
                        &f.note,
                    ));
                }
            }
            Ours::Ranking(r) => {
                let paper = parse_ranking(e.trend.as_deref().unwrap_or(""));
                let (same, good, total) = ranking_agreement(&paper, r);
                rows.push(base(
                    "",
                    paper.join(" > "),
                    r.join(" > "),
                    None,
                    f.verdict.unwrap_or(if same {
                        Verdict::Reproduced
                    } else {
                        Verdict::NotReproduced
                    }),
                    &format!(
                        "{good} of {total} pairs in the paper's order{}{}",
                        if f.note.is_empty() { "" } else { "; " },
                        f.note
                    ),
                ));
            }
            Ours::Text(s) => {
                rows.push(base(
                    "",
                    paper_text(e),
                    s.clone(),
                    None,
                    f.verdict.unwrap_or(Verdict::NotComparable),
                    &f.note,
                ));
            }
        }
    }
    rows
}

// ------------------------------------------------------------------------------------------------
// Collected results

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

    fn base_material(&self, kind: SpecimenKind) -> Option<MaterialConfig> {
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

    fn sweep_of(&self, p: Param, kind: SpecimenKind) -> Option<SweepData<'_>> {
        let sw = self.plan.sweeps.iter().find(|s| s.param == p)?;
        let d = self.sweep(sw, kind);
        (!d.x.is_empty()).then_some(d)
    }

    fn specimen(&self, kind: SpecimenKind) -> Option<&SpecimenInfo> {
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
fn sensitivities(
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

/// rockdem's number for every reference entry it can speak to.
pub fn findings(data: &Data) -> BTreeMap<String, Finding> {
    use SpecimenKind::{Gpm, Hpm};
    let mut f: BTreeMap<String, Finding> = BTreeMap::new();
    let quick_note = if data.plan.quick {
        "quick mode (reduced specimen)"
    } else {
        ""
    };
    // Baseline vs experiment.
    let mut errs = Vec::new();
    for &s in &[3.0, 6.0, 9.0] {
        let k = s as i64;
        match data.baseline(Gpm, s) {
            Ok(o) => {
                f.insert(
                    format!("exp.peak.s3_{k}"),
                    Finding::value(o.peak_deviatoric_stress_mpa).note("GPM baseline"),
                );
                f.insert(
                    format!("exp.youngs.s3_{k}"),
                    Finding::value(o.youngs_modulus_gpa)
                        .note("GPM baseline; E = tangent at 50 % of peak"),
                );
                f.insert(
                    format!("exp.poisson.s3_{k}"),
                    Finding::value(o.poisson_ratio).note("GPM baseline, 40–60 % window"),
                );
                if let Some(p) = reference::value(&format!("exp.peak.s3_{k}")) {
                    errs.push((o.peak_deviatoric_stress_mpa - p).abs() / p);
                }
            }
            Err(e) => {
                for q in ["peak", "youngs", "poisson"] {
                    f.insert(
                        format!("exp.{q}.s3_{k}"),
                        Finding::new(Ours::Missing(e.clone())),
                    );
                }
            }
        }
    }
    let err_verdict = |v: f64| {
        if v <= 100.0 * VALUE_TOLERANCE {
            Verdict::Reproduced
        } else {
            Verdict::NotReproduced
        }
    };
    let err_note = "rockdem's own error against the experiment; reproduced when ≤ 10 %";
    if !errs.is_empty() {
        let m = 100.0 * errs.iter().sum::<f64>() / errs.len() as f64;
        f.insert(
            "model.gpm.mean_peak_error".into(),
            Finding::value(m)
                .verdict(err_verdict(m))
                .note(format!("{err_note}; over {} confinement(s)", errs.len())),
        );
    }
    let strains: Vec<String> = data
        .baseline_mpa(Gpm)
        .iter()
        .filter_map(|&s| {
            data.baseline(Gpm, s)
                .ok()
                .map(|o| format!("{} %", sig(100.0 * o.axial_strain_at_peak)))
        })
        .collect();
    f.insert(
        "model.gpm.mean_peak_strain_error".into(),
        Finding::new(Ours::Text(format!(
            "rockdem ε_peak: {}",
            strains.join(", ")
        )))
        .verdict(Verdict::NotComparable)
        .note("the experimental peak strains are only in Fig. 1, absent from the text"),
    );
    match data.mohr(Gpm) {
        Some(mc) => {
            let ce = reference::value("exp.cohesion").unwrap_or(f64::NAN);
            let pe = reference::value("exp.friction_angle").unwrap_or(f64::NAN);
            for id in ["exp.cohesion", "model.gpm.cohesion"] {
                f.insert(
                    id.into(),
                    Finding::value(mc.cohesion_mpa).note("GPM baseline Mohr–Coulomb fit"),
                );
            }
            for id in ["exp.friction_angle", "model.gpm.friction_angle"] {
                f.insert(
                    id.into(),
                    Finding::value(mc.friction_angle_deg).note("GPM baseline Mohr–Coulomb fit"),
                );
            }
            let e1 = 100.0 * (mc.cohesion_mpa - ce).abs() / ce;
            let e2 = 100.0 * (mc.friction_angle_deg - pe).abs() / pe;
            f.insert(
                "model.gpm.cohesion_error".into(),
                Finding::value(e1).verdict(err_verdict(e1)).note(err_note),
            );
            f.insert(
                "model.gpm.friction_angle_error".into(),
                Finding::value(e2).verdict(err_verdict(e2)).note(err_note),
            );
        }
        None => {
            for id in [
                "exp.cohesion",
                "model.gpm.cohesion",
                "exp.friction_angle",
                "model.gpm.friction_angle",
                "model.gpm.cohesion_error",
                "model.gpm.friction_angle_error",
            ] {
                f.insert(
                    id.into(),
                    Finding::new(Ours::Missing(
                        "needs GPM baseline peaks at two or more confinements".into(),
                    )),
                );
            }
        }
    }
    // Specimen.
    if let Some(h) = data.specimen(Hpm) {
        f.insert(
            "model.hpm_radius".into(),
            Finding::value(h.mean_radius_mm).note("HPM specimen mean radius"),
        );
    }
    if let Some(g) = data.specimen(Gpm) {
        for (id, v) in [
            ("specimen.diameter", g.diameter_mm),
            ("specimen.height", g.height_mm),
        ] {
            f.insert(
                id.into(),
                Finding::value(v)
                    .verdict(Verdict::Input)
                    .note(format!("GPM specimen at scale {}", g.scale)),
            );
        }
    }
    // HPM vs GPM.
    let mut pairs = Vec::new();
    for s in data.baseline_mpa(Hpm) {
        if let (Ok(g), Ok(h)) = (data.baseline(Gpm, s), data.baseline(Hpm, s)) {
            pairs.push((
                format!("σ3 = {s}"),
                h.peak_deviatoric_stress_mpa / g.peak_deviatoric_stress_mpa,
            ));
        }
    }
    for sw in &data.plan.sweeps {
        let g = data.sweep(sw, Gpm).peak();
        let h = data.sweep(sw, Hpm).peak();
        for (k, (a, b)) in g.iter().zip(&h).enumerate() {
            if a.is_finite() && b.is_finite() && k > 0 {
                pairs.push((format!("{} = {}", sw.param.key(), sw.values[k]), b / a));
            }
        }
    }
    if !pairs.is_empty() {
        let stronger = pairs.iter().filter(|p| p.1 > 1.0).count();
        let mean = pairs.iter().map(|p| p.1).sum::<f64>() / pairs.len() as f64;
        f.insert(
            "hpm_vs_gpm".into(),
            Finding::new(Ours::Text(format!(
                "HPM stronger in {stronger} of {} paired runs (mean q_HPM/q_GPM = {:.3})",
                pairs.len(),
                mean
            )))
            .verdict(if 2 * stronger > pairs.len() {
                Verdict::Reproduced
            } else {
                Verdict::NotReproduced
            })
            .note("baseline and sweep runs of equal parameters; reproduced when HPM is stronger in most"),
        );
    }
    // Sweeps.
    for sw in &data.plan.sweeps {
        let p = sw.param;
        let key = p.key();
        let (lo, hi) = (
            sw.values.iter().cloned().fold(f64::INFINITY, f64::min),
            sw.values.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        );
        f.insert(
            format!("sweep.{key}.range"),
            Finding::new(Ours::Text(format!(
                "{} to {} ({} values)",
                sig(lo),
                sig(hi),
                sw.values.len()
            )))
            .verdict(Verdict::Input),
        );
        for kind in [Gpm, Hpm] {
            let Some(d) = data.sweep_of(p, kind) else {
                continue;
            };
            let kk = kind_key(kind);
            let missing = if d.errors.is_empty() {
                String::new()
            } else {
                format!("{} run(s) missing: {}", d.errors.len(), d.errors.join("; "))
            };
            let mk = |y: Vec<f64>| Finding::sweep(d.x.clone(), y).note(missing.clone());
            let sweep_note = |n: &str| {
                format!(
                    "{} sweep at σ3 = {} MPa{}",
                    kind_upper(kind),
                    data.plan.sweep_confinement_mpa,
                    if n.is_empty() {
                        String::new()
                    } else {
                        format!("; {n}")
                    }
                )
            };
            match p {
                Param::EffectiveModulus => {
                    f.insert(
                        format!("sweep.emod.peak.{kk}"),
                        mk(d.peak()).not_comparable(
                            "the paper's value contradicts its own 22.22 MPa baseline (see reference note); trend compared",
                        ),
                    );
                    f.insert(
                        format!("sweep.emod.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("Ē* = E*")),
                    );
                    if kind == Gpm {
                        f.insert("sweep.emod.peak_strain".into(), mk(d.strain_pct()));
                    }
                }
                Param::StiffnessRatio => {
                    f.insert(
                        format!("sweep.kratio.peak.{kk}"),
                        mk(d.peak()).note(sweep_note("κ̄* = κ*")),
                    );
                    f.insert(
                        format!("sweep.kratio.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("κ̄* = κ*")),
                    );
                    let e = d.youngs();
                    if let Some(s) = sensitivity(&d.x, &e) {
                        f.insert(
                            format!("sweep.kratio.youngs_drop.{kk}"),
                            Finding::value(-100.0 * s).note("−S of E over the κ* sweep"),
                        );
                    }
                }
                Param::Friction => {
                    f.insert(
                        format!("sweep.fric.peak.{kk}"),
                        mk(d.peak()).note(sweep_note("")),
                    );
                    f.insert(
                        format!("sweep.fric.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("")),
                    );
                }
                Param::Cohesion => {
                    let sc = data
                        .plan
                        .base(kind)
                        .map(|b| b.material.bond_tensile_strength_mpa)
                        .unwrap_or(f64::NAN);
                    f.insert(
                        format!("sweep.coh.peak.{kk}"),
                        mk(d.peak()).note(sweep_note(&format!("σ̄c kept at {sc} MPa"))),
                    );
                    f.insert(
                        format!("sweep.coh.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("")),
                    );
                    if kind == Gpm {
                        let n: Vec<f64> = d
                            .runs
                            .iter()
                            .map(|r| r.map(|o| o.cracks() as f64).unwrap_or(f64::NAN))
                            .collect();
                        let crack_dir = direction(&d.x, &n)
                            .map(|x| format!("rockdem's total crack count is {}", x.words()))
                            .unwrap_or_default();
                        f.insert(
                            "sweep.coh.tensile_share.gpm".into(),
                            mk(d.tensile_pct()).note(crack_dir),
                        );
                        f.insert(
                            "sweep.coh.crack_density.gpm".into(),
                            mk(d.density()).not_comparable(
                                "the paper's per-mm³ values are implausible (more cracks than bonds); trend compared",
                            ),
                        );
                    }
                }
                Param::FrictionAngle => {
                    f.insert(
                        format!("sweep.fa.peak.{kk}"),
                        mk(d.peak()).note(sweep_note("paper's φ̄ range unknown; rockdem 10–50°")),
                    );
                    f.insert(
                        format!("sweep.fa.youngs.{kk}"),
                        mk(d.youngs()).note(sweep_note("")),
                    );
                }
            }
        }
    }
    // Sensitivity rankings (GPM).
    let s_peak = sensitivities(data, Gpm, |d| d.peak());
    let s_strain = sensitivities(data, Gpm, |d| d.strain_pct());
    let fmt_s = |s: &[(String, f64)]| {
        s.iter()
            .map(|(n, v)| format!("{n} {:+.2}", v))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if s_peak.len() >= 2 {
        f.insert(
            "sensitivity.peak_ranking".into(),
            Finding::new(Ours::Ranking(ranking(&s_peak))).note(format!(
                "S = relative change of GPM peak over each swept range: {}",
                fmt_s(&s_peak)
            )),
        );
    }
    if s_strain.len() >= 2 {
        f.insert(
            "sensitivity.peak_strain_ranking".into(),
            Finding::new(Ours::Ranking(ranking(&s_strain)))
                .note(format!("S of GPM peak strain: {}", fmt_s(&s_strain))),
        );
    }
    let get = |n: &str| s_peak.iter().find(|p| p.0 == n).map(|p| p.1);
    if let (Some(c), Some(a)) = (get("cohesion"), get("friction_angle")) {
        f.insert(
            "sensitivity.cohesion_vs_friction_angle".into(),
            Finding::value(c / a).note(
                "ratio of S (relative change over each range); with the paper's own end values this metric gives 3.855/0.619 = 6.2",
            ),
        );
    }
    // Cyclic saturation.
    if data.plan.cyclic.is_some() {
        let mut x = Vec::new();
        let mut ucs = Vec::new();
        let mut youngs = Vec::new();
        let mut notes = Vec::new();
        let mut residuals = Vec::new();
        for t in cyclic_targets() {
            let Some(c) = data.chosen_calibration(t.cycles) else {
                continue;
            };
            let o = data.calibration_outcome(c);
            x.push(t.cycles as f64);
            ucs.push(c.best().map(|p| p.ucs_mpa).unwrap_or(f64::NAN));
            youngs.push(o.map(|o| o.youngs_modulus_gpa).unwrap_or(f64::NAN));
            if let Some(r) = c.residual() {
                residuals.push(100.0 * r.abs());
            }
            notes.push(format!(
                "N = {}: {} → c̄ = {} MPa ({:?})",
                t.cycles,
                c.mode.words(),
                c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                c.search.status
            ));
        }
        if !x.is_empty() {
            let n = notes.join("; ");
            f.insert(
                "cyclic.peak".into(),
                Finding::sweep(x.clone(), ucs).note(format!("UCS of the calibrated run; {n}")),
            );
            f.insert(
                "cyclic.youngs".into(),
                Finding::sweep(x, youngs)
                    .note("E of the calibrated runs; c̄ does not set E in a bonded-particle model"),
            );
        }
        if !residuals.is_empty() {
            let m = residuals.iter().cloned().fold(0.0, f64::max);
            let tol = data
                .plan
                .cyclic
                .as_ref()
                .map(|c| c.tolerance)
                .unwrap_or(0.0);
            f.insert(
                "cyclic.fit_error".into(),
                Finding::value(m)
                    .verdict(if m <= 1.0 {
                        Verdict::Reproduced
                    } else {
                        Verdict::NotReproduced
                    })
                    .note(format!(
                        "largest calibration residual; tolerance used {} %",
                        100.0 * tol
                    )),
            );
        }
        f.insert(
            "cyclic.fit_form".into(),
            Finding::new(Ours::Text(
                "underdetermined: 2 data points (N = 0, 5) for 3 parameters; Table 2 absent".into(),
            ))
            .verdict(Verdict::NotComparable),
        );
    }
    if !quick_note.is_empty() {
        for v in f.values_mut() {
            if matches!(v.ours, Ours::Value(_) | Ours::Sweep { .. })
                && v.verdict != Some(Verdict::Input)
            {
                v.add_note(quick_note);
            }
        }
    }
    f
}

// ------------------------------------------------------------------------------------------------
// Report

/// Curve as (axial strain %, q MPa), thinned to at most `n` points.
fn curve_xy(c: &[CurvePoint], n: usize) -> Vec<(f64, f64)> {
    let step = c.len().div_ceil(n.max(1)).max(1);
    let mut v: Vec<(f64, f64)> = c
        .iter()
        .step_by(step)
        .map(|p| (100.0 * p.axial_strain, p.deviatoric_stress_mpa))
        .collect();
    if let Some(l) = c.last()
        && c.len() > 1
        && !(c.len() - 1).is_multiple_of(step)
    {
        v.push((100.0 * l.axial_strain, l.deviatoric_stress_mpa));
    }
    v
}

fn md_table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "| {} |", head.join(" | "));
    let _ = writeln!(
        o,
        "|{}|",
        head.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    );
    for r in rows {
        let cells: Vec<String> = r.iter().map(|c| c.replace('|', "\\|")).collect();
        let _ = writeln!(o, "| {} |", cells.join(" | "));
    }
    o
}

fn pct(e: Option<f64>) -> String {
    e.map(|v| format!("{:+.1} %", 100.0 * v))
        .unwrap_or_else(|| "—".into())
}

fn fit_cell(f: Option<TrendFit>) -> String {
    f.map(|f| format!("{} (R² {:.3})", f.equation(), f.r2))
        .unwrap_or_else(|| "—".into())
}

struct Figures {
    dir: PathBuf,
    written: Vec<String>,
}

impl Figures {
    fn put(&mut self, name: &str, plot: &Plot) -> Result<String> {
        plot.write(&self.dir.join(name))?;
        self.written.push(name.to_string());
        Ok(format!("figures/{name}"))
    }
}

/// Paper's trend for a quantity of a sweep: (trend, from, to) from the reference, with the peak
/// strain trends of the §4 summary text (E*: logarithmic decrease; others: positive linear).
fn paper_trend(
    p: Param,
    quantity: &str,
    kind: SpecimenKind,
) -> Option<(String, Option<f64>, Option<f64>)> {
    if quantity == "strain" {
        return Some(match p {
            Param::EffectiveModulus => ("logarithmic_decrease".into(), None, None),
            _ => ("linear".into(), None, None),
        });
    }
    let e = reference::get(&format!("sweep.{}.{quantity}.{}", p.key(), kind_key(kind)))?;
    Some((e.trend?, e.from, e.to))
}

/// Explanation of a large difference, where one can be given.
fn explain(id: &str, data: &Data) -> Option<String> {
    use SpecimenKind::Gpm;
    let base = &data.plan.gpm.material;
    let e_base = data.baseline(Gpm, 3.0).ok().map(|o| o.youngs_modulus_gpa);
    let emod_slope = data
        .sweep_of(Param::EffectiveModulus, Gpm)
        .and_then(|d| fit_trend(Form::Linear, &d.x, &d.youngs()))
        .map(|f| f.b);
    let quick = if data.plan.quick {
        " In quick mode the specimen is only a few particles across, so strengths and moduli are not size-converged."
    } else {
        ""
    };
    let s_of = |p: Param| {
        data.sweep_of(p, Gpm)
            .and_then(|d| sensitivity(&d.x, &d.peak()))
    };
    let t = if id.starts_with("sensitivity") {
        format!(
            "S = relative change over each swept range, so it depends on the ranges: the paper gives none for φ̄ (rockdem assumes 10–50°). rockdem's GPM: S(c̄) = {}, S(κ*) = {}, S(μ) = {}, S(φ̄) = {}, S(E*) = {}. With the paper's own end values the same metric gives 3.86, 1.46, 0.50, 0.62 (c̄/φ̄ = 6.2, not the 4 the text states: its metric is undefined). Close-together S values (μ vs φ̄) swap easily with the assumed range and, in quick mode, with specimen noise.",
            s_of(Param::Cohesion).map(sig).unwrap_or_else(|| "—".into()),
            s_of(Param::StiffnessRatio)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
            s_of(Param::Friction).map(sig).unwrap_or_else(|| "—".into()),
            s_of(Param::FrictionAngle)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
            s_of(Param::EffectiveModulus)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
        )
    } else if id.starts_with("sweep.fric.youngs") {
        "μ limits only sliding contacts; before the peak most load goes through intact bonds and non-sliding contacts, so in rockdem E barely depends on μ. The paper's +19 % (5.21 → 6.21 GPa) suggests more early sliding in its model (whose Table 1 parameters are unknown).".to_string()
    } else if id.starts_with("sweep.kratio.youngs") {
        let d = data.sweep_of(Param::StiffnessRatio, Gpm);
        let e = d.as_ref().map(|d| d.youngs()).unwrap_or_default();
        format!(
            "With PFC's κ* = kn/ks, raising κ* from 0.2 to 1 lowers ks five-fold at fixed kn, so E should fall, as the paper reports (−42.6 %); rockdem's GPM gives E = {} → {} GPa. Under the other convention (κ* = ks/kn) E would rise instead. The paper's absolute E values inherit the E* discrepancy (see the E* rows).{quick}",
            e.first().map(|v| sig(*v)).unwrap_or_else(|| "—".into()),
            e.last().map(|v| sig(*v)).unwrap_or_else(|| "—".into())
        )
    } else if id.contains("youngs") && !id.starts_with("cyclic") {
        let paper_slope = (53.48 - 5.22) / 8.0;
        format!(
            "rockdem's E comes from PFC's stiffness formulas kn = πr²E*/(R1+R2) and k̄n = Ē*/(R1+R2): at E* = Ē* = {} GPa it gives E = {} GPa{}. The paper's 5.22 GPa at E* = 1 GPa (dE/dE* = {:.2}) would need contacts several times stiffer than these formulas give{}; Table 1 (absent) probably holds another E*, or the paper's E* is not PFC's emod. The experiment's E (2.93 → 6.06 GPa) also rises with σ3 (pore closure), which linear contacts do not produce.{}",
            sig(base.contact_modulus_gpa),
            e_base.map(sig).unwrap_or_else(|| "—".into()),
            emod_slope
                .map(|s| format!(" and over the E* sweep dE/dE* = {}", sig(s)))
                .unwrap_or_default(),
            paper_slope,
            match (emod_slope, e_base) {
                (Some(s), _) if s > 0.0 => format!(
                    " (with rockdem's slope, E = 5.22 GPa needs E* ≈ {} GPa)",
                    sig(5.22 / s)
                ),
                _ => String::new(),
            },
            match (data.baseline(Gpm, 3.0).ok(), data.baseline(Gpm, 9.0).ok()) {
                (Some(a), Some(b)) if b.youngs_modulus_gpa < 0.5 * a.youngs_modulus_gpa => format!(
                    " rockdem's E falls with σ3 ({} → {} GPa at 3 → 9 MPa; secant E50 {} → {} GPa): consolidation to σ3 already breaks {} → {} bonds, and the low, late peaks put the 40–60 % window of the tangent modulus on the yielding part of the curve.{quick}",
                    sig(a.youngs_modulus_gpa),
                    sig(b.youngs_modulus_gpa),
                    sig(a.youngs_modulus_secant50_gpa),
                    sig(b.youngs_modulus_secant50_gpa),
                    a.cracks_during_consolidation,
                    b.cracks_during_consolidation
                ),
                _ => quick.to_string(),
            }
        )
    } else if id.starts_with("exp.poisson") {
        let a = 1.0 / base.contact_stiffness_ratio;
        format!(
            "κ* = kn/ks = {} (the paper's sweep low end, read with PFC's convention, the only one consistent with E falling as κ* rises) means ks = {}·kn. The uniform-strain estimate for a random packing, ν = (1 − ks/kn)/(4 + ks/kn) (Liao et al. 1997), gives ν = {:.2}: a shear-stiff assembly contracts laterally. The measured 0.21–0.26 needs ks < kn. The paper reports no model Poisson's ratio.",
            sig(base.contact_stiffness_ratio),
            sig(a),
            (1.0 - a) / (4.0 + a)
        )
    } else if id.starts_with("exp.peak")
        || id.starts_with("exp.cohesion")
        || id.starts_with("exp.friction")
        || id.starts_with("model.gpm")
    {
        let mc = data.mohr(Gpm);
        format!(
            "rockdem's baseline GPM has the Mohr–Coulomb envelope c = {} MPa, φ = {}°: with μ = {} and φ̄ = {}° (the sweep low ends; Table 1 is absent) strength grows little with σ3, so the experiment's φ = 41.6° is not matched and the errors grow with σ3.{quick}",
            mc.map(|m| sig(m.cohesion_mpa))
                .unwrap_or_else(|| "—".into()),
            mc.map(|m| sig(m.friction_angle_deg))
                .unwrap_or_else(|| "—".into()),
            sig(base.friction),
            sig(base.bond_friction_angle_deg)
        )
    } else if id.starts_with("sweep.coh.peak") || id.starts_with("sweep.coh.tensile") {
        let d = data.sweep_of(Param::Cohesion, Gpm);
        let ts = d.as_ref().map(|d| d.tensile_pct()).unwrap_or_default();
        format!(
            "σ̄c is kept at {} MPa over the c̄ sweep (c̄ alone is the paper's sweep variable): once c̄ exceeds σ̄c the bonds fail in tension instead (rockdem's tensile share {} → {} %), so strength stops following c̄. The paper's near-proportional rise to 107.89 MPa implies its σ̄c was not limiting.{quick}",
            sig(base.bond_tensile_strength_mpa),
            ts.first().map(|v| sig(*v)).unwrap_or_else(|| "—".into()),
            ts.last().map(|v| sig(*v)).unwrap_or_else(|| "—".into())
        )
    } else if id.starts_with("sweep.kratio.peak") {
        format!(
            "κ* enters neither bond strength criterion (σ̄ ≥ σ̄c, τ̄ ≥ c̄ − σ tan φ̄); it only moves load between the normal and shear springs (ks = kn/κ*), and so which bonds reach their limit first. rockdem's GPM strength rises by S = {} over κ* = 0.2 → 1 against the paper's 1.46 (22.22 → 54.66 MPa); the absolute values inherit the baseline's strength deficit.{quick}",
            s_of(Param::StiffnessRatio)
                .map(sig)
                .unwrap_or_else(|| "—".into())
        )
    } else if id.starts_with("sweep.emod.peak") {
        "The paper's 66.57/77.65 MPa for the E* sweep contradict its own 22.22/24.74 MPa baseline at E* = 1 GPa; the E* sweep was evidently run with other parameters, which the text does not give.".to_string()
    } else if id.starts_with("sweep.coh.crack_density") {
        "The paper's 2.96 cracks/mm³ × 24,544 mm³ would be ~72,600 cracks, more than the bonds of a ~9,000-particle specimen; its basis is unknown, so only the trend is compared.".to_string()
    } else if id.starts_with("cyclic.peak") {
        let fixed = data
            .calibrations
            .iter()
            .find(|c| c.target.cycles == 5 && c.mode == TensileMode::Fixed);
        let tied = data
            .calibrations
            .iter()
            .find(|c| c.target.cycles == 5 && c.mode == TensileMode::Tied);
        format!(
            "With σ̄c = {} MPa, c̄ alone {}; with σ̄c = c̄, {}.",
            sig(base.bond_tensile_strength_mpa),
            match fixed {
                Some(c) if c.search.status == SearchStatus::Unreachable => format!(
                    "cannot reach 52.84 MPa: the UCS saturates near {} MPa (tensile bond failure)",
                    c.max_ucs()
                        .map(|p| sig(p.ucs_mpa))
                        .unwrap_or_else(|| "—".into())
                ),
                Some(c) => format!(
                    "gives c̄ = {} MPa for N = 5 ({:?})",
                    c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                    c.search.status
                ),
                None => "was not calibrated".into(),
            },
            match tied {
                Some(c) => format!(
                    "N = 5 needs c̄ = {} MPa ({:?})",
                    c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                    c.search.status
                ),
                None => "not calibrated".into(),
            }
        )
    } else if id.starts_with("cyclic.youngs") {
        "In a bonded-particle model E is set by the stiffnesses (E*, Ē*, κ*), not by c̄: calibrating c̄ to the UCS leaves E unchanged, while the samples' E rose 0.36 → 1.66 GPa with saturation; reproducing both would need E* to change with N as well.".to_string()
    } else {
        return None;
    };
    Some(t)
}

/// Write report.md, figures/, summary.csv and results.json into `dir`; returns the table.
pub fn write_report(data: &Data, dir: &Path, wall_clock_s: f64) -> Result<Vec<Row>> {
    use SpecimenKind::Gpm;
    let fig_dir = dir.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::Io {
        path: fig_dir.display().to_string(),
        source: e,
    })?;
    let mut figs = Figures {
        dir: fig_dir,
        written: vec![],
    };
    let entries = reference::paper();
    let found = findings(data);
    let rows = summary_rows(&entries, &found, VALUE_TOLERANCE);
    let plan = &data.plan;
    let mut md = String::new();
    let n_ok = data.records.values().filter(|r| r.result.is_ok()).count();
    let n_fail = data.records.len() - n_ok;
    let _ = writeln!(
        md,
        "# rockdem reproduce{}: the seed paper's study re-run\n",
        if plan.quick { " (quick)" } else { "" }
    );
    let _ = writeln!(
        md,
        "Paper: *Study on Optimization of 3DP Rock Elastoplastic Properties: Coupling Experimental and DEM Simulation* (5 December 2025). Its numbers come from `reference/paper.toml` (text only: Table 1, Table 2, the PSD histogram and all figure data are absent from the text).\n"
    );
    let _ = writeln!(
        md,
        "rockdem {} · {} · {} runs ({} failed) · wall clock {:.0} s{}\n",
        env!("CARGO_PKG_VERSION"),
        match data.mode {
            Mode::Local => "run locally",
            Mode::Gather => "gathered from job results",
        },
        data.records.len(),
        n_fail,
        wall_clock_s,
        if plan.quick {
            " · **quick mode: reduced specimens and sweeps — for CI, not for conclusions**"
        } else {
            ""
        }
    );
    // Verdict counts.
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &rows {
        *counts.entry(r.verdict.words()).or_default() += 1;
    }
    let _ = writeln!(
        md,
        "Summary table verdicts: {}.\n",
        counts
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        md,
        "Contents: 1 Set-up and assumptions · 2 Baseline · 3 Sweeps · 4 Sensitivity · 5 Cracks · 6 Cyclic saturation · 7 Summary table · 8 Largest differences · 9 Reproducing this report\n"
    );

    // 1. Set-up.
    let _ = writeln!(md, "## 1 Set-up and assumptions\n");
    let mut srows = Vec::new();
    for s in &data.specimens {
        srows.push(vec![
            kind_upper(s.kind).to_string(),
            format!("{:.2} × {:.2}", s.diameter_mm, s.height_mm),
            sig(s.scale),
            s.particles.to_string(),
            s.bonds.to_string(),
            format!("{:.3}", s.porosity),
            format!("{:.3}", s.mean_radius_mm),
        ]);
    }
    md.push_str(&md_table(
        &[
            "specimen",
            "D × H [mm]",
            "scale",
            "particles",
            "bonds",
            "porosity",
            "mean R [mm]",
        ],
        &srows,
    ));
    let m = &plan.gpm.material;
    let _ = writeln!(
        md,
        "\nBaseline micro-parameters (`configs/gpm-paper.toml`, `configs/hpm-paper.toml`: Table 1 is absent, so the values the text states — κ*, μ and c̄ at their sweep low ends — are held and the others reconstructed by `rockdem fit reference/table1-fit.toml` from the paper's own model results; the header of each file records the fit): E* = {} GPa, Ē* = {} GPa, κ* = κ̄* = {}, μ = {}, c̄ = {} MPa, σ̄c = {} MPa, φ̄ = {}°, λ̄ = {}, bond gap {} mm, β̄ = {}, ρ = {} kg/m³. Loading: ε̇ = {} /s{} (quasi-static evidence below), stop 20 % after the peak or at ε = {} (UCS: {}).\n",
        sig(m.contact_modulus_gpa),
        sig(m.bond_modulus_gpa),
        sig(m.contact_stiffness_ratio),
        sig(m.friction),
        sig(m.bond_cohesion_mpa),
        sig(m.bond_tensile_strength_mpa),
        sig(m.bond_friction_angle_deg),
        sig(m.bond_radius_multiplier),
        sig(plan.gpm.specimen.bond_gap_mm),
        sig(m.moment_contribution_factor),
        sig(m.density_kg_m3),
        sig(plan.gpm.test.axial_strain_rate_per_s),
        rate_provenance(plan.gpm.test.axial_strain_rate_per_s),
        sig(plan.max_axial_strain),
        sig(plan.ucs_max_axial_strain)
    );
    {
        let ok: Vec<&Outcome> = data
            .records
            .values()
            .filter_map(|r| r.result.as_ref().ok())
            .collect();
        let ufr = ok
            .iter()
            .map(|o| o.unbalanced_force_ratio_mean_prepeak)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let inertial = ok
            .iter()
            .map(|o| o.inertial_number)
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        if !ok.is_empty() {
            let _ = writeln!(
                md,
                "Quasi-static evidence over all {} finished runs: mean pre-peak unbalanced-force ratio ≤ {:.1e} (PFC regards ~10⁻² as equilibrium), inertial number at peak ≤ {:.1e} (quasi-static below ~10⁻³, GDR MiDi 2004).\n",
                ok.len(),
                ufr,
                inertial
            );
        }
    }
    let _ = writeln!(md, "Assumptions and definitions:\n");
    let mut a = vec![
        format!("**Sweep confinement σ3 = {} MPa.** The paper does not state it; its sweeps all start at its 3 MPa baseline (GPM 22.22 MPa ≈ the 22.39 MPa of the 3 MPa experiment).", plan.sweep_confinement_mpa),
        "**E\\* sweep** sets `material.contact_modulus_gpa` and `material.bond_modulus_gpa` to the same value (Ē\\* = E\\*, PFC practice; the paper speaks of one 'bond effective modulus').".into(),
        "**κ\\* sweep** sets the contact and the bond stiffness ratio together (κ̄\\* = κ\\*), PFC's convention κ = kn/ks.".into(),
        format!("**c̄ sweep** changes `material.bond_cohesion_mpa` only; σ̄c stays at {} MPa as configured.", sig(m.bond_tensile_strength_mpa)),
        format!("**φ̄ sweep** over {}–{}°: the paper gives no range (assumption).", FRICTION_ANGLE_RANGE_DEG.0, FRICTION_ANGLE_RANGE_DEG.1),
        "**One specimen per model**, generated once with the baseline material and reused by every run of that model (the E\\* sweep included: PFC practice assigns test micro-parameters after genesis); identical runs (each sweep's low end is the 3 MPa baseline) are run once.".into(),
        "**Young's modulus** E = tangent at 50 % of the peak (ISRM); ν over the 40–60 % window.".into(),
        format!("**Trend fits**: linear y = a + b·x and power law y = a·x^b (least squares on ln y–ln x), R² on y for both; the best is the larger R². A stated trend is *reproduced* when rockdem's direction matches (linear-fit change over the range beyond ±{:.0} % of the mean, else flat) and the stated form has R² ≥ {SHAPE_R2} with ≥ 3 points; *direction only* when the form fails or cannot be tested.", 100.0 * FLAT_CHANGE),
        "**Sensitivity** S = (y(x_hi) − y(x_lo))/y(x_lo), the relative change of a quantity over each swept range (measured end runs). Ranking by |S|. With the paper's own end values S = 3.86 (c̄), 1.46 (κ\\*), 0.62 (φ̄), 0.50 (μ): its stated order.".into(),
        format!("**Values**: relative error (rockdem − paper)/paper; within {:.0} % counts as reproduced.", 100.0 * VALUE_TOLERANCE),
    ];
    if plan.quick {
        a.push(format!("**Quick mode**: specimen scale {}, {} points per sweep, HPM baseline only at σ3 = {} MPa, calibration tolerance {:.0} % with ≤ {} runs each. Numbers are indicative only.",
            sig(plan.gpm.specimen.scale),
            plan.sweeps.first().map(|s| s.values.len()).unwrap_or(0),
            plan.hpm_baseline_mpa.iter().map(|v| sig(*v)).collect::<Vec<_>>().join(", "),
            100.0 * plan.cyclic.as_ref().map(|c| c.tolerance).unwrap_or(0.0),
            plan.cyclic.as_ref().map(|c| c.max_runs).unwrap_or(0)));
    }
    for s in a {
        let _ = writeln!(md, "- {s}");
    }
    md.push('\n');

    // 2. Baseline.
    let _ = writeln!(
        md,
        "## 2 Baseline triaxial tests (paper §2.2, §3.2, Fig. 1 and 5)\n"
    );
    let mut brows = Vec::new();
    for kind in plan.kinds() {
        for s in data.baseline_mpa(kind) {
            let paper = crate::lab::study::paper_experiment(s);
            match data.baseline(kind, s) {
                Ok(o) => brows.push(vec![
                    kind_upper(kind).into(),
                    sig(s),
                    sig(o.peak_deviatoric_stress_mpa),
                    paper.map(|p| sig(p.0)).unwrap_or_default(),
                    sig(100.0 * o.axial_strain_at_peak),
                    sig(o.youngs_modulus_gpa),
                    paper.map(|p| sig(p.1)).unwrap_or_default(),
                    sig(o.poisson_ratio),
                    paper.map(|p| sig(p.2)).unwrap_or_default(),
                    format!("{}/{}", o.cracks_tensile, o.cracks_shear),
                    o.cracks_during_consolidation.to_string(),
                    if o.peak_confirmed {
                        "yes".into()
                    } else {
                        format!("no ({})", o.stop_reason)
                    },
                    format!("{:.1e}", o.unbalanced_force_ratio_mean_prepeak),
                    format!("{:.1e}", o.inertial_number),
                    format!("{:.0}", o.wall_clock_s),
                ]),
                Err(e) => brows.push(vec![kind_upper(kind).into(), sig(s), format!("— ({e})")]),
            }
        }
    }
    md.push_str(&md_table(
        &[
            "model",
            "σ3 [MPa]",
            "q_peak [MPa]",
            "paper exp.",
            "ε_peak [%]",
            "E [GPa]",
            "paper exp.",
            "ν",
            "paper exp.",
            "cracks tens./shear",
            "breaks in consolidation",
            "peak confirmed",
            "mean UFR",
            "I",
            "wall [s]",
        ],
        &brows,
    ));
    md.push('\n');
    let mut mrows = Vec::new();
    for kind in plan.kinds() {
        if let Some(mc) = data.mohr(kind) {
            mrows.push(vec![
                format!("rockdem {}", kind_upper(kind)),
                sig(mc.cohesion_mpa),
                sig(mc.friction_angle_deg),
                format!(
                    "σ1 = {} + {}·σ3 (rms {} MPa)",
                    sig(mc.intercept_mpa),
                    sig(mc.slope),
                    sig(mc.rms_residual_mpa)
                ),
            ]);
        }
    }
    mrows.push(vec![
        "paper experiment".into(),
        "2.30".into(),
        "41.62".into(),
        "".into(),
    ]);
    mrows.push(vec![
        "paper GPM".into(),
        "2.23".into(),
        "41.84".into(),
        "".into(),
    ]);
    md.push_str(&md_table(
        &["Mohr–Coulomb", "c [MPa]", "φ [°]", "fit"],
        &mrows,
    ));
    md.push('\n');
    for kind in plan.kinds() {
        let mut plot = Plot::new(
            format!("{} baseline: stress–strain", kind_upper(kind)),
            "axial strain ε_a [%]",
            "deviatoric stress q [MPa]",
        )
        .from_zero();
        let mut any = false;
        for s in data.baseline_mpa(kind) {
            if let Ok(o) = data.baseline(kind, s) {
                plot = plot.with(Series::line(
                    format!("rockdem σ3 = {s} MPa"),
                    curve_xy(&o.curve, 400),
                ));
                any = true;
            }
            if let Some(p) = crate::lab::study::paper_experiment(s) {
                plot = plot.reference_hline(format!("paper exp. peak σ3 = {s}: {} MPa", p.0), p.0);
            }
        }
        if any {
            let path = figs.put(&format!("baseline_{}_curves.svg", kind_key(kind)), &plot)?;
            let _ = writeln!(
                md,
                "![{} baseline stress–strain curves]({path})\n",
                kind_upper(kind)
            );
        }
    }
    if let Some(mc) = data.mohr(Gpm) {
        let mut plot = Plot::new(
            "Mohr circles at peak and envelopes",
            "normal stress σ [MPa]",
            "shear stress τ [MPa]",
        );
        plot.equal_aspect = true;
        let circle = |s3: f64, s1: f64| -> Vec<(f64, f64)> {
            let (c, r) = (0.5 * (s1 + s3), 0.5 * (s1 - s3));
            (0..=60)
                .map(|k| {
                    let t = std::f64::consts::PI * k as f64 / 60.0;
                    (c + r * t.cos(), r * t.sin())
                })
                .collect()
        };
        let mut smax: f64 = 0.0;
        for s in data.baseline_mpa(Gpm) {
            if let Ok(o) = data.baseline(Gpm, s) {
                let s1 = s + o.peak_deviatoric_stress_mpa;
                smax = smax.max(s1);
                plot = plot.with(Series::line(format!("rockdem GPM σ3 = {s}"), circle(s, s1)));
            }
            if let Some(p) = crate::lab::study::paper_experiment(s) {
                smax = smax.max(s + p.0);
                plot = plot.with(
                    Series::line(format!("paper exp. σ3 = {s}"), circle(s, s + p.0))
                        .color("#7F7F7F")
                        .dashed(),
                );
            }
        }
        let env = |c: f64, phi: f64| -> Vec<(f64, f64)> {
            let t = phi.to_radians().tan();
            vec![(0.0, c), (smax, c + smax * t)]
        };
        plot = plot
            .with(
                Series::line(
                    format!(
                        "rockdem GPM: c = {} MPa, φ = {}°",
                        sig(mc.cohesion_mpa),
                        sig(mc.friction_angle_deg)
                    ),
                    env(mc.cohesion_mpa, mc.friction_angle_deg),
                )
                .color("#000000"),
            )
            .with(
                Series::line("paper exp.: c = 2.30 MPa, φ = 41.62°", env(2.30, 41.62))
                    .color("#D55E00")
                    .dashed(),
            );
        let path = figs.put("baseline_mohr.svg", &plot)?;
        let _ = writeln!(md, "![Mohr circles]({path})\n");
    }

    // 3. Sweeps.
    let _ = writeln!(md, "## 3 Micro-parameter sweeps (paper §4, Fig. 7–13)\n");
    let _ = writeln!(
        md,
        "Each sweep at σ3 = {} MPa, the other parameters at the baseline.\n",
        plan.sweep_confinement_mpa
    );
    for sw in &plan.sweeps {
        let p = sw.param;
        let _ = writeln!(
            md,
            "### 3.{} {} (paper {})\n",
            1 + Param::ALL.iter().position(|&q| q == p).unwrap_or(0),
            p.name(),
            p.section()
        );
        let spec = p.spec(sw.values.clone());
        let _ = writeln!(
            md,
            "`{}`{} = {:?}{}\n",
            spec.parameter,
            if spec.also.is_empty() {
                String::new()
            } else {
                format!(" (also {})", spec.also.join(", "))
            },
            sw.values,
            if p == Param::EffectiveModulus {
                format!(
                    " × the baseline's E* and Ē* ÷ {} GPa (the paper's values as multiples of its low end)",
                    Param::EffectiveModulus.range().0
                )
            } else {
                String::new()
            }
        );
        let mut trows = Vec::new();
        let mut fits = Vec::new();
        let datas: Vec<SweepData> = plan
            .kinds()
            .into_iter()
            .map(|k| data.sweep(sw, k))
            .filter(|d| !d.x.is_empty())
            .collect();
        for d in &datas {
            for (k, x) in d.x.iter().enumerate() {
                match d.runs[k] {
                    Some(o) => trows.push(vec![
                        kind_upper(d.kind).into(),
                        sig(*x),
                        sig(o.peak_deviatoric_stress_mpa),
                        sig(100.0 * o.axial_strain_at_peak),
                        sig(o.youngs_modulus_gpa),
                        sig(o.poisson_ratio),
                        format!("{}/{}", o.cracks_tensile, o.cracks_shear),
                        sig(o.tensile_percent()),
                        if o.peak_confirmed {
                            "yes".into()
                        } else {
                            format!("no ({})", o.stop_reason)
                        },
                    ]),
                    None => trows.push(vec![
                        kind_upper(d.kind).into(),
                        sig(*x),
                        "— (missing)".into(),
                    ]),
                }
            }
            for (q, label, y) in [
                ("peak", "q_peak", d.peak()),
                ("youngs", "E", d.youngs()),
                ("strain", "ε_peak", d.strain_pct()),
            ] {
                let lin = fit_trend(Form::Linear, &d.x, &y);
                let pow = fit_trend(Form::Power, &d.x, &y);
                let best = best_fit(&d.x, &y);
                let (stated, verdict) = match paper_trend(p, q, d.kind) {
                    Some((t, a, b)) => {
                        let j = judge_trend(&t, a, b, &d.x, &y);
                        (
                            t.replace('_', " "),
                            format!("{} — {}", j.verdict.words(), j.text),
                        )
                    }
                    None => ("—".into(), "—".into()),
                };
                fits.push(vec![
                    format!("{label} {}", kind_upper(d.kind)),
                    fit_cell(lin),
                    fit_cell(pow),
                    best.map(|b| format!("{:?}", b.form))
                        .unwrap_or_else(|| "—".into()),
                    stated,
                    verdict,
                ]);
            }
        }
        md.push_str(&md_table(
            &[
                p_model(),
                "value",
                "q_peak [MPa]",
                "ε_peak [%]",
                "E [GPa]",
                "ν",
                "cracks tens./shear",
                "tensile [%]",
                "peak confirmed",
            ],
            &trows,
        ));
        md.push('\n');
        md.push_str(&md_table(
            &[
                "quantity",
                "linear fit",
                "power-law fit",
                "best",
                "paper's trend",
                "verdict",
            ],
            &fits,
        ));
        md.push('\n');
        // Figures.
        for d in &datas {
            let mut plot = Plot::new(
                format!("{}: {} sweep, stress–strain", kind_upper(d.kind), p.name()),
                "axial strain ε_a [%]",
                "deviatoric stress q [MPa]",
            )
            .from_zero();
            let mut any = false;
            for (k, x) in d.x.iter().enumerate() {
                if let Some(o) = d.runs[k] {
                    plot = plot.with(Series::line(
                        format!("{} = {}", p.axis().split(' ').next().unwrap_or(""), sig(*x)),
                        curve_xy(&o.curve, 400),
                    ));
                    any = true;
                }
            }
            if any {
                let path = figs.put(
                    &format!("sweep_{}_{}_curves.svg", p.key(), kind_key(d.kind)),
                    &plot,
                )?;
                let _ = writeln!(md, "![{} {} curves]({path})\n", kind_upper(d.kind), p.key());
            }
        }
        for (q, ylabel, title) in [
            ("peak", "peak deviatoric stress [MPa]", "peak strength"),
            ("youngs", "Young's modulus E [GPa]", "Young's modulus"),
            ("strain", "axial strain at peak [%]", "peak strain"),
        ] {
            let mut plot =
                Plot::new(format!("{title} vs {}", p.name()), p.axis(), ylabel).from_zero();
            let mut any = false;
            for d in &datas {
                let y = match q {
                    "peak" => d.peak(),
                    "youngs" => d.youngs(),
                    _ => d.strain_pct(),
                };
                let color = if d.kind == Gpm { "#0072B2" } else { "#D55E00" };
                let pts: Vec<(f64, f64)> = d.x.iter().cloned().zip(y.iter().cloned()).collect();
                if pts.iter().any(|p| p.1.is_finite()) {
                    any = true;
                }
                plot = plot.with(
                    Series::line_markers(format!("rockdem {}", kind_upper(d.kind)), pts)
                        .color(color),
                );
                if let Some(b) = best_fit(&d.x, &y) {
                    let (lo, hi) = p.range();
                    let pts: Vec<(f64, f64)> = (0..=40)
                        .map(|k| {
                            let x = lo + (hi - lo) * k as f64 / 40.0;
                            (x, b.eval(x))
                        })
                        .collect();
                    plot = plot.with(
                        Series::line(
                            format!("{:?} fit {} (R² {:.2})", b.form, kind_upper(d.kind), b.r2),
                            pts,
                        )
                        .color(color)
                        .dashed(),
                    );
                }
                if q != "strain"
                    && let Some(e) =
                        reference::get(&format!("sweep.{}.{q}.{}", p.key(), kind_key(d.kind)))
                {
                    let (lo, hi) = p.range();
                    if let (Some(a), Some(b)) = (e.from, e.to) {
                        plot = plot.reference_point_colored(
                            format!("paper {} at {}", kind_upper(d.kind), sig(lo)),
                            lo,
                            a,
                            color,
                        );
                        plot = plot.reference_point_colored(
                            format!("paper {} at {}", kind_upper(d.kind), sig(hi)),
                            hi,
                            b,
                            color,
                        );
                    } else if let Some(v) = e.value {
                        plot = plot.reference_hline(
                            format!("paper {}: {}", kind_upper(d.kind), sig(v)),
                            v,
                        );
                    }
                }
            }
            if any {
                let path = figs.put(&format!("sweep_{}_{q}.svg", p.key()), &plot)?;
                let _ = writeln!(md, "![{title} vs {}]({path})\n", p.key());
            }
        }
    }

    // 4. Sensitivity.
    let _ = writeln!(md, "## 4 Sensitivity ranking (paper Fig. 13)\n");
    let _ = writeln!(
        md,
        "S = relative change over each swept range (see §1). Paper: peak strength cohesion > stiffness ratio > friction angle > friction (E* no effect); peak strain the same order; 'cohesion's sensitivity is four times that of the friction angle' (metric not defined).\n"
    );
    let mut srows = Vec::new();
    for kind in plan.kinds() {
        let sp = sensitivities(data, kind, |d| d.peak());
        let ss = sensitivities(data, kind, |d| d.strain_pct());
        let se = sensitivities(data, kind, |d| d.youngs());
        for (n, v) in &sp {
            let g = |s: &[(String, f64)]| {
                s.iter()
                    .find(|p| &p.0 == n)
                    .map(|p| format!("{:+.3}", p.1))
                    .unwrap_or_else(|| "—".into())
            };
            srows.push(vec![
                kind_upper(kind).into(),
                n.clone(),
                format!("{v:+.3}"),
                g(&ss),
                g(&se),
            ]);
        }
        if !sp.is_empty() {
            srows.push(vec![
                kind_upper(kind).into(),
                "**ranking**".into(),
                ranking(&sp).join(" > "),
                ranking(&ss).join(" > "),
                ranking(&se).join(" > "),
            ]);
        }
    }
    md.push_str(&md_table(
        &[
            "model",
            "parameter",
            "S peak strength",
            "S peak strain",
            "S Young's modulus",
        ],
        &srows,
    ));
    md.push('\n');
    {
        let mut plot = Plot::new(
            "Sensitivity: GPM peak strength over each sweep",
            "position in the swept range (0 = low end, 1 = high end)",
            "q_peak / q_peak(low end)",
        );
        let mut any = false;
        for sw in &plan.sweeps {
            let d = data.sweep(sw, Gpm);
            let y = d.peak();
            let (lo, hi) = sw.param.range();
            let y0 = y.first().cloned().unwrap_or(f64::NAN);
            let pts: Vec<(f64, f64)> =
                d.x.iter()
                    .zip(&y)
                    .map(|(x, v)| ((x - lo) / (hi - lo), v / y0))
                    .collect();
            if pts.iter().any(|p| p.1.is_finite()) {
                any = true;
            }
            plot = plot.with(Series::line_markers(sw.param.name(), pts));
        }
        for (n, a, b) in [
            ("c̄", 22.22, 107.89),
            ("κ*", 22.22, 54.66),
            ("φ̄", 22.22, 35.98),
            ("μ", 22.22, 33.40),
        ] {
            plot = plot.reference_point(format!("paper {n}: {:.2}", b / a), 1.0, b / a);
        }
        if any {
            let path = figs.put("sensitivity_peak.svg", &plot)?;
            let _ = writeln!(md, "![sensitivity]({path})\n");
        }
    }

    // 5. Cracks.
    let _ = writeln!(
        md,
        "## 5 Cracks against bond cohesion (paper §4.4, Fig. 11)\n"
    );
    let _ = writeln!(
        md,
        "Paper (GPM): tensile share 7.55 % → 40.63 % and crack density 2.96 → 1.71 cracks/mm³ as c̄ rises 10 → 50 MPa, with fewer cracks in total. The per-mm³ values are implausible (2.96/mm³ × 24,544 mm³ ≈ 72,600 cracks, more than the bonds of such a specimen; see the reference note), so only trends are compared. rockdem counts bond breaks during axial loading; density = breaks / specimen volume.\n"
    );
    let mut crows = Vec::new();
    let coh: Vec<SweepData> = plan
        .kinds()
        .into_iter()
        .filter_map(|k| data.sweep_of(Param::Cohesion, k))
        .collect();
    for d in &coh {
        for (k, x) in d.x.iter().enumerate() {
            if let Some(o) = d.runs[k] {
                crows.push(vec![
                    kind_upper(d.kind).into(),
                    sig(*x),
                    o.cracks_tensile.to_string(),
                    o.cracks_shear.to_string(),
                    o.cracks().to_string(),
                    sig(o.tensile_percent()),
                    sig(o.crack_density_per_mm3),
                ]);
            }
        }
    }
    if crows.is_empty() {
        let _ = writeln!(md, "(no c̄ sweep runs)\n");
    } else {
        md.push_str(&md_table(
            &[
                "model",
                "c̄ [MPa]",
                "tensile",
                "shear",
                "total",
                "tensile share [%]",
                "density [1/mm³]",
            ],
            &crows,
        ));
        md.push('\n');
        for (name, title, ylabel, col, paper) in [
            (
                "cracks_tensile_share.svg",
                "Tensile share of cracks vs c̄",
                "tensile cracks / all cracks [%]",
                0,
                (7.55, 40.63),
            ),
            (
                "cracks_density.svg",
                "Crack density vs c̄",
                "cracks per specimen volume [1/mm³]",
                1,
                (2.96, 1.71),
            ),
        ] {
            let mut plot = Plot::new(title, "c̄ [MPa]", ylabel).from_zero();
            for d in &coh {
                let y = if col == 0 {
                    d.tensile_pct()
                } else {
                    d.density()
                };
                plot = plot.with(Series::line_markers(
                    format!("rockdem {}", kind_upper(d.kind)),
                    d.x.iter().cloned().zip(y).collect(),
                ));
            }
            let (lo, hi) = Param::Cohesion.range();
            let tag = if col == 1 { " (unit doubtful)" } else { "" };
            plot = plot
                .reference_point(format!("paper GPM at {lo}{tag}"), lo, paper.0)
                .reference_point(format!("paper GPM at {hi}{tag}"), hi, paper.1);
            let path = figs.put(name, &plot)?;
            let _ = writeln!(md, "![{title}]({path})\n");
        }
        let mut plot = Plot::new(
            "Crack counts vs c̄ (GPM)",
            "c̄ [MPa]",
            "bond breaks during loading",
        )
        .from_zero();
        if let Some(d) = coh.iter().find(|d| d.kind == Gpm) {
            let g = |f: &dyn Fn(&Outcome) -> f64| {
                d.x.iter()
                    .cloned()
                    .zip(d.runs.iter().map(|r| r.map(f).unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>()
            };
            plot = plot
                .with(Series::line_markers(
                    "tensile",
                    g(&|o| o.cracks_tensile as f64),
                ))
                .with(Series::line_markers("shear", g(&|o| o.cracks_shear as f64)))
                .with(Series::line_markers("total", g(&|o| o.cracks() as f64)));
            let path = figs.put("cracks_counts.svg", &plot)?;
            let _ = writeln!(md, "![crack counts]({path})\n");
        }
    }

    // 6. Cyclic saturation.
    let _ = writeln!(
        md,
        "## 6 Cyclic saturation: c̄ calibrated to UCS (paper §3.3, Fig. 6, Table 2)\n"
    );
    match &plan.cyclic {
        None => {
            let _ = writeln!(md, "(not part of this run)\n");
        }
        Some(cp) => {
            let _ = writeln!(
                md,
                "The text gives the measured UCS only for N = 0 (5.70 MPa, E = 0.36 GPa) and N = 5 (52.84 MPa, E = 1.66 GPa) saturation cycles; Table 2 (N = 1, 2, 3 and the model's values) is absent, and no row of it is invented here. The paper adjusted 'the microscopic cohesion parameter' of the GPM per cycle; rockdem calibrates c̄ on the GPM in UCS ({}, tolerance {:.0} %, ≤ {} runs), once with σ̄c as configured and once with σ̄c = c̄.\n",
                match data.mode {
                    Mode::Local => "secant / regula falsi",
                    Mode::Gather => "fixed c̄ grid, inverse linear interpolation",
                },
                100.0 * cp.tolerance,
                cp.max_runs
            );
            let mut crows = Vec::new();
            for c in &data.calibrations {
                let o = data.calibration_outcome(c);
                crows.push(vec![
                    c.target.cycles.to_string(),
                    sig(c.target.ucs_mpa),
                    c.mode.words().into(),
                    format!("{:?}", c.search.status),
                    c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                    c.best()
                        .map(|p| format!("{} (c̄ = {})", sig(p.ucs_mpa), sig(p.cohesion_mpa)))
                        .unwrap_or_else(|| "—".into()),
                    pct(c.residual()),
                    o.map(|o| sig(o.youngs_modulus_gpa))
                        .unwrap_or_else(|| "—".into()),
                    sig(c.target.youngs_gpa),
                    c.search
                        .points
                        .iter()
                        .map(|p| format!("{}→{}", sig(p.cohesion_mpa), sig(p.ucs_mpa)))
                        .collect::<Vec<_>>()
                        .join(", "),
                ]);
            }
            md.push_str(&md_table(
                &[
                    "N",
                    "target UCS [MPa]",
                    "mode",
                    "status",
                    "c̄ [MPa]",
                    "best run UCS [MPa]",
                    "error",
                    "E [GPa]",
                    "paper E [GPa]",
                    "runs c̄→UCS",
                ],
                &crows,
            ));
            md.push('\n');
            let _ = writeln!(
                md,
                "Status: Converged = a run within tolerance; Bracketed = c̄ interpolated between runs below and above; Unreachable = the UCS stopped responding to c̄ before the target.\n"
            );
            let mut said = Vec::new();
            for mode in TensileMode::ALL {
                let c0 = data
                    .calibrations
                    .iter()
                    .find(|c| c.mode == mode && c.target.cycles == 0)
                    .and_then(|c| c.cohesion());
                let c5 = data
                    .calibrations
                    .iter()
                    .find(|c| c.mode == mode && c.target.cycles == 5)
                    .and_then(|c| c.cohesion());
                match (c0, c5) {
                    (Some(a), Some(b)) => said.push(format!(
                        "{}: c̄(N=0) = {} MPa, c̄(N=5) = {} MPa, ratio {:.2}",
                        mode.words(),
                        sig(a),
                        sig(b),
                        b / a
                    )),
                    (Some(a), None) => said.push(format!(
                        "{}: c̄(N=0) = {} MPa; N = 5 not reached",
                        mode.words(),
                        sig(a)
                    )),
                    (None, Some(b)) => said.push(format!(
                        "{}: c̄(N=5) = {} MPa; N = 0 not reached",
                        mode.words(),
                        sig(b)
                    )),
                    _ => {}
                }
            }
            let _ = writeln!(
                md,
                "**What can be said.** {}. The paper's fit σp = a1 + b1·exp(−N/c1) has three parameters and the text gives two points, so it is **underdetermined**: for every c1 > 0, b1 = (52.84 − 5.70)/(exp(−5/c1) − 1) and a1 = 5.70 − b1 pass exactly through both (the figure shows three members of this family — illustrations, not fits). The same holds for c̄(N). The text also calls the exponential a 'power law', and the sign of its exponent is garbled (a saturating form needs exp(−N/c1)). Nothing about N = 1, 2, 3 can be stated without Table 2.\n",
                if said.is_empty() {
                    "No calibration finished".to_string()
                } else {
                    said.join("; ")
                }
            );
            // Figures.
            let mut plot =
                Plot::new("UCS vs c̄ (calibration runs, GPM)", "c̄ [MPa]", "UCS [MPa]").from_zero();
            for mode in TensileMode::ALL {
                let mut pts: Vec<(f64, f64)> = data
                    .calibrations
                    .iter()
                    .filter(|c| c.mode == mode)
                    .flat_map(|c| c.search.points.iter().map(|p| (p.cohesion_mpa, p.ucs_mpa)))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                pts.dedup_by(|a, b| a.0 == b.0);
                if !pts.is_empty() {
                    plot = plot.with(Series::line_markers(mode.words(), pts));
                }
            }
            for t in cyclic_targets() {
                plot = plot.reference_hline(
                    format!("paper N = {}: {} MPa", t.cycles, t.ucs_mpa),
                    t.ucs_mpa,
                );
            }
            let path = figs.put("cyclic_calibration.svg", &plot)?;
            let _ = writeln!(md, "![calibration]({path})\n");
            let mut plot = Plot::new(
                "UCS stress–strain of the calibrated runs",
                "axial strain ε_a [%]",
                "axial stress [MPa]",
            )
            .from_zero();
            let mut any = false;
            for c in &data.calibrations {
                if let Some(o) = data.calibration_outcome(c) {
                    plot = plot.with(Series::line(
                        format!(
                            "N = {}, {} (c̄ = {})",
                            c.target.cycles,
                            c.mode.words(),
                            c.best().map(|p| sig(p.cohesion_mpa)).unwrap_or_default()
                        ),
                        curve_xy(&o.curve, 400),
                    ));
                    any = true;
                }
            }
            if any {
                let path = figs.put("cyclic_curves.svg", &plot)?;
                let _ = writeln!(md, "![calibrated UCS curves]({path})\n");
            }
            let mut plot = Plot::new("σp(N): two data points, a one-parameter family of exact 'fits'", "saturation cycles N", "UCS σp [MPa]").from_zero()
                .note("Illustration of the underdetermination: every curve passes through both points; none is a fit.");
            for c1 in [0.5, 2.0, 8.0] {
                let b1 = (52.84 - 5.70) / ((-5.0f64 / c1).exp() - 1.0);
                let a1 = 5.70 - b1;
                let pts = (0..=50)
                    .map(|k| {
                        let n = 5.0 * k as f64 / 50.0;
                        (n, a1 + b1 * (-n / c1).exp())
                    })
                    .collect();
                plot = plot.with(
                    Series::line(
                        format!("c1 = {c1}: a1 = {}, b1 = {}", sig(a1), sig(b1)),
                        pts,
                    )
                    .dashed(),
                );
            }
            for t in cyclic_targets() {
                plot = plot.reference_point(
                    format!("paper N = {}: {} MPa", t.cycles, t.ucs_mpa),
                    t.cycles as f64,
                    t.ucs_mpa,
                );
            }
            let path = figs.put("cyclic_family.svg", &plot)?;
            let _ = writeln!(md, "![underdetermined fit family]({path})\n");
        }
    }

    // 7. Summary table.
    let _ = writeln!(
        md,
        "## 7 Summary: every number of the paper against rockdem\n"
    );
    let _ = writeln!(
        md,
        "One row per entry of `reference/paper.toml` (sweeps: one row per end, plus the mean for single-value entries and one for the stated trend). Verdicts: *within 10 %* / *differs > 10 %* for values; *reproduced* / *direction only* / *not reproduced* for trends, rankings and statements; *not comparable* where the paper's number has no rockdem counterpart (note says why); *input* for process parameters and study inputs; *not run* where the runs are missing.\n"
    );
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                format!(
                    "`{}`{}",
                    r.id,
                    if r.part.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", r.part)
                    }
                ),
                r.quantity.clone(),
                r.paper.clone(),
                r.ours.clone(),
                pct(r.rel_error),
                format!("**{}**", r.verdict.words()),
                r.note.clone(),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "id",
            "quantity",
            "paper",
            "rockdem",
            "rel. error",
            "verdict",
            "note",
        ],
        &table,
    ));
    md.push('\n');

    // 8. Largest differences.
    let _ = writeln!(md, "## 8 Largest differences, explained\n");
    let mut big: Vec<&Row> = rows
        .iter()
        .filter(|r| r.rel_error.is_some() && r.verdict == Verdict::Differs)
        .collect();
    big.sort_by(|a, b| {
        b.rel_error
            .unwrap_or(0.0)
            .abs()
            .total_cmp(&a.rel_error.unwrap_or(0.0).abs())
    });
    let mut explained: Vec<String> = Vec::new();
    for r in big.iter().take(10) {
        let _ = writeln!(
            md,
            "- `{}`{}: paper {}, rockdem {} ({}).",
            r.id,
            if r.part.is_empty() {
                String::new()
            } else {
                format!(" ({})", r.part)
            },
            r.paper,
            r.ours,
            pct(r.rel_error)
        );
    }
    md.push('\n');
    let mut groups: Vec<(String, String)> = Vec::new();
    for r in big.iter().take(10).chain(
        rows.iter()
            .filter(|r| r.verdict == Verdict::NotReproduced)
            .collect::<Vec<_>>()
            .iter(),
    ) {
        if let Some(t) = explain(&r.id, data)
            && !explained.contains(&t)
        {
            explained.push(t.clone());
            groups.push((r.id.clone(), t));
        }
    }
    for (id, t) in &groups {
        let _ = writeln!(md, "**`{id}` and related.** {t}\n");
    }
    let nr: Vec<String> = rows
        .iter()
        .filter(|r| r.verdict == Verdict::NotReproduced)
        .map(|r| {
            format!(
                "`{}`{}",
                r.id,
                if r.part.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", r.part)
                }
            )
        })
        .collect();
    if !nr.is_empty() {
        let _ = writeln!(md, "Not reproduced: {}.\n", nr.join(", "));
    }

    // 9. How to reproduce.
    let _ = writeln!(md, "## 9 Reproducing this report\n");
    let _ = writeln!(
        md,
        "```sh\nrockdem reproduce{q}                      # run here, report into results/reproduce{qd}\nrockdem reproduce{q} --jobs DIR           # or: job files + manifest.json + slurm.sh for a cluster\n(cd DIR && sbatch slurm.sh)                # each job: rockdem run DIR/job_NNN.toml --out DIR/results/job_NNN\nrockdem reproduce --gather DIR             # then build this report from their results\n```\n",
        q = command_flags(plan),
        qd = if plan.quick { "-quick" } else { "" }
    );
    let _ = writeln!(
        md,
        "Files: `summary.csv` (the table of §7), `results.json` (plan, specimens, every run's numbers, calibrations, table), `figures/*.svg`{}.\n",
        if data.mode == Mode::Local {
            ", `runs/<id>/` (curve.csv, summary.json, config.toml of every run), `specimens/`"
        } else {
            ""
        }
    );

    write_atomic(&dir.join("report.md"), md.as_bytes())?;
    // summary.csv
    let mut csv = String::from("id,part,quantity,paper,rockdem,rel_error,verdict,note\n");
    let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            q(&r.id),
            q(&r.part),
            q(&r.quantity),
            q(&r.paper),
            q(&r.ours),
            r.rel_error.map(|e| format!("{e:.6}")).unwrap_or_default(),
            q(r.verdict.words()),
            q(&r.note)
        );
    }
    write_atomic(&dir.join("summary.csv"), csv.as_bytes())?;
    // results.json
    let mut runs: Vec<serde_json::Value> = data
        .records
        .values()
        .map(|r| {
            serde_json::json!({
                "id": r.spec.id,
                "kind": r.spec.kind,
                "sigma3_mpa": r.spec.sigma3(),
                "test": r.spec.config.test.kind,
                "material": r.spec.config.material,
                "config": r.spec.config,
                "outcome": r.result.as_ref().ok(),
                "error": r.result.as_ref().err(),
            })
        })
        .collect();
    runs.sort_by(|a, b| a["id"].as_str().cmp(&b["id"].as_str()));
    let json = serde_json::json!({
        "rockdem_version": env!("CARGO_PKG_VERSION"),
        "mode": data.mode,
        "wall_clock_s": wall_clock_s,
        "plan": plan,
        "specimens": data.specimens,
        "runs": runs,
        "calibrations": data.calibrations,
        "summary": rows,
        "figures": figs.written,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| Error::Setup(e.to_string()))?;
    write_atomic(&dir.join("results.json"), text.as_bytes())?;
    Ok(rows)
}

fn p_model() -> &'static str {
    "model"
}

// ------------------------------------------------------------------------------------------------
// Job files for a batch system, and gathering their results

/// A specimen written by `--jobs`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestSpecimen {
    /// Kind.
    pub kind: SpecimenKind,
    /// Folder relative to the manifest.
    pub path: PathBuf,
    /// Facts.
    pub info: SpecimenInfo,
}

/// One job of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// Index (= Slurm array task id).
    pub index: usize,
    /// Run id.
    pub id: String,
    /// Kind.
    pub kind: SpecimenKind,
    /// "fixed" (baseline/sweep) or "ucs_grid" (cyclic calibration grid).
    pub role: String,
    /// Job config, relative to the manifest (`rockdem run` reads it).
    pub config: PathBuf,
    /// Results folder of the job, relative to the manifest (`--out` of `rockdem run`).
    pub results: PathBuf,
}

/// `manifest.json` of `rockdem reproduce --jobs` (same `jobs[].config`/`jobs[].results` layout as
/// [`crate::lab::sweep::Manifest`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobManifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// Writer's version.
    pub rockdem_version: String,
    /// The plan.
    pub plan: Plan,
    /// Specimens every job loads.
    pub specimens: Vec<ManifestSpecimen>,
    /// Jobs.
    pub jobs: Vec<ManifestEntry>,
}

/// Read `dir/manifest.json`.
pub fn read_manifest(dir: &Path) -> Result<JobManifest> {
    let p = dir.join("manifest.json");
    let text = std::fs::read_to_string(&p).map_err(|e| Error::Io {
        path: p.display().to_string(),
        source: e,
    })?;
    let m: JobManifest = serde_json::from_str(&text).map_err(|e| Error::Config {
        path: p.display().to_string(),
        message: e.to_string(),
    })?;
    if m.format != MANIFEST_FORMAT {
        return Err(Error::Config {
            path: p.display().to_string(),
            message: format!("format {:?}, expected {MANIFEST_FORMAT:?}", m.format),
        });
    }
    Ok(m)
}

/// Generate the specimens into `dir/specimens/` and write every run of the plan as
/// `dir/job_NNN.toml` (a complete `rockdem run` config loading its specimen), `dir/manifest.json`,
/// `dir/jobs.txt` and a Slurm array script `dir/slurm.sh`.
pub fn export_jobs(plan: &Plan, dir: &Path, opts: &RunOptions) -> Result<JobManifest> {
    let specimens = make_specimens(plan, opts.quiet)?;
    export_jobs_with(plan, dir, &specimens)
}

/// [`export_jobs`] with specimens already generated (one per kind of the plan; the genesis time is
/// recorded with each).
pub fn export_jobs_with(
    plan: &Plan,
    dir: &Path,
    specimens: &[(Specimen, f64)],
) -> Result<JobManifest> {
    let io = |e: std::io::Error, p: &Path| Error::Io {
        path: p.display().to_string(),
        source: e,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(e, dir))?;
    let mut ms = Vec::new();
    for (s, t) in specimens {
        let rel = PathBuf::from("specimens").join(kind_key(s.kind));
        s.write(&dir.join(&rel))?;
        ms.push(ManifestSpecimen {
            kind: s.kind,
            path: rel,
            info: SpecimenInfo::of(s, *t),
        });
    }
    let mut jobs = Vec::new();
    let runs: Vec<(RunSpec, &str)> = plan
        .fixed_runs()?
        .into_iter()
        .map(|r| (r, "fixed"))
        .chain(plan.grid_runs().into_iter().map(|r| (r, "ucs_grid")))
        .collect();
    let mut list = String::new();
    for (index, (r, role)) in runs.into_iter().enumerate() {
        let sp = ms.iter().find(|m| m.kind == r.kind).ok_or_else(|| {
            Error::Setup(format!("no {} specimen for {}", kind_upper(r.kind), r.id))
        })?;
        let mut cfg = r.config.clone();
        cfg.specimen_path = Some(sp.path.clone());
        cfg.engine.threads = 1;
        let file = PathBuf::from(format!("job_{index:03}.toml"));
        let results = PathBuf::from(format!("results/job_{index:03}"));
        let text = format!(
            "# rockdem reproduce job {index}: {} ({role})\n# run: rockdem run {} --out {}\n{}",
            r.id,
            file.display(),
            results.display(),
            toml::to_string(&cfg).map_err(|e| Error::Setup(e.to_string()))?
        );
        write_atomic(&dir.join(&file), text.as_bytes())?;
        let _ = writeln!(list, "{}\t{}\t{}", file.display(), results.display(), r.id);
        jobs.push(ManifestEntry {
            index,
            id: r.id.clone(),
            kind: r.kind,
            role: role.into(),
            config: file,
            results,
        });
    }
    let m = JobManifest {
        format: MANIFEST_FORMAT.into(),
        rockdem_version: env!("CARGO_PKG_VERSION").into(),
        plan: plan.clone(),
        specimens: ms,
        jobs,
    };
    let text = serde_json::to_string_pretty(&m).map_err(|e| Error::Setup(e.to_string()))?;
    write_atomic(&dir.join("manifest.json"), text.as_bytes())?;
    write_atomic(&dir.join("jobs.txt"), list.as_bytes())?;
    let n = m.jobs.len();
    let slurm = format!(
        "#!/bin/bash\n\
         # rockdem reproduce{q}: {n} independent jobs (one test each, one thread).\n\
         # Submit from this folder: sbatch slurm.sh; afterwards: rockdem reproduce --gather <this folder>\n\
         #SBATCH --job-name=rockdem-reproduce\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --time={time}\n\
         #SBATCH --output=logs/job_%a.log\n\
         set -euo pipefail\n\
         cd \"${{SLURM_SUBMIT_DIR:-$(dirname \"$0\")}}\"\n\
         mkdir -p logs results\n\
         i=$(printf '%03d' \"$SLURM_ARRAY_TASK_ID\")\n\
         # --resume continues from the run's checkpoint after a requeue (a fresh start otherwise).\n\
         exec rockdem run \"job_$i.toml\" --out \"results/job_$i\" --threads 1 --resume --quiet\n",
        q = if plan.quick { " --quick" } else { "" },
        last = n.saturating_sub(1),
        time = if plan.quick { "00:30:00" } else { "12:00:00" }
    );
    let sp = dir.join("slurm.sh");
    write_atomic(&sp, slurm.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&sp, std::fs::Permissions::from_mode(0o755));
    }
    std::fs::create_dir_all(dir.join("logs")).map_err(|e| io(e, dir))?;
    Ok(m)
}

/// The curve of a `rockdem run` results folder (its one test's `curve.csv`).
fn find_curve(results: &Path) -> Option<Vec<CurvePoint>> {
    let rd = std::fs::read_dir(results).ok()?;
    let mut dirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("curve.csv").is_file())
        .collect();
    dirs.sort();
    read_curve(&dirs.first()?.join("curve.csv")).ok()
}

/// Write the plan's runs into `<out>.jobs`, run them on the executor (one array), and gather
/// them into the report in `out`.
fn run_on_executor(
    plan: &Plan,
    out: &Path,
    opts: &RunOptions,
    executor: &crate::cli::executor::ExecutorArgs,
) -> crate::Result<()> {
    let dir = out.with_extension("jobs");
    if dir.exists() && !dir.join("manifest.json").is_file() {
        crate::bail!(
            "{} exists but holds no job manifest: it was not written by rockdem reproduce, so it \
             is left alone; give another --out",
            dir.display()
        );
    }
    let exec = executor.build(&dir)?;
    let m = export_jobs(plan, &dir, opts)?;
    let studies: Vec<(PathBuf, PathBuf)> = m
        .jobs
        .iter()
        .map(|j| (dir.join(&j.config), dir.join(&j.results)))
        .collect();
    let failed = exec.run_studies(&studies)?.unwrap_or_default();
    if failed.len() == studies.len() && !studies.is_empty() {
        crate::bail!("every run failed twice:\n{}", failed.join("\n"));
    }
    if !failed.is_empty() {
        // As in a local reproduction, a failed run is a missing result in the report.
        eprintln!(
            "WARNING: {} of {} run(s) failed twice; the report lists them as missing:\n{}",
            failed.len(),
            studies.len(),
            failed.join("\n")
        );
    }
    let r = gather(&dir, out, opts)?;
    println!(
        "report: {} ({} of {} jobs had results, run on {})",
        r.report.display(),
        r.runs_with_results,
        r.runs_planned,
        exec.name()
    );
    Ok(())
}

/// Build the report from the results of a `--jobs` folder (missing results are reported as such).
pub fn gather(dir: &Path, out: &Path, opts: &RunOptions) -> Result<ReproduceResult> {
    let t0 = Instant::now();
    let m = read_manifest(dir)?;
    let staged = StagedDir::new(out, opts.overwrite)?;
    let mut records = Vec::new();
    let mut cpu = 0.0;
    for j in &m.jobs {
        let cfg = RunConfig::read(&dir.join(&j.config))?;
        let spec = RunSpec {
            id: j.id.clone(),
            kind: j.kind,
            config: cfg,
        };
        let res_dir = dir.join(&j.results);
        let summary = res_dir.join("summary.json");
        let result = std::fs::read_to_string(&summary)
            .map_err(|_| format!("no results yet ({})", summary.display()))
            .and_then(|t| {
                serde_json::from_str::<serde_json::Value>(&t)
                    .map_err(|e| format!("{}: {e}", summary.display()))
            })
            .and_then(|v| {
                Outcome::from_summary_json(&v)
                    .ok_or_else(|| format!("{}: no test", summary.display()))
            })
            .map(|mut o| {
                o.curve = find_curve(&res_dir).unwrap_or_default();
                o
            });
        if let Ok(o) = &result
            && o.wall_clock_s.is_finite()
        {
            cpu += o.wall_clock_s;
        }
        records.push(Arc::new(RunRecord { spec, result }));
    }
    let mut calibrations = Vec::new();
    if let Some(c) = &m.plan.cyclic {
        for &mode in &c.modes {
            for t in cyclic_targets() {
                let mut points: Vec<CalPoint> = c
                    .grid_mpa
                    .iter()
                    .filter_map(|&v| {
                        let spec = m.plan.ucs(v, mode);
                        let key = spec.key();
                        records
                            .iter()
                            .find(|r| r.spec.key() == key)
                            .and_then(|r| r.result.as_ref().ok())
                            .map(|o| CalPoint {
                                cohesion_mpa: v,
                                ucs_mpa: o.peak_deviatoric_stress_mpa,
                            })
                    })
                    .collect();
                points.sort_by(|a, b| a.cohesion_mpa.total_cmp(&b.cohesion_mpa));
                let status = grid_status(&points, t.ucs_mpa, c.tolerance);
                calibrations.push(Calibration {
                    target: t,
                    mode,
                    method: "c̄ grid + inverse linear interpolation".into(),
                    search: Search { points, status },
                });
            }
        }
    }
    let planned = records.len();
    let with = records.iter().filter(|r| r.result.is_ok()).count();
    if !opts.quiet {
        eprintln!(
            "rockdem reproduce --gather: {with} of {planned} jobs have results ({:.0} s of run time)",
            cpu
        );
    }
    let infos = m.specimens.iter().map(|s| s.info.clone()).collect();
    let data = Data::new(&m.plan, records, calibrations, infos, Mode::Gather);
    let rows = write_report(&data, staged.path(), cpu)?;
    let out_dir = staged.commit()?;
    let _ = t0;
    Ok(ReproduceResult {
        report: out_dir.join("report.md"),
        out_dir,
        runs_planned: planned,
        runs_with_results: with,
        wall_clock_s: cpu,
        rows,
    })
}

/// Re-render the report of an earlier local run (its `results.json` and `runs/<id>/curve.csv`)
/// into `out`, e.g. after a change of the report code; nothing is re-run.
pub fn rerender(dir: &Path, out: &Path, opts: &RunOptions) -> Result<ReproduceResult> {
    let p = dir.join("results.json");
    let bad = |m: String| Error::Config {
        path: p.display().to_string(),
        message: m,
    };
    let text = std::fs::read_to_string(&p).map_err(|e| Error::Io {
        path: p.display().to_string(),
        source: e,
    })?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let plan: Plan =
        serde_json::from_value(v["plan"].clone()).map_err(|e| bad(format!("plan: {e}")))?;
    let specimens: Vec<SpecimenInfo> = serde_json::from_value(v["specimens"].clone())
        .map_err(|e| bad(format!("specimens: {e}")))?;
    let calibrations: Vec<Calibration> = serde_json::from_value(v["calibrations"].clone())
        .map_err(|e| bad(format!("calibrations: {e}")))?;
    let mut records = Vec::new();
    for r in v["runs"].as_array().into_iter().flatten() {
        let id = r["id"].as_str().unwrap_or_default().to_string();
        let kind: SpecimenKind =
            serde_json::from_value(r["kind"].clone()).map_err(|e| bad(format!("{id}: {e}")))?;
        let config: RunConfig = if r["config"].is_object() {
            serde_json::from_value(r["config"].clone())
                .map_err(|e| bad(format!("{id}: config: {e}")))?
        } else {
            let f = dir.join("runs").join(&id).join("config.toml");
            let t = std::fs::read_to_string(&f).map_err(|e| Error::Io {
                path: f.display().to_string(),
                source: e,
            })?;
            RunConfig::from_toml(&t, &f.display().to_string())?
        };
        let result = match Outcome::from_json(&r["outcome"]) {
            Some(mut o) => {
                o.curve =
                    read_curve(&dir.join("runs").join(&id).join("curve.csv")).unwrap_or_default();
                Ok(o)
            }
            None => Err(r["error"].as_str().unwrap_or("no outcome").to_string()),
        };
        records.push(Arc::new(RunRecord {
            spec: RunSpec { id, kind, config },
            result,
        }));
    }
    let with = records.iter().filter(|r| r.result.is_ok()).count();
    let planned = records.len();
    let wall = v["wall_clock_s"].as_f64().unwrap_or(f64::NAN);
    let staged = StagedDir::new(out, opts.overwrite)?;
    let data = Data::new(&plan, records, calibrations, specimens, Mode::Local);
    let rows = write_report(&data, staged.path(), wall)?;
    let out_dir = staged.commit()?;
    Ok(ReproduceResult {
        report: out_dir.join("report.md"),
        out_dir,
        runs_planned: planned,
        runs_with_results: with,
        wall_clock_s: wall,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The report names the command that made it, overrides included.
    #[test]
    fn report_command_names_the_overrides() {
        assert_eq!(command_flags(&Plan::full()), "");
        assert_eq!(command_flags(&Plan::quick()), " --quick");
        let mut p = Plan::full();
        let rate_10 = crate::lab::overrides::Overrides {
            scale: None,
            rate: Some(10.0),
        };
        p.apply_overrides(&rate_10).unwrap();
        assert_eq!(command_flags(&p), " --rate 10");
        assert!(rate_provenance(10.0).contains("--rate"));
        assert_eq!(rate_provenance(2.0), " as configured");
        let mut q = Plan::quick();
        q.set_points(4).unwrap();
        q.set_scale(0.5);
        assert_eq!(command_flags(&q), " --quick --scale 0.5 --points 4");
    }

    /// `--rate` is validated like the config field it overrides.
    #[test]
    fn bad_rate_is_rejected_by_name() {
        let bad = crate::lab::overrides::Overrides {
            scale: None,
            rate: Some(-1.0),
        };
        let e = Plan::full().apply_overrides(&bad).unwrap_err().to_string();
        assert!(e.contains("axial_strain_rate_per_s"), "{e}");
    }
}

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
//!   range — an assumption). Every sweep value is set with [`crate::lab::params::set_parameter`]
//!   ([`Param::path`]).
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

mod calibrate;
mod context;
mod data;
mod differences;
mod explain;
mod figures;
mod findings;
mod gather;
mod jobs;
mod local;
mod outcome;
mod plan;
mod render;
mod table;
mod trends;

pub use calibrate::*;
pub use data::*;
pub use findings::findings;
pub use gather::{gather, rerender};
pub use jobs::*;
pub use local::run_plan;
pub use outcome::*;
pub use plan::*;
pub use render::write_report;
pub use table::*;
pub use trends::*;

use crate::error::Result;
use crate::exec::Executor;
use crate::lab::overrides::Overrides;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The HPM baseline config (shipped next to the GPM one, which is [`crate::lab::study::DEFAULT_CONFIG`]).
pub const HPM_CONFIG: &str = include_str!("../../../configs/hpm-paper.toml");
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

/// What `rockdem reproduce` is asked to do.
#[derive(Debug, Clone, Default)]
pub struct ReproduceOptions {
    /// Reduced study ([`Plan::quick`]).
    pub quick: bool,
    /// Report folder (None: `results/reproduce`, or `results/reproduce-quick` when quick).
    pub out: Option<PathBuf>,
    /// Write the runs as job files into this folder instead of running them ([`export_jobs`]).
    pub jobs: Option<PathBuf>,
    /// Build the report from a `jobs` folder ([`gather`]) or re-render an earlier local run
    /// ([`rerender`]).
    pub gather: Option<PathBuf>,
    /// Runs at a time (0 = all cores).
    pub threads: usize,
    /// Points per sweep (None: the mode's).
    pub points: Option<usize>,
    /// Scale and loading rate of every run.
    pub overrides: Overrides,
    /// Replace an existing report folder (only once the new one is complete).
    pub overwrite: bool,
    /// No progress display.
    pub quiet: bool,
}

impl ReproduceOptions {
    /// The report folder: `out`, else the default of the mode.
    pub fn out_dir(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| default_out(self.quick))
    }

    /// Where runs given to a non-local executor are written: `<out>.jobs`.
    pub fn executor_dir(&self) -> PathBuf {
        self.out_dir().with_extension("jobs")
    }

    fn run_options(&self) -> RunOptions {
        RunOptions {
            threads: self.threads,
            overwrite: self.overwrite,
            quiet: self.quiet,
        }
    }
}

/// The default report folder of a mode.
pub fn default_out(quick: bool) -> PathBuf {
    PathBuf::from(if quick {
        "results/reproduce-quick"
    } else {
        "results/reproduce"
    })
}

/// Run `rockdem reproduce`: gather or re-render (`gather`), write job files (`jobs`), run on
/// `executor` when it is not local, else run here.
pub fn run(o: &ReproduceOptions, executor: Arc<Executor>) -> Result<()> {
    let opts = o.run_options();
    if let Some(dir) = &o.gather {
        return gather_or_rerender(dir, o.out.as_deref(), &opts);
    }
    let mut plan = if o.quick { Plan::quick() } else { Plan::full() };
    plan.apply_overrides(&o.overrides)?;
    if let Some(n) = o.points {
        plan.set_points(n)?;
    }
    if !executor.is_local() {
        if o.jobs.is_some() {
            crate::bail!(
                "--jobs writes job files for you to submit; --executor slurm submits them itself: \
                 give one of the two"
            );
        }
        return jobs::run_on_executor(&plan, &o.out_dir(), &opts, &executor);
    }
    if let Some(dir) = &o.jobs {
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
    let r = run_plan(&plan, &o.out_dir(), &opts)?;
    println!(
        "report: {} ({} runs, {:.0} s wall clock)",
        r.report.display(),
        r.runs_with_results,
        r.wall_clock_s
    );
    Ok(())
}

/// `--gather DIR`: a `--jobs` folder (it has `manifest.json`) is gathered, the folder of an
/// earlier local run (it has `results.json`) re-rendered.
fn gather_or_rerender(dir: &Path, out: Option<&Path>, opts: &RunOptions) -> Result<()> {
    if !dir.join("manifest.json").is_file() && dir.join("results.json").is_file() {
        let out = out
            .map(Path::to_path_buf)
            .unwrap_or_else(|| dir.with_extension("rerendered"));
        let r = rerender(dir, &out, opts)?;
        println!(
            "report: {} (re-rendered from {} runs of {})",
            r.report.display(),
            r.runs_with_results,
            dir.display()
        );
        return Ok(());
    }
    let m = read_manifest(dir)?;
    let out = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| default_out(m.plan.quick));
    let r = gather(dir, &out, opts)?;
    println!(
        "report: {} ({} of {} jobs had results)",
        r.report.display(),
        r.runs_with_results,
        r.runs_planned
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
    pub(super) fn concurrency(&self) -> usize {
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

//! The measurement commands: `compare`, `diagnose`, `calibrate`, `history` (argument structs and
//! their glue; the work is in [`crate::fit::compare`], [`crate::fit::diagnose`], [`crate::fit::history`]).
//!
//! Run cost: every command runs the model at the measured confinements, on one specimen, one
//! thread per run, runs in parallel (`--jobs`), cached in `<out>/cache` (a repeated command with an
//! unchanged model simulates nothing). `--scale` and `--rate` override the model's specimen scale
//! and loading rate for cheap exploratory runs (a diagnosis at scale 0.35 and 10/s takes minutes;
//! say so when reporting numbers from it).

use crate::fit::calibrate::{CalibrateOptions, calibrate, default_parameters, format_calibration};
use crate::fit::diagnose::{DiagnoseOptions, diagnose, features, format_diagnosis};
use crate::fit::evaluator::Evaluator;
use crate::fit::misfit::misfit;
use crate::lab::measured::Measurements;
use crate::lab::study::RunConfig;
use anyhow::{Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// Overrides that make a model's runs cheap (shared by every measurement command).
#[derive(Debug, Clone, Default, Args)]
pub struct RunOverrides {
    /// Specimen scale (overrides `specimen.scale`).
    #[arg(long, value_parser = crate::cli::args::scale)]
    pub scale: Option<f64>,
    /// Axial strain rate [1/s] (overrides `test.axial_strain_rate_per_s`).
    #[arg(long, value_parser = crate::cli::args::rate)]
    pub rate: Option<f64>,
}

impl RunOverrides {
    /// The overrides as the library takes them.
    pub fn values(&self) -> crate::lab::overrides::Overrides {
        crate::lab::overrides::Overrides {
            scale: self.scale,
            rate: self.rate,
        }
    }

    /// Apply the overrides to `model` and validate it (a bad value names the config field).
    pub fn apply(&self, model: &mut RunConfig) -> crate::error::Result<()> {
        self.values().apply(model)
    }

    /// Read the model file and apply the overrides (validated).
    pub fn read_model(&self, path: &Path) -> Result<RunConfig> {
        let mut model =
            RunConfig::read(path).with_context(|| format!("reading {}", path.display()))?;
        self.apply(&mut model)?;
        Ok(model)
    }
}

pub use crate::lab::overrides::refuse_scale_of_loaded_specimen;

/// Arguments shared by compare, diagnose and calibrate.
#[derive(Debug, Clone, Args)]
pub struct LabArgs {
    /// Model config (a `rockdem run` TOML, with optional `[[effects]]`).
    pub model: PathBuf,
    /// Measurements: a CSV file, a folder of CSVs or a measured.toml manifest (measurements/README.md).
    pub measured: PathBuf,
    /// Output folder [default: results/<model name>-<command>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Cheap-run overrides of the model.
    #[command(flatten)]
    pub overrides: RunOverrides,
    /// Runs at once (0 = all cores).
    #[arg(long, default_value_t = 0, value_parser = crate::cli::args::workers)]
    pub jobs: usize,
    /// Do not append to the model's history file.
    #[arg(long)]
    pub no_history: bool,
    /// Where the runs go (this machine or a Slurm cluster).
    #[command(flatten)]
    pub executor: crate::cli::executor::ExecutorArgs,
}

/// `rockdem compare` arguments.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// Model, measurements and run settings.
    #[command(flatten)]
    pub lab: LabArgs,
    /// Packings (genesis seeds from the model's seed up) the misfit is measured on, reported as
    /// mean ± sd: the specimen-to-specimen scatter a difference must beat. The per-test report
    /// and the plots are of the first packing.
    #[arg(long, default_value_t = 1, value_parser = crate::cli::args::at_least_one_usize)]
    pub packings: usize,
}

/// `rockdem diagnose` arguments.
#[derive(Debug, Clone, Args)]
pub struct DiagnoseArgs {
    /// Model, measurements and run settings.
    #[command(flatten)]
    pub lab: LabArgs,
    /// Base parameters re-fitted alone and with every candidate, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = crate::fit::diagnose::DEFAULT_REFIT.map(String::from))]
    pub refit: Vec<String>,
    /// CMA-ES evaluations per fit (each = one run per confinement).
    #[arg(long, default_value_t = 25, value_parser = crate::cli::args::budget)]
    pub evaluations: usize,
    /// Candidates fitted with the whole budget after one screening generation each.
    #[arg(long, default_value_t = 2, value_parser = crate::cli::args::at_least_one_usize)]
    pub finalists: usize,
    /// Packings (genesis seeds from the model's seed up) every fitted model is replicated on.
    #[arg(long, default_value_t = 3, value_parser = crate::cli::args::at_least_one_usize)]
    pub packings: usize,
    /// Candidate effects, comma separated [default: the whole catalogue].
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// Evaluations of the calibration sequence that starts every fit of the diagnosis, on the
    /// search packing: the base alone, and each candidate with its effect parameter as one more
    /// direction, against the mean E, ν and peak, the σ1–σ3 slope and the growth of E with σ3.
    /// Each candidate's sequence is its screening. 0: CMA-ES alone, screened by one generation.
    #[arg(long, default_value_t = 8, value_parser = crate::cli::args::sequence_budget)]
    pub effect_sequence_evaluations: usize,
    /// TOML file of `[[effects]]` blocks, as in a model, that replace the catalogue's default
    /// settings of their candidates, e.g. the layer thickness a specimen was printed with. Each
    /// candidate's fit parameter starts at its block's value.
    #[arg(long, value_name = "FILE")]
    pub candidate_settings: Option<std::path::PathBuf>,
}

/// `rockdem walk` arguments.
#[derive(Debug, Clone, Args)]
pub struct WalkArgs {
    /// Diagnosis settings (also: model, measurements and run settings).
    #[command(flatten)]
    pub diagnose: DiagnoseArgs,
    /// CMA-ES evaluations of every calibration of the micro-parameters; 0: the calibration
    /// sequence alone (e.g. re-calibrating a walk's model at full size).
    #[arg(long, default_value_t = 40, value_parser = crate::cli::args::budget_or_none)]
    pub calibration_evaluations: usize,
    /// Evaluations of the calibration sequence before every calibration (E*, κ*, bond strengths
    /// and μ against the mean E, ν, peak and σ1–σ3 slope, on every packing); 0 skips it.
    #[arg(long, default_value_t = 12, value_parser = crate::cli::args::sequence_budget)]
    pub sequence_evaluations: usize,
    /// Most effects added; 0 runs no diagnosis.
    #[arg(long, default_value_t = 2)]
    pub max_effects: usize,
    /// Packings that no fit uses, on which every step's model is run at the end (genesis seeds
    /// after those of `--packings`), and with --finish-scale the models re-calibrated there, on
    /// packings of those seeds at that scale; 0 skips the check [default: as many as --packings].
    #[arg(long)]
    pub fresh_packings: Option<usize>,
    /// After the walk: re-run every step's model at this specimen scale (e.g. 1, full size, after
    /// a search at a reduced --scale) on packings of the same seeds, and re-calibrate there, by
    /// the calibration sequence, the last kept model of every set of effects (the calibrated base
    /// and each model with an effect added; effect parameters held).
    #[arg(long, value_parser = crate::cli::args::scale)]
    pub finish_scale: Option<f64>,
    /// Evaluations of the calibration sequence at --finish-scale, the start included (it stops
    /// earlier once E, ν, the peak and the σ1–σ3 slope are matched); 0 only re-runs the steps.
    #[arg(long, default_value_t = 12, value_parser = crate::cli::args::sequence_budget)]
    pub finish_evaluations: usize,
    /// At --finish-scale, move the fit parameters of a model's effects too (one probe evaluation
    /// each) and match the growth of E with σ3 as well.
    #[arg(long, requires = "finish_scale")]
    pub finish_effects: bool,
}

/// `rockdem calibrate` arguments.
#[derive(Debug, Clone, Args)]
pub struct CalibrateArgs {
    /// Model, measurements and run settings.
    #[command(flatten)]
    pub lab: LabArgs,
    /// Parameters to fit, comma separated (default: material.modulus_gpa, bond_cohesion_mpa,
    /// bond_tensile_strength_mpa, stiffness_ratio, friction, bond_friction_angle_deg and the first
    /// parameter of each enabled effect).
    #[arg(long, value_delimiter = ',')]
    pub params: Vec<String>,
    /// Maximum model evaluations (each = one run per confinement).
    #[arg(long, default_value_t = 40, value_parser = crate::cli::args::budget)]
    pub budget: usize,
    /// Evaluations of a calibration sequence before the fit (E*, κ*, bond strengths and μ
    /// against the mean E, ν, peak and σ1–σ3 slope); 0 (the default) skips it.
    #[arg(long, default_value_t = 0, value_parser = crate::cli::args::sequence_budget)]
    pub sequence_evaluations: usize,
    /// Calibrated model file [default: <model>-calibrated.toml next to the model].
    #[arg(long)]
    pub write: Option<PathBuf>,
}

/// `rockdem history` arguments.
#[derive(Debug, Clone, Args)]
pub struct HistoryArgs {
    /// Model config whose history to show.
    pub model: PathBuf,
}

struct Setup {
    model: RunConfig,
    measured: Measurements,
    eval: Evaluator,
    out: PathBuf,
    executor: std::sync::Arc<crate::exec::Executor>,
}

impl Setup {
    /// One evaluator per packing, on the command's executor and cache.
    fn packings(&self, count: usize, jobs: usize) -> Result<Vec<Evaluator>> {
        self.packings_from(0, count, jobs)
    }

    /// [`Self::packings`] from the genesis seed `first` after the model's on.
    fn packings_from(&self, first: u64, count: usize, jobs: usize) -> Result<Vec<Evaluator>> {
        self.packings_in(&self.model, first, count, jobs)
    }

    /// [`Self::packings_from`] of `model` (the command's model at another specimen scale, say).
    fn packings_in(
        &self,
        model: &RunConfig,
        first: u64,
        count: usize,
        jobs: usize,
    ) -> Result<Vec<Evaluator>> {
        Ok(crate::fit::evaluator::packings_from(
            model,
            first,
            count,
            jobs,
            Some(self.out.join("cache")),
        )?
        .into_iter()
        .map(|e| e.with_executor(self.executor.clone()))
        .collect::<crate::Result<Vec<_>>>()?)
    }
}

fn setup(a: &LabArgs, command: &str) -> Result<Setup> {
    let mut model = a.overrides.read_model(&a.model)?;
    // The packings are made once, from this model; every model the command derives from it
    // names them.
    model.pin_genesis_modulus();
    let measured = Measurements::read(&a.measured)
        .with_context(|| format!("reading measurements {}", a.measured.display()))?;
    crate::fit::misfit::check_protocol(&measured, &model.test)
        .with_context(|| format!("{} against {}", a.model.display(), a.measured.display()))?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}-{command}", model.name)));
    let executor = a.executor.build(&out)?;
    crate::lab::run_dir::claim_folder(&out, command, &model.name)?;
    for w in &measured.warnings {
        eprintln!("WARNING (measurements): {w}");
    }
    eprintln!(
        "rockdem {command}: {} vs {} at sigma3 = {:?} MPa (specimen scale {}, rate {}/s)",
        model.name,
        measured.name,
        measured.confinements_mpa(),
        model.specimen.scale,
        model.test.axial_strain_rate_per_s
    );
    let eval =
        Evaluator::new(&model, a.jobs, Some(out.join("cache")))?.with_executor(executor.clone())?;
    Ok(Setup {
        model,
        measured,
        eval,
        out,
        executor,
    })
}

/// Append an entry for `model` (stored in `model_file`) to the history of the model file given
/// on the command line (`a.model`): a calibrated model is the next version of that model.
fn record(
    a: &LabArgs,
    command: &str,
    model_file: &Path,
    model: &RunConfig,
    s: &Setup,
    runs: usize,
) -> Result<()> {
    if a.no_history {
        return Ok(());
    }
    let s3 = s.measured.confinements_mpa();
    let tests = s.eval.evaluate(model, &s3)?;
    let m = misfit(&s.measured, &tests);
    let f = features(&s.measured, &tests, &m);
    let e = crate::fit::history::entry(command, model_file, model, &s.measured.name, &m, &f, runs);
    let p = crate::fit::history::append(&a.model, &e)?;
    eprintln!("history: {}", p.display());
    Ok(())
}

/// `rockdem compare`.
pub fn compare_command(args: &CompareArgs) -> Result<()> {
    let a = &args.lab;
    let s = setup(a, "compare")?;
    let tests = s.eval.evaluate(&s.model, &s.measured.confinements_mpa())?;
    let c = crate::fit::compare::compare(&s.measured, &s.model.name, &tests);
    let md = crate::fit::compare::write_outputs(
        &s.out,
        &c,
        &s.measured,
        &tests,
        s.eval.runs(),
        s.eval.cache_hits(),
    )?;
    println!(
        "{}",
        crate::fit::compare::format_markdown(&c, s.eval.runs(), s.eval.cache_hits())
    );
    println!("report: {}", md.display());
    if args.packings > 1 {
        let packings = s.packings(args.packings, a.jobs)?;
        let r = crate::fit::diagnose::replicate(&s.model, &s.measured, &packings)?;
        let per: Vec<String> = r.per_packing.iter().map(|m| format!("{m:.4}")).collect();
        let line = format!(
            "misfit over {} packings: {:.4} ± {:.4} (per packing: {})",
            args.packings,
            r.mean,
            r.sd,
            per.join(", ")
        );
        println!("{line}");
        crate::lab::specimen::write_atomic(
            &s.out.join("replicates.json"),
            serde_json::to_string_pretty(&r)?.as_bytes(),
        )?;
        eprintln!("replicates: {}", s.out.join("replicates.json").display());
    }
    record(a, "compare", &a.model, &s.model, &s, s.eval.runs())
}

fn check_diagnose_args(a: &DiagnoseArgs) -> Result<RunConfig> {
    let model = a.lab.overrides.read_model(&a.lab.model)?;
    for p in &a.refit {
        crate::lab::params::get_parameter(&model, p).with_context(|| format!("--refit {p}"))?;
    }
    let kinds: Vec<String> = crate::lab::effects::Effect::catalogue()
        .iter()
        .map(|e| e.kind())
        .collect();
    for k in &a.effects {
        if !kinds.contains(k) {
            anyhow::bail!(
                "--effects {k}: not a catalogued effect (one of: {})",
                kinds.join(", ")
            );
        }
    }
    Ok(model)
}

fn diagnose_options(a: &DiagnoseArgs, model: &RunConfig) -> Result<DiagnoseOptions> {
    let settings = match &a.candidate_settings {
        Some(path) => crate::fit::diagnose::settings::read(path)?,
        None => Vec::new(),
    };
    crate::fit::diagnose::settings::check(&settings, &a.effects, &model.effects)?;
    Ok(DiagnoseOptions {
        refit: a.refit.clone(),
        evaluations: a.evaluations,
        finalists: a.finalists,
        candidates: a.effects.clone(),
        settings,
        seed: 1,
        sequence_evaluations: a.effect_sequence_evaluations,
    })
}

/// `rockdem diagnose`.
pub fn diagnose_command(a: &DiagnoseArgs) -> Result<()> {
    let model = check_diagnose_args(a)?;
    let opts = diagnose_options(a, &model)?;
    let s = setup(&a.lab, "diagnose")?;
    let packings = s.packings(a.packings, a.lab.jobs)?;
    let d = diagnose(&s.model, &s.measured, &packings, &opts)?;
    let text = format_diagnosis(&d);
    println!("{text}");
    crate::lab::specimen::write_atomic(&s.out.join("diagnosis.txt"), text.as_bytes())?;
    crate::lab::specimen::write_atomic(
        &s.out.join("diagnosis.json"),
        serde_json::to_string_pretty(&d)?.as_bytes(),
    )?;
    println!("report: {}", s.out.join("diagnosis.txt").display());
    Ok(())
}

/// The walk's checks after the fits, refused before any work when the model cannot take them:
/// `--finish-scale` needs a model valid at that scale, and it and `--fresh-packings` need
/// generated packings (a loaded specimen is one packing of one size).
fn check_walk_args(a: &WalkArgs, model: &RunConfig) -> Result<()> {
    let loaded = model.specimen_path.is_some();
    if let (true, Some(n @ 1..)) = (loaded, a.fresh_packings) {
        anyhow::bail!(
            "--fresh-packings {n}: the model loads its one specimen from a file \
             (`specimen_path`); remove `specimen_path` to generate packings, or use 0"
        );
    }
    let Some(scale) = a.finish_scale else {
        return Ok(());
    };
    if loaded {
        anyhow::bail!(
            "--finish-scale {scale}: the model loads its one specimen from a file \
             (`specimen_path`), which has one size; remove `specimen_path` to generate packings \
             at another scale"
        );
    }
    let mut m = model.clone();
    m.specimen.scale = scale;
    m.validate()
        .with_context(|| format!("--finish-scale {scale}"))?;
    Ok(())
}

/// Progress of the walk on the terminal: each step's misfit under `label`, and the table of its
/// calibration sequence when it has one.
fn print_step(label: &str) -> impl Fn(&crate::fit::walk::WalkStep) + '_ {
    move |st| {
        eprintln!(
            "{label}: {}: misfit {:.4} +- {:.4}",
            st.name, st.misfit.mean, st.misfit.sd
        );
        if let Some(t) = &st.sequence_table {
            eprint!("{t}");
        }
    }
}

/// `rockdem walk`.
pub fn walk_command(a: &WalkArgs) -> Result<()> {
    let d = &a.diagnose;
    let model = check_diagnose_args(d)?;
    check_walk_args(a, &model)?;
    let diagnose = diagnose_options(d, &model)?;
    let s = setup(&d.lab, "walk")?;
    let packings = s.packings(d.packings, d.lab.jobs)?;
    let opts = crate::fit::walk::WalkOptions {
        evaluations: a.calibration_evaluations,
        diagnose,
        sequence_evaluations: a.sequence_evaluations,
        max_effects: a.max_effects,
    };
    let mut w =
        crate::fit::walk::walk(&s.model, &s.measured, &packings, &opts, &print_step("walk"))?;
    let loaded = s.model.specimen_path.is_some();
    if loaded && a.fresh_packings.is_none() {
        eprintln!(
            "walk: the model loads its one specimen from a file: no fresh packing to check on"
        );
    }
    let fresh = a
        .fresh_packings
        .unwrap_or(if loaded { 0 } else { d.packings });
    if fresh > 0 {
        let packs = s.packings_from(d.packings as u64, fresh, d.lab.jobs)?;
        let progress = print_step("walk, fresh packings");
        crate::fit::walk::check_on_fresh(&mut w, &s.measured, &packs, &progress)?;
    }
    if let Some(scale) = a.finish_scale {
        let mut m = s.model.clone();
        m.specimen.scale = scale;
        let packs = s.packings_in(&m, 0, d.packings, d.lab.jobs)?;
        let label = format!("walk, scale {scale}");
        let progress = print_step(&label);
        let (n, moved) = (a.finish_evaluations, a.finish_effects);
        crate::fit::walk::finish_at_scale(&mut w, &s.measured, &packs, scale, n, moved, &progress)?;
        if fresh > 0 && n > 0 {
            let packs = s.packings_in(&m, d.packings as u64, fresh, d.lab.jobs)?;
            let label = format!("{label}, fresh packings");
            let progress = print_step(&label);
            crate::fit::walk::check_finish_on_fresh(&mut w, &s.measured, &packs, &progress)?;
        }
    }
    crate::fit::walk::write(&w, &s.out)?;
    println!("{}", crate::fit::walk::report(&w));
    println!("report: {}", s.out.join("report.md").display());
    Ok(())
}

/// First line of a model written by `rockdem calibrate`.
const CALIBRATED_HEADER: &str = "# Calibrated by `rockdem calibrate`";
/// First line of measurements written by `rockdem synthesize`.
const SYNTHETIC_HEADER: &str = "# synthetic measurements written by rockdem";

/// `path` may be (re)written only when it is absent or a file that starts with `header` (one
/// that rockdem wrote); checked before any work.
fn check_replaceable_file(path: &Path, header: &str, option: &str) -> Result<()> {
    if !path.exists() {
        return Ok(());
    }
    if path.is_dir() {
        anyhow::bail!(
            "{option} {} is a folder; give the path of a file to write",
            path.display()
        );
    }
    let text = std::fs::read_to_string(path).unwrap_or_default();
    if !text.starts_with(header) {
        anyhow::bail!(
            "{option} {} exists and was not written by rockdem (its first line is not `{header}…`); \
             rockdem never replaces a file it did not create: give another {option}",
            path.display()
        );
    }
    Ok(())
}

/// The file a calibrated model is written to: `--write`, or `<model>-calibrated.toml`.
fn calibrated_target(a: &CalibrateArgs) -> PathBuf {
    a.write.clone().unwrap_or_else(|| {
        let stem = a
            .lab
            .model
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "model".into());
        a.lab
            .model
            .with_file_name(format!("{stem}-calibrated.toml"))
    })
}

/// `rockdem calibrate`.
pub fn calibrate_command(a: &CalibrateArgs) -> Result<()> {
    let target = calibrated_target(a);
    check_replaceable_file(&target, CALIBRATED_HEADER, "--write")?;
    let model = a.lab.overrides.read_model(&a.lab.model)?;
    let params = if a.params.is_empty() {
        default_parameters(&model)
    } else {
        a.params.clone()
    };
    for p in &params {
        crate::lab::params::get_parameter(&model, p).with_context(|| format!("--params {p}"))?;
    }
    if a.budget < params.len() + 1 {
        anyhow::bail!(
            "--budget {} is too small for {} parameter(s): a calibration needs at least {} \
             evaluations (the start and one step per parameter); raise --budget",
            a.budget,
            params.len(),
            params.len() + 1
        );
    }
    let s = setup(&a.lab, "calibrate")?;
    let mut preface = String::new();
    let start = if a.sequence_evaluations > 0 {
        let packing = std::slice::from_ref(&s.eval);
        let sq = crate::fit::sequence::scored_sequence(
            &s.model,
            &s.measured,
            packing,
            a.sequence_evaluations,
        )?;
        let (before, after) = (sq.start_misfit, sq.misfit);
        println!("{}", crate::fit::sequence::format_sequence(&sq.sequence));
        println!("calibration sequence: misfit {before:.4} -> {after:.4}");
        preface = format!(
            " after a calibration sequence of {} evaluations (misfit {before:.4} -> {after:.4}{})",
            sq.sequence.points.len(),
            if sq.kept() { "" } else { ", not kept" }
        );
        sq.better(&s.model)
    } else {
        s.model.clone()
    };
    let c = calibrate(
        &start,
        &s.measured,
        &s.eval,
        &CalibrateOptions {
            parameters: params,
            budget: a.budget,
        },
    )?;
    let text = format_calibration(&c);
    println!("{text}");
    let mut model = c.model.clone();
    model.name = format!("{}-calibrated", model.name);
    let body = format!(
        "{CALIBRATED_HEADER} against {}{preface} (misfit {:.4} -> {:.4}, {} simulations).\n{}",
        s.measured.name,
        c.start_misfit,
        c.misfit,
        c.runs,
        toml::to_string(&model)?
    );
    crate::lab::specimen::write_atomic(&target, body.as_bytes())?;
    crate::lab::specimen::write_atomic(
        &s.out.join("calibration.json"),
        serde_json::to_string_pretty(&c)?.as_bytes(),
    )?;
    println!("calibrated model: {}", target.display());
    record(&a.lab, "calibrate", &target, &model, &s, c.runs)
}

/// `rockdem history`.
pub fn history_command(a: &HistoryArgs) -> Result<()> {
    let path = crate::fit::history::path_for(&a.model);
    let entries = crate::fit::history::read(&path)?;
    print!("{}", crate::fit::history::format_table(&entries));
    let svg = path.with_extension("svg");
    crate::fit::history::plot(&entries).write(&svg)?;
    println!("plot: {}", svg.display());
    Ok(())
}

/// `rockdem synthesize` arguments.
#[derive(Debug, Clone, Args)]
pub struct SynthesizeArgs {
    /// Model config that plays the laboratory (e.g. with an effect the model under test lacks).
    pub model: PathBuf,
    /// Confining stresses [MPa], comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = vec![3.0, 6.0, 9.0], value_parser = crate::cli::args::sigma3)]
    pub sigma3: Vec<f64>,
    /// Noise standard deviation as a fraction of each test's peak.
    #[arg(long, default_value_t = 0.01, value_parser = crate::cli::args::noise)]
    pub noise: f64,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Points per curve.
    #[arg(long, default_value_t = 60, value_parser = crate::cli::args::curve_points)]
    pub points: usize,
    /// Cheap-run overrides of the model.
    #[command(flatten)]
    pub overrides: RunOverrides,
    /// The engine that plays the laboratory: rockdem, or YADE JCFpm on rockdem's deck (the model's
    /// effects in YADE's own terms; effects the deck does not carry are refused).
    #[arg(long, value_enum, default_value_t = LabEngine::Rockdem)]
    pub engine: LabEngine,
    /// Folder of the YADE runs (one cross-validation folder per σ3) [default: <out>.yade].
    #[arg(long)]
    pub work: Option<PathBuf>,
    /// Curves CSV to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write each point's crack counts (`cracks`, `tensile_cracks`: bond breaks since the
    /// start of loading, without noise), as acoustic emission with a moment-tensor split would
    /// give them; the misfit then compares the tensile fraction of the cracks at the peak.
    #[arg(long)]
    pub cracks: bool,
}

/// The engine of `rockdem synthesize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LabEngine {
    /// rockdem itself.
    Rockdem,
    /// YADE JCFpm, on the deck `rockdem deck --engine yade` writes.
    Yade,
}

/// `rockdem synthesize`: synthetic measurements from a model (curves + Gaussian noise).
pub fn synthesize_command(a: &SynthesizeArgs) -> Result<()> {
    check_replaceable_file(&a.out, SYNTHETIC_HEADER, "--out")?;
    if a.work.is_some() && a.engine != LabEngine::Yade {
        anyhow::bail!("--work is the folder of YADE runs; it needs --engine yade");
    }
    let model = a.overrides.read_model(&a.model)?;
    let (tests, source) = match a.engine {
        LabEngine::Rockdem => {
            let eval = Evaluator::new(&model, 0, None)?;
            (eval.evaluate(&model, &a.sigma3)?, "model curves")
        }
        LabEngine::Yade => {
            let work = a
                .work
                .clone()
                .unwrap_or_else(|| a.out.with_extension("yade"));
            let tests = crate::report::crossval::synthesize::yade_tests(
                &model,
                &a.sigma3,
                &work,
                &crate::exec::Executor::Local,
            )?;
            println!("YADE runs: {}", work.display());
            (tests, "YADE JCFpm curves")
        }
    };
    crate::lab::simulate::write_synthetic_curves_of(
        &a.out, &tests, a.noise, a.seed, a.points, source, a.cracks,
    )?;
    println!(
        "{} curve(s) ({source}), {} points each, noise {} x peak: {}",
        tests.len(),
        a.points,
        a.noise,
        a.out.display()
    );
    Ok(())
}

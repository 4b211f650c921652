//! The `rockdem` commands: the clap tree and the dispatch of each command to the library.

use crate::lab::study::{RunConfig, format_report, run_study};
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// rockdem: bonded-particle DEM for rock specimens (PFC-style linear parallel bond).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a lab study (triaxial or UCS at one or more confinements). Without CONFIG, runs the
    /// embedded default: the paper's GPM specimen at σ3 = 3, 6, 9 MPa.
    Run {
        /// Study config (TOML). Omit for the embedded default.
        config: Option<PathBuf>,
        /// Output folder [default: results/<name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace an existing output folder (only once the new results are complete).
        #[arg(long)]
        overwrite: bool,
        /// Continue the tests of an interrupted run from their checkpoints (same config).
        #[arg(long)]
        resume: bool,
        /// Geometric scale of the specimen (overrides `specimen.scale`; e.g. 0.4 for a quick look).
        #[arg(long, value_parser = crate::cli::args::scale)]
        scale: Option<f64>,
        /// Threads (overrides `engine.threads`; 0 = all cores).
        #[arg(long, value_parser = crate::cli::args::workers)]
        threads: Option<usize>,
        /// No progress or report on the terminal.
        #[arg(long)]
        quiet: bool,
    },
    /// Print the embedded default config (a starting point for your own).
    DefaultConfig,
    /// Run a parameter sweep (a config with a `[sweep]` table), or with --jobs write it out as
    /// independent job files plus a manifest for a cluster batch system.
    Sweep {
        /// Config with a `[sweep]` table.
        config: PathBuf,
        /// Write job files + manifest.json into this folder instead of running.
        #[arg(long)]
        jobs: Option<PathBuf>,
        /// Output folder for a run [default: results/<name>-sweep].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Where the studies go (this machine, one after another, or one Slurm job array).
        #[command(flatten)]
        executor: crate::cli::executor::ExecutorArgs,
    },
    /// Collect the results of a written-out sweep (its manifest.json) into one table.
    Gather {
        /// manifest.json written by `rockdem sweep --jobs`.
        manifest: PathBuf,
    },
    /// Time the engine on a specimen file: µs per particle-step and per-stage times.
    Bench(crate::cli::bench::BenchArgs),
    /// Re-run the paper's study (baseline, five sweeps, cracks, cyclic saturation) and write a
    /// Markdown report with SVG figures comparing every paper number with rockdem's.
    Reproduce(crate::cli::reproduce::ReproduceArgs),
    /// Write a YADE or LIGGGHTS input deck for a config and its specimen.
    Deck(crate::cli::deck::DeckArgs),
    /// Run the same specimen in rockdem, YADE and LIGGGHTS and compare metric by metric.
    Crossval(crate::cli::crossval::CrossvalArgs),
    /// Run a model at the measured confinements and report where it fails (per test, per curve
    /// phase, per property, in words), with overlay plots.
    Compare(crate::cli::lab::CompareArgs),
    /// Switch on each physical effect the model lacks, fit it together with the base parameters it
    /// competes with, and say whether it explains what re-calibration cannot (several packings).
    Diagnose(crate::cli::lab::DiagnoseArgs),
    /// The loop as one report: as given → calibrated → diagnose → effect added and re-calibrated
    /// → diagnose again; misfit, q, E, ν, c and φ at every step over several packings.
    Walk(crate::cli::lab::WalkArgs),
    /// Fit micro-parameters (and effect parameters) to measurements; writes the calibrated model.
    Calibrate(crate::cli::lab::CalibrateArgs),
    /// Calibrate any numeric parameters (CMA-ES, several packings, cached and resumable) to the
    /// targets of a plan file: measured or published values, also "the model at parameter X".
    Fit(crate::cli::fit::FitArgs),
    /// Print a model's compare/calibrate history and plot its error across versions.
    History(crate::cli::lab::HistoryArgs),
    /// Write synthetic measurements from a model (its curves plus Gaussian noise), e.g. to check
    /// that `diagnose` finds an effect hidden in them.
    Synthesize(crate::cli::lab::SynthesizeArgs),
    /// Run one task file of a job array (what `--executor slurm` submits).
    #[command(hide = true)]
    Worker {
        /// Task file (JSON).
        task: PathBuf,
    },
}

/// Parse the command line, run the command, and turn its outcome into the exit code (130 after
/// an interruption).
pub fn main() -> std::process::ExitCode {
    install_interrupt_handler();
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if crate::lab::interrupt::requested() => {
            eprintln!("rockdem: {e:#}");
            std::process::ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("Error: {e:?}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// SIGINT, SIGTERM and SIGHUP ask the running work to stop at its next check (a running study
/// writes a checkpoint of each test first); a second signal ends the process at once.
fn install_interrupt_handler() {
    let result = ctrlc::set_handler(|| {
        if crate::lab::interrupt::requested() {
            eprintln!("\nrockdem: second interrupt, stopping now");
            std::process::exit(130);
        }
        eprintln!(
            "\nrockdem: interrupted; stopping at the next checkpoint (interrupt again to quit at once)"
        );
        crate::lab::interrupt::request();
    });
    if let Err(e) = result {
        eprintln!(
            "rockdem: cannot install the interrupt handler ({e}); Ctrl-C ends the run without a checkpoint"
        );
    }
}

/// `ROCKDEM_SIMD` (`avx512`, `avx2` or `portable`), if set, fixes the SIMD path that every
/// simulation of this process runs for `auto`; results are the same bits on every path.
fn apply_simd_choice() -> Result<()> {
    use crate::engine::contact_batch::BatchLanes;
    let Ok(v) = std::env::var("ROCKDEM_SIMD") else {
        return Ok(());
    };
    let names: Vec<&str> = BatchLanes::ALL.iter().map(|l| l.name()).collect();
    let lanes = BatchLanes::ALL
        .into_iter()
        .find(|l| l.name() == v)
        .with_context(|| format!("ROCKDEM_SIMD=`{v}`: one of {}", names.join(", ")))?;
    BatchLanes::prefer(lanes).map_err(|e| anyhow::anyhow!("ROCKDEM_SIMD={v}: {e}"))
}

fn dispatch(cli: Cli) -> Result<()> {
    apply_simd_choice()?;
    match cli.command {
        Command::Run {
            config,
            out,
            overwrite,
            resume,
            scale,
            threads,
            quiet,
        } => run_command(config, out, (overwrite, resume), scale, threads, quiet),
        Command::Worker { task } => Ok(crate::exec::task::run_task_file(&task)?),
        Command::Sweep {
            config,
            jobs,
            out,
            executor,
        } => sweep_command(&config, jobs, out, &executor),
        Command::Gather { manifest } => print_gathered(&manifest),
        Command::DefaultConfig => {
            print!("{}", crate::lab::study::DEFAULT_CONFIG);
            Ok(())
        }
        Command::Bench(args) => crate::cli::bench::run(&args),
        Command::Reproduce(args) => crate::cli::reproduce::run(&args),
        Command::Deck(args) => crate::cli::deck::run(&args),
        Command::Crossval(args) => crate::cli::crossval::run(&args),
        Command::Compare(args) => crate::cli::lab::compare_command(&args),
        Command::Diagnose(args) => crate::cli::lab::diagnose_command(&args),
        Command::Walk(args) => crate::cli::lab::walk_command(&args),
        Command::Calibrate(args) => crate::cli::lab::calibrate_command(&args),
        Command::Fit(args) => crate::cli::fit::fit_command(&args),
        Command::History(args) => crate::cli::lab::history_command(&args),
        Command::Synthesize(args) => crate::cli::lab::synthesize_command(&args),
    }
}

/// `rockdem run`: one study, with its progress on standard error and its report on standard
/// output.
fn run_command(
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    (overwrite, resume): (bool, bool),
    scale: Option<f64>,
    threads: Option<usize>,
    quiet: bool,
) -> Result<()> {
    let mut cfg = match &config {
        Some(p) => RunConfig::read(p).with_context(|| format!("reading {}", p.display()))?,
        None => RunConfig::embedded_default(),
    };
    crate::cli::lab::refuse_scale_of_loaded_specimen(scale, &cfg)?;
    if let Some(s) = scale {
        cfg.specimen.scale = s;
    }
    if let Some(t) = threads {
        cfg.engine.threads = t;
    }
    let out = out.unwrap_or_else(|| PathBuf::from("results").join(&cfg.name));
    let display = crate::progress::StudyDisplay::new(quiet);
    let res = run_study(&cfg, &out, overwrite, resume, &display);
    display.finish();
    let res = res.map_err(|e| {
        let anyhow_err = anyhow::Error::from(e);
        if crate::lab::interrupt::requested() {
            let cmd = match &config {
                Some(p) => format!(
                    "rockdem run {} --out {} --resume",
                    p.display(),
                    out.display()
                ),
                None => format!("rockdem run --out {} --resume", out.display()),
            };
            anyhow_err.context(format!("resume with: {cmd}"))
        } else {
            anyhow_err
        }
    })?;
    if !quiet {
        println!("{}", format_report(&res.summary));
        println!("results in {}", res.out_dir.display());
    }
    Ok(())
}

/// `rockdem sweep`: run a sweep here or on the executor, or write it out as job files.
fn sweep_command(
    config: &std::path::Path,
    jobs: Option<PathBuf>,
    out: Option<PathBuf>,
    executor: &crate::cli::executor::ExecutorArgs,
) -> Result<()> {
    let text =
        std::fs::read_to_string(config).with_context(|| format!("reading {}", config.display()))?;
    let origin = config.display().to_string();
    let (base, spec) = crate::lab::sweep::parse(&text, &origin)?;
    let list = crate::lab::sweep::expand(&base, &spec, &origin)?;
    match jobs {
        Some(_) if executor.kind() != crate::exec::ExecutorKind::Local => {
            anyhow::bail!(
                "--jobs writes job files for you to submit; --executor slurm submits \
                 them itself: give one of the two"
            )
        }
        Some(dir) => {
            let m = crate::lab::sweep::write_jobs(&dir, &spec, &list)?;
            println!(
                "wrote {} job files and {}",
                m.jobs.len(),
                dir.join("manifest.json").display()
            );
            println!(
                "run each with: rockdem run {}/job_NNN.toml --out {}/results/job_NNN",
                dir.display(),
                dir.display()
            );
            println!(
                "then: rockdem gather {}",
                dir.join("manifest.json").display()
            );
        }
        None => {
            let name = list
                .first()
                .map(|j| j.config.name.clone())
                .unwrap_or_default();
            let dir = out.unwrap_or_else(|| PathBuf::from("results").join(format!("{name}-sweep")));
            let exec = executor.build(&dir)?;
            let m = crate::lab::sweep::write_jobs(&dir, &spec, &list)?;
            let studies: Vec<(PathBuf, PathBuf)> = m
                .jobs
                .iter()
                .map(|j| (dir.join(&j.config), dir.join(&j.results)))
                .collect();
            if let Some(failed) = exec.run_studies(&studies)? {
                if !failed.is_empty() {
                    anyhow::bail!(
                        "{} of {} sweep run(s) failed twice:\n{}",
                        failed.len(),
                        studies.len(),
                        failed.join("\n")
                    );
                }
                return print_gathered(&dir.join("manifest.json"));
            }
            for (j, job) in m.jobs.iter().zip(&list) {
                eprintln!(
                    "sweep {} = {} ({} of {})",
                    spec.parameter,
                    job.value,
                    j.index + 1,
                    list.len()
                );
                run_study(
                    &job.config,
                    &dir.join(&j.results),
                    true,
                    false,
                    &crate::progress::StudyDisplay::new(true),
                )?;
            }
            print_gathered(&dir.join("manifest.json"))?;
        }
    }
    Ok(())
}

fn print_gathered(manifest: &std::path::Path) -> Result<()> {
    let (m, rows) = crate::lab::sweep::gather(manifest)?;
    println!(
        "{:>12} {:>8} {:>12} {:>10} {:>9} {:>8} {:>8}",
        m.sweep.parameter.rsplit('.').next().unwrap_or(""),
        "σ3 MPa",
        "q_peak MPa",
        "ε_peak %",
        "E50 GPa",
        "ν",
        "tens.fr"
    );
    for (value, summary) in rows {
        match summary {
            None => println!("{value:>12} (no results yet)"),
            Some(s) => {
                for t in s["tests"].as_array().into_iter().flatten() {
                    let f = |k: &str| t[k].as_f64().unwrap_or(f64::NAN);
                    println!(
                        "{value:>12} {:>8.2} {:>12.2} {:>10.3} {:>9.2} {:>8.3} {:>8.3}",
                        f("confining_mpa"),
                        f("peak_deviatoric_stress_mpa"),
                        100.0 * f("axial_strain_at_peak"),
                        f("youngs_modulus_gpa"),
                        f("poisson_ratio"),
                        f("tensile_crack_fraction")
                    );
                }
            }
        }
    }
    Ok(())
}

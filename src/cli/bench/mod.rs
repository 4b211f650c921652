//! `rockdem bench`: engine timing on a specimen file (µs per particle-step and per-stage times).
//!
//! Two set-ups on the same packing, both an axial compression between two rigid platens inside a
//! rigid cylindrical sleeve (the speed yardstick of YADE and LIGGGHTS):
//! - **bonded** (default): every pair with centre distance below 1.2·(R1+R2) gets a parallel bond
//!   (YADE JCFpm's `interactionDetectionFactor = 1.2` rule); E* = Ē* = 10 GPa, κ* = κ̄* = 1, strong
//!   bonds (nothing breaks while timing);
//! - **unbonded**: no bonds; the specimen is first pre-compressed (untimed) by stress servos on the
//!   top platen and on the sleeve until the mean coordination reaches the target (≈ 4, as the
//!   yardstick runs had 3.6–4.2), then the sleeve is frozen and the platen loads axially. The
//!   servo stress starts at 0.05 MPa and is raised by 1.5× whenever the coordination has levelled
//!   off and the walls hold it (or have failed to for 2,000 steps), so the packing is near
//!   equilibrium at the target.
//!
//! Every repeat builds a fresh [`Simulation`](crate::engine::Simulation), runs `warmup` untimed
//! steps, then times `steps` steps; the reported figure is the median over repeats (lower median
//! for an even count). After the first repeat of each thread count the bit patterns of all particle
//! positions and velocities are hashed: the engine promises bit-identical results for any number of
//! threads, and a mismatch makes the command fail after printing its report.
//!
//! | module | what it holds |
//! |---|---|
//! | `setup` | material, walls and the unbonded pre-compression |
//! | `timing` | timed repeats, stage timers, state hash, CPU and memory figures |
//! | `report` | the report types (`--json`), their figures and the printed tables |

mod report;
mod setup;
mod timing;

pub use report::{BenchReport, PrecompressionReport, RunReport, StageTime, Stages};

use crate::engine::contact_batch::ContactKernel;
use crate::lab::config::EngineConfig;
use crate::lab::specimen::Spheres;
use anyhow::{Context, Result, bail};
use report::{BenchContext, print_report};
use serde::Serialize;
use setup::{Geometry, Setup, bench_material, precompress};
use std::path::{Path, PathBuf};
use timing::vm_rss_bytes;

/// Arguments of `rockdem bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Specimen CSV file (header `x,y,z,radius`, metres). Default: the 9,551-sphere
    /// 25 mm × 50 mm cylinder packing `benches/data/gpm-9551.csv` shipped with the crate.
    #[arg(long, value_name = "FILE")]
    pub specimen: Option<PathBuf>,
    /// Bond every pair closer than 1.2·(R1+R2) with strong parallel bonds (the default).
    #[arg(long, conflicts_with = "unbonded")]
    pub bonded: bool,
    /// No bonds: granular specimen, confined and pre-compressed (untimed) to the target coordination.
    #[arg(long)]
    pub unbonded: bool,
    /// Timed steps per repeat.
    #[arg(long, default_value_t = 3000, value_name = "N", value_parser = crate::cli::args::at_least_one)]
    pub steps: u64,
    /// Untimed steps before the timed ones (after pre-compression in `--unbonded` mode).
    #[arg(long, default_value_t = 200, value_name = "N")]
    pub warmup: u64,
    /// Thread counts to time, e.g. `--threads 1 2` (0 = all cores).
    #[arg(long, num_args = 1.., default_values_t = [1usize, 2], value_name = "T")]
    pub threads: Vec<usize>,
    /// Repeats per thread count (each on a freshly built simulation); the median is reported.
    #[arg(long, default_value_t = 3, value_name = "K", value_parser = crate::cli::args::at_least_one_usize)]
    pub repeats: usize,
    /// Print one JSON object on standard output instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Axial strain rate of the loading platen [1/s] (0.1/s × 50 mm = 5 mm/s, as YADE's anchor).
    #[arg(long, default_value_t = 0.1, value_name = "RATE_PER_S", value_parser = crate::cli::args::rate)]
    pub strain_rate: f64,
    /// `--unbonded`: mean coordination (2 × touching contacts / particles) to pre-compress to.
    #[arg(long, default_value_t = 4.0, value_name = "Z", value_parser = crate::cli::args::coordination)]
    pub target_coordination: f64,
    /// Verlet skin as a fraction of the mean radius (`engine.verlet_skin_fraction`; default: the
    /// engine default). A thinner skin means fewer contact candidates and more list rebuilds.
    #[arg(long, value_name = "F", value_parser = crate::cli::args::skin_fraction)]
    pub skin_fraction: Option<f64>,
    /// Implementation of the contact and bond stages and of the integrate stage's particle
    /// update: `auto` (eight-pair batches for the linear contact law and the parallel bond, in the
    /// SIMD lanes that a short probe finds fastest on this CPU), `per_pair`, `portable`
    /// (eight-pair batches without explicit SIMD instructions; particles updated one at a time),
    /// `avx2` or `avx512` (batches and the particle update in those registers). All give
    /// bit-identical results (the report's state hashes show it); this option exists to time them.
    #[arg(long, default_value = "auto", value_parser = str::parse::<ContactKernel>, value_name = "KERNEL")]
    pub contact_kernel: ContactKernel,
}

impl BenchArgs {
    fn skin_fraction(&self) -> f64 {
        self.skin_fraction
            .unwrap_or(EngineConfig::default().verlet_skin_fraction)
    }
}

/// Benchmark mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Parallel bonds on all pairs closer than 1.2·(R1+R2).
    Bonded,
    /// No bonds, confined and pre-compressed.
    Unbonded,
}

/// Run the benchmark.
pub fn run(args: &BenchArgs) -> Result<()> {
    check_args(args)?;
    let threads = resolve_threads(&args.threads)?;
    let mode = if args.unbonded {
        Mode::Unbonded
    } else {
        Mode::Bonded
    };
    let (path, spheres, r_min) = read_specimen(args)?;
    let n = spheres.len();

    let material = bench_material(mode)?;
    let geo = Geometry::of(&spheres);
    let platen_speed = args.strain_rate * geo.height();
    let max_threads = *threads.iter().max().expect("non-empty");

    let rss0 = vm_rss_bytes();
    let mut rss_per_particle = None;
    let (setup, precompression) = match mode {
        Mode::Bonded => (
            Setup::bonded(spheres, material, &geo, platen_speed, args),
            None,
        ),
        Mode::Unbonded => {
            let (setup, pre, rss) = precompress(
                spheres,
                material,
                &geo,
                platen_speed,
                args,
                max_threads,
                rss0,
            )?;
            rss_per_particle = rss;
            (setup, Some(pre))
        }
    };

    let timed = timing::time_repeats(
        &setup,
        &threads,
        args,
        mode,
        platen_speed,
        r_min,
        rss0,
        &mut rss_per_particle,
    )?;
    let cx = BenchContext {
        specimen: path.display().to_string(),
        mode,
        particles: n,
        threads,
        platen_speed,
        r_min,
    };
    let report = report::bench_report(&cx, args, &timed, rss_per_particle, precompression);
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).context("serialising the report")?
        );
    } else {
        print_report(&report);
    }
    if !report.deterministic {
        let list: Vec<String> = report
            .runs
            .iter()
            .map(|r| format!("{} thread(s): {}", r.threads, r.state_hash))
            .collect();
        eprintln!("!!!!!!!! DETERMINISM FAILURE: states differ between thread counts !!!!!!!!");
        bail!(
            "thread counts gave different states (the engine must be bit-identical for any thread count): {}",
            list.join(", ")
        );
    }
    Ok(())
}

/// Reject steps or repeats of 0 and a negative or non-finite strain rate.
fn check_args(args: &BenchArgs) -> Result<()> {
    if args.steps == 0 {
        bail!("--steps must be at least 1");
    }
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if !(args.strain_rate.is_finite() && args.strain_rate >= 0.0) {
        bail!(
            "--strain-rate must be a finite number >= 0 (1/s), got {}",
            args.strain_rate
        );
    }
    Ok(())
}

/// The specimen file (default: the shipped packing), its spheres sorted spatially, and the
/// smallest radius [m].
fn read_specimen(args: &BenchArgs) -> Result<(PathBuf, Spheres, f64)> {
    let path = args
        .specimen
        .clone()
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/data/gpm-9551.csv"));
    let mut spheres = Spheres::read_csv(&path)
        .with_context(|| format!("reading the bench specimen {}", path.display()))?;
    if spheres.len() < 2 {
        bail!(
            "specimen {} has {} sphere(s); the bench needs at least 2",
            path.display(),
            spheres.len()
        );
    }
    let r_max = spheres.radii.iter().cloned().fold(0.0, f64::max);
    let r_min = spheres.radii.iter().cloned().fold(f64::INFINITY, f64::min);
    spheres.sort_spatially(2.0 * r_max);
    Ok((path, spheres, r_min))
}

fn resolve_threads(given: &[usize]) -> Result<Vec<usize>> {
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let mut out = Vec::new();
    for &t in given {
        let t = if t == 0 { cores } else { t };
        if t > 1024 {
            bail!("--threads {t}: at most 1024 threads");
        }
        if !out.contains(&t) {
            out.push(t);
        }
    }
    if out.is_empty() {
        bail!("--threads needs at least one thread count");
    }
    Ok(out)
}

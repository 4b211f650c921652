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
//! Every repeat builds a fresh [`Simulation`], runs `warmup` untimed steps, then times `steps`
//! steps; the reported figure is the median over repeats (lower median for an even count). After
//! the first repeat of each thread count the bit patterns of all particle positions and velocities
//! are hashed: the engine promises bit-identical results for any number of threads, and a mismatch
//! makes the command fail after printing its report.

use crate::engine::contact_batch::ContactKernel;
use crate::engine::step::BondRule;
use crate::engine::walls::{Wall, WallArea, WallMotion, WallShape};
use crate::engine::{Simulation, SimulationBuilder, StageTimers, V3};
use crate::lab::config::{EngineConfig, Material, MaterialConfig};
use crate::lab::specimen::Spheres;
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    /// update: `auto` (eight-pair batches for the linear contact law and the parallel bond, in
    /// AVX-512 registers when the CPU has them, and eight particles at a time in the update with
    /// AVX-512), `per_pair`, `portable` (eight-pair batches without explicit SIMD instructions;
    /// both update particles one at a time) or `avx512`. All give bit-identical results (the
    /// report's state hashes show it); this option exists to time them.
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

/// Time spent in one pipeline stage during the timed steps of a run.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StageTime {
    /// Seconds over the timed steps.
    pub seconds: f64,
    /// µs per particle-step.
    pub us_per_particle_step: f64,
    /// Fraction of the wall time of the timed steps [-].
    pub share: f64,
}

/// Per-stage times of the timed steps (from [`Simulation::timers`]).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Stages {
    /// Neighbour search and store rebuilds.
    pub neighbor_search: StageTime,
    /// Contact law, with each block's in-block force sums.
    pub contacts: StageTime,
    /// Bond law, with each block's in-block force sums.
    pub bonds: StageTime,
    /// Particle–wall contacts.
    pub walls: StageTime,
    /// Cross-block force records added per particle, damping, integration and wall motion.
    pub integrate: StageTime,
    /// Wall time not covered by the stage timers (step loop, thread-pool entry).
    pub other: StageTime,
    /// Neighbour-list rebuilds during the timed steps.
    pub rebuilds: u64,
}

/// Result for one thread count (the median repeat).
#[derive(Debug, Clone, Serialize)]
pub struct RunReport {
    /// Worker threads.
    pub threads: usize,
    /// Timed steps.
    pub steps: u64,
    /// Particles.
    pub particles: usize,
    /// Intact bonds at the end of the timed steps.
    pub bonds: usize,
    /// Bonds ÷ particles (YADE's `bonds_per_particle` is twice this: bonded partners per particle).
    pub bonds_per_particle: f64,
    /// Touching particle–particle contacts ÷ particles, at the end of the timed steps.
    pub contacts_per_particle: f64,
    /// Mean coordination 2 × touching contacts ÷ particles (bonds not counted) [-].
    pub coordination: f64,
    /// Contact candidates (Verlet pairs) ÷ particles.
    pub candidates_per_particle: f64,
    /// Fraction of contact candidates whose particles lie in different accumulation blocks
    /// (their forces go through per-slot records, `crate::engine::blocks`) [-].
    pub cross_block_candidates: f64,
    /// Fraction of bonds whose particles lie in different accumulation blocks [-].
    pub cross_block_bonds: f64,
    /// Time step [s].
    pub dt_s: f64,
    /// Wall time of the timed steps of the median repeat [s].
    pub wall_s: f64,
    /// Median µs per particle-step.
    pub us_per_particle_step: f64,
    /// µs per particle-step of every repeat, in run order.
    pub repeats_us_per_particle_step: Vec<f64>,
    /// Particle-steps per second (median repeat).
    pub particle_steps_per_second: f64,
    /// Per-stage times of the median repeat.
    pub stages: Stages,
    /// On-CPU time of all threads during the timed steps of the median repeat [s] (idle rayon
    /// workers spin, so this can exceed the useful work).
    pub cpu_s: Option<f64>,
    /// Time threads were runnable but waiting for a core during the timed steps of the median
    /// repeat, ÷ (wall time × threads) [-]: the share stolen by other processes on a shared machine.
    pub runqueue_wait_share: Option<f64>,
    /// FNV-1a hash of the bit patterns of positions, velocities and spins after the first repeat.
    pub state_hash: String,
}

/// What the unbonded pre-compression did.
#[derive(Debug, Clone, Serialize)]
pub struct PrecompressionReport {
    /// Steps run.
    pub steps: u64,
    /// Wall time [s] (not part of any timing).
    pub wall_s: f64,
    /// Final servo target stress [Pa].
    pub target_stress_pa: f64,
    /// Top platen stress at the end [Pa].
    pub top_stress_pa: f64,
    /// Sleeve stress at the end [Pa].
    pub sleeve_stress_pa: f64,
    /// Coordination reached [-].
    pub coordination: f64,
    /// True when the target coordination was reached.
    pub reached_target: bool,
    /// Axial strain applied [-].
    pub axial_strain: f64,
    /// Sleeve radius at the end [m].
    pub sleeve_radius_m: f64,
}

/// The whole benchmark report (the `--json` object).
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Specimen file.
    pub specimen: String,
    /// Bonded or unbonded.
    pub mode: Mode,
    /// Particles.
    pub particles: usize,
    /// Intact bonds (first run).
    pub bonds: usize,
    /// Bonds ÷ particles (first run).
    pub bonds_per_particle: f64,
    /// Touching contacts ÷ particles (first run, end of the timed steps).
    pub contacts_per_particle: f64,
    /// Mean coordination 2 × touching contacts ÷ particles (first run) [-].
    pub coordination: f64,
    /// Threads of the first run (see `runs` for all).
    pub threads: usize,
    /// Timed steps per repeat.
    pub steps: u64,
    /// Untimed warm-up steps per repeat.
    pub warmup: u64,
    /// Repeats per thread count.
    pub repeats: usize,
    /// Time step [s].
    pub dt_s: f64,
    /// Verlet skin ÷ mean radius [-].
    pub skin_fraction: f64,
    /// Contact-stage implementation that ran: `avx512`, `portable` or `per_pair`.
    pub contact_kernel: &'static str,
    /// Loading platen speed [m/s].
    pub platen_speed_m_s: f64,
    /// Platen displacement per step ÷ smallest radius [-] (must stay below 0.5).
    pub platen_step_over_min_radius: f64,
    /// Median µs per particle-step of the first run.
    pub us_per_particle_step: f64,
    /// Per-stage times of the first run.
    pub stages: Stages,
    /// One entry per thread count, in the order given.
    pub runs: Vec<RunReport>,
    /// µs/particle-step with 1 thread ÷ with the largest thread count (absent without both).
    pub speedup: Option<f64>,
    /// True when every thread count gave bit-identical states.
    pub deterministic: bool,
    /// Resident memory added by building the first simulation, per particle [bytes].
    pub rss_bytes_per_particle: Option<f64>,
    /// Pre-compression (unbonded mode).
    pub precompression: Option<PrecompressionReport>,
}

/// Everything needed to build a fresh simulation for one repeat.
struct Setup {
    positions: Vec<V3>,
    radii: Vec<f64>,
    material: Material,
    walls: Vec<Wall>,
    bond_rule: BondRule,
    skin_fraction: f64,
    contact_kernel: ContactKernel,
}

impl Setup {
    fn build(&self, threads: usize) -> Result<Simulation> {
        let params = EngineConfig {
            threads,
            verlet_skin_fraction: self.skin_fraction,
            ..EngineConfig::default()
        }
        .validate()
        .context("engine parameters")?;
        SimulationBuilder::new(
            self.material,
            params,
            self.positions.clone(),
            self.radii.clone(),
        )
        .walls(self.walls.clone())
        .bonds(self.bond_rule.clone())
        .build()
        .with_context(|| format!("building the simulation with {threads} thread(s)"))
        .and_then(|mut sim| {
            sim.set_contact_kernel(self.contact_kernel)
                .context("--contact-kernel")?;
            Ok(sim)
        })
    }
}

/// Run the benchmark.
pub fn run(args: &BenchArgs) -> Result<()> {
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
    let threads = resolve_threads(&args.threads)?;
    let mode = if args.unbonded {
        Mode::Unbonded
    } else {
        Mode::Bonded
    };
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
    let n = spheres.len();

    let material = bench_material(mode)?;
    let geo = Geometry::of(&spheres);
    let platen_speed = args.strain_rate * geo.height();
    let max_threads = *threads.iter().max().expect("non-empty");

    let rss0 = vm_rss_bytes();
    let mut rss_per_particle = None;
    let (setup, precompression) = match mode {
        Mode::Bonded => {
            let setup = Setup {
                positions: spheres.positions,
                radii: spheres.radii,
                material,
                walls: geo.walls(platen_speed, None),
                bond_rule: BondRule::DistanceFactor(1.2),
                skin_fraction: args.skin_fraction(),
                contact_kernel: args.contact_kernel,
            };
            (setup, None)
        }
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

    let mut times: Vec<Vec<(f64, Measurement)>> = vec![Vec::new(); threads.len()];
    let mut hashes: Vec<u64> = vec![0; threads.len()];
    let mut dt = 0.0;
    let mut kernel_in_use = "";
    for rep in 0..args.repeats {
        // Interleave thread counts so slow drifts of the shared machine hit all of them alike.
        for (ti, &t) in threads.iter().enumerate() {
            let mut sim = setup.build(t)?;
            if rss_per_particle.is_none() && rss0.is_some() {
                rss_per_particle = vm_rss_bytes()
                    .zip(rss0)
                    .map(|(a, b)| (a as f64 - b as f64) / n as f64);
            }
            dt = sim.dt;
            kernel_in_use = sim.contact_kernel_in_use();
            let step_frac = platen_speed * sim.dt / r_min;
            if step_frac >= 0.5 {
                bail!(
                    "the platen would move {step_frac:.3} of the smallest radius per step (limit 0.5); \
                     lower --strain-rate (now {} 1/s)",
                    args.strain_rate
                );
            }
            eprintln!(
                "bench: {mode:?}, {t} thread(s), repeat {}/{}: {} warm-up + {} timed steps",
                rep + 1,
                args.repeats,
                args.warmup,
                args.steps
            );
            let m = measure(&mut sim, args.warmup, args.steps)
                .with_context(|| format!("bench run with {t} thread(s), repeat {}", rep + 1))?;
            if rep == 0 {
                hashes[ti] = state_hash(&sim);
            }
            times[ti].push((m.wall_s, m));
        }
    }
    let runs: Vec<RunReport> = threads
        .iter()
        .enumerate()
        .map(|(ti, &t)| summarize(t, n, args.steps, dt, &times[ti], hashes[ti]))
        .collect();
    let deterministic = hashes.iter().all(|&h| h == hashes[0]);
    let one = runs.iter().find(|r| r.threads == 1);
    let most = runs.iter().max_by_key(|r| r.threads).expect("non-empty");
    let speedup = match one {
        Some(o) if most.threads > 1 => Some(o.us_per_particle_step / most.us_per_particle_step),
        _ => None,
    };
    let first = &runs[0];
    let report = BenchReport {
        specimen: path.display().to_string(),
        mode,
        particles: n,
        bonds: first.bonds,
        bonds_per_particle: first.bonds_per_particle,
        contacts_per_particle: first.contacts_per_particle,
        coordination: first.coordination,
        threads: first.threads,
        steps: args.steps,
        warmup: args.warmup,
        repeats: args.repeats,
        dt_s: dt,
        skin_fraction: args.skin_fraction(),
        contact_kernel: kernel_in_use,
        platen_speed_m_s: platen_speed,
        platen_step_over_min_radius: platen_speed * dt / r_min,
        us_per_particle_step: first.us_per_particle_step,
        stages: first.stages,
        speedup,
        deterministic,
        rss_bytes_per_particle: rss_per_particle,
        precompression,
        runs,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).context("serialising the report")?
        );
    } else {
        print_report(&report);
    }
    if !deterministic {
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

/// The bench material: defaults with E* = Ē* = 10 GPa, κ* = κ̄* = 1 and (bonded) strong bonds.
fn bench_material(mode: Mode) -> Result<Material> {
    let mut m = MaterialConfig {
        contact_modulus_gpa: 10.0,
        bond_modulus_gpa: 10.0,
        contact_stiffness_ratio: 1.0,
        bond_stiffness_ratio: 1.0,
        ..MaterialConfig::default()
    };
    if mode == Mode::Bonded {
        m.bond_tensile_strength_mpa = 1e3;
        m.bond_cohesion_mpa = 1e3;
    }
    m.validate().context("bench material")
}

/// Bounding geometry of the packing: platens and sleeve.
struct Geometry {
    z_bottom: f64,
    z_top: f64,
    center: (f64, f64),
    radius: f64,
}

impl Geometry {
    fn of(s: &Spheres) -> Self {
        let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut xlo, mut xhi, mut ylo, mut yhi) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (p, &r) in s.positions.iter().zip(&s.radii) {
            zlo = zlo.min(p[2] - r);
            zhi = zhi.max(p[2] + r);
            xlo = xlo.min(p[0] - r);
            xhi = xhi.max(p[0] + r);
            ylo = ylo.min(p[1] - r);
            yhi = yhi.max(p[1] + r);
        }
        // Axis through the middle of the x–y extent (x = y = 0 for the shipped packing).
        let center = (0.5 * (xlo + xhi), 0.5 * (ylo + yhi));
        let radius = s
            .positions
            .iter()
            .zip(&s.radii)
            .map(|(p, &r)| ((p[0] - center.0).powi(2) + (p[1] - center.1).powi(2)).sqrt() + r)
            .fold(0.0, f64::max);
        Self {
            z_bottom: zlo,
            z_top: zhi,
            center,
            radius,
        }
    }

    fn height(&self) -> f64 {
        self.z_top - self.z_bottom
    }

    /// Bottom platen fixed, top platen moving down at `speed`, sleeve fixed (indices 0, 1, 2).
    /// `servo`: instead, top platen and sleeve are stress servos with these settings.
    fn walls(&self, speed: f64, servo: Option<WallMotion>) -> Vec<Wall> {
        let bottom = Wall::new(
            "bottom",
            WallShape::Plane {
                point: V3::new(0.0, 0.0, self.z_bottom),
                normal: V3::z(),
            },
        )
        .with_area(WallArea::CylinderSection(2));
        let top = Wall::new(
            "top",
            WallShape::Plane {
                point: V3::new(0.0, 0.0, self.z_top),
                normal: -V3::z(),
            },
        )
        .with_area(WallArea::CylinderSection(2))
        .with_motion(servo.unwrap_or(WallMotion::Velocity(V3::new(0.0, 0.0, -speed))));
        let sleeve = Wall::new(
            "sleeve",
            WallShape::Cylinder {
                center_x: self.center.0,
                center_y: self.center.1,
                radius: self.radius,
            },
        )
        .with_area(WallArea::CylinderLateral { bottom: 0, top: 1 })
        .with_motion(servo.unwrap_or(WallMotion::Fixed));
        vec![bottom, top, sleeve]
    }
}

fn coordination(sim: &Simulation) -> f64 {
    2.0 * sim.contacts.touching() as f64 / sim.particles.len() as f64
}

/// Unbonded mode: pre-compress with stress servos on the top platen and the sleeve, raising the
/// target stress until the coordination reaches `args.target_coordination`; return the set-up for
/// the timed runs (the compressed packing, top platen at its reached height moving down at
/// `speed`, sleeve frozen at its reached radius).
fn precompress(
    spheres: Spheres,
    material: Material,
    geo: &Geometry,
    speed: f64,
    args: &BenchArgs,
    threads: usize,
    rss0: Option<u64>,
) -> Result<(Setup, PrecompressionReport, Option<f64>)> {
    // The coordination is checked every CHUNK steps: on the yardstick packing it rises from 3.5
    // to 4 within about 250 steps of the first servo stress, so a coarser check overshoots a
    // target such as LIGGGHTS' 3.6 (the side-by-side script matches its coordination).
    const CHUNK: u64 = 25;
    // The servo stress is raised at most every SERVO_CHECK steps, when the coordination has risen
    // by less than 0.01 over them.
    const SERVO_CHECK: u64 = 250;
    const STALL_CHECKS: u32 = 8;
    const MAX_STEPS: u64 = 200_000;
    let n = spheres.len();
    let target_z = args.target_coordination;
    if !(target_z.is_finite() && target_z >= 0.0) {
        bail!("--target-coordination must be a finite number >= 0, got {target_z}");
    }
    let servo = |stress: f64| WallMotion::Servo {
        target_stress_pa: stress,
        relaxation: 0.5,
        max_speed_m_s: 0.5,
    };
    // Start low and raise the stress in steps of 1.5× (below), so that the packing is near
    // equilibrium when the coordination first reaches the target: started at 0.5 MPa, the
    // yardstick packing overshot to a timed coordination of 4.0 for any target from 3.6 to 4.
    let mut stress = 0.05e6;
    let pre = Setup {
        positions: spheres.positions,
        radii: spheres.radii,
        material,
        walls: geo.walls(speed, Some(servo(stress))),
        bond_rule: BondRule::None,
        // The packing must not depend on --skin-fraction (in automatic Δt mode the step is
        // re-estimated at each list rebuild), so pre-compression uses the default skin.
        skin_fraction: EngineConfig::default().verlet_skin_fraction,
        contact_kernel: ContactKernel::Auto,
    };
    let mut sim = pre.build(threads).context("pre-compression set-up")?;
    let rss = vm_rss_bytes()
        .zip(rss0)
        .map(|(a, b)| (a as f64 - b as f64) / n as f64);
    eprintln!(
        "bench: pre-compressing (untimed) with stress servos on the top platen and the sleeve to coordination {target_z}"
    );
    let t0 = Instant::now();
    let mut z_prev = coordination(&sim);
    let mut reached = false;
    let mut checks_at_level = 0;
    while sim.step_count < MAX_STEPS {
        sim.run(CHUNK).context("pre-compression")?;
        let z = coordination(&sim);
        if z >= target_z {
            reached = true;
            break;
        }
        if !sim.step_count.is_multiple_of(SERVO_CHECK) {
            continue;
        }
        // Raise the target once the coordination has levelled off and the walls hold it (or
        // have not managed to in STALL_CHECKS checks: a loose packing at a low stress).
        let top_ok = (sim.walls[1].stress() - stress).abs() < 0.1 * stress;
        let side_ok = (sim.walls[2].stress() - stress).abs() < 0.1 * stress;
        checks_at_level += 1;
        if z - z_prev < 0.01 && ((top_ok && side_ok) || checks_at_level >= STALL_CHECKS) {
            checks_at_level = 0;
            stress *= 1.5;
            for w in &mut sim.walls[1..] {
                w.motion = servo(stress);
            }
        }
        z_prev = z;
    }
    let z = coordination(&sim);
    let top_z = match sim.walls[1].shape {
        WallShape::Plane { point, .. } => point[2],
        _ => unreachable!("top platen is a plane"),
    };
    let sleeve_r = match sim.walls[2].shape {
        WallShape::Cylinder { radius, .. } => radius,
        _ => unreachable!("sleeve is a cylinder"),
    };
    let report = PrecompressionReport {
        steps: sim.step_count,
        wall_s: t0.elapsed().as_secs_f64(),
        target_stress_pa: stress,
        top_stress_pa: sim.walls[1].stress(),
        sleeve_stress_pa: sim.walls[2].stress(),
        coordination: z,
        reached_target: reached,
        axial_strain: (geo.z_top - top_z) / geo.height(),
        sleeve_radius_m: sleeve_r,
    };
    eprintln!(
        "bench: pre-compression: coordination {z:.2} after {} steps ({:.1} s), servo stress {:.2} MPa, axial strain {:.2e}",
        report.steps,
        report.wall_s,
        stress / 1e6,
        report.axial_strain
    );
    if !reached {
        eprintln!(
            "bench: warning: coordination {target_z} not reached in {MAX_STEPS} steps; timing at {z:.2}"
        );
    }
    let timed_geo = Geometry {
        z_bottom: geo.z_bottom,
        z_top: top_z,
        center: geo.center,
        radius: sleeve_r,
    };
    let setup = Setup {
        positions: sim.particles.position.clone(),
        radii: sim.particles.radius.clone(),
        material,
        walls: timed_geo.walls(speed, None),
        bond_rule: BondRule::None,
        skin_fraction: args.skin_fraction(),
        contact_kernel: args.contact_kernel,
    };
    Ok((setup, report, rss))
}

/// One timed repeat.
#[derive(Debug, Clone, Copy)]
struct Measurement {
    wall_s: f64,
    sched: Option<SchedTimes>,
    timers: StageTimers,
    bonds: usize,
    touching: usize,
    candidates: usize,
    cross_candidates: usize,
    cross_bonds: usize,
    all_bonds: usize,
}

fn measure(sim: &mut Simulation, warmup: u64, steps: u64) -> Result<Measurement> {
    sim.run(warmup).context("warm-up steps")?;
    let before = sim.timers;
    let sched0 = sched_times();
    let t0 = Instant::now();
    sim.run(steps).context("timed steps")?;
    let wall_s = t0.elapsed().as_secs_f64();
    let sched = sched_times().zip(sched0).map(|(a, b)| SchedTimes {
        on_cpu_s: a.on_cpu_s - b.on_cpu_s,
        runqueue_wait_s: a.runqueue_wait_s - b.runqueue_wait_s,
    });
    let after = sim.timers;
    let timers = StageTimers {
        neighbor_search_s: after.neighbor_search_s - before.neighbor_search_s,
        contacts_s: after.contacts_s - before.contacts_s,
        bonds_s: after.bonds_s - before.bonds_s,
        walls_s: after.walls_s - before.walls_s,
        integrate_s: after.integrate_s - before.integrate_s,
        steps: after.steps - before.steps,
        rebuilds: after.rebuilds - before.rebuilds,
    };
    if !sim.breaks.is_empty() {
        eprintln!(
            "bench: warning: {} bond(s) broke; the timing includes failure handling",
            sim.breaks.len()
        );
    }
    Ok(Measurement {
        wall_s,
        sched,
        timers,
        bonds: sim.bonds.intact(),
        touching: sim.contacts.touching(),
        candidates: sim.contacts.slots.len(),
        cross_candidates: sim.contacts.incidence.cross_slots(),
        cross_bonds: sim.bonds.incidence.cross_slots(),
        all_bonds: sim.bonds.bonds.len(),
    })
}

fn summarize(
    threads: usize,
    n: usize,
    steps: u64,
    dt: f64,
    reps: &[(f64, Measurement)],
    hash: u64,
) -> RunReport {
    let mut order: Vec<usize> = (0..reps.len()).collect();
    order.sort_by(|&a, &b| reps[a].0.total_cmp(&reps[b].0));
    let m = reps[order[(reps.len() - 1) / 2]].1;
    let ps = steps as f64 * n as f64;
    let us = |s: f64| s / ps * 1e6;
    let st = |s: f64| StageTime {
        seconds: s,
        us_per_particle_step: us(s),
        share: if m.wall_s > 0.0 { s / m.wall_s } else { 0.0 },
    };
    let t = &m.timers;
    let covered = t.neighbor_search_s + t.contacts_s + t.bonds_s + t.walls_s + t.integrate_s;
    RunReport {
        threads,
        steps,
        particles: n,
        bonds: m.bonds,
        bonds_per_particle: m.bonds as f64 / n as f64,
        contacts_per_particle: m.touching as f64 / n as f64,
        coordination: 2.0 * m.touching as f64 / n as f64,
        candidates_per_particle: m.candidates as f64 / n as f64,
        cross_block_candidates: m.cross_candidates as f64 / m.candidates.max(1) as f64,
        cross_block_bonds: m.cross_bonds as f64 / m.all_bonds.max(1) as f64,
        dt_s: dt,
        wall_s: m.wall_s,
        us_per_particle_step: us(m.wall_s),
        repeats_us_per_particle_step: reps.iter().map(|r| us(r.0)).collect(),
        particle_steps_per_second: ps / m.wall_s,
        stages: Stages {
            neighbor_search: st(t.neighbor_search_s),
            contacts: st(t.contacts_s),
            bonds: st(t.bonds_s),
            walls: st(t.walls_s),
            integrate: st(t.integrate_s),
            other: st((m.wall_s - covered).max(0.0)),
            rebuilds: t.rebuilds,
        },
        cpu_s: m.sched.map(|x| x.on_cpu_s),
        runqueue_wait_share: m
            .sched
            .map(|x| x.runqueue_wait_s / (m.wall_s * threads as f64)),
        state_hash: format!("{hash:016x}"),
    }
}

/// FNV-1a over the bit patterns of every position, velocity and angular velocity component.
fn state_hash(sim: &Simulation) -> u64 {
    let p = &sim.particles;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in p
        .position
        .iter()
        .chain(&p.velocity)
        .chain(&p.angular_velocity)
    {
        for c in v.iter() {
            for b in c.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    h
}

/// CPU time of all threads of this process, from /proc/self/task/*/schedstat (Linux).
#[derive(Debug, Clone, Copy)]
struct SchedTimes {
    on_cpu_s: f64,
    runqueue_wait_s: f64,
}

fn sched_times() -> Option<SchedTimes> {
    let mut t = SchedTimes {
        on_cpu_s: 0.0,
        runqueue_wait_s: 0.0,
    };
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let Ok(s) = std::fs::read_to_string(entry.ok()?.path().join("schedstat")) else {
            continue; // thread exited meanwhile
        };
        let mut f = s
            .split_whitespace()
            .map(|x| x.parse::<f64>().unwrap_or(0.0));
        t.on_cpu_s += f.next()? * 1e-9;
        t.runqueue_wait_s += f.next()? * 1e-9;
    }
    Some(t)
}

/// Resident set size of this process [bytes], from /proc/self/status (None elsewhere).
fn vm_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn rockdem_block_len(n: usize) -> usize {
    crate::engine::blocks::block_len(n)
}

fn print_report(r: &BenchReport) {
    println!("rockdem bench: {:?}, specimen {}", r.mode, r.specimen);
    println!(
        "  particles {}, bonds {} ({:.2} per particle), touching contacts {:.2} per particle, coordination {:.2}, contact candidates {:.2} per particle",
        r.particles,
        r.bonds,
        r.bonds_per_particle,
        r.contacts_per_particle,
        r.coordination,
        r.runs[0].candidates_per_particle
    );
    println!(
        "  accumulation blocks of {} particles: {:.1} % of candidates and {:.1} % of bonds cross into a later block",
        rockdem_block_len(r.particles),
        100.0 * r.runs[0].cross_block_candidates,
        100.0 * r.runs[0].cross_block_bonds
    );
    println!(
        "  dt {:.4e} s, platen {:.3e} m/s ({:.2e} of r_min per step), {} warm-up + {} timed steps, median of {} repeat(s), contact kernel {}",
        r.dt_s,
        r.platen_speed_m_s,
        r.platen_step_over_min_radius,
        r.warmup,
        r.steps,
        r.repeats,
        r.contact_kernel
    );
    if let Some(p) = &r.precompression {
        println!(
            "  pre-compression (untimed): {} steps, {:.1} s, servo {:.2} MPa (top {:.2}, sleeve {:.2} MPa), axial strain {:.2e}, coordination {:.2}{}",
            p.steps,
            p.wall_s,
            p.target_stress_pa / 1e6,
            p.top_stress_pa / 1e6,
            p.sleeve_stress_pa / 1e6,
            p.axial_strain,
            p.coordination,
            if p.reached_target {
                ""
            } else {
                " (target NOT reached)"
            }
        );
    }
    if let Some(m) = r.rss_bytes_per_particle {
        println!(
            "  resident memory of the built simulation: {:.0} bytes per particle",
            m
        );
    }
    println!();
    println!(
        "{:>7} {:>12} {:>22} {:>16} {:>10} {:>8} {:>10} {:>12}",
        "threads",
        "us/p-step",
        "repeats",
        "p-steps/s",
        "ms/step",
        "rebuilds",
        "stolen",
        "cpu-us/p-st"
    );
    for run in &r.runs {
        let reps: Vec<String> = run
            .repeats_us_per_particle_step
            .iter()
            .map(|x| format!("{x:.3}"))
            .collect();
        println!(
            "{:>7} {:>12.4} {:>22} {:>16.3e} {:>10.3} {:>8} {:>10} {:>12}",
            run.threads,
            run.us_per_particle_step,
            reps.join(" "),
            run.particle_steps_per_second,
            run.wall_s / run.steps as f64 * 1e3,
            run.stages.rebuilds,
            run.runqueue_wait_share
                .map(|x| format!("{:.1}%", 100.0 * x))
                .unwrap_or_else(|| "-".into()),
            run.cpu_s
                .map(|c| format!("{:.4}", c / (run.steps as f64 * run.particles as f64) * 1e6))
                .unwrap_or_else(|| "-".into())
        );
    }
    if r.runs
        .iter()
        .any(|x| x.runqueue_wait_share.unwrap_or(0.0) > 0.05)
    {
        println!(
            "(stolen = share of the time the bench threads waited for a core: other processes were running, timings are inflated;\n cpu-us/p-st = on-CPU time of all threads per particle-step, the less noisy figure for 1 thread)"
        );
    }
    println!();
    print!("{:<16}", "stage");
    for run in &r.runs {
        print!(" {:>20}", format!("{} thr: us/p-step %", run.threads));
    }
    println!();
    type Getter = fn(&Stages) -> StageTime;
    let rows: [(&str, Getter); 6] = [
        ("neighbor_search", |s| s.neighbor_search),
        ("contacts", |s| s.contacts),
        ("bonds", |s| s.bonds),
        ("walls", |s| s.walls),
        ("integrate", |s| s.integrate),
        ("other", |s| s.other),
    ];
    for (name, get) in rows {
        print!("{name:<16}");
        for run in &r.runs {
            let s = get(&run.stages);
            print!(
                " {:>13.4} {:>5.1}%",
                s.us_per_particle_step,
                100.0 * s.share
            );
        }
        println!();
    }
    println!();
    if let Some(s) = r.speedup {
        let most = r.runs.iter().map(|x| x.threads).max().unwrap_or(1);
        println!("speedup {most} threads vs 1: {s:.2}x");
    }
    if r.deterministic {
        println!(
            "determinism: all thread counts gave bit-identical states (hash {})",
            r.runs[0].state_hash
        );
    } else {
        println!("DETERMINISM FAILURE: thread counts gave DIFFERENT states:");
        for run in &r.runs {
            println!("  {} thread(s): {}", run.threads, run.state_hash);
        }
    }
}

//! The two bench set-ups on one packing: the material, the platens and sleeve around the packing,
//! and the unbonded mode's untimed pre-compression.
//!
//! - Material: defaults with E* = Ē* = 10 GPa, κ* = κ̄* = 1; bonded mode adds strong bonds
//!   (tensile strength and cohesion 1 GPa: nothing breaks while timing).
//! - Walls: platens at the packing's lowest and highest sphere surface, sleeve of radius
//!   max(ρ + R) [m] around the centre of the x–y extent; the top platen moves down at
//!   v = ε̇·H [m/s] (ε̇ the strain rate [1/s], H the platen distance [m]).
//! - Pre-compression (unbonded): stress servos on the top platen and the sleeve, target stress
//!   starting at 0.05 MPa and raised by 1.5× when the coordination Z = 2·(touching contacts)/N [-]
//!   has levelled off (rise < 0.01 over 250 steps) and both walls hold it within 10 %, or after 8
//!   such checks; it stops when Z reaches the target.

use super::report::PrecompressionReport;
use super::timing::vm_rss_bytes;
use super::{BenchArgs, Mode};
use crate::engine::contact_batch::ContactKernel;
use crate::engine::step::BondRule;
use crate::engine::walls::{Wall, WallArea, WallMotion, WallShape};
use crate::engine::{Simulation, SimulationBuilder, V3};
use crate::lab::config::{EngineConfig, Material, MaterialConfig};
use crate::lab::specimen::Spheres;
use anyhow::{Context, Result, bail};
use std::time::Instant;

/// Everything needed to build a fresh simulation for one repeat.
pub(super) struct Setup {
    pub(super) positions: Vec<V3>,
    pub(super) radii: Vec<f64>,
    pub(super) material: Material,
    pub(super) walls: Vec<Wall>,
    pub(super) bond_rule: BondRule,
    pub(super) skin_fraction: f64,
    pub(super) contact_kernel: ContactKernel,
}

impl Setup {
    /// Bonded mode: the packing as read, bonds on every pair closer than 1.2·(R1+R2), top platen
    /// moving down at `speed`, sleeve fixed.
    pub(super) fn bonded(
        spheres: Spheres,
        material: Material,
        geo: &Geometry,
        speed: f64,
        args: &BenchArgs,
    ) -> Self {
        Setup {
            positions: spheres.positions,
            radii: spheres.radii,
            material,
            walls: geo.walls(speed, None),
            bond_rule: BondRule::DistanceFactor(1.2),
            skin_fraction: args.skin_fraction(),
            contact_kernel: args.contact_kernel,
        }
    }

    pub(super) fn build(&self, threads: usize) -> Result<Simulation> {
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

/// The bench material: defaults with E* = Ē* = 10 GPa, κ* = κ̄* = 1 and (bonded) strong bonds.
pub(super) fn bench_material(mode: Mode) -> Result<Material> {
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
pub(super) struct Geometry {
    pub(super) z_bottom: f64,
    pub(super) z_top: f64,
    pub(super) center: (f64, f64),
    pub(super) radius: f64,
}

impl Geometry {
    pub(super) fn of(s: &Spheres) -> Self {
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

    pub(super) fn height(&self) -> f64 {
        self.z_top - self.z_bottom
    }

    /// Bottom platen fixed, top platen moving down at `speed`, sleeve fixed (indices 0, 1, 2).
    /// `servo`: instead, top platen and sleeve are stress servos with these settings.
    pub(super) fn walls(&self, speed: f64, servo: Option<WallMotion>) -> Vec<Wall> {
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
pub(super) fn precompress(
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

//! Lab-test protocols on a cylindrical specimen: triaxial compression (consolidate to σ3 with stress
//! servos on both platens and the sleeve, then constant-strain-rate axial loading with σ3 held by
//! the sleeve servo) and uniaxial compression (UCS: no lateral boundary, platens seated at a small
//! stress, then loaded).
//!
//! Walls: 0 = bottom platen (z = 0, normal +z), 1 = top platen (normal −z), 2 = sleeve (triaxial
//! only). Both platens move towards each other at ½·ε̇·H₀ each, so the specimen's mid-plane stays
//! fixed. Measurements (compression positive):
//! - axial strain ε_a = (H₀ − H)/H₀, H the platen distance, H₀ at the start of axial loading;
//! - lateral strain ε_l = −(R − R₀)/R₀, R the sleeve radius (triaxial), or for UCS the mean radial
//!   displacement of the particles of the outer shell (ρ > R₀ − 2R_max) divided by R₀;
//! - σ1 = mean normal stress of the two platens over π R²; σ3 = sleeve normal force / (2π R H);
//!   q = σ1 − σ3.
//!
//! Quasi-static evidence reported with each test: the mean unbalanced-force ratio (PFC) during
//! pre-peak loading and the inertial number I = ε̇·d̄·√(ρ/p) (GDR MiDi 2004), p = max(σ3, σ1/3).

use crate::engine::walls::{Wall, WallArea, WallMotion, WallShape};
use crate::engine::warm::WarmWorkers;
use crate::engine::{Simulation, SimulationBuilder, V3};
use crate::error::{Error, Result, check_range, invalid};
use crate::lab::config::{EngineParams, Material};
use crate::lab::curve::CurvePoint;
use crate::lab::cycles::{Cycles, Turn, UnloadReload};
use crate::lab::genesis::Specimen;
use serde::{Deserialize, Serialize};

/// Which test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TestKind {
    /// Conventional triaxial compression (σ2 = σ3 > 0).
    #[default]
    Triaxial,
    /// Unconfined (uniaxial) compression.
    Ucs,
}

/// Test protocol as written in a config file (`[test]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TestConfig {
    /// Test kind.
    pub kind: TestKind,
    /// Confining stresses σ3 [MPa], one test each (ignored for UCS). Paper: 3, 6, 9.
    pub confining_mpa: Vec<f64>,
    /// Axial strain rate ε̇ [1/s] (platen closing speed ε̇·H₀). Must be shown quasi-static: see
    /// "Loading rate" in docs/benchmarks.md.
    pub axial_strain_rate_per_s: f64,
    /// Stop at this axial strain [-].
    pub max_axial_strain: f64,
    /// Stop once q has fallen this fraction below its peak [-]…
    pub post_peak_drop: f64,
    /// …and stayed there over this much further axial strain (so a transient dip, e.g. a
    /// stick-slip event early in loading, does not end the test) [-].
    pub post_peak_window_strain: f64,
    /// Record a curve point every this much axial strain [-].
    pub record_every_strain: f64,
    /// Consolidation ends when every servo wall is within this relative error of its target [-].
    pub consolidation_tolerance: f64,
    /// …and the unbalanced force ratio is below this [-].
    pub consolidation_unbalanced_ratio: f64,
    /// Step budget for consolidation.
    pub consolidation_max_steps: u64,
    /// Servo relaxation factor α ∈ (0, 1].
    pub servo_relaxation: f64,
    /// Servo speed limit [m/s].
    pub servo_max_speed_m_s: f64,
    /// Platen seating stress for UCS [MPa].
    pub ucs_seating_stress_mpa: f64,
    /// Unload–reload cycles during loading ([`crate::lab::cycles`]); none when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unload_reload: Option<UnloadReload>,
}

impl Default for TestConfig {
    fn default() -> Self {
        Self {
            kind: TestKind::Triaxial,
            confining_mpa: vec![3.0, 6.0, 9.0],
            axial_strain_rate_per_s: 0.5,
            max_axial_strain: 0.03,
            post_peak_drop: 0.2,
            post_peak_window_strain: 0.002,
            record_every_strain: 5e-5,
            consolidation_tolerance: 0.01,
            consolidation_unbalanced_ratio: 0.01,
            consolidation_max_steps: 400_000,
            servo_relaxation: 0.2,
            servo_max_speed_m_s: 0.2,
            ucs_seating_stress_mpa: 0.1,
            unload_reload: None,
        }
    }
}

impl TestConfig {
    /// Check every range.
    pub fn validate(&self) -> Result<()> {
        if self.kind == TestKind::Triaxial {
            if self.confining_mpa.is_empty() {
                return Err(invalid(
                    "test.confining_mpa",
                    "[]",
                    "at least one confining stress, e.g. [3, 6, 9]",
                ));
            }
            for &s in &self.confining_mpa {
                check_range(
                    "test.confining_mpa",
                    s,
                    0.0,
                    false,
                    crate::lab::measured::MAX_CONFINING_MPA,
                    true,
                )?;
            }
        }
        check_range(
            "test.axial_strain_rate_per_s",
            self.axial_strain_rate_per_s,
            0.0,
            false,
            100.0,
            true,
        )?;
        check_range(
            "test.max_axial_strain",
            self.max_axial_strain,
            0.0,
            false,
            0.5,
            true,
        )?;
        check_range(
            "test.post_peak_drop",
            self.post_peak_drop,
            0.0,
            false,
            1.0,
            true,
        )?;
        check_range(
            "test.post_peak_window_strain",
            self.post_peak_window_strain,
            0.0,
            true,
            0.5,
            true,
        )?;
        check_range(
            "test.record_every_strain",
            self.record_every_strain,
            0.0,
            false,
            self.max_axial_strain / 10.0,
            true,
        )?;
        check_range(
            "test.consolidation_tolerance",
            self.consolidation_tolerance,
            0.0,
            false,
            0.5,
            true,
        )?;
        check_range(
            "test.consolidation_unbalanced_ratio",
            self.consolidation_unbalanced_ratio,
            0.0,
            false,
            1.0,
            true,
        )?;
        if self.consolidation_max_steps == 0 {
            return Err(invalid("test.consolidation_max_steps", 0, "at least 1"));
        }
        check_range(
            "test.servo_relaxation",
            self.servo_relaxation,
            0.0,
            false,
            1.0,
            true,
        )?;
        check_range(
            "test.servo_max_speed_m_s",
            self.servo_max_speed_m_s,
            0.0,
            false,
            100.0,
            true,
        )?;
        check_range(
            "test.ucs_seating_stress_mpa",
            self.ucs_seating_stress_mpa,
            0.0,
            false,
            100.0,
            true,
        )?;
        if let Some(c) = &self.unload_reload {
            c.validate(self.max_axial_strain)?;
        }
        Ok(())
    }

    /// The confinements to run [MPa] (a single 0 for UCS).
    pub fn confinements_mpa(&self) -> Vec<f64> {
        match self.kind {
            TestKind::Triaxial => self.confining_mpa.clone(),
            TestKind::Ucs => vec![0.0],
        }
    }
}

/// Phase of a running test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Phase {
    /// Servo consolidation; counts consecutive checks within tolerance.
    Consolidating {
        /// Consecutive converged checks.
        converged_checks: u32,
    },
    /// Axial loading.
    Loading,
    /// Finished.
    Done(StopReason),
}

/// Why loading stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// q fell `post_peak_drop` below its peak.
    PostPeakDrop,
    /// `max_axial_strain` reached.
    StrainLimit,
}

/// Reference geometry at the start of axial loading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoadStart {
    /// Step at which loading began.
    pub step: u64,
    /// Platen distance H₀ [m].
    pub height_m: f64,
    /// Radius R₀ [m].
    pub radius_m: f64,
    /// Bond breaks recorded before loading (during consolidation).
    pub breaks_before: usize,
}

/// One test (one σ3) on one specimen, advanced in chunks so callers can report progress and write
/// checkpoints between chunks.
#[derive(Debug)]
pub struct TestRun {
    /// The simulation.
    pub sim: Simulation,
    /// Protocol.
    pub config: TestConfig,
    /// Target confining stress [Pa] (0 for UCS).
    pub sigma3_pa: f64,
    /// Current phase.
    pub phase: Phase,
    /// Recorded curve (loading phase only).
    pub curve: Vec<CurvePoint>,
    /// Geometry at load start.
    pub load_start: Option<LoadStart>,
    /// Steps spent consolidating.
    pub consolidation_steps: u64,
    shell: Vec<(u32, f64)>,
    next_record_strain: f64,
    peak_q_mpa: f64,
    peak_strain: f64,
    below_since_strain: Option<f64>,
    cycles: Cycles,
}

const CHECK_EVERY: u64 = 100;

/// Serialisable state of a [`TestRun`] (checkpoint payload).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct TestRunState {
    sim: crate::engine::step::SimulationState,
    /// The protocol as JSON: it has optional fields, which bincode cannot skip.
    config_json: String,
    sigma3_pa: f64,
    phase: Phase,
    curve: Vec<CurvePoint>,
    load_start: Option<LoadStart>,
    consolidation_steps: u64,
    shell: Vec<(u32, f64)>,
    next_record_strain: f64,
    peak_q_mpa: f64,
    peak_strain: f64,
    below_since_strain: Option<f64>,
    cycles: Cycles,
}

/// Layout of the simulation state inside a checkpoint, raised when its fields change (2: contact
/// history split into pairs, hot history and effect history; 3: the bond state without the peak
/// stresses, which are recomputed from it; 4: the protocol as JSON and the unload–reload state).
const CHECKPOINT_LAYOUT: u32 = 4;

/// `rockdem-v{results version}-ckpt{layout}`: a checkpoint is resumed only by an engine with the
/// same arithmetic ([`crate::engine::RESULTS_VERSION`]) and the same state layout.
const CHECKPOINT_MAGIC: &[u8; 16] = b"rockdem-v3-ckpt4";
const _: () = assert!(CHECKPOINT_MAGIC[15] == b'0' + CHECKPOINT_LAYOUT as u8);

impl TestRun {
    /// Set up the test: walls at the specimen boundary, bonds installed, servos on.
    pub fn new(
        specimen: &Specimen,
        material: &Material,
        engine: &EngineParams,
        config: &TestConfig,
        sigma3_mpa: f64,
    ) -> Result<Self> {
        Self::with_effects(specimen, material, engine, config, sigma3_mpa, &[])
    }

    /// [`TestRun::new`] with physical effects switched on ([`crate::lab::effects`]).
    pub fn with_effects(
        specimen: &Specimen,
        material: &Material,
        engine: &EngineParams,
        config: &TestConfig,
        sigma3_mpa: f64,
        effects: &[crate::lab::effects::Effect],
    ) -> Result<Self> {
        config.validate()?;
        let r = 0.5 * specimen.diameter_m;
        let h = specimen.height_m;
        let triaxial = config.kind == TestKind::Triaxial;
        let target = if triaxial {
            sigma3_mpa * 1e6
        } else {
            config.ucs_seating_stress_mpa * 1e6
        };
        let servo = WallMotion::Servo {
            target_stress_pa: target,
            relaxation: config.servo_relaxation,
            max_speed_m_s: config.servo_max_speed_m_s,
        };
        let platen_area = if triaxial {
            WallArea::CylinderSection(2)
        } else {
            WallArea::Fixed(std::f64::consts::PI * r * r)
        };
        let mut walls = vec![
            Wall::new(
                "bottom",
                WallShape::Plane {
                    point: V3::zeros(),
                    normal: V3::z(),
                },
            )
            .with_area(platen_area)
            .with_motion(servo),
            Wall::new(
                "top",
                WallShape::Plane {
                    point: V3::new(0.0, 0.0, h),
                    normal: -V3::z(),
                },
            )
            .with_area(platen_area)
            .with_motion(servo),
        ];
        if triaxial {
            walls.push(
                Wall::new(
                    "sleeve",
                    WallShape::Cylinder {
                        center_x: 0.0,
                        center_y: 0.0,
                        radius: r,
                    },
                )
                .with_area(WallArea::CylinderLateral { bottom: 0, top: 1 })
                .with_motion(servo),
            );
        }
        let sim = SimulationBuilder::new(
            *material,
            *engine,
            specimen.spheres.positions.clone(),
            specimen.spheres.radii.clone(),
        )
        .walls(walls)
        .effects(effects)
        .bonds(if material.bonded {
            specimen.bond_rule()
        } else {
            crate::engine::step::BondRule::None
        })
        .build()?;
        Ok(Self {
            sim,
            config: config.clone(),
            sigma3_pa: if triaxial { sigma3_mpa * 1e6 } else { 0.0 },
            phase: Phase::Consolidating {
                converged_checks: 0,
            },
            curve: Vec::new(),
            load_start: None,
            consolidation_steps: 0,
            shell: Vec::new(),
            next_record_strain: 0.0,
            peak_q_mpa: f64::NEG_INFINITY,
            peak_strain: 0.0,
            below_since_strain: None,
            cycles: Cycles::default(),
        })
    }

    /// Serialise the whole test state. `key` (e.g. a hash of the config and specimen) is stored and
    /// must match on [`TestRun::restore`], so a checkpoint is never resumed under another setup.
    pub fn checkpoint(&self, key: u64) -> Result<Vec<u8>> {
        let state = TestRunState {
            sim: self.sim.save_state(),
            config_json: serde_json::to_string(&self.config)
                .map_err(|e| Error::Setup(format!("checkpoint encoding failed: {e}")))?,
            sigma3_pa: self.sigma3_pa,
            phase: self.phase,
            curve: self.curve.clone(),
            load_start: self.load_start,
            consolidation_steps: self.consolidation_steps,
            shell: self.shell.clone(),
            next_record_strain: self.next_record_strain,
            peak_q_mpa: self.peak_q_mpa,
            peak_strain: self.peak_strain,
            below_since_strain: self.below_since_strain,
            cycles: self.cycles,
        };
        let mut out = CHECKPOINT_MAGIC.to_vec();
        out.extend_from_slice(&key.to_le_bytes());
        bincode::serialize_into(&mut out, &state)
            .map_err(|e| Error::Setup(format!("checkpoint encoding failed: {e}")))?;
        Ok(out)
    }

    /// Continue a test from [`TestRun::checkpoint`] bytes with `threads` worker threads.
    pub fn restore(bytes: &[u8], key: u64, threads: usize) -> Result<Self> {
        let head = CHECKPOINT_MAGIC.len() + 8;
        if bytes.len() < head || &bytes[..CHECKPOINT_MAGIC.len()] != CHECKPOINT_MAGIC {
            return Err(Error::Setup(
                "not a rockdem checkpoint (or from another version)".into(),
            ));
        }
        let stored = u64::from_le_bytes(
            bytes[CHECKPOINT_MAGIC.len()..head]
                .try_into()
                .expect("8 bytes"),
        );
        if stored != key {
            return Err(Error::Setup(
                "the checkpoint belongs to a different config or specimen; delete it or run without --resume".into(),
            ));
        }
        let s: TestRunState = bincode::deserialize(&bytes[head..])
            .map_err(|e| Error::Setup(format!("checkpoint is damaged: {e}")))?;
        Ok(Self {
            sim: Simulation::from_state(s.sim, threads)?,
            config: serde_json::from_str(&s.config_json)
                .map_err(|e| Error::Setup(format!("checkpoint is damaged: {e}")))?,
            sigma3_pa: s.sigma3_pa,
            phase: s.phase,
            curve: s.curve,
            load_start: s.load_start,
            consolidation_steps: s.consolidation_steps,
            shell: s.shell,
            next_record_strain: s.next_record_strain,
            peak_q_mpa: s.peak_q_mpa,
            peak_strain: s.peak_strain,
            below_since_strain: s.below_since_strain,
            cycles: s.cycles,
        })
    }

    /// True once loading has stopped.
    pub fn is_done(&self) -> bool {
        matches!(self.phase, Phase::Done(_))
    }

    fn platen_distance(&self) -> f64 {
        match (self.sim.walls[0].shape, self.sim.walls[1].shape) {
            (WallShape::Plane { point: a, .. }, WallShape::Plane { point: b, .. }) => b[2] - a[2],
            _ => unreachable!("walls 0 and 1 are platens"),
        }
    }

    fn sleeve_radius(&self) -> Option<f64> {
        match self.sim.walls.get(2).map(|w| w.shape) {
            Some(WallShape::Cylinder { radius, .. }) => Some(radius),
            _ => None,
        }
    }

    /// Current axial strain (0 before loading) [-].
    pub fn axial_strain(&self) -> f64 {
        match self.load_start {
            Some(s) => (s.height_m - self.platen_distance()) / s.height_m,
            None => 0.0,
        }
    }

    /// Current deviatoric stress [MPa].
    pub fn deviatoric_stress_mpa(&self) -> f64 {
        self.axial_stress_pa() / 1e6 - self.confining_stress_pa() / 1e6
    }

    fn axial_stress_pa(&self) -> f64 {
        0.5 * (self.sim.walls[0].stress() + self.sim.walls[1].stress())
    }

    fn confining_stress_pa(&self) -> f64 {
        self.sim.walls.get(2).map(|w| w.stress()).unwrap_or(0.0)
    }

    /// Peak deviatoric stress so far [MPa].
    pub fn peak_so_far_mpa(&self) -> f64 {
        self.peak_q_mpa.max(0.0)
    }

    /// Bond breaks since loading started: (tensile, shear).
    pub fn loading_cracks(&self) -> (u64, u64) {
        let from = self
            .load_start
            .map(|s| s.breaks_before)
            .unwrap_or(usize::MAX);
        let mut t = 0;
        let mut s = 0;
        for b in self.sim.breaks.iter().skip(from) {
            match b.mode {
                crate::engine::laws::BreakMode::Tensile => t += 1,
                crate::engine::laws::BreakMode::Shear => s += 1,
            }
        }
        (t, s)
    }

    /// Advance up to `max_steps` steps (fewer if the test finishes). Returns the steps taken, or
    /// [`Error::Interrupted`] without stepping once a stop was requested
    /// ([`crate::lab::interrupt`]).
    pub fn advance(&mut self, max_steps: u64) -> Result<u64> {
        crate::lab::interrupt::check()?;
        let pool = self.sim.pool();
        pool.install(|| {
            crate::engine::warm::keep_workers_warm(|warm| self.advance_in_pool(max_steps, warm))
        })
    }

    fn advance_in_pool(&mut self, max_steps: u64, warm: &WarmWorkers) -> Result<u64> {
        let mut taken = 0;
        while taken < max_steps && !self.is_done() {
            warm.rearm();
            self.sim.step()?;
            taken += 1;
            match self.phase {
                Phase::Consolidating { converged_checks } => {
                    self.consolidation_steps += 1;
                    if self.consolidation_steps.is_multiple_of(CHECK_EVERY) {
                        self.check_consolidation(converged_checks)?;
                    }
                }
                Phase::Loading => self.after_loading_step(),
                Phase::Done(_) => {}
            }
        }
        Ok(taken)
    }

    fn check_consolidation(&mut self, converged_checks: u32) -> Result<()> {
        let ok_stress = self.sim.walls.iter().all(|w| match w.motion {
            WallMotion::Servo {
                target_stress_pa, ..
            } => {
                (w.stress() - target_stress_pa).abs()
                    <= self.config.consolidation_tolerance * target_stress_pa
            }
            _ => true,
        });
        let ufr = self.sim.unbalanced_force_ratio();
        let ok = ok_stress && ufr <= self.config.consolidation_unbalanced_ratio;
        let checks = if ok { converged_checks + 1 } else { 0 };
        if checks >= 5 {
            self.start_loading();
            return Ok(());
        }
        self.phase = Phase::Consolidating {
            converged_checks: checks,
        };
        if self.consolidation_steps >= self.config.consolidation_max_steps {
            let stresses: Vec<String> = self
                .sim
                .walls
                .iter()
                .map(|w| format!("{} {:.3} MPa", w.name, w.stress() / 1e6))
                .collect();
            let target = match self.sim.walls[0].motion {
                WallMotion::Servo {
                    target_stress_pa, ..
                } => target_stress_pa,
                _ => 0.0,
            };
            return Err(Error::Setup(format!(
                "the servo could not bring the specimen to {:.3} MPa within test.consolidation_max_steps = {} \
                 (reached: {}; unbalanced force ratio {:.3e}, limit {:.3e}). If the specimen is crushing, lower \
                 test.confining_mpa; otherwise raise test.consolidation_max_steps or test.servo_max_speed_m_s, \
                 or relax test.consolidation_tolerance",
                target / 1e6,
                self.config.consolidation_max_steps,
                stresses.join(", "),
                ufr,
                self.config.consolidation_unbalanced_ratio
            )));
        }
        Ok(())
    }

    fn start_loading(&mut self) {
        let h0 = self.platen_distance();
        let r0 = self.sleeve_radius().unwrap_or_else(|| {
            let p = &self.sim.particles;
            (0..p.len())
                .map(|k| (p.position[k][0].hypot(p.position[k][1])) + p.radius[k])
                .fold(0.0, f64::max)
        });
        self.set_platen_speed_from(h0, 1.0);
        if self.sim.walls.len() > 2 {
            self.sim.walls[2].motion = WallMotion::Servo {
                target_stress_pa: self.sigma3_pa,
                relaxation: self.config.servo_relaxation,
                max_speed_m_s: self.config.servo_max_speed_m_s,
            };
        } else {
            let p = &self.sim.particles;
            let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
            self.shell = (0..p.len())
                .filter_map(|k| {
                    let rho = p.position[k][0].hypot(p.position[k][1]);
                    (rho + p.radius[k] > r0 - 2.0 * r_max).then_some((k as u32, rho))
                })
                .collect();
        }
        self.load_start = Some(LoadStart {
            step: self.sim.step_count,
            height_m: h0,
            radius_m: r0,
            breaks_before: self.sim.breaks.len(),
        });
        self.phase = Phase::Loading;
        self.next_record_strain = 0.0;
        self.record();
        self.next_record_strain = self.config.record_every_strain;
    }

    /// Platens closing at ½·ε̇·H₀ each (`sign` +1) or opening (−1).
    fn set_platen_speed(&mut self, sign: f64) {
        let h0 = self.load_start.expect("loading").height_m;
        self.set_platen_speed_from(h0, sign);
    }

    fn set_platen_speed_from(&mut self, h0: f64, sign: f64) {
        let v = sign * 0.5 * self.config.axial_strain_rate_per_s * h0;
        self.sim.walls[0].motion = WallMotion::Velocity(V3::new(0.0, 0.0, v));
        self.sim.walls[1].motion = WallMotion::Velocity(V3::new(0.0, 0.0, -v));
    }

    fn lateral_strain(&self) -> f64 {
        let s = self.load_start.expect("loading");
        match self.sleeve_radius() {
            Some(r) => -(r - s.radius_m) / s.radius_m,
            None => {
                if self.shell.is_empty() {
                    return 0.0;
                }
                let p = &self.sim.particles;
                let u: f64 = self
                    .shell
                    .iter()
                    .map(|&(k, rho0)| {
                        let x = p.position[k as usize];
                        x[0].hypot(x[1]) - rho0
                    })
                    .sum::<f64>()
                    / self.shell.len() as f64;
                -u / s.radius_m
            }
        }
    }

    fn record(&mut self) {
        let ea = self.axial_strain();
        let el = self.lateral_strain();
        let (ct, cs) = self.loading_cracks();
        let s1 = self.axial_stress_pa() / 1e6;
        let s3 = self.confining_stress_pa() / 1e6;
        let q = s1 - s3;
        self.curve.push(CurvePoint {
            step: self.sim.step_count,
            time_s: self.sim.time,
            axial_strain: ea,
            lateral_strain: el,
            volumetric_strain: ea + 2.0 * el,
            deviatoric_stress_mpa: q,
            axial_stress_mpa: s1,
            confining_stress_mpa: s3,
            cracks_tensile: ct,
            cracks_shear: cs,
            unbalanced_force_ratio: self.sim.unbalanced_force_ratio(),
        });
        if q > self.peak_q_mpa {
            self.peak_q_mpa = q;
            self.peak_strain = ea;
        }
    }

    fn after_loading_step(&mut self) {
        let ea = self.axial_strain();
        if let Some(spec) = &self.config.unload_reload {
            let every = self.config.record_every_strain;
            let mut cycles = self.cycles;
            let turn = cycles.advance(spec, ea, every, || self.deviatoric_stress_mpa());
            self.cycles = cycles;
            match turn {
                Turn::Load => {}
                Turn::Hold => return,
                Turn::Record => return self.record(),
                Turn::Reverse(sign) => {
                    self.record();
                    return self.set_platen_speed(sign as f64);
                }
            }
        }
        if ea + 1e-15 < self.next_record_strain {
            return;
        }
        self.record();
        self.next_record_strain += self.config.record_every_strain;
        let q = self
            .curve
            .last()
            .map(|c| c.deviatoric_stress_mpa)
            .unwrap_or(0.0);
        let below =
            self.peak_q_mpa > 0.0 && q < (1.0 - self.config.post_peak_drop) * self.peak_q_mpa;
        self.below_since_strain = match (below, self.below_since_strain) {
            (true, None) => Some(ea),
            (true, s) => s,
            (false, _) => None,
        };
        let dropped = self
            .below_since_strain
            .is_some_and(|s| ea - s >= self.config.post_peak_window_strain);
        if dropped {
            self.phase = Phase::Done(StopReason::PostPeakDrop);
        } else if ea >= self.config.max_axial_strain {
            self.phase = Phase::Done(StopReason::StrainLimit);
        }
    }

    /// Inertial number I = ε̇·d̄·√(ρ/p) with p = max(σ3, σ1/3) at the peak [-].
    pub fn inertial_number(&self) -> f64 {
        let d = 2.0 * self.sim.particles.mean_radius();
        let p_mpa = self
            .curve
            .iter()
            .map(|c| c.confining_stress_mpa.max(c.axial_stress_mpa / 3.0))
            .fold(0.0, f64::max);
        if p_mpa <= 0.0 {
            return f64::NAN;
        }
        self.config.axial_strain_rate_per_s * d * (self.sim.material.density / (p_mpa * 1e6)).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A checkpoint must not be resumed by an engine that sums in another order or lays out its
    /// state differently: its magic carries the engine's results version and the layout.
    #[test]
    fn checkpoint_magic_names_the_engine_results_version() {
        let magic = std::str::from_utf8(CHECKPOINT_MAGIC).unwrap();
        assert_eq!(
            magic,
            format!(
                "rockdem-v{}-ckpt{CHECKPOINT_LAYOUT}",
                crate::engine::RESULTS_VERSION
            )
        );
    }

    /// Regression (contact history split): a checkpoint of the previous layout, whose
    /// slots held (i, j) and the rolling moment, is refused with the version message instead of
    /// being decoded as the new layout.
    #[test]
    fn checkpoint_of_the_previous_layout_is_refused() {
        let mut old = b"rockdem-ckpt-v3\n".to_vec();
        old.extend_from_slice(&7u64.to_le_bytes());
        old.extend_from_slice(&[0u8; 64]);
        let Err(err) = TestRun::restore(&old, 7, 1) else {
            panic!("a checkpoint of the previous layout was restored")
        };
        assert!(err.to_string().contains("another version"), "{err}");
    }
}

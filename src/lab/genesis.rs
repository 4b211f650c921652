//! Material genesis of cylindrical rock specimens, after PFC practice (Potyondy & Cundall 2004,
//! IJRMMS 41:1329, §3.1 "material genesis"): the seed paper's 25 mm × 50 mm graded (GPM) and
//! homogeneous (HPM) particle models (its §3.2).
//!
//! # Procedure ([`generate`])
//! 1. **Count and draw.** The particle count is N = round((1 − n₀)·V / v̄), with V the vessel volume
//!    π(D/2)²H, n₀ = [`SpecimenConfig::target_porosity`] and v̄ the PSD's mean sphere volume. Radii are
//!    drawn by *stratified inverse-CDF sampling* of the number distribution: the k-th radius is
//!    F⁻¹((k + u_k)/N), u_k uniform in [0, 1) (ChaCha8 seeded by [`SpecimenConfig::seed`]). Each of
//!    the N equal-probability strata gets exactly one radius, so the sample mean differs from the
//!    PSD's number-mean by less than (r_max − r_min)/N (0.0027 mm for 250 particles of the default
//!    PSD), against σ/√N ≈ 0.01 mm for independent draws.
//! 2. **Place.** Random sequential addition (largest first) of non-overlapping spheres at reduced
//!    radii f₀·R inside the vessel, f₀ = min(0.9, (0.25/(1 − n₀))^⅓) (solid fraction 0.25 at f₀,
//!    which random addition fills easily; f₀ ≈ 0.75 at n₀ = 0.40).
//! 3. **Grow** (frictionless, fixed walls: planes z = 0 and z = H, a cylinder of radius D/2). Radii
//!    are raised to f₀ + (1 − f₀)·k/K, k = 1…K = [`GROWTH_STAGES`]. Each stage rebuilds the
//!    [`Simulation`] with the new radii, carrying positions and velocities over, and cycles until the
//!    largest overlap is below [`STAGE_OVERLAP_TOLERANCE`]·R̄ or the mean unbalanced force ratio is
//!    below [`EQUILIBRIUM_RATIO`] (at most [`STEPS_PER_STAGE`] steps); the full-size assembly is then
//!    cycled to the ratio (at most [`RELAX_STEPS`]).
//! 4. **Compact, then lock in σ₀** with stress servos on all three walls ([`WallMotion::Servo`],
//!    platen area π(D/2)², sleeve area πDH): first to the compaction stress σc = [`COMPACTION_STRESS_FACTOR`]·σ₀
//!    (at most 1 % of E*; σ₀ itself at most 0.2 % of E*), then down to σ₀ = [`SpecimenConfig::locked_in_stress_mpa`] in
//!    [`LOCK_IN_RAMP_STAGES`] geometric steps σc·(σ₀/σc)^(k/K). The compaction and the last
//!    unloading step cycle until every wall stress is within [`STRESS_TOLERANCE`] of its target and
//!    the ratio is below [`EQUILIBRIUM_RATIO`] on two consecutive checks [`CHECK_EVERY`] steps apart
//!    (the intermediate steps need the stresses only; step caps [`COMPACTION_STEPS`],
//!    [`LOCK_IN_STEPS`]; outcome in [`GenesisReport::converged`]). The servo set points get
//!    integral action ([`SERVO_INTEGRAL_GAIN`]): a frictionless packing creeps at low stress and a
//!    purely proportional servo would lag the target by a steady few per cent.
//!    *Why the detour through σc*: the relaxation time of a packing in time steps grows like
//!    √(E*/σ) (E*/σ₀ = 10⁴ here), and frictionless packings near jamming relax slowly; compacting at
//!    σc (E*/σc = 200) is several times faster, and unloading a jammed packing moves particles by a
//!    fraction of the compaction overlaps (≲ 1 % of R). Unloading in steps rather than at once
//!    halves the lock-in cost (less elastic energy released at a time). A loose assembly (n₀ above the jamming porosity) is compacted by the walls; an
//!    over-dense one (n₀ below it) pushes them out. Either way the final porosity is the jamming
//!    porosity of frictionless spheres in this vessel, set mostly by the PSD and by the
//!    vessel-to-particle size ratio (wall layers are looser): **n₀ fixes the particle count, not the
//!    porosity**. Measured with the default PSD: ≈ 0.38 at full size, 0.42–0.44 at scale 0.4.
//! 5. **Floaters** (if [`SpecimenConfig::remove_floaters`]): particles with fewer than
//!    [`SpecimenConfig::min_contacts_floater`] neighbours within the bond gap are removed, repeatedly
//!    (removing one can make a neighbour a floater) until none is left, so every particle of the
//!    specimen ends with at least that many bonds. Wall contacts are not counted (the walls of the
//!    test protocols are not bonded). Floaters are mostly the small "rattlers" of the packing
//!    (1.5 % of the particles of a full-size GPM, 0.2 % of an HPM, ~5 % at scale 0.4), so this
//!    raises the mean radius slightly (reported).
//! 6. **Recentre and bond.** The specimen is shifted so that its axis is x = y = 0 and it spans
//!    z ∈ [0, H] with the final wall positions (recorded as [`Specimen::diameter_m`] and
//!    [`Specimen::height_m`]), reordered spatially ([`Spheres::sort_spatially`]) and the pairs with
//!    surface gap d − (R₁ + R₂) ≤ [`SpecimenConfig::bond_gap_mm`] are listed as bonds (i < j, the rule
//!    of PFC `contact method bond gap` and of [`BondRule::GapTolerance`], evaluated on the final
//!    coordinates, so both give the same set).
//!
//! # Genesis contact model and integration
//! The material's contact modulus E* sets the normal stiffness kn = πr²E*/(R₁+R₂) (and the wall
//! stiffness), as in PFC genesis, so the overlaps left at σ₀ are those the test protocols' contacts
//! see (the locked-in stress survives the rebuild). Friction (particle and wall) is zero, as P&C
//! 2004 prescribe, so particles rearrange into a dense, isotropic packing. With μ = 0 the shear
//! force of the linear law is identically zero whatever ks is, so ks only enters the critical
//! time-step estimate; genesis therefore uses κ* = [`GENESIS_STIFFNESS_RATIO`] (ks ≈ 0) instead of
//! the material's κ*, which would only shorten the step (κ* = 0.2 means ks = 5kn, ~3.5× more steps)
//! without changing any force. Local damping is [`GENESIS_DAMPING`] (PFC default). Growth uses the
//! automatic step (critical estimate × the caller's safety factor); from stage 4 on, **density
//! scaling** (PFC `timestep scale`; allowed because only the static end state is kept) runs at
//! [`GENESIS_TIMESTEP_FACTOR`] × that step, masses raised where needed (recorded in
//! [`GenesisReport::density_scaling`] and [`GenesisReport::max_mass_scale`]); it shortens genesis by
//! ~1.4×. Threads, Verlet skin and safety come from the caller's [`EngineParams`]; the result is
//! bit-identical for any thread count.
//!
//! Porosity is 1 − Σ(4/3)πR³ / (π(D/2)²H) with the final wall positions (overlaps, ~10⁻⁴ R at
//! 0.1 MPa, are not subtracted).

use crate::engine::step::BondRule;
use crate::engine::walls::{Wall, WallArea, WallMotion, WallShape};
use crate::engine::{Simulation, SimulationBuilder, V3};
use crate::error::{Error, Result, check_range, invalid};
use crate::lab::config::{EngineParams, Material};
use crate::lab::specimen::{Spheres, write_atomic};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

/// Number of radius-growth stages between the placement factor f₀ and full size.
pub const GROWTH_STAGES: usize = 10;
/// Step cap of one growth stage.
pub const STEPS_PER_STAGE: u64 = 200;
/// Step cap of the fixed-wall relaxation at full size.
pub const RELAX_STEPS: u64 = 500;
/// Step cap of the compaction to σc.
pub const COMPACTION_STEPS: u64 = 12_000;
/// Step cap of the locked-in stress phase (unloading from σc to σ₀ and equilibrium).
pub const LOCK_IN_STEPS: u64 = 12_000;
/// Unloading stages from σc to σ₀ (geometric), the last one with the equilibrium criterion.
pub const LOCK_IN_RAMP_STAGES: u32 = 5;
/// Steps between equilibrium checks.
pub const CHECK_EVERY: u64 = 50;
/// Mean unbalanced force ratio ([`Simulation::unbalanced_force_ratio`], the PFC "mechanical ratio
/// average") regarded as static equilibrium [-]. 2·10⁻² rather than PFC's customary 10⁻² because
/// frictionless packings at E*/σ₀ = 10⁴ creep towards it slowly (measured: 10⁻² costs ~2× the
/// steps); at σ₀ = 0.1 MPa the residual forces are a few mN, ~3·10⁻⁴ of a bond's tensile strength
/// with the default material.
pub const EQUILIBRIUM_RATIO: f64 = 2e-2;
/// Relative tolerance on each wall stress at the end of a servo phase [-].
pub const STRESS_TOLERANCE: f64 = 0.05;
/// Servo relaxation factor α (wall speed G·Δσ, G = α·A/(Σkn·Δt)) [-].
pub const SERVO_RELAXATION: f64 = 0.2;
/// Integral gain on the servo set points, per check [-] (see the servo phases in the module docs).
pub const SERVO_INTEGRAL_GAIN: f64 = 0.5;
/// Servo speed limit as a fraction of the mean radius per time step [-].
pub const SERVO_MAX_SPEED_RADII_PER_STEP: f64 = 1e-3;
/// Compaction stress σc as a multiple of σ₀ (capped at 1 % of E*, at least σ₀) [-].
pub const COMPACTION_STRESS_FACTOR: f64 = 50.0;
/// A growth stage ends when the largest overlap is below this fraction of the mean radius [-].
pub const STAGE_OVERLAP_TOLERANCE: f64 = 0.01;
/// Local damping during genesis [-] (PFC default 0.7).
pub const GENESIS_DAMPING: f64 = 0.7;
/// Contact stiffness ratio κ* = kn/ks used during genesis [-] (shear is inactive at μ = 0).
pub const GENESIS_STIFFNESS_RATIO: f64 = 1e6;
/// Density-scaled time step of stages 4 on, as a multiple of the automatic step after growth [-].
pub const GENESIS_TIMESTEP_FACTOR: f64 = 2.0;
/// Solid fraction of the random placement at reduced radii [-].
const PLACEMENT_SOLID_FRACTION: f64 = 0.25;
/// Largest particle count accepted.
const MAX_PARTICLES: usize = 5_000_000;
/// Smallest vessel size in largest-particle diameters.
const MIN_DIAMETERS_ACROSS: f64 = 3.0;

/// Which of the paper's two specimen models to build.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default,
)]
#[serde(rename_all = "lowercase")]
pub enum SpecimenKind {
    /// Graded particle model: radii from [`SpecimenConfig::psd`].
    #[default]
    Gpm,
    /// Homogeneous particle model: every radius equals [`SpecimenConfig::hpm_radius_mm`].
    Hpm,
}

/// Particle size distribution of the graded model.
///
/// TOML: `[psd]` with `kind = "bins"`, `radius_edges_mm = [...]`, `volume_fractions = [...]`, or
/// `kind = "uniform"`, `min_radius_mm`, `max_radius_mm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Psd {
    /// Sieve-style histogram: volume (= mass, one density) fraction retained in each radius bin;
    /// within a bin radii are uniform by number (as PFC `ball distribute` bins).
    Bins {
        /// Bin edges of the radius [mm], strictly increasing (n + 1 edges for n bins).
        radius_edges_mm: Vec<f64>,
        /// Volume (mass) fraction of each bin [-], ≥ 0, summing to 1.
        volume_fractions: Vec<f64>,
    },
    /// Radius uniform by number between two bounds (PFC `ball generate radius rlo rhi`).
    Uniform {
        /// Smallest radius [mm].
        min_radius_mm: f64,
        /// Largest radius [mm].
        max_radius_mm: f64,
    },
}

impl Default for Psd {
    /// The default graded distribution. **An assumption, not a paper value**: the paper's gradation
    /// histogram (its Fig. 4) is not in its text, only that the HPM radius 0.75 mm matches the GPM's
    /// average radius. This is a sieve-style gradation of a quartz-sand printing powder, upscaled to
    /// that mean: radius bins on the ASTM E11 sieve series (diameters 1.00, 1.18, 1.40, 1.70, 2.00,
    /// 2.36 mm: sieves No. 18, 16, 14, 12, 10, 8), mass retained 5 / 15 / 36 / 31 / 13 %, a unimodal
    /// gradation with d_max/d_min = 2.36 and uniformity coefficient d₆₀/d₁₀ ≈ 1.4 (by mass), typical of a
    /// narrowly graded foundry/printing sand. Its number-mean radius is 0.7500 mm (the paper's
    /// condition), number standard deviation 0.148 mm, mean sphere volume 1.98 mm³ (≈ 7,400
    /// particles in the 25 × 50 mm vessel at n₀ = 0.40). Real printing sands are finer
    /// (d₅₀ ≈ 0.15–0.25 mm); the paper's DEM, like ours, upscales the grains.
    fn default() -> Self {
        Psd::Bins {
            radius_edges_mm: vec![0.50, 0.59, 0.70, 0.85, 1.00, 1.18],
            volume_fractions: vec![0.05, 0.15, 0.36, 0.31, 0.13],
        }
    }
}

/// Mean of R³ for R uniform in [a, b] [same unit³].
fn mean_cube(a: f64, b: f64) -> f64 {
    if b > a {
        (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
    } else {
        a * a * a
    }
}

impl Psd {
    /// Check the distribution; errors name the field (`psd.…`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Psd::Bins {
                radius_edges_mm: e,
                volume_fractions: w,
            } => {
                if e.len() < 2 {
                    return Err(invalid(
                        "psd.radius_edges_mm",
                        format!("{e:?}"),
                        "at least two edges (one bin)",
                    ));
                }
                for (k, &r) in e.iter().enumerate() {
                    check_range(
                        &format!("psd.radius_edges_mm[{k}]"),
                        r,
                        0.0,
                        false,
                        100.0,
                        true,
                    )?;
                }
                if e.windows(2).any(|p| p[1] <= p[0]) {
                    return Err(invalid(
                        "psd.radius_edges_mm",
                        format!("{e:?}"),
                        "strictly increasing edges",
                    ));
                }
                if w.len() != e.len() - 1 {
                    return Err(invalid(
                        "psd.volume_fractions",
                        format!("{} values", w.len()),
                        &format!(
                            "one fraction per bin: {} values for {} edges",
                            e.len() - 1,
                            e.len()
                        ),
                    ));
                }
                for (k, &f) in w.iter().enumerate() {
                    check_range(
                        &format!("psd.volume_fractions[{k}]"),
                        f,
                        0.0,
                        true,
                        1.0,
                        true,
                    )?;
                }
                let sum: f64 = w.iter().sum();
                if (sum - 1.0).abs() > 1e-6 {
                    return Err(invalid(
                        "psd.volume_fractions",
                        format!("{w:?} (sum {sum})"),
                        "fractions summing to 1 (within 1e-6)",
                    ));
                }
                Ok(())
            }
            Psd::Uniform {
                min_radius_mm,
                max_radius_mm,
            } => {
                check_range("psd.min_radius_mm", *min_radius_mm, 0.0, false, 100.0, true)?;
                check_range("psd.max_radius_mm", *max_radius_mm, 0.0, false, 100.0, true)?;
                if max_radius_mm < min_radius_mm {
                    return Err(invalid(
                        "psd.max_radius_mm",
                        max_radius_mm,
                        &format!("a radius >= psd.min_radius_mm = {min_radius_mm}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// Segments (lower radius, upper radius, number fraction) [mm, mm, -] of the number
    /// distribution, radii uniform by number within each; zero-weight bins are dropped.
    fn number_segments(&self) -> Vec<(f64, f64, f64)> {
        let mut seg: Vec<(f64, f64, f64)> = match self {
            Psd::Bins {
                radius_edges_mm: e,
                volume_fractions: w,
            } => e
                .windows(2)
                .zip(w)
                .filter(|(_, f)| **f > 0.0)
                .map(|(p, &f)| (p[0], p[1], f / mean_cube(p[0], p[1])))
                .collect(),
            Psd::Uniform {
                min_radius_mm,
                max_radius_mm,
            } => vec![(*min_radius_mm, *max_radius_mm, 1.0)],
        };
        let total: f64 = seg.iter().map(|s| s.2).sum();
        for s in &mut seg {
            s.2 /= total;
        }
        seg
    }

    /// Number-mean radius [mm].
    pub fn number_mean_radius_mm(&self) -> f64 {
        self.number_segments()
            .iter()
            .map(|&(a, b, n)| n * 0.5 * (a + b))
            .sum()
    }

    /// Number standard deviation of the radius [mm].
    pub fn number_std_radius_mm(&self) -> f64 {
        let m = self.number_mean_radius_mm();
        let m2: f64 = self
            .number_segments()
            .iter()
            .map(|&(a, b, n)| n * (a * a + a * b + b * b) / 3.0)
            .sum();
        (m2 - m * m).max(0.0).sqrt()
    }

    /// Mean sphere volume (4/3)π⟨R³⟩ over the number distribution [mm³].
    pub fn mean_sphere_volume_mm3(&self) -> f64 {
        4.0 / 3.0
            * PI
            * self
                .number_segments()
                .iter()
                .map(|&(a, b, n)| n * mean_cube(a, b))
                .sum::<f64>()
    }

    /// Smallest radius with non-zero probability [mm].
    pub fn min_radius_mm(&self) -> f64 {
        self.number_segments().first().map_or(0.0, |s| s.0)
    }

    /// Largest radius with non-zero probability [mm].
    pub fn max_radius_mm(&self) -> f64 {
        self.number_segments().last().map_or(0.0, |s| s.1)
    }

    /// Inverse of the number CDF at u ∈ [0, 1) [mm].
    fn quantile_mm(seg: &[(f64, f64, f64)], u: f64) -> f64 {
        let mut cum = 0.0;
        for &(a, b, n) in seg {
            if u < cum + n {
                let t = ((u - cum) / n).clamp(0.0, 1.0);
                return a + (b - a) * t;
            }
            cum += n;
        }
        seg.last().map_or(0.0, |s| s.1)
    }

    /// `n` radii [mm] by stratified inverse-CDF sampling (see the module docs), ascending.
    pub fn sample_radii_mm(&self, n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let seg = self.number_segments();
        (0..n)
            .map(|k| {
                let u: f64 = rng.random_range(0.0..1.0);
                Self::quantile_mm(&seg, (k as f64 + u) / n as f64)
            })
            .collect()
    }
}

/// Specimen genesis settings, as written in a config file (units in every name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpecimenConfig {
    /// `"gpm"` (graded, radii from `psd`) or `"hpm"` (homogeneous, radius `hpm_radius_mm`).
    pub kind: SpecimenKind,
    /// Vessel diameter before scaling [mm] (paper: 25).
    pub diameter_mm: f64,
    /// Vessel height before scaling [mm] (paper: 50).
    pub height_mm: f64,
    /// Geometric scale factor [-]: diameter and height are multiplied by it, particle sizes are not
    /// (so the particle count scales with scale³). 1 = the paper's specimen; ~0.4 for fast tests.
    pub scale: f64,
    /// Size distribution of the GPM (default: see [`Psd::default`], an assumption).
    pub psd: Psd,
    /// Radius of every HPM particle [mm] (paper: 0.75, the GPM's mean radius).
    pub hpm_radius_mm: f64,
    /// Target porosity n₀ [-], in [0.26, 0.70]: sets the particle count. Assumption: 0.40, the
    /// porosity of the speed-yardstick packing (solid fraction 0.60); the paper does not give one.
    /// The porosity reached is the packing's own (≈ 0.38 at full size, see the module docs) and is
    /// reported in [`Specimen::porosity`].
    pub target_porosity: f64,
    /// Isotropic locked-in stress σ₀ applied by the servo walls at the end of genesis [MPa].
    /// Default 0.1 MPa (PFC practice: ~1 % of the UCS, low enough not to affect strength).
    pub locked_in_stress_mpa: f64,
    /// Remove floaters (particles with fewer than `min_contacts_floater` bonded neighbours).
    pub remove_floaters: bool,
    /// Floater threshold [-] (PFC: fewer than 3 contacts). At most 12.
    pub min_contacts_floater: usize,
    /// Bond installation gap g [mm]: pairs with surface gap d − (R₁+R₂) ≤ g are bonded (PFC
    /// `contact method bond gap`). Default 0.0375 mm = 0.05 × the mean radius (an assumption; the
    /// paper gives none): every contact (overlap ~10⁻⁴ R at 0.1 MPa) plus the near-contacts a
    /// frictionless packing leaves open by a hair, where a binder bridge would form. Measured on the
    /// full-size GPM: 5.2 contacts per particle (g = 0) → 6.5 bonds per particle (g = 0.0375 mm),
    /// 7.1 at 0.075 mm, 8.0 at 0.15 mm; HPM 5.4 → 6.7. At most the smallest radius.
    pub bond_gap_mm: f64,
    /// Random seed (placement and radii); same seed and config → bit-identical specimen.
    pub seed: u64,
}

impl Default for SpecimenConfig {
    fn default() -> Self {
        Self {
            kind: SpecimenKind::Gpm,
            diameter_mm: 25.0,
            height_mm: 50.0,
            scale: 1.0,
            psd: Psd::default(),
            hpm_radius_mm: 0.75,
            target_porosity: 0.40,
            locked_in_stress_mpa: 0.1,
            remove_floaters: true,
            min_contacts_floater: 3,
            bond_gap_mm: 0.0375,
            seed: 1,
        }
    }
}

/// Largest locked-in stress genesis accepts, as a fraction of the contact modulus E*: at 1 % of
/// E* the largest contact overlap of a full-size GPM packing reaches 22.5 % of the smaller radius
/// (at 0.1 %, 4.9 %), close to the 25 % that [`crate::lab::specimen_check`] refuses as implausible.
pub const MAX_LOCKED_IN_FRACTION_OF_MODULUS: f64 = 0.002;

/// The locked-in stress must stay below [`MAX_LOCKED_IN_FRACTION_OF_MODULUS`] of E* [Pa].
pub fn check_locked_in_stress(cfg: &SpecimenConfig, contact_modulus_pa: f64) -> Result<()> {
    let limit_mpa = MAX_LOCKED_IN_FRACTION_OF_MODULUS * contact_modulus_pa * 1e-6;
    if cfg.locked_in_stress_mpa > limit_mpa {
        return Err(invalid(
            "specimen.locked_in_stress_mpa",
            cfg.locked_in_stress_mpa,
            &format!(
                "at most 0.2 % of material.contact_modulus_gpa ({limit_mpa} MPa here): above it the \
                 packing is pressed so hard that contact overlaps approach a quarter of a radius"
            ),
        ));
    }
    Ok(())
}

impl SpecimenConfig {
    /// Parse a TOML table (unknown keys are rejected by name) and validate it.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let cfg: SpecimenConfig = toml::from_str(text).map_err(|e| Error::Config {
            path: "<specimen>".into(),
            message: e.to_string(),
        })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Vessel diameter after scaling [m].
    pub fn vessel_diameter_m(&self) -> f64 {
        self.diameter_mm * self.scale * 1e-3
    }

    /// Vessel height after scaling [m].
    pub fn vessel_height_m(&self) -> f64 {
        self.height_mm * self.scale * 1e-3
    }

    /// Number-mean radius of the particles to draw [mm].
    pub fn mean_radius_mm(&self) -> f64 {
        match self.kind {
            SpecimenKind::Gpm => self.psd.number_mean_radius_mm(),
            SpecimenKind::Hpm => self.hpm_radius_mm,
        }
    }

    /// (smallest, largest) radius [mm].
    pub fn radius_range_mm(&self) -> (f64, f64) {
        match self.kind {
            SpecimenKind::Gpm => (self.psd.min_radius_mm(), self.psd.max_radius_mm()),
            SpecimenKind::Hpm => (self.hpm_radius_mm, self.hpm_radius_mm),
        }
    }

    /// Mean sphere volume [mm³].
    pub fn mean_sphere_volume_mm3(&self) -> f64 {
        match self.kind {
            SpecimenKind::Gpm => self.psd.mean_sphere_volume_mm3(),
            SpecimenKind::Hpm => 4.0 / 3.0 * PI * self.hpm_radius_mm.powi(3),
        }
    }

    /// Particle count N = round((1 − n₀)·V/v̄) (before floater removal).
    pub fn particle_count(&self) -> usize {
        let v = PI * 0.25 * (self.diameter_mm * self.scale).powi(2) * self.height_mm * self.scale;
        ((1.0 - self.target_porosity) * v / self.mean_sphere_volume_mm3()).round() as usize
    }

    /// Check every field; errors name the field, its value, the allowed range and what to change.
    pub fn validate(&self) -> Result<()> {
        check_range(
            "specimen.diameter_mm",
            self.diameter_mm,
            0.0,
            false,
            1000.0,
            true,
        )?;
        check_range(
            "specimen.height_mm",
            self.height_mm,
            0.0,
            false,
            2000.0,
            true,
        )?;
        check_range("specimen.scale", self.scale, 0.0, false, 4.0, true)?;
        self.psd.validate()?;
        check_range("hpm_radius_mm", self.hpm_radius_mm, 0.0, false, 100.0, true)?;
        let n0 = self.target_porosity;
        if !(n0.is_finite() && (0.26..=0.70).contains(&n0)) {
            return Err(invalid(
                "target_porosity",
                n0,
                "[0.26, 0.70]: a random sphere packing cannot be denser than the densest packing of \
                 spheres (porosity 0.26) nor stay a connected solid above ~0.70; set target_porosity \
                 in that range (0.40 is typical)",
            ));
        }
        check_range(
            "specimen.locked_in_stress_mpa",
            self.locked_in_stress_mpa,
            0.0,
            false,
            100.0,
            true,
        )?;
        if self.min_contacts_floater > 12 {
            return Err(invalid(
                "min_contacts_floater",
                self.min_contacts_floater,
                "0 to 12 (PFC uses 3)",
            ));
        }
        let (r_min, r_max) = self.radius_range_mm();
        check_range("bond_gap_mm", self.bond_gap_mm, 0.0, true, r_min, true).map_err(|_| {
            invalid(
                "bond_gap_mm",
                self.bond_gap_mm,
                &format!("[0, {r_min}] mm (at most the smallest particle radius)"),
            )
        })?;
        let dmax = 2.0 * r_max;
        for (field, size) in [
            ("diameter_mm", self.diameter_mm * self.scale),
            ("height_mm", self.height_mm * self.scale),
        ] {
            if size < MIN_DIAMETERS_ACROSS * dmax {
                return Err(invalid(
                    field,
                    format!("{} (× scale {} = {size} mm)", size / self.scale, self.scale),
                    &format!(
                        "a scaled size of at least {MIN_DIAMETERS_ACROSS} largest particle diameters \
                         ({} mm); raise {field} or scale, or use smaller particles (psd / hpm_radius_mm)",
                        MIN_DIAMETERS_ACROSS * dmax
                    ),
                ));
            }
        }
        let n = self.particle_count();
        if n > MAX_PARTICLES {
            return Err(invalid(
                "scale",
                self.scale,
                &format!(
                    "a specimen of at most {MAX_PARTICLES} particles (this one needs {n}); lower scale \
                     or the vessel size"
                ),
            ));
        }
        Ok(())
    }
}

/// How genesis went: step counts, convergence and the measured end state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenesisReport {
    /// Particles drawn and placed.
    pub particles_generated: usize,
    /// Floaters removed.
    pub floaters_removed: usize,
    /// Number-mean radius of the drawn particles (before floater removal) [m].
    pub drawn_mean_radius_m: f64,
    /// Number-mean radius of the final particles [m].
    pub mean_radius_m: f64,
    /// Radius factor f₀ of the random placement [-].
    pub initial_radius_factor: f64,
    /// Steps of the growth stages.
    pub growth_steps: u64,
    /// Steps of the fixed-wall relaxation at full size.
    pub relax_steps: u64,
    /// Steps of the compaction to σc.
    pub compaction_steps: u64,
    /// Steps of the locked-in stress phase.
    pub lock_in_steps: u64,
    /// Compaction stress σc [Pa].
    pub compaction_stress_pa: f64,
    /// The compaction met its tolerances within its step cap.
    pub compaction_converged: bool,
    /// Time step of the servo phases [s].
    pub timestep_s: f64,
    /// Density scaling was used in the servo phases (inertial masses raised; static state only).
    pub density_scaling: bool,
    /// Largest inertial mass scale factor applied [-] (1 = none).
    pub max_mass_scale: f64,
    /// Contact stiffness ratio κ* used during genesis [-] (shear inactive, μ = 0).
    pub genesis_contact_stiffness_ratio: f64,
    /// Local damping during genesis [-].
    pub genesis_damping: f64,
    /// Final stresses on bottom, top and lateral wall [Pa] (compression positive).
    pub wall_stress_pa: [f64; 3],
    /// Stresses on the same walls exerted by the final specimen, after floater removal (a removed
    /// floater that touched a wall no longer carries its share) [Pa].
    #[serde(default)]
    pub final_wall_stress_pa: [f64; 3],
    /// Final mean unbalanced force ratio [-].
    pub unbalanced_force_ratio: f64,
    /// True when the locked-in stress phase met its stress and equilibrium tolerances within its
    /// step cap.
    pub converged: bool,
    /// Mean particle–particle contacts (overlapping pairs) per particle of the final specimen [-].
    pub contacts_per_particle: f64,
    /// Mean bonds per particle (2·bonds/particles) [-].
    pub bonds_per_particle: f64,
}

/// A generated specimen: spheres inside a cylinder with its axis at x = y = 0, z ∈ [0, H].
#[derive(Debug, Clone, PartialEq)]
pub struct Specimen {
    /// Model kind.
    pub kind: SpecimenKind,
    /// Sphere centres and radii [m], spatially sorted.
    pub spheres: Spheres,
    /// Bonded pairs (i < j, sorted) over `spheres`: surface gap ≤ `bond_gap_m`.
    pub bonds: Vec<(u32, u32)>,
    /// Porosity reached [-] (1 − solid volume / π(D/2)²H).
    pub porosity: f64,
    /// Porosity asked for [-].
    pub target_porosity: f64,
    /// Diameter = final sleeve diameter [m].
    pub diameter_m: f64,
    /// Height = final platen distance [m].
    pub height_m: f64,
    /// Seed used.
    pub seed: u64,
    /// Isotropic locked-in stress σ₀ the walls held at the end of genesis [Pa].
    pub locked_in_stress_pa: f64,
    /// Bond gap tolerance used for `bonds` [m].
    pub bond_gap_m: f64,
    /// The configuration it was generated from.
    pub config: SpecimenConfig,
    /// How genesis went.
    pub report: GenesisReport,
}

/// JSON sidecar of [`Specimen::write`].
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecimenFile {
    format: String,
    particles: usize,
    kind: SpecimenKind,
    porosity: f64,
    target_porosity: f64,
    diameter_m: f64,
    height_m: f64,
    seed: u64,
    locked_in_stress_pa: f64,
    bond_gap_m: f64,
    config: SpecimenConfig,
    report: GenesisReport,
    bonds: Vec<(u32, u32)>,
}

const FILE_FORMAT: &str = "rockdem-specimen-1";
/// File name of the spheres in a specimen folder.
pub const SPHERES_FILE: &str = "spheres.csv";
/// File name of the metadata and bonds in a specimen folder.
pub const META_FILE: &str = "specimen.json";

impl Specimen {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.spheres.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.spheres.is_empty()
    }

    /// The bonds as a [`BondRule::Pairs`] for [`SimulationBuilder::bonds`].
    pub fn bond_rule(&self) -> BondRule {
        BondRule::Pairs(self.bonds.clone())
    }

    /// Fixed frictionless walls at the specimen's boundary: 0 = bottom platen (z = 0, normal +z),
    /// 1 = top platen (z = H, normal −z), both with area π(D/2)², 2 = sleeve (radius D/2, area πDH).
    pub fn walls(&self) -> Vec<Wall> {
        vessel_walls(0.5 * self.diameter_m, self.height_m)
    }

    /// A specimen from a plain sphere file (`x,y,z,radius` in metres, as YADE/LIGGGHTS decks and
    /// [`Spheres::write_csv`] use): shifted so its axis is x = y = 0 (centre of the x–y bounding
    /// box) and its bottom z = 0, with diameter and height from the sphere extents, bonds on every
    /// pair with surface gap ≤ `cfg.bond_gap_mm` and `cfg` recorded as its config. The genesis
    /// report of such a specimen has zero step counts (no genesis was run here).
    pub fn from_spheres(mut spheres: Spheres, cfg: &SpecimenConfig) -> Result<Self> {
        if spheres.is_empty() {
            return Err(Error::Setup("the sphere file holds no spheres".into()));
        }
        let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
        for (x, &r) in spheres.positions.iter().zip(&spheres.radii) {
            lo = lo.inf(&(x - V3::repeat(r)));
            hi = hi.sup(&(x + V3::repeat(r)));
        }
        let shift = V3::new(-0.5 * (lo[0] + hi[0]), -0.5 * (lo[1] + hi[1]), -lo[2]);
        for x in &mut spheres.positions {
            *x += shift;
        }
        let rc = spheres
            .positions
            .iter()
            .zip(&spheres.radii)
            .map(|(x, r)| x[0].hypot(x[1]) + r)
            .fold(0.0, f64::max);
        let height = hi[2] - lo[2];
        let solid: f64 = spheres
            .radii
            .iter()
            .map(|r| 4.0 / 3.0 * PI * r.powi(3))
            .sum();
        let porosity = 1.0 - solid / (PI * rc * rc * height);
        let gap = cfg.bond_gap_mm * 1e-3;
        let bonds = gap_pairs(&spheres.positions, &spheres.radii, gap);
        let n = spheres.len();
        let mean = spheres.radii.iter().sum::<f64>() / n as f64;
        let report = GenesisReport {
            particles_generated: n,
            floaters_removed: 0,
            drawn_mean_radius_m: mean,
            mean_radius_m: mean,
            initial_radius_factor: 1.0,
            growth_steps: 0,
            relax_steps: 0,
            compaction_steps: 0,
            lock_in_steps: 0,
            compaction_stress_pa: 0.0,
            compaction_converged: true,
            timestep_s: 0.0,
            density_scaling: false,
            max_mass_scale: 1.0,
            genesis_contact_stiffness_ratio: 0.0,
            genesis_damping: 0.0,
            wall_stress_pa: [0.0; 3],
            final_wall_stress_pa: [0.0; 3],
            unbalanced_force_ratio: 0.0,
            converged: true,
            contacts_per_particle: 0.0,
            bonds_per_particle: 2.0 * bonds.len() as f64 / n as f64,
        };
        Ok(Self {
            kind: cfg.kind,
            spheres,
            bonds,
            porosity,
            target_porosity: porosity,
            diameter_m: 2.0 * rc,
            height_m: height,
            seed: cfg.seed,
            locked_in_stress_pa: 0.0,
            bond_gap_m: gap,
            config: cfg.clone(),
            report,
        })
    }

    /// The same packing with its bonds re-listed for another installation gap [m] (PFC `contact
    /// method bond gap` applied to the packing as it is; nothing else changes).
    pub fn with_bond_gap(&self, gap_m: f64) -> Self {
        let mut s = self.clone();
        s.bonds = gap_pairs(&s.spheres.positions, &s.spheres.radii, gap_m);
        s.bond_gap_m = gap_m;
        s.config.bond_gap_mm = gap_m * 1e3;
        s.report.bonds_per_particle = 2.0 * s.bonds.len() as f64 / s.len().max(1) as f64;
        s
    }

    /// Volume of the cylinder π(D/2)²H [m³].
    pub fn volume_m3(&self) -> f64 {
        PI * 0.25 * self.diameter_m * self.diameter_m * self.height_m
    }

    /// Write `dir/spheres.csv` (x,y,z,radius in metres, shortest round-trip formatting, so reading
    /// back is bit-exact) and `dir/specimen.json` (metadata, config, report and bond pairs), each
    /// atomically. Creates `dir` if needed.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::Io {
            path: dir.display().to_string(),
            source: e,
        })?;
        self.spheres.write_csv(&dir.join(SPHERES_FILE))?;
        let meta = SpecimenFile {
            format: FILE_FORMAT.into(),
            particles: self.len(),
            kind: self.kind,
            porosity: self.porosity,
            target_porosity: self.target_porosity,
            diameter_m: self.diameter_m,
            height_m: self.height_m,
            seed: self.seed,
            locked_in_stress_pa: self.locked_in_stress_pa,
            bond_gap_m: self.bond_gap_m,
            config: self.config.clone(),
            report: self.report.clone(),
            bonds: self.bonds.clone(),
        };
        let text = serde_json::to_string_pretty(&meta).map_err(|e| Error::Setup(e.to_string()))?;
        write_atomic(&dir.join(META_FILE), text.as_bytes())
    }

    /// Read a specimen folder written by [`Specimen::write`]; checks that the particle count and
    /// bond indices agree with the spheres file.
    pub fn read(dir: &Path) -> Result<Self> {
        let meta_path = dir.join(META_FILE);
        let err = |m: String| Error::Specimen {
            path: meta_path.display().to_string(),
            message: m,
        };
        let text = std::fs::read_to_string(&meta_path).map_err(|e| {
            err(format!(
                "cannot read it ({e}); give a folder written by rockdem genesis ({SPHERES_FILE} + {META_FILE})"
            ))
        })?;
        let meta: SpecimenFile = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
        if meta.format != FILE_FORMAT {
            return Err(err(format!(
                "format `{}` is not `{FILE_FORMAT}`",
                meta.format
            )));
        }
        let spheres = Spheres::read_csv(&dir.join(SPHERES_FILE))?;
        if spheres.len() != meta.particles {
            return Err(err(format!(
                "{} lists {} particles but {SPHERES_FILE} has {}",
                META_FILE,
                meta.particles,
                spheres.len()
            )));
        }
        let n = spheres.len();
        if let Some(&(i, j)) = meta.bonds.iter().find(|&&(i, j)| i >= j || j as usize >= n) {
            return Err(err(format!("bond ({i}, {j}) must satisfy i < j < {n}")));
        }
        Ok(Specimen {
            kind: meta.kind,
            spheres,
            bonds: meta.bonds,
            porosity: meta.porosity,
            target_porosity: meta.target_porosity,
            diameter_m: meta.diameter_m,
            height_m: meta.height_m,
            seed: meta.seed,
            locked_in_stress_pa: meta.locked_in_stress_pa,
            bond_gap_m: meta.bond_gap_m,
            config: meta.config,
            report: meta.report,
        })
    }
}

/// Bottom (0), top (1) and sleeve (2) walls of a vessel of radius `rc` and height `h` [m], at rest.
fn vessel_walls(rc: f64, h: f64) -> Vec<Wall> {
    vec![
        Wall::new(
            "bottom",
            WallShape::Plane {
                point: V3::zeros(),
                normal: V3::z(),
            },
        )
        .with_area(WallArea::CylinderSection(2)),
        Wall::new(
            "top",
            WallShape::Plane {
                point: V3::new(0.0, 0.0, h),
                normal: -V3::z(),
            },
        )
        .with_area(WallArea::CylinderSection(2)),
        Wall::new(
            "sleeve",
            WallShape::Cylinder {
                center_x: 0.0,
                center_y: 0.0,
                radius: rc,
            },
        )
        .with_area(WallArea::CylinderLateral { bottom: 0, top: 1 }),
    ]
}

/// Random sequential addition of spheres of radii `radii` [m] (placed in the given order) inside the
/// cylinder of radius `rc`, height `h`, without overlap.
fn place_random(radii: &[f64], rc: f64, h: f64, rng: &mut ChaCha8Rng) -> Result<Vec<V3>> {
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let cell = 2.0 * r_max;
    let dims = [
        ((2.0 * rc / cell).floor() as usize).max(1),
        ((2.0 * rc / cell).floor() as usize).max(1),
        ((h / cell).floor() as usize).max(1),
    ];
    let index = |x: &V3| -> [usize; 3] {
        let c = [(x[0] + rc) / cell, (x[1] + rc) / cell, x[2] / cell];
        [0, 1, 2].map(|a| (c[a].max(0.0) as usize).min(dims[a] - 1))
    };
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let mut pos: Vec<V3> = Vec::with_capacity(radii.len());
    const ATTEMPTS: usize = 100_000;
    for (p, &r) in radii.iter().enumerate() {
        let mut placed = false;
        for _ in 0..ATTEMPTS {
            let rho_max = rc - r;
            let rho = rho_max * rng.random_range(0.0f64..1.0).sqrt();
            let theta = rng.random_range(0.0..2.0 * PI);
            let z = rng.random_range(r..h - r);
            let x = V3::new(rho * theta.cos(), rho * theta.sin(), z);
            let c = index(&x);
            let mut free = true;
            'search: for dz in c[2].saturating_sub(1)..=(c[2] + 1).min(dims[2] - 1) {
                for dy in c[1].saturating_sub(1)..=(c[1] + 1).min(dims[1] - 1) {
                    for dx in c[0].saturating_sub(1)..=(c[0] + 1).min(dims[0] - 1) {
                        for &q in &cells[dx + dims[0] * (dy + dims[1] * dz)] {
                            let q = q as usize;
                            let s = r + radii[q];
                            if (pos[q] - x).norm_squared() < s * s {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if free {
                cells[c[0] + dims[0] * (c[1] + dims[1] * c[2])].push(p as u32);
                pos.push(x);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(Error::Setup(format!(
                "genesis: could not place particle {p} of {} without overlap after {ATTEMPTS} attempts; \
                 raise target_porosity or the vessel size",
                radii.len()
            )));
        }
    }
    Ok(pos)
}

/// Build a simulation over `pos`/`radii` with `walls`, carrying velocities.
fn build(
    mat: Material,
    params: EngineParams,
    pos: Vec<V3>,
    radii: Vec<f64>,
    vel: Option<Vec<V3>>,
    walls: Vec<Wall>,
) -> Result<Simulation> {
    let mut sim = SimulationBuilder::new(mat, params, pos, radii)
        .walls(walls)
        .build()?;
    if let Some(v) = vel {
        sim.particles.velocity = v;
    }
    Ok(sim)
}

/// Rebuild `sim` with new radii and/or parameters, carrying positions, velocities and walls.
fn rebuild(
    sim: Simulation,
    mat: Material,
    params: EngineParams,
    radii: Vec<f64>,
) -> Result<Simulation> {
    let Simulation {
        particles, walls, ..
    } = sim;
    build(
        mat,
        params,
        particles.position,
        radii,
        Some(particles.velocity),
        walls,
    )
}

/// Cycle `sim` until the unbalanced force ratio is ≤ `ratio` (checked every [`CHECK_EVERY`] steps,
/// at least one check) or `cap` steps. Returns the steps taken.
fn cycle_to_ratio(sim: &mut Simulation, ratio: f64, cap: u64) -> Result<u64> {
    let mut steps = 0;
    while steps < cap {
        crate::lab::interrupt::check()?;
        let n = CHECK_EVERY.min(cap - steps);
        sim.run(n)?;
        steps += n;
        if sim.unbalanced_force_ratio() <= ratio {
            break;
        }
    }
    Ok(steps)
}

/// Growth-stage cycling: until the largest particle–particle overlap is below
/// [`STAGE_OVERLAP_TOLERANCE`]·r̄ or the unbalanced force ratio below [`EQUILIBRIUM_RATIO`], at most
/// `cap` steps.
fn cycle_stage(sim: &mut Simulation, mean_radius: f64, cap: u64) -> Result<u64> {
    let mut steps = 0;
    while steps < cap {
        crate::lab::interrupt::check()?;
        let n = CHECK_EVERY.min(cap - steps);
        sim.run(n)?;
        steps += n;
        if max_overlap(sim) <= STAGE_OVERLAP_TOLERANCE * mean_radius
            || sim.unbalanced_force_ratio() <= EQUILIBRIUM_RATIO
        {
            break;
        }
    }
    Ok(steps)
}

/// Largest particle–particle overlap [m].
fn max_overlap(sim: &Simulation) -> f64 {
    let p = &sim.particles;
    sim.contacts
        .pairs
        .iter()
        .map(|&[i, j]| {
            let (i, j) = (i as usize, j as usize);
            p.radius[i] + p.radius[j] - (p.position[j] - p.position[i]).norm()
        })
        .fold(0.0, f64::max)
}

/// Bring every wall stress within [`STRESS_TOLERANCE`] of `target` [Pa] and, if `equilibrium`,
/// the packing to equilibrium (ratio ≤ [`EQUILIBRIUM_RATIO`]), both on two consecutive checks
/// [`CHECK_EVERY`] steps apart, at most `cap` steps. Each wall runs a stress servo whose set point
/// gets integral action from this loop: every check, set point += [`SERVO_INTEGRAL_GAIN`]·(target −
/// measured) (kept within [0.5, 2]·target). A frictionless packing creeps (compacts slowly) at low
/// stress, and the proportional servo then lags the target by a steady few per cent; the integral
/// term removes that lag. Returns (steps, converged); walls are left at rest.
fn servo_to(
    sim: &mut Simulation,
    target: f64,
    vmax: f64,
    cap: u64,
    equilibrium: bool,
) -> Result<(u64, bool)> {
    let mut set_points = vec![target; sim.walls.len()];
    let mut steps = 0;
    let mut good = 0;
    let mut converged = false;
    while steps < cap {
        for (w, &t) in sim.walls.iter_mut().zip(&set_points) {
            w.motion = WallMotion::Servo {
                target_stress_pa: t,
                relaxation: SERVO_RELAXATION,
                max_speed_m_s: vmax,
            };
        }
        crate::lab::interrupt::check()?;
        sim.run(CHECK_EVERY)?;
        steps += CHECK_EVERY;
        let stress_ok = sim
            .walls
            .iter()
            .all(|w| (w.stress() - target).abs() <= STRESS_TOLERANCE * target);
        good = if stress_ok && (!equilibrium || sim.unbalanced_force_ratio() <= EQUILIBRIUM_RATIO) {
            good + 1
        } else {
            0
        };
        if good >= 2 {
            converged = true;
            break;
        }
        for (t, w) in set_points.iter_mut().zip(&sim.walls) {
            if w.contacts > 0 {
                *t = (*t + SERVO_INTEGRAL_GAIN * (target - w.stress()))
                    .clamp(0.5 * target, 2.0 * target);
            }
        }
    }
    for w in &mut sim.walls {
        w.motion = WallMotion::Fixed;
        w.speed = 0.0;
    }
    Ok((steps, converged))
}

/// Pairs (i < j, sorted) with surface gap ≤ `gap` [m].
fn gap_pairs(pos: &[V3], radii: &[f64], gap: f64) -> Vec<(u32, u32)> {
    let mut pairs = Vec::new();
    crate::engine::grid::NeighborGrid::default().find_pairs(pos, radii, gap, &mut pairs);
    pairs.retain(|&(i, j)| {
        let (i, j) = (i as usize, j as usize);
        (pos[j] - pos[i]).norm() - radii[i] - radii[j] <= gap
    });
    pairs
}

/// Plane position along z of wall `k` [m].
fn plane_z(w: &Wall) -> f64 {
    match w.shape {
        WallShape::Plane { point, .. } => point[2],
        WallShape::Cylinder { .. } => unreachable!("walls 0 and 1 are the platens"),
    }
}

/// Generate a specimen (see the module docs for the procedure). `material` supplies the contact
/// modulus and density; `engine` the threads, Verlet skin and time-step safety.
pub fn generate(
    cfg: &SpecimenConfig,
    material: &Material,
    engine: &EngineParams,
) -> Result<Specimen> {
    cfg.validate()?;
    check_locked_in_stress(cfg, material.contact_modulus)?;
    let rc = 0.5 * cfg.vessel_diameter_m();
    let h = cfg.vessel_height_m();
    let n = cfg.particle_count();
    if n < 2 {
        return Err(invalid(
            "scale",
            cfg.scale,
            "a vessel holding at least 2 particles; raise scale or the vessel size",
        ));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut radii: Vec<f64> = match cfg.kind {
        SpecimenKind::Gpm => cfg.psd.sample_radii_mm(n, &mut rng),
        SpecimenKind::Hpm => vec![cfg.hpm_radius_mm; n],
    }
    .into_iter()
    .map(|r| r * 1e-3)
    .collect();
    radii.reverse(); // largest first for the random addition
    let drawn_mean = radii.iter().sum::<f64>() / n as f64;

    let f0 = (PLACEMENT_SOLID_FRACTION / (1.0 - cfg.target_porosity))
        .cbrt()
        .min(0.9);
    let scaled = |f: f64| radii.iter().map(|r| r * f).collect::<Vec<f64>>();
    let pos = place_random(&scaled(f0), rc, h, &mut rng)?;

    let mat = Material {
        friction: 0.0,
        wall_friction: 0.0,
        contact_stiffness_ratio: GENESIS_STIFFNESS_RATIO,
        ..*material
    };
    let params = EngineParams {
        local_damping: GENESIS_DAMPING,
        timestep: None,
        density_scaling: false,
        ..*engine
    };

    // 3. Growth inside fixed walls, then relaxation at full size.
    let mut sim = build(mat, params, pos, scaled(f0), None, vessel_walls(rc, h))?;
    let mut growth_steps = 0;
    for k in 1..=GROWTH_STAGES {
        let f = if k == GROWTH_STAGES {
            1.0
        } else {
            f0 + (1.0 - f0) * k as f64 / GROWTH_STAGES as f64
        };
        sim = rebuild(sim, mat, params, scaled(f))?;
        growth_steps += cycle_stage(&mut sim, drawn_mean, STEPS_PER_STAGE)?;
    }
    let relax_steps = cycle_to_ratio(&mut sim, EQUILIBRIUM_RATIO, RELAX_STEPS)?;

    // 4. Density-scaled servo phases: compaction at σc, then the locked-in stress σ0.
    let scaled_params = EngineParams {
        timestep: Some(GENESIS_TIMESTEP_FACTOR * sim.dt),
        density_scaling: true,
        ..params
    };
    let mut sim = rebuild(sim, mat, scaled_params, radii.clone())?;
    let s0 = cfg.locked_in_stress_mpa * 1e6;
    let sc = (COMPACTION_STRESS_FACTOR * s0)
        .min(0.01 * material.contact_modulus)
        .max(s0);
    let vmax = SERVO_MAX_SPEED_RADII_PER_STEP * drawn_mean / sim.dt;
    let (compaction_steps, compaction_converged) = if sc > s0 {
        servo_to(&mut sim, sc, vmax, COMPACTION_STEPS, true)?
    } else {
        (0, true)
    };
    // Unloading in geometric steps σc·(σ0/σc)^(k/K), stress only, then σ0 with equilibrium.
    let mut lock_in_steps = 0;
    for k in 1..LOCK_IN_RAMP_STAGES {
        let t = sc * (s0 / sc).powf(k as f64 / LOCK_IN_RAMP_STAGES as f64);
        let left = LOCK_IN_STEPS.saturating_sub(lock_in_steps);
        lock_in_steps += servo_to(&mut sim, t, vmax, left, false)?.0;
    }
    let left = LOCK_IN_STEPS.saturating_sub(lock_in_steps);
    let (last_steps, converged) = servo_to(&mut sim, s0, vmax, left, true)?;
    lock_in_steps += last_steps;
    let wall_stress_pa = [
        sim.walls[0].stress(),
        sim.walls[1].stress(),
        sim.walls[2].stress(),
    ];
    let unbalanced = sim.unbalanced_force_ratio();
    let z_bottom = plane_z(&sim.walls[0]);
    let z_top = plane_z(&sim.walls[1]);
    let r_final = match sim.walls[2].shape {
        WallShape::Cylinder { radius, .. } => radius,
        WallShape::Plane { .. } => unreachable!("wall 2 is the sleeve"),
    };
    let dt = sim.dt;
    let max_mass_scale = sim.max_mass_scale;
    let Simulation { particles, .. } = sim;
    let mut pos = particles.position;
    let mut rad = particles.radius;

    // 5. Floaters: fewer than min_contacts neighbours within the bond gap, removed until none is left.
    let gap = cfg.bond_gap_mm * 1e-3;
    let mut removed = 0;
    if cfg.remove_floaters && cfg.min_contacts_floater > 0 {
        loop {
            let mut count = vec![0usize; pos.len()];
            for (i, j) in gap_pairs(&pos, &rad, gap) {
                count[i as usize] += 1;
                count[j as usize] += 1;
            }
            let keep: Vec<bool> = count
                .iter()
                .map(|&c| c >= cfg.min_contacts_floater)
                .collect();
            let drop_now = keep.iter().filter(|k| !**k).count();
            if drop_now == 0 {
                break;
            }
            if drop_now == pos.len() {
                return Err(invalid(
                    "min_contacts_floater",
                    cfg.min_contacts_floater,
                    "a threshold the packing can meet: every particle would be removed as a floater; \
                     lower min_contacts_floater, raise bond_gap_mm, or set remove_floaters = false",
                ));
            }
            removed += drop_now;
            (pos, rad) = pos
                .iter()
                .zip(&rad)
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|((x, r), _)| (*x, *r))
                .unzip();
        }
    }

    // 6. Recentre (the sleeve axis is already x = y = 0), sort spatially, bond.
    for x in &mut pos {
        x[2] -= z_bottom;
    }
    let height = z_top - z_bottom;
    let mut spheres = Spheres {
        positions: pos,
        radii: rad,
    };
    let r_max = spheres.radii.iter().cloned().fold(0.0, f64::max);
    spheres.sort_spatially(2.0 * r_max);
    let bonds = gap_pairs(&spheres.positions, &spheres.radii, gap);
    let contacts = gap_pairs(&spheres.positions, &spheres.radii, 0.0)
        .iter()
        .filter(|&&(i, j)| {
            let (i, j) = (i as usize, j as usize);
            (spheres.positions[j] - spheres.positions[i]).norm()
                < spheres.radii[i] + spheres.radii[j]
        })
        .count();
    let np = spheres.len();
    let solid: f64 = spheres
        .radii
        .iter()
        .map(|r| 4.0 / 3.0 * PI * r * r * r)
        .sum();
    let porosity = 1.0 - solid / (PI * r_final * r_final * height);
    // Wall stresses of the final packing (after floater removal, which can unload a wall that a
    // removed particle touched): one force evaluation at rest between the final walls.
    let final_wall_stress_pa = {
        let mut probe = build(
            mat,
            params,
            spheres.positions.clone(),
            spheres.radii.clone(),
            None,
            vessel_walls(r_final, height),
        )?;
        probe.particles.fixed =
            vec![crate::engine::particles::FIX_VELOCITY | crate::engine::particles::FIX_SPIN; np];
        probe.step()?;
        [
            probe.walls[0].stress(),
            probe.walls[1].stress(),
            probe.walls[2].stress(),
        ]
    };
    let report = GenesisReport {
        particles_generated: n,
        floaters_removed: removed,
        drawn_mean_radius_m: drawn_mean,
        mean_radius_m: spheres.radii.iter().sum::<f64>() / np as f64,
        initial_radius_factor: f0,
        growth_steps,
        relax_steps,
        compaction_steps,
        lock_in_steps,
        compaction_stress_pa: sc,
        compaction_converged,
        timestep_s: dt,
        density_scaling: true,
        max_mass_scale,
        genesis_contact_stiffness_ratio: GENESIS_STIFFNESS_RATIO,
        genesis_damping: GENESIS_DAMPING,
        wall_stress_pa,
        final_wall_stress_pa,
        unbalanced_force_ratio: unbalanced,
        converged,
        contacts_per_particle: 2.0 * contacts as f64 / np as f64,
        bonds_per_particle: 2.0 * bonds.len() as f64 / np as f64,
    };
    Ok(Specimen {
        kind: cfg.kind,
        spheres,
        bonds,
        porosity,
        target_porosity: cfg.target_porosity,
        diameter_m: 2.0 * r_final,
        height_m: height,
        seed: cfg.seed,
        locked_in_stress_pa: s0,
        bond_gap_m: gap,
        config: cfg.clone(),
        report,
    })
}

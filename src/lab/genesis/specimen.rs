//! The generated [`Specimen`]: spheres in a cylinder with its bonds, the [`GenesisReport`] of how
//! it was made, and its folder format (`spheres.csv` + `specimen.json`).
//!
//! Porosity n = 1 − Σ(4/3)πR³ / (π(D/2)²H) [-] with D, H the cylinder's diameter and height [m];
//! bonds are the pairs with surface gap ‖xⱼ − xᵢ‖ − (Rᵢ + Rⱼ) ≤ g [m] (PFC `contact method bond
//! gap`, Potyondy & Cundall 2004, IJRMMS 41:1329, §3.1).

use super::bonding::gap_pairs;
use super::config::{SpecimenConfig, SpecimenKind};
use crate::engine::V3;
use crate::engine::step::BondRule;
use crate::engine::walls::{Wall, WallArea, WallShape};
use crate::error::{Error, Result};
use crate::lab::specimen::{Spheres, write_atomic};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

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

    /// The bonds as a [`BondRule::Pairs`] for [`crate::engine::SimulationBuilder::bonds`].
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
pub(super) fn vessel_walls(rc: f64, h: f64) -> Vec<Wall> {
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

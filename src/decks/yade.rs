//! YADE 2023.02a deck: JCFpm (`JCFpmMat`, `Ip2_JCFpmMat_JCFpmMat_JCFpmPhys`,
//! `Law2_ScGeom_JCFpmPhys_JointedCohesiveFrictionalPM(recordCracks=True)`) on rockdem's sphere set
//! with bonds **exactly on rockdem's bond pairs**.
//!
//! **Mapping** (per pair, from rockdem's own constants in [`crate::engine::assign`]: bond k_b = k̄nĀ,
//! k_sb = k̄sĀ, area Ā; linear part k_l = πr²E*/L, k_sl = k_l/κ*):
//! - bonds are created explicitly at iteration 0 (`utils.createInteraction`, cohesive), then no new
//!   contact is cohesive; JCFpm's `initD` makes them stress-free, as rockdem's bond;
//! - kn = k_b + k_l if the pair overlaps (rockdem's linear part acts only in overlap), else k_b;
//!   re-evaluated once at the start of loading with each bond's force kept
//!   ([`YadeOptions::remap_at_loading`]);
//! - ks = k_sb ([`ShearMatch::Bond`], default): in rockdem's bonded contact the linear part slides as
//!   soon as its shear displacement exceeds μ·κ*·overlap (≈ 4 % of the overlap for the paper's
//!   baseline; ~90 % of bonded contacts slide before 50 % of peak on the reduced GPM specimen), so the
//!   bond alone is the shear spring. [`ShearMatch::Both`] adds k_sl (right when the linear part sticks);
//! - FnMax = σ̄c·Ā ([`TensionMatch::Force`], default: the same break force) or σ̄c·Ā·kn/k_b
//!   ([`TensionMatch::Extension`]: the same break extension);
//! - FsMax = c̄Ā·ks/k_sb and tan φ = tan φ̄·(ks/k_sb)(k_b/kn): JCFpm's |Fs| > FsMax + Fn tan φ on the
//!   total forces is then rockdem's bond criterion |F̄s| ≥ c̄Ā − F̄n tan φ̄ with the bond's shares
//!   F̄s = (k_sb/ks)Fs, F̄n = (k_b/kn)Fn (exact for β̄ = 0 while the shares hold);
//! - after a break and for new contacts: rockdem's linear law (kn = k_l, ks = k_sl, μ, absolute
//!   overlap: `initD = 0`), applied every [`YadeOptions::post_failure_remap_every`] steps;
//! - walls: YADE walls (platens) and a polygon of facets (sleeve) moved by rockdem's servo law; wall
//!   contacts kn = πRE* (= 2R·E_sphere with E_sphere = πE*/2 and 10⁶× stiffer walls), ks = kn/κ*, μ_w;
//! - damping: `NewtonIntegrator(damping = α)`, YADE's variant of Cundall's local damping.
//!
//! **What differs** (cannot be expressed in JCFpm), written into every deck header:
//! 1. tension/compression asymmetry: rockdem's bonded pair is k_b + k_l in compression, k_b in
//!    tension; JCFpm has one kn (the compression value for overlapping pairs);
//! 2. one spring, one limit: the Coulomb friction μ·F_l of rockdem's sliding linear part, in parallel
//!    with an intact bond, is absent in JCFpm;
//! 3. moments: PFC's bond has bending (k̄nĪ) and twisting (k̄sJ̄) stiffness also for β̄ = 0, and for
//!    β̄ > 0 the moments enter σ̄, τ̄; JCFpm transmits no moment. Exact only with rockdem's
//!    `bond_moment_stiffness = false` (which the shipped crossval configs set); otherwise the deck
//!    header says so;
//! 4. locked-in forces: rockdem's linear part is absolute (genesis overlaps carry force), JCFpm bonds
//!    start stress-free;
//! 5. the sleeve is a polygon of `sleeve_segments` planes (rockdem: a true cylinder);
//! 6. YADE's `unbalancedForce()` averages over all interactions including walls.

use super::{Deck, DeckEngine, DeckFile, DeckSetup, comment_block, header_common, meta_file, num};
use crate::bail;
use crate::engine::assign;
use crate::error::Result;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// The deck script template (parameters and header are filled in).
pub const TEMPLATE: &str = include_str!("yade_triax.py");

/// Lateral boundary of the YADE deck.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum YadeLateral {
    /// Rigid polygonal sleeve, all segments moved radially by rockdem's servo (rockdem's boundary).
    #[default]
    Sleeve,
    /// YADE's `examples/concrete/triax.py`: free facets pushed with σ3·area (flexible).
    Facets,
}

/// Which break is matched for tension (JCFpm has one kn for tension and compression).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TensionMatch {
    /// FnMax = σ̄c·Ā: the same break force.
    #[default]
    Force,
    /// FnMax = σ̄c·Ā·kn/k_b: the same break extension.
    Extension,
}

/// Which springs make JCFpm's shear stiffness.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ShearMatch {
    /// The bond's k̄sĀ only (rockdem's linear part of a bonded contact slides early).
    #[default]
    Bond,
    /// k̄sĀ + k_s of the linear part for overlapping pairs (linear part sticking).
    Both,
}

/// YADE deck and run options (`[crossval.yade]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct YadeOptions {
    /// Executable.
    pub command: String,
    /// Threads (`yade -jN`).
    pub threads: usize,
    /// Lateral boundary.
    pub lateral: YadeLateral,
    /// Segments of the polygonal sleeve (2 facets each).
    pub sleeve_segments: usize,
    /// Tension mapping.
    pub tension: TensionMatch,
    /// Shear mapping.
    pub shear: ShearMatch,
    /// Re-evaluate overlapping/gapped for every bond at the start of loading.
    pub remap_at_loading: bool,
    /// Give broken bonds and new contacts rockdem's linear law every this many steps (0 = never:
    /// plain JCFpm post-failure behaviour).
    pub post_failure_remap_every: u64,
    /// Update the servo velocities every this many steps (the gain is divided accordingly).
    pub servo_every: u64,
}

impl Default for YadeOptions {
    fn default() -> Self {
        Self {
            command: "yade".into(),
            threads: 1,
            lateral: YadeLateral::Sleeve,
            sleeve_segments: 36,
            tension: TensionMatch::Force,
            shear: ShearMatch::Bond,
            remap_at_loading: true,
            post_failure_remap_every: 50,
            servo_every: 1,
        }
    }
}

impl YadeOptions {
    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if self.threads == 0 || self.threads > 256 {
            bail!("crossval.yade.threads must be 1..256, got {}", self.threads);
        }
        if !(8..=720).contains(&self.sleeve_segments) {
            bail!(
                "crossval.yade.sleeve_segments must be 8..720, got {}",
                self.sleeve_segments
            );
        }
        if self.servo_every == 0 {
            bail!("crossval.yade.servo_every must be >= 1");
        }
        Ok(())
    }
}

fn py_str(s: &str) -> String {
    format!("{s:?}")
}

fn mapping_lines(s: &DeckSetup<'_>, o: &YadeOptions) -> Vec<String> {
    let m = s.material;
    let mut h = vec![
        String::new(),
        "Model: YADE JCFpm (JCFpmMat + Ip2_JCFpmMat_JCFpmMat_JCFpmPhys + Law2_ScGeom_JCFpmPhys_JointedCohesiveFrictionalPM,".into(),
        "  recordCracks=True). Per-pair constants come from rockdem (assign.rs): kb = kbar_n Abar, ksb = kbar_s Abar,".into(),
        "  kl = pi r^2 E*/L, ksl = kl/kappa*, Abar = pi Rbar^2 (bonds.txt). Mapping of an intact bond:".into(),
        "  - bonds exactly on rockdem's pairs (createInteraction at iteration 0), stress-free (JCFpm initD);".into(),
        format!(
            "  - kn = kb + kl if the pair overlaps, else kb{};",
            if o.remap_at_loading {
                " (re-evaluated at the start of loading, force kept)"
            } else {
                " (from the initial geometry)"
            }
        ),
        match o.shear {
            ShearMatch::Bond => "  - ks = ksb (shear = \"bond\": rockdem's linear part of a bonded pair slides at mu Fn_l early on);".into(),
            ShearMatch::Both => "  - ks = ksb + ksl for overlapping pairs, else ksb (shear = \"both\": linear part assumed sticking);".into(),
        },
        match o.tension {
            TensionMatch::Force => "  - FnMax = sigmabar_c Abar (tension = \"force\": same break force, break extension x kb/kn);".into(),
            TensionMatch::Extension => "  - FnMax = sigmabar_c Abar kn/kb (tension = \"extension\": same break extension, force x kn/kb);".into(),
        },
        "  - FsMax = cbar Abar ks/ksb, tan(phi) = tan(phibar) (ks/ksb)(kb/kn): JCFpm's |Fs| > FsMax + Fn tan(phi) is".into(),
        "    rockdem's bond criterion |Fbar_s| >= cbar Abar - Fbar_n tan(phibar) with the bond shares (exact for betabar = 0);".into(),
        if o.post_failure_remap_every > 0 {
            format!(
                "  - broken bonds and new contacts: rockdem's linear law (kn = kl, ks = ksl, mu, absolute overlap), every {} steps;",
                o.post_failure_remap_every
            )
        } else {
            "  - broken bonds and new contacts: plain JCFpm (no remap: bond stiffness and friction kept after a shear break);".into()
        },
        "  - walls: kn = pi R E* = 2 R E_sphere (E_sphere = pi E*/2, walls 1e6 x stiffer), ks = kn/kappa*, wall mu;".into(),
        match o.lateral {
            YadeLateral::Sleeve => format!(
                "  - lateral: rigid polygon of {} segments moved radially by rockdem's servo law (rockdem: rigid servo cylinder);",
                o.sleeve_segments
            ),
            YadeLateral::Facets => format!(
                "  - lateral: {} free facets pushed with sigma3 x area each step (examples/concrete/triax.py; rockdem: rigid cylinder);",
                2 * o.sleeve_segments
            ),
        },
        format!(
            "  - damping: NewtonIntegrator(damping = {}) (YADE's variant of Cundall local damping, uses v + a dt/2).",
            s.local_damping
        ),
        "What differs from rockdem (JCFpm cannot express it):".into(),
        "  1. tension/compression asymmetry: rockdem kb + kl in compression, kb in tension; JCFpm one kn.".into(),
        "  2. one spring, one limit: the friction mu Fn_l of rockdem's sliding linear part beside an intact bond is absent.".into(),
        "  3. locked-in forces: rockdem's linear part is absolute (genesis overlaps carry force); JCFpm bonds start at 0.".into(),
        "  4. polygonal sleeve (rockdem: cylinder); YADE unbalancedForce() also averages over wall contacts.".into(),
    ];
    if m.bond_moment_stiffness {
        h.push("  5. moments: rockdem's bond has bending/twisting stiffness (bond_moment_stiffness = true, also for betabar = 0); JCFpm transmits no moment (set it false for the exact mapping).".into());
    }
    if m.bond_moment_stiffness && m.moment_contribution_factor > 0.0 {
        h.push(format!(
            "  WARNING: betabar = {} > 0: rockdem adds the bond moments to sigmabar/taubar; this deck cannot (strength differs).",
            m.moment_contribution_factor
        ));
    }
    h
}

fn params(s: &DeckSetup<'_>, o: &YadeOptions) -> String {
    let m = s.material;
    let t = s.test;
    let mut p = String::new();
    let mut f = |k: &str, v: String| {
        let _ = writeln!(p, "{k} = {v}");
    };
    f("NAME", py_str(s.name));
    f("ROCKDEM_VERSION", py_str(env!("CARGO_PKG_VERSION")));
    f("DT", num(s.dt_s));
    f("DAMPING", num(s.local_damping));
    f("DENSITY", num(m.density));
    f("RADIUS", num(0.5 * s.specimen.diameter_m));
    f("HEIGHT", num(s.specimen.height_m));
    f("VERLET_DIST", num(s.skin_m));
    f("SIGMA3", num(s.sigma3_mpa * 1e6));
    f("STRAIN_RATE", num(t.axial_strain_rate_per_s));
    f("MAX_AXIAL_STRAIN", num(t.max_axial_strain));
    f("POST_PEAK_DROP", num(t.post_peak_drop));
    f("POST_PEAK_WINDOW", num(t.post_peak_window_strain));
    f("RECORD_EVERY_STRAIN", num(t.record_every_strain));
    let cycles = t.unload_reload.as_ref();
    f(
        "UNLOAD_AT",
        format!(
            "[{}]",
            cycles
                .map(|c| c
                    .at_axial_strain
                    .iter()
                    .map(|&e| num(e))
                    .collect::<Vec<_>>())
                .unwrap_or_default()
                .join(", ")
        ),
    );
    f("UNLOAD_TO", num(cycles.map_or(0.0, |c| c.to_fraction)));
    f("CONSOLIDATION_TOLERANCE", num(t.consolidation_tolerance));
    f("CONSOLIDATION_UFR", num(t.consolidation_unbalanced_ratio));
    f(
        "CONSOLIDATION_MAX_STEPS",
        t.consolidation_max_steps.to_string(),
    );
    f("CHECK_EVERY", "100".into());
    f("SERVO_ALPHA", num(t.servo_relaxation));
    f("SERVO_VMAX", num(t.servo_max_speed_m_s));
    f("SERVO_EVERY", o.servo_every.to_string());
    f("CONTACT_MODULUS", num(m.contact_modulus));
    f("CONTACT_KAPPA", num(m.contact_stiffness_ratio));
    f("FRICTION", num(m.friction));
    f("WALL_FRICTION", num(m.wall_friction));
    f(
        "SPHERE_YOUNG",
        num(0.5 * std::f64::consts::PI * m.contact_modulus),
    );
    f("BOND_TENSILE_STRENGTH", num(m.bond_tensile_strength));
    f("BOND_COHESION", num(m.bond_cohesion));
    f("BOND_TAN_PHI", num(m.bond_friction_angle.tan()));
    f(
        "LATERAL",
        py_str(match o.lateral {
            YadeLateral::Sleeve => "sleeve",
            YadeLateral::Facets => "facets",
        }),
    );
    f("SLEEVE_SEGMENTS", o.sleeve_segments.to_string());
    f(
        "TENSION_MATCH",
        py_str(match o.tension {
            TensionMatch::Force => "force",
            TensionMatch::Extension => "extension",
        }),
    );
    f(
        "SHEAR_MATCH",
        py_str(match o.shear {
            ShearMatch::Bond => "bond",
            ShearMatch::Both => "both",
        }),
    );
    f(
        "REMAP_AT_LOADING",
        if o.remap_at_loading { "True" } else { "False" }.into(),
    );
    f("REMAP_EVERY", o.post_failure_remap_every.to_string());
    p.trim_end().to_string()
}

/// `spheres.txt`: x y z r [m], one sphere per line in rockdem's order.
pub fn spheres_file(s: &DeckSetup<'_>) -> String {
    let sp = &s.specimen.spheres;
    let mut o = String::with_capacity(sp.len() * 90);
    o.push_str("# x y z r [m]; line k = rockdem particle k = YADE body k\n");
    for (x, r) in sp.positions.iter().zip(&sp.radii) {
        let _ = writeln!(o, "{:e} {:e} {:e} {:e}", x[0], x[1], x[2], r);
    }
    o
}

/// `bonds.txt`: i j kn_bond ks_bond kn_linear ks_linear area tensile_strength cohesion, rockdem's
/// constants ([`assign::parallel_bond`] after the model's physical effects,
/// [`crate::lab::effects::assign_bond_with`]; [`assign::sphere_contact`]) for every bond rockdem installs.
pub fn bonds_file(s: &DeckSetup<'_>) -> String {
    let sp = s.specimen;
    let r = &sp.spheres.radii;
    let x = &sp.spheres.positions;
    let mut o = String::with_capacity(sp.bonds.len() * 120);
    o.push_str("# i j kn_bond[N/m] ks_bond[N/m] kn_linear[N/m] ks_linear[N/m] bond_area[m2] tensile_strength[Pa] cohesion[Pa] (rockdem assign.rs + effects)\n");
    if !s.material.bonded {
        return o;
    }
    for &(i, j) in sp.bonds {
        let (iu, ju) = (i as usize, j as usize);
        let (ri, rj) = (r[iu], r[ju]);
        let site = crate::lab::effects::BondSite {
            i,
            j,
            position_i: x[iu],
            position_j: x[ju],
            radius_i: ri,
            radius_j: rj,
        };
        let base = assign::parallel_bond(s.material, ri, rj);
        let Some(b) = crate::lab::effects::assign_bond_with(s.effects, &site, base) else {
            continue;
        };
        let c = assign::sphere_contact(s.material, ri, rj);
        let _ = writeln!(
            o,
            "{i} {j} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
            b.kn_area, b.ks_area, c.kn, c.ks, b.area, b.tensile_strength, b.cohesion
        );
    }
    o
}

/// The YADE deck for this setup.
pub fn deck(s: &DeckSetup<'_>, o: &YadeOptions) -> Result<Deck> {
    o.validate()?;
    super::check_protocol(s.test, s.sigma3_mpa)?;
    let mut header = header_common(s, DeckEngine::Yade);
    header.extend(mapping_lines(s, o));
    let script = TEMPLATE
        .replace("@@HEADER@@", &comment_block(&header, "# "))
        .replace("@@PARAMS@@", &params(s, o));
    let command = vec![
        o.command.clone(),
        "-n".into(),
        "-x".into(),
        format!("-j{}", o.threads),
        "triax.py".into(),
    ];
    let mut files = vec![
        DeckFile {
            name: "triax.py".into(),
            text: script,
            data: false,
        },
        DeckFile {
            name: "spheres.txt".into(),
            text: spheres_file(s),
            data: true,
        },
        DeckFile {
            name: "bonds.txt".into(),
            text: bonds_file(s),
            data: true,
        },
    ];
    let log = "yade.log".to_string();
    let meta = meta_file(
        s,
        DeckEngine::Yade,
        format!("{} > {log} 2>&1", command.join(" ")),
        &files,
        serde_json::to_value(o).expect("serialisable"),
    );
    files.push(meta);
    Ok(Deck {
        engine: DeckEngine::Yade,
        main: "triax.py".into(),
        files,
        command,
        log,
    })
}

//! Input-deck generators: the same specimen and protocol as a rockdem test, as a runnable YADE
//! (JCFpm, bonded) or LIGGGHTS-PUBLIC (granular, unbonded) input deck.
//!
//! `rockdem deck --engine yade|liggghts CONFIG --out DIR` reads a study config (a [`RunConfig`]
//! plus an optional `[crossval]` table, see [`config`]), prepares its specimen exactly as
//! `rockdem run` does ([`crate::lab::study::prepare_specimen`]) and writes into DIR:
//! - the engine's script (`triax.py` for YADE, `triax.in` for LIGGGHTS) with every number it uses
//!   written out at its top, and a header that documents the mapping and what differs;
//! - the sphere set (and, for YADE, rockdem's bond list with rockdem's own per-pair constants from
//!   [`crate::engine::assign`]); LIGGGHTS also gets the STL meshes of its platens and sleeve staves;
//! - `deck.json`: what was generated, from what, and how to run it.
//!
//! Both decks run rockdem's protocol ([`crate::lab::protocol`]): stress servo on both platens and the
//! lateral boundary to σ3 (rockdem's servo law, checked every 100 steps, 5 consecutive converged
//! checks), then both platens close at ½·ε̇·H₀ each with σ3 held by the lateral servo; the same
//! fixed time step (rockdem's Δt for this specimen, [`rockdem_reference`]); a curve point every
//! `record_every_strain`; the same stop rule. They write `curve.csv` with rockdem's columns
//! ([`crate::lab::output::CURVE_HEADER`]), so [`crate::lab::curve::curve_properties`] applies unchanged.
//!
//! Engine-specific choices and their limits are documented in [`yade`] and [`liggghts`] and repeated
//! in every deck header.

pub mod config;
pub mod liggghts;
pub mod yade;

use crate::bail;
use crate::error::{Context, Result};
use crate::lab::config::{EngineParams, Material};
use crate::lab::genesis::{Specimen, SpecimenKind};
use crate::lab::protocol::{TestConfig, TestKind, TestRun};
use crate::lab::specimen::{Spheres, write_atomic};
use crate::lab::study::{RunConfig, prepare_specimen};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use config::{
    CrossvalConfig, EngineName, ModulusDefinition, Tolerance, Tolerances, parse_config, read_config,
};
pub use liggghts::LiggghtsOptions;
pub use yade::YadeOptions;

/// Which external engine a deck is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeckEngine {
    /// YADE 2023.02a, JCFpm bonded model.
    Yade,
    /// LIGGGHTS-PUBLIC 3.8.0, unbonded granular model (it has no bond model).
    Liggghts,
}

impl DeckEngine {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            DeckEngine::Yade => "yade",
            DeckEngine::Liggghts => "liggghts",
        }
    }

    /// Whether rockdem's side of the comparison is bonded (YADE) or unbonded (LIGGGHTS).
    pub fn bonded(self) -> bool {
        matches!(self, DeckEngine::Yade)
    }
}

impl std::str::FromStr for DeckEngine {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "yade" => Ok(DeckEngine::Yade),
            "liggghts" => Ok(DeckEngine::Liggghts),
            _ => Err(crate::err!(
                "unknown deck engine {s:?}: expected yade or liggghts"
            )),
        }
    }
}

/// What a deck needs of a specimen (a view of [`Specimen`], so decks do not depend on genesis
/// bookkeeping).
#[derive(Debug, Clone, Copy)]
pub struct SpecimenView<'a> {
    /// GPM or HPM.
    pub kind: SpecimenKind,
    /// Sphere centres and radii [m] (axis x = y = 0, z in [0, H]).
    pub spheres: &'a Spheres,
    /// Bond pairs (i < j).
    pub bonds: &'a [(u32, u32)],
    /// Diameter [m].
    pub diameter_m: f64,
    /// Height [m].
    pub height_m: f64,
    /// Porosity [-].
    pub porosity: f64,
    /// Genesis seed.
    pub seed: u64,
    /// Geometric scale.
    pub scale: f64,
    /// Bond gap [m].
    pub bond_gap_m: f64,
    /// Locked-in stress [Pa].
    pub locked_in_stress_pa: f64,
}

impl SpecimenView<'_> {
    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.spheres.len()
    }

    /// True without spheres.
    pub fn is_empty(&self) -> bool {
        self.spheres.is_empty()
    }
}

impl<'a> From<&'a Specimen> for SpecimenView<'a> {
    fn from(s: &'a Specimen) -> Self {
        Self {
            kind: s.kind,
            spheres: &s.spheres,
            bonds: &s.bonds,
            diameter_m: s.diameter_m,
            height_m: s.height_m,
            porosity: s.porosity,
            seed: s.seed,
            scale: s.config.scale,
            bond_gap_m: s.bond_gap_m,
            locked_in_stress_pa: s.locked_in_stress_pa,
        }
    }
}

/// Everything a deck generator needs: the specimen, the material as rockdem runs it, the protocol,
/// and rockdem's time step and Verlet skin for this specimen.
#[derive(Debug, Clone, Copy)]
pub struct DeckSetup<'a> {
    /// Deck name (shown in headers and status files).
    pub name: &'a str,
    /// The specimen (spheres, bond pairs, vessel size).
    pub specimen: SpecimenView<'a>,
    /// Validated material (for YADE bonded, for LIGGGHTS unbonded).
    pub material: &'a Material,
    /// Cundall local damping α of rockdem's run.
    pub local_damping: f64,
    /// The test protocol.
    pub test: &'a TestConfig,
    /// Confining stress [MPa].
    pub sigma3_mpa: f64,
    /// Fixed time step [s] (rockdem's for this specimen).
    pub dt_s: f64,
    /// Verlet skin [m] (rockdem's).
    pub skin_m: f64,
    /// The model's physical effects (bond effects enter the YADE bond list; each effect's mapping
    /// is stated in the deck header).
    pub effects: &'a [crate::lab::effects::Effect],
}

/// One file of a deck.
#[derive(Debug, Clone, PartialEq)]
pub struct DeckFile {
    /// File name inside the deck folder.
    pub name: String,
    /// Contents.
    pub text: String,
    /// True for specimen data (sphere and bond lists), which snapshot tests leave out.
    pub data: bool,
}

/// A complete deck: files plus the command that runs it inside its folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Deck {
    /// Engine.
    pub engine: DeckEngine,
    /// The script to run.
    pub main: String,
    /// All files (the script first).
    pub files: Vec<DeckFile>,
    /// Command line (argv) that runs the deck from its folder; stdout goes to `log`.
    pub command: Vec<String>,
    /// File that receives the engine's standard output and error.
    pub log: String,
}

impl Deck {
    /// The text of file `name`, if the deck has it.
    pub fn file(&self, name: &str) -> Option<&str> {
        self.files
            .iter()
            .find(|f| f.name == name)
            .map(|f| f.text.as_str())
    }

    /// Write every file into `dir` (created if needed).
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for f in &self.files {
            let path = dir.join(&f.name);
            write_atomic(&path, f.text.as_bytes())
                .with_context(|| format!("writing {}", path.display()))?;
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644));
            }
        }
        Ok(())
    }

    /// The run command as one shell line (for headers and reports).
    pub fn command_line(&self) -> String {
        format!("{} > {} 2>&1", self.command.join(" "), self.log)
    }
}

/// The fixed time step and Verlet skin every engine uses: a [`TestRun`] is built exactly as
/// `rockdem run` builds it, and its step `sim.dt` (safety × critical estimate of the specimen as
/// installed, or the configured `timestep_s`) is multiplied by `factor` (`crossval.timestep_factor`,
/// default 0.8). rockdem in automatic mode re-estimates Δt at every neighbour rebuild; a fixed step
/// must stay stable while consolidation adds contacts (an unbonded specimen's critical step drops by
/// ~20 % from installation to σ3), hence the factor. Returns (Δt, skin) [s, m].
pub fn rockdem_reference(
    specimen: &Specimen,
    material: &Material,
    engine: &EngineParams,
    test: &TestConfig,
    sigma3_mpa: f64,
    factor: f64,
) -> Result<(f64, f64)> {
    if !(factor.is_finite() && factor > 0.0 && factor <= 1.0) {
        bail!("crossval.timestep_factor must be in (0, 1], got {factor}");
    }
    let run = TestRun::new(specimen, material, engine, test, sigma3_mpa)
        .context("building rockdem's test to read its time step")?;
    Ok((run.sim.dt * factor, run.sim.skin()))
}

/// Check that a test can be written as a deck (triaxial, positive σ3).
pub fn check_protocol(test: &TestConfig, sigma3_mpa: f64) -> Result<()> {
    if test.kind != TestKind::Triaxial {
        bail!(
            "decks are written for triaxial tests only (test.kind = \"triaxial\"); UCS has no lateral servo to map"
        );
    }
    if !(sigma3_mpa.is_finite() && sigma3_mpa > 0.0) {
        bail!("the confining stress must be > 0 MPa, got {sigma3_mpa}");
    }
    Ok(())
}

/// Format a float for Python/LIGGGHTS input: shortest round-trip, exponent form.
pub(crate) fn num(x: f64) -> String {
    if x == 0.0 {
        "0.0".into()
    } else {
        format!("{x:e}")
    }
}

/// Render a deck template (minijinja; `{% %}` tag lines leave no trace, the final newline is
/// kept, nothing is escaped, an undefined name is an error) with `ctx`.
pub(crate) fn render(name: &str, source: &str, ctx: &impl Serialize) -> Result<String> {
    let syntax = minijinja::syntax::SyntaxConfig::builder()
        .trim_blocks(true)
        .lstrip_blocks(true)
        .keep_trailing_newline(true)
        .build()
        .map_err(|e| crate::err!("template syntax: {e}"))?;
    let mut env = minijinja::Environment::new();
    env.set_syntax(syntax);
    env.set_auto_escape_callback(|_| minijinja::AutoEscape::None);
    env.set_undefined_behavior(minijinja::UndefinedBehavior::Strict);
    env.add_template(name, source)
        .map_err(|e| crate::err!("deck template {name}: {e:#}"))?;
    env.get_template(name)
        .and_then(|t| t.render(minijinja::value::Serde(ctx)))
        .map_err(|e| crate::err!("rendering the deck template {name}: {e:#}"))
}

/// Common header lines (without comment markers): what was generated from what.
pub(crate) fn header_common(s: &DeckSetup<'_>, engine: DeckEngine) -> Vec<String> {
    let sp = s.specimen;
    let r = &sp.spheres.radii;
    let rmin = r.iter().cloned().fold(f64::INFINITY, f64::min);
    let rmax = r.iter().cloned().fold(0.0, f64::max);
    let rmean = r.iter().sum::<f64>() / r.len().max(1) as f64;
    let m = s.material;
    let t = s.test;
    let mut h = vec![
        format!(
            "rockdem {} deck `{}`, written by rockdem {} (`rockdem deck --engine {}`). Regenerate, do not edit.",
            engine.name(),
            s.name,
            env!("CARGO_PKG_VERSION"),
            engine.name()
        ),
        String::new(),
        format!(
            "Specimen: {:?}, {} spheres (R {:.4}-{:.4} mm, mean {:.4} mm), {} rockdem bond pairs, D = {:.4} mm, H = {:.4} mm,",
            sp.kind,
            sp.len(),
            rmin * 1e3,
            rmax * 1e3,
            rmean * 1e3,
            sp.bonds.len(),
            sp.diameter_m * 1e3,
            sp.height_m * 1e3
        ),
        format!(
            "  porosity {:.4}, seed {}, scale {}, bond gap {} mm, locked-in stress {} MPa.",
            sp.porosity,
            sp.seed,
            sp.scale,
            sp.bond_gap_m * 1e3,
            sp.locked_in_stress_pa / 1e6
        ),
        format!(
            "Material (rockdem, PFC linearpbond): E* = {} GPa, kappa* = {}, mu = {}, wall mu = {}, density {} kg/m3;",
            m.contact_modulus / 1e9,
            m.contact_stiffness_ratio,
            m.friction,
            m.wall_friction,
            m.density
        ),
    ];
    if m.bonded {
        h.push(format!(
            "  bonds: Ebar* = {} GPa, kappabar* = {}, lambdabar = {}, sigmabar_c = {} MPa, cbar = {} MPa, phibar = {} deg, betabar = {}, bond moment stiffness {}.",
            m.bond_modulus / 1e9,
            m.bond_stiffness_ratio,
            m.bond_radius_multiplier,
            m.bond_tensile_strength / 1e6,
            m.bond_cohesion / 1e6,
            m.bond_friction_angle.to_degrees(),
            m.moment_contribution_factor,
            if m.bond_moment_stiffness { "on" } else { "off" }
        ));
    } else {
        h.push("  unbonded (material.bonded = false): no bonds are installed.".into());
    }
    h.push(format!(
        "Protocol (rockdem protocol.rs): servo consolidation to sigma3 = {} MPa (tolerance {}, unbalanced force <= {}, checked every 100 steps,",
        s.sigma3_mpa, t.consolidation_tolerance, t.consolidation_unbalanced_ratio
    ));
    h.push(format!(
        "  5 consecutive checks, at most {} steps; servo alpha {}, v_max {} m/s), then both platens at 0.5 x {}/s x H0 with sigma3",
        t.consolidation_max_steps, t.servo_relaxation, t.servo_max_speed_m_s, t.axial_strain_rate_per_s
    ));
    h.push(format!(
        "  held; a point every {} axial strain; stop at {} axial strain or {} % below the peak for {} strain.",
        t.record_every_strain,
        t.max_axial_strain,
        100.0 * t.post_peak_drop,
        t.post_peak_window_strain
    ));
    h.push(format!(
        "Time step {} s (fixed: rockdem's step for this specimen x crossval.timestep_factor); rockdem local damping alpha = {}; Verlet skin {} m.",
        num(s.dt_s),
        s.local_damping,
        num(s.skin_m)
    ));
    if s.effects.is_empty() {
        h.push("Physical effects: none.".into());
    }
    for e in s.effects {
        let support = e.get().deck_support();
        let how = match engine {
            DeckEngine::Yade => support.yade,
            DeckEngine::Liggghts => support.liggghts,
        };
        h.push(format!(
            "Physical effect {}: {} -> in this deck: {how}",
            e.kind(),
            e.get().describe()
        ));
    }
    h
}

/// Prefix every line with `prefix` (e.g. "# ").
pub(crate) fn comment_block(lines: &[String], prefix: &str) -> String {
    let mut o = String::new();
    for l in lines {
        if l.is_empty() {
            let _ = writeln!(o, "{}", prefix.trim_end());
        } else {
            let _ = writeln!(o, "{prefix}{l}");
        }
    }
    o.trim_end_matches('\n').to_string()
}

/// `deck.json`: metadata of a generated deck.
#[derive(Debug, Clone, Serialize)]
pub struct DeckMeta<'a> {
    /// Format tag.
    pub format: &'static str,
    /// Engine.
    pub engine: DeckEngine,
    /// Deck name.
    pub name: &'a str,
    /// rockdem version that wrote it.
    pub rockdem_version: &'static str,
    /// Command that runs it (from the deck folder).
    pub command: String,
    /// Particles.
    pub particles: usize,
    /// rockdem bond pairs (installed in YADE; ignored by LIGGGHTS).
    pub bond_pairs: usize,
    /// Bonded run.
    pub bonded: bool,
    /// σ3 [MPa].
    pub sigma3_mpa: f64,
    /// Time step [s].
    pub dt_s: f64,
    /// Axial strain rate [1/s].
    pub axial_strain_rate_per_s: f64,
    /// Files written.
    pub files: Vec<String>,
    /// Engine options used.
    pub options: serde_json::Value,
}

pub(crate) fn meta_file(
    s: &DeckSetup<'_>,
    engine: DeckEngine,
    command: String,
    files: &[DeckFile],
    options: serde_json::Value,
) -> DeckFile {
    let meta = DeckMeta {
        format: "rockdem-deck-1",
        engine,
        name: s.name,
        rockdem_version: env!("CARGO_PKG_VERSION"),
        command,
        particles: s.specimen.len(),
        bond_pairs: s.specimen.bonds.len(),
        bonded: s.material.bonded,
        sigma3_mpa: s.sigma3_mpa,
        dt_s: s.dt_s,
        axial_strain_rate_per_s: s.test.axial_strain_rate_per_s,
        files: files.iter().map(|f| f.name.clone()).collect(),
        options,
    };
    DeckFile {
        name: "deck.json".into(),
        text: serde_json::to_string_pretty(&meta).expect("serialisable") + "\n",
        data: false,
    }
}

/// Build the deck for `engine` from a parsed config: specimen (generated or loaded), rockdem's dt.
/// Returns the deck and the specimen it was built on.
pub fn deck_for_config(
    cfg: &RunConfig,
    xv: &CrossvalConfig,
    engine: DeckEngine,
    name: &str,
) -> Result<(Deck, Specimen)> {
    let sigma3 = xv.sigma3(cfg)?;
    check_protocol(&cfg.test, sigma3)?;
    let mut cfg = cfg.clone();
    cfg.material.bonded = engine.bonded();
    let (material, mut eng) = cfg.validate()?;
    eng.threads = 1;
    let specimen = prepare_specimen(&cfg, &material, &eng).context("preparing the specimen")?;
    let (dt, skin) = rockdem_reference(
        &specimen,
        &material,
        &eng,
        &cfg.test,
        sigma3,
        xv.timestep_factor,
    )?;
    let setup = DeckSetup {
        name,
        specimen: (&specimen).into(),
        material: &material,
        local_damping: eng.local_damping,
        test: &cfg.test,
        sigma3_mpa: sigma3,
        dt_s: dt,
        skin_m: skin,
        effects: &cfg.effects,
    };
    let deck = match engine {
        DeckEngine::Yade => yade::deck(&setup, &xv.yade)?,
        DeckEngine::Liggghts => liggghts::deck(&setup, &xv.liggghts)?,
    };
    Ok((deck, specimen))
}

/// What `rockdem deck` writes: the deck of `engine` for the study config `config`, with its
/// overrides, into `out`.
#[derive(Debug, Clone, PartialEq)]
pub struct DeckOptions {
    /// Engine to write the deck for.
    pub engine: DeckEngine,
    /// Study config (TOML), optionally with a `[crossval]` table.
    pub config: PathBuf,
    /// Output folder (created; existing deck files in it are replaced).
    pub out: PathBuf,
    /// Confining stress [MPa] (default: `crossval.sigma3_mpa`, else the first of `test.confining_mpa`).
    pub sigma3_mpa: Option<f64>,
    /// Geometric scale of the specimen (overrides `specimen.scale`).
    pub scale: Option<f64>,
    /// Deck name (default: the config's `name`).
    pub name: Option<String>,
    /// Load the specimen from this folder instead of the config's specimen.
    pub specimen: Option<PathBuf>,
    /// Also write the rockdem specimen folder (spheres.csv + specimen.json) to this folder.
    pub write_specimen: Option<PathBuf>,
}

/// A deck written by [`write_deck`].
#[derive(Debug, Clone)]
pub struct WrittenDeck {
    /// Deck name.
    pub name: String,
    /// The deck.
    pub deck: Deck,
    /// The specimen it was built on.
    pub specimen: Specimen,
}

/// Build the deck of `o` and write it (and, if asked, the specimen folder).
pub fn write_deck(o: &DeckOptions) -> Result<WrittenDeck> {
    let (mut cfg, mut xv) = read_config(&o.config)?;
    if let Some(s) = o.scale {
        cfg.specimen.scale = s;
    }
    if let Some(s) = o.sigma3_mpa {
        xv.sigma3_mpa = Some(s);
    }
    if let Some(p) = &o.specimen {
        cfg.specimen_path = Some(p.clone());
    }
    let name = o.name.clone().unwrap_or_else(|| cfg.name.clone());
    let (deck, specimen) = deck_for_config(&cfg, &xv, o.engine, &name)?;
    deck.write(&o.out)?;
    if let Some(dir) = &o.write_specimen {
        specimen.write(dir)?;
    }
    Ok(WrittenDeck {
        name,
        deck,
        specimen,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn templates_keep_their_lines_and_refuse_unknown_names() {
        #[derive(Serialize)]
        struct Ctx {
            a: &'static str,
            rows: Vec<u32>,
        }
        let ctx = Ctx {
            a: "1e-7 <x> & ${dt}",
            rows: vec![1, 2],
        };
        let src = "x = {{ a }}\n{% for r in rows %}\n  row {{ r }}\n{% endfor %}\nend\n";
        assert_eq!(
            render("t", src, &ctx).unwrap(),
            "x = 1e-7 <x> & ${dt}\n  row 1\n  row 2\nend\n"
        );
        let e = render("t", "{{ missing }}\n", &ctx).unwrap_err();
        assert!(format!("{e:#}").contains("undefined"), "{e:#}");
    }

    #[test]
    fn deck_engines_parse_from_their_names() {
        for e in [DeckEngine::Yade, DeckEngine::Liggghts] {
            assert_eq!(e.name().parse::<DeckEngine>().unwrap(), e);
        }
        assert!("rockdem".parse::<DeckEngine>().is_err());
    }
}

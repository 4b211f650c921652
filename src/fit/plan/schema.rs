//! A calibration plan as written in a TOML file (`rockdem fit PLAN.toml`), and its validation.
//!
//! A plan names the models (one base config per specimen kind), the parameters to fit with their
//! bounds, the data ("targets"), the packings (genesis seeds), the fidelity (specimen scale and
//! loading) and the budget. Everything is checked before any simulation: unknown keys and
//! parameters are named, every bound is checked against the parameter's physical range, and every
//! target must resolve to a number the calibrator can use.

use crate::error::{Context, Result};
use crate::lab::genesis::SpecimenKind;
use crate::lab::params::{get_parameter, set_parameter};
use crate::lab::study::RunConfig;
use crate::{bail, err};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What a target measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Peak deviatoric stress q_peak [MPa] of one test.
    PeakDeviatoricStressMpa,
    /// Young's modulus (tangent at 50 % of peak, as `rockdem run` reports it) [GPa].
    YoungsModulusGpa,
    /// Poisson's ratio [-].
    PoissonRatio,
    /// Axial strain at peak [-].
    AxialStrainAtPeak,
    /// Tensile share of the bond breaks during loading [%].
    TensileCrackPercent,
    /// Mohr–Coulomb cohesion c over the listed confinements [MPa].
    CohesionMpa,
    /// Mohr–Coulomb friction angle φ over the listed confinements [deg].
    FrictionAngleDeg,
}

impl Quantity {
    /// Needs tests at two or more confinements (a Mohr–Coulomb fit).
    pub fn is_envelope(self) -> bool {
        matches!(self, Quantity::CohesionMpa | Quantity::FrictionAngleDeg)
    }

    /// Scale of an error: relative for every quantity but ν, whose absolute error is divided by
    /// [`crate::fit::misfit::POISSON_SCALE`] (a small ratio of small strains).
    pub fn relative(self) -> bool {
        !matches!(self, Quantity::PoissonRatio)
    }

    /// Short label with unit.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::PeakDeviatoricStressMpa => "q_peak [MPa]",
            Quantity::YoungsModulusGpa => "E [GPa]",
            Quantity::PoissonRatio => "ν [-]",
            Quantity::AxialStrainAtPeak => "ε_peak [-]",
            Quantity::TensileCrackPercent => "tensile cracks [%]",
            Quantity::CohesionMpa => "c [MPa]",
            Quantity::FrictionAngleDeg => "φ [deg]",
        }
    }
}

/// Which end of a paper sweep entry a target takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum End {
    /// The `from` value (the sweep's low end).
    From,
    /// The `to` value (the sweep's high end).
    To,
}

/// One datum: a model quantity and the value it should have.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// Name in tables and errors.
    pub id: String,
    /// What is measured.
    pub quantity: Quantity,
    /// Confining stress(es) [MPa]: one for a test quantity, two or more for c and φ.
    pub confining_mpa: Vec<f64>,
    /// The value, in the quantity's unit. Give this or `reference`.
    #[serde(default)]
    pub value: Option<f64>,
    /// Id of an entry of `reference/paper.toml` holding the value.
    #[serde(default)]
    pub reference: Option<String>,
    /// For a sweep entry (`from`/`to`), which end.
    #[serde(default)]
    pub end: Option<End>,
    /// The model at these parameter values (paths as for `[[parameter]]`): e.g. a sweep endpoint
    /// `{ "material.stiffness_ratio" = 1.0 }`. They override the fitted values.
    #[serde(default)]
    pub at: BTreeMap<String, f64>,
    /// Specimen kind (a key of `[models]`); default: the first model.
    #[serde(default)]
    pub kind: Option<SpecimenKind>,
    /// Weight in the misfit (> 0).
    #[serde(default = "one")]
    pub weight: f64,
}

fn one() -> f64 {
    1.0
}

/// A fitted parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// Path: `material.<key>`, `material.modulus_gpa` (E* and Ē* together),
    /// `material.stiffness_ratio`, `specimen.bond_gap_mm` or `effects.<kind>.<parameter>`.
    pub name: String,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Search on a log scale (default: when the bounds span more than a factor 4 and are > 0).
    #[serde(default)]
    pub log: Option<bool>,
    /// Start value (default: the first model's value, clamped into the bounds).
    #[serde(default)]
    pub start: Option<f64>,
}

impl ParameterSpec {
    /// Log scale in use.
    pub fn log_scale(&self) -> bool {
        self.log
            .unwrap_or(self.lower > 0.0 && self.upper / self.lower > 4.0)
    }

    /// Unit-cube coordinate of a value.
    pub fn to_unit(&self, v: f64) -> f64 {
        if self.log_scale() {
            (v.ln() - self.lower.ln()) / (self.upper.ln() - self.lower.ln())
        } else {
            (v - self.lower) / (self.upper - self.lower)
        }
    }

    /// Value at a unit-cube coordinate in [0, 1].
    pub fn from_unit(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log_scale() {
            (self.lower.ln() + u * (self.upper.ln() - self.lower.ln())).exp()
        } else {
            self.lower + u * (self.upper - self.lower)
        }
    }
}

/// Loading used by every run of the fit (overrides the models' `[test]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Loading {
    /// Axial strain rate [1/s].
    pub axial_strain_rate_per_s: f64,
    /// Stop at this axial strain [-].
    pub max_axial_strain: f64,
    /// Stop once q has fallen this fraction below its peak [-].
    pub post_peak_drop: f64,
}

impl Default for Loading {
    fn default() -> Self {
        Self {
            axial_strain_rate_per_s: 5.0,
            max_axial_strain: 0.03,
            post_peak_drop: 0.1,
        }
    }
}

/// Budget and optimiser settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Search {
    /// Most model evaluations (one evaluation = every run of one parameter set).
    pub evaluations: usize,
    /// Most wall-clock minutes for the search (the replicate check comes after).
    pub minutes: f64,
    /// CMA-ES population λ (0: 4 + ⌊3 ln n⌋).
    pub population: usize,
    /// Initial CMA-ES step σ₀ in unit-cube coordinates.
    pub initial_step: f64,
    /// Seed of the optimiser's random draws.
    pub seed: u64,
    /// Packings (the first this many of `seeds`) every candidate is run on; the best candidates are
    /// then checked on all of them.
    pub search_packings: usize,
    /// How many of the best distinct candidates are re-run on every packing at the end.
    pub finalists: usize,
}

impl Default for Search {
    fn default() -> Self {
        Self {
            evaluations: 60,
            minutes: 45.0,
            population: 0,
            initial_step: 0.25,
            seed: 1,
            search_packings: 1,
            finalists: 3,
        }
    }
}

/// A stage of the search: these parameters move, the others stay at the best values so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    /// Name (e.g. "elastic", "strength", "polish").
    pub name: String,
    /// Names of fitted parameters (a subset of `[[parameter]]`).
    pub parameters: Vec<String>,
    /// Evaluations of this stage (its start point included).
    pub evaluations: usize,
    /// Ids of the targets this stage fits (default: all); only their runs are made.
    #[serde(default)]
    pub targets: Option<Vec<String>>,
    /// Initial CMA-ES step of this stage (default `search.initial_step`).
    #[serde(default)]
    pub initial_step: Option<f64>,
}

/// A one-step correction after the scale check: the listed parameters are multiplied by the mean
/// of target ÷ check value over the listed targets. Valid where those targets are proportional to
/// those parameters (e.g. E to E* and Ē* together: linear in the paper's E* sweep and in rockdem's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Correction {
    /// Fitted parameters to scale.
    pub parameters: Vec<String>,
    /// Target ids whose check values set the factor.
    pub targets: Vec<String>,
}

/// The plan file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// Name (results folder and calibrated config names).
    pub name: String,
    /// Lines copied into the header of every calibrated config (e.g. which held values the data
    /// state and which are assumptions).
    #[serde(default)]
    pub notes: Vec<String>,
    /// One base config per specimen kind, e.g. `gpm = "../configs/gpm-text-implied.toml"` (paths
    /// relative to the plan file).
    pub models: BTreeMap<String, PathBuf>,
    /// Specimen scale of every run of the fit (1 = the configs' full size).
    #[serde(default = "half")]
    pub scale: f64,
    /// Genesis seeds: one packing each.
    #[serde(default = "three_seeds")]
    pub seeds: Vec<u64>,
    /// Loading of every run.
    #[serde(default)]
    pub loading: Loading,
    /// Budget and optimiser.
    #[serde(default)]
    pub search: Search,
    /// Fitted parameters.
    #[serde(default, rename = "parameter")]
    pub parameters: Vec<ParameterSpec>,
    /// Corrections applied after `--check-scale` (optional).
    #[serde(default, rename = "correction")]
    pub corrections: Vec<Correction>,
    /// Stages (optional; default: one stage with every parameter).
    #[serde(default, rename = "stage")]
    pub stages: Vec<Stage>,
    /// Data.
    #[serde(default, rename = "target")]
    pub targets: Vec<Target>,
}

fn half() -> f64 {
    0.5
}

fn three_seeds() -> Vec<u64> {
    vec![1, 2, 3]
}

/// A plan with its models read and its targets resolved to numbers.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// The plan.
    pub plan: Plan,
    /// Base model per kind (scale and loading of the plan applied).
    pub models: BTreeMap<SpecimenKind, RunConfig>,
    /// Target values, in the order of `plan.targets`.
    pub values: Vec<f64>,
}

impl Resolved {
    /// Kind of a target (its own or the first model's).
    pub fn kind_of(&self, t: &Target) -> SpecimenKind {
        t.kind
            .unwrap_or_else(|| *self.models.keys().next().expect("validated: one model"))
    }

    /// Base model of a kind with the parameter values `x` (in plan order) applied.
    pub fn model_at(&self, kind: SpecimenKind, x: &[f64]) -> Result<RunConfig> {
        let mut m = self.models[&kind].clone();
        for (p, &v) in self.plan.parameters.iter().zip(x) {
            set_parameter(&mut m, &p.name, v)?;
        }
        Ok(m)
    }

    /// Start point: the base model's value of every parameter, clamped into its bounds.
    pub fn start(&self) -> Result<Vec<f64>> {
        let first = self.models.values().next().expect("validated");
        self.plan
            .parameters
            .iter()
            .map(|p| match p.start {
                Some(v) => Ok(v),
                None => Ok(get_parameter(first, &p.name)?.clamp(p.lower, p.upper)),
            })
            .collect()
    }
}

impl Plan {
    /// Read and validate a plan file.
    pub fn read(path: &Path) -> Result<Resolved> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::parse(
            &text,
            &path.display().to_string(),
            path.parent().unwrap_or(Path::new(".")),
        )
    }

    /// Parse and validate plan text; `origin` names it in errors, `dir` anchors model paths.
    pub fn parse(text: &str, origin: &str, dir: &Path) -> Result<Resolved> {
        let plan: Plan = toml::from_str(text).map_err(|e| err!("plan {origin}: {e}"))?;
        plan.resolve(dir).with_context(|| format!("plan {origin}"))
    }

    /// Validate everything and read the models (relative to `dir`).
    pub fn resolve(self, dir: &Path) -> Result<Resolved> {
        crate::lab::study::validate_name(&self.name).map_err(|e| err!("name: {e}"))?;
        if self.models.is_empty() {
            bail!("[models] is empty: give at least one base config, e.g. gpm = \"gpm.toml\"");
        }
        if !(self.scale > 0.0 && self.scale <= 4.0) {
            bail!("scale = {}: allowed (0, 4]", self.scale);
        }
        if self.seeds.is_empty() {
            bail!(
                "seeds is empty: give at least one genesis seed (three or more to measure scatter)"
            );
        }
        let mut seen = std::collections::BTreeSet::new();
        for s in &self.seeds {
            if !seen.insert(s) {
                bail!("seeds: {s} is listed twice (each seed is one packing)");
            }
        }
        self.search.validate(self.seeds.len())?;
        self.loading.validate()?;
        let mut models = BTreeMap::new();
        for (key, p) in &self.models {
            let kind = parse_kind(key)?;
            let kind = &kind;
            let path = dir.join(p);
            let mut m = RunConfig::read(&path)
                .with_context(|| format!("models.{}: {}", kind_name(*kind), path.display()))?;
            if m.specimen.kind != *kind {
                bail!(
                    "models.{}: {} builds a {} specimen",
                    kind_name(*kind),
                    path.display(),
                    kind_name(m.specimen.kind)
                );
            }
            if m.specimen_path.is_some() {
                bail!(
                    "models.{}: {} loads its specimen from a file; a fit generates one packing per \
                     seed, so remove `specimen_path`",
                    kind_name(*kind),
                    path.display()
                );
            }
            m.specimen.scale = self.scale;
            m.pin_genesis_modulus();
            m.test.axial_strain_rate_per_s = self.loading.axial_strain_rate_per_s;
            m.test.max_axial_strain = self.loading.max_axial_strain;
            m.test.post_peak_drop = self.loading.post_peak_drop;
            m.engine.threads = 1;
            m.output.vtk_at_peak_and_end = false;
            m.output.vtk_at_strains.clear();
            m.validate()
                .with_context(|| format!("models.{}", kind_name(*kind)))?;
            models.insert(*kind, m);
        }
        if self.parameters.is_empty() {
            bail!(
                "no [[parameter]] to fit: list at least one, e.g. [[parameter]] name = \
                 \"material.bond_cohesion_mpa\", lower = 1, upper = 100"
            );
        }
        let mut names = std::collections::BTreeSet::new();
        for p in &self.parameters {
            if !names.insert(p.name.as_str()) {
                bail!("parameter `{}` is listed twice", p.name);
            }
            check_parameter(p, &models)?;
        }
        self.check_stages()?;
        for c in &self.corrections {
            if c.parameters.is_empty() || c.targets.is_empty() {
                bail!("[[correction]]: parameters and targets must both be non-empty");
            }
            for n in &c.parameters {
                if !self.parameters.iter().any(|p| &p.name == n) {
                    bail!("[[correction]]: `{n}` is not a [[parameter]] of this plan");
                }
            }
            for id in &c.targets {
                if !self.targets.iter().any(|t| &t.id == id) {
                    bail!("[[correction]]: `{id}` is not the id of a [[target]]");
                }
            }
        }
        if self.targets.is_empty() {
            bail!("no [[target]]: the calibrator needs at least one value to fit");
        }
        let mut values = Vec::new();
        let mut ids = std::collections::BTreeSet::new();
        for t in &self.targets {
            if !ids.insert(t.id.as_str()) {
                bail!("target id `{}` is used twice", t.id);
            }
            values.push(check_target(t, &models).with_context(|| format!("target `{}`", t.id))?);
        }
        Ok(Resolved {
            plan: self,
            models,
            values,
        })
    }
}

impl Plan {
    fn check_stages(&self) -> Result<()> {
        let lambda = |dim: usize| match self.search.population {
            0 => 4 + (3.0 * (dim as f64).ln()).floor() as usize,
            n => n,
        };
        let need = lambda(self.parameters.len()) + 1;
        if self.stages.is_empty() && self.search.evaluations < need {
            bail!(
                "search.evaluations = {} is too small for {} parameter(s): the start point and one \
                 CMA-ES generation of {} candidates need {need}",
                self.search.evaluations,
                self.parameters.len(),
                need - 1
            );
        }
        for st in &self.stages {
            if st.parameters.is_empty() {
                bail!("stage `{}`: parameters is empty", st.name);
            }
            for n in &st.parameters {
                if !self.parameters.iter().any(|p| &p.name == n) {
                    bail!(
                        "stage `{}`: `{n}` is not a [[parameter]] of this plan (fitted: {})",
                        st.name,
                        self.parameters
                            .iter()
                            .map(|p| p.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    );
                }
            }
            if let Some(ids) = &st.targets {
                if ids.is_empty() {
                    bail!(
                        "stage `{}`: targets is empty (omit it to fit every target)",
                        st.name
                    );
                }
                for id in ids {
                    if !self.targets.iter().any(|t| &t.id == id) {
                        bail!("stage `{}`: `{id}` is not the id of a [[target]]", st.name);
                    }
                }
            }
            if let Some(s) = st.initial_step
                && !(s > 0.0 && s <= 1.0)
            {
                bail!("stage `{}`: initial_step = {s}: allowed (0, 1]", st.name);
            }
            let need = lambda(st.parameters.len()) + 1;
            if st.evaluations < need {
                bail!(
                    "stage `{}`: evaluations = {} is too small: the start point and one generation \
                     of {} candidates need {need}",
                    st.name,
                    st.evaluations,
                    need - 1
                );
            }
        }
        Ok(())
    }
}

impl Search {
    fn validate(&self, seeds: usize) -> Result<()> {
        if self.evaluations == 0 {
            bail!("search.evaluations = 0: allowed 1 or more (model evaluations)");
        }
        if !(self.minutes > 0.0 && self.minutes <= 100_000.0) {
            bail!("search.minutes = {}: allowed (0, 100000]", self.minutes);
        }
        if self.population == 1 || self.population > 1000 {
            bail!(
                "search.population = {}: allowed 0 (automatic) or 2 to 1000",
                self.population
            );
        }
        if !(self.initial_step > 0.0 && self.initial_step <= 1.0) {
            bail!(
                "search.initial_step = {}: allowed (0, 1] (unit-cube coordinates)",
                self.initial_step
            );
        }
        if self.search_packings == 0 || self.search_packings > seeds {
            bail!(
                "search.search_packings = {}: allowed 1 to {seeds} (the number of seeds)",
                self.search_packings
            );
        }
        if self.finalists == 0 || self.finalists > 100 {
            bail!("search.finalists = {}: allowed 1 to 100", self.finalists);
        }
        Ok(())
    }
}

impl Loading {
    fn validate(&self) -> Result<()> {
        let r = self.axial_strain_rate_per_s;
        if !(r > 0.0 && r <= 100.0) {
            bail!("loading.axial_strain_rate_per_s = {r}: allowed (0, 100] 1/s");
        }
        let e = self.max_axial_strain;
        if !(crate::lab::study::MIN_STUDY_STRAIN..=0.5).contains(&e) {
            bail!(
                "loading.max_axial_strain = {e}: allowed [{}, 0.5]",
                crate::lab::study::MIN_STUDY_STRAIN
            );
        }
        let d = self.post_peak_drop;
        if !(d > 0.0 && d < 1.0) {
            bail!("loading.post_peak_drop = {d}: allowed (0, 1)");
        }
        Ok(())
    }
}

fn parse_kind(key: &str) -> Result<SpecimenKind> {
    match key {
        "gpm" => Ok(SpecimenKind::Gpm),
        "hpm" => Ok(SpecimenKind::Hpm),
        _ => bail!("models.{key}: unknown specimen kind (allowed: gpm, hpm)"),
    }
}

/// `gpm` / `hpm`.
pub fn kind_name(k: SpecimenKind) -> &'static str {
    match k {
        SpecimenKind::Gpm => "gpm",
        SpecimenKind::Hpm => "hpm",
    }
}

/// Names a fit can address, for error messages.
pub fn valid_names(model: &RunConfig) -> String {
    let mut v: Vec<String> = crate::lab::params::numeric_parameters(model)
        .into_iter()
        .map(|(k, _)| k)
        .filter(|k| k.starts_with("material."))
        .collect();
    v.extend(
        crate::lab::params::TIED_PARAMETERS
            .iter()
            .map(|(n, _)| n.to_string()),
    );
    v.push("specimen.bond_gap_mm".into());
    for e in &model.effects {
        for p in e.get().parameters() {
            v.push(format!("effects.{}.{}", e.kind(), p.name));
        }
    }
    v.join(", ")
}

fn check_parameter(p: &ParameterSpec, models: &BTreeMap<SpecimenKind, RunConfig>) -> Result<()> {
    let first = models.values().next().expect("one model");
    if get_parameter(first, &p.name).is_err() {
        bail!(
            "unknown parameter `{}`; valid names: {}",
            p.name,
            valid_names(first)
        );
    }
    if !(p.lower.is_finite() && p.upper.is_finite() && p.lower < p.upper) {
        bail!(
            "parameter `{}`: bounds [{}, {}] must be finite with lower < upper",
            p.name,
            p.lower,
            p.upper
        );
    }
    if let Some(v) = p.start
        && !(v >= p.lower && v <= p.upper)
    {
        bail!(
            "parameter `{}`: start = {v} is outside its bounds [{}, {}]",
            p.name,
            p.lower,
            p.upper
        );
    }
    if p.log == Some(true) && p.lower <= 0.0 {
        bail!(
            "parameter `{}`: log = true needs lower > 0 (lower = {})",
            p.name,
            p.lower
        );
    }
    for m in models.values() {
        for (which, v) in [("lower", p.lower), ("upper", p.upper)] {
            let mut t = m.clone();
            set_parameter(&mut t, &p.name, v)
                .and_then(|_| check_specimen(&t))
                .map_err(|e| {
                    err!(
                        "parameter `{}`: {which} bound {v} is outside its physical range: {e:#}",
                        p.name
                    )
                })?;
        }
    }
    Ok(())
}

/// Specimen settings that a fit may change (the bond gap) must stay valid.
fn check_specimen(m: &RunConfig) -> Result<()> {
    m.specimen.validate().map_err(|e| err!("{e}"))
}

fn check_target(t: &Target, models: &BTreeMap<SpecimenKind, RunConfig>) -> Result<f64> {
    let kind = t
        .kind
        .unwrap_or_else(|| *models.keys().next().expect("one model"));
    let Some(base) = models.get(&kind) else {
        bail!("kind = \"{}\" has no model in [models]", kind_name(kind));
    };
    if t.confining_mpa.is_empty() {
        bail!("confining_mpa is empty");
    }
    for &s in &t.confining_mpa {
        if !(0.0..=crate::lab::measured::MAX_CONFINING_MPA).contains(&s) {
            bail!(
                "confining_mpa = {s}: allowed [0, {}] MPa",
                crate::lab::measured::MAX_CONFINING_MPA
            );
        }
    }
    if t.quantity.is_envelope() && t.confining_mpa.len() < 2 {
        bail!("a Mohr–Coulomb quantity needs two or more confining_mpa values");
    }
    if !t.quantity.is_envelope() && t.confining_mpa.len() != 1 {
        bail!("a test quantity takes exactly one confining_mpa value");
    }
    if !(t.weight > 0.0 && t.weight.is_finite()) {
        bail!("weight = {}: allowed (0, inf)", t.weight);
    }
    let mut m = base.clone();
    for (name, &v) in &t.at {
        set_parameter(&mut m, name, v).map_err(|e| err!("at.\"{name}\" = {v}: {e:#}"))?;
    }
    let value = match (t.value, &t.reference) {
        (Some(_), Some(_)) => bail!("give `value` or `reference`, not both"),
        (Some(v), None) => v,
        (None, Some(id)) => {
            let e = crate::lab::reference::get(id)
                .ok_or_else(|| err!("reference `{id}` is not an entry of reference/paper.toml"))?;
            match (t.end, e.value, e.from, e.to) {
                (None, Some(v), _, _) => v,
                (Some(End::From), _, Some(v), _) => v,
                (Some(End::To), _, _, Some(v)) => v,
                (None, None, Some(_), Some(_)) => bail!(
                    "reference `{id}` is a sweep (from/to): say which with end = \"from\" or \"to\""
                ),
                _ => bail!("reference `{id}` has no value for this end (the paper states none)"),
            }
        }
        (None, None) => bail!("no value: give `value` or `reference`"),
    };
    if !value.is_finite() {
        bail!("value {value} is not a number the calibrator can use");
    }
    let positive = !matches!(t.quantity, Quantity::PoissonRatio);
    if positive && value <= 0.0 {
        bail!("value {value}: a {} must be > 0", t.quantity.label());
    }
    Ok(value)
}

//! The plan of the study: the swept parameters ([`Param`]), the sweeps, the cyclic calibration
//! targets, and every run ([`RunSpec`]) as a study config with a single test.

use super::{
    FRICTION_ANGLE_RANGE_DEG, HPM_CONFIG, MAX_AXIAL_STRAIN, QUICK_SCALE, SWEEP_CONFINEMENT_MPA,
    UCS_MAX_AXIAL_STRAIN,
};
use crate::error::Result;
use crate::lab::config::MaterialConfig;
use crate::lab::genesis::SpecimenKind;
use crate::lab::params::{get_parameter, set_parameter};
use crate::lab::protocol::TestKind;
use crate::lab::reference;
use crate::lab::study::RunConfig;
use serde::{Deserialize, Serialize};

/// A swept micro-parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// Effective modulus E* (contact and bond).
    EffectiveModulus,
    /// Stiffness ratio κ* (contact and bond).
    StiffnessRatio,
    /// Friction coefficient μ.
    Friction,
    /// Bond cohesion c̄.
    Cohesion,
    /// Bond friction angle φ̄.
    FrictionAngle,
}

impl Param {
    /// All five, in the paper's section order (4.1–4.5).
    pub const ALL: [Param; 5] = [
        Param::EffectiveModulus,
        Param::StiffnessRatio,
        Param::Friction,
        Param::Cohesion,
        Param::FrictionAngle,
    ];

    /// Key used by the reference ids (`sweep.<key>.…`) and file names.
    pub fn key(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "emod",
            Param::StiffnessRatio => "kratio",
            Param::Friction => "fric",
            Param::Cohesion => "coh",
            Param::FrictionAngle => "fa",
        }
    }

    /// Name in the paper's sensitivity ranking (`sensitivity.peak_ranking`).
    pub fn ranking_name(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "effective_modulus",
            Param::StiffnessRatio => "stiffness_ratio",
            Param::Friction => "friction",
            Param::Cohesion => "cohesion",
            Param::FrictionAngle => "friction_angle",
        }
    }

    /// Words.
    pub fn name(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "effective modulus E*",
            Param::StiffnessRatio => "stiffness ratio κ*",
            Param::Friction => "friction coefficient μ",
            Param::Cohesion => "bond cohesion c̄",
            Param::FrictionAngle => "bond friction angle φ̄",
        }
    }

    /// Symbol with unit, for axes.
    pub fn axis(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "E* [GPa]",
            Param::StiffnessRatio => "κ* = kn/ks [-]",
            Param::Friction => "μ [-]",
            Param::Cohesion => "c̄ [MPa]",
            Param::FrictionAngle => "φ̄ [deg]",
        }
    }

    /// Paper section.
    pub fn section(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "4.1, Fig. 7",
            Param::StiffnessRatio => "4.2, Fig. 8",
            Param::Friction => "4.3, Fig. 9",
            Param::Cohesion => "4.4, Fig. 10–11",
            Param::FrictionAngle => "4.5, Fig. 12",
        }
    }

    /// Parameter path of [`crate::lab::params::set_parameter`] (the tied E* and κ* set the
    /// contact's and the bond's value together).
    pub fn path(self) -> &'static str {
        match self {
            Param::EffectiveModulus => "material.modulus_gpa",
            Param::StiffnessRatio => "material.stiffness_ratio",
            Param::Friction => "material.friction",
            Param::Cohesion => "material.bond_cohesion_mpa",
            Param::FrictionAngle => "material.bond_friction_angle_deg",
        }
    }

    /// The `[material]` keys the parameter sets, as `material.<key>` paths (first the named one).
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            Param::EffectiveModulus => {
                &["material.contact_modulus_gpa", "material.bond_modulus_gpa"]
            }
            Param::StiffnessRatio => &[
                "material.contact_stiffness_ratio",
                "material.bond_stiffness_ratio",
            ],
            Param::Friction => &["material.friction"],
            Param::Cohesion => &["material.bond_cohesion_mpa"],
            Param::FrictionAngle => &["material.bond_friction_angle_deg"],
        }
    }

    /// `cfg` at the swept value `x`. E* is read as a multiple of the low end of its range,
    /// applied to the baseline's own E* and Ē* (which differ, so the tied path, which sets both
    /// to one value, is not used for it); the others are set through [`Param::path`].
    pub fn apply(self, cfg: &mut RunConfig, x: f64) -> Result<()> {
        if self == Param::EffectiveModulus {
            let low = self.range().0;
            for key in self.keys() {
                let base = get_parameter(cfg, key)?;
                set_parameter(cfg, key, base * x / low)?;
            }
            return Ok(());
        }
        set_parameter(cfg, self.path(), x)
    }

    /// Swept range: the paper's (`sweep.<key>.range`), or [`FRICTION_ANGLE_RANGE_DEG`] for φ̄.
    pub fn range(self) -> (f64, f64) {
        reference::get(&format!("sweep.{}.range", self.key()))
            .and_then(|e| Some((e.from?, e.to?)))
            .unwrap_or(FRICTION_ANGLE_RANGE_DEG)
    }

    /// `n` values evenly spaced over [`Param::range`] (rounded to 6 significant digits).
    pub fn values(self, n: usize) -> Vec<f64> {
        let (a, b) = self.range();
        linspace(a, b, n)
    }
}

/// `n` evenly spaced values from `a` to `b` (n ≥ 2), rounded to 6 significant digits.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n)
        .map(|k| round_sig(a + (b - a) * k as f64 / (n - 1) as f64, 6))
        .collect()
}

/// Round to `d` significant digits.
pub fn round_sig(v: f64, d: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let m = 10f64.powi(d - 1 - v.abs().log10().floor() as i32);
    (v * m).round() / m
}

/// One sweep of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// The parameter.
    pub param: Param,
    /// Its values.
    pub values: Vec<f64>,
}

/// How σ̄c moves during the cohesion calibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TensileMode {
    /// σ̄c as configured (c̄ alone is adjusted: the paper's wording).
    Fixed,
    /// σ̄c = c̄ × (configured σ̄c / configured c̄).
    Tied,
}

impl TensileMode {
    /// Both.
    pub const ALL: [TensileMode; 2] = [TensileMode::Fixed, TensileMode::Tied];

    pub(super) fn tag(self) -> &'static str {
        match self {
            TensileMode::Fixed => "tfix",
            TensileMode::Tied => "ttied",
        }
    }

    pub(super) fn words(self) -> &'static str {
        match self {
            TensileMode::Fixed => "c̄ alone (σ̄c as configured)",
            TensileMode::Tied => "c̄ with σ̄c = c̄",
        }
    }
}

/// The cyclic-saturation part of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CyclicPlan {
    /// Calibration tolerance on the UCS [-].
    pub tolerance: f64,
    /// Largest number of UCS runs per calibration (target × mode).
    pub max_runs: usize,
    /// c̄ values [MPa] run by `--jobs` instead of the iterative calibration (both modes).
    pub grid_mpa: Vec<f64>,
    /// Tensile modes to calibrate.
    pub modes: Vec<TensileMode>,
}

/// A calibration target: the measured UCS after N saturation cycles (from the reference).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CyclicTarget {
    /// Saturation cycles.
    pub cycles: u32,
    /// Measured UCS [MPa].
    pub ucs_mpa: f64,
    /// Measured Young's modulus [GPa].
    pub youngs_gpa: f64,
}

/// The two targets the text gives (N = 0 and N = 5, `cyclic.peak`/`cyclic.youngs`).
pub fn cyclic_targets() -> Vec<CyclicTarget> {
    let p = reference::get("cyclic.peak");
    let e = reference::get("cyclic.youngs");
    let (Some(p), Some(e)) = (p, e) else {
        return vec![];
    };
    let mut out = Vec::new();
    if let (Some(u), Some(y)) = (p.from, e.from) {
        out.push(CyclicTarget {
            cycles: 0,
            ucs_mpa: u,
            youngs_gpa: y,
        });
    }
    if let (Some(u), Some(y)) = (p.to, e.to) {
        out.push(CyclicTarget {
            cycles: 5,
            ucs_mpa: u,
            youngs_gpa: y,
        });
    }
    out
}

/// Everything `reproduce` runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Quick mode.
    pub quick: bool,
    /// GPM base config.
    pub gpm: RunConfig,
    /// HPM base config (None: no HPM runs).
    pub hpm: Option<RunConfig>,
    /// Baseline confinements of the GPM [MPa].
    pub gpm_baseline_mpa: Vec<f64>,
    /// Baseline confinements of the HPM [MPa].
    pub hpm_baseline_mpa: Vec<f64>,
    /// Sweep confinement [MPa].
    pub sweep_confinement_mpa: f64,
    /// The sweeps (run for the GPM and, if present, the HPM).
    pub sweeps: Vec<SweepPlan>,
    /// Cyclic-saturation calibration (None: skipped).
    pub cyclic: Option<CyclicPlan>,
    /// Largest axial strain of the triaxial runs [-].
    pub max_axial_strain: f64,
    /// Largest axial strain of the UCS runs [-].
    pub ucs_max_axial_strain: f64,
}

pub(super) fn base_config(text: &str, origin: &str) -> RunConfig {
    RunConfig::from_toml(text, origin).expect("shipped configs are valid (tests/configs.rs)")
}

impl Plan {
    /// The full study: the paper's specimens (scale 1), 5 points per sweep, both models at 3/6/9 MPa.
    pub fn full() -> Self {
        Self {
            quick: false,
            gpm: base_config(crate::lab::study::DEFAULT_CONFIG, "configs/gpm-paper.toml"),
            hpm: Some(base_config(HPM_CONFIG, "configs/hpm-paper.toml")),
            gpm_baseline_mpa: vec![3.0, 6.0, 9.0],
            hpm_baseline_mpa: vec![3.0, 6.0, 9.0],
            sweep_confinement_mpa: SWEEP_CONFINEMENT_MPA,
            sweeps: Param::ALL
                .iter()
                .map(|&p| SweepPlan {
                    param: p,
                    values: p.values(5),
                })
                .collect(),
            cyclic: Some(CyclicPlan {
                tolerance: 0.01,
                max_runs: 8,
                grid_mpa: vec![
                    2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.5, 15.0, 20.0, 30.0, 50.0, 75.0,
                    100.0, 125.0, 150.0, 200.0,
                ],
                modes: TensileMode::ALL.to_vec(),
            }),
            max_axial_strain: MAX_AXIAL_STRAIN,
            ucs_max_axial_strain: UCS_MAX_AXIAL_STRAIN,
        }
    }

    /// `--quick`: scale [`QUICK_SCALE`], 3 points per sweep, HPM baseline at 3 MPa only, 3 %
    /// calibration tolerance with at most 5 runs per calibration.
    pub fn quick() -> Self {
        let mut p = Self::full();
        p.quick = true;
        p.set_scale(QUICK_SCALE);
        p.set_points(3).expect("3 points");
        p.hpm_baseline_mpa = vec![3.0];
        if let Some(c) = &mut p.cyclic {
            c.tolerance = 0.03;
            c.max_runs = 5;
            c.grid_mpa = vec![3.0, 5.0, 7.5, 10.0, 15.0, 25.0, 50.0, 100.0, 150.0];
        }
        p
    }

    /// Set the specimen scale of both models.
    pub fn set_scale(&mut self, s: f64) {
        self.gpm.specimen.scale = s;
        if let Some(h) = &mut self.hpm {
            h.specimen.scale = s;
        }
    }

    /// Apply `--scale` / `--rate` to both models (validated like config values).
    pub fn apply_overrides(&mut self, o: &crate::lab::overrides::Overrides) -> Result<()> {
        o.apply(&mut self.gpm)?;
        if let Some(h) = &mut self.hpm {
            o.apply(h)?;
        }
        Ok(())
    }

    /// Set the number of points of every sweep (≥ 2).
    pub fn set_points(&mut self, n: usize) -> Result<()> {
        if n < 2 {
            return Err(crate::error::invalid(
                "--points",
                n,
                "at least 2 points per sweep",
            ));
        }
        for s in &mut self.sweeps {
            s.values = s.param.values(n);
        }
        Ok(())
    }

    /// Kinds in the plan (GPM, then HPM if present).
    pub fn kinds(&self) -> Vec<SpecimenKind> {
        let mut k = vec![SpecimenKind::Gpm];
        if self.hpm.is_some() {
            k.push(SpecimenKind::Hpm);
        }
        k
    }

    /// Base config of a kind.
    pub fn base(&self, kind: SpecimenKind) -> Option<&RunConfig> {
        match kind {
            SpecimenKind::Gpm => Some(&self.gpm),
            SpecimenKind::Hpm => self.hpm.as_ref(),
        }
    }

    pub(super) fn baseline_mpa(&self, kind: SpecimenKind) -> &[f64] {
        match kind {
            SpecimenKind::Gpm => &self.gpm_baseline_mpa,
            SpecimenKind::Hpm => &self.hpm_baseline_mpa,
        }
    }

    /// One triaxial run of `kind` with `material` at σ3.
    pub fn triaxial(
        &self,
        kind: SpecimenKind,
        material: &MaterialConfig,
        sigma3: f64,
        id: String,
    ) -> Option<RunSpec> {
        let mut cfg = self.base(kind)?.clone();
        cfg.material = material.clone();
        cfg.test.kind = TestKind::Triaxial;
        cfg.test.confining_mpa = vec![sigma3];
        cfg.test.max_axial_strain = self.max_axial_strain;
        cfg.engine.threads = 1;
        cfg.name = id.clone();
        Some(RunSpec {
            id,
            kind,
            config: cfg,
        })
    }

    /// One GPM UCS run with bond cohesion `c` [MPa].
    pub fn ucs(&self, c: f64, mode: TensileMode) -> RunSpec {
        let mut cfg = self.gpm.clone();
        let ratio = cfg.material.bond_tensile_strength_mpa / cfg.material.bond_cohesion_mpa;
        cfg.material.bond_cohesion_mpa = c;
        if mode == TensileMode::Tied {
            cfg.material.bond_tensile_strength_mpa = round_sig(c * ratio, 6);
        }
        cfg.test.kind = TestKind::Ucs;
        cfg.test.confining_mpa = vec![];
        cfg.test.max_axial_strain = self.ucs_max_axial_strain;
        cfg.engine.threads = 1;
        let id = format!("gpm-ucs-coh_{}-{}", fmt_id(c), mode.tag());
        cfg.name = id.clone();
        RunSpec {
            id,
            kind: SpecimenKind::Gpm,
            config: cfg,
        }
    }

    /// The runs of one sweep for one kind (values in order).
    pub fn sweep_runs(&self, sweep: &SweepPlan, kind: SpecimenKind) -> Result<Vec<RunSpec>> {
        let Some(base) = self.triaxial(
            kind,
            &self
                .base(kind)
                .map(|b| b.material.clone())
                .unwrap_or_default(),
            self.sweep_confinement_mpa,
            String::new(),
        ) else {
            return Ok(vec![]);
        };
        sweep
            .values
            .iter()
            .map(|&x| {
                let id = format!(
                    "{}-{}_{}-s3_{}",
                    kind_key(kind),
                    sweep.param.key(),
                    fmt_id(x),
                    fmt_id(self.sweep_confinement_mpa)
                );
                let mut config = base.config.clone();
                config.name = id.clone();
                sweep.param.apply(&mut config, x)?;
                Ok(RunSpec { id, kind, config })
            })
            .collect()
    }

    /// Every run with a fixed config (baselines and sweeps), identical runs merged (first id kept).
    pub fn fixed_runs(&self) -> Result<Vec<RunSpec>> {
        let mut out: Vec<RunSpec> = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut push = |r: RunSpec, out: &mut Vec<RunSpec>| {
            if seen.insert(r.key()) {
                out.push(r);
            }
        };
        for kind in self.kinds() {
            let m = self.base(kind).expect("kind in plan").material.clone();
            for &s in self.baseline_mpa(kind) {
                let id = format!("{}-base-s3_{}", kind_key(kind), fmt_id(s));
                if let Some(r) = self.triaxial(kind, &m, s, id) {
                    push(r, &mut out);
                }
            }
        }
        for kind in self.kinds() {
            for s in &self.sweeps {
                for r in self.sweep_runs(s, kind)? {
                    push(r, &mut out);
                }
            }
        }
        Ok(out)
    }

    /// The UCS grid of `--jobs` (both modes), identical runs merged.
    pub fn grid_runs(&self) -> Vec<RunSpec> {
        let Some(c) = &self.cyclic else {
            return vec![];
        };
        let mut out: Vec<RunSpec> = Vec::new();
        for &mode in &c.modes {
            for &v in &c.grid_mpa {
                let r = self.ucs(v, mode);
                if !out.iter().any(|o| o.key() == r.key()) {
                    out.push(r);
                }
            }
        }
        out
    }
}

/// "gpm" / "hpm".
pub fn kind_key(k: SpecimenKind) -> &'static str {
    match k {
        SpecimenKind::Gpm => "gpm",
        SpecimenKind::Hpm => "hpm",
    }
}

pub(super) fn kind_upper(k: SpecimenKind) -> &'static str {
    match k {
        SpecimenKind::Gpm => "GPM",
        SpecimenKind::Hpm => "HPM",
    }
}

/// Shortest text of a value for ids ("0.2", "10", "12.5").
pub(super) fn fmt_id(v: f64) -> String {
    format!("{}", round_sig(v, 6))
}

/// One run: a study config with a single test.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Readable unique id (also the run's folder name).
    pub id: String,
    /// Specimen kind.
    pub kind: SpecimenKind,
    /// The config (one confinement, engine threads 1).
    pub config: RunConfig,
}

impl RunSpec {
    /// Identity of the run: kind, material and test protocol (two runs with the same key give the
    /// same result on the same specimen).
    pub fn key(&self) -> String {
        run_key(self.kind, &self.config)
    }

    /// The test's σ3 [MPa] (0 for UCS).
    pub fn sigma3(&self) -> f64 {
        self.config.test.confinements_mpa()[0]
    }
}

/// See [`RunSpec::key`].
pub fn run_key(kind: SpecimenKind, cfg: &RunConfig) -> String {
    serde_json::to_string(&(kind, &cfg.material, &cfg.test)).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab::sweep::{SweepSpec, expand};

    /// The same runs as a `[sweep]` table over the parameter's keys gives (E*: its values read as
    /// multiples of the low end, applied to the baseline's E* and Ē*).
    #[test]
    fn sweep_configs_equal_a_sweep_table_expansion() {
        for plan in [Plan::full(), Plan::quick()] {
            for kind in plan.kinds() {
                for sw in &plan.sweeps {
                    let runs = plan.sweep_runs(sw, kind).unwrap();
                    let base = plan
                        .triaxial(
                            kind,
                            &plan.base(kind).unwrap().material,
                            plan.sweep_confinement_mpa,
                            String::new(),
                        )
                        .unwrap();
                    let keys = sw.param.keys();
                    let spec = SweepSpec {
                        parameter: keys[0].into(),
                        values: sw.values.clone(),
                        also: keys[1..].iter().map(|k| k.to_string()).collect(),
                    };
                    let jobs = expand(&base.config, &spec, "test").unwrap();
                    assert_eq!(jobs.len(), runs.len());
                    let (ec, eb) = (
                        base.config.material.contact_modulus_gpa,
                        base.config.material.bond_modulus_gpa,
                    );
                    let low = Param::EffectiveModulus.range().0;
                    for (mut j, r) in jobs.into_iter().zip(&runs) {
                        if sw.param == Param::EffectiveModulus {
                            j.config.material.contact_modulus_gpa = ec * j.value / low;
                            j.config.material.bond_modulus_gpa = eb * j.value / low;
                        }
                        j.config.name = r.id.clone();
                        assert_eq!(j.config, r.config, "{}", r.id);
                        assert_eq!(
                            serde_json::to_string(&j.config).unwrap(),
                            serde_json::to_string(&r.config).unwrap()
                        );
                    }
                }
            }
        }
    }
}

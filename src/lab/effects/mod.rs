//! Physical effects: optional pieces of physics that a model switches on in its config, each in one
//! file of this folder and one line of the [`effects!`] list below.
//!
//! An effect acts through (any of) the three hooks of the engine's [`EffectHooks`], all applied
//! when a test is set up ([`crate::engine::SimulationBuilder::effects`]), never inside the step
//! loop:
//! - [`EffectHooks::assign_bond`]: parameter assignment of one parallel bond (its strengths and
//!   stiffnesses, or no bond at all), given the pair's positions, radii and a per-pair seed;
//! - [`EffectHooks::contact_law`]: the contact law (Hertz–Mindlin stiffness, rolling resistance);
//! - [`EffectHooks::material`]: the material constants before anything else is assigned.
//!
//! [`Effect`] implements [`EffectHooks`] by dispatching to its variant, with [`validate_all`] as
//! the check of a list.
//!
//! Each effect also lists its fit parameters ([`FitParameter`], with units and a search range)
//! so `rockdem diagnose` and `rockdem calibrate` can fit it, says which feature of a residual it can
//! explain, and states how it maps onto the YADE and LIGGGHTS decks.
//!
//! In a config file effects are an array of tables, e.g.
//! ```toml
//! [[effects]]
//! kind = "strength_scatter"
//! distribution = "weibull"
//! weibull_modulus = 4.0
//! ```
//! Per-bond randomness comes from [`pair_uniform`], a hash of (effect seed, i, j): the same pair
//! gets the same draw whatever the thread count or the order of installation.

pub mod bond_stiffness_scatter;
pub mod crack_closure;
pub mod hertz_stiffness;
pub mod layer_anisotropy;
pub mod partial_bonding;
pub mod rolling_resistance;
pub mod strength_scatter;
pub mod stress_stiffening;

use crate::engine::assign::BondParams;
use crate::engine::laws::ContactLaw;
use crate::error::{Result, invalid};
use crate::lab::config::Material;
use serde::{Deserialize, Serialize};

pub use crate::engine::effect::{
    BondSite, EffectHooks, assign_bond_with, contact_law_with, material_with,
};

/// A parameter an effect exposes to fitting.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitParameter {
    /// Config key (with its unit in the name).
    pub name: &'static str,
    /// Current value.
    pub value: f64,
    /// Search range [lower, upper].
    pub lower: f64,
    /// Upper end of the search range.
    pub upper: f64,
    /// Search on a logarithmic scale (for parameters spanning decades).
    pub log_scale: bool,
}

/// How an effect is represented in the generated decks. Each text starts with `exact` (the deck
/// carries the effect as rockdem runs it), `not mapped` or `not applicable`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct DeckSupport {
    /// YADE JCFpm deck.
    pub yade: &'static str,
    /// LIGGGHTS-PUBLIC deck.
    pub liggghts: &'static str,
}

impl DeckSupport {
    /// Whether the YADE deck carries the effect.
    pub fn in_yade(&self) -> bool {
        self.yade.starts_with("exact")
    }
}

/// The behaviour of one physical effect: its engine hooks ([`EffectHooks`]) plus what fitting,
/// diagnosis and the decks need. Implement both in one file and add one line to [`effects!`].
pub trait PhysicalEffect: EffectHooks {
    /// One line with the parameter values and units.
    fn describe(&self) -> String;
    /// The feature of a model–measurement residual this effect can explain (for `diagnose`).
    fn explains(&self) -> &'static str;
    /// Parameters for fitting, with their current values.
    fn parameters(&self) -> Vec<FitParameter>;
    /// Set a fit parameter by name.
    fn set_parameter(&mut self, name: &str, value: f64) -> Result<()>;
    /// Deck mapping.
    fn deck_support(&self) -> DeckSupport;
}

/// Declares [`Effect`] (one variant per effect, `kind = "<snake_case name>"` in configs) and its
/// dispatch to [`PhysicalEffect`]. The one place a new effect is registered.
macro_rules! effects {
    ($($(#[$doc:meta])* $variant:ident($ty:ty)),* $(,)?) => {
        /// A physical effect switched on in a model (see the module docs).
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(tag = "kind", rename_all = "snake_case")]
        pub enum Effect {
            $($(#[$doc])* $variant($ty)),*
        }

        impl Effect {
            /// Every known effect with its default parameters (the candidates of `diagnose`).
            pub fn catalogue() -> Vec<Effect> {
                vec![$(Effect::$variant(<$ty>::default())),*]
            }

            /// The effect's behaviour.
            pub fn get(&self) -> &dyn PhysicalEffect {
                match self {
                    $(Effect::$variant(e) => e),*
                }
            }

            /// The effect's behaviour, mutable (to set fit parameters).
            pub fn get_mut(&mut self) -> &mut dyn PhysicalEffect {
                match self {
                    $(Effect::$variant(e) => e),*
                }
            }
        }
    };
}

effects! {
    /// Hertz–Mindlin contact stiffness ([`hertz_stiffness`]).
    HertzStiffness(hertz_stiffness::HertzStiffness),
    /// A fraction of the bondable pairs left unbonded ([`partial_bonding`]).
    PartialBonding(partial_bonding::PartialBonding),
    /// Seeded per-bond strength scatter ([`strength_scatter`]).
    StrengthScatter(strength_scatter::StrengthScatter),
    /// Rolling resistance at contacts ([`rolling_resistance`]).
    RollingResistance(rolling_resistance::RollingResistance),
    /// Weak bonds across print-layer planes ([`layer_anisotropy`]).
    LayerAnisotropy(layer_anisotropy::LayerAnisotropy),
    /// Seeded log-normal bond-stiffness scatter ([`bond_stiffness_scatter`]; walkthrough in docs/engine.md).
    BondStiffnessScatter(bond_stiffness_scatter::BondStiffnessScatter),
    /// Contacts soft until an initial overlap has closed ([`crack_closure`]).
    CrackClosure(crack_closure::CrackClosure),
    /// Contacts and compressed bonds stiffening with their stress ([`stress_stiffening`]).
    StressStiffening(stress_stiffening::StressStiffening),
}

impl Effect {
    /// The config `kind` of this effect (e.g. `"strength_scatter"`).
    pub fn kind(&self) -> String {
        let v = serde_json::to_value(self).expect("effects serialise");
        v.get("kind")
            .and_then(|k| k.as_str())
            .unwrap_or("?")
            .to_string()
    }
}

impl EffectHooks for Effect {
    fn validate(&self) -> Result<()> {
        self.get().validate()
    }

    fn validate_list(effects: &[Self]) -> Result<()> {
        validate_all(effects)
    }

    fn material(&self, material: &mut Material) {
        self.get().material(material);
    }

    fn contact_law(&self, law: &mut ContactLaw) {
        self.get().contact_law(law);
    }

    fn assign_bond(&self, site: &BondSite, params: &mut BondParams) -> bool {
        self.get().assign_bond(site, params)
    }
}

/// Validate a list of effects: each one, no kind twice, and at most one that replaces the
/// contact stiffness model (Hertz–Mindlin, crack closure and stress stiffening are alternatives,
/// not additions).
pub fn validate_all(effects: &[Effect]) -> Result<()> {
    let sets_stiffness = |e: &Effect| {
        let mut law = ContactLaw::LINEAR;
        e.get().contact_law(&mut law);
        law.stiffness != ContactLaw::LINEAR.stiffness
    };
    let stiffness: Vec<String> = effects
        .iter()
        .filter(|e| sets_stiffness(e))
        .map(|e| e.kind())
        .collect();
    if stiffness.len() > 1 {
        return Err(invalid(
            "effects.kind",
            stiffness.join(" + "),
            "at most one effect that replaces the contact stiffness model",
        ));
    }
    validate_each_once(effects)
}

/// Validate each effect of a list, and that no kind is named twice.
pub fn validate_each_once(effects: &[Effect]) -> Result<()> {
    for (k, e) in effects.iter().enumerate() {
        e.get().validate()?;
        if effects[..k].iter().any(|o| o.kind() == e.kind()) {
            return Err(invalid(
                "effects.kind",
                e.kind(),
                "each effect at most once (this one is named twice)",
            ));
        }
    }
    Ok(())
}

/// SplitMix64 finaliser: a well-mixed 64-bit hash.
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform number in (0, 1) for the pair (i, j), stream `stream` of an effect seeded `seed`:
/// deterministic and independent of the installation order.
pub fn pair_uniform(seed: u64, stream: u64, i: u32, j: u32) -> f64 {
    let h = mix64(mix64(mix64(seed) ^ stream) ^ ((u64::from(i) << 32) | u64::from(j)));
    // 53 random bits, shifted off 0.
    ((h >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// Standard normal number for the pair (Box–Muller on two pair-uniform streams).
pub fn pair_normal(seed: u64, i: u32, j: u32) -> f64 {
    let u1 = pair_uniform(seed, 1, i, j);
    let u2 = pair_uniform(seed, 2, i, j);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Look up a fit parameter name, or an error listing the valid ones.
pub(crate) fn unknown_parameter(effect: &str, name: &str, known: &[&str]) -> crate::error::Error {
    invalid(
        &format!("{effect}.{name}"),
        name,
        &format!("one of: {}", known.join(", ")),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every deck text starts with one of the three words [`DeckSupport::in_yade`] and the
    /// decks rely on, and the YADE-mapped effects are the bond-level ones the JCFpm deck writes
    /// per contact.
    #[test]
    fn every_deck_text_says_exact_not_mapped_or_not_applicable() {
        for e in Effect::catalogue() {
            let d = e.get().deck_support();
            for text in [d.yade, d.liggghts] {
                assert!(
                    ["exact", "not mapped", "not applicable"]
                        .iter()
                        .any(|w| text.starts_with(w)),
                    "{}: {text}",
                    e.kind()
                );
            }
        }
        let mut in_yade: Vec<String> = Effect::catalogue()
            .iter()
            .filter(|e| e.get().deck_support().in_yade())
            .map(|e| e.kind().to_string())
            .collect();
        in_yade.sort();
        assert_eq!(
            in_yade,
            [
                "bond_stiffness_scatter",
                "layer_anisotropy",
                "partial_bonding",
                "strength_scatter"
            ]
        );
    }
}

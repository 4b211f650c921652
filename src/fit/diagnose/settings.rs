//! Candidate settings: what the user knows of an effect before fitting it.
//!
//! Each candidate of the diagnosis is a catalogue effect at its default settings, and only its
//! first fit parameter is fitted (e.g. `layer_anisotropy.strength_factor`). Some settings are
//! facts of the specimen, not unknowns: the layer thickness and normal a specimen was printed
//! with, or the seed of a scatter. A settings file gives them as `[[effects]]` blocks, in the
//! schema of a model's effects, and each block replaces the catalogue's default of its kind:
//!
//! ```toml
//! [[effects]]
//! kind = "layer_anisotropy"
//! layer_thickness_mm = 1.5      # the printer's layer
//! layer_normal = [0.0, 0.0, 1.0]
//! ```
//!
//! The fitted parameter starts at the block's value. Kinds not named keep the catalogue's
//! defaults. A kind may be named once; every block is validated as a model's effect is.

use crate::error::{Context, Result};
use crate::lab::effects::Effect;
use crate::{bail, err};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SettingsFile {
    effects: Vec<Effect>,
}

/// Parse and validate candidate settings; `origin` names the text in errors.
pub fn parse(text: &str, origin: &str) -> Result<Vec<Effect>> {
    let file: SettingsFile =
        toml::from_str(text).map_err(|e| err!("candidate settings {origin}: {e}"))?;
    crate::lab::effects::validate_each_once(&file.effects)
        .with_context(|| format!("candidate settings {origin}"))?;
    Ok(file.effects)
}

/// Read and validate a candidate-settings file.
pub fn read(path: &Path) -> Result<Vec<Effect>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| err!("candidate settings {}: {e}", path.display()))?;
    parse(&text, &path.display().to_string())
}

/// Every kind given settings must be a candidate (`candidates` empty: the whole catalogue) and
/// not an effect the model already has (`in_model`), where the settings would not be used.
pub fn check(settings: &[Effect], candidates: &[String], in_model: &[Effect]) -> Result<()> {
    for k in settings.iter().map(Effect::kind) {
        if !candidates.is_empty() && !candidates.contains(&k) {
            bail!("candidate settings are given for `{k}`, which is not among the candidates");
        }
        if in_model.iter().any(|e| e.kind() == k) {
            bail!(
                "candidate settings are given for `{k}`, which the model already has (its \
                 settings are the model's)"
            );
        }
    }
    Ok(())
}

/// The candidate of `kind`: the user's block where one is given, else the catalogue's default.
pub fn prototype(default: Effect, settings: &[Effect]) -> Effect {
    let kind = default.kind();
    settings
        .iter()
        .find(|e| e.kind() == kind)
        .cloned()
        .unwrap_or(default)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_block_replaces_the_catalogue_default_of_its_kind_only() {
        let s = parse(
            "[[effects]]\nkind = \"layer_anisotropy\"\nlayer_thickness_mm = 1.5\n",
            "t",
        )
        .unwrap();
        let json = |e: &Effect| serde_json::to_value(e).unwrap();
        for default in Effect::catalogue() {
            let p = prototype(default.clone(), &s);
            assert_eq!(p.kind(), default.kind());
            if default.kind() == "layer_anisotropy" {
                assert_eq!(json(&p)["layer_thickness_mm"], 1.5);
                // The other settings keep their defaults.
                assert_eq!(
                    json(&p)["strength_factor"],
                    json(&default)["strength_factor"]
                );
            } else {
                assert_eq!(json(&p), json(&default));
            }
        }
    }

    #[test]
    fn unknown_keys_kinds_repeats_and_bad_values_are_refused_by_name() {
        let refused = |text: &str, says: &[&str]| {
            let e = format!("{:#}", parse(text, "settings.toml").unwrap_err());
            for s in says {
                assert!(e.contains(s), "{e:?} should name {s:?}");
            }
        };
        refused(
            "[[effects]]\nkind = \"layer_anisotropy\"\nlayer_thikness_mm = 1.5\n",
            &["settings.toml", "layer_thikness_mm"],
        );
        refused(
            "[[effects]]\nkind = \"weak_glue\"\n",
            &["settings.toml", "weak_glue"],
        );
        refused(
            "[[effects]]\nkind = \"strength_scatter\"\n[[effects]]\nkind = \"strength_scatter\"\n",
            &["settings.toml", "strength_scatter", "twice"],
        );
        refused(
            "[[effects]]\nkind = \"layer_anisotropy\"\nlayer_thickness_mm = -1.0\n",
            &["settings.toml", "layer_thickness_mm", "-1"],
        );
        refused("effect = 1\n", &["settings.toml", "effect"]);
        let s = parse("[[effects]]\nkind = \"strength_scatter\"\n", "t").unwrap();
        let e = check(&s, &["partial_bonding".into()], &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("strength_scatter") && e.contains("not among the candidates"));
        let e = check(&s, &[], &s).unwrap_err().to_string();
        assert!(e.contains("strength_scatter") && e.contains("already has"));
        assert!(check(&s, &[], &[]).is_ok());
        assert!(check(&s, &["strength_scatter".into()], &[]).is_ok());
    }
}

//! Model parameters addressed by name: the one way rockdem names a number of a study config, used
//! by `sweep`, `calibrate`, `diagnose`, `walk`, `fit`, `reproduce` and the history file.
//!
//! A name is
//! - a tied parameter ([`TIED_PARAMETERS`]: E* and Ē* together, κ* and κ̄* together, as the paper
//!   sweeps them),
//! - `effects.<kind>.<parameter>` (a parameter of one of the model's effects), or
//! - the dotted path of any numeric key of the config as written in TOML (`material.friction`,
//!   `specimen.seed`, `test.axial_strain_rate_per_s`, …). Whole-number keys take whole numbers.
//!
//! Setting validates the whole model, so a bad value names its field and range.

use crate::err;
use crate::error::Result;
use crate::lab::effects::Effect;
use crate::lab::study::RunConfig;

/// Names of the model parameters that can be set by [`set_parameter`] besides every numeric
/// `material.*` key: tied moduli and stiffness ratios as the paper sweeps them.
pub const TIED_PARAMETERS: &[(&str, &str)] = &[
    (
        "material.modulus_gpa",
        "E* of the contact and Ē* of the bond together (the paper's E*)",
    ),
    (
        "material.stiffness_ratio",
        "κ* of the contact and κ̄* of the bond together (the paper's κ*)",
    ),
];

/// Read a model parameter (any name of the module docs).
pub fn get_parameter(model: &RunConfig, name: &str) -> Result<f64> {
    match name {
        "material.modulus_gpa" => return Ok(model.material.bond_modulus_gpa),
        "material.stiffness_ratio" => return Ok(model.material.bond_stiffness_ratio),
        _ => {}
    }
    if let Some(rest) = name.strip_prefix("effects.") {
        let (kind, p) = rest
            .split_once('.')
            .ok_or_else(|| err!("`{name}`: expected effects.<kind>.<parameter>"))?;
        let e = find_effect(&model.effects, kind)
            .ok_or_else(|| err!("`{name}`: the model has no effect `{kind}`"))?;
        let v = serde_json::to_value(e)?;
        return v
            .get(p)
            .and_then(|x| x.as_f64())
            .ok_or_else(|| err!("`{name}`: effect `{kind}` has no numeric parameter `{p}`"));
    }
    let v = serde_json::to_value(model)?;
    leaf(&v, name)
        .and_then(|x| x.as_f64())
        .ok_or_else(|| unknown(name))
}

fn leaf<'a>(v: &'a serde_json::Value, name: &str) -> Option<&'a serde_json::Value> {
    name.split('.').try_fold(v, |node, key| node.get(key))
}

fn unknown(name: &str) -> crate::error::Error {
    let (section, _) = name.split_once('.').unwrap_or((name, ""));
    err!(
        "unknown model parameter `{name}`: no numeric `{name}` in the config (use a dotted key \
         of a number, e.g. material.friction or {section}.<key>; material.modulus_gpa, \
         material.stiffness_ratio; or effects.<kind>.<parameter>)"
    )
}

/// Every numeric key of the model with its value: config keys by their dotted paths, and effect
/// parameters as `effects.<kind>.<parameter>` (the tied names are not listed; they stand for
/// pairs of listed keys).
pub fn numeric_parameters(model: &RunConfig) -> Vec<(String, f64)> {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, f64)>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    let path = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&path, x, out);
                }
            }
            serde_json::Value::Number(n) => out.extend(n.as_f64().map(|x| (prefix.to_string(), x))),
            _ => {}
        }
    }
    let mut out = Vec::new();
    let mut m = model.clone();
    let effects = std::mem::take(&mut m.effects);
    walk(
        "",
        &serde_json::to_value(&m).expect("configs serialise"),
        &mut out,
    );
    for e in &effects {
        let v = serde_json::to_value(e).expect("effects serialise");
        walk(&format!("effects.{}", e.kind()), &v, &mut out);
    }
    out
}

/// `model` with E* and Ē* together (`material.modulus_gpa`) scaled by each of `factors`: twins
/// with no physical difference, whose misfits measure a bonded specimen's run-to-run scatter
/// (used by [`crate::fit::diagnose::diagnose`] and the hidden-effect tests).
pub fn modulus_twins(model: &RunConfig, factors: &[f64]) -> Result<Vec<RunConfig>> {
    let e0 = get_parameter(model, "material.modulus_gpa")?;
    factors
        .iter()
        .map(|f| {
            let mut m = model.clone();
            set_parameter(&mut m, "material.modulus_gpa", e0 * f)?;
            Ok(m)
        })
        .collect()
}

/// Set a model parameter (any name of the module docs); the result is validated.
pub fn set_parameter(model: &mut RunConfig, name: &str, value: f64) -> Result<()> {
    set_parameters(model, &[(name, value)])
}

/// Set several parameters, then validate the model once (a sweep's `also` keys move together).
pub fn set_parameters(model: &mut RunConfig, values: &[(&str, f64)]) -> Result<()> {
    for &(name, value) in values {
        set_unchecked(model, name, value)?;
    }
    if values.iter().any(|(n, _)| n.starts_with("specimen.")) {
        model.specimen.validate()?;
    }
    model.validate()?;
    Ok(())
}

fn set_unchecked(model: &mut RunConfig, name: &str, value: f64) -> Result<()> {
    match name {
        "material.modulus_gpa" => {
            model.material.bond_modulus_gpa = value;
            model.material.contact_modulus_gpa = value;
        }
        "material.stiffness_ratio" => {
            model.material.bond_stiffness_ratio = value;
            model.material.contact_stiffness_ratio = value;
        }
        _ => {
            if let Some(key) = name.strip_prefix("material.") {
                let mut v = serde_json::to_value(&model.material)?;
                match v.get_mut(key) {
                    Some(x) if x.is_number() => *x = number_like(x, name, value)?,
                    _ => return Err(unknown(name)),
                }
                model.material = serde_json::from_value(v)?;
            } else if let Some(rest) = name.strip_prefix("effects.") {
                let (kind, p) = rest
                    .split_once('.')
                    .ok_or_else(|| err!("`{name}`: expected effects.<kind>.<parameter>"))?;
                let e = model
                    .effects
                    .iter_mut()
                    .find(|e| e.kind() == kind)
                    .ok_or_else(|| err!("`{name}`: the model has no effect `{kind}`"))?;
                e.get_mut().set_parameter(p, value)?;
            } else {
                let mut v = serde_json::to_value(&*model)?;
                let x = name
                    .split('.')
                    .try_fold(&mut v, |node, key| node.get_mut(key))
                    .filter(|x| x.is_number())
                    .ok_or_else(|| unknown(name))?;
                *x = number_like(x, name, value)?;
                *model = serde_json::from_value(v)?;
            }
        }
    }
    Ok(())
}

/// `value` as a JSON number of the kind the key holds: a whole number for an integer key.
fn number_like(old: &serde_json::Value, name: &str, value: f64) -> Result<serde_json::Value> {
    if old.is_f64() {
        return Ok(serde_json::json!(value));
    }
    if value.fract() == 0.0 && value >= 0.0 && value <= u64::MAX as f64 {
        return Ok(serde_json::json!(value as u64));
    }
    Err(crate::error::invalid(name, value, "a whole number ≥ 0"))
}

/// The effect of this kind in a list.
pub fn find_effect<'a>(effects: &'a [Effect], kind: &str) -> Option<&'a Effect> {
    effects.iter().find(|e| e.kind() == kind)
}

/// A short stable hash of a model (for the history file).
pub fn model_hash(model: &RunConfig) -> String {
    let mut m = model.clone();
    m.name = String::new();
    m.output = Default::default();
    m.engine.threads = 1;
    format!(
        "{:016x}",
        crate::lab::study::fnv1a(serde_json::to_string(&m).expect("serialise").as_bytes())
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn any_numeric_config_key_is_a_parameter() {
        let mut m = RunConfig::default();
        set_parameter(&mut m, "test.axial_strain_rate_per_s", 0.25).unwrap();
        assert_eq!(m.test.axial_strain_rate_per_s, 0.25);
        assert_eq!(
            get_parameter(&m, "test.axial_strain_rate_per_s").unwrap(),
            0.25
        );
        set_parameter(&mut m, "specimen.seed", 7.0).unwrap();
        assert_eq!(m.specimen.seed, 7);
        let e = set_parameter(&mut m, "specimen.seed", 7.5)
            .unwrap_err()
            .to_string();
        assert!(e.contains("specimen.seed") && e.contains("7.5"), "{e}");
        let e = set_parameter(&mut m, "material.frictionn", 0.5)
            .unwrap_err()
            .to_string();
        assert!(e.contains("material.frictionn"), "{e}");
        let e = get_parameter(&m, "test.kind").unwrap_err().to_string();
        assert!(e.contains("test.kind"), "a string key is not a number: {e}");
    }

    #[test]
    fn tied_parameters_move_both_moduli_and_a_bad_value_names_its_field() {
        let mut m = RunConfig::default();
        set_parameter(&mut m, "material.modulus_gpa", 2.5).unwrap();
        assert_eq!(m.material.contact_modulus_gpa, 2.5);
        assert_eq!(m.material.bond_modulus_gpa, 2.5);
        let e = set_parameter(&mut m, "material.friction", -1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("friction") && e.contains("-1"), "{e}");
    }

    #[test]
    fn every_listed_parameter_reads_back_its_value() {
        let m = RunConfig::default();
        let all = numeric_parameters(&m);
        assert!(all.iter().any(|(k, _)| k == "material.friction"));
        assert!(all.iter().any(|(k, _)| k == "specimen.scale"));
        for (k, v) in all {
            assert_eq!(get_parameter(&m, &k).unwrap(), v, "{k}");
        }
    }
}

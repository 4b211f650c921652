//! Model parameters addressed by name: `material.<key>` (any numeric key of `[material]`), the
//! tied parameters ([`TIED_PARAMETERS`]) and `effects.<kind>.<parameter>`; read, set, and the
//! modulus twins used to scale stiffness without re-running.

use crate::error::Result;
use crate::lab::effects::Effect;
use crate::lab::study::RunConfig;
use crate::{bail, err};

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

/// Read a model parameter: `material.<key>` (any numeric key of `[material]`), a tied parameter
/// ([`TIED_PARAMETERS`]) or `effects.<kind>.<parameter>`.
pub fn get_parameter(model: &RunConfig, name: &str) -> Result<f64> {
    match name {
        "material.modulus_gpa" => return Ok(model.material.bond_modulus_gpa),
        "material.stiffness_ratio" => return Ok(model.material.bond_stiffness_ratio),
        "specimen.bond_gap_mm" => return Ok(model.specimen.bond_gap_mm),
        _ => {}
    }
    if let Some(key) = name.strip_prefix("material.") {
        let v = serde_json::to_value(&model.material)?;
        return v
            .get(key)
            .and_then(|x| x.as_f64())
            .ok_or_else(|| err!("unknown model parameter `{name}`: no numeric material.{key}"));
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
    bail!(
        "unknown model parameter `{name}` (use material.<key>, material.modulus_gpa, material.stiffness_ratio, specimen.bond_gap_mm or effects.<kind>.<parameter>)"
    )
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

/// Set a model parameter (see [`get_parameter`]); the result is validated.
pub fn set_parameter(model: &mut RunConfig, name: &str, value: f64) -> Result<()> {
    match name {
        "material.modulus_gpa" => {
            model.material.bond_modulus_gpa = value;
            model.material.contact_modulus_gpa = value;
        }
        "material.stiffness_ratio" => {
            model.material.bond_stiffness_ratio = value;
            model.material.contact_stiffness_ratio = value;
        }
        // The one specimen setting that does not change the packing: bonds are re-listed on it
        // (crate::lab::genesis::Specimen::with_bond_gap).
        "specimen.bond_gap_mm" => {
            model.specimen.bond_gap_mm = value;
            model.specimen.validate()?;
        }
        _ => {
            if let Some(key) = name.strip_prefix("material.") {
                let mut v = serde_json::to_value(&model.material)?;
                match v.get_mut(key) {
                    Some(x) if x.is_number() => *x = serde_json::json!(value),
                    _ => bail!("unknown model parameter `{name}`: no numeric material.{key}"),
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
                bail!("unknown model parameter `{name}`");
            }
        }
    }
    model.validate()?;
    Ok(())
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

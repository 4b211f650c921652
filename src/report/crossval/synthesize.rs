//! Laboratory data made by another engine: a model's tests run by YADE JCFpm on rockdem's deck
//! (`rockdem synthesize --engine yade`), one cross-validation run per confinement.
//!
//! The hidden effect travels in YADE's own terms, per contact from rockdem's installed bonds
//! ([`crate::lab::effects::DeckSupport`]): bonds left out (partial bonding), per-bond strengths
//! (strength scatter, layer anisotropy) and stiffnesses (bond-stiffness scatter). An effect the
//! deck does not carry is refused before any run, so no lab curve silently lacks it, and so is a
//! model whose bonds carry moments (`bond_moment_stiffness`): JCFpm transmits none, so YADE's
//! curves would be those of the moment-free model (physics notes §2). The curves
//! are YADE's, with JCFpm's contact law (one spring, one Mohr–Coulomb limit; physics notes §2), so
//! a rockdem model fitted to them meets a truth from another engine.

use super::{RunStatus, run_crossval_on};
use crate::decks::{CrossvalConfig, EngineName};
use crate::error::Result;
use crate::exec::Executor;
use crate::lab::simulate::ModelTest;
use crate::lab::study::RunConfig;
use std::cmp::Ordering;
use std::path::Path;

/// Effects of `model` that the YADE deck does not carry.
pub fn unmapped_in_yade(model: &RunConfig) -> Vec<String> {
    model
        .effects
        .iter()
        .filter(|e| !e.get().deck_support().in_yade())
        .map(|e| format!("{} ({})", e.kind(), e.get().deck_support().yade))
        .collect()
}

/// Run `model` in YADE at every σ3 of `sigma3_mpa`; the runs go into `work/s3-<σ3>` (a folder
/// rockdem claims, one cross-validation folder per confinement).
pub fn yade_tests(
    model: &RunConfig,
    sigma3_mpa: &[f64],
    work: &Path,
    executor: &Executor,
) -> Result<Vec<ModelTest>> {
    let unmapped = unmapped_in_yade(model);
    crate::ensure!(
        unmapped.is_empty(),
        "synthesize --engine yade: the YADE deck does not carry {}; choose effects it maps \
         (partial_bonding, strength_scatter, bond_stiffness_scatter, layer_anisotropy) or \
         --engine rockdem",
        unmapped.join(", ")
    );
    crate::ensure!(
        !model.material.bond_moment_stiffness,
        "synthesize --engine yade: material.bond_moment_stiffness = true (moment_contribution_factor \
         = {}): rockdem's bond carries bending and twisting moments, YADE JCFpm carries none, so \
         YADE's curves would be those of another model than this one; set \
         material.bond_moment_stiffness = false and material.moment_contribution_factor = 0 \
         (allowed for --engine yade: false), the model both engines run",
        model.material.moment_contribution_factor
    );
    crate::ensure!(
        model.material.bonded,
        "synthesize --engine yade: the model is unbonded; YADE plays the laboratory for bonded \
         models (JCFpm)"
    );
    if let Some(s) = sigma3_mpa
        .iter()
        .find(|s| s.partial_cmp(&&0.0) != Some(Ordering::Greater))
    {
        crate::bail!(
            "synthesize --engine yade: sigma3 = {s} MPa is out of range: the YADE deck runs \
             triaxial tests (sigma3 > 0)"
        );
    }
    crate::lab::run_dir::claim_folder(work, "synthesize", &model.name)?;
    let mut tests = Vec::with_capacity(sigma3_mpa.len());
    for &s in sigma3_mpa {
        let xv = CrossvalConfig {
            sigma3_mpa: Some(s),
            diagnose_bond_moments: false,
            ..CrossvalConfig::default()
        };
        let dir = work.join(format!("s3-{s}"));
        let report = run_crossval_on(model, &xv, &[EngineName::Yade], &dir, false, executor)?;
        let yade = report
            .outcome("yade")
            .ok_or_else(|| crate::err!("synthesize: no YADE run at sigma3 = {s} MPa"))?;
        if yade.status != RunStatus::Ok {
            crate::bail!(
                "synthesize: YADE at sigma3 = {s} MPa: {} (files in {})",
                yade.status.message(),
                yade.dir.display()
            );
        }
        let cracks = yade
            .metrics
            .and_then(|m| Some((m.cracks_tensile?, m.cracks_shear?)))
            .unwrap_or((0, 0));
        tests.push(ModelTest::from_curve(s, yade.curve.clone(), cracks));
    }
    Ok(tests)
}

//! `rockdem walk`: the measurement → diagnosis loop as one report command. From a model a user
//! wrote, against measurements:
//!
//! 1. **as given**: the model on every packing;
//! 2. **calibration sequence** (unless `sequence_evaluations` is 0): E*, κ*, the bond strengths,
//!    μ with φ̄, and σ̄c solved together against E, ν, the peak and the σ1–σ3 slope
//!    ([`crate::fit::sequence`]); kept when it lowers the misfit;
//! 3. **calibrated**: from the kept model, the micro-parameters
//!    ([`crate::fit::calibrate::default_parameters`]: E* and Ē* together, c̄, σ̄c, κ*, μ, φ̄)
//!    fitted by CMA-ES and polished ([`crate::fit::diagnose::fit_parameters`]);
//! 4. **diagnose** the calibrated model ([`crate::fit::diagnose::diagnose`]); when an effect explains
//!    what re-calibration cannot (alone, or first of effects the data do not tell apart, which the
//!    step's label then names), add it with its fitted values and **re-calibrate** every
//!    micro-parameter together with the effect's parameter (sequence, then CMA-ES); then diagnose
//!    again, up to `max_effects` effects. An effect whose re-calibrated model does not lower the mean misfit is
//!    reported as not helping and is not kept. When no effect is diagnosed, the diagnosis's own
//!    re-fit of the base is the last step if it lowered the misfit.
//!
//! 5. optionally, **at another scale** ([`finish_at_scale`], e.g. full size after a search on
//!    reduced specimens): every step's model re-run there, and the last kept model of every set
//!    of effects re-calibrated there by the calibration sequence.
//!
//! Every step is run on the same packings (genesis seeds) and reported as mean ± sd: the misfit,
//! q_peak, E and ν at each σ3 with their errors, and the Mohr–Coulomb c and φ of each packing's
//! peaks ([`crate::lab::curve::mohr_coulomb`]). Outputs: `walk.json`, `report.md`, `misfit.svg` (the
//! error history), `overlay-<quantity>.svg` (model and lab values against σ3), one
//! `step-<n>.toml` per step; at another scale also `finish-misfit.svg`,
//! `finish-overlay-<quantity>.svg` and `finish.toml` (the kept model of least misfit there). Runs
//! are cached in `<out>/cache`: the same command again resumes.
//!
//! The packings are made once, from the starting model, and every step is tested on them (common
//! random numbers: steps differ by their parameters only). Genesis depends on the material (the
//! servo walls bring the packing to its locked-in stress through the contact stiffness), so every
//! model the walk writes names the modulus its packings were made at
//! (`specimen.genesis_modulus_gpa`), and `rockdem run` or `compare` of a `step-<n>.toml`
//! reproduces the walk's results on the same seeds.

use crate::error::Result;
use crate::fit::diagnose::{
    DiagnoseOptions, Outcome, POLISH_ROUNDS, Replicated, diagnose, fit_parameters,
    format_diagnosis, replicate,
};
use crate::fit::evaluator::Evaluator;
use crate::fit::sequence::{
    EffectAxis, Scope, Scored, format_sequence, scored_sequence, scored_sequence_in,
};
use crate::lab::curve::mohr_coulomb;
use crate::lab::measured::Measurements;
use crate::lab::study::RunConfig;
use serde::Serialize;

mod report;
pub use report::{report, write};

/// Walk settings.
#[derive(Debug, Clone)]
pub struct WalkOptions {
    /// CMA-ES evaluations of every calibration (0: the calibration sequence alone, and no
    /// `calibrated` step).
    pub evaluations: usize,
    /// Settings of every diagnosis.
    pub diagnose: DiagnoseOptions,
    /// Evaluations of the calibration sequence that precedes every calibration (0: none).
    pub sequence_evaluations: usize,
    /// Most effects added (0: no diagnosis; the walk ends after the calibration).
    pub max_effects: usize,
}

/// Mean ± sd over packings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 with one value).
    pub sd: f64,
}

fn spread(v: &[f64]) -> Spread {
    let (mean, sd) = crate::lab::stats::mean_sd(v);
    Spread { mean, sd }
}

/// Model values at one confinement, with the measured ones.
#[derive(Debug, Clone, Serialize)]
pub struct AtSigma3 {
    /// σ3 [MPa].
    pub confining_mpa: f64,
    /// Model peak deviatoric stress [MPa].
    pub peak_deviatoric_stress_mpa: Spread,
    /// Measured peak [MPa].
    pub measured_peak_mpa: Option<f64>,
    /// Model Young's modulus [GPa].
    pub youngs_modulus_gpa: Spread,
    /// Measured E [GPa].
    pub measured_youngs_gpa: Option<f64>,
    /// Model Poisson's ratio [-].
    pub poisson_ratio: Spread,
    /// Measured ν [-].
    pub measured_poisson: Option<f64>,
}

/// One step of the walk.
#[derive(Debug, Clone, Serialize)]
pub struct WalkStep {
    /// What was done.
    pub name: String,
    /// The model of this step.
    pub model: RunConfig,
    /// Misfit on every packing.
    pub misfit: Replicated,
    /// Per confinement.
    pub at: Vec<AtSigma3>,
    /// Mohr–Coulomb cohesion [MPa] over packings.
    pub cohesion_mpa: Spread,
    /// Mohr–Coulomb friction angle [°] over packings.
    pub friction_angle_deg: Spread,
    /// The verdict of the diagnosis of this step's model (when one was run).
    pub diagnosis: Option<String>,
    /// The diagnosis table ([`crate::fit::diagnose::format_diagnosis`]).
    pub diagnosis_table: Option<String>,
    /// The calibration sequence that made this step's model
    /// ([`crate::fit::sequence::format_sequence`]).
    pub sequence_table: Option<String>,
    /// False for an effect that did not lower the misfit (not kept).
    pub kept: bool,
}

/// The whole walk.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Walk {
    /// Measurement set name.
    pub measured: String,
    /// Measured Mohr–Coulomb c [MPa] and φ [°].
    pub measured_cohesion_mpa: Option<f64>,
    /// Measured φ [°].
    pub measured_friction_angle_deg: Option<f64>,
    /// Packings per step.
    pub packings: usize,
    /// Steps in order.
    pub steps: Vec<WalkStep>,
    /// The same steps' models on packings that no fit used ([`check_on_fresh`]; empty when
    /// not asked for).
    pub fresh: Vec<WalkStep>,
    /// Genesis seeds of the fresh packings.
    pub fresh_seeds: Vec<u64>,
    /// The steps' models at another specimen scale, then the models re-calibrated there
    /// ([`finish_at_scale`]; empty when not asked for).
    pub finish: Vec<WalkStep>,
    /// The scale of [`Walk::finish`].
    pub finish_scale: Option<f64>,
    /// Whether the re-calibrations at [`Walk::finish_scale`] moved the effects' fit parameters.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub finish_moved_effects: bool,
    /// The models re-calibrated at [`Walk::finish_scale`] on packings of that scale that no fit
    /// used ([`check_finish_on_fresh`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub finish_fresh: Vec<WalkStep>,
    /// Genesis seeds of the packings of [`Walk::finish_fresh`].
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub finish_fresh_seeds: Vec<u64>,
}

impl Walk {
    /// A walk of `steps` on `packings` packings against `measured` (its Mohr–Coulomb c and φ
    /// from the measured peaks), before any fresh-packing check or finish.
    pub fn of_steps(measured: &Measurements, packings: usize, steps: Vec<WalkStep>) -> Self {
        let peaks: Vec<(f64, f64)> = measured
            .confinements_mpa()
            .iter()
            .filter_map(|&s| {
                let q = measured.summary_at(s)?.peak_deviatoric_stress_mpa?;
                Some((s, s + q))
            })
            .collect();
        let (x, y): (Vec<f64>, Vec<f64>) = peaks.into_iter().unzip();
        let mc = mohr_coulomb(&x, &y);
        Walk {
            measured: measured.name.clone(),
            measured_cohesion_mpa: mc.as_ref().map(|m| m.cohesion_mpa),
            measured_friction_angle_deg: mc.as_ref().map(|m| m.friction_angle_deg),
            packings,
            steps,
            ..Walk::default()
        }
    }
}

/// Name of a step [`finish_at_scale`] adds: the walk step `name` re-calibrated at `scale` (the
/// step's own ", re-calibrated" dropped).
pub fn finish_name(name: &str, scale: f64) -> String {
    let stem = name.strip_suffix(", re-calibrated").unwrap_or(name);
    format!("{stem}, re-calibrated at scale {scale}")
}

/// Re-run every step's model at specimen scale `scale` on `packings` (made at that scale from
/// the same genesis seeds and modulus as the walk's). Then re-calibrate there, by the calibration
/// sequence ([`crate::fit::sequence`]: E*, κ*, bond strengths, μ with φ̄ and σ̄c against the mean
/// E, ν, peak and σ1–σ3 slope) within `evaluations` evaluations (0: none), the last kept model of
/// every set of effects: the calibrated base, and each model with an effect added. So an effect is
/// judged at that scale against the base re-calibrated there too.
///
/// A reduced specimen holds the same spheres in a smaller cylinder, so its moduli and peaks are
/// not those of the full-size specimen (fewer spheres across, a larger share at the walls): the
/// search runs where runs are cheap, and the scale the results are wanted at sets the final
/// moduli and strengths, which the sequence corrects in a few evaluations. Effect parameters are
/// held at their values from the walk, unless `move_effects`: then a model with effects has
/// every fit parameter of its effects moved too, each probed alone first (one evaluation each),
/// and is matched on every property the lab holds, the growth of E with σ3 among them
/// ([`Scope`]); the scale changes what the effects do as well (the walk's stress-stiffened model
/// on the GPM: E(9)/E(3) 1.93 at scale 0.35, 1.82 at full size). A re-calibrated model is kept
/// when it lowers the mean misfit of the model it started from.
pub fn finish_at_scale(
    w: &mut Walk,
    measured: &Measurements,
    packings: &[Evaluator],
    scale: f64,
    evaluations: usize,
    move_effects: bool,
    progress: &dyn Fn(&WalkStep),
) -> Result<()> {
    w.finish_scale = Some(scale);
    w.finish_moved_effects = move_effects;
    w.finish = rerun(&w.steps, Some(scale), measured, packings, progress)?;
    if evaluations == 0 {
        return Ok(());
    }
    for k in last_of_each_effect_set(&w.steps) {
        let start = w.finish[k].model.clone();
        let effects = if move_effects {
            EffectAxis::all_of(&start)?
        } else {
            Vec::new()
        };
        let scope = Scope {
            every_property: !effects.is_empty(),
            effects,
        };
        let s = scored_sequence_in(&start, measured, packings, evaluations, &scope)?;
        let name = finish_name(&w.steps[k].name, scale);
        let mut st = step(&name, &s.sequence.model, measured, packings)?;
        st.sequence_table = Some(format_sequence(&s.sequence));
        st.kept = s.kept();
        progress(&st);
        w.finish.push(st);
    }
    Ok(())
}

/// Indices of the kept steps that are the last kept one with their list of effects.
fn last_of_each_effect_set(steps: &[WalkStep]) -> Vec<usize> {
    let kept: Vec<usize> = (0..steps.len()).filter(|&k| steps[k].kept).collect();
    kept.iter()
        .enumerate()
        .filter(|&(i, &k)| {
            kept.get(i + 1)
                .is_none_or(|&next| steps[next].model.effects != steps[k].model.effects)
        })
        .map(|(_, &k)| k)
        .collect()
}

/// The kept model with the lowest mean misfit at the finishing scale (`finish.toml`).
fn best_finish(w: &Walk) -> Option<&WalkStep> {
    w.finish
        .iter()
        .filter(|st| st.kept && st.misfit.mean.is_finite())
        .min_by(|a, b| a.misfit.mean.total_cmp(&b.misfit.mean))
}

/// Run every step's model on `fresh` packings, which no fit of the walk used: the fits choose
/// strengths and stiffnesses on their own packings, so their misfit there is optimistic by about
/// what a new packing changes. Diagnoses and sequences are not repeated.
pub fn check_on_fresh(
    w: &mut Walk,
    measured: &Measurements,
    fresh: &[Evaluator],
    progress: &dyn Fn(&WalkStep),
) -> Result<()> {
    w.fresh = rerun(&w.steps, None, measured, fresh, progress)?;
    w.fresh_seeds = fresh.iter().map(|e| e.specimen().seed).collect();
    Ok(())
}

/// Run the models re-calibrated by [`finish_at_scale`] on `fresh` packings of the finishing
/// scale that no fit used: their sequences chose moduli and strengths on the walk's packings at
/// that scale. The steps' models merely re-run there were fitted on no packing of that scale, so
/// they are not repeated. Call after [`finish_at_scale`]; without re-calibrated models it runs
/// nothing.
pub fn check_finish_on_fresh(
    w: &mut Walk,
    measured: &Measurements,
    fresh: &[Evaluator],
    progress: &dyn Fn(&WalkStep),
) -> Result<()> {
    let fitted = w.finish.get(w.steps.len()..).unwrap_or_default();
    w.finish_fresh = rerun(fitted, None, measured, fresh, progress)?;
    w.finish_fresh_seeds = fresh.iter().map(|e| e.specimen().seed).collect();
    Ok(())
}

/// Every step's model (at specimen scale `scale`, when given) run again on `packings`, named and
/// kept as in the walk.
fn rerun(
    steps: &[WalkStep],
    scale: Option<f64>,
    measured: &Measurements,
    packings: &[Evaluator],
    progress: &dyn Fn(&WalkStep),
) -> Result<Vec<WalkStep>> {
    steps
        .iter()
        .map(|st| {
            let mut model = st.model.clone();
            if let Some(scale) = scale {
                model.specimen.scale = scale;
            }
            let mut f = step(&st.name, &model, measured, packings)?;
            f.kept = st.kept;
            progress(&f);
            Ok(f)
        })
        .collect()
}

/// The step `name`: `model` run on every packing at the measured confinements, and its misfit,
/// peaks, moduli, ν, c and φ over them (kept; no diagnosis or sequence yet).
pub fn step(
    name: &str,
    model: &RunConfig,
    measured: &Measurements,
    packings: &[Evaluator],
) -> Result<WalkStep> {
    let s3 = measured.confinements_mpa();
    let runs: Vec<Vec<crate::lab::simulate::ModelTest>> = packings
        .iter()
        .map(|e| e.evaluate(model, &s3))
        .collect::<Result<_>>()?;
    let col = |k: usize, f: fn(&crate::lab::simulate::ModelTest) -> f64| {
        spread(&runs.iter().map(|r| f(&r[k])).collect::<Vec<_>>())
    };
    let at = s3
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let m = measured.summary_at(s);
            AtSigma3 {
                confining_mpa: s,
                peak_deviatoric_stress_mpa: col(k, |t| t.peak_deviatoric_stress_mpa),
                measured_peak_mpa: m.as_ref().and_then(|m| m.peak_deviatoric_stress_mpa),
                youngs_modulus_gpa: col(k, |t| t.youngs_modulus_gpa),
                measured_youngs_gpa: m.as_ref().and_then(|m| m.youngs_modulus_gpa),
                poisson_ratio: col(k, |t| t.poisson_ratio),
                measured_poisson: m.as_ref().and_then(|m| m.poisson_ratio),
            }
        })
        .collect();
    let mc: Vec<_> = runs
        .iter()
        .filter_map(|r| {
            let s1: Vec<f64> = r
                .iter()
                .map(|t| t.confining_mpa + t.peak_deviatoric_stress_mpa)
                .collect();
            mohr_coulomb(&s3, &s1)
        })
        .collect();
    Ok(WalkStep {
        name: name.to_string(),
        model: model.clone(),
        misfit: replicate(model, measured, packings)?,
        at,
        cohesion_mpa: spread(&mc.iter().map(|m| m.cohesion_mpa).collect::<Vec<_>>()),
        friction_angle_deg: spread(&mc.iter().map(|m| m.friction_angle_deg).collect::<Vec<_>>()),
        diagnosis: None,
        diagnosis_table: None,
        sequence_table: None,
        kept: true,
    })
}

/// Run the walk from `model` against `measured` on `packings`.
pub fn walk(
    model: &RunConfig,
    measured: &Measurements,
    packings: &[Evaluator],
    opts: &WalkOptions,
    progress: &dyn Fn(&WalkStep),
) -> Result<Walk> {
    let mut steps = Vec::new();
    let push = |steps: &mut Vec<WalkStep>, s: WalkStep| {
        progress(&s);
        steps.push(s);
    };
    push(&mut steps, step("as given", model, measured, packings)?);
    // The sequence first (when asked), then CMA-ES on every micro-parameter from the better of
    // the sequence's model and the start.
    let run_sequence = |m: &RunConfig| -> Result<Option<Scored>> {
        if opts.sequence_evaluations == 0 {
            return Ok(None);
        }
        scored_sequence(m, measured, packings, opts.sequence_evaluations).map(Some)
    };
    let cma = |m: &RunConfig| {
        let names = crate::fit::calibrate::default_parameters(m);
        fit_parameters(
            m,
            &names,
            measured,
            packings,
            opts.evaluations,
            opts.diagnose.seed,
            POLISH_ROUNDS,
        )
    };
    let calibrate = |m: &RunConfig| -> Result<RunConfig> {
        let from = run_sequence(m)?.map_or_else(|| m.clone(), |s| s.better(m));
        if opts.evaluations == 0 {
            return Ok(from);
        }
        Ok(cma(&from)?.model)
    };
    let mut from = model.clone();
    if let Some(s) = run_sequence(model)? {
        let mut st = step(
            "calibration sequence",
            &s.sequence.model,
            measured,
            packings,
        )?;
        st.sequence_table = Some(format_sequence(&s.sequence));
        st.kept = s.kept();
        push(&mut steps, st);
        from = s.better(model);
    }
    let mut current = from;
    if opts.evaluations > 0 {
        current = cma(&current)?.model;
        push(
            &mut steps,
            step("calibrated", &current, measured, packings)?,
        );
    }
    if opts.max_effects == 0 {
        return Ok(Walk::of_steps(measured, packings.len(), steps));
    }
    let mut added = 0;
    loop {
        let d = diagnose(&current, measured, packings, &opts.diagnose)?;
        let last = steps.len() - 1;
        steps[last].diagnosis = Some(d.verdict.clone());
        steps[last].diagnosis_table = Some(format_diagnosis(&d));
        match added_effect(&d.outcome) {
            Some((kind, label)) if added < opts.max_effects => {
                let c = d
                    .candidates
                    .iter()
                    .find(|c| c.kind == kind)
                    .expect("winner");
                let recal = calibrate(&c.fitted.model)?;
                let mut s = step(&label, &recal, measured, packings)?;
                s.kept = s.misfit.mean < steps[last].misfit.mean;
                let kept = s.kept;
                push(&mut steps, s);
                if !kept {
                    break;
                }
                current = recal;
                added += 1;
            }
            _ => {
                // No effect: the diagnosis's own re-fit of the base is the next model when it is
                // better than this step's.
                let r = &d.recalibrated;
                if r.replicated.mean < steps[last].misfit.mean {
                    let s = step(
                        "re-calibrated by the diagnosis",
                        &r.model,
                        measured,
                        packings,
                    )?;
                    push(&mut steps, s);
                }
                break;
            }
        }
    }
    Ok(Walk::of_steps(measured, packings.len(), steps))
}

/// The effect a diagnosis has the walk add, and the label of its step: the one named, or the
/// first of those not told apart (the others named in the label).
fn added_effect(outcome: &Outcome) -> Option<(&str, String)> {
    let (kind, others) = match outcome {
        Outcome::Effect(kind) => (kind, &[][..]),
        Outcome::NotToldApart(kinds) => kinds.split_first()?,
        _ => return None,
    };
    let label = if others.is_empty() {
        format!("+ {kind}, re-calibrated")
    } else {
        format!(
            "+ {kind} (not told apart from {}), re-calibrated",
            others.join(", ")
        )
    };
    Some((kind, label))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_walk_adds_the_named_effect_or_the_first_not_told_apart_and_says_so() {
        let named = Outcome::Effect("partial_bonding".into());
        assert_eq!(
            added_effect(&named),
            Some(("partial_bonding", "+ partial_bonding, re-calibrated".into()))
        );
        let tie = Outcome::NotToldApart(vec!["strength_scatter".into(), "hertz_stiffness".into()]);
        let (kind, label) = added_effect(&tie).unwrap();
        assert_eq!(kind, "strength_scatter");
        assert_eq!(
            label,
            "+ strength_scatter (not told apart from hertz_stiffness), re-calibrated"
        );
        for none in [
            Outcome::Recalibration,
            Outcome::Undecidable("strength_scatter".into()),
            Outcome::NoCandidate,
            Outcome::NotToldApart(Vec::new()),
        ] {
            assert_eq!(added_effect(&none), None, "{none:?}");
        }
    }

    fn replicated(mean: f64) -> Replicated {
        Replicated {
            per_packing: vec![mean],
            mean,
            sd: 0.0,
            terms: 9,
            features: Vec::new(),
        }
    }

    /// Every step is a row, a step without a value prints "–" (never NaN), and an effect that did
    /// not help says so.
    #[test]
    fn report_lists_every_step_and_prints_no_nan() {
        let none = spread(&[]);
        assert!(none.mean.is_nan());
        let at = AtSigma3 {
            confining_mpa: 3.0,
            peak_deviatoric_stress_mpa: spread(&[20.0, 22.0]),
            measured_peak_mpa: Some(22.39),
            youngs_modulus_gpa: none,
            measured_youngs_gpa: Some(2.93),
            poisson_ratio: none,
            measured_poisson: Some(0.234),
        };
        let mk = |name: &str, m: f64, kept: bool| WalkStep {
            name: name.into(),
            model: RunConfig::default(),
            misfit: replicated(m),
            at: vec![at.clone()],
            cohesion_mpa: none,
            friction_angle_deg: spread(&[30.0]),
            diagnosis: Some("no effect is indicated".into()),
            diagnosis_table: None,
            sequence_table: Some(format!("sequence table of {name}\n")),
            kept,
        };
        let w = Walk {
            measured: "lab".into(),
            measured_cohesion_mpa: Some(2.3),
            measured_friction_angle_deg: None,
            packings: 2,
            steps: vec![
                mk("as given", 0.9, true),
                mk("+ x, re-calibrated", 0.95, false),
            ],
            ..Walk::default()
        };
        assert!(
            !report(&w).contains("fresh packings") && !report(&w).contains("## At specimen scale"),
            "no section when none ran"
        );
        let w = Walk {
            fresh: vec![mk("as given", 0.97, true)],
            fresh_seeds: vec![3, 4],
            ..w
        };
        let r = report(&w);
        assert!(
            r.contains("## On fresh packings")
                && r.contains("on 2 packings that no fit used (genesis seeds 3, 4)"),
            "{r}"
        );
        assert!(r.contains("| as given | 0.9700 ± 0.0000 |"), "{r}");
        assert!(!r.to_lowercase().contains("nan"), "{r}");
        assert!(r.contains("| as given | 0.9000 ± 0.0000 |"), "{r}");
        assert!(r.contains("no (did not help)"));
        assert!(
            r.contains("### The calibration sequence (`as given`)\n\n```text\nsequence table of as given\n```"),
            "{r}"
        );
        assert!(r.contains("21.00 ± 1.41 | -6.2 %"), "{r}");
        let dir = tempfile::tempdir().unwrap();
        write(&w, dir.path()).unwrap();
        for f in [
            "walk.json",
            "report.md",
            "misfit.svg",
            "overlay-peak.svg",
            "step-1.toml",
        ] {
            assert!(dir.path().join(f).is_file(), "{f}");
        }
        let json = std::fs::read_to_string(dir.path().join("walk.json")).unwrap();
        assert!(!json.contains("NaN"));
        assert!(!dir.path().join("finish.toml").exists());
        // At another scale: the section, its rows and the kept model of least misfit written.
        let finished = finish_name("calibrated", 1.0);
        assert_eq!(finished, "calibrated, re-calibrated at scale 1");
        assert_eq!(
            finish_name("+ x, re-calibrated", 0.5),
            "+ x, re-calibrated at scale 0.5"
        );
        let mut full = mk(&finished, 0.5, true);
        full.model.specimen.scale = 1.0;
        let w = Walk {
            finish: vec![mk("as given", 0.8, true), full, mk("late", 0.7, false)],
            finish_scale: Some(1.0),
            finish_moved_effects: false,
            ..w
        };
        let r = report(&w);
        assert!(r.contains("## At specimen scale 1\n"), "{r}");
        assert!(
            r.contains(&format!("| {finished} | 0.5000 ± 0.0000 |"))
                && r.contains(&format!("lowest misfit here: `{finished}`")),
            "{r}"
        );
        assert!(
            r.contains(&format!("### The calibration sequence (`{finished}`)")),
            "{r}"
        );
        assert!(!r.contains("### On fresh packings at scale"), "{r}");
        let w = Walk {
            finish_fresh: vec![mk(&finished, 0.6, true)],
            finish_fresh_seeds: vec![3, 4],
            ..w
        };
        let r = report(&w);
        assert!(
            r.contains("### On fresh packings at scale 1\n")
                && r.contains("on 2 packings of that scale that no fit used (genesis seeds 3, 4)")
                && r.contains(&format!("| {finished} | 0.6000 ± 0.0000 |")),
            "{r}"
        );
        assert!(
            r.contains(&format!("lowest misfit here: `{finished}`")),
            "finish.toml is chosen on the fitted packings, not the fresh ones: {r}"
        );
        write(&w, dir.path()).unwrap();
        for f in ["finish-misfit.svg", "finish-overlay-youngs.svg"] {
            assert!(dir.path().join(f).is_file(), "{f}");
        }
        let kept: RunConfig =
            toml::from_str(&std::fs::read_to_string(dir.path().join("finish.toml")).unwrap())
                .unwrap();
        assert_eq!(kept.specimen.scale, 1.0, "the kept model of least misfit");
    }

    /// The models re-calibrated at another scale: the last kept one of every set of effects.
    #[test]
    fn the_last_kept_model_of_every_effect_set_is_re_calibrated() {
        let effect = crate::lab::effects::Effect::catalogue()[0].clone();
        let mk = |effects: usize, kept: bool| WalkStep {
            name: String::new(),
            model: RunConfig {
                effects: vec![effect.clone(); effects],
                ..RunConfig::default()
            },
            misfit: replicated(0.1),
            at: Vec::new(),
            cohesion_mpa: spread(&[]),
            friction_angle_deg: spread(&[]),
            diagnosis: None,
            diagnosis_table: None,
            sequence_table: None,
            kept,
        };
        let steps = [
            mk(0, true),
            mk(0, false),
            mk(0, true),
            mk(1, true),
            mk(2, false),
        ];
        assert_eq!(last_of_each_effect_set(&steps), vec![2, 3]);
        assert_eq!(last_of_each_effect_set(&steps[..1]), vec![0]);
        let all_kept = [mk(0, true), mk(1, true), mk(1, true), mk(2, true)];
        assert_eq!(last_of_each_effect_set(&all_kept), vec![0, 2, 3]);
    }
}

//! The held-out check: does an effect's extra parameter predict a test it was not fitted to?
//!
//! With n misfit terms and k fitted parameters, AICc's small-sample term 2k(k+1)/(n−k−1)
//! (Hurvich & Tsai 1989) grows without bound as k approaches n − 1. A summary table of three
//! triaxial tests gives n = 9 terms (q_peak, E, ν per σ3); the base re-fit has k = 4 and a
//! candidate k = 5, so the penalty difference is 2 + 20 − 10 = 12 and ΔAICc < 0 needs
//! 9·ln(m_e²/m_b²) < −12, i.e. an effect must halve the misfit. That asks a single effect to do
//! what the data cannot show. Where the measurements hold at least three confinements, the
//! parameter's cost is judged by prediction instead (cross-validation, e.g. Hastie, Tibshirani &
//! Friedman 2009, §7.10):
//!
//! 1. **split**: the lowest and the highest σ3 are *fitted*; the tests between them are *held
//!    out*;
//! 2. **fit**: the base and the candidate are each fitted on the fitted tests alone, exactly as in
//!    the diagnosis proper (the same free parameters, budget, seed and polish; with a sequence,
//!    the starting sequence also sees only the fitted tests), so nothing of the held-out tests
//!    enters either fit;
//! 3. **predict**: both fitted models run the held-out tests on every packing; the held-out gain
//!    h = mean over packings of (m_base,k − m_effect,k), with the standard error of the diagnosis
//!    (the larger of the paired and the unpaired one);
//! 4. **pays** when h > se(h): the effect predicts the held-out tests better than the base
//!    re-fitted on the same data, by more than the packing scatter of that difference.
//!
//! The check runs only for a candidate whose gain on all tests is already beyond the noise (the
//! Bonferroni-corrected t-test of the diagnosis); it replaces the ΔAICc test there. With fewer
//! than three confinements there is nothing to hold out, and ΔAICc decides.

use super::{Candidate, Fitted, Replicated, beyond_noise, status};
use crate::error::Result;
use crate::lab::measured::Measurements;
use crate::lab::stats::mean_sd;
use crate::lab::study::RunConfig;
use serde::Serialize;

/// The fitted and the held-out part of the measurements.
pub struct Split {
    /// The lowest and the highest σ3.
    pub fitted: Measurements,
    /// The tests between them.
    pub held_out: Measurements,
    /// σ3 of the fitted tests [MPa].
    pub fitted_mpa: Vec<f64>,
    /// σ3 of the held-out tests [MPa].
    pub held_out_mpa: Vec<f64>,
}

/// Split measurements with at least three confinements into the outer (fitted) and the inner
/// (held-out) tests; None with fewer.
pub fn split(measured: &Measurements) -> Option<Split> {
    let s3 = measured.confinements_mpa();
    if s3.len() < 3 {
        return None;
    }
    let outer = vec![s3[0], s3[s3.len() - 1]];
    let inner = s3[1..s3.len() - 1].to_vec();
    Some(Split {
        fitted: measured.restricted(&outer),
        held_out: measured.restricted(&inner),
        fitted_mpa: outer,
        held_out_mpa: inner,
    })
}

/// Paired gain of `effect` over `base` (mean over packings of the misfit difference) and its
/// standard error: the larger of the paired and the unpaired one (three paired differences can
/// agree by chance, and the sd of three values is itself uncertain). NaN with one packing.
pub fn paired_gain(base: &Replicated, effect: &Replicated) -> (f64, f64) {
    let d: Vec<f64> = base
        .per_packing
        .iter()
        .zip(&effect.per_packing)
        .map(|(x, y)| x - y)
        .collect();
    let (gain, sd) = mean_sd(&d);
    let p = d.len() as f64;
    let se = if d.len() > 1 {
        (sd / p.sqrt()).max(((base.sd * base.sd + effect.sd * effect.sd) / p).sqrt())
    } else {
        f64::NAN
    };
    (gain, se)
}

/// The held-out check of one candidate.
#[derive(Debug, Clone, Serialize)]
pub struct HeldOut {
    /// σ3 of the tests both fits saw [MPa].
    pub fitted_mpa: Vec<f64>,
    /// σ3 of the predicted tests [MPa].
    pub held_out_mpa: Vec<f64>,
    /// The base's fitted parameters (fitted tests only).
    pub base_parameters: Vec<(String, f64)>,
    /// The candidate's fitted parameters (fitted tests only).
    pub effect_parameters: Vec<(String, f64)>,
    /// Misfit of the base on the held-out tests, per packing.
    pub base: Replicated,
    /// Misfit of the candidate on the held-out tests, per packing.
    pub effect: Replicated,
    /// Paired held-out gain (base − effect).
    pub gain: f64,
    /// Its standard error (NaN with one packing).
    pub gain_se: f64,
    /// The effect predicts better by more than one standard error.
    pub pays: bool,
}

impl HeldOut {
    /// Judge the predictions of the two fits (each fitted on `split.fitted`), given their misfits
    /// on the held-out tests.
    pub fn judge(
        split: &Split,
        base_fit: &Fitted,
        effect_fit: &Fitted,
        base: Replicated,
        effect: Replicated,
    ) -> Self {
        let (gain, gain_se) = paired_gain(&base, &effect);
        HeldOut {
            fitted_mpa: split.fitted_mpa.clone(),
            held_out_mpa: split.held_out_mpa.clone(),
            base_parameters: base_fit.parameters.clone(),
            effect_parameters: effect_fit.parameters.clone(),
            pays: gain_se.is_finite() && gain > gain_se,
            base,
            effect,
            gain,
            gain_se,
        }
    }
}

/// A model and the parameters fitted on it.
pub(super) type Setup<'a> = (&'a RunConfig, &'a [String]);

/// A fit on the fitted tests and its misfit on the held-out ones.
pub(super) type FitAndPrediction = (Fitted, Replicated);

/// Fits a model's parameters (the effect parameter, if any, named) on the fitted tests.
pub(super) type FitOnFitted<'f> =
    dyn Fn(&RunConfig, &[String], Option<&str>) -> Result<FitAndPrediction> + 'f;

/// Run the check for every candidate beyond the noise and judge it again: `unstarted` gives a
/// candidate's model (its effect at the catalogue value, before any fit) and fitted parameters,
/// `on_fitted` fits a model on `split.fitted` (the effect parameter, if any, named) and returns
/// the fit and its misfit on `split.held_out`. The base is fitted once, when first needed.
pub(super) fn check_all<'a>(
    candidates: &mut [Candidate],
    split: &Split,
    base: Setup<'a>,
    unstarted: &dyn Fn(&str) -> Setup<'a>,
    on_fitted: &FitOnFitted<'_>,
) -> Result<()> {
    let mut base_held: Option<FitAndPrediction> = None;
    for c in candidates.iter_mut().filter(|c| beyond_noise(c)) {
        if base_held.is_none() {
            base_held = Some(on_fitted(base.0, base.1, None)?);
        }
        let (base_fit, base_pred) = base_held.clone().expect("just made");
        let (model, names) = unstarted(&c.kind);
        let (fit, pred) = on_fitted(model, names, names.last().map(String::as_str))?;
        c.held_out = Some(HeldOut::judge(split, &base_fit, &fit, base_pred, pred));
        c.status = status(c);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rep(per_packing: &[f64]) -> Replicated {
        let (mean, sd) = mean_sd(per_packing);
        Replicated {
            per_packing: per_packing.to_vec(),
            mean,
            sd,
            terms: 3,
            features: Vec::new(),
        }
    }

    #[test]
    fn the_standard_error_is_the_larger_of_the_paired_and_the_unpaired_one() {
        // The same shift on every packing: paired sd 0, so the unpaired se decides.
        let (b, e) = (rep(&[0.30, 0.20, 0.25]), rep(&[0.25, 0.15, 0.20]));
        let (g, se) = paired_gain(&b, &e);
        approx::assert_relative_eq!(g, 0.05, epsilon = 1e-12);
        let unpaired = ((b.sd * b.sd + e.sd * e.sd) / 3.0).sqrt();
        approx::assert_relative_eq!(se, unpaired, epsilon = 1e-12);
        // Packings that rank the two models oppositely: the paired sd decides.
        let (b, e) = (rep(&[0.30, 0.20, 0.25]), rep(&[0.20, 0.30, 0.25]));
        let (g, se) = paired_gain(&b, &e);
        let (_, sd) = mean_sd(&[0.10, -0.10, 0.0]);
        approx::assert_abs_diff_eq!(g, 0.0, epsilon = 1e-12);
        approx::assert_relative_eq!(se, sd / 3f64.sqrt(), epsilon = 1e-12);
        assert!(se > ((b.sd * b.sd + e.sd * e.sd) / 3.0).sqrt() * 1.2);
        assert!(paired_gain(&rep(&[0.2]), &rep(&[0.1])).1.is_nan());
    }

    fn summary(s3: f64) -> crate::lab::measured::MeasuredSummary {
        crate::lab::measured::MeasuredSummary {
            test_id: None,
            confining_mpa: s3,
            peak_deviatoric_stress_mpa: Some(20.0 + 3.0 * s3),
            youngs_modulus_gpa: Some(3.0),
            poisson_ratio: Some(0.2),
            axial_strain_at_peak: None,
        }
    }

    fn measurements(s3: &[f64]) -> Measurements {
        Measurements {
            name: "lab".into(),
            curves: Vec::new(),
            summary: s3.iter().map(|&s| summary(s)).collect(),
            sources: Vec::new(),
            warnings: Vec::new(),
        }
    }

    #[test]
    fn the_outer_confinements_are_fitted_and_the_inner_ones_held_out() {
        assert!(split(&measurements(&[3.0, 9.0])).is_none());
        let s = split(&measurements(&[9.0, 3.0, 6.0, 4.5])).unwrap();
        assert_eq!(s.fitted_mpa, vec![3.0, 9.0]);
        assert_eq!(s.held_out_mpa, vec![4.5, 6.0]);
        assert_eq!(s.fitted.confinements_mpa(), vec![3.0, 9.0]);
        assert_eq!(s.held_out.confinements_mpa(), vec![4.5, 6.0]);
        assert_eq!(s.held_out.summary_at(6.0), Some(summary(6.0)));
        assert!(s.fitted.summary_at(6.0).is_none());
    }

    fn fitted(parameters: &[f64], r: Replicated) -> Fitted {
        Fitted {
            model: crate::lab::study::RunConfig::embedded_default(),
            parameters: parameters
                .iter()
                .enumerate()
                .map(|(i, &v)| (format!("p{i}"), v))
                .collect(),
            search_misfit: r.per_packing[0],
            evaluations: 1,
            replicated: r,
        }
    }

    fn candidate(gain: [f64; 3], delta_aicc: f64) -> super::super::Candidate {
        let base = [0.30, 0.25, 0.28];
        let effect: Vec<f64> = base.iter().zip(gain).map(|(b, g)| b - g).collect();
        let base = fitted(&[1.0; 4], rep(&base));
        let mut c = super::super::judge(
            "partial_bonding".into(),
            crate::lab::effects::Effect::catalogue()[0].clone(),
            fitted(&[1.0; 5], rep(&effect)),
            &base,
            2.9,
        );
        c.delta_aicc = delta_aicc;
        c
    }

    /// Where the check ran it decides, whatever ΔAICc says; without it ΔAICc decides; a gain
    /// within the noise never explains.
    #[test]
    fn the_held_out_check_decides_for_a_gain_beyond_the_noise() {
        use super::super::Status;
        let s = split(&measurements(&[3.0, 6.0, 9.0])).unwrap();
        let f = fitted(&[1.0], rep(&[0.1, 0.1, 0.1]));
        let check =
            |base: &[f64], effect: &[f64]| Some(HeldOut::judge(&s, &f, &f, rep(base), rep(effect)));
        let better = check(&[0.20, 0.22, 0.18], &[0.10, 0.12, 0.09]);
        let no_better = check(&[0.20, 0.22, 0.18], &[0.19, 0.23, 0.18]);
        assert!(better.as_ref().unwrap().pays && !no_better.as_ref().unwrap().pays);

        let mut c = candidate([0.10, 0.11, 0.09], 8.0);
        assert_eq!(status(&c), Status::Undecidable, "ΔAICc > 0 and no check");
        c.held_out = better.clone();
        assert_eq!(status(&c), Status::Explains);
        c.delta_aicc = -3.0;
        c.held_out = no_better;
        assert_eq!(status(&c), Status::Undecidable, "the check failed");
        c.held_out = None;
        assert_eq!(status(&c), Status::Explains, "ΔAICc < 0 and no check");

        let mut within_noise = candidate([0.10, -0.05, 0.02], -3.0);
        within_noise.held_out = better;
        assert_ne!(status(&within_noise), Status::Explains);
    }

    /// Only candidates beyond the noise are checked, the base is fitted once, and each checked
    /// candidate is judged by its own prediction.
    #[test]
    fn every_candidate_beyond_the_noise_is_checked_against_one_base_fit() {
        use super::super::Status;
        let s = split(&measurements(&[3.0, 6.0, 9.0])).unwrap();
        let mut candidates = vec![
            candidate([0.10, 0.11, 0.09], 8.0),
            candidate([0.10, 0.11, 0.09], 8.0),
            candidate([0.10, -0.05, 0.02], 8.0),
        ];
        candidates[1].kind = "hertz_stiffness".into();
        candidates[2].kind = "crack_closure".into();
        let model = crate::lab::study::RunConfig::embedded_default();
        let names = vec!["p0".to_string()];
        let unstarted = |_: &str| (&model, names.as_slice());
        let calls = std::cell::RefCell::new(Vec::new());
        // The base predicts 0.2; partial bonding predicts better, Hertz no better.
        let on_fitted = |_: &RunConfig, _: &[String], effect: Option<&str>| {
            calls.borrow_mut().push(effect.map(String::from));
            let f = fitted(&[1.0], rep(&[0.1, 0.1, 0.1]));
            let pred = if effect.is_none() {
                rep(&[0.20, 0.22, 0.18])
            } else if calls.borrow().len() == 2 {
                rep(&[0.10, 0.12, 0.09])
            } else {
                rep(&[0.21, 0.22, 0.19])
            };
            Ok((f, pred))
        };
        check_all(
            &mut candidates,
            &s,
            (&model, names.as_slice()),
            &unstarted,
            &on_fitted,
        )
        .unwrap();
        assert_eq!(calls.borrow().len(), 3, "one base fit and two candidates");
        assert_eq!(calls.borrow()[0], None);
        assert_eq!(candidates[0].status, Status::Explains);
        assert_eq!(candidates[1].status, Status::Undecidable);
        assert!(
            candidates[2].held_out.is_none(),
            "within the noise: not checked"
        );
        assert_ne!(candidates[2].status, Status::Explains);
    }
}

//! The misfit of simulated tests against measurements (`compare`, `diagnose`, `calibrate`).
//!
//! Per test, with measured (m) and model values: curve RMSE of the deviatoric stress
//! over the measured points up to the measured peak (model curve interpolated; beyond the model's
//! last point its last value is held) divided by the measured peak; relative errors of peak,
//! axial strain at peak (× [`STRAIN_AT_PEAK_WEIGHT`]) and E; absolute error of ν divided by
//! [`POISSON_SCALE`]. Where a curve is measured, peak, secant E30 and ν30 of measurement and
//! model are derived by the same procedure ([`curve_summary`], [`crate::lab::curve::SECANT30`])
//! from the measured curve and from the model curve sampled at the measured strains, so a model
//! equal to the truth differs only by the measurement noise ([`summaries_at`]). Each available
//! term is squared; the misfit is the root of their mean over terms and tests (dimensionless;
//! 0.05 ≈ "5 % off on average").
//!
//! Where the measured curve counts its cracks and the tensile ones (`cracks`, `tensile_cracks`),
//! one more term: the tensile fraction f_t = n_t/n of the cracks up to the measured peak strain,
//! model minus measured, divided by [`TENSILE_FRACTION_SCALE`]. The model's counts are its bond
//! breaks since the start of axial loading (tensile and shear, [`crate::lab::curve::CurvePoint`]);
//! a model with no break by then is as far from the lab as any fraction can be,
//! max(f_t, 1 − f_t). The fraction, not the count: an acoustic-emission count has no absolute
//! scale, and bond counts differ between specimens, while the mode of the cracks is what sets
//! bond strengths apart from stiffness and friction (a base re-fitted with a low σ̄c breaks its
//! bonds in tension where the truth breaks them in shear).
//!
//! Where the measured curve has unload–reload loops ([`crate::lab::cycles`]), one more term: the
//! relative error of the unloading modulus E_ur, RMS over the loops, the model's k-th loop against
//! the lab's k-th (a loop the model lacks counts as a 100 % error). The model must run the same
//! cycles (`[test.unload_reload]`, checked before any run by [`check_protocol`]). The term tells
//! apart effects that the loading branch alone confuses: a strength-scatter and a
//! stiffness-scatter model fitted to the same loading curves differ by 16–25 % in E_ur
//! (`reports/yade-laboratory-cycles/matrix.md`).

use crate::lab::measured::{MeasuredSummary, Measurements};
use crate::lab::simulate::ModelTest;
use serde::Serialize;

/// Weight of the strain-at-peak term: a flat-topped peak makes its arg-max move by 10–20 % between
/// runs that differ by 0.1 % in one stiffness, so it counts half.
pub const STRAIN_AT_PEAK_WEIGHT: f64 = 0.5;

/// A Poisson's-ratio difference of this size counts like a 100 % relative error in the misfit (ν is
/// a small ratio of small strains, the least certain of the derived properties).
pub const POISSON_SCALE: f64 = 0.25;

/// A difference of this size in the tensile fraction of the cracks (a number in [0, 1]) counts
/// like a 100 % relative error: half its range. Two engines on the same specimen differ by about
/// 0.05 (rockdem and YADE JCFpm, `reports/crossval-gpm-full/`), which is then a 10 % term, the
/// size of the other errors a calibrated model leaves.
pub const TENSILE_FRACTION_SCALE: f64 = 0.5;

/// Errors of one test (None where the measurement lacks the quantity).
#[derive(Debug, Clone, Default, Serialize)]
pub struct TestErrors {
    /// σ3 [MPa].
    pub confining_mpa: f64,
    /// Curve RMSE [MPa].
    pub curve_rmse_mpa: Option<f64>,
    /// Curve RMSE ÷ measured peak [-].
    pub curve_rmse_rel: Option<f64>,
    /// (model − measured)/measured peak [-].
    pub peak_rel: Option<f64>,
    /// (model − measured)/measured strain at peak [-].
    pub strain_at_peak_rel: Option<f64>,
    /// (model − measured)/measured E [-].
    pub modulus_rel: Option<f64>,
    /// model − measured ν [-].
    pub poisson_abs: Option<f64>,
    /// model − measured tensile fraction of the cracks up to the measured peak strain [-].
    pub tensile_fraction_abs: Option<f64>,
    /// Relative error of the unloading moduli, RMS over the measured unload–reload loops [-].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unloading_modulus_rel: Option<f64>,
}

impl TestErrors {
    /// The squared misfit terms of this test.
    fn terms(&self) -> Vec<f64> {
        [
            self.curve_rmse_rel,
            self.peak_rel,
            self.strain_at_peak_rel.map(|x| x * STRAIN_AT_PEAK_WEIGHT),
            self.modulus_rel,
            self.poisson_abs.map(|d| d / POISSON_SCALE),
            self.tensile_fraction_abs
                .map(|d| d / TENSILE_FRACTION_SCALE),
            self.unloading_modulus_rel,
        ]
        .into_iter()
        .flatten()
        .filter(|x| x.is_finite())
        .map(|x| x * x)
        .collect()
    }
}

/// Errors of a model against a set of measurements.
#[derive(Debug, Clone, Serialize)]
pub struct Misfit {
    /// Root-mean-square of all terms [-].
    pub total: f64,
    /// Number of terms (data points) in the total.
    pub terms: usize,
    /// Per test.
    pub tests: Vec<TestErrors>,
}

impl Misfit {
    /// RMS of one kind of term over the tests (None when no test has it).
    pub fn rms(&self, f: impl Fn(&TestErrors) -> Option<f64>) -> Option<f64> {
        let v: Vec<f64> = self
            .tests
            .iter()
            .filter_map(&f)
            .filter(|x| x.is_finite())
            .collect();
        (!v.is_empty()).then(|| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt())
    }
}

fn rel(model: f64, measured: Option<f64>) -> Option<f64> {
    let m = measured?;
    (m != 0.0 && model.is_finite()).then(|| (model - m) / m.abs())
}

/// The model's test seen through the measurement: its curve sampled at the measured axial
/// strains (deviatoric stress and, where measured, lateral strain), so that peak, E and ν are
/// derived from model and measurement by the same procedure ([`curve_summary`]) at the same
/// resolution.
pub fn as_measured(
    model: &ModelTest,
    like: &crate::lab::measured::MeasuredCurve,
) -> crate::lab::measured::MeasuredCurve {
    let points = like
        .points
        .iter()
        .map(|p| crate::lab::measured::MeasuredPoint {
            axial_strain: p.axial_strain,
            deviatoric_stress_mpa: model.stress_at(p.axial_strain),
            lateral_strain: p.lateral_strain.map(|_| model.lateral_at(p.axial_strain)),
            volumetric_strain: None,
            cracks: None,
            tensile_cracks: None,
        })
        .collect();
    crate::lab::measured::MeasuredCurve {
        test_id: format!("model {}", like.test_id),
        confining_mpa: like.confining_mpa,
        points,
        loops: model.loops.clone(),
        source: like.source.clone(),
    }
}

pub use crate::lab::curve::SECANT_LEVEL;

/// Robust summary of a curve for the misfit: peak (largest q) and its strain as written; secant
/// modulus E30 and secant ν30 from the first point at [`SECANT_LEVEL`] of the rise to the peak
/// ([`crate::lab::curve::SECANT30`], defined in [`crate::lab::curve`]). Why not the tangent at
/// 50 %: bonded specimens under 9 MPa yield near half their peak, so the 50 % point sits on a
/// bond-breakage plateau; at 30 % of peak the curve is still on its first, elastic branch.
pub fn curve_summary(c: &crate::lab::measured::MeasuredCurve) -> MeasuredSummary {
    let d = crate::lab::curve::derive(&c.points, &crate::lab::curve::SECANT30);
    MeasuredSummary {
        test_id: Some(c.test_id.clone()),
        confining_mpa: c.confining_mpa,
        peak_deviatoric_stress_mpa: d.map(|d| d.peak_deviatoric_stress_mpa),
        youngs_modulus_gpa: d.and_then(|d| d.elastic.youngs_modulus_gpa),
        poisson_ratio: d.and_then(|d| d.elastic.poisson_ratio),
        axial_strain_at_peak: d.map(|d| d.axial_strain_at_peak),
    }
}

/// The measured and the model summary compared at σ3: with a measured curve, [`curve_summary`] of
/// the measured curve and of the model curve sampled at the measured strains ([`as_measured`]);
/// otherwise the summary table's values and the model's own curve properties (tangent E50, as in
/// `rockdem run` reports).
pub fn summaries_at(
    measured: &Measurements,
    t: &ModelTest,
) -> Option<(MeasuredSummary, MeasuredSummary)> {
    match measured.curve_at(t.confining_mpa) {
        Some(c) => Some((curve_summary(c), curve_summary(&as_measured(t, c)))),
        None => Some((measured.summary_at(t.confining_mpa)?, t.summary())),
    }
}

/// The tensile fraction of the cracks, measured and model, at the last point of `pre` (the
/// measured curve up to its peak) that counts both kinds: None where the measurement counts no
/// crack there; the model's None where it has no break by then.
pub fn tensile_fractions(
    t: &ModelTest,
    pre: &[crate::lab::measured::MeasuredPoint],
) -> Option<(f64, Option<f64>)> {
    let (at, n, nt) = pre.iter().rev().find_map(|p| {
        let (n, nt) = (p.cracks?, p.tensile_cracks?);
        (n > 0.0).then_some((p.axial_strain, n, nt))
    })?;
    let (tensile, shear) = t.cracks_at(at);
    let total = tensile + shear;
    Some((nt / n, (total > 0).then(|| tensile as f64 / total as f64)))
}

/// The measured curve up to its (first) largest deviatoric stress.
pub fn up_to_peak(
    c: &crate::lab::measured::MeasuredCurve,
) -> &[crate::lab::measured::MeasuredPoint] {
    let peak = c
        .points
        .iter()
        .map(|p| p.deviatoric_stress_mpa)
        .fold(f64::NEG_INFINITY, f64::max);
    let k = c
        .points
        .iter()
        .position(|p| p.deviatoric_stress_mpa == peak)
        .unwrap_or(c.points.len() - 1);
    &c.points[..=k]
}

/// Model − measured tensile fraction of the cracks ([`tensile_fractions`]), or max(f_t, 1 − f_t)
/// where the model has no break by then.
fn tensile_fraction_error(
    t: &ModelTest,
    pre: &[crate::lab::measured::MeasuredPoint],
) -> Option<f64> {
    let (lab, model) = tensile_fractions(t, pre)?;
    Some(model.map_or(lab.max(1.0 - lab), |m| m - lab))
}

/// RMS over the measured unload–reload loops of the relative error of the model's unloading
/// modulus in the same loop (the k-th of each); a loop the model lacks (it stopped before) counts
/// as a 100 % error. None without measured loops.
fn unloading_modulus_error(t: &ModelTest, c: &crate::lab::measured::MeasuredCurve) -> Option<f64> {
    if c.loops.is_empty() {
        return None;
    }
    let sq: f64 = c
        .loops
        .iter()
        .enumerate()
        .map(|(k, lab)| {
            t.loops
                .get(k)
                .and_then(|m| rel(m.unloading_modulus_gpa, Some(lab.unloading_modulus_gpa)))
                .unwrap_or(1.0)
                .powi(2)
        })
        .sum();
    Some((sq / c.loops.len() as f64).sqrt())
}

/// Before any run: measured unload–reload loops need the model to run cycles near the same
/// strains (`[test.unload_reload]`), as many as the test with the most loops. A reversal
/// strain matches a loop whose top lies within [`REVERSAL_STRAIN_TOLERANCE`] of it (the lab
/// turns at the first recorded point past its target).
pub fn check_protocol(
    measured: &Measurements,
    test: &crate::lab::protocol::TestConfig,
) -> crate::error::Result<()> {
    let Some(c) = measured.curves.iter().max_by_key(|c| c.loops.len()) else {
        return Ok(());
    };
    if c.loops.is_empty() {
        return Ok(());
    }
    let tops: Vec<f64> = c.loops.iter().map(|l| l.top_strain).collect();
    let at = test
        .unload_reload
        .as_ref()
        .map(|u| u.at_axial_strain.clone())
        .unwrap_or_default();
    let given = match &test.unload_reload {
        Some(_) => format!("{at:?}"),
        None => "absent".to_string(),
    };
    let fits = at.len() >= tops.len()
        && tops
            .iter()
            .zip(&at)
            .all(|(t, a)| (t - a).abs() <= REVERSAL_STRAIN_TOLERANCE * a);
    if fits {
        return Ok(());
    }
    Err(crate::error::invalid(
        "test.unload_reload.at_axial_strain",
        given,
        &format!(
            "the reversal strains of the measured loops (test `{}` unloads at {tops:?}, each \
             within {} % of it), so that the model runs the lab's cycles",
            c.test_id,
            REVERSAL_STRAIN_TOLERANCE * 100.0
        ),
    ))
}

/// Relative distance within which a measured loop's top matches a reversal strain of the model.
pub const REVERSAL_STRAIN_TOLERANCE: f64 = 0.1;

/// Errors of simulated tests against the measurements (matched by σ3).
pub fn misfit(measured: &Measurements, model: &[ModelTest]) -> Misfit {
    let mut tests = Vec::new();
    let mut terms = Vec::new();
    for t in model {
        let s3 = t.confining_mpa;
        let pair = summaries_at(measured, t);
        let mut e = TestErrors {
            confining_mpa: s3,
            ..Default::default()
        };
        if let Some(c) = measured.curve_at(s3) {
            // Up to the measured peak: the post-peak branch of a small bonded specimen is chaotic
            // (it follows the order in which bonds break), so it is reported by `compare` per
            // phase but kept out of the misfit that diagnosis and calibration minimise.
            let pre = up_to_peak(c);
            let peak = pre[pre.len() - 1].deviatoric_stress_mpa;
            let rmse = (pre
                .iter()
                .map(|p| (t.stress_at(p.axial_strain) - p.deviatoric_stress_mpa).powi(2))
                .sum::<f64>()
                / pre.len() as f64)
                .sqrt();
            e.curve_rmse_mpa = Some(rmse);
            e.curve_rmse_rel = (peak > 0.0).then(|| rmse / peak);
            e.tensile_fraction_abs = tensile_fraction_error(t, pre);
            e.unloading_modulus_rel = unloading_modulus_error(t, c);
        }
        if let Some((s, ms)) = pair {
            let nan = f64::NAN;
            e.peak_rel = rel(
                ms.peak_deviatoric_stress_mpa.unwrap_or(nan),
                s.peak_deviatoric_stress_mpa,
            );
            e.strain_at_peak_rel = rel(
                ms.axial_strain_at_peak.unwrap_or(nan),
                s.axial_strain_at_peak,
            );
            e.modulus_rel = rel(ms.youngs_modulus_gpa.unwrap_or(nan), s.youngs_modulus_gpa);
            e.poisson_abs = match (s.poisson_ratio, ms.poisson_ratio) {
                (Some(m), Some(v)) if v.is_finite() => Some(v - m),
                _ => None,
            };
        }
        terms.extend(e.terms());
        tests.push(e);
    }
    let total = if terms.is_empty() {
        f64::NAN
    } else {
        (terms.iter().sum::<f64>() / terms.len() as f64).sqrt()
    };
    Misfit {
        total,
        terms: terms.len(),
        tests,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab::curve::CurvePoint;
    use approx::assert_abs_diff_eq;

    /// A linear model curve, q = 10 GPa·ε up to ε = 0.01, with `cracks(ε)` breaks.
    fn model(cracks: impl Fn(f64) -> (u64, u64)) -> ModelTest {
        let curve = (0..=20)
            .map(|k| {
                let e = 0.0005 * k as f64;
                let (t, s) = cracks(e);
                CurvePoint {
                    step: k,
                    time_s: 0.0,
                    axial_strain: e,
                    lateral_strain: -0.2 * e,
                    volumetric_strain: 0.6 * e,
                    deviatoric_stress_mpa: 10_000.0 * e,
                    axial_stress_mpa: 10_000.0 * e + 3.0,
                    confining_stress_mpa: 3.0,
                    cracks_tensile: t,
                    cracks_shear: s,
                    unbalanced_force_ratio: 0.0,
                }
            })
            .collect();
        ModelTest::from_curve(3.0, curve, cracks(0.01))
    }

    fn lab(text: &str) -> Measurements {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lab.csv");
        std::fs::write(&path, text).unwrap();
        Measurements::read(&path).unwrap()
    }

    /// The tensile fraction of the cracks up to the measured peak is one more term, (f_model −
    /// f_lab) ÷ [`TENSILE_FRACTION_SCALE`]; the counts themselves do not enter, and without
    /// `tensile_cracks` there is no such term.
    #[test]
    fn the_tensile_fraction_of_the_cracks_at_the_peak_is_compared() {
        // Lab: peak 100 MPa at ε = 0.01 (then softening); 40 cracks by the peak, 10 tensile.
        let rows = |tensile: bool| {
            let mut s = String::from(if tensile {
                "confining_mpa,axial_strain,deviatoric_stress_mpa,cracks,tensile_cracks\n"
            } else {
                "confining_mpa,axial_strain,deviatoric_stress_mpa,cracks\n"
            });
            for (e, q, n, nt) in [
                (0.0025, 25.0, 0, 0),
                (0.005, 50.0, 4, 1),
                (0.0075, 75.0, 20, 5),
                (0.01, 100.0, 40, 10),
                (0.0125, 80.0, 90, 30),
            ] {
                s.push_str(&format!("3,{e},{q},{n}"));
                if tensile {
                    s.push_str(&format!(",{nt}"));
                }
                s.push('\n');
            }
            s
        };
        // The model: three times as many breaks, half of them tensile (f = 0.5 against 0.25).
        let m = model(|e| {
            let n = (12_000.0 * e) as u64;
            (n / 2, n - n / 2)
        });
        let with = misfit(&lab(&rows(true)), std::slice::from_ref(&m));
        let d = with.tests[0]
            .tensile_fraction_abs
            .expect("a crack-mode term");
        assert_abs_diff_eq!(d, 0.5 - 0.25, epsilon = 1e-12);
        let without = misfit(&lab(&rows(false)), std::slice::from_ref(&m));
        assert_eq!(without.tests[0].tensile_fraction_abs, None);
        assert_eq!(with.terms, without.terms + 1);
        let sum_sq = |f: &Misfit| f.total * f.total * f.terms as f64;
        assert_abs_diff_eq!(
            sum_sq(&with) - sum_sq(&without),
            (d / TENSILE_FRACTION_SCALE).powi(2),
            epsilon = 1e-9
        );
        // `compare` lists both fractions.
        let c = crate::fit::compare::compare(&lab(&rows(true)), "m", std::slice::from_ref(&m));
        let p = c
            .properties
            .iter()
            .find(|p| p.property.starts_with("tensile fraction"))
            .expect("the crack mode in compare");
        assert_eq!((p.measured, p.model), (0.25, 0.5));
        // A model that has broken nothing by the lab's peak is as far off as any mix can be.
        let intact = model(|_| (0, 0));
        let f = misfit(&lab(&rows(true)), &[intact]);
        assert_abs_diff_eq!(
            f.tests[0].tensile_fraction_abs.unwrap(),
            0.75,
            epsilon = 1e-12
        );
    }

    /// A lab curve with one loop (top 0.004, 40 MPa; unloading at 20 GPa to 12 MPa) and a model
    /// loop `e_model` GPa: the relative error of the unloading modulus is one more term, a missing
    /// model loop counts 100 %, and the model must run the lab's cycles.
    #[test]
    fn the_unloading_moduli_of_the_lab_loops_are_compared() {
        let text = "confining_mpa,axial_strain,deviatoric_stress_mpa\n\
                    3,0.002,20\n3,0.004,40\n3,0.0026,12\n3,0.0035,30\n3,0.006,55\n3,0.008,60\n\
                    3,0.01,50\n";
        let lab = lab(text);
        assert_abs_diff_eq!(
            lab.curves[0].loops[0].unloading_modulus_gpa,
            20.0,
            epsilon = 1e-9
        );
        let with_loop = |e_model: f64| {
            let mut m = model(|_| (0, 0));
            m.loops = vec![crate::lab::cycles::UnloadLoop {
                top_index: 8,
                top_strain: 0.004,
                top_q_mpa: 40.0,
                bottom_strain: 0.004 - 28.0 / (e_model * 1e3),
                bottom_q_mpa: 12.0,
                unloading_modulus_gpa: e_model,
            }];
            m
        };
        let f = misfit(&lab, &[with_loop(25.0)]);
        assert_abs_diff_eq!(
            f.tests[0].unloading_modulus_rel.unwrap(),
            0.25,
            epsilon = 1e-12
        );
        let missing = misfit(&lab, &[model(|_| (0, 0))]);
        assert_eq!(missing.tests[0].unloading_modulus_rel, Some(1.0));
        let plain = lab_without_loop();
        assert_eq!(
            misfit(&plain, &[with_loop(25.0)]).tests[0].unloading_modulus_rel,
            None
        );
        // The protocol check: no cycles, or cycles elsewhere, are refused before any run.
        let mut test = crate::lab::protocol::TestConfig::default();
        let err = check_protocol(&lab, &test).unwrap_err().to_string();
        assert!(
            err.contains("test.unload_reload.at_axial_strain") && err.contains("absent"),
            "{err}"
        );
        test.unload_reload = Some(crate::lab::cycles::UnloadReload {
            at_axial_strain: vec![0.006],
            to_fraction: 0.3,
        });
        assert!(check_protocol(&lab, &test).is_err());
        test.unload_reload.as_mut().unwrap().at_axial_strain = vec![0.0039];
        check_protocol(&lab, &test).unwrap();
        check_protocol(&plain, &crate::lab::protocol::TestConfig::default()).unwrap();
    }

    fn lab_without_loop() -> Measurements {
        lab(
            "confining_mpa,axial_strain,deviatoric_stress_mpa\n3,0.002,20\n3,0.004,40\n3,0.006,55\n",
        )
    }
}

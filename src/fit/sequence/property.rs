//! The macro properties the calibration sequence matches, and each one's residual on one
//! packing's tests ([`super`] gives the equations and the directions matched to each).

use crate::fit::misfit::{POISSON_SCALE, summaries_at};
use crate::lab::measured::{MeasuredSummary, Measurements};
use crate::lab::simulate::ModelTest;
use serde::Serialize;

/// A macro property the sequence matches (module docs give each residual).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Property {
    /// Young's modulus: r = ⟨ln(E_model / E_lab)⟩ over the tests.
    Modulus,
    /// Mean Poisson's ratio: r = (ν̄_model − ν̄_lab) / 0.25.
    Poisson,
    /// Peak deviatoric stress: r = ⟨ln(q_model / q_lab)⟩ over the tests.
    Peak,
    /// Slope b of σ1 = a + b·σ3 over the peaks: r = (b_model − b_lab) / b_lab.
    Slope,
    /// Growth of E with confinement: r = (β_model − β_lab)·Δσ3, β the least-squares slope of
    /// ln E over σ3 and Δσ3 the tested span (the change of ln E over the tests that the model
    /// gets wrong). No base direction moves it: linear contacts with intact bonds give a modulus
    /// that does not depend on σ3. Matched only when an effect is moved ([`Scope`]).
    ModulusTrend,
}

impl Property {
    /// Every property, in the order of the residual vector.
    pub const ALL: [Property; 5] = [
        Property::Modulus,
        Property::Poisson,
        Property::Peak,
        Property::Slope,
        Property::ModulusTrend,
    ];

    /// Name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Property::Modulus => "mean E",
            Property::Poisson => "mean ν",
            Property::Peak => "mean peak",
            Property::Slope => "σ1–σ3 slope",
            Property::ModulusTrend => "E growth with σ3",
        }
    }

    /// Whether the measurements hold the property (two σ3 with peaks for the slope).
    pub(super) fn measured(self, measured: &Measurements) -> bool {
        let s: Vec<MeasuredSummary> = measured
            .confinements_mpa()
            .iter()
            .filter_map(|&s| measured.summary_at(s))
            .collect();
        let count =
            |f: fn(&MeasuredSummary) -> Option<f64>| s.iter().filter(|x| f(x).is_some()).count();
        match self {
            Property::Modulus => count(|x| x.youngs_modulus_gpa) > 0,
            Property::Poisson => count(|x| x.poisson_ratio) > 0,
            Property::Peak => count(|x| x.peak_deviatoric_stress_mpa) > 0,
            Property::Slope => count(|x| x.peak_deviatoric_stress_mpa) > 1,
            Property::ModulusTrend => count(|x| x.youngs_modulus_gpa) > 1,
        }
    }

    /// The residual on one packing's tests (None when no test pair has the value).
    pub(super) fn residual(self, measured: &Measurements, tests: &[ModelTest]) -> Option<f64> {
        let pairs: Vec<(MeasuredSummary, MeasuredSummary)> = tests
            .iter()
            .filter_map(|t| summaries_at(measured, t))
            .collect();
        let both = |f: fn(&MeasuredSummary) -> Option<f64>| -> Vec<(f64, f64, f64)> {
            pairs
                .iter()
                .filter_map(|(l, m)| Some((l.confining_mpa, f(l)?, f(m)?)))
                .filter(|(_, l, m)| l.is_finite() && m.is_finite())
                .collect()
        };
        let means = |v: Vec<(f64, f64, f64)>| {
            let n = v.len() as f64;
            (n > 0.0).then(|| {
                (
                    v.iter().map(|p| p.1).sum::<f64>() / n,
                    v.iter().map(|p| p.2).sum::<f64>() / n,
                )
            })
        };
        match self {
            Property::Modulus => mean_log_ratio(&both(|x| x.youngs_modulus_gpa)),
            Property::Poisson => {
                means(both(|x| x.poisson_ratio)).map(|(l, m)| (m - l) / POISSON_SCALE)
            }
            Property::Peak => mean_log_ratio(&both(|x| x.peak_deviatoric_stress_mpa)),
            Property::Slope => {
                let peaks = both(|x| x.peak_deviatoric_stress_mpa);
                let s3: Vec<f64> = peaks.iter().map(|p| p.0).collect();
                let s1 = |pick: fn(&(f64, f64, f64)) -> f64| {
                    peaks.iter().map(|p| p.0 + pick(p)).collect::<Vec<_>>()
                };
                let (bl, _) = crate::lab::curve::linear_fit(&s3, &s1(|p| p.1))?;
                let (bm, _) = crate::lab::curve::linear_fit(&s3, &s1(|p| p.2))?;
                (bl > 0.0).then(|| (bm - bl) / bl)
            }
            Property::ModulusTrend => {
                let e = both(|x| x.youngs_modulus_gpa);
                if e.iter().any(|p| p.1 <= 0.0 || p.2 <= 0.0) {
                    return None;
                }
                let s3: Vec<f64> = e.iter().map(|p| p.0).collect();
                let span = s3.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                    - s3.iter().copied().fold(f64::INFINITY, f64::min);
                let ln = |pick: fn(&(f64, f64, f64)) -> f64| {
                    e.iter().map(|p| pick(p).ln()).collect::<Vec<_>>()
                };
                let (bl, _) = crate::lab::curve::linear_fit(&s3, &ln(|p| p.1))?;
                let (bm, _) = crate::lab::curve::linear_fit(&s3, &ln(|p| p.2))?;
                (span > 0.0).then_some((bm - bl) * span)
            }
        }
    }
}

/// Mean over the tests of ln(model / lab), from (σ3, lab, model) triples; None without a test or
/// with a value ≤ 0. The misfit takes each test's relative error, so a direction that scales a
/// property at every σ3 alike lowers the misfit most where this mean is zero. The log of the
/// ratio of the means would weight the tests at high σ3, where the values are largest, more.
fn mean_log_ratio(v: &[(f64, f64, f64)]) -> Option<f64> {
    if v.is_empty() || v.iter().any(|p| p.1 <= 0.0 || p.2 <= 0.0) {
        return None;
    }
    Some(v.iter().map(|p| (p.2 / p.1).ln()).sum::<f64>() / v.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// E matched test by test: a model whose E grows less with σ3 than the lab's, scaled so that
    /// its residual is zero, has relative errors about zero, the lowest σ3 within the spread.
    /// Matching the mean E instead leaves the lowest σ3 off by most of the difference.
    #[test]
    fn e_and_the_peak_are_matched_by_the_mean_log_ratio_of_the_tests() {
        let lab = [(3.0, 2.93), (6.0, 4.73), (9.0, 6.06)];
        let shape = [3.22, 4.58, 5.86]; // E(9)/E(3) 1.82 against the lab's 2.07
        let triples = |f: f64| -> Vec<(f64, f64, f64)> {
            lab.iter()
                .zip(shape)
                .map(|(&(s, l), m)| (s, l, f * m))
                .collect()
        };
        let r0 = mean_log_ratio(&triples(1.0)).unwrap();
        let at_zero = triples((-r0).exp());
        approx::assert_abs_diff_eq!(mean_log_ratio(&at_zero).unwrap(), 0.0, epsilon = 1e-12);
        let err = |v: &[(f64, f64, f64)], k: usize| v[k].2 / v[k].1 - 1.0;
        assert!(err(&at_zero, 0) > 0.0 && err(&at_zero, 2) < 0.0);
        assert!(err(&at_zero, 0) < 0.10 && err(&at_zero, 2) > -0.10);
        let lab_sum: f64 = lab.iter().map(|p| p.1).sum();
        let by_means = triples(lab_sum / shape.iter().sum::<f64>());
        assert!(err(&by_means, 0) > 0.10, "{}", err(&by_means, 0));
        assert!(mean_log_ratio(&[]).is_none());
        assert!(mean_log_ratio(&[(3.0, 2.0, 0.0)]).is_none());
    }
}

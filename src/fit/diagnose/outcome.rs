//! The conclusion of a diagnosis from its judged candidates.
//!
//! - No candidate: [`Outcome::NoCandidate`].
//! - The lowest-misfit candidate that *explains* (beyond the noise and paying for its parameter,
//!   see [`super::status`]) is named alone only when it also beats every *rival* beyond the
//!   noise. A rival is any other candidate that gains more than one standard error over the
//!   base (it explains or is undecidable): it is an alternative explanation of the same error.
//!   Its *lead* over a rival r is the paired gain ([`super::paired_gain`]) of the winner w
//!   over r on the same packings, ℓ = mean_k(m_r,k − m_w,k) with standard error se_ℓ, and it
//!   counts when ℓ > t·se_ℓ with the same one-sided Student-t quantile t (P − 1 degrees of
//!   freedom, α = 0.05/m, m candidates) that the gain over the base must clear: naming one
//!   effect claims that it beats each alternative, and each claim needs the same evidence.
//!   Otherwise the outcome is [`Outcome::NotToldApart`], the winner first and then the rivals it
//!   does not beat, lowest mean misfit first.
//! - No candidate explains: the most significant undecidable one ([`Outcome::Undecidable`]),
//!   else re-calibration alone ([`Outcome::Recalibration`]).

use super::{Candidate, Outcome, Status, paired_gain};

/// A difference `d` in units of its standard error `se` (`d` itself without one).
pub(super) fn in_se(d: f64, se: f64) -> f64 {
    if se > 0.0 { d / se } else { d }
}

/// Gain in standard errors (the gain itself with one packing).
pub(super) fn z(c: &Candidate) -> f64 {
    in_se(c.gain, c.gain_se)
}

pub(super) fn most_significant<'a>(
    candidates: impl Iterator<Item = &'a Candidate>,
) -> Option<&'a Candidate> {
    candidates.max_by(|a, b| z(a).total_cmp(&z(b)))
}

/// The lead ℓ ± se_ℓ of `winner` over `rival`: the paired mean of the rival's misfit minus the
/// winner's over the packings.
pub(super) fn lead(winner: &Candidate, rival: &Candidate) -> (f64, f64) {
    paired_gain(&rival.fitted.replicated, &winner.fitted.replicated)
}

/// True when `winner` beats `rival` beyond the noise (the winner's own threshold).
fn told_apart(winner: &Candidate, rival: &Candidate) -> bool {
    let (l, se) = lead(winner, rival);
    se.is_finite() && l > winner.t_critical * se
}

/// The candidates that `winner` does not beat beyond the noise, among those that gain more than
/// one standard error over the base, in the order given (lowest mean misfit first).
pub(super) fn rivals<'a>(winner: &Candidate, candidates: &'a [Candidate]) -> Vec<&'a Candidate> {
    candidates
        .iter()
        .filter(|c| c.kind != winner.kind)
        .filter(|c| matches!(c.status, Status::Explains | Status::Undecidable))
        .filter(|c| !told_apart(winner, c))
        .collect()
}

/// The conclusion from candidates sorted by mean misfit (lowest first).
pub(super) fn outcome(candidates: &[Candidate]) -> Outcome {
    if candidates.is_empty() {
        return Outcome::NoCandidate;
    }
    if let Some(w) = candidates.iter().find(|c| c.status == Status::Explains) {
        let rivals = rivals(w, candidates);
        if rivals.is_empty() {
            return Outcome::Effect(w.kind.clone());
        }
        let kinds = std::iter::once(w).chain(rivals).map(|c| c.kind.clone());
        return Outcome::NotToldApart(kinds.collect());
    }
    let undecided = candidates
        .iter()
        .filter(|c| c.status == Status::Undecidable);
    match most_significant(undecided) {
        Some(c) => Outcome::Undecidable(c.kind.clone()),
        None => Outcome::Recalibration,
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Fitted, Replicated, judge};
    use super::*;
    use crate::lab::effects::Effect;
    use crate::lab::stats::mean_sd;

    const BASE: [f64; 3] = [0.30, 0.25, 0.28];

    fn fitted(per_packing: &[f64], parameters: usize) -> Fitted {
        let (mean, sd) = mean_sd(per_packing);
        Fitted {
            model: crate::lab::study::RunConfig::embedded_default(),
            parameters: (0..parameters).map(|i| (format!("p{i}"), 1.0)).collect(),
            search_misfit: per_packing[0],
            evaluations: 1,
            replicated: Replicated {
                per_packing: per_packing.to_vec(),
                mean,
                sd,
                terms: 40,
                features: Vec::new(),
            },
        }
    }

    /// A candidate whose misfit is the base's minus `gain` on each packing, judged with the
    /// threshold t = 2.9 (about the 5 % one-sided quantile with two degrees of freedom).
    fn candidate(kind: &str, gain: [f64; 3]) -> Candidate {
        let effect: Vec<f64> = BASE.iter().zip(gain).map(|(b, g)| b - g).collect();
        let mut c = judge(
            kind.into(),
            Effect::catalogue()[0].clone(),
            fitted(&effect, 5),
            &fitted(&BASE, 4),
            2.9,
        );
        c.delta_aicc = -5.0;
        c.status = super::super::status(&c);
        c
    }

    fn sorted(mut c: Vec<Candidate>) -> Vec<Candidate> {
        c.sort_by(|a, b| {
            a.fitted
                .replicated
                .mean
                .total_cmp(&b.fitted.replicated.mean)
        });
        c
    }

    #[test]
    fn a_winner_far_ahead_of_every_rival_is_named_alone() {
        let c = sorted(vec![
            candidate("partial_bonding", [0.20, 0.21, 0.19]),
            candidate("hertz_stiffness", [0.09, 0.10, 0.08]),
            candidate("crack_closure", [0.01, -0.02, 0.005]),
        ]);
        assert_eq!(c[0].status, Status::Explains);
        assert_eq!(c[1].status, Status::Explains, "a rival that explains too");
        assert_eq!(outcome(&c), Outcome::Effect("partial_bonding".into()));
    }

    /// Two effects that both clear the bar against the base, one slightly lower on every
    /// packing but not beyond the noise: both are reported, the lower first.
    #[test]
    fn a_winner_not_ahead_of_a_rival_beyond_the_noise_is_not_named_alone() {
        let c = sorted(vec![
            candidate("bond_stiffness_scatter", [0.10, 0.12, 0.08]),
            candidate("strength_scatter", [0.11, 0.11, 0.10]),
            candidate("crack_closure", [0.01, -0.02, 0.005]),
        ]);
        let (l, se) = lead(&c[0], &c[1]);
        assert!(l > 0.0 && l < 2.9 * se, "lead {l} ± {se}");
        assert_eq!(
            outcome(&c),
            Outcome::NotToldApart(vec![
                "strength_scatter".into(),
                "bond_stiffness_scatter".into()
            ])
        );
        let given = fitted(&BASE, 4);
        let v = super::super::verdict(&outcome(&c), &given.replicated, &given, false, &c, 3);
        assert!(
            v.starts_with("not told apart: strength_scatter explains"),
            "{v}"
        );
        let lead_words = format!("the lead of strength_scatter {l:+.4} ± {se:.4}");
        assert!(v.contains(&lead_words), "{v}");
        assert!(!v.contains("crack_closure"), "{v}");
    }

    /// A rival that gains over the base but is not itself beyond the noise still counts: the
    /// data do not rule it out.
    #[test]
    fn an_undecidable_rival_close_to_the_winner_keeps_the_winner_from_being_named() {
        let c = sorted(vec![
            candidate("strength_scatter", [0.10, 0.11, 0.09]),
            candidate("layer_anisotropy", [0.10, 0.02, 0.10]),
        ]);
        assert_eq!(c[0].status, Status::Explains);
        assert_eq!(c[1].status, Status::Undecidable);
        assert!(matches!(outcome(&c), Outcome::NotToldApart(k) if k.len() == 2));
    }

    #[test]
    fn without_a_candidate_that_explains_the_most_significant_undecidable_one_is_reported() {
        let c = sorted(vec![
            candidate("strength_scatter", [0.10, -0.02, 0.10]),
            candidate("crack_closure", [0.04, 0.03, 0.05]),
            candidate("hertz_stiffness", [-0.01, 0.0, 0.005]),
        ]);
        assert!(c.iter().all(|c| c.status != Status::Explains));
        assert_eq!(outcome(&c), Outcome::Undecidable("crack_closure".into()));
        let none = sorted(vec![candidate("hertz_stiffness", [-0.01, 0.0, 0.005])]);
        assert_eq!(outcome(&none), Outcome::Recalibration);
        assert_eq!(outcome(&[]), Outcome::NoCandidate);
    }
}

//! The diagnosis in words: what each candidate changed, the verdict, and the printed report.

use super::*;

fn names(p: &[(String, f64)]) -> String {
    p.iter()
        .map(|(n, v)| format!("{} = {v:.4}", n.rsplit('.').next().unwrap_or(n)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// What an effect measurably changed: the features it lowered and raised by more than 10 %.
fn changed(features: &[FeatureChange]) -> String {
    let list = |lowered: bool| {
        features
            .iter()
            .filter(|f| f.before.max(f.after) > 0.005)
            .filter(|f| {
                if lowered {
                    f.removed() > 0.1
                } else {
                    f.removed() < -0.1
                }
            })
            .map(|f| format!("{} {:.3} -> {:.3}", f.feature, f.before, f.after))
            .collect::<Vec<_>>()
    };
    let (down, up) = (list(true), list(false));
    let mut s = String::new();
    if !down.is_empty() {
        let _ = write!(s, "it lowered the {} error", down.join(", the "));
    }
    if !up.is_empty() {
        let sep = if s.is_empty() { "it" } else { "; it" };
        let _ = write!(s, "{sep} raised the {} error", up.join(", the "));
    }
    if s.is_empty() {
        s = "no error feature moved by more than 10 %".into();
    }
    s
}

/// How the candidate's parameter was paid for: the held-out check where it ran, else ΔAICc.
fn cost(c: &Candidate) -> String {
    match &c.held_out {
        Some(h) => format!(
            "fitted at σ3 = {} MPa alone, it predicts σ3 = {} MPa with misfit {:.4} ± {:.4} \
             against the base's {:.4} ± {:.4} (gain {:.4} ± {:.4}; {}); ΔAICc {:.1}",
            list_mpa(&h.fitted_mpa),
            list_mpa(&h.held_out_mpa),
            h.effect.mean,
            h.effect.sd,
            h.base.mean,
            h.base.sd,
            h.gain,
            h.gain_se,
            if h.pays {
                "better by more than one standard error"
            } else {
                "more than one standard error better is needed"
            },
            c.delta_aicc
        ),
        None => format!("ΔAICc {:.1} (< 0 needed)", c.delta_aicc),
    }
}

fn list_mpa(s3: &[f64]) -> String {
    s3.iter()
        .map(|s| format!("{s}"))
        .collect::<Vec<_>>()
        .join(", ")
}

pub(super) fn verdict(
    outcome: &Outcome,
    given: &Replicated,
    base: &Fitted,
    refit_helped: bool,
    candidates: &[Candidate],
    packings: usize,
) -> String {
    let b = &base.replicated;
    let recal = if refit_helped {
        format!(
            "re-calibrating {} takes the misfit from {:.4} ± {:.4} to {:.4} ± {:.4} ({packings} packing(s))",
            names(&base.parameters),
            given.mean,
            given.sd,
            b.mean,
            b.sd
        )
    } else {
        format!(
            "the model as given, {:.4} ± {:.4} ({packings} packing(s)), is not improved by \
             re-fitting {} on the search packing",
            given.mean,
            given.sd,
            base.parameters
                .iter()
                .map(|(n, _)| n.rsplit('.').next().unwrap_or(n))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let find = |k: &str| {
        candidates
            .iter()
            .find(|c| c.kind == k)
            .expect("a candidate")
    };
    // What an effect that explains removed, against the re-calibrated base.
    let explains = |c: &Candidate| {
        format!(
            "{} explains what re-calibration cannot: with {} the misfit is {:.4} ± {:.4} against \
             {:.4} ± {:.4} for the re-calibrated base ({:.1} standard errors; {})",
            c.kind,
            names(&c.fitted.parameters),
            c.fitted.replicated.mean,
            c.fitted.replicated.sd,
            b.mean,
            b.sd,
            z(c),
            cost(c),
        )
    };
    match outcome {
        Outcome::Effect(k) => {
            let c = find(k);
            format!("{}; {}", explains(c), changed(&c.features))
        }
        Outcome::NotToldApart(kinds) => {
            let w = find(&kinds[0]);
            let rivals = kinds[1..]
                .iter()
                .map(|k| {
                    let r = find(k);
                    let (l, se) = super::outcome::lead(w, r);
                    format!(
                        "{k} ({:.4} ± {:.4}; the lead of {} {l:+.4} ± {se:.4}, {:.1} standard \
                         errors of {:.1} needed)",
                        r.fitted.replicated.mean,
                        r.fitted.replicated.sd,
                        w.kind,
                        super::outcome::in_se(l, se),
                        w.t_critical
                    )
                })
                .collect::<Vec<_>>()
                .join("; ");
            format!(
                "not told apart: {}, but the data do not tell it apart from {rivals} (naming one \
                 takes more packings, or tests in which these effects differ); {}",
                explains(w),
                changed(&w.features)
            )
        }
        Outcome::Undecidable(k) => {
            let c = find(k);
            let t_needed = c.t_critical;
            format!(
                "undecidable at this noise level: {recal}; the best effect, {k}, lowers it by \
                 {:.4} ± {:.4} (standard error over packings; {:.1} needed), {}; {}",
                c.gain,
                c.gain_se,
                t_needed,
                cost(c),
                changed(&c.features)
            )
        }
        Outcome::Recalibration => {
            let tail = super::outcome::most_significant(candidates.iter())
                .map(|c| {
                    format!(
                        "; no effect removes more than one standard error of the packing scatter \
                         (best {}: {:.4} ± {:.4})",
                        c.kind, c.gain, c.gain_se
                    )
                })
                .unwrap_or_default();
            let lead = if refit_helped {
                "explained by re-calibration alone"
            } else {
                "no effect is indicated"
            };
            format!("{lead}: {recal}{tail}")
        }
        Outcome::NoCandidate => format!(
            "no candidate effect is left to try (each is in the model or an alternative to one \
             in it); {recal}"
        ),
    }
}

/// Plain-text report of a diagnosis.
pub fn format_diagnosis(d: &Diagnosis) -> String {
    let mut s = String::new();
    let r = |x: &Replicated| format!("{:.4} ± {:.4}", x.mean, x.sd);
    if d.sequence_evaluations > 0 {
        let _ = writeln!(
            s,
            "every fit starts with a calibration sequence of {} evaluation(s) on the search \
             packing (E*, κ*, bond strengths, μ and φ̄, σ̄c, and the candidate's parameter)",
            d.sequence_evaluations
        );
    }
    let _ = writeln!(s, "as given        {}", r(&d.given));
    let _ = writeln!(
        s,
        "re-calibrated   {}  ({})",
        r(&d.recalibrated.replicated),
        names(&d.recalibrated.parameters)
    );
    let _ = writeln!(
        s,
        "{:<24} {:>17} {:>17} {:>8} {:<12} fitted",
        "effect", "misfit", "gain ± se", "dAICc", "status"
    );
    for c in &d.candidates {
        let _ = writeln!(
            s,
            "{:<24} {:>17} {:>8.4} ± {:<6.4} {:>8.1} {:<12} {}",
            c.kind,
            r(&c.fitted.replicated),
            c.gain,
            c.gain_se,
            c.delta_aicc,
            format!("{:?}", c.status),
            names(&c.fitted.parameters)
        );
    }
    for c in &d.candidates {
        if let Some(h) = &c.held_out {
            let _ = writeln!(
                s,
                "held out, {}: fitted at σ3 = {} MPa, predicted at {} MPa: base {} ({}), \
                 effect {} ({}), gain {:.4} ± {:.4}",
                c.kind,
                list_mpa(&h.fitted_mpa),
                list_mpa(&h.held_out_mpa),
                r(&h.base),
                names(&h.base_parameters),
                r(&h.effect),
                names(&h.effect_parameters),
                h.gain,
                h.gain_se
            );
        }
    }
    let _ = writeln!(s, "\n{}", d.verdict);
    let _ = writeln!(
        s,
        "{} simulation(s) run, {} from cache, {:.0} s",
        d.runs, d.cache_hits, d.wall_clock_s
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With a shortened candidate list, "nothing left" is not "the whole catalogue is in".
    #[test]
    fn no_candidate_left_is_not_called_the_whole_catalogue() {
        let rep = Replicated {
            per_packing: vec![0.1],
            mean: 0.1,
            sd: 0.0,
            terms: 9,
            features: Vec::new(),
        };
        let base = Fitted {
            model: RunConfig::default(),
            parameters: Vec::new(),
            search_misfit: 0.1,
            evaluations: 0,
            replicated: rep.clone(),
        };
        let v = verdict(&Outcome::NoCandidate, &rep, &base, false, &[], 3);
        assert!(v.starts_with("no candidate effect is left to try"), "{v}");
        assert!(!v.contains("every catalogued"), "{v}");
    }
}

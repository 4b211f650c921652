//! A summary row against a curve (rule 6 of the parent module's docs, and rule 5 on the
//! combination of given and derived values).

use super::*;

/// One disagreement: (refused when the two are one test, column, message).
type Finding = (bool, &'static str, String);

/// A summary row, the curve it is compared with, and the texts shared by the messages.
struct Pair<'a> {
    file: &'a Path,
    line: usize,
    s: &'a MeasuredSummary,
    c: &'a CurveAt,
    /// The curve's derived summary.
    d: MeasuredSummary,
    /// The same test (same `test_id`), else the pair [`Measurements::summary_at`] combines.
    linked: bool,
    /// Which curve, for messages.
    whose: String,
    /// `file:line` of the curve's peak.
    peak_at: String,
    /// What to do about a disagreement.
    fix: &'static str,
    /// The curve ends at its highest point and the row gives a higher peak.
    stops_early: bool,
    /// The curve's last axial strain [-].
    last_strain: f64,
}

/// A summary row against a curve: `linked` = the same test (same `test_id`: refused when they
/// disagree), else the pair [`Measurements::summary_at`] combines at one σ3 (warnings).
pub(in crate::lab::measured) fn check_pair(
    file: &Path,
    line: usize,
    s: &MeasuredSummary,
    c: &CurveAt,
    linked: bool,
    warnings: &mut Vec<String>,
) -> Result<(), MeasuredError> {
    let id = &c.curve.test_id;
    let d = c.curve.derived_summary();
    let Some(ip) = peak_index(&c.curve.points) else {
        return Ok(());
    };
    let peak_at = format!("{}:{}", c.curve.source.display(), c.lines[ip]);
    let whose = if linked {
        format!("the curve of the same test `{id}` ({})", c.span())
    } else {
        format!(
            "the curve of test `{id}` at the same σ3 ({}; summary_at combines it with this row)",
            c.span()
        )
    };
    let fix = if linked {
        "they are one test, so one of them is wrong: fix its units, or the test_id if they are \
         different tests"
    } else {
        "if they are different tests this may be fine (replicates); else fix the units of the \
         wrong one"
    };
    // A curve that ends at its highest point may stop before the peak (gauges lost, or only
    // the first part written): a higher peak given here is then no contradiction.
    let pts = &c.curve.points;
    let ends_at_max = ip + 1 == pts.len();
    let stops_early = ends_at_max
        && s.peak_deviatoric_stress_mpa
            .zip(d.peak_deviatoric_stress_mpa)
            .is_some_and(|(g, dv)| g > dv);
    let pair = Pair {
        file,
        line,
        s,
        c,
        d,
        linked,
        whose,
        peak_at,
        fix,
        stops_early,
        last_strain: pts[pts.len() - 1].axial_strain,
    };
    let mut out: Result<(), MeasuredError> = Ok(());
    let found = [pair.peak(), pair.modulus(), pair.strain_at_peak()];
    for (refuse, column, message) in found.into_iter().flatten() {
        let e = at(MeasuredErrorKind::Inconsistent, file, line, column, message);
        if refuse && linked {
            if out.is_ok() {
                out = Err(e);
            }
        } else {
            warnings.push(e.to_string());
        }
    }
    out?;
    pair.combined_ratio(ends_at_max, warnings)
}

/// `max(a/b, b/a)` for two positive values.
fn factor(a: f64, b: f64) -> Option<f64> {
    (a > 0.0 && b > 0.0).then(|| (a / b).max(b / a))
}

/// The unit slips that would make a given value `g` of `column` and the curve's `dv` agree
/// within `limit`, as a parenthesised hint (empty when none does).
fn scale_hint(column: &str, g: f64, dv: f64, limit: f64) -> String {
    let slips: &[(f64, &str, &str)] = match column {
        PEAK => &[
            (
                1000.0,
                "this value in kPa: divide it by 1000",
                "the curve's deviatoric_stress_mpa in kPa: divide it by 1000",
            ),
            (
                1.0 / 0.006895,
                "this value in psi: multiply it by 0.006895",
                "the curve's deviatoric_stress_mpa in psi: multiply it by 0.006895",
            ),
        ],
        YOUNGS => &[
            (
                1000.0,
                "this value in MPa: divide it by 1000",
                "the curve's deviatoric_stress_mpa in kPa: divide it by 1000",
            ),
            (
                100.0,
                "the curve's axial_strain in percent: divide it by 100",
                "this value computed from strains in percent: multiply it by 100",
            ),
        ],
        _ => &[(
            100.0,
            "this value in percent: divide it by 100",
            "the curve's axial_strain in percent: divide it by 100",
        )],
    };
    let r = g / dv;
    slips
        .iter()
        .find_map(|&(k, here, curve)| {
            let (after, text) = if r > 1.0 {
                (r / k, here)
            } else {
                (r * k, curve)
            };
            (after.max(1.0 / after) <= limit).then(|| format!(" (probably {text})"))
        })
        .unwrap_or_default()
}

impl Pair<'_> {
    /// Peak against peak (within [`PEAK_AGREEMENT`], or [`TRUNCATED_PEAK_AGREEMENT`] when the
    /// curve may stop before the peak).
    fn peak(&self) -> Option<Finding> {
        let (s, d, whose, peak_at, fix) = (self.s, &self.d, &self.whose, &self.peak_at, self.fix);
        let stops_early = self.stops_early;
        if let (Some(g), Some(dv)) = (s.peak_deviatoric_stress_mpa, d.peak_deviatoric_stress_mpa)
            && let Some(f) = factor(g, dv).filter(|f| *f > PEAK_AGREEMENT)
        {
            let (refuse, allowed) = if stops_early {
                (
                    f > TRUNCATED_PEAK_AGREEMENT,
                    format!(
                        "the curve ends at its highest point, so it may stop before the peak: \
                         accepted up to a factor {TRUNCATED_PEAK_AGREEMENT} with this warning"
                    ),
                )
            } else {
                (true, format!("allowed: within a factor {PEAK_AGREEMENT}"))
            };
            return Some((
                refuse,
                PEAK,
                format!(
                    "peak_deviatoric_stress_mpa = {g} MPa here but {whose} peaks at {dv} MPa \
                     ({peak_at}): a factor {}{} ({allowed}); {fix}",
                    sig(f),
                    scale_hint(PEAK, g, dv, PEAK_AGREEMENT)
                ),
            ));
        }
        None
    }

    /// Modulus against modulus (within [`MODULUS_AGREEMENT`]).
    fn modulus(&self) -> Option<Finding> {
        let (s, d, whose, fix) = (self.s, &self.d, &self.whose, self.fix);
        if let (Some(g), Some(dv)) = (s.youngs_modulus_gpa, d.youngs_modulus_gpa)
            && let Some(f) = factor(g, dv).filter(|f| *f > MODULUS_AGREEMENT)
        {
            return Some((
                true,
                YOUNGS,
                format!(
                    "youngs_modulus_gpa = {g} GPa here but {whose} gives E = {} GPa (tangent at \
                     50 % of peak): a factor {}{} (allowed: within a factor {MODULUS_AGREEMENT}); \
                     {fix}",
                    sig(dv),
                    sig(f),
                    scale_hint(YOUNGS, g, dv, MODULUS_AGREEMENT)
                ),
            ));
        }
        None
    }

    /// Strain at peak against strain at peak ([`STRAIN_AT_PEAK_AGREEMENT`]).
    fn strain_at_peak(&self) -> Option<Finding> {
        let (s, d, whose, peak_at, fix) = (self.s, &self.d, &self.whose, &self.peak_at, self.fix);
        let (stops_early, last_strain) = (self.stops_early, self.last_strain);
        if let (Some(g), Some(dv)) = (s.axial_strain_at_peak, d.axial_strain_at_peak)
            && let Some(f) = factor(g, dv)
            && !(stops_early && g > last_strain)
        {
            let (warn, refuse) = STRAIN_AT_PEAK_AGREEMENT;
            if f > warn {
                return Some((
                    f > refuse,
                    STRAIN_AT_PEAK,
                    format!(
                        "axial_strain_at_peak = {g} here but {whose} peaks at axial_strain = {dv} \
                         ({peak_at}): a factor {}{} (a warning beyond a factor {warn}, refused \
                         beyond {refuse} for one test); {fix}",
                        sig(f),
                        scale_hint(STRAIN_AT_PEAK, g, dv, warn)
                    ),
                ));
            }
        }
        None
    }

    /// Rule 5 on the combination of given and derived values.
    fn combined_ratio(
        &self,
        ends_at_max: bool,
        warnings: &mut Vec<String>,
    ) -> Result<(), MeasuredError> {
        let (file, line, s, d, c) = (self.file, self.line, self.s, &self.d, self.c);
        let (linked, whose) = (self.linked, &self.whose);
        // E·ε_peak/q_peak of the combination, when it mixes given and derived values (all given:
        // checked on the row; all derived: checked on the curve).
        let given = Given {
            e: s.youngs_modulus_gpa.is_some(),
            eps: s.axial_strain_at_peak.is_some(),
            q: s.peak_deviatoric_stress_mpa.is_some(),
        };
        let e = s.youngs_modulus_gpa.or(d.youngs_modulus_gpa);
        let eps = s.axial_strain_at_peak.or(d.axial_strain_at_peak);
        let q = s
            .peak_deviatoric_stress_mpa
            .or(d.peak_deviatoric_stress_mpa);
        let n_given = [given.e, given.eps, given.q].iter().filter(|g| **g).count();
        if n_given == 0 || n_given == 3 {
            return Ok(());
        }
        let column: Vec<&str> = [
            (given.q, PEAK),
            (given.e, YOUNGS),
            (given.eps, STRAIN_AT_PEAK),
        ]
        .iter()
        .filter(|(g, _)| *g)
        .map(|(_, c)| *c)
        .collect();
        let column = column.join("|");
        let what = format!(
            "(given here: {}; the rest derived from {whose})",
            column.replace('|', ", ")
        );
        let verdict = match (e, eps, q) {
            (Some(e), Some(eps), Some(q)) => {
                let offset = (!given.eps).then(|| c.curve.points[0].axial_strain);
                modulus_ratio(e, eps, q, given, offset, &what)
            }
            (Some(e), None, Some(q)) => {
                peak_over_modulus(q, e, &what).map_or(Verdict::Ok, Verdict::Refuse)
            }
            _ => Verdict::Ok,
        };
        match verdict {
            Verdict::Ok => {}
            Verdict::Warn(m) => warnings
                .push(at(MeasuredErrorKind::Inconsistent, file, line, &column, m).to_string()),
            Verdict::Refuse(m) => {
                let e = at(MeasuredErrorKind::Inconsistent, file, line, &column, m);
                if linked && !ends_at_max {
                    return Err(e);
                }
                warnings.push(e.to_string());
            }
        }
        Ok(())
    }
}

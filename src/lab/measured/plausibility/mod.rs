//! Plausibility checks of measured data (the rules and their thresholds are in the parent
//! module's docs and in `measurements/README.md`): values against the ranges a rock test can
//! have, and the values of one test against each other (modulus, peak, strain at peak, curve
//! against summary row, volumetric strain against axial and lateral).

use super::*;

mod curve;
mod pair;

pub(super) use curve::check_curve;
pub(super) use pair::check_pair;

/// A value that is possible but suspicious (warning) or impossible (refusal).
pub(super) enum Verdict {
    Ok,
    Warn(String),
    Refuse(String),
}

/// `x` with 4 significant digits, plain decimals where short.
pub(super) fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if (-4..6).contains(&mag) {
        let decimals = usize::try_from(3 - mag).unwrap_or(0);
        let s = format!("{x:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{x:.3e}")
    }
}

/// The unit conversions that bring a stress `v` (> `max`) to at most `max` MPa.
pub(super) fn stress_fix(v: f64, max: f64) -> String {
    let mut fixes = Vec::new();
    if v / 1e3 <= max {
        fixes.push(format!(
            "in kPa: divide by 1000 ({v} kPa = {} MPa)",
            sig(v / 1e3)
        ));
    } else if v / 1e6 <= max {
        fixes.push(format!(
            "in Pa: divide by 1e6 ({v} Pa = {} MPa)",
            sig(v / 1e6)
        ));
    }
    if v * 0.006895 <= max {
        fixes.push(format!(
            "in psi: multiply by 0.006895 ({v} psi = {} MPa)",
            sig(v * 0.006895)
        ));
    }
    if fixes.is_empty() {
        "no unit conversion (kPa / 1000, Pa / 1e6, psi x 0.006895) brings it into range: check \
         the column"
            .to_string()
    } else {
        format!(
            "the value is probably {}; stresses are in MPa",
            fixes.join(", or ")
        )
    }
}

pub(super) fn confining_warning(v: f64) -> String {
    format!(
        "confining_mpa = {v} MPa is above {WARN_CONFINING_MPA} MPa (accepted up to \
         {MAX_CONFINING_MPA} MPa): beyond most triaxial cells; if this is a high-pressure test, \
         ignore this warning; if the file is in kPa, divide by 1000 ({v} kPa = {} MPa)",
        sig(v / 1e3)
    )
}

pub(super) fn peak_warning(q: f64, what: &str) -> String {
    format!(
        "{what} = {q} MPa is above {WARN_DEVIATORIC_MPA} MPa (accepted up to \
         {MAX_DEVIATORIC_MPA} MPa): stronger than almost any rock; if the stresses are in kPa, \
         divide by 1000 ({q} kPa = {} MPa)",
        sig(q / 1e3)
    )
}

/// Which of E, ε_peak and q_peak are given in a summary row (else derived from a curve, where
/// unit factors of the derived ones cancel).
#[derive(Clone, Copy)]
pub(super) struct Given {
    pub(super) e: bool,
    pub(super) eps: bool,
    pub(super) q: bool,
}

/// Rule "E·ε_peak/q_peak within [`MODULUS_RATIO_LIMITS`]"; `what` says where the values come
/// from; `offset` = the first axial strain of the curve the strain at peak is from.
pub(super) fn modulus_ratio(
    e_gpa: f64,
    eps: f64,
    q_mpa: f64,
    given: Given,
    offset: Option<f64>,
    what: &str,
) -> Verdict {
    if e_gpa <= 0.0 || eps <= 0.0 || q_mpa <= 0.0 {
        return Verdict::Ok;
    }
    let r = e_gpa * 1e3 * eps / q_mpa;
    let (lo, hi) = MODULUS_RATIO_LIMITS;
    let (wlo, whi) = MODULUS_RATIO_WARN;
    if (wlo..=whi).contains(&r) {
        return Verdict::Ok;
    }
    let in_band = |x: f64| (lo..=hi).contains(&x);
    // A conversion is worth naming when it lands near the band (the data may be odd as well).
    let near_band = |x: f64| (0.5 * lo..=2.0 * hi).contains(&x);
    // Unit factors that change r (those of two values derived from one curve cancel).
    let strain_counts = given.eps || given.e;
    let stress_counts = given.q || given.e;
    let mut fixes: Vec<String> = Vec::new();
    let mut fix = |ok: bool, factor: f64, text: &str| {
        let r2 = r * factor;
        if ok && near_band(r2) {
            fixes.push(format!("{text} (ratio -> {})", sig(r2)));
        }
    };
    if r > hi {
        fix(
            strain_counts,
            0.01,
            "if the axial strain is in percent, divide it by 100",
        );
        fix(
            given.e,
            1e-3,
            "if youngs_modulus_gpa is in MPa, divide it by 1000",
        );
    } else if r < lo {
        fix(
            stress_counts,
            1e3,
            "if the deviatoric stress is in kPa, divide it by 1000",
        );
        fix(
            given.e,
            100.0,
            "if E was computed from strains in percent, multiply it by 100",
        );
        fix(
            strain_counts,
            100.0,
            "if the axial strain was divided by 100 twice, multiply it by 100",
        );
    }
    if let Some(e0) = offset.filter(|e0| *e0 != 0.0 && eps > *e0) {
        let r2 = e_gpa * 1e3 * (eps - e0) / q_mpa;
        if near_band(r2) {
            fixes.push(format!(
                "if the strains are not zeroed at the start of loading (first point at {e0}), \
                 subtract {e0} from every axial_strain (ratio -> {})",
                sig(r2)
            ));
        }
    }
    let base = format!(
        "E·ε_peak/q_peak = {} GPa x {} / {} MPa = {} {what}: the tangent modulus E = {} GPa vs \
         the secant modulus at peak q_peak/ε_peak = {} GPa",
        sig(e_gpa),
        sig(eps),
        sig(q_mpa),
        sig(r),
        sig(e_gpa),
        sig(q_mpa / eps / 1e3)
    );
    if in_band(r) {
        Verdict::Warn(format!(
            "{base}; the ratio is outside the usual [{wlo}, {whi}] (accepted: [{lo}, {hi}]): {}",
            if r > whi {
                "a very ductile test, a long seating toe or a strain offset"
            } else {
                "a curve that stiffens strongly towards the peak"
            }
        ))
    } else {
        let fix = if fixes.is_empty() {
            "check that the three values belong to one test and are in MPa, GPa and strain \
             fractions"
                .to_string()
        } else {
            fixes.join("; or ")
        };
        Verdict::Refuse(format!(
            "{base}; allowed: a ratio in [{lo}, {hi}] (the secant at peak cannot be twice the \
             tangent at 50 % of peak, nor 20 times softer; strains in percent give ~100x, moduli \
             in MPa ~1000x): {fix}"
        ))
    }
}

/// Without ε_peak: q_peak/E > MAX_STRAIN_AT_PEAK / MODULUS_RATIO_LIMITS.0 means the strain at
/// peak would exceed [`MAX_STRAIN_AT_PEAK`].
pub(super) fn peak_over_modulus(q_mpa: f64, e_gpa: f64, what: &str) -> Option<String> {
    let x = q_mpa / (e_gpa * 1e3);
    let max = MAX_STRAIN_AT_PEAK / MODULUS_RATIO_LIMITS.0;
    (x > max).then(|| {
        format!(
            "q_peak/E = {} MPa / {} GPa = {} {what} implies an axial strain at peak of at least \
             {} x q_peak/E = {} (allowed: q_peak/E ≤ {max}, so that ε_peak ≤ \
             {MAX_STRAIN_AT_PEAK}): the peak is probably in kPa (divide by 1000) or E too small \
             by 1000 (moduli in GPa)",
            sig(q_mpa),
            sig(e_gpa),
            sig(x),
            MODULUS_RATIO_LIMITS.0,
            sig(x * MODULUS_RATIO_LIMITS.0)
        )
    })
}

/// Plausibility of one summary row (ranges, then E·ε_peak/q_peak).
pub(super) fn check_summary_row(
    t: &Table,
    line: usize,
    s: &MeasuredSummary,
    warnings: &mut Vec<String>,
) -> Result<(), MeasuredError> {
    if s.confining_mpa > WARN_CONFINING_MPA {
        warnings.push(t.warning(line, CONFINING, confining_warning(s.confining_mpa)));
    }
    if let Some(q) = s.peak_deviatoric_stress_mpa {
        if q > MAX_DEVIATORIC_MPA {
            return Err(t.err(
                MeasuredErrorKind::Implausible,
                line,
                Some(PEAK),
                format!(
                    "peak_deviatoric_stress_mpa = {q} MPa is implausible (allowed: up to \
                     {MAX_DEVIATORIC_MPA} MPa, stronger than any rock at σ3 ≤ \
                     {MAX_CONFINING_MPA} MPa): {}",
                    stress_fix(q, MAX_DEVIATORIC_MPA)
                ),
            ));
        }
        if q > WARN_DEVIATORIC_MPA {
            warnings.push(t.warning(line, PEAK, peak_warning(q, PEAK)));
        }
    }
    if let Some(e) = s.youngs_modulus_gpa {
        if e < MIN_MODULUS_GPA {
            return Err(t.err(
                MeasuredErrorKind::Implausible,
                line,
                Some(YOUNGS),
                format!(
                    "youngs_modulus_gpa = {e} GPa ({} MPa) is implausible (allowed: \
                     {MIN_MODULUS_GPA} to {MAX_MODULUS_GPA} GPa; softer than soft clay, no \
                     rock): moduli are in GPa (2.93, not 0.00293): if it was divided by 1000 \
                     twice, multiply by 1000 ({} GPa)",
                    sig(e * 1e3),
                    sig(e * 1e3)
                ),
            ));
        }
        if e < WARN_MODULUS_GPA {
            warnings.push(t.warning(
                line,
                YOUNGS,
                format!(
                    "youngs_modulus_gpa = {e} GPa is below {WARN_MODULUS_GPA} GPa (accepted down \
                     to {MIN_MODULUS_GPA} GPa): soil, not rock; if it was computed from strains \
                     in percent, multiply by 100 ({} GPa)",
                    sig(e * 100.0)
                ),
            ));
        }
    }
    if let Some(eps) = s.axial_strain_at_peak {
        if eps > MAX_STRAIN_AT_PEAK {
            return Err(t.err(
                MeasuredErrorKind::Implausible,
                line,
                Some(STRAIN_AT_PEAK),
                format!(
                    "axial_strain_at_peak = {eps} is implausible (allowed: (0, \
                     {MAX_STRAIN_AT_PEAK}]; no rock test peaks at 20 % axial strain): it is \
                     probably in percent: divide by 100 ({eps} % = {})",
                    sig(eps / 100.0)
                ),
            ));
        }
        if eps > WARN_STRAIN_AT_PEAK {
            warnings.push(t.warning(
                line,
                STRAIN_AT_PEAK,
                format!(
                    "axial_strain_at_peak = {eps} is above {WARN_STRAIN_AT_PEAK} (accepted up to \
                     {MAX_STRAIN_AT_PEAK}): a very ductile test; if it is in percent, divide by \
                     100 ({eps} % = {})",
                    sig(eps / 100.0)
                ),
            ));
        }
    }
    let given = Given {
        e: true,
        eps: true,
        q: true,
    };
    match (
        s.youngs_modulus_gpa,
        s.axial_strain_at_peak,
        s.peak_deviatoric_stress_mpa,
    ) {
        (Some(e), Some(eps), Some(q)) => {
            let what = "(all three given on this row)";
            let column = [PEAK, YOUNGS, STRAIN_AT_PEAK].join("|");
            match modulus_ratio(e, eps, q, given, None, what) {
                Verdict::Ok => {}
                Verdict::Warn(m) => warnings.push(t.warning(line, &column, m)),
                Verdict::Refuse(m) => {
                    return Err(t.err(MeasuredErrorKind::Inconsistent, line, Some(&column), m));
                }
            }
        }
        (Some(e), None, Some(q)) => {
            if let Some(m) = peak_over_modulus(q, e, "(both given on this row)") {
                let column = [PEAK, YOUNGS].join("|");
                return Err(t.err(MeasuredErrorKind::Inconsistent, line, Some(&column), m));
            }
        }
        _ => {}
    }
    Ok(())
}

/// An error at `file:line`, column `column`.
pub(super) fn at(
    kind: MeasuredErrorKind,
    file: &Path,
    line: usize,
    column: &str,
    message: String,
) -> MeasuredError {
    MeasuredError {
        kind,
        file: file.to_path_buf(),
        line: Some(line),
        column: Some(column.to_string()),
        message,
        source: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig_gives_four_significant_digits() {
        assert_eq!(sig(1.0 / 3.0), "0.3333");
        assert_eq!(sig(2930.0), "2930");
        assert_eq!(sig(22.39), "22.39");
        assert_eq!(sig(0.6), "0.6");
        assert_eq!(sig(-26.0), "-26");
        assert_eq!(sig(1e-7), "1.000e-7");
        assert_eq!(sig(1.5e9), "1.500e9");
        assert_eq!(sig(0.0), "0");
    }

    #[test]
    fn stress_fix_names_the_conversions_that_fit() {
        let f = stress_fix(3000.0, MAX_CONFINING_MPA);
        assert!(f.contains("kPa: divide by 1000 (3000 kPa = 3 MPa)"), "{f}");
        assert!(f.contains("psi: multiply by 0.006895"), "{f}");
        let f = stress_fix(1e6, MAX_CONFINING_MPA);
        assert!(f.contains("Pa: divide by 1e6") && !f.contains("kPa"), "{f}");
        let f = stress_fix(1e12, MAX_CONFINING_MPA);
        assert!(f.contains("no unit conversion"), "{f}");
    }

    #[test]
    fn modulus_ratio_bands() {
        let given = Given {
            e: true,
            eps: true,
            q: true,
        };
        let v = |e, eps, q| modulus_ratio(e, eps, q, given, None, "");
        assert!(matches!(v(2.93, 0.0112, 22.39), Verdict::Ok));
        assert!(matches!(v(2.93, 0.1, 22.39), Verdict::Warn(_)));
        match v(2.93, 0.45, 22.39) {
            Verdict::Refuse(m) => assert!(m.contains("divide it by 100"), "{m}"),
            _ => panic!("ratio ~49 must be refused"),
        }
        // A curve's own ratio: unit factors cancel, so only the offset is suggested.
        let derived = Given {
            e: false,
            eps: false,
            q: false,
        };
        match modulus_ratio(10.0, 0.052, 20.0, derived, Some(0.05), "") {
            Verdict::Refuse(m) => {
                assert!(
                    m.contains("subtract 0.05") && !m.contains("divide it by 100"),
                    "{m}"
                )
            }
            _ => panic!("ratio 26 must be refused"),
        }
    }
}

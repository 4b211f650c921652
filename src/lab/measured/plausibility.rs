//! Plausibility checks of measured data (the rules and their thresholds are in the parent
//! module's docs and in `measurements/README.md`): values against the ranges a rock test can
//! have, and the values of one test against each other (modulus, peak, strain at peak, curve
//! against summary row, volumetric strain against axial and lateral).

use super::*;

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

/// Index of the points bracketing the 40–60 % window of the rising branch (for messages).
pub(super) fn window_points(points: &[MeasuredPoint], ip: usize) -> (usize, usize) {
    let q_peak = points[ip].deviatoric_stress_mpa;
    let rising = &points[..=ip];
    let first = |level: f64| {
        rising
            .iter()
            .position(|p| p.deviatoric_stress_mpa >= level)
            .unwrap_or(ip)
    };
    let mut a = first(0.4 * q_peak);
    let b = first(0.6 * q_peak).max(a);
    if a > 0 && rising[a].deviatoric_stress_mpa > 0.6 * q_peak {
        a -= 1;
    }
    (a, b)
}

/// Volumetric strain against ε_a + 2ε_l at one point: None when consistent within `rel`.
pub(super) fn volumetric_mismatch(p: &MeasuredPoint, rel: f64) -> Option<(f64, f64, f64, f64)> {
    let (Some(l), Some(v)) = (p.lateral_strain, p.volumetric_strain) else {
        return None;
    };
    let a = p.axial_strain;
    let sum = a + 2.0 * l;
    let tol = rel * a.abs() + VOLUMETRIC_FLOOR;
    let d = (v - sum).abs();
    (d > tol).then_some((v, sum, d, tol))
}

/// The likely cause of a volumetric mismatch.
pub(super) fn volumetric_hint(p: &MeasuredPoint, tol: f64) -> &'static str {
    let (a, l, v) = (
        p.axial_strain,
        p.lateral_strain.unwrap_or(0.0),
        p.volumetric_strain.unwrap_or(0.0),
    );
    let near = |x: f64| (v - x).abs() <= tol;
    if near(-(a + 2.0 * l)) {
        "volumetric_strain has the opposite sign: negate it (compression positive, ε_v = ε_a + \
         2ε_l)"
    } else if near(a - 2.0 * l) {
        "lateral_strain has the opposite sign: negate it (compression positive: lateral strain is \
         negative when the specimen bulges)"
    } else if (v / 100.0 - (a + 2.0 * l)).abs() <= tol {
        "volumetric_strain is in percent: divide it by 100"
    } else if near(a + 2.0 * l / 100.0) {
        "lateral_strain is in percent: divide it by 100"
    } else if near(a + l) {
        "volumetric_strain looks like ε_a + ε_l: it is ε_a + 2ε_l"
    } else {
        "check the signs (compression positive, lateral strain negative when bulging) and the \
         units (fractions, not percent) of the three strains"
    }
}

/// Plausibility of one curve: σ3, volumetric strain, peak, strain at peak, derived E and ν, and
/// E·ε_peak/q_peak.
pub(super) fn check_curve(
    t: &Table,
    c: &CurveAt,
    warnings: &mut Vec<String>,
) -> Result<(), MeasuredError> {
    let id = &c.curve.test_id;
    let pts = &c.curve.points;
    if c.curve.confining_mpa > WARN_CONFINING_MPA {
        warnings.push(t.warning(
            c.first_line,
            CONFINING,
            format!("test `{id}`: {}", confining_warning(c.curve.confining_mpa)),
        ));
    }
    let volumetric = |rel: f64| {
        pts.iter()
            .zip(&c.lines)
            .find_map(|(p, &line)| volumetric_mismatch(p, rel).map(|m| (p, line, m)))
    };
    if let Some((p, line, (v, sum, d, tol))) = volumetric(VOLUMETRIC_TOLERANCE) {
        return Err(t.err(
            MeasuredErrorKind::Inconsistent,
            line,
            Some(VOLUMETRIC),
            format!(
                "volumetric_strain = {v} but ε_a + 2ε_l = {} + 2 x ({}) = {}: they differ by {} \
                 (allowed: {VOLUMETRIC_TOLERANCE} x |ε_a| + {VOLUMETRIC_FLOOR} = {}, test \
                 `{id}`): {}",
                p.axial_strain,
                p.lateral_strain.unwrap_or(0.0),
                sig(sum),
                sig(d),
                sig(tol),
                volumetric_hint(p, tol)
            ),
        ));
    }
    if let Some((p, line, (v, sum, d, tol))) = volumetric(VOLUMETRIC_WARN) {
        warnings.push(t.warning(
            line,
            VOLUMETRIC,
            format!(
                "volumetric_strain = {v} but ε_a + 2ε_l = {}: they differ by {} (more than \
                 {VOLUMETRIC_WARN} x |ε_a| + {VOLUMETRIC_FLOOR} = {}; accepted up to \
                 {VOLUMETRIC_TOLERANCE} x |ε_a|; test `{id}`, first such point): if it was \
                 measured independently this may be fine, else {}",
                sig(sum),
                sig(d),
                sig(tol),
                volumetric_hint(p, tol)
            ),
        ));
    }
    let Some(ip) = peak_index(pts) else {
        return Ok(());
    };
    let peak_line = c.lines[ip];
    let (q_peak, eps_peak) = (pts[ip].deviatoric_stress_mpa, pts[ip].axial_strain);
    if q_peak > WARN_DEVIATORIC_MPA {
        warnings.push(t.warning(
            peak_line,
            DEVIATORIC,
            format!(
                "test `{id}`: {}",
                peak_warning(q_peak, "peak deviatoric_stress_mpa")
            ),
        ));
    }
    let hardening = if ip + 1 == pts.len() {
        "; the peak is the last point: if the test hardens to the end, drop the points beyond \
         the strain range of interest"
    } else {
        ""
    };
    if eps_peak > MAX_STRAIN_AT_PEAK {
        return Err(t.err(
            MeasuredErrorKind::Implausible,
            peak_line,
            Some(AXIAL),
            format!(
                "axial_strain = {eps_peak} at the peak of test `{id}` (q = {q_peak} MPa) is \
                 implausible (allowed: strain at peak ≤ {MAX_STRAIN_AT_PEAK}; no rock test peaks \
                 at 20 % axial strain): the strains are probably in percent: divide every \
                 axial_strain by 100 ({eps_peak} % = {}){hardening}",
                sig(eps_peak / 100.0)
            ),
        ));
    }
    if eps_peak > WARN_STRAIN_AT_PEAK {
        warnings.push(t.warning(
            peak_line,
            AXIAL,
            format!(
                "axial_strain = {eps_peak} at the peak of test `{id}` is above \
                 {WARN_STRAIN_AT_PEAK} (accepted up to {MAX_STRAIN_AT_PEAK}): a very ductile \
                 test; if the strains are in percent, divide every axial_strain by 100 \
                 ({eps_peak} % = {}){hardening}",
                sig(eps_peak / 100.0)
            ),
        ));
    }
    let d = c.curve.derived_summary();
    let (wa, wb) = window_points(pts, ip);
    let window = format!(
        "derived from lines {}-{} (40-60 % of the peak {q_peak} MPa on line {peak_line})",
        c.lines[wa], c.lines[wb]
    );
    if let Some(e) = d.youngs_modulus_gpa {
        if !(MIN_MODULUS_GPA..=MAX_MODULUS_GPA).contains(&e) {
            let (column, fix) = if e > MAX_MODULUS_GPA {
                (
                    DEVIATORIC,
                    format!(
                        "the deviatoric stress is probably in kPa (divide by 1000: E = {} GPa) \
                         or the strains too small by 1000",
                        sig(e / 1e3)
                    ),
                )
            } else {
                (
                    AXIAL,
                    format!(
                        "the axial strains are probably too large (in percent: divide by 100, E \
                         = {} GPa) or the stresses too small by 1000",
                        sig(e * 100.0)
                    ),
                )
            };
            return Err(t.err(
                MeasuredErrorKind::Implausible,
                c.lines[wa],
                Some(column),
                format!(
                    "Young's modulus of test `{id}` = {} GPa ({window}) is implausible (allowed: \
                     {MIN_MODULUS_GPA} to {MAX_MODULUS_GPA} GPa): {fix}",
                    sig(e)
                ),
            ));
        }
        if e < WARN_MODULUS_GPA {
            warnings.push(t.warning(
                c.lines[wa],
                AXIAL,
                format!(
                    "Young's modulus of test `{id}` = {} GPa ({window}) is below \
                     {WARN_MODULUS_GPA} GPa (accepted down to {MIN_MODULUS_GPA} GPa): soil, not \
                     rock; if the strains are in percent, divide every axial_strain by 100 (E = \
                     {} GPa)",
                    sig(e),
                    sig(e * 100.0)
                ),
            ));
        }
    }
    if let Some(nu) = d.poisson_ratio {
        if nu.abs() > MAX_DERIVED_POISSON {
            return Err(t.err(
                MeasuredErrorKind::Implausible,
                c.lines[wa],
                Some(LATERAL),
                format!(
                    "Poisson's ratio of test `{id}` = -Δlateral/Δaxial = {} ({window}) is \
                     implausible (allowed: |ν| ≤ {MAX_DERIVED_POISSON}; elastic rock has ν in \
                     (-1, 0.5]): lateral_strain is probably in percent beside an axial strain \
                     as a fraction: divide every lateral_strain by 100 (ν = {})",
                    sig(nu),
                    sig(nu / 100.0)
                ),
            ));
        }
        if nu <= -1.0 || nu > 0.5 {
            warnings.push(t.warning(
                c.lines[wa],
                LATERAL,
                format!(
                    "Poisson's ratio of test `{id}` = -Δlateral/Δaxial = {} ({window}) is outside \
                     (-1, 0.5] (accepted up to |ν| = {MAX_DERIVED_POISSON}): dilatancy already in \
                     the window, or lateral_strain in other units or sign (a fraction, negative \
                     when the specimen bulges)",
                    sig(nu)
                ),
            ));
        }
    }
    if let Some(e) = d.youngs_modulus_gpa {
        let derived = Given {
            e: false,
            eps: false,
            q: false,
        };
        let what = format!("(test `{id}`, {window})");
        match modulus_ratio(
            e,
            eps_peak,
            q_peak,
            derived,
            Some(pts[0].axial_strain),
            &what,
        ) {
            Verdict::Ok => {}
            Verdict::Warn(m) => warnings.push(t.warning(peak_line, AXIAL, m)),
            Verdict::Refuse(m) => {
                return Err(t.err(MeasuredErrorKind::Inconsistent, peak_line, Some(AXIAL), m));
            }
        }
    }
    Ok(())
}

/// A summary row against a curve: `linked` = the same test (same `test_id`: refused when they
/// disagree), else the pair [`Measurements::summary_at`] combines at one σ3 (warnings).
pub(super) fn check_pair(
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
    let mut out: Result<(), MeasuredError> = Ok(());
    let mut report = |refuse: bool, column: &str, message: String| {
        let e = at(MeasuredErrorKind::Inconsistent, file, line, column, message);
        if refuse && linked {
            if out.is_ok() {
                out = Err(e);
            }
        } else {
            warnings.push(e.to_string());
        }
    };
    let factor = |a: f64, b: f64| (a > 0.0 && b > 0.0).then(|| (a / b).max(b / a));
    // The unit slips that would make the two agree: (factor, fix when the value here is the
    // larger, fix when the curve's is).
    let scale_hint = |column: &str, g: f64, dv: f64, limit: f64| {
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
    let last_strain = pts[pts.len() - 1].axial_strain;
    let stops_early = ends_at_max
        && s.peak_deviatoric_stress_mpa
            .zip(d.peak_deviatoric_stress_mpa)
            .is_some_and(|(g, dv)| g > dv);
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
        report(
            refuse,
            PEAK,
            format!(
                "peak_deviatoric_stress_mpa = {g} MPa here but {whose} peaks at {dv} MPa \
                 ({peak_at}): a factor {}{} ({allowed}); {fix}",
                sig(f),
                scale_hint(PEAK, g, dv, PEAK_AGREEMENT)
            ),
        );
    }
    if let (Some(g), Some(dv)) = (s.youngs_modulus_gpa, d.youngs_modulus_gpa)
        && let Some(f) = factor(g, dv).filter(|f| *f > MODULUS_AGREEMENT)
    {
        report(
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
        );
    }
    if let (Some(g), Some(dv)) = (s.axial_strain_at_peak, d.axial_strain_at_peak)
        && let Some(f) = factor(g, dv)
        && !(stops_early && g > last_strain)
    {
        let (warn, refuse) = STRAIN_AT_PEAK_AGREEMENT;
        if f > warn {
            report(
                f > refuse,
                STRAIN_AT_PEAK,
                format!(
                    "axial_strain_at_peak = {g} here but {whose} peaks at axial_strain = {dv} \
                     ({peak_at}): a factor {}{} (a warning beyond a factor {warn}, refused \
                     beyond {refuse} for one test); {fix}",
                    sig(f),
                    scale_hint(STRAIN_AT_PEAK, g, dv, warn)
                ),
            );
        }
    }
    out?;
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
        Verdict::Warn(m) => {
            warnings.push(at(MeasuredErrorKind::Inconsistent, file, line, &column, m).to_string())
        }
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

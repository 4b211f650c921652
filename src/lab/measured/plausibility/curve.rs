//! Plausibility of one measured curve: σ3, volumetric strain, peak and strain at peak, the
//! derived E and ν, and E·ε_peak/q_peak (rules 1–5, 8 and 9 of the parent module's docs).

use super::*;

/// Index of the points bracketing the 40–60 % window of the rising branch (for messages).
fn window_points(points: &[MeasuredPoint], ip: usize) -> (usize, usize) {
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
fn volumetric_mismatch(p: &MeasuredPoint, rel: f64) -> Option<(f64, f64, f64, f64)> {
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
fn volumetric_hint(p: &MeasuredPoint, tol: f64) -> &'static str {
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
pub(in crate::lab::measured) fn check_curve(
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
    check_volumetric(t, c, warnings)?;
    let Some(ip) = peak_index(pts) else {
        return Ok(());
    };
    check_peak(t, c, ip, warnings)?;
    let q_peak = pts[ip].deviatoric_stress_mpa;
    let d = c.curve.derived_summary();
    let (wa, wb) = window_points(pts, ip);
    let derived = WindowValues {
        t,
        c,
        wa,
        window: format!(
            "derived from lines {}-{} (40-60 % of the peak {q_peak} MPa on line {})",
            c.lines[wa], c.lines[wb], c.lines[ip]
        ),
    };
    if let Some(e) = d.youngs_modulus_gpa {
        derived.check_modulus(e, warnings)?;
    }
    if let Some(nu) = d.poisson_ratio {
        derived.check_poisson(nu, warnings)?;
    }
    if let Some(e) = d.youngs_modulus_gpa {
        derived.check_ratio(e, ip, warnings)?;
    }
    Ok(())
}

/// Rule 8: volumetric strain against ε_a + 2ε_l at every point that gives both.
fn check_volumetric(
    t: &Table,
    c: &CurveAt,
    warnings: &mut Vec<String>,
) -> Result<(), MeasuredError> {
    let id = &c.curve.test_id;
    let pts = &c.curve.points;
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
    Ok(())
}

/// Rules 2 and 4 at the peak (index `ip`): q_peak and the axial strain at it.
fn check_peak(
    t: &Table,
    c: &CurveAt,
    ip: usize,
    warnings: &mut Vec<String>,
) -> Result<(), MeasuredError> {
    let id = &c.curve.test_id;
    let pts = &c.curve.points;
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
    Ok(())
}

/// The values derived from one curve's 40–60 % window, for rules 3, 5 and 9.
struct WindowValues<'a> {
    t: &'a Table,
    c: &'a CurveAt,
    /// Index of the first point of the window (the line messages name).
    wa: usize,
    /// Where the values come from, for messages.
    window: String,
}

impl WindowValues<'_> {
    /// Rule 3: the derived Young's modulus `e` [GPa].
    fn check_modulus(&self, e: f64, warnings: &mut Vec<String>) -> Result<(), MeasuredError> {
        let (t, c, wa, window) = (self.t, self.c, self.wa, &self.window);
        let id = &c.curve.test_id;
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
        Ok(())
    }

    /// Rule 9: the derived Poisson's ratio `nu` [-].
    fn check_poisson(&self, nu: f64, warnings: &mut Vec<String>) -> Result<(), MeasuredError> {
        let (t, c, wa, window) = (self.t, self.c, self.wa, &self.window);
        let id = &c.curve.test_id;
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
        Ok(())
    }

    /// Rule 5 within the curve: r = E·ε_peak/q_peak with the derived `e` [GPa].
    fn check_ratio(
        &self,
        e: f64,
        ip: usize,
        warnings: &mut Vec<String>,
    ) -> Result<(), MeasuredError> {
        let (t, c) = (self.t, self.c);
        let (id, window) = (&c.curve.test_id, &self.window);
        let pts = &c.curve.points;
        let peak_line = c.lines[ip];
        let (q_peak, eps_peak) = (pts[ip].deviatoric_stress_mpa, pts[ip].axial_strain);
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
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_points_bracket_the_40_60_window() {
        let p = |e: f64, q: f64| MeasuredPoint {
            axial_strain: e,
            deviatoric_stress_mpa: q,
            lateral_strain: None,
            volumetric_strain: None,
            cracks: None,
            tensile_cracks: None,
        };
        // No point inside 4.8–7.2: the segment 1–2 carries the chord.
        let coarse = [p(0.0, 0.0), p(0.001, 2.0), p(0.003, 10.0), p(0.004, 12.0)];
        assert_eq!(window_points(&coarse, 3), (1, 2));
        let fine: Vec<MeasuredPoint> = (0..=10).map(|k| p(k as f64, k as f64)).collect();
        assert_eq!(window_points(&fine, 10), (4, 6));
    }
}

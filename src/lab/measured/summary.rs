//! Summary rows read from a summary table, and the summaries derived from curves
//! ([`Measurements::summary_at`], [`MeasuredCurve::derived_summary`]).

use super::*;
use crate::lab::curve::{MEASURED_TANGENT50, PeakPick, derive, peak};

impl Measurements {
    /// Distinct confining stresses over curves and summary rows, ascending (deduplicated within
    /// [`SIGMA3_TOLERANCE_MPA`]).
    pub fn confinements_mpa(&self) -> Vec<f64> {
        let mut all: Vec<f64> = self
            .curves
            .iter()
            .map(|c| c.confining_mpa)
            .chain(self.summary.iter().map(|s| s.confining_mpa))
            .collect();
        all.sort_by(f64::total_cmp);
        let mut out: Vec<f64> = Vec::with_capacity(all.len());
        for s in all {
            match out.last() {
                Some(&last) if s - last <= SIGMA3_TOLERANCE_MPA => {}
                _ => out.push(s),
            }
        }
        out
    }

    /// The curves and summary rows at the given confinements only (within
    /// [`SIGMA3_TOLERANCE_MPA`]); the sources and warnings are kept.
    pub fn restricted(&self, sigma3_mpa: &[f64]) -> Measurements {
        let keep = |s: f64| sigma3_mpa.iter().any(|&k| same_sigma3(s, k));
        Measurements {
            name: self.name.clone(),
            curves: self
                .curves
                .iter()
                .filter(|c| keep(c.confining_mpa))
                .cloned()
                .collect(),
            summary: self
                .summary
                .iter()
                .filter(|s| keep(s.confining_mpa))
                .cloned()
                .collect(),
            sources: self.sources.clone(),
            warnings: self.warnings.clone(),
        }
    }

    /// Summary row for one σ3: the given summary row if present, else derived from the curve at
    /// that σ3 (peak = max deviatoric stress and its strain; E = tangent modulus at 50 % of peak
    /// from a linear fit of the points between 40 % and 60 % of peak on the rising branch, in GPa;
    /// ν = −Δlateral/Δaxial over the same window when lateral strain is given, else None).
    /// Field-wise: given values win, missing ones are derived. None when neither exists.
    pub fn summary_at(&self, sigma3_mpa: f64) -> Option<MeasuredSummary> {
        let given = self
            .summary
            .iter()
            .find(|s| same_sigma3(s.confining_mpa, sigma3_mpa));
        let derived = self
            .curve_at(sigma3_mpa)
            .map(MeasuredCurve::derived_summary);
        match (given, derived) {
            (None, None) => None,
            (Some(g), None) => Some(g.clone()),
            (None, Some(d)) => Some(d),
            (Some(g), Some(d)) => Some(MeasuredSummary {
                test_id: g.test_id.clone().or(d.test_id),
                confining_mpa: g.confining_mpa,
                peak_deviatoric_stress_mpa: g
                    .peak_deviatoric_stress_mpa
                    .or(d.peak_deviatoric_stress_mpa),
                youngs_modulus_gpa: g.youngs_modulus_gpa.or(d.youngs_modulus_gpa),
                poisson_ratio: g.poisson_ratio.or(d.poisson_ratio),
                axial_strain_at_peak: g.axial_strain_at_peak.or(d.axial_strain_at_peak),
            }),
        }
    }

    /// The (first) curve measured at this σ3.
    pub fn curve_at(&self, sigma3_mpa: f64) -> Option<&MeasuredCurve> {
        self.curves
            .iter()
            .find(|c| same_sigma3(c.confining_mpa, sigma3_mpa))
    }
}

impl MeasuredCurve {
    /// Peak, tangent modulus at 50 % of peak and Poisson's ratio of this curve
    /// ([`MEASURED_TANGENT50`]; the definitions are in [`crate::lab::curve`]). Values that cannot be
    /// derived, or are not finite, are None.
    pub fn derived_summary(&self) -> MeasuredSummary {
        let d = derive(&self.points, &MEASURED_TANGENT50);
        let finite = |x: Option<f64>| x.filter(|x| x.is_finite());
        MeasuredSummary {
            test_id: Some(self.test_id.clone()),
            confining_mpa: self.confining_mpa,
            peak_deviatoric_stress_mpa: d.map(|d| d.peak_deviatoric_stress_mpa),
            youngs_modulus_gpa: finite(d.and_then(|d| d.elastic.youngs_modulus_gpa)),
            poisson_ratio: finite(d.and_then(|d| d.elastic.poisson_ratio)),
            axial_strain_at_peak: d.map(|d| d.axial_strain_at_peak),
        }
    }
}

/// Index of the first point of maximum deviatoric stress.
pub(super) fn peak_index(points: &[MeasuredPoint]) -> Option<usize> {
    peak(points, PeakPick::FirstOfEqual).map(|(i, _)| i)
}

/// Two confining stresses within [`SIGMA3_TOLERANCE_MPA`].
pub(super) fn same_sigma3(a: f64, b: f64) -> bool {
    (a - b).abs() <= SIGMA3_TOLERANCE_MPA
}

/// The rows of a summary table, with their lines, each checked (ranges, plausibility, a value
/// given, `test_id` once).
pub(super) fn parse_summary(
    t: &Table,
    warnings: &mut Vec<String>,
) -> Result<Vec<(usize, MeasuredSummary)>, MeasuredError> {
    let mut out: Vec<(usize, MeasuredSummary)> = Vec::with_capacity(t.rows.len());
    for (line, cells) in &t.rows {
        let line = *line;
        let confining = t.required(line, cells, CONFINING)?;
        t.check_confining(line, confining)?;
        let s = MeasuredSummary {
            test_id: t.text(cells, TEST_ID),
            confining_mpa: confining,
            peak_deviatoric_stress_mpa: t.number(line, cells, PEAK)?,
            youngs_modulus_gpa: t.number(line, cells, YOUNGS)?,
            poisson_ratio: t.number(line, cells, POISSON)?,
            axial_strain_at_peak: t.number(line, cells, STRAIN_AT_PEAK)?,
        };
        let range = |col: &str, v: Option<f64>, ok: bool, allowed: &str| match v {
            Some(v) if !ok => Err(t.err(
                MeasuredErrorKind::OutOfRange,
                line,
                Some(col),
                format!("{col} = {v} is out of range (allowed: {allowed})"),
            )),
            _ => Ok(()),
        };
        let peak_ok = s.peak_deviatoric_stress_mpa.is_none_or(|v| v > 0.0);
        range(
            PEAK,
            s.peak_deviatoric_stress_mpa,
            peak_ok,
            "> 0 MPa, compression positive",
        )?;
        let e_ok = s.youngs_modulus_gpa.is_none_or(|v| v > 0.0);
        range(YOUNGS, s.youngs_modulus_gpa, e_ok, "> 0 GPa")?;
        if let Some(e) = s.youngs_modulus_gpa.filter(|e| *e > MAX_MODULUS_GPA) {
            return Err(t.err(
                MeasuredErrorKind::OutOfRange,
                line,
                Some(YOUNGS),
                format!(
                    "youngs_modulus_gpa = {e} GPa is out of range (allowed: {MIN_MODULUS_GPA} to \
                     {MAX_MODULUS_GPA} GPa; diamond is ~1000 GPa, rocks at most ~150 GPa): it is \
                     probably in MPa: divide by 1000 ({e} MPa = {} GPa)",
                    sig(e / 1e3)
                ),
            ));
        }
        let nu_ok = s.poisson_ratio.is_none_or(|v| v > -1.0 && v <= 0.5);
        range(POISSON, s.poisson_ratio, nu_ok, "(-1, 0.5]")?;
        t.check_strain(line, STRAIN_AT_PEAK, s.axial_strain_at_peak)?;
        let strain_ok = s.axial_strain_at_peak.is_none_or(|v| v > 0.0);
        range(
            STRAIN_AT_PEAK,
            s.axial_strain_at_peak,
            strain_ok,
            "(0, 0.5], a fraction, compression positive",
        )?;
        check_summary_row(t, line, &s, warnings)?;
        if s.peak_deviatoric_stress_mpa.is_none()
            && s.youngs_modulus_gpa.is_none()
            && s.poisson_ratio.is_none()
            && s.axial_strain_at_peak.is_none()
        {
            let present: Vec<&str> = SUMMARY_QUANTITIES
                .iter()
                .copied()
                .filter(|q| t.columns.contains(q))
                .collect();
            return Err(t.err(
                MeasuredErrorKind::EmptyCell,
                line,
                Some(&present.join("|")),
                "row gives no measured value (all quantity cells empty); fill at least one or \
                 delete the row"
                    .to_string(),
            ));
        }
        if let Some(id) = &s.test_id
            && let Some((l0, _)) = out.iter().find(|(_, o)| o.test_id.as_ref() == Some(id))
        {
            return Err(t.err(
                MeasuredErrorKind::DuplicateTestId,
                line,
                Some(TEST_ID),
                format!("test_id `{id}` already used on line {l0} of this file"),
            ));
        }
        out.push((line, s));
    }
    Ok(out)
}

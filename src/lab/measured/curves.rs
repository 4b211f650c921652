//! Curves read from a curves table: points grouped by test, checked point by point and as a
//! whole.

use super::*;

/// A curve with the line of its first row, for messages.
pub(super) struct CurveAt {
    pub(super) curve: MeasuredCurve,
    pub(super) first_line: usize,
    pub(super) id_column: bool,
    /// Physical line of each point.
    pub(super) lines: Vec<usize>,
}

impl CurveAt {
    pub(super) fn last_line(&self) -> usize {
        self.lines.last().copied().unwrap_or(self.first_line)
    }

    /// `file:first–last`, for messages about the whole curve.
    pub(super) fn span(&self) -> String {
        format!(
            "{}:{}-{}",
            self.curve.source.display(),
            self.first_line,
            self.last_line()
        )
    }
}

/// The curves of a curves table, points grouped by `test_id` in file order, each checked
/// point by point and as a whole.
pub(super) fn parse_curves(
    t: &Table,
    warnings: &mut Vec<String>,
) -> Result<Vec<CurveAt>, MeasuredError> {
    // Per test: curve, first line, line of the previous point.
    let mut tests: Vec<(CurveAt, usize)> = Vec::new();
    let default_id = stem(&t.file);
    let id_column = t.index(TEST_ID).is_some();
    for (line, cells) in &t.rows {
        let line = *line;
        let test_id = if id_column {
            t.text(cells, TEST_ID).ok_or_else(|| {
                t.err(
                    MeasuredErrorKind::EmptyCell,
                    line,
                    Some(TEST_ID),
                    "empty test_id (every row of a file with a test_id column must name its test)"
                        .to_string(),
                )
            })?
        } else {
            default_id.clone()
        };
        let confining = t.required(line, cells, CONFINING)?;
        let axial = t.required(line, cells, AXIAL)?;
        let q = t.required(line, cells, DEVIATORIC)?;
        let lateral = t.number(line, cells, LATERAL)?;
        let volumetric = t.number(line, cells, VOLUMETRIC)?;
        let cracks = t.number(line, cells, CRACKS)?;
        let tensile_cracks = t.number(line, cells, TENSILE_CRACKS)?;
        t.check_confining(line, confining)?;
        t.check_deviatoric(line, q)?;
        t.check_strain(line, AXIAL, Some(axial))?;
        t.check_strain(line, LATERAL, lateral)?;
        t.check_strain(line, VOLUMETRIC, volumetric)?;
        if let Some(c) = cracks.filter(|c| *c < 0.0) {
            return Err(t.err(
                MeasuredErrorKind::OutOfRange,
                line,
                Some(CRACKS),
                format!("negative crack count {c}"),
            ));
        }
        check_tensile_cracks(t, line, cracks, tensile_cracks)?;
        let point = MeasuredPoint {
            axial_strain: axial,
            deviatoric_stress_mpa: q,
            lateral_strain: lateral,
            volumetric_strain: volumetric,
            cracks,
            tensile_cracks,
        };
        match tests.iter_mut().find(|(c, _)| c.curve.test_id == test_id) {
            Some((c, prev_line)) => {
                if (c.curve.confining_mpa - confining).abs() > SIGMA3_TOLERANCE_MPA {
                    return Err(t.err(
                        MeasuredErrorKind::ConfiningVaries,
                        line,
                        Some(CONFINING),
                        format!(
                            "test `{test_id}` has confining_mpa {} on line {} but {confining} \
                             here; one test has one confining stress (write the nominal σ3 on \
                             every row, or give the rows different test_id values)",
                            c.curve.confining_mpa, c.first_line
                        ),
                    ));
                }
                let last = c
                    .curve
                    .points
                    .last()
                    .map_or(f64::NEG_INFINITY, |p| p.axial_strain);
                if axial == last {
                    return Err(t.err(
                        MeasuredErrorKind::NotIncreasing,
                        line,
                        Some(AXIAL),
                        format!(
                            "{axial} repeats the axial strain of line {prev_line} (test \
                             `{test_id}`): axial_strain must change from point to point (drop \
                             repeated points; strain is compression positive). It may fall \
                             only in an unload–reload loop"
                        ),
                    ));
                }
                c.curve.points.push(point);
                c.lines.push(line);
                *prev_line = line;
            }
            None => tests.push((
                CurveAt {
                    curve: MeasuredCurve {
                        test_id,
                        confining_mpa: confining,
                        points: vec![point],
                        loops: Vec::new(),
                        source: t.file.clone(),
                    },
                    first_line: line,
                    id_column,
                    lines: vec![line],
                },
                line,
            )),
        }
    }
    let mut out = Vec::with_capacity(tests.len());
    for (c, _) in tests {
        let c = split_loops(t, c)?;
        let n = c.curve.points.len();
        if n < 3 {
            return Err(t.err(
                MeasuredErrorKind::TooFewPoints,
                c.first_line,
                Some(AXIAL),
                format!(
                    "test `{}` (starting here) has {n} point{}{}; a curve needs at least 3",
                    c.curve.test_id,
                    if n == 1 { "" } else { "s" },
                    if c.curve.loops.is_empty() {
                        ""
                    } else {
                        " outside its unload–reload loops"
                    }
                ),
            ));
        }
        let q_max = c
            .curve
            .points
            .iter()
            .map(|p| p.deviatoric_stress_mpa)
            .fold(f64::NEG_INFINITY, f64::max);
        if q_max <= 0.0 {
            return Err(t.err(
                MeasuredErrorKind::OutOfRange,
                c.first_line,
                Some(DEVIATORIC),
                format!(
                    "test `{}` (starting here) never has a positive deviatoric stress; \
                     compression is positive",
                    c.curve.test_id
                ),
            ));
        }
        check_curve(t, &c, warnings)?;
        out.push(c);
    }
    Ok(out)
}

/// The loops of a curve whose axial strain falls somewhere ([`crate::lab::cycles`]), each
/// checked to unload, and the curve cut to its envelope (its points and lines).
fn split_loops(t: &Table, mut c: CurveAt) -> Result<CurveAt, MeasuredError> {
    let loops = crate::lab::cycles::loops(&c.curve.points);
    if loops.is_empty() {
        return Ok(c);
    }
    for l in &loops {
        if l.bottom_q_mpa >= l.top_q_mpa {
            let top_line = c.lines[l.top_index];
            return Err(t.err(
                MeasuredErrorKind::NotIncreasing,
                c.lines[l.top_index + 1],
                Some(AXIAL),
                format!(
                    "the axial strain falls after line {top_line} (test `{}`, {} -> {}) but the \
                     deviatoric stress does not ({} -> {} MPa): only an unload–reload loop may \
                     take the strain back, and it unloads; otherwise axial_strain must be increasing \
                     (compression positive)",
                    c.curve.test_id, l.top_strain, l.bottom_strain, l.top_q_mpa, l.bottom_q_mpa
                ),
            ));
        }
    }
    let on = crate::lab::cycles::envelope_mask(&c.curve.points);
    c.curve.points = std::mem::take(&mut c.curve.points)
        .into_iter()
        .zip(&on)
        .filter_map(|(x, &k)| k.then_some(x))
        .collect();
    c.lines = on
        .iter()
        .zip(&c.lines)
        .filter_map(|(&k, &l)| k.then_some(l))
        .collect();
    c.curve.loops = loops;
    Ok(c)
}

/// `tensile_cracks` is a part of `cracks`: given only beside it, ≥ 0 and ≤ it.
fn check_tensile_cracks(
    t: &Table,
    line: usize,
    cracks: Option<f64>,
    tensile: Option<f64>,
) -> Result<(), MeasuredError> {
    let Some(n) = tensile else { return Ok(()) };
    let out = |msg: String| {
        Err(t.err(
            MeasuredErrorKind::OutOfRange,
            line,
            Some(TENSILE_CRACKS),
            msg,
        ))
    };
    match cracks {
        None => out(format!(
            "tensile_cracks {n} without a cracks value on the same row (tensile_cracks is the \
             part of cracks that opened in tension)"
        )),
        Some(c) if n < 0.0 || n > c => out(format!(
            "tensile_cracks {n} is out of range: allowed 0 to the row's cracks ({c})"
        )),
        Some(_) => Ok(()),
    }
}

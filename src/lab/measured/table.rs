//! A CSV file split into its header and data rows, with physical line numbers, and the checks
//! of single cells (numbers, strains as fractions, σ3 and q in range).

use super::*;

/// A CSV file split into its header and data rows, with physical line numbers.
pub(super) struct Table {
    pub(super) file: PathBuf,
    pub(super) kind: FileKind,
    pub(super) header_line: usize,
    /// Canonical name of each column, in file order.
    pub(super) columns: Vec<&'static str>,
    /// (line, cells) of each data row.
    pub(super) rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    pub(super) fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| *c == name)
    }

    pub(super) fn err(
        &self,
        kind: MeasuredErrorKind,
        line: usize,
        column: Option<&str>,
        message: String,
    ) -> MeasuredError {
        err_at(&self.file, kind, line, column, message)
    }

    /// Number in column `name` of a row: None when the column is absent or the cell empty.
    pub(super) fn number(
        &self,
        line: usize,
        cells: &[String],
        name: &str,
    ) -> Result<Option<f64>, MeasuredError> {
        let Some(i) = self.index(name) else {
            return Ok(None);
        };
        let cell = cells[i].trim();
        if cell.is_empty() {
            return Ok(None);
        }
        match cell.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            Ok(_) => Err(self.err(
                MeasuredErrorKind::NotFinite,
                line,
                Some(name),
                format!(
                    "`{cell}` is not a finite number (NaN/inf are not allowed; leave an optional \
                     cell empty if the value was not measured, or drop the row)"
                ),
            )),
            Err(_) => Err(self.err(
                MeasuredErrorKind::NotANumber,
                line,
                Some(name),
                format!(
                    "`{cell}` is not a number (write plain decimals such as 1.5 or 2e-3, with `.` \
                     as decimal separator and no unit)"
                ),
            )),
        }
    }

    /// Number in a required column.
    pub(super) fn required(
        &self,
        line: usize,
        cells: &[String],
        name: &str,
    ) -> Result<f64, MeasuredError> {
        self.number(line, cells, name)?.ok_or_else(|| {
            self.err(
                MeasuredErrorKind::EmptyCell,
                line,
                Some(name),
                format!("empty cell in required column `{name}`"),
            )
        })
    }

    pub(super) fn text(&self, cells: &[String], name: &str) -> Option<String> {
        self.index(name)
            .map(|i| cells[i].trim().to_string())
            .filter(|s| !s.is_empty())
    }

    /// A strain must be a fraction, |value| ≤ [`MAX_STRAIN`].
    pub(super) fn check_strain(
        &self,
        line: usize,
        name: &str,
        value: Option<f64>,
    ) -> Result<(), MeasuredError> {
        match value {
            Some(v) if v.abs() > MAX_STRAIN => Err(self.err(
                MeasuredErrorKind::LooksLikePercent,
                line,
                Some(name),
                format!(
                    "{name} = {v} has magnitude > {MAX_STRAIN}: this is probably percent; give \
                     strain as a fraction ({v} % -> {})",
                    v / 100.0
                ),
            )),
            _ => Ok(()),
        }
    }

    pub(super) fn check_confining(&self, line: usize, value: f64) -> Result<(), MeasuredError> {
        if value < 0.0 {
            return Err(self.err(
                MeasuredErrorKind::NegativeConfining,
                line,
                Some(CONFINING),
                format!(
                    "negative confining stress {value} MPa; compression is positive (0 for UCS)"
                ),
            ));
        }
        if value > MAX_CONFINING_MPA {
            return Err(self.err(
                MeasuredErrorKind::Implausible,
                line,
                Some(CONFINING),
                format!(
                    "confining_mpa = {value} MPa is implausible (allowed: 0 to \
                     {MAX_CONFINING_MPA} MPa, the bound of test.confining_mpa; no rock triaxial \
                     rig confines beyond it): {}",
                    stress_fix(value, MAX_CONFINING_MPA)
                ),
            ));
        }
        Ok(())
    }

    /// |q| ≤ [`MAX_DEVIATORIC_MPA`] at every point.
    pub(super) fn check_deviatoric(&self, line: usize, value: f64) -> Result<(), MeasuredError> {
        if value.abs() > MAX_DEVIATORIC_MPA {
            return Err(self.err(
                MeasuredErrorKind::Implausible,
                line,
                Some(DEVIATORIC),
                format!(
                    "deviatoric_stress_mpa = {value} MPa is implausible (allowed: |q| ≤ \
                     {MAX_DEVIATORIC_MPA} MPa, stronger than any rock at σ3 ≤ \
                     {MAX_CONFINING_MPA} MPa): {}",
                    stress_fix(value.abs(), MAX_DEVIATORIC_MPA)
                ),
            ));
        }
        Ok(())
    }

    /// Warning text `file:line: column `name`: message`.
    pub(super) fn warning(&self, line: usize, column: &str, message: String) -> String {
        self.err(MeasuredErrorKind::Implausible, line, Some(column), message)
            .to_string()
    }
}

/// Split one physical line into cells (CSV quoting honoured).
pub(super) fn split_cells(line: &str) -> Vec<String> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(line.as_bytes());
    let mut rec = csv::StringRecord::new();
    match rdr.read_record(&mut rec) {
        Ok(true) => rec.iter().map(str::to_string).collect(),
        _ => line.split(',').map(str::to_string).collect(),
    }
}

/// Read and split a CSV file: header classified and checked, rows of the header's length.
pub(super) fn read_table(path: &Path) -> Result<Table, MeasuredError> {
    let text = read_text(path)?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut lines = text
        .split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .filter(|(_, l)| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        });
    let Some((header_line, header)) = lines.next() else {
        let last = text.lines().count().max(1);
        return Err(err_at(
            path,
            MeasuredErrorKind::Empty,
            last,
            None,
            format!(
                "empty file (no header line). A curves file needs the header `{}` (optional: \
                 test_id, lateral_strain, volumetric_strain, cracks); a summary file `{CONFINING}` \
                 and at least one of {}",
                CURVE_REQUIRED.join(","),
                SUMMARY_QUANTITIES.join(", ")
            ),
        ));
    };
    let columns = read_header(path, header_line, header)?;
    let kind = if columns.contains(&AXIAL) {
        FileKind::Curves
    } else {
        FileKind::Summary
    };
    check_kind(path, header_line, kind, &columns)?;
    check_required(path, header_line, kind, &columns)?;
    let rows = read_rows(path, header_line, &columns, lines)?;
    Ok(Table {
        file: path.to_path_buf(),
        kind,
        header_line,
        columns,
        rows,
    })
}

/// An error at `path:line`.
fn err_at(
    path: &Path,
    kind: MeasuredErrorKind,
    line: usize,
    column: Option<&str>,
    message: String,
) -> MeasuredError {
    MeasuredError {
        kind,
        file: path.to_path_buf(),
        line: Some(line),
        column: column.map(str::to_string),
        message,
        source: None,
    }
}

/// The file as UTF-8 text (an invalid byte is an error at its line).
fn read_text(path: &Path) -> Result<String, MeasuredError> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, "cannot read", e))?;
    String::from_utf8(bytes).map_err(|e| {
        let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = upto.iter().filter(|&&b| b == b'\n').count() + 1;
        MeasuredError {
            kind: MeasuredErrorKind::Io,
            file: path.to_path_buf(),
            line: Some(line),
            column: None,
            message: "not valid UTF-8 text; save the file as UTF-8 CSV".to_string(),
            source: None,
        }
    })
}

/// The canonical column names of the header line, each once.
fn read_header(
    path: &Path,
    header_line: usize,
    header: &str,
) -> Result<Vec<&'static str>, MeasuredError> {
    let err_at = |kind, line, column: Option<&str>, message: String| {
        err_at(path, kind, line, column, message)
    };
    let raw_header = split_cells(header);
    if raw_header.len() == 1 && (header.contains(';') || header.contains('\t')) {
        return Err(err_at(
            MeasuredErrorKind::UnknownColumn,
            header_line,
            Some(raw_header[0].trim()),
            "the header has a single column but contains `;` or tabs: fields must be separated by \
             commas"
                .to_string(),
        ));
    }
    let mut columns: Vec<&'static str> = Vec::with_capacity(raw_header.len());
    for raw in &raw_header {
        if raw.trim().is_empty() {
            return Err(err_at(
                MeasuredErrorKind::UnknownColumn,
                header_line,
                Some(""),
                format!(
                    "empty column name (column {} of the header); remove the stray comma",
                    columns.len() + 1
                ),
            ));
        }
        let name = classify_header(raw)
            .map_err(|(kind, message)| err_at(kind, header_line, Some(raw.trim()), message))?;
        if columns.contains(&name) {
            return Err(err_at(
                MeasuredErrorKind::DuplicateColumn,
                header_line,
                Some(name),
                format!("column `{name}` appears twice in the header"),
            ));
        }
        columns.push(name);
    }
    Ok(columns)
}

/// No column of the other kind of file.
fn check_kind(
    path: &Path,
    header_line: usize,
    kind: FileKind,
    columns: &[&'static str],
) -> Result<(), MeasuredError> {
    for name in columns {
        let belongs = COLUMNS
            .iter()
            .find(|(n, _)| n == name)
            .map_or(Belongs::Both, |(_, b)| *b);
        let wrong = matches!(
            (kind, belongs),
            (FileKind::Curves, Belongs::Summary) | (FileKind::Summary, Belongs::Curves)
        );
        if wrong {
            let message = match kind {
                FileKind::Curves => format!(
                    "`{name}` is a summary column but this is a curves file (it has \
                     `{AXIAL}`); put summary values in a separate summary CSV"
                ),
                FileKind::Summary => format!(
                    "`{name}` is a curves column but this file has no `{AXIAL}` column, so it \
                     is read as a summary file; a curves file needs {}",
                    CURVE_REQUIRED.join(", ")
                ),
            };
            return Err(err_at(
                path,
                MeasuredErrorKind::WrongFileKind,
                header_line,
                Some(name),
                message,
            ));
        }
    }
    Ok(())
}

/// The required columns of the file's kind are present.
fn check_required(
    path: &Path,
    header_line: usize,
    kind: FileKind,
    columns: &[&'static str],
) -> Result<(), MeasuredError> {
    let err_at = |kind, line, column: Option<&str>, message: String| {
        err_at(path, kind, line, column, message)
    };
    match kind {
        FileKind::Curves => {
            for req in CURVE_REQUIRED {
                if !columns.contains(req) {
                    return Err(err_at(
                        MeasuredErrorKind::MissingColumn,
                        header_line,
                        Some(req),
                        format!(
                            "missing required column `{req}` (a curves file needs {}; header \
                             has {})",
                            CURVE_REQUIRED.join(", "),
                            columns.join(", ")
                        ),
                    ));
                }
            }
        }
        FileKind::Summary => {
            if !columns.contains(&CONFINING) {
                return Err(err_at(
                    MeasuredErrorKind::MissingColumn,
                    header_line,
                    Some(CONFINING),
                    format!(
                        "missing required column `{CONFINING}` (a summary file needs it and at \
                         least one of {}; a curves file needs {})",
                        SUMMARY_QUANTITIES.join(", "),
                        CURVE_REQUIRED.join(", ")
                    ),
                ));
            }
            if !SUMMARY_QUANTITIES.iter().any(|q| columns.contains(q)) {
                let joined = SUMMARY_QUANTITIES.join("|");
                return Err(err_at(
                    MeasuredErrorKind::MissingColumn,
                    header_line,
                    Some(&joined),
                    format!(
                        "a summary file needs at least one of the columns {} (a curves file \
                         needs {})",
                        SUMMARY_QUANTITIES.join(", "),
                        CURVE_REQUIRED.join(", ")
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The data rows (line, cells), skipping rows of empty cells; at least one.
fn read_rows<'a>(
    path: &Path,
    header_line: usize,
    columns: &[&'static str],
    lines: impl Iterator<Item = (usize, &'a str)>,
) -> Result<Vec<(usize, Vec<String>)>, MeasuredError> {
    let err_at = |kind, line, column: Option<&str>, message: String| {
        err_at(path, kind, line, column, message)
    };
    let mut rows = Vec::new();
    for (line, content) in lines {
        let cells = split_cells(content);
        if cells.iter().all(|c| c.trim().is_empty()) {
            continue;
        }
        if cells.len() != columns.len() {
            let column = if cells.len() < columns.len() {
                columns[cells.len()].to_string()
            } else {
                format!("(extra field {})", columns.len() + 1)
            };
            return Err(err_at(
                MeasuredErrorKind::RowLength,
                line,
                Some(&column),
                format!(
                    "row has {} fields but the header (line {header_line}) has {} columns",
                    cells.len(),
                    columns.len()
                ),
            ));
        }
        rows.push((line, cells));
    }
    if rows.is_empty() {
        return Err(err_at(
            MeasuredErrorKind::Empty,
            header_line,
            None,
            format!(
                "header-only file: the header ({}) is followed by no data rows (a template? \
                 uncomment or add rows)",
                columns.join(",")
            ),
        ));
    }
    Ok(rows)
}

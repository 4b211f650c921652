//! Reading one `MEASURED` argument: a single CSV, a directory of CSVs or a `measured.toml`
//! manifest, with the checks across files (one curve and one summary row per `test_id`, the same
//! σ3 for both, curve against summary row).

use super::*;

impl Measurements {
    /// Read a `MEASURED` argument: a CSV file, a directory or a manifest (see the module docs).
    pub fn read(path: &Path) -> Result<Measurements, MeasuredError> {
        let meta = std::fs::metadata(path).map_err(|e| io_error(path, "cannot read", e))?;
        if meta.is_dir() {
            let manifest = path.join(MANIFEST_NAME);
            if manifest.is_file() {
                return read_manifest_set(&manifest);
            }
            return read_dir_set(path);
        }
        if has_extension(path, "toml") {
            return read_manifest_set(path);
        }
        let mut set = Collector::default();
        set.add_csv(path, None)?;
        set.finish(stem(path))
    }
}

impl Manifest {
    /// Read and parse a manifest (paths stay as written, relative to the manifest).
    pub fn read(path: &Path) -> Result<Manifest, MeasuredError> {
        let text = std::fs::read_to_string(path).map_err(|e| io_error(path, "cannot read", e))?;
        toml::from_str::<Manifest>(&text).map_err(|e| {
            let (line, column) = match e.span() {
                Some(span) => {
                    let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                    let key = text
                        .get(span.clone())
                        .map(|s| s.trim().trim_matches('"').to_string())
                        .filter(|s| {
                            !s.is_empty()
                                && s.chars()
                                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
                        });
                    (Some(line), key)
                }
                None => (None, None),
            };
            MeasuredError {
                kind: MeasuredErrorKind::Manifest,
                file: path.to_path_buf(),
                line,
                column,
                message: format!(
                    "{} (allowed keys: name, curves = [\"a.csv\", ...], summary = \"s.csv\", notes)",
                    e.message().trim()
                ),
                source: None,
            }
        })
    }
}

/// Accumulates files of one `MEASURED` argument, checking cross-file consistency.
#[derive(Default)]
pub(super) struct Collector {
    pub(super) curves: Vec<CurveAt>,
    pub(super) summary: Vec<(PathBuf, usize, MeasuredSummary)>,
    pub(super) sources: Vec<PathBuf>,
    pub(super) warnings: Vec<String>,
}

impl Collector {
    /// Read one CSV; `expect` = the kind the manifest says it is (manifest path, line, key).
    pub(super) fn add_csv(
        &mut self,
        path: &Path,
        expect: Option<(FileKind, &Path, Option<usize>)>,
    ) -> Result<(), MeasuredError> {
        let table = read_table(path)?;
        if let Some((want, manifest, line)) = expect
            && want != table.kind
        {
            let key = match want {
                FileKind::Curves => "curves",
                FileKind::Summary => "summary",
            };
            return Err(MeasuredError {
                kind: MeasuredErrorKind::Manifest,
                file: manifest.to_path_buf(),
                line,
                column: Some(key.to_string()),
                message: format!(
                    "`{}` is listed under `{key}` but is a {} file (header line {}: {})",
                    path.display(),
                    table.kind.label(),
                    table.header_line,
                    table.columns.join(",")
                ),
                source: None,
            });
        }
        self.sources.push(path.to_path_buf());
        match table.kind {
            FileKind::Curves => {
                for c in parse_curves(&table, &mut self.warnings)? {
                    if let Some(prev) = self
                        .curves
                        .iter()
                        .find(|p| p.curve.test_id == c.curve.test_id)
                    {
                        let how = if c.id_column {
                            ""
                        } else {
                            " (the file has no test_id column, so its id is the file stem)"
                        };
                        return Err(table.err(
                            MeasuredErrorKind::DuplicateTestId,
                            c.first_line,
                            Some(TEST_ID),
                            format!(
                                "duplicate test_id `{}`{how}: already a curve in {}:{}; each \
                                 test may have one curve",
                                c.curve.test_id,
                                prev.curve.source.display(),
                                prev.first_line
                            ),
                        ));
                    }
                    self.curves.push(c);
                }
            }
            FileKind::Summary => {
                for (line, s) in parse_summary(&table, &mut self.warnings)? {
                    if let Some(id) = &s.test_id
                        && let Some((pf, pl, _)) = self
                            .summary
                            .iter()
                            .find(|(_, _, o)| o.test_id.as_ref() == Some(id))
                    {
                        return Err(table.err(
                            MeasuredErrorKind::DuplicateTestId,
                            line,
                            Some(TEST_ID),
                            format!(
                                "duplicate test_id `{id}`: already a summary row in {}:{pl}",
                                pf.display()
                            ),
                        ));
                    }
                    self.summary.push((path.to_path_buf(), line, s));
                }
            }
        }
        Ok(())
    }

    pub(super) fn finish(mut self, name: String) -> Result<Measurements, MeasuredError> {
        // A summary row and a curve with the same test_id are one test: same σ3.
        for (file, line, s) in &self.summary {
            let Some(id) = &s.test_id else { continue };
            if let Some(c) = self.curves.iter().find(|c| &c.curve.test_id == id)
                && !same_sigma3(c.curve.confining_mpa, s.confining_mpa)
            {
                return Err(MeasuredError {
                    kind: MeasuredErrorKind::ConfiningVaries,
                    file: file.clone(),
                    line: Some(*line),
                    column: Some(CONFINING.to_string()),
                    message: format!(
                        "test `{id}` has confining_mpa {} here but {} in its curve ({}:{})",
                        s.confining_mpa,
                        c.curve.confining_mpa,
                        c.curve.source.display(),
                        c.first_line
                    ),
                    source: None,
                });
            }
        }
        let mut warnings = std::mem::take(&mut self.warnings);
        self.check_pairs(&mut warnings)?;
        Ok(Measurements {
            name,
            curves: self.curves.into_iter().map(|c| c.curve).collect(),
            summary: self.summary.into_iter().map(|(_, _, s)| s).collect(),
            sources: self.sources,
            warnings,
        })
    }

    /// Curve against summary row: the pairs tied by `test_id` must agree (else refused); the
    /// first summary row and the first curve at one σ3, which [`Measurements::summary_at`]
    /// combines, give warnings when they do not.
    pub(super) fn check_pairs(&self, warnings: &mut Vec<String>) -> Result<(), MeasuredError> {
        for (file, line, s) in &self.summary {
            let Some(id) = &s.test_id else { continue };
            if let Some(c) = self.curves.iter().find(|c| &c.curve.test_id == id) {
                check_pair(file, *line, s, c, true, warnings)?;
            }
        }
        for (k, (file, line, s)) in self.summary.iter().enumerate() {
            let first = !self.summary[..k]
                .iter()
                .any(|(_, _, o)| same_sigma3(o.confining_mpa, s.confining_mpa));
            if !first {
                continue;
            }
            let Some(c) = self
                .curves
                .iter()
                .find(|c| same_sigma3(c.curve.confining_mpa, s.confining_mpa))
            else {
                continue;
            };
            if s.test_id.as_ref() == Some(&c.curve.test_id) {
                continue;
            }
            check_pair(file, *line, s, c, false, warnings)?;
        }
        Ok(())
    }
}

pub(super) fn read_dir_set(dir: &Path) -> Result<Measurements, MeasuredError> {
    let entries = std::fs::read_dir(dir).map_err(|e| io_error(dir, "cannot list directory", e))?;
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| io_error(dir, "cannot list directory", e))?;
        let path = entry.path();
        if path.is_file() && has_extension(&path, "csv") {
            files.push(path);
        }
    }
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    if files.is_empty() {
        return Err(MeasuredError {
            kind: MeasuredErrorKind::NoFiles,
            file: dir.to_path_buf(),
            line: None,
            column: None,
            message: format!(
                "directory holds no *.csv file and no {MANIFEST_NAME}; put curves/summary CSVs \
                 in it (see measurements/README.md)"
            ),
            source: None,
        });
    }
    let mut set = Collector::default();
    for f in &files {
        set.add_csv(f, None)?;
    }
    set.finish(dir_name(dir))
}

pub(super) fn read_manifest_set(manifest_path: &Path) -> Result<Measurements, MeasuredError> {
    let manifest = Manifest::read(manifest_path)?;
    let text = std::fs::read_to_string(manifest_path).unwrap_or_default();
    let base = manifest_path.parent().unwrap_or(Path::new("."));
    let base = if base.as_os_str().is_empty() {
        Path::new(".")
    } else {
        base
    };
    let manifest_err = |key: &str, line: Option<usize>, message: String| MeasuredError {
        kind: MeasuredErrorKind::Manifest,
        file: manifest_path.to_path_buf(),
        line,
        column: Some(key.to_string()),
        message,
        source: None,
    };
    if manifest.curves.is_empty() && manifest.summary.is_none() {
        return Err(manifest_err(
            "curves",
            Some(1),
            "the manifest lists no data: give `curves = [\"a.csv\", ...]` and/or `summary = \
             \"s.csv\"`"
                .to_string(),
        ));
    }
    // Line of the manifest that names `rel`, for messages.
    let line_of = |rel: &Path| -> Option<usize> {
        let needle = rel.to_string_lossy();
        text.lines()
            .position(|l| l.contains(needle.as_ref()))
            .map(|i| i + 1)
    };
    let mut set = Collector::default();
    set.sources.push(manifest_path.to_path_buf());
    let listed = manifest
        .curves
        .iter()
        .map(|p| (FileKind::Curves, p))
        .chain(manifest.summary.iter().map(|p| (FileKind::Summary, p)));
    for (kind, rel) in listed {
        let path = base.join(rel);
        let line = line_of(rel);
        if !path.is_file() {
            return Err(manifest_err(
                kind.label(),
                line,
                format!(
                    "`{}` (resolved to {}) is not a readable file; paths are relative to the \
                     manifest",
                    rel.display(),
                    path.display()
                ),
            ));
        }
        set.add_csv(&path, Some((kind, manifest_path, line)))?;
    }
    let name = manifest.name.clone().unwrap_or_else(|| dir_name(base));
    set.finish(name)
}

pub(super) fn io_error(path: &Path, what: &str, e: std::io::Error) -> MeasuredError {
    MeasuredError {
        kind: MeasuredErrorKind::Io,
        file: path.to_path_buf(),
        line: None,
        column: None,
        message: format!("{what}: {e}"),
        source: Some(e),
    }
}

pub(super) fn has_extension(path: &Path, ext: &str) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

pub(super) fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

pub(super) fn dir_name(dir: &Path) -> String {
    let canon = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    canon
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string())
}

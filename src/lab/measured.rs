//! Laboratory measurements of triaxial / UCS tests: the input format and its reader.
//!
//! Measurements come as CSV files of two kinds, optionally tied together by a TOML manifest.
//! The same description, with examples, is in `measurements/README.md`; templates and a worked
//! example (the seed paper's triaxial numbers) are in `measurements/`.
//!
//! # Units and sign convention
//!
//! Rock-mechanics convention, **compression positive**. Stresses in **MPa**, moduli in **GPa**,
//! strains **dimensionless fractions** (0.012, not 1.2 %). The unit is part of the column name
//! (`_mpa`, `_gpa`; strains have none). A header naming another unit (`deviatoric_stress_kpa`,
//! `confining_psi`, `axial_strain_percent`, or a stress without a unit such as `confining`) is
//! rejected rather than converted, so that no file is read with the wrong scale.
//!
//! # Curves CSV (long format)
//!
//! One row per recorded point; one file may hold several tests, told apart by `test_id`.
//!
//! | column                  | required | unit      | meaning                                          |
//! |-------------------------|----------|-----------|--------------------------------------------------|
//! | `test_id`               | no¹      | text      | test (specimen) name                             |
//! | `confining_mpa`         | yes      | MPa       | confining stress σ3, constant within a test, 0–500 |
//! | `axial_strain`          | yes      | –         | axial strain, strictly increasing within a test  |
//! | `deviatoric_stress_mpa` | yes      | MPa       | deviatoric stress q = σ1 − σ3                    |
//! | `lateral_strain`        | no       | –         | lateral strain (negative when the specimen bulges) |
//! | `volumetric_strain`     | no       | –         | volumetric strain ε_a + 2ε_l                     |
//! | `cracks`                | no       | count     | cumulative crack / acoustic-emission count, ≥ 0  |
//!
//! ¹ Without a `test_id` column the whole file is one test whose id is the file stem.
//!
//! Optional columns may have empty cells (not measured at that point); required ones may not.
//! A test needs at least 3 points. |strain| > 0.5 is rejected as "probably percent"; the values
//! and the quantities derived from the curve must also pass the plausibility checks below.
//!
//! # Summary CSV
//!
//! One row per test: `confining_mpa` (required, MPa, in [0, 500]) and at least one of
//! `peak_deviatoric_stress_mpa` (MPa, in (0, 2000]), `youngs_modulus_gpa` (GPa, in
//! [0.001, 1000]), `poisson_ratio` (−, in (−1, 0.5]), `axial_strain_at_peak` (−, in (0, 0.2]);
//! optional `test_id`. An empty cell means "not measured" (`None`); a row must give at least one
//! value. The plausibility checks below apply.
//!
//! # Common CSV rules
//!
//! Comma-separated, header line required (the first line that is neither blank nor a comment),
//! column order free, column names case-insensitive, each column at most once. Lines whose first
//! non-blank character is `#` are comments, anywhere in the file; blank lines (and rows whose cells
//! are all empty) are ignored. Fields may be quoted (`"T1, dry"`) but may not span lines. A UTF-8
//! byte-order mark is ignored. Numbers are plain decimals (`1.5`, `2e-3`); `NaN`/`inf` are errors.
//!
//! The kind of a file is read from its header: a file with an `axial_strain` column is a curves
//! file, any other a summary file. A column of the other kind is an error.
//!
//! # What a `MEASURED` argument may be ([`Measurements::read`])
//!
//! - a single CSV file (either kind);
//! - a directory: if it holds `measured.toml`, that manifest is read; otherwise every `*.csv`
//!   file in it (not recursive), in file-name order;
//! - a TOML manifest (any `*.toml`, conventionally `measured.toml`):
//!
//! ```toml
//! name = "my-rock"                  # optional; default: the manifest's directory name
//! curves = ["t3.csv", "t6.csv"]     # optional list of curves CSVs
//! summary = "summary.csv"           # optional summary CSV
//! notes = "free text"               # optional
//! ```
//!
//! Paths are relative to the manifest; at least one of `curves` / `summary` must be given;
//! unknown keys are errors.
//!
//! Across all files read: a `test_id` may name one curve and one summary row (the same test seen
//! both ways, which must then have the same σ3), but not two curves or two summary rows. Several
//! tests at the same σ3 (replicates) are allowed; [`Measurements::curve_at`] and
//! [`Measurements::summary_at`] then use the first one in reading order (files in the order
//! above, rows in file order).
//!
//! # Errors
//!
//! Every problem is a [`MeasuredError`] that names the file, the physical line (1-based, comments
//! and blank lines counted) and the column, e.g.
//!
//! ```text
//! data/t3.csv:7: column `axial_strain`: 0.0015 is not larger than 0.0015 on line 6 (test `T3`) ...
//! data/t3.csv:4: column `confining_mpa`: confining_mpa = 3000 MPa is implausible (allowed: ...
//!     ...): the value is probably in kPa: divide by 1000 (3000 kPa = 3 MPa), ...
//! ```
//!
//! # Plausibility checks
//!
//! A file in kPa, psi or percent under a header that says MPa or fraction parses without error,
//! so every value, given or derived from a curve, is checked against what a rock triaxial test
//! can produce, and the values of one test against each other. Where the evidence is certain the
//! data are refused ([`MeasuredErrorKind::Implausible`]: a value out of range;
//! [`MeasuredErrorKind::Inconsistent`]: values that contradict each other); where it is only
//! suspicious they are read and a line is added to [`Measurements::warnings`]. Every message
//! names `file:line`, the column, the value, the allowed range and the likely fix (divide by 1000
//! for kPa, by 100 for percent, ...).
//!
//! 1. **Confining stress** σ3 in [0, [`MAX_CONFINING_MPA`] = 500] MPa, the same bound as the
//!    model's `test.confining_mpa` (a σ3 the model refuses cannot be compared; high-pressure rock
//!    rigs reach 200–500 MPa, conventional cells 70–140 MPa). A kPa file writes 3 MPa as 3000, a
//!    Pa file as 3e6: refused, with the conversion. Above [`WARN_CONFINING_MPA`] = 100 MPa: a
//!    warning (beyond most cells, and where a kPa file of a 0.1–0.5 MPa test lands).
//! 2. **Deviatoric stress** |q| ≤ [`MAX_DEVIATORIC_MPA`] = 2000 MPa at every point and at the
//!    peak: the strongest rocks (UCS up to ~500 MPa) reach q ≈ 1500–2000 MPa only near
//!    σ3 = 500 MPa; a kPa file gives 22390 for 22.39 MPa. A peak above
//!    [`WARN_DEVIATORIC_MPA`] = 1000 MPa: a warning.
//! 3. **Young's modulus**, given or derived from a curve, in [[`MIN_MODULUS_GPA`] = 0.001,
//!    [`MAX_MODULUS_GPA`] = 1000] GPa: diamond is ≈ 1000 GPa and rocks ≤ ~150 GPa (above: MPa,
//!    or a curve in kPa); 1 MPa is softer than soft clay. Below [`WARN_MODULUS_GPA`] = 0.1 GPa:
//!    a warning. Soils span 0.001–0.1 GPa, the weakest rocks (chalk, tuff, mudstone, weak printed
//!    rock; the seed paper's saturated specimens: 0.36 GPa) start near 0.1 GPa; and strains in
//!    percent divide a derived modulus by 100, which puts a 1–10 GPa rock at 0.01–0.1 GPa, so a
//!    0.01 GPa threshold would miss them.
//! 4. **Axial strain at peak** (summary, or the peak of a curve as written) ≤
//!    [`MAX_STRAIN_AT_PEAK`] = 0.2: brittle rocks peak at 0.2–2 % strain, ductile ones at high σ3
//!    at up to ~10 %; a peak at 20 % is a strain in percent (0.45 % read as 0.45) or a test that
//!    hardens without a peak (cut it). Above [`WARN_STRAIN_AT_PEAK`] = 0.1: a warning. (Any
//!    |strain| > [`MAX_STRAIN`] = 0.5 is refused as percent.)
//! 5. **Modulus against peak**, per test (a summary row; a curve; a summary row combined with
//!    the curve it is compared with, rule 6): r = E·ε_peak/q_peak, the tangent modulus over the
//!    secant modulus at peak, in [`MODULUS_RATIO_LIMITS`] = [0.5, 20]; outside
//!    [`MODULUS_RATIO_WARN`] = [0.8, 10] a warning. A curve that rises from the origin and bends
//!    over has r ≥ 1, a seating toe raises it (typically 1–3); rockdem's own DEM curves give 1–4
//!    (2.7, 3.6, 0.95 at σ3 = 3, 6, 9 MPa in `reports/reproduce-full`; 3.7 bonded and 1.5
//!    unbonded in `reports/crossval-gpm-full`). r < 0.5 would need a secant at peak twice the
//!    tangent at 50 %, r > 20 a peak at 20 times the elastic strain. Unit slips move r by orders
//!    of magnitude (strains in percent ×100, moduli in MPa ×1000, stresses in kPa ÷1000); the
//!    message lists the conversions that bring r into the band, or for a curve a strain offset to
//!    subtract. (Within one curve the units cancel: r there catches offsets and odd shapes.)
//!    Without ε_peak: q_peak/E ≤ 0.2/0.5 = 0.4 (else ε_peak would exceed 0.2). On the data in
//!    `measurements/`: template summary row r = 1.47, template curve r = 1.00; the seed paper
//!    gives no ε_peak, its q_peak/E = 0.0076, 0.0072, 0.0076 at σ3 = 3, 6, 9 MPa, so a peak strain
//!    of about 0.004–0.14 would be accepted, 0.006–0.07 without a warning.
//! 6. **Curve against summary row of one test** (same `test_id`): peak within a factor
//!    [`PEAK_AGREEMENT`] = 1.5, E within [`MODULUS_AGREEMENT`] = 3 (tangent, secant and average
//!    moduli of one curve differ by up to ~2×), strain at peak: a warning beyond a factor 3,
//!    refused beyond 10 ([`STRAIN_AT_PEAK_AGREEMENT`]; a flat peak moves it, a unit slip 100×).
//!    Refusals name both lines. A curve that ends at its highest point may stop before the peak
//!    (gauges lost, or only its first part written): a higher peak in the summary row is then
//!    refused only beyond a factor [`TRUNCATED_PEAK_AGREEMENT`] = 10 (a warning beyond 1.5), its
//!    strain at peak is not compared when it lies beyond the curve's end, and r of the
//!    combination gives at most a warning. The first summary row and the first curve at one σ3
//!    not tied by `test_id` (which [`Measurements::summary_at`] combines) are checked alike, with
//!    warnings (they may be replicates).
//! 7. **σ3 against q**: no rule. q ≫ σ3 is normal at low confinement, and porous rocks at high
//!    σ3 yield at q < σ3 (shear-enhanced compaction), so the ratio has no sound bound; kPa files
//!    are caught by rules 1, 2 and 5.
//! 8. **Volumetric strain**, on rows that also give lateral strain:
//!    |ε_v − (ε_a + 2ε_l)| ≤ [`VOLUMETRIC_TOLERANCE`]·|ε_a| + [`VOLUMETRIC_FLOOR`]
//!    = 0.3·|ε_a| + 1e-4; beyond [`VOLUMETRIC_WARN`]·|ε_a| + 1e-4 = 0.1·|ε_a| + 1e-4 a warning.
//!    The second-order terms that ε_a + 2ε_l drops stay below 0.1·|ε_a| up to a few percent
//!    strain, 1e-4 covers gauge resolution and rounding; a flipped sign of ε_l or ε_v gives a
//!    difference of ~|ε_a|, percent 100×. The message names the likely mix-up.
//! 9. **Poisson's ratio derived from a curve**: |ν| ≤ [`MAX_DERIVED_POISSON`] = 5 (a lateral
//!    strain in percent beside an axial strain as a fraction gives 100ν, 5–50 for ν = 0.05–0.5);
//!    outside (−1, 0.5] a warning (dilatancy already in the 40–60 % window, or sign or units).
//!
//! # Derived values ([`Measurements::summary_at`], [`MeasuredCurve::derived_summary`])
//!
//! Peak = the largest deviatoric stress and the axial strain at it (as written, not shifted to
//! the first point). Young's modulus = tangent at 50 % of peak (ISRM): least-squares slope of q
//! against ε_a over the points of the rising branch (up to the peak) with 40 % ≤ q/q_peak ≤ 60 %,
//! in GPa; if fewer than two points fall in that window, the chord between the first crossings of
//! 40 % and 60 % (linear interpolation between points). Poisson's ratio ν = −Δε_l/Δε_a over the
//! same window (same fallback), only when `lateral_strain` is given there.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::lab::curve::{MEASURED_TANGENT50, PeakPick, derive, peak};

/// Name of the manifest looked for inside a directory.
pub const MANIFEST_NAME: &str = "measured.toml";

/// Strains above this magnitude are taken to be percent, not fractions.
pub const MAX_STRAIN: f64 = 0.5;

/// Confining stresses closer than this (in MPa) are the same σ3.
pub const SIGMA3_TOLERANCE_MPA: f64 = 1e-9;

/// Largest confining stress σ3 accepted (MPa), in measurements and in the model config
/// (`test.confining_mpa`): the reach of the highest-pressure rock triaxial rigs. A kPa file
/// writes 3 MPa as 3000.
pub const MAX_CONFINING_MPA: f64 = 500.0;

/// Confining stresses above this (MPa) are accepted with a warning: beyond most triaxial cells,
/// and where a kPa file of a low-confinement test (0.1–0.5 MPa) lands.
pub const WARN_CONFINING_MPA: f64 = 100.0;

/// Largest |deviatoric stress| accepted (MPa): stronger than any rock at σ3 ≤
/// [`MAX_CONFINING_MPA`]. A kPa file writes 22.39 MPa as 22390.
pub const MAX_DEVIATORIC_MPA: f64 = 2000.0;

/// A peak deviatoric stress above this (MPa) is accepted with a warning.
pub const WARN_DEVIATORIC_MPA: f64 = 1000.0;

/// Largest Young's modulus accepted (GPa) (diamond ≈ 1000 GPa; rocks ≤ ~150 GPa). Larger: MPa.
pub const MAX_MODULUS_GPA: f64 = 1000.0;

/// Smallest Young's modulus accepted (GPa) (1 MPa: softer than soft clay).
pub const MIN_MODULUS_GPA: f64 = 0.001;

/// A Young's modulus below this (GPa) is accepted with a warning: soil range, and where a rock's
/// modulus derived from strains in percent lands (2.9 GPa → 0.029 GPa).
pub const WARN_MODULUS_GPA: f64 = 0.1;

/// Largest axial strain at peak accepted (dimensionless): no rock test peaks at 20 % axial strain.
pub const MAX_STRAIN_AT_PEAK: f64 = 0.2;

/// An axial strain at peak above this (dimensionless) is accepted with a warning.
pub const WARN_STRAIN_AT_PEAK: f64 = 0.1;

/// Allowed band of r = E·ε_peak/q_peak (tangent modulus at 50 % of peak over the secant modulus
/// at peak) (dimensionless). Strains in percent multiply r by 100, moduli in MPa by 1000, stresses in kPa
/// divide it by 1000.
pub const MODULUS_RATIO_LIMITS: (f64, f64) = (0.5, 20.0);

/// r = E·ε_peak/q_peak outside this band (but inside [`MODULUS_RATIO_LIMITS`]) gives a warning.
pub const MODULUS_RATIO_WARN: (f64, f64) = (0.8, 10.0);

/// A curve and a summary row of one test must agree on the peak within this factor.
pub const PEAK_AGREEMENT: f64 = 1.5;

/// When the curve ends at its highest point (it may stop before the peak) and the summary row
/// gives a higher peak, the two are refused only beyond this factor (a warning beyond
/// [`PEAK_AGREEMENT`]).
pub const TRUNCATED_PEAK_AGREEMENT: f64 = 10.0;

/// A curve and a summary row of one test must agree on Young's modulus within this factor
/// (tangent, secant and average moduli of one curve differ by up to ~2×).
pub const MODULUS_AGREEMENT: f64 = 3.0;

/// Axial strain at peak of a curve and a summary row of one test: a warning beyond the first
/// factor, refused beyond the second (a flat peak moves it, a unit slip moves it 100×).
pub const STRAIN_AT_PEAK_AGREEMENT: (f64, f64) = (3.0, 10.0);

/// |ε_v − (ε_a + 2ε_l)| is refused above this fraction of |ε_a| (plus
/// [`VOLUMETRIC_FLOOR`]).
pub const VOLUMETRIC_TOLERANCE: f64 = 0.3;

/// |ε_v − (ε_a + 2ε_l)| above this fraction of |ε_a| (plus [`VOLUMETRIC_FLOOR`]) gives a
/// warning.
pub const VOLUMETRIC_WARN: f64 = 0.1;

/// Absolute allowance on |ε_v − (ε_a + 2ε_l)| (dimensionless) (gauge resolution and rounding).
pub const VOLUMETRIC_FLOOR: f64 = 1e-4;

/// Largest |Poisson's ratio| derived from a curve accepted (dimensionless); lateral strains in percent
/// beside axial ones as fractions give 100 ν.
pub const MAX_DERIVED_POISSON: f64 = 5.0;

// ------------------------------------------------------------------------------------------ API

/// One recorded point of a measured curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredPoint {
    /// Axial strain (compression positive), dimensionless.
    pub axial_strain: f64,
    /// Deviatoric stress σ1 − σ3, MPa.
    pub deviatoric_stress_mpa: f64,
    /// Lateral strain (compression positive, negative when bulging), dimensionless.
    pub lateral_strain: Option<f64>,
    /// Volumetric strain (compression positive), dimensionless.
    pub volumetric_strain: Option<f64>,
    /// Cumulative crack / acoustic-emission count.
    pub cracks: Option<f64>,
}

/// One measured test: a stress–strain curve at one confining stress.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredCurve {
    /// Test name (`test_id` column, or the file stem).
    pub test_id: String,
    /// Confining stress σ3, MPa.
    pub confining_mpa: f64,
    /// Points in file order (axial strain strictly increasing).
    pub points: Vec<MeasuredPoint>,
    /// File the curve was read from.
    pub source: PathBuf,
}

/// Summary values of one test; `None` = not measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredSummary {
    /// Test name, when given.
    pub test_id: Option<String>,
    /// Confining stress σ3, MPa.
    pub confining_mpa: f64,
    /// Peak deviatoric stress, MPa.
    pub peak_deviatoric_stress_mpa: Option<f64>,
    /// Young's modulus, GPa.
    pub youngs_modulus_gpa: Option<f64>,
    /// Poisson's ratio, dimensionless.
    pub poisson_ratio: Option<f64>,
    /// Axial strain at peak, dimensionless.
    pub axial_strain_at_peak: Option<f64>,
}

/// Everything read from one `MEASURED` argument.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurements {
    /// Manifest `name`, else the file stem or directory name.
    pub name: String,
    /// Curves in reading order.
    pub curves: Vec<MeasuredCurve>,
    /// Summary rows in reading order.
    pub summary: Vec<MeasuredSummary>,
    /// Every file read (manifest first when there is one), in reading order.
    pub sources: Vec<PathBuf>,
    /// Suspicious but possible values (see the module docs, "Plausibility checks"), in reading
    /// order, each as `file:line: column `name`: message` with the likely fix. Empty for clean
    /// data; callers should show them prominently.
    pub warnings: Vec<String>,
}

/// The `measured.toml` manifest.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Name of the data set.
    #[serde(default)]
    pub name: Option<String>,
    /// Curves CSVs, relative to the manifest.
    #[serde(default)]
    pub curves: Vec<PathBuf>,
    /// Summary CSV, relative to the manifest.
    #[serde(default)]
    pub summary: Option<PathBuf>,
    /// Free-text notes (provenance, caveats).
    #[serde(default)]
    pub notes: Option<String>,
}

/// What went wrong, for callers that want to match on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum MeasuredErrorKind {
    /// The file or directory could not be read.
    Io,
    /// The manifest is not valid TOML, has unknown keys or lists a wrong file.
    Manifest,
    /// A directory holds no CSV file.
    NoFiles,
    /// The file has no header, or a header but no data rows.
    Empty,
    /// A required column is absent.
    MissingColumn,
    /// A column name is not part of the format.
    UnknownColumn,
    /// A column appears twice.
    DuplicateColumn,
    /// A column name carries a unit other than the format's.
    UnsupportedUnit,
    /// A column of a summary file in a curves file or vice versa.
    WrongFileKind,
    /// A row has a different number of fields than the header.
    RowLength,
    /// A required cell is empty.
    EmptyCell,
    /// A cell is not a number.
    NotANumber,
    /// A cell is NaN or infinite.
    NotFinite,
    /// A strain larger than [`MAX_STRAIN`]: probably percent.
    LooksLikePercent,
    /// A value outside its allowed range.
    OutOfRange,
    /// A negative confining stress.
    NegativeConfining,
    /// Axial strain not strictly increasing within a test.
    NotIncreasing,
    /// Different confining stresses within one test.
    ConfiningVaries,
    /// A curve with fewer than 3 points.
    TooFewPoints,
    /// A test id used twice.
    DuplicateTestId,
    /// A value (given or derived from a curve) outside the range any rock test can produce:
    /// wrong units, most likely (see the module docs, "Plausibility checks").
    Implausible,
    /// Values of one test that contradict each other (modulus, peak and strain at peak; a curve
    /// and its summary row; volumetric and axial/lateral strain).
    Inconsistent,
}

/// An error in measured data: file, 1-based physical line and column, and what to change.
#[derive(Debug, thiserror::Error)]
pub struct MeasuredError {
    /// What went wrong.
    pub kind: MeasuredErrorKind,
    /// File (or directory) concerned.
    pub file: PathBuf,
    /// 1-based physical line in `file`, when the problem has one.
    pub line: Option<usize>,
    /// Column (or manifest key) concerned, when the problem has one.
    pub column: Option<String>,
    /// What is wrong and what to change.
    pub message: String,
    /// Underlying I/O error.
    #[source]
    pub source: Option<std::io::Error>,
}

impl fmt::Display for MeasuredError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        if let Some(col) = &self.column {
            write!(f, ": column `{col}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl From<MeasuredError> for crate::error::Error {
    fn from(e: MeasuredError) -> Self {
        crate::error::Error::Setup(e.to_string())
    }
}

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
    /// ([`crate::lab::curve::MEASURED_TANGENT50`]; see the module docs for the definitions).
    /// Values that cannot be derived, or are not finite, are None.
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

impl crate::lab::curve::CurveSample for MeasuredPoint {
    fn axial_strain(&self) -> f64 {
        self.axial_strain
    }
    fn deviatoric_stress_mpa(&self) -> f64 {
        self.deviatoric_stress_mpa
    }
    fn lateral_strain(&self) -> Option<f64> {
        self.lateral_strain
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

// ------------------------------------------------------------------------------ derivation

/// Index of the first point of maximum deviatoric stress.
fn peak_index(points: &[MeasuredPoint]) -> Option<usize> {
    peak(points, PeakPick::FirstOfEqual).map(|(i, _)| i)
}

fn same_sigma3(a: f64, b: f64) -> bool {
    (a - b).abs() <= SIGMA3_TOLERANCE_MPA
}

// ------------------------------------------------------------------------------ columns

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FileKind {
    Curves,
    Summary,
}

impl FileKind {
    fn label(self) -> &'static str {
        match self {
            FileKind::Curves => "curves",
            FileKind::Summary => "summary",
        }
    }
}

/// Which kinds of file a column belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Belongs {
    Both,
    Curves,
    Summary,
}

const TEST_ID: &str = "test_id";
const CONFINING: &str = "confining_mpa";
const AXIAL: &str = "axial_strain";
const DEVIATORIC: &str = "deviatoric_stress_mpa";
const LATERAL: &str = "lateral_strain";
const VOLUMETRIC: &str = "volumetric_strain";
const CRACKS: &str = "cracks";
const PEAK: &str = "peak_deviatoric_stress_mpa";
const YOUNGS: &str = "youngs_modulus_gpa";
const POISSON: &str = "poisson_ratio";
const STRAIN_AT_PEAK: &str = "axial_strain_at_peak";

/// Every column of the format.
const COLUMNS: &[(&str, Belongs)] = &[
    (TEST_ID, Belongs::Both),
    (CONFINING, Belongs::Both),
    (AXIAL, Belongs::Curves),
    (DEVIATORIC, Belongs::Curves),
    (LATERAL, Belongs::Curves),
    (VOLUMETRIC, Belongs::Curves),
    (CRACKS, Belongs::Curves),
    (PEAK, Belongs::Summary),
    (YOUNGS, Belongs::Summary),
    (POISSON, Belongs::Summary),
    (STRAIN_AT_PEAK, Belongs::Summary),
];

const CURVE_REQUIRED: &[&str] = &[CONFINING, AXIAL, DEVIATORIC];
const SUMMARY_QUANTITIES: &[&str] = &[PEAK, YOUNGS, POISSON, STRAIN_AT_PEAK];

/// Quantity bases, longest first, with the column name that carries the right unit.
const UNIT_BASES: &[(&str, &str)] = &[
    ("peak_deviatoric_stress", PEAK),
    ("axial_strain_at_peak", STRAIN_AT_PEAK),
    ("deviatoric_stress", DEVIATORIC),
    ("volumetric_strain", VOLUMETRIC),
    ("youngs_modulus", YOUNGS),
    ("lateral_strain", LATERAL),
    ("poisson_ratio", POISSON),
    ("axial_strain", AXIAL),
    ("confining", CONFINING),
];

/// Unit suffixes recognised in headers (normalised: lower case, `_` separators, `%` = percent).
const UNIT_WORDS: &[&str] = &[
    "pa",
    "kpa",
    "mpa",
    "gpa",
    "hpa",
    "psi",
    "ksi",
    "bar",
    "kbar",
    "mbar",
    "atm",
    "n_mm2",
    "kn_m2",
    "kg_cm2",
    "percent",
    "pct",
    "perc",
    "permil",
    "permille",
    "ppm",
    "microstrain",
    "ustrain",
    "mustrain",
    "me",
    "mm_mm",
    "m_m",
    "frac",
    "fraction",
    "mm",
    "um",
];

/// Common names people use, with the format's name.
const ALIASES: &[(&str, &str)] = &[
    ("id", TEST_ID),
    ("test", TEST_ID),
    ("sample", TEST_ID),
    ("sample_id", TEST_ID),
    ("specimen", TEST_ID),
    ("specimen_id", TEST_ID),
    ("sigma3", CONFINING),
    ("sigma_3", CONFINING),
    ("s3", CONFINING),
    ("confinement", CONFINING),
    ("confining_stress", CONFINING),
    ("confining_pressure", CONFINING),
    ("q", DEVIATORIC),
    ("deviator", DEVIATORIC),
    ("deviatoric", DEVIATORIC),
    ("differential_stress", DEVIATORIC),
    ("sigma1_sigma3", DEVIATORIC),
    ("strain", AXIAL),
    ("eps_a", AXIAL),
    ("epsilon_a", AXIAL),
    ("axial", AXIAL),
    ("eps_l", LATERAL),
    ("radial_strain", LATERAL),
    ("eps_v", VOLUMETRIC),
    ("ae", CRACKS),
    ("ae_count", CRACKS),
    ("crack_count", CRACKS),
    ("peak", PEAK),
    ("peak_strength", PEAK),
    ("ucs", PEAK),
    ("e", YOUNGS),
    ("young", YOUNGS),
    ("youngs_modulus", YOUNGS),
    ("young_s_modulus_gpa", YOUNGS),
    ("e_gpa", YOUNGS),
    ("nu", POISSON),
    ("poisson", POISSON),
    ("poissons_ratio", POISSON),
    ("poisson_s_ratio", POISSON),
    ("peak_strain", STRAIN_AT_PEAK),
];

/// Lower case, every run of non-alphanumerics one `_`, `%` spelt `percent`, µ spelt `u`.
fn normalise(name: &str) -> String {
    let mut out = String::new();
    for c in name.trim().chars().flat_map(char::to_lowercase) {
        let piece: &str = match c {
            '%' => "_percent_",
            '‰' => "_permil_",
            'µ' | 'μ' => "u",
            c if c.is_ascii_alphanumeric() => {
                out.push(c);
                continue;
            }
            _ => "_",
        };
        out.push_str(piece);
    }
    let mut collapsed = String::new();
    for part in out.split('_').filter(|p| !p.is_empty()) {
        if !collapsed.is_empty() {
            collapsed.push('_');
        }
        collapsed.push_str(part);
    }
    collapsed
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The known column closest to `raw`.
fn closest_column(raw: &str) -> &'static str {
    let norm = normalise(raw);
    if let Some((_, name)) = ALIASES.iter().find(|(a, _)| *a == norm) {
        return name;
    }
    COLUMNS
        .iter()
        .map(|(name, _)| *name)
        .chain(ALIASES.iter().map(|(a, _)| *a))
        .map(|cand| (levenshtein(&norm, cand), cand))
        .min_by_key(|(d, _)| *d)
        .map(|(_, cand)| {
            ALIASES
                .iter()
                .find(|(a, _)| *a == cand)
                .map_or(cand, |(_, name)| *name)
        })
        .unwrap_or(TEST_ID)
}

/// Classify one header cell: the canonical name, or the error to raise.
fn classify_header(raw: &str) -> Result<&'static str, (MeasuredErrorKind, String)> {
    let lower = raw.trim().to_lowercase();
    if let Some((name, _)) = COLUMNS.iter().find(|(name, _)| *name == lower) {
        return Ok(name);
    }
    let norm = normalise(raw);
    for (base, canonical) in UNIT_BASES {
        let unit = if norm == *base {
            Some("")
        } else {
            norm.strip_prefix(base)
                .and_then(|rest| rest.strip_prefix('_'))
                .filter(|rest| UNIT_WORDS.contains(rest))
        };
        let Some(unit) = unit else { continue };
        if norm == *canonical {
            // Right name, other spelling (e.g. `Confining (MPa)`): not a unit problem.
            break;
        }
        let is_strain = canonical.contains("strain");
        let what = if unit.is_empty() {
            "no unit in the column name".to_string()
        } else {
            format!("the column name says `{unit}`")
        };
        let hint = if is_strain {
            "give strain as a fraction (1.2 % -> 0.012), with no unit in the name".to_string()
        } else if *canonical == POISSON {
            "Poisson's ratio is dimensionless (0.25, not 25 %)".to_string()
        } else if *canonical == YOUNGS {
            "moduli in GPa (MPa / 1000)".to_string()
        } else {
            "stresses in MPa (kPa / 1000, psi x 0.006895)".to_string()
        };
        let kind = MeasuredErrorKind::UnsupportedUnit;
        let use_what = if is_strain {
            format!("`{canonical}` / strain as a fraction")
        } else {
            format!("`{canonical}`")
        };
        return Err((
            kind,
            format!(
                "mixed/unsupported units: use {use_what} ({what}; {hint}). rockdem reads MPa, GPa \
                 and strains as fractions only and does not convert units"
            ),
        ));
    }
    Err((
        MeasuredErrorKind::UnknownColumn,
        format!(
            "unknown column `{}`; did you mean `{}`? Known columns: {}",
            raw.trim(),
            closest_column(raw),
            COLUMNS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    ))
}

// ------------------------------------------------------------------------------ tables

/// A CSV file split into its header and data rows, with physical line numbers.
struct Table {
    file: PathBuf,
    kind: FileKind,
    header_line: usize,
    /// Canonical name of each column, in file order.
    columns: Vec<&'static str>,
    /// (line, cells) of each data row.
    rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| *c == name)
    }

    fn err(
        &self,
        kind: MeasuredErrorKind,
        line: usize,
        column: Option<&str>,
        message: String,
    ) -> MeasuredError {
        MeasuredError {
            kind,
            file: self.file.clone(),
            line: Some(line),
            column: column.map(str::to_string),
            message,
            source: None,
        }
    }

    /// Number in column `name` of a row: None when the column is absent or the cell empty.
    fn number(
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
    fn required(&self, line: usize, cells: &[String], name: &str) -> Result<f64, MeasuredError> {
        self.number(line, cells, name)?.ok_or_else(|| {
            self.err(
                MeasuredErrorKind::EmptyCell,
                line,
                Some(name),
                format!("empty cell in required column `{name}`"),
            )
        })
    }

    fn text(&self, cells: &[String], name: &str) -> Option<String> {
        self.index(name)
            .map(|i| cells[i].trim().to_string())
            .filter(|s| !s.is_empty())
    }

    /// A strain must be a fraction, |value| ≤ [`MAX_STRAIN`].
    fn check_strain(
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

    fn check_confining(&self, line: usize, value: f64) -> Result<(), MeasuredError> {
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
    fn check_deviatoric(&self, line: usize, value: f64) -> Result<(), MeasuredError> {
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
    fn warning(&self, line: usize, column: &str, message: String) -> String {
        self.err(MeasuredErrorKind::Implausible, line, Some(column), message)
            .to_string()
    }
}

/// Split one physical line into cells (CSV quoting honoured).
fn split_cells(line: &str) -> Vec<String> {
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

fn read_table(path: &Path) -> Result<Table, MeasuredError> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, "cannot read", e))?;
    let text = String::from_utf8(bytes).map_err(|e| {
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
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut lines = text
        .split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .filter(|(_, l)| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        });
    let err_at = |kind, line, column: Option<&str>, message: String| MeasuredError {
        kind,
        file: path.to_path_buf(),
        line: Some(line),
        column: column.map(str::to_string),
        message,
        source: None,
    };
    let Some((header_line, header)) = lines.next() else {
        let last = text.lines().count().max(1);
        return Err(err_at(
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
    let kind = if columns.contains(&AXIAL) {
        FileKind::Curves
    } else {
        FileKind::Summary
    };
    for name in &columns {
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
                MeasuredErrorKind::WrongFileKind,
                header_line,
                Some(name),
                message,
            ));
        }
    }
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
    Ok(Table {
        file: path.to_path_buf(),
        kind,
        header_line,
        columns,
        rows,
    })
}

/// A curve with the line of its first row, for messages.
struct CurveAt {
    curve: MeasuredCurve,
    first_line: usize,
    id_column: bool,
    /// Physical line of each point.
    lines: Vec<usize>,
}

impl CurveAt {
    fn last_line(&self) -> usize {
        self.lines.last().copied().unwrap_or(self.first_line)
    }

    /// `file:first–last`, for messages about the whole curve.
    fn span(&self) -> String {
        format!(
            "{}:{}-{}",
            self.curve.source.display(),
            self.first_line,
            self.last_line()
        )
    }
}

fn parse_curves(t: &Table, warnings: &mut Vec<String>) -> Result<Vec<CurveAt>, MeasuredError> {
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
        let point = MeasuredPoint {
            axial_strain: axial,
            deviatoric_stress_mpa: q,
            lateral_strain: lateral,
            volumetric_strain: volumetric,
            cracks,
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
                if axial <= last {
                    return Err(t.err(
                        MeasuredErrorKind::NotIncreasing,
                        line,
                        Some(AXIAL),
                        format!(
                            "{axial} is not larger than {last} on line {prev_line} (test \
                             `{test_id}`): axial_strain must be strictly increasing within a \
                             test (drop repeated points and unload/reload loops; strain is \
                             compression positive)"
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
        let n = c.curve.points.len();
        if n < 3 {
            return Err(t.err(
                MeasuredErrorKind::TooFewPoints,
                c.first_line,
                Some(AXIAL),
                format!(
                    "test `{}` (starting here) has {n} point{}; a curve needs at least 3",
                    c.curve.test_id,
                    if n == 1 { "" } else { "s" }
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

fn parse_summary(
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

// ------------------------------------------------------------------------------ plausibility

mod plausibility;
use plausibility::*;

// ------------------------------------------------------------------------------ sets

/// Accumulates files of one `MEASURED` argument, checking cross-file consistency.
#[derive(Default)]
struct Collector {
    curves: Vec<CurveAt>,
    summary: Vec<(PathBuf, usize, MeasuredSummary)>,
    sources: Vec<PathBuf>,
    warnings: Vec<String>,
}

impl Collector {
    /// Read one CSV; `expect` = the kind the manifest says it is (manifest path, line, key).
    fn add_csv(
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

    fn finish(mut self, name: String) -> Result<Measurements, MeasuredError> {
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
    fn check_pairs(&self, warnings: &mut Vec<String>) -> Result<(), MeasuredError> {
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

fn read_dir_set(dir: &Path) -> Result<Measurements, MeasuredError> {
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

fn read_manifest_set(manifest_path: &Path) -> Result<Measurements, MeasuredError> {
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

// ------------------------------------------------------------------------------ helpers

fn io_error(path: &Path, what: &str, e: std::io::Error) -> MeasuredError {
    MeasuredError {
        kind: MeasuredErrorKind::Io,
        file: path.to_path_buf(),
        line: None,
        column: None,
        message: format!("{what}: {e}"),
        source: Some(e),
    }
}

fn has_extension(path: &Path, ext: &str) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

fn dir_name(dir: &Path) -> String {
    let canon = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    canon
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string())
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

    #[test]
    fn window_points_bracket_the_40_60_window() {
        let p = |e: f64, q: f64| MeasuredPoint {
            axial_strain: e,
            deviatoric_stress_mpa: q,
            lateral_strain: None,
            volumetric_strain: None,
            cracks: None,
        };
        // No point inside 4.8–7.2: the segment 1–2 carries the chord.
        let coarse = [p(0.0, 0.0), p(0.001, 2.0), p(0.003, 10.0), p(0.004, 12.0)];
        assert_eq!(window_points(&coarse, 3), (1, 2));
        let fine: Vec<MeasuredPoint> = (0..=10).map(|k| p(k as f64, k as f64)).collect();
        assert_eq!(window_points(&fine, 10), (4, 6));
    }
}

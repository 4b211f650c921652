//! The data types of measurements (points, curves, summary rows, the set read from one
//! `MEASURED` argument, the manifest) and the error that names file, line and column.

use super::*;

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
    /// Cumulative count of the cracks that opened in tension (a part of `cracks`).
    pub tensile_cracks: Option<f64>,
}

/// One measured test: a stress–strain curve at one confining stress.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasuredCurve {
    /// Test name (`test_id` column, or the file stem).
    pub test_id: String,
    /// Confining stress σ3, MPa.
    pub confining_mpa: f64,
    /// Points in file order, without the unload–reload loops: axial strain strictly increasing
    /// (the envelope of [`crate::lab::cycles`]).
    pub points: Vec<MeasuredPoint>,
    /// Unload–reload loops, in order (indices into the curve as written).
    pub loops: Vec<crate::lab::cycles::UnloadLoop>,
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

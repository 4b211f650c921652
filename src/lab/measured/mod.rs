//! Laboratory measurements of triaxial / UCS tests: the input format and its reader.
//!
//! | module | what it holds |
//! |---|---|
//! | `types` | the data types ([`Measurements`], [`MeasuredCurve`], ...) and [`MeasuredError`] |
//! | `format` | the columns, their units and aliases; header classification |
//! | `table` | a CSV file split into checked header and rows |
//! | `curves`, `summary` | curves and summary rows read from a table; derived summaries |
//! | `manifest` | a `MEASURED` argument: one CSV, a directory or a `measured.toml` manifest |
//! | `plausibility` | the plausibility checks below |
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
//! | `axial_strain`          | yes      | –         | axial strain, increasing within a test³          |
//! | `deviatoric_stress_mpa` | yes      | MPa       | deviatoric stress q = σ1 − σ3                    |
//! | `lateral_strain`        | no       | –         | lateral strain (negative when the specimen bulges) |
//! | `volumetric_strain`     | no       | –         | volumetric strain ε_a + 2ε_l                     |
//! | `cracks`                | no       | count     | cumulative crack / acoustic-emission count, ≥ 0  |
//! | `tensile_cracks`        | no²      | count     | the part of `cracks` that opened in tension, 0 ≤ it ≤ `cracks` |
//!
//! ¹ Without a `test_id` column the whole file is one test whose id is the file stem.
//! ² Only beside `cracks`. Where both are given at the measured peak, the misfit compares the
//! tensile fraction of the cracks there ([`crate::fit::misfit`]).
//! ³ It may fall only in an unload–reload loop, where q falls with it ([`crate::lab::cycles`]):
//! the loop's unloading modulus is kept ([`MeasuredCurve::loops`]) and the points up to where
//! the strain again exceeds the reversal are left out of the curve (its envelope). Repeated
//! strains are rejected.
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
//! Computed by [`crate::lab::curve::MEASURED_TANGENT50`] (the definitions are in
//! [`crate::lab::curve`]). Peak = the largest deviatoric stress and the axial strain at it (as
//! written, not shifted to the first point; the first of equal maxima). Young's modulus = tangent
//! at 50 % of peak (ISRM): least-squares slope of q
//! against ε_a over the points of the rising branch (up to the peak) with 40 % ≤ q/q_peak ≤ 60 %,
//! in GPa; if fewer than two points fall in that window, the chord between the first crossings of
//! 40 % and 60 % (linear interpolation between points). Poisson's ratio ν = −Δε_l/Δε_a over the
//! same window (same fallback), only when `lateral_strain` is given there.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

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

mod curves;
mod format;
mod manifest;
mod plausibility;
mod summary;
mod table;
mod types;

use curves::*;
use format::*;
use manifest::*;
use plausibility::*;
use summary::*;
use table::*;
pub use types::{
    Manifest, MeasuredCurve, MeasuredError, MeasuredErrorKind, MeasuredPoint, MeasuredSummary,
    Measurements,
};

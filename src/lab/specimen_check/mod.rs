//! Plausibility checks of a sphere packing before a simulation uses it.
//!
//! A sphere file that parses (see [`crate::lab::specimen::read_csv_with_lines`]) can still be unusable:
//! duplicated rows, positions written in millimetres next to radii in metres, an unrelaxed packing
//! whose spheres interpenetrate, or a cloud of spheres that touch nothing. [`check_spheres`] looks
//! for these and returns one [`SpecimenFinding`] per problem; each finding names the 1-based line of
//! the CSV file (when the lines are known, otherwise `sphere k`, the k-th sphere of the set counting
//! from 1), says what is wrong and how to fix it. [`validate_spheres`] turns the errors into one
//! [`Error::Specimen`] and hands back the warnings.
//!
//! # Criteria
//! Lengths are in metres. R is a sphere radius, d the distance of two centres, δ = Rᵢ + Rⱼ − d the
//! overlap of a pair and g the bond gap passed by the caller (`bond_gap_m`, the gap of
//! [`crate::lab::genesis::SpecimenConfig::bond_gap_mm`]).
//!
//! | check | threshold | severity |
//! |---|---|---|
//! | particle count | N < [`MIN_PARTICLES`] = 50 | error |
//! | near-duplicate pair | d < [`DUPLICATE_FRACTION`] · min(Rᵢ, Rⱼ) = 5 % | error (both lines) |
//! | deep overlap | δ > [`MAX_OVERLAP_FRACTION`] · min(Rᵢ, Rⱼ) = 25 % | error (both lines) |
//! | isolated sphere | no other sphere with d ≤ Rᵢ + Rⱼ + g | warning if ≤ [`MAX_ISOLATED_FRACTION`] = 10 % of N, else error |
//! | units of the positions | largest bounding-box side / mean R > [`MAX_EXTENT_OVER_MEAN_RADIUS`] = 2000 | error |
//! | units of the radii | R < [`MIN_RADIUS_M`] = 1 µm | error |
//! | polydispersity | R_max / R_min > [`MAX_RADIUS_RATIO`] = 50 | warning |
//! | bad values | non-finite coordinate or radius, R ≤ 0 | error (such spheres skip the other checks) |
//!
//! Why these thresholds:
//! * **50 particles.** A cylinder of height 2D and porosity 0.4 holds N ≈ 0.225 (D/R)³ spheres of
//!   radius R; N = 50 is D ≈ 6R, i.e. 3 particle diameters across the specimen, the least
//!   [`crate::lab::genesis`] accepts (its size rule: scaled diameter ≥ 3 largest particle diameters). With
//!   fewer, a triaxial or UCS test measures a handful of contacts, not a material: the stress on the
//!   platens and the strain of the sleeve are dominated by single particles. (A monodisperse packing
//!   right at that size rule can end just below 50 after floater removal: HPM with
//!   `hpm_radius_mm = 1.6` at scale 0.4 gives 49 spheres.)
//! * **5 % near-duplicate.** Two centres this close are the same particle written twice (a merge
//!   or an export that repeats rows); no packing procedure places spheres 95 % into each other. It is
//!   reported on its own, not also as a deep overlap.
//! * **25 % deep overlap.** Measured largest δ / min(R) over all pairs of packings made by rockdem's
//!   genesis (default material, E* = 1 GPa; σ₀ = `locked_in_stress_mpa`):
//!
//!   | packing | spheres | σ₀ | largest δ / min(R) | mean over contacts |
//!   |---|---|---|---|---|
//!   | GPM, scale 0.5, default config | 907 | 0.1 MPa | 0.30 % | 0.04 % |
//!   | GPM, scale 0.4 | 460 | 0.1 MPa | 0.25 % | |
//!   | HPM, scale 0.4 | 528 | 0.1 MPa | 0.11 % | |
//!   | HPM, `hpm_radius_mm` = 1.6, scale 0.4 | 49 | 0.1 MPa | 0.10 % | |
//!   | GPM, scale 0.4 | 467 | 1 MPa | 2.6 % | |
//!   | GPM, full size (25 mm × 50 mm) | 7369 | 1 MPa | 4.9 % | |
//!   | GPM, scale 0.4 | 471 | 10 MPa | 15.3 % | 2.8 % |
//!   | HPM, scale 0.4 | 533 | 10 MPa | 8.0 % | |
//!   | GPM, full size (25 mm × 50 mm) | 7402 | 10 MPa | 22.5 % | 2.5 % |
//!   | `benches/data/gpm-9551.csv` | 9551 | | 0 (no pair overlaps) | |
//!
//!   σ₀ = 10 MPa is 1 % of E*, the largest locked-in stress genesis accepts. Overlaps grow with
//!   σ₀ / E*, and their largest values sit on small spheres squeezed between large ones (hence the
//!   normalisation by the smaller radius). At the default σ₀ the limit is 80× above the largest
//!   overlap; at the largest accepted σ₀ the tail of the overlap distribution (9 of the 24 949
//!   contacts of the full-size GPM above 15 %, one above 20 %) comes within 1.1× of it, and it grows
//!   with the number of contacts, so a larger specimen locked in at 1 % of E* may cross it: lock in
//!   at a lower σ₀ (at 0.1 % of E* the largest overlap stays below 5 %). The limit cannot be raised
//!   without letting through what it is for: an overlap of 30 % of the smaller radius or more is an
//!   unrelaxed packing (spheres grown or placed without letting them rearrange), radii that do not
//!   belong to these positions (scaled by different factors, a diameter column read as radius), or
//!   two particles merged into a clump, and the contact law, linear in δ, would start with forces
//!   of the order of E*·R² per contact.
//! * **Isolated spheres, 10 %.** With the bond gap g, a sphere with no neighbour within g carries no
//!   bond: it is a loose grain rattling in a pore. Genesis removes such floaters (it keeps only
//!   spheres with at least `min_contacts_floater` = 3 bonds, unless `remove_floaters = false`), so
//!   its packings have none (0 in each genesis packing of the table above); the pore
//!   "rattlers" of a jammed packing made elsewhere are typically a few per cent (genesis removes
//!   1.5 % of a full-size GPM, ~5 % at scale 0.4, counting spheres with fewer than 3 bonds). Up to
//!   10 % is therefore a warning listing the lines (delete them or raise the gap):
//!   `benches/data/gpm-9551.csv` has 21 (0.2 %) at g = 0.0375 mm, the genesis default. More means
//!   the file is not a dense packing at all, or its positions and radii are in different units.
//! * **Extent / mean radius 2000.** A cylinder of height 2D with 2000 mean radii along its height has
//!   D = 1000 R and N ≈ 0.225·1000³ ≈ 2·10⁸ spheres, far beyond any simulation; rockdem's
//!   specimens measure 11–70 mean radii (11.3 for the coarse 49-sphere HPM, 31.6 for GPM at scale
//!   0.5, 64.0 at full size, 70.4 for `benches/data/gpm-9551.csv`). Positions written in
//!   millimetres next to radii in metres multiply the ratio by 1000 (70 → 70 000), in centimetres
//!   by 100: both land far above 2000, a real packing far below.
//! * **Radius 1 µm.** Bonded-particle rock models use grains of tens of micrometres and more
//!   (rockdem's default PSD: 0.5–1.18 mm); a 25 mm × 50 mm specimen of 1 µm grains would hold
//!   ~10¹² of them. A radius below 1 µm is a unit mistake, typically millimetres converted to metres
//!   twice. The reader already rejects radii above 0.1 m.
//! * **Radius ratio 50, warning.** PFC practice uses R_max/R_min ≈ 1.66, rockdem's default PSD
//!   2.36. The stable time step scales with the smallest radius and the neighbour search with the
//!   largest, so a wide ratio costs run time; and above ~6.5 the small spheres pass through the
//!   pore throats of the large ones. At 50 the file is more likely a mix of units or of unrelated
//!   packings, yet genuine multi-scale packings exist, so it is only a warning.
//!
//! # Neighbour search
//! Pairs are found in O(N) with a cell list (`HashMap<(i64, i64, i64), Vec<usize>>`, cells of edge
//! 2·R_cap + g, R_cap = the largest radius) and each pair is examined once, by its larger sphere:
//! a sphere of radius R looks at the cells within 2R + g, i.e. the 27 cells around it. When the
//! largest radius exceeds 4× the median, R_cap is 4× the median instead, so that a few large
//! spheres do not put the whole packing into a handful of cells: those larger spheres scan the
//! cells within their own reach 2R + g. The result does not depend on the search (the same pairs,
//! sorted), and findings are sorted by line. At most [`MAX_LISTED_PAIRS`] pairs of each kind are
//! listed (those with the lowest lines), followed by one finding counting the others.
//!
//! # Files
//! | module | what it holds |
//! |---|---|
//! | `checks` | the checks of the table above, one function each, and the sorted findings |
//! | `pairs` | the cell-list search of close pairs |
//! | `labels` | names of spheres in findings (file lines) and the capped lists of pairs |

mod checks;
mod labels;
mod pairs;
#[cfg(test)]
mod tests;

use crate::error::{Error, Result};
use crate::lab::specimen::Spheres;
use checks::{Findings, Packing};
use labels::{Labels, MAX_QUOTED};

/// Fewest spheres a specimen may have (3 particle diameters across an H = 2D cylinder).
pub const MIN_PARTICLES: usize = 50;
/// Two centres closer than this fraction of the smaller radius are a duplicated sphere.
pub const DUPLICATE_FRACTION: f64 = 0.05;
/// Largest overlap δ = Rᵢ + Rⱼ − d allowed, as a fraction of the smaller radius (genesis: ≤ 0.3 %
/// at its default σ₀, up to 22.5 % at the largest σ₀ it accepts).
pub const MAX_OVERLAP_FRACTION: f64 = 0.25;
/// Largest fraction of isolated spheres (no neighbour within the bond gap) that is only a warning.
pub const MAX_ISOLATED_FRACTION: f64 = 0.10;
/// Largest bounding-box side over the mean radius of a plausible packing.
pub const MAX_EXTENT_OVER_MEAN_RADIUS: f64 = 2000.0;
/// Smallest plausible radius, in metres.
pub const MIN_RADIUS_M: f64 = 1e-6;
/// Largest radius ratio R_max / R_min before a warning.
pub const MAX_RADIUS_RATIO: f64 = 50.0;
/// Pairs of each kind (near-duplicates, deep overlaps) listed one by one; the rest are counted.
pub const MAX_LISTED_PAIRS: usize = 100;
/// How serious a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Severity {
    /// The packing cannot be used as it is.
    Error,
    /// Worth a look; the packing can still be used.
    Warning,
}

/// One problem found in a packing.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecimenFinding {
    /// Error or warning.
    pub severity: Severity,
    /// What is wrong, where (file lines), and how to fix it.
    pub message: String,
}

impl SpecimenFinding {
    /// True for [`Severity::Error`].
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}
/// Check the packing `s` for plausibility (see the module documentation for the criteria).
///
/// `lines` gives the 1-based file line of each sphere (as returned by
/// [`crate::lab::specimen::read_csv_with_lines`]); without it (or if its length is not that of `s`)
/// findings name spheres by their 1-based position in `s`. `bond_gap_m` (metres) is the bond
/// installation gap used for the isolated-sphere check (negative or non-finite values count as 0).
/// Findings come sorted by the first line they name; those about the whole packing come first.
pub fn check_spheres(s: &Spheres, lines: Option<&[u64]>, bond_gap_m: f64) -> Vec<SpecimenFinding> {
    let n = s.positions.len().min(s.radii.len());
    let lines = lines.filter(|l| l.len() == n);
    let lab = Labels(lines);
    let gap = if bond_gap_m.is_finite() && bond_gap_m > 0.0 {
        bond_gap_m
    } else {
        0.0
    };
    let mut out = Findings::default();
    checks::particle_count(n, &mut out);
    let idx = checks::finite_values(s, n, &lab, &mut out);
    if !idx.is_empty() {
        let p = Packing {
            s,
            lab: &lab,
            n,
            idx: &idx,
            gap,
        };
        checks::radius_units(&p, &mut out);
        checks::position_units(&p, &mut out);
        checks::polydispersity(&p, &mut out);
        let has_neighbour = checks::close_pairs(&p, &mut out);
        checks::isolated(&p, &has_neighbour, &mut out);
    }
    out.into_sorted()
}

/// Check the packing read from `path` (see [`check_spheres`]). Returns the warnings' messages if it
/// has no error; otherwise [`Error::Specimen`] for `path` quoting the first error findings (at most
/// 10, then "and N more").
pub fn validate_spheres(
    s: &Spheres,
    lines: Option<&[u64]>,
    bond_gap_m: f64,
    path: &str,
) -> Result<Vec<String>> {
    let findings = check_spheres(s, lines, bond_gap_m);
    let (errors, warnings): (Vec<_>, Vec<_>) = findings.into_iter().partition(|f| f.is_error());
    if errors.is_empty() {
        return Ok(warnings.into_iter().map(|f| f.message).collect());
    }
    let mut message = format!(
        "{} problem(s) make it unusable as a specimen:",
        errors.len()
    );
    for f in errors.iter().take(MAX_QUOTED) {
        message.push_str("\n  - ");
        message.push_str(&f.message);
    }
    if errors.len() > MAX_QUOTED {
        message.push_str(&format!("\n  and {} more", errors.len() - MAX_QUOTED));
    }
    Err(Error::Specimen {
        path: path.to_string(),
        message,
    })
}

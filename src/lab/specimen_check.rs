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

use crate::engine::V3;
use crate::error::{Error, Result};
use crate::lab::specimen::Spheres;
use std::collections::{BinaryHeap, HashMap};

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
/// Lines quoted in a finding that lists spheres (isolated, too small), and error findings quoted
/// by [`validate_spheres`].
const MAX_QUOTED: usize = 10;
/// Largest radius over the median radius for which the cell edge follows the largest radius.
const CELL_RADIUS_OVER_MEDIAN: f64 = 4.0;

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

/// Where sphere `i` is: its file line, or its 1-based position in the set.
struct Labels<'a>(Option<&'a [u64]>);

impl Labels<'_> {
    fn key(&self, i: usize) -> u64 {
        self.0.map_or(i as u64 + 1, |l| l[i])
    }

    fn one(&self, i: usize) -> String {
        match self.0 {
            Some(l) => format!("line {}", l[i]),
            None => format!("sphere {}", i + 1),
        }
    }

    fn pair(&self, i: usize, j: usize) -> String {
        let (a, b) = (self.key(i), self.key(j));
        let (a, b) = (a.min(b), a.max(b));
        match self.0 {
            Some(_) => format!("lines {a} and {b}"),
            None => format!("spheres {a} and {b}"),
        }
    }

    /// "lines 3, 7 and 9" of the spheres `idx` (sorted by key), at most `MAX_QUOTED` quoted.
    fn list(&self, idx: &[usize]) -> String {
        let mut keys: Vec<u64> = idx.iter().map(|&i| self.key(i)).collect();
        keys.sort_unstable();
        let word = match (self.0.is_some(), keys.len() == 1) {
            (true, true) => "line",
            (true, false) => "lines",
            (false, true) => "sphere",
            (false, false) => "spheres",
        };
        let shown: Vec<String> = keys
            .iter()
            .take(MAX_QUOTED)
            .map(|k| k.to_string())
            .collect();
        let rest = keys.len().saturating_sub(MAX_QUOTED);
        let body = if rest > 0 {
            format!("{} and {rest} more", shown.join(", "))
        } else if shown.len() > 1 {
            let (last, first) = shown.split_last().expect("two or more");
            format!("{} and {last}", first.join(", "))
        } else {
            shown.join("")
        };
        format!("{word} {body}")
    }
}

/// The `cap` smallest items pushed, and how many were pushed.
struct Lowest<T: Ord> {
    heap: BinaryHeap<T>,
    cap: usize,
    total: usize,
}

impl<T: Ord> Lowest<T> {
    fn new(cap: usize) -> Self {
        Self {
            heap: BinaryHeap::new(),
            cap,
            total: 0,
        }
    }

    fn push(&mut self, x: T) {
        self.total += 1;
        if self.heap.len() < self.cap {
            self.heap.push(x);
        } else if self.heap.peek().is_some_and(|top| x < *top) {
            self.heap.pop();
            self.heap.push(x);
        }
    }

    fn into_sorted(self) -> (Vec<T>, usize) {
        let total = self.total;
        (self.heap.into_sorted_vec(), total)
    }
}

/// Calls `visit(i, j, d)` once for every pair i ≠ j of the spheres `idx` with centre distance
/// d ≤ Rᵢ + Rⱼ + `gap` (i is the larger sphere of the pair, the lower index on equal radii).
/// All of `idx` must have finite centres and positive finite radii.
fn for_each_close_pair(
    pos: &[V3],
    rad: &[f64],
    idx: &[usize],
    gap: f64,
    mut visit: impl FnMut(usize, usize, f64),
) {
    if idx.len() < 2 {
        return;
    }
    let r_max = idx.iter().map(|&i| rad[i]).fold(0.0, f64::max);
    let mut sorted: Vec<f64> = idx.iter().map(|&i| rad[i]).collect();
    let mid = sorted.len() / 2;
    let (_, &mut median, _) = sorted.select_nth_unstable_by(mid, f64::total_cmp);
    let r_cap = r_max.min(CELL_RADIUS_OVER_MEDIAN * median);
    let h = 2.0 * r_cap + gap;
    let lo = idx
        .iter()
        .fold(V3::repeat(f64::INFINITY), |a, &i| a.inf(&pos[i]));
    let cell_of = |p: &V3| -> (i64, i64, i64) {
        let c = (p - lo) / h;
        (
            c[0].floor() as i64,
            c[1].floor() as i64,
            c[2].floor() as i64,
        )
    };
    let mut cells: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    for &i in idx {
        cells.entry(cell_of(&pos[i])).or_default().push(i);
    }
    let mut test = |i: usize, j: usize| {
        let owned = rad[j] < rad[i] || (rad[j] == rad[i] && j > i);
        if owned {
            let d = (pos[j] - pos[i]).norm();
            if d <= rad[i] + rad[j] + gap {
                visit(i, j, d);
            }
        }
    };
    for &i in idx {
        let reach = 2.0 * rad[i] + gap;
        let k = ((reach / h).ceil() as i64).max(1);
        let c = cell_of(&pos[i]);
        let span = 2 * k as u128 + 1;
        if span * span * span > cells.len() as u128 {
            // A sphere much larger than the cells: scan the occupied cells instead of its box.
            for (cc, members) in &cells {
                let near =
                    (cc.0 - c.0).abs() <= k && (cc.1 - c.1).abs() <= k && (cc.2 - c.2).abs() <= k;
                if near {
                    for &j in members {
                        test(i, j);
                    }
                }
            }
        } else {
            for dz in -k..=k {
                for dy in -k..=k {
                    for dx in -k..=k {
                        let key = (
                            c.0.saturating_add(dx),
                            c.1.saturating_add(dy),
                            c.2.saturating_add(dz),
                        );
                        if let Some(members) = cells.get(&key) {
                            for &j in members {
                                test(i, j);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Format a length in metres with 3 significant digits.
fn len_m(x: f64) -> String {
    format!("{x:.3e} m")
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
    // (sort key, finding); key 0 = about the whole packing.
    let mut out: Vec<(u64, u64, SpecimenFinding)> = Vec::new();
    let mut push = |k1: u64, k2: u64, severity: Severity, message: String| {
        out.push((k1, k2, SpecimenFinding { severity, message }));
    };

    if n < MIN_PARTICLES {
        push(
            0,
            0,
            Severity::Error,
            format!(
                "only {n} sphere(s); a triaxial or UCS cylinder needs at least {MIN_PARTICLES} (about 3 \
                 particle diameters across its diameter), or single particles dominate the measured \
                 stresses and strains. Use a larger specimen or smaller particles (genesis: raise scale \
                 or diameter_mm, or lower the psd radii or hpm_radius_mm)"
            ),
        );
    }

    let finite = |i: usize| {
        s.positions[i].iter().all(|c| c.is_finite()) && s.radii[i].is_finite() && s.radii[i] > 0.0
    };
    let bad: Vec<usize> = (0..n).filter(|&i| !finite(i)).collect();
    for &i in &bad {
        push(
            lab.key(i),
            0,
            Severity::Error,
            format!(
                "{}: centre ({}, {}, {}) or radius {} is not a finite number (radius must be > 0); \
                 correct or delete the sphere",
                lab.one(i),
                s.positions[i][0],
                s.positions[i][1],
                s.positions[i][2],
                s.radii[i]
            ),
        );
    }
    let idx: Vec<usize> = (0..n).filter(|&i| finite(i)).collect();

    if !idx.is_empty() {
        // Units: radii.
        let tiny: Vec<usize> = idx
            .iter()
            .copied()
            .filter(|&i| s.radii[i] < MIN_RADIUS_M)
            .collect();
        if !tiny.is_empty() {
            let first = tiny
                .iter()
                .copied()
                .min_by_key(|&i| lab.key(i))
                .expect("non-empty");
            push(
                lab.key(first),
                0,
                Severity::Error,
                format!(
                    "{} of {n} radii are below {} ({}; {} has {}): micrometre grains, not rock; the \
                     file must be in metres (a 0.75 mm grain is 7.5e-4); if the values were converted \
                     from millimetres twice, multiply the radii by 1000",
                    tiny.len(),
                    len_m(MIN_RADIUS_M),
                    lab.list(&tiny),
                    lab.one(first),
                    len_m(s.radii[first])
                ),
            );
        }
        // Units: positions against radii.
        let mut lo = V3::repeat(f64::INFINITY);
        let mut hi = V3::repeat(f64::NEG_INFINITY);
        for &i in &idx {
            lo = lo.inf(&s.positions[i].add_scalar(-s.radii[i]));
            hi = hi.sup(&s.positions[i].add_scalar(s.radii[i]));
        }
        let extent = (hi - lo).max();
        let mean_r = idx.iter().map(|&i| s.radii[i]).sum::<f64>() / idx.len() as f64;
        let ratio = extent / mean_r;
        if ratio > MAX_EXTENT_OVER_MEAN_RADIUS {
            push(
                0,
                1,
                Severity::Error,
                format!(
                    "the packing spans {} but its mean radius is {}: {ratio:.0} mean radii (a real \
                     specimen spans tens, the limit is {MAX_EXTENT_OVER_MEAN_RADIUS:.0}). The positions \
                     look like mm while the radii are in m; write x, y, z and radius all in metres",
                    len_m(extent),
                    len_m(mean_r)
                ),
            );
        }
        // Polydispersity.
        let imin = idx
            .iter()
            .copied()
            .min_by(|&a, &b| {
                s.radii[a]
                    .total_cmp(&s.radii[b])
                    .then(lab.key(a).cmp(&lab.key(b)))
            })
            .expect("non-empty");
        let imax = idx
            .iter()
            .copied()
            .max_by(|&a, &b| {
                s.radii[a]
                    .total_cmp(&s.radii[b])
                    .then(lab.key(b).cmp(&lab.key(a)))
            })
            .expect("non-empty");
        let rr = s.radii[imax] / s.radii[imin];
        if rr > MAX_RADIUS_RATIO {
            push(
                0,
                2,
                Severity::Warning,
                format!(
                    "radius ratio {rr:.0} (smallest {} at {}, largest {} at {}) exceeds \
                     {MAX_RADIUS_RATIO:.0}: rock packings use 1.5–3; the smallest sphere sets the time \
                     step and small spheres fall through the pores of large ones. Check that all radii \
                     are in metres and belong to one packing",
                    len_m(s.radii[imin]),
                    lab.one(imin),
                    len_m(s.radii[imax]),
                    lab.one(imax)
                ),
            );
        }

        // Pairs.
        type PairKey = (u64, u64, usize, usize);
        let pair_key = |i: usize, j: usize| -> PairKey {
            let (a, b) = if lab.key(i) <= lab.key(j) {
                (i, j)
            } else {
                (j, i)
            };
            (lab.key(a), lab.key(b), a, b)
        };
        let mut dups: Lowest<PairKey> = Lowest::new(MAX_LISTED_PAIRS);
        let mut deep: Lowest<PairKey> = Lowest::new(MAX_LISTED_PAIRS);
        let mut has_neighbour = vec![false; n];
        for_each_close_pair(&s.positions, &s.radii, &idx, gap, |i, j, d| {
            has_neighbour[i] = true;
            has_neighbour[j] = true;
            let rmin = s.radii[i].min(s.radii[j]);
            if d < DUPLICATE_FRACTION * rmin {
                dups.push(pair_key(i, j));
            } else if s.radii[i] + s.radii[j] - d > MAX_OVERLAP_FRACTION * rmin {
                deep.push(pair_key(i, j));
            }
        });
        let (listed, total) = dups.into_sorted();
        for &(k1, k2, i, j) in &listed {
            let d = (s.positions[j] - s.positions[i]).norm();
            push(
                k1,
                k2,
                Severity::Error,
                format!(
                    "{}: centres {} apart ({:.2} % of the smaller radius {}; limit {:.0} %): the same \
                     sphere written twice; delete one of the two lines",
                    lab.pair(i, j),
                    len_m(d),
                    100.0 * d / s.radii[i].min(s.radii[j]),
                    len_m(s.radii[i].min(s.radii[j])),
                    100.0 * DUPLICATE_FRACTION
                ),
            );
        }
        if total > listed.len() {
            push(
                u64::MAX,
                0,
                Severity::Error,
                format!(
                    "and {} more near-duplicate pairs not listed (centres closer than {:.0} % of the \
                     smaller radius); remove the repeated rows",
                    total - listed.len(),
                    100.0 * DUPLICATE_FRACTION
                ),
            );
        }
        let (listed, total) = deep.into_sorted();
        for &(k1, k2, i, j) in &listed {
            let d = (s.positions[j] - s.positions[i]).norm();
            let rmin = s.radii[i].min(s.radii[j]);
            let delta = s.radii[i] + s.radii[j] - d;
            push(
                k1,
                k2,
                Severity::Error,
                format!(
                    "{}: overlap {} = {:.1} % of the smaller radius {} (limit {:.0} %; rockdem's genesis \
                     leaves below 0.5 % at its default locked-in stress): the packing is not relaxed or \
                     the radii do not match the positions; relax the packing (or shrink the radii) until \
                     the spheres only touch",
                    lab.pair(i, j),
                    len_m(delta),
                    100.0 * delta / rmin,
                    len_m(rmin),
                    100.0 * MAX_OVERLAP_FRACTION
                ),
            );
        }
        if total > listed.len() {
            push(
                u64::MAX,
                1,
                Severity::Error,
                format!(
                    "and {} more deeply overlapping pairs not listed (overlap above {:.0} % of the \
                     smaller radius); relax the packing",
                    total - listed.len(),
                    100.0 * MAX_OVERLAP_FRACTION
                ),
            );
        }

        // Isolated spheres.
        let isolated: Vec<usize> = idx.iter().copied().filter(|&i| !has_neighbour[i]).collect();
        if !isolated.is_empty() {
            let frac = isolated.len() as f64 / idx.len() as f64;
            let first = isolated
                .iter()
                .map(|&i| lab.key(i))
                .min()
                .expect("non-empty");
            let what = format!(
                "{} of {} spheres ({:.1} %) have no other sphere within the bond gap {} ({})",
                isolated.len(),
                idx.len(),
                100.0 * frac,
                len_m(gap),
                lab.list(&isolated)
            );
            if frac <= MAX_ISOLATED_FRACTION {
                push(
                    first,
                    0,
                    Severity::Warning,
                    format!(
                        "{what}: they get no bond and rattle in the pores; delete them or raise \
                         bond_gap_mm"
                    ),
                );
            } else {
                push(
                    first,
                    0,
                    Severity::Error,
                    format!(
                        "{what}, more than {:.0} %: the file is not a dense packing, or its positions and \
                         radii are in different units; write a touching packing with x, y, z and radius \
                         in metres (or raise bond_gap_mm if the packing was made with a larger gap)",
                        100.0 * MAX_ISOLATED_FRACTION
                    ),
                );
            }
        }
    }

    out.sort_by_key(|(k1, k2, _)| (*k1, *k2));
    out.into_iter().map(|(_, _, f)| f).collect()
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Radius of the synthetic spheres and the default genesis bond gap, in metres.
    const R: f64 = 0.5e-3;
    const GAP: f64 = 3.75e-5;

    /// nx·ny·nz spheres of radius `r` on a cubic lattice of spacing `a`, x fastest.
    fn lattice(nx: usize, ny: usize, nz: usize, a: f64, r: f64) -> Spheres {
        let mut s = Spheres::default();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    s.positions.push(V3::new(i as f64, j as f64, k as f64) * a);
                    s.radii.push(r);
                }
            }
        }
        s
    }

    /// 125 touching spheres of radius 0.5 mm.
    fn cube() -> Spheres {
        lattice(5, 5, 5, 2.0 * R, R)
    }

    /// File lines of a CSV with a header and no comments: sphere k on line k + 2.
    fn lines(s: &Spheres) -> Vec<u64> {
        (0..s.len() as u64).map(|k| k + 2).collect()
    }

    fn add(s: &mut Spheres, p: V3, r: f64) {
        s.positions.push(p);
        s.radii.push(r);
    }

    fn errors(f: &[SpecimenFinding]) -> Vec<&str> {
        f.iter()
            .filter(|f| f.is_error())
            .map(|f| f.message.as_str())
            .collect()
    }

    fn warnings(f: &[SpecimenFinding]) -> Vec<&str> {
        f.iter()
            .filter(|f| !f.is_error())
            .map(|f| f.message.as_str())
            .collect()
    }

    #[test]
    fn touching_cubic_lattice_has_no_findings() {
        let s = cube();
        let l = lines(&s);
        assert_eq!(check_spheres(&s, Some(&l), GAP), vec![]);
        assert_eq!(check_spheres(&s, None, 0.0), vec![]);
        assert_eq!(
            validate_spheres(&s, Some(&l), GAP, "c.csv").unwrap(),
            Vec::<String>::new()
        );
    }

    #[test]
    fn forty_nine_spheres_are_too_few_and_fifty_are_enough() {
        let s = lattice(7, 7, 1, 2.0 * R, R);
        let f = check_spheres(&s, Some(&lines(&s)), GAP);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!(f[0].is_error());
        assert!(
            f[0].message.contains("only 49 sphere(s)") && f[0].message.contains("at least 50"),
            "{}",
            f[0].message
        );
        let s = lattice(5, 5, 2, 2.0 * R, R);
        assert_eq!(check_spheres(&s, Some(&lines(&s)), GAP), vec![]);
    }

    #[test]
    fn two_spheres_1_nm_apart_are_a_duplicate_naming_both_lines() {
        let mut s = cube();
        let p = s.positions[6] + V3::new(1e-9, 0.0, 0.0);
        add(&mut s, p, R);
        // A comment line after the 60th sphere shifts the later ones by one line.
        let l: Vec<u64> = (0..s.len() as u64)
            .map(|k| if k < 60 { k + 2 } else { k + 3 })
            .collect();
        let f = check_spheres(&s, Some(&l), GAP);
        let e = errors(&f);
        assert_eq!(e.len(), 1, "only the duplicate, not also an overlap: {f:?}");
        assert!(
            e[0].starts_with("lines 8 and 128: centres 1.000e-9 m apart"),
            "{}",
            e[0]
        );
        assert!(e[0].contains("delete one of the two lines"), "{}", e[0]);
        assert!(warnings(&f).is_empty(), "{f:?}");
        // Without lines: positions in the set.
        let f = check_spheres(&s, None, GAP);
        assert!(errors(&f)[0].starts_with("spheres 7 and 126:"), "{f:?}");
    }

    #[test]
    fn overlap_of_30_percent_is_an_error_naming_both_lines() {
        let mut s = cube();
        s.positions[1][0] = 2.0 * R - 0.3 * R;
        let f = check_spheres(&s, Some(&lines(&s)), GAP);
        let e = errors(&f);
        assert_eq!(e.len(), 1, "{f:?}");
        assert!(
            e[0].starts_with("lines 2 and 3: overlap 1.500e-4 m = 30.0 %"),
            "{}",
            e[0]
        );
        assert!(e[0].contains("relax the packing"), "{}", e[0]);
    }

    #[test]
    fn overlaps_below_the_limit_pass_and_above_it_fail() {
        for (frac, flagged) in [(0.003, false), (0.153, false), (0.24, false), (0.26, true)] {
            let mut s = cube();
            // Sphere 7 (line 9) shrinks its distance to sphere 12 (line 14), its +y neighbour.
            s.positions[7][1] += frac * R;
            let f = check_spheres(&s, Some(&lines(&s)), GAP);
            assert_eq!(!f.is_empty(), flagged, "overlap {frac}: {f:?}");
            if flagged {
                assert!(f[0].message.starts_with("lines 9 and 14: overlap"), "{f:?}");
            }
        }
    }

    #[test]
    fn a_few_isolated_spheres_are_a_warning_listing_their_lines() {
        let mut s = cube();
        add(&mut s, V3::new(30.0 * R, 0.0, 0.0), R);
        add(&mut s, V3::new(0.0, 30.0 * R, 0.0), R);
        let l = lines(&s);
        let f = check_spheres(&s, Some(&l), GAP);
        assert!(errors(&f).is_empty(), "{f:?}");
        let w = warnings(&f);
        assert_eq!(w.len(), 1, "{f:?}");
        assert!(
            w[0].starts_with("2 of 127 spheres (1.6 %) have no other sphere within the bond gap 3.750e-5 m (lines 127 and 128)"),
            "{}",
            w[0]
        );
        assert!(
            w[0].contains("delete them or raise bond_gap_mm"),
            "{}",
            w[0]
        );
        let ok = validate_spheres(&s, Some(&l), GAP, "p.csv").unwrap();
        assert_eq!(ok, vec![w[0].to_string()]);
        // A sphere within the gap of its neighbour is not isolated.
        let mut s = cube();
        add(&mut s, V3::new(10.0 * R + 0.9 * GAP, 0.0, 0.0), R);
        assert_eq!(check_spheres(&s, None, GAP), vec![]);
    }

    #[test]
    fn mostly_isolated_spheres_are_an_error() {
        let s = lattice(5, 5, 5, 2.0 * R + 2.0 * GAP, R);
        let f = check_spheres(&s, Some(&lines(&s)), GAP);
        let e = errors(&f);
        assert_eq!(e.len(), 1, "{f:?}");
        assert!(
            e[0].starts_with(
                "125 of 125 spheres (100.0 %) have no other sphere within the bond gap 3.750e-5 m \
                 (lines 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 and 115 more), more than 10 %"
            ),
            "{}",
            e[0]
        );
        // The same lattice is a packing for a larger gap.
        assert_eq!(check_spheres(&s, None, 3.0 * GAP), vec![]);
    }

    #[test]
    fn positions_in_millimetres_with_radii_in_metres_are_an_error() {
        let mut s = cube();
        for p in &mut s.positions {
            *p *= 1000.0;
        }
        let f = check_spheres(&s, Some(&lines(&s)), GAP);
        let e = errors(&f);
        assert!(
            e[0].contains("8002 mean radii")
                && e[0].contains("look like mm while the radii are in m"),
            "{f:?}"
        );
        assert!(e.iter().any(|m| m.contains("125 of 125 spheres")), "{f:?}");
        // A long but real packing stays below the limit: 1000 spheres in a row, 2000 radii.
        let s = lattice(999, 1, 1, 2.0 * R, R);
        assert_eq!(check_spheres(&s, None, GAP), vec![]);
    }

    #[test]
    fn micrometre_radii_are_an_error_naming_the_lines() {
        let mut s = cube();
        for p in &mut s.positions {
            *p *= 1e-3;
        }
        for r in &mut s.radii {
            *r *= 1e-3;
        }
        let f = check_spheres(&s, Some(&lines(&s)), GAP * 1e-3);
        assert_eq!(f.len(), 1, "{f:?}");
        assert!(
            f[0].message.starts_with(
                "125 of 125 radii are below 1.000e-6 m (lines 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 and 115 \
                 more; line 2 has 5.000e-7 m)"
            ),
            "{}",
            f[0].message
        );
        assert!(
            f[0].message.contains("must be in metres"),
            "{}",
            f[0].message
        );
    }

    #[test]
    fn radius_ratio_above_50_is_a_warning() {
        let mut s = cube();
        let rs = R / 60.0;
        // Touching sphere 0 from outside the lattice.
        add(&mut s, V3::new(-(R + rs), 0.0, 0.0), rs);
        let f = check_spheres(&s, Some(&lines(&s)), GAP);
        assert!(errors(&f).is_empty(), "{f:?}");
        let w = warnings(&f);
        assert_eq!(w.len(), 1, "{f:?}");
        assert!(
            w[0].starts_with(
                "radius ratio 60 (smallest 8.333e-6 m at line 127, largest 5.000e-4 m at line 2)"
            ),
            "{}",
            w[0]
        );
        // Ratio 40: no warning.
        let mut s = cube();
        add(&mut s, V3::new(-(R + R / 40.0), 0.0, 0.0), R / 40.0);
        assert_eq!(check_spheres(&s, None, GAP), vec![]);
    }

    #[test]
    fn non_finite_values_are_errors_and_the_rest_is_still_checked() {
        let mut s = cube();
        s.radii[3] = f64::NAN;
        s.positions[4][2] = f64::INFINITY;
        {
            let p = s.positions[0];
            add(&mut s, p, R);
        }
        let f = check_spheres(&s, Some(&lines(&s)), GAP);
        let e = errors(&f);
        assert_eq!(e.len(), 3, "{f:?}");
        assert!(
            e[0].starts_with("lines 2 and 127: centres 0.000e0 m apart"),
            "{}",
            e[0]
        );
        assert!(
            e[1].starts_with("line 5: centre") && e[1].contains("NaN"),
            "{}",
            e[1]
        );
        assert!(
            e[2].starts_with("line 6: centre") && e[2].contains("inf"),
            "{}",
            e[2]
        );
    }

    #[test]
    fn validate_quotes_ten_errors_then_counts_the_rest() {
        let mut s = cube();
        for k in 0..15 {
            let p = s.positions[k] + V3::new(0.0, 0.0, 1e-9);
            add(&mut s, p, R);
        }
        let err = validate_spheres(&s, Some(&lines(&s)), GAP, "dir/spheres.csv").unwrap_err();
        let Error::Specimen { path, message } = &err else {
            panic!("{err:?}")
        };
        assert_eq!(path, "dir/spheres.csv");
        assert!(message.starts_with("15 problem(s)"), "{message}");
        assert_eq!(message.matches("\n  - ").count(), 10, "{message}");
        assert!(message.contains("\n  - lines 2 and 127:"), "{message}");
        assert!(message.contains("\n  - lines 11 and 136:"), "{message}");
        assert!(!message.contains("lines 12 and 137"), "{message}");
        assert!(message.ends_with("\n  and 5 more"), "{message}");
        assert!(
            err.to_string()
                .starts_with("specimen file dir/spheres.csv: 15 problem(s)")
        );
    }

    #[test]
    fn many_duplicates_are_listed_up_to_the_cap_then_counted() {
        let mut s = lattice(10, 10, 5, 2.0 * R, R);
        let n = s.len();
        for k in 0..n {
            {
                let p = s.positions[k];
                add(&mut s, p, R);
            }
        }
        let f = check_spheres(&s, None, GAP);
        assert_eq!(f.len(), MAX_LISTED_PAIRS + 1, "{}", f.len());
        assert!(
            f[0].message.starts_with("spheres 1 and 501:"),
            "{}",
            f[0].message
        );
        assert!(
            f[MAX_LISTED_PAIRS]
                .message
                .starts_with("and 400 more near-duplicate pairs"),
            "{}",
            f[MAX_LISTED_PAIRS].message
        );
    }

    /// Every pair within the gap, by brute force.
    fn brute_pairs(s: &Spheres, gap: f64) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for i in 0..s.len() {
            for j in i + 1..s.len() {
                if (s.positions[j] - s.positions[i]).norm() <= s.radii[i] + s.radii[j] + gap {
                    out.push((i, j));
                }
            }
        }
        out
    }

    fn cell_pairs(s: &Spheres, gap: f64) -> Vec<(usize, usize)> {
        let idx: Vec<usize> = (0..s.len()).collect();
        let mut out = Vec::new();
        for_each_close_pair(&s.positions, &s.radii, &idx, gap, |i, j, _| {
            out.push((i.min(j), i.max(j)))
        });
        let visits = out.len();
        out.sort_unstable();
        out.dedup();
        assert_eq!(out.len(), visits, "every pair is visited once");
        out
    }

    #[test]
    fn cell_search_finds_the_brute_force_pairs_also_for_wide_radius_ratios() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // (spheres, large spheres, their radius / R, box side [m]): the large spheres of the last case
        // scan the cells of their box, those of the two before scan the occupied cells.
        for (n, big, ratio, side) in [
            (600, 0, 2.0, 0.012),
            (600, 5, 20.0, 0.012),
            (400, 40, 8.0, 0.012),
            (3000, 30, 8.0, 0.03),
        ] {
            let mut s = Spheres::default();
            for k in 0..n {
                let r = if k < big {
                    R * ratio
                } else {
                    R * rng.random_range(0.5..1.0)
                };
                let p = V3::new(
                    rng.random_range(0.0..side),
                    rng.random_range(0.0..side),
                    rng.random_range(0.0..side),
                );
                add(&mut s, p, r);
            }
            let want = brute_pairs(&s, GAP);
            assert!(want.len() > 100, "{}", want.len());
            assert_eq!(
                cell_pairs(&s, GAP),
                want,
                "n {n}, big {big}, ratio {ratio}, side {side}"
            );
        }
    }

    #[test]
    fn hundred_thousand_spheres_are_checked_quickly() {
        let s = lattice(47, 47, 47, 2.0 * R, R);
        assert!(s.len() > 100_000);
        let l = lines(&s);
        let t = std::time::Instant::now();
        let f = check_spheres(&s, Some(&l), GAP);
        let dt = t.elapsed().as_secs_f64();
        assert_eq!(f, vec![]);
        eprintln!("{} spheres checked in {dt:.3} s", s.len());
        assert!(dt < 5.0, "{dt} s for {} spheres", s.len());
    }

    #[test]
    fn the_bench_packing_of_rockdem_passes() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/data/gpm-9551.csv");
        let (s, l) = crate::lab::specimen::read_csv_with_lines(&path).unwrap();
        assert_eq!(s.len(), 9551);
        assert_eq!((l[0], l[9550]), (2, 9552));
        let w = validate_spheres(&s, Some(&l), GAP, &path.display().to_string()).unwrap();
        // Its only finding: 21 spheres without a neighbour within the default genesis gap.
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].starts_with("21 of 9551 spheres (0.2 %)"), "{}", w[0]);
    }

    #[test]
    fn read_csv_with_lines_counts_comment_and_blank_lines() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        let text = "# packing\nx,y,z,radius\n0,0,0,1e-3\n# moved\n\n2e-3,0,0,1e-3\r\n\r\n4e-3, 0, 0, \
                    1e-3\n#a\n#b\n6e-3,0,0,1e-3\n";
        std::fs::write(&path, text).unwrap();
        let (s, l) = crate::lab::specimen::read_csv_with_lines(&path).unwrap();
        assert_eq!(l, vec![3, 6, 8, 11]);
        assert_eq!(s, Spheres::read_csv(&path).unwrap());
        assert_eq!(s.radii, vec![1e-3; 4]);
        // Reader errors name the same physical lines.
        std::fs::write(&path, text.replace("6e-3,0,0,1e-3", "6e-3,0,0,-1")).unwrap();
        let e = Spheres::read_csv(&path).unwrap_err().to_string();
        assert!(e.contains("line 11, column `radius`"), "{e}");
        std::fs::write(&path, text.replace("4e-3, 0, 0,", "4e-3, 0,")).unwrap();
        let e = Spheres::read_csv(&path).unwrap_err().to_string();
        assert!(e.contains("line 8:"), "{e}");
    }
}

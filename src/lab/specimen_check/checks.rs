//! The checks of [`super::check_spheres`], one function each (criteria and thresholds in
//! [`super`]), and the findings they collect, sorted by the first file line they name.

use super::labels::{Labels, Lowest, len_m};
use super::pairs::for_each_close_pair;
use super::{
    DUPLICATE_FRACTION, MAX_EXTENT_OVER_MEAN_RADIUS, MAX_ISOLATED_FRACTION, MAX_LISTED_PAIRS,
    MAX_OVERLAP_FRACTION, MAX_RADIUS_RATIO, MIN_PARTICLES, MIN_RADIUS_M, Severity, SpecimenFinding,
};
use crate::engine::V3;
use crate::lab::specimen::Spheres;

/// Findings with their sort keys (first line named, then a tiebreak; key 0 = about the whole
/// packing, `u64::MAX` = the counts of pairs not listed).
#[derive(Default)]
pub(super) struct Findings(Vec<(u64, u64, SpecimenFinding)>);

impl Findings {
    /// Add a finding with sort keys `k1`, `k2`.
    pub(super) fn push(&mut self, k1: u64, k2: u64, severity: Severity, message: String) {
        self.0.push((k1, k2, SpecimenFinding { severity, message }));
    }

    /// The findings sorted by their keys (stable: equal keys keep the order of the checks).
    pub(super) fn into_sorted(mut self) -> Vec<SpecimenFinding> {
        self.0.sort_by_key(|(k1, k2, _)| (*k1, *k2));
        self.0.into_iter().map(|(_, _, f)| f).collect()
    }
}

/// The spheres with valid values, and how findings name them.
pub(super) struct Packing<'a> {
    /// The packing checked.
    pub s: &'a Spheres,
    /// Names of the spheres in findings.
    pub lab: &'a Labels<'a>,
    /// Spheres in the packing.
    pub n: usize,
    /// Spheres with finite centres and positive finite radii.
    pub idx: &'a [usize],
    /// Bond gap [m], ≥ 0.
    pub gap: f64,
}

/// Pair sort key: (lower line, higher line, its sphere, the other sphere).
type PairKey = (u64, u64, usize, usize);

/// Particle count: fewer than [`MIN_PARTICLES`] is an error.
pub(super) fn particle_count(n: usize, out: &mut Findings) {
    if n < MIN_PARTICLES {
        out.push(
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
}

/// Bad values: an error for each sphere with a non-finite coordinate or radius, or R ≤ 0.
/// Returns the other spheres, the only ones the later checks look at.
pub(super) fn finite_values(s: &Spheres, n: usize, lab: &Labels, out: &mut Findings) -> Vec<usize> {
    let finite = |i: usize| {
        s.positions[i].iter().all(|c| c.is_finite()) && s.radii[i].is_finite() && s.radii[i] > 0.0
    };
    let bad: Vec<usize> = (0..n).filter(|&i| !finite(i)).collect();
    for &i in &bad {
        out.push(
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
    (0..n).filter(|&i| finite(i)).collect()
}

/// Units of the radii: radii below [`MIN_RADIUS_M`] are an error.
pub(super) fn radius_units(p: &Packing, out: &mut Findings) {
    let (s, lab, idx, n) = (p.s, p.lab, p.idx, p.n);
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
        out.push(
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
}

/// Units of the positions: a bounding box over [`MAX_EXTENT_OVER_MEAN_RADIUS`] mean radii is an
/// error.
pub(super) fn position_units(p: &Packing, out: &mut Findings) {
    let (s, idx) = (p.s, p.idx);
    let mut lo = V3::repeat(f64::INFINITY);
    let mut hi = V3::repeat(f64::NEG_INFINITY);
    for &i in idx {
        lo = lo.inf(&s.positions[i].add_scalar(-s.radii[i]));
        hi = hi.sup(&s.positions[i].add_scalar(s.radii[i]));
    }
    let extent = (hi - lo).max();
    let mean_r = idx.iter().map(|&i| s.radii[i]).sum::<f64>() / idx.len() as f64;
    let ratio = extent / mean_r;
    if ratio > MAX_EXTENT_OVER_MEAN_RADIUS {
        out.push(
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
}

/// Polydispersity: R_max / R_min above [`MAX_RADIUS_RATIO`] is a warning.
pub(super) fn polydispersity(p: &Packing, out: &mut Findings) {
    let (s, lab, idx) = (p.s, p.lab, p.idx);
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
        out.push(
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
}

/// Close pairs: near-duplicates and deep overlaps are errors (see [`duplicates`] and
/// [`deep_overlaps`]). Returns, for every sphere, whether it has a neighbour within the bond gap.
pub(super) fn close_pairs(p: &Packing, out: &mut Findings) -> Vec<bool> {
    let (s, lab, idx, n, gap) = (p.s, p.lab, p.idx, p.n, p.gap);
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
    for_each_close_pair(&s.positions, &s.radii, idx, gap, |i, j, d| {
        has_neighbour[i] = true;
        has_neighbour[j] = true;
        let rmin = s.radii[i].min(s.radii[j]);
        if d < DUPLICATE_FRACTION * rmin {
            dups.push(pair_key(i, j));
        } else if s.radii[i] + s.radii[j] - d > MAX_OVERLAP_FRACTION * rmin {
            deep.push(pair_key(i, j));
        }
    });
    duplicates(p, dups, out);
    deep_overlaps(p, deep, out);
    has_neighbour
}

/// Near-duplicate pairs (d < [`DUPLICATE_FRACTION`]·min R): the first [`MAX_LISTED_PAIRS`] listed,
/// the rest counted.
fn duplicates(p: &Packing, dups: Lowest<PairKey>, out: &mut Findings) {
    let (s, lab) = (p.s, p.lab);
    let (listed, total) = dups.into_sorted();
    for &(k1, k2, i, j) in &listed {
        let d = (s.positions[j] - s.positions[i]).norm();
        out.push(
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
        out.push(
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
}

/// Deep overlaps (δ > [`MAX_OVERLAP_FRACTION`]·min R): the first [`MAX_LISTED_PAIRS`] listed, the
/// rest counted.
fn deep_overlaps(p: &Packing, deep: Lowest<PairKey>, out: &mut Findings) {
    let (s, lab) = (p.s, p.lab);
    let (listed, total) = deep.into_sorted();
    for &(k1, k2, i, j) in &listed {
        let d = (s.positions[j] - s.positions[i]).norm();
        let rmin = s.radii[i].min(s.radii[j]);
        let delta = s.radii[i] + s.radii[j] - d;
        out.push(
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
        out.push(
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
}

/// Isolated spheres (no neighbour within the bond gap): a warning up to
/// [`MAX_ISOLATED_FRACTION`] of the spheres, an error above.
pub(super) fn isolated(p: &Packing, has_neighbour: &[bool], out: &mut Findings) {
    let (lab, idx, gap) = (p.lab, p.idx, p.gap);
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
            out.push(
                first,
                0,
                Severity::Warning,
                format!(
                    "{what}: they get no bond and rattle in the pores; delete them or raise \
                     bond_gap_mm"
                ),
            );
        } else {
            out.push(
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

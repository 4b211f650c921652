//! Metrics of a run and the comparison of an engine with its rockdem reference: each metric's
//! difference, relative ((value − reference)/|reference|) or absolute, against its tolerance, and
//! what each comparison cannot check.
//!
//! Metrics: peak deviatoric stress q_peak [MPa], axial strain at peak [-], Young's modulus E50 as
//! tangent and as secant at 50 % of q_peak [GPa], Poisson's ratio [-] ([`curve_properties`]), and
//! for bonded runs the tensile share of loading cracks and their count.

use super::{Comparison, EngineOutcome, MetricComparison, Metrics, Verdict};
use crate::decks::{CrossvalConfig, LiggghtsOptions, ModulusDefinition, Tolerance, YadeOptions};
use crate::err;
use crate::error::Result;
use crate::lab::config::Material;
use crate::lab::curve::{CurvePoint, curve_properties};

/// The metrics of a curve ([`curve_properties`]) and its loading cracks, if the engine has them.
pub(super) fn metrics_of(curve: &[CurvePoint], cracks: Option<(u64, u64)>) -> Result<Metrics> {
    let first_loop = crate::lab::cycles::loops(curve).first().copied();
    let curve = &crate::lab::cycles::envelope(curve)[..];
    let p =
        curve_properties(curve).ok_or_else(|| err!("the curve has no positive deviatoric peak"))?;
    let (ct, cs, tf) = match cracks {
        Some((t, s)) => (
            Some(t),
            Some(s),
            if t + s > 0 {
                Some(t as f64 / (t + s) as f64)
            } else {
                None
            },
        ),
        None => (None, None, None),
    };
    Ok(Metrics {
        peak_deviatoric_stress_mpa: p.peak_deviatoric_stress_mpa,
        axial_strain_at_peak: p.axial_strain_at_peak,
        youngs_modulus_tangent50_gpa: p.youngs_modulus_tangent50_gpa,
        youngs_modulus_secant50_gpa: p.youngs_modulus_secant50_gpa,
        poisson_ratio: p.poisson_ratio,
        peak_confirmed: p.peak_confirmed,
        cracks_tensile: ct,
        cracks_shear: cs,
        tensile_crack_fraction: tf,
        unloading_modulus_gpa: first_loop.map(|l| l.unloading_modulus_gpa),
    })
}

/// One engine against its rockdem reference, metric by metric with tolerance `tol`.
fn compare(
    title: &str,
    eng: &EngineOutcome,
    reference: &EngineOutcome,
    tol: &Tolerance,
    diagnostic: bool,
    limitations: Vec<String>,
) -> Comparison {
    let mut c = Comparison {
        title: title.into(),
        engine: eng.key.clone(),
        reference: reference.key.clone(),
        diagnostic,
        verdict: Verdict::NotRun,
        metrics: Vec::new(),
        limitations,
    };
    let (Some(a), Some(r)) = (eng.metrics, reference.metrics) else {
        return c;
    };
    let rel = |name: &str, rv: f64, v: f64, t: Option<f64>| {
        let d = (v - rv) / rv.abs();
        MetricComparison {
            metric: name.into(),
            reference: rv,
            value: v,
            difference: d,
            relative: true,
            tolerance: t,
            pass: t.map(|t| d.is_finite() && d.abs() <= t),
        }
    };
    let abs = |name: &str, rv: f64, v: f64, t: Option<f64>| {
        let d = v - rv;
        MetricComparison {
            metric: name.into(),
            reference: rv,
            value: v,
            difference: d,
            relative: false,
            tolerance: t,
            pass: t.map(|t| d.is_finite() && d.abs() <= t),
        }
    };
    let secant = tol.youngs_modulus == Some(ModulusDefinition::Secant50);
    c.metrics.push(rel(
        "youngs_modulus_tangent50_gpa",
        r.youngs_modulus_tangent50_gpa,
        a.youngs_modulus_tangent50_gpa,
        tol.youngs_modulus_rel.filter(|_| !secant),
    ));
    c.metrics.push(rel(
        "youngs_modulus_secant50_gpa",
        r.youngs_modulus_secant50_gpa,
        a.youngs_modulus_secant50_gpa,
        tol.youngs_modulus_rel.filter(|_| secant),
    ));
    c.metrics.push(rel(
        "peak_deviatoric_stress_mpa",
        r.peak_deviatoric_stress_mpa,
        a.peak_deviatoric_stress_mpa,
        tol.peak_rel,
    ));
    c.metrics.push(rel(
        "axial_strain_at_peak",
        r.axial_strain_at_peak,
        a.axial_strain_at_peak,
        tol.strain_at_peak_rel,
    ));
    c.metrics.push(abs(
        "poisson_ratio",
        r.poisson_ratio,
        a.poisson_ratio,
        tol.poisson_abs,
    ));
    if let (Some(rt), Some(at)) = (r.cracks_tensile, a.cracks_tensile) {
        let (rs, as_) = (r.cracks_shear.unwrap_or(0), a.cracks_shear.unwrap_or(0));
        let tf = |t: u64, s: u64| {
            if t + s > 0 {
                t as f64 / (t + s) as f64
            } else {
                f64::NAN
            }
        };
        c.metrics.push(abs(
            "tensile_crack_fraction",
            tf(rt, rs),
            tf(at, as_),
            tol.tensile_fraction_abs,
        ));
        c.metrics.push(rel(
            "crack_count",
            (rt + rs) as f64,
            (at + as_) as f64,
            tol.crack_count_rel,
        ));
    }
    // Reported, not judged: the two bond laws unload differently after partial breakage.
    if let (Some(ru), Some(au)) = (r.unloading_modulus_gpa, a.unloading_modulus_gpa) {
        c.metrics
            .push(rel("unloading_modulus_gpa_loop1", ru, au, None));
    }
    let judged: Vec<bool> = c.metrics.iter().filter_map(|m| m.pass).collect();
    c.verdict = if judged.iter().all(|&p| p) {
        Verdict::Pass
    } else {
        Verdict::Fail
    };
    c
}

/// What the YADE comparison cannot check (the deck header's list, short form).
pub fn yade_limitations(o: &YadeOptions, mat: &Material) -> Vec<String> {
    let beta = mat.moment_contribution_factor;
    let mut v = Vec::new();
    if mat.bond_moment_stiffness {
        v.push("JCFpm transmits no bond moment: rockdem's bond bending/twisting stiffness (bond_moment_stiffness = true, present also for betabar = 0) has no counterpart; set bond_moment_stiffness = false for the exact mapping".to_string());
    }
    v.extend([
        "one normal spring: rockdem's bonded pair is kb + kl in compression and kb in tension; JCFpm uses the compression value for overlapping pairs".into(),
        "one shear spring and one Mohr-Coulomb limit: the friction mu Fn_l of rockdem's sliding linear part beside an intact bond is absent".into(),
        "rockdem's linear part is absolute (genesis overlaps carry force at the start); JCFpm bonds start stress-free".into(),
        format!("lateral boundary: a polygon of {} segments (rockdem: a cylinder); YADE's damping variant uses v + a dt/2", o.sleeve_segments),
    ]);
    if beta > 0.0 && mat.bond_moment_stiffness {
        v.push(format!(
            "betabar = {beta} > 0: rockdem adds bond moments to the bond stresses; JCFpm cannot, so the strength mapping is not exact"
        ));
    }
    v
}

/// What the LIGGGHTS comparison cannot check.
pub fn liggghts_limitations(o: &LiggghtsOptions) -> Vec<String> {
    vec![
        "LIGGGHTS-PUBLIC has no bond model: bonds, bond breakage and cracks are not checked (unbonded specimen only)".to_string(),
        "LIGGGHTS-PUBLIC has no Cundall local damping: viscous contact damping (zeta = alpha/pi by default) replaces it, so dynamics differ".into(),
        "consolidation ends on the stress criterion only (no unbalanced-force ratio in an input script)".into(),
        format!(
            "stiffness per atom-type pair: {} size classes approximate rockdem's per-pair kn of a continuous size distribution",
            o.size_classes
        ),
        format!("lateral boundary: a polygon of {} staves (rockdem: a cylinder); Coulomb limit uses |Fn| incl. damping", o.staves),
    ]
}

/// The comparisons of the runs in `outcomes`: YADE vs rockdem bonded, YADE vs rockdem with bond
/// moments flipped (diagnostic), LIGGGHTS vs rockdem unbonded, each where both runs exist. `bonded`
/// is the bonded material of the model.
pub(super) fn comparisons(
    outcomes: &[EngineOutcome],
    xv: &CrossvalConfig,
    bonded: &Material,
) -> Vec<Comparison> {
    let find = |k: &str| outcomes.iter().find(|o| o.key == k);
    let mut comparisons = Vec::new();
    if let (Some(y), Some(r)) = (find("yade"), find("rockdem-bonded")) {
        comparisons.push(compare(
            "YADE JCFpm vs rockdem (bonded)",
            y,
            r,
            &xv.tolerance.yade,
            false,
            yade_limitations(&xv.yade, bonded),
        ));
    }
    if let (Some(y), Some(r)) = (find("yade"), find("rockdem-moments-flipped")) {
        let (title, note) = if bonded.bond_moment_stiffness {
            (
                "YADE JCFpm vs rockdem without bond moment stiffness (diagnostic: isolates the bond-moment share)",
                "rockdem run with bond_moment_stiffness = false (JCFpm's force-only bond); the model under study keeps PFC's bending/twisting stiffness",
            )
        } else {
            (
                "YADE JCFpm vs rockdem with PFC bond moment stiffness (diagnostic: what JCFpm cannot represent)",
                "rockdem run with bond_moment_stiffness = true (PFC linearpbond, bending k_n I and twisting k_s J also for betabar = 0); JCFpm has no counterpart",
            )
        };
        comparisons.push(compare(
            title,
            y,
            r,
            &xv.tolerance.yade,
            true,
            vec![note.into()],
        ));
    }
    if let (Some(l), Some(r)) = (find("liggghts"), find("rockdem-unbonded")) {
        comparisons.push(compare(
            "LIGGGHTS vs rockdem (unbonded)",
            l,
            r,
            &xv.tolerance.liggghts,
            false,
            liggghts_limitations(&xv.liggghts),
        ));
    }
    comparisons
}

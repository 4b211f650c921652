//! Explanations of the largest differences between the paper and rockdem, with the numbers of
//! this run they rest on (PFC stiffness kn = πr²E*/(R1+R2), k̄n = Ē*/(R1+R2); Poisson's ratio of
//! a random packing ν = (1 − ks/kn)/(4 + ks/kn), Liao et al. 1997).

use super::{Data, Form, Param, SearchStatus, TensileMode, fit_trend, sensitivity, sig};
use crate::lab::genesis::SpecimenKind;

/// Explanation of a large difference, where one can be given.
pub(super) fn explain(id: &str, data: &Data) -> Option<String> {
    use SpecimenKind::Gpm;
    let base = &data.plan.gpm.material;
    let quick = if data.plan.quick {
        " In quick mode the specimen is only a few particles across, so strengths and moduli are not size-converged."
    } else {
        ""
    };
    let s_of = |p: Param| {
        data.sweep_of(p, Gpm)
            .and_then(|d| sensitivity(&d.x, &d.peak()))
    };
    let t = if id.starts_with("sensitivity") {
        format!(
            "S = relative change over each swept range, so it depends on the ranges: the paper gives none for φ̄ (rockdem assumes 10–50°). rockdem's GPM: S(c̄) = {}, S(κ*) = {}, S(μ) = {}, S(φ̄) = {}, S(E*) = {}. With the paper's own end values the same metric gives 3.86, 1.46, 0.50, 0.62 (c̄/φ̄ = 6.2, not the 4 the text states: its metric is undefined). Close-together S values (μ vs φ̄) swap easily with the assumed range and, in quick mode, with specimen noise.",
            s_of(Param::Cohesion).map(sig).unwrap_or_else(|| "—".into()),
            s_of(Param::StiffnessRatio)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
            s_of(Param::Friction).map(sig).unwrap_or_else(|| "—".into()),
            s_of(Param::FrictionAngle)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
            s_of(Param::EffectiveModulus)
                .map(sig)
                .unwrap_or_else(|| "—".into()),
        )
    } else if id.starts_with("sweep.fric.youngs") {
        "μ limits only sliding contacts; before the peak most load goes through intact bonds and non-sliding contacts, so in rockdem E barely depends on μ. The paper's +19 % (5.21 → 6.21 GPa) suggests more early sliding in its model (whose Table 1 parameters are unknown).".to_string()
    } else if id.starts_with("sweep.kratio.youngs") {
        let d = data.sweep_of(Param::StiffnessRatio, Gpm);
        let e = d.as_ref().map(|d| d.youngs()).unwrap_or_default();
        format!(
            "With PFC's κ* = kn/ks, raising κ* from 0.2 to 1 lowers ks five-fold at fixed kn, so E should fall, as the paper reports (−42.6 %); rockdem's GPM gives E = {} → {} GPa. Under the other convention (κ* = ks/kn) E would rise instead. The paper's absolute E values inherit the E* discrepancy (see the E* rows).{quick}",
            e.first().map(|v| sig(*v)).unwrap_or_else(|| "—".into()),
            e.last().map(|v| sig(*v)).unwrap_or_else(|| "—".into())
        )
    } else if id.contains("youngs") && !id.starts_with("cyclic") {
        youngs_note(data, quick)
    } else if id.starts_with("exp.poisson") {
        let a = 1.0 / base.contact_stiffness_ratio;
        format!(
            "κ* = kn/ks = {} (the paper's sweep low end, read with PFC's convention, the only one consistent with E falling as κ* rises) means ks = {}·kn. The uniform-strain estimate for a random packing, ν = (1 − ks/kn)/(4 + ks/kn) (Liao et al. 1997), gives ν = {:.2}: a shear-stiff assembly contracts laterally. The measured 0.21–0.26 needs ks < kn. The paper reports no model Poisson's ratio.",
            sig(base.contact_stiffness_ratio),
            sig(a),
            (1.0 - a) / (4.0 + a)
        )
    } else if id.starts_with("exp.peak")
        || id.starts_with("exp.cohesion")
        || id.starts_with("exp.friction")
        || id.starts_with("model.gpm")
    {
        let mc = data.mohr(Gpm);
        format!(
            "rockdem's baseline GPM has the Mohr–Coulomb envelope c = {} MPa, φ = {}°: with μ = {} and φ̄ = {}° (the sweep low ends; Table 1 is absent) strength grows little with σ3, so the experiment's φ = 41.6° is not matched and the errors grow with σ3.{quick}",
            mc.map(|m| sig(m.cohesion_mpa))
                .unwrap_or_else(|| "—".into()),
            mc.map(|m| sig(m.friction_angle_deg))
                .unwrap_or_else(|| "—".into()),
            sig(base.friction),
            sig(base.bond_friction_angle_deg)
        )
    } else if id.starts_with("sweep.coh.peak") || id.starts_with("sweep.coh.tensile") {
        let d = data.sweep_of(Param::Cohesion, Gpm);
        let ts = d.as_ref().map(|d| d.tensile_pct()).unwrap_or_default();
        format!(
            "σ̄c is kept at {} MPa over the c̄ sweep (c̄ alone is the paper's sweep variable): once c̄ exceeds σ̄c the bonds fail in tension instead (rockdem's tensile share {} → {} %), so strength stops following c̄. The paper's near-proportional rise to 107.89 MPa implies its σ̄c was not limiting.{quick}",
            sig(base.bond_tensile_strength_mpa),
            ts.first().map(|v| sig(*v)).unwrap_or_else(|| "—".into()),
            ts.last().map(|v| sig(*v)).unwrap_or_else(|| "—".into())
        )
    } else if id.starts_with("sweep.kratio.peak") {
        format!(
            "κ* enters neither bond strength criterion (σ̄ ≥ σ̄c, τ̄ ≥ c̄ − σ tan φ̄); it only moves load between the normal and shear springs (ks = kn/κ*), and so which bonds reach their limit first. rockdem's GPM strength rises by S = {} over κ* = 0.2 → 1 against the paper's 1.46 (22.22 → 54.66 MPa); the absolute values inherit the baseline's strength deficit.{quick}",
            s_of(Param::StiffnessRatio)
                .map(sig)
                .unwrap_or_else(|| "—".into())
        )
    } else if id.starts_with("sweep.emod.peak") {
        "The paper's 66.57/77.65 MPa for the E* sweep contradict its own 22.22/24.74 MPa baseline at E* = 1 GPa; the E* sweep was evidently run with other parameters, which the text does not give.".to_string()
    } else if id.starts_with("sweep.coh.crack_density") {
        "The paper's 2.96 cracks/mm³ × 24,544 mm³ would be ~72,600 cracks, more than the bonds of a ~9,000-particle specimen; its basis is unknown, so only the trend is compared.".to_string()
    } else if id.starts_with("cyclic.peak") {
        cyclic_peak_note(data)
    } else if id.starts_with("cyclic.youngs") {
        "In a bonded-particle model E is set by the stiffnesses (E*, Ē*, κ*), not by c̄: calibrating c̄ to the UCS leaves E unchanged, while the samples' E rose 0.36 → 1.66 GPa with saturation; reproducing both would need E* to change with N as well.".to_string()
    } else {
        return None;
    };
    Some(t)
}

/// Why rockdem's E differs from the paper's: PFC's stiffness formulas, the E* slope, and E
/// against σ3.
fn youngs_note(data: &Data, quick: &str) -> String {
    use SpecimenKind::Gpm;
    let base = &data.plan.gpm.material;
    let e_base = data.baseline(Gpm, 3.0).ok().map(|o| o.youngs_modulus_gpa);
    let emod_slope = data
        .sweep_of(Param::EffectiveModulus, Gpm)
        .and_then(|d| fit_trend(Form::Linear, &d.x, &d.youngs()))
        .map(|f| f.b);
    let paper_slope = (53.48 - 5.22) / 8.0;
    format!(
        "rockdem's E comes from PFC's stiffness formulas kn = πr²E*/(R1+R2) and k̄n = Ē*/(R1+R2): at E* = Ē* = {} GPa it gives E = {} GPa{}. The paper's 5.22 GPa at E* = 1 GPa (dE/dE* = {:.2}) would need contacts several times stiffer than these formulas give{}; Table 1 (absent) probably holds another E*, or the paper's E* is not PFC's emod. The experiment's E (2.93 → 6.06 GPa) also rises with σ3 (pore closure), which linear contacts do not produce.{}",
        sig(base.contact_modulus_gpa),
        e_base.map(sig).unwrap_or_else(|| "—".into()),
        emod_slope
            .map(|s| format!(" and over the E* sweep dE/dE* = {}", sig(s)))
            .unwrap_or_default(),
        paper_slope,
        match (emod_slope, e_base) {
            (Some(s), _) if s > 0.0 => format!(
                " (with rockdem's slope, E = 5.22 GPa needs E* ≈ {} GPa)",
                sig(5.22 / s)
            ),
            _ => String::new(),
        },
        match (data.baseline(Gpm, 3.0).ok(), data.baseline(Gpm, 9.0).ok()) {
            (Some(a), Some(b)) if b.youngs_modulus_gpa < 0.5 * a.youngs_modulus_gpa => format!(
                " rockdem's E falls with σ3 ({} → {} GPa at 3 → 9 MPa; secant E50 {} → {} GPa): consolidation to σ3 already breaks {} → {} bonds, and the low, late peaks put the 40–60 % window of the tangent modulus on the yielding part of the curve.{quick}",
                sig(a.youngs_modulus_gpa),
                sig(b.youngs_modulus_gpa),
                sig(a.youngs_modulus_secant50_gpa),
                sig(b.youngs_modulus_secant50_gpa),
                a.cracks_during_consolidation,
                b.cracks_during_consolidation
            ),
            _ => quick.to_string(),
        }
    )
}

/// Calibrating c̄ to the N = 5 UCS with σ̄c fixed and with σ̄c = c̄.
fn cyclic_peak_note(data: &Data) -> String {
    let base = &data.plan.gpm.material;
    let fixed = data
        .calibrations
        .iter()
        .find(|c| c.target.cycles == 5 && c.mode == TensileMode::Fixed);
    let tied = data
        .calibrations
        .iter()
        .find(|c| c.target.cycles == 5 && c.mode == TensileMode::Tied);
    format!(
        "With σ̄c = {} MPa, c̄ alone {}; with σ̄c = c̄, {}.",
        sig(base.bond_tensile_strength_mpa),
        match fixed {
            Some(c) if c.search.status == SearchStatus::Unreachable => format!(
                "cannot reach 52.84 MPa: the UCS saturates near {} MPa (tensile bond failure)",
                c.max_ucs()
                    .map(|p| sig(p.ucs_mpa))
                    .unwrap_or_else(|| "—".into())
            ),
            Some(c) => format!(
                "gives c̄ = {} MPa for N = 5 ({:?})",
                c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                c.search.status
            ),
            None => "was not calibrated".into(),
        },
        match tied {
            Some(c) => format!(
                "N = 5 needs c̄ = {} MPa ({:?})",
                c.cohesion().map(sig).unwrap_or_else(|| "—".into()),
                c.search.status
            ),
            None => "not calibrated".into(),
        }
    )
}

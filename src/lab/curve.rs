//! Macro properties of a stress–strain curve, simulated or measured (rock-mechanics conventions,
//! compression positive; stresses in MPa, moduli in GPa, strains dimensionless).
//!
//! Every procedure here is written once over a plain curve ([`CurveSample`]: axial strain ε_a,
//! deviatoric stress q = σ1 − σ3 [MPa], lateral strain ε_l where known) and is used by the
//! simulated record ([`curve_properties`]), by measured curves
//! ([`crate::lab::measured::MeasuredCurve::derived_summary`]) and by the misfit
//! ([`crate::fit::misfit::curve_summary`]). A [`Definition`] names the choices that differ between
//! them on purpose: which of equal maxima is the peak ([`PeakPick`]), where strains are measured
//! from ([`StrainOrigin`]) and how E and ν are taken ([`Modulus`]).
//!
//! - **Peak**: maximum deviatoric stress q_peak [MPa] and the axial strain at it [-].
//! - **Tangent modulus at 50 % of peak** (ISRM suggested method, Bieniawski & Bernede 1979):
//!   E = least-squares slope dq/dε_a [GPa] over the pre-peak points with
//!   0.4 ≤ q/q_peak ≤ 0.6 ([`Modulus::Tangent`]); where fewer than two points fall in the window,
//!   optionally the chord between the first crossings of 40 % and 60 % of peak (linear
//!   interpolation between points). **Poisson's ratio** ν = −dε_l/dε_a [-] over the same window
//!   (ε_l negative when the specimen bulges). [`SIMULATED_TANGENT50`] (the simulated record) and
//!   [`MEASURED_TANGENT50`] (measured curves, with the chord fallback for coarse curves).
//! - **Secant modulus at 50 % of peak**: E = q₅₀/ε_a(q₅₀) [GPa], ε_a interpolated where q first
//!   reaches 50 % of peak, strains from the first point ([`Modulus::SecantToLevel`]).
//! - **Secant modulus at 0.1 % axial strain**: E = q(ε_a = 10⁻³)/10⁻³ [GPa], q interpolated
//!   linearly between the two recorded points around ε_a = 10⁻³ (none when the curve peaks or
//!   ends before; [`Modulus::SecantAtStrain`]). It is the small-strain (elastic-range) stiffness:
//!   in the bonded specimens here less than 1 % of the bonds break between the start of loading
//!   and 0.1 % strain, whereas at σ3 = 6–9 MPa the 50 %-of-peak point falls where bonds break in
//!   bursts and the curve is nearly flat, so E50 there changes by several per cent with any
//!   perturbation (the loading rate in docs/benchmarks.md).
//! - **Secant modulus and Poisson's ratio at 30 % of peak** ([`SECANT30`], used by the misfit on
//!   sparse curves): with q₀, ε₀, ε_l,₀ those of the first point and
//!   q₃₀ = q̃₀ + 0.3·(q_peak − q̃₀), q̃₀ = min(q₀, 0.3·q_peak): E₃₀ = (q₃₀ − q₀)/(ε₃₀ − ε₀) [GPa]
//!   and ν₃₀ = −(ε_l(ε₃₀) − ε_l,₀)/(ε₃₀ − ε₀) [-], with ε₃₀ and ε_l(ε₃₀) interpolated between the
//!   first later point whose q reaches q₃₀ on the rising branch and the point before it
//!   ([`Modulus::SecantFromFirstPoint`]). Bonded specimens under 9 MPa yield near half their
//!   peak (a bond-breakage plateau, then frictional hardening), so the 50 % point sits on the
//!   plateau and its tangent (and even its secant) jumped by 50 % between two runs differing by
//!   15 % in one stiffness; at 30 % of peak the curve is still on its first, elastic branch.
//! - **Mohr–Coulomb fit to peaks**: σ1 = a + b·σ3 by least squares [MPa], then
//!   φ = asin((b − 1)/(b + 1)) and c = a·(1 − sin φ)/(2 cos φ) (Jaeger, Cook & Zimmerman 2007
//!   §4.6).
//!
//! ISRM: Bieniawski Z.T., Bernede M.J. (1979), Suggested methods for determining the uniaxial
//! compressive strength and deformability of rock materials, Int. J. Rock Mech. Min. Sci. 16(2).

use serde::Serialize;

/// One recorded point of a test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct CurvePoint {
    /// Step number.
    pub step: u64,
    /// Simulated time [s].
    pub time_s: f64,
    /// Axial strain (compression positive) [-].
    pub axial_strain: f64,
    /// Lateral strain (compression positive, so negative when bulging) [-].
    pub lateral_strain: f64,
    /// Volumetric strain ε_a + 2ε_l (compression positive) [-].
    pub volumetric_strain: f64,
    /// Deviatoric stress σ1 − σ3 [MPa].
    pub deviatoric_stress_mpa: f64,
    /// Axial stress σ1 (mean of both platens) [MPa].
    pub axial_stress_mpa: f64,
    /// Measured confining stress σ3 [MPa].
    pub confining_stress_mpa: f64,
    /// Cumulative tensile bond breaks since the start of axial loading.
    pub cracks_tensile: u64,
    /// Cumulative shear bond breaks since the start of axial loading.
    pub cracks_shear: u64,
    /// Mean unbalanced force ratio [-] (0 = static equilibrium).
    pub unbalanced_force_ratio: f64,
}

/// Elastic and strength properties derived from one curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurveProperties {
    /// Peak deviatoric stress [MPa].
    pub peak_deviatoric_stress_mpa: f64,
    /// Axial strain at peak [-].
    pub axial_strain_at_peak: f64,
    /// Tangent modulus at 50 % of peak [GPa].
    pub youngs_modulus_tangent50_gpa: f64,
    /// Secant modulus at 50 % of peak [GPa].
    pub youngs_modulus_secant50_gpa: f64,
    /// Secant modulus at 0.1 % axial strain [GPa] (NaN if the peak or the end comes first).
    pub youngs_modulus_secant_0p1pct_strain_gpa: f64,
    /// Poisson's ratio over the 40–60 % window [-].
    pub poisson_ratio: f64,
    /// Index of the peak point.
    pub peak_index: usize,
    /// True when the curve shows a post-peak drop (so the peak is a real peak, not the last point).
    pub peak_confirmed: bool,
}

/// Least-squares slope and intercept of y on x; None for fewer than two distinct x.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len();
    if n < 2 || y.len() != n {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n as f64;
    let my = y.iter().sum::<f64>() / n as f64;
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// One point of a stress–strain curve as the procedures of this module read it.
pub trait CurveSample {
    /// Axial strain ε_a (compression positive) [-].
    fn axial_strain(&self) -> f64;
    /// Deviatoric stress q = σ1 − σ3 [MPa].
    fn deviatoric_stress_mpa(&self) -> f64;
    /// Lateral strain ε_l (compression positive, negative when bulging) [-]; None where not
    /// measured.
    fn lateral_strain(&self) -> Option<f64>;
}

impl CurveSample for CurvePoint {
    fn axial_strain(&self) -> f64 {
        self.axial_strain
    }
    fn deviatoric_stress_mpa(&self) -> f64 {
        self.deviatoric_stress_mpa
    }
    fn lateral_strain(&self) -> Option<f64> {
        Some(self.lateral_strain)
    }
}

/// Which point is the peak when several share the largest deviatoric stress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeakPick {
    /// The first of them: a point replaces the running maximum unless that is at least as large
    /// (measured curves, which the reader guarantees finite, and curves sampled like them).
    FirstOfEqual,
    /// The last of them under the IEEE total order (the simulated record: a plateau at the peak
    /// counts at its end).
    LastOfEqual,
}

/// Where strains are measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StrainOrigin {
    /// From the first point (axial and, where it has one, lateral strain): the simulated record,
    /// whose first point is the start of axial loading.
    FirstPoint,
    /// As written (measured curves).
    AsWritten,
}

impl StrainOrigin {
    /// (ε_a, ε_l) subtracted from every point's strains.
    pub fn of<P: CurveSample>(self, points: &[P]) -> (f64, f64) {
        match (self, points.first()) {
            (StrainOrigin::FirstPoint, Some(p)) => {
                (p.axial_strain(), p.lateral_strain().unwrap_or(0.0))
            }
            _ => (0.0, 0.0),
        }
    }
}

/// Which points of the rising branch lie in a tangent window [lo, hi] × q_peak.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindowTest {
    /// lo ≤ q/q_peak ≤ hi (the simulated record).
    RatioOfPeak,
    /// lo·q_peak ≤ q ≤ hi·q_peak (measured curves).
    StressLevels,
}

/// How Young's modulus (and, where defined, Poisson's ratio) is taken from the rising branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Modulus {
    /// Least-squares slopes of q and −ε_l against ε_a over the window [lo, hi] × q_peak; with
    /// `chord_fallback`, the chord between the first crossings of lo·q_peak and hi·q_peak when
    /// fewer than two points lie in the window.
    Tangent {
        /// Lower window bound, fraction of peak [-].
        lo: f64,
        /// Upper window bound, fraction of peak [-].
        hi: f64,
        /// Membership test of the window.
        window: WindowTest,
        /// Use the chord on coarse curves.
        chord_fallback: bool,
    },
    /// q_L/ε_a(q_L) with q_L = `level` × q_peak and ε_a interpolated at the first crossing
    /// (strains from the [`StrainOrigin`]; only when ε_a(q_L) > 0). No Poisson's ratio.
    SecantToLevel {
        /// Fraction of peak [-].
        level: f64,
    },
    /// (q_L − q₀)/(ε_L − ε₀) and −(ε_l,L − ε_l,₀)/(ε_L − ε₀) from the first point, see the module
    /// docs (q_L = q̃₀ + `level`·(q_peak − q̃₀)).
    SecantFromFirstPoint {
        /// Fraction of the rise to the peak [-].
        level: f64,
    },
    /// q(ε)/ε at axial strain ε = `strain` (strains from the [`StrainOrigin`]), q interpolated
    /// between the first two points that bracket it. No Poisson's ratio.
    SecantAtStrain {
        /// Axial strain [-].
        strain: f64,
    },
}

/// One procedure for peak, Young's modulus and Poisson's ratio of a curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Definition {
    /// Which of equal maxima is the peak.
    pub peak: PeakPick,
    /// Where strains are measured from.
    pub origin: StrainOrigin,
    /// How E and ν are taken.
    pub modulus: Modulus,
}

/// The tangent window of 50 % of peak: 40–60 % of q_peak.
const TANGENT50: (f64, f64) = (0.4, 0.6);

/// The simulated record's E50: tangent at 50 % of peak, strains from the first point.
pub const SIMULATED_TANGENT50: Definition = Definition {
    peak: PeakPick::LastOfEqual,
    origin: StrainOrigin::FirstPoint,
    modulus: Modulus::Tangent {
        lo: TANGENT50.0,
        hi: TANGENT50.1,
        window: WindowTest::RatioOfPeak,
        chord_fallback: false,
    },
};

/// A measured curve's E50: tangent at 50 % of peak, strains as written, chord on coarse curves.
pub const MEASURED_TANGENT50: Definition = Definition {
    peak: PeakPick::FirstOfEqual,
    origin: StrainOrigin::AsWritten,
    modulus: Modulus::Tangent {
        lo: TANGENT50.0,
        hi: TANGENT50.1,
        window: WindowTest::StressLevels,
        chord_fallback: true,
    },
};

/// Fraction of the rise to the peak at which [`SECANT30`] takes its secant modulus and ν.
pub const SECANT_LEVEL: f64 = 0.3;

/// Secant E30 and ν30 from the first point (the misfit's comparison of sparse curves).
pub const SECANT30: Definition = Definition {
    peak: PeakPick::FirstOfEqual,
    origin: StrainOrigin::AsWritten,
    modulus: Modulus::SecantFromFirstPoint {
        level: SECANT_LEVEL,
    },
};

/// Axial strain of the small-strain secant modulus [-] (0.1 %).
pub const SMALL_STRAIN: f64 = 1e-3;

/// Young's modulus [GPa] and Poisson's ratio [-]; None where the definition gives none.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Elastic {
    /// Young's modulus [GPa].
    pub youngs_modulus_gpa: Option<f64>,
    /// Poisson's ratio [-].
    pub poisson_ratio: Option<f64>,
}

/// Peak and elastic properties of one curve under one [`Definition`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derived {
    /// Index of the peak point.
    pub peak_index: usize,
    /// Peak deviatoric stress [MPa].
    pub peak_deviatoric_stress_mpa: f64,
    /// Axial strain at peak, from the [`StrainOrigin`] [-].
    pub axial_strain_at_peak: f64,
    /// Young's modulus and Poisson's ratio.
    pub elastic: Elastic,
}

/// Index and deviatoric stress [MPa] of the peak; None for an empty curve.
pub fn peak<P: CurveSample>(points: &[P], pick: PeakPick) -> Option<(usize, f64)> {
    let q = points
        .iter()
        .enumerate()
        .map(|(k, p)| (k, p.deviatoric_stress_mpa()));
    match pick {
        PeakPick::FirstOfEqual => q.fold(None, |a: Option<(usize, f64)>, b| match a {
            Some(a) if a.1 >= b.1 => Some(a),
            _ => Some(b),
        }),
        PeakPick::LastOfEqual => q.max_by(|a, b| a.1.total_cmp(&b.1)),
    }
}

/// Peak, E and ν of `points` under `def`; None for an empty curve.
pub fn derive<P: CurveSample>(points: &[P], def: &Definition) -> Option<Derived> {
    let (ip, q_peak) = peak(points, def.peak)?;
    let origin = def.origin.of(points);
    Some(Derived {
        peak_index: ip,
        peak_deviatoric_stress_mpa: q_peak,
        axial_strain_at_peak: points[ip].axial_strain() - origin.0,
        elastic: modulus(&points[..=ip], q_peak, origin, &def.modulus),
    })
}

/// E and ν of the rising branch `rising` (first point to peak, q_peak its last stress) with
/// strains measured from `origin` = (ε_a, ε_l).
pub fn modulus<P: CurveSample>(
    rising: &[P],
    q_peak: f64,
    origin: (f64, f64),
    m: &Modulus,
) -> Elastic {
    match *m {
        Modulus::Tangent {
            lo,
            hi,
            window,
            chord_fallback,
        } => tangent(rising, q_peak, origin, (lo, hi), window, chord_fallback),
        Modulus::SecantToLevel { level } => {
            let q = level * q_peak;
            Elastic {
                youngs_modulus_gpa: crossing(rising, q, origin)
                    .filter(|c| c.0 > 0.0)
                    .map(|c| q / c.0 / 1e3),
                poisson_ratio: None,
            }
        }
        Modulus::SecantFromFirstPoint { level } => secant_from_first_point(rising, q_peak, level),
        Modulus::SecantAtStrain { strain } => Elastic {
            youngs_modulus_gpa: secant_at_axial_strain(rising, origin.0, strain),
            poisson_ratio: None,
        },
    }
}

/// [`Modulus::Tangent`]: None for a non-positive peak.
fn tangent<P: CurveSample>(
    rising: &[P],
    q_peak: f64,
    origin: (f64, f64),
    (lo, hi): (f64, f64),
    test: WindowTest,
    chord_fallback: bool,
) -> Elastic {
    if q_peak.is_nan() || q_peak <= 0.0 {
        return Elastic::default();
    }
    let (e0, l0) = origin;
    let (qlo, qhi) = (lo * q_peak, hi * q_peak);
    let inside = |q: f64| match test {
        WindowTest::RatioOfPeak => (lo..=hi).contains(&(q / q_peak)),
        WindowTest::StressLevels => q >= qlo && q <= qhi,
    };
    let window: Vec<&P> = rising
        .iter()
        .filter(|p| inside(p.deviatoric_stress_mpa()))
        .collect();
    if window.len() >= 2 {
        let x: Vec<f64> = window.iter().map(|p| p.axial_strain() - e0).collect();
        let q: Vec<f64> = window.iter().map(|p| p.deviatoric_stress_mpa()).collect();
        let (lx, ly): (Vec<f64>, Vec<f64>) = window
            .iter()
            .filter_map(|p| p.lateral_strain().map(|l| (p.axial_strain() - e0, l - l0)))
            .unzip();
        return Elastic {
            youngs_modulus_gpa: linear_fit(&x, &q).map(|(slope, _)| slope / 1e3),
            poisson_ratio: linear_fit(&lx, &ly).map(|(slope, _)| -slope),
        };
    }
    if !chord_fallback {
        return Elastic::default();
    }
    let (Some(a), Some(b)) = (crossing(rising, qlo, origin), crossing(rising, qhi, origin)) else {
        return Elastic::default();
    };
    let de = b.0 - a.0;
    if de <= 0.0 {
        return Elastic::default();
    }
    Elastic {
        youngs_modulus_gpa: Some((qhi - qlo) / de / 1e3),
        poisson_ratio: match (a.1, b.1) {
            (Some(la), Some(lb)) => Some(-(lb - la) / de),
            _ => None,
        },
    }
}

/// (axial strain, lateral strain) from `origin` where q first reaches `level` [MPa] from below,
/// interpolated linearly between the two points around it.
pub fn crossing<P: CurveSample>(
    rising: &[P],
    level: f64,
    (e0, l0): (f64, f64),
) -> Option<(f64, Option<f64>)> {
    for w in rising.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let (qa, qb) = (a.deviatoric_stress_mpa(), b.deviatoric_stress_mpa());
        if qa < level && qb >= level {
            let t = (level - qa) / (qb - qa);
            let eps = a.axial_strain() + t * (b.axial_strain() - a.axial_strain()) - e0;
            let lat = match (a.lateral_strain(), b.lateral_strain()) {
                (Some(la), Some(lb)) => Some(la + t * (lb - la) - l0),
                _ => None,
            };
            return Some((eps, lat));
        }
    }
    None
}

/// [`Modulus::SecantFromFirstPoint`].
fn secant_from_first_point<P: CurveSample>(rising: &[P], q_peak: f64, level: f64) -> Elastic {
    let mut out = Elastic::default();
    let p0 = &rising[0];
    let q0 = p0.deviatoric_stress_mpa();
    let target = q0.min(level * q_peak) * (1.0 - level) + level * q_peak;
    let Some(k) = (1..rising.len()).find(|&k| rising[k].deviatoric_stress_mpa() >= target) else {
        return out;
    };
    let (a, b) = (&rising[k - 1], &rising[k]);
    let dq = b.deviatoric_stress_mpa() - a.deviatoric_stress_mpa();
    let t = if dq > 0.0 {
        ((target - a.deviatoric_stress_mpa()) / dq).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let eps = a.axial_strain() + t * (b.axial_strain() - a.axial_strain());
    let de = eps - p0.axial_strain();
    if de > 0.0 {
        out.youngs_modulus_gpa = Some((target - q0) / de * 1e-3);
        if let (Some(la), Some(lb), Some(l0)) =
            (a.lateral_strain(), b.lateral_strain(), p0.lateral_strain())
        {
            let lat = la + t * (lb - la);
            out.poisson_ratio = Some(-(lat - l0) / de);
        }
    }
    out
}

/// Secant modulus q(ε)/ε [GPa] at axial strain `eps` (measured from `e0`), q interpolated
/// linearly between the first two points that bracket it; None when `curve` does not reach it.
fn secant_at_axial_strain<P: CurveSample>(curve: &[P], e0: f64, eps: f64) -> Option<f64> {
    for w in curve.windows(2) {
        let (a, b) = (w[0].axial_strain() - e0, w[1].axial_strain() - e0);
        if a < eps && b >= eps {
            let t = (eps - a) / (b - a);
            let (qa, qb) = (w[0].deviatoric_stress_mpa(), w[1].deviatoric_stress_mpa());
            let q = qa + t * (qb - qa);
            return Some(q / eps / 1e3);
        }
    }
    None
}

/// Derive the properties of one simulated record ([`SIMULATED_TANGENT50`] with the secant moduli
/// at 50 % of peak and at [`SMALL_STRAIN`]). Strains are measured from the first point. None for
/// fewer than 3 points or a non-positive peak.
pub fn curve_properties(curve: &[CurvePoint]) -> Option<CurveProperties> {
    if curve.len() < 3 {
        return None;
    }
    let d = derive(curve, &SIMULATED_TANGENT50)?;
    let q_peak = d.peak_deviatoric_stress_mpa;
    if q_peak <= 0.0 {
        return None;
    }
    let origin = SIMULATED_TANGENT50.origin.of(curve);
    let pre = &curve[..=d.peak_index];
    let secant = |m: Modulus| {
        modulus(pre, q_peak, origin, &m)
            .youngs_modulus_gpa
            .unwrap_or(f64::NAN)
    };
    let peak_confirmed = curve[d.peak_index..]
        .iter()
        .any(|p| p.deviatoric_stress_mpa < 0.95 * q_peak);
    Some(CurveProperties {
        peak_deviatoric_stress_mpa: q_peak,
        axial_strain_at_peak: d.axial_strain_at_peak,
        youngs_modulus_tangent50_gpa: d.elastic.youngs_modulus_gpa.unwrap_or(f64::NAN),
        youngs_modulus_secant50_gpa: secant(Modulus::SecantToLevel { level: 0.5 }),
        youngs_modulus_secant_0p1pct_strain_gpa: secant(Modulus::SecantAtStrain {
            strain: SMALL_STRAIN,
        }),
        poisson_ratio: d.elastic.poisson_ratio.unwrap_or(f64::NAN),
        peak_index: d.peak_index,
        peak_confirmed,
    })
}

/// Mohr–Coulomb envelope fitted to (σ3, σ1) peak pairs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct MohrCoulombFit {
    /// Cohesion c [MPa].
    pub cohesion_mpa: f64,
    /// Friction angle φ [degrees].
    pub friction_angle_deg: f64,
    /// Intercept a of σ1 = a + b·σ3 (the fitted UCS) [MPa].
    pub intercept_mpa: f64,
    /// Slope b (passive pressure coefficient) [-].
    pub slope: f64,
    /// Root-mean-square residual of σ1 [MPa].
    pub rms_residual_mpa: f64,
    /// Number of tests used.
    pub tests: usize,
}

/// Fit σ1 = a + b·σ3 to peaks; needs at least two distinct confinements and b > 1.
pub fn mohr_coulomb(sigma3_mpa: &[f64], sigma1_mpa: &[f64]) -> Option<MohrCoulombFit> {
    let (b, a) = linear_fit(sigma3_mpa, sigma1_mpa)?;
    if b <= 1.0 {
        return None;
    }
    let sin_phi = (b - 1.0) / (b + 1.0);
    let phi = sin_phi.asin();
    let c = a * (1.0 - sin_phi) / (2.0 * phi.cos());
    let n = sigma3_mpa.len();
    let rms = (sigma3_mpa
        .iter()
        .zip(sigma1_mpa)
        .map(|(s3, s1)| (s1 - (a + b * s3)).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    Some(MohrCoulombFit {
        cohesion_mpa: c,
        friction_angle_deg: phi.to_degrees(),
        intercept_mpa: a,
        slope: b,
        rms_residual_mpa: rms,
        tests: n,
    })
}

/// (ε_a [-], q [MPa], ε_l [-]) as a curve sample, for the unit tests of curve procedures.
#[cfg(test)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct P(pub f64, pub f64, pub Option<f64>);

#[cfg(test)]
impl CurveSample for P {
    fn axial_strain(&self) -> f64 {
        self.0
    }
    fn deviatoric_stress_mpa(&self) -> f64 {
        self.1
    }
    fn lateral_strain(&self) -> Option<f64> {
        self.2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Option<f64>, b: f64) -> bool {
        a.is_some_and(|a| (a - b).abs() <= 1e-9 * b.abs().max(1.0))
    }

    #[test]
    fn equal_maxima_pick_the_first_or_the_last() {
        let c = [0.0, 1.0, 2.0, 2.0, 1.0].map(|q| P(q, q, None));
        assert_eq!(peak(&c, PeakPick::FirstOfEqual), Some((2, 2.0)));
        assert_eq!(peak(&c, PeakPick::LastOfEqual), Some((3, 2.0)));
        assert_eq!(peak::<P>(&[], PeakPick::FirstOfEqual), None);
    }

    #[test]
    fn coarse_curves_get_the_chord_only_where_the_definition_allows_it() {
        // No point inside 4.8–7.2 MPa: crossings at ε = 0.0017 and 0.0023, E = 2.4/0.0006 MPa.
        let c = [(0.0, 0.0), (0.001, 2.0), (0.003, 10.0), (0.004, 12.0)]
            .map(|(e, q)| P(e, q, Some(-0.25 * e)));
        let m = derive(&c, &MEASURED_TANGENT50).unwrap();
        assert!(close(m.elastic.youngs_modulus_gpa, 4.0), "{m:?}");
        assert!(close(m.elastic.poisson_ratio, 0.25), "{m:?}");
        let s = derive(&c, &SIMULATED_TANGENT50).unwrap();
        assert_eq!(s.elastic, Elastic::default());
    }

    #[test]
    fn secant30_and_tangent50_of_a_straight_line_agree() {
        // q = 10 GPa × (ε − 0.001), ν = 0.2, peak at the last point.
        let c: Vec<P> = (0..=20)
            .map(|k| {
                let e = 0.001 + k as f64 * 1e-4;
                P(e, 1e4 * (e - 0.001), Some(-0.2 * (e - 0.001)))
            })
            .collect();
        for def in [SECANT30, MEASURED_TANGENT50, SIMULATED_TANGENT50] {
            let d = derive(&c, &def).unwrap();
            assert!(close(d.elastic.youngs_modulus_gpa, 10.0), "{def:?}: {d:?}");
            assert!(close(d.elastic.poisson_ratio, 0.2), "{def:?}: {d:?}");
        }
        // Strain at peak: as written, or from the first point.
        let written = derive(&c, &SECANT30).unwrap().axial_strain_at_peak;
        let shifted = derive(&c, &SIMULATED_TANGENT50)
            .unwrap()
            .axial_strain_at_peak;
        assert!((written - 0.003).abs() < 1e-12 && (shifted - 0.002).abs() < 1e-12);
        let at_strain = modulus(
            &c,
            20.0,
            StrainOrigin::FirstPoint.of(&c),
            &Modulus::SecantAtStrain { strain: 1e-3 },
        );
        assert!(close(at_strain.youngs_modulus_gpa, 10.0), "{at_strain:?}");
    }
}

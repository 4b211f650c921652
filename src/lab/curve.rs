//! Macro properties from a stress–strain record (rock-mechanics conventions, compression positive).
//!
//! - Peak: maximum deviatoric stress q = σ1 − σ3 [MPa] and the axial strain at it.
//! - Young's modulus, **tangent at 50 % of peak** (ISRM suggested method): least-squares slope of q
//!   against axial strain over the pre-peak points with 40 % ≤ q/q_peak ≤ 60 %; **secant at 50 %**:
//!   q₅₀/ε_a(q₅₀) with ε_a interpolated where q first reaches 50 % of peak.
//! - Young's modulus, **secant at 0.1 % axial strain**: q(ε_a = 10⁻³)/10⁻³, q interpolated
//!   linearly between the two recorded points around ε_a = 10⁻³ (NaN when the curve peaks or ends
//!   before). It is the small-strain (elastic-range) stiffness: in the bonded specimens here less
//!   than 1 % of the bonds break between the start of loading and 0.1 % strain, whereas at
//!   σ3 = 6–9 MPa the 50 %-of-peak point falls where bonds break in bursts and the curve is nearly
//!   flat, so E50 there changes by several per cent with any perturbation (the loading rate in
//!   docs/benchmarks.md).
//! - Poisson's ratio ν = −dε_lat/dε_ax over the same window (ε_lat negative when the specimen
//!   bulges).
//! - Mohr–Coulomb fit to peaks: σ1 = a + b·σ3 by least squares, then
//!   φ = asin((b − 1)/(b + 1)) and c = a·(1 − sin φ)/(2 cos φ) (Jaeger, Cook & Zimmerman 2007 §4.6).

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

/// Axial strain of the small-strain secant modulus [-] (0.1 %).
pub const SMALL_STRAIN: f64 = 1e-3;

/// Secant modulus q(ε)/ε [GPa] at axial strain `eps` (measured from `e0`), q interpolated
/// linearly between the first two points that bracket it; NaN when `curve` does not reach it.
fn secant_at_axial_strain(curve: &[CurvePoint], e0: f64, eps: f64) -> f64 {
    for w in curve.windows(2) {
        let (a, b) = (w[0].axial_strain - e0, w[1].axial_strain - e0);
        if a < eps && b >= eps {
            let t = (eps - a) / (b - a);
            let q = w[0].deviatoric_stress_mpa
                + t * (w[1].deviatoric_stress_mpa - w[0].deviatoric_stress_mpa);
            return q / eps / 1e3;
        }
    }
    f64::NAN
}

/// Derive the properties of one curve. Strains are measured from the first point.
pub fn curve_properties(curve: &[CurvePoint]) -> Option<CurveProperties> {
    if curve.len() < 3 {
        return None;
    }
    let (peak_index, peak) = curve.iter().enumerate().max_by(|a, b| {
        a.1.deviatoric_stress_mpa
            .total_cmp(&b.1.deviatoric_stress_mpa)
    })?;
    let q_peak = peak.deviatoric_stress_mpa;
    if q_peak <= 0.0 {
        return None;
    }
    let e0 = curve[0].axial_strain;
    let l0 = curve[0].lateral_strain;
    let pre = &curve[..=peak_index];
    let window: Vec<&CurvePoint> = pre
        .iter()
        .filter(|p| {
            let f = p.deviatoric_stress_mpa / q_peak;
            (0.4..=0.6).contains(&f)
        })
        .collect();
    let (tangent, nu) = if window.len() >= 2 {
        let x: Vec<f64> = window.iter().map(|p| p.axial_strain - e0).collect();
        let q: Vec<f64> = window.iter().map(|p| p.deviatoric_stress_mpa).collect();
        let l: Vec<f64> = window.iter().map(|p| p.lateral_strain - l0).collect();
        let e = linear_fit(&x, &q).map(|f| f.0 / 1e3).unwrap_or(f64::NAN);
        let nu = linear_fit(&x, &l).map(|f| -f.0).unwrap_or(f64::NAN);
        (e, nu)
    } else {
        (f64::NAN, f64::NAN)
    };
    let half = 0.5 * q_peak;
    let mut secant = f64::NAN;
    for w in pre.windows(2) {
        let (a, b) = (w[0], w[1]);
        if a.deviatoric_stress_mpa < half && b.deviatoric_stress_mpa >= half {
            let t = (half - a.deviatoric_stress_mpa)
                / (b.deviatoric_stress_mpa - a.deviatoric_stress_mpa);
            let eps = a.axial_strain + t * (b.axial_strain - a.axial_strain) - e0;
            if eps > 0.0 {
                secant = half / eps / 1e3;
            }
            break;
        }
    }
    let secant_small = secant_at_axial_strain(pre, e0, SMALL_STRAIN);
    let peak_confirmed = curve[peak_index..]
        .iter()
        .any(|p| p.deviatoric_stress_mpa < 0.95 * q_peak);
    Some(CurveProperties {
        peak_deviatoric_stress_mpa: q_peak,
        axial_strain_at_peak: peak.axial_strain - e0,
        youngs_modulus_tangent50_gpa: tangent,
        youngs_modulus_secant50_gpa: secant,
        youngs_modulus_secant_0p1pct_strain_gpa: secant_small,
        poisson_ratio: nu,
        peak_index,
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

//! Macro-property extraction on closed-form curves, and the Mohr–Coulomb fit on the paper's own
//! experimental peaks (which must give back the paper's c and φ).

use approx::assert_relative_eq;
use rockdem::lab::curve::{CurvePoint, curve_properties, mohr_coulomb};

fn point(eps: f64, q: f64, lat: f64) -> CurvePoint {
    CurvePoint {
        step: 0,
        time_s: 0.0,
        axial_strain: eps,
        lateral_strain: lat,
        volumetric_strain: eps + 2.0 * lat,
        deviatoric_stress_mpa: q,
        axial_stress_mpa: q,
        confining_stress_mpa: 0.0,
        cracks_tensile: 0,
        cracks_shear: 0,
        unbalanced_force_ratio: 0.0,
    }
}

#[test]
fn linear_elastic_brittle_curve_gives_its_modulus_and_poisson_ratio() {
    // E = 5 GPa, ν = 0.25, peak 20 MPa at ε = 0.004, then a drop.
    let e_mpa = 5000.0;
    let mut c: Vec<CurvePoint> = (0..=40)
        .map(|k| {
            let eps = k as f64 * 1e-4;
            point(eps, e_mpa * eps, -0.25 * eps)
        })
        .collect();
    c.push(point(0.0041, 10.0, -0.002));
    let p = curve_properties(&c).unwrap();
    assert_relative_eq!(p.peak_deviatoric_stress_mpa, 20.0, max_relative = 1e-12);
    assert_relative_eq!(p.axial_strain_at_peak, 0.004, max_relative = 1e-12);
    assert_relative_eq!(p.youngs_modulus_tangent50_gpa, 5.0, max_relative = 1e-9);
    assert_relative_eq!(p.youngs_modulus_secant50_gpa, 5.0, max_relative = 1e-9);
    assert_relative_eq!(
        p.youngs_modulus_secant_0p1pct_strain_gpa,
        5.0,
        max_relative = 1e-9
    );
    assert_relative_eq!(p.poisson_ratio, 0.25, max_relative = 1e-9);
    assert!(p.peak_confirmed);
}

#[test]
fn secant_is_below_tangent_for_a_concave_up_start() {
    // Initial compaction: q = E·(ε − ε0) after a soft toe.
    let c: Vec<CurvePoint> = (0..=60)
        .map(|k| {
            let eps = k as f64 * 1e-4;
            let q = if eps < 0.001 {
                1000.0 * eps
            } else {
                1.0 + 5000.0 * (eps - 0.001)
            };
            point(eps, q, 0.0)
        })
        .collect();
    let p = curve_properties(&c).unwrap();
    assert!(!p.peak_confirmed, "no drop: peak is the last point");
    assert_relative_eq!(p.youngs_modulus_tangent50_gpa, 5.0, max_relative = 1e-9);
    assert!(p.youngs_modulus_secant50_gpa < 0.9 * p.youngs_modulus_tangent50_gpa);
    // At 0.1 % strain the curve is at the end of its toe: q = 1 MPa, so 1 GPa.
    assert_relative_eq!(
        p.youngs_modulus_secant_0p1pct_strain_gpa,
        1.0,
        max_relative = 1e-9
    );
}

#[test]
fn small_strain_modulus_interpolates_between_records_and_is_nan_before_reaching_it() {
    // Records every 0.03 % strain on q = 4000·ε + 2e6·ε² (MPa): 0.1 % falls between 0.09 % and
    // 0.12 %, where linear interpolation of q gives 4000·ε + 2e6·(0.0009 + 0.0012)·ε − 2e6·0.0009·0.0012.
    let c: Vec<CurvePoint> = (0..=20)
        .map(|k| {
            let eps = k as f64 * 3e-4;
            point(eps, 4000.0 * eps + 2e6 * eps * eps, 0.0)
        })
        .collect();
    let p = curve_properties(&c).unwrap();
    let q_interp = 4000.0 * 1e-3 + 2e6 * (0.0009 + 0.0012) * 1e-3 - 2e6 * 0.0009 * 0.0012;
    assert_relative_eq!(
        p.youngs_modulus_secant_0p1pct_strain_gpa,
        q_interp / 1e-3 / 1e3,
        max_relative = 1e-9
    );
    // A brittle curve that peaks at 0.05 % strain has no small-strain secant at 0.1 %.
    let mut brittle: Vec<CurvePoint> = (0..=5)
        .map(|k| point(k as f64 * 1e-4, k as f64, 0.0))
        .collect();
    brittle.push(point(0.0006, 1.0, 0.0));
    brittle.push(point(0.0015, 0.5, 0.0));
    let b = curve_properties(&brittle).unwrap();
    assert!(b.youngs_modulus_secant_0p1pct_strain_gpa.is_nan());
}

#[test]
fn mohr_coulomb_fit_reproduces_the_papers_experimental_c_and_phi() {
    // Paper §2.2: peaks 22.39/33.82/46.14 MPa (deviatoric) at σ3 = 3/6/9 MPa → c = 2.30 MPa,
    // φ = 41.62°. Least squares on σ1 = a + bσ3 gives 41.63° and 2.33 MPa: the paper's peaks are
    // rounded to 0.01 MPa (≈0.01° of φ) and it may have fitted Mohr circles instead, so the
    // tolerances are 0.02° and 0.03 MPa.
    let s3 = [3.0, 6.0, 9.0];
    let q = [22.39, 33.82, 46.14];
    let s1: Vec<f64> = s3.iter().zip(q).map(|(a, b)| a + b).collect();
    let f = mohr_coulomb(&s3, &s1).unwrap();
    assert!(
        (f.friction_angle_deg - 41.62).abs() < 0.02,
        "φ = {}",
        f.friction_angle_deg
    );
    assert!(
        (f.cohesion_mpa - 2.30).abs() < 0.03,
        "c = {}",
        f.cohesion_mpa
    );
    assert!(f.rms_residual_mpa < 0.5);
}

#[test]
fn mohr_coulomb_fit_is_exact_on_an_exact_envelope() {
    let (c, phi) = (5.0_f64, 35.0_f64.to_radians());
    let b = (1.0 + phi.sin()) / (1.0 - phi.sin());
    let a = 2.0 * c * phi.cos() / (1.0 - phi.sin());
    let s3 = [0.0, 2.0, 5.0, 10.0];
    let s1: Vec<f64> = s3.iter().map(|s| a + b * s).collect();
    let f = mohr_coulomb(&s3, &s1).unwrap();
    assert_relative_eq!(f.cohesion_mpa, 5.0, max_relative = 1e-12);
    assert_relative_eq!(f.friction_angle_deg, 35.0, max_relative = 1e-12);
    assert!(f.rms_residual_mpa < 1e-12);
}

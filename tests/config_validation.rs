//! Bad input is rejected before a run with the field name, the value and the allowed range.

use rockdem::lab::config::{EngineConfig, MaterialConfig};

fn material_err(f: impl FnOnce(&mut MaterialConfig)) -> String {
    let mut m = MaterialConfig::default();
    f(&mut m);
    m.validate().unwrap_err().to_string()
}

fn engine_err(f: impl FnOnce(&mut EngineConfig)) -> String {
    let mut e = EngineConfig::default();
    f(&mut e);
    e.validate().unwrap_err().to_string()
}

#[test]
fn defaults_are_valid() {
    MaterialConfig::default().validate().unwrap();
    EngineConfig::default().validate().unwrap();
}

#[test]
fn negative_stiffness_is_rejected_by_name() {
    let msg = material_err(|m| m.contact_modulus_gpa = -1.0);
    assert!(
        msg.contains("contact_modulus_gpa") && msg.contains("-1"),
        "{msg}"
    );
    let msg = material_err(|m| m.bond_stiffness_ratio = 0.0);
    assert!(msg.contains("bond_stiffness_ratio"), "{msg}");
}

#[test]
fn friction_angle_of_ninety_degrees_or_more_is_rejected() {
    for phi in [90.0, 120.0] {
        let msg = material_err(|m| m.bond_friction_angle_deg = phi);
        assert!(
            msg.contains("bond_friction_angle_deg") && msg.contains("90"),
            "{msg}"
        );
    }
}

#[test]
fn non_positive_bond_radius_multiplier_is_rejected() {
    for lam in [0.0, -0.5] {
        let msg = material_err(|m| m.bond_radius_multiplier = lam);
        assert!(msg.contains("bond_radius_multiplier"), "{msg}");
    }
}

#[test]
fn damping_outside_zero_one_is_rejected() {
    for a in [1.0, -0.1, 1.5] {
        let msg = engine_err(|e| e.local_damping = a);
        assert!(
            msg.contains("local_damping") && msg.contains("[0, 1)"),
            "{msg}"
        );
    }
}

#[test]
fn nan_is_rejected_everywhere() {
    let msg = material_err(|m| m.friction = f64::NAN);
    assert!(msg.contains("friction") && msg.contains("NaN"), "{msg}");
    let msg = material_err(|m| m.bond_cohesion_mpa = f64::NAN);
    assert!(msg.contains("bond_cohesion_mpa"), "{msg}");
    let msg = engine_err(|e| e.timestep_s = Some(f64::NAN));
    assert!(msg.contains("timestep_s"), "{msg}");
}

#[test]
fn moment_factor_outside_unit_interval_is_rejected() {
    let msg = material_err(|m| m.moment_contribution_factor = 1.5);
    assert!(
        msg.contains("moment_contribution_factor") && msg.contains("[0, 1]"),
        "{msg}"
    );
}

#[test]
fn density_scaling_without_target_step_is_rejected() {
    let msg = engine_err(|e| e.density_scaling = true);
    assert!(
        msg.contains("timestep_s") && msg.contains("density_scaling"),
        "{msg}"
    );
}

#[test]
fn unknown_key_is_rejected_by_name() {
    let err =
        toml::from_str::<MaterialConfig>("bond_cohesion_mpa = 5.0\nbond_cohesoin_mpa = 5.0\n")
            .unwrap_err()
            .to_string();
    assert!(err.contains("bond_cohesoin_mpa"), "{err}");
    let err = toml::from_str::<EngineConfig>("dampnig = 0.7\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("dampnig"), "{err}");
}

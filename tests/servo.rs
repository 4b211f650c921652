//! The lateral boundary (rigid cylinder with a radius servo) reaches and holds a confining stress,
//! also while the specimen is loaded axially.

mod common;

use rockdem::engine::step::BondRule;
use rockdem::engine::walls::{Wall, WallArea, WallMotion, WallShape};
use rockdem::engine::{Simulation, SimulationBuilder, V3};

const D: f64 = 10e-3;
const H: f64 = 14e-3;

fn servo(target_pa: f64) -> WallMotion {
    WallMotion::Servo {
        target_stress_pa: target_pa,
        relaxation: 0.2,
        max_speed_m_s: 0.5,
    }
}

/// Unbonded lattice specimen with all three walls servo-controlled to `target_pa` (isotropic).
fn confined(target_pa: f64) -> Simulation {
    let r = 0.6e-3;
    let (pos, rad) = common::lattice_cylinder(D, H, r, 4);
    let mat = common::material(|m| {
        m.friction = 0.5;
        m.bond_tensile_strength_mpa = 50.0;
        m.bond_cohesion_mpa = 50.0;
    });
    let eng = common::engine(|e| e.threads = 2);
    let walls = vec![
        Wall::new(
            "bottom",
            WallShape::Plane {
                point: V3::zeros(),
                normal: V3::z(),
            },
        )
        .with_area(WallArea::CylinderSection(2))
        .with_motion(servo(target_pa)),
        Wall::new(
            "top",
            WallShape::Plane {
                point: V3::new(0.0, 0.0, H),
                normal: -V3::z(),
            },
        )
        .with_area(WallArea::CylinderSection(2))
        .with_motion(servo(target_pa)),
        Wall::new(
            "sleeve",
            WallShape::Cylinder {
                center_x: 0.0,
                center_y: 0.0,
                radius: 0.5 * D,
            },
        )
        .with_area(WallArea::CylinderLateral { bottom: 0, top: 1 })
        .with_motion(servo(target_pa)),
    ];
    SimulationBuilder::new(mat, eng, pos, rad)
        .walls(walls)
        .build()
        .unwrap()
}

fn stats(sim: &mut Simulation, steps: usize, wall: usize) -> (f64, f64) {
    let mut s = Vec::with_capacity(steps);
    for _ in 0..steps {
        sim.step().unwrap();
        s.push(sim.walls[wall].stress());
    }
    let mean = s.iter().sum::<f64>() / s.len() as f64;
    let max_dev = s.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max);
    (mean, max_dev)
}

#[test]
fn sleeve_servo_reaches_and_holds_confining_stress() {
    let target = 2e6;
    let mut sim = confined(target);
    assert!(sim.particles.len() > 100);
    sim.run(26_000).unwrap();
    let (mean, dev) = stats(&mut sim, 2000, 2);
    // Tolerance: 2 % on the mean, 5 % peak deviation (discrete contacts appear and vanish).
    assert!(
        (mean - target).abs() < 0.02 * target,
        "mean σ3 = {mean:.4e} Pa, target {target:.4e}"
    );
    assert!(dev < 0.05 * target, "σ3 fluctuates by {dev:.3e} Pa");
    assert!(sim.walls[2].contacts > 20);
}

#[test]
fn sleeve_servo_holds_confinement_during_axial_loading() {
    let target = 1e6;
    // Consolidate unbonded, then bond the dense packing (gap ≤ 0.05·r) and load axially.
    let mut loose = confined(target);
    loose.run(26_000).unwrap();
    let mut walls = loose.walls.clone();
    walls[1].motion = WallMotion::Velocity(V3::new(0.0, 0.0, -0.1));
    walls[0].motion = WallMotion::Fixed;
    let mut sim = SimulationBuilder::new(
        loose.material,
        loose.params,
        loose.particles.position.clone(),
        loose.particles.radius.clone(),
    )
    .walls(walls)
    .bonds(BondRule::GapTolerance(0.03e-3))
    .build()
    .unwrap();
    assert!(
        sim.bonds.bonds().len() > 2 * sim.particles.len(),
        "{} bonds",
        sim.bonds.bonds().len()
    );
    sim.run(500).unwrap();
    let axial0 = sim.walls[1].stress();
    let (mean, dev) = stats(&mut sim, 8000, 2);
    let axial1 = sim.walls[1].stress();
    assert!(
        axial1 > axial0 + 3.0 * target,
        "axial stress must rise: {axial0:.3e} → {axial1:.3e} Pa"
    );
    assert!(
        (mean - target).abs() < 0.03 * target,
        "mean σ3 = {mean:.4e} Pa during loading"
    );
    assert!(
        dev < 0.10 * target,
        "σ3 fluctuates by {dev:.3e} Pa during loading"
    );
}

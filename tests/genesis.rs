use rockdem::config::{EngineConfig, MaterialConfig};
use rockdem::genesis::*;

#[test]
#[ignore]
fn explore() {
    let scale: f64 = std::env::var("SCALE")
        .map(|s| s.parse().unwrap())
        .unwrap_or(0.4);
    let seeds: u64 = std::env::var("SEEDS")
        .map(|s| s.parse().unwrap())
        .unwrap_or(1);
    let kind = if std::env::var("HPM").is_ok() {
        SpecimenKind::Hpm
    } else {
        SpecimenKind::Gpm
    };
    for seed in 1..=seeds {
        let cfg = SpecimenConfig {
            scale,
            kind,
            seed,
            ..Default::default()
        };
        let mat = MaterialConfig::default().validate().unwrap();
        let eng = EngineConfig {
            threads: 2,
            ..Default::default()
        }
        .validate()
        .unwrap();
        let t = std::time::Instant::now();
        let s = generate(&cfg, &mat, &eng).unwrap();
        let r = &s.report;
        println!(
            "seed {seed} n {} por {:.4} steps g{} r{} s{} conv {} ratio {:.4} walls {:.0?} bpp {:.2} cpp {:.2} float {} t {:.2?}",
            s.len(),
            s.porosity,
            r.growth_steps,
            r.relax_steps,
            r.servo_steps,
            r.converged,
            r.unbalanced_force_ratio,
            r.wall_stress_pa,
            r.bonds_per_particle,
            r.contacts_per_particle,
            r.floaters_removed,
            t.elapsed()
        );
    }
}

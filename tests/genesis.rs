use rockdem::config::{EngineConfig, MaterialConfig};
use rockdem::genesis::*;

#[test]
#[ignore]
fn explore() {
    let scale: f64 = std::env::var("SCALE").map(|s| s.parse().unwrap()).unwrap_or(0.4);
    let kind = if std::env::var("HPM").is_ok() { SpecimenKind::Hpm } else { SpecimenKind::Gpm };
    let cfg = SpecimenConfig { scale, kind, ..Default::default() };
    let mat = MaterialConfig::default().validate().unwrap();
    let eng = EngineConfig { threads: 2, ..Default::default() }.validate().unwrap();
    let t = std::time::Instant::now();
    let s = generate(&cfg, &mat, &eng).unwrap();
    println!("{:#?}", s.report);
    println!("n {} porosity {} D {} H {} bonds {} time {:?}", s.len(), s.porosity, s.diameter_m, s.height_m, s.bonds.len(), t.elapsed());
}

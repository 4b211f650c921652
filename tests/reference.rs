//! The paper's numbers file parses, has unique ids, and holds the values the reports rely on.

use rockdem::lab::reference::{get, paper, value};
use std::collections::BTreeSet;

#[test]
fn reference_file_parses_with_unique_ids_and_units() {
    let all = paper();
    assert!(all.len() > 50, "{} entries", all.len());
    let ids: BTreeSet<_> = all.iter().map(|e| e.id.clone()).collect();
    assert_eq!(ids.len(), all.len(), "duplicate ids");
    for e in &all {
        assert!(!e.unit.is_empty() && !e.section.is_empty(), "{}", e.id);
        let has_number = e.value.is_some() || (e.from.is_some() && e.to.is_some());
        assert!(
            has_number || e.note.is_some() || e.trend.is_some(),
            "{} has neither a number nor a note",
            e.id
        );
    }
}

#[test]
fn the_experimental_triaxial_numbers_are_there() {
    assert_eq!(value("exp.peak.s3_3"), Some(22.39));
    assert_eq!(value("exp.peak.s3_9"), Some(46.14));
    assert_eq!(value("exp.youngs.s3_6"), Some(4.73));
    assert_eq!(value("exp.poisson.s3_9"), Some(0.209));
    assert_eq!(value("exp.cohesion"), Some(2.30));
    assert_eq!(value("exp.friction_angle"), Some(41.62));
    assert_eq!(value("model.gpm.mean_peak_error"), Some(1.13));
    assert_eq!(value("model.gpm.mean_peak_strain_error"), Some(4.14));
    let c = get("sweep.coh.tensile_share.gpm").unwrap();
    assert_eq!((c.from, c.to), (Some(7.55), Some(40.63)));
    let s = get("cyclic.peak").unwrap();
    assert_eq!((s.from, s.to), (Some(5.70), Some(52.84)));
}

#[test]
fn gaps_are_notes_not_numbers() {
    // The friction-angle sweep range and the cyclic fit parameters are not in the text.
    let fa = get("sweep.fa.range").unwrap();
    assert!(fa.value.is_none() && fa.from.is_none() && fa.note.is_some());
    let fit = get("cyclic.fit_form").unwrap();
    assert!(fit.value.is_none() && fit.note.unwrap().contains("underdetermined"));
}

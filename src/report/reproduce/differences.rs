//! §7 and §8 of the report: the summary table as cells, and the largest relative errors
//! (rockdem − paper)/paper with the explanations of [`super::explain`].

use super::context::{part, pct};
use super::explain::explain;
use super::{Data, Row, Verdict};
use serde::Serialize;

/// Table rows: one list of cells per row.
type Cells = Vec<Vec<String>>;

pub(super) fn summary(rows: &[Row]) -> Cells {
    rows.iter()
        .map(|r| {
            vec![
                format!("`{}`{}", r.id, part(r)),
                r.quantity.clone(),
                r.paper.clone(),
                r.ours.clone(),
                pct(r.rel_error),
                format!("**{}**", r.verdict.words()),
                r.note.clone(),
            ]
        })
        .collect()
}

#[derive(Debug, Serialize)]
pub(super) struct Differences {
    largest: Vec<Difference>,
    explained: Vec<Explained>,
    not_reproduced: Vec<String>,
}

/// One of the largest relative errors.
#[derive(Debug, Serialize)]
struct Difference {
    id: String,
    part: String,
    paper: String,
    ours: String,
    error: String,
}

/// An explanation, under the first row it explains.
#[derive(Debug, Serialize)]
struct Explained {
    id: String,
    text: String,
}

pub(super) fn differences(data: &Data, rows: &[Row]) -> Differences {
    let mut big: Vec<&Row> = rows
        .iter()
        .filter(|r| r.rel_error.is_some() && r.verdict == Verdict::Differs)
        .collect();
    big.sort_by(|a, b| {
        b.rel_error
            .unwrap_or(0.0)
            .abs()
            .total_cmp(&a.rel_error.unwrap_or(0.0).abs())
    });
    big.truncate(10);
    let not_reproduced: Vec<&Row> = rows
        .iter()
        .filter(|r| r.verdict == Verdict::NotReproduced)
        .collect();
    let mut explained: Vec<Explained> = Vec::new();
    for r in big.iter().chain(&not_reproduced) {
        if let Some(t) = explain(&r.id, data)
            && !explained.iter().any(|e| e.text == t)
        {
            explained.push(Explained {
                id: r.id.clone(),
                text: t,
            });
        }
    }
    Differences {
        largest: big
            .iter()
            .map(|r| Difference {
                id: r.id.clone(),
                part: part(r),
                paper: r.paper.clone(),
                ours: r.ours.clone(),
                error: pct(r.rel_error),
            })
            .collect(),
        explained,
        not_reproduced: not_reproduced
            .iter()
            .map(|r| format!("`{}`{}", r.id, part(r)))
            .collect(),
    }
}

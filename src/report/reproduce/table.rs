//! The summary table: rockdem's side of each reference entry ([`Finding`]) turned into one or
//! more rows ([`Row`]) with relative error (rockdem − paper)/paper and a verdict.

use super::{Verdict, finite_pairs, judge_trend, parse_ranking, ranking_agreement, value_verdict};
use crate::lab::reference::Entry;
use serde::Serialize;
use std::collections::BTreeMap;

/// rockdem's side of one comparison.
#[derive(Debug, Clone, PartialEq)]
pub enum Ours {
    /// A single value (in the entry's unit).
    Value(f64),
    /// A sweep (x in the sweep's unit, y in the entry's unit): compared at its ends, by its mean
    /// (single-value entries) and by its trend.
    Sweep {
        /// Swept values.
        x: Vec<f64>,
        /// rockdem's values.
        y: Vec<f64>,
    },
    /// A ranking of names.
    Ranking(Vec<String>),
    /// A statement (needs an explicit verdict).
    Text(String),
    /// Nothing to compare: the runs are missing or failed.
    Missing(String),
}

/// rockdem's number for a reference entry, with how to judge it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The number(s).
    pub ours: Ours,
    /// False: values are shown but not judged (the note says why).
    pub comparable: bool,
    /// Verdict that replaces the automatic one of the value rows.
    pub verdict: Option<Verdict>,
    /// Note for the table.
    pub note: String,
}

impl Finding {
    /// A comparable finding.
    pub fn new(ours: Ours) -> Self {
        Self {
            ours,
            comparable: true,
            verdict: None,
            note: String::new(),
        }
    }

    /// A value.
    pub fn value(v: f64) -> Self {
        Self::new(Ours::Value(v))
    }

    /// A sweep.
    pub fn sweep(x: Vec<f64>, y: Vec<f64>) -> Self {
        Self::new(Ours::Sweep { x, y })
    }

    /// Values not judged.
    pub fn not_comparable(mut self, note: impl Into<String>) -> Self {
        self.comparable = false;
        self.add_note(note);
        self
    }

    /// Fixed verdict.
    pub fn verdict(mut self, v: Verdict) -> Self {
        self.verdict = Some(v);
        self
    }

    /// Add a note.
    pub fn note(mut self, n: impl Into<String>) -> Self {
        self.add_note(n);
        self
    }

    pub(super) fn add_note(&mut self, n: impl Into<String>) {
        let n = n.into();
        if n.is_empty() {
            return;
        }
        if !self.note.is_empty() {
            self.note.push_str("; ");
        }
        self.note.push_str(&n);
    }
}

/// One row of the summary table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Reference id.
    pub id: String,
    /// "", "from", "to", "mean" or "trend".
    pub part: String,
    /// Quantity (from the reference).
    pub quantity: String,
    /// The paper's number.
    pub paper: String,
    /// rockdem's.
    pub ours: String,
    /// (rockdem − paper)/paper.
    pub rel_error: Option<f64>,
    /// Verdict.
    pub verdict: Verdict,
    /// Note.
    pub note: String,
}

/// Value as text with about 4 significant digits ("—" if not finite).
pub fn sig(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.3e}");
    }
    let d = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let t = format!("{v:.d$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

fn with_unit(v: String, unit: &str) -> String {
    match unit {
        "-" | "" => v,
        "%" => format!("{v} %"),
        "deg" => format!("{v}°"),
        u => format!("{v} {u}"),
    }
}

fn paper_text(e: &Entry) -> String {
    match (e.value, e.from, e.to) {
        (Some(v), _, _) => with_unit(sig(v), &e.unit),
        (None, Some(a), Some(b)) => format!("{} → {}", sig(a), with_unit(sig(b), &e.unit)),
        _ => e
            .trend
            .clone()
            .map(|t| t.replace('_', " "))
            .unwrap_or_else(|| "(no value in the text)".into()),
    }
}

/// One or more table rows per reference entry (see [`Ours`]); entries without a finding get a
/// row saying why (process parameters: "input").
pub fn summary_rows(entries: &[Entry], findings: &BTreeMap<String, Finding>, tol: f64) -> Vec<Row> {
    let mut rows = Vec::new();
    for e in entries {
        let Some(f) = findings.get(&e.id) else {
            let (v, note) = if e.source == "process" {
                (
                    Verdict::Input,
                    "process parameter of the printed samples; not simulated",
                )
            } else {
                (Verdict::NotComparable, "not simulated by rockdem reproduce")
            };
            rows.push(row(e, "", paper_text(e), "—".into(), None, v, note));
            continue;
        };
        match &f.ours {
            Ours::Missing(why) => {
                rows.push(row(
                    e,
                    "",
                    paper_text(e),
                    "—".into(),
                    None,
                    Verdict::NotRun,
                    &format!(
                        "{why}{}{}",
                        if f.note.is_empty() { "" } else { "; " },
                        f.note
                    ),
                ));
            }
            Ours::Value(v) => {
                let (err, verdict) = match e.value {
                    Some(p) => value_verdict(p, *v, tol),
                    None => (None, Verdict::NotComparable),
                };
                rows.push(row(
                    e,
                    "",
                    paper_text(e),
                    with_unit(sig(*v), &e.unit),
                    err,
                    judged(f, verdict),
                    &f.note,
                ));
            }
            Ours::Sweep { x, y } => sweep_rows(e, f, x, y, tol, &mut rows),
            Ours::Ranking(r) => {
                let paper = parse_ranking(e.trend.as_deref().unwrap_or(""));
                let (same, good, total) = ranking_agreement(&paper, r);
                rows.push(row(
                    e,
                    "",
                    paper.join(" > "),
                    r.join(" > "),
                    None,
                    f.verdict.unwrap_or(if same {
                        Verdict::Reproduced
                    } else {
                        Verdict::NotReproduced
                    }),
                    &format!(
                        "{good} of {total} pairs in the paper's order{}{}",
                        if f.note.is_empty() { "" } else { "; " },
                        f.note
                    ),
                ));
            }
            Ours::Text(s) => {
                rows.push(row(
                    e,
                    "",
                    paper_text(e),
                    s.clone(),
                    None,
                    f.verdict.unwrap_or(Verdict::NotComparable),
                    &f.note,
                ));
            }
        }
    }
    rows
}

/// The rows of a sweep entry: its ends, its mean and its trend, as far as the entry states them.
fn sweep_rows(e: &Entry, f: &Finding, x: &[f64], y: &[f64], tol: f64, rows: &mut Vec<Row>) {
    let (fx, fy) = finite_pairs(x, y);
    let n0 = rows.len();
    if fx.is_empty() {
        rows.push(row(
            e,
            "",
            paper_text(e),
            "—".into(),
            None,
            Verdict::NotRun,
            &format!(
                "no finished runs{}",
                if f.note.is_empty() { "" } else { "; " }
            )
            .to_string()
            .chars()
            .chain(f.note.chars())
            .collect::<String>(),
        ));
        return;
    }
    let lo = (0..fx.len())
        .min_by(|&a, &b| fx[a].total_cmp(&fx[b]))
        .expect("non-empty");
    let hi = (0..fx.len())
        .max_by(|&a, &b| fx[a].total_cmp(&fx[b]))
        .expect("non-empty");
    if let (Some(pf), Some(pt)) = (e.from, e.to) {
        for (part, p, k) in [("from", pf, lo), ("to", pt, hi)] {
            let (err, verdict) = value_verdict(p, fy[k], tol);
            rows.push(row(
                e,
                part,
                with_unit(sig(p), &e.unit),
                format!("{} (at x = {})", with_unit(sig(fy[k]), &e.unit), sig(fx[k])),
                err,
                judged(f, verdict),
                &f.note,
            ));
        }
    }
    if let Some(p) = e.value {
        let m = fy.iter().sum::<f64>() / fy.len() as f64;
        let (err, verdict) = value_verdict(p, m, tol);
        rows.push(row(
            e,
            "mean",
            with_unit(sig(p), &e.unit),
            format!("{} (mean of {})", with_unit(sig(m), &e.unit), fy.len()),
            err,
            judged(f, verdict),
            &f.note,
        ));
    }
    if let Some(t) = &e.trend {
        let j = judge_trend(t, e.from, e.to, &fx, &fy);
        let best = j
            .best
            .map(|b| format!(" [best {:?}, R² = {:.3}]", b.form, b.r2))
            .unwrap_or_default();
        rows.push(row(
            e,
            "trend",
            t.replace('_', " "),
            format!("{}{best}", j.text),
            None,
            j.verdict,
            &f.note,
        ));
    }
    if rows.len() == n0 {
        rows.push(row(
            e,
            "",
            paper_text(e),
            format!("{} → {}", sig(fy[lo]), with_unit(sig(fy[hi]), &e.unit)),
            None,
            f.verdict.unwrap_or(Verdict::NotComparable),
            &f.note,
        ));
    }
}

fn row(
    e: &Entry,
    part: &str,
    paper: String,
    ours: String,
    rel_error: Option<f64>,
    verdict: Verdict,
    note: &str,
) -> Row {
    Row {
        id: e.id.clone(),
        part: part.into(),
        quantity: e.quantity.clone(),
        paper,
        ours,
        rel_error,
        verdict,
        note: note.to_string(),
    }
}

/// A value verdict as the finding allows it: its fixed verdict, else `v` when comparable.
fn judged(f: &Finding, v: Verdict) -> Verdict {
    if let Some(o) = f.verdict {
        o
    } else if f.comparable {
        v
    } else {
        Verdict::NotComparable
    }
}

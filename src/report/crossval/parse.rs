//! Reading what an engine wrote: `curve.csv` with rockdem's columns
//! ([`crate::lab::output::CURVE_HEADER`]), YADE's `status.json` and JCFpm crack file, LIGGGHTS'
//! `status.txt` (key=value lines), and the tail of an engine's log for messages.

use crate::decks::Deck;
use crate::error::{Context, Result};
use crate::lab::curve::CurvePoint;
use crate::{bail, err};
use std::path::Path;

/// The last `n` non-blank lines of a log file (empty if unreadable).
pub(super) fn last_lines(path: &Path, n: usize) -> String {
    let text = std::fs::read(path)
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let start = lines.len().saturating_sub(n);
    lines[start..].join("\n")
}

/// Parse a `curve.csv` with rockdem's columns ([`crate::lab::output::CURVE_HEADER`]).
pub fn parse_curve(path: &Path) -> Result<Vec<CurvePoint>> {
    let mut rd =
        csv::Reader::from_path(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut out = Vec::new();
    for (k, row) in rd.deserialize::<CurvePoint>().enumerate() {
        let p =
            row.with_context(|| format!("{}: row {} is not a curve point", path.display(), k + 2))?;
        out.push(p);
    }
    if out.len() < 3 {
        bail!(
            "{}: {} curve point(s); at least 3 are needed",
            path.display(),
            out.len()
        );
    }
    Ok(out)
}

/// Count JCFpm crack-file entries (tensile, shear) at iteration ≥ `from_iter`.
/// File: header `iter time p0 p1 p2 type size norm0 norm1 norm2 nrg onJnt`, type 1 tensile, 2 shear.
pub fn parse_yade_cracks(path: &Path, from_iter: u64) -> Result<(u64, u64)> {
    if !path.exists() {
        return Ok((0, 0));
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let (mut t, mut s) = (0, 0);
    for (k, line) in text.lines().enumerate() {
        let v: Vec<&str> = line.split_whitespace().collect();
        if v.is_empty() || v[0] == "iter" {
            continue;
        }
        let bad = || {
            err!(
                "{}: line {} is not a crack record: {line:?}",
                path.display(),
                k + 1
            )
        };
        if v.len() < 6 {
            return Err(bad());
        }
        let iter: u64 = v[0].parse().map_err(|_| bad())?;
        if iter < from_iter {
            continue;
        }
        match v[5] {
            "1" => t += 1,
            "2" => s += 1,
            _ => return Err(bad()),
        }
    }
    Ok((t, s))
}

/// Parse LIGGGHTS' `status.txt` (key=value lines).
pub fn parse_status_txt(path: &Path) -> Result<std::collections::BTreeMap<String, String>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(text
        .lines()
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect())
}

/// Why an engine's outputs could not be read: the run failed (its own status says so, or it
/// wrote none), or it wrote something unreadable.
pub(super) enum ParseError {
    /// The run failed.
    Failed(String),
    /// Its output is not readable.
    Unparsable(String),
}

/// Curve, (tensile, shear) loading cracks if the engine has them, total and consolidation steps.
pub(super) type Parsed = (
    Vec<CurvePoint>,
    Option<(u64, u64)>,
    Option<u64>,
    Option<u64>,
);

/// Read a YADE deck's `status.json`, `curve.csv` and `cracks_yade.txt`.
pub(super) fn parse_yade_outputs(
    dir: &Path,
    deck: &Deck,
) -> std::result::Result<Parsed, ParseError> {
    let status_path = dir.join("status.json");
    let status: serde_json::Value = std::fs::read_to_string(&status_path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| {
            ParseError::Failed(format!(
                "YADE wrote no readable {}; last lines of {}:\n{}",
                status_path.display(),
                deck.log,
                last_lines(&dir.join(&deck.log), 12)
            ))
        })?;
    if status["state"] != "done" {
        return Err(ParseError::Failed(format!(
            "YADE run ended in state {} ({}); last lines of {}:\n{}",
            status["state"],
            status["error"].as_str().unwrap_or("no error message"),
            deck.log,
            last_lines(&dir.join(&deck.log), 8)
        )));
    }
    let curve = parse_curve(&dir.join("curve.csv"))
        .map_err(|e| ParseError::Unparsable(format!("{e:#}")))?;
    let from = status["load_start_iter"].as_u64().unwrap_or(0);
    let cracks = parse_yade_cracks(&dir.join("cracks_yade.txt"), from)
        .map_err(|e| ParseError::Unparsable(format!("{e:#}")))?;
    Ok((
        curve,
        Some(cracks),
        status["steps"].as_u64(),
        status["consolidation_steps"].as_u64(),
    ))
}

/// Read a LIGGGHTS deck's `status.txt` and `curve.csv`.
pub(super) fn parse_liggghts_outputs(
    dir: &Path,
    deck: &Deck,
) -> std::result::Result<Parsed, ParseError> {
    let status_path = dir.join("status.txt");
    let st = parse_status_txt(&status_path).map_err(|_| {
        ParseError::Failed(format!(
            "LIGGGHTS wrote no {}; last lines of {}:\n{}",
            status_path.display(),
            deck.log,
            last_lines(&dir.join(&deck.log), 12)
        ))
    })?;
    if st.get("state").map(String::as_str) != Some("done") {
        return Err(ParseError::Failed(format!(
            "LIGGGHTS run ended in state {} ({}); last lines of {}:\n{}",
            st.get("state").map(String::as_str).unwrap_or("?"),
            st.get("error")
                .map(String::as_str)
                .unwrap_or("no error message"),
            deck.log,
            last_lines(&dir.join(&deck.log), 8)
        )));
    }
    let curve = parse_curve(&dir.join("curve.csv"))
        .map_err(|e| ParseError::Unparsable(format!("{e:#}")))?;
    let num = |k: &str| {
        st.get(k)
            .and_then(|v| v.parse::<f64>().ok())
            .map(|v| v as u64)
    };
    Ok((curve, None, num("steps"), num("consolidation_steps")))
}

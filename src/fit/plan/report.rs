//! What a fit writes: `fit.json` (everything), `report.md` (the tables), `convergence.svg` (best
//! misfit so far against evaluations) and one calibrated config per kind, `<kind>-<name>.toml`,
//! whose header records the command, the data, the misfit with its replicate scatter, and which
//! values were fitted and which were held.

use super::FitResult;
use super::objective::Evaluation;
use super::schema::{Resolved, kind_name};
use crate::error::Result;
use crate::lab::params::set_parameter;
use crate::lab::study::RunConfig;
use crate::report::plot::{Plot, Series};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// First line of a config written by `rockdem fit`.
pub const FIT_HEADER: &str = "# Calibrated by `rockdem fit`";

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = if v.len() >= 2 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, sd)
}

fn cell(mean: Option<f64>, sd: Option<f64>) -> String {
    match (mean, sd) {
        (Some(m), Some(s)) => format!("{} ± {}", sig(m), sig(s)),
        (Some(m), None) => sig(m),
        _ => "–".into(),
    }
}

fn sig(v: f64) -> String {
    crate::report::reproduce::sig(v)
}

fn pct(e: f64) -> String {
    format!("{:+.1} %", 100.0 * e)
}

/// Parameters, targets, scatter and budget as plain Markdown.
pub fn summary_text(plan: &Resolved, r: &FitResult) -> String {
    let best = r.search.best();
    let start = r.search.start();
    let mut s = String::new();
    let p = &plan.plan;
    let _ = writeln!(
        s,
        "fit `{}`: {} evaluation(s) in the search ({:?}), {} finalist(s) on {} packing(s); {} \
         simulation(s) run, {} read from the cache; {} s on {} worker(s); specimen scale {}.\n",
        p.name,
        r.search.steps.len(),
        r.search.stopped_by,
        r.search.finalists.len(),
        p.seeds.len(),
        r.runs,
        r.cache_hits,
        r.wall_clock_s.round(),
        r.jobs,
        p.scale
    );
    let _ = writeln!(s, "| parameter | bounds | start | fitted | note |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for (k, q) in p.parameters.iter().enumerate() {
        let u = q.to_unit(best.values[k]);
        let note = if u < 0.01 {
            "at lower bound"
        } else if u > 0.99 {
            "at upper bound"
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "| `{}` | [{}, {}]{} | {} | {} | {note} |",
            q.name,
            sig(q.lower),
            sig(q.upper),
            if q.log_scale() { " log" } else { "" },
            sig(r.start[k]),
            sig(best.values[k])
        );
    }
    let full = r.check.as_ref();
    let _ = writeln!(
        s,
        "\n| target | value | start, mean ± sd | fitted, mean ± sd ({} packings) | error |{}",
        best.seeds.len(),
        full.map(|c| format!(
            " scale {}: mean ± sd | error | transfer |{}",
            c.scale,
            if c.corrected.is_some() {
                " corrected: mean ± sd | error |"
            } else {
                ""
            }
        ))
        .unwrap_or_default()
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|{}{}",
        if full.is_some() { "---|---|---|" } else { "" },
        if full.is_some_and(|c| c.corrected.is_some()) {
            "---|---|"
        } else {
            ""
        }
    );
    for t in &best.targets {
        let st = start
            .targets
            .iter()
            .find(|s| s.id == t.id)
            .expect("the start point is evaluated on every target");
        let mut line = format!(
            "| {} | {} | {} | {} | {} |",
            t.id,
            sig(t.target),
            cell(st.mean, st.sd),
            cell(t.mean, t.sd),
            pct(t.error)
        );
        if let Some(c) = full {
            let corr = c
                .corrected
                .as_ref()
                .and_then(|e| e.targets.iter().find(|f| f.id == t.id));
            match c.evaluation.targets.iter().position(|f| f.id == t.id) {
                Some(j) => {
                    let f = &c.evaluation.targets[j];
                    let tr = c.transfer_error[j].map(pct).unwrap_or_else(|| "–".into());
                    let _ = write!(line, " {} | {} | {tr} |", cell(f.mean, f.sd), pct(f.error));
                }
                None => line.push_str(" not run | | |"),
            }
            if c.corrected.is_some() {
                match corr {
                    Some(f) => {
                        let _ = write!(line, " {} | {} |", cell(f.mean, f.sd), pct(f.error));
                    }
                    None => line.push_str(" | |"),
                }
            }
        }
        let _ = writeln!(s, "{line}");
    }
    let (m, sd) = mean_sd(&best.misfit_per_packing);
    let _ = writeln!(
        s,
        "\nmisfit: start {:.4} -> fitted {:.4} (packing means); single packings {:.4} ± {:.4} \
         (noise floor: the sd).",
        start.misfit, best.misfit, m, sd
    );
    if let Some(c) = full {
        let (fm, fsd) = mean_sd(&c.evaluation.misfit_per_packing);
        let _ = writeln!(
            s,
            "at scale {}: misfit {:.4}; single packings {:.4} ± {:.4}; check {:.0} s.",
            c.scale, c.evaluation.misfit, fm, fsd, c.wall_clock_s
        );
        if let Some(e) = &c.corrected {
            let vals: Vec<String> = p
                .parameters
                .iter()
                .zip(&e.values)
                .map(|(q, v)| format!("{} = {}", q.name, sig(*v)))
                .collect();
            let _ = writeln!(
                s,
                "corrected at scale {}: misfit {:.4} with {} (the values of the written configs).",
                c.scale,
                e.misfit,
                vals.join(", ")
            );
        }
    }
    s
}

fn finalists_table(fs: &[Evaluation]) -> String {
    let mut s = String::from(
        "| rank | misfit (means) | misfit per packing | values |\n|---|---|---|---|\n",
    );
    for (k, e) in fs.iter().enumerate() {
        let per: Vec<String> = e
            .misfit_per_packing
            .iter()
            .map(|m| format!("{m:.4}"))
            .collect();
        let vals: Vec<String> = e.values.iter().map(|v| sig(*v)).collect();
        let _ = writeln!(
            s,
            "| {} | {:.4} | {} | {} |",
            k + 1,
            e.misfit,
            per.join(", "),
            vals.join(", ")
        );
    }
    s
}

fn convergence(r: &FitResult) -> Plot {
    let mut best = f64::INFINITY;
    let pts: Vec<(f64, f64)> = r
        .search
        .steps
        .iter()
        .enumerate()
        .map(|(k, s)| {
            best = best.min(s.evaluation.misfit);
            ((k + 1) as f64, best)
        })
        .collect();
    let all: Vec<(f64, f64)> = r
        .search
        .steps
        .iter()
        .enumerate()
        .map(|(k, s)| ((k + 1) as f64, s.evaluation.misfit))
        .collect();
    Plot::new("fit convergence", "evaluation", "misfit [-]")
        .from_zero()
        .with(Series::scatter("each candidate", all))
        .with(Series::line("best so far", pts))
}

/// The calibrated config of one kind: the plan's model file with the fitted values, and a header.
fn calibrated_config(
    plan: &Resolved,
    r: &FitResult,
    kind_key: &str,
    model_path: &Path,
    command: &str,
) -> Result<String> {
    let best = r.search.best();
    let mut m = RunConfig::read(model_path)?;
    for (q, &v) in plan.plan.parameters.iter().zip(r.final_values()) {
        set_parameter(&mut m, &q.name, v)?;
    }
    m.name = format!("{kind_key}-{}", plan.plan.name);
    let (pm, psd) = mean_sd(&best.misfit_per_packing);
    let mut h = format!("{FIT_HEADER}: {command}\n");
    let _ = writeln!(
        h,
        "# Base: models.{kind_key} = {:?} of the plan (every value not listed below is held from it).",
        plan.plan.models[kind_key].display().to_string()
    );
    let ids: Vec<&str> = plan.plan.targets.iter().map(|t| t.id.as_str()).collect();
    let _ = writeln!(h, "# Data ({} targets): {}.", ids.len(), ids.join(", "));
    let _ = model_path;
    let _ = writeln!(
        h,
        "# Misfit {:.4} -> {:.4} (means of {} packings, seeds {:?}, at scale {}); single packings \
         {:.4} +- {:.4}.",
        r.search.start().misfit,
        best.misfit,
        best.seeds.len(),
        best.seeds,
        plan.plan.scale,
        pm,
        psd
    );
    if let Some(c) = &r.check {
        let _ = writeln!(
            h,
            "# At scale {} on the checked targets: misfit {:.4} (means of {} packings).",
            c.scale,
            c.evaluation.misfit,
            c.evaluation.seeds.len()
        );
        if let Some(e) = &c.corrected {
            let _ = writeln!(
                h,
                "# Corrected at scale {} ([[correction]] of the plan): misfit {:.4}; the values below are the corrected ones.",
                c.scale, e.misfit
            );
        }
    }
    h.push_str("# Fitted (reconstructed):\n");
    for (q, &v) in plan.plan.parameters.iter().zip(r.final_values()) {
        let _ = writeln!(
            h,
            "#   {} = {} (bounds [{}, {}])",
            q.name,
            sig(v),
            q.lower,
            q.upper
        );
    }
    h.push_str("# Held at the base config's values: everything else.\n");
    for n in &plan.plan.notes {
        let _ = writeln!(h, "# {n}");
    }
    Ok(format!("{h}{}", toml::to_string(&m)?))
}

/// Write every output; returns the files written.
pub fn write(
    plan: &Resolved,
    r: &FitResult,
    out: &Path,
    command: &str,
    plan_path: &Path,
) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let json = out.join("fit.json");
    crate::lab::specimen::write_atomic(&json, serde_json::to_string_pretty(r)?.as_bytes())?;
    written.push(json);
    let md = out.join("report.md");
    let text = format!(
        "# Fit `{}`\n\nCommand: `{command}`\n\n{}\n## Finalists (every packing)\n\n{}\n![convergence](convergence.svg)\n",
        plan.plan.name,
        summary_text(plan, r),
        finalists_table(&r.search.finalists)
    );
    crate::lab::specimen::write_atomic(&md, text.as_bytes())?;
    written.push(md);
    let svg = out.join("convergence.svg");
    convergence(r).write(&svg)?;
    written.push(svg);
    let dir = plan_path.parent().unwrap_or(Path::new("."));
    for (key, p) in &plan.plan.models {
        let body = calibrated_config(plan, r, key, &dir.join(p), command)?;
        let f = out.join(format!("{key}-{}.toml", plan.plan.name));
        crate::lab::specimen::write_atomic(&f, body.as_bytes())?;
        written.push(f);
    }
    let _ = kind_name;
    Ok(written)
}

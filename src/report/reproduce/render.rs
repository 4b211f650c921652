//! The report files of a study: `report.md` (rendered with minijinja from the templates in
//! `templates/`, filled with [`context::report`]), `figures/*.svg`, `summary.csv` and
//! `results.json`.

use super::context;
use super::figures::Figures;
use super::{Data, Row, VALUE_TOLERANCE, findings, summary_rows};
use crate::error::{Error, Result};
use crate::lab::reference;
use crate::lab::specimen::write_atomic;
use minijinja::Environment;
use std::fmt::Write as _;
use std::path::Path;

/// The report templates: name and text.
const TEMPLATES: [(&str, &str); 7] = [
    ("macros.md", include_str!("templates/macros.md")),
    ("report.md", include_str!("templates/report.md")),
    ("setup.md", include_str!("templates/setup.md")),
    ("baseline.md", include_str!("templates/baseline.md")),
    ("sweeps.md", include_str!("templates/sweeps.md")),
    ("cyclic.md", include_str!("templates/cyclic.md")),
    ("summary.md", include_str!("templates/summary.md")),
];

/// The template environment: block tags take their line's newline, nothing is escaped except
/// `|` in table cells (filter `cell`), and an unknown name is an error.
fn environment() -> Result<Environment<'static>> {
    let mut env = Environment::new();
    env.set_syntax(
        minijinja::syntax::SyntaxConfig::builder()
            .trim_blocks(true)
            .lstrip_blocks(true)
            .keep_trailing_newline(true)
            .build()
            .map_err(template_error)?,
    );
    env.set_undefined_behavior(minijinja::UndefinedBehavior::Strict);
    env.set_auto_escape_callback(|_| minijinja::AutoEscape::None);
    env.add_filter("cell", |s: String| s.replace('|', "\\|"));
    for (name, text) in TEMPLATES {
        env.add_template(name, text).map_err(template_error)?;
    }
    Ok(env)
}

fn template_error(e: minijinja::Error) -> Error {
    Error::Setup(format!("report template: {e:#}"))
}

/// `report.md` of `data` (table `rows`), writing its figures into `figs`.
fn render_markdown(
    data: &Data,
    rows: &[Row],
    wall_clock_s: f64,
    figs: &mut Figures,
) -> Result<String> {
    let ctx = context::report(data, rows, wall_clock_s, figs)?;
    let env = environment()?;
    env.get_template("report.md")
        .and_then(|t| t.render(minijinja::value::Serde(&ctx)))
        .map_err(template_error)
}

/// Write the report into the staged folder, move it into place, and say what it holds.
pub(super) fn publish(
    data: &Data,
    staged: crate::lab::output::StagedDir,
    wall_clock_s: f64,
    (runs_planned, runs_with_results): (usize, usize),
) -> Result<super::ReproduceResult> {
    let rows = write_report(data, staged.path(), wall_clock_s)?;
    let out_dir = staged.commit()?;
    Ok(super::ReproduceResult {
        report: out_dir.join("report.md"),
        out_dir,
        runs_planned,
        runs_with_results,
        wall_clock_s,
        rows,
    })
}

/// Write report.md, figures/, summary.csv and results.json into `dir`; returns the table.
pub fn write_report(data: &Data, dir: &Path, wall_clock_s: f64) -> Result<Vec<Row>> {
    let fig_dir = dir.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(|e| Error::Io {
        path: fig_dir.display().to_string(),
        source: e,
    })?;
    let mut figs = Figures {
        dir: fig_dir,
        written: vec![],
    };
    let rows = summary_rows(&reference::paper(), &findings(data), VALUE_TOLERANCE);
    let md = render_markdown(data, &rows, wall_clock_s, &mut figs)?;
    write_atomic(&dir.join("report.md"), md.as_bytes())?;
    write_summary_csv(dir, &rows)?;
    write_results_json(data, dir, wall_clock_s, &rows, &figs.written)?;
    Ok(rows)
}

/// `summary.csv`: the table, one row per line.
fn write_summary_csv(dir: &Path, rows: &[Row]) -> Result<()> {
    let mut csv = String::from("id,part,quantity,paper,rockdem,rel_error,verdict,note\n");
    let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    for r in rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            q(&r.id),
            q(&r.part),
            q(&r.quantity),
            q(&r.paper),
            q(&r.ours),
            r.rel_error.map(|e| format!("{e:.6}")).unwrap_or_default(),
            q(r.verdict.words()),
            q(&r.note)
        );
    }
    write_atomic(&dir.join("summary.csv"), csv.as_bytes())
}

/// `results.json`: plan, specimens, every run's numbers, calibrations, the table and the figures.
fn write_results_json(
    data: &Data,
    dir: &Path,
    wall_clock_s: f64,
    rows: &[Row],
    figures: &[String],
) -> Result<()> {
    let mut runs: Vec<serde_json::Value> = data
        .records
        .values()
        .map(|r| {
            serde_json::json!({
                "id": r.spec.id,
                "kind": r.spec.kind,
                "sigma3_mpa": r.spec.sigma3(),
                "test": r.spec.config.test.kind,
                "material": r.spec.config.material,
                "config": r.spec.config,
                "outcome": r.result.as_ref().ok(),
                "error": r.result.as_ref().err(),
            })
        })
        .collect();
    runs.sort_by(|a, b| a["id"].as_str().cmp(&b["id"].as_str()));
    let json = serde_json::json!({
        "rockdem_version": env!("CARGO_PKG_VERSION"),
        "mode": data.mode,
        "wall_clock_s": wall_clock_s,
        "plan": &data.plan,
        "specimens": data.specimens,
        "runs": runs,
        "calibrations": data.calibrations,
        "summary": rows,
        "figures": figures,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| Error::Setup(e.to_string()))?;
    write_atomic(&dir.join("results.json"), text.as_bytes())?;
    Ok(())
}

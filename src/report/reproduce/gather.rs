//! Reports from stored results: the results of a `--jobs` folder ([`gather`]), or an earlier
//! local run re-rendered from its `results.json` and `runs/` ([`rerender`]).

use super::{
    CalPoint, Calibration, Data, Mode, Outcome, Plan, ReproduceResult, RunOptions, RunRecord,
    RunSpec, Search, SpecimenInfo, cyclic_targets, grid_status, read_curve, read_manifest,
};
use crate::error::{Error, Result};
use crate::lab::curve::CurvePoint;
use crate::lab::genesis::SpecimenKind;
use crate::lab::output::StagedDir;
use crate::lab::study::RunConfig;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The curve of a `rockdem run` results folder (its one test's `curve.csv`).
fn find_curve(results: &Path) -> Option<Vec<CurvePoint>> {
    let rd = std::fs::read_dir(results).ok()?;
    let mut dirs: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("curve.csv").is_file())
        .collect();
    dirs.sort();
    read_curve(&dirs.first()?.join("curve.csv")).ok()
}

/// Build the report from the results of a `--jobs` folder (missing results are reported as such).
pub fn gather(dir: &Path, out: &Path, opts: &RunOptions) -> Result<ReproduceResult> {
    let t0 = Instant::now();
    let m = read_manifest(dir)?;
    let staged = StagedDir::new(out, opts.overwrite)?;
    let mut records = Vec::new();
    let mut cpu = 0.0;
    for j in &m.jobs {
        let cfg = RunConfig::read(&dir.join(&j.config))?;
        let spec = RunSpec {
            id: j.id.clone(),
            kind: j.kind,
            config: cfg,
        };
        let res_dir = dir.join(&j.results);
        let summary = res_dir.join("summary.json");
        let result = std::fs::read_to_string(&summary)
            .map_err(|_| format!("no results yet ({})", summary.display()))
            .and_then(|t| {
                serde_json::from_str::<serde_json::Value>(&t)
                    .map_err(|e| format!("{}: {e}", summary.display()))
            })
            .and_then(|v| {
                Outcome::from_summary_json(&v)
                    .ok_or_else(|| format!("{}: no test", summary.display()))
            })
            .map(|mut o| {
                o.curve = find_curve(&res_dir).unwrap_or_default();
                o
            });
        if let Ok(o) = &result
            && o.wall_clock_s.is_finite()
        {
            cpu += o.wall_clock_s;
        }
        records.push(Arc::new(RunRecord { spec, result }));
    }
    let mut calibrations = Vec::new();
    if let Some(c) = &m.plan.cyclic {
        for &mode in &c.modes {
            for t in cyclic_targets() {
                let mut points: Vec<CalPoint> = c
                    .grid_mpa
                    .iter()
                    .filter_map(|&v| {
                        let spec = m.plan.ucs(v, mode);
                        let key = spec.key();
                        records
                            .iter()
                            .find(|r| r.spec.key() == key)
                            .and_then(|r| r.result.as_ref().ok())
                            .map(|o| CalPoint {
                                cohesion_mpa: v,
                                ucs_mpa: o.peak_deviatoric_stress_mpa,
                            })
                    })
                    .collect();
                points.sort_by(|a, b| a.cohesion_mpa.total_cmp(&b.cohesion_mpa));
                let status = grid_status(&points, t.ucs_mpa, c.tolerance);
                calibrations.push(Calibration {
                    target: t,
                    mode,
                    method: "c̄ grid + inverse linear interpolation".into(),
                    search: Search { points, status },
                });
            }
        }
    }
    let planned = records.len();
    let with = records.iter().filter(|r| r.result.is_ok()).count();
    if !opts.quiet {
        eprintln!(
            "rockdem reproduce --gather: {with} of {planned} jobs have results ({:.0} s of run time)",
            cpu
        );
    }
    let infos = m.specimens.iter().map(|s| s.info.clone()).collect();
    let data = Data::new(&m.plan, records, calibrations, infos, Mode::Gather);
    let _ = t0;
    super::render::publish(&data, staged, cpu, (planned, with))
}

/// Re-render the report of an earlier local run (its `results.json` and `runs/<id>/curve.csv`)
/// into `out`, e.g. after a change of the report code; nothing is re-run.
pub fn rerender(dir: &Path, out: &Path, opts: &RunOptions) -> Result<ReproduceResult> {
    let p = dir.join("results.json");
    let bad = |m: String| Error::Config {
        path: p.display().to_string(),
        message: m,
    };
    let text = std::fs::read_to_string(&p).map_err(|e| Error::Io {
        path: p.display().to_string(),
        source: e,
    })?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    let plan: Plan =
        serde_json::from_value(v["plan"].clone()).map_err(|e| bad(format!("plan: {e}")))?;
    let specimens: Vec<SpecimenInfo> = serde_json::from_value(v["specimens"].clone())
        .map_err(|e| bad(format!("specimens: {e}")))?;
    let calibrations: Vec<Calibration> = serde_json::from_value(v["calibrations"].clone())
        .map_err(|e| bad(format!("calibrations: {e}")))?;
    let mut records = Vec::new();
    for r in v["runs"].as_array().into_iter().flatten() {
        let id = r["id"].as_str().unwrap_or_default().to_string();
        let kind: SpecimenKind =
            serde_json::from_value(r["kind"].clone()).map_err(|e| bad(format!("{id}: {e}")))?;
        let config: RunConfig = if r["config"].is_object() {
            serde_json::from_value(r["config"].clone())
                .map_err(|e| bad(format!("{id}: config: {e}")))?
        } else {
            let f = dir.join("runs").join(&id).join("config.toml");
            let t = std::fs::read_to_string(&f).map_err(|e| Error::Io {
                path: f.display().to_string(),
                source: e,
            })?;
            RunConfig::from_toml(&t, &f.display().to_string())?
        };
        let result = match Outcome::from_json(&r["outcome"]) {
            Some(mut o) => {
                o.curve =
                    read_curve(&dir.join("runs").join(&id).join("curve.csv")).unwrap_or_default();
                Ok(o)
            }
            None => Err(r["error"].as_str().unwrap_or("no outcome").to_string()),
        };
        records.push(Arc::new(RunRecord {
            spec: RunSpec { id, kind, config },
            result,
        }));
    }
    let with = records.iter().filter(|r| r.result.is_ok()).count();
    let planned = records.len();
    let wall = v["wall_clock_s"].as_f64().unwrap_or(f64::NAN);
    let staged = StagedDir::new(out, opts.overwrite)?;
    let data = Data::new(&plan, records, calibrations, specimens, Mode::Local);
    super::render::publish(&data, staged, wall, (planned, with))
}

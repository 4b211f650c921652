//! Job files for a batch system (`--jobs`): the specimens, one `rockdem run` config per run, the
//! manifest and a Slurm array script; and the same runs handed to a non-local executor.

use super::{
    MANIFEST_FORMAT, Plan, RunOptions, RunSpec, SpecimenInfo, gather, kind_key, kind_upper,
    local::make_specimens,
};
use crate::error::{Error, Result};
use crate::exec::Executor;
use crate::lab::genesis::{Specimen, SpecimenKind};
use crate::lab::specimen::write_atomic;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A specimen written by `--jobs`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestSpecimen {
    /// Kind.
    pub kind: SpecimenKind,
    /// Folder relative to the manifest.
    pub path: PathBuf,
    /// Facts.
    pub info: SpecimenInfo,
}

/// One job of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// Index (= Slurm array task id).
    pub index: usize,
    /// Run id.
    pub id: String,
    /// Kind.
    pub kind: SpecimenKind,
    /// "fixed" (baseline/sweep) or "ucs_grid" (cyclic calibration grid).
    pub role: String,
    /// Job config, relative to the manifest (`rockdem run` reads it).
    pub config: PathBuf,
    /// Results folder of the job, relative to the manifest (`--out` of `rockdem run`).
    pub results: PathBuf,
}

/// `manifest.json` of `rockdem reproduce --jobs` (same `jobs[].config`/`jobs[].results` layout as
/// [`crate::lab::sweep::Manifest`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobManifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// Writer's version.
    pub rockdem_version: String,
    /// The plan.
    pub plan: Plan,
    /// Specimens every job loads.
    pub specimens: Vec<ManifestSpecimen>,
    /// Jobs.
    pub jobs: Vec<ManifestEntry>,
}

/// Read `dir/manifest.json`.
pub fn read_manifest(dir: &Path) -> Result<JobManifest> {
    let p = dir.join("manifest.json");
    let text = std::fs::read_to_string(&p).map_err(|e| Error::Io {
        path: p.display().to_string(),
        source: e,
    })?;
    let m: JobManifest = serde_json::from_str(&text).map_err(|e| Error::Config {
        path: p.display().to_string(),
        message: e.to_string(),
    })?;
    if m.format != MANIFEST_FORMAT {
        return Err(Error::Config {
            path: p.display().to_string(),
            message: format!("format {:?}, expected {MANIFEST_FORMAT:?}", m.format),
        });
    }
    Ok(m)
}

/// Generate the specimens into `dir/specimens/` and write every run of the plan as
/// `dir/job_NNN.toml` (a complete `rockdem run` config loading its specimen), `dir/manifest.json`,
/// `dir/jobs.txt` and a Slurm array script `dir/slurm.sh`.
pub fn export_jobs(plan: &Plan, dir: &Path, opts: &RunOptions) -> Result<JobManifest> {
    let specimens = make_specimens(plan, opts.quiet)?;
    export_jobs_with(plan, dir, &specimens)
}

/// [`export_jobs`] with specimens already generated (one per kind of the plan; the genesis time is
/// recorded with each).
pub fn export_jobs_with(
    plan: &Plan,
    dir: &Path,
    specimens: &[(Specimen, f64)],
) -> Result<JobManifest> {
    let io = |e: std::io::Error, p: &Path| Error::Io {
        path: p.display().to_string(),
        source: e,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(e, dir))?;
    let mut ms = Vec::new();
    for (s, t) in specimens {
        let rel = PathBuf::from("specimens").join(kind_key(s.kind));
        s.write(&dir.join(&rel))?;
        ms.push(ManifestSpecimen {
            kind: s.kind,
            path: rel,
            info: SpecimenInfo::of(s, *t),
        });
    }
    let mut jobs = Vec::new();
    let runs: Vec<(RunSpec, &str)> = plan
        .fixed_runs()?
        .into_iter()
        .map(|r| (r, "fixed"))
        .chain(plan.grid_runs().into_iter().map(|r| (r, "ucs_grid")))
        .collect();
    let mut list = String::new();
    for (index, (r, role)) in runs.into_iter().enumerate() {
        let sp = ms.iter().find(|m| m.kind == r.kind).ok_or_else(|| {
            Error::Setup(format!("no {} specimen for {}", kind_upper(r.kind), r.id))
        })?;
        let mut cfg = r.config.clone();
        cfg.specimen_path = Some(sp.path.clone());
        cfg.engine.threads = 1;
        let file = PathBuf::from(format!("job_{index:03}.toml"));
        let results = PathBuf::from(format!("results/job_{index:03}"));
        let text = format!(
            "# rockdem reproduce job {index}: {} ({role})\n# run: rockdem run {} --out {}\n{}",
            r.id,
            file.display(),
            results.display(),
            toml::to_string(&cfg).map_err(|e| Error::Setup(e.to_string()))?
        );
        write_atomic(&dir.join(&file), text.as_bytes())?;
        let _ = writeln!(list, "{}\t{}\t{}", file.display(), results.display(), r.id);
        jobs.push(ManifestEntry {
            index,
            id: r.id.clone(),
            kind: r.kind,
            role: role.into(),
            config: file,
            results,
        });
    }
    let m = JobManifest {
        format: MANIFEST_FORMAT.into(),
        rockdem_version: env!("CARGO_PKG_VERSION").into(),
        plan: plan.clone(),
        specimens: ms,
        jobs,
    };
    let text = serde_json::to_string_pretty(&m).map_err(|e| Error::Setup(e.to_string()))?;
    write_atomic(&dir.join("manifest.json"), text.as_bytes())?;
    write_atomic(&dir.join("jobs.txt"), list.as_bytes())?;
    let n = m.jobs.len();
    let slurm = format!(
        "#!/bin/bash\n\
         # rockdem reproduce{q}: {n} independent jobs (one test each, one thread).\n\
         # Submit from this folder: sbatch slurm.sh; afterwards: rockdem reproduce --gather <this folder>\n\
         #SBATCH --job-name=rockdem-reproduce\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --time={time}\n\
         #SBATCH --output=logs/job_%a.log\n\
         set -euo pipefail\n\
         cd \"${{SLURM_SUBMIT_DIR:-$(dirname \"$0\")}}\"\n\
         mkdir -p logs results\n\
         i=$(printf '%03d' \"$SLURM_ARRAY_TASK_ID\")\n\
         # --resume continues from the run's checkpoint after a requeue (a fresh start otherwise).\n\
         exec rockdem run \"job_$i.toml\" --out \"results/job_$i\" --threads 1 --resume --quiet\n",
        q = if plan.quick { " --quick" } else { "" },
        last = n.saturating_sub(1),
        time = if plan.quick { "00:30:00" } else { "12:00:00" }
    );
    let sp = dir.join("slurm.sh");
    write_atomic(&sp, slurm.as_bytes())?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::set_permissions(&sp, std::fs::Permissions::from_mode(0o755));
    }
    std::fs::create_dir_all(dir.join("logs")).map_err(|e| io(e, dir))?;
    Ok(m)
}

/// Write the plan's runs into `<out>.jobs`, run them on the executor (one array), and gather
/// them into the report in `out`.
pub(super) fn run_on_executor(
    plan: &Plan,
    out: &Path,
    opts: &RunOptions,
    exec: &Executor,
) -> Result<()> {
    let dir = out.with_extension("jobs");
    if dir.exists() && !dir.join("manifest.json").is_file() {
        crate::bail!(
            "{} exists but holds no job manifest: it was not written by rockdem reproduce, so it \
             is left alone; give another --out",
            dir.display()
        );
    }
    let m = export_jobs(plan, &dir, opts)?;
    let studies: Vec<(PathBuf, PathBuf)> = m
        .jobs
        .iter()
        .map(|j| (dir.join(&j.config), dir.join(&j.results)))
        .collect();
    let failed = exec.run_studies(&studies)?.unwrap_or_default();
    if failed.len() == studies.len() && !studies.is_empty() {
        crate::bail!("every run failed twice:\n{}", failed.join("\n"));
    }
    if !failed.is_empty() {
        // As in a local reproduction, a failed run is a missing result in the report.
        eprintln!(
            "WARNING: {} of {} run(s) failed twice; the report lists them as missing:\n{}",
            failed.len(),
            studies.len(),
            failed.join("\n")
        );
    }
    let r = gather(&dir, out, opts)?;
    println!(
        "report: {} ({} of {} jobs had results, run on {})",
        r.report.display(),
        r.runs_with_results,
        r.runs_planned,
        exec.name()
    );
    Ok(())
}

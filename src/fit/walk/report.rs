//! The walk's report: `report.md` (the misfit and per-σ3 tables of every step, on the fitted
//! packings, on fresh ones and at another scale; the diagnosis's words; the calibration
//! sequences), `walk.json`, the step models and the plots (`misfit.svg`, the error history with
//! ± sd bands, and `overlay-<quantity>.svg`, model and lab values against σ3).

use super::{AtSigma3, Spread, Walk, WalkStep, best_finish};
use crate::error::Result;
use crate::report::plot::{Plot, Series};
use std::fmt::Write as _;
use std::path::Path;

fn pct(model: f64, measured: Option<f64>) -> String {
    match measured {
        Some(m) if m != 0.0 && model.is_finite() => format!("{:+.1} %", 100.0 * (model - m) / m),
        _ => "–".into(),
    }
}

/// Mean ± sd, or "–" where no packing gave a value (no NaN in a report).
fn pm(s: Spread, digits: usize) -> String {
    if s.mean.is_finite() && s.sd.is_finite() {
        format!("{:.*} ± {:.*}", digits, s.mean, digits, s.sd)
    } else {
        "–".into()
    }
}

/// The report in Markdown.
pub fn report(w: &Walk) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The walk against {}\n", w.measured);
    let (scale, rate) = w.steps.first().map_or((f64::NAN, f64::NAN), |st| {
        (
            st.model.specimen.scale,
            st.model.test.axial_strain_rate_per_s,
        )
    });
    let _ = writeln!(
        s,
        "Specimen scale {scale}, axial strain rate {rate}/s. Means ± sd over {} packings. Lab \
         Mohr–Coulomb: c = {} MPa, φ = {}°.\n",
        w.packings,
        w.measured_cohesion_mpa
            .map_or("–".into(), |c| format!("{c:.2}")),
        w.measured_friction_angle_deg
            .map_or("–".into(), |c| format!("{c:.1}"))
    );
    tables(&mut s, &w.steps);
    if !w.fresh.is_empty() {
        let seeds: Vec<String> = w.fresh_seeds.iter().map(|k| k.to_string()).collect();
        let _ = writeln!(
            s,
            "\n## On fresh packings\n\nEvery step's model on {} packings that no fit used \
             (genesis seeds {}); means ± sd over them. The fits chose their parameters on the \
             packings above, so the misfit there is optimistic by about what a new packing \
             changes.\n",
            w.fresh_seeds.len(),
            seeds.join(", ")
        );
        tables(&mut s, &w.fresh);
    }
    if let Some(scale) = w.finish_scale {
        let _ = writeln!(
            s,
            "\n## At specimen scale {scale}\n\nEvery step's model at scale {scale}, on packings of \
             the same genesis seeds made at that scale. Then the last kept model of every set of \
             effects re-calibrated there by the calibration sequence (`…, re-calibrated at scale \
             {scale}`; {}). Means ± sd over {} packings. `finish.toml` is the kept model with the \
             lowest misfit here{}.\n",
            if w.finish_moved_effects {
                "the fit parameters of a model's effects moved too, and the growth of E with σ3 \
                 matched as well"
            } else {
                "effect parameters held"
            },
            w.packings,
            best_finish(w).map_or(String::new(), |b| format!(": `{}`", b.name))
        );
        tables(&mut s, &w.finish);
        if !w.finish_fresh.is_empty() {
            let seeds: Vec<String> = w.finish_fresh_seeds.iter().map(|k| k.to_string()).collect();
            let _ = writeln!(
                s,
                "\n### On fresh packings at scale {scale}\n\nThe models re-calibrated at scale \
                 {scale}, on {} packings of that scale that no fit used (genesis seeds {}); \
                 means ± sd over them.\n",
                seeds.len(),
                seeds.join(", ")
            );
            tables(&mut s, &w.finish_fresh);
        }
    }
    let _ = writeln!(s, "\n## The diagnosis at each step\n");
    for st in &w.steps {
        if let Some(d) = &st.diagnosis {
            let _ = writeln!(s, "- **{}**: {d}", st.name);
        }
    }
    for st in w.steps.iter().chain(&w.finish) {
        if let Some(t) = &st.sequence_table {
            let _ = writeln!(
                s,
                "\n### The calibration sequence (`{}`)\n\n```text\n{t}```",
                st.name
            );
        }
    }
    for st in &w.steps {
        if let Some(t) = &st.diagnosis_table {
            let _ = writeln!(s, "\n### Diagnosis of `{}`\n\n```text\n{t}```", st.name);
        }
    }
    let _ = writeln!(
        s,
        "\nPlots: `misfit.svg` (error history), `overlay-peak.svg`, `overlay-youngs.svg`, \
         `overlay-poisson.svg` (model and lab against σ3){}; models: `step-<n>.toml`{}.",
        if w.finish_scale.is_some() {
            ", and the same with `finish-` in front for the steps at another scale"
        } else {
            ""
        },
        if best_finish(w).is_some() {
            ", `finish.toml`"
        } else {
            ""
        }
    );
    s
}

/// The misfit table and the per-σ3 table of `steps`.
fn tables(s: &mut String, steps: &[WalkStep]) {
    let _ = writeln!(s, "| step | misfit | c [MPa] | φ [°] | kept |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for st in steps {
        let _ = writeln!(
            s,
            "| {} | {:.4} ± {:.4} | {} | {} | {} |",
            st.name,
            st.misfit.mean,
            st.misfit.sd,
            pm(st.cohesion_mpa, 2),
            pm(st.friction_angle_deg, 1),
            if st.kept { "yes" } else { "no (did not help)" }
        );
    }
    let _ = writeln!(
        s,
        "\n| step | σ3 [MPa] | q_peak [MPa] | error | E [GPa] | error | ν | error |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for st in steps {
        for a in &st.at {
            let nu_err = match a.measured_poisson {
                Some(m) if a.poisson_ratio.mean.is_finite() => {
                    format!("{:+.3}", a.poisson_ratio.mean - m)
                }
                _ => "–".into(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                st.name,
                a.confining_mpa,
                pm(a.peak_deviatoric_stress_mpa, 2),
                pct(a.peak_deviatoric_stress_mpa.mean, a.measured_peak_mpa),
                pm(a.youngs_modulus_gpa, 2),
                pct(a.youngs_modulus_gpa.mean, a.measured_youngs_gpa),
                pm(a.poisson_ratio, 3),
                nu_err
            );
        }
    }
}

/// Write `walk.json`, `report.md`, the plots and the step models into `out`.
pub fn write(w: &Walk, out: &Path) -> Result<()> {
    let put = |name: &str, text: &str| {
        crate::lab::specimen::write_atomic(&out.join(name), text.as_bytes())
    };
    put("walk.json", &serde_json::to_string_pretty(w)?)?;
    put("report.md", &report(w))?;
    for (k, st) in w.steps.iter().enumerate() {
        put(&format!("step-{k}.toml"), &toml::to_string(&st.model)?)?;
    }
    if let Some(st) = best_finish(w) {
        put("finish.toml", &toml::to_string(&st.model)?)?;
    }
    plots(&w.steps, "", "", out)?;
    if let Some(scale) = w.finish_scale {
        plots(&w.finish, "finish-", &format!(" at scale {scale}"), out)?;
    }
    Ok(())
}

/// `<prefix>misfit.svg` (the error history of `steps`) and `<prefix>overlay-<quantity>.svg`
/// (their model values and the lab's against σ3); `what` ends the titles.
fn plots(steps: &[WalkStep], prefix: &str, what: &str, out: &Path) -> Result<()> {
    let history: Vec<(f64, f64)> = steps
        .iter()
        .enumerate()
        .map(|(k, st)| (k as f64, st.misfit.mean))
        .collect();
    let band = |sign: f64| -> Vec<(f64, f64)> {
        steps
            .iter()
            .enumerate()
            .map(|(k, st)| (k as f64, st.misfit.mean + sign * st.misfit.sd))
            .collect()
    };
    Plot::new(
        format!("Misfit at each step of the walk{what}"),
        "step",
        "misfit (mean over packings)",
    )
    .with(Series::line_markers("mean", history))
    .with(Series::line("mean + sd", band(1.0)).dashed())
    .with(Series::line("mean - sd", band(-1.0)).dashed())
    .from_zero()
    .note(
        steps
            .iter()
            .enumerate()
            .map(|(k, s)| format!("{k}: {}", s.name))
            .collect::<Vec<_>>()
            .join("; "),
    )
    .write(&out.join(format!("{prefix}misfit.svg")))?;
    type Pick = fn(&AtSigma3) -> (Spread, Option<f64>);
    let quantities: [(&str, &str, Pick); 3] = [
        ("peak", "peak deviatoric stress [MPa]", |a| {
            (a.peak_deviatoric_stress_mpa, a.measured_peak_mpa)
        }),
        ("youngs", "Young's modulus [GPa]", |a| {
            (a.youngs_modulus_gpa, a.measured_youngs_gpa)
        }),
        ("poisson", "Poisson's ratio [-]", |a| {
            (a.poisson_ratio, a.measured_poisson)
        }),
    ];
    for (file, label, pick) in quantities {
        let Some(first) = steps.first() else { break };
        let lab: Vec<(f64, f64)> = first
            .at
            .iter()
            .filter_map(|a| Some((a.confining_mpa, pick(a).1?)))
            .collect();
        let mut plot = Plot::new(
            format!("{label}: model steps{what} and lab"),
            "sigma3 [MPa]",
            label,
        )
        .with(Series::scatter("lab", lab).color("black"));
        for st in steps {
            let pts = st
                .at
                .iter()
                .map(|a| (a.confining_mpa, pick(a).0.mean))
                .collect();
            plot = plot.with(Series::line_markers(st.name.clone(), pts));
        }
        plot.from_zero()
            .write(&out.join(format!("{prefix}overlay-{file}.svg")))?;
    }
    Ok(())
}

//! The SVG figures of the report ([`crate::report::plot`]): stress–strain curves, Mohr circles at
//! peak with the envelopes τ = c + σ·tan φ, sweep trends with their best fits, the sensitivity
//! and crack plots, and the cyclic calibration.

use super::{
    Calibration, Data, Outcome, Param, SweepData, TensileMode, best_fit, cyclic_targets, kind_key,
    kind_upper, sig,
};
use crate::error::Result;
use crate::lab::curve::{CurvePoint, MohrCoulombFit};
use crate::lab::genesis::SpecimenKind;
use crate::lab::reference;
use crate::report::plot::{Plot, Series};
use std::path::PathBuf;

/// The figures folder and the figures written into it, in order.
pub(super) struct Figures {
    pub(super) dir: PathBuf,
    pub(super) written: Vec<String>,
}

impl Figures {
    /// Write `plot` as `name`; its path relative to the report.
    pub(super) fn put(&mut self, name: &str, plot: &Plot) -> Result<String> {
        plot.write(&self.dir.join(name))?;
        self.written.push(name.to_string());
        Ok(format!("figures/{name}"))
    }

    /// [`Figures::put`] for a plot that may have nothing to show.
    pub(super) fn put_some(&mut self, name: &str, plot: Option<Plot>) -> Result<Option<String>> {
        plot.map(|p| self.put(name, &p)).transpose()
    }
}

/// Curve as (axial strain %, q MPa), thinned to at most `n` points.
fn curve_xy(c: &[CurvePoint], n: usize) -> Vec<(f64, f64)> {
    let step = c.len().div_ceil(n.max(1)).max(1);
    let mut v: Vec<(f64, f64)> = c
        .iter()
        .step_by(step)
        .map(|p| (100.0 * p.axial_strain, p.deviatoric_stress_mpa))
        .collect();
    if let Some(l) = c.last()
        && c.len() > 1
        && !(c.len() - 1).is_multiple_of(step)
    {
        v.push((100.0 * l.axial_strain, l.deviatoric_stress_mpa));
    }
    v
}

/// Baseline stress–strain curves of a kind with the experiment's peaks (None: no finished run).
pub(super) fn baseline_curves(data: &Data, kind: SpecimenKind) -> Option<Plot> {
    let mut plot = Plot::new(
        format!("{} baseline: stress–strain", kind_upper(kind)),
        "axial strain ε_a [%]",
        "deviatoric stress q [MPa]",
    )
    .from_zero();
    let mut any = false;
    for s in data.baseline_mpa(kind) {
        if let Ok(o) = data.baseline(kind, s) {
            plot = plot.with(Series::line(
                format!("rockdem σ3 = {s} MPa"),
                curve_xy(&o.curve, 400),
            ));
            any = true;
        }
        if let Some(p) = crate::lab::study::paper_experiment(s) {
            plot = plot.reference_hline(format!("paper exp. peak σ3 = {s}: {} MPa", p.0), p.0);
        }
    }
    any.then_some(plot)
}

/// Mohr circles at peak of the GPM baseline and the experiment, with both envelopes.
pub(super) fn mohr_circles(data: &Data, mc: &MohrCoulombFit) -> Plot {
    let mut plot = Plot::new(
        "Mohr circles at peak and envelopes",
        "normal stress σ [MPa]",
        "shear stress τ [MPa]",
    );
    plot.equal_aspect = true;
    let circle = |s3: f64, s1: f64| -> Vec<(f64, f64)> {
        let (c, r) = (0.5 * (s1 + s3), 0.5 * (s1 - s3));
        (0..=60)
            .map(|k| {
                let t = std::f64::consts::PI * k as f64 / 60.0;
                (c + r * t.cos(), r * t.sin())
            })
            .collect()
    };
    let mut smax: f64 = 0.0;
    for s in data.baseline_mpa(SpecimenKind::Gpm) {
        if let Ok(o) = data.baseline(SpecimenKind::Gpm, s) {
            let s1 = s + o.peak_deviatoric_stress_mpa;
            smax = smax.max(s1);
            plot = plot.with(Series::line(format!("rockdem GPM σ3 = {s}"), circle(s, s1)));
        }
        if let Some(p) = crate::lab::study::paper_experiment(s) {
            smax = smax.max(s + p.0);
            plot = plot.with(
                Series::line(format!("paper exp. σ3 = {s}"), circle(s, s + p.0))
                    .color("#7F7F7F")
                    .dashed(),
            );
        }
    }
    let env = |c: f64, phi: f64| -> Vec<(f64, f64)> {
        let t = phi.to_radians().tan();
        vec![(0.0, c), (smax, c + smax * t)]
    };
    plot.with(
        Series::line(
            format!(
                "rockdem GPM: c = {} MPa, φ = {}°",
                sig(mc.cohesion_mpa),
                sig(mc.friction_angle_deg)
            ),
            env(mc.cohesion_mpa, mc.friction_angle_deg),
        )
        .color("#000000"),
    )
    .with(
        Series::line("paper exp.: c = 2.30 MPa, φ = 41.62°", env(2.30, 41.62))
            .color("#D55E00")
            .dashed(),
    )
}

/// Stress–strain curves of one sweep of one kind (None: no finished run).
pub(super) fn sweep_curves(p: Param, d: &SweepData) -> Option<Plot> {
    let mut plot = Plot::new(
        format!("{}: {} sweep, stress–strain", kind_upper(d.kind), p.name()),
        "axial strain ε_a [%]",
        "deviatoric stress q [MPa]",
    )
    .from_zero();
    let mut any = false;
    for (k, x) in d.x.iter().enumerate() {
        if let Some(o) = d.runs[k] {
            plot = plot.with(Series::line(
                format!("{} = {}", p.axis().split(' ').next().unwrap_or(""), sig(*x)),
                curve_xy(&o.curve, 400),
            ));
            any = true;
        }
    }
    any.then_some(plot)
}

/// One quantity (`peak`, `youngs` or `strain`) over a sweep for every kind, with the best fit
/// and the paper's values (None: no finite point).
pub(super) fn sweep_quantity(
    p: Param,
    datas: &[SweepData],
    q: &str,
    ylabel: &str,
    title: &str,
) -> Option<Plot> {
    let mut plot = Plot::new(format!("{title} vs {}", p.name()), p.axis(), ylabel).from_zero();
    let mut any = false;
    for d in datas {
        let y = match q {
            "peak" => d.peak(),
            "youngs" => d.youngs(),
            _ => d.strain_pct(),
        };
        let color = if d.kind == SpecimenKind::Gpm {
            "#0072B2"
        } else {
            "#D55E00"
        };
        let pts: Vec<(f64, f64)> = d.x.iter().cloned().zip(y.iter().cloned()).collect();
        if pts.iter().any(|p| p.1.is_finite()) {
            any = true;
        }
        plot = plot.with(
            Series::line_markers(format!("rockdem {}", kind_upper(d.kind)), pts).color(color),
        );
        if let Some(b) = best_fit(&d.x, &y) {
            let (lo, hi) = p.range();
            let pts: Vec<(f64, f64)> = (0..=40)
                .map(|k| {
                    let x = lo + (hi - lo) * k as f64 / 40.0;
                    (x, b.eval(x))
                })
                .collect();
            plot = plot.with(
                Series::line(
                    format!("{:?} fit {} (R² {:.2})", b.form, kind_upper(d.kind), b.r2),
                    pts,
                )
                .color(color)
                .dashed(),
            );
        }
        if q != "strain"
            && let Some(e) = reference::get(&format!("sweep.{}.{q}.{}", p.key(), kind_key(d.kind)))
        {
            plot = paper_points(plot, p, d.kind, &e, color);
        }
    }
    any.then_some(plot)
}

/// The paper's end values (or its single value) of a sweep entry.
fn paper_points(
    plot: Plot,
    p: Param,
    kind: SpecimenKind,
    e: &reference::Entry,
    color: &str,
) -> Plot {
    let (lo, hi) = p.range();
    if let (Some(a), Some(b)) = (e.from, e.to) {
        plot.reference_point_colored(
            format!("paper {} at {}", kind_upper(kind), sig(lo)),
            lo,
            a,
            color,
        )
        .reference_point_colored(
            format!("paper {} at {}", kind_upper(kind), sig(hi)),
            hi,
            b,
            color,
        )
    } else if let Some(v) = e.value {
        plot.reference_hline(format!("paper {}: {}", kind_upper(kind), sig(v)), v)
    } else {
        plot
    }
}

/// GPM peak strength over each sweep, normalised by its low end, with the paper's ratios (None:
/// no finite point).
pub(super) fn sensitivity_peak(data: &Data) -> Option<Plot> {
    let mut plot = Plot::new(
        "Sensitivity: GPM peak strength over each sweep",
        "position in the swept range (0 = low end, 1 = high end)",
        "q_peak / q_peak(low end)",
    );
    let mut any = false;
    for sw in &data.plan.sweeps {
        let d = data.sweep(sw, SpecimenKind::Gpm);
        let y = d.peak();
        let (lo, hi) = sw.param.range();
        let y0 = y.first().cloned().unwrap_or(f64::NAN);
        let pts: Vec<(f64, f64)> =
            d.x.iter()
                .zip(&y)
                .map(|(x, v)| ((x - lo) / (hi - lo), v / y0))
                .collect();
        if pts.iter().any(|p| p.1.is_finite()) {
            any = true;
        }
        plot = plot.with(Series::line_markers(sw.param.name(), pts));
    }
    for (n, a, b) in [
        ("c̄", 22.22, 107.89),
        ("κ*", 22.22, 54.66),
        ("φ̄", 22.22, 35.98),
        ("μ", 22.22, 33.40),
    ] {
        plot = plot.reference_point(format!("paper {n}: {:.2}", b / a), 1.0, b / a);
    }
    any.then_some(plot)
}

/// Tensile share (`density` false) or crack density (`density` true) over the c̄ sweep with the
/// paper's GPM end values.
pub(super) fn cracks_vs_cohesion(
    coh: &[SweepData],
    title: &str,
    ylabel: &str,
    density: bool,
    paper: (f64, f64),
) -> Plot {
    let mut plot = Plot::new(title, "c̄ [MPa]", ylabel).from_zero();
    for d in coh {
        let y = if density {
            d.density()
        } else {
            d.tensile_pct()
        };
        plot = plot.with(Series::line_markers(
            format!("rockdem {}", kind_upper(d.kind)),
            d.x.iter().cloned().zip(y).collect(),
        ));
    }
    let (lo, hi) = Param::Cohesion.range();
    let tag = if density { " (unit doubtful)" } else { "" };
    plot.reference_point(format!("paper GPM at {lo}{tag}"), lo, paper.0)
        .reference_point(format!("paper GPM at {hi}{tag}"), hi, paper.1)
}

/// Tensile, shear and total bond breaks over the GPM c̄ sweep.
pub(super) fn crack_counts(d: &SweepData) -> Plot {
    let g = |f: &dyn Fn(&Outcome) -> f64| {
        d.x.iter()
            .cloned()
            .zip(d.runs.iter().map(|r| r.map(f).unwrap_or(f64::NAN)))
            .collect::<Vec<_>>()
    };
    Plot::new(
        "Crack counts vs c̄ (GPM)",
        "c̄ [MPa]",
        "bond breaks during loading",
    )
    .from_zero()
    .with(Series::line_markers(
        "tensile",
        g(&|o| o.cracks_tensile as f64),
    ))
    .with(Series::line_markers("shear", g(&|o| o.cracks_shear as f64)))
    .with(Series::line_markers("total", g(&|o| o.cracks() as f64)))
}

/// UCS against c̄ of every calibration run, per tensile mode, with the targets.
pub(super) fn cyclic_calibration(calibrations: &[Calibration]) -> Plot {
    let mut plot =
        Plot::new("UCS vs c̄ (calibration runs, GPM)", "c̄ [MPa]", "UCS [MPa]").from_zero();
    for mode in TensileMode::ALL {
        let mut pts: Vec<(f64, f64)> = calibrations
            .iter()
            .filter(|c| c.mode == mode)
            .flat_map(|c| c.search.points.iter().map(|p| (p.cohesion_mpa, p.ucs_mpa)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        pts.dedup_by(|a, b| a.0 == b.0);
        if !pts.is_empty() {
            plot = plot.with(Series::line_markers(mode.words(), pts));
        }
    }
    for t in cyclic_targets() {
        plot = plot.reference_hline(
            format!("paper N = {}: {} MPa", t.cycles, t.ucs_mpa),
            t.ucs_mpa,
        );
    }
    plot
}

/// UCS curves of the calibrated runs (None: none finished).
pub(super) fn cyclic_curves(data: &Data) -> Option<Plot> {
    let mut plot = Plot::new(
        "UCS stress–strain of the calibrated runs",
        "axial strain ε_a [%]",
        "axial stress [MPa]",
    )
    .from_zero();
    let mut any = false;
    for c in &data.calibrations {
        if let Some(o) = data.calibration_outcome(c) {
            plot = plot.with(Series::line(
                format!(
                    "N = {}, {} (c̄ = {})",
                    c.target.cycles,
                    c.mode.words(),
                    c.best().map(|p| sig(p.cohesion_mpa)).unwrap_or_default()
                ),
                curve_xy(&o.curve, 400),
            ));
            any = true;
        }
    }
    any.then_some(plot)
}

/// Three members of the family σp(N) = a1 + b1·exp(−N/c1) through both measured points.
pub(super) fn cyclic_family() -> Plot {
    let mut plot = Plot::new(
        "σp(N): two data points, a one-parameter family of exact 'fits'",
        "saturation cycles N",
        "UCS σp [MPa]",
    )
    .from_zero()
    .note("Illustration of the underdetermination: every curve passes through both points; none is a fit.");
    for c1 in [0.5, 2.0, 8.0] {
        let b1 = (52.84 - 5.70) / ((-5.0f64 / c1).exp() - 1.0);
        let a1 = 5.70 - b1;
        let pts = (0..=50)
            .map(|k| {
                let n = 5.0 * k as f64 / 50.0;
                (n, a1 + b1 * (-n / c1).exp())
            })
            .collect();
        plot = plot.with(
            Series::line(
                format!("c1 = {c1}: a1 = {}, b1 = {}", sig(a1), sig(b1)),
                pts,
            )
            .dashed(),
        );
    }
    for t in cyclic_targets() {
        plot = plot.reference_point(
            format!("paper N = {}: {} MPa", t.cycles, t.ucs_mpa),
            t.cycles as f64,
            t.ucs_mpa,
        );
    }
    plot
}

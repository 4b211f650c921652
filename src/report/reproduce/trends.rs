//! Trend fits (linear y = a + b·x, power law y = a·x^b, logarithmic y = a + b·ln x; least
//! squares, R² on y), trend and value verdicts, and the sensitivity S = (y(x_hi) − y(x_lo)) /
//! y(x_lo) with its ranking.

use super::{FLAT_CHANGE, SHAPE_R2, sig};
use crate::lab::curve::linear_fit;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Functional form of a trend fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Form {
    /// y = a + b·x.
    Linear,
    /// y = a·x^b (fitted as ln y = ln a + b·ln x).
    Power,
    /// y = a + b·ln x.
    Logarithmic,
}

/// A fitted trend; R² on y (not on ln y), so forms are comparable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrendFit {
    /// Form.
    pub form: Form,
    /// a.
    pub a: f64,
    /// b.
    pub b: f64,
    /// Coefficient of determination on y [-].
    pub r2: f64,
    /// Points used.
    pub n: usize,
}

impl TrendFit {
    /// Evaluate at x.
    pub fn eval(&self, x: f64) -> f64 {
        match self.form {
            Form::Linear => self.a + self.b * x,
            Form::Power => self.a * x.powf(self.b),
            Form::Logarithmic => self.a + self.b * x.ln(),
        }
    }

    /// The equation as text.
    pub fn equation(&self) -> String {
        match self.form {
            Form::Linear => format!(
                "y = {} {} {}·x",
                sig(self.a),
                sign(self.b),
                sig(self.b.abs())
            ),
            Form::Power => format!("y = {}·x^{}", sig(self.a), sig(self.b)),
            Form::Logarithmic => format!(
                "y = {} {} {}·ln x",
                sig(self.a),
                sign(self.b),
                sig(self.b.abs())
            ),
        }
    }
}

fn sign(v: f64) -> &'static str {
    if v < 0.0 { "−" } else { "+" }
}

/// Coefficient of determination of predictions `yhat` for `y`.
pub fn r_squared(y: &[f64], yhat: &[f64]) -> f64 {
    let n = y.len() as f64;
    let m = y.iter().sum::<f64>() / n;
    let ss_tot: f64 = y.iter().map(|v| (v - m).powi(2)).sum();
    let ss_res: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b).powi(2)).sum();
    if ss_tot <= 1e-300 {
        if ss_res <= 1e-300 { 1.0 } else { 0.0 }
    } else {
        1.0 - ss_res / ss_tot
    }
}

pub(super) fn finite_pairs(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    x.iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip()
}

/// Least-squares fit of `form` to the finite (x, y) pairs; None when impossible (fewer than two
/// distinct x, or non-positive values for a logarithm).
pub fn fit_trend(form: Form, x: &[f64], y: &[f64]) -> Option<TrendFit> {
    let (x, y) = finite_pairs(x, y);
    let (tx, ty): (Vec<f64>, Vec<f64>) = match form {
        Form::Linear => (x.clone(), y.clone()),
        Form::Power => {
            if x.iter().chain(&y).any(|v| *v <= 0.0) {
                return None;
            }
            (
                x.iter().map(|v| v.ln()).collect(),
                y.iter().map(|v| v.ln()).collect(),
            )
        }
        Form::Logarithmic => {
            if x.iter().any(|v| *v <= 0.0) {
                return None;
            }
            (x.iter().map(|v| v.ln()).collect(), y.clone())
        }
    };
    let (slope, icpt) = linear_fit(&tx, &ty)?;
    let a = if form == Form::Power {
        icpt.exp()
    } else {
        icpt
    };
    let mut f = TrendFit {
        form,
        a,
        b: slope,
        r2: 0.0,
        n: x.len(),
    };
    let yhat: Vec<f64> = x.iter().map(|&v| f.eval(v)).collect();
    f.r2 = r_squared(&y, &yhat);
    Some(f)
}

/// The better (larger R²) of the linear and power-law fits.
pub fn best_fit(x: &[f64], y: &[f64]) -> Option<TrendFit> {
    let l = fit_trend(Form::Linear, x, y);
    let p = fit_trend(Form::Power, x, y);
    match (l, p) {
        (Some(l), Some(p)) => Some(if p.r2 > l.r2 { p } else { l }),
        (l, p) => l.or(p),
    }
}

/// Direction of a trend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Increasing.
    Up,
    /// Decreasing.
    Down,
    /// Change within ±[`FLAT_CHANGE`] of the mean.
    Flat,
}

impl Direction {
    pub(super) fn words(self) -> &'static str {
        match self {
            Direction::Up => "increasing",
            Direction::Down => "decreasing",
            Direction::Flat => "flat",
        }
    }
}

/// Change of the linear fit over the swept range relative to the mean |y| [-].
pub fn relative_change(x: &[f64], y: &[f64]) -> Option<f64> {
    let (x, y) = finite_pairs(x, y);
    let f = fit_trend(Form::Linear, &x, &y)?;
    let lo = x.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let m = y.iter().map(|v| v.abs()).sum::<f64>() / y.len() as f64;
    if m <= 0.0 {
        return None;
    }
    Some(f.b * (hi - lo) / m)
}

/// Direction of rockdem's data ([`relative_change`] against ±[`FLAT_CHANGE`]).
pub fn direction(x: &[f64], y: &[f64]) -> Option<Direction> {
    let c = relative_change(x, y)?;
    Some(if c > FLAT_CHANGE {
        Direction::Up
    } else if c < -FLAT_CHANGE {
        Direction::Down
    } else {
        Direction::Flat
    })
}

/// Direction the paper states: from its trend word, else from its end values.
pub fn paper_direction(trend: &str, from: Option<f64>, to: Option<f64>) -> Direction {
    match trend {
        "none" => Direction::Flat,
        "increasing" => Direction::Up,
        "linear_decrease" | "logarithmic_decrease" | "negative_power_law" => Direction::Down,
        _ => match (from, to) {
            (Some(a), Some(b)) if b < a => Direction::Down,
            _ => Direction::Up,
        },
    }
}

/// The form a stated trend names (None: direction only).
pub fn stated_form(trend: &str) -> Option<Form> {
    match trend {
        "linear" | "linear_decrease" => Some(Form::Linear),
        "power_law" | "negative_power_law" => Some(Form::Power),
        "logarithmic_decrease" => Some(Form::Logarithmic),
        _ => None,
    }
}

/// A verdict of the summary table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// |relative error| ≤ [`VALUE_TOLERANCE`].
    Within,
    /// |relative error| > [`VALUE_TOLERANCE`].
    Differs,
    /// Stated trend (direction and form) reproduced, or a qualitative statement holds.
    Reproduced,
    /// Direction reproduced, but the stated form does not fit (R² < [`SHAPE_R2`]) or cannot be
    /// tested (two points).
    DirectionOnly,
    /// Not reproduced.
    NotReproduced,
    /// No meaningful comparison (see the note).
    NotComparable,
    /// A process parameter or an input of the study, not a result.
    Input,
    /// The runs needed are missing or failed.
    NotRun,
}

impl Verdict {
    /// Table text.
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Within => "within 10 %",
            Verdict::Differs => "differs > 10 %",
            Verdict::Reproduced => "reproduced",
            Verdict::DirectionOnly => "direction only",
            Verdict::NotReproduced => "not reproduced",
            Verdict::NotComparable => "not comparable",
            Verdict::Input => "input",
            Verdict::NotRun => "not run",
        }
    }
}

/// Verdict on a value: relative error and within/differs.
pub fn value_verdict(paper: f64, ours: f64, tol: f64) -> (Option<f64>, Verdict) {
    if !(paper.is_finite() && ours.is_finite()) {
        return (None, Verdict::NotRun);
    }
    if paper == 0.0 {
        return (None, Verdict::NotComparable);
    }
    let e = (ours - paper) / paper;
    (
        Some(e),
        if e.abs() <= tol {
            Verdict::Within
        } else {
            Verdict::Differs
        },
    )
}

/// Outcome of [`judge_trend`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrendJudgement {
    /// Verdict.
    pub verdict: Verdict,
    /// Paper's direction.
    pub paper: Direction,
    /// rockdem's direction.
    pub ours: Option<Direction>,
    /// Fit of the stated form, if it names one.
    pub stated_fit: Option<TrendFit>,
    /// Best of linear/power.
    pub best: Option<TrendFit>,
    /// Explanation.
    pub text: String,
}

/// Does rockdem's (x, y) reproduce the stated trend? Reproduced: same direction and, when the
/// trend names a form, that form fits with R² ≥ [`SHAPE_R2`] (three or more points). Direction
/// only: same direction, form not met or untestable. Not reproduced: other direction.
pub fn judge_trend(
    trend: &str,
    from: Option<f64>,
    to: Option<f64>,
    x: &[f64],
    y: &[f64],
) -> TrendJudgement {
    let paper = paper_direction(trend, from, to);
    let (fx, fy) = finite_pairs(x, y);
    let best = best_fit(&fx, &fy);
    let form = stated_form(trend);
    let stated_fit = form.and_then(|f| fit_trend(f, &fx, &fy));
    let Some(ours) = direction(&fx, &fy) else {
        return TrendJudgement {
            verdict: Verdict::NotRun,
            paper,
            ours: None,
            stated_fit,
            best,
            text: format!("{} valid point(s): no trend", fx.len()),
        };
    };
    let change = relative_change(&fx, &fy).unwrap_or(f64::NAN);
    let mut text = format!(
        "rockdem {} ({:+.0} % of the mean over the range); paper {}",
        ours.words(),
        100.0 * change,
        trend.replace('_', " ")
    );
    let verdict = if ours != paper {
        Verdict::NotReproduced
    } else if let Some(f) = form {
        match stated_fit {
            Some(sf) if fx.len() >= 3 && sf.r2 >= SHAPE_R2 => {
                let _ = write!(text, "; {:?} R² = {:.3}", f, sf.r2);
                Verdict::Reproduced
            }
            Some(sf) if fx.len() >= 3 => {
                let _ = write!(text, "; {:?} R² = {:.3} < {SHAPE_R2}", f, sf.r2);
                Verdict::DirectionOnly
            }
            _ => {
                let _ = write!(text, "; form not testable with {} points", fx.len());
                Verdict::DirectionOnly
            }
        }
    } else {
        Verdict::Reproduced
    };
    TrendJudgement {
        verdict,
        paper,
        ours: Some(ours),
        stated_fit,
        best,
        text,
    }
}

/// Relative change over the swept range, S = (y(x_hi) − y(x_lo)) / y(x_lo), from the measured
/// runs at the lowest and highest x (non-finite points skipped).
pub fn sensitivity(x: &[f64], y: &[f64]) -> Option<f64> {
    let (x, y) = finite_pairs(x, y);
    if x.len() < 2 {
        return None;
    }
    let lo = (0..x.len()).min_by(|&a, &b| x[a].total_cmp(&x[b]))?;
    let hi = (0..x.len()).max_by(|&a, &b| x[a].total_cmp(&x[b]))?;
    if lo == hi || y[lo] == 0.0 {
        return None;
    }
    Some((y[hi] - y[lo]) / y[lo])
}

/// Names ordered by |S|, largest first (ties keep input order).
pub fn ranking(s: &[(String, f64)]) -> Vec<String> {
    let mut v: Vec<&(String, f64)> = s.iter().filter(|p| p.1.is_finite()).collect();
    v.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    v.into_iter().map(|p| p.0.clone()).collect()
}

/// Parse a ranking written as "a > b > c".
pub fn parse_ranking(s: &str) -> Vec<String> {
    s.split('>')
        .map(|p| p.trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

/// Compare rockdem's ranking with the paper's over the paper's items: (same order, concordant
/// pairs, pairs compared).
pub fn ranking_agreement(paper: &[String], ours: &[String]) -> (bool, usize, usize) {
    let pos = |n: &String| ours.iter().position(|o| o == n);
    let items: Vec<(usize, usize)> = paper
        .iter()
        .enumerate()
        .filter_map(|(i, n)| pos(n).map(|j| (i, j)))
        .collect();
    let mut good = 0;
    let mut total = 0;
    for a in 0..items.len() {
        for b in a + 1..items.len() {
            total += 1;
            if (items[a].0 < items[b].0) == (items[a].1 < items[b].1) {
                good += 1;
            }
        }
    }
    (items.len() == paper.len() && good == total, good, total)
}

//! Cohesion calibration: c̄ found so that the UCS meets a target, by secant / regula falsi
//! ([`calibrate`], local runs) or by interpolation on a fixed grid ([`grid_status`], job files).

use super::{CyclicTarget, TensileMode, round_sig};
use serde::{Deserialize, Serialize};

/// One calibration run: c̄ and the UCS it gave.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CalPoint {
    /// Bond cohesion [MPa].
    pub cohesion_mpa: f64,
    /// UCS peak [MPa].
    pub ucs_mpa: f64,
}

/// How a calibration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchStatus {
    /// A run is within the tolerance.
    Converged,
    /// The target lies between two runs but the run budget is spent (c̄ interpolated).
    Bracketed,
    /// The UCS stops responding to c̄ before the target (or c̄ would leave its bounds).
    Unreachable,
    /// Budget spent without a bracket.
    Budget,
    /// A run failed.
    Failed,
}

/// The runs of one calibration and how it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Search {
    /// Runs in the order made.
    pub points: Vec<CalPoint>,
    /// Outcome.
    pub status: SearchStatus,
}

/// Smallest and largest c̄ the calibration may try [MPa].
pub const COHESION_BOUNDS_MPA: (f64, f64) = (0.1, 2000.0);

fn bracket(points: &[CalPoint], target: f64) -> (Option<CalPoint>, Option<CalPoint>) {
    let lo = points
        .iter()
        .filter(|p| p.ucs_mpa < target)
        .max_by(|a, b| a.ucs_mpa.total_cmp(&b.ucs_mpa))
        .copied();
    let hi = points
        .iter()
        .filter(|p| p.ucs_mpa >= target)
        .min_by(|a, b| a.ucs_mpa.total_cmp(&b.ucs_mpa))
        .copied();
    (lo, hi)
}

/// c̄ interpolated linearly between the runs bracketing `target` (closest from below and above).
pub fn interpolate_cohesion(points: &[CalPoint], target: f64) -> Option<f64> {
    let (Some(lo), Some(hi)) = bracket(points, target) else {
        return None;
    };
    if hi.ucs_mpa == lo.ucs_mpa {
        return Some(0.5 * (lo.cohesion_mpa + hi.cohesion_mpa));
    }
    Some(
        lo.cohesion_mpa
            + (target - lo.ucs_mpa) * (hi.cohesion_mpa - lo.cohesion_mpa)
                / (hi.ucs_mpa - lo.ucs_mpa),
    )
}

/// Status of a finished set of runs (no further runs possible).
pub fn grid_status(points: &[CalPoint], target: f64, tol: f64) -> SearchStatus {
    if points
        .iter()
        .any(|p| (p.ucs_mpa - target).abs() <= tol * target)
    {
        SearchStatus::Converged
    } else if interpolate_cohesion(points, target).is_some() {
        SearchStatus::Bracketed
    } else if points.is_empty() {
        SearchStatus::Failed
    } else {
        SearchStatus::Unreachable
    }
}

/// Find c̄ with UCS(c̄) = `target` within `tol` (relative), starting at `start`, with at most
/// `max_runs` evaluations of `eval` (None = the run failed).
///
/// Step rule: with a bracket, regula falsi between the closest runs below and above the target
/// (bisection when that lands outside the bracket or on a c̄ already run); without one, a secant
/// through the two runs nearest the target side (first step: proportional, c̄·target/UCS), the step
/// limited to a factor 4 (8 for the first). The target is declared unreachable when c̄ was raised
/// (lowered) by ≥ 50 % without the UCS moving 5 % towards it, or when c̄ would leave
/// [`COHESION_BOUNDS_MPA`]. Trial values are rounded to 4 significant digits.
pub fn calibrate(
    target: f64,
    start: f64,
    tol: f64,
    max_runs: usize,
    mut eval: impl FnMut(f64) -> Option<f64>,
) -> Search {
    let mut points: Vec<CalPoint> = Vec::new();
    let mut x = round_sig(start, 4);
    loop {
        let Some(y) = eval(x) else {
            return Search {
                points,
                status: SearchStatus::Failed,
            };
        };
        points.push(CalPoint {
            cohesion_mpa: x,
            ucs_mpa: y,
        });
        if (y - target).abs() <= tol * target {
            return Search {
                points,
                status: SearchStatus::Converged,
            };
        }
        let out_of_budget = |points: Vec<CalPoint>| {
            let status = if interpolate_cohesion(&points, target).is_some() {
                SearchStatus::Bracketed
            } else {
                SearchStatus::Budget
            };
            Search { points, status }
        };
        if points.len() >= max_runs {
            return out_of_budget(points);
        }
        let tried = |v: f64, points: &[CalPoint]| {
            points
                .iter()
                .any(|p| (p.cohesion_mpa - v).abs() <= 0.005 * v.abs())
        };
        let next = match bracket(&points, target) {
            (Some(lo), Some(hi)) => {
                let (a, b) = (
                    lo.cohesion_mpa.min(hi.cohesion_mpa),
                    lo.cohesion_mpa.max(hi.cohesion_mpa),
                );
                let mut v = interpolate_cohesion(&points, target).unwrap_or(0.5 * (a + b));
                v = round_sig(v, 4);
                if !(v > a && v < b) || tried(v, &points) {
                    v = round_sig(0.5 * (a + b), 4);
                }
                if tried(v, &points) {
                    return out_of_budget(points);
                }
                v
            }
            (lo, hi) => {
                let up = hi.is_none() && lo.is_some();
                let mut side: Vec<CalPoint> = points.clone();
                side.sort_by(|a, b| a.cohesion_mpa.total_cmp(&b.cohesion_mpa));
                if !up {
                    side.reverse();
                }
                // side: ordered so that the last element is the furthest run in the needed direction.
                let n = side.len();
                let last = side[n - 1];
                let guess = if n >= 2 {
                    let prev = side[n - 2];
                    let dx = last.cohesion_mpa - prev.cohesion_mpa;
                    let dy = last.ucs_mpa - prev.ucs_mpa;
                    let moved_x = (last.cohesion_mpa / prev.cohesion_mpa).ln().abs() >= 1.5f64.ln();
                    let gain = if up { dy } else { -dy };
                    if moved_x && gain < 0.05 * (target - prev.ucs_mpa).abs() {
                        return Search {
                            points,
                            status: SearchStatus::Unreachable,
                        };
                    }
                    if dx != 0.0 && dy / dx > 0.0 {
                        last.cohesion_mpa + (target - last.ucs_mpa) * dx / dy
                    } else {
                        last.cohesion_mpa * if up { 2.0 } else { 0.5 }
                    }
                } else if last.ucs_mpa > 0.0 {
                    last.cohesion_mpa * target / last.ucs_mpa
                } else {
                    last.cohesion_mpa * 2.0
                };
                let f = if n >= 2 { 4.0 } else { 8.0 };
                let c = last.cohesion_mpa;
                let v = if up {
                    guess.clamp(c * 1.05, c * f)
                } else {
                    guess.clamp(c / f, c / 1.05)
                };
                let v = round_sig(v, 4);
                if !(COHESION_BOUNDS_MPA.0..=COHESION_BOUNDS_MPA.1).contains(&v) {
                    return Search {
                        points,
                        status: SearchStatus::Unreachable,
                    };
                }
                v
            }
        };
        x = next;
    }
}

/// One calibration: its target, tensile mode and runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Target.
    pub target: CyclicTarget,
    /// How σ̄c moves.
    pub mode: TensileMode,
    /// "secant / regula falsi on c̄" or "grid + interpolation".
    pub method: String,
    /// Runs and status.
    pub search: Search,
}

impl Calibration {
    /// The run closest to the target.
    pub fn best(&self) -> Option<CalPoint> {
        self.search
            .points
            .iter()
            .min_by(|a, b| {
                (a.ucs_mpa - self.target.ucs_mpa)
                    .abs()
                    .total_cmp(&(b.ucs_mpa - self.target.ucs_mpa).abs())
            })
            .copied()
    }

    /// Calibrated c̄: the best run's when converged, else interpolated between bracketing runs.
    pub fn cohesion(&self) -> Option<f64> {
        match self.search.status {
            SearchStatus::Converged => self.best().map(|p| p.cohesion_mpa),
            _ => interpolate_cohesion(&self.search.points, self.target.ucs_mpa),
        }
    }

    /// Relative error of the best run [-].
    pub fn residual(&self) -> Option<f64> {
        self.best()
            .map(|p| (p.ucs_mpa - self.target.ucs_mpa) / self.target.ucs_mpa)
    }

    /// Largest UCS reached [MPa].
    pub fn max_ucs(&self) -> Option<CalPoint> {
        self.search
            .points
            .iter()
            .max_by(|a, b| a.ucs_mpa.total_cmp(&b.ucs_mpa))
            .copied()
    }
}

//! The calibration sequence: the micro-parameters that each set one macro property, solved
//! together by a damped Newton–Broyden iteration on the means over every packing.
//!
//! PFC practice (Potyondy & Cundall 2004, IJRMMS 41:1329) pairs each macro property with the
//! micro-parameters that control it most: Young's modulus with the moduli E* and Ē*, Poisson's
//! ratio with the stiffness ratios κ* and κ̄*, the strength with the bond strengths c̄ and σ̄c, and
//! the growth of strength with confinement with the friction (μ, φ̄) and the share of shear
//! failures (σ̄c/c̄). The pairs are coupled (κ* moves E and the peak as much as ν), so they are
//! solved together.
//! A global search (CMA-ES, [`crate::fit::diagnose::fit_parameters`]) started where the first guess
//! lies far off spends its budget near the start; the sequence brings the model into the right
//! region in about ten evaluations, and the search then polishes.
//!
//! **Directions** x, each applied to the values of the starting model:
//! - `modulus`: E*, Ē* × eˣ;
//! - `stiffness_ratio`: κ*, κ̄* × eˣ;
//! - `strength`: c̄, σ̄c × eˣ (bonded models);
//! - `friction`: μ + x, and tan φ̄ + x in bonded models (the sliding and the bond shear envelope
//!   steepened together); μ stays ≤ 1 ([`MAX_FRICTION`]);
//! - `failure_mode`: σ̄c × eˣ alone (bonded models). A bond that fails in tension fails at a
//!   stress the confinement hardly changes; raising σ̄c over c̄ makes more of them fail in shear,
//!   on the pressure-dependent envelope τ = c̄ + σ·tan φ̄ (physics notes, LPB). Without it a start
//!   with σ̄c = c̄ cannot reach a steep envelope by μ and φ̄ alone: on the GPM at scale 0.5, μ = 2
//!   and φ̄ = 50° both left φ at 25° until σ̄c went from 13 to 60 MPa (φ 34°).
//!
//! **Properties** r, each matched by the directions named:
//! - r_E = ⟨ln(E_model / E_lab)⟩ over the tests ← `modulus`;
//! - r_ν = (ν̄_model − ν̄_lab) / 0.25 ([`crate::fit::misfit::POISSON_SCALE`]) ← `stiffness_ratio`;
//! - r_q = ⟨ln(q_model / q_lab)⟩ over the tests ← `strength`;
//! - r_b = (b_model − b_lab) / b_lab, b the least-squares slope of σ1 = a + b·σ3 over the peaks
//!   (two σ3 at least; b = (1 + sin φ)/(1 − sin φ)) ← `friction`, `failure_mode`.
//!
//! Bars and ⟨⟩ are means over the tests where both lab and model have the value, compared as the
//! misfit compares them ([`crate::fit::misfit::summaries_at`]); r is the mean of each residual
//! over the packings. E and the peak are matched test by test, as the misfit's relative errors
//! take them: when E grows with σ3 less than the lab's, the mean log ratio spreads the errors
//! about zero, where the ratio of the means would leave the lowest σ3, whose E is smallest, off
//! by most of the difference. A property the measurements lack, and the directions matched to
//! it, are left out.
//!
//! **Iteration.** A quasi-Newton (Broyden) iteration from a physics prior for J = ∂r/∂x: each
//! direction moves its own property at its nominal rate, and nothing else:
//! - ∂r_E/∂x = 1: an elastic assembly's modulus is proportional to its spring constants;
//! - ∂r_q/∂x = 1: a bond-controlled peak is proportional to the bond strengths;
//! - ∂r_ν/∂x = 0.2/0.25: the uniform-strain (Voigt) estimate for a random 3D assembly of springs,
//!   ν = (1 − α)/(4 + α) with α = k_s/k_n = 1/κ*, has dν/d ln κ* = 5α/(4 + α)² = 0.2 at κ* = 1;
//! - ∂r_b/∂x = (db/dμ)/b_lab for `friction`, with φ = atan μ, the sliding limit of a frictional
//!   assembly;
//! - ∂r_b/∂x = 0.15 and ∂r_q/∂x = 0.28 for `failure_mode`: measured on the GPM at scale 0.5
//!   (σ̄c 13 → 60 MPa at φ̄ = 50°: φ 25° → 34°, q at 3 MPa × 1.5).
//!
//! Finite differences at a first guess are no better: where the bonds of a weak start break on
//! loading, E, ν and the peak barely answer a 25 % change, and a Newton step on such a Jacobian
//! goes anywhere. Each step is Δx = −J⁺·r (SVD pseudo-inverse), scaled so that no coordinate moves
//! more than its trust radius (ln 3, and 0.4 for μ, × a factor that halves on every rejected step
//! and grows × 1.5 on an accepted one), clamped into the ranges of
//! [`crate::fit::calibrate::range_of`]; a direction already at a bound that the step would push
//! further out is held there and the step solved again without it (μ at its cap then leaves the
//! slope to the directions that can still move). Every new point updates J (Broyden:
//! J ← J + (Δr − J·Δx)·Δxᵀ / Δxᵀ·Δx), so the couplings (κ* moves E and the peak as much as ν)
//! are learnt from the steps; a point is accepted when the root-mean-square of r falls. The
//! iteration stops at the evaluation budget, at an RMS residual below [`TOLERANCE`], or when the
//! trust factor falls below 1/16 (the scatter of the packings, not the model, then sets r).

use crate::error::Result;
use crate::fit::evaluator::Evaluator;
use crate::fit::misfit::POISSON_SCALE;
use crate::lab::measured::Measurements;
use crate::lab::params::{get_parameter, set_parameters};
use crate::lab::simulate::ModelTest;
use crate::lab::study::RunConfig;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::fmt::Write as _;

mod property;
pub use property::Property;

/// RMS residual at which the sequence stops (1 % on E and the peak, 0.0025 on ν).
pub const TOLERANCE: f64 = 0.01;

/// How a direction moves one parameter with its coordinate x.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Move {
    /// v·eˣ.
    Scale,
    /// v + x.
    Shift,
    /// An angle in degrees whose tangent is shifted: atan(tan v + x).
    TanShift,
}

impl Move {
    fn apply(self, v: f64, x: f64) -> f64 {
        match self {
            Move::Scale => v * x.exp(),
            Move::Shift => v + x,
            Move::TanShift => (v.to_radians().tan() + x).atan().to_degrees(),
        }
    }

    /// The coordinate that takes `v` to `target`.
    fn coordinate(self, v: f64, target: f64) -> f64 {
        match self {
            Move::Scale => (target / v).ln(),
            Move::Shift => target - v,
            Move::TanShift => target.to_radians().tan() - v.to_radians().tan(),
        }
    }
}

/// The fit parameter of an effect, moved beside the base directions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EffectAxis {
    /// Its parameter path (`effects.<kind>.<name>`).
    pub parameter: String,
    /// Moved by a factor (a positive log-scale parameter) rather than a shift.
    pub scale: bool,
    /// Trust radius of its coordinate: ln 3 for a factor, a quarter of the range for a shift.
    pub trust: f64,
}

impl EffectAxis {
    /// The axis of `parameter` in `model` (its range from the effect's catalogue entry).
    pub fn of(model: &RunConfig, parameter: &str) -> Result<Self> {
        let v = get_parameter(model, parameter)?;
        let (lo, hi, log) = crate::fit::calibrate::range_of(model, parameter, v);
        let scale = log && v > 0.0;
        Ok(Self {
            parameter: parameter.to_string(),
            scale,
            trust: if scale { 3f64.ln() } else { (hi - lo) / 4.0 },
        })
    }

    /// The axes of every fit parameter of every effect in `model`, in the model's order.
    pub fn all_of(model: &RunConfig) -> Result<Vec<Self>> {
        model
            .effects
            .iter()
            .flat_map(|e| {
                e.get()
                    .parameters()
                    .into_iter()
                    .map(move |p| format!("effects.{}.{}", e.kind(), p.name))
            })
            .map(|p| Self::of(model, &p))
            .collect()
    }

    fn probe(&self) -> f64 {
        0.5 * self.trust
    }
}

/// One micro-parameter direction of the sequence.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// E* and Ē* scaled together.
    Modulus,
    /// κ* and κ̄* scaled together.
    StiffnessRatio,
    /// c̄ and σ̄c scaled together (bonded models).
    Strength,
    /// μ and tan φ̄ shifted together (φ̄ in bonded models).
    Friction,
    /// σ̄c alone scaled: the share of bonds that fail in shear (bonded models).
    FailureMode,
    /// An effect's fit parameter (its column of J is measured by one probe step).
    Effect(EffectAxis),
}

impl Direction {
    /// Every direction, in the order of the sequence.
    pub const ALL: [Direction; 5] = [
        Direction::Modulus,
        Direction::StiffnessRatio,
        Direction::Strength,
        Direction::Friction,
        Direction::FailureMode,
    ];

    /// The config parameters the direction moves, and how.
    fn moves(&self, model: &RunConfig) -> Vec<(&str, Move)> {
        match self {
            Direction::Modulus => vec![
                ("material.contact_modulus_gpa", Move::Scale),
                ("material.bond_modulus_gpa", Move::Scale),
            ],
            Direction::StiffnessRatio => vec![
                ("material.contact_stiffness_ratio", Move::Scale),
                ("material.bond_stiffness_ratio", Move::Scale),
            ],
            Direction::Strength => vec![
                ("material.bond_cohesion_mpa", Move::Scale),
                ("material.bond_tensile_strength_mpa", Move::Scale),
            ],
            Direction::Friction if model.material.bonded => vec![
                ("material.friction", Move::Shift),
                ("material.bond_friction_angle_deg", Move::TanShift),
            ],
            Direction::Friction => vec![("material.friction", Move::Shift)],
            Direction::FailureMode => vec![("material.bond_tensile_strength_mpa", Move::Scale)],
            Direction::Effect(a) => {
                vec![(
                    a.parameter.as_str(),
                    if a.scale { Move::Scale } else { Move::Shift },
                )]
            }
        }
    }

    /// The property the direction is matched to (none for an effect: it may move any).
    pub fn property(&self) -> Option<Property> {
        match self {
            Direction::Modulus => Some(Property::Modulus),
            Direction::StiffnessRatio => Some(Property::Poisson),
            Direction::Strength => Some(Property::Peak),
            Direction::Friction | Direction::FailureMode => Some(Property::Slope),
            Direction::Effect(_) => None,
        }
    }

    /// Name in reports.
    pub fn name(&self) -> String {
        match self {
            Direction::Modulus => "modulus (E*, Ē*)".into(),
            Direction::StiffnessRatio => "stiffness ratio (κ*, κ̄*)".into(),
            Direction::Strength => "bond strength (c̄, σ̄c)".into(),
            Direction::Friction => "friction (μ, tan φ̄)".into(),
            Direction::FailureMode => "tension/shear (σ̄c)".into(),
            Direction::Effect(a) => a.parameter.clone(),
        }
    }

    fn multiplicative(&self) -> bool {
        match self {
            Direction::Friction => false,
            Direction::Effect(a) => a.scale,
            _ => true,
        }
    }

    fn trust(&self) -> f64 {
        match self {
            Direction::Friction => 0.4,
            Direction::Effect(a) => a.trust,
            _ => 3f64.ln(),
        }
    }

    /// The coordinate's range: the intersection over the direction's parameters of their
    /// calibration ranges.
    fn bounds(&self, model: &RunConfig) -> Result<(f64, f64)> {
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for (p, m) in self.moves(model) {
            let v = get_parameter(model, p)?;
            let (a, b, _) = crate::fit::calibrate::range_of(model, p, v);
            let b = match m {
                Move::TanShift => b.min(89.0),
                Move::Shift if p == "material.friction" => b.min(MAX_FRICTION),
                _ => b,
            };
            lo = lo.max(m.coordinate(v, a));
            hi = hi.min(m.coordinate(v, b));
        }
        Ok((lo.min(0.0), hi.max(0.0)))
    }
}

/// One evaluated point of the sequence.
#[derive(Debug, Clone, Serialize)]
pub struct SequencePoint {
    /// Coordinates, one per direction (log factors; the shift for friction).
    pub coordinates: Vec<f64>,
    /// Residuals, one per property (None when a run gave no value).
    pub residuals: Option<Vec<f64>>,
    /// Whether the point became the current one.
    pub accepted: bool,
}

/// The result of a calibration sequence.
#[derive(Debug, Clone, Serialize)]
pub struct Sequence {
    /// The directions moved.
    pub directions: Vec<Direction>,
    /// The properties evaluated (the residuals of every point, in this order).
    pub properties: Vec<Property>,
    /// Those left out of the iteration: no direction moves them (module docs of [`sequence_in`]).
    pub left_out: Vec<Property>,
    /// Every point evaluated, the start first.
    pub points: Vec<SequencePoint>,
    /// The best point's model.
    pub model: RunConfig,
    /// RMS residual at the start.
    pub start_rms: f64,
    /// RMS residual at the best point.
    pub rms: f64,
}

/// Root mean square of the residuals whose weight is 1 (the others are 0).
fn weighted_rms(r: &[f64], weight: &[f64]) -> f64 {
    let n: f64 = weight.iter().sum();
    let s: f64 = r.iter().zip(weight).map(|(x, w)| w * x * x).sum();
    (s / n.max(1.0)).sqrt()
}

/// The model at coordinates `x` of `dirs` from `start` (a parameter two directions move gets
/// both moves).
fn build(start: &RunConfig, dirs: &[Direction], x: &[f64]) -> Result<RunConfig> {
    let mut values: Vec<(&str, f64)> = Vec::new();
    for (d, &xi) in dirs.iter().zip(x) {
        for (p, m) in d.moves(start) {
            match values.iter_mut().find(|(n, _)| *n == p) {
                Some((_, v)) => *v = m.apply(*v, xi),
                None => values.push((p, m.apply(get_parameter(start, p)?, xi))),
            }
        }
    }
    let mut m = start.clone();
    set_parameters(&mut m, &values)?;
    Ok(m)
}

/// The directions the measurements and the model support, in [`Direction::ALL`] order.
pub fn directions(model: &RunConfig, measured: &Measurements) -> Vec<Direction> {
    Direction::ALL
        .into_iter()
        .filter(|d| d.property().is_some_and(|p| p.measured(measured)))
        .filter(|d| {
            model.material.bonded || !matches!(d, Direction::Strength | Direction::FailureMode)
        })
        .collect()
}

/// The properties matched by `dirs`, in [`Property::ALL`] order.
fn properties(dirs: &[Direction]) -> Vec<Property> {
    Property::ALL
        .into_iter()
        .filter(|p| dirs.iter().any(|d| d.property() == Some(*p)))
        .collect()
}

/// What a sequence moves and matches beyond the base directions and their properties.
#[derive(Debug, Clone, Default)]
pub struct Scope {
    /// Effect fit parameters, moved beside the base directions.
    pub effects: Vec<EffectAxis>,
    /// Match every property the measurements hold, also those no base direction moves (E
    /// growth with σ3): sequences whose results are compared need the same residuals.
    pub every_property: bool,
}

/// Fewest evaluations a sequence can use: the start and one step.
pub fn min_evaluations() -> usize {
    2
}

/// Run the sequence from `model` within `evaluations` model evaluations (each on every packing).
pub fn sequence(
    model: &RunConfig,
    measured: &Measurements,
    packings: &[Evaluator],
    evaluations: usize,
) -> Result<Sequence> {
    sequence_in(model, measured, packings, evaluations, &Scope::default())
}

/// [`sequence`] with the directions and properties of `scope`. An effect axis's column of J has
/// no prior: the first evaluations after the start move each effect axis alone in turn, by half
/// its trust radius, and its column is that step's finite difference (the point is accepted, and
/// the next probe starts from it, if it is better). A property no base direction is matched to
/// takes part only when a probe shows its axis can remove a quarter of its residual within the
/// trust radius; otherwise it is listed in [`Sequence::left_out`] and neither steps nor
/// acceptance use it.
pub fn sequence_in(
    model: &RunConfig,
    measured: &Measurements,
    packings: &[Evaluator],
    evaluations: usize,
    scope: &Scope,
) -> Result<Sequence> {
    let mut dirs = directions(model, measured);
    dirs.extend(scope.effects.iter().cloned().map(Direction::Effect));
    let props = if scope.every_property {
        Property::ALL
            .into_iter()
            .filter(|p| p.measured(measured))
            .collect()
    } else {
        properties(&dirs)
    };
    crate::ensure!(
        !dirs.is_empty(),
        "calibration sequence: the measurements give none of E, nu or a peak"
    );
    crate::ensure!(
        evaluations >= min_evaluations(),
        "calibration sequence: evaluations = {evaluations} is below the allowed range [{}, ∞)",
        min_evaluations()
    );
    let bounds: Vec<(f64, f64)> = dirs
        .iter()
        .map(|d| d.bounds(model))
        .collect::<Result<_>>()?;
    let s3 = measured.confinements_mpa();
    let eval = |x: &[f64]| -> Result<Option<Vec<f64>>> {
        let m = build(model, &dirs, x)?;
        let runs: Vec<Vec<ModelTest>> = packings
            .iter()
            .map(|p| p.evaluate(&m, &s3))
            .collect::<Result<_>>()?;
        Ok(props
            .iter()
            .map(|p| {
                let v: Vec<f64> = runs
                    .iter()
                    .map(|r| p.residual(measured, r))
                    .collect::<Option<_>>()?;
                Some(v.iter().sum::<f64>() / v.len() as f64)
            })
            .collect())
    };
    let n = dirs.len();
    let mut x = vec![0.0; n];
    let Some(mut r) = eval(&x)? else {
        crate::bail!(
            "calibration sequence: the starting model `{}` gives no value for one of: {}",
            model.name,
            props
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", ")
        );
    };
    let mut points = vec![SequencePoint {
        coordinates: x.clone(),
        residuals: Some(r.clone()),
        accepted: true,
    }];
    let mut jac = prior_jacobian(&dirs, &props, model, measured);
    // A property no base direction is matched to (E growth with σ3) takes part only where the
    // effect's probe shows that it can remove a quarter of its residual within the effect's
    // trust radius: a row nothing moves would only add its noise to the RMS, and its Newton
    // step, −r/J with J ≈ 0, would use up the whole trust radius.
    let mut weight: Vec<f64> = props
        .iter()
        .map(|p| {
            if dirs.iter().any(|d| d.property() == Some(*p)) {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    let r0 = r.clone();
    for (k, d) in dirs.iter().enumerate() {
        let Direction::Effect(a) = d else { continue };
        let up = a.probe().min(bounds[k].1);
        let xk = if up > 0.0 {
            up
        } else {
            (-a.probe()).max(bounds[k].0)
        };
        if points.len() >= evaluations || xk == 0.0 {
            continue;
        }
        let mut xp = x.clone();
        xp[k] = xk;
        let rp = eval(&xp)?;
        if let Some(rp) = &rp {
            for i in 0..props.len() {
                jac[(i, k)] = (rp[i] - r[i]) / xk;
                if weight[i] == 0.0 && jac[(i, k)].abs() * a.trust >= 0.25 * r[i].abs() {
                    weight[i] = 1.0;
                }
            }
        }
        let accepted = rp
            .as_ref()
            .is_some_and(|rp| weighted_rms(rp, &weight) < weighted_rms(&r, &weight));
        points.push(SequencePoint {
            coordinates: xp.clone(),
            residuals: rp.clone(),
            accepted,
        });
        if let (true, Some(rp)) = (accepted, rp) {
            (x, r) = (xp, rp);
        }
    }
    let rms = |v: &[f64]| weighted_rms(v, &weight);
    let start_rms = rms(&r0);
    let w = DMatrix::from_diagonal(&DVector::from_column_slice(&weight));
    let mut trust = 1.0;
    while points.len() < evaluations && rms(&r) > TOLERANCE && trust >= 1.0 / 16.0 {
        let rw: Vec<f64> = r.iter().zip(&weight).map(|(a, b)| a * b).collect();
        let xn = step_within(&dirs, &(&w * &jac), &rw, trust, &x, &bounds);
        let dx = DVector::from_iterator(n, (0..n).map(|k| xn[k] - x[k]));
        if dx.norm() < 1e-12 {
            break;
        }
        let rn = eval(&xn)?;
        let accepted = rn.as_ref().is_some_and(|rn| rms(rn) < rms(&r));
        if let Some(rn) = &rn {
            let dr = DVector::from_column_slice(rn) - DVector::from_column_slice(&r);
            jac += (dr - &jac * &dx) * dx.transpose() / dx.norm_squared();
        }
        points.push(SequencePoint {
            coordinates: xn.clone(),
            residuals: rn.clone(),
            accepted,
        });
        match rn {
            Some(rn) if accepted => {
                x = xn;
                r = rn;
                trust = (trust * 1.5f64).min(1.0);
            }
            _ => trust *= 0.5,
        }
    }
    Ok(Sequence {
        model: build(model, &dirs, &x)?,
        directions: dirs,
        left_out: props
            .iter()
            .zip(&weight)
            .filter(|(_, w)| **w == 0.0)
            .map(|(p, _)| *p)
            .collect(),
        properties: props,
        points,
        start_rms,
        rms: rms(&r),
    })
}

/// A sequence and the mean misfits over the packings of its start and of its result.
#[derive(Debug, Clone)]
pub struct Scored {
    /// The sequence.
    pub sequence: Sequence,
    /// Mean misfit of the starting model.
    pub start_misfit: f64,
    /// Mean misfit of the sequence's model.
    pub misfit: f64,
}

impl Scored {
    /// Whether the sequence's model is the better one (it lowered the misfit).
    pub fn kept(&self) -> bool {
        self.misfit < self.start_misfit
    }

    /// The better of the sequence's model and `start` (the model the sequence began from).
    pub fn better(&self, start: &RunConfig) -> RunConfig {
        if self.kept() {
            self.sequence.model.clone()
        } else {
            start.clone()
        }
    }
}

/// [`sequence`], then the misfit ([`crate::fit::misfit`]) of its start and of its result on every
/// packing: a calibration starts from the better one.
pub fn scored_sequence(
    model: &RunConfig,
    measured: &Measurements,
    packings: &[Evaluator],
    evaluations: usize,
) -> Result<Scored> {
    scored_sequence_in(model, measured, packings, evaluations, &Scope::default())
}

/// [`scored_sequence`] with the directions and properties of `scope` ([`sequence_in`]).
pub fn scored_sequence_in(
    model: &RunConfig,
    measured: &Measurements,
    packings: &[Evaluator],
    evaluations: usize,
    scope: &Scope,
) -> Result<Scored> {
    let sequence = sequence_in(model, measured, packings, evaluations, scope)?;
    let mean =
        |m: &RunConfig| crate::fit::diagnose::replicate(m, measured, packings).map(|r| r.mean);
    Ok(Scored {
        start_misfit: mean(model)?,
        misfit: mean(&sequence.model)?,
        sequence,
    })
}

/// The prior Jacobian ∂r/∂x (rows: `props`, columns: `dirs`; module docs give each entry). The
/// iteration learns the rest of the couplings from its own steps.
fn prior_jacobian(
    dirs: &[Direction],
    props: &[Property],
    model: &RunConfig,
    measured: &Measurements,
) -> DMatrix<f64> {
    let slope = |mu: f64| {
        let s = mu.max(0.0).atan().sin();
        (1.0 + s) / (1.0 - s)
    };
    let mu = model.material.friction;
    let b_lab = measured_slope(measured).unwrap_or(slope(mu));
    let (lo, hi) = ((mu - 0.05).max(0.0), mu + 0.05);
    let friction = (slope(hi) - slope(lo)) / (hi - lo) / b_lab;
    let mut jac = DMatrix::zeros(props.len(), dirs.len());
    for (k, d) in dirs.iter().enumerate() {
        for (i, p) in props.iter().enumerate() {
            jac[(i, k)] = match (d, *p) {
                (Direction::Modulus, Property::Modulus) => 1.0,
                (Direction::Strength, Property::Peak) => 1.0,
                (Direction::StiffnessRatio, Property::Poisson) => 0.2 / POISSON_SCALE,
                (Direction::Friction, Property::Slope) => friction,
                (Direction::FailureMode, Property::Slope) => FAILURE_MODE_SLOPE,
                (Direction::FailureMode, Property::Peak) => FAILURE_MODE_PEAK,
                _ => 0.0,
            };
        }
    }
    jac
}

/// Highest μ the sequence moves to: the upper end of measured rock and mineral friction (Byerlee
/// 1978 gives 0.6–0.85); a model that needs more lacks physics, which the diagnosis is for.
const MAX_FRICTION: f64 = 1.0;

/// Prior ∂r_b/∂ln σ̄c (module docs).
const FAILURE_MODE_SLOPE: f64 = 0.15;
/// Prior ∂r_q/∂ln σ̄c (module docs).
const FAILURE_MODE_PEAK: f64 = 0.28;

/// Slope b of σ1 = a + b·σ3 over the measured peaks.
fn measured_slope(measured: &Measurements) -> Option<f64> {
    let (s3, s1): (Vec<f64>, Vec<f64>) = measured
        .confinements_mpa()
        .iter()
        .filter_map(|&s| Some((s, s + measured.summary_at(s)?.peak_deviatoric_stress_mpa?)))
        .unzip();
    crate::lab::curve::linear_fit(&s3, &s1)
        .map(|(b, _)| b)
        .filter(|b| *b > 0.0)
}

/// Δx = −J⁺·r, scaled so that no coordinate exceeds `trust` × its trust radius.
#[cfg(test)]
fn newton_step(dirs: &[Direction], jac: &DMatrix<f64>, r: &[f64], trust: f64) -> Vec<f64> {
    bounded_step(dirs, jac, r, trust, &vec![true; dirs.len()])
}

/// Δx = −J⁺·r over the directions still `free` (the others' columns are left out of J⁺ and their
/// steps are 0), scaled so that no coordinate exceeds `trust` × its trust radius.
fn bounded_step(
    dirs: &[Direction],
    jac: &DMatrix<f64>,
    r: &[f64],
    trust: f64,
    free: &[bool],
) -> Vec<f64> {
    let n = dirs.len();
    let mut j = jac.clone();
    for k in (0..n).filter(|&k| !free[k]) {
        j.column_mut(k).fill(0.0);
    }
    let pinv = j
        .pseudo_inverse(1e-9)
        .unwrap_or_else(|_| DMatrix::zeros(n, r.len()));
    let step = -(pinv * DVector::from_column_slice(r));
    let over = (0..n)
        .map(|k| step[k].abs() / (trust * dirs[k].trust()))
        .fold(1.0, f64::max);
    (0..n).map(|k| step[k] / over).collect()
}

/// The step from `x` within `bounds`: a direction at a bound that the step would push further
/// out is held there and the step solved again without it (an active set), so that the part of
/// a residual it was given goes to the directions that can still move; then clamped.
fn step_within(
    dirs: &[Direction],
    jac: &DMatrix<f64>,
    r: &[f64],
    trust: f64,
    x: &[f64],
    bounds: &[(f64, f64)],
) -> Vec<f64> {
    let n = dirs.len();
    let mut free = vec![true; n];
    loop {
        let step = bounded_step(dirs, jac, r, trust, &free);
        let blocked: Vec<usize> = (0..n)
            .filter(|&k| free[k])
            .filter(|&k| {
                (step[k] > 0.0 && x[k] >= bounds[k].1) || (step[k] < 0.0 && x[k] <= bounds[k].0)
            })
            .collect();
        if blocked.is_empty() || blocked.len() == free.iter().filter(|f| **f).count() {
            return (0..n)
                .map(|k| (x[k] + step[k]).clamp(bounds[k].0, bounds[k].1))
                .collect();
        }
        for k in blocked {
            free[k] = false;
        }
    }
}

/// Plain-text report of a sequence: each direction's change, each property's residual at the
/// start and at the best point, and every point.
pub fn format_sequence(s: &Sequence) -> String {
    let best = s
        .points
        .iter()
        .rfind(|p| p.accepted)
        .expect("the start is accepted");
    let first = s.points[0].residuals.as_deref().unwrap_or_default();
    let last = best.residuals.as_deref().unwrap_or_default();
    let mut out = String::new();
    let _ = writeln!(out, "{:<28} {:>12}", "direction", "change");
    for (k, d) in s.directions.iter().enumerate() {
        let x = best.coordinates[k];
        let change = if d.multiplicative() {
            format!("× {:.3}", x.exp())
        } else {
            format!("{x:+.3}")
        };
        let _ = writeln!(out, "{:<28} {change:>12}", d.name());
    }
    let _ = writeln!(out, "{:<28} {:>12} {:>10}", "property", "residual", "→");
    for (i, p) in s.properties.iter().enumerate() {
        let note = if s.left_out.contains(p) {
            "  (left out: nothing moves it)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "{:<28} {:>12.4} {:>10.4}{note}",
            p.name(),
            first[i],
            last[i]
        );
    }
    let _ = writeln!(out, "points (coordinates -> residuals; * accepted):");
    let f = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:+.3}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    for (i, p) in s.points.iter().enumerate() {
        let _ = writeln!(
            out,
            "  {i:>2}{} [{}] -> {}",
            if p.accepted { "*" } else { " " },
            f(&p.coordinates),
            p.residuals
                .as_deref()
                .map_or("no value".into(), |r| format!("[{}]", f(r)))
        );
    }
    let _ = writeln!(
        out,
        "RMS residual {:.4} -> {:.4} in {} evaluation(s)",
        s.start_rms,
        s.rms,
        s.points.len()
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear model r = A·x − b is solved in one Newton step once J = A.
    #[test]
    fn a_newton_step_solves_a_linear_system() {
        let dirs = Direction::ALL[..4].to_vec();
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, -0.3, 0.0, 0.2, 0.0, -0.8, 0.0, 0.1, 0.2, 0.9, 1.0, 0.5, 0.0, 0.1, 0.0, 1.6,
            ],
        );
        let x_true = DVector::from_column_slice(&[0.3, -0.5, 0.2, 0.1]);
        let r0 = -(&a * &x_true);
        let step = newton_step(&dirs, &a, r0.as_slice(), 1.0);
        for k in 0..4 {
            approx::assert_abs_diff_eq!(step[k], x_true[k], epsilon = 1e-9);
        }
    }

    /// With more directions than properties the step is the least-norm one: two directions on
    /// one property share it in proportion to their sensitivities.
    #[test]
    fn two_directions_on_one_property_share_the_step() {
        let dirs = vec![Direction::Friction, Direction::FailureMode];
        let jac = DMatrix::from_row_slice(1, 2, &[1.0, 0.5]);
        let step = newton_step(&dirs, &jac, &[-0.1], 1.0);
        approx::assert_relative_eq!(step[0] + 0.5 * step[1], 0.1, max_relative = 1e-12);
        approx::assert_relative_eq!(step[1] / step[0], 0.5, max_relative = 1e-12);
    }

    /// A step larger than the trust radius keeps its direction and is cut to the radius.
    #[test]
    fn a_long_step_is_cut_to_the_trust_radius() {
        let dirs = vec![Direction::Modulus, Direction::Friction];
        let jac = DMatrix::identity(2, 2);
        let step = newton_step(&dirs, &jac, &[-10.0, -1.0], 0.5);
        approx::assert_relative_eq!(step[0], 0.5 * 3f64.ln(), max_relative = 1e-12);
        approx::assert_relative_eq!(step[1] / step[0], 0.1, max_relative = 1e-12);
    }

    /// A direction at its bound that the step would push out is held, and the residual goes to
    /// the other direction on the same property: μ at its cap leaves the slope to σ̄c.
    #[test]
    fn a_direction_at_its_bound_is_held_and_the_others_take_its_share() {
        let dirs = vec![Direction::Friction, Direction::FailureMode];
        let jac = DMatrix::from_row_slice(1, 2, &[1.0, 0.5]);
        let bounds = [(-0.5, 0.0), (-1.0, 1.0)];
        let x = step_within(&dirs, &jac, &[-0.2], 1.0, &[0.0, 0.0], &bounds);
        approx::assert_abs_diff_eq!(x[0], 0.0, epsilon = 1e-15);
        approx::assert_relative_eq!(0.5 * x[1], 0.2, max_relative = 1e-12);
        // Inside the bounds it is the plain least-norm step.
        let free = step_within(&dirs, &jac, &[-0.2], 1.0, &[-0.3, 0.0], &bounds);
        let plain = newton_step(&dirs, &jac, &[-0.2], 1.0);
        approx::assert_relative_eq!(free[0], -0.3 + plain[0], max_relative = 1e-12);
        approx::assert_relative_eq!(free[1], plain[1], max_relative = 1e-12);
    }

    /// The weighted RMS counts only the residuals of weight 1.
    #[test]
    fn left_out_residuals_do_not_count() {
        approx::assert_relative_eq!(
            weighted_rms(&[3.0, 100.0, 4.0], &[1.0, 0.0, 1.0]),
            (12.5f64).sqrt(),
            max_relative = 1e-12
        );
    }

    /// The moves: a scale multiplies, a shift adds, a tangent shift adds to tan φ̄; each
    /// coordinate is the inverse of its move.
    #[test]
    fn moves_and_their_coordinates_are_inverse() {
        approx::assert_relative_eq!(Move::Scale.apply(2.0, 3f64.ln()), 6.0, max_relative = 1e-12);
        approx::assert_relative_eq!(Move::Shift.apply(0.2, 0.3), 0.5, max_relative = 1e-12);
        approx::assert_relative_eq!(Move::TanShift.apply(0.0, 1.0), 45.0, max_relative = 1e-12);
        for m in [Move::Scale, Move::Shift, Move::TanShift] {
            let x = m.coordinate(10.0, 37.0);
            approx::assert_relative_eq!(m.apply(10.0, x), 37.0, max_relative = 1e-12);
        }
    }
}

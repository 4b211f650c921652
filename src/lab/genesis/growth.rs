//! Radius expansion inside fixed frictionless walls, then relaxation at full size (step 3 of the
//! genesis procedure, see [`super`]; PFC radius expansion, Potyondy & Cundall 2004, IJRMMS
//! 41:1329, §3.1).
//!
//! Stage k = 1…K of K = [`GROWTH_STAGES`] scales every radius to f·R with
//! f = f₀ + (1 − f₀)·k/K [-] (exactly 1 at k = K), rebuilding the simulation with the new radii and
//! carrying positions and velocities over. A stage cycles until the largest overlap
//! max(Rᵢ + Rⱼ − ‖xⱼ − xᵢ‖) [m] is at most [`STAGE_OVERLAP_TOLERANCE`]·R̄ (R̄ the drawn mean
//! radius [m]) or the mean unbalanced force ratio is at most [`EQUILIBRIUM_RATIO`], at most
//! [`STEPS_PER_STAGE`] steps; the full-size assembly is then cycled to the ratio (at most
//! [`RELAX_STEPS`]).

use super::specimen::vessel_walls;
use super::{CHECK_EVERY, EQUILIBRIUM_RATIO, build, rebuild};
use crate::engine::{Simulation, V3};
use crate::error::Result;
use crate::lab::config::{EngineParams, Material};

/// Number of radius-growth stages between the placement factor f₀ and full size.
pub const GROWTH_STAGES: usize = 10;
/// Step cap of one growth stage.
pub const STEPS_PER_STAGE: u64 = 200;
/// Step cap of the fixed-wall relaxation at full size.
pub const RELAX_STEPS: u64 = 500;
/// A growth stage ends when the largest overlap is below this fraction of the mean radius [-].
pub const STAGE_OVERLAP_TOLERANCE: f64 = 0.01;

/// The radii `radii` [m] scaled by `f` [-].
pub(super) fn scaled(radii: &[f64], f: f64) -> Vec<f64> {
    radii.iter().map(|r| r * f).collect::<Vec<f64>>()
}

/// Grown and relaxed assembly: the simulation at full radii and the steps it took.
pub(super) struct Grown {
    /// The assembly at full size inside the vessel walls.
    pub sim: Simulation,
    /// Steps of the growth stages.
    pub growth_steps: u64,
    /// Steps of the fixed-wall relaxation at full size.
    pub relax_steps: u64,
}

/// Grow the particles placed at `pos` with radii f₀·`radii` to full size inside the vessel of
/// radius `rc` and height `h` [m], then relax (see the module docs). `mean_radius` is R̄ [m].
#[allow(clippy::too_many_arguments)]
pub(super) fn grow(
    mat: Material,
    params: EngineParams,
    pos: Vec<V3>,
    radii: &[f64],
    f0: f64,
    mean_radius: f64,
    rc: f64,
    h: f64,
) -> Result<Grown> {
    let mut sim = build(
        mat,
        params,
        pos,
        scaled(radii, f0),
        None,
        vessel_walls(rc, h),
    )?;
    let mut growth_steps = 0;
    for k in 1..=GROWTH_STAGES {
        let f = if k == GROWTH_STAGES {
            1.0
        } else {
            f0 + (1.0 - f0) * k as f64 / GROWTH_STAGES as f64
        };
        sim = rebuild(sim, mat, params, scaled(radii, f))?;
        growth_steps += cycle_stage(&mut sim, mean_radius, STEPS_PER_STAGE)?;
    }
    let relax_steps = cycle_to_ratio(&mut sim, EQUILIBRIUM_RATIO, RELAX_STEPS)?;
    Ok(Grown {
        sim,
        growth_steps,
        relax_steps,
    })
}

/// Cycle `sim` until the unbalanced force ratio is ≤ `ratio` (checked every [`CHECK_EVERY`] steps,
/// at least one check) or `cap` steps. Returns the steps taken.
fn cycle_to_ratio(sim: &mut Simulation, ratio: f64, cap: u64) -> Result<u64> {
    let mut steps = 0;
    while steps < cap {
        crate::lab::interrupt::check()?;
        let n = CHECK_EVERY.min(cap - steps);
        sim.run(n)?;
        steps += n;
        if sim.unbalanced_force_ratio() <= ratio {
            break;
        }
    }
    Ok(steps)
}

/// Growth-stage cycling: until the largest particle–particle overlap is below
/// [`STAGE_OVERLAP_TOLERANCE`]·r̄ or the unbalanced force ratio below [`EQUILIBRIUM_RATIO`], at most
/// `cap` steps.
fn cycle_stage(sim: &mut Simulation, mean_radius: f64, cap: u64) -> Result<u64> {
    let mut steps = 0;
    while steps < cap {
        crate::lab::interrupt::check()?;
        let n = CHECK_EVERY.min(cap - steps);
        sim.run(n)?;
        steps += n;
        if max_overlap(sim) <= STAGE_OVERLAP_TOLERANCE * mean_radius
            || sim.unbalanced_force_ratio() <= EQUILIBRIUM_RATIO
        {
            break;
        }
    }
    Ok(steps)
}

/// Largest particle–particle overlap [m].
fn max_overlap(sim: &Simulation) -> f64 {
    let p = &sim.particles;
    sim.contacts
        .pairs
        .iter()
        .map(|&[i, j]| {
            let (i, j) = (i as usize, j as usize);
            p.radius[i] + p.radius[j] - (p.position[j] - p.position[i]).norm()
        })
        .fold(0.0, f64::max)
}

//! Unload–reload cycles during axial loading, and the unloading modulus they measure.
//!
//! **Protocol** (`[test.unload_reload]`): when the axial strain first reaches ε_k, each of
//! `at_axial_strain` in turn, the platens reverse at the loading speed and the specimen unloads
//! (σ3 still held by the sleeve servo) until the deviatoric stress has fallen to
//! q ≤ f·q_top, f = `to_fraction`, q_top the deviatoric stress at the reversal. The platens then
//! reverse again and reload at the loading speed; once ε_a exceeds ε_k loading goes on as
//! without the cycle. The post-peak stop and the strain limit act only while loading beyond every
//! earlier strain. Inside a loop a point is recorded every `record_every_strain` of strain
//! travelled, and at both reversals.
//!
//! **Unloading modulus** of a loop (the secant of its unloading branch):
//! E_ur = (q_top − q_bot) / (ε_top − ε_bot) / 1000 [GPa], with (ε_top, q_top) the last point
//! before the axial strain falls and (ε_bot, q_bot) the point of least axial strain before it
//! again exceeds ε_top [-, MPa]. Bond breakage lowers the loading modulus while it happens and
//! the unloading modulus by what it leaves broken; a specimen whose bonds differ in stiffness but
//! do not break unloads along its loading branch. Cyclic tests of this kind measure damage in
//! rock: Martin C.D., Chandler N.A. (1994), The progressive fracture of Lac du Bonnet granite,
//! Int. J. Rock Mech. Min. Sci. 31(6), 643–659.
//!
//! **Envelope**: the points whose axial strain exceeds that of every earlier point. Peak,
//! moduli and Poisson's ratio of a curve with loops are taken on its envelope, so a curve without
//! loops is its own envelope.

use super::curve::CurveSample;
use crate::error::{Result, check_range, invalid};
use serde::{Deserialize, Serialize};

/// Unload–reload cycles of one test, as written in a config (`[test.unload_reload]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnloadReload {
    /// Axial strains at which to unload, increasing [-].
    pub at_axial_strain: Vec<f64>,
    /// Unload until q has fallen to this fraction of q at the reversal [-].
    #[serde(default = "default_to_fraction")]
    pub to_fraction: f64,
}

fn default_to_fraction() -> f64 {
    0.3
}

impl UnloadReload {
    /// Check the ranges; every reversal must lie below `max_axial_strain`, where loading stops.
    pub fn validate(&self, max_axial_strain: f64) -> Result<()> {
        if self.at_axial_strain.is_empty() {
            return Err(invalid(
                "test.unload_reload.at_axial_strain",
                "[]",
                "at least one axial strain, e.g. [0.004]",
            ));
        }
        let mut last = 0.0;
        for &e in &self.at_axial_strain {
            check_range(
                "test.unload_reload.at_axial_strain",
                e,
                0.0,
                false,
                max_axial_strain,
                false,
            )?;
            if e <= last {
                return Err(invalid(
                    "test.unload_reload.at_axial_strain",
                    format!("{:?}", self.at_axial_strain),
                    "strictly increasing strains",
                ));
            }
            last = e;
        }
        check_range(
            "test.unload_reload.to_fraction",
            self.to_fraction,
            0.0,
            true,
            0.95,
            true,
        )?;
        Ok(())
    }
}

/// Where a test is in its cycles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum CyclePhase {
    /// Loading beyond every earlier strain.
    #[default]
    Loading,
    /// Unloading from (ε_top, q_top).
    Unloading {
        /// ε_a at the reversal [-].
        top_strain: f64,
        /// q at the reversal [MPa].
        top_q_mpa: f64,
    },
    /// Reloading towards ε_top.
    Reloading {
        /// ε_a at the reversal [-].
        top_strain: f64,
    },
}

/// The cycle state of one test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Cycles {
    /// Cycles started so far.
    pub started: usize,
    /// Current phase.
    pub phase: CyclePhase,
    /// ε_a of the last point recorded inside the loop [-].
    pub last_recorded_strain: f64,
}

/// What the protocol does after a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Turn {
    /// Loading beyond every earlier strain: the usual recording and stop rules.
    Load,
    /// Inside a loop, nothing to do.
    Hold,
    /// Inside a loop, record a point.
    Record,
    /// Record a point and move the platens apart (+1 closes, −1 opens).
    Reverse(i8),
}

impl Cycles {
    /// The next action at axial strain `ea`, with `q` the deviatoric stress [MPa] (read only
    /// while unloading or at a reversal) and `every` the recording interval [-].
    pub fn advance(
        &mut self,
        spec: &UnloadReload,
        ea: f64,
        every: f64,
        q: impl FnOnce() -> f64,
    ) -> Turn {
        match self.phase {
            CyclePhase::Loading => match spec.at_axial_strain.get(self.started) {
                Some(&at) if ea >= at => {
                    self.started += 1;
                    self.phase = CyclePhase::Unloading {
                        top_strain: ea,
                        top_q_mpa: q(),
                    };
                    self.last_recorded_strain = ea;
                    Turn::Reverse(-1)
                }
                _ => Turn::Load,
            },
            CyclePhase::Unloading {
                top_strain,
                top_q_mpa,
            } => {
                if q() <= spec.to_fraction * top_q_mpa || ea <= 0.0 {
                    self.phase = CyclePhase::Reloading { top_strain };
                    self.last_recorded_strain = ea;
                    Turn::Reverse(1)
                } else {
                    self.record_every(ea, every)
                }
            }
            CyclePhase::Reloading { top_strain } => {
                if ea > top_strain {
                    self.phase = CyclePhase::Loading;
                    Turn::Load
                } else {
                    self.record_every(ea, every)
                }
            }
        }
    }

    fn record_every(&mut self, ea: f64, every: f64) -> Turn {
        if (ea - self.last_recorded_strain).abs() + 1e-15 >= every {
            self.last_recorded_strain = ea;
            Turn::Record
        } else {
            Turn::Hold
        }
    }
}

/// One unload–reload loop of a curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UnloadLoop {
    /// Index of the reversal point in the curve.
    pub top_index: usize,
    /// ε_a at the reversal [-].
    pub top_strain: f64,
    /// q at the reversal [MPa].
    pub top_q_mpa: f64,
    /// Least ε_a of the loop [-].
    pub bottom_strain: f64,
    /// q there [MPa].
    pub bottom_q_mpa: f64,
    /// Secant modulus of the unloading branch E_ur [GPa] (module docs).
    pub unloading_modulus_gpa: f64,
}

/// The loops of a curve, in order (module docs); none for a curve whose axial strain only rises.
pub fn loops<P: CurveSample>(points: &[P]) -> Vec<UnloadLoop> {
    let mut out = Vec::new();
    let mut k = 1;
    while k < points.len() {
        if points[k].axial_strain() >= points[k - 1].axial_strain() {
            k += 1;
            continue;
        }
        let top = k - 1;
        let (e_top, q_top) = (
            points[top].axial_strain(),
            points[top].deviatoric_stress_mpa(),
        );
        let mut bottom = k;
        while k < points.len() && points[k].axial_strain() <= e_top {
            if points[k].axial_strain() < points[bottom].axial_strain() {
                bottom = k;
            }
            k += 1;
        }
        let (e_bot, q_bot) = (
            points[bottom].axial_strain(),
            points[bottom].deviatoric_stress_mpa(),
        );
        out.push(UnloadLoop {
            top_index: top,
            top_strain: e_top,
            top_q_mpa: q_top,
            bottom_strain: e_bot,
            bottom_q_mpa: q_bot,
            unloading_modulus_gpa: (q_top - q_bot) / (e_top - e_bot) / 1e3,
        });
    }
    out
}

/// Which points form the envelope: those whose axial strain exceeds every earlier one's.
pub fn envelope_mask<P: CurveSample>(points: &[P]) -> Vec<bool> {
    let mut most = f64::NEG_INFINITY;
    points
        .iter()
        .map(|p| {
            let on = p.axial_strain() > most;
            most = most.max(p.axial_strain());
            on
        })
        .collect()
}

/// The envelope of a curve (module docs): the curve itself when its strain only rises.
pub fn envelope<P: CurveSample + Clone>(points: &[P]) -> Vec<P> {
    points
        .iter()
        .zip(envelope_mask(points))
        .filter(|(_, on)| *on)
        .map(|(p, _)| p.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    use crate::lab::curve::P as S;

    /// (ε_a, q) without a lateral strain.
    fn pt(e: f64, q: f64) -> S {
        S(e, q, None)
    }

    /// Load at 10 GPa to ε = 0.002, unload at 20 GPa to 30 % of q, reload, load on.
    fn looped() -> Vec<S> {
        let mut c: Vec<S> = (0..=4)
            .map(|k| pt(5e-4 * k as f64, 5.0 * k as f64))
            .collect();
        // 20 MPa at 0.002; unloading at 20 GPa to 6 MPa: ε falls by 14/20000 = 7e-4.
        c.extend([pt(1.65e-3, 13.0), pt(1.3e-3, 6.0)]);
        c.extend([pt(1.65e-3, 13.0), pt(2.0e-3, 19.5), pt(2.5e-3, 23.0)]);
        c
    }

    #[test]
    fn the_unloading_modulus_is_the_secant_of_the_unloading_branch() {
        let l = loops(&looped());
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].top_index, 4);
        assert_relative_eq!(l[0].bottom_strain, 1.3e-3);
        assert_relative_eq!(l[0].unloading_modulus_gpa, 20.0, max_relative = 1e-12);
    }

    #[test]
    fn the_envelope_drops_the_loop_and_keeps_a_monotone_curve_whole() {
        let c = looped();
        let e = envelope(&c);
        let strains: Vec<f64> = e.iter().map(|p| p.0).collect();
        assert_eq!(strains, vec![0.0, 5e-4, 1e-3, 1.5e-3, 2e-3, 2.5e-3]);
        let plain: Vec<S> = c[..5].to_vec();
        assert_eq!(envelope(&plain), plain);
        assert!(loops(&plain).is_empty());
    }

    #[test]
    fn a_curve_that_ends_while_unloading_has_its_loop() {
        let c = &looped()[..7];
        let l = loops(c);
        assert_eq!(l.len(), 1);
        assert_relative_eq!(l[0].unloading_modulus_gpa, 20.0, max_relative = 1e-12);
    }

    #[test]
    fn the_protocol_unloads_to_its_fraction_and_reloads_past_the_reversal() {
        let spec = UnloadReload {
            at_axial_strain: vec![0.002],
            to_fraction: 0.3,
        };
        let mut c = Cycles::default();
        assert_eq!(c.advance(&spec, 0.0019, 1e-4, || 19.0), Turn::Load);
        assert_eq!(c.advance(&spec, 0.00201, 1e-4, || 20.0), Turn::Reverse(-1));
        assert_eq!(c.advance(&spec, 0.00200, 1e-4, || 18.0), Turn::Hold);
        assert_eq!(c.advance(&spec, 0.00190, 1e-4, || 15.0), Turn::Record);
        // 6.0 ≤ 0.3 · 20: reload.
        assert_eq!(c.advance(&spec, 0.00130, 1e-4, || 6.0), Turn::Reverse(1));
        assert_eq!(c.advance(&spec, 0.00135, 1e-4, || 7.0), Turn::Hold);
        assert_eq!(c.advance(&spec, 0.00201, 1e-4, || 19.0), Turn::Record);
        assert_eq!(c.advance(&spec, 0.00202, 1e-4, || 20.0), Turn::Load);
        // The only cycle is done.
        assert_eq!(c.advance(&spec, 0.01, 1e-4, || 30.0), Turn::Load);
        assert_eq!(c.started, 1);
    }

    #[test]
    fn cycles_are_validated_by_field() {
        let bad = |at: Vec<f64>, f: f64| {
            UnloadReload {
                at_axial_strain: at,
                to_fraction: f,
            }
            .validate(0.03)
            .unwrap_err()
            .to_string()
        };
        assert!(bad(vec![], 0.3).contains("at_axial_strain"));
        assert!(bad(vec![0.04], 0.3).contains("0.04"));
        assert!(bad(vec![0.004, 0.003], 0.3).contains("increasing"));
        let e = bad(vec![0.004], 0.99);
        assert!(e.contains("to_fraction") && e.contains("0.99"), "{e}");
    }
}

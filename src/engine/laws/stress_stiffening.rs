//! Stress-stiffening junctions: the normal and shear stiffness of every grain junction — the
//! contact and, in compression, its parallel bond — grow with the compressive stress it carries,
//! the grain-scale form of Janbu's modulus law E = K·p_a·(σ3/p_a)^n for granular and weakly
//! cemented materials (Janbu 1963, Proc. Eur. Conf. Soil Mech. Found. Eng. Wiesbaden 1, 19–25;
//! Duncan & Chang 1970, J. Soil Mech. Found. Div. ASCE 96, 1629–1653). The porous binder bridges
//! and grain contacts of a weakly cemented rock compact as they are loaded, so a junction is
//! stiffer the more it is pressed.
//!
//! With a junction's base normal stiffness k_b [N/m] (contact: kn of the linear law; bond:
//! k̄nĀ), its area A [m²] (contact: πr², r = min(R1,R2), the linear law's area; bond: Ā), the
//! seating stress σ_s [Pa], the matched stress σ_m [Pa] and the exponent n ∈ [0, 1) [-]:
//! - tangent normal stiffness k(σ) = k_b·((σ_s + σ)/(σ_s + σ_m))^n at compressive stress
//!   σ = F/A ≥ 0: k = k_b at σ = σ_m (the configured moduli are those of a junction at σ_m),
//!   k₀ = k_b·(σ_s/(σ_s + σ_m))^n at zero stress, and k ∝ σ^n for σ ≫ σ_s;
//! - integrated from F(0) = 0 over the normal compression δ [m] (contact overlap, or bond
//!   shortening d₀ − d), with F_s = σ_s·A [N]: u = (1 + (1 − n)·k₀δ/F_s)^{1/(1−n)},
//!   F = F_s·(u − 1), k = k₀·u^n;
//! - every other stiffness of the junction takes the same factor k/k_b: the contact's k_s; the
//!   bond's k̄sĀ, k̄nĪ and k̄sJ̄, used incrementally as in the linear laws;
//! - a bond in tension (d ≥ d₀) is linear with the zero-stress stiffnesses (factor k₀/k_b);
//!   strengths and failure are unchanged ([`crate::engine::laws::parallel_bond`]);
//! - stored normal energy ∫F dδ = (F_s²/k₀)·[(u^{2−n} − 1)/(2 − n) − (u^{1−n} − 1)/(1 − n)] [J].
//!
//! n = 0 is the linear law. A packing's modulus grows about as p^n with the mean stress p once
//! its junctions carry well above σ_s (n = 1/3 is the growth of Hertz contacts).
//!
//! Time step: the estimate takes the tangent stiffness at twice the current force, and never
//! less than the base stiffness k_b (so while junctions carry less than σ_m/2 the step is the
//! linear model's); the engine re-estimates it every [`RECHECK_STEPS`] steps while this law is
//! in use, as the junctions stiffen under load without the neighbour lists being rebuilt.

use crate::engine::PairForce;
use crate::engine::assign::{BondParams, ContactParams};
use crate::engine::geom::PairGeom;
use crate::engine::laws::linear::{ContactState, normal_and_shear_update};
use crate::engine::laws::parallel_bond::{BondResponse, BondState};
use serde::{Deserialize, Serialize};

/// Steps between two time-step estimates while the law is in use.
pub const RECHECK_STEPS: u64 = 50;

/// The law's three parameters (SI), as they are serialized.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Parameters {
    seating_stress_pa: f64,
    matched_stress_pa: f64,
    exponent: f64,
}

/// Stress-stiffening law (SI): σ_s, σ_m and n, and k₀/k_b, computed once from them (a `powf` of
/// constants that every junction update would otherwise repeat). Serialized as the three
/// parameters alone.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "Parameters", into = "Parameters")]
pub struct StressStiffening {
    seating_stress_pa: f64,
    matched_stress_pa: f64,
    exponent: f64,
    zero_stress_ratio: f64,
}

impl From<Parameters> for StressStiffening {
    fn from(p: Parameters) -> Self {
        Self::new(p.seating_stress_pa, p.matched_stress_pa, p.exponent)
    }
}

impl From<StressStiffening> for Parameters {
    fn from(s: StressStiffening) -> Self {
        Self {
            seating_stress_pa: s.seating_stress_pa,
            matched_stress_pa: s.matched_stress_pa,
            exponent: s.exponent,
        }
    }
}

impl StressStiffening {
    /// The law with seating stress σ_s [Pa] (> 0: where the stiffening sets in), matched stress
    /// σ_m [Pa] (≥ 0: where the junction has the base stiffness) and exponent n [-] in [0, 1).
    pub fn new(seating_stress_pa: f64, matched_stress_pa: f64, exponent: f64) -> Self {
        let s = seating_stress_pa;
        Self {
            seating_stress_pa,
            matched_stress_pa,
            exponent,
            zero_stress_ratio: (s / (s + matched_stress_pa)).powf(exponent),
        }
    }

    /// Seating stress σ_s [Pa].
    pub fn seating_stress_pa(&self) -> f64 {
        self.seating_stress_pa
    }

    /// Matched stress σ_m [Pa].
    pub fn matched_stress_pa(&self) -> f64 {
        self.matched_stress_pa
    }

    /// Exponent n [-].
    pub fn exponent(&self) -> f64 {
        self.exponent
    }

    /// k₀/k_b = (σ_s/(σ_s + σ_m))^n [-].
    #[inline]
    pub fn zero_stress_ratio(&self) -> f64 {
        self.zero_stress_ratio
    }

    /// A junction of base stiffness `k_b` [N/m] and area `area` [m²] compressed by δ ≥ 0 [m]:
    /// (F [N], k/k_b [-]).
    #[inline]
    pub fn compress(&self, k_b: f64, area: f64, delta: f64) -> (f64, f64) {
        let c0 = self.zero_stress_ratio();
        let f_s = self.seating_stress_pa * area;
        let m = 1.0 - self.exponent;
        let u = (1.0 + m * c0 * k_b * delta / f_s).powf(1.0 / m);
        (f_s * (u - 1.0), c0 * u.powf(self.exponent))
    }

    /// k/k_b [-] at compressive force `force` [N] (≤ 0: the zero-stress ratio).
    #[inline]
    pub fn factor(&self, area: f64, force: f64) -> f64 {
        let u = 1.0 + force.max(0.0) / (self.seating_stress_pa * area);
        self.zero_stress_ratio() * u.powf(self.exponent)
    }

    /// k/k_b [-] for the time-step estimate at compressive force `force` [N]: at twice the
    /// force, and at least 1.
    #[inline]
    fn estimate_factor(&self, area: f64, force: f64) -> f64 {
        self.factor(area, 2.0 * force).max(1.0)
    }

    /// ∫F dδ [J] stored by a junction of base stiffness `k_b` carrying compressive force `force`.
    pub fn normal_energy(&self, k_b: f64, area: f64, force: f64) -> f64 {
        if force <= 0.0 {
            return 0.0;
        }
        let f_s = self.seating_stress_pa * area;
        let k0 = self.zero_stress_ratio() * k_b;
        let (n, u) = (self.exponent, 1.0 + force / f_s);
        f_s * f_s / k0 * ((u.powf(2.0 - n) - 1.0) / (2.0 - n) - (u.powf(1.0 - n) - 1.0) / (1.0 - n))
    }

    /// Update a particle–particle or particle–wall contact for one step.
    #[inline]
    pub fn force(
        &self,
        g: &PairGeom,
        p: &ContactParams,
        dt: f64,
        s: &mut ContactState,
    ) -> PairForce {
        normal_and_shear_update(g, dt, s, p.friction, |overlap| {
            let (fn_, factor) = self.compress(p.kn, p.area, overlap);
            (fn_, p.ks * factor)
        })
    }

    /// Current shear stiffness of a contact at normal force `fn_` [N].
    #[inline]
    pub fn shear_stiffness(&self, p: &ContactParams, fn_: f64) -> f64 {
        p.ks * self.factor(p.area, fn_)
    }

    /// Tangent (k_n, k_s) [N/m] of a contact for the time-step estimate (see the module docs).
    /// From the force, not the overlap: a wall contact's overlap is only known as F/kn.
    pub fn tangent_stiffness(&self, p: &ContactParams, normal_force: f64) -> (f64, f64) {
        let factor = self.estimate_factor(p.area, normal_force);
        (p.kn * factor, p.ks * factor)
    }

    /// Elastic energy of a contact: ∫Fn dδ + |Fs|²/(2k_s) [J].
    pub fn stored_energy(&self, p: &ContactParams, s: &ContactState) -> f64 {
        if !s.touching {
            return 0.0;
        }
        let shear = 0.5 * s.shear_force.norm_squared() / self.shear_stiffness(p, s.normal_force);
        self.normal_energy(p.kn, p.area, s.normal_force) + shear
    }

    /// Stiffness factor of a bond for the time-step estimate (see the module docs).
    pub fn bond_estimate_factor(&self, p: &BondParams, s: &BondState) -> f64 {
        self.estimate_factor(p.area, -s.normal_force)
    }

    /// Elastic energy of a bond [J]: the compressive normal part by the closed form, the others
    /// with the stiffnesses at the current factor.
    pub fn bond_energy(&self, p: &BondParams, s: &BondState) -> f64 {
        let c = -s.normal_force;
        let normal = if c > 0.0 {
            self.normal_energy(p.kn_area, p.area, c)
        } else {
            0.5 * c * c / (self.zero_stress_ratio() * p.kn_area)
        };
        let f = self.factor(p.area, c);
        normal
            + 0.5
                * (s.shear_force.norm_squared() / p.ks_area
                    + s.twisting_moment * s.twisting_moment / p.ks_polar
                    + s.bending_moment.norm_squared() / p.kn_inertia)
                / f
    }
}

impl BondResponse for StressStiffening {
    #[inline]
    fn normal(&self, p: &BondParams, stretch: f64) -> (f64, f64) {
        if stretch >= 0.0 {
            let c0 = self.zero_stress_ratio();
            return (c0 * p.kn_area * stretch, c0);
        }
        let (c, factor) = self.compress(p.kn_area, p.area, -stretch);
        (-c, factor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn law() -> StressStiffening {
        StressStiffening::new(2e6, 1e7, 0.6)
    }

    /// The closed form solves dF/dδ = k_b((σ_s + F/A)/(σ_s + σ_m))^n: a fine central difference
    /// of F(δ) gives the stated tangent, the tangent is k_b at σ_m, and the integral of F gives
    /// the stated energy.
    #[test]
    fn force_tangent_and_energy_agree_with_the_stated_law() {
        let (k_b, area) = (1e6, 1e-7);
        let tangent = |f: f64| k_b * ((2e6 + f / area) / 1.2e7).powf(0.6);
        for delta in [1e-8, 2e-7, 1e-6, 5e-6] {
            let h = delta * 1e-5;
            let (f, factor) = law().compress(k_b, area, delta);
            let slope = (law().compress(k_b, area, delta + h).0
                - law().compress(k_b, area, delta - h).0)
                / (2.0 * h);
            assert_relative_eq!(slope, tangent(f), max_relative = 1e-6);
            assert_relative_eq!(factor * k_b, tangent(f), max_relative = 1e-12);
            assert_relative_eq!(law().factor(area, f), factor, max_relative = 1e-12);
            let steps = 20_000;
            let integral: f64 = (0..steps)
                .map(|k| {
                    law()
                        .compress(k_b, area, (k as f64 + 0.5) * delta / steps as f64)
                        .0
                })
                .sum::<f64>()
                * delta
                / steps as f64;
            assert_relative_eq!(
                law().normal_energy(k_b, area, f),
                integral,
                max_relative = 1e-6
            );
        }
        assert_relative_eq!(law().factor(area, 1e7 * area), 1.0, max_relative = 1e-12);
    }

    /// Far above σ_s the stiffness grows as F^n; n = 0 is the linear law.
    #[test]
    fn stiffness_grows_as_force_to_the_n_and_n_zero_is_linear() {
        let (k_b, area) = (1e6, 1e-7);
        let (f1, s1) = law().compress(k_b, area, 1e-3);
        let (f2, s2) = law().compress(k_b, area, 4e-3);
        assert_relative_eq!((s2 / s1).ln() / (f2 / f1).ln(), 0.6, max_relative = 1e-3);
        let linear = StressStiffening::new(2e6, 1e7, 0.0);
        let (f, s) = linear.compress(k_b, area, 3e-7);
        assert_relative_eq!(f, k_b * 3e-7, max_relative = 1e-12);
        assert_eq!(s, 1.0);
    }

    /// The law is serialized as its three parameters, and read back with k₀/k_b recomputed.
    #[test]
    fn serialized_as_its_parameters_with_the_ratio_recomputed() {
        let json = serde_json::to_string(&law()).unwrap();
        assert!(!json.contains("zero_stress_ratio"), "{json}");
        let back: StressStiffening = serde_json::from_str(&json).unwrap();
        assert_eq!(back, law());
        assert_eq!(back.zero_stress_ratio(), (2e6f64 / 1.2e7).powf(0.6));
    }

    /// A stretched bond is linear at the zero-stress stiffness; a compressed one follows the
    /// junction law.
    #[test]
    fn bond_is_linear_in_tension_and_stiffens_in_compression() {
        let p = crate::engine::assign::parallel_bond(
            &crate::engine::params::Material::reference(),
            1e-3,
            1e-3,
        );
        let c0 = law().zero_stress_ratio();
        assert_eq!(law().normal(&p, 1e-7), (c0 * p.kn_area * 1e-7, c0));
        let (f, s) = law().normal(&p, -1e-6);
        let (c, factor) = law().compress(p.kn_area, p.area, 1e-6);
        assert_eq!((f, s), (-c, factor));
        assert!(c > c0 * p.kn_area * 1e-6 && factor > c0);
    }
}

//! The particle size distribution of the graded model and the drawing of radii.
//!
//! A [`Psd`] is held as its *number* distribution: segments [a, b] with radii uniform by number
//! inside each. A sieve bin with volume (mass) fraction w gets the number fraction
//! w / ⟨R³⟩\[a,b\] (normalised to sum 1), with ⟨R³⟩\[a,b\] = (b⁴ − a⁴) / (4(b − a)) [mm³] the mean cube of
//! a radius uniform in [a, b]. Moments over the number distribution: mean Σ nₖ(a + b)/2 [mm],
//! second moment Σ nₖ(a² + ab + b²)/3 [mm²], mean sphere volume (4/3)π Σ nₖ⟨R³⟩ [mm³].
//!
//! Radii are drawn by stratified inverse-CDF sampling (step 1 of the genesis procedure, see
//! [`super`]): the k-th of N radii is F⁻¹((k + u_k)/N), u_k uniform in [0, 1), so each of the N equal-probability strata gets exactly
//! one radius and the sample mean is within (r_max − r_min)/N of the number-mean.

use crate::error::{Result, check_range, invalid};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Particle size distribution of the graded model.
///
/// TOML: `[psd]` with `kind = "bins"`, `radius_edges_mm = [...]`, `volume_fractions = [...]`, or
/// `kind = "uniform"`, `min_radius_mm`, `max_radius_mm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Psd {
    /// Sieve-style histogram: volume (= mass, one density) fraction retained in each radius bin;
    /// within a bin radii are uniform by number (as PFC `ball distribute` bins).
    Bins {
        /// Bin edges of the radius [mm], strictly increasing (n + 1 edges for n bins).
        radius_edges_mm: Vec<f64>,
        /// Volume (mass) fraction of each bin [-], ≥ 0, summing to 1.
        volume_fractions: Vec<f64>,
    },
    /// Radius uniform by number between two bounds (PFC `ball generate radius rlo rhi`).
    Uniform {
        /// Smallest radius [mm].
        min_radius_mm: f64,
        /// Largest radius [mm].
        max_radius_mm: f64,
    },
}

impl Default for Psd {
    /// The default graded distribution. **An assumption, not a paper value**: the paper's gradation
    /// histogram (its Fig. 4) is not in its text, only that the HPM radius 0.75 mm matches the GPM's
    /// average radius. This is a sieve-style gradation of a quartz-sand printing powder, upscaled to
    /// that mean: radius bins on the ASTM E11 sieve series (diameters 1.00, 1.18, 1.40, 1.70, 2.00,
    /// 2.36 mm: sieves No. 18, 16, 14, 12, 10, 8), mass retained 5 / 15 / 36 / 31 / 13 %, a unimodal
    /// gradation with d_max/d_min = 2.36 and uniformity coefficient d₆₀/d₁₀ ≈ 1.4 (by mass), typical of a
    /// narrowly graded foundry/printing sand. Its number-mean radius is 0.7500 mm (the paper's
    /// condition), number standard deviation 0.148 mm, mean sphere volume 1.98 mm³ (≈ 7,400
    /// particles in the 25 × 50 mm vessel at n₀ = 0.40). Real printing sands are finer
    /// (d₅₀ ≈ 0.15–0.25 mm); the paper's DEM, like ours, upscales the grains.
    fn default() -> Self {
        Psd::Bins {
            radius_edges_mm: vec![0.50, 0.59, 0.70, 0.85, 1.00, 1.18],
            volume_fractions: vec![0.05, 0.15, 0.36, 0.31, 0.13],
        }
    }
}

/// Mean of R³ for R uniform in [a, b] [same unit³].
fn mean_cube(a: f64, b: f64) -> f64 {
    if b > a {
        (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
    } else {
        a * a * a
    }
}

impl Psd {
    /// Check the distribution; errors name the field (`psd.…`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Psd::Bins {
                radius_edges_mm: e,
                volume_fractions: w,
            } => {
                if e.len() < 2 {
                    return Err(invalid(
                        "psd.radius_edges_mm",
                        format!("{e:?}"),
                        "at least two edges (one bin)",
                    ));
                }
                for (k, &r) in e.iter().enumerate() {
                    check_range(
                        &format!("psd.radius_edges_mm[{k}]"),
                        r,
                        0.0,
                        false,
                        100.0,
                        true,
                    )?;
                }
                if e.windows(2).any(|p| p[1] <= p[0]) {
                    return Err(invalid(
                        "psd.radius_edges_mm",
                        format!("{e:?}"),
                        "strictly increasing edges",
                    ));
                }
                if w.len() != e.len() - 1 {
                    return Err(invalid(
                        "psd.volume_fractions",
                        format!("{} values", w.len()),
                        &format!(
                            "one fraction per bin: {} values for {} edges",
                            e.len() - 1,
                            e.len()
                        ),
                    ));
                }
                for (k, &f) in w.iter().enumerate() {
                    check_range(
                        &format!("psd.volume_fractions[{k}]"),
                        f,
                        0.0,
                        true,
                        1.0,
                        true,
                    )?;
                }
                let sum: f64 = w.iter().sum();
                if (sum - 1.0).abs() > 1e-6 {
                    return Err(invalid(
                        "psd.volume_fractions",
                        format!("{w:?} (sum {sum})"),
                        "fractions summing to 1 (within 1e-6)",
                    ));
                }
                Ok(())
            }
            Psd::Uniform {
                min_radius_mm,
                max_radius_mm,
            } => {
                check_range("psd.min_radius_mm", *min_radius_mm, 0.0, false, 100.0, true)?;
                check_range("psd.max_radius_mm", *max_radius_mm, 0.0, false, 100.0, true)?;
                if max_radius_mm < min_radius_mm {
                    return Err(invalid(
                        "psd.max_radius_mm",
                        max_radius_mm,
                        &format!("a radius >= psd.min_radius_mm = {min_radius_mm}"),
                    ));
                }
                Ok(())
            }
        }
    }

    /// Segments (lower radius, upper radius, number fraction) [mm, mm, -] of the number
    /// distribution, radii uniform by number within each; zero-weight bins are dropped.
    fn number_segments(&self) -> Vec<(f64, f64, f64)> {
        let mut seg: Vec<(f64, f64, f64)> = match self {
            Psd::Bins {
                radius_edges_mm: e,
                volume_fractions: w,
            } => e
                .windows(2)
                .zip(w)
                .filter(|(_, f)| **f > 0.0)
                .map(|(p, &f)| (p[0], p[1], f / mean_cube(p[0], p[1])))
                .collect(),
            Psd::Uniform {
                min_radius_mm,
                max_radius_mm,
            } => vec![(*min_radius_mm, *max_radius_mm, 1.0)],
        };
        let total: f64 = seg.iter().map(|s| s.2).sum();
        for s in &mut seg {
            s.2 /= total;
        }
        seg
    }

    /// Number-mean radius [mm].
    pub fn number_mean_radius_mm(&self) -> f64 {
        self.number_segments()
            .iter()
            .map(|&(a, b, n)| n * 0.5 * (a + b))
            .sum()
    }

    /// Number standard deviation of the radius [mm].
    pub fn number_std_radius_mm(&self) -> f64 {
        let m = self.number_mean_radius_mm();
        let m2: f64 = self
            .number_segments()
            .iter()
            .map(|&(a, b, n)| n * (a * a + a * b + b * b) / 3.0)
            .sum();
        (m2 - m * m).max(0.0).sqrt()
    }

    /// Mean sphere volume (4/3)π⟨R³⟩ over the number distribution [mm³].
    pub fn mean_sphere_volume_mm3(&self) -> f64 {
        4.0 / 3.0
            * PI
            * self
                .number_segments()
                .iter()
                .map(|&(a, b, n)| n * mean_cube(a, b))
                .sum::<f64>()
    }

    /// Smallest radius with non-zero probability [mm].
    pub fn min_radius_mm(&self) -> f64 {
        self.number_segments().first().map_or(0.0, |s| s.0)
    }

    /// Largest radius with non-zero probability [mm].
    pub fn max_radius_mm(&self) -> f64 {
        self.number_segments().last().map_or(0.0, |s| s.1)
    }

    /// Inverse of the number CDF at u ∈ [0, 1) [mm].
    fn quantile_mm(seg: &[(f64, f64, f64)], u: f64) -> f64 {
        let mut cum = 0.0;
        for &(a, b, n) in seg {
            if u < cum + n {
                let t = ((u - cum) / n).clamp(0.0, 1.0);
                return a + (b - a) * t;
            }
            cum += n;
        }
        seg.last().map_or(0.0, |s| s.1)
    }

    /// `n` radii [mm] by stratified inverse-CDF sampling (see the module docs), ascending.
    pub fn sample_radii_mm(&self, n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let seg = self.number_segments();
        (0..n)
            .map(|k| {
                let u: f64 = rng.random_range(0.0..1.0);
                Self::quantile_mm(&seg, (k as f64 + u) / n as f64)
            })
            .collect()
    }
}

//! One test of a model on a specimen: the simulated record ([`ModelTest`]), the hashes that key
//! the run cache (specimen and run keys), and synthetic "lab" curves made from simulated tests.
//!
//! A run key hashes everything that decides a result (model without its name, output and thread
//! count; specimen key; σ3 bits; package and engine results version), so a cached result is reused
//! only where the engine would give the same bits.

use crate::bail;
use crate::error::Result;
use crate::lab::curve::{CurvePoint, curve_properties};
use crate::lab::cycles::UnloadLoop;
use crate::lab::genesis::Specimen;
use crate::lab::measured::MeasuredSummary;
use crate::lab::protocol::{TestKind, TestRun};
use crate::lab::study::RunConfig;
use serde::Serialize;

/// One simulated test.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct ModelTest {
    /// Confining stress [MPa].
    pub confining_mpa: f64,
    /// Stress–strain curve from the start of axial loading.
    pub curve: Vec<CurvePoint>,
    /// Peak deviatoric stress [MPa] (NaN without a curve).
    pub peak_deviatoric_stress_mpa: f64,
    /// Axial strain at peak [-].
    pub axial_strain_at_peak: f64,
    /// Tangent Young's modulus at 50 % of peak [GPa]
    /// ([`crate::lab::curve::SIMULATED_TANGENT50`]).
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
    /// Tensile and shear cracks during loading.
    pub cracks: (u64, u64),
    /// Unload–reload loops of the recorded curve ([`crate::lab::cycles`]).
    #[serde(default)]
    pub loops: Vec<UnloadLoop>,
}

impl ModelTest {
    /// A test from its recorded curve: the unload–reload loops, then on the envelope (the curve
    /// without its loops, [`crate::lab::cycles::envelope`], which is kept) peak, strain at peak,
    /// tangent E50 and ν by [`crate::lab::curve::curve_properties`] (NaN where the curve gives
    /// none), with its (tensile, shear) loading cracks.
    pub fn from_curve(confining_mpa: f64, recorded: Vec<CurvePoint>, cracks: (u64, u64)) -> Self {
        let loops = crate::lab::cycles::loops(&recorded);
        let curve = if loops.is_empty() {
            recorded
        } else {
            crate::lab::cycles::envelope(&recorded)
        };
        let props = curve_properties(&curve);
        let nan = f64::NAN;
        ModelTest {
            confining_mpa,
            peak_deviatoric_stress_mpa: props.map(|p| p.peak_deviatoric_stress_mpa).unwrap_or(nan),
            axial_strain_at_peak: props.map(|p| p.axial_strain_at_peak).unwrap_or(nan),
            youngs_modulus_gpa: props.map(|p| p.youngs_modulus_tangent50_gpa).unwrap_or(nan),
            poisson_ratio: props.map(|p| p.poisson_ratio).unwrap_or(nan),
            cracks,
            curve,
            loops,
        }
    }

    /// Summary numbers in the measurement format (for uniform comparisons).
    pub fn summary(&self) -> MeasuredSummary {
        let f = |x: f64| x.is_finite().then_some(x);
        MeasuredSummary {
            test_id: None,
            confining_mpa: self.confining_mpa,
            peak_deviatoric_stress_mpa: f(self.peak_deviatoric_stress_mpa),
            youngs_modulus_gpa: f(self.youngs_modulus_gpa),
            poisson_ratio: f(self.poisson_ratio),
            axial_strain_at_peak: f(self.axial_strain_at_peak),
        }
    }

    /// Lateral strain at axial strain `e` (linear interpolation; held after the last point).
    pub fn lateral_at(&self, e: f64) -> f64 {
        interpolate(&self.curve, e, |p| p.lateral_strain)
    }

    /// Deviatoric stress at axial strain `e` (linear interpolation; held after the last point).
    pub fn stress_at(&self, e: f64) -> f64 {
        interpolate(&self.curve, e, |p| p.deviatoric_stress_mpa)
    }

    /// (tensile, shear) bond breaks since the start of loading, at the last recorded point at or
    /// before axial strain `e` (none before the first point; counts are steps, not interpolated).
    pub fn cracks_at(&self, e: f64) -> (u64, u64) {
        let k = self.curve.partition_point(|p| p.axial_strain <= e);
        k.checked_sub(1).map_or((0, 0), |k| {
            (self.curve[k].cracks_tensile, self.curve[k].cracks_shear)
        })
    }
}

pub(crate) fn interpolate(c: &[CurvePoint], e: f64, f: impl Fn(&CurvePoint) -> f64) -> f64 {
    if c.is_empty() {
        return f64::NAN;
    }
    if e <= c[0].axial_strain {
        return f(&c[0]);
    }
    let k = c.partition_point(|p| p.axial_strain < e);
    if k >= c.len() {
        return f(&c[c.len() - 1]);
    }
    let (a, b) = (&c[k - 1], &c[k]);
    let t = (e - a.axial_strain) / (b.axial_strain - a.axial_strain).max(f64::MIN_POSITIVE);
    f(a) + t * (f(b) - f(a))
}

/// Hash of a specimen's spheres and bonds (part of every run key).
pub fn specimen_key(specimen: &Specimen) -> u64 {
    let s = &specimen.spheres;
    let mut bytes = Vec::with_capacity(s.radii.len() * 32);
    for (p, r) in s.positions.iter().zip(&s.radii) {
        for c in p.iter().chain(std::iter::once(r)) {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for &(i, j) in &specimen.bonds {
        bytes.extend_from_slice(&i.to_le_bytes());
        bytes.extend_from_slice(&j.to_le_bytes());
    }
    crate::lab::study::fnv1a(&bytes)
}

/// Hash of everything that decides a run's result, including the engine's
/// [`crate::engine::RESULTS_VERSION`]: a cache written by an engine that sums in another order
/// is not reused.
pub fn run_key(model: &RunConfig, specimen_key: u64, sigma3: f64) -> u64 {
    run_key_for_engine(model, specimen_key, sigma3, crate::engine::RESULTS_VERSION)
}

fn run_key_for_engine(
    model: &RunConfig,
    specimen_key: u64,
    sigma3: f64,
    engine_results_version: u32,
) -> u64 {
    let mut m = model.clone();
    m.name = String::new();
    m.output = Default::default();
    m.engine.threads = 1;
    let text = serde_json::to_string(&(
        m,
        specimen_key,
        sigma3.to_bits(),
        env!("CARGO_PKG_VERSION"),
        engine_results_version,
    ))
    .expect("configs serialise");
    crate::lab::study::fnv1a(text.as_bytes())
}

#[cfg(test)]
mod key_tests {
    use super::*;

    /// Regression: the run cache was keyed by the package version only, so results cached by an
    /// engine with another summation order (same package version) were reused.
    #[test]
    fn model_cache_key_changes_with_the_engine_results_version() {
        let m = RunConfig::default();
        let v = crate::engine::RESULTS_VERSION;
        assert_eq!(run_key(&m, 1, 3e6), run_key_for_engine(&m, 1, 3e6, v));
        assert_ne!(
            run_key_for_engine(&m, 1, 3e6, v),
            run_key_for_engine(&m, 1, 3e6, v + 1)
        );
        // Threads never change a result, so they never change the key.
        let mut two = m.clone();
        two.engine.threads = 2;
        assert_eq!(run_key(&m, 1, 3e6), run_key(&two, 1, 3e6));
    }
}

/// One test of `model` on `specimen` at σ3 (UCS at σ3 = 0) on one thread.
pub fn simulate_test(specimen: &Specimen, model: &RunConfig, sigma3: f64) -> Result<ModelTest> {
    simulate_with(specimen, model, sigma3, 1, |_| Ok(()))
}

/// [`simulate_test`] on `threads` threads (the same bits for any thread count).
pub fn simulate_test_on(
    specimen: &Specimen,
    model: &RunConfig,
    sigma3: f64,
    threads: usize,
) -> Result<ModelTest> {
    simulate_with(specimen, model, sigma3, threads.max(1), |_| Ok(()))
}

/// One test, calling `between` after every chunk of steps (e.g. to add idle cores).
pub(crate) fn simulate_with(
    specimen: &Specimen,
    model: &RunConfig,
    sigma3: f64,
    threads: usize,
    mut between: impl FnMut(&mut TestRun) -> Result<()>,
) -> Result<ModelTest> {
    let (material, engine) = model.validate()?;
    let engine = crate::lab::config::EngineParams { threads, ..engine };
    let mut test = model.test.clone();
    if sigma3 == 0.0 {
        test.kind = TestKind::Ucs;
    } else if test.kind == TestKind::Ucs {
        bail!("the model's test is UCS but a measurement has sigma3 = {sigma3} MPa");
    }
    let mut run =
        TestRun::with_effects(specimen, &material, &engine, &test, sigma3, &model.effects)?;
    while !run.is_done() {
        run.advance(5_000)?;
        between(&mut run)?;
    }
    Ok(ModelTest::from_curve(
        sigma3,
        run.curve.clone(),
        run.loading_cracks(),
    ))
}

/// Synthetic "lab" curves from simulated tests: each curve resampled at `points` evenly spaced
/// axial strains from the first to the last simulated strain, with independent Gaussian noise of
/// standard deviation `noise_rel` × the test's peak on the deviatoric stress and `noise_rel` × the
/// local magnitude on the lateral strain (a gauge of relative accuracy), seeded. Each
/// unload–reload loop is written where its top falls, as two rows: its top and its bottom (the
/// bottom without a lateral strain), with the same noise on q; a top at a sampled strain is that
/// sample. Written as a curves CSV
/// ([`crate::lab::measured`] format) via a temporary file. Used by the hidden-effect tests and `rockdem synthesize`.
pub fn write_synthetic_curves(
    path: &std::path::Path,
    tests: &[ModelTest],
    noise_rel: f64,
    seed: u64,
    points: usize,
) -> Result<()> {
    write_synthetic_curves_of(path, tests, noise_rel, seed, points, "model curves", false)
}

/// [`write_synthetic_curves`] with the source of the curves named in the file's first line (e.g.
/// "YADE JCFpm curves"), and with `cracks` also each point's bond breaks since the start of
/// loading ([`ModelTest::cracks_at`]) as the `cracks` and `tensile_cracks` columns (counts, no
/// noise).
pub fn write_synthetic_curves_of(
    path: &std::path::Path,
    tests: &[ModelTest],
    noise_rel: f64,
    seed: u64,
    points: usize,
    source: &str,
    cracks: bool,
) -> Result<()> {
    use rand::SeedableRng;
    use rand_distr_free::normal;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = format!(
        "# synthetic measurements written by rockdem ({source} + Gaussian noise)\n\
         test_id,confining_mpa,axial_strain,deviatoric_stress_mpa,lateral_strain{}\n",
        if cracks { ",cracks,tensile_cracks" } else { "" }
    );
    for t in tests {
        if t.curve.len() < 2 {
            bail!("no curve at sigma3 = {} MPa", t.confining_mpa);
        }
        let e0 = t.curve[0].axial_strain.max(0.0);
        let e1 = t.curve[t.curve.len() - 1].axial_strain;
        let peak = t.peak_deviatoric_stress_mpa;
        let row = |e: f64, q: f64, lat: Option<f64>, (tensile, shear): (u64, u64)| {
            let lat = lat.map(|l| format!("{l:.9e}")).unwrap_or_default();
            let mut r = format!(
                "s3_{},{},{e:.9e},{q:.9e},{lat}",
                t.confining_mpa, t.confining_mpa
            );
            if cracks {
                r.push_str(&format!(",{},{tensile}", tensile + shear));
            }
            r + "\n"
        };
        let mut loops = t.loops.iter().peekable();
        for k in 1..=points {
            let e = e0 + (e1 - e0) * k as f64 / points as f64;
            // Strains that print alike (10 significant digits) are one point.
            let same = |x: f64| (x - e).abs() <= 1e-8 * e.abs();
            // A loop whose top lies before this strain: its top and bottom, as recorded.
            while let Some(l) = loops.next_if(|l| l.top_strain < e && !same(l.top_strain)) {
                let at_top = t.cracks_at(l.top_strain);
                let q_top = l.top_q_mpa + noise_rel * peak * normal(&mut rng);
                let lat = t.lateral_at(l.top_strain);
                let lat = lat + noise_rel * lat.abs() * normal(&mut rng);
                out.push_str(&row(l.top_strain, q_top, Some(lat), at_top));
                let q_bottom = l.bottom_q_mpa + noise_rel * peak * normal(&mut rng);
                out.push_str(&row(l.bottom_strain, q_bottom, None, at_top));
            }
            let q = t.stress_at(e) + noise_rel * peak * normal(&mut rng);
            let lat = t.lateral_at(e);
            let lat = lat + noise_rel * lat.abs() * normal(&mut rng);
            out.push_str(&row(e, q, Some(lat), t.cracks_at(e)));
            // A loop at this very strain turns at this point.
            if let Some(l) = loops.next_if(|l| same(l.top_strain)) {
                let q_bottom = l.bottom_q_mpa + noise_rel * peak * normal(&mut rng);
                out.push_str(&row(l.bottom_strain, q_bottom, None, t.cracks_at(e)));
            }
        }
    }
    crate::lab::specimen::write_atomic(path, out.as_bytes())?;
    Ok(())
}

/// A standard normal draw (Box–Muller) from any RNG, without an extra crate.
mod rand_distr_free {
    use rand::RngExt;

    pub fn normal(rng: &mut impl rand::Rng) -> f64 {
        let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
        let u2: f64 = rng.random_range(0.0..1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

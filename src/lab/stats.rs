//! Small statistics shared by the diagnosis and the walk: mean and sample standard deviation,
//! Student's t quantile, and the corrected Akaike information criterion.

/// Mean and sample standard deviation (n − 1; 0 for one value) of the finite values of `v`
/// (NaN, NaN when there is none).
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (mean, sd)
}

/// Quantile p of Student's t with `dof` degrees of freedom (∞ for none): the CDF
/// 1/2 + ∫₀ᵗ Γ((ν+1)/2)/(√(νπ) Γ(ν/2)) (1 + x²/ν)^(−(ν+1)/2) dx by Simpson's rule, inverted by
/// bisection on [0, 1000].
pub fn student_t_quantile(p: f64, dof: usize) -> f64 {
    if dof == 0 {
        return f64::INFINITY;
    }
    let nu = dof as f64;
    let gamma = crate::lab::effects::strength_scatter::gamma;
    let c = gamma((nu + 1.0) / 2.0) / ((nu * std::f64::consts::PI).sqrt() * gamma(nu / 2.0));
    let pdf = |x: f64| c * (1.0 + x * x / nu).powf(-(nu + 1.0) / 2.0);
    let cdf = |t: f64| {
        let n = 2000;
        let h = t / n as f64;
        let inner: f64 = (1..n)
            .map(|k| (if k % 2 == 1 { 4.0 } else { 2.0 }) * pdf(k as f64 * h))
            .sum();
        0.5 + h / 3.0 * (pdf(0.0) + inner + pdf(t))
    };
    let (mut lo, mut hi) = (0.0, 1000.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

/// AICc = n·ln(m²) + 2k + 2k(k+1)/(n−k−1) for `n` data terms, `k` fitted parameters and a
/// root-mean-square misfit `rms` (Hurvich & Tsai 1989; n·ln(m²) is −2 ln L up to a constant for
/// equal Gaussian errors); infinite when n ≤ k + 1.
pub fn aicc(n: usize, k: usize, rms: f64) -> f64 {
    let (n, k) = (n as f64, k as f64);
    if n - k - 1.0 <= 0.0 {
        return f64::INFINITY;
    }
    n * rms.max(1e-300).powi(2).ln() + 2.0 * k + 2.0 * k * (k + 1.0) / (n - k - 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tabulated one-sided quantiles (e.g. Abramowitz & Stegun Table 26.10).
    #[test]
    fn student_t_quantiles_match_the_tables() {
        for (p, dof, t) in [
            (0.975, 2, 4.303),
            (0.95, 2, 2.920),
            (0.975, 4, 2.776),
            (0.99, 9, 2.821),
            (0.975, 1, 12.706),
        ] {
            let q = student_t_quantile(p, dof);
            assert!((q - t).abs() < 2e-3, "t({p}, {dof}) = {q}, table {t}");
        }
        assert!(student_t_quantile(0.95, 0).is_infinite());
        assert_eq!(mean_sd(&[1.0, 3.0, f64::NAN]), (2.0, 2f64.sqrt()));
        assert!(mean_sd(&[]).0.is_nan());
        assert!(aicc(3, 2, 0.1).is_infinite());
    }
}

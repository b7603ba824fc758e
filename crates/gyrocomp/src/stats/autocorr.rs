//! The integrated autocorrelation time of a series: how many consecutive samples carry
//! one sample's worth of independent information. Residuals of overlapping filter windows
//! are correlated, and a standard error that treats them as independent is too small by
//! `sqrt(τ)`.
//!
//! `τ = 1 + 2 Σ_{k=1}^{M} ρ_k` with Sokal's adaptive window: the smallest `M >= c τ(M)`
//! (c = 5), which keeps the noise of the far lags out (Sokal 1997, "Monte Carlo methods
//! in statistical mechanics", §3).

/// Sokal's window constant.
const WINDOW_C: f64 = 5.0;

/// The integrated autocorrelation time of `x` (at least 1; 1 for fewer than 4 samples
/// or a constant series).
pub fn integrated_autocorr_time(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 4 {
        return 1.0;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let c0 = d.iter().map(|v| v * v).sum::<f64>() / n as f64;
    if c0 <= 0.0 || !c0.is_finite() {
        return 1.0;
    }
    let mut tau = 1.0;
    for k in 1..n / 2 {
        let ck = d[..n - k]
            .iter()
            .zip(&d[k..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / n as f64;
        tau += 2.0 * ck / c0;
        if k as f64 >= WINDOW_C * tau {
            break;
        }
    }
    tau.max(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// An AR(1) series `x_k = φ x_{k-1} + e_k`: τ = (1 + φ) / (1 - φ) exactly.
    fn ar1(phi: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                let e: f64 = rng.sample(rand_distr::StandardNormal);
                x = phi * x + e;
                x
            })
            .collect()
    }

    #[test]
    fn recovers_the_ar1_autocorrelation_time() {
        for (phi, tol) in [(0.0, 0.1), (0.5, 0.15), (0.8, 0.2), (0.9, 0.25)] {
            let truth = (1.0 + phi) / (1.0 - phi);
            // the average over seeds: the estimator's own scatter is a few per cent
            let est: f64 = (0..8)
                .map(|s| integrated_autocorr_time(&ar1(phi, 40_000, s)))
                .sum::<f64>()
                / 8.0;
            assert!(
                (est / truth - 1.0).abs() < tol,
                "phi {phi}: {est} vs {truth}"
            );
        }
    }

    #[test]
    fn a_moving_average_of_white_noise_has_its_window_as_time() {
        // a moving average over w samples: τ = w (the triangle's area over its peak)
        let w = 10;
        let e = ar1(0.0, 50_000, 3);
        let ma: Vec<f64> = e
            .windows(w)
            .map(|s| s.iter().sum::<f64>() / w as f64)
            .collect();
        let t = integrated_autocorr_time(&ma);
        assert!((t / w as f64 - 1.0).abs() < 0.15, "{t}");
        assert_eq!(integrated_autocorr_time(&[1.0, 1.0, 1.0, 1.0, 1.0]), 1.0);
        assert_eq!(integrated_autocorr_time(&[1.0, 2.0]), 1.0);
    }
}

//! Overlapping Allan deviation of a rate series, and the noise terms read off its slopes.
//!
//! **Deviation** (NIST SP 1065 eq. 11, as allantools' `oadev` with `data_type="freq"`):
//! the rate `y_k` (period `τ0`), mean removed, is integrated to `x_0 = 0`,
//! `x_{k+1} = x_k + τ0 (y_k − ȳ)` (N + 1 points); for a cluster of `m` samples,
//! `τ = m τ0`,
//!
//! `σ²(τ) = Σ_{i=0}^{n−1} (x_{i+2m} − 2 x_{i+m} + x_i)² / (2 n τ²)`,   `n = N + 1 − 2m`,
//!
//! at octave-spaced `m = 1, 2, 4, …` while `n > 1`. The error bar is `σ/√(L/m)` with `L/m`
//! the independent clusters (allantools' `σ/√n` counts overlapping clusters, which share
//! samples, and understates it at large `τ`).
//!
//! **Noise terms** (IEEE Std 952-1997 annex C): quantisation `Q`, white rate noise of
//! density `N`, flicker of bias instability `B`, and a rate random walk `K` add in
//! variance,
//!
//! `σ²(τ) = 3 Q²/τ² + N²/τ + (0.664 B)² + K² τ/3`   (0.664 = √(2 ln 2 / π)),
//!
//! linear in the four non-negative coefficients. They are fitted by weighted least
//! squares over the points with at least [`MIN_CLUSTERS`] independent clusters `L/m`
//! (`L` samples), each weighted by the inverse variance of its `σ²`, `(σ² √(2m/L))²`;
//! the non-negativity is exact (every subset of terms is solved, the best feasible one
//! kept). A term is **determined** when its coefficient exceeds twice its standard error
//! (from the fit's covariance, scaled by the reduced χ² when that exceeds 1); otherwise
//! the log cannot see it and only an upper bound (coefficient + 2 standard errors) is
//! given. Unlike reading each term at one point of the curve, the fit does not take the
//! white noise's share at the curve's minimum for bias instability.

use serde::Serialize;

/// The fewest independent clusters `L/m` a point needs to enter the noise fit.
pub const MIN_CLUSTERS: usize = 8;

/// `√(2 ln 2 / π)`: the flat level of flicker noise's Allan deviation over `B`.
pub const FLICKER_FLOOR: f64 = 0.664_282_705_569_353_3;

/// One point of an Allan deviation curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AllanPoint {
    /// Cluster time, s.
    pub tau_s: f64,
    /// Cluster size, samples.
    pub m: usize,
    /// Overlapping Allan deviation (the series' unit).
    pub adev: f64,
    /// Its error bar `adev/√(L/m)` (independent clusters).
    pub err: f64,
    /// Overlapping clusters used, `n`.
    pub n: usize,
}

/// The overlapping Allan deviation of `y` (sampled every `tau0_s`) at octave cluster
/// sizes (module docs); empty for fewer than 3 samples or a non-positive period.
pub fn overlapping_adev(y: &[f64], tau0_s: f64) -> Vec<AllanPoint> {
    let len = y.len();
    if len < 3 || !(tau0_s > 0.0 && tau0_s.is_finite()) {
        return Vec::new();
    }
    let mean = y.iter().sum::<f64>() / len as f64;
    let mut x = Vec::with_capacity(len + 1);
    x.push(0.0);
    let mut acc = 0.0;
    for v in y {
        acc += v - mean;
        x.push(acc * tau0_s);
    }
    let phase = x.len();
    let mut out = Vec::new();
    let mut m = 1usize;
    while m < phase {
        let n = phase.saturating_sub(2 * m);
        if n <= 1 {
            break;
        }
        // four partial sums: the loop runs at the loads' pace, not the adds' latency
        let (a, b, c) = (&x[2 * m..2 * m + n], &x[m..m + n], &x[..n]);
        let mut acc = [0.0f64; 4];
        let mut i = 0;
        while i + 4 <= n {
            for l in 0..4 {
                let v = a[i + l] - 2.0 * b[i + l] + c[i + l];
                acc[l] += v * v;
            }
            i += 4;
        }
        for j in i..n {
            let v = a[j] - 2.0 * b[j] + c[j];
            acc[0] += v * v;
        }
        let s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
        let tau = m as f64 * tau0_s;
        let adev = (s / (2.0 * n as f64)).sqrt() / tau;
        out.push(AllanPoint {
            tau_s: tau,
            m,
            adev,
            err: adev / ((len / m).max(1) as f64).sqrt(),
            n,
        });
        m *= 2;
    }
    out
}

/// One noise coefficient of the fit (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseTerm {
    /// The coefficient (`Q`, `N`, `B` or `K`, in the series' unit times s, s^½, 1 or
    /// s^-½), when determined; else its upper bound.
    pub value: f64,
    /// Its standard error (by the delta method from the variance coefficient's).
    pub standard_error: f64,
    /// True when the log determines it (coefficient over twice its standard error).
    pub determined: bool,
}

/// The four noise terms of one curve; `None` when the curve has too few points to fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseTerms {
    /// Quantisation `Q` (unit·s): `σ² ∋ 3 Q²/τ²`.
    pub quantisation: Option<NoiseTerm>,
    /// White noise density `N` (angle or velocity random walk), unit·s^½.
    pub white: Option<NoiseTerm>,
    /// Bias instability `B` (flicker floor / 0.664), unit.
    pub flicker: Option<NoiseTerm>,
    /// Random walk of the rate `K`, unit/s^½.
    pub random_walk: Option<NoiseTerm>,
    /// Points fitted.
    pub points: usize,
    /// Reduced χ² of the fit.
    pub reduced_chi2: f64,
}

impl NoiseTerms {
    /// The fitted `σ(τ)` of the determined terms.
    pub fn sigma(&self, tau: f64) -> f64 {
        (0..4).map(|j| self.component(j, tau)).sum::<f64>().sqrt()
    }

    /// Term `j`'s share of `σ²(τ)` (0 quantisation, 1 white, 2 flicker, 3 random walk;
    /// 0 when not determined): its coefficient squared times `basis` `j`.
    pub fn component(&self, j: usize, tau: f64) -> f64 {
        let terms = [
            self.quantisation,
            self.white,
            self.flicker,
            self.random_walk,
        ];
        match terms.get(j).copied().flatten() {
            Some(t) if t.determined => t.value * t.value * basis(tau)[j],
            _ => 0.0,
        }
    }
}

/// The basis of `σ²(τ)`: the coefficients are `Q²`, `N²`, `B²`, `K²`.
fn basis(tau: f64) -> [f64; 4] {
    [
        3.0 / (tau * tau),
        1.0 / tau,
        FLICKER_FLOOR * FLICKER_FLOOR,
        tau / 3.0,
    ]
}

/// Fit the noise terms to a curve of a series of `len` samples (module docs).
pub fn noise_terms(curve: &[AllanPoint], len: usize) -> NoiseTerms {
    let pts: Vec<&AllanPoint> = curve
        .iter()
        .filter(|p| p.m > 0 && len / p.m >= MIN_CLUSTERS && p.adev > 0.0)
        .collect();
    let empty = NoiseTerms {
        quantisation: None,
        white: None,
        flicker: None,
        random_walk: None,
        points: pts.len(),
        reduced_chi2: f64::NAN,
    };
    if pts.len() < 2 {
        return empty;
    }
    // rows scaled by 1/sd(σ²): y = σ²/sd, a_j = f_j/sd; columns scaled to unit max
    let rows: Vec<([f64; 4], f64)> = pts
        .iter()
        .map(|p| {
            let s2 = p.adev * p.adev;
            let sd = s2 * (2.0 * p.m as f64 / len as f64).sqrt();
            (basis(p.tau_s).map(|f| f / sd), s2 / sd)
        })
        .collect();
    let mut scale = [0.0f64; 4];
    for (a, _) in &rows {
        for j in 0..4 {
            scale[j] = scale[j].max(a[j].abs());
        }
    }
    let Some((chi2, coef, var, set)) = (1u32..16)
        .filter_map(|set| solve(&rows, &scale, set).map(|(c, v, x2)| (x2, c, v, set)))
        .filter(|(_, c, _, _)| c.iter().all(|v| *v >= 0.0))
        .min_by(|a, b| a.0.total_cmp(&b.0))
    else {
        return empty;
    };
    let dof = (pts.len() as f64 - set.count_ones() as f64).max(1.0);
    let red = chi2 / dof;
    let inflate = red.max(1.0);
    let term = |j: usize| {
        let (c, se) = if set >> j & 1 == 1 {
            (coef[j], (var[j] * inflate).sqrt())
        } else {
            // a term the best fit leaves out: its bound from the fit with it let in
            match solve(&rows, &scale, set | 1 << j) {
                Some((c2, v2, _)) => (c2[j].min(0.0), (v2[j] * inflate).sqrt()),
                None => (0.0, f64::INFINITY),
            }
        };
        let determined = c > 2.0 * se && c > 0.0;
        let v = if determined { c } else { c.max(0.0) + 2.0 * se };
        let root = v.max(0.0).sqrt();
        Some(NoiseTerm {
            value: root,
            // d sqrt(c) = dc / (2 sqrt(c))
            standard_error: if root > 0.0 {
                se / (2.0 * root)
            } else {
                se.sqrt()
            },
            determined,
        })
    };
    NoiseTerms {
        quantisation: term(0),
        white: term(1),
        flicker: term(2),
        random_walk: term(3),
        points: pts.len(),
        reduced_chi2: red,
    }
}

/// The weighted least-squares fit of the terms in bit set `set` (unconstrained):
/// coefficients and their variances (zero outside the set) and the χ²; `None` when
/// singular or with more terms than points.
fn solve(
    rows: &[([f64; 4], f64)],
    scale: &[f64; 4],
    set: u32,
) -> Option<([f64; 4], [f64; 4], f64)> {
    let cols: Vec<usize> = (0..4).filter(|j| set >> j & 1 == 1).collect();
    let k = cols.len();
    if k == 0 || k > rows.len() {
        return None;
    }
    let mut ata = nalgebra::DMatrix::<f64>::zeros(k, k);
    let mut aty = nalgebra::DVector::<f64>::zeros(k);
    for (a, y) in rows {
        for (i, &ci) in cols.iter().enumerate() {
            let ai = a[ci] / scale[ci];
            aty[i] += ai * y;
            for (j, &cj) in cols.iter().enumerate() {
                ata[(i, j)] += ai * a[cj] / scale[cj];
            }
        }
    }
    let inv = ata.try_inverse()?;
    let x = &inv * &aty;
    if x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let chi2: f64 = rows
        .iter()
        .map(|(a, y)| {
            let f: f64 = cols
                .iter()
                .enumerate()
                .map(|(i, &c)| x[i] * a[c] / scale[c])
                .sum();
            (y - f).powi(2)
        })
        .sum();
    let mut coef = [0.0; 4];
    let mut var = [0.0; 4];
    for (i, &c) in cols.iter().enumerate() {
        coef[c] = x[i] / scale[c];
        var[c] = inv[(i, i)] / (scale[c] * scale[c]);
    }
    Some((coef, var, chi2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn white_noise_follows_the_minus_half_line() {
        // white rate noise of std s at period τ0 has density N = s √τ0 and
        // σ(τ) = N / √τ: every point within 3 error bars, N read within 2 %
        let (s, tau0) = (0.01, 0.01);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let d = Normal::new(0.0, s).unwrap();
        let y: Vec<f64> = (0..200_000).map(|_| d.sample(&mut rng)).collect();
        let curve = overlapping_adev(&y, tau0);
        let n_true = s * tau0.sqrt();
        for p in curve.iter().filter(|p| 200_000 / p.m >= 100) {
            let want = n_true / p.tau_s.sqrt();
            assert!(
                (p.adev - want).abs() < 3.0 * p.err + 0.02 * want,
                "{p:?} vs {want}"
            );
        }
        let t = noise_terms(&curve, y.len());
        let w = t.white.unwrap();
        assert!(
            w.determined && (w.value / n_true - 1.0).abs() < 0.02,
            "{w:?}"
        );
        // no flicker or random walk in white noise: not determined
        assert!(!t.random_walk.unwrap().determined, "{t:?}");
    }

    #[test]
    fn a_rate_ramp_and_tiny_series() {
        // a linear ramp y = a t has σ(τ) = a τ / √2 exactly (NIST SP 1065 table 2)
        let (a, tau0) = (1e-3, 0.5);
        let y: Vec<f64> = (0..1000).map(|k| a * k as f64 * tau0).collect();
        for p in overlapping_adev(&y, tau0) {
            let want = a * p.tau_s / 2f64.sqrt();
            assert!((p.adev / want - 1.0).abs() < 1e-9, "{p:?} vs {want}");
        }
        assert!(overlapping_adev(&[1.0, 2.0], 0.1).is_empty());
        assert!(overlapping_adev(&[1.0, 2.0, 3.0], 0.0).is_empty());
        assert_eq!(noise_terms(&[], 0).white, None);
    }
}

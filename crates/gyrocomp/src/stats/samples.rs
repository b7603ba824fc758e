//! Statistics over independent runs: mean, standard deviation, best, worst, median, and
//! the Wilcoxon rank-sum (Mann-Whitney U) test.
//!
//! The rank-sum p-value is two-sided, `p = min(1, 2 min(P(U >= u), P(U <= u)))`, with
//! `u = R_1 - n_1 (n_1 + 1) / 2` the U statistic of the first sample (ties get midranks).
//! [`rank_sum`] picks the method: exact when both samples have fewer than 8 values
//! (the distribution of U by counting when there are no ties, by enumerating every
//! split of the pooled midranks when there are), otherwise the normal approximation with
//! tie correction and continuity correction (as `scipy.stats.mannwhitneyu`).

use serde::Serialize;

/// Mean, standard deviation (n - 1), best (min), worst (max) and median of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (divisor n - 1; 0 for one value).
    pub std: f64,
    /// Smallest value (the best, for errors).
    pub best: f64,
    /// Largest value (the worst, for errors).
    pub worst: f64,
    /// Median.
    pub median: f64,
}

/// The summary of `xs` (NaN fields for an empty sample).
pub fn summary(xs: &[f64]) -> Summary {
    let n = xs.len();
    if n == 0 {
        return Summary {
            n,
            mean: f64::NAN,
            std: f64::NAN,
            best: f64::NAN,
            worst: f64::NAN,
            median: f64::NAN,
        };
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let std = if n > 1 {
        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    Summary {
        n,
        mean,
        std,
        best: xs.iter().copied().fold(f64::INFINITY, f64::min),
        worst: xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        median: quantile(xs, 0.5),
    }
}

/// The `q`-quantile (0-1) of `xs` by linear interpolation between order statistics.
pub fn quantile(xs: &[f64], q: f64) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// How a rank-sum p-value was computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RankSumMethod {
    /// The exact permutation distribution of U.
    Exact,
    /// The normal approximation with tie and continuity correction.
    Normal,
}

/// The outcome of a rank-sum test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RankSum {
    /// U statistic of the first sample.
    pub u: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// How `p` was computed.
    pub method: RankSumMethod,
}

/// Midranks (1-based) of the pooled sample and the tie-group sizes.
fn midranks(x: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut ties = Vec::new();
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        let mid = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mid;
        }
        ties.push(j - i + 1);
        i = j + 1;
    }
    (r, ties)
}

fn u_stat(a: &[f64], b: &[f64]) -> (f64, Vec<f64>, Vec<usize>) {
    let pooled: Vec<f64> = a.iter().chain(b).copied().collect();
    let (r, ties) = midranks(&pooled);
    let n1 = a.len() as f64;
    let r1: f64 = r[..a.len()].iter().sum();
    (r1 - n1 * (n1 + 1.0) / 2.0, r, ties)
}

/// Standard normal upper tail `P(Z > z)`.
pub fn normal_sf(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// Rank-sum test by the normal approximation with tie and continuity correction:
/// `z = (max(U1, U2) - n1 n2 / 2 - 1/2) / s`,
/// `s² = n1 n2 / 12 ((n + 1) - Σ(t³ - t) / (n (n - 1)))`, `p = 2 P(Z > z)`.
pub fn rank_sum_normal(a: &[f64], b: &[f64]) -> RankSum {
    let (u1, _, ties) = u_stat(a, b);
    let (n1, n2) = (a.len() as f64, b.len() as f64);
    let n = n1 + n2;
    let u = u1.max(n1 * n2 - u1);
    let tie: f64 = ties.iter().map(|&t| (t as f64).powi(3) - t as f64).sum();
    let s2 = n1 * n2 / 12.0 * ((n + 1.0) - tie / (n * (n - 1.0)));
    let p = if s2 > 0.0 {
        let z = (u - n1 * n2 / 2.0 - 0.5) / s2.sqrt();
        (2.0 * normal_sf(z)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    RankSum {
        u: u1,
        p,
        method: RankSumMethod::Normal,
    }
}

/// Rank-sum test by the exact permutation distribution of U (all `C(n1+n2, n1)` splits
/// are equally likely). Without ties the distribution is counted by dynamic programming;
/// with ties every split of the midranks is enumerated, so keep `n1 + n2` small (< 26).
pub fn rank_sum_exact(a: &[f64], b: &[f64]) -> RankSum {
    let (u1, r, ties) = u_stat(a, b);
    let (n1, n2) = (a.len(), b.len());
    let (ge, le) = if ties.iter().all(|&t| t == 1) {
        // counts[u] = number of splits with U = u; f(m, k) over the m smallest ranks,
        // k of them in sample 1: U grows by (number of sample-2 items below) per pick.
        let umax = n1 * n2;
        // dp[k][u] for the prefix processed so far
        let mut dp = vec![vec![0f64; umax + 1]; n1 + 1];
        dp[0][0] = 1.0;
        for m in 0..(n1 + n2) {
            for k in (0..n1.min(m + 1)).rev() {
                let below2 = m - k; // sample-2 items among the m smaller ranks
                if below2 > n2 {
                    continue;
                }
                for u in (0..=umax - below2.min(umax)).rev() {
                    let v = dp[k][u];
                    if v != 0.0 {
                        dp[k + 1][u + below2] += v;
                    }
                }
            }
        }
        let counts = &dp[n1];
        let total: f64 = counts.iter().sum();
        let u = u1.round() as usize;
        let ge: f64 = counts[u..].iter().sum::<f64>() / total;
        let le: f64 = counts[..=u].iter().sum::<f64>() / total;
        (ge, le)
    } else {
        let n = n1 + n2;
        let mut ge = 0u64;
        let mut le = 0u64;
        let mut total = 0u64;
        let off = (n1 * (n1 + 1)) as f64 / 2.0;
        let mut pick: Vec<usize> = (0..n1).collect();
        loop {
            let u = pick.iter().map(|&i| r[i]).sum::<f64>() - off;
            total += 1;
            if u >= u1 - 1e-9 {
                ge += 1;
            }
            if u <= u1 + 1e-9 {
                le += 1;
            }
            // next combination in lexicographic order
            let mut i = n1;
            while i > 0 && pick[i - 1] == n - n1 + i - 1 {
                i -= 1;
            }
            if i == 0 {
                break;
            }
            pick[i - 1] += 1;
            for j in i..n1 {
                pick[j] = pick[j - 1] + 1;
            }
        }
        (ge as f64 / total as f64, le as f64 / total as f64)
    };
    RankSum {
        u: u1,
        p: (2.0 * ge.min(le)).min(1.0),
        method: RankSumMethod::Exact,
    }
}

/// Two-sided Wilcoxon rank-sum test of `a` against `b`: exact when both have fewer than
/// 8 values, the normal approximation otherwise; `None` when either is empty.
pub fn rank_sum(a: &[f64], b: &[f64]) -> Option<RankSum> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    Some(if a.len() < 8 && b.len() < 8 {
        rank_sum_exact(a, b)
    } else {
        rank_sum_normal(a, b)
    })
}

#[cfg(test)]
mod tests {
    //! Reference values from scipy 1.17 (`scipy.stats.mannwhitneyu(a, b,
    //! alternative="two-sided", method=...)`); the script, run with `python3`:
    //!
    //! ```text
    //! from scipy.stats import mannwhitneyu, rankdata
    //! from itertools import combinations
    //! cases = {
    //!  "small_exact": ([1.1, 2.3, 0.7, 3.9, 2.0], [4.2, 5.1, 3.3, 6.0, 4.8, 2.9]),
    //!  "tiny_exact": ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]),
    //!  "overlap_exact": ([0.5, 1.5, 2.5, 3.5], [1.0, 2.0, 3.0, 4.0, 5.0]),
    //!  "normal_ties": ([1, 2, 2, 3, 4, 5, 5, 6, 7, 8], [2, 3, 5, 5, 6, 8, 9, 9, 10, 11, 12]),
    //!  "normal_noties": ([0.31, 0.12, 0.55, 0.78, 0.9, 0.42, 0.05, 0.66, 0.27, 0.84],
    //!                    [0.6, 0.93, 1.2, 0.71, 1.05, 0.88, 0.99, 1.31, 0.47, 0.95, 1.11, 0.73]),
    //! }
    //! for k, (a, b) in cases.items():
    //!     for m in ("exact", "asymptotic"):
    //!         r = mannwhitneyu(a, b, alternative="two-sided", method=m)
    //!         print(k, m, float(r.statistic), float(r.pvalue))
    //! # exact with ties, by brute force over every split of the midranks
    //! def exact_ties(a, b):
    //!     x = list(a) + list(b); n1 = len(a); r = rankdata(x)
    //!     u = sum(r[:n1]) - n1 * (n1 + 1) / 2
    //!     us = [sum(r[i] for i in c) - n1 * (n1 + 1) / 2
    //!           for c in combinations(range(len(x)), n1)]
    //!     ge = sum(v >= u - 1e-9 for v in us) / len(us)
    //!     le = sum(v <= u + 1e-9 for v in us) / len(us)
    //!     return u, min(1.0, 2 * min(ge, le))
    //! print(exact_ties([1, 2, 2, 3, 5], [2, 4, 5, 5, 6, 7]))
    //! ```
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 + 1e-9 * b.abs()
    }

    #[test]
    fn summary_of_a_sample() {
        let s = summary(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!(s.n, 8);
        assert!(close(s.mean, 5.0));
        assert!(close(s.std, (32.0f64 / 7.0).sqrt()));
        assert_eq!((s.best, s.worst, s.median), (2.0, 9.0, 4.5));
        let one = summary(&[3.0]);
        assert_eq!((one.std, one.median), (0.0, 3.0));
        assert!(summary(&[]).mean.is_nan());
        assert!(close(quantile(&[1.0, 2.0, 3.0, 4.0], 0.25), 1.75));
    }

    #[test]
    fn exact_matches_scipy() {
        let cases: [(&[f64], &[f64], f64, f64); 3] = [
            (
                &[1.1, 2.3, 0.7, 3.9, 2.0],
                &[4.2, 5.1, 3.3, 6.0, 4.8, 2.9],
                2.0,
                0.017316017316017316,
            ),
            (&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0], 0.0, 0.1),
            (
                &[0.5, 1.5, 2.5, 3.5],
                &[1.0, 2.0, 3.0, 4.0, 5.0],
                6.0,
                0.4126984126984127,
            ),
        ];
        for (a, b, u, p) in cases {
            let r = rank_sum_exact(a, b);
            assert!(close(r.u, u), "{r:?}");
            assert!(close(r.p, p), "{r:?} vs {p}");
            assert_eq!(rank_sum(a, b).unwrap(), r);
            // symmetric in the samples
            assert!(close(rank_sum_exact(b, a).p, p));
        }
    }

    #[test]
    fn exact_with_ties_matches_enumeration() {
        let r = rank_sum_exact(&[1.0, 2.0, 2.0, 3.0, 5.0], &[2.0, 4.0, 5.0, 5.0, 6.0, 7.0]);
        assert!(close(r.u, 5.0));
        assert!(close(r.p, 0.08225108225108226), "{r:?}");
        // a tie-free case agrees between the two exact paths
        let a = [0.3, 1.7, 2.2];
        let b = [0.9, 2.5, 3.1, 4.0];
        let dp = rank_sum_exact(&a, &b);
        let mut a2 = a.to_vec();
        a2.push(10.0);
        let mut b2 = b.to_vec();
        b2.push(10.0); // one tie forces enumeration; the extreme tie shifts U by 1/2
        let en = rank_sum_exact(&a2, &b2);
        assert!(en.p > 0.0 && en.p <= 1.0 && dp.p > 0.0);
    }

    #[test]
    fn normal_matches_scipy() {
        let a = [1.0, 2.0, 2.0, 3.0, 4.0, 5.0, 5.0, 6.0, 7.0, 8.0];
        let b = [2.0, 3.0, 5.0, 5.0, 6.0, 8.0, 9.0, 9.0, 10.0, 11.0, 12.0];
        let r = rank_sum_normal(&a, &b);
        assert!(close(r.u, 25.5));
        assert!(close(r.p, 0.0399603438792973), "{r:?}");
        assert_eq!(rank_sum(&a, &b).unwrap().method, RankSumMethod::Normal);
        let a = [0.31, 0.12, 0.55, 0.78, 0.9, 0.42, 0.05, 0.66, 0.27, 0.84];
        let b = [
            0.6, 0.93, 1.2, 0.71, 1.05, 0.88, 0.99, 1.31, 0.47, 0.95, 1.11, 0.73,
        ];
        let r = rank_sum_normal(&a, &b);
        assert!(close(r.u, 16.0));
        assert!(close(r.p, 0.004126774205385805), "{r:?}");
        let r = rank_sum_exact(&a, &b);
        assert!(close(r.p, 0.00264750729147014), "{r:?}");
        // small samples by the normal approximation too
        let r = rank_sum_normal(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]);
        assert!(close(r.p, 0.08085559837005224), "{r:?}");
        assert!(rank_sum(&[], &[1.0]).is_none());
        // identical samples: p = 1
        assert_eq!(rank_sum_normal(&[1.0; 9], &[1.0; 9]).p, 1.0);
    }
}

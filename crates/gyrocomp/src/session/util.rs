//! Small robust statistics shared by the session steps (selection, O(n) per call).

/// Median of `v` (NaN-free); 0 for an empty slice. Reorders `v`.
pub(crate) fn median_mut(v: &mut [f64]) -> f64 {
    quantile_mut(v, 0.5)
}

/// Median of a copy of `v`.
pub(crate) fn median(v: &[f64]) -> f64 {
    median_mut(&mut v.to_vec())
}

/// The `q` quantile (0..=1, linear between order statistics) of `v`; 0 when empty.
pub(crate) fn quantile_mut(v: &mut [f64], q: f64) -> f64 {
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    let pos = q.clamp(0.0, 1.0) * (n - 1) as f64;
    let lo = (pos.floor() as usize).min(n - 1);
    let (_, &mut lo_v, upper) = v.select_nth_unstable_by(lo, f64::total_cmp);
    let hi_v = upper.iter().copied().fold(f64::INFINITY, f64::min);
    if hi_v.is_finite() {
        lo_v + (pos - lo as f64) * (hi_v - lo_v)
    } else {
        lo_v
    }
}

/// Normal-consistent MAD, `1.4826 median |v - centre|`.
pub(crate) fn mad(v: &[f64], centre: f64) -> f64 {
    let mut d: Vec<f64> = v.iter().map(|x| (x - centre).abs()).collect();
    1.4826 * median_mut(&mut d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_quantile_mad() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&[]), 0.0);
        assert_eq!(quantile_mut(&mut [0.0, 10.0], 0.1), 1.0);
        assert!((mad(&[1.0, 2.0, 3.0, 4.0, 100.0], 3.0) - 1.4826).abs() < 1e-12);
    }
}

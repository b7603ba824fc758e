//! Wilcoxon's signed-rank test for paired samples.

/// The z of Wilcoxon's signed-rank statistic for "the items of `a` score higher than
/// those of `b`" (normal approximation, ties averaged, zero differences dropped): large
/// when `a` is worse on most items, whatever a few items with huge scores do. The
/// held-out items of a real log have heavy tails (one known turn that only it measures,
/// one transition with hand motion at its edges), where a t-test on the sums has no
/// power: its t can never exceed about `sqrt(k)` when k items carry the difference.
pub fn signed_rank_z(a: &[f64], b: &[f64]) -> f64 {
    let mut d: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(x, y)| x - y)
        .filter(|v| *v != 0.0)
        .collect();
    let n = d.len();
    if n < 2 {
        return 0.0;
    }
    d.sort_by(|x, y| x.abs().total_cmp(&y.abs()));
    let mut w_plus = 0.0;
    let mut tie_correction = 0.0;
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && d[j].abs() == d[i].abs() {
            j += 1;
        }
        // ranks i+1..=j share their mean
        let rank = 0.5 * ((i + 1 + j) as f64);
        let t = (j - i) as f64;
        tie_correction += (t * t * t - t) / 48.0;
        w_plus += rank * d[i..j].iter().filter(|v| **v > 0.0).count() as f64;
        i = j;
    }
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie_correction;
    (w_plus - mean) / var.max(1e-300).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_signed_rank_test_sees_a_consistent_difference_through_heavy_tails() {
        // a is worse on 11 of 12 items by a little; one item of b is huge: the
        // signed-rank test says a is worse
        let b: Vec<f64> = (0..12)
            .map(|i| if i == 5 { 1e6 } else { 1.0 + 0.25 * i as f64 })
            .collect();
        let a: Vec<f64> = b
            .iter()
            .enumerate()
            .map(|(i, v)| if i == 5 { 1.0 } else { v + 0.5 })
            .collect();
        let z = signed_rank_z(&a, &b);
        // by hand: the 11 equal differences share rank 6, W+ = 66; mean 12·13/4 = 39,
        // variance 12·13·25/24 - (11³ - 11)/48 = 162.5 - 27.5 = 135 -> z = 27/√135 = 2.32
        assert!((z - 27.0 / 135f64.sqrt()).abs() < 1e-12, "z = {z}");
        assert!(signed_rank_z(&b, &a) < -2.0);
        // ties: all differences equal -> the tie correction keeps z finite
        let c: Vec<f64> = b.iter().map(|v| v + 1.0).collect();
        let z = signed_rank_z(&c, &b);
        assert!(z.is_finite() && z > 2.0, "z = {z}");
    }
}

//! The k-th smallest of a series read through a function, without a copy of it: a radix
//! selection on the bits of the total order (`f64::total_cmp`), four passes of 16 bits.
//!
//! For a series too long to copy (a log's time steps) this gives exactly the element
//! that sorting a copy by `total_cmp` puts at rank `k`, in `O(4 n)` reads and a table of
//! 65 536 counts.

/// The key whose unsigned order is `f64::total_cmp`'s order.
#[inline]
fn key(v: f64) -> u64 {
    let b = v.to_bits() as i64;
    // total_cmp: flip the magnitude bits of negatives, then compare as signed
    let ordered = b ^ (((b >> 63) as u64) >> 1) as i64;
    (ordered as u64) ^ (1 << 63)
}

/// The value of a key (inverse of [`key`]).
#[inline]
fn value(k: u64) -> f64 {
    let ordered = (k ^ (1 << 63)) as i64;
    let b = ordered ^ (((ordered >> 63) as u64) >> 1) as i64;
    f64::from_bits(b as u64)
}

/// The element of rank `k` (0-based) of `at(0..n)` under `f64::total_cmp`: what
/// `sort_by(total_cmp)` of a copy puts at index `k`. `None` when `k >= n`.
pub fn kth_smallest(n: usize, at: impl Fn(usize) -> f64, k: usize) -> Option<f64> {
    if k >= n {
        return None;
    }
    let mut counts = vec![0usize; 1 << 16];
    let (mut prefix, mut rank) = (0u64, k);
    for pass in 0..4 {
        let shift = 48 - 16 * pass;
        // the bits above this digit, fixed by the earlier passes
        let high = if pass == 0 {
            0
        } else {
            u64::MAX << (shift + 16)
        };
        counts.iter_mut().for_each(|c| *c = 0);
        for i in 0..n {
            let kk = key(at(i));
            if kk & high == prefix {
                counts[((kk >> shift) & 0xFFFF) as usize] += 1;
            }
        }
        let mut digit = 0usize;
        while rank >= counts[digit] {
            rank -= counts[digit];
            digit += 1;
        }
        prefix |= (digit as u64) << shift;
    }
    Some(value(prefix))
}

/// The median as `v[n / 2]` of the sorted series (the upper median for even `n`), of
/// `at(0..n)`, without a copy; `None` for an empty series.
pub fn upper_median(n: usize, at: impl Fn(usize) -> f64) -> Option<f64> {
    kth_smallest(n, at, n / 2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_the_sorted_copy_at_every_rank() {
        let mut v: Vec<f64> = (0..997)
            .map(|i| ((i * 7919) % 613) as f64 * 0.37 - 100.0)
            .collect();
        v.extend([
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e-310,
            -1e-310,
            5.0,
            5.0,
        ]);
        let mut s = v.clone();
        s.sort_by(f64::total_cmp);
        for (k, want) in s.iter().enumerate() {
            let got = kth_smallest(v.len(), |i| v[i], k).unwrap();
            assert_eq!(got.to_bits(), want.to_bits(), "rank {k}");
        }
        assert_eq!(kth_smallest(v.len(), |i| v[i], v.len()), None);
        // time steps: nearly all equal, one gap
        let t: Vec<f64> = (0..1001)
            .map(|i| i as f64 * 0.01 + if i > 500 { 1.0 } else { 0.0 })
            .collect();
        let m = upper_median(1000, |i| t[i + 1] - t[i]).unwrap();
        let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        d.sort_by(f64::total_cmp);
        assert_eq!(m.to_bits(), d[500].to_bits());
        for v in [0.0, -0.0, 1.5, -2.5, f64::MAX, f64::MIN_POSITIVE] {
            assert_eq!(value(key(v)).to_bits(), v.to_bits());
        }
    }
}

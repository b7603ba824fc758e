//! The standard error of a mean by batch means: for samples whose neighbours agree
//! (tremor, a slow sway, a drifting bias), the scatter of the means of consecutive
//! blocks says what the mean is worth, where `sd / √n` claims more than was measured.

/// Blocks the samples are cut into.
pub const BATCHES: usize = 8;

/// The standard error of the mean of each of the three channels of `v`: the scatter of
/// the means of [`BATCHES`] consecutive blocks over √blocks, never below the
/// independent-sample value `sd / √n` (`sd` the channels' sample std). With fewer than
/// 12 samples, the independent-sample value.
pub fn batch_means_se(v: &[[f64; 3]]) -> [f64; 3] {
    let n = v.len();
    let k = n.max(1) as f64;
    let mean: [f64; 3] = core::array::from_fn(|c| v.iter().map(|x| x[c]).sum::<f64>() / k);
    let iid: [f64; 3] = core::array::from_fn(|c| {
        let var = v.iter().map(|x| (x[c] - mean[c]).powi(2)).sum::<f64>() / (k - 1.0).max(1.0);
        (var / k).sqrt()
    });
    let b = BATCHES.min(n / 4);
    if b < 3 {
        return iid;
    }
    let means: Vec<[f64; 3]> = (0..b)
        .map(|i| {
            let blk = &v[i * n / b..(i + 1) * n / b];
            let m = blk.len() as f64;
            core::array::from_fn(|c| blk.iter().map(|x| x[c]).sum::<f64>() / m)
        })
        .collect();
    core::array::from_fn(|c| {
        let m = means.iter().map(|x| x[c]).sum::<f64>() / b as f64;
        let var = means.iter().map(|x| (x[c] - m).powi(2)).sum::<f64>() / (b - 1) as f64;
        (var / b as f64).sqrt().max(iid[c])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// White samples: about the independent-sample error. A slow sinusoid on top: the
    /// blocks see it, the independent-sample error does not.
    #[test]
    fn batch_means_see_what_neighbours_share() {
        let mut x = 1u64;
        let mut noise = || {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((x >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let white: Vec<[f64; 3]> = (0..800).map(|_| [noise(), noise(), noise()]).collect();
        let se = batch_means_se(&white);
        let iid = (1.0f64 / 12.0).sqrt() / 800f64.sqrt();
        for v in se {
            assert!(v >= iid * 0.9 && v < iid * 2.5, "{v} vs {iid}");
        }
        let sway: Vec<[f64; 3]> = (0..800)
            .map(|k| {
                let s = (k as f64 / 800.0 * 3.0 * std::f64::consts::TAU).sin();
                [noise() + s, noise(), noise()]
            })
            .collect();
        let se = batch_means_se(&sway);
        assert!(se[0] > 4.0 * se[1], "{se:?}");
        assert_eq!(batch_means_se(&white[..5]).len(), 3);
    }
}

//! `gyrocomp allan`: the overlapping Allan deviation against allantools (oadev) on the
//! same data, to 1e-9 relative (`tests/data/allan_*.csv` from
//! `scripts/allan_reference.py`), and the noise terms read off it against a long
//! simulated static rate whose white noise and bias instability are known (within 10 %).

use gyrocomp::imu::{read_csv, ReadOptions};
use gyrocomp::stats::allan::{noise_terms, overlapping_adev, FLICKER_FLOOR};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::path::Path;

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn oadev_matches_allantools() {
    let log = read_csv(&data("allan_input.csv"), &ReadOptions::default()).expect("input");
    let tau0 = 1.0 / log.rate_hz();
    let text = std::fs::read_to_string(data("allan_reference.csv")).expect("reference");
    let mut checked = 0;
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (ch, m, adev): (usize, usize, f64) = (
            f[0].parse().unwrap(),
            f[1].parse().unwrap(),
            f[3].parse().unwrap(),
        );
        let y: Vec<f64> = if ch < 3 {
            log.gyro.iter().map(|g| g[ch]).collect()
        } else {
            log.accel.iter().map(|a| a[ch - 3]).collect()
        };
        let ours = overlapping_adev(&y, tau0);
        let p = ours
            .iter()
            .find(|p| p.m == m)
            .unwrap_or_else(|| panic!("m = {m} missing"));
        assert!(
            (p.adev / adev - 1.0).abs() < 1e-9,
            "channel {ch}, m {m}: {} vs {adev}",
            p.adev
        );
        checked += 1;
    }
    // every point allantools gives, and no more
    assert_eq!(checked, 6 * overlapping_adev(&log.t, tau0).len());
}

/// White noise of density `n` (unit·√s), flicker of bias instability `b` (unit) and a
/// rate random walk `k` (unit/√s), sampled every `dt` s. Flicker is a sum of first-order
/// Gauss-Markov processes with time constants a factor 2 apart from 0.25 s to 3e4 s,
/// each of variance `b² ln 2 / π`, whose one-sided PSD sums to `b²/(2π f)` in between.
fn static_rate(len: usize, dt: f64, n: f64, b: f64, k: f64, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let taus: Vec<f64> = (0..18).map(|j| 0.25 * 2f64.powi(j)).collect();
    let q = b * (2f64.ln() / std::f64::consts::PI).sqrt();
    let mut gm: Vec<f64> = taus
        .iter()
        .map(|_| q * rng.sample::<f64, _>(StandardNormal))
        .collect();
    let phis: Vec<f64> = taus.iter().map(|t| (-dt / t).exp()).collect();
    let mut rw = 0.0;
    (0..len)
        .map(|_| {
            let white: f64 = StandardNormal.sample(&mut rng);
            let y = n / dt.sqrt() * white + gm.iter().sum::<f64>() + rw;
            for (g, phi) in gm.iter_mut().zip(&phis) {
                let e: f64 = StandardNormal.sample(&mut rng);
                *g = *g * phi + q * (1.0 - phi * phi).sqrt() * e;
            }
            let e: f64 = StandardNormal.sample(&mut rng);
            rw += k * dt.sqrt() * e;
            y
        })
        .collect()
}

#[test]
fn known_noise_is_recovered_within_ten_per_cent() {
    // a MEMS gyro in deg/h units: ARW 0.15 deg/sqrt(h) = 9 deg/h sqrt(s), bias
    // instability 8 deg/h, a small rate random walk; 4 h at 50 Hz
    let (n, b, k) = (9.0, 8.0, 0.002);
    for seed in [1, 2, 3] {
        let y = static_rate(720_000, 0.02, n, b, k, seed);
        let curve = overlapping_adev(&y, 0.02);
        let t = noise_terms(&curve, y.len());
        let w = t.white.expect("white");
        let f = t.flicker.expect("flicker");
        eprintln!(
            "seed {seed}: N {:.3} ± {:.3}, B {:.3} ± {:.3} (floor {:.3}), chi2 {:.2}",
            w.value,
            w.standard_error,
            f.value,
            f.standard_error,
            f.value * FLICKER_FLOOR,
            t.reduced_chi2
        );
        assert!(w.determined && f.determined, "{t:?}");
        assert!(
            (w.value / n - 1.0).abs() < 0.1,
            "seed {seed}: N = {} vs {n}",
            w.value
        );
        assert!(
            (f.value / b - 1.0).abs() < 0.1,
            "seed {seed}: B = {} vs {b}",
            f.value
        );
    }
}

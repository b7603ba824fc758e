//! Static-interval detection for hand-moved multi-position logs (imu_tk protocol:
//! an initial rest, then tens of poses of a few seconds joined by hand rotations;
//! Ferraris sessions: six poses and three turns).
//!
//! Six channels `c`: accelerometer x, y, z (m/s²) and gyro x, y, z (rad/s inside, deg/s
//! in every threshold the user sees). Over a moving window of `W` samples
//! (`W = round(window_s · rate)`), with mean `m_c` and sample standard deviation `s_c`,
//! a window is static when, for every axis,
//!
//! - `s_c ≤ θ_c` for the three accelerometer axes and the three gyro axes, and
//! - `|m_c - b_c| ≤ ρ_c` for the three gyro axes (`b` the rough gyro bias),
//!
//! so a rotation about the vertical, which leaves the accelerometer constant, is caught
//! by the gyro mean. A sample is static when some static window covers it; maximal runs
//! of static samples are then trimmed at both ends (below) and kept when they last at
//! least `min_duration_s`.
//!
//! **Adaptive thresholds.** The log measures its own noise floor. Split into
//! non-overlapping blocks of `W` samples; `q_c` is the 10 % quantile of the block stds
//! (so at least ~10 % of the log must be at rest); the quiet blocks are those with
//! `s_c ≤ 2 q_c` on all six channels and, in a second pass, `|m_c - b_c| ≤ k σ_m,c`. Over
//! the quiet blocks: floor `σ_c = median s_c`, rough bias `b_c = median m_c`, and the
//! spreads `σ_s,c = max(1.4826 MAD(s_c), σ_c / √(2(W-1)))` (the second term is the
//! sampling spread of the std of `W` white-noise samples, `s²(W-1)/σ² ~ χ²(W-1)`) and
//! `σ_m,c = max(1.4826 MAD(m_c), σ_c / √W)` (the standard error of a window mean; the MAD
//! term also absorbs bias drift and g-sensitivity between poses). Then
//!
//! `θ_c = σ_c + k σ_s,c`,   `ρ_c = k σ_m,c`,   `k = threshold_sigmas` (default 5),
//!
//! i.e. `k` sigmas above the floor of this log; a noise std is never taken below the
//! quantisation noise `LSB/√12` of the channel (LSB = smallest non-zero step between
//! consecutive samples) nor below 1e-6 (m/s² or rad/s). Fixed thresholds in the options
//! replace `θ` or `ρ` per quantity.
//!
//! **Edge trimming.** Within the first and last `min(W, len/2)` samples of a run, the
//! run starts after (ends before) the last sample with `|a_c - median a_c| > e σ_c` or
//! `|ω_c - b_c| > e σ_c + ρ_c` on some axis (`e = edge_sigmas`, default 5), so transition
//! samples are not counted; then a guard of `edge_guard_s` (default 0.1 s) more is
//! dropped at every edge that borders motion (not at the log's ends): a hand touches
//! the tool before the rotation shows and a minimum-jerk motion stays below the noise
//! for its first tens of ms (on the Ferraris log the labelled turn `y_rot` starts two
//! samples before the gyro leaves its noise).
//!
//! The adaptive floor assumes the log has rest in it; a rough bias above
//! [`PLAUSIBLE_BIAS_DEG_S`] is warned about (a log in constant rotation would look
//! static with a large "bias").

use super::error::{check_log, check_opt, SessionError};
use super::util::{mad, median, quantile_mut};
use crate::imu::ImuLog;

const DEG: f64 = std::f64::consts::PI / 180.0;
/// Fraction of blocks whose std quantile seeds the quiet set.
const QUIET_QUANTILE: f64 = 0.1;
/// Fewest quiet blocks to measure a floor from.
pub(super) const MIN_QUIET_BLOCKS: usize = 3;
/// Numerical noise floor, m/s² or rad/s.
const MIN_NOISE: f64 = 1e-6;
/// A rough gyro bias beyond this (deg/s) is implausible for a MEMS gyro and warned about.
pub const PLAUSIBLE_BIAS_DEG_S: f64 = 10.0;

/// Options of [`detect_statics`]; all durations in s, fixed thresholds in physical units.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct StaticOptions {
    /// Moving-window length, s (> 0; taken as at least 5 samples). Default 0.5 s.
    pub window_s: f64,
    /// Shortest interval kept after trimming, s (>= 0). Default 0.5 s: a short stop of
    /// about a second is a pose.
    pub min_duration_s: f64,
    /// `k`: thresholds sit `k` spreads above the measured noise floor (> 0). Default 5.
    pub threshold_sigmas: f64,
    /// `e`: a sample at an interval's edge deviating by more than `e` noise stds is
    /// transition and trimmed (> 0). Default 5.
    pub edge_sigmas: f64,
    /// Extra samples dropped at an edge that borders motion, s (>= 0). Default 0.1 s.
    pub edge_guard_s: f64,
    /// Fixed window accelerometer std threshold for every axis, m/s² (> 0), replacing θ.
    pub accel_std_max_m_s2: Option<f64>,
    /// Fixed window gyro std threshold for every axis, deg/s (> 0), replacing θ.
    pub gyro_std_max_deg_s: Option<f64>,
    /// Fixed threshold of the window mean rate minus the rough bias, deg/s (> 0), replacing ρ.
    pub gyro_rate_max_deg_s: Option<f64>,
    /// How much a pose's attitude may wobble within a window, RMS deg (> 0): a hand's
    /// tremor leaves the gravity direction usable while the gyro shakes. Default 0.1.
    pub wobble_deg: f64,
    /// The largest gyro bias a rest may read on an axis, deg/s (> 0): quiet parts that
    /// turn faster are a constant rotation (a drill string at 120 rpm is quiet, and not
    /// at rest). Default 25 (a hobby part's bias reaches 20).
    pub max_bias_deg_s: f64,
}

impl Default for StaticOptions {
    fn default() -> Self {
        Self {
            window_s: 0.5,
            min_duration_s: 0.5,
            threshold_sigmas: 5.0,
            edge_sigmas: 5.0,
            edge_guard_s: 0.1,
            accel_std_max_m_s2: None,
            gyro_std_max_deg_s: None,
            gyro_rate_max_deg_s: None,
            wobble_deg: 0.1,
            max_bias_deg_s: 25.0,
        }
    }
}

impl StaticOptions {
    /// Check every option is in its documented range.
    pub fn check(&self) -> Result<(), SessionError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        check_opt(
            pos(self.window_s),
            "StaticOptions::window_s",
            self.window_s,
            "a finite duration > 0 s",
        )?;
        check_opt(
            self.min_duration_s.is_finite() && self.min_duration_s >= 0.0,
            "StaticOptions::min_duration_s",
            self.min_duration_s,
            "a finite duration >= 0 s",
        )?;
        check_opt(
            pos(self.threshold_sigmas),
            "StaticOptions::threshold_sigmas",
            self.threshold_sigmas,
            "a finite number > 0",
        )?;
        check_opt(
            pos(self.edge_sigmas),
            "StaticOptions::edge_sigmas",
            self.edge_sigmas,
            "a finite number > 0",
        )?;
        check_opt(
            self.edge_guard_s.is_finite() && self.edge_guard_s >= 0.0,
            "StaticOptions::edge_guard_s",
            self.edge_guard_s,
            "a finite duration >= 0 s",
        )?;
        check_opt(
            pos(self.wobble_deg) && self.wobble_deg <= 10.0,
            "StaticOptions::wobble_deg",
            self.wobble_deg,
            "an angle > 0 and <= 10 deg",
        )?;
        check_opt(
            pos(self.max_bias_deg_s),
            "StaticOptions::max_bias_deg_s",
            self.max_bias_deg_s,
            "a finite rate > 0 deg/s",
        )?;
        let fixed = [
            (
                "StaticOptions::accel_std_max_m_s2",
                self.accel_std_max_m_s2,
                "m/s^2",
            ),
            (
                "StaticOptions::gyro_std_max_deg_s",
                self.gyro_std_max_deg_s,
                "deg/s",
            ),
            (
                "StaticOptions::gyro_rate_max_deg_s",
                self.gyro_rate_max_deg_s,
                "deg/s",
            ),
        ];
        for (name, v, unit) in fixed {
            if let Some(v) = v {
                check_opt(pos(v), name, v, &format!("a finite threshold > 0 {unit}"))?;
            }
        }
        Ok(())
    }
}

/// The noise floor the log measured of itself (median over its quiet windows).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NoiseFloor {
    /// Accelerometer noise std per axis, m/s².
    pub accel_std_m_s2: [f64; 3],
    /// Gyro noise std per axis, deg/s.
    pub gyro_std_deg_s: [f64; 3],
    /// Rough gyro bias per axis (median window mean at rest), deg/s.
    pub gyro_bias_deg_s: [f64; 3],
    /// Spread of the windowed accelerometer std at rest, m/s².
    pub accel_std_spread_m_s2: [f64; 3],
    /// Spread of the windowed gyro std at rest, deg/s.
    pub gyro_std_spread_deg_s: [f64; 3],
    /// Spread of the windowed gyro mean at rest about the rough bias, deg/s.
    pub gyro_mean_spread_deg_s: [f64; 3],
    /// Quiet blocks the floor was measured from.
    pub quiet_windows: usize,
    /// Blocks of `W` samples in the log.
    pub windows: usize,
}

/// The thresholds a window had to meet to be static (per axis).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Thresholds {
    /// Largest accelerometer window std, m/s².
    pub accel_std_m_s2: [f64; 3],
    /// Largest gyro window std, deg/s.
    pub gyro_std_deg_s: [f64; 3],
    /// Largest |window mean rate - rough bias|, deg/s.
    pub gyro_rate_deg_s: [f64; 3],
    /// Largest RMS wobble of the attitude the gyro integrates over a window, deg.
    pub wobble_deg: f64,
    /// `k`, the sigmas above the floor the thresholds sit at.
    pub k: f64,
    /// Which of (accel std, gyro std, gyro rate) came from the options, not the floor.
    pub fixed: [bool; 3],
}

/// One detected pose: samples `[start, end)` at rest, with their statistics.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StaticInterval {
    /// First sample index.
    pub start: usize,
    /// One past the last sample index (`end > start`).
    pub end: usize,
    /// Time of the first sample, s.
    pub t_start: f64,
    /// Time of the last sample (`end - 1`), s.
    pub t_end: f64,
    /// Mean specific force, m/s².
    pub mean_accel: [f64; 3],
    /// Mean gyro rate, rad/s.
    pub mean_gyro: [f64; 3],
    /// Sample std of the accelerometer per axis, m/s².
    pub accel_std: [f64; 3],
    /// Sample std of the gyro per axis, rad/s.
    pub gyro_std: [f64; 3],
    /// Standard error of the mean specific force per axis by batch means, m/s² (at
    /// least `accel_std / √samples`: a hand's sway makes neighbouring samples agree).
    pub accel_se: [f64; 3],
    /// Number of samples, `end - start`.
    pub samples: usize,
}

impl StaticInterval {
    /// The statistics of samples `[start, end)` of `log` (range checked, >= 2 samples).
    pub fn from_range(log: &ImuLog, start: usize, end: usize) -> Result<Self, SessionError> {
        check_range(log, start, end)?;
        let (mean, std) = Ch(log).range_stats(start..end);
        Ok(StaticInterval {
            start,
            end,
            t_start: log.t[start],
            t_end: log.t[end - 1],
            mean_accel: [mean[0], mean[1], mean[2]],
            mean_gyro: [mean[3], mean[4], mean[5]],
            accel_std: [std[0], std[1], std[2]],
            gyro_std: [std[3], std[4], std[5]],
            accel_se: crate::stats::batch_means_se(&log.accel[start..end]),
            samples: end - start,
        })
    }

    /// Duration from first to last sample, s.
    pub fn duration(&self) -> f64 {
        self.t_end - self.t_start
    }
}

/// What [`detect_statics`] found and the thresholds and noise floor it used.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StaticReport {
    /// The static intervals, in time order, disjoint.
    pub intervals: Vec<StaticInterval>,
    /// The thresholds used.
    pub thresholds: Thresholds,
    /// The measured noise floor.
    pub floor: NoiseFloor,
    /// Window length, samples.
    pub window_samples: usize,
    /// Shortest interval kept, samples.
    pub min_samples: usize,
    /// Fraction of the log's samples inside an interval (0..=1).
    pub static_fraction: f64,
    /// One-line warnings, with times.
    pub warnings: Vec<String>,
}

/// Internal limits in SI units, per channel (accel x,y,z then gyro x,y,z).
struct Limits {
    /// Window std limits; the gyro's only when fixed by the options (else infinite: the
    /// wobble test replaces them).
    std: [f64; 6],
    rate: [f64; 3],
    bias: [f64; 3],
    noise: [f64; 6],
    /// The rest's window-mean rate threshold without the wobble allowance (`k σ_m`),
    /// rad/s: what an edge sample may show of the bias's scatter.
    rate_noise: [f64; 3],
    /// Largest RMS attitude wobble of a window, rad.
    wobble: f64,
}

impl StaticReport {
    fn limits(&self) -> Limits {
        let (th, fl) = (&self.thresholds, &self.floor);
        let mut l = Limits {
            std: [f64::INFINITY; 6],
            rate: [0.0; 3],
            bias: [0.0; 3],
            noise: [0.0; 6],
            rate_noise: [0.0; 3],
            wobble: th.wobble_deg * DEG,
        };
        for c in 0..3 {
            l.std[c] = th.accel_std_m_s2[c];
            if th.fixed[1] {
                l.std[c + 3] = th.gyro_std_deg_s[c] * DEG;
            }
            l.rate[c] = th.gyro_rate_deg_s[c] * DEG;
            l.bias[c] = fl.gyro_bias_deg_s[c] * DEG;
            l.noise[c] = fl.accel_std_m_s2[c];
            l.noise[c + 3] = fl.gyro_std_deg_s[c] * DEG;
            l.rate_noise[c] = (th.k * fl.gyro_mean_spread_deg_s[c] * DEG).min(l.rate[c]);
        }
        l
    }

    /// True if samples `range` are static under this report's thresholds: every
    /// accelerometer axis' std within its threshold, the gyro mean within the rate
    /// threshold of the rough bias, and the attitude the gyro integrates (less the bias)
    /// wobbling within the wobble threshold (one pass over the range; at least 2
    /// samples).
    pub fn is_static(
        &self,
        log: &ImuLog,
        range: std::ops::Range<usize>,
    ) -> Result<bool, SessionError> {
        check_range(log, range.start, range.end)?;
        let l = self.limits();
        let x = Ch(log);
        let mut phi = [0.0; 3];
        let rows: Vec<[f64; 9]> = range
            .clone()
            .map(|k| {
                let r = x.row(k, &phi);
                x.advance(k, &l.bias, &mut phi);
                r
            })
            .collect();
        let (mean, std) = stats9(rows.len(), |i| rows[i]);
        Ok(window_is_static(&mean, &std, &l))
    }
}

/// The window test of the module docs on a window's means and stds of the nine
/// channels (accelerometer, gyro, integrated attitude).
fn window_is_static(mean: &[f64; 9], std: &[f64; 9], l: &Limits) -> bool {
    let wobble = (std[6] * std[6] + std[7] * std[7] + std[8] * std[8]).sqrt();
    (0..6).all(|c| std[c] <= l.std[c])
        && (0..3).all(|c| (mean[c + 3] - l.bias[c]).abs() <= l.rate[c])
        && wobble <= l.wobble
}

fn check_range(log: &ImuLog, start: usize, end: usize) -> Result<(), SessionError> {
    check_log(log, 2)?;
    if start >= end || end > log.len() || end - start < 2 {
        return Err(SessionError::RangeOutOfLog {
            log: log.name(),
            start,
            end,
            len: log.len(),
        });
    }
    Ok(())
}

/// The six channels of a log, read in place (no copy of the samples).
#[derive(Clone, Copy)]
struct Ch<'a>(&'a ImuLog);

impl Ch<'_> {
    /// Sample `k` as (accel m/s², gyro rad/s).
    #[inline]
    fn at(&self, k: usize) -> [f64; 6] {
        let (f, w) = (self.0.accel[k], self.0.gyro[k]);
        [f[0], f[1], f[2], w[0], w[1], w[2]]
    }

    /// Sample `k` with the integrated attitude `phi` (rad) at it: nine channels.
    #[inline]
    fn row(&self, k: usize, phi: &[f64; 3]) -> [f64; 9] {
        let a = self.at(k);
        [a[0], a[1], a[2], a[3], a[4], a[5], phi[0], phi[1], phi[2]]
    }

    /// Advance the integrated attitude over sample `k`'s step: `φ += (ω_k - b) dt_k`
    /// (the regular step at the last sample).
    #[inline]
    fn advance(&self, k: usize, bias: &[f64; 3], phi: &mut [f64; 3]) {
        let dt = self.0.dt(k);
        let w = self.0.gyro[k];
        for c in 0..3 {
            phi[c] += (w[c] - bias[c]) * dt;
        }
    }

    fn len(&self) -> usize {
        self.0.len()
    }

    /// Mean and sample std (two-pass) of each channel over samples `range` (>= 2).
    fn range_stats(&self, range: std::ops::Range<usize>) -> ([f64; 6], [f64; 6]) {
        range_stats_by(range.len(), |i| self.at(range.start + i))
    }
}

/// Mean and sample std (two-pass) of each channel of the `n_rows` rows `row(0..n_rows)`.
pub(super) fn range_stats_by(
    n_rows: usize,
    row: impl Fn(usize) -> [f64; 6],
) -> ([f64; 6], [f64; 6]) {
    stats_n(n_rows, row)
}

/// [`range_stats_by`] on nine channels.
fn stats9(n_rows: usize, row: impl Fn(usize) -> [f64; 9]) -> ([f64; 9], [f64; 9]) {
    stats_n(n_rows, row)
}

/// Mean and sample std (two-pass) of each of `N` channels of `n_rows` rows.
fn stats_n<const N: usize>(n_rows: usize, row: impl Fn(usize) -> [f64; N]) -> ([f64; N], [f64; N]) {
    let n = n_rows.max(1) as f64;
    let mut mean = [0.0; N];
    for k in 0..n_rows {
        let r = row(k);
        for c in 0..N {
            mean[c] += r[c];
        }
    }
    mean.iter_mut().for_each(|m| *m /= n);
    let mut var = [0.0; N];
    for k in 0..n_rows {
        let r = row(k);
        for c in 0..N {
            var[c] += (r[c] - mean[c]).powi(2);
        }
    }
    let std = var.map(|v| (v / (n - 1.0).max(1.0)).sqrt());
    (mean, std)
}

/// Quantisation noise `LSB/√12` of each channel (LSB: smallest non-zero step).
fn quantisation_noise(x: Ch) -> [f64; 6] {
    let mut lsb = [f64::INFINITY; 6];
    for k in 1..x.len() {
        lower_lsb(&mut lsb, &x.at(k - 1), &x.at(k));
    }
    lsb_noise(lsb)
}

/// Lower each channel's smallest non-zero step `lsb` by the step from `a` to `b`.
pub(super) fn lower_lsb(lsb: &mut [f64; 6], a: &[f64; 6], b: &[f64; 6]) {
    for c in 0..6 {
        let d = (b[c] - a[c]).abs();
        if d > 0.0 && d < lsb[c] {
            lsb[c] = d;
        }
    }
}

/// The quantisation noise `LSB/√12` of each channel (0 where no step was seen).
pub(super) fn lsb_noise(lsb: [f64; 6]) -> [f64; 6] {
    lsb.map(|l| if l.is_finite() { l / 12f64.sqrt() } else { 0.0 })
}

/// The window of `opts` at `rate` Hz, samples: `round(window_s · rate)`, at least 5 (a
/// low-rate log's window is five samples).
pub fn window_samples(opts: &StaticOptions, rate: f64) -> usize {
    let w = (opts.window_s * rate).round();
    if w.is_finite() && w >= 5.0 {
        w.min(1e9) as usize
    } else {
        5
    }
}

/// Detect the static intervals of `log` (see the module docs for the tests and thresholds).
pub fn detect_statics(log: &ImuLog, opts: &StaticOptions) -> Result<StaticReport, SessionError> {
    opts.check()?;
    check_log(log, 2)?;
    let n = log.len();
    let rate = log.rate_hz();
    let w = window_samples(opts, rate);
    if w > n / MIN_QUIET_BLOCKS {
        return Err(SessionError::NoStatics {
            log: log.name(),
            reason: format!(
                "{n} samples ({:.1} s): too short to measure the log's noise in {MIN_QUIET_BLOCKS} \
                 windows of {w} samples ({:.2} s)",
                log.duration(),
                w as f64 / rate
            ),
        });
    }
    let x = Ch(log);
    let (floor, noise) = noise_floor(&log.name(), &blocks(x, w), quantisation_noise(x), w, opts)?;
    let thresholds = thresholds(&floor, opts, w as f64 / rate, log.dt(0).max(1e-9));
    let mut report = StaticReport {
        intervals: Vec::new(),
        thresholds,
        floor,
        window_samples: w,
        min_samples: (opts.min_duration_s * rate).ceil().max(2.0) as usize,
        static_fraction: 0.0,
        warnings: Vec::new(),
    };
    let mut limits = report.limits();
    limits.noise = noise;
    let cover = static_cover(x, w, &limits);
    let guard = (opts.edge_guard_s * rate).round() as usize;
    let mut short = 0;
    for (s, e) in runs(&cover) {
        let (mut s, mut e) = trim(x, s, e, w, &limits, opts.edge_sigmas);
        if s > 0 {
            s = s.saturating_add(guard);
        }
        if e < n {
            e = e.saturating_sub(guard);
        }
        if !(e > s && e - s >= report.min_samples) {
            short += 1;
            continue;
        }
        report
            .intervals
            .push(StaticInterval::from_range(log, s, e)?);
    }
    let inside: usize = report.intervals.iter().map(|i| i.samples).sum();
    report.static_fraction = inside as f64 / n as f64;
    if short > 0 {
        report.warnings.push(format!(
            "{short} static stretch(es) shorter than {:.2} s after trimming were not kept",
            opts.min_duration_s
        ));
    }
    for (c, b) in report.floor.gyro_bias_deg_s.iter().enumerate() {
        if b.abs() > PLAUSIBLE_BIAS_DEG_S {
            report.warnings.push(format!(
                "the gyro reads {b:.2} deg/s on axis {} at rest, a large bias (hobby-grade \
                 parts reach 20 deg/s; more than {PLAUSIBLE_BIAS_DEG_S} deg/s is rare): if the \
                 tool was turning steadily there, give fixed thresholds",
                ["x", "y", "z"][c]
            ));
        }
    }
    if report.intervals.is_empty() {
        report.warnings.push(format!(
            "no static interval of at least {:.2} s found in {:.1} s of log",
            opts.min_duration_s,
            log.duration()
        ));
    }
    Ok(report)
}

/// Block statistics of `x` for blocks of `w` samples.
fn blocks(x: Ch, w: usize) -> Vec<([f64; 6], [f64; 6])> {
    (0..x.len() / w)
        .map(|b| x.range_stats(b * w..(b + 1) * w))
        .collect()
}

/// The width of a rest cluster of window mean rates, rad/s (1 deg/s): window means at
/// rest scatter by their noise and the bias's drift, far less; a turn meant to move the
/// tool is far more.
const REST_CLUSTER_RAD_S: f64 = 0.017453292519943295;

/// Of the quiet blocks `quiet`, those at rest: the densest cluster of mean rates
/// ([`REST_CLUSTER_RAD_S`] wide, on cells of that size with their neighbours) among the
/// blocks whose every axis' rate a gyro bias can explain (at most `max_bias`). Rest means
/// no rotation: a quiet gyro at 720 deg/s is a constant rotation. `Err` with the rate
/// the quiet blocks turn at when none is plausible.
fn rest_cluster(
    name: &str,
    blk: &[([f64; 6], [f64; 6])],
    quiet: &[usize],
    max_bias: f64,
) -> Result<Vec<usize>, SessionError> {
    let plausible: Vec<usize> = quiet
        .iter()
        .copied()
        .filter(|&i| (3..6).all(|c| blk[i].0[c].abs() <= max_bias))
        .collect();
    if plausible.is_empty() {
        return Err(constant_rotation(name, blk, max_bias));
    }
    let cell = |i: usize| -> [i64; 3] {
        core::array::from_fn(|c| (blk[i].0[c + 3] / REST_CLUSTER_RAD_S).floor() as i64)
    };
    let mut counts: std::collections::HashMap<[i64; 3], usize> = Default::default();
    for &i in &plausible {
        *counts.entry(cell(i)).or_default() += 1;
    }
    let around = |c: &[i64; 3]| -> usize {
        let mut n = 0;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    n += counts
                        .get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                        .copied()
                        .unwrap_or(0);
                }
            }
        }
        n
    };
    // the densest cell (with its neighbours); ties to the slowest
    let best = plausible
        .iter()
        .map(|&i| {
            let c = cell(i);
            let r = &blk[i].0;
            (around(&c), -(r[3] * r[3] + r[4] * r[4] + r[5] * r[5]), c)
        })
        .max_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)))
        .map(|t| t.2)
        .unwrap_or([0; 3]);
    Ok(plausible
        .into_iter()
        .filter(|&i| {
            let c = cell(i);
            (0..3).all(|a| (c[a] - best[a]).abs() <= 1)
        })
        .collect())
}

/// The error of a log whose blocks all turn faster than any bias: the median rate they
/// turn at, in words.
fn constant_rotation(name: &str, blk: &[([f64; 6], [f64; 6])], max_bias: f64) -> SessionError {
    let mut m: Vec<f64> = blk
        .iter()
        .map(|b| (b.0[3] * b.0[3] + b.0[4] * b.0[4] + b.0[5] * b.0[5]).sqrt())
        .collect();
    let rate = if m.is_empty() {
        0.0
    } else {
        super::util::median_mut(&mut m)
    };
    SessionError::NoStatics {
        log: name.to_string(),
        reason: format!(
            "it turns at {:.1} deg/s (median), more than any gyro bias ({:.0} deg/s on an \
             axis at most) wherever it is quiet: a constant rotation, not rest",
            rate / DEG,
            max_bias / DEG
        ),
    }
}

/// Measure the noise floor from the quiet blocks at rest (module docs); also the noise
/// std per channel in SI (accel m/s², gyro rad/s) with the quantisation and numerical
/// floors.
pub(super) fn noise_floor(
    name: &str,
    blk: &[([f64; 6], [f64; 6])],
    qn: [f64; 6],
    w: usize,
    opts: &StaticOptions,
) -> Result<(NoiseFloor, [f64; 6]), SessionError> {
    let k = opts.threshold_sigmas;
    let max_bias = opts.max_bias_deg_s * DEG;
    // rest is where a bias can explain the rate: the quantile comes from those blocks
    // (a drill string turning most of the log, or a gyro clipped flat, would set it)
    let plausible: Vec<usize> = (0..blk.len())
        .filter(|&i| (3..6).all(|c| blk[i].0[c].abs() <= max_bias))
        .collect();
    if plausible.is_empty() {
        return Err(constant_rotation(name, blk, max_bias));
    }
    let mut q = [0.0; 6];
    for (c, qc) in q.iter_mut().enumerate() {
        let mut s: Vec<f64> = plausible.iter().map(|&i| blk[i].1[c]).collect();
        *qc = quantile_mut(&mut s, QUIET_QUANTILE)
            .max(qn[c])
            .max(MIN_NOISE);
    }
    let quiet: Vec<usize> = plausible
        .into_iter()
        .filter(|&i| (0..6).all(|c| blk[i].1[c] <= 2.0 * q[c]))
        .collect();
    let mut quiet = rest_cluster(name, blk, &quiet, max_bias)?;
    if quiet.len() >= MIN_QUIET_BLOCKS {
        // the floor of the rest alone: where rotation blocks set the quantile (a drill
        // string turning most of the log), the rest's own stds are lower
        let mut q2 = [0.0; 6];
        for (c, qc) in q2.iter_mut().enumerate() {
            let mut s: Vec<f64> = quiet.iter().map(|&i| blk[i].1[c]).collect();
            *qc = super::util::median_mut(&mut s).max(qn[c]).max(MIN_NOISE);
        }
        quiet.retain(|&i| (0..6).all(|c| blk[i].1[c] <= 2.0 * q2[c]));
    }
    let col = |idx: &[usize], c: usize, mean: bool| -> Vec<f64> {
        idx.iter()
            .map(|&i| if mean { blk[i].0[c] } else { blk[i].1[c] })
            .collect()
    };
    let mut bias = [0.0; 3];
    let mut mean_spread = [0.0; 3];
    for pass in 0..2 {
        if quiet.len() < MIN_QUIET_BLOCKS {
            return Err(SessionError::NoStatics {
                log: name.to_string(),
                reason: format!(
                    "only {} quiet window(s) of {w} samples at rest (at least {MIN_QUIET_BLOCKS} \
                     needed; about 10 % of the log must be at rest); give fixed thresholds or \
                     check the log",
                    quiet.len()
                ),
            });
        }
        for c in 0..3 {
            let m = col(&quiet, c + 3, true);
            let floor = median(&col(&quiet, c + 3, false))
                .max(qn[c + 3])
                .max(MIN_NOISE);
            bias[c] = median(&m);
            mean_spread[c] = mad(&m, bias[c]).max(floor / (w as f64).sqrt());
        }
        if pass == 0 {
            quiet.retain(|&i| {
                (0..3).all(|c| (blk[i].0[c + 3] - bias[c]).abs() <= k * mean_spread[c])
            });
        }
    }
    let mut noise = [0.0; 6];
    let mut spread = [0.0; 6];
    for c in 0..6 {
        let s = col(&quiet, c, false);
        noise[c] = median(&s).max(qn[c]).max(MIN_NOISE);
        spread[c] = mad(&s, median(&s)).max(noise[c] / (2.0 * (w as f64 - 1.0)).sqrt());
    }
    let floor = NoiseFloor {
        accel_std_m_s2: [noise[0], noise[1], noise[2]],
        gyro_std_deg_s: [noise[3] / DEG, noise[4] / DEG, noise[5] / DEG],
        gyro_bias_deg_s: bias.map(|b| b / DEG),
        accel_std_spread_m_s2: [spread[0], spread[1], spread[2]],
        gyro_std_spread_deg_s: [spread[3] / DEG, spread[4] / DEG, spread[5] / DEG],
        gyro_mean_spread_deg_s: mean_spread.map(|m| m / DEG),
        quiet_windows: quiet.len(),
        windows: blk.len(),
    };
    Ok((floor, noise))
}

/// θ, ρ and the wobble limit from the floor (or the options' fixed values), for windows
/// of `window_s` seconds of samples `dt` apart.
///
/// The wobble limit is the larger of `wobble_deg` and `k` times the RMS wobble the
/// gyro's noise alone integrates to over a window (a random walk of `W` steps of
/// `σ_ω dt` wobbles by `σ_ω dt √(W/6)` per axis). A wobble of RMS `δ` turns gravity by
/// `g δ` (added to θ of the accelerometer in quadrature) and a window's mean rate by up
/// to `2√2 δ / W` (added to ρ).
pub(super) fn thresholds(
    f: &NoiseFloor,
    opts: &StaticOptions,
    window_s: f64,
    dt: f64,
) -> Thresholds {
    let k = opts.threshold_sigmas;
    let w = (window_s / dt).max(2.0);
    let sg = f.gyro_std_deg_s.iter().map(|v| v * v).sum::<f64>().sqrt();
    let wobble = opts.wobble_deg.max(k * sg * dt * (w / 6.0).sqrt());
    let tilt = crate::imu::G0 * wobble * DEG;
    let adapt = |floor: [f64; 3], spread: [f64; 3]| [0, 1, 2].map(|c| floor[c] + k * spread[c]);
    let sway = 2.0 * std::f64::consts::SQRT_2 * wobble / window_s;
    Thresholds {
        accel_std_m_s2: opts.accel_std_max_m_s2.map_or_else(
            || adapt(f.accel_std_m_s2, f.accel_std_spread_m_s2).map(|v| v.hypot(tilt)),
            |v| [v; 3],
        ),
        gyro_std_deg_s: opts.gyro_std_max_deg_s.map_or_else(
            || adapt(f.gyro_std_deg_s, f.gyro_std_spread_deg_s),
            |v| [v; 3],
        ),
        gyro_rate_deg_s: opts.gyro_rate_max_deg_s.map_or_else(
            || f.gyro_mean_spread_deg_s.map(|s| (k * s).hypot(sway)),
            |v| [v; 3],
        ),
        wobble_deg: wobble,
        k,
        fixed: [
            opts.accel_std_max_m_s2.is_some(),
            opts.gyro_std_max_deg_s.is_some(),
            opts.gyro_rate_max_deg_s.is_some(),
        ],
    }
}

/// Which samples some static window covers. Moving sums over nine channels (the
/// accelerometer, the gyro and the attitude it integrates less the rough bias) are
/// restarted every `w` windows about a fresh reference, so their rounding error stays at
/// the level of `w` samples.
fn static_cover(x: Ch, w: usize, l: &Limits) -> Vec<bool> {
    let n = x.len();
    let nw = n + 1 - w;
    let mut delta = vec![0i32; n + 1];
    // the attitude at every sample, kept for the window's trailing edge
    let mut phi_at = vec![[0.0f64; 3]; n];
    let mut phi = [0.0; 3];
    for (k, p) in phi_at.iter_mut().enumerate() {
        *p = phi;
        x.advance(k, &l.bias, &mut phi);
    }
    let row = |k: usize| x.row(k, &phi_at[k]);
    let (mut s1, mut s2, mut rf) = ([0.0; 9], [0.0; 9], [0.0; 9]);
    let inv = 1.0 / w as f64;
    for j in 0..nw {
        if j % w == 0 {
            rf = row(j);
            s1 = [0.0; 9];
            s2 = [0.0; 9];
            for r in (j..j + w).map(row) {
                for c in 0..9 {
                    let d = r[c] - rf[c];
                    s1[c] += d;
                    s2[c] += d * d;
                }
            }
        } else {
            let (old, new) = (row(j - 1), row(j + w - 1));
            for c in 0..9 {
                let (a, b) = (old[c] - rf[c], new[c] - rf[c]);
                s1[c] += b - a;
                s2[c] += b * b - a * a;
            }
        }
        let mut mean = [0.0; 9];
        let mut std = [0.0; 9];
        for c in 0..9 {
            let m = s1[c] * inv;
            mean[c] = m + rf[c];
            std[c] = ((s2[c] - s1[c] * m).max(0.0) / (w as f64 - 1.0)).sqrt();
        }
        if window_is_static(&mean, &std, l) {
            delta[j] += 1;
            delta[j + w] -= 1;
        }
    }
    let mut acc = 0i32;
    (0..n)
        .map(|k| {
            acc += delta[k];
            acc > 0
        })
        .collect()
}

/// Maximal runs `[s, e)` of `true`.
fn runs(cover: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (k, &c) in cover.iter().chain(std::iter::once(&false)).enumerate() {
        match (c, start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                out.push((s, k));
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// Trim transition samples off both ends of the run `[s, e)` (module docs): a sample at
/// an edge is transition when an accelerometer axis leaves the run's median by more than
/// `edge` noise stds, or a gyro axis leaves the bias by more than `edge` times the larger
/// of its noise and the run's own robust scatter (a hand's tremor) plus ρ.
fn trim(x: Ch, s: usize, e: usize, w: usize, l: &Limits, edge: f64) -> (usize, usize) {
    let mut med = [0.0; 3];
    let mut shake = [0.0; 3];
    for c in 0..3 {
        med[c] = median(&(s..e).map(|k| x.at(k)[c]).collect::<Vec<_>>());
        let g: Vec<f64> = (s..e).map(|k| x.at(k)[c + 3]).collect();
        shake[c] = 1.4826 * mad(&g, median(&g));
    }
    let bad = |k: usize| {
        let r = x.at(k);
        (0..3).any(|c| {
            (r[c] - med[c]).abs() > edge * l.noise[c]
                || (r[c + 3] - l.bias[c]).abs()
                    > edge * l.noise[c + 3].max(shake[c]) + l.rate_noise[c]
        })
    };
    let depth = w.min((e - s) / 2);
    let s2 = (s..s + depth).rev().find(|&k| bad(k)).map_or(s, |k| k + 1);
    let e2 = (e - depth..e).find(|&k| bad(k)).unwrap_or(e);
    (s2, e2.max(s2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::sections::SectionKind;
    use crate::session::synth::{ferraris, simulate, SynthSpec};

    fn overlap(a: (usize, usize), b: (usize, usize)) -> usize {
        a.1.min(b.1).saturating_sub(a.0.max(b.0))
    }

    /// Every static section of sections.json is >= 90 % inside one detected interval and
    /// no detected interval touches a turn.
    #[test]
    fn ferraris_statics_match_sections_and_avoid_turns() {
        let (log, secs) = ferraris();
        let rep = detect_statics(&log, &StaticOptions::default()).unwrap();
        eprintln!("floor {:?}\nthresholds {:?}", rep.floor, rep.thresholds);
        for iv in &rep.intervals {
            eprintln!(
                "static [{}, {}) {:.2}-{:.2} s",
                iv.start, iv.end, iv.t_start, iv.t_end
            );
        }
        for s in &secs {
            let best = rep
                .intervals
                .iter()
                .map(|iv| overlap((iv.start, iv.end), (s.start, s.end)))
                .max()
                .unwrap_or(0);
            let frac = best as f64 / s.len() as f64;
            eprintln!(
                "section {} [{}, {}): best overlap {:.3}",
                s.name, s.start, s.end, frac
            );
            match s.kind() {
                SectionKind::Static => assert!(frac >= 0.9, "{}: only {frac:.3} covered", s.name),
                SectionKind::Rotation => {
                    assert_eq!(best, 0, "{} overlaps a static interval", s.name)
                }
            }
        }
        // the floor is the sensor's: gyro LSB 0.061 deg/s, noise about one LSB; accel ~0.015
        for c in 0..3 {
            assert!(
                (0.03..0.08).contains(&rep.floor.gyro_std_deg_s[c]),
                "{:?}",
                rep.floor
            );
            assert!(
                (0.008..0.025).contains(&rep.floor.accel_std_m_s2[c]),
                "{:?}",
                rep.floor
            );
        }
        assert!(
            (rep.floor.gyro_bias_deg_s[0] + 0.60).abs() < 0.02,
            "{:?}",
            rep.floor.gyro_bias_deg_s
        );
        // intervals are disjoint, ordered, long enough, with consistent statistics
        assert!(rep.intervals.windows(2).all(|w| w[0].end < w[1].start));
        assert!(rep
            .intervals
            .iter()
            .all(|iv| iv.samples >= rep.min_samples && iv.samples == iv.end - iv.start));
    }

    fn spec() -> SynthSpec {
        SynthSpec {
            poses: 30,
            vertical_turn_after: Some(12),
            ..Default::default()
        }
    }

    /// Synthetic imu_tk session: every rest found within 0.3 s at both ends, no motion
    /// (hand rotations with translation and tremor, a 5 deg/s turn about the vertical)
    /// called static, and the floor and bias measured close to the truth.
    #[test]
    fn synthetic_poses_found_and_vertical_turn_rejected() {
        // two sensors: the Ferraris-like one, and one 4x quieter accel and 3x noisier gyro
        for (seed, an, gn) in [(1, 0.015, 0.05), (2, 0.015, 0.05), (3, 0.004, 0.15)] {
            let sim = simulate(
                &SynthSpec {
                    accel_noise: an,
                    gyro_noise_deg_s: gn,
                    ..spec()
                },
                seed,
            );
            let rep = detect_statics(&sim.log, &StaticOptions::default()).unwrap();
            let t = &sim.log.t;
            let mut worst: f64 = 0.0;
            for &(s, e) in &sim.rests {
                let iv = rep
                    .intervals
                    .iter()
                    .find(|iv| overlap((iv.start, iv.end), (s, e)) > 0)
                    .unwrap_or_else(|| {
                        panic!("seed {seed}: rest {:.2}-{:.2} s not found", t[s], t[e - 1])
                    });
                let (ds, de) = ((iv.t_start - t[s]).abs(), (iv.t_end - t[e - 1]).abs());
                worst = worst.max(ds).max(de);
                assert!(
                    ds <= 0.3 && de <= 0.3,
                    "seed {seed}: rest {:.2}-{:.2} s found as {:.2}-{:.2} s",
                    t[s],
                    t[e - 1],
                    iv.t_start,
                    iv.t_end
                );
            }
            // a minimum-jerk move starts below the gyro's noise: its first 50 ms turn the
            // tool by about 1e-3 deg, which no detector can see and no pose suffers from
            for &(s, e) in &sim.motions {
                for iv in &rep.intervals {
                    assert!(
                        overlap((iv.start, iv.end), (s, e)) <= 5,
                        "seed {seed}: motion {:.2}-{:.2} s inside static {:.2}-{:.2} s",
                        t[s],
                        t[e - 1],
                        iv.t_start,
                        iv.t_end
                    );
                }
            }
            assert_eq!(rep.intervals.len(), sim.rests.len(), "seed {seed}");
            let f = &rep.floor;
            for c in 0..3 {
                assert!((f.accel_std_m_s2[c] / an - 1.0).abs() < 0.1, "{f:?}");
                assert!((f.gyro_std_deg_s[c] / gn - 1.0).abs() < 0.1, "{f:?}");
                assert!(
                    (f.gyro_bias_deg_s[c] - sim.gyro_bias[c] / DEG).abs() < 0.01,
                    "{f:?}"
                );
            }
            eprintln!(
                "seed {seed}: worst edge error {worst:.3} s; floor {f:?}; thresholds {:?}",
                rep.thresholds
            );
        }
    }

    #[test]
    fn is_static_helper_and_fixed_thresholds() {
        let sim = simulate(
            &SynthSpec {
                poses: 4,
                vertical_turn_after: Some(1),
                ..Default::default()
            },
            7,
        );
        let rep = detect_statics(&sim.log, &StaticOptions::default()).unwrap();
        let (s, e) = sim.rests[1];
        assert!(rep.is_static(&sim.log, s + 10..e - 10).unwrap());
        let (s, e) = sim.vertical_turn.unwrap();
        assert!(
            !rep.is_static(&sim.log, s + 30..e - 30).unwrap(),
            "constant turn about the vertical"
        );
        let (s, e) = sim.motions[0];
        assert!(!rep.is_static(&sim.log, s..e).unwrap());
        assert!(matches!(
            rep.is_static(&sim.log, 5..5),
            Err(SessionError::RangeOutOfLog { .. })
        ));
        assert!(matches!(
            rep.is_static(&sim.log, 0..sim.log.len() + 1),
            Err(SessionError::RangeOutOfLog { .. })
        ));
        // a fixed rate threshold above 5 deg/s and a wobble beyond the turn's let the
        // vertical turn through
        let loose = StaticOptions {
            gyro_rate_max_deg_s: Some(6.0),
            wobble_deg: 5.0,
            ..Default::default()
        };
        let rep2 = detect_statics(&sim.log, &loose).unwrap();
        assert_eq!(rep2.thresholds.gyro_rate_deg_s, [6.0; 3]);
        assert_eq!(rep2.thresholds.fixed, [false, false, true]);
        let (s, e) = sim.vertical_turn.unwrap();
        assert!(rep2
            .intervals
            .iter()
            .any(|iv| overlap((iv.start, iv.end), (s, e)) > 0));
    }

    #[test]
    fn bad_options_and_bad_logs_are_errors_not_panics() {
        for o in [
            StaticOptions {
                window_s: 0.0,
                ..Default::default()
            },
            StaticOptions {
                min_duration_s: f64::NAN,
                ..Default::default()
            },
            StaticOptions {
                threshold_sigmas: -1.0,
                ..Default::default()
            },
            StaticOptions {
                accel_std_max_m_s2: Some(0.0),
                ..Default::default()
            },
        ] {
            let e = o.check().unwrap_err();
            assert!(
                e.is_bad_input() && e.to_string().contains("StaticOptions::"),
                "{e}"
            );
        }
        let empty = ImuLog::default();
        assert!(detect_statics(&empty, &StaticOptions::default()).is_err());
        let mut short = simulate(
            &SynthSpec {
                poses: 0,
                init_s: 1.0,
                ..Default::default()
            },
            1,
        )
        .log;
        assert!(matches!(
            detect_statics(&short, &StaticOptions::default()),
            Err(SessionError::NoStatics { .. })
        ));
        // a window shorter than 5 samples is taken as 5 (a low-rate log's window)
        let tiny = StaticOptions {
            window_s: 0.02,
            ..Default::default()
        };
        assert_eq!(window_samples(&tiny, short.rate_hz()), 5);
        assert_eq!(window_samples(&tiny, 1.0), 5);
        assert_eq!(window_samples(&StaticOptions::default(), 100.0), 50);
        short.gyro.pop();
        let e = detect_statics(&short, &StaticOptions::default()).unwrap_err();
        assert!(e.to_string().contains("differ in length"), "{e}");
        // a log in constant motion has no quiet part to measure
        let mut spin = simulate(
            &SynthSpec {
                poses: 0,
                init_s: 20.0,
                ..Default::default()
            },
            1,
        )
        .log;
        for (k, g) in spin.gyro.iter_mut().enumerate() {
            g[2] += 1.0 + (k as f64 * 0.05).sin();
        }
        // (the adaptive floor cannot tell a slow constant rotation from rest with a large
        // bias: it says so)
        let r = detect_statics(&spin, &StaticOptions::default()).unwrap();
        assert!(
            r.warnings.iter().any(|w| w.contains("a large bias")),
            "{:?}",
            r.warnings
        );
        // a steady turn faster than any bias is a constant rotation, not rest
        for g in spin.gyro.iter_mut() {
            g[2] = 4.0 * std::f64::consts::PI + 1e-4 * g[0];
        }
        let e = detect_statics(&spin, &StaticOptions::default()).unwrap_err();
        assert!(
            matches!(e, SessionError::NoStatics { .. })
                && e.to_string().contains("constant rotation"),
            "{e}"
        );
    }
}

//! The real-world faults that would make eq. 5 fit nonsense, found in the log itself:
//!
//! - **time gaps** (dropped samples): a step over 1.5 times the median one; nothing
//!   measured the rotation in it;
//! - **gyro saturation**: a run of at least [`SATURATION_RUN`] consecutive samples
//!   holding an axis at exactly its largest or its smallest value (either rail, at any
//!   range), when that rail is far from the median of the samples off it (more than
//!   [`RAIL_NOISES`] times the axis' sample-to-sample noise: the extreme of a channel at
//!   rest is a few of its noises out), entered or left by a step of more than
//!   [`STEEP_NOISES`] noises and two and a half counts (a quantised slow peak steps onto
//!   its top by one count) and
//!   not one sample read twice (every axis repeated): a clipped rate under-reports the
//!   rotation;
//! - **a stuck channel**: any gyro or accelerometer axis holding exactly one value for at
//!   least [`STUCK_S`] (and [`STUCK_MIN_SAMPLES`] samples) where its noise elsewhere
//!   moves it every few samples, while another channel shows the tool moving (ranges over
//!   more than [`RAIL_NOISES`] times its noise): whatever it read there is not a
//!   measurement;
//! - **a disturbed alignment window**: the first second's accelerometer norm scattering by
//!   more than [`ALIGN_NORM_TOL`] of g (shocks, motion) or more than [`ALIGN_LEVEL_TOL`]
//!   from g (free fall; not less: an uncalibrated accelerometer at rest may be a tenth of
//!   g off): the initial attitude is then wrong, so the track starts at the first quiet
//!   second instead;
//! - **a rate too low for the rotation**: more than [`MAX_DEG_PER_SAMPLE`] per sample
//!   (warned: sampled rates then miss the coning between samples);
//! - **an accelerometer far from g**: more than half the epochs with a norm more than
//!   10 % from g (warned: the reference is mostly specific force, not gravity).
//!
//! Eq. 5 carries gravity from the start, so a fault corrupts everything after it. The
//! track therefore extends each gap or saturated run to the log's next static interval
//! (the rest of the motion it interrupts), drops every epoch whose window touches it, and
//! restarts the propagated gravity there at the accelerometer's gravity (a
//! [`super::Reset`]), so that the rest of the log still counts.

use crate::imu::{ImuLog, CHANNEL_NAMES, G0};
use crate::spelling::opt;

/// Consecutive samples at an axis' extreme value that make a saturated run: two (a
/// smooth peak holds its extreme for two samples only where the quantisation is coarse
/// against its curvature, and a transition lost to a false alarm costs less than one
/// carried through a clip).
pub const SATURATION_RUN: usize = 2;
/// A clipped run is entered or left by a step of this many sample-to-sample noises at
/// least.
pub const STEEP_NOISES: f64 = 3.0;
/// A rail is this many times the axis' sample-to-sample noise from its median at least.
pub const RAIL_NOISES: f64 = 20.0;
/// A channel held at one value this long is stuck, s.
pub const STUCK_S: f64 = 0.5;
/// A stuck run holds at least this many samples.
pub const STUCK_MIN_SAMPLES: usize = 25;
/// Relative accelerometer norm scatter that disturbs the alignment window.
pub const ALIGN_NORM_TOL: f64 = 0.05;
/// Relative accelerometer norm error that disturbs the alignment window (free fall; an
/// uncalibrated accelerometer at rest is off g by up to about a tenth: 0.11 g is seen on
/// hobby boards).
pub const ALIGN_LEVEL_TOL: f64 = 0.3;
/// Rotation per sample beyond which the rate is too low for the motion, deg.
pub const MAX_DEG_PER_SAMPLE: f64 = 10.0;

/// What the faults are, as sample ranges `[start, end)` of the log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// Samples `k` after which the step to `k + 1` is a gap, as `[k, k + 2)`.
    pub gaps: Vec<(usize, usize)>,
    /// Saturated runs.
    pub saturated: Vec<(usize, usize)>,
    /// Runs of a stuck channel.
    pub stuck: Vec<(usize, usize)>,
    /// The first quiet second, when the first second is not (the track starts there).
    pub quiet_start: Option<usize>,
    /// One line per fault, with its times.
    pub warnings: Vec<String>,
}

impl Faults {
    /// Every range the track must not carry gravity across, sorted, merged.
    pub fn regions(&self) -> Vec<(usize, usize)> {
        let mut r: Vec<(usize, usize)> = self
            .gaps
            .iter()
            .chain(&self.saturated)
            .chain(&self.stuck)
            .copied()
            .collect();
        r.sort_unstable();
        let mut out: Vec<(usize, usize)> = Vec::new();
        for (a, b) in r {
            match out.last_mut() {
                Some(last) if a <= last.1 => last.1 = last.1.max(b),
                _ => out.push((a, b)),
            }
        }
        out
    }
}

/// Find the faults of `log` (see the module docs).
pub fn detect(log: &ImuLog) -> Faults {
    let n = log.len();
    let mut f = Faults::default();
    if n < 3 {
        return f;
    }
    // the steps from the times as they are needed, the median too (no copy of them)
    let step = |k: usize| log.t[k + 1] - log.t[k];
    let med = crate::stats::upper_median(n - 1, step).unwrap_or(0.0);
    for k in 0..n - 1 {
        if step(k) > 1.5 * med {
            f.gaps.push((k, k + 2));
        }
    }
    if !f.gaps.is_empty() {
        let secs: f64 = f.gaps.iter().map(|(k, _)| step(*k) - med).sum();
        f.warnings.push(format!(
            "{} time gap(s) (steps over 1.5 x the median {:.4} s; {:.3} s without data in all, \
             first at t = {:.3} s): no gravity is carried across them",
            f.gaps.len(),
            med,
            secs,
            log.t[f.gaps[0].0]
        ));
    }
    saturation(log, &mut f);
    stuck(log, &mut f);
    quiet_start(log, &mut f);
    let worst = (0..n - 1)
        .map(|k| {
            // over a gap nothing was sampled: take the regular step there
            let w = log.gyro[k];
            (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt() * step(k).min(1.5 * med)
        })
        .enumerate()
        .fold((0, 0.0f64), |m, (k, v)| if v > m.1 { (k, v) } else { m });
    if worst.1.to_degrees() > MAX_DEG_PER_SAMPLE {
        f.warnings.push(format!(
            "the tool turns up to {:.1} deg per sample (t = {:.3} s): the sample rate is low \
             for this motion, and the rotation between samples is only approximated",
            worst.1.to_degrees(),
            log.t[worst.0]
        ));
    }
    let far = log
        .accel
        .iter()
        .filter(|a| ((a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() / G0 - 1.0).abs() > 0.1)
        .count();
    if far * 2 > n {
        f.warnings.push(format!(
            "the accelerometer norm is more than 10 % from g in {:.0} % of the samples: the \
             reference is mostly motion, not gravity (try {}, or a log with rests)",
            100.0 * far as f64 / n as f64,
            opt("static_only")
        ));
    }
    f
}

/// The smallest non-zero value of `steps` (|Δx| of a channel: its count when it is
/// quantised), 0 when every step is 0.
fn smallest_step(steps: impl Iterator<Item = f64>) -> f64 {
    let m = steps.filter(|&d| d > 0.0).fold(f64::INFINITY, f64::min);
    if m.is_finite() {
        m
    } else {
        0.0
    }
}

/// The robust sample-to-sample noise of series `x`, `1.4826 MAD(Δx) / √2` (never below
/// the smallest non-zero step over √12: a quantised channel at rest), and that smallest
/// step.
fn step_noise_and_count(x: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let d: Vec<f64> = x
        .clone()
        .zip(x.skip(1))
        .map(|(a, b)| (b - a).abs())
        .collect();
    let Some(mad) = crate::stats::upper_median(d.len(), |k| d[k]) else {
        return (0.0, 0.0);
    };
    let lsb = smallest_step(d.iter().copied());
    (
        (1.4826 * mad / std::f64::consts::SQRT_2).max(lsb / 12f64.sqrt()),
        lsb,
    )
}

/// [`step_noise_and_count`]'s noise.
fn step_noise(x: impl Iterator<Item = f64> + Clone) -> f64 {
    step_noise_and_count(x).0
}

/// Runs of samples holding a gyro axis at its largest or smallest value (module docs).
fn saturation(log: &ImuLog, f: &mut Faults) {
    let n = log.len();
    for c in 0..3 {
        let axis = || log.gyro.iter().map(|g| g[c]);
        let (lo, hi) = axis().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        // the noise, and the channel's count: a step of one or two counts is never steep
        let (noise, lsb) = step_noise_and_count(axis());
        let far = RAIL_NOISES * noise;
        let steep_step = (STEEP_NOISES * noise).max(2.5 * lsb);
        for rail in [lo, hi] {
            // the level of the samples off the rail (a clip may hold most of them)
            let off: Vec<f64> = axis().filter(|&v| v != rail).collect();
            let Some(med) = crate::stats::upper_median(off.len(), |k| off[k]) else {
                continue;
            };
            if (rail - med).abs() <= far {
                continue;
            }
            let mut k = 0;
            while k < n {
                if log.gyro[k][c] == rail {
                    let mut e = k;
                    while e < n && log.gyro[e][c] == rail {
                        e += 1;
                    }
                    // a clip cuts a signal that goes on beyond the rail: it enters or
                    // leaves the run steeply (a quantised slow peak steps by one count),
                    // and it is no duplicated sample (a host that read one sample twice
                    // repeats every axis)
                    let steep = |j: usize| (log.gyro[j][c] - rail).abs() > steep_step;
                    let entered = (k > 0 && steep(k - 1)) || (e < n && steep(e));
                    let duplicate = (k + 1..e).all(|j| log.gyro[j] == log.gyro[k]);
                    if e - k >= SATURATION_RUN && entered && !duplicate {
                        f.saturated.push((k.saturating_sub(1), (e + 1).min(n)));
                    }
                    k = e;
                } else {
                    k += 1;
                }
            }
        }
    }
    f.saturated.sort_unstable();
    f.saturated.dedup();
    if let Some(&(a, _)) = f.saturated.first() {
        let samples: usize = f.saturated.iter().map(|(a, b)| b - a).sum();
        f.warnings.push(format!(
            "the gyro saturates: {} run(s) held at an axis' extreme rate ({} samples, first at \
             t = {:.3} s): those samples and the gravity carried through them leave the fit",
            f.saturated.len(),
            samples,
            log.t[a]
        ));
    }
}

/// Runs of a channel held at one value (module docs).
fn stuck(log: &ImuLog, f: &mut Faults) {
    let n = log.len();
    let min = ((STUCK_S * log.rate_hz()).ceil() as usize).max(STUCK_MIN_SAMPLES);
    // runs `[a, b)` of channel `ch` ([`ImuLog::channel`]) holding one value
    let mut found: Vec<(usize, usize, usize)> = Vec::new();
    for ch in 0..CHANNEL_NAMES.len() {
        let mut k = 0;
        while k < n {
            let mut e = k + 1;
            while e < n && log.channel(ch, e) == log.channel(ch, k) {
                e += 1;
            }
            // a saturated run is reported as such
            let clipped = ch < 3 && f.saturated.iter().any(|&(a, b)| a <= k && e <= b);
            if e - k >= min && !clipped {
                found.push((k, e, ch));
            }
            k = e;
        }
    }
    if found.is_empty() {
        return;
    }
    // a channel is only stuck if it moves elsewhere (a quantised channel at rest does)
    found.retain(|&(a, b, ch)| {
        let outside = (0..a.saturating_sub(1))
            .chain(b..n - 1)
            .filter(|&k| log.channel(ch, k) != log.channel(ch, k + 1))
            .count();
        outside * 4 > n - (b - a)
    });
    // and only while the tool moves (another channel ranging far beyond its noise): a
    // channel quantised coarsely against its noise holds still at rest, and a channel
    // stuck at rest reads what it would have read anyway
    let noise: Vec<f64> = (0..CHANNEL_NAMES.len())
        .map(|ch| step_noise((0..n).map(|k| log.channel(ch, k))))
        .collect();
    found.retain(|&(a, b, ch)| {
        noise.iter().enumerate().any(|(other, &sd)| {
            other != ch && {
                let (lo, hi) = (a..b)
                    .map(|k| log.channel(other, k))
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                        (l.min(v), h.max(v))
                    });
                hi - lo > RAIL_NOISES * sd
            }
        })
    });
    found.sort_unstable_by_key(|&(a, b, ch)| (a, b, CHANNEL_NAMES[ch]));
    for &(a, b, ch) in &found {
        f.warnings.push(format!(
            "the {} channel holds one value for {:.2} s from t = {:.3} s: stuck, it \
             leaves the fit there",
            CHANNEL_NAMES[ch],
            log.t[b - 1] - log.t[a],
            log.t[a]
        ));
        f.stuck.push((a, b));
    }
}

/// Repair single-sample spikes of `log` in place: a gyro or accelerometer sample that
/// leaves both neighbours by more than [`SPIKE_NOISES`] times the channel's local
/// sample-to-sample scatter (over the [`SPIKE_CONTEXT`] samples about it, the spike left
/// out) while the two samples on each side agree with each other (within
/// [`SPIKE_SPREAD`] scatters and a tenth of the jump: a short impulse of real motion rises
/// and falls over several samples) becomes its neighbours' mean. Returns the samples
/// repaired, with a warning line.
pub fn repair_spikes(log: &mut ImuLog) -> (Vec<usize>, Option<String>) {
    let n = log.len();
    let mut fixed = Vec::new();
    if n < 2 * SPIKE_CONTEXT + 3 {
        return (fixed, None);
    }
    for ch in 0..CHANNEL_NAMES.len() {
        let x: Vec<f64> = (0..n).map(|k| log.channel(ch, k)).collect();
        let d: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        // the channel's quantisation step: a one-step blip is no spike
        let lsb = smallest_step(d.iter().copied());
        for k in 2..n - 2 {
            let (a, b) = (x[k] - x[k - 1], x[k + 1] - x[k]);
            let jump = a.abs().min(b.abs());
            // isolated: the two samples on each side agree with each other (a short
            // impulse of real motion rises and falls over several samples)
            let around = [x[k - 2], x[k - 1], x[k + 1], x[k + 2]];
            let (lo_v, hi_v) = around
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                    (l.min(v), h.max(v))
                });
            if a * b >= 0.0 || jump <= SPIKE_NOISES * lsb || hi_v - lo_v >= 0.1 * jump {
                continue;
            }
            let lo = k.saturating_sub(SPIKE_CONTEXT);
            let hi = (k + SPIKE_CONTEXT).min(n - 2);
            // the steps about k, without the two that touch it
            let local: Vec<f64> = (lo..=hi)
                .filter(|&j| j != k - 1 && j != k)
                .map(|j| d[j])
                .collect();
            if local.len() < 4 {
                continue;
            }
            let scale = crate::stats::upper_median(local.len(), |i| local[i])
                .unwrap_or(0.0)
                .max(lsb)
                .max(1e-12);
            if jump > SPIKE_NOISES * scale && hi_v - lo_v <= SPIKE_SPREAD * scale {
                *log.channel_mut(ch, k) = 0.5 * (x[k - 1] + x[k + 1]);
                fixed.push(k);
            }
        }
    }
    fixed.sort_unstable();
    fixed.dedup();
    let warning = fixed.first().map(|&k| {
        format!(
            "{} single-sample spike(s) (a sample leaving both neighbours by more than {} times \
             the channel's local scatter, first at t = {:.3} s) replaced by their neighbours' mean",
            fixed.len(),
            SPIKE_NOISES,
            log.t[k]
        )
    });
    (fixed, warning)
}

/// A spike leaves both neighbours by this many times the local scatter.
pub const SPIKE_NOISES: f64 = 30.0;
/// The two samples on each side of a spike agree within this many local scatters.
pub const SPIKE_SPREAD: f64 = 10.0;
/// Samples on each side that measure a spike's local scatter.
pub const SPIKE_CONTEXT: usize = 25;

/// The accelerometer norm's mean and scatter over `[a, b)`, relative to g.
fn norm_stats(log: &ImuLog, a: usize, b: usize) -> (f64, f64) {
    let norms: Vec<f64> = log.accel[a..b]
        .iter()
        .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() / G0)
        .collect();
    let m = norms.iter().sum::<f64>() / norms.len() as f64;
    let sd = (norms.iter().map(|x| (x - m).powi(2)).sum::<f64>() / norms.len() as f64).sqrt();
    (m, sd)
}

/// When the first second is disturbed, the first quiet second.
fn quiet_start(log: &ImuLog, f: &mut Faults) {
    let n = log.len();
    let w = ((log.rate_hz()).round() as usize).clamp(2, n);
    // judged by the norm's scatter (shocks, motion) and a coarse level (free fall): an
    // uncalibrated accelerometer's norm at rest may be a tenth of g off
    let quiet = |a: usize| {
        let (m, sd) = norm_stats(log, a, (a + w).min(n));
        (m - 1.0).abs() <= ALIGN_LEVEL_TOL && sd <= ALIGN_NORM_TOL
    };
    if quiet(0) {
        return;
    }
    let step = (w / 4).max(1);
    let found = (step..n.saturating_sub(w))
        .step_by(step)
        .find(|&a| quiet(a));
    match found {
        Some(a) => {
            f.quiet_start = Some(a);
            f.warnings.push(format!(
                "the first second is not at rest (the accelerometer norm scatters or is far \
                 from g: shocks or free fall): the alignment and the propagation start at the first quiet second, \
                 t = {:.3} s",
                log.t[a]
            ));
        }
        None => f.warnings.push(
            "no quiet second anywhere in the log (accelerometer norm never steady near g): the \
             initial attitude is uncertain"
                .into(),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random rate noise of about 1e-3 rad/s (a real channel is never exact).
    fn noise(k: usize, c: usize) -> f64 {
        (((k * 7919 + c * 104_729) % 1009) as f64 / 1009.0 - 0.5) * 2e-3
    }

    fn log(n: usize) -> ImuLog {
        ImuLog {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            gyro: (0..n)
                .map(|k| {
                    [
                        noise(k, 0),
                        noise(k, 1),
                        0.5 * (k as f64 * 0.01).sin() + noise(k, 2),
                    ]
                })
                .collect(),
            accel: vec![[0.0, 0.0, -G0]; n],
            ..Default::default()
        }
    }

    #[test]
    fn a_clean_log_has_no_fault() {
        let f = detect(&log(500));
        assert!(
            f.regions().is_empty() && f.quiet_start.is_none() && f.warnings.is_empty(),
            "{f:?}"
        );
    }

    #[test]
    fn an_uncalibrated_accelerometer_at_rest_is_no_disturbed_start() {
        // a hobby board's raw z channel 0.11 g off: |a| = 0.89 g, steady
        let mut l = log(500);
        l.accel.iter_mut().for_each(|a| a[2] = -0.89 * G0);
        let f = detect(&l);
        assert!(f.quiet_start.is_none(), "{:?}", f.warnings);
    }

    #[test]
    fn gaps_saturation_and_a_disturbed_start_are_found() {
        let mut l = log(600);
        // a gap after sample 200: 0.5 s missing
        for t in &mut l.t[201..] {
            *t += 0.5;
        }
        // 8 samples clipped at 100 deg/s about x (the log's extreme)
        let clip = 100f64.to_radians();
        for g in &mut l.gyro[300..308] {
            g[0] = clip;
        }
        l.gyro[299][0] = 0.9 * clip;
        // free fall in the first 0.5 s
        for a in &mut l.accel[..50] {
            *a = [0.0, 0.0, -0.2];
        }
        let f = detect(&l);
        assert_eq!(f.gaps, vec![(200, 202)]);
        assert_eq!(f.saturated, vec![(299, 309)]);
        assert!(
            f.quiet_start.is_some_and(|s| (50..=150).contains(&s)),
            "{:?}",
            f.quiet_start
        );
        assert_eq!(f.warnings.len(), 3, "{:?}", f.warnings);
        assert_eq!(f.regions(), vec![(200, 202), (299, 309)]);
        // a smooth peak of a noisy channel is not saturation
        let mut l = log(600);
        for (k, g) in l.gyro[280..320].iter_mut().enumerate() {
            g[0] += (std::f64::consts::PI * k as f64 / 40.0).sin();
        }
        assert!(detect(&l).saturated.is_empty());
        // nor a sample read twice at a sharp peak (every axis repeated)
        let mut l = log(600);
        for (k, g) in l.gyro[290..310].iter_mut().enumerate() {
            g[0] += 3.0 * (1.0 - (k as f64 - 10.0).abs() / 10.0);
        }
        l.gyro[301] = l.gyro[300];
        assert!(
            detect(&l).saturated.is_empty(),
            "{:?}",
            detect(&l).saturated
        );
        // nor a quantised slow peak that touches its top count more than once
        let mut l = log(600);
        for (k, g) in l.gyro.iter_mut().enumerate() {
            let slow = 0.2 * (std::f64::consts::PI * k as f64 / 600.0).sin();
            g[0] = (slow / 2e-3).round() * 2e-3;
        }
        assert!(
            detect(&l).saturated.is_empty(),
            "{:?}",
            detect(&l).saturated
        );
        // nor is a channel quantised coarsely at rest (its extremes are a few steps out)
        let mut l = log(600);
        for (k, g) in l.gyro.iter_mut().enumerate() {
            g[1] = (noise(k, 1) / 5e-4).round() * 5e-4;
        }
        assert!(detect(&l).regions().is_empty(), "{:?}", detect(&l));
    }

    #[test]
    fn both_rails_at_any_range_are_saturation() {
        // a 250 deg/s range hit both ways by a fast swing (the hobby board's turns)
        let mut l = log(1000);
        let clip = 250f64.to_radians();
        // rests with noise, and a swing each way that goes beyond the range
        for (k, g) in l.gyro.iter_mut().enumerate() {
            let swing = match k {
                300..400 => 8.0 * (std::f64::consts::PI * (k - 300) as f64 / 100.0).sin(),
                600..700 => -8.0 * (std::f64::consts::PI * (k - 600) as f64 / 100.0).sin(),
                _ => 0.0,
            };
            g[0] = (swing + noise(k, 0)).clamp(-clip, clip);
        }
        let f = detect(&l);
        let high = f
            .saturated
            .iter()
            .any(|&(a, b)| (a..b).any(|k| l.gyro[k][0] == clip));
        let low = f
            .saturated
            .iter()
            .any(|&(a, b)| (a..b).any(|k| l.gyro[k][0] == -clip));
        assert!(high && low, "{:?}", f.saturated);
        assert!(
            f.warnings.iter().any(|w| w.contains("saturates")),
            "{:?}",
            f.warnings
        );
    }

    #[test]
    fn a_stuck_channel_is_found_and_a_constant_one_is_not() {
        let mut l = log(600);
        for (k, a) in l.accel.iter_mut().enumerate() {
            a[0] = 0.01 * noise(k, 0) / 1e-3;
        }
        for a in &mut l.accel[200..300] {
            a[0] = 0.003;
        }
        // held at rest (the rate only noise there): it reads what it would have anyway
        for g in &mut l.gyro[150..350] {
            g[2] = 0.0;
        }
        assert!(detect(&l).stuck.is_empty());
        // held while the tool turns: stuck
        let mut l2 = log(600);
        l2.accel = l.accel.clone();
        let l = l2;
        let f = detect(&l);
        assert_eq!(f.stuck, vec![(200, 300)], "{:?}", f.warnings);
        assert!(
            f.warnings.iter().any(|w| w.contains("accelerometer x")),
            "{:?}",
            f.warnings
        );
        // the y and z accelerometer channels never move: constant, not stuck
        assert_eq!(f.stuck.len(), 1);
    }

    #[test]
    fn a_single_sample_spike_is_repaired_and_motion_is_not() {
        let mut l = log(600);
        l.gyro[250][1] = 20.0;
        let before = l.gyro.clone();
        let (fixed, warning) = repair_spikes(&mut l);
        assert_eq!(fixed, vec![250]);
        assert!(warning.is_some_and(|w| w.contains("spike")));
        let mean = 0.5 * (before[249][1] + before[251][1]);
        assert!((l.gyro[250][1] - mean).abs() < 1e-15);
        // every other sample as it was
        assert!((0..600)
            .filter(|&k| k != 250)
            .all(|k| l.gyro[k] == before[k]));
        // a step (a turn starting) is no spike
        let mut l = log(600);
        for g in &mut l.gyro[250..] {
            g[1] += 2.0;
        }
        assert!(repair_spikes(&mut l).0.is_empty());
    }
}

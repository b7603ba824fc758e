//! The real-world faults that would make eq. 5 fit nonsense, found in the log itself:
//!
//! - **time gaps** (dropped samples): a step over 1.5 times the median one; nothing
//!   measured the rotation in it;
//! - **gyro saturation**: a run of at least [`SATURATION_RUN`] consecutive samples
//!   holding an axis at exactly its extreme value, when that is a rate no MEMS gyro's
//!   range is below ([`MIN_SATURATION_DEG_S`]): a clipped rate under-reports the rotation;
//! - **a disturbed alignment window**: the first second's accelerometer norm more than
//!   [`ALIGN_NORM_TOL`] from g or its scatter above it (free fall, shocks): the initial
//!   attitude is then wrong, so the track starts at the first quiet second instead;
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

use crate::imu::{ImuLog, G0};

/// Consecutive samples at an axis' extreme value that make a saturated run.
pub const SATURATION_RUN: usize = 5;
/// The smallest extreme rate taken for saturation, deg/s (the smallest MEMS range is
/// 125 deg/s; below 50 deg/s an extreme held for a few samples is a slow peak).
pub const MIN_SATURATION_DEG_S: f64 = 50.0;
/// Relative accelerometer norm error and scatter that disturb the alignment window.
pub const ALIGN_NORM_TOL: f64 = 0.05;
/// Rotation per sample beyond which the rate is too low for the motion, deg.
pub const MAX_DEG_PER_SAMPLE: f64 = 10.0;

/// What the faults are, as sample ranges `[start, end)` of the log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// Samples `k` after which the step to `k + 1` is a gap, as `[k, k + 2)`.
    pub gaps: Vec<(usize, usize)>,
    /// Saturated runs.
    pub saturated: Vec<(usize, usize)>,
    /// The first quiet second, when the first second is not (the track starts there).
    pub quiet_start: Option<usize>,
    /// One line per fault, with its times.
    pub warnings: Vec<String>,
}

impl Faults {
    /// Every range the track must not carry gravity across, sorted, merged.
    pub fn regions(&self) -> Vec<(usize, usize)> {
        let mut r: Vec<(usize, usize)> = self.gaps.iter().chain(&self.saturated).copied().collect();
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
             reference is mostly motion, not gravity (try --static-only, or a log with rests)",
            100.0 * far as f64 / n as f64
        ));
    }
    f
}

/// Runs of samples holding an axis at its extreme value.
fn saturation(log: &ImuLog, f: &mut Faults) {
    let n = log.len();
    for c in 0..3 {
        let ext = log.gyro.iter().map(|g| g[c].abs()).fold(0.0f64, f64::max);
        if ext.to_degrees() < MIN_SATURATION_DEG_S {
            continue;
        }
        let mut k = 0;
        while k < n {
            if log.gyro[k][c].abs() == ext {
                let v = log.gyro[k][c];
                let mut e = k;
                while e < n && log.gyro[e][c] == v {
                    e += 1;
                }
                if e - k >= SATURATION_RUN {
                    f.saturated.push((k.saturating_sub(1), (e + 1).min(n)));
                }
                k = e;
            } else {
                k += 1;
            }
        }
    }
    f.saturated.sort_unstable();
    if let Some(&(a, _)) = f.saturated.first() {
        let samples: usize = f.saturated.iter().map(|(a, b)| b - a).sum();
        f.warnings.push(format!(
            "the gyro saturates: {} run(s) held at the axis' extreme rate ({} samples, first at \
             t = {:.3} s): those samples and the gravity carried through them leave the fit",
            f.saturated.len(),
            samples,
            log.t[a]
        ));
    }
}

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
    let quiet = |a: usize| {
        let (m, sd) = norm_stats(log, a, (a + w).min(n));
        (m - 1.0).abs() <= ALIGN_NORM_TOL && sd <= ALIGN_NORM_TOL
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
                "the first second is not at rest (accelerometer norm off g: free fall or \
                 shocks): the alignment and the propagation start at the first quiet second, \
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

    fn log(n: usize) -> ImuLog {
        ImuLog {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            gyro: (0..n)
                .map(|k| [0.0, 0.0, 0.5 * (k as f64 * 0.01).sin()])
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
        // a slow peak held for a few samples is not saturation
        let mut l = log(600);
        for g in &mut l.gyro[300..303] {
            g[0] = 1.0;
        }
        assert!(detect(&l).saturated.is_empty());
    }
}

//! When a gyro sample was taken: its interval convention and its lag behind the
//! accelerometer, and the re-timing that puts any log into the convention gyrocomp
//! propagates in (docs/design.md §2: sample k's rate acts over `[t_k, t_{k+1}]`).
//!
//! A sample of convention `c` with a group delay `d` (the gyro reports the motion `d`
//! late against the accelerometer) is the mean rate over
//! `[t_j − λ_j, t_j − λ_j + T_j]`, its **lag** `λ_j = s_c T + d` with `s_c` = 0
//! (leading), ½ (centred), 1 (trailing) and `T` the step; its centre is
//! `c_j = (t_j + t_{j+1}) / 2 − λ_j`. Re-timing gives step k (over `[t_k, t_{k+1}]`,
//! centre `m_k`) the rate the samples say at `m_k`: linear between the two samples whose
//! centres enclose it, held at the ends. On a uniform clock that is the rate at the
//! fractional index `k + λ / T`: trailing takes sample k + 1 exactly, centred the mean of
//! k and k + 1 (the trapezoid). The model `P (ω − b) − G a` is linear in ω, so re-timing
//! the raw rates before the model is re-timing the compensated ones.

use super::log::ImuLog;
use super::options::GyroTiming;
use serde::{Deserialize, Serialize};

impl GyroTiming {
    /// Where the sample sits in its step, in steps after the leading convention's
    /// (`s_c` of the module docs): 0, ½ or 1.
    pub fn lag_steps(self) -> f64 {
        match self {
            GyroTiming::Leading => 0.0,
            GyroTiming::Centred => 0.5,
            GyroTiming::Trailing => 1.0,
        }
    }

    /// The convention's name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            GyroTiming::Leading => "leading",
            GyroTiming::Centred => "centred",
            GyroTiming::Trailing => "trailing",
        }
    }

    /// What a sample of this convention is, in words.
    pub fn meaning(self) -> &'static str {
        match self {
            GyroTiming::Leading => "sample k is the mean rate over [t_k, t_k+1]",
            GyroTiming::Centred => "sample k is the rate at t_k (an instantaneous sample)",
            GyroTiming::Trailing => {
                "sample k is the mean rate over (t_k-1, t_k] (an integrating gyro)"
            }
        }
    }
}

/// When a log's gyro samples were taken: the convention and the group delay behind the
/// accelerometer. Invariant: `delay_s` finite.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct GyroLag {
    /// The sample's interval convention.
    pub convention: GyroTiming,
    /// The gyro's delay behind the accelerometer beyond the convention, s (negative: the
    /// accelerometer is the later one).
    pub delay_s: f64,
}

impl GyroLag {
    /// gyrocomp's own convention: leading, no delay (re-timing does nothing).
    pub const NONE: GyroLag = GyroLag {
        convention: GyroTiming::Leading,
        delay_s: 0.0,
    };

    /// The lag `λ = s_c T + d`, s, on a clock of step `period_s`.
    pub fn lag_s(&self, period_s: f64) -> f64 {
        self.convention.lag_steps() * period_s + self.delay_s
    }

    /// True when re-timing changes nothing.
    pub fn is_none(&self) -> bool {
        self.lag_s(1.0) == 0.0
    }
}

/// The median step of `t` (the upper median for an even count), s (`NaN` for fewer than
/// two samples).
pub fn median_step(t: &[f64]) -> f64 {
    let n = t.len().saturating_sub(1);
    crate::stats::upper_median(n, |k| t[k + 1] - t[k]).unwrap_or(f64::NAN)
}

/// Re-time the gyro of `log` from samples of lag `lag_s` (module docs) into gyrocomp's
/// convention aligned with the accelerometer: afterwards sample k is the mean rate over
/// `[t_k, t_{k+1}]` at the accelerometer's time. A lag of 0 leaves the log as it is.
pub fn retime_gyro(log: &mut ImuLog, lag_s: f64) {
    let n = log.len();
    if lag_s == 0.0 || n < 2 || !lag_s.is_finite() {
        return;
    }
    log.gyro = retimed(&log.t, &log.gyro, lag_s, 0..n);
}

/// The samples `range` of [`retime_gyro`]'s result on the times `t` and rates `gyro`
/// given (the whole log, or a window of it: a window that reaches at least
/// [`context_samples`] beyond `range` on each side, or to the log's ends, gives the
/// whole log's values to the bit). What a log read chunk by chunk is re-timed with.
pub fn retimed(
    t: &[f64],
    gyro: &[[f64; 3]],
    lag_s: f64,
    range: std::ops::Range<usize>,
) -> Vec<[f64; 3]> {
    let n = t.len().min(gyro.len());
    if n < 2 {
        return gyro[range].to_vec();
    }
    // the centre of step k, before the lag (the last step repeats the one before)
    let centre = |k: usize| {
        if k + 1 < n {
            0.5 * (t[k] + t[k + 1])
        } else {
            t[k] + 0.5 * (t[k] - t[k - 1])
        }
    };
    // sample j's rate stands for the time centre(j) - lag; step k wants centre(k)
    let mut j = 0;
    range
        .map(|k| {
            let want = centre(k) + lag_s;
            while j + 1 < n && centre(j + 1) <= want {
                j += 1;
            }
            let c0 = centre(j);
            if want <= c0 || j + 1 >= n {
                gyro[j]
            } else {
                let a = (want - c0) / (centre(j + 1) - c0);
                core::array::from_fn(|c| gyro[j][c] + a * (gyro[j + 1][c] - gyro[j][c]))
            }
        })
        .collect()
}

/// The samples a window for [`retimed`] must reach beyond its range on each side, for a
/// lag of `lag_s` on a clock of step `period_s`: the lag in steps and a margin of three
/// (interpolation takes two; a clock's jitter moves a centre by less than a step).
pub fn context_samples(lag_s: f64, period_s: f64) -> usize {
    let steps = (lag_s.abs() / period_s.max(1e-12)).ceil();
    if steps.is_finite() {
        steps as usize + 3
    } else {
        usize::MAX / 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp_log(n: usize, dt: f64) -> ImuLog {
        let mut log = ImuLog::default();
        for k in 0..n {
            let x = k as f64;
            log.t.push(x * dt);
            log.gyro.push([x, -2.0 * x, x * x]);
            log.accel.push([0.0, 0.0, -9.8]);
        }
        log
    }

    #[test]
    fn trailing_takes_the_next_sample_and_centred_the_trapezoid() {
        let base = ramp_log(20, 0.01);
        let mut tr = base.clone();
        retime_gyro(
            &mut tr,
            GyroLag {
                convention: GyroTiming::Trailing,
                delay_s: 0.0,
            }
            .lag_s(0.01),
        );
        for k in 0..19 {
            for c in 0..3 {
                assert!(
                    (tr.gyro[k][c] - base.gyro[k + 1][c]).abs() < 1e-9,
                    "{k} {c}"
                );
            }
        }
        // held at the end
        assert_eq!(tr.gyro[19], base.gyro[19]);
        let mut ce = base.clone();
        retime_gyro(&mut ce, GyroTiming::Centred.lag_steps() * 0.01);
        for k in 0..19 {
            for c in 0..3 {
                let want = 0.5 * (base.gyro[k][c] + base.gyro[k + 1][c]);
                assert!((ce.gyro[k][c] - want).abs() < 1e-9, "{k} {c}");
            }
        }
        let mut le = base.clone();
        retime_gyro(&mut le, GyroLag::NONE.lag_s(0.01));
        assert_eq!(le.gyro, base.gyro);
    }

    #[test]
    fn a_delay_is_linear_between_samples_and_a_negative_lag_looks_back() {
        let base = ramp_log(50, 0.01);
        // a 3.5 ms delay on a linear x and y: exactly the value 0.35 samples later
        let mut d = base.clone();
        retime_gyro(&mut d, 0.0035);
        for k in 0..48 {
            assert!((d.gyro[k][0] - (k as f64 + 0.35)).abs() < 1e-9);
            assert!((d.gyro[k][1] + 2.0 * (k as f64 + 0.35)).abs() < 1e-9);
        }
        let mut back = base.clone();
        retime_gyro(&mut back, -0.01);
        assert_eq!(back.gyro[0], base.gyro[0]);
        for k in 1..50 {
            assert!((back.gyro[k][0] - (k as f64 - 1.0)).abs() < 1e-9);
        }
    }

    #[test]
    fn a_jittered_clock_is_retimed_by_time_not_by_index() {
        // a rate linear in time: a leading sample, the mean over its step, is the rate at
        // the step's centre; re-timed by a lag, step k must read the rate at its centre
        // plus the lag, exactly (linear interpolation of a line), whatever the steps
        let mut log = ImuLog::default();
        let mut t = 0.0;
        for k in 0..200 {
            log.t.push(t);
            log.accel.push([0.0, 0.0, -9.8]);
            t += 0.01 + 0.004 * ((k * 7919) % 13) as f64 / 13.0;
        }
        let n = log.len();
        let centre = |t: &[f64], k: usize| {
            if k + 1 < n {
                0.5 * (t[k] + t[k + 1])
            } else {
                t[k] + 0.5 * (t[k] - t[k - 1])
            }
        };
        log.gyro = (0..n)
            .map(|k| [3.0 * centre(&log.t, k), 0.0, 0.0])
            .collect();
        let lag = 0.012;
        let mut r = log.clone();
        retime_gyro(&mut r, lag);
        for k in 0..n - 2 {
            let want = 3.0 * (centre(&log.t, k) + lag);
            assert!(
                (r.gyro[k][0] - want).abs() < 1e-12,
                "{k}: {} {want}",
                r.gyro[k][0]
            );
        }
    }

    #[test]
    fn the_lag_of_a_convention_and_a_delay() {
        let l = GyroLag {
            convention: GyroTiming::Trailing,
            delay_s: 0.002,
        };
        assert!((l.lag_s(0.01) - 0.012).abs() < 1e-15);
        assert!(GyroLag::NONE.is_none() && !l.is_none());
        assert!((median_step(&[0.0, 0.01, 0.03, 0.04]) - 0.01).abs() < 1e-15);
    }
}

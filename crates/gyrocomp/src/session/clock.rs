//! Time-stamp analysis: jitter around a uniform clock, dropped samples, rate changes.
//!
//! Model: `t_k = a + T n_k + d_k`, with `n_k` the integer sample numbers (`n_0 = 0`,
//! `n_k - n_{k-1} = 1 + m_k`, `m_k` samples dropped before sample `k`) and `d_k` the
//! jitter (host receive times: a delay of a few ms, possibly more than `T/2`, so one raw
//! step `t_k - t_{k-1} > 1.5 T` proves nothing).
//!
//! 1. Rough period `T₀ = median_k (t_{k+L} - t_k) / L`, with `L` so that a step of `T/2`
//!    stands 6 noise sigmas above the jitter: `L = 2 (12 σ_d / T)²`, clamped to [8, 400],
//!    with `σ_d = 1.4826 MAD(Δt) / √2`.
//! 2. Drops are steps: `u_k = t_k - T₀ k` (consecutive numbers) jumps by `m T` where `m`
//!    samples are missing and stays there, while jitter does not persist. The difference
//!    of the means of `u` over the `L` samples after and before `k` peaks at a step (a
//!    triangle of half-width `L`); each run above `T₀/2` (runs of one sign closer than `L`
//!    merged, noise can split a triangle's top) gives one step, placed at the least-squares change point of a
//!    two-level fit within ±`L` and sized `m = round(Δ / T₀)` from the difference of the
//!    medians of the two levels. A negative step (time falls behind the clock) is not a
//!    drop and makes the clock non-uniform.
//! 3. Robust fit of `t = a + T n` (Huber IRLS, `c = 1.345 σ`, `σ` from the MAD); then the
//!    same step search on the residuals catches what the rough period hid, twice at most.
//! 4. Uniform when: the local periods (median of the windowed slopes in blocks of
//!    `max(8L, 200)` samples) agree within `rate_change_tol` (else a rate change, reported
//!    with its time, and the only reason given); no negative step; the residuals' block
//!    means stay within `drift_tol · T`; and at most `max_missing_fraction` of the samples
//!    are missing.
//!
//! [`ClockMode::Auto`] keeps the times when they are already uniform (every |residual| ≤
//! `as_is_tol · T`) or when the clock is not uniform (it cannot be one fitted clock), and
//! fits otherwise: times written to a coarse resolution (1 ms at 100 Hz) or stamped by a
//! host on its own timer are fitted like any jitter, since the propagation would take
//! their steps' errors for rotation. Jitter, period and gaps are reported either way.

use super::error::{check_log, check_opt, SessionError};
use super::util::{mad, median, median_mut};
use crate::imu::ImuLog;

/// What to do with the time stamps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockMode {
    /// Keep the times as they are.
    AsIs,
    /// Replace them by the fitted uniform clock `a + T n_k` (an error if not uniform).
    Fit,
    /// Fit when the steps jitter around an evident uniform clock, else keep them.
    #[default]
    Auto,
}

crate::choice::choices!(ClockMode {
    Auto => "auto", "fit t = a + T i when the steps jitter around an evident uniform rate, else keep";
    AsIs => "as-is", "keep the times as they are";
    Fit => "fit", "always fit the uniform clock (an error if the times are not uniform)";
});

/// Options of [`analyse_clock`]; tolerances are fractions of the period.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ClockOptions {
    /// What to do with the times. Default [`ClockMode::Auto`].
    pub mode: ClockMode,
    /// Times are uniform to rounding when every |residual| ≤ this · T (0 <= f < 0.5).
    /// Default 0.01.
    pub as_is_tol: f64,
    /// Local periods (per block of samples) that differ by more than this fraction mean
    /// a rate change (0 < f). Default 0.05.
    pub rate_change_tol: f64,
    /// The fit's residual block means must stay within this · T (0 < f). Default 0.5.
    pub drift_tol: f64,
    /// Most missing samples, as a fraction of the samples, for a uniform clock with drops
    /// (0 < f <= 1). Default 0.25.
    pub max_missing_fraction: f64,
}

impl Default for ClockOptions {
    fn default() -> Self {
        ClockOptions {
            mode: ClockMode::Auto,
            as_is_tol: 0.01,
            rate_change_tol: 0.05,
            drift_tol: 0.5,
            max_missing_fraction: 0.25,
        }
    }
}

impl ClockOptions {
    /// Check every option is in its documented range.
    pub fn check(&self) -> Result<(), SessionError> {
        let f = self.as_is_tol;
        check_opt(
            f.is_finite() && (0.0..0.5).contains(&f),
            "ClockOptions::as_is_tol",
            f,
            "a fraction of the period in [0, 0.5)",
        )?;
        for (name, v) in [
            ("ClockOptions::rate_change_tol", self.rate_change_tol),
            ("ClockOptions::drift_tol", self.drift_tol),
        ] {
            check_opt(v.is_finite() && v > 0.0, name, v, "a finite fraction > 0")?;
        }
        let m = self.max_missing_fraction;
        check_opt(
            m.is_finite() && m > 0.0 && m <= 1.0,
            "ClockOptions::max_missing_fraction",
            m,
            "a fraction in (0, 1]",
        )
    }
}

/// Dropped samples between two consecutive samples of the log.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Gap {
    /// Index (in the log) of the last sample before the gap.
    pub after_sample: usize,
    /// Fitted time of that sample, s.
    pub t_s: f64,
    /// Number of missing samples (>= 1).
    pub missing: u64,
    /// Time the missing samples span, `missing · T`, s.
    pub duration_s: f64,
}

/// What [`analyse_clock`] found and decided.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ClockReport {
    /// Samples of the analysed log.
    pub samples: usize,
    /// Fitted period T, s.
    pub period_s: f64,
    /// Nominal rate 1/T, Hz.
    pub rate_hz: f64,
    /// Fitted offset a (time of sample number 0), s; never below 0 when the first stamp
    /// is not.
    pub offset_s: f64,
    /// Resolution of the time stamps, s, when the steps take few distinct values (times
    /// written with a fixed number of decimals); `None` otherwise.
    pub resolution_s: Option<f64>,
    /// RMS of the residuals `t_k - a - T n_k`, s.
    pub jitter_rms_s: f64,
    /// Largest |residual|, s.
    pub jitter_max_s: f64,
    /// Dropped samples, in time order (empty when the clock is not uniform).
    pub gaps: Vec<Gap>,
    /// Total missing samples.
    pub missing_samples: u64,
    /// True if the times are a uniform clock (with drops and jitter).
    pub uniform: bool,
    /// What was done: [`ClockMode::AsIs`] or [`ClockMode::Fit`].
    pub applied: ClockMode,
    /// One-line warnings, with times.
    pub warnings: Vec<String>,
    /// Sample numbers `n_k` (consecutive plus drops), one per sample.
    #[serde(skip)]
    pub sample_numbers: Vec<u64>,
}

impl ClockReport {
    /// The fitted time `a + T n_k` of sample `k` (`k < samples`), s.
    pub fn fitted_time(&self, k: usize) -> Option<f64> {
        self.sample_numbers
            .get(k)
            .map(|&n| self.offset_s + self.period_s * n as f64)
    }

    /// `log` with the decided times: the fitted ones when `applied` is `Fit`, else as they
    /// are (the gap list stays in this report).
    pub fn apply(&self, log: &ImuLog) -> Result<ImuLog, SessionError> {
        let mut out = log.clone();
        self.apply_in_place(&mut out)?;
        Ok(out)
    }

    /// [`ClockReport::apply`] on the log itself (no copy).
    pub fn apply_in_place(&self, log: &mut ImuLog) -> Result<(), SessionError> {
        if log.len() != self.samples || self.sample_numbers.len() != self.samples {
            return Err(SessionError::LogMismatch {
                log: log.name(),
                what: "clock fit".into(),
                expected: self.samples,
                found: log.len(),
            });
        }
        if self.applied == ClockMode::Fit {
            for (t, &n) in log.t.iter_mut().zip(&self.sample_numbers) {
                *t = self.offset_s + self.period_s * n as f64;
            }
        }
        Ok(())
    }
}

/// Huber IRLS fit of `t = a + T n`; returns (a, T).
fn robust_line(n: &[f64], t: &[f64]) -> (f64, f64) {
    let mut w = vec![1.0; n.len()];
    let (mut a, mut slope) = (0.0, 0.0);
    for _ in 0..10 {
        let sw: f64 = w.iter().sum();
        let nm = n.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / sw;
        let tm = t.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / sw;
        let (mut sxx, mut sxy) = (0.0, 0.0);
        for k in 0..n.len() {
            let dx = n[k] - nm;
            sxx += w[k] * dx * dx;
            sxy += w[k] * dx * (t[k] - tm);
        }
        let prev = (a, slope);
        slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        a = tm - slope * nm;
        if (slope - prev.1).abs() <= 1e-13 * slope.abs()
            && (a - prev.0).abs() <= 1e-13 * slope.abs()
        {
            break;
        }
        let r: Vec<f64> = (0..n.len()).map(|k| t[k] - a - slope * n[k]).collect();
        let s = mad(&r, median(&r));
        if s <= 0.0 {
            break;
        }
        let c = 1.345 * s;
        for k in 0..n.len() {
            w[k] = if r[k].abs() <= c { 1.0 } else { c / r[k].abs() };
        }
    }
    (a, slope)
}

/// Steps of `u` (module docs, step 2): (index of the first sample after the step, size in
/// periods, may be negative).
fn find_steps(u: &[f64], l: usize, period: f64) -> Vec<(usize, i64)> {
    let n = u.len();
    if n < 2 * l || l == 0 {
        return Vec::new();
    }
    let mut cs = vec![0.0; n + 1];
    for k in 0..n {
        cs[k + 1] = cs[k] + u[k];
    }
    let d = |k: usize| (cs[k + l] - cs[k] - (cs[k] - cs[k - l])) / l as f64;
    let mut cands = Vec::new();
    let mut k = l;
    while k <= n - l {
        if d(k).abs() > period / 2.0 {
            let sign = d(k).signum();
            let (mut best, mut arg) = (d(k).abs(), k);
            while k <= n - l && d(k) * sign > period / 2.0 {
                if d(k).abs() > best {
                    best = d(k).abs();
                    arg = k;
                }
                k += 1;
            }
            cands.push(arg);
        } else {
            k += 1;
        }
    }
    // one step makes a triangle of half-width L in d; noise can split its top into two
    // runs: candidates closer than L are one step (the larger |d| stands for it)
    let mut merged: Vec<usize> = Vec::new();
    for p in cands {
        match merged.last_mut() {
            Some(q) if p - *q < l && d(p) * d(*q) > 0.0 => {
                if d(p).abs() > d(*q).abs() {
                    *q = p;
                }
            }
            _ => merged.push(p),
        }
    }
    let cands = merged;
    let mut out = Vec::new();
    for (i, &p) in cands.iter().enumerate() {
        let lo = if i > 0 {
            p.saturating_sub(l).max((cands[i - 1] + p) / 2)
        } else {
            p.saturating_sub(l)
        };
        let hi = cands
            .get(i + 1)
            .map_or((p + l).min(n), |&q| (p + l).min((p + q) / 2).min(n));
        if hi < lo + 2 {
            continue;
        }
        // least-squares change point of a two-level fit in [lo, hi)
        let tot = cs[hi] - cs[lo];
        let (mut best, mut j) = (f64::NEG_INFINITY, p);
        for s in lo + 1..hi {
            let (nl, nr) = ((s - lo) as f64, (hi - s) as f64);
            let (sl, sr) = (cs[s] - cs[lo], tot - (cs[s] - cs[lo]));
            let score = sl * sl / nl + sr * sr / nr;
            if score > best {
                best = score;
                j = s;
            }
        }
        let before = median(&u[lo..j]);
        let after = median(&u[j..hi]);
        let m = ((after - before) / period).round() as i64;
        if m != 0 {
            out.push((j, m));
        }
    }
    out
}

/// Analyse the time stamps of `log` (module docs) and decide per `opts.mode`.
pub fn analyse_clock(log: &ImuLog, opts: &ClockOptions) -> Result<ClockReport, SessionError> {
    opts.check()?;
    check_log(log, crate::imu::MIN_SAMPLES)?;
    let r = analyse_times(&log.t, opts);
    decide(&log.t, &log.name(), opts, r)
}

/// Steps 1-4 of the module docs on times `t` (at least [`crate::imu::MIN_SAMPLES`],
/// increasing): the report before the decision, its reasons against uniformity in
/// `warnings`.
pub(super) fn analyse_times(t: &[f64], opts: &ClockOptions) -> ClockReport {
    let n = t.len();
    let dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let dtm = median_mut(&mut dt.clone());
    let sd = mad(&dt, dtm) / 2f64.sqrt();
    let l = ((2.0 * (12.0 * sd / dtm).powi(2)).ceil() as usize)
        .clamp(8, 400)
        .min(n / 2)
        .max(1);
    let slopes: Vec<f64> = (0..n - l).map(|k| (t[k + l] - t[k]) / l as f64).collect();
    let t0 = median(&slopes);
    // steps and sample increments
    let mut inc = vec![1i64; n];
    inc[0] = 0;
    let u: Vec<f64> = (0..n).map(|k| t[k] - t[0] - t0 * k as f64).collect();
    for (j, m) in find_steps(&u, l, t0) {
        inc[j] = inc[j].saturating_add(m);
    }
    for _pass in 0..3 {
        let nf: Vec<f64> = cumulative(&inc).iter().map(|&v| v as f64).collect();
        let (a, p) = robust_line(&nf, t);
        let r: Vec<f64> = (0..n).map(|k| t[k] - a - p * nf[k]).collect();
        let steps = find_steps(&r, l, p);
        if steps.is_empty() {
            break;
        }
        for (j, m) in steps {
            inc[j] = inc[j].saturating_add(m);
        }
    }
    let numbers = cumulative(&inc);
    let nf: Vec<f64> = numbers.iter().map(|&v| v as f64).collect();
    let (a, period) = robust_line(&nf, t);
    let resid: Vec<f64> = (0..n)
        .map(|k| t[k] - a - period * numbers[k] as f64)
        .collect();
    let block = (8 * l).max(200);
    let mut reasons = Vec::new();
    if let Some(why) = rate_change(&slopes, block, t, opts.rate_change_tol) {
        reasons.push(why);
    } else if let Some(k) = (1..n).find(|&k| inc[k] < 1) {
        reasons.push(format!(
            "time falls behind the clock by {} period(s) near t = {:.3} s (sample {k})",
            1 - inc[k],
            t[k]
        ));
    }
    if reasons.is_empty() {
        drift(&resid, block, t, period, opts.drift_tol, &mut reasons);
    }
    let missing = inc
        .iter()
        .skip(1)
        .fold(0u64, |a, &i| a.saturating_add((i - 1).max(0) as u64));
    if reasons.is_empty() && missing as f64 > opts.max_missing_fraction * n as f64 {
        reasons.push(format!("{missing} samples would be missing, more than {:.0} % of {n}: not a uniform clock with drops", 100.0 * opts.max_missing_fraction));
    }
    ClockReport {
        samples: n,
        period_s: period,
        rate_hz: 1.0 / period,
        // a log whose stamps start at or after 0 never gets a fitted time before 0 (the
        // intercept of a clock that starts at 0 with late stamps after it is a fraction
        // of a period negative): the shift is far within the jitter
        offset_s: if t[0] >= 0.0 { a.max(0.0) } else { a },
        resolution_s: resolution(&dt, t0),
        jitter_rms_s: (resid.iter().map(|r| r * r).sum::<f64>() / n as f64).sqrt(),
        jitter_max_s: resid.iter().fold(0.0f64, |m, r| m.max(r.abs())),
        gaps: gaps(&inc, &numbers, a, period),
        missing_samples: missing,
        uniform: reasons.is_empty(),
        applied: ClockMode::AsIs,
        warnings: reasons,
        sample_numbers: numbers,
    }
}

/// The time stamps' resolution: when the steps fall on at most 20 distinct values (to
/// 1e-6 T), the smallest difference between two of them.
fn resolution(dt: &[f64], period: f64) -> Option<f64> {
    let mut v = dt.to_vec();
    v.sort_unstable_by(f64::total_cmp);
    let tol = 1e-6 * period;
    let mut levels: Vec<f64> = Vec::new();
    for x in v {
        match levels.last() {
            Some(&l) if x - l <= tol => {}
            _ if levels.len() == 20 => return None,
            _ => levels.push(x),
        }
    }
    levels.windows(2).map(|w| w[1] - w[0]).reduce(f64::min)
}

/// Sample numbers from increments (each at least 1 after the first).
fn cumulative(inc: &[i64]) -> Vec<u64> {
    let mut acc = 0u64;
    inc.iter()
        .enumerate()
        .map(|(k, &i)| {
            if k > 0 {
                acc = acc.saturating_add(i.max(1) as u64);
            }
            acc
        })
        .collect()
}

fn gaps(inc: &[i64], numbers: &[u64], a: f64, period: f64) -> Vec<Gap> {
    (1..inc.len())
        .filter(|&k| inc[k] > 1)
        .map(|k| Gap {
            after_sample: k - 1,
            t_s: a + period * numbers[k - 1] as f64,
            missing: (inc[k] - 1) as u64,
            duration_s: (inc[k] - 1) as f64 * period,
        })
        .collect()
}

/// Local periods (median windowed slope per block) that differ by more than `tol`: the
/// first jump between neighbouring blocks, or else the whole range, as a reason.
fn rate_change(slopes: &[f64], block: usize, t: &[f64], tol: f64) -> Option<String> {
    let periods: Vec<(usize, f64)> = slopes
        .chunks(block)
        .enumerate()
        .filter(|(_, c)| c.len() >= block / 2)
        .map(|(b, c)| (b * block, median(c)))
        .collect();
    let lo = periods.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let hi = periods.iter().map(|p| p.1).fold(0.0, f64::max);
    if periods.len() < 2 || hi <= lo * (1.0 + tol) {
        return None;
    }
    let jump = periods
        .windows(2)
        .find(|w| (w[1].1 - w[0].1).abs() > tol * w[0].1.min(w[1].1));
    Some(match jump {
        Some(w) => format!(
            "the rate changes from {:.3} Hz to {:.3} Hz near t = {:.3} s (sample {})",
            1.0 / w[0].1,
            1.0 / w[1].1,
            t[w[1].0],
            w[1].0
        ),
        None => format!(
            "the local rate drifts between {:.3} Hz and {:.3} Hz over {:.3}-{:.3} s",
            1.0 / hi,
            1.0 / lo,
            t[0],
            t[t.len() - 1]
        ),
    })
}

/// The fit's residual block means leave `tol` periods: the clock is not one line.
fn drift(resid: &[f64], block: usize, t: &[f64], period: f64, tol: f64, reasons: &mut Vec<String>) {
    for (b, chunk) in resid.chunks(block).enumerate() {
        let m = chunk.iter().sum::<f64>() / chunk.len() as f64;
        if m.abs() > tol * period {
            let (k0, k1) = (b * block, b * block + chunk.len() - 1);
            reasons.push(format!(
                "the times leave the fitted uniform clock by {:.1} ms on average over t = {:.3}-{:.3} s (more than {:.2} periods)",
                m * 1e3, t[k0], t[k1], tol
            ));
            return;
        }
    }
}

/// The decision of module docs, with its warnings.
pub(super) fn decide(
    t: &[f64],
    name: &str,
    opts: &ClockOptions,
    r: ClockReport,
) -> Result<ClockReport, SessionError> {
    decide_span(t[0], t[t.len() - 1], name, opts, r)
}

/// [`decide`] for times spanning `t0..=t1`.
pub(super) fn decide_span(
    t0: f64,
    t1: f64,
    name: &str,
    opts: &ClockOptions,
    mut r: ClockReport,
) -> Result<ClockReport, SessionError> {
    if !r.uniform {
        let reason = r.warnings.join("; ");
        if opts.mode == ClockMode::Fit {
            return Err(SessionError::ClockNotUniform {
                log: name.to_string(),
                reason,
            });
        }
        r.warnings = vec![format!("time stamps over {t0:.3}-{t1:.3} s are not a uniform clock: {reason}; kept as they are")];
        r.gaps.clear();
        r.missing_samples = 0;
        return Ok(r);
    }
    for g in &r.gaps {
        r.warnings.push(format!(
            "{} sample(s) missing after sample {} (t = {:.3} s): {:.3} s without data",
            g.missing, g.after_sample, g.t_s, g.duration_s
        ));
    }
    // times uniform to `as_is_tol` are kept; a coarser resolution (times written to 1
    // ms, a host that stamps on its own timer) is jitter like any other: the propagation
    // would take it for rotation wherever the rate changes
    let rounding = r.jitter_max_s <= opts.as_is_tol * r.period_s;
    r.applied = match opts.mode {
        ClockMode::Auto if rounding => ClockMode::AsIs,
        ClockMode::Auto | ClockMode::Fit => ClockMode::Fit,
        ClockMode::AsIs => ClockMode::AsIs,
    };
    if !rounding {
        let what = if r.applied == ClockMode::Fit {
            "replaced by the fit"
        } else {
            "kept as they are (mode as-is)"
        };
        r.warnings.push(format!(
            "time stamps over {t0:.3}-{t1:.3} s jitter around a uniform {:.4} Hz clock (rms {:.2} ms, max {:.2} ms): {what}",
            r.rate_hz, r.jitter_rms_s * 1e3, r.jitter_max_s * 1e3
        ));
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::synth::Rng;

    const T: f64 = 0.01;

    /// Host receive times of a 100 Hz clock: sample numbers skip the dropped runs
    /// `(after, missing)`, each time is delayed by U[0, jitter], and the host keeps them
    /// monotonic (1 µs at least between two).
    fn host_times(
        n: usize,
        drops: &[(usize, u64)],
        jitter: f64,
        seed: u64,
    ) -> (Vec<f64>, Vec<u64>) {
        let mut rng = Rng::new(seed);
        let (mut t, mut nums) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut num = 0u64;
        for k in 0..n {
            if k > 0 {
                num += 1 + drops.iter().find(|d| d.0 + 1 == k).map_or(0, |d| d.1);
            }
            let raw = 3.0 + T * num as f64 + jitter * rng.uniform();
            let prev = t.last().copied().unwrap_or(f64::NEG_INFINITY);
            t.push(raw.max(prev + 1e-6));
            nums.push(num);
        }
        (t, nums)
    }

    fn log_with(t: Vec<f64>) -> ImuLog {
        let n = t.len();
        ImuLog {
            t,
            gyro: vec![[0.0; 3]; n],
            accel: vec![[0.0, 0.0, -9.8]; n],
            ..Default::default()
        }
    }

    /// 100 Hz with delays of up to 5-15 ms (and 30 ms, i.e. ±15 ms about the mean) and
    /// three dropped runs: period within 0.01 %,
    /// every drop found with its count at its place (±2 samples: with jitter wider than
    /// the period the exact sample is ambiguous), no false drops, and the log fitted.
    #[test]
    fn jittered_clock_with_drops_is_fitted() {
        let mut exact = 0;
        let mut total = 0;
        for (seed, jitter) in (0..16).map(|s| (s, [0.005, 0.010, 0.015, 0.030][s as usize % 4])) {
            // three runs of 1-5 samples at random places at least 1000 samples apart
            let mut rng = Rng::new(100 + seed);
            let drops: Vec<(usize, u64)> = (0..3)
                .map(|i| {
                    (
                        1_000 + 3_500 * i + (rng.uniform() * 2_500.0) as usize,
                        1 + (rng.uniform() * 5.0) as u64,
                    )
                })
                .collect();
            let (t, truth) = host_times(12_000, &drops, jitter, seed);
            let r = analyse_clock(&log_with(t.clone()), &ClockOptions::default()).unwrap();
            let rel = (r.period_s - T).abs() / T;
            eprintln!(
                "seed {seed}, jitter {:.0} ms: period error {rel:.2e}, jitter rms {:.2} ms max {:.2} ms, gaps {:?}",
                jitter * 1e3, r.jitter_rms_s * 1e3, r.jitter_max_s * 1e3,
                r.gaps.iter().map(|g| (g.after_sample, g.missing)).collect::<Vec<_>>()
            );
            assert!(rel < 1e-4, "period {} s", r.period_s);
            assert!(r.uniform && r.applied == ClockMode::Fit, "{:?}", r.warnings);
            assert_eq!(r.gaps.len(), drops.len(), "{:?}", r.gaps);
            assert_eq!(r.missing_samples, drops.iter().map(|d| d.1).sum::<u64>());
            for (g, &(after, missing)) in r.gaps.iter().zip(&drops) {
                assert_eq!(g.missing, missing);
                // ±15 ms about the mean (30 ms of delay, three periods) is beyond the
                // brief's 15 ms: the monotonic host clamps runs of samples together and
                // the place of a one-sample drop blurs over a few tens of samples
                let tol = if jitter > 0.015 { 20 } else { 2 };
                assert!(
                    g.after_sample.abs_diff(after) <= tol,
                    "{g:?} vs after {after}"
                );
                if jitter <= 0.015 {
                    exact += (g.after_sample == after) as usize;
                    total += 1;
                }
                assert!((g.duration_s - missing as f64 * T).abs() < 1e-6);
            }
            let off = r
                .sample_numbers
                .iter()
                .zip(&truth)
                .filter(|(a, b)| a != b)
                .count();
            assert!(
                off <= if jitter > 0.015 { 60 } else { 6 },
                "{off} samples numbered wrong"
            );
            assert!(
                r.warnings.iter().any(|w| w.contains("jitter")),
                "{:?}",
                r.warnings
            );
            assert_eq!(
                r.warnings
                    .iter()
                    .filter(|w| w.contains("missing after sample"))
                    .count(),
                3
            );
            let fitted = r.apply(&log_with(t)).unwrap();
            assert!(fitted
                .t
                .windows(2)
                .all(|w| (w[1] - w[0] - T).abs() < 1e-6 || w[1] - w[0] > 1.5 * T));
        }
        eprintln!("{exact} of {total} drops (delays <= 15 ms) placed at the exact sample");
    }

    #[test]
    fn clean_times_are_kept_without_warning() {
        let t: Vec<f64> = (0..5_000).map(|k| k as f64 / 102.4).collect();
        let r = analyse_clock(&log_with(t), &ClockOptions::default()).unwrap();
        assert_eq!(r.applied, ClockMode::AsIs);
        assert!(
            r.warnings.is_empty() && r.gaps.is_empty() && r.uniform,
            "{:?}",
            r.warnings
        );
        assert!((r.rate_hz - 102.4).abs() < 1e-9 && r.jitter_max_s < 1e-12);
        // exact times with a dropped run: kept as they are, the gap listed
        let (t, _) = host_times(3_000, &[(1_234, 4)], 0.0, 1);
        let r = analyse_clock(&log_with(t), &ClockOptions::default()).unwrap();
        assert_eq!(r.applied, ClockMode::AsIs);
        assert_eq!(r.gaps.len(), 1);
        assert_eq!((r.gaps[0].after_sample, r.gaps[0].missing), (1_234, 4));
        assert_eq!(r.warnings.len(), 1, "{:?}", r.warnings);
        assert!(
            r.warnings[0].contains("4 sample(s) missing after sample 1234"),
            "{:?}",
            r.warnings
        );
    }

    /// 102.4 Hz written with 1 ms resolution (steps of 9 and 10 ms): the resolution is
    /// found, and the steps' rounding is fitted away (half a millisecond is 5 % of a
    /// period: the propagation would take it for rotation).
    #[test]
    fn rounded_times_are_fitted() {
        let t: Vec<f64> = (0..6_000)
            .map(|k| (k as f64 / 102.4 * 1e3).round() / 1e3)
            .collect();
        let r = analyse_clock(&log_with(t), &ClockOptions::default()).unwrap();
        assert!(
            (r.resolution_s.unwrap() - 1e-3).abs() < 1e-9,
            "{:?}",
            r.resolution_s
        );
        assert!(
            r.jitter_max_s > 4e-4 && r.jitter_max_s <= 5.5e-4,
            "{}",
            r.jitter_max_s
        );
        assert_eq!(r.applied, ClockMode::Fit);
        assert!(r.gaps.is_empty(), "{:?}", r.gaps);
        assert!((r.rate_hz - 102.4).abs() < 1e-3);
        // times exact to 1e-4 of a period stay as they are
        let t: Vec<f64> = (0..6_000)
            .map(|k| (k as f64 / 102.4 * 1e6).round() / 1e6)
            .collect();
        let r = analyse_clock(&log_with(t), &ClockOptions::default()).unwrap();
        assert_eq!(r.applied, ClockMode::AsIs);
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    }

    /// 100 Hz then 50 Hz: not one uniform clock; auto keeps the times and says so, a
    /// forced fit is refused.
    /// Stamps from 0 that only ever come late (a host's delay): the fitted clock's
    /// intercept would be before 0; the fitted times start at 0 or later.
    #[test]
    fn a_log_from_zero_never_gets_a_negative_fitted_time() {
        let mut rng = Rng::new(7);
        let t: Vec<f64> = (0..3000)
            .map(|k| {
                if k == 0 {
                    0.0
                } else {
                    k as f64 * T + 0.004 * rng.uniform()
                }
            })
            .collect();
        let r = analyse_clock(&log_with(t), &ClockOptions::default()).unwrap();
        assert_eq!(r.applied, ClockMode::Fit, "{:?}", r.warnings);
        assert!(
            r.fitted_time(0).is_some_and(|t0| t0 >= 0.0),
            "{}",
            r.offset_s
        );
    }

    #[test]
    fn rate_change_is_not_fitted() {
        for jitter in [0.0, 0.004] {
            let mut rng = Rng::new(7);
            let mut t = Vec::new();
            let mut clock = 0.0;
            for k in 0..8_000 {
                clock += if k < 4_000 { 0.01 } else { 0.02 };
                let prev = t.last().copied().unwrap_or(f64::NEG_INFINITY);
                t.push((clock + jitter * rng.uniform()).max(prev + 1e-6));
            }
            let log = log_with(t);
            let r = analyse_clock(&log, &ClockOptions::default()).unwrap();
            eprintln!("jitter {jitter}: {:?}", r.warnings);
            assert!(!r.uniform && r.applied == ClockMode::AsIs);
            assert!(r.gaps.is_empty());
            assert_eq!(r.warnings.len(), 1);
            assert!(
                r.warnings[0].contains("not a uniform clock")
                    && r.warnings[0].contains("rate changes"),
                "{:?}",
                r.warnings
            );
            assert!(r.warnings[0].contains("to 50.0"), "{:?}", r.warnings);
            assert_eq!(r.apply(&log).unwrap().t, log.t);
            let forced = ClockOptions {
                mode: ClockMode::Fit,
                ..Default::default()
            };
            let e = analyse_clock(&log, &forced).unwrap_err();
            assert!(
                matches!(e, SessionError::ClockNotUniform { .. }) && e.is_bad_input(),
                "{e}"
            );
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let e =
            analyse_clock(&log_with(vec![0.0, 0.01, 0.02]), &ClockOptions::default()).unwrap_err();
        assert!(e.to_string().contains("at least 10"), "{e}");
        let mut log = log_with((0..100).map(|k| k as f64 * 0.01).collect());
        log.t[50] = log.t[49];
        assert!(analyse_clock(&log, &ClockOptions::default())
            .unwrap_err()
            .to_string()
            .contains("does not increase"));
        let bad = ClockOptions {
            as_is_tol: 0.7,
            ..Default::default()
        };
        assert!(bad
            .check()
            .unwrap_err()
            .to_string()
            .contains("ClockOptions::as_is_tol"));
        let good = log_with((0..100).map(|k| k as f64 * 0.01).collect());
        let r = analyse_clock(&good, &ClockOptions::default()).unwrap();
        assert!(matches!(
            r.apply(&log_with(vec![0.0; 5])),
            Err(SessionError::LogMismatch { .. })
        ));
        assert_eq!(r.fitted_time(100), None);
    }
}

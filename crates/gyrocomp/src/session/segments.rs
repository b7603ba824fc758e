//! The clock of a log too long to hold: [`super::clock`]'s analysis on segments of the
//! time column, joined into one report (memory: two segments of times).
//!
//! Each segment of `S` samples (the last one `S..2S`) gets the whole-log analysis of
//! [`super::clock`]: its own robust line `t = a_s + T_s n` (local sample numbers from 0),
//! its drops, its reasons against uniformity. The segments are then joined:
//!
//! - **Boundaries.** The samples missing between segment `s` and `s+1` come from the two
//!   fitted lines, not from the jittered raw times: `m = round((a_{s+1} - a_s - T_s n_last)
//!   / T̄) - 1`, `T̄` the mean of the two periods. Fewer than zero missing means time falls
//!   behind the clock (not uniform), as within a segment.
//! - **One line.** `(a, T)` is the least-squares line through the segments' fitted lines
//!   over their samples (global numbers `N = o_s + n`), from each segment's count, mean
//!   number and centred second moment; the robust fits inside the segments already took
//!   the outliers out.
//! - **Uniform** when every segment is, the segments' periods agree within
//!   `rate_change_tol`, each segment's line stays within `drift_tol · T` of the global one
//!   at both its ends, no boundary step is negative, and at most `max_missing_fraction`
//!   of the samples are missing.
//! - **Jitter.** The RMS against the global line is exact, from each segment's residual
//!   sums (`r_g = r_s + δ_s(n)`, `δ_s` linear); the largest |residual| is bounded by
//!   `max |r_s| + max |δ_s|` (reported as that bound, which can only make `Auto` fit a
//!   clock that rounding alone explains, never keep a jittered one).
//!
//! A log of at most `2S` samples is one segment: the whole-log analysis, unchanged.

use super::clock::{analyse_times, decide_span, ClockMode, ClockOptions, ClockReport, Gap};
use super::error::SessionError;

/// The segment of a long log's clock analysis, samples (2^18: what the streaming
/// commands read at once); a log of at most twice this is analysed whole.
pub const CLOCK_SEGMENT: usize = 1 << 18;

/// One segment's analysis, reduced to what the join needs.
#[derive(Clone, Debug)]
struct Segment {
    /// Index (in the log) of its first sample.
    start: usize,
    /// Samples.
    len: usize,
    /// Its line: time of local number 0, period.
    a: f64,
    period: f64,
    /// Local number of its last sample.
    n_last: u64,
    /// Mean and centred second moment of the local numbers.
    n_mean: f64,
    n_m2: f64,
    /// Residual sums against its own line: Σr, Σr², Σ r (n - n_mean), max |r|.
    r_sum: f64,
    r_sq: f64,
    r_m: f64,
    r_max: f64,
    gaps: Vec<Gap>,
    missing: u64,
    resolution: Option<f64>,
    reasons: Vec<String>,
    t0: f64,
}

/// The clock analysed segment by segment as the times arrive ([`ClockSegments::push`]),
/// joined by [`ClockSegments::finish`] (module docs).
#[derive(Clone, Debug)]
pub struct ClockSegments {
    opts: ClockOptions,
    seg: usize,
    buf: Vec<f64>,
    start: usize,
    done: Vec<Segment>,
    first_t: Option<f64>,
    last_t: f64,
}

impl ClockSegments {
    /// An empty analysis in segments of `segment` samples (at least 10 000).
    pub fn new(opts: &ClockOptions, segment: usize) -> Result<Self, SessionError> {
        opts.check()?;
        let seg = segment.max(10_000);
        Ok(ClockSegments {
            opts: opts.clone(),
            seg,
            buf: Vec::with_capacity(2 * seg),
            start: 0,
            done: Vec::new(),
            first_t: None,
            last_t: f64::NAN,
        })
    }

    /// The next times of the log (increasing, continuing the previous ones).
    pub fn push(&mut self, t: &[f64]) {
        if let (None, Some(&t0)) = (self.first_t, t.first()) {
            self.first_t = Some(t0);
        }
        if let Some(&l) = t.last() {
            self.last_t = l;
        }
        let mut rest = t;
        while !rest.is_empty() {
            let take = (2 * self.seg - self.buf.len()).min(rest.len());
            self.buf.extend_from_slice(&rest[..take]);
            rest = &rest[take..];
            if self.buf.len() == 2 * self.seg {
                let s = segment(&self.buf[..self.seg], self.start, &self.opts);
                self.done.push(s);
                self.buf.drain(..self.seg);
                self.start += self.seg;
            }
        }
    }

    /// The joined report of every time pushed, decided per the options' mode. Its
    /// `sample_numbers` is empty: [`Numbering`] gives them from the gaps.
    pub fn finish(mut self, name: &str) -> Result<ClockReport, SessionError> {
        let n = self.start + self.buf.len();
        if self.buf.len() < crate::imu::MIN_SAMPLES {
            return Err(SessionError::BadLog {
                log: name.to_string(),
                reason: format!("only {n} samples for the clock analysis"),
            });
        }
        let last = segment(&self.buf, self.start, &self.opts);
        self.done.push(last);
        let t0 = self.first_t.unwrap_or(f64::NAN);
        let r = join(&self.done, n, &self.opts);
        decide_span(t0, self.last_t, name, &self.opts, r)
    }
}

/// The analysis of one segment `t` starting at log index `start`.
fn segment(t: &[f64], start: usize, opts: &ClockOptions) -> Segment {
    let r = analyse_times(t, opts);
    let nums = &r.sample_numbers;
    let len = t.len();
    let n_mean = nums.iter().map(|&v| v as f64).sum::<f64>() / len as f64;
    let (mut n_m2, mut r_sum, mut r_sq, mut r_m, mut r_max) = (0.0, 0.0, 0.0, 0.0, 0.0f64);
    for (k, &tk) in t.iter().enumerate() {
        let nk = nums[k] as f64;
        let res = tk - r.offset_s - r.period_s * nk;
        let m = nk - n_mean;
        n_m2 += m * m;
        r_sum += res;
        r_sq += res * res;
        r_m += res * m;
        r_max = r_max.max(res.abs());
    }
    Segment {
        start,
        len,
        a: r.offset_s,
        period: r.period_s,
        n_last: nums[len - 1],
        n_mean,
        n_m2,
        r_sum,
        r_sq,
        r_m,
        r_max,
        gaps: r.gaps,
        missing: r.missing_samples,
        resolution: r.resolution_s,
        reasons: r.warnings,
        t0: t[0],
    }
}

/// The segments joined (module docs), before the decision.
fn join(segs: &[Segment], n: usize, opts: &ClockOptions) -> ClockReport {
    let mut reasons: Vec<String> = Vec::new();
    for s in segs {
        reasons.extend(s.reasons.iter().cloned());
    }
    let (offsets, gaps, missing) = offsets(segs, &mut reasons);
    let total = n as f64;
    let (a, period) = global_line(segs, &offsets, total);
    // the segments' periods, their lines against the global one, the jitter
    rate_reason(segs, opts, &mut reasons);
    let (sq, max) = jitter(segs, &offsets, (a, period), opts, &mut reasons);
    if reasons.is_empty() && missing as f64 > opts.max_missing_fraction * total {
        reasons.push(format!(
            "{missing} samples would be missing, more than {:.0} % of {n}: not a uniform clock \
             with drops",
            100.0 * opts.max_missing_fraction
        ));
    }
    let resolution = segs
        .iter()
        .map(|s| s.resolution)
        .collect::<Option<Vec<f64>>>()
        .and_then(|v| v.into_iter().reduce(f64::min));
    ClockReport {
        samples: n,
        period_s: period,
        rate_hz: 1.0 / period,
        offset_s: a,
        resolution_s: resolution,
        jitter_rms_s: (sq.max(0.0) / total).sqrt(),
        jitter_max_s: max,
        gaps: global_gaps(gaps, a, period),
        missing_samples: missing,
        uniform: reasons.is_empty(),
        applied: ClockMode::AsIs,
        warnings: reasons,
        sample_numbers: Vec::new(),
    }
}

/// The least-squares line `(a, T)` through the segments' lines over `total` samples.
fn global_line(segs: &[Segment], offsets: &[u64], total: f64) -> (f64, f64) {
    let nbar: f64 = segs
        .iter()
        .zip(offsets)
        .map(|(s, &o)| s.len as f64 * (o as f64 + s.n_mean))
        .sum::<f64>()
        / total;
    let ybar_s = |s: &Segment| s.a + s.period * s.n_mean;
    let ybar: f64 = segs.iter().map(|s| s.len as f64 * ybar_s(s)).sum::<f64>() / total;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (s, &o) in segs.iter().zip(offsets) {
        let dn = o as f64 + s.n_mean - nbar;
        sxx += s.n_m2 + s.len as f64 * dn * dn;
        sxy += s.period * s.n_m2 + s.len as f64 * dn * (ybar_s(s) - ybar);
    }
    let period = sxy / sxx;
    let a = ybar - period * nbar;
    (a, period)
}

/// A reason when the segments' periods differ by more than `rate_change_tol`.
fn rate_reason(segs: &[Segment], opts: &ClockOptions, reasons: &mut Vec<String>) {
    let lo = segs.iter().map(|s| s.period).fold(f64::INFINITY, f64::min);
    let hi = segs.iter().map(|s| s.period).fold(0.0, f64::max);
    if hi > lo * (1.0 + opts.rate_change_tol) {
        if let Some(w) = segs
            .windows(2)
            .find(|w| (w[1].period - w[0].period).abs() > opts.rate_change_tol * lo)
        {
            reasons.push(format!(
                "the rate changes from {:.3} Hz to {:.3} Hz near t = {:.3} s (sample {})",
                1.0 / w[0].period,
                1.0 / w[1].period,
                w[1].t0,
                w[1].start
            ));
        } else {
            reasons.push(format!(
                "the local rate drifts between {:.3} Hz and {:.3} Hz",
                1.0 / hi,
                1.0 / lo
            ));
        }
    }
}

/// The squared residual sum and the bound on |residual| against the global line
/// `(a, T)`; the first segment drifting off it adds a reason if there is none yet.
fn jitter(
    segs: &[Segment],
    offsets: &[u64],
    (a, period): (f64, f64),
    opts: &ClockOptions,
    reasons: &mut Vec<String>,
) -> (f64, f64) {
    let (mut sq, mut max) = (0.0, 0.0f64);
    for (s, &o) in segs.iter().zip(offsets) {
        // δ(n) = a_s + T_s n - a - T (o + n) = d_mean + beta (n - n_mean)
        let beta = s.period - period;
        let delta = |nl: f64| s.a + s.period * nl - a - period * (o as f64 + nl);
        let d_mean = delta(s.n_mean);
        sq += s.r_sq
            + 2.0 * (d_mean * s.r_sum + beta * s.r_m)
            + s.len as f64 * d_mean * d_mean
            + beta * beta * s.n_m2;
        let d_ends = delta(0.0).abs().max(delta(s.n_last as f64).abs());
        max = max.max(s.r_max + d_ends);
        if d_ends > opts.drift_tol * period && reasons.is_empty() {
            reasons.push(format!(
                "the times leave the fitted uniform clock by {:.1} ms over the segment from t = \
                 {:.3} s (sample {}; more than {:.2} periods)",
                d_ends * 1e3,
                s.t0,
                s.start,
                opts.drift_tol
            ));
        }
    }
    (sq, max)
}

/// The drops (log index of the sample before, count) as gaps on the global line `(a, T)`.
fn global_gaps(gaps: Vec<(usize, u64)>, a: f64, period: f64) -> Vec<Gap> {
    let mut before = 0u64;
    gaps.into_iter()
        .map(|(after, m)| {
            let number = after as u64 + before;
            before += m;
            Gap {
                after_sample: after,
                t_s: a + period * number as f64,
                missing: m,
                duration_s: m as f64 * period,
            }
        })
        .collect()
}

/// Each segment's first global sample number, the drops (log index of the sample before,
/// count) and the total missing; a boundary where time falls behind adds a reason.
fn offsets(segs: &[Segment], reasons: &mut Vec<String>) -> (Vec<u64>, Vec<(usize, u64)>, u64) {
    let mut offsets = vec![0u64; segs.len()];
    let mut gaps: Vec<(usize, u64)> = Vec::new();
    let mut missing: u64 = 0;
    for (i, s) in segs.iter().enumerate() {
        for g in &s.gaps {
            gaps.push((s.start + g.after_sample, g.missing));
        }
        missing = missing.saturating_add(s.missing);
        if i + 1 < segs.len() {
            let nx = &segs[i + 1];
            let tbar = 0.5 * (s.period + nx.period);
            let step = ((nx.a - s.a - s.period * s.n_last as f64) / tbar).round();
            if step < 1.0 {
                reasons.push(format!(
                    "time falls behind the clock by {} period(s) near t = {:.3} s (sample {})",
                    1.0 - step,
                    nx.t0,
                    nx.start
                ));
            }
            let step = step.max(1.0) as u64;
            if step > 1 {
                gaps.push((nx.start - 1, step - 1));
                missing = missing.saturating_add(step - 1);
            }
            offsets[i + 1] = offsets[i] + s.n_last + step;
        }
    }
    (offsets, gaps, missing)
}

/// Sample numbers `n_k` of a log, from a report's gap list, for `k = 0, 1, 2, ...` in
/// order (memory: none per sample).
#[derive(Clone, Debug)]
pub struct Numbering<'a> {
    gaps: &'a [Gap],
    next: usize,
    missing: u64,
}

impl<'a> Numbering<'a> {
    /// The numbering of `report` (its gaps in time order).
    pub fn new(report: &'a ClockReport) -> Self {
        Numbering {
            gaps: &report.gaps,
            next: 0,
            missing: 0,
        }
    }

    /// `n_k` (`k` not smaller than at the previous call).
    pub fn number(&mut self, k: usize) -> u64 {
        while self.next < self.gaps.len() && self.gaps[self.next].after_sample < k {
            self.missing += self.gaps[self.next].missing;
            self.next += 1;
        }
        k as u64 + self.missing
    }

    /// Replace the times `t` of samples `first..first + t.len()` by the fitted clock
    /// `a + T n_k` when `report` fitted it (else leave them).
    pub fn fit_times(&mut self, report: &ClockReport, first: usize, t: &mut [f64]) {
        if report.applied != ClockMode::Fit {
            return;
        }
        for (i, tk) in t.iter_mut().enumerate() {
            *tk = report.offset_s + report.period_s * self.number(first + i) as f64;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::ImuLog;
    use crate::session::analyse_clock;
    use crate::session::synth::Rng;

    fn jittered(n: usize, drops: &[usize], seed: u64) -> Vec<f64> {
        let mut rng = Rng::new(seed);
        let mut out = Vec::new();
        let mut num = 0u64;
        for k in 0..n {
            if drops.contains(&k) {
                num += 3;
            }
            out.push(5.0 + 0.01 * num as f64 + 0.004 * rng.uniform());
            num += 1;
        }
        out
    }

    fn whole(t: &[f64]) -> ClockReport {
        let log = ImuLog {
            t: t.to_vec(),
            gyro: vec![[0.0; 3]; t.len()],
            accel: vec![[0.0, 0.0, -9.8]; t.len()],
            ..Default::default()
        };
        analyse_clock(&log, &ClockOptions::default()).unwrap()
    }

    fn in_segments(t: &[f64], seg: usize, piece: usize) -> ClockReport {
        let mut c = ClockSegments::new(&ClockOptions::default(), seg).unwrap();
        for p in t.chunks(piece) {
            c.push(p);
        }
        c.finish("test").unwrap()
    }

    #[test]
    fn segments_agree_with_the_whole_log() {
        // drops inside segments and one exactly at a segment boundary (sample 20 000)
        let t = jittered(95_000, &[3_000, 20_000, 47_123, 81_000], 7);
        let w = whole(&t);
        let s = in_segments(&t, 10_000, 7_777);
        assert_eq!(w.applied, ClockMode::Fit);
        assert_eq!(s.applied, ClockMode::Fit);
        assert!(s.uniform);
        let wg: Vec<_> = w.gaps.iter().map(|g| (g.after_sample, g.missing)).collect();
        let sg: Vec<_> = s.gaps.iter().map(|g| (g.after_sample, g.missing)).collect();
        assert_eq!(wg, sg);
        assert_eq!(s.missing_samples, 12);
        // the two lines agree far inside the jitter (uniform 4 ms: sd 1.2 ms)
        assert!(
            (s.period_s - w.period_s).abs() < 1e-10,
            "{} {}",
            s.period_s,
            w.period_s
        );
        assert!((s.offset_s - w.offset_s).abs() < 2e-5);
        assert!((s.jitter_rms_s - w.jitter_rms_s).abs() < 1e-3 * w.jitter_rms_s);
        assert!(s.jitter_max_s >= w.jitter_max_s - 1e-6);
        // numbering from the gaps gives the whole analysis' sample numbers
        let mut num = Numbering::new(&s);
        let nums: Vec<u64> = (0..t.len()).map(|k| num.number(k)).collect();
        assert_eq!(nums, w.sample_numbers);
    }

    #[test]
    fn a_rate_change_between_segments_is_not_uniform() {
        let mut t: Vec<f64> = (0..30_000).map(|k| 0.01 * k as f64).collect();
        let t1 = t[t.len() - 1];
        t.extend((1..30_000).map(|k| t1 + 0.0125 * k as f64));
        let s = in_segments(&t, 10_000, 4096);
        assert!(!s.uniform);
        assert_eq!(s.applied, ClockMode::AsIs);
        assert!(s.warnings[0].contains("rate changes"), "{:?}", s.warnings);
    }

    #[test]
    fn clean_times_stay_as_they_are() {
        let t: Vec<f64> = (0..50_000).map(|k| 0.01 * k as f64).collect();
        let s = in_segments(&t, 10_000, 10_000);
        assert_eq!(s.applied, ClockMode::AsIs);
        assert!(s.uniform && s.gaps.is_empty(), "{:?}", s.warnings);
    }
}

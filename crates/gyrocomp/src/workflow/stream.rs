//! Logs of any length: `compensate` and `survey` pass over a log too long to hold in
//! two streaming passes, in memory bounded by a chunk of [`WHOLE_LIMIT`] samples.
//!
//! A log of at most [`WHOLE_LIMIT`] samples is read whole and goes through
//! [`super::apply`] exactly as before. A longer one:
//!
//! 1. **Pass 1** reads it chunk by chunk ([`crate::imu::LogChunks`]: every row checked
//!    as the whole-log reader checks it, then the whole-log checks at the end) and
//!    analyses its clock in segments ([`crate::session::segments`]); `survey` also
//!    measures the rest test's noise floor from the chunks' blocks
//!    ([`crate::session::rest::RestTally`]).
//! 2. **Pass 2** reads it again and, chunk by chunk, puts the samples on the decided
//!    clock ([`crate::session::Numbering`]), applies the accelerometer block, re-times the
//!    gyro by the params file's timing (each chunk held until the next arrives, so that
//!    its last samples see the next one's first: `Retimer`), then compensates and
//!    writes the rows (`compensate`) or propagates the attitude and takes the stations
//!    (`survey`, [`crate::survey::StreamSurvey`]).
//!
//! What needs the whole log at once stays whole: `--rebias` (static intervals and their
//! poses over the whole log) and the survey by depth.

use super::apply::{accel_choice, ApplyOptions};
use crate::error::{Error, Result};
use crate::imu::{
    context_samples, header_of, read_csv_bounded, retimed, write_chunk, Bounded, ImuLog, LogChunks,
    ReadOptions,
};
use crate::model::ErrorModel;
use crate::session::{
    AccelModel, ClockMode, ClockReport, ClockSegments, Numbering, RestTally, StaticOptions,
    CLOCK_SEGMENT,
};
use crate::survey::{Station, StreamSurvey, SurveyOptions};
use std::path::Path;

/// The most samples a streaming command reads whole (and the chunk it holds otherwise):
/// 2^18, 15 MB of samples with a magnetometer.
pub const WHOLE_LIMIT: usize = CLOCK_SEGMENT;

/// What pass 1 found: the clock and the number of samples.
#[derive(Clone, Debug)]
pub struct FirstPass {
    /// The clock, analysed in segments and decided.
    pub clock: ClockReport,
    /// Samples in the log.
    pub samples: usize,
    /// The first and last raw times, s.
    pub span: (f64, f64),
}

impl FirstPass {
    /// The log's mean rate on its decided clock ([`ImuLog::rate_hz`] of the whole log).
    pub fn rate_hz(&self) -> f64 {
        let c = &self.clock;
        let duration = if c.applied == ClockMode::Fit {
            c.period_s * (self.samples as u64 - 1 + c.missing_samples) as f64
        } else {
            self.span.1 - self.span.0
        };
        (self.samples - 1) as f64 / duration
    }
}

/// Pass 1 over `chunks`: the clock in segments, and `visit(chunk)` on each chunk
/// (for what else a command measures); then the whole-log checks.
pub fn first_pass(
    mut chunks: Box<LogChunks>,
    opts: &ApplyOptions,
    name: &str,
    mut visit: impl FnMut(&ImuLog),
) -> Result<FirstPass> {
    let mut clock = ClockSegments::new(&opts.clock, CLOCK_SEGMENT)?;
    let mut span = (f64::NAN, f64::NAN);
    while let Some((first, c)) = chunks.next_chunk()? {
        if first == 0 {
            span.0 = c.t[0];
        }
        span.1 = c.t[c.len() - 1];
        clock.push(&c.t);
        visit(c);
    }
    let samples = chunks.finish()?;
    Ok(FirstPass {
        clock: clock.finish(name)?,
        samples,
        span,
    })
}

/// Pass 2 over `path`: each chunk on the decided clock, its accelerometer calibrated
/// (`accel`), handed to `each(first, chunk)`.
pub fn second_pass(
    path: &Path,
    read: &ReadOptions,
    first: &FirstPass,
    accel: Option<&AccelModel>,
    lag_s: f64,
    mut each: impl FnMut(usize, &mut ImuLog) -> Result<()>,
) -> Result<()> {
    let Bounded::Long(mut chunks) = read_csv_bounded(path, read, WHOLE_LIMIT)? else {
        return Err(Error::Internal(format!(
            "{}: the file became shorter between two passes",
            path.display()
        )));
    };
    let mut numbering = Numbering::new(&first.clock);
    // with a lag, a chunk is handed on once the next has come: its last samples are
    // re-timed from the next one's first ([`Retimer`])
    let mut retimer =
        (lag_s != 0.0 && lag_s.is_finite()).then(|| Retimer::new(lag_s, period_of(first)));
    while let Some((k0, c)) = chunks.next_chunk()? {
        numbering.fit_times(&first.clock, k0, &mut c.t);
        if let Some(a) = accel {
            a.apply_in_place(c);
        }
        match retimer.as_mut() {
            None => each(k0, c)?,
            Some(r) => {
                if let Some((h0, mut h)) = r.release(Some(c)) {
                    each(h0, &mut h)?;
                }
                r.hold(k0, c);
            }
        }
    }
    if let Some((h0, mut h)) = retimer.as_mut().and_then(|r| r.release(None)) {
        each(h0, &mut h)?;
    }
    let n = chunks.finish()?;
    if n != first.samples {
        return Err(Error::Internal(format!(
            "{}: {n} samples in the second pass, {} in the first: the file changed while it \
             was read",
            path.display(),
            first.samples
        )));
    }
    Ok(())
}

/// The gyro of a log read chunk by chunk re-timed as [`crate::imu::retime_gyro`] does the
/// whole log: each chunk is held until the next arrives, and re-timed in a window that
/// reaches [`context_samples`] into the chunks on either side (the raw samples before it
/// kept from the last chunk, the first of the next): the whole log's values to the bit on
/// the same times, when every chunk but the last holds at least that many samples (the
/// reader's chunks hold 2^18).
struct Retimer {
    lag_s: f64,
    context: usize,
    /// The chunk waiting for the next one: its first sample's index and its samples.
    held: Option<(usize, ImuLog)>,
    /// The raw times and rates just before the held chunk.
    behind: (Vec<f64>, Vec<[f64; 3]>),
}

impl Retimer {
    fn new(lag_s: f64, period_s: f64) -> Self {
        Retimer {
            lag_s,
            context: context_samples(lag_s, period_s),
            held: None,
            behind: (Vec::new(), Vec::new()),
        }
    }

    /// Hold chunk `c` (starting at sample `k0`) until the next one comes.
    fn hold(&mut self, k0: usize, c: &ImuLog) {
        self.held = Some((k0, c.clone()));
    }

    /// The held chunk, re-timed with the first samples of `next` (`None`: the log's end).
    fn release(&mut self, next: Option<&ImuLog>) -> Option<(usize, ImuLog)> {
        let (k0, mut h) = self.held.take()?;
        let ahead = next.map_or(0, |c| self.context.min(c.len()));
        let b = self.behind.0.len();
        let mut t = std::mem::take(&mut self.behind.0);
        let mut g = std::mem::take(&mut self.behind.1);
        t.extend_from_slice(&h.t);
        g.extend_from_slice(&h.gyro);
        if let Some(c) = next {
            t.extend_from_slice(&c.t[..ahead]);
            g.extend_from_slice(&c.gyro[..ahead]);
        }
        let end = b + h.len();
        let out = retimed(&t, &g, self.lag_s, b..end);
        let from = end.saturating_sub(self.context);
        self.behind = (t[from..end].to_vec(), g[from..end].to_vec());
        h.gyro = out;
        Some((k0, h))
    }
}

/// The whole-log path's note when the gyro is re-timed ([`super::apply`]).
fn timing_note(opts: &ApplyOptions, lag_s: f64) -> Option<String> {
    (!opts.timing.is_none()).then(|| super::apply::timing_note(&opts.timing, lag_s))
}

/// The step the first pass's clock found, s (what the whole-log path's median step is on
/// a uniform or fitted clock); the mean step where it found none.
fn period_of(first: &FirstPass) -> f64 {
    let p = first.clock.period_s;
    if p.is_finite() && p > 0.0 {
        p
    } else {
        1.0 / first.rate_hz()
    }
}

/// The lag the params file's timing gives on the first pass's clock, s.
fn lag_of(opts: &ApplyOptions, first: &FirstPass) -> f64 {
    if opts.timing.is_none() {
        0.0
    } else {
        opts.timing.lag_s(period_of(first))
    }
}

/// The clock's lines as [`super::apply`] gives them (`clock: ...`).
pub fn clock_warnings(clock: &ClockReport) -> Vec<String> {
    clock
        .warnings
        .iter()
        .map(|w| format!("clock: {w}"))
        .collect()
}

/// `compensate` of a long log (module docs): the compensated log written to `out`
/// atomically; returns the notes and warnings [`super::apply::Applied`] would carry.
pub fn compensate_long(
    path: &Path,
    read: &ReadOptions,
    chunks: Box<LogChunks>,
    model: &ErrorModel,
    accel: Option<&AccelModel>,
    opts: &ApplyOptions,
    out: &Path,
) -> Result<(usize, Vec<String>, Vec<String>)> {
    let name = path.display().to_string();
    let fp = first_pass(chunks, opts, &name, |_| {})?;
    let (accel, mut notes) = accel_choice(accel, opts);
    let lag = lag_of(opts, &fp);
    notes.extend(timing_note(opts, lag));
    let mut failure: Option<Error> = None;
    let written = crate::fsio::write_atomic_with(out, |w| {
        let mut header: Option<Vec<&'static str>> = None;
        let r = second_pass(path, read, &fp, accel, lag, |_, c| {
            if header.is_none() {
                let h = header_of(c);
                writeln!(w, "{}", h.join(",")).map_err(|e| Error::io(out, "cannot write", e))?;
                header = Some(h);
            }
            let ImuLog { gyro, accel, .. } = &mut *c;
            model.compensate_all(gyro, accel);
            write_chunk(w, c, header.as_deref().unwrap_or_default())?;
            Ok(())
        });
        r.map_err(|e| {
            failure = Some(e);
            std::io::Error::other("stopped")
        })
    });
    if let Some(e) = failure {
        return Err(e);
    }
    written.map_err(|e| Error::io(out, "cannot write", e))?;
    Ok((fp.samples, notes, clock_warnings(&fp.clock)))
}

/// `survey` (by time) of a long log (module docs): the stations, the notes and the
/// warnings. The rest test's floor comes from pass 1 ([`RestTally`]); a log without rest
/// to measure it from has no quasi-static station, as on the whole-log path.
pub fn survey_long(
    path: &Path,
    read: &ReadOptions,
    chunks: Box<LogChunks>,
    model: &ErrorModel,
    accel: Option<&AccelModel>,
    opts: &ApplyOptions,
    survey: &SurveyOptions,
) -> Result<LongSurvey> {
    let name = path.display().to_string();
    let (accel, mut notes) = accel_choice(accel, opts);
    let mut tally: Option<std::result::Result<RestTally, _>> = None;
    let fp = first_pass(chunks, opts, &name, |c| {
        let t = tally.get_or_insert_with(|| RestTally::new(&StaticOptions::default(), c.rate_hz()));
        if let Ok(t) = t {
            t.push(c, accel);
        }
    })?;
    let rest = tally
        .and_then(|t| t.ok())
        .and_then(|t| t.finish(&name).ok());
    let mut sv = StreamSurvey::new(model, survey, fp.rate_hz(), rest);
    let lag = lag_of(opts, &fp);
    notes.extend(timing_note(opts, lag));
    second_pass(path, read, &fp, accel, lag, |k0, c| {
        sv.push(k0, c);
        Ok(())
    })?;
    let (stations, t0) = sv.finish();
    Ok(LongSurvey {
        stations,
        t0,
        notes,
        warnings: clock_warnings(&fp.clock),
    })
}

/// What [`survey_long`] found.
#[derive(Clone, Debug)]
pub struct LongSurvey {
    /// The stations.
    pub stations: Vec<Station>,
    /// The log's first time on its decided clock, s (the stations' `t_s` count from it).
    pub t0: f64,
    /// What was done, one line each.
    pub notes: Vec<String>,
    /// The clock's lines.
    pub warnings: Vec<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A log of `n` samples on a jittered clock whose rates change every sample.
    fn wavy(n: usize) -> ImuLog {
        let mut log = ImuLog::default();
        for k in 0..n {
            let x = k as f64;
            log.t.push(0.01 * x + 0.002 * (x * 0.37).sin());
            log.gyro
                .push([(x * 0.05).sin(), (x * 0.11).cos(), 0.3 * (x * 0.023).sin()]);
            log.accel.push([0.0, 0.0, -9.8]);
        }
        log
    }

    /// Re-timed chunk by chunk (chunks of 37, 200 and 999 samples, the last one shorter)
    /// the gyro is the whole log's re-timed gyro to the bit, for lags of either sign and
    /// of more than a step.
    #[test]
    fn chunk_by_chunk_retiming_is_the_whole_logs() {
        let log = wavy(1000);
        for lag in [0.005, 0.01, 0.0237, -0.013] {
            let want = retimed(&log.t, &log.gyro, lag, 0..log.len());
            for size in [37, 200, 999] {
                let mut r = Retimer::new(lag, 0.01);
                let mut got: Vec<[f64; 3]> = Vec::new();
                let mut k0 = 0;
                while k0 < log.len() {
                    let c = log.slice(k0..(k0 + size).min(log.len()));
                    if let Some((h0, h)) = r.release(Some(&c)) {
                        assert_eq!(h0, got.len());
                        got.extend(h.gyro);
                    }
                    r.hold(k0, &c);
                    k0 += size;
                }
                let (_, h) = r.release(None).expect("the last chunk");
                got.extend(h.gyro);
                assert_eq!(got, want, "lag {lag}, chunks of {size}");
            }
        }
    }
}

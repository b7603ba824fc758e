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
//!    ([`crate::session::statics::FloorTally`]).
//! 2. **Pass 2** reads it again and, chunk by chunk, puts the samples on the decided
//!    clock ([`crate::session::Numbering`]), applies the accelerometer block, then
//!    compensates and writes the rows (`compensate`) or propagates the attitude and takes
//!    the stations (`survey`, [`crate::survey::StreamSurvey`]).
//!
//! What needs the whole log at once stays whole: `--rebias` (static intervals and their
//! poses over the whole log) and the survey by depth.

use super::apply::{accel_choice, ApplyOptions};
use crate::error::{Error, Result};
use crate::imu::{
    header_of, read_csv_bounded, write_chunk, Bounded, ImuLog, LogChunks, ReadOptions,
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
    mut each: impl FnMut(usize, &mut ImuLog) -> Result<()>,
) -> Result<()> {
    let Bounded::Long(mut chunks) = read_csv_bounded(path, read, WHOLE_LIMIT)? else {
        return Err(Error::Internal(format!(
            "{}: the file became shorter between two passes",
            path.display()
        )));
    };
    let mut numbering = Numbering::new(&first.clock);
    while let Some((k0, c)) = chunks.next_chunk()? {
        numbering.fit_times(&first.clock, k0, &mut c.t);
        if let Some(a) = accel {
            a.apply_in_place(c);
        }
        each(k0, c)?;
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

/// A warning when the params file's gyro timing is not applied: a long log is read chunk
/// by chunk, and re-timing ([`crate::imu::retime_gyro`]) needs the samples across a
/// chunk's end, which this path does not carry yet.
fn timing_warning(opts: &ApplyOptions) -> Option<String> {
    (!opts.timing.is_none()).then(|| {
        format!(
            "timing: the params file's gyro timing (the {} convention, a delay of {:.3} ms) \
             is not applied to a log of more than {WHOLE_LIMIT} samples, read in chunks: \
             the rates are taken as sample k over [t_k, t_k+1]; split the log to apply it",
            opts.timing.convention.name(),
            opts.timing.delay_s * 1e3
        )
    })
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
    let (accel, notes) = accel_choice(accel, opts);
    let mut failure: Option<Error> = None;
    let written = crate::fsio::write_atomic_with(out, |w| {
        let mut header: Option<Vec<&'static str>> = None;
        let r = second_pass(path, read, &fp, accel, |_, c| {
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
    let mut warnings = clock_warnings(&fp.clock);
    warnings.extend(timing_warning(opts));
    Ok((fp.samples, notes, warnings))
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
    let (accel, notes) = accel_choice(accel, opts);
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
    second_pass(path, read, &fp, accel, |k0, c| {
        sv.push(k0, c);
        Ok(())
    })?;
    let (stations, t0) = sv.finish();
    Ok(LongSurvey {
        stations,
        t0,
        notes,
        warnings: clock_warnings(&fp.clock)
            .into_iter()
            .chain(timing_warning(opts))
            .collect(),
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

//! Errors of the session preparation (clock, statics, accelerometer fit, sections).

use std::path::PathBuf;

/// An error preparing a log. Every variant names the file or log, the section or option
/// and what was expected; [`SessionError::is_bad_input`] tells the user's problems from
/// ours.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// A file could not be read (message from the operating system).
    #[error("{}: cannot read: {msg}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's message.
        msg: String,
    },

    /// A section file is not valid JSON.
    #[error("{file}: line {line}, column {column}: invalid JSON: {msg}")]
    SectionsJson {
        /// The section file.
        file: String,
        /// Line, 1-based.
        line: usize,
        /// Column, 1-based.
        column: usize,
        /// The parser's message.
        msg: String,
    },

    /// A section file, or one of its sections, has the wrong shape or a bad field.
    #[error("{file}: section `{section}`: field `{field}`: expected {expected}, found {found}")]
    SectionField {
        /// The section file.
        file: String,
        /// The section's name (`<top level>` for the file itself).
        section: String,
        /// The field (`start`, `end`, `kind`, `axis`, `angle_deg`, or `<section>`).
        field: String,
        /// What was expected, e.g. `a sample index (integer >= 0)`.
        expected: String,
        /// What was found (JSON text, possibly shortened).
        found: String,
    },

    /// A section with `start >= end` (the range is `[start, end)`, end exclusive).
    #[error(
        "{file}: section `{section}`: empty range: start {start} >= end {end} (end is exclusive)"
    )]
    SectionEmpty {
        /// The section file.
        file: String,
        /// The section's name.
        section: String,
        /// First sample.
        start: usize,
        /// One past the last sample.
        end: usize,
    },

    /// A section that reaches past the end of the log.
    #[error(
        "{file}: section `{section}`: end {end} is beyond the log's {len} samples \
         (expected end <= {len})"
    )]
    SectionOutOfRange {
        /// The section file.
        file: String,
        /// The section's name.
        section: String,
        /// One past the last sample.
        end: usize,
        /// Number of samples of the log.
        len: usize,
    },

    /// Two sections share samples.
    #[error(
        "{file}: sections `{first}` [{first_start}, {first_end}) and `{second}` \
         [{second_start}, {second_end}) overlap (expected disjoint ranges)"
    )]
    SectionsOverlap {
        /// The section file.
        file: String,
        /// The earlier section.
        first: String,
        /// Its start.
        first_start: usize,
        /// Its end (exclusive).
        first_end: usize,
        /// The later section.
        second: String,
        /// Its start.
        second_start: usize,
        /// Its end (exclusive).
        second_end: usize,
    },

    /// A section whose name is not one of the known names and that has no `kind`.
    #[error(
        "{file}: section `{section}`: unknown name and no `kind` (known names: x_p, x_a, y_p, \
         y_a, z_p, z_a, x_rot, y_rot, z_rot; otherwise give \"kind\": \"static\" or \"rotation\")"
    )]
    SectionUnknown {
        /// The section file.
        file: String,
        /// The section's name.
        section: String,
    },

    /// A rotation section without its axis.
    #[error("{file}: section `{section}`: a rotation needs \"axis\": \"x\", \"y\" or \"z\"")]
    SectionNoAxis {
        /// The section file.
        file: String,
        /// The section's name.
        section: String,
    },

    /// An option out of its valid range.
    #[error("invalid option `{option}` = {value}: expected {expected}")]
    InvalidOption {
        /// The option's name, e.g. `StaticOptions::window_s`.
        option: String,
        /// The value given.
        value: String,
        /// What is valid, e.g. `a finite number > 0 s`.
        expected: String,
    },

    /// A log that breaks the `ImuLog` invariants or is too short for a step.
    #[error("{log}: {reason}")]
    BadLog {
        /// The log's name (file, or `<memory>`).
        log: String,
        /// What is wrong and what was expected.
        reason: String,
    },

    /// A sample range outside the log.
    #[error("{log}: sample range [{start}, {end}) is not inside the log's {len} samples")]
    RangeOutOfLog {
        /// The log's name.
        log: String,
        /// First sample.
        start: usize,
        /// One past the last sample.
        end: usize,
        /// Number of samples of the log.
        len: usize,
    },

    /// The log has no static part to measure the noise floor or find poses from.
    #[error("{log}: no static part found: {reason}")]
    NoStatics {
        /// The log's name.
        log: String,
        /// Why, and what to try.
        reason: String,
    },

    /// Too few static poses for the accelerometer fit.
    #[error("accelerometer fit: {found} static poses, at least {needed} needed ({what})")]
    TooFewPoses {
        /// Poses given.
        found: usize,
        /// Poses needed.
        needed: usize,
        /// For what.
        what: String,
    },

    /// The poses do not determine even the smallest accelerometer model.
    #[error("accelerometer fit: not determined from {poses} poses: {reason}")]
    AccelNotDetermined {
        /// Poses used.
        poses: usize,
        /// Which parameters are not determined and why.
        reason: String,
    },

    /// The time stamps are not a uniform clock, so they cannot be fitted as one.
    #[error("{log}: time stamps are not a uniform clock: {reason}")]
    ClockNotUniform {
        /// The log's name.
        log: String,
        /// What was seen, with times.
        reason: String,
    },

    /// A report applied to a different log than the one it was made from.
    #[error("{log}: the {what} was made from a log of {expected} samples, this one has {found}")]
    LogMismatch {
        /// The log's name.
        log: String,
        /// Which report, e.g. `clock fit`.
        what: String,
        /// Samples of the analysed log.
        expected: usize,
        /// Samples of this log.
        found: usize,
    },

    /// A numerical step failed where it should not (a bug, not the user's input).
    #[error("internal error: {0}")]
    Internal(String),
}

impl SessionError {
    /// True for everything the user can fix (files, options, logs, poses); false only for
    /// [`SessionError::Internal`].
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, SessionError::Internal(_))
    }
}

/// `Err(InvalidOption)` unless `ok`.
pub(crate) fn check_opt(
    ok: bool,
    option: &str,
    value: impl std::fmt::Display,
    expected: &str,
) -> Result<(), SessionError> {
    if ok {
        Ok(())
    } else {
        Err(SessionError::InvalidOption {
            option: option.into(),
            value: value.to_string(),
            expected: expected.into(),
        })
    }
}

/// Check the `ImuLog` length invariants this module relies on (equal lengths, at least
/// `min` samples, strictly increasing finite times).
pub(crate) fn check_log(log: &crate::imu::ImuLog, min: usize) -> Result<(), SessionError> {
    let bad = |reason: String| {
        Err(SessionError::BadLog {
            log: log.name(),
            reason,
        })
    };
    let n = log.t.len();
    if log.gyro.len() != n || log.accel.len() != n {
        return bad(format!(
            "columns differ in length (t {n}, gyro {}, accel {}); expected equal lengths",
            log.gyro.len(),
            log.accel.len()
        ));
    }
    if n < min {
        return bad(format!("only {n} samples; at least {min} are needed"));
    }
    if let Some(t0) = log.t.first().filter(|t| !t.is_finite()) {
        return bad(format!("time of sample 0 is not finite ({t0})"));
    }
    if let Some(k) = (1..n).find(|&k| !log.t[k].is_finite() || log.t[k] <= log.t[k - 1]) {
        return bad(format!(
            "time does not increase at sample {k} ({} after {}); expected strictly increasing \
             finite times",
            log.t[k],
            log.t[k - 1]
        ));
    }
    Ok(())
}

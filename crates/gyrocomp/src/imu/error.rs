//! Errors reading and writing IMU logs.

use crate::spelling::opt;
use std::path::PathBuf;

/// An error reading or writing an IMU log. Every variant names the file; parse errors
/// name the line (1-based, the header is line 1) and the column.
///
/// All variants except [`ImuError::Io`] and [`ImuError::InvalidLog`] (a caller's bug on
/// writing) are problems with the content of the user's file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImuError {
    /// The file could not be read or written (message from the operating system).
    #[error("{}: {msg}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed, e.g. `cannot read: No such file or directory (os error 2)`.
        msg: String,
    },

    /// The file is empty (or holds only blank lines): there is no header row.
    #[error("{file}: empty file: no header row (expected e.g. `t,gx,gy,gz,ax,ay,az`)")]
    Empty {
        /// The file.
        file: String,
    },

    /// A required column is missing from the header.
    #[error(
        "{file}: line {line}: missing required column `{column}` ({what}); accepted names \
         (case-insensitive): {accepted}; found columns: {found}{hint}"
    )]
    MissingColumn {
        /// The file.
        file: String,
        /// The header's line (1 unless a preamble comes first).
        line: u64,
        /// Canonical name of the missing column, e.g. `gx`.
        column: String,
        /// What the column holds, e.g. `gyro x` (boxed, as the lists: the error stays
        /// small).
        what: Box<str>,
        /// The accepted names, comma-separated (boxed: the error stays small).
        accepted: Box<str>,
        /// The header's columns, comma-separated.
        found: Box<str>,
        /// What to do about it, when the header shows (e.g. another separator); empty
        /// or a sentence starting with `. `.
        hint: Box<str>,
    },

    /// Two header columns give the same quantity, so the reader cannot choose.
    #[error(
        "{file}: line 1: columns `{first}` and `{second}` both give {what}; remove or rename one"
    )]
    DuplicateColumn {
        /// The file.
        file: String,
        /// The quantity, e.g. `gyro x` or `time (s)`.
        what: String,
        /// The first column's header.
        first: String,
        /// The second column's header.
        second: String,
    },

    /// A unit in a column's name contradicts an explicit unit option.
    #[error(
        "{file}: line 1: column `{column}` is in {header_unit} by its name, but {flag} was given"
    )]
    UnitConflict {
        /// The file.
        file: String,
        /// The column's header.
        column: String,
        /// The unit the name declares, e.g. `rad/s`.
        header_unit: String,
        /// The option given, as [`opt`] writes it (``option `gyro_unit=deg/s` ``).
        flag: String,
    },

    /// A cell is not a number (or is empty).
    #[error("{file}: line {line}, column `{column}`: not a number: {value:?}")]
    NotNumeric {
        /// The file.
        file: String,
        /// Line, 1-based (the header is line 1).
        line: u64,
        /// The column's header.
        column: String,
        /// The cell's text (trimmed, possibly shortened).
        value: String,
    },

    /// A cell is NaN or infinite (including numbers too large for f64).
    #[error("{file}: line {line}, column `{column}`: value is not finite: {value:?}")]
    NotFinite {
        /// The file.
        file: String,
        /// Line, 1-based (the header is line 1).
        line: u64,
        /// The column's header.
        column: String,
        /// The cell's text (trimmed, possibly shortened).
        value: String,
    },

    /// A row has a different number of fields than the header.
    #[error("{file}: line {line}: {found} fields, but the header has {expected}")]
    FieldCount {
        /// The file.
        file: String,
        /// Line, 1-based (the header is line 1).
        line: u64,
        /// Number of header columns.
        expected: usize,
        /// Number of fields in this row.
        found: usize,
    },

    /// The file ends inside its last line: no newline after it, and fewer fields or
    /// fewer decimals in its last number than the lines before (a logger stopped while
    /// writing).
    #[error(
        "{file}: line {line}, column {column}: the file ends inside this line ({what}): \
         the log was cut while being written; delete the line or complete it"
    )]
    CutLine {
        /// The file.
        file: String,
        /// Line, 1-based.
        line: u64,
        /// The column the line ends in (1-based).
        column: usize,
        /// What shows the cut, e.g. "5 of 7 fields" or "2 decimals where every line
        /// before has 6".
        what: String,
    },

    /// The time does not strictly increase from one row to the next.
    #[error(
        "{file}: line {line}, column `{column}`: time does not increase: {value} after {prev} \
         (on the previous row)"
    )]
    NonIncreasingTime {
        /// The file.
        file: String,
        /// Line of the offending row, 1-based (the header is line 1).
        line: u64,
        /// The time column's header.
        column: String,
        /// The previous row's value, in the column's own unit.
        prev: f64,
        /// This row's value, in the column's own unit.
        value: f64,
    },

    /// Fewer samples than [`crate::imu::MIN_SAMPLES`].
    #[error("{file}: only {found} samples; at least {min} are needed")]
    TooFewSamples {
        /// The file.
        file: String,
        /// Number of samples read.
        found: usize,
        /// The minimum.
        min: usize,
    },

    /// The file has no time column in seconds and no sample rate was given.
    #[error("{file}: {reason}; give the sample rate with {}", opt("rate_hz"))]
    RateRequired {
        /// The file.
        file: String,
        /// Why, e.g. `no time column (accepted: t, time, ...)`.
        reason: String,
    },

    /// A declared rate together with a time column in seconds: one of the two is wrong.
    #[error(
        "{file}: the file has a time column in seconds (`{column}`) and {rate} was given: \
         give {rate} only for files without one (or with a sample index)",
        rate = opt("rate_hz")
    )]
    RateConflict {
        /// The file.
        file: String,
        /// The time column's header.
        column: String,
    },

    /// A time step outside the physical range.
    #[error(
        "{file}: line {line}: column `{column}`: time step {step:e} s is outside \
         [{min:e}, {max:e}] s ({}, {}): a clock in another unit, a corrupt cell, or a hole \
         that makes this two logs",
        opt("min_step_s"),
        opt("max_step_s")
    )]
    ImplausibleStep {
        /// The file.
        file: String,
        /// Line of the later sample.
        line: u64,
        /// The time column.
        column: String,
        /// The step, s.
        step: f64,
        /// Shortest accepted, s.
        min: f64,
        /// Longest accepted, s.
        max: f64,
    },

    /// An accelerometer value beyond any sensor's range.
    #[error(
        "{file}: line {line}: column `{column}`: accelerometer value {value:e} m/s^2 is beyond \
         {limit} m/s^2 ({:.0} g, {}): check the unit ({}: m/s2 or g), the scale, or the \
         cell",
        .limit / super::log::G0,
        opt("max_accel_g"),
        opt("accel_unit")
    )]
    ImplausibleAccel {
        /// The file.
        file: String,
        /// Line.
        line: u64,
        /// Column header.
        column: String,
        /// The value, m/s².
        value: f64,
        /// The limit, m/s².
        limit: f64,
    },

    /// The declared sample rate is not a finite number > 0.
    #[error(
        "{file}: invalid sample rate {rate} Hz ({}): it must be a finite number > 0",
        opt("rate_hz")
    )]
    InvalidRate {
        /// The file.
        file: String,
        /// The rate given.
        rate: f64,
    },

    /// A reading option out of its range (raw-count scale or offset).
    #[error("{file}: invalid {} {value}: it must be {expected}", opt(option))]
    InvalidOption {
        /// The file.
        file: String,
        /// The option's name (`zero_offset`).
        option: &'static str,
        /// The value given.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },

    /// Two files of one log (imu_tk's pair) that do not match row for row.
    #[error("{file}: {msg}")]
    PairMismatch {
        /// The files.
        file: String,
        /// What does not match, with the line.
        msg: String,
    },

    /// The accelerometer norm is far from g everywhere (median outside [0.5 g, 2 g]):
    /// most likely a wrong unit.
    #[error(
        "{file}: the accelerometer norm is far from g everywhere: median {median:.4} m/s^2 \
         ({median_g:.4} g), expected 0.5 g to 2 g; {hint}",
        median_g = median / super::log::G0
    )]
    AccelNotGravity {
        /// The file.
        file: String,
        /// Median accelerometer norm after unit conversion, m/s^2.
        median: f64,
        /// What to try, e.g. `the values look like g: try --accel-unit g`.
        hint: String,
    },

    /// A gyro rate far beyond any MEMS gyro's range: most likely deg/s read as rad/s.
    #[error(
        "{file}: line {line}, column `{column}`: gyro rate {max} rad/s (after unit \
         conversion) is beyond any MEMS gyro range (limit {limit} rad/s, about 2900 deg/s); \
         {hint}"
    )]
    GyroOutOfRange {
        /// The file.
        file: String,
        /// Line of the largest |rate|, 1-based (the header is line 1).
        line: u64,
        /// The column holding it.
        column: String,
        /// The largest |rate| found (signed), after unit conversion, rad/s.
        max: f64,
        /// The limit, rad/s.
        limit: f64,
        /// What to try, e.g. `the values look like deg/s: try --gyro-unit deg/s`.
        hint: String,
    },

    /// The CSV text itself is malformed.
    #[error("{file}: line {line}: CSV error: {msg}")]
    Csv {
        /// The file.
        file: String,
        /// Line, 1-based (the header is line 1).
        line: u64,
        /// The parser's message.
        msg: String,
    },

    /// A log given to the writer breaks the [`crate::imu::ImuLog`] invariants (lengths
    /// differ, a value is not finite); nothing was written.
    #[error("{file}: refusing to write an invalid log: {reason}")]
    InvalidLog {
        /// The file that was to be written.
        file: String,
        /// What is wrong.
        reason: String,
    },
}

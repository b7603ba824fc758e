//! IMU logs: the in-memory log type (SI units) and its CSV form.
//!
//! The parts, each importing only those listed before it: `log` ([`ImuLog`]), `options`
//! ([`ReadOptions`]), `error` ([`ImuError`]), `columns` (header names, aliases and unit
//! suffixes), `validate` (whole-log checks: enough samples, gravity, gyro range), `memory`
//! (large vectors on huge pages where the kernel offers them), `parse` (the header, the
//! time source and the rows, each cell checked), `shortest` (a value's shortest
//! round-trip text, as `{:?}` writes it, at ryu's speed), `write` (the canonical CSV,
//! written atomically), `arrays` (a log from numbers in memory, through `parse`'s row
//! checks).
//!
//! Every error names the file, and for content the line (1-based, the header is line 1)
//! and the column ([`ImuError`]).

mod arrays;
mod columns;
mod error;
mod log;
mod memory;
mod options;
mod parse;
mod shortest;
mod timing;
mod validate;
mod write;

pub use arrays::{ArrayColumns, ArrayReader};
pub use error::ImuError;
pub use log::{ImuLog, CHANNEL_NAMES, G0, MIN_SAMPLES};
pub use options::{AccelUnit, GyroTiming, GyroUnit, Plausibility, ReadOptions};
pub use parse::{read_csv, read_csv_bounded, read_csv_str, read_imu_tk_pair, Bounded, LogChunks};
#[doc(hidden)]
pub use parse::{read_csv_str_by_csv_crate, read_csv_str_in_blocks};
pub use shortest::push_shortest;
pub use timing::{context_samples, median_step, retime_gyro, retimed, GyroLag};
pub use write::{header_of, write_chunk, write_csv};

#[cfg(test)]
mod tests;

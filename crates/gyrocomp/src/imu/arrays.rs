//! A log from numbers already in memory (numpy arrays, a data frame's columns): the same
//! checks, conversions and messages as a CSV file's rows ([`super::parse`]), without the
//! text.
//!
//! The arrays stand for a CSV file with the canonical header (`t`, `gx gy gz`, `ax ay
//! az`, then optionally `mx my mz`, `temp_c`, `md`): the reading options apply as they
//! do to such a file (`gyro_unit`, `accel_unit`, the raw-count scales, `rate_hz` for
//! arrays without `t`), each row goes through the reader's row checks (every value
//! finite, time strictly increasing with a plausible step, the accelerometer within
//! range), and the whole log through its whole-log checks (enough samples, an
//! accelerometer that reads gravity, gyro rates within any MEMS range). In messages the
//! columns are named as arrays (`gyro[:, 0]`) and `line N` is row N of the arrays
//! (0-based).

use super::columns::{parse_header, Layout};
use super::error::ImuError;
use super::log::ImuLog;
use super::options::ReadOptions;
use super::parse::{check_options, RowColumns, Rows};
use super::validate::validate;
use std::path::PathBuf;

/// Which optional arrays a log has besides gyro and accelerometer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ArrayColumns {
    /// Sample times, s (without them, `t = row / rate_hz`).
    pub time: bool,
    /// Magnetometer x, y, z.
    pub mag: bool,
    /// Temperature, deg C.
    pub temp: bool,
    /// Measured depth, m.
    pub depth: bool,
}

impl ArrayColumns {
    /// The values of one row, in the order [`ArrayReader::push`] takes them: `t` (when
    /// present), gyro x y z, accelerometer x y z, then mag x y z, temp, md when present.
    pub fn width(&self) -> usize {
        6 + usize::from(self.time)
            + 3 * usize::from(self.mag)
            + usize::from(self.temp)
            + usize::from(self.depth)
    }

    /// The canonical header the arrays stand for, and each column's name in messages.
    fn header(&self) -> Vec<(&'static str, &'static str)> {
        let mut h = Vec::with_capacity(self.width());
        if self.time {
            h.push(("t", "t"));
        }
        h.extend([
            ("gx", "gyro[:, 0]"),
            ("gy", "gyro[:, 1]"),
            ("gz", "gyro[:, 2]"),
            ("ax", "accel[:, 0]"),
            ("ay", "accel[:, 1]"),
            ("az", "accel[:, 2]"),
        ]);
        if self.mag {
            h.extend([
                ("mx", "mag[:, 0]"),
                ("my", "mag[:, 1]"),
                ("mz", "mag[:, 2]"),
            ]);
        }
        if self.temp {
            h.push(("temp_c", "temp_c"));
        }
        if self.depth {
            h.push(("md", "md"));
        }
        h
    }
}

/// Builds an [`ImuLog`] row by row from numbers (module docs).
///
/// ```
/// use gyrocomp::imu::{ArrayColumns, ArrayReader, ReadOptions};
/// let cols = ArrayColumns { time: true, ..Default::default() };
/// let mut r = ArrayReader::new("<arrays>", cols, 20, &ReadOptions::default())?;
/// for i in 0..20 {
///     r.push(&[i as f64 * 0.01, 0.0, 0.0, 0.1, 0.0, 0.0, -9.81])?;
/// }
/// let log = r.finish()?;
/// assert_eq!(log.len(), 20);
/// # Ok::<(), gyrocomp::imu::ImuError>(())
/// ```
pub struct ArrayReader<'a> {
    name: &'a str,
    layout: Layout,
    rows: Rows,
    opts: ReadOptions,
    next: u64,
}

impl<'a> ArrayReader<'a> {
    /// A reader of `capacity` rows (a hint) of the arrays `columns`, named `name` in
    /// messages and in the log's `source`, under the reading options `opts`.
    pub fn new(
        name: &'a str,
        columns: ArrayColumns,
        capacity: usize,
        opts: &ReadOptions,
    ) -> Result<Self, ImuError> {
        check_options(name, opts)?;
        let header = columns.header();
        let names: Vec<String> = header.iter().map(|(h, _)| h.to_string()).collect();
        let mut layout = parse_header(&names, name, opts)?;
        // the columns named as arrays in messages
        let shown = |idx: usize| header[idx].1.to_string();
        for c in [&mut layout.time, &mut layout.temp, &mut layout.depth]
            .into_iter()
            .chain(layout.gyro.iter_mut())
            .chain(layout.accel.iter_mut())
            .chain(layout.mag.iter_mut())
            .flatten()
        {
            c.header = shown(c.idx);
        }
        let cols = RowColumns::new(&layout, name, opts)?;
        let rows = Rows::new(cols, name, header.len(), opts.limits, capacity);
        Ok(Self {
            name,
            layout,
            rows,
            opts: *opts,
            next: 0,
        })
    }

    /// The next row: [`ArrayColumns::width`] values in its order.
    pub fn push(&mut self, values: &[f64]) -> Result<(), ImuError> {
        self.rows.push_values(values, self.next)?;
        self.next += 1;
        Ok(())
    }

    /// The log, after the whole-log checks.
    pub fn finish(self) -> Result<ImuLog, ImuError> {
        let (mut log, peak) = self.rows.finish();
        validate(&log, &self.layout, peak, self.name, &self.opts)?;
        log.source = Some(PathBuf::from(self.name));
        Ok(log)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::{read_csv_str, GyroUnit};

    fn text_and_rows(n: usize) -> (String, Vec<[f64; 8]>) {
        let mut text = String::from("t,gx,gy,gz,ax,ay,az,temp_c\n");
        let mut rows = Vec::new();
        for i in 0..n {
            let r = [
                0.01 * i as f64 + 3.0,
                0.1 * (i as f64).sin(),
                -0.3,
                0.017,
                0.12,
                -0.05 * i as f64 / n as f64,
                -9.79,
                25.0 + 0.001 * i as f64,
            ];
            text.push_str(&r.map(|v| format!("{v:?}")).join(","));
            text.push('\n');
            rows.push(r);
        }
        (text, rows)
    }

    fn from_rows(rows: &[[f64; 8]], opts: &ReadOptions) -> Result<ImuLog, ImuError> {
        let cols = ArrayColumns {
            time: true,
            temp: true,
            ..Default::default()
        };
        let mut r = ArrayReader::new("x.csv", cols, rows.len(), opts)?;
        for row in rows {
            r.push(row)?;
        }
        r.finish()
    }

    #[test]
    fn arrays_give_the_csv_readers_log() {
        let (text, rows) = text_and_rows(50);
        for unit in [GyroUnit::RadPerS, GyroUnit::DegPerS] {
            let opts = ReadOptions {
                gyro_unit: unit,
                ..ReadOptions::default()
            };
            let a = from_rows(&rows, &opts).unwrap();
            let b = read_csv_str(&text, "x.csv", &opts).unwrap();
            assert_eq!(a, b);
        }
    }

    #[test]
    fn the_readers_checks_name_the_array_and_row() {
        let (_, mut rows) = text_and_rows(50);
        rows[7][2] = f64::NAN;
        let e = from_rows(&rows, &ReadOptions::default()).unwrap_err();
        assert!(matches!(e, ImuError::NotFinite { line: 7, .. }), "{e:?}");
        assert!(e.to_string().contains("gyro[:, 1]"), "{e}");
        let (_, mut rows) = text_and_rows(50);
        rows[9][0] = rows[8][0];
        let e = from_rows(&rows, &ReadOptions::default()).unwrap_err();
        assert!(
            matches!(e, ImuError::NonIncreasingTime { line: 9, .. }),
            "{e:?}"
        );
        let (_, rows) = text_and_rows(5);
        let e = from_rows(&rows, &ReadOptions::default()).unwrap_err();
        assert!(matches!(e, ImuError::TooFewSamples { found: 5, .. }));
        let (_, mut rows) = text_and_rows(50);
        for r in &mut rows {
            r[6] /= 9.80665;
        }
        let e = from_rows(&rows, &ReadOptions::default()).unwrap_err();
        assert!(e.to_string().contains("option `accel_unit=g`"), "{e}");
    }

    #[test]
    fn a_row_of_the_wrong_width_is_refused() {
        let cols = ArrayColumns::default();
        let opts = ReadOptions {
            rate_hz: Some(100.0),
            ..ReadOptions::default()
        };
        let mut r = ArrayReader::new("a", cols, 0, &opts).unwrap();
        assert!(matches!(
            r.push(&[0.0; 7]),
            Err(ImuError::FieldCount { found: 7, .. })
        ));
        let e = ArrayReader::new("a", cols, 0, &ReadOptions::default()).err();
        assert!(matches!(e, Some(ImuError::RateRequired { .. })), "{e:?}");
    }
}

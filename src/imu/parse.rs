//! Reading a CSV log: the header row, the time source, the sample rows, each cell
//! checked (file, line and column in every error); whole-log checks follow in
//! [`super::validate`].
//!
//! The first non-blank line is the header; every later non-blank line is one sample.
//! Headers and cells are trimmed. Time, in order:
//! - `rate_hz` given and a sample-index column present: `t = index / rate`;
//! - `rate_hz` given with a time column in seconds: [`ImuError::RateConflict`];
//! - `rate_hz` given otherwise: `t = row / rate`, row = 0, 1, 2, ... over the samples;
//! - no `rate_hz`, a time column in seconds: that column (converted from ms/µs/ns);
//! - no `rate_hz` and only a sample index, or no time column: [`ImuError::RateRequired`].

use super::columns::{accepted_list, parse_header, Col, Layout, Role};
use super::error::ImuError;
use super::log::ImuLog;
use super::options::ReadOptions;
use super::validate::validate;
use std::path::{Path, PathBuf};

/// Read and validate a log from a CSV file.
pub fn read_csv(path: &Path, opts: &ReadOptions) -> Result<ImuLog, ImuError> {
    let bytes = std::fs::read(path).map_err(|e| ImuError::Io {
        path: path.to_path_buf(),
        msg: format!("cannot read: {e}"),
    })?;
    let name = path.display().to_string();
    let mut log = read_bytes(&bytes, &name, opts)?;
    log.source = Some(path.to_path_buf());
    Ok(log)
}

/// Read and validate a log from CSV text; `name` is used in messages (and as the log's
/// `source`, unless empty).
pub fn read_csv_str(text: &str, name: &str, opts: &ReadOptions) -> Result<ImuLog, ImuError> {
    let mut log = read_bytes(text.as_bytes(), name, opts)?;
    log.source = (!name.is_empty()).then(|| PathBuf::from(name));
    Ok(log)
}

/// Column name used in messages when the time is the row number over the rate.
const ROW_NUMBER: &str = "<row number>";

/// How sample times are obtained.
enum TimeSource {
    /// A column in seconds (after the column's own conversion).
    Seconds(Col),
    /// A sample-index column divided by the rate.
    Index(Col, f64),
    /// The row number divided by the rate.
    Row(f64),
}

/// The columns a row is read from.
struct RowColumns {
    time: TimeSource,
    gyro: Vec<Col>,
    accel: Vec<Col>,
    mag: Option<Vec<Col>>,
    temp: Option<Col>,
}

fn read_bytes(bytes: &[u8], file: &str, opts: &ReadOptions) -> Result<ImuLog, ImuError> {
    if let Some(rate) = opts.rate_hz {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(ImuError::InvalidRate {
                file: file.into(),
                rate,
            });
        }
    }
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = read_header(&mut rdr, file)?;
    let layout = parse_header(&headers, file, opts)?;
    let cols = RowColumns {
        time: time_source(&layout, file, opts)?,
        gyro: layout.gyro.iter().flatten().cloned().collect(),
        accel: layout.accel.iter().flatten().cloned().collect(),
        mag: layout.mag[0]
            .as_ref()
            .map(|_| layout.mag.iter().flatten().cloned().collect()),
        temp: layout.temp.clone(),
    };
    let (log, lines) = read_rows(&mut rdr, bytes, file, headers.len(), &cols, &opts.limits)?;
    validate(&log, &layout, &lines, file, opts)?;
    Ok(log)
}

fn csv_error(e: csv::Error, file: &str, fallback: u64) -> ImuError {
    ImuError::Csv {
        file: file.into(),
        line: e.position().map_or(fallback, |p| p.line()),
        msg: e.to_string(),
    }
}

fn is_blank(r: &csv::ByteRecord) -> bool {
    r.iter().all(|f| f.is_empty())
}

/// The header: the first non-blank record.
fn read_header(rdr: &mut csv::Reader<&[u8]>, file: &str) -> Result<Vec<String>, ImuError> {
    let mut rec = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => return Err(ImuError::Empty { file: file.into() }),
            Ok(true) if is_blank(&rec) => continue,
            Ok(true) => {
                return Ok(rec
                    .iter()
                    .map(|f| String::from_utf8_lossy(f).into_owned())
                    .collect())
            }
            Err(e) => return Err(csv_error(e, file, 1)),
        }
    }
}

/// Where the sample times come from (see the module docs for the order).
fn time_source(layout: &Layout, file: &str, opts: &ReadOptions) -> Result<TimeSource, ImuError> {
    match (opts.rate_hz, &layout.index, &layout.time) {
        (Some(rate), Some(ix), _) => Ok(TimeSource::Index(ix.clone(), rate)),
        (Some(_), None, Some(tc)) => Err(ImuError::RateConflict {
            file: file.into(),
            column: tc.header.clone(),
        }),
        (Some(rate), None, None) => Ok(TimeSource::Row(rate)),
        (None, _, Some(tc)) => Ok(TimeSource::Seconds(tc.clone())),
        (None, Some(ix), None) => Err(ImuError::RateRequired {
            file: file.into(),
            reason: format!(
                "column `{}` is a sample index, not a time in seconds",
                ix.header
            ),
        }),
        (None, None, None) => Err(ImuError::RateRequired {
            file: file.into(),
            reason: format!(
                "no time column (accepted: {}; or a sample index: {})",
                accepted_list(Role::Time),
                accepted_list(Role::Index)
            ),
        }),
    }
}

/// Every sample row, each cell checked; also the physical line of every sample.
fn read_rows(
    rdr: &mut csv::Reader<&[u8]>,
    bytes: &[u8],
    file: &str,
    expected: usize,
    cols: &RowColumns,
    limits: &super::options::Plausibility,
) -> Result<(ImuLog, Vec<u64>), ImuError> {
    let mut log = ImuLog {
        mag: cols.mag.as_ref().map(|_| Vec::new()),
        temp_c: cols.temp.as_ref().map(|_| Vec::new()),
        ..ImuLog::default()
    };
    let mut lines: Vec<u64> = Vec::new();
    // Previous raw time value (column unit) for the non-increasing message.
    let mut prev_raw = f64::NAN;
    let mut lines_seen = LineCounter::new(bytes);
    let mut rec = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let fallback = lines.last().map_or(2, |l| l + 1);
                return Err(csv_error(e, file, fallback));
            }
        }
        if is_blank(&rec) {
            continue;
        }
        let line = lines_seen.line_of(rec.position().map_or(0, |p| p.byte()));
        if rec.len() != expected {
            return Err(ImuError::FieldCount {
                file: file.into(),
                line,
                expected,
                found: rec.len(),
            });
        }
        let row = Row {
            rec: &rec,
            file,
            line,
        };
        let (t, raw) = row.time(&cols.time, log.len())?;
        if let Some(&t_prev) = log.t.last() {
            if t <= t_prev {
                return Err(ImuError::NonIncreasingTime {
                    file: file.into(),
                    line,
                    column: time_column_name(&cols.time),
                    prev: prev_raw,
                    value: raw,
                });
            }
            let step = t - t_prev;
            if !(limits.min_step_s..=limits.max_step_s).contains(&step) {
                return Err(ImuError::ImplausibleStep {
                    file: file.into(),
                    line,
                    column: time_column_name(&cols.time),
                    step,
                    min: limits.min_step_s,
                    max: limits.max_step_s,
                });
            }
        }
        let g = row.vec3(&cols.gyro)?;
        let a = row.vec3(&cols.accel)?;
        if let Some(c) = a.iter().position(|v| v.abs() > limits.max_accel_m_s2) {
            return Err(ImuError::ImplausibleAccel {
                file: file.into(),
                line,
                column: cols.accel[c].header.clone(),
                value: a[c],
                limit: limits.max_accel_m_s2,
            });
        }
        if let (Some(c), Some(out)) = (&cols.mag, log.mag.as_mut()) {
            out.push(row.vec3(c)?);
        }
        if let (Some(c), Some(out)) = (&cols.temp, log.temp_c.as_mut()) {
            out.push(row.si(c)?);
        }
        log.t.push(t);
        log.gyro.push(g);
        log.accel.push(a);
        lines.push(line);
        prev_raw = raw;
    }
    Ok((log, lines))
}

fn time_column_name(time: &TimeSource) -> String {
    match time {
        TimeSource::Seconds(c) | TimeSource::Index(c, _) => c.header.clone(),
        TimeSource::Row(_) => ROW_NUMBER.to_string(),
    }
}

/// One sample row being read.
struct Row<'a> {
    rec: &'a csv::ByteRecord,
    file: &'a str,
    line: u64,
}

impl Row<'_> {
    /// The raw value of a column (`idx < expected == rec.len()`, so the field exists).
    fn raw(&self, c: &Col) -> Result<f64, ImuError> {
        let cell = self.rec.get(c.idx).unwrap_or(b"");
        parse_cell(cell, self.file, self.line, &c.header)
    }

    /// A converted value must stay finite too (e.g. 1e308 g, or a tiny rate).
    fn finite(&self, column: &str, raw: f64, si: f64) -> Result<f64, ImuError> {
        if si.is_finite() {
            Ok(si)
        } else {
            Err(ImuError::NotFinite {
                file: self.file.into(),
                line: self.line,
                column: column.into(),
                value: format!("{raw} (becomes {si} in SI units)"),
            })
        }
    }

    /// The value of a column in SI units.
    fn si(&self, c: &Col) -> Result<f64, ImuError> {
        let raw = self.raw(c)?;
        self.finite(&c.header, raw, c.convert(raw))
    }

    /// Three columns in SI units.
    fn vec3(&self, cols: &[Col]) -> Result<[f64; 3], ImuError> {
        let mut v = [0.0; 3];
        for (slot, c) in v.iter_mut().zip(cols) {
            *slot = self.si(c)?;
        }
        Ok(v)
    }

    /// The sample time (s) and the raw value it came from; `row` counts the samples
    /// read so far.
    fn time(&self, time: &TimeSource, row: usize) -> Result<(f64, f64), ImuError> {
        let (t, raw) = match time {
            TimeSource::Seconds(c) => {
                let raw = self.raw(c)?;
                (c.convert(raw), raw)
            }
            TimeSource::Index(c, rate) => {
                let raw = self.raw(c)?;
                (raw / rate, raw)
            }
            TimeSource::Row(rate) => (row as f64 / rate, row as f64),
        };
        Ok((self.finite(&time_column_name(time), raw, t)?, raw))
    }
}

fn parse_cell(bytes: &[u8], file: &str, line: u64, column: &str) -> Result<f64, ImuError> {
    let shorten = |s: &str| -> String {
        if s.chars().count() > 40 {
            let mut t: String = s.chars().take(40).collect();
            t.push_str("...");
            t
        } else {
            s.to_string()
        }
    };
    let Ok(text) = std::str::from_utf8(bytes) else {
        return Err(ImuError::NotNumeric {
            file: file.into(),
            line,
            column: column.into(),
            value: shorten(&String::from_utf8_lossy(bytes)),
        });
    };
    // Quotes after leading blanks are not CSV quotes; accept `"1.5"` there too.
    let text = text
        .strip_prefix('"')
        .and_then(|t| t.strip_suffix('"'))
        .map_or(text, str::trim);
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(ImuError::NotFinite {
            file: file.into(),
            line,
            column: column.into(),
            value: shorten(text),
        }),
        Err(_) => Err(ImuError::NotNumeric {
            file: file.into(),
            line,
            column: column.into(),
            value: shorten(text),
        }),
    }
}

/// Physical line numbers (1-based) from byte offsets, computed incrementally. (The csv
/// crate's own line numbers drift with CRLF and blank lines; its record offsets point at
/// the terminator before the record, which is skipped here.)
struct LineCounter<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u64,
}

impl<'a> LineCounter<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        LineCounter {
            bytes,
            pos: 0,
            line: 1,
        }
    }

    /// The line of the record whose position is `offset` (offsets must not decrease).
    fn line_of(&mut self, offset: u64) -> u64 {
        let n = self.bytes.len();
        let mut p = usize::try_from(offset).unwrap_or(n).clamp(self.pos, n);
        while p < n && matches!(self.bytes[p], b'\r' | b'\n') {
            p += 1;
        }
        let newlines = self.bytes[self.pos..p]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        self.line += newlines as u64;
        self.pos = p;
        self.line
    }
}

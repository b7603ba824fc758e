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
//!
//! **Two paths, one result.** A file is streamed in blocks of [`BLOCK`] bytes and its
//! lines split by hand (`,` between fields, `\n` or `\r\n` between rows): the file is
//! never held whole, and the log is the only thing that grows with it (56 bytes a sample
//! without magnetometer and temperature). Only the CSV that needs a real CSV parser falls
//! back to the `csv` crate over the whole file: a quote `"` in a data row, or a lone `\r`
//! line end. Both paths feed the same row checks ([`Rows`]), so they accept and reject the
//! same comma-separated files with the same messages (a test holds them to it on mutated
//! logs).
//!
//! **Other layouts.** A header line may start with `#` (dropped). A header without a
//! comma and with several names makes a whitespace-separated file: runs of blanks or tabs
//! separate the values, and later `#` lines are comments (streaming path only). Raw
//! counts take `gyro_scale`, `accel_scale` and `zero_offset` ([`ReadOptions`]); imu_tk's
//! pair of ASCII files is read by [`read_imu_tk_pair`].

use super::columns::{accepted_list, parse_header, Col, Layout, Role};
use super::error::ImuError;
use super::log::ImuLog;
use super::options::Plausibility;
use super::options::ReadOptions;
use super::validate::{validate, GyroPeak, GYRO_LIMIT_RAD_S};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Bytes read from a file at a time by the streaming path.
pub const BLOCK: usize = 1 << 20;

/// Read and validate a log from a CSV file.
pub fn read_csv(path: &Path, opts: &ReadOptions) -> Result<ImuLog, ImuError> {
    let io = |e: std::io::Error| ImuError::Io {
        path: path.to_path_buf(),
        msg: format!("cannot read: {e}"),
    };
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(io)?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0);
    let mut log = match read_stream(file, size, &name, opts, BLOCK)? {
        Some(log) => log,
        None => {
            let bytes = std::fs::read(path).map_err(io)?;
            read_bytes(&bytes, &name, opts)?
        }
    };
    log.source = Some(path.to_path_buf());
    Ok(log)
}

/// Read and validate a log from CSV text; `name` is used in messages (and as the log's
/// `source`, unless empty).
pub fn read_csv_str(text: &str, name: &str, opts: &ReadOptions) -> Result<ImuLog, ImuError> {
    read_csv_str_in_blocks(text, name, opts, BLOCK)
}

/// Read imu_tk's pair of ASCII files (its `importAsciiData`): the gyro's and the
/// accelerometer's, each line `t x y z` separated by blanks or commas, `#` lines and
/// blank lines skipped, rows matched one to one (the times of a row must agree to a
/// tenth of the median step). The pair then goes through the same checks as a CSV log
/// (units, rate and raw-count options apply); a later message names the pair and the
/// data row plus one as its line.
pub fn read_imu_tk_pair(gyro: &Path, accel: &Path, opts: &ReadOptions) -> Result<ImuLog, ImuError> {
    let g = read_triples(gyro)?;
    let a = read_triples(accel)?;
    let name = format!("{}+{}", gyro.display(), accel.display());
    if g.len() != a.len() {
        return Err(ImuError::PairMismatch {
            file: name,
            msg: format!("{} gyro rows but {} accelerometer rows", g.len(), a.len()),
        });
    }
    let mut steps: Vec<f64> = g.windows(2).map(|w| w[1].1[0] - w[0].1[0]).collect();
    let tol = if steps.is_empty() {
        0.0
    } else {
        let mid = steps.len() / 2;
        0.1 * steps.select_nth_unstable_by(mid, f64::total_cmp).1.abs()
    };
    let mut text = String::with_capacity(g.len() * 120);
    text.push_str("t,gx,gy,gz,ax,ay,az\n");
    for ((gl, gv), (al, av)) in g.iter().zip(&a) {
        if (gv[0] - av[0]).abs() > tol {
            return Err(ImuError::PairMismatch {
                file: name,
                msg: format!(
                    "gyro line {gl} at t = {} but accelerometer line {al} at t = {}: the rows \
                     do not match one to one",
                    gv[0], av[0]
                ),
            });
        }
        text.push_str(&format!(
            "{:?},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            gv[0], gv[1], gv[2], gv[3], av[1], av[2], av[3]
        ));
    }
    let mut log = read_bytes(text.as_bytes(), &name, opts)?;
    log.source = Some(PathBuf::from(name));
    Ok(log)
}

/// The `t x y z` rows of one imu_tk file with their lines.
fn read_triples(path: &Path) -> Result<Vec<(u64, [f64; 4])>, ImuError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ImuError::Io {
        path: path.to_path_buf(),
        msg: format!("cannot read: {e}"),
    })?;
    let mut out = Vec::new();
    for (i, l) in text.lines().enumerate() {
        let line = i as u64 + 1;
        let t = l.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let words: Vec<&str> = t
            .split(|c: char| c == ',' || c.is_ascii_whitespace())
            .filter(|w| !w.is_empty())
            .collect();
        if words.len() != 4 {
            return Err(ImuError::FieldCount {
                file,
                line,
                expected: 4,
                found: words.len(),
            });
        }
        let mut v = [0.0; 4];
        for (k, w) in words.iter().enumerate() {
            let column = ["t", "x", "y", "z"][k];
            v[k] = parse_cell(w.as_bytes(), &file, line, column)?;
        }
        out.push((line, v));
    }
    if out.is_empty() {
        return Err(ImuError::Empty { file });
    }
    Ok(out)
}

/// [`read_csv_str`] with the streaming path's blocks of `block` bytes (for tests of lines
/// that straddle blocks).
#[doc(hidden)]
pub fn read_csv_str_in_blocks(
    text: &str,
    name: &str,
    opts: &ReadOptions,
    block: usize,
) -> Result<ImuLog, ImuError> {
    let mut log = match read_stream(text.as_bytes(), text.len() as u64, name, opts, block.max(1))? {
        Some(log) => log,
        None => read_bytes(text.as_bytes(), name, opts)?,
    };
    log.source = (!name.is_empty()).then(|| PathBuf::from(name));
    Ok(log)
}

/// [`read_csv_str`] through the `csv` crate path alone (for tests that hold the two
/// paths to the same result).
#[doc(hidden)]
pub fn read_csv_str_by_csv_crate(
    text: &str,
    name: &str,
    opts: &ReadOptions,
) -> Result<ImuLog, ImuError> {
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
pub(super) struct RowColumns {
    time: TimeSource,
    gyro: Vec<Col>,
    accel: Vec<Col>,
    mag: Option<Vec<Col>>,
    temp: Option<Col>,
    depth: Option<Col>,
}

impl RowColumns {
    pub(super) fn new(layout: &Layout, file: &str, opts: &ReadOptions) -> Result<Self, ImuError> {
        Ok(RowColumns {
            time: time_source(layout, file, opts)?,
            gyro: layout.gyro.iter().flatten().cloned().collect(),
            accel: layout.accel.iter().flatten().cloned().collect(),
            mag: layout.mag[0]
                .as_ref()
                .map(|_| layout.mag.iter().flatten().cloned().collect()),
            temp: layout.temp.clone(),
            depth: layout.depth.clone(),
        })
    }
}

/// The reading options' own checks: raw-count scales and offset, the declared rate.
pub(super) fn check_options(file: &str, opts: &ReadOptions) -> Result<(), ImuError> {
    let bad = |option, value, expected| {
        Err(ImuError::InvalidOption {
            file: file.into(),
            option,
            value,
            expected,
        })
    };
    for (option, v) in [
        ("--gyro-scale", opts.gyro_scale),
        ("--accel-scale", opts.accel_scale),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v != 0.0) {
                return bad(option, v, "a finite number other than 0");
            }
        }
    }
    if !opts.zero_offset.is_finite() {
        return bad("--zero-offset", opts.zero_offset, "a finite number");
    }
    match opts.rate_hz {
        Some(rate) if !(rate.is_finite() && rate > 0.0) => Err(ImuError::InvalidRate {
            file: file.into(),
            rate,
        }),
        _ => Ok(()),
    }
}

/// The `csv` crate path over a whole file.
fn read_bytes(bytes: &[u8], file: &str, opts: &ReadOptions) -> Result<ImuLog, ImuError> {
    check_options(file, opts)?;
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = read_header(&mut rdr, file)?;
    let layout = parse_header(&headers, file, opts)?;
    let cols = RowColumns::new(&layout, file, opts)?;
    let mut rows = Rows::new(cols, file, headers.len(), opts.limits, 0);
    let mut lines_seen = LineCounter::new(bytes);
    let mut rec = csv::ByteRecord::new();
    let mut last_line = 1;
    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(csv_error(e, file, last_line + 1)),
        }
        if is_blank(&rec) {
            continue;
        }
        let line = lines_seen.line_of(rec.position().map_or(0, |p| p.byte()));
        let cells: Vec<&[u8]> = rec.iter().collect();
        rows.push(&cells, line)?;
        last_line = line;
    }
    let (log, peak) = rows.finish();
    validate(&log, &layout, peak, file, opts)?;
    Ok(log)
}

/// The streaming path (module docs): `Ok(None)` when the file needs the `csv` crate.
/// `size` (bytes, 0 if unknown) sizes the log once, from the first block's line length.
fn read_stream(
    mut src: impl Read,
    size: u64,
    file: &str,
    opts: &ReadOptions,
    block: usize,
) -> Result<Option<ImuLog>, ImuError> {
    check_options(file, opts)?;
    let io = |e: std::io::Error| ImuError::Io {
        path: PathBuf::from(file),
        msg: format!("cannot read: {e}"),
    };
    let mut buf: Vec<u8> = Vec::new();
    let (mut pos, mut line, mut eof, mut first) = (0usize, 0u64, false, true);
    let mut ws = false;
    // the header's layout and the rows read under it, once the header is read
    let mut state: Option<(Layout, Rows)> = None;
    while !eof {
        // keep the unprocessed tail, read one more block
        buf.drain(..pos);
        pos = 0;
        let have = buf.len();
        buf.resize(have + block, 0);
        let mut got = 0;
        while have + got < buf.len() {
            match src.read(&mut buf[have + got..]) {
                Ok(0) => {
                    eof = true;
                    break;
                }
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io(e)),
            }
        }
        buf.truncate(have + got);
        if first && (buf.len() >= 3 || eof) {
            first = false;
            if buf.starts_with(b"\xEF\xBB\xBF") {
                pos = 3;
            }
        }
        if first {
            continue; // fewer than 3 bytes so far: the byte-order mark is undecided
        }
        let data: &[u8] = &buf;
        let mut cells: Vec<&[u8]> = Vec::with_capacity(16);
        // every complete line (and the last one, unterminated, at the end of the file)
        loop {
            let rest = &data[pos..];
            let (end, next) = match memchr::memchr(b'\n', rest) {
                Some(k) => (k, k + 1),
                None if eof && !rest.is_empty() => (rest.len(), rest.len()),
                None => break,
            };
            let text = &rest[..end];
            let text = text.strip_suffix(b"\r").unwrap_or(text);
            if !ws && memchr::memchr(b'\r', text).is_some() {
                return Ok(None);
            }
            pos += next;
            line += 1;
            if ws {
                // whitespace-separated: `#` lines are comments, runs of blanks separate
                let t = text.trim_ascii_start();
                if t.is_empty() || t.starts_with(b"#") {
                    continue;
                }
                split_words(text, &mut cells);
            } else {
                split_cells(text, &mut cells);
                if cells.iter().all(|c| c.is_empty()) {
                    continue;
                }
                if memchr::memchr(b'"', text).is_some() {
                    return Ok(None);
                }
            }
            match state.as_mut() {
                Some((_, r)) => r.push(&cells, line)?,
                None => {
                    // the header: a leading `#` is dropped; without a comma and with
                    // several names, the file is whitespace-separated
                    let h = text.trim_ascii();
                    let h = h.strip_prefix(b"#").unwrap_or(h);
                    split_words(h, &mut cells);
                    ws = !h.contains(&b',') && cells.len() >= 2;
                    if !ws {
                        split_cells(h, &mut cells);
                    }
                    let headers: Vec<String> = cells
                        .iter()
                        .map(|c| String::from_utf8_lossy(c).into_owned())
                        .collect();
                    let layout = parse_header(&headers, file, opts)?;
                    let cols = RowColumns::new(&layout, file, opts)?;
                    // the rows the file holds, from this block's mean line length
                    let tail = &data[pos..];
                    let n = memchr::memchr_iter(b'\n', tail).count();
                    let guess = if n > 0 && size > 0 {
                        (size as f64 * n as f64 / tail.len() as f64 * 1.02) as usize + 16
                    } else {
                        0
                    };
                    let rows = Rows::new(cols, file, headers.len(), opts.limits, guess);
                    state = Some((layout, rows));
                }
            }
        }
    }
    let Some((layout, rows)) = state else {
        return Err(ImuError::Empty { file: file.into() });
    };
    let (log, peak) = rows.finish();
    validate(&log, &layout, peak, file, opts)?;
    Ok(Some(log))
}

/// Split a line at runs of ASCII blanks into words.
fn split_words<'a>(text: &'a [u8], cells: &mut Vec<&'a [u8]>) {
    cells.clear();
    cells.extend(
        text.split(u8::is_ascii_whitespace)
            .filter(|w| !w.is_empty()),
    );
}

/// Split a line at `,` into trimmed cells.
fn split_cells<'a>(text: &'a [u8], cells: &mut Vec<&'a [u8]>) {
    cells.clear();
    cells.extend(text.split(|&b| b == b',').map(<[u8]>::trim_ascii));
}

/// The rows read so far, each checked as it comes: field count, time increasing with a
/// plausible step, every cell a finite number, the accelerometer within range; the
/// largest out-of-range gyro value is kept for [`validate`].
pub(super) struct Rows<'a> {
    cols: RowColumns,
    file: &'a str,
    expected: usize,
    limits: Plausibility,
    log: ImuLog,
    /// Previous raw time value (column unit) for the non-increasing message.
    prev_raw: f64,
    peak: Option<GyroPeak>,
}

impl<'a> Rows<'a> {
    pub(super) fn new(
        cols: RowColumns,
        file: &'a str,
        expected: usize,
        limits: Plausibility,
        capacity: usize,
    ) -> Self {
        let capacity = capacity.min(1 << 31);
        let log = ImuLog {
            t: Vec::with_capacity(capacity),
            gyro: Vec::with_capacity(capacity),
            accel: Vec::with_capacity(capacity),
            mag: cols.mag.as_ref().map(|_| Vec::with_capacity(capacity)),
            temp_c: cols.temp.as_ref().map(|_| Vec::with_capacity(capacity)),
            md: cols.depth.as_ref().map(|_| Vec::with_capacity(capacity)),
            source: None,
        };
        Rows {
            cols,
            file,
            expected,
            limits,
            log,
            prev_raw: f64::NAN,
            peak: None,
        }
    }

    /// One sample row of `cells` at file line `line`.
    fn push(&mut self, cells: &[&[u8]], line: u64) -> Result<(), ImuError> {
        if cells.len() != self.expected {
            return Err(ImuError::FieldCount {
                file: self.file.into(),
                line,
                expected: self.expected,
                found: cells.len(),
            });
        }
        self.push_row(cells, line)
    }

    /// One sample row of numbers, one per header column, at `line` (arrays: the row
    /// index): the same checks as a text row's, after the parse.
    pub(super) fn push_values(&mut self, values: &[f64], line: u64) -> Result<(), ImuError> {
        if values.len() != self.expected {
            return Err(ImuError::FieldCount {
                file: self.file.into(),
                line,
                expected: self.expected,
                found: values.len(),
            });
        }
        self.push_row(values, line)
    }

    /// One sample row whose raw values come from `cells` (text or numbers).
    fn push_row<C: RawValues + ?Sized>(&mut self, cells: &C, line: u64) -> Result<(), ImuError> {
        let (file, cols, limits) = (self.file, &self.cols, &self.limits);
        let row = Row { cells, file, line };
        let log = &mut self.log;
        let (t, raw) = row.time(&cols.time, log.len())?;
        if let Some(&t_prev) = log.t.last() {
            if t <= t_prev {
                return Err(ImuError::NonIncreasingTime {
                    file: file.into(),
                    line,
                    column: time_column_name(&cols.time),
                    prev: self.prev_raw,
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
        if let (Some(c), Some(out)) = (&cols.depth, log.md.as_mut()) {
            out.push(row.si(c)?);
        }
        for (axis, &v) in g.iter().enumerate() {
            if v.abs() > GYRO_LIMIT_RAD_S && self.peak.is_none_or(|p| v.abs() > p.value.abs()) {
                self.peak = Some(GyroPeak {
                    axis,
                    value: v,
                    line,
                });
            }
        }
        log.t.push(t);
        log.gyro.push(g);
        log.accel.push(a);
        self.prev_raw = raw;
        Ok(())
    }

    /// The log (its vectors trimmed to their length when sized too generously) and the
    /// gyro's out-of-range peak.
    pub(super) fn finish(self) -> (ImuLog, Option<GyroPeak>) {
        let mut log = self.log;
        if log.t.capacity() > log.t.len() + log.t.len() / 8 + 16 {
            log.t.shrink_to_fit();
            log.gyro.shrink_to_fit();
            log.accel.shrink_to_fit();
        }
        (log, self.peak)
    }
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
                let mut h: Vec<String> = rec
                    .iter()
                    .map(|f| String::from_utf8_lossy(f).into_owned())
                    .collect();
                // a leading `#` (a commented header line) is dropped
                if let Some(f) = h.first_mut() {
                    if let Some(rest) = f.strip_prefix('#') {
                        *f = rest.trim().to_string();
                    }
                }
                return Ok(h);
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

fn time_column_name(time: &TimeSource) -> String {
    match time {
        TimeSource::Seconds(c) | TimeSource::Index(c, _) => c.header.clone(),
        TimeSource::Row(_) => ROW_NUMBER.to_string(),
    }
}

/// Where a row's raw values come from: the cells of a text row (parsed), or numbers
/// (arrays). Either way a value must be finite.
trait RawValues {
    /// The raw value of column `c` (`c.idx < expected == len`, so it exists).
    fn raw(&self, c: &Col, file: &str, line: u64) -> Result<f64, ImuError>;
}

impl RawValues for [&[u8]] {
    #[inline]
    fn raw(&self, c: &Col, file: &str, line: u64) -> Result<f64, ImuError> {
        let cell = self.get(c.idx).copied().unwrap_or(b"");
        parse_cell(cell, file, line, &c.header)
    }
}

impl RawValues for [f64] {
    #[inline]
    fn raw(&self, c: &Col, file: &str, line: u64) -> Result<f64, ImuError> {
        match self.get(c.idx).copied() {
            Some(v) if v.is_finite() => Ok(v),
            v => Err(ImuError::NotFinite {
                file: file.into(),
                line,
                column: c.header.clone(),
                value: format!("{}", v.unwrap_or(f64::NAN)),
            }),
        }
    }
}

/// One sample row being read.
struct Row<'a, C: ?Sized> {
    cells: &'a C,
    file: &'a str,
    line: u64,
}

impl<C: RawValues + ?Sized> Row<'_, C> {
    /// The raw value of a column.
    #[inline]
    fn raw(&self, c: &Col) -> Result<f64, ImuError> {
        self.cells.raw(c, self.file, self.line)
    }

    /// A converted value must stay finite too (e.g. 1e308 g, or a tiny rate).
    #[inline]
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
    #[inline]
    fn si(&self, c: &Col) -> Result<f64, ImuError> {
        let raw = self.raw(c)?;
        self.finite(&c.header, raw, c.convert(raw))
    }

    /// Three columns in SI units.
    #[inline]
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
        if t.is_finite() {
            return Ok((t, raw)); // (the column's name only for the message)
        }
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

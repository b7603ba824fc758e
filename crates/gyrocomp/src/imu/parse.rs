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
//! without magnetometer and temperature). A block's lines are shared out among the
//! threads in pieces while one of them reads the next block; a line of plain numbers is
//! parsed in one pass ([`plain_row`]), any other split into cells first. Only the CSV that needs a real CSV parser falls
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
use super::log::MIN_SAMPLES;
use super::memory::prefer_huge_pages;
use super::options::Plausibility;
use super::options::ReadOptions;
use super::validate::{validate, validate_tallied, GyroPeak, NormTally, GYRO_LIMIT_RAD_S};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Bytes read from a file at a time by the streaming path (the first blocks are smaller:
/// [`FIRST_BLOCK`]).
pub const BLOCK: usize = 8 << 20;

/// The first block's bytes; each later block doubles up to the block size, so the threads
/// start on the rows early and the next block is read while they work ([`Stream::bulk`]).
const FIRST_BLOCK: usize = 1 << 20;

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

/// A log file read whole when it is short, in chunks when it is long: see
/// [`read_csv_bounded`].
pub enum Bounded {
    /// The whole log, read and validated exactly as [`read_csv`] reads it.
    Whole(ImuLog),
    /// A log longer than the limit, to be read chunk by chunk (boxed: the reader's state
    /// is larger than a log's handles).
    Long(Box<LogChunks>),
}

/// Read `path` whole when it holds at most `max_whole` samples (exactly [`read_csv`]);
/// else return the reader positioned at its first chunk, so that a command can pass over
/// a log of any length in memory bounded by the chunk.
pub fn read_csv_bounded(
    path: &Path,
    opts: &ReadOptions,
    max_whole: usize,
) -> Result<Bounded, ImuError> {
    let io = |e: std::io::Error| ImuError::Io {
        path: path.to_path_buf(),
        msg: format!("cannot read: {e}"),
    };
    let name = path.display().to_string();
    check_options(&name, opts)?;
    let f = std::fs::File::open(path).map_err(io)?;
    let size = f.metadata().map(|m| m.len()).unwrap_or(0);
    let mut s = Stream::new(f, size, &name, opts, BLOCK);
    let max_whole = max_whole.max(MIN_SAMPLES);
    if !s.pump(max_whole.saturating_add(1))? {
        // quoted cells or bare CR: the csv crate reads the file whole
        return Ok(Bounded::Whole(read_csv(path, opts)?));
    }
    if s.done() && s.held() <= max_whole {
        let Some((layout, rows)) = s.state else {
            return Err(ImuError::Empty { file: name });
        };
        let (mut log, peak) = rows.finish();
        validate(&log, &layout, peak, &name, opts)?;
        log.source = Some(path.to_path_buf());
        return Ok(Bounded::Whole(log));
    }
    Ok(Bounded::Long(Box::new(LogChunks {
        stream: s,
        chunk: max_whole,
        pending: true,
        tally: NormTally::new(),
        path: path.to_path_buf(),
        whole: None,
        out: ImuLog::default(),
    })))
}

/// A log file handed out chunk by chunk ([`read_csv_bounded`]): every row checked as
/// [`read_csv`] checks it, times increasing across chunks; the whole-log checks (enough
/// samples, gravity, the gyro range) come with [`LogChunks::finish`], after the last
/// chunk. Memory: one chunk (reused). A file that turns out to need the `csv` crate past
/// its first chunk (a quoted cell, a lone CR) is read whole by it, then handed out from
/// there in the same chunks.
pub struct LogChunks {
    stream: Stream<std::fs::File>,
    chunk: usize,
    pending: bool,
    tally: NormTally,
    path: PathBuf,
    /// The whole log read by the `csv` crate, and the next sample to hand out.
    whole: Option<(ImuLog, usize)>,
    out: ImuLog,
}

impl LogChunks {
    /// The next chunk of samples (`None` after the last), with its first sample's index
    /// in the log. Its `source` is the file; the caller may change it in place (the
    /// reader's checks of the next rows do not look at it).
    pub fn next_chunk(&mut self) -> Result<Option<(usize, &mut ImuLog)>, ImuError> {
        if let Some((w, next)) = self.whole.as_mut() {
            if *next >= w.len() {
                return Ok(None);
            }
            let (k0, end) = (*next, (*next + self.chunk).min(w.len()));
            self.out = w.slice(k0..end);
            self.out.source = Some(self.path.clone());
            *next = end;
            return Ok(Some((k0, &mut self.out)));
        }
        if !self.pending {
            if let Some((_, r)) = self.stream.state.as_mut() {
                r.before += r.log.len();
                r.log.clear();
            }
            if !self.stream.pump(self.chunk)? {
                let served = self.stream.state.as_ref().map_or(0, |(_, r)| r.before);
                let w = read_csv(&self.path, &self.stream.opts)?;
                self.whole = Some((w, served));
                return self.next_chunk();
            }
        }
        self.pending = false;
        let Some((_, r)) = self.stream.state.as_mut() else {
            return Ok(None);
        };
        if r.log.is_empty() {
            return Ok(None);
        }
        self.tally.add(&r.log.accel);
        r.log.source = Some(self.path.clone());
        Ok(Some((r.before, &mut r.log)))
    }

    /// Samples handed out so far.
    pub fn samples_read(&self) -> usize {
        if let Some((_, next)) = &self.whole {
            return *next;
        }
        self.stream
            .state
            .as_ref()
            .map_or(0, |(_, r)| r.before + r.log.len())
    }

    /// After the last chunk: the whole-log checks; the log's number of samples.
    pub fn finish(mut self) -> Result<usize, ImuError> {
        while self.next_chunk()?.is_some() {}
        let n = self.samples_read();
        if self.whole.is_some() {
            return Ok(n); // read_csv checked the whole log
        }
        let Some((layout, rows)) = self.stream.state.as_ref() else {
            return Err(ImuError::Empty {
                file: self.stream.file.clone(),
            });
        };
        validate_tallied(
            n,
            &self.tally,
            layout,
            rows.peak,
            &self.stream.file,
            &self.stream.opts,
        )?;
        Ok(n)
    }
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
#[derive(Clone)]
enum TimeSource {
    /// A column in seconds (after the column's own conversion).
    Seconds(Col),
    /// A sample-index column divided by the rate.
    Index(Col, f64),
    /// The row number divided by the rate.
    Row(f64),
}

/// The columns a row is read from.
#[derive(Clone)]
pub(super) struct RowColumns {
    time: TimeSource,
    gyro: Vec<Col>,
    accel: Vec<Col>,
    mag: Option<Vec<Col>>,
    temp: Option<Col>,
    depth: Option<Col>,
}

impl RowColumns {
    /// The cells a row is read from, as a bit per field index (bit k: field k), or `None`
    /// when a field past the 64th is read (rows then always take [`comma_cells`]).
    fn read_mask(&self) -> Option<u64> {
        let time = match &self.time {
            TimeSource::Seconds(c) | TimeSource::Index(c, _) => Some(c),
            TimeSource::Row(_) => None,
        };
        let cols = time
            .into_iter()
            .chain(&self.gyro)
            .chain(&self.accel)
            .chain(self.mag.iter().flatten())
            .chain(&self.temp)
            .chain(&self.depth);
        let mut mask = 0u64;
        for c in cols {
            mask |= 1u64.checked_shl(u32::try_from(c.idx).ok()?)?;
        }
        Some(mask)
    }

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
        ("gyro_scale", opts.gyro_scale),
        ("accel_scale", opts.accel_scale),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v != 0.0) {
                return bad(option, v, "a finite number other than 0");
            }
        }
    }
    if !opts.zero_offset.is_finite() {
        return bad("zero_offset", opts.zero_offset, "a finite number");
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
    // the header, after a preamble of `key,value` lines ([`is_preamble`])
    let mut first_err: Option<ImuError> = None;
    let mut line = 0;
    let (headers, layout) = loop {
        let headers = read_header(&mut rdr, file)?;
        line += 1;
        match parse_header(&headers, file, opts) {
            Ok(l) => break (headers, l),
            Err(e) if is_preamble(&headers, line) => {
                first_err = Some(at_line(e, line));
            }
            Err(e) => return Err(first_err.unwrap_or(e)),
        }
    };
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
        let start = rec.position().map_or(0, |p| p.byte()) as usize;
        let line = lines_seen.line_of(start as u64);
        let cells: Vec<&[u8]> = rec.iter().collect();
        // (after a CR line end the crate's record may start at the LF that follows it)
        let rest = bytes.get(start..).unwrap_or_default();
        let rest = &rest[rest
            .iter()
            .take_while(|&&b| b == b'\n' || b == b'\r')
            .count()..];
        if memchr::memchr2(b'\n', b'\r', rest).is_none() {
            rows.check_last_line(&cells, line)?;
        }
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
    src: impl Read + Send,
    size: u64,
    file: &str,
    opts: &ReadOptions,
    block: usize,
) -> Result<Option<ImuLog>, ImuError> {
    check_options(file, opts)?;
    let mut s = Stream::new(src, size, file, opts, block);
    if !s.pump(usize::MAX)? {
        return Ok(None);
    }
    let Some((layout, rows)) = s.state else {
        return Err(ImuError::Empty { file: file.into() });
    };
    let (log, peak) = rows.finish();
    validate(&log, &layout, peak, file, opts)?;
    Ok(Some(log))
}

/// The streaming path's state: the unprocessed bytes, the line count and, once the
/// header is read, its layout and the rows read under it.
struct Stream<R> {
    src: R,
    size: u64,
    file: String,
    opts: ReadOptions,
    block: usize,
    buf: Vec<u8>,
    pos: usize,
    line: u64,
    eof: bool,
    first: bool,
    ws: bool,
    /// The latest header error while the lines before the header may be a preamble
    /// ([`is_preamble`]).
    first_err: Option<ImuError>,
    state: Option<(Layout, Rows)>,
    /// Buffer offset up to which lines are read one by one (a stretch the parallel path
    /// handed back: [`Stream::bulk`]).
    serial_to: usize,
    /// The next block, read while the parallel path read the lines before it.
    ahead: Option<Ahead>,
    /// A buffer to read the next block into (the last one's, emptied).
    spare: Vec<u8>,
    /// Emptied logs of the parallel path's pieces, their capacity kept for the next block.
    piece_logs: Vec<ImuLog>,
    /// Blocks read so far.
    blocks: u32,
    /// The mean length of the lines in the block after the header, bytes (48 until then).
    line_bytes: f64,
}

/// A block read ahead ([`Stream::bulk`]): the buffer's unfinished last line (from buffer
/// offset `from` on) and the block after it, and whether the file ended there (or the
/// error its reading met, reported where the serial reader would have met it).
struct Ahead {
    from: usize,
    tail: usize,
    bytes: Vec<u8>,
    eof: std::io::Result<bool>,
}

/// An empty buffer for a block of a file of `size` bytes (0: unknown) and the line
/// before it: the block's bytes (or the file's, if fewer) and a little more, on huge pages
/// where large ([`prefer_huge_pages`]).
fn block_buffer(size: u64, block: usize) -> Vec<u8> {
    let mut b = Vec::with_capacity(largest_block(size, block) + (64 << 10));
    prefer_huge_pages(&mut b);
    b
}

/// The largest block a file of `size` bytes (0: unknown) is read in, with blocks of
/// `block` bytes: the smaller of the two.
fn largest_block(size: u64, block: usize) -> usize {
    match usize::try_from(size) {
        Ok(n) if n > 0 => n.min(block),
        _ => block,
    }
}

/// The size of the next block to read after `blocks` blocks (counted here):
/// [`FIRST_BLOCK`], doubling up to `block`.
fn next_block(block: usize, blocks: &mut u32) -> usize {
    let ramp = FIRST_BLOCK.checked_shl(*blocks).unwrap_or(usize::MAX);
    *blocks = blocks.saturating_add(1);
    block.min(ramp)
}

/// Append at most `block` bytes of `src` to `buf`: whether the source ended.
fn fill(src: &mut impl Read, buf: &mut Vec<u8>, block: usize) -> std::io::Result<bool> {
    buf.reserve(block);
    let got = src.by_ref().take(block as u64).read_to_end(buf)?;
    Ok(got < block)
}

impl<R: Read + Send> Stream<R> {
    fn new(src: R, size: u64, file: &str, opts: &ReadOptions, block: usize) -> Self {
        let block = block.max(1);
        Stream {
            src,
            size,
            file: file.to_string(),
            opts: *opts,
            block,
            buf: block_buffer(size, block),
            pos: 0,
            line: 0,
            eof: false,
            first: true,
            ws: false,
            first_err: None,
            state: None,
            serial_to: 0,
            ahead: None,
            spare: Vec::new(),
            piece_logs: Vec::new(),
            blocks: 0,
            line_bytes: 48.0,
        }
    }

    /// Samples held by the rows now.
    fn held(&self) -> usize {
        self.state.as_ref().map_or(0, |(_, r)| r.log.len())
    }

    /// True when every line of the file has been read.
    fn done(&self) -> bool {
        self.eof && self.pos >= self.buf.len()
    }

    /// Read lines until the rows hold `target` samples or the file ends; `Ok(false)` when
    /// the file needs the `csv` crate (a quote in a row, a lone CR).
    fn pump(&mut self, target: usize) -> Result<bool, ImuError> {
        loop {
            if !self.first {
                match self.lines(target)? {
                    Some(true) => return Ok(true),
                    Some(false) => {}
                    None => return Ok(false),
                }
            }
            if self.eof {
                return Ok(true);
            }
            self.read_block()?;
        }
    }

    /// Keep the unprocessed tail, read one more block (or take the one read ahead), and
    /// settle the byte-order mark.
    fn read_block(&mut self) -> Result<(), ImuError> {
        let io = |e: std::io::Error| ImuError::Io {
            path: PathBuf::from(&self.file),
            msg: format!("cannot read: {e}"),
        };
        self.serial_to = self.serial_to.saturating_sub(self.pos);
        if let Some(a) = self.ahead.take() {
            // (the block starts with the unfinished line: where nothing else is left,
            // it is the new buffer as it is)
            self.eof = a.eof.map_err(io)?;
            if self.pos == a.from {
                self.spare = std::mem::replace(&mut self.buf, a.bytes);
            } else {
                self.buf.drain(..self.pos);
                self.buf.extend_from_slice(&a.bytes[a.tail..]);
                self.spare = a.bytes;
            }
            self.pos = 0;
            return Ok(());
        }
        self.buf.drain(..self.pos);
        self.pos = 0;
        let block = next_block(self.block, &mut self.blocks);
        self.eof = fill(&mut self.src, &mut self.buf, block).map_err(io)?;
        if self.first && (self.buf.len() >= 3 || self.eof) {
            self.first = false;
            if self.buf.starts_with(b"\xEF\xBB\xBF") {
                self.pos = 3;
            }
        }
        Ok(())
    }

    /// Every complete line of the buffer (and the last, unterminated, at the end of the
    /// file) until the rows hold `target` samples: `Some(true)` then, `Some(false)` when
    /// the buffer needs another block, `None` when the file needs the `csv` crate. Under a
    /// header, the buffer's complete lines are read in parallel where they are many
    /// ([`Stream::bulk`]), the rest one by one ([`Stream::serial_lines`]).
    fn lines(&mut self, target: usize) -> Result<Option<bool>, ImuError> {
        loop {
            if self.held() >= target {
                return Ok(Some(true));
            }
            if self.state.is_some() && self.pos >= self.serial_to {
                match self.bulk(target)? {
                    Bulk::Read => continue,
                    Bulk::NeedsCsv => return Ok(None),
                    Bulk::Serial => self.serial_to = self.buf.len(),
                }
            }
            match self.serial_lines(target)? {
                Some(Some(done)) => return Ok(Some(done)),
                Some(None) => {}
                None => return Ok(None),
            }
        }
    }

    /// The lines of the buffer one by one, as [`Stream::lines`] says, until the rows hold
    /// `target` samples, the buffer ends, or (under a header) the stretch to read one by
    /// one ends: `Some(None)` then.
    fn serial_lines(&mut self, target: usize) -> Result<Option<Option<bool>>, ImuError> {
        let data: &[u8] = &self.buf;
        let mut cells: Vec<&[u8]> = Vec::with_capacity(16);
        loop {
            if self
                .state
                .as_ref()
                .is_some_and(|(_, r)| r.log.len() >= target)
            {
                return Ok(Some(Some(true)));
            }
            // (past the stretch, with lines left: the parallel path may take them)
            if self.state.is_some() && self.pos >= self.serial_to && self.pos < data.len() {
                return Ok(Some(None));
            }
            let rest = &data[self.pos..];
            let (end, next, unterminated) = match memchr::memchr(b'\n', rest) {
                Some(k) => (k, k + 1, false),
                // a last line ended by a bare CR is terminated (an old Mac line end)
                None if self.eof && !rest.is_empty() => {
                    (rest.len(), rest.len(), !rest.ends_with(b"\r"))
                }
                None => return Ok(Some(Some(false))),
            };
            let text = &rest[..end];
            let text = text.strip_suffix(b"\r").unwrap_or(text);
            self.pos += next;
            self.line += 1;
            if let Some((_, r)) = self.state.as_mut().filter(|_| !unterminated) {
                match r.push_line(text, self.ws, &mut cells, self.line)? {
                    Line::NeedsCsv => return Ok(None),
                    Line::Skip | Line::Cells => continue,
                }
            }
            match row_cells(text, self.ws, &mut cells) {
                Line::Skip => continue,
                Line::NeedsCsv => return Ok(None),
                Line::Cells => {}
            }
            match self.state.as_mut() {
                // (under a header only the file's unterminated last line comes here)
                Some((_, r)) => {
                    r.check_last_line(&cells, self.line)?;
                    r.push(&cells, self.line)?
                }
                None => {
                    // the header: a leading `#` is dropped; without a comma and with
                    // several names, the file is whitespace-separated
                    let h = text.trim_ascii();
                    let h = h.strip_prefix(b"#").unwrap_or(h);
                    split_words(h, &mut cells);
                    self.ws = !h.contains(&b',') && cells.len() >= 2;
                    if !self.ws {
                        split_cells(h, &mut cells);
                    }
                    let headers: Vec<String> = cells
                        .iter()
                        .map(|c| String::from_utf8_lossy(c).into_owned())
                        .collect();
                    let layout = match parse_header(&headers, &self.file, &self.opts) {
                        Ok(l) => l,
                        Err(e) if is_preamble(&headers, self.line) => {
                            self.first_err = Some(at_line(e, self.line));
                            continue;
                        }
                        Err(e) => return Err(self.first_err.take().unwrap_or(e)),
                    };
                    let cols = RowColumns::new(&layout, &self.file, &self.opts)?;
                    // the rows the file holds, from this block's mean line length
                    let tail = &data[self.pos..];
                    let n = memchr::memchr_iter(b'\n', tail).count();
                    let guess = if n > 0 && self.size > 0 {
                        (self.size as f64 * n as f64 / tail.len() as f64 * 1.02) as usize + 16
                    } else {
                        0
                    };
                    let guess = guess.min(target);
                    if n > 0 {
                        self.line_bytes = tail.len() as f64 / n as f64;
                    }
                    let rows = Rows::new(cols, &self.file, headers.len(), self.opts.limits, guess);
                    self.state = Some((layout, rows));
                }
            }
        }
    }
}

/// What a line (without its line end) is under a header.
enum Line {
    /// Blank, or a comment of a whitespace-separated file: no row.
    Skip,
    /// A row, its cells split.
    Cells,
    /// A quote: the file needs the `csv` crate.
    NeedsCsv,
}

/// Split a line under a header into `cells` (blanks separate in a whitespace-separated
/// file, whose `#` lines are comments; else commas, a quote or a lone CR sending the file
/// to the `csv` crate: [`comma_cells`]).
fn row_cells<'a>(text: &'a [u8], ws: bool, cells: &mut Vec<&'a [u8]>) -> Line {
    if !ws {
        return comma_cells(text, cells);
    }
    let t = text.trim_ascii_start();
    if t.is_empty() || t.starts_with(b"#") {
        return Line::Skip;
    }
    split_words(text, cells);
    Line::Cells
}

/// What [`Stream::bulk`] did.
enum Bulk {
    /// It read the buffer's complete lines (or the first pieces of them, the rest left to
    /// be read one by one).
    Read,
    /// Too few lines to share out (or rows numbered by their index): read them one by one.
    Serial,
    /// A piece needs the `csv` crate (its pieces before were read).
    NeedsCsv,
}

/// The smallest piece of a buffer a thread is given, bytes.
const PIECE_MIN: usize = 128 << 10;

/// The pieces of a buffer [`Stream::bulk`] makes for each worker thread.
const PIECES_PER_THREAD: usize = 2;

/// The offsets at which `region` (complete lines) is cut into at most `pieces` pieces: 0,
/// the line end after each equal share, and the region's end (increasing).
fn piece_bounds(region: &[u8], pieces: usize) -> Vec<usize> {
    let mut bounds = vec![0usize];
    for k in 1..pieces {
        let at = (region.len() * k / pieces).max(*bounds.last().unwrap_or(&0));
        match memchr::memchr(b'\n', &region[at..]) {
            Some(j) if at + j + 1 < region.len() => bounds.push(at + j + 1),
            _ => break,
        }
    }
    bounds.push(region.len());
    bounds.dedup();
    bounds
}

/// The rows of the complete lines `text` (each ending in `\n`), the first on file line
/// `first_line`, into `rows`: `Ok(false)` when a line needs the `csv` crate (a quote, a
/// lone CR); the lines before it are read.
fn read_piece(text: &[u8], first_line: u64, ws: bool, rows: &mut Rows) -> Result<bool, ImuError> {
    let mut cells: Vec<&[u8]> = Vec::with_capacity(16);
    let mut start = 0;
    for (line, end) in (first_line..).zip(memchr::memchr_iter(b'\n', text)) {
        let raw = &text[start..end];
        start = end + 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        if let Line::NeedsCsv = rows.push_line(raw, ws, &mut cells, line)? {
            return Ok(false);
        }
    }
    Ok(true)
}

impl<R: Read + Send> Stream<R> {
    /// The buffer's complete lines under a header, shared out among the worker threads
    /// in pieces split at line ends, each piece read into rows of its own and appended in
    /// file order, while one of the threads reads the next block ([`Ahead`]). Every row is
    /// checked as one by one; where a piece ends in an error (or its first row does not
    /// follow the piece before in time), the pieces before it are kept and it is read again
    /// one by one, so the error is the one the serial reader gives, at the same line. Same
    /// rows, same errors, any number of threads.
    fn bulk(&mut self, target: usize) -> Result<Bulk, ImuError> {
        let Some((_, rows)) = self.state.as_mut() else {
            return Ok(Bulk::Serial);
        };
        let data = &self.buf[self.pos..];
        let Some(last) = memchr::memrchr(b'\n', data) else {
            return Ok(Bulk::Serial);
        };
        let region = &data[..=last];
        // (a few pieces a thread: the one that reads the next block takes fewer)
        let threads = rayon::current_num_threads();
        let pieces = (region.len() / PIECE_MIN).min(PIECES_PER_THREAD * threads);
        let numbered = matches!(rows.cols.time, TimeSource::Row(_));
        if pieces < 2 || numbered {
            return Ok(Bulk::Serial);
        }
        let bounds = piece_bounds(region, pieces);
        // (a target below the region's lines: the serial reader stops exactly there; a
        // line has a byte at least)
        let wanted = target - rows.log.len();
        if wanted < region.len() && wanted < memchr::memchr_iter(b'\n', region).count() {
            return Ok(Bulk::Serial);
        }
        let ws = self.ws;
        // (a piece's rows are sized for a piece of the largest block, so that their
        // vectors serve every later block: [`Stream::piece_logs`])
        let largest = largest_block(self.size, self.block);
        let per = (region.len() / pieces).max(largest / pieces);
        let capacity = (per as f64 / self.line_bytes.max(1.0) * 1.05) as usize + 16;
        // (the pieces after the first number their lines from 1 and count them, and are
        // moved to their file lines after: [`Rows::shift_lines`])
        let mut rest: Vec<(Rows, Result<bool, ImuError>, u64)> = (1..bounds.len() - 1)
            .map(|_| {
                let log = self.piece_logs.pop().unwrap_or_default();
                (rows.fresh(log, capacity), Ok(true), 0)
            })
            .collect();
        let first_line = self.line + 1;
        // the next block, after the unfinished last line, read meanwhile
        let from = self.pos + last + 1;
        let mut next = (!self.eof && self.ahead.is_none()).then(|| {
            let mut b = std::mem::take(&mut self.spare);
            if b.capacity() == 0 {
                b = block_buffer(self.size, self.block);
            }
            b.clear();
            b.extend_from_slice(&data[last + 1..]);
            b
        });
        let block = match next {
            Some(_) => next_block(self.block, &mut self.blocks),
            None => 0,
        };
        let src = &mut self.src;
        let head_text = &region[..bounds[1]];
        let ((head, head_lines), eof) = rayon::join(
            || {
                rayon::join(
                    || read_piece(head_text, first_line, ws, rows),
                    || {
                        use rayon::prelude::*;
                        rest.par_iter_mut()
                            .enumerate()
                            .for_each(|(i, (r, out, lines))| {
                                let text = &region[bounds[i + 1]..bounds[i + 2]];
                                *lines = memchr::memchr_iter(b'\n', text).count() as u64;
                                *out = read_piece(text, 1, ws, r);
                            });
                        memchr::memchr_iter(b'\n', head_text).count() as u64
                    },
                )
            },
            || next.as_mut().map(|b| fill(src, b, block)),
        );
        if let (Some(bytes), Some(eof)) = (next, eof) {
            self.ahead = Some(Ahead {
                from,
                tail: data.len() - (last + 1),
                bytes,
                eof,
            });
        }
        // the first piece is the serial reader's own
        if !head? {
            return Ok(Bulk::NeedsCsv);
        }
        let mut done = bounds[1];
        let mut lines = head_lines;
        let mut kept = true;
        for (i, (mut piece, out, n)) in rest.into_iter().enumerate() {
            if kept && (!matches!(out, Ok(true)) || !rows.follows(&piece)) {
                self.pos += done;
                self.serial_to = self.pos + (region.len() - done);
                kept = false;
            }
            if kept {
                piece.shift_lines(first_line + lines - 1);
                rows.append(&piece);
                done = bounds[i + 2];
                lines += n;
            }
            self.piece_logs.push(piece.into_emptied_log());
        }
        self.line += lines;
        if kept {
            self.pos += region.len();
        }
        Ok(Bulk::Read)
    }
}

/// Split a line at runs of ASCII blanks into words.
fn split_words<'a>(text: &'a [u8], cells: &mut Vec<&'a [u8]>) {
    cells.clear();
    cells.extend(
        text.split(u8::is_ascii_whitespace)
            .filter(|w| !w.is_empty()),
    );
}

/// [`row_cells`] of a comma-separated line, in one scan for the commas, a quote and a
/// lone CR (either sends the file to the `csv` crate: [`Line::NeedsCsv`]).
fn comma_cells<'a>(text: &'a [u8], cells: &mut Vec<&'a [u8]>) -> Line {
    cells.clear();
    let mut start = 0;
    for at in memchr::memchr3_iter(b',', b'"', b'\r', text) {
        if text[at] != b',' {
            return Line::NeedsCsv;
        }
        cells.push(text[start..at].trim_ascii());
        start = at + 1;
    }
    cells.push(text[start..].trim_ascii());
    if cells.iter().all(|c| c.is_empty()) {
        return Line::Skip;
    }
    Line::Cells
}

/// The most fields a row read by [`plain_row`] may have.
const PLAIN_FIELDS: usize = 64;

/// A comma-separated line of exactly `expected` fields (`expected <= PLAIN_FIELDS`) whose
/// fields in `read` (bit k: field k) are plain finite numbers, blanks and tabs around
/// them, parsed in one pass over the line into `values` (the other fields skipped, their
/// slots left as they were): the last field, trimmed, or `None` for any other line (a
/// quote, a CR, a field that is not such a number, too many or too few fields), which
/// [`comma_cells`] and [`parse_cell`] then read. Where it returns a line, those give the
/// same numbers: a field is read by `fast_float2::parse_partial`, which is what
/// `fast_float2::parse` does on the whole trimmed field, and only a blank or a comma may
/// follow what it read.
#[inline]
fn plain_row<'a>(
    text: &'a [u8],
    read: u64,
    expected: usize,
    values: &mut [f64; PLAIN_FIELDS],
) -> Option<&'a [u8]> {
    let blank = |b: u8| b == b' ' || b == b'\t';
    let n = text.len();
    let mut p = 0;
    let mut k = 0;
    loop {
        while p < n && blank(text[p]) {
            p += 1;
        }
        let start = p;
        if k >= expected {
            return None;
        }
        if read >> k & 1 == 1 {
            let (v, used) = fast_float2::parse_partial::<f64, _>(&text[p..]).ok()?;
            if !v.is_finite() {
                return None;
            }
            values[k] = v;
            p += used;
        } else {
            while p < n && text[p] != b',' {
                if matches!(text[p], b'"' | b'\r') {
                    return None;
                }
                p += 1;
            }
        }
        let end = p;
        while p < n && blank(text[p]) {
            p += 1;
        }
        k += 1;
        if p == n {
            return (k == expected).then(|| text[start..end].trim_ascii());
        }
        if text[p] != b',' {
            return None;
        }
        p += 1;
    }
}

/// Split a line at `,` into trimmed cells.
fn split_cells<'a>(text: &'a [u8], cells: &mut Vec<&'a [u8]>) {
    cells.clear();
    cells.extend(text.split(|&b| b == b',').map(<[u8]>::trim_ascii));
}

/// The rows read so far, each checked as it comes: field count, time increasing with a
/// plausible step, every cell a finite number, the accelerometer within range; the
/// largest out-of-range gyro value is kept for [`validate`].
pub(super) struct Rows {
    cols: RowColumns,
    file: String,
    expected: usize,
    limits: Plausibility,
    log: ImuLog,
    /// Previous raw time value (column unit) for the non-increasing message.
    prev_raw: f64,
    /// Previous time, s (also across a chunk handed out by [`LogChunks`]).
    prev_t: Option<f64>,
    /// Samples read before those in `log` (handed out as chunks).
    before: usize,
    peak: Option<GyroPeak>,
    /// The decimals of the last cell of every text row so far, while they agree
    /// ([`Rows::check_last_line`]).
    tail_decimals: TailDecimals,
    /// The fields a row is read from when [`plain_row`] may read it ([`RowColumns::read_mask`],
    /// and at most [`PLAIN_FIELDS`] fields).
    plain: Option<u64>,
}

/// The number of decimals in the last cell of the text rows read so far.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TailDecimals {
    /// No text row yet.
    Unseen,
    /// Every row has this many (a fixed-point writer: `%.6f`).
    Fixed(usize),
    /// The rows differ, or write exponents (a shortest-round-trip writer): a cut number
    /// cannot be told from a short one.
    Varying,
}

/// The decimals of a plain decimal cell (`-8.5986` has 4, `12` has 0); `None` for an
/// exponent or anything else.
fn decimals(cell: &[u8]) -> Option<usize> {
    let body = cell
        .strip_prefix(b"-")
        .or(cell.strip_prefix(b"+"))
        .unwrap_or(cell);
    let (int, frac) = match memchr::memchr(b'.', body) {
        Some(k) => (&body[..k], &body[k + 1..]),
        None => (body, &body[body.len()..]),
    };
    let digits = |s: &[u8]| s.iter().all(u8::is_ascii_digit);
    (digits(int) && digits(frac) && !(int.is_empty() && frac.is_empty())).then_some(frac.len())
}

impl Rows {
    pub(super) fn new(
        cols: RowColumns,
        file: &str,
        expected: usize,
        limits: Plausibility,
        capacity: usize,
    ) -> Self {
        let capacity = capacity.min(1 << 31);
        let plain = cols.read_mask().filter(|_| expected <= PLAIN_FIELDS);
        let mut log = ImuLog {
            t: Vec::with_capacity(capacity),
            gyro: Vec::with_capacity(capacity),
            accel: Vec::with_capacity(capacity),
            mag: cols.mag.as_ref().map(|_| Vec::with_capacity(capacity)),
            temp_c: cols.temp.as_ref().map(|_| Vec::with_capacity(capacity)),
            md: cols.depth.as_ref().map(|_| Vec::with_capacity(capacity)),
            source: None,
        };
        prefer_huge_pages(&mut log.t);
        prefer_huge_pages(&mut log.gyro);
        prefer_huge_pages(&mut log.accel);
        if let Some(v) = log.mag.as_mut() {
            prefer_huge_pages(v);
        }
        if let Some(v) = log.temp_c.as_mut() {
            prefer_huge_pages(v);
        }
        if let Some(v) = log.md.as_mut() {
            prefer_huge_pages(v);
        }
        Rows {
            cols,
            file: file.to_string(),
            expected,
            limits,
            log,
            prev_raw: f64::NAN,
            prev_t: None,
            before: 0,
            peak: None,
            tail_decimals: TailDecimals::Unseen,
            plain,
        }
    }

    /// Empty rows under the same columns and checks, for a piece of the file read beside
    /// these ([`Stream::bulk`]; not for rows numbered by their index), in `log`'s vectors
    /// (emptied: [`Rows::into_emptied_log`]) where they hold `capacity` samples already.
    fn fresh(&self, log: ImuLog, capacity: usize) -> Rows {
        let fits = log.t.capacity() >= capacity
            && log.mag.is_some() == self.log.mag.is_some()
            && log.temp_c.is_some() == self.log.temp_c.is_some()
            && log.md.is_some() == self.log.md.is_some();
        let cols = self.cols.clone();
        let mut rows = Rows::new(
            cols,
            &self.file,
            self.expected,
            self.limits,
            if fits { 0 } else { capacity },
        );
        if fits {
            rows.log = log;
        }
        rows
    }

    /// Move these rows to file lines `by` later (the line the gyro's peak is reported at:
    /// the only line rows keep).
    fn shift_lines(&mut self, by: u64) {
        if let Some(p) = self.peak.as_mut() {
            p.line += by;
        }
    }

    /// These rows' log, emptied, its vectors' capacity kept (for [`Rows::fresh`]).
    fn into_emptied_log(self) -> ImuLog {
        let mut log = self.log;
        log.clear();
        log
    }

    /// Whether the first row of `next` (the next piece of the file) follows these rows'
    /// last as its own row would have: a later time, by a plausible step.
    fn follows(&self, next: &Rows) -> bool {
        match (self.prev_t, next.log.t.first()) {
            (Some(t0), Some(&t1)) => {
                t1 > t0 && (self.limits.min_step_s..=self.limits.max_step_s).contains(&(t1 - t0))
            }
            _ => true,
        }
    }

    /// Append the rows of the next piece of the file (which [`Rows::follows`] these): as if
    /// they had been pushed here one by one.
    fn append(&mut self, next: &Rows) {
        if next.log.is_empty() {
            return;
        }
        let log = &mut self.log;
        log.t.extend_from_slice(&next.log.t);
        log.gyro.extend_from_slice(&next.log.gyro);
        log.accel.extend_from_slice(&next.log.accel);
        if let (Some(a), Some(b)) = (log.mag.as_mut(), next.log.mag.as_ref()) {
            a.extend_from_slice(b);
        }
        if let (Some(a), Some(b)) = (log.temp_c.as_mut(), next.log.temp_c.as_ref()) {
            a.extend_from_slice(b);
        }
        if let (Some(a), Some(b)) = (log.md.as_mut(), next.log.md.as_ref()) {
            a.extend_from_slice(b);
        }
        self.prev_raw = next.prev_raw;
        self.prev_t = next.prev_t;
        if let Some(p) = next.peak {
            if self.peak.is_none_or(|q| p.value.abs() > q.value.abs()) {
                self.peak = Some(p);
            }
        }
        self.tail_decimals = match (self.tail_decimals, next.tail_decimals) {
            (TailDecimals::Unseen, d) | (d, TailDecimals::Unseen) => d,
            (TailDecimals::Fixed(a), TailDecimals::Fixed(b)) if a == b => TailDecimals::Fixed(a),
            _ => TailDecimals::Varying,
        };
    }

    /// One sample row of `cells` at file line `line`.
    fn push(&mut self, cells: &[&[u8]], line: u64) -> Result<(), ImuError> {
        if cells.len() != self.expected {
            return Err(ImuError::FieldCount {
                file: self.file.clone(),
                line,
                expected: self.expected,
                found: cells.len(),
            });
        }
        if let Some(last) = cells.last() {
            self.see_last_cell(last);
        }
        self.push_row(cells, line)
    }

    /// Note the decimals of a text row's last cell ([`TailDecimals`]).
    #[inline]
    fn see_last_cell(&mut self, last: &[u8]) {
        // (varying once is varying for good: the cell is not looked at again)
        if self.tail_decimals != TailDecimals::Varying {
            self.tail_decimals = match (self.tail_decimals, decimals(last)) {
                (TailDecimals::Unseen, Some(d)) => TailDecimals::Fixed(d),
                (TailDecimals::Fixed(e), Some(d)) if d == e => TailDecimals::Fixed(e),
                _ => TailDecimals::Varying,
            };
        }
    }

    /// One line under the header at file line `line` (its line end removed): a row of
    /// plain numbers in one pass ([`plain_row`]), any other line split into `cells` first
    /// ([`row_cells`]) and its cells parsed one by one. Same rows, same errors.
    #[inline]
    fn push_line<'a>(
        &mut self,
        text: &'a [u8],
        ws: bool,
        cells: &mut Vec<&'a [u8]>,
        line: u64,
    ) -> Result<Line, ImuError> {
        if let Some(read) = self.plain.filter(|_| !ws) {
            let mut values = [0.0; PLAIN_FIELDS];
            if let Some(last) = plain_row(text, read, self.expected, &mut values) {
                self.see_last_cell(last);
                self.push_row(&values[..self.expected], line)?;
                return Ok(Line::Cells);
            }
        }
        let kind = row_cells(text, ws, cells);
        if matches!(kind, Line::Cells) {
            self.push(cells, line)?;
        }
        Ok(kind)
    }

    /// The last line of a file that does not end in a newline, before it is pushed: a
    /// logger stopped while writing leaves fewer fields, or (from a fixed-point writer,
    /// whose every earlier row has the same decimals in its last cell) fewer decimals.
    /// A shortest-round-trip writer's rows differ in their decimals, so there a number cut
    /// after its point cannot be told from a short one and is taken as written.
    fn check_last_line(&self, cells: &[&[u8]], line: u64) -> Result<(), ImuError> {
        let cut = |what: String| ImuError::CutLine {
            file: self.file.clone(),
            line,
            column: cells.len(),
            what,
        };
        if self.log.is_empty() && self.before == 0 {
            return Ok(());
        }
        if cells.len() < self.expected {
            return Err(cut(format!("{} of {} fields", cells.len(), self.expected)));
        }
        if let (TailDecimals::Fixed(e), Some(last)) = (self.tail_decimals, cells.last()) {
            match decimals(last) {
                Some(d) if d < e => {
                    return Err(cut(format!(
                        "{d} decimal(s) in `{}` where every line before has {e}",
                        String::from_utf8_lossy(last)
                    )))
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// One sample row of numbers, one per header column, at `line` (arrays: the row
    /// index): the same checks as a text row's, after the parse.
    pub(super) fn push_values(&mut self, values: &[f64], line: u64) -> Result<(), ImuError> {
        if values.len() != self.expected {
            return Err(ImuError::FieldCount {
                file: self.file.clone(),
                line,
                expected: self.expected,
                found: values.len(),
            });
        }
        self.push_row(values, line)
    }

    /// One sample row whose raw values come from `cells` (text or numbers).
    fn push_row<C: RawValues + ?Sized>(&mut self, cells: &C, line: u64) -> Result<(), ImuError> {
        let (file, cols, limits) = (self.file.as_str(), &self.cols, &self.limits);
        let row = Row { cells, file, line };
        let log = &mut self.log;
        let (t, raw) = row.time(&cols.time, self.before + log.len())?;
        if let Some(t_prev) = self.prev_t {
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
        self.prev_t = Some(t);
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
/// A header error `e` as of line `line` (the last line before the data that was not a
/// header is the one the user meant as the header).
fn at_line(mut e: ImuError, line: u64) -> ImuError {
    if let ImuError::MissingColumn { line: l, .. } = &mut e {
        *l = line;
    }
    e
}

/// Lines a preamble may hold before the header.
pub const MAX_PREAMBLE: u64 = 32;

/// True when a line that is not a header may be a preamble line (a device's `Fs,100`,
/// `Device,MPU6050`): within the first [`MAX_PREAMBLE`] lines and not all numbers (a
/// data row without a header is no preamble).
fn is_preamble(cells: &[String], line: u64) -> bool {
    // a cell of numbers joined by another separator (`0.29;0.0013;...`) is data too
    let numbers = |c: &str| {
        c.split(|ch: char| ch == ';' || ch == '|' || ch.is_whitespace())
            .filter(|w| !w.is_empty())
            .all(|w| w.parse::<f64>().is_ok())
    };
    line < MAX_PREAMBLE && cells.iter().any(|c| !c.is_empty() && !numbers(c.trim()))
}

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

#[inline]
fn parse_cell(bytes: &[u8], file: &str, line: u64, column: &str) -> Result<f64, ImuError> {
    // a plain number, as nearly every cell is: Eisel-Lemire on the bytes (correctly
    // rounded, so std's value), no UTF-8 check; anything else (quotes, blanks, errors,
    // infinities) the way below, which std's parser decides
    if let Ok(v) = fast_float2::parse::<f64, _>(bytes) {
        if v.is_finite() {
            return Ok(v);
        }
    }
    parse_cell_slow(bytes, file, line, column)
}

/// [`parse_cell`] by std's parser after the UTF-8 check and the quotes stripped: the
/// value, or the error that names the cell.
#[cold]
fn parse_cell_slow(bytes: &[u8], file: &str, line: u64, column: &str) -> Result<f64, ImuError> {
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

/// [`decimals`] for the module's tests.
#[cfg(test)]
pub(super) fn decimals_for_tests(cell: &[u8]) -> Option<usize> {
    decimals(cell)
}

/// [`parse_cell`] and [`parse_cell_slow`] (std's parser alone) of one cell, for the
/// module's tests.
#[cfg(test)]
pub(super) fn parse_cell_both_for_tests(cell: &[u8]) -> [Result<f64, ImuError>; 2] {
    [
        parse_cell(cell, "f", 1, "gx"),
        parse_cell_slow(cell, "f", 1, "gx"),
    ]
}

/// A row's numbers read (fields in `read`, others 0) and its last field: by
/// [`plain_row`], and by [`comma_cells`] and [`parse_cell`] (`None` where either does not
/// give a row of `expected` fields whose read fields are finite numbers), for the
/// module's tests.
#[cfg(test)]
pub(super) type ReadRow = Option<(Vec<f64>, Vec<u8>)>;

/// [`ReadRow`] by both ways, for the module's tests.
#[cfg(test)]
pub(super) fn plain_row_both_for_tests(line: &[u8], read: u64, expected: usize) -> [ReadRow; 2] {
    let mut values = [0.0; PLAIN_FIELDS];
    let plain = plain_row(line, read, expected, &mut values)
        .map(|last| (values[..expected].to_vec(), last.to_vec()));
    let mut cells = Vec::new();
    let general = match comma_cells(line, &mut cells) {
        Line::Cells if cells.len() == expected => (0..expected)
            .map(|k| {
                if read >> k & 1 == 1 {
                    parse_cell(cells[k], "f", 1, "c").ok()
                } else {
                    Some(0.0)
                }
            })
            .collect::<Option<Vec<f64>>>()
            .map(|v| (v, cells[expected - 1].to_vec())),
        _ => None,
    };
    [plain, general]
}

/// The streaming path over `src` (of `size` bytes) in blocks of `block`, for the module's
/// tests.
#[cfg(test)]
pub(super) fn read_stream_for_tests(
    src: impl Read + Send,
    size: u64,
    block: usize,
) -> Result<Option<ImuLog>, ImuError> {
    read_stream(src, size, "f.csv", &ReadOptions::default(), block)
}

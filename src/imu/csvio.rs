//! CSV reading (aliases, units, validation) and atomic writing.
//!
//! # Reading
//!
//! The first non-blank line is the header; every later non-blank line is one sample.
//! Headers and cells are trimmed; header names are matched case-insensitively after
//! *normalisation*: every run of characters other than letters, digits, `°` and `²`
//! becomes one `_`, and leading/trailing `_` are dropped (so `Gyro X (deg/s)` reads as
//! `gyro_x_deg_s`). Unknown columns are ignored. A name is a base alias, optionally
//! followed by a unit suffix:
//!
//! | quantity | base aliases (`{a}` = x, y, z) | unit suffixes |
//! |---|---|---|
//! | time, s | `t time timestamp time_stamp seconds` | `_s _sec _secs _seconds` (s), `_ms _msec` (ms), `_us _usec` (µs), `_ns` (ns) |
//! | sample index | `n_samples n_sample nsamples sample samples sample_index sample_idx sample_no sample_nr sample_num sample_number index idx` | none |
//! | gyro | `g{a} gyr_{a} gyr{a} gyro_{a} gyro{a} gyroscope_{a} w{a} w_{a} omega_{a} omega{a} ang_vel_{a} angvel_{a} angular_rate_{a} angular_velocity_{a}` | `_rad_s _rads _radps _rad_sec _rad_per_s` (rad/s), `_deg_s _degs _dps _deg_sec _deg_per_s _°_s` (deg/s) |
//! | accel | `a{a} a_{a} acc_{a} acc{a} accel_{a} accel{a} accelerometer_{a} acceleration_{a} f{a} f_{a} sf_{a} specific_force_{a}` | `_m_s2 _m_s_2 _m_s² _ms2 _mps2 _m_s_s` (m/s^2), `_g` (g), `_mg` (milli-g) |
//! | magnetometer | `m{a} m_{a} mag_{a} mag{a} magn_{a} magn{a} magnetometer_{a} magnetic_{a}` | `_ut _nt _t _gauss _g _mgauss _mg _raw _counts` (no conversion) |
//! | temperature, °C | `temp temperature tmp` | `_c _degc _deg_c _°c _celsius` |
//!
//! Units: a unit suffix in a column name wins; otherwise [`ReadOptions::gyro_unit`] and
//! [`ReadOptions::accel_unit`] apply. A non-default option that contradicts a column
//! name's unit is an error ([`ImuError::UnitConflict`]).
//!
//! Time, in order:
//! - `rate_hz` given and a sample-index column present: `t = index / rate`;
//! - `rate_hz` given otherwise: `t = row / rate`, row = 0, 1, 2, ... over the samples
//!   (a time column in seconds is then ignored, not even parsed);
//! - no `rate_hz`, a time column in seconds: that column (converted from ms/µs/ns);
//! - no `rate_hz` and only a sample index, or no time column: [`ImuError::RateRequired`].
//!
//! Validation: every used cell must be a finite number; every row has as many fields as
//! the header; time strictly increases; at least [`MIN_SAMPLES`] samples; the median
//! accelerometer norm is within [0.5 g, 2 g]; no |gyro| exceeds 50 rad/s (about 2865 deg/s).
//!
//! # Writing
//!
//! Canonical columns `t,gx,gy,gz,ax,ay,az` (+ `mx,my,mz`, + `temp_c`), SI units, each
//! value in Rust's shortest round-trip form (`{:?}`, e.g. `0.01`, `-1.5e-7`), so a
//! write/read round trip is bit-exact. The file is written atomically ([`write_atomic`]).

use super::{AccelUnit, GyroUnit, ImuError, ImuLog, ReadOptions, G0, MIN_SAMPLES};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Largest |gyro rate| accepted, rad/s (about 2865 deg/s; beyond any MEMS gyro).
const GYRO_LIMIT_RAD_S: f64 = 50.0;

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

/// Write a log in the canonical format, atomically.
pub fn write_csv(path: &Path, log: &ImuLog) -> Result<(), ImuError> {
    let text = format_csv(log).map_err(|reason| ImuError::InvalidLog {
        file: path.display().to_string(),
        reason,
    })?;
    write_atomic(path, text.as_bytes()).map_err(|e| ImuError::Io {
        path: path.to_path_buf(),
        msg: format!("cannot write: {e}"),
    })
}

/// Write bytes to `path` atomically (temporary file in the same folder, then rename).
///
/// The temporary file is `.{name}.tmp.{pid}.{seq}` next to `path`; it is fsynced before
/// the rename and removed on any failure, so on error no file is created or changed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{}: not a file path", path.display()),
        )
    })?;
    let name = name.to_string_lossy();
    let pid = std::process::id();
    // Find a fresh temporary name (a stale one may be left by a killed process).
    let mut attempt = 0;
    let (tmp, mut file) = loop {
        let seq = SEQ.fetch_add(1, Ordering::Relaxed);
        let tmp = path.with_file_name(format!(".{name}.tmp.{pid}.{seq}"));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && attempt < 100 => {
                attempt += 1;
            }
            Err(e) => return Err(e),
        }
    };
    let result = file
        .write_all(bytes)
        .and_then(|()| file.sync_all())
        .and_then(|()| {
            drop(file);
            std::fs::rename(&tmp, path)
        });
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    // Make the rename itself durable (best effort; not possible on every platform).
    #[cfg(unix)]
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Column recognition

/// What a column holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    /// Time in seconds (or ms/us/ns by suffix).
    Time,
    /// Sample index (not seconds).
    Index,
    /// Gyro axis 0..3.
    Gyro(usize),
    /// Accelerometer axis 0..3.
    Accel(usize),
    /// Magnetometer axis 0..3.
    Mag(usize),
    /// Temperature, deg C.
    Temp,
}

/// How a unit suffix converts a column: multiply by `mul`, then divide by `div`.
#[derive(Clone, Copy, Debug)]
struct Suffix {
    text: &'static str,
    /// Unit name for messages and conflicts (`None`: no unit in the name).
    unit: Option<&'static str>,
    mul: f64,
    div: f64,
}

const fn sfx(text: &'static str, unit: &'static str, mul: f64, div: f64) -> Suffix {
    Suffix {
        text,
        unit: Some(unit),
        mul,
        div,
    }
}

const NO_SUFFIX: Suffix = Suffix {
    text: "",
    unit: None,
    mul: 1.0,
    div: 1.0,
};

const DEG: f64 = std::f64::consts::PI / 180.0;
const AXES: [&str; 3] = ["x", "y", "z"];

const TIME_BASES: &[&str] = &["t", "time", "timestamp", "time_stamp", "seconds"];
const TIME_SUFFIXES: &[Suffix] = &[
    NO_SUFFIX,
    sfx("_s", "s", 1.0, 1.0),
    sfx("_sec", "s", 1.0, 1.0),
    sfx("_secs", "s", 1.0, 1.0),
    sfx("_seconds", "s", 1.0, 1.0),
    sfx("_ms", "ms", 1.0, 1e3),
    sfx("_msec", "ms", 1.0, 1e3),
    sfx("_us", "us", 1.0, 1e6),
    sfx("_usec", "us", 1.0, 1e6),
    sfx("_ns", "ns", 1.0, 1e9),
];
const INDEX_BASES: &[&str] = &[
    "n_samples",
    "n_sample",
    "nsamples",
    "sample",
    "samples",
    "sample_index",
    "sample_idx",
    "sample_no",
    "sample_nr",
    "sample_num",
    "sample_number",
    "index",
    "idx",
];
const GYRO_TEMPLATES: &[&str] = &[
    "g{a}",
    "gyr_{a}",
    "gyr{a}",
    "gyro_{a}",
    "gyro{a}",
    "gyroscope_{a}",
    "w{a}",
    "w_{a}",
    "omega_{a}",
    "omega{a}",
    "ang_vel_{a}",
    "angvel_{a}",
    "angular_rate_{a}",
    "angular_velocity_{a}",
];
const GYRO_SUFFIXES: &[Suffix] = &[
    NO_SUFFIX,
    sfx("_rad_s", "rad/s", 1.0, 1.0),
    sfx("_rads", "rad/s", 1.0, 1.0),
    sfx("_radps", "rad/s", 1.0, 1.0),
    sfx("_rad_sec", "rad/s", 1.0, 1.0),
    sfx("_rad_per_s", "rad/s", 1.0, 1.0),
    sfx("_deg_s", "deg/s", DEG, 1.0),
    sfx("_degs", "deg/s", DEG, 1.0),
    sfx("_dps", "deg/s", DEG, 1.0),
    sfx("_deg_sec", "deg/s", DEG, 1.0),
    sfx("_deg_per_s", "deg/s", DEG, 1.0),
    sfx("_°_s", "deg/s", DEG, 1.0),
];
const ACCEL_TEMPLATES: &[&str] = &[
    "a{a}",
    "a_{a}",
    "acc_{a}",
    "acc{a}",
    "accel_{a}",
    "accel{a}",
    "accelerometer_{a}",
    "acceleration_{a}",
    "f{a}",
    "f_{a}",
    "sf_{a}",
    "specific_force_{a}",
];
const ACCEL_SUFFIXES: &[Suffix] = &[
    NO_SUFFIX,
    sfx("_m_s2", "m/s2", 1.0, 1.0),
    sfx("_m_s_2", "m/s2", 1.0, 1.0),
    sfx("_m_s²", "m/s2", 1.0, 1.0),
    sfx("_ms2", "m/s2", 1.0, 1.0),
    sfx("_mps2", "m/s2", 1.0, 1.0),
    sfx("_m_s_s", "m/s2", 1.0, 1.0),
    sfx("_g", "g", G0, 1.0),
    sfx("_mg", "mg", G0, 1e3),
];
const MAG_TEMPLATES: &[&str] = &[
    "m{a}",
    "m_{a}",
    "mag_{a}",
    "mag{a}",
    "magn_{a}",
    "magn{a}",
    "magnetometer_{a}",
    "magnetic_{a}",
];
const MAG_SUFFIXES: &[Suffix] = &[
    NO_SUFFIX,
    sfx("_ut", "uT", 1.0, 1.0),
    sfx("_nt", "nT", 1.0, 1.0),
    sfx("_t", "T", 1.0, 1.0),
    sfx("_gauss", "gauss", 1.0, 1.0),
    sfx("_g", "gauss", 1.0, 1.0),
    sfx("_mgauss", "mgauss", 1.0, 1.0),
    sfx("_mg", "mgauss", 1.0, 1.0),
    sfx("_raw", "raw", 1.0, 1.0),
    sfx("_counts", "counts", 1.0, 1.0),
];
const TEMP_BASES: &[&str] = &["temp", "temperature", "tmp"];
const TEMP_SUFFIXES: &[Suffix] = &[
    NO_SUFFIX,
    sfx("_c", "degC", 1.0, 1.0),
    sfx("_degc", "degC", 1.0, 1.0),
    sfx("_deg_c", "degC", 1.0, 1.0),
    sfx("_°c", "degC", 1.0, 1.0),
    sfx("_celsius", "degC", 1.0, 1.0),
];

/// Normalise a header name: lower case, runs of other characters -> `_`, trimmed `_`.
fn normalize(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut pending = false;
    for c in name.chars().flat_map(char::to_lowercase) {
        if c.is_alphanumeric() || c == '°' || c == '²' {
            if pending && !out.is_empty() {
                out.push('_');
            }
            pending = false;
            out.push(c);
        } else {
            pending = true;
        }
    }
    out
}

fn role_aliases(role: Role) -> (Vec<String>, &'static [Suffix]) {
    let expand = |templates: &[&str], a: usize| -> Vec<String> {
        templates
            .iter()
            .map(|t| t.replace("{a}", AXES[a]))
            .collect()
    };
    let owned = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
    match role {
        Role::Time => (owned(TIME_BASES), TIME_SUFFIXES),
        Role::Index => (owned(INDEX_BASES), &[NO_SUFFIX]),
        Role::Gyro(a) => (expand(GYRO_TEMPLATES, a), GYRO_SUFFIXES),
        Role::Accel(a) => (expand(ACCEL_TEMPLATES, a), ACCEL_SUFFIXES),
        Role::Mag(a) => (expand(MAG_TEMPLATES, a), MAG_SUFFIXES),
        Role::Temp => (owned(TEMP_BASES), TEMP_SUFFIXES),
    }
}

const ALL_ROLES: [Role; 12] = [
    Role::Time,
    Role::Index,
    Role::Gyro(0),
    Role::Gyro(1),
    Role::Gyro(2),
    Role::Accel(0),
    Role::Accel(1),
    Role::Accel(2),
    Role::Mag(0),
    Role::Mag(1),
    Role::Mag(2),
    Role::Temp,
];

/// The role and unit suffix of a header name, if it is a known column.
fn classify(header: &str) -> Option<(Role, Suffix)> {
    let norm = normalize(header);
    for role in &ALL_ROLES {
        let (bases, suffixes) = role_aliases(*role);
        for s in suffixes {
            if let Some(base) = norm.strip_suffix(s.text) {
                if bases.iter().any(|b| b == base) {
                    return Some((*role, *s));
                }
            }
        }
    }
    None
}

fn canonical(role: Role) -> (String, String) {
    match role {
        Role::Time => ("t".into(), "time, s".into()),
        Role::Index => ("n_samples".into(), "sample index".into()),
        Role::Gyro(a) => (format!("g{}", AXES[a]), format!("gyro {}", AXES[a])),
        Role::Accel(a) => (
            format!("a{}", AXES[a]),
            format!("accelerometer {}", AXES[a]),
        ),
        Role::Mag(a) => (format!("m{}", AXES[a]), format!("magnetometer {}", AXES[a])),
        Role::Temp => ("temp_c".into(), "temperature, deg C".into()),
    }
}

fn accepted_list(role: Role) -> String {
    let (bases, suffixes) = role_aliases(role);
    let units: Vec<&str> = suffixes
        .iter()
        .filter(|s| !s.text.is_empty())
        .map(|s| s.text)
        .collect();
    let mut out = bases.join(", ");
    if !units.is_empty() {
        let _ = write!(out, " (optionally with a unit suffix: {})", units.join(" "));
    }
    out
}

/// A recognised column.
#[derive(Clone, Debug)]
struct Col {
    idx: usize,
    header: String,
    mul: f64,
    div: f64,
}

impl Col {
    fn convert(&self, v: f64) -> f64 {
        if self.div == 1.0 {
            v * self.mul
        } else {
            v * self.mul / self.div
        }
    }
}

/// The recognised columns of a header.
#[derive(Default)]
struct Layout {
    time: Option<Col>,
    index: Option<Col>,
    gyro: [Option<Col>; 3],
    accel: [Option<Col>; 3],
    mag: [Option<Col>; 3],
    temp: Option<Col>,
}

impl Layout {
    fn slot(&mut self, role: Role) -> &mut Option<Col> {
        match role {
            Role::Time => &mut self.time,
            Role::Index => &mut self.index,
            Role::Gyro(a) => &mut self.gyro[a],
            Role::Accel(a) => &mut self.accel[a],
            Role::Mag(a) => &mut self.mag[a],
            Role::Temp => &mut self.temp,
        }
    }
}

fn unit_factor_gyro(u: GyroUnit) -> (f64, &'static str) {
    match u {
        GyroUnit::RadPerS => (1.0, "rad/s"),
        GyroUnit::DegPerS => (DEG, "deg/s"),
    }
}

fn unit_factor_accel(u: AccelUnit) -> (f64, &'static str) {
    match u {
        AccelUnit::MPerS2 => (1.0, "m/s2"),
        AccelUnit::G => (G0, "g"),
    }
}

fn parse_header(headers: &[String], file: &str, opts: &ReadOptions) -> Result<Layout, ImuError> {
    let mut layout = Layout::default();
    for (idx, header) in headers.iter().enumerate() {
        let Some((role, suffix)) = classify(header) else {
            continue;
        };
        let (mut mul, div) = (suffix.mul, suffix.div);
        // Unit options apply to gyro/accel columns without a unit in their name.
        let flag = match role {
            Role::Gyro(_) => {
                let (f, name) = unit_factor_gyro(opts.gyro_unit);
                Some((
                    f,
                    name,
                    opts.gyro_unit != GyroUnit::default(),
                    "--gyro-unit",
                ))
            }
            Role::Accel(_) => {
                let (f, name) = unit_factor_accel(opts.accel_unit);
                Some((
                    f,
                    name,
                    opts.accel_unit != AccelUnit::default(),
                    "--accel-unit",
                ))
            }
            _ => None,
        };
        if let Some((f, flag_unit, explicit, option)) = flag {
            match suffix.unit {
                None => mul = f,
                Some(u) if explicit && u != flag_unit => {
                    return Err(ImuError::UnitConflict {
                        file: file.into(),
                        column: header.clone(),
                        header_unit: u.into(),
                        flag: format!("{option} {flag_unit}"),
                    });
                }
                Some(_) => {}
            }
        }
        let col = Col {
            idx,
            header: header.clone(),
            mul,
            div,
        };
        let slot = layout.slot(role);
        if let Some(prev) = slot {
            return Err(ImuError::DuplicateColumn {
                file: file.into(),
                what: canonical(role).1,
                first: prev.header.clone(),
                second: header.clone(),
            });
        }
        *slot = Some(col);
    }

    let found = || {
        let mut s = headers
            .iter()
            .take(30)
            .map(|h| format!("`{h}`"))
            .collect::<Vec<_>>()
            .join(", ");
        if headers.len() > 30 {
            let _ = write!(s, ", ... ({} in all)", headers.len());
        }
        s
    };
    let missing = |role: Role| {
        let (column, what) = canonical(role);
        ImuError::MissingColumn {
            file: file.into(),
            column,
            what,
            accepted: accepted_list(role),
            found: found(),
        }
    };
    for a in 0..3 {
        if layout.gyro[a].is_none() {
            return Err(missing(Role::Gyro(a)));
        }
    }
    for a in 0..3 {
        if layout.accel[a].is_none() {
            return Err(missing(Role::Accel(a)));
        }
    }
    // Magnetometer: all three axes or none.
    if layout.mag.iter().any(Option::is_some) {
        for a in 0..3 {
            if layout.mag[a].is_none() {
                return Err(missing(Role::Mag(a)));
            }
        }
    }
    Ok(layout)
}

// ---------------------------------------------------------------------------------------
// Reading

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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_unstable_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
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
    let csv_err = |e: csv::Error, fallback: u64| ImuError::Csv {
        file: file.into(),
        line: e.position().map_or(fallback, |p| p.line()),
        msg: e.to_string(),
    };
    let is_blank = |r: &csv::ByteRecord| r.iter().all(|f| f.is_empty());

    // Header: the first non-blank record.
    let mut rec = csv::ByteRecord::new();
    let headers: Vec<String> = loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => return Err(ImuError::Empty { file: file.into() }),
            Ok(true) if is_blank(&rec) => continue,
            Ok(true) => {
                break rec
                    .iter()
                    .map(|f| String::from_utf8_lossy(f).into_owned())
                    .collect()
            }
            Err(e) => return Err(csv_err(e, 1)),
        }
    };
    let layout = parse_header(&headers, file, opts)?;

    let time = match (opts.rate_hz, &layout.index, &layout.time) {
        (Some(rate), Some(ix), _) => TimeSource::Index(ix.clone(), rate),
        (Some(rate), None, _) => TimeSource::Row(rate),
        (None, _, Some(tc)) => TimeSource::Seconds(tc.clone()),
        (None, Some(ix), None) => {
            return Err(ImuError::RateRequired {
                file: file.into(),
                reason: format!(
                    "column `{}` is a sample index, not a time in seconds",
                    ix.header
                ),
            })
        }
        (None, None, None) => {
            return Err(ImuError::RateRequired {
                file: file.into(),
                reason: format!(
                    "no time column (accepted: {}; or a sample index: {})",
                    accepted_list(Role::Time),
                    accepted_list(Role::Index)
                ),
            })
        }
    };

    let gyro_cols: Vec<Col> = layout.gyro.iter().flatten().cloned().collect();
    let accel_cols: Vec<Col> = layout.accel.iter().flatten().cloned().collect();
    let mag_cols: Option<Vec<Col>> = layout.mag[0]
        .as_ref()
        .map(|_| layout.mag.iter().flatten().cloned().collect());
    let temp_col = layout.temp.clone();

    let mut log = ImuLog {
        mag: mag_cols.as_ref().map(|_| Vec::new()),
        temp_c: temp_col.as_ref().map(|_| Vec::new()),
        ..ImuLog::default()
    };
    // Line of every sample, for messages after the loop.
    let mut lines: Vec<u64> = Vec::new();
    // Previous raw time value (column unit) for the non-increasing message.
    let mut prev_raw = f64::NAN;
    let mut row: usize = 0;
    let expected = headers.len();
    let mut lines_seen = LineCounter::new(bytes);

    loop {
        match rdr.read_byte_record(&mut rec) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let fallback = lines.last().map_or(2, |l| l + 1);
                return Err(csv_err(e, fallback));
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
        let get = |c: &Col| -> Result<f64, ImuError> {
            // `idx < expected == rec.len()`, so the field exists.
            let cell = rec.get(c.idx).unwrap_or(b"");
            parse_cell(cell, file, line, &c.header)
        };
        // A converted value must stay finite too (e.g. 1e308 g, or a tiny rate).
        let finite = |column: &str, raw: f64, si: f64| -> Result<f64, ImuError> {
            if si.is_finite() {
                Ok(si)
            } else {
                Err(ImuError::NotFinite {
                    file: file.into(),
                    line,
                    column: column.into(),
                    value: format!("{raw} (becomes {si} in SI units)"),
                })
            }
        };
        let vec3 = |cols: &[Col]| -> Result<[f64; 3], ImuError> {
            let mut v = [0.0; 3];
            for (slot, c) in v.iter_mut().zip(cols) {
                let raw = get(c)?;
                *slot = finite(&c.header, raw, c.convert(raw))?;
            }
            Ok(v)
        };

        let (t, raw, tcol) = match &time {
            TimeSource::Seconds(c) => {
                let raw = get(c)?;
                (c.convert(raw), raw, Some(c))
            }
            TimeSource::Index(c, rate) => {
                let raw = get(c)?;
                (raw / rate, raw, Some(c))
            }
            TimeSource::Row(rate) => (row as f64 / rate, row as f64, None),
        };
        let tname = || tcol.map_or_else(|| ROW_NUMBER.to_string(), |c| c.header.clone());
        let t = finite(&tname(), raw, t)?;
        if let Some(&t_prev) = log.t.last() {
            if t <= t_prev {
                return Err(ImuError::NonIncreasingTime {
                    file: file.into(),
                    line,
                    column: tname(),
                    prev: prev_raw,
                    value: raw,
                });
            }
        }
        let g = vec3(&gyro_cols)?;
        let a = vec3(&accel_cols)?;
        if let (Some(cols), Some(out)) = (&mag_cols, log.mag.as_mut()) {
            out.push(vec3(cols)?);
        }
        if let (Some(c), Some(out)) = (&temp_col, log.temp_c.as_mut()) {
            let raw = get(c)?;
            out.push(finite(&c.header, raw, c.convert(raw))?);
        }
        log.t.push(t);
        log.gyro.push(g);
        log.accel.push(a);
        lines.push(line);
        prev_raw = raw;
        row += 1;
    }

    if log.len() < MIN_SAMPLES {
        return Err(ImuError::TooFewSamples {
            file: file.into(),
            found: log.len(),
            min: MIN_SAMPLES,
        });
    }

    // Accelerometer: the median norm must be near g (a wrong unit is off by ~G0).
    let norms: Vec<f64> = log
        .accel
        .iter()
        .map(|a| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt())
        .collect();
    let med = median(norms);
    let (lo, hi) = (0.5 * G0, 2.0 * G0);
    if !(lo..=hi).contains(&med) {
        let named_unit = layout
            .accel
            .iter()
            .flatten()
            .any(|c| classify(&c.header).is_some_and(|(_, s)| s.unit.is_some()));
        let hint = if named_unit {
            "check the unit in the accelerometer column names, the scale and the columns"
                .to_string()
        } else if med < lo && (lo..=hi).contains(&(med * G0)) {
            "the values look like g: try `--accel-unit g`".to_string()
        } else if med > hi && opts.accel_unit == AccelUnit::G && (lo..=hi).contains(&(med / G0)) {
            "the values look like m/s^2: try `--accel-unit m/s2`".to_string()
        } else {
            "check the accelerometer unit (--accel-unit m/s2|g), scale (raw counts?) and \
             columns"
                .to_string()
        };
        return Err(ImuError::AccelNotGravity {
            file: file.into(),
            median: med,
            hint,
        });
    }

    // Gyro: nothing MEMS measures beyond ~2900 deg/s; more is a unit or scale error.
    let mut worst: Option<(usize, usize, f64)> = None;
    for (k, g) in log.gyro.iter().enumerate() {
        for (a, &v) in g.iter().enumerate() {
            if v.abs() > GYRO_LIMIT_RAD_S && worst.is_none_or(|(_, _, w)| v.abs() > w.abs()) {
                worst = Some((k, a, v));
            }
        }
    }
    if let Some((k, a, v)) = worst {
        let col = &gyro_cols[a];
        let raw = v / col.mul;
        let named_unit = classify(&col.header).is_some_and(|(_, s)| s.unit.is_some());
        let hint = if col.mul == 1.0 && raw.abs() * DEG <= GYRO_LIMIT_RAD_S {
            if named_unit {
                "the values look like deg/s: check the unit in the column name".to_string()
            } else {
                "the values look like deg/s: try `--gyro-unit deg/s`".to_string()
            }
        } else {
            "check the gyro unit (--gyro-unit rad/s|deg/s), scale (raw counts?) and columns"
                .to_string()
        };
        return Err(ImuError::GyroOutOfRange {
            file: file.into(),
            line: lines[k],
            column: col.header.clone(),
            max: v,
            limit: GYRO_LIMIT_RAD_S,
            hint,
        });
    }
    Ok(log)
}

// ---------------------------------------------------------------------------------------
// Writing

/// The canonical CSV text of a log, or why the log cannot be written.
fn format_csv(log: &ImuLog) -> Result<String, String> {
    let n = log.t.len();
    let check_len = |what: &str, len: usize| {
        if len == n {
            Ok(())
        } else {
            Err(format!("{what} has {len} samples but t has {n}"))
        }
    };
    check_len("gyro", log.gyro.len())?;
    check_len("accel", log.accel.len())?;
    if let Some(m) = &log.mag {
        check_len("mag", m.len())?;
    }
    if let Some(tc) = &log.temp_c {
        check_len("temp_c", tc.len())?;
    }
    let mut header = vec!["t", "gx", "gy", "gz", "ax", "ay", "az"];
    if log.mag.is_some() {
        header.extend(["mx", "my", "mz"]);
    }
    if log.temp_c.is_some() {
        header.push("temp_c");
    }
    let mut out = String::with_capacity(32 + n * 20 * header.len());
    out.push_str(&header.join(","));
    out.push('\n');
    let mut row: Vec<f64> = Vec::with_capacity(header.len());
    for k in 0..n {
        row.clear();
        row.push(log.t[k]);
        row.extend(log.gyro[k]);
        row.extend(log.accel[k]);
        if let Some(m) = &log.mag {
            row.extend(m[k]);
        }
        if let Some(tc) = &log.temp_c {
            row.push(tc[k]);
        }
        for (j, v) in row.iter().enumerate() {
            if !v.is_finite() {
                return Err(format!("sample {k}: `{}` is {v}", header[j]));
            }
            if j > 0 {
                out.push(',');
            }
            // `{:?}` is the shortest text that parses back to the same f64.
            let _ = write!(out, "{v:?}");
        }
        out.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::{AccelUnit, GyroUnit};

    const SESSION: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/imucal_ferraris/session.csv"
    );

    fn opts() -> ReadOptions {
        ReadOptions::default()
    }

    /// A valid canonical log as text: `n` rows at 100 Hz, level and static-ish.
    fn good_text(n: usize) -> String {
        let mut s = String::from("t,gx,gy,gz,ax,ay,az\n");
        for k in 0..n {
            let t = k as f64 / 100.0;
            let _ = writeln!(
                s,
                "{t},{},{},{},{},{},{}",
                0.01 * (k as f64).sin(),
                -0.002,
                2.5,
                0.01,
                -0.02,
                -9.80665
            );
        }
        s
    }

    /// `good_text(20)` with line `line` (1-based, header = 1) replaced.
    fn with_line(line: usize, replacement: &str) -> String {
        let text = good_text(20);
        let mut lines: Vec<&str> = text.lines().collect();
        lines[line - 1] = replacement;
        lines.join("\n") + "\n"
    }

    fn read(text: &str) -> Result<ImuLog, ImuError> {
        read_csv_str(text, "test.csv", &opts())
    }

    fn sample_log(n: usize, mag: bool, temp: bool) -> ImuLog {
        let tricky = [0.0, -0.0, 1e-7, 1.0 / 3.0, -2.5e-300, 5e-324, 0.1 + 0.2];
        let mut log = ImuLog::default();
        for k in 0..n {
            let x = tricky[k % tricky.len()];
            log.t.push(1e-3 + k as f64 / 102.4);
            log.gyro.push([
                x,
                -1.234_567_890_123_456_7 * (k as f64).cos(),
                1e-9 * k as f64,
            ]);
            log.accel
                .push([x, 0.1 * (k as f64).sin(), -G0 + 1e-12 * k as f64]);
        }
        if mag {
            log.mag = Some(
                (0..n)
                    .map(|k| [1e300, -4.7e-5 * k as f64, tricky[k % tricky.len()]])
                    .collect(),
            );
        }
        if temp {
            log.temp_c = Some(
                (0..n)
                    .map(|k| 25.123_456_789_012_345 + k as f64 * 1e-3)
                    .collect(),
            );
        }
        log
    }

    fn bits3(v: &[[f64; 3]]) -> Vec<[u64; 3]> {
        v.iter().map(|a| a.map(f64::to_bits)).collect()
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn round_trip_is_bit_exact() {
        for (mag, temp) in [(false, false), (true, false), (false, true), (true, true)] {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("imu.csv");
            let log = sample_log(50, mag, temp);
            write_csv(&path, &log).unwrap();
            let back = read_csv(&path, &opts()).unwrap();
            assert_eq!(bits(&back.t), bits(&log.t));
            assert_eq!(bits3(&back.gyro), bits3(&log.gyro));
            assert_eq!(bits3(&back.accel), bits3(&log.accel));
            assert_eq!(back.mag.is_some(), mag);
            assert_eq!(back.temp_c.is_some(), temp);
            if let (Some(a), Some(b)) = (&back.mag, &log.mag) {
                assert_eq!(bits3(a), bits3(b));
            }
            if let (Some(a), Some(b)) = (&back.temp_c, &log.temp_c) {
                assert_eq!(bits(a), bits(b));
            }
            assert_eq!(back.source.as_deref(), Some(path.as_path()));
            let header = std::fs::read_to_string(&path).unwrap();
            let header = header.lines().next().unwrap().to_string();
            let mut want = String::from("t,gx,gy,gz,ax,ay,az");
            if mag {
                want.push_str(",mx,my,mz");
            }
            if temp {
                want.push_str(",temp_c");
            }
            assert_eq!(header, want);
            // Only the target is in the folder: no temporary file left behind.
            let names: Vec<_> = std::fs::read_dir(dir.path())
                .unwrap()
                .map(|e| e.unwrap().file_name())
                .collect();
            assert_eq!(names, vec![std::ffi::OsString::from("imu.csv")]);
        }
    }

    #[test]
    fn valid_100_sample_log_is_accepted() {
        let log = read(&good_text(100)).unwrap();
        assert_eq!(log.len(), 100);
        assert_eq!(log.t[99], 0.99);
        assert_eq!(log.gyro[5][2], 2.5);
        assert_eq!(log.accel[0], [0.01, -0.02, -9.80665]);
        assert!(log.mag.is_none() && log.temp_c.is_none());
        assert_eq!(log.source.as_deref(), Some(Path::new("test.csv")));
    }

    #[test]
    fn minimum_sample_count_is_accepted() {
        assert_eq!(read(&good_text(MIN_SAMPLES)).unwrap().len(), MIN_SAMPLES);
        let e = read(&good_text(MIN_SAMPLES - 1)).unwrap_err();
        assert!(matches!(e, ImuError::TooFewSamples { found, .. } if found == MIN_SAMPLES - 1));
    }

    #[test]
    fn real_session_loads() {
        let o = ReadOptions {
            gyro_unit: GyroUnit::DegPerS,
            accel_unit: AccelUnit::MPerS2,
            rate_hz: Some(102.4),
        };
        let log = read_csv(Path::new(SESSION), &o).unwrap();
        assert_eq!(log.len(), 10376);
        assert_eq!(log.duration(), 10375.0 / 102.4);
        assert!((log.duration() - 101.318_359_375).abs() < 1e-9);
        assert_eq!(log.t[0], 0.0);
        assert_eq!(log.gyro[0][0], (-0.6103515625f64).to_radians());
        assert_eq!(log.gyro[0][1], (-0.30517578125f64).to_radians());
        assert_eq!(
            log.accel[0],
            [10.332114257812501, -0.5795947265625, 0.51732421875]
        );
        assert!((log.rate_hz() - 102.4).abs() < 1e-9);
        assert!(log.mag.is_none() && log.temp_c.is_none());
    }

    #[test]
    fn real_session_without_flags_fails_clearly() {
        // n_samples is an index: the rate is required.
        let e = read_csv(Path::new(SESSION), &opts()).unwrap_err();
        assert!(matches!(e, ImuError::RateRequired { .. }), "{e}");
        assert!(e.to_string().contains("n_samples"), "{e}");
        // deg/s read as rad/s.
        let o = ReadOptions {
            rate_hz: Some(102.4),
            ..opts()
        };
        let e = read_csv(Path::new(SESSION), &o).unwrap_err();
        assert!(matches!(e, ImuError::GyroOutOfRange { .. }), "{e}");
        let msg = e.to_string();
        assert!(msg.contains("--gyro-unit deg/s"), "{msg}");
        assert!(msg.contains("session.csv"), "{msg}");
        assert!(msg.contains("line "), "{msg}");
    }

    #[test]
    fn aliases_and_unit_flags() {
        let mut s = String::from(
            " Time (s) , GYR_X ,gyro_y,Wz,acc_x,Accel_Y,f_z, magn_x,mag_y,MZ, Temperature , junk\n",
        );
        for k in 0..12 {
            let _ = writeln!(
                s,
                " {} ,90, -180 ,0.5,0, 0 ,-1 ,20,-3,40, 21.5 , hello",
                0.5 + k as f64 * 0.25
            );
        }
        let o = ReadOptions {
            gyro_unit: GyroUnit::DegPerS,
            accel_unit: AccelUnit::G,
            rate_hz: None,
        };
        let log = read_csv_str(&s, "x", &o).unwrap();
        assert_eq!(log.len(), 12);
        assert_eq!(log.t[0], 0.5);
        assert_eq!(log.t[11], 3.25);
        assert_eq!(
            log.gyro[3],
            [
                90f64.to_radians(),
                (-180f64).to_radians(),
                0.5f64.to_radians()
            ]
        );
        assert_eq!(log.accel[0], [0.0, 0.0, -G0]);
        assert_eq!(log.mag.as_ref().unwrap()[0], [20.0, -3.0, 40.0]);
        assert_eq!(log.temp_c.as_ref().unwrap()[0], 21.5);

        // Every documented alias form is recognised.
        for (h, role) in [
            ("t", Role::Time),
            ("time", Role::Time),
            ("timestamp", Role::Time),
            ("time_s", Role::Time),
            ("t_s", Role::Time),
            ("Time [ms]", Role::Time),
            ("n_samples", Role::Index),
            ("sample", Role::Index),
            ("index", Role::Index),
            ("sample_index", Role::Index),
            ("gx", Role::Gyro(0)),
            ("gyr_y", Role::Gyro(1)),
            ("gyro_z", Role::Gyro(2)),
            ("wx", Role::Gyro(0)),
            ("omega_y", Role::Gyro(1)),
            ("gyr_x_rad_s", Role::Gyro(0)),
            ("Gyro X (deg/s)", Role::Gyro(0)),
            ("ax", Role::Accel(0)),
            ("acc_y", Role::Accel(1)),
            ("accel_z", Role::Accel(2)),
            ("f_x", Role::Accel(0)),
            ("acc_x [m/s^2]", Role::Accel(0)),
            ("acc_x_g", Role::Accel(0)),
            ("mx", Role::Mag(0)),
            ("mag_y", Role::Mag(1)),
            ("magn_z", Role::Mag(2)),
            ("mag_x_uT", Role::Mag(0)),
            ("temp_c", Role::Temp),
            ("temp", Role::Temp),
            ("temperature", Role::Temp),
            ("Temp (°C)", Role::Temp),
        ] {
            assert_eq!(classify(h).map(|c| c.0), Some(role), "{h}");
        }
        for h in ["", "foo", "gyro", "gx2", "accel_w", "t_c", "status"] {
            assert!(classify(h).is_none(), "{h}");
        }
        // No alias belongs to two roles.
        for r1 in ALL_ROLES {
            for r2 in ALL_ROLES {
                if r1 != r2 {
                    for b in role_aliases(r1).0 {
                        assert_ne!(classify(&b).map(|c| c.0), Some(r2), "{b}");
                    }
                }
            }
        }
    }

    #[test]
    fn unit_suffixes_in_names() {
        let mut s =
            String::from("time_ms,gyr_x_deg_s,gyr_y_dps,gyr_z_rad_s,acc_x_g,acc_y_mg,acc_z_m_s2\n");
        for k in 0..10 {
            let _ = writeln!(s, "{},180,-90,1,0,1000,-9.8", 10 * k);
        }
        let log = read(&s).unwrap();
        assert_eq!(log.t[3], 0.03);
        assert_eq!(
            log.gyro[0],
            [180f64.to_radians(), (-90f64).to_radians(), 1.0]
        );
        assert_eq!(log.accel[0][1], G0);
        assert_eq!(log.accel[0][2], -9.8);
        // The name's unit wins over the default option; an explicit contrary option is an
        // error.
        let o = ReadOptions {
            gyro_unit: GyroUnit::DegPerS,
            ..opts()
        };
        let e = read_csv_str(&s, "u.csv", &o).unwrap_err();
        assert!(matches!(e, ImuError::UnitConflict { .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("gyr_z_rad_s") && msg.contains("--gyro-unit deg/s"),
            "{msg}"
        );
    }

    #[test]
    fn time_sources() {
        // Index column with a rate: t = index / rate (gaps kept).
        let mut s = String::from("sample,gx,gy,gz,ax,ay,az\n");
        for k in [0, 1, 2, 4, 5, 6, 7, 8, 9, 10] {
            let _ = writeln!(s, "{k},0,0,0,0,0,9.8");
        }
        let o = ReadOptions {
            rate_hz: Some(50.0),
            ..opts()
        };
        let log = read_csv_str(&s, "i", &o).unwrap();
        assert_eq!(log.t[3], 4.0 / 50.0);
        // No time column: t = row / rate.
        let s2: String = s
            .lines()
            .map(|l| format!("{}\n", l.split_once(',').unwrap().1))
            .collect();
        assert!(s2.starts_with("gx,"));
        let log = read_csv_str(&s2, "r", &o).unwrap();
        assert_eq!(log.t[3], 3.0 / 50.0);
        let e = read_csv_str(&s2, "r.csv", &opts()).unwrap_err();
        assert!(matches!(e, ImuError::RateRequired { .. }), "{e}");
        assert!(e.to_string().contains("r.csv") && e.to_string().contains("--rate-hz"));
        // A seconds column with a rate: the rate wins (t = row / rate), the column is
        // not even parsed.
        let s3 = with_line(4, "oops,0,0,0,0,0,9.8");
        let log = read_csv_str(&s3, "s", &o).unwrap();
        assert_eq!(log.t[5], 5.0 / 50.0);
        // Seconds column and index column without a rate: the seconds are used.
        let s4 = "n_samples,t,gx,gy,gz,ax,ay,az\n".to_string()
            + &(0..10)
                .map(|k| format!("{k},{},0,0,0,0,0,9.8\n", 2.0 * k as f64))
                .collect::<String>();
        assert_eq!(read(&s4).unwrap().t[9], 18.0);
    }

    #[test]
    fn overflow_after_conversion_is_not_finite() {
        let o = ReadOptions {
            accel_unit: AccelUnit::G,
            ..opts()
        };
        let text = with_line(4, "0.02,0,0,0,1e308,0,-1").replace("-9.80665", "-1");
        let e = read_csv_str(&text, "test.csv", &o).unwrap_err();
        assert!(matches!(e, ImuError::NotFinite { line: 4, .. }), "{e}");
        assert_cell_err(&e, 4, "ax");
        let o = ReadOptions {
            rate_hz: Some(1e-310),
            ..opts()
        };
        let e = read_csv_str(&good_text(20), "test.csv", &o).unwrap_err();
        assert!(matches!(e, ImuError::NotFinite { line: 3, .. }), "{e}");
    }

    #[test]
    fn invalid_rate() {
        for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let o = ReadOptions {
                rate_hz: Some(rate),
                ..opts()
            };
            let e = read_csv_str(&good_text(20), "r.csv", &o).unwrap_err();
            assert!(matches!(e, ImuError::InvalidRate { .. }), "{e}");
            assert!(e.to_string().contains("r.csv"));
        }
    }

    /// Assert `e` is the expected variant and its message names file, line and column.
    fn assert_cell_err(e: &ImuError, line: u64, column: &str) {
        let msg = e.to_string();
        assert!(msg.starts_with("test.csv: "), "{msg}");
        assert!(msg.contains(&format!("line {line}")), "{msg}");
        assert!(msg.contains(&format!("`{column}`")), "{msg}");
    }

    #[test]
    fn bad_cells() {
        let e = read(&with_line(5, "0.03,0,abc,0,0,0,-9.8")).unwrap_err();
        assert!(matches!(&e, ImuError::NotNumeric { line: 5, .. }), "{e}");
        assert_cell_err(&e, 5, "gy");
        assert!(e.to_string().contains("\"abc\""));

        let e = read(&with_line(7, "0.05,0,0,0,0,,-9.8")).unwrap_err();
        assert!(matches!(&e, ImuError::NotNumeric { line: 7, .. }), "{e}");
        assert_cell_err(&e, 7, "ay");

        for bad in ["NaN", "nan", "inf", "-inf", "1e999"] {
            let e = read(&with_line(3, &format!("0.01,0,0,{bad},0,0,-9.8"))).unwrap_err();
            assert!(matches!(&e, ImuError::NotFinite { line: 3, .. }), "{e}");
            assert_cell_err(&e, 3, "gz");
        }
        let e = read(&with_line(6, "nan,0,0,0,0,0,-9.8")).unwrap_err();
        assert!(matches!(&e, ImuError::NotFinite { .. }), "{e}");
        assert_cell_err(&e, 6, "t");
    }

    #[test]
    fn bad_structure() {
        let e = read("").unwrap_err();
        assert!(matches!(e, ImuError::Empty { .. }), "{e}");
        assert!(e.to_string().contains("test.csv"));
        let e = read("\n\n  \n").unwrap_err();
        assert!(matches!(e, ImuError::Empty { .. }), "{e}");

        let e = read(&good_text(20).replace("gy,", "gyy,")).unwrap_err();
        assert!(
            matches!(&e, ImuError::MissingColumn { column, .. } if column == "gy"),
            "{e}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains("test.csv: line 1") && msg.contains("`gy`"),
            "{msg}"
        );
        assert!(
            msg.contains("gyr_y") && msg.contains("gyro_y") && msg.contains("`gyy`"),
            "{msg}"
        );

        let e = read(&good_text(20).replace(",az", ",zz")).unwrap_err();
        assert!(
            matches!(&e, ImuError::MissingColumn { column, .. } if column == "az"),
            "{e}"
        );

        // Partial magnetometer.
        let e = read(&with_line(1, "t,gx,gy,gz,ax,ay,mx")).unwrap_err();
        assert!(
            matches!(&e, ImuError::MissingColumn { column, .. } if column == "az"),
            "{e}"
        );
        let text = good_text(20).replace("az\n", "az,mx,my\n");
        let e = read(&text).unwrap_err();
        assert!(
            matches!(&e, ImuError::MissingColumn { column, .. } if column == "mz"),
            "{e}"
        );

        let e = read(&with_line(1, "t,gx,gy,gz,ax,ay,az,acc_z")).unwrap_err();
        assert!(matches!(e, ImuError::DuplicateColumn { .. }), "{e}");
        assert!(e.to_string().contains("`az`") && e.to_string().contains("`acc_z`"));

        let e = read(&with_line(9, "0.07,0,0,0,0,-9.8")).unwrap_err();
        assert!(
            matches!(
                e,
                ImuError::FieldCount {
                    line: 9,
                    expected: 7,
                    found: 6,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("line 9"));
        let e = read(&with_line(9, "0.07,0,0,0,0,0,-9.8,1")).unwrap_err();
        assert!(matches!(e, ImuError::FieldCount { found: 8, .. }), "{e}");

        let e = read(&with_line(8, "0.05,0,0,0,0,0,-9.8")).unwrap_err();
        assert!(
            matches!(e, ImuError::NonIncreasingTime { line: 8, .. }),
            "{e}"
        );
        assert_cell_err(&e, 8, "t");
        assert!(e.to_string().contains("0.05 after 0.05"), "{e}");
        let e = read(&with_line(8, "0.01,0,0,0,0,0,-9.8")).unwrap_err();
        assert!(e.to_string().contains("0.01 after 0.05"), "{e}");

        let e = read("t,gx,gy,gz,ax,ay,az\n").unwrap_err();
        assert!(matches!(e, ImuError::TooFewSamples { found: 0, .. }), "{e}");
        assert!(e.to_string().contains("test.csv"));

        // A non-increasing sample index.
        let text = good_text(20)
            .replace("t,", "index,")
            .replace("0.06,", "0.04,");
        let o = ReadOptions {
            rate_hz: Some(10.0),
            ..opts()
        };
        let e = read_csv_str(&text, "test.csv", &o).unwrap_err();
        assert!(
            matches!(e, ImuError::NonIncreasingTime { line: 8, .. }),
            "{e}"
        );
        assert_cell_err(&e, 8, "index");
    }

    #[test]
    fn wrong_units_are_caught() {
        // Accelerometer in g read as m/s^2.
        let text = good_text(20).replace("-9.80665", "-1.0");
        let e = read(&text).unwrap_err();
        assert!(matches!(e, ImuError::AccelNotGravity { .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains("test.csv") && msg.contains("--accel-unit g"),
            "{msg}"
        );
        assert!(msg.contains("median"), "{msg}");
        // ... and m/s^2 read as g.
        let o = ReadOptions {
            accel_unit: AccelUnit::G,
            ..opts()
        };
        let e = read_csv_str(&good_text(20), "test.csv", &o).unwrap_err();
        assert!(e.to_string().contains("--accel-unit m/s2"), "{e}");
        // ... and nonsense.
        let e = read(&good_text(20).replace("-9.80665", "-5000")).unwrap_err();
        assert!(matches!(e, ImuError::AccelNotGravity { .. }), "{e}");
        assert!(!e.to_string().contains("try"), "{e}");
        // A few shocks do not matter (the median is used).
        let text = with_line(4, "0.02,0,0,0,500,0,-9.8");
        assert!(read(&text).is_ok());

        // Gyro in deg/s read as rad/s.
        let e = read(&with_line(12, "0.1,0,-180,0,0,0,-9.8")).unwrap_err();
        assert!(matches!(&e, ImuError::GyroOutOfRange { line: 12, max, .. } if *max == -180.0));
        assert_cell_err(&e, 12, "gy");
        assert!(e.to_string().contains("--gyro-unit deg/s"), "{e}");
        // Beyond range even as deg/s: no deg/s suggestion.
        let o = ReadOptions {
            gyro_unit: GyroUnit::DegPerS,
            ..opts()
        };
        let text = with_line(12, "0.1,0,32768,0,0,0,-9.8");
        let e = read_csv_str(&text, "test.csv", &o).unwrap_err();
        assert!(matches!(e, ImuError::GyroOutOfRange { .. }), "{e}");
        assert!(!e.to_string().contains("try `--gyro-unit deg/s`"), "{e}");
        // The limit itself is accepted.
        assert!(read(&with_line(12, "0.1,0,-50,0,0,0,-9.8")).is_ok());
    }

    #[test]
    fn tolerant_syntax() {
        // BOM, CRLF, blank lines, quotes, spaces.
        let text = "\u{feff}\"t\", gx ,gy,gz,ax,ay,az\r\n\r\n".to_string()
            + &(0..10)
                .map(|k| format!(" {k} , \"0.5\" ,0,0,0,0,-9.8\r\n\r\n"))
                .collect::<String>();
        let log = read(&text).unwrap();
        assert_eq!(log.len(), 10);
        assert_eq!(log.gyro[9][0], 0.5);
        // Lines are physical lines even with blank lines in between.
        let bad = text.replace(" 4 , \"0.5\"", " 4 , \"x\"");
        let e = read(&bad).unwrap_err();
        assert_cell_err(&e, 11, "gx");
        // LF with blank lines and a quoted multi-line header cell.
        let text = "\"t\n(s)\",gx,gy,gz,ax,ay,az\n\n".to_string()
            + &(0..10)
                .map(|k| format!("{k},0,0,0,0,0,-9.8\n\n"))
                .collect::<String>();
        assert_eq!(read(&text).unwrap().t[9], 9.0); // `t (s)` is time in seconds
        let bad = text.replace("\n3,0,", "\n3,y,");
        let e = read(&bad).unwrap_err();
        // Header: lines 1-2, blank 3; row k on line 4 + 2k.
        assert_cell_err(&e, 10, "gx");
    }

    #[test]
    fn io_errors() {
        let e = read_csv(Path::new("/nonexistent/dir/imu.csv"), &opts()).unwrap_err();
        assert!(matches!(e, ImuError::Io { .. }), "{e}");
        assert!(e.to_string().contains("/nonexistent/dir/imu.csv"));
        let log = sample_log(20, false, false);
        let e = write_csv(Path::new("/nonexistent/dir/imu.csv"), &log).unwrap_err();
        assert!(matches!(e, ImuError::Io { .. }), "{e}");
        assert!(e.to_string().contains("cannot write"));
    }

    #[test]
    fn write_refuses_invalid_logs() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.csv");
        let mut log = sample_log(20, true, false);
        log.gyro[3][1] = f64::NAN;
        let e = write_csv(&path, &log).unwrap_err();
        assert!(matches!(e, ImuError::InvalidLog { .. }), "{e}");
        assert!(e.to_string().contains("sample 3") && e.to_string().contains("gy"));
        let mut log = sample_log(20, true, false);
        log.mag.as_mut().unwrap().pop();
        let e = write_csv(&path, &log).unwrap_err();
        assert!(matches!(e, ImuError::InvalidLog { .. }), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn write_atomic_behaviour() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out.txt")]);

        // Missing folder: an error, and nothing is created.
        let missing = dir.path().join("no_such_dir").join("out.txt");
        assert!(write_atomic(&missing, b"x").is_err());
        assert!(!missing.exists());
        assert!(!dir.path().join("no_such_dir").exists());

        // The target is a folder: the rename fails and the temporary file is removed.
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("keep"), b"k").unwrap();
        assert!(write_atomic(&sub, b"x").is_err());
        let mut names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(
            names,
            vec![std::ffi::OsString::from("out.txt"), "sub".into()]
        );

        // No file name at all.
        assert!(write_atomic(Path::new("/"), b"x").is_err());
    }

    #[test]
    fn relative_path_without_folder() {
        // `with_file_name` keeps a bare relative name in the current folder; only check
        // the temporary name's shape here (no writing into the crate folder).
        let p = Path::new("imu.csv").with_file_name(".imu.csv.tmp.1.0");
        assert_eq!(p, Path::new(".imu.csv.tmp.1.0"));
    }

    proptest::proptest! {
        #[test]
        fn never_panics_on_garbage(text in "[tgxyzamn_,0-9.eE+\\-\n \"]{0,400}") {
            let _ = read(&text);
            let o = ReadOptions { rate_hz: Some(10.0), ..opts() };
            let _ = read_csv_str(&text, "p", &o);
        }

        #[test]
        fn never_panics_on_mutated_rows(line in 2usize..12, cell in "[0-9a-z.,\"\\-]{0,12}") {
            let _ = read(&with_line(line, &cell));
        }
    }
}

//! Column recognition: header names, their aliases and unit suffixes, and the layout of
//! a header (which column holds what, with its conversion to SI units).
//!
//! Header names are matched case-insensitively after *normalisation*: every run of
//! characters other than letters, digits, `°` and `²` becomes one `_`, and leading/trailing
//! `_` are dropped (so `Gyro X (deg/s)` reads as `gyro_x_deg_s`). Unknown columns are
//! ignored. A name is a base alias, optionally followed by a unit suffix:
//!
//! | quantity | base aliases (`{a}` = x, y, z) | unit suffixes |
//! |---|---|---|
//! | time, s | `t time timestamp time_stamp seconds` | `_s _sec _secs _seconds` (s), `_ms _msec` (ms), `_us _usec` (µs), `_ns` (ns) |
//! | sample index | `n_samples n_sample nsamples sample samples sample_index sample_idx sample_no sample_nr sample_num sample_number index idx` | none |
//! | gyro | `g{a} gyr_{a} gyr{a} gyro_{a} gyro{a} gyroscope_{a} w{a} w_{a} omega_{a} omega{a} ang_vel_{a} angvel_{a} angular_rate_{a} angular_velocity_{a}` | `_rad_s _rads _radps _rad_sec _rad_per_s` (rad/s), `_deg_s _degs _dps _deg_sec _deg_per_s _°_s` (deg/s) |
//! | accel | `a{a} a_{a} acc_{a} acc{a} accel_{a} accel{a} accelerometer_{a} acceleration_{a} f{a} f_{a} sf_{a} specific_force_{a}` | `_m_s2 _m_s_2 _m_s² _ms2 _mps2 _m_s_s` (m/s^2), `_g` (g), `_mg` (milli-g) |
//! | magnetometer | `m{a} m_{a} mag_{a} mag{a} magn_{a} magn{a} magnetometer_{a} magnetic_{a}` | `_ut _nt _t _gauss _g _mgauss _mg _raw _counts` (no conversion) |
//! | temperature, °C | `temp temperature tmp` | `_c _degc _deg_c _°c _celsius` |
//! | measured depth, m | `md measured_depth depth bit_depth hole_depth` | `_m _meters _metres` (m), `_ft _feet` (ft) |
//!
//! Units: a unit suffix in a column name wins; otherwise [`ReadOptions::gyro_unit`] and
//! [`ReadOptions::accel_unit`] apply. A non-default option that contradicts a column
//! name's unit is an error ([`ImuError::UnitConflict`]).

use super::error::ImuError;
use super::log::G0;
use super::options::{AccelUnit, GyroUnit, ReadOptions};
use crate::spelling::opt;
use std::fmt::Write as _;

/// What a column holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Role {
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
    /// Measured depth along the hole, m (or ft by suffix).
    Depth,
}

/// How a unit suffix converts a column: multiply by `mul`, then divide by `div`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Suffix {
    text: &'static str,
    /// Unit name for messages and conflicts (`None`: no unit in the name).
    pub(super) unit: Option<&'static str>,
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

pub(super) const DEG: f64 = std::f64::consts::PI / 180.0;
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

const DEPTH_BASES: &[&str] = &["md", "measured_depth", "depth", "bit_depth", "hole_depth"];
const DEPTH_SUFFIXES: &[Suffix] = &[
    NO_SUFFIX,
    sfx("_m", "m", 1.0, 1.0),
    sfx("_meters", "m", 1.0, 1.0),
    sfx("_metres", "m", 1.0, 1.0),
    sfx("_ft", "ft", 0.3048, 1.0),
    sfx("_feet", "ft", 0.3048, 1.0),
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

pub(super) fn role_aliases(role: Role) -> (Vec<String>, &'static [Suffix]) {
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
        Role::Depth => (owned(DEPTH_BASES), DEPTH_SUFFIXES),
    }
}

pub(super) const ALL_ROLES: [Role; 13] = [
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
    Role::Depth,
];

/// The role and unit suffix of a header name, if it is a known column.
pub(super) fn classify(header: &str) -> Option<(Role, Suffix)> {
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
        Role::Depth => ("md".into(), "measured depth, m".into()),
    }
}

pub(super) fn accepted_list(role: Role) -> String {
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
pub(super) struct Col {
    /// Field index in a row.
    pub(super) idx: usize,
    /// The header as written.
    pub(super) header: String,
    /// Conversion to SI: multiply by this ...
    pub(super) mul: f64,
    /// ... then divide by this ...
    div: f64,
    /// ... after subtracting this (raw counts' zero offset).
    offset: f64,
}

impl Col {
    /// The value in SI units.
    pub(super) fn convert(&self, v: f64) -> f64 {
        let v = if self.offset == 0.0 {
            v
        } else {
            v - self.offset
        };
        if self.div == 1.0 {
            v * self.mul
        } else {
            v * self.mul / self.div
        }
    }
}

/// The recognised columns of a header.
#[derive(Default)]
pub(super) struct Layout {
    pub(super) time: Option<Col>,
    pub(super) index: Option<Col>,
    pub(super) gyro: [Option<Col>; 3],
    pub(super) accel: [Option<Col>; 3],
    pub(super) mag: [Option<Col>; 3],
    pub(super) temp: Option<Col>,
    pub(super) depth: Option<Col>,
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
            Role::Depth => &mut self.depth,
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

/// The layout of a header row: every recognised column, units resolved against the
/// options; errors for missing, duplicate or conflicting columns.
pub(super) fn parse_header(
    headers: &[String],
    file: &str,
    opts: &ReadOptions,
) -> Result<Layout, ImuError> {
    let mut layout = Layout::default();
    for (idx, header) in headers.iter().enumerate() {
        let Some((role, suffix)) = classify(header) else {
            continue;
        };
        let col = header_col(idx, header, role, suffix, file, opts)?;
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
    check_required(&layout, headers, file)?;
    Ok(layout)
}

/// The unit option for a gyro/accel column: factor, unit name, whether it was set
/// explicitly, and the option's name; `None` for other roles.
fn unit_flag(role: Role, opts: &ReadOptions) -> Option<(f64, &'static str, bool, &'static str)> {
    match role {
        Role::Gyro(_) => {
            let (f, name) = unit_factor_gyro(opts.gyro_unit);
            Some((f, name, opts.gyro_unit != GyroUnit::default(), "gyro_unit"))
        }
        Role::Accel(_) => {
            let (f, name) = unit_factor_accel(opts.accel_unit);
            Some((
                f,
                name,
                opts.accel_unit != AccelUnit::default(),
                "accel_unit",
            ))
        }
        _ => None,
    }
}

/// The column at `idx` with its conversion to SI units; an error if a unit option
/// contradicts the unit in its name.
fn header_col(
    idx: usize,
    header: &str,
    role: Role,
    suffix: Suffix,
    file: &str,
    opts: &ReadOptions,
) -> Result<Col, ImuError> {
    let (mut mul, div) = (suffix.mul, suffix.div);
    // Unit options apply to gyro/accel columns without a unit in their name.
    if let Some((f, flag_unit, explicit, option)) = unit_flag(role, opts) {
        match suffix.unit {
            None => mul = f,
            Some(u) if explicit && u != flag_unit => {
                return Err(ImuError::UnitConflict {
                    file: file.into(),
                    column: header.to_owned(),
                    header_unit: u.into(),
                    flag: opt(option).is(flag_unit).to_string(),
                });
            }
            Some(_) => {}
        }
    }
    // raw counts: (value - zero offset) * scale, in the column's unit
    let (scale, offset) = match role {
        Role::Gyro(_) => (opts.gyro_scale.unwrap_or(1.0), opts.zero_offset),
        Role::Accel(_) => (opts.accel_scale.unwrap_or(1.0), opts.zero_offset),
        _ => (1.0, 0.0),
    };
    Ok(Col {
        idx,
        header: header.to_owned(),
        mul: mul * scale,
        div,
        offset,
    })
}

/// The first 30 headers, quoted, for a missing-column message.
fn found_list(headers: &[String]) -> String {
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
}

/// An error unless the layout has all gyro and accel axes, and all magnetometer axes
/// or none.
fn check_required(layout: &Layout, headers: &[String], file: &str) -> Result<(), ImuError> {
    let missing = |role: Role| {
        let (column, what) = canonical(role);
        ImuError::MissingColumn {
            file: file.into(),
            line: 1,
            column,
            what: what.into(),
            accepted: accepted_list(role).into(),
            found: found_list(headers).into(),
            hint: separator_hint(headers).into(),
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
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Reading

/// A hint for a header that is one cell holding another separator's names (a
/// spreadsheet's CSV with `;` or tabs), else empty.
fn separator_hint(headers: &[String]) -> String {
    let [one] = headers else {
        return String::new();
    };
    match [';', '|']
        .into_iter()
        .find(|&c| one.matches(c).count() >= 2)
    {
        Some(c) => format!(
            ". The header is one cell separated by `{c}`: gyrocomp reads `,`-separated files \
             (or blank-separated ones); save it from the spreadsheet as CSV with `,` between \
             cells and `.` as the decimal mark"
        ),
        None => String::new(),
    }
}

//! Whole-log checks after every row was read: enough samples, an accelerometer that
//! reads gravity (median norm within [0.5 g, 2 g]: a wrong unit is off by ~G0), and no
//! gyro rate beyond any MEMS range (|rate| <= 50 rad/s, about 2865 deg/s: more is deg/s
//! read as rad/s, or raw counts). Each error says what to try.

use super::columns::{classify, Layout, DEG};
use super::error::ImuError;
use super::log::{ImuLog, G0, MIN_SAMPLES};
use super::options::{AccelUnit, ReadOptions};
use crate::spelling::opt;

/// Largest |gyro rate| accepted, rad/s (about 2865 deg/s; beyond any MEMS gyro).
pub(super) const GYRO_LIMIT_RAD_S: f64 = 50.0;

/// The largest |gyro value| beyond [`GYRO_LIMIT_RAD_S`] (the first, among equals), found
/// as the rows are read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct GyroPeak {
    /// The axis, 0..3.
    pub axis: usize,
    /// The value, rad/s.
    pub value: f64,
    /// Its file line.
    pub line: u64,
}

/// Check a freshly read log; `peak` is its gyro's out-of-range peak, if any.
pub(super) fn validate(
    log: &ImuLog,
    layout: &Layout,
    peak: Option<GyroPeak>,
    file: &str,
    opts: &ReadOptions,
) -> Result<(), ImuError> {
    if log.len() < MIN_SAMPLES {
        return Err(ImuError::TooFewSamples {
            file: file.into(),
            found: log.len(),
            min: MIN_SAMPLES,
        });
    }
    check_accel_norm(log, layout, file, opts)?;
    check_gyro_range(peak, layout, file)
}

/// The median (of the sorted values: the middle one, or the mean of the middle two), by
/// selection rather than a full sort.
fn median(mut v: Vec<f64>) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (lower, mid, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    let mid = *mid;
    if n % 2 == 1 {
        mid
    } else {
        // the largest of the lower half is the sorted v[n / 2 - 1]
        let below = lower.iter().copied().max_by(f64::total_cmp).unwrap_or(mid);
        0.5 * (below + mid)
    }
}

/// The median accelerometer norm must be near g.
fn check_accel_norm(
    log: &ImuLog,
    layout: &Layout,
    file: &str,
    opts: &ReadOptions,
) -> Result<(), ImuError> {
    // the median lies in [0.5 g, 2 g] when fewer than half the norms lie below (above)
    // it: the middle one or two are then in range. Only otherwise is it computed.
    let (lo, hi) = ACCEL_NORM_RANGE;
    let (below, above) = log.accel.iter().map(norm).fold((0, 0), |(b, a), v| {
        (b + usize::from(v < lo), a + usize::from(v > hi))
    });
    let half = log.len() / 2;
    if below < half && above < half {
        return Ok(());
    }
    let norms: Vec<f64> = log.accel.iter().map(norm).collect();
    accel_median_verdict(median(norms), layout, file, opts)
}

fn norm(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The range a log's median accelerometer norm must lie in, m/s² (0.5 g to 2 g).
const ACCEL_NORM_RANGE: (f64, f64) = (0.5 * G0, 2.0 * G0);

/// The error for a median accelerometer norm `med` outside [0.5 g, 2 g], with a hint.
fn accel_median_verdict(
    med: f64,
    layout: &Layout,
    file: &str,
    opts: &ReadOptions,
) -> Result<(), ImuError> {
    let (lo, hi) = ACCEL_NORM_RANGE;
    if (lo..=hi).contains(&med) {
        return Ok(());
    }
    let named_unit = layout
        .accel
        .iter()
        .flatten()
        .any(|c| classify(&c.header).is_some_and(|(_, s)| s.unit.is_some()));
    let hint = if named_unit {
        "check the unit in the accelerometer column names, the scale and the columns".to_string()
    } else if med < lo && (lo..=hi).contains(&(med * G0)) {
        format!("the values look like g: try {}", opt("accel_unit").is("g"))
    } else if med > hi && opts.accel_unit == AccelUnit::G && (lo..=hi).contains(&(med / G0)) {
        format!(
            "the values look like m/s^2: try {}",
            opt("accel_unit").is("m/s2")
        )
    } else {
        format!(
            "check the accelerometer unit ({}: m/s2 or g), scale (raw counts?) and columns",
            opt("accel_unit")
        )
    };
    Err(ImuError::AccelNotGravity {
        file: file.into(),
        median: med,
        hint,
    })
}

/// The accelerometer norms of a log read in chunks, tallied without keeping them: how
/// many fall below 0.5 g and above 2 g (which decides the median test exactly, as the
/// whole-log check does) and a histogram of 100 bins per octave (which places the median
/// to 0.7 % for the message).
#[derive(Clone, Debug)]
pub(super) struct NormTally {
    n: u64,
    below: u64,
    above: u64,
    bins: Vec<u64>,
}

/// Histogram range of [`NormTally`]: octaves either side of g, bins per octave.
const OCTAVES: i32 = 16;
const PER_OCTAVE: f64 = 100.0;

impl NormTally {
    pub(super) fn new() -> Self {
        NormTally {
            n: 0,
            below: 0,
            above: 0,
            bins: vec![0; (2 * OCTAVES) as usize * PER_OCTAVE as usize + 2],
        }
    }

    /// Count the norms of `accel`.
    pub(super) fn add(&mut self, accel: &[[f64; 3]]) {
        let last = self.bins.len() - 1;
        for a in accel {
            let v = norm(a);
            self.n += 1;
            self.below += u64::from(v < ACCEL_NORM_RANGE.0);
            self.above += u64::from(v > ACCEL_NORM_RANGE.1);
            let x = ((v / G0).log2() + OCTAVES as f64) * PER_OCTAVE;
            let b = if x.is_nan() || x < 0.0 {
                0
            } else {
                (x as usize + 1).min(last)
            };
            self.bins[b] += 1;
        }
    }

    /// The median from the histogram (the centre of its bin).
    fn median(&self) -> f64 {
        let half = self.n.div_ceil(2);
        let mut acc = 0;
        for (b, &c) in self.bins.iter().enumerate() {
            acc += c;
            if acc >= half.max(1) {
                let x = (b as f64 - 0.5) / PER_OCTAVE - OCTAVES as f64;
                return G0 * x.exp2();
            }
        }
        f64::NAN
    }
}

/// [`validate`] for a log read in chunks: `count` samples, their norms in `tally`.
pub(super) fn validate_tallied(
    count: usize,
    tally: &NormTally,
    layout: &Layout,
    peak: Option<GyroPeak>,
    file: &str,
    opts: &ReadOptions,
) -> Result<(), ImuError> {
    if count < MIN_SAMPLES {
        return Err(ImuError::TooFewSamples {
            file: file.into(),
            found: count,
            min: MIN_SAMPLES,
        });
    }
    // the median lies below 0.5 g (above 2 g) when more than half the norms do
    let med = tally.median();
    if 2 * tally.below > tally.n {
        accel_median_verdict(med.min(0.499 * G0), layout, file, opts)?;
    } else if 2 * tally.above > tally.n {
        accel_median_verdict(med.max(2.001 * G0), layout, file, opts)?;
    }
    check_gyro_range(peak, layout, file)
}

/// Nothing MEMS measures beyond ~2900 deg/s; more is a unit or scale error.
fn check_gyro_range(peak: Option<GyroPeak>, layout: &Layout, file: &str) -> Result<(), ImuError> {
    let Some(GyroPeak {
        axis: a,
        value: v,
        line,
    }) = peak
    else {
        return Ok(());
    };
    let Some(col) = layout.gyro[a].as_ref() else {
        return Ok(());
    };
    let raw = v / col.mul;
    let named_unit = classify(&col.header).is_some_and(|(_, s)| s.unit.is_some());
    let hint = if col.mul == 1.0 && raw.abs() * DEG <= GYRO_LIMIT_RAD_S {
        if named_unit {
            "the values look like deg/s: check the unit in the column name".to_string()
        } else {
            format!(
                "the values look like deg/s: try {}",
                opt("gyro_unit").is("deg/s")
            )
        }
    } else {
        format!(
            "check the gyro unit ({}: rad/s or deg/s), scale (raw counts?) and columns",
            opt("gyro_unit")
        )
    };
    Err(ImuError::GyroOutOfRange {
        file: file.into(),
        line,
        column: col.header.clone(),
        max: v,
        limit: GYRO_LIMIT_RAD_S,
        hint,
    })
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn the_median_by_selection_is_the_sorted_ones() {
        let mut state = 12345u64;
        for n in [1usize, 2, 3, 4, 10, 11, 1000, 1001] {
            let v: Vec<f64> = (0..n)
                .map(|_| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                    ((state >> 11) as f64 / (1u64 << 53) as f64 * 20.0).round() / 2.0
                })
                .collect();
            let mut s = v.clone();
            s.sort_unstable_by(f64::total_cmp);
            let want = if n % 2 == 1 {
                s[n / 2]
            } else {
                0.5 * (s[n / 2 - 1] + s[n / 2])
            };
            assert_eq!(median(v).to_bits(), want.to_bits(), "n = {n}");
        }
        assert!(median(Vec::new()).is_nan());
    }
}

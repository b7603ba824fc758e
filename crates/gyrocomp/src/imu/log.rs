//! The in-memory log: SI units, checked invariants.

use std::path::PathBuf;

/// Standard gravity, m/s^2 (docs/design.md §2).
pub const G0: f64 = 9.80665;

/// An IMU log in SI units.
///
/// Invariants (checked by the reader, assumed by every consumer): all vectors have the
/// same length `n >= MIN_SAMPLES`; `t` is strictly increasing and finite; every value is
/// finite; `gyro` in rad/s (body rate w.r.t. inertial space, body axes); `accel` is the
/// specific force in m/s^2 (a static level tool with z down reads (0, 0, -g)).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImuLog {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Gyro rates, rad/s.
    pub gyro: Vec<[f64; 3]>,
    /// Accelerometer specific force, m/s^2.
    pub accel: Vec<[f64; 3]>,
    /// Magnetometer, any consistent unit (optional).
    pub mag: Option<Vec<[f64; 3]>>,
    /// Temperature, deg C (optional).
    pub temp_c: Option<Vec<f64>>,
    /// Measured depth along the hole, m (optional; MWD logs).
    pub md: Option<Vec<f64>>,
    /// Where the log came from (for messages); `None` for in-memory logs.
    pub source: Option<PathBuf>,
}

/// The fewest samples a log may have.
pub const MIN_SAMPLES: usize = 10;

/// The names of the six inertial channels as [`ImuLog::channel`] numbers them.
pub const CHANNEL_NAMES: [&str; 6] = [
    "gyro x",
    "gyro y",
    "gyro z",
    "accelerometer x",
    "accelerometer y",
    "accelerometer z",
];

impl ImuLog {
    /// Sample `k` of channel `ch`: 0-2 the gyro's x-z, 3-5 the accelerometer's x-z.
    pub fn channel(&self, ch: usize, k: usize) -> f64 {
        if ch < 3 {
            self.gyro[k][ch]
        } else {
            self.accel[k][ch - 3]
        }
    }

    /// [`ImuLog::channel`], to write.
    pub fn channel_mut(&mut self, ch: usize, k: usize) -> &mut f64 {
        if ch < 3 {
            &mut self.gyro[k][ch]
        } else {
            &mut self.accel[k][ch - 3]
        }
    }

    /// Drop every sample and free their memory, keeping only the log's name (what a
    /// pipeline keeps of a log whose samples have been taken over by an objective).
    pub fn release(&mut self) {
        *self = ImuLog {
            source: self.source.take(),
            ..Default::default()
        };
    }

    /// Empty every column (the optional ones stay present), keeping their capacity.
    pub fn clear(&mut self) {
        self.t.clear();
        self.gyro.clear();
        self.accel.clear();
        if let Some(m) = self.mag.as_mut() {
            m.clear();
        }
        for v in [self.temp_c.as_mut(), self.md.as_mut()]
            .into_iter()
            .flatten()
        {
            v.clear();
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True if the log has no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Duration from first to last sample, s.
    pub fn duration(&self) -> f64 {
        match (self.t.first(), self.t.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Mean sample rate, Hz (from the time column).
    pub fn rate_hz(&self) -> f64 {
        if self.len() < 2 {
            return 0.0;
        }
        (self.len() - 1) as f64 / self.duration()
    }

    /// Step `t[k+1] - t[k]` for the sample `k` (the step that sample's rate acts over);
    /// the last sample reuses the previous step.
    pub fn dt(&self, k: usize) -> f64 {
        let n = self.len();
        if n < 2 {
            return 0.0;
        }
        if k + 1 < n {
            self.t[k + 1] - self.t[k]
        } else {
            self.t[n - 1] - self.t[n - 2]
        }
    }

    /// A copy of samples `range` (times kept as they are).
    pub fn slice(&self, range: std::ops::Range<usize>) -> ImuLog {
        ImuLog {
            t: self.t[range.clone()].to_vec(),
            gyro: self.gyro[range.clone()].to_vec(),
            accel: self.accel[range.clone()].to_vec(),
            mag: self.mag.as_ref().map(|m| m[range.clone()].to_vec()),
            temp_c: self.temp_c.as_ref().map(|m| m[range.clone()].to_vec()),
            md: self.md.as_ref().map(|m| m[range.clone()].to_vec()),
            source: self.source.clone(),
        }
    }

    /// A short name for messages: the file name, or `<memory>`.
    pub fn name(&self) -> String {
        self.source
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "<memory>".into())
    }
}

//! How a log file is read: the units of its columns and, for files without a time
//! column in seconds, the sample rate.

/// Unit of the gyro columns in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum GyroUnit {
    /// Radians per second (canonical).
    #[default]
    RadPerS,
    /// Degrees per second.
    DegPerS,
}

/// Unit of the accelerometer columns in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AccelUnit {
    /// m/s^2 (canonical).
    #[default]
    MPerS2,
    /// Multiples of standard gravity.
    G,
}

/// How to read a log: units, and a declared rate for files without a time column in
/// seconds.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ReadOptions {
    /// Unit of the gyro columns.
    pub gyro_unit: GyroUnit,
    /// Unit of the accelerometer columns.
    pub accel_unit: AccelUnit,
    /// Declared sample rate. Required when the file has no time column; when the time
    /// column is a sample index (`n_samples`, `sample`, `index`), `t = index / rate`.
    /// When given with a time column in seconds, it overrides it (`t = row / rate`).
    pub rate_hz: Option<f64>,
}

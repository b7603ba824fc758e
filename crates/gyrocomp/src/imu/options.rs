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

crate::choice::choices!(GyroUnit {
    RadPerS => "rad/s", "radians per second (canonical)";
    DegPerS => "deg/s", "degrees per second";
});

/// Which interval a gyro sample's rate stands for: the log's time convention. A
/// propagation that takes a sample over the wrong interval turns the attitude a
/// fraction of a step too late or too early wherever the rate changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GyroTiming {
    /// Sample k is the mean rate over `[t_k, t_{k+1}]` (what gyrocomp's propagation
    /// assumes).
    #[default]
    Leading,
    /// Sample k is the mean rate over `(t_{k-1}, t_k]`: an integrating gyro (delta
    /// angles, a decimation filter).
    Trailing,
    /// Sample k is the rate at `t_k`, the middle of `[t_k - T/2, t_k + T/2]`: an
    /// instantaneous sample.
    Centred,
}

crate::choice::choices!(GyroTiming {
    Leading => "leading", "sample k is the mean rate over [t_k, t_k+1]";
    Trailing => "trailing", "sample k is the mean rate over (t_k-1, t_k]: an integrating gyro";
    Centred => "centred", "sample k is the rate at t_k";
});

/// Unit of the accelerometer columns in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AccelUnit {
    /// m/s^2 (canonical).
    #[default]
    MPerS2,
    /// Multiples of standard gravity.
    G,
}

crate::choice::choices!(AccelUnit {
    MPerS2 => "m/s2", "m/s^2 (canonical)";
    G => "g", "multiples of standard gravity";
});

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
    /// Given with a time column in seconds it is an error (one of the two is wrong).
    pub rate_hz: Option<f64>,
    /// What a sensor can physically read.
    pub limits: Plausibility,
    /// Raw counts: the gyro columns hold `(value - zero_offset) * gyro_scale` in the gyro
    /// unit (`None`: 1).
    pub gyro_scale: Option<f64>,
    /// Raw counts: the same for the accelerometer columns (`None`: 1).
    pub accel_scale: Option<f64>,
    /// Raw counts: subtracted from every gyro and accelerometer value before its scale.
    pub zero_offset: f64,
}

/// The physical range of a log's values: beyond it a value is a unit error, a corrupt
/// cell or a clock in another unit, and the reader says so with the line and column
/// instead of computing on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plausibility {
    /// Largest |accelerometer component|, m/s² (default 50 g: beyond MEMS navigation
    /// accelerometers; MWD shock spikes of tens of g stay inside).
    pub max_accel_m_s2: f64,
    /// Shortest time step, s (default 1e-5: 100 kHz).
    pub min_step_s: f64,
    /// Longest time step, s (default 10: a log with longer holes is several logs).
    pub max_step_s: f64,
}

impl Default for Plausibility {
    fn default() -> Self {
        Self {
            max_accel_m_s2: 50.0 * super::log::G0,
            min_step_s: 1e-5,
            max_step_s: 10.0,
        }
    }
}

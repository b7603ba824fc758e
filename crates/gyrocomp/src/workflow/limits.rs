//! The ranges every numeric option is held to (the command line's and the Python
//! package's): beyond them a run would not be a calibration (a window longer than an
//! hour, a population of a million) or would not end (iterations, evaluations, time); each
//! is far beyond any real use and still bounds the run's time and memory.

use crate::error::{Error, Result};

/// Population of a metaheuristic.
pub const POP: (f64, f64) = (4.0, 10_000.0);
/// Iterations of a metaheuristic (0: its initial population only).
pub const ITERS: (f64, f64) = (0.0, 1e6);
/// Objective evaluations.
pub const EVALS: (f64, f64) = (1.0, 1e9);
/// A time limit, s (a day).
pub const TIME_S: (f64, f64) = (0.0, 86_400.0);
/// Worker threads.
pub const THREADS: (f64, f64) = (1.0, 1024.0);
/// The box's half-width on each P entry (P within I ± this).
pub const P_HALF: (f64, f64) = (1e-6, 1.0);
/// The box's half-width on each bias, deg/s (the reader's gyro range).
pub const BIAS_HALF_DEG_S: (f64, f64) = (1e-6, 2865.0);
/// A target objective, deg.
pub const TARGET_DEG: (f64, f64) = (0.0, 180.0);
/// The identifiability limit (a fraction of the box half-width).
pub const IDENT: (f64, f64) = (1e-9, 1e3);
/// A window of the objective (moving average, alignment), s.
pub const WINDOW_S: (f64, f64) = (0.0, 3600.0);
/// The initial alignment's window, s.
pub const ALIGN_WINDOW_S: (f64, f64) = (1e-3, 3600.0);
/// LM's residual floor, deg.
pub const RESIDUAL_FLOOR_DEG: (f64, f64) = (0.0, 90.0);
/// Samples between reference epochs.
pub const EPOCH_EVERY: (f64, f64) = (1.0, 1e7);
/// A survey's spacing in time, s (a station per millisecond at most).
pub const EVERY_S: (f64, f64) = (1e-3, 1e7);
/// A survey's spacing in depth, m.
pub const EVERY_M: (f64, f64) = (1e-3, 1e6);
/// A sample rate, Hz.
pub const RATE_HZ: (f64, f64) = (1e-3, 1e6);
/// The reader's accelerometer limit, g.
pub const MAX_ACCEL_G: (f64, f64) = (0.1, 1e4);
/// The reader's time-step limits, s.
pub const STEP_S: (f64, f64) = (1e-9, 1e6);
/// A raw-count scale (unit per count, in magnitude).
pub const COUNT_SCALE: (f64, f64) = (1e-12, 1e12);
/// A raw-count zero offset (in magnitude).
pub const ZERO_OFFSET: (f64, f64) = (0.0, 1e12);
/// Local gravity, m/s^2.
pub const GRAVITY_M_S2: (f64, f64) = (9.7, 9.9);
/// A gyro's delay behind the accelerometer, ms (in magnitude): a MEMS part's group
/// delay is tens of ms at the narrowest filter; a second is no filter's.
pub const DELAY_MS: (f64, f64) = (0.0, 1000.0);

/// `value` is a number within `range` (inclusive), else a bad-input error naming the
/// `option` (as [`crate::spelling::opt`] writes it), its unit and its range.
pub fn within(
    option: impl std::fmt::Display,
    value: f64,
    range: (f64, f64),
    unit: &str,
) -> Result<()> {
    if value.is_finite() && value >= range.0 && value <= range.1 {
        Ok(())
    } else {
        let show = |v: f64| {
            if v != 0.0 && v.is_finite() && !(1e-3..1e7).contains(&v.abs()) {
                format!("{v:e}")
            } else {
                format!("{v}")
            }
        };
        Err(Error::bad_input(format!(
            "{option} must be a number within [{}, {}]{unit}, got {}",
            show(range.0),
            show(range.1),
            show(value)
        )))
    }
}

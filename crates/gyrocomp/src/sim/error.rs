//! Errors of the simulators, and the range check every parameter goes through.

use crate::imu::ImuError;

/// Errors of the simulators.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A scenario or sensor parameter is out of range.
    #[error("invalid {} = {value}: {reason}", crate::spelling::opt(name))]
    InvalidParam {
        /// The option's name (snake_case, as [`crate::spelling::opt`] writes it).
        name: &'static str,
        /// The value given.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A sensor description (truth.json) could not be read.
    #[error("sensor description: {0}")]
    TruthJson(String),
    /// Writing an output file failed.
    #[error("{path}: {msg}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        msg: String,
    },
    /// Writing the IMU log failed.
    #[error(transparent)]
    Imu(#[from] ImuError),
}

impl SimError {
    /// An [`SimError::InvalidParam`] for option `name` with value `value`.
    pub fn invalid(name: &'static str, value: impl std::fmt::Display, reason: &str) -> Self {
        debug_assert!(!name.contains('-'), "option names are snake_case: {name}");
        SimError::InvalidParam {
            name,
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}

/// Check `v` is finite and inside `[lo, hi]`.
pub fn check_range(name: &'static str, v: f64, lo: f64, hi: f64) -> Result<(), SimError> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(SimError::invalid(
            name,
            v,
            &format!("must be finite and in [{lo}, {hi}]"),
        ));
    }
    Ok(())
}

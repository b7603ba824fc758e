//! What a calibration of real logs produced: each log's report (clock, static intervals,
//! accelerometer, the raw and calibrated gyro against the log's own poses), the
//! pose-to-pose run, eq. 5's held-out check, the timing, the warnings.
//! [`super::params::ParamsFile::of_real`] turns it into params.json.

use super::gravity::GravityCheck;
use super::options::ObjectiveKind;
use super::pose_path::PoseRun;
use super::prep::StaticSummary;
use super::timing;
use crate::calibrate::Calibration;
use crate::session::AccelModel;
use serde::Serialize;

/// How a model checks against one log's own poses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseCheck {
    /// Pose-to-pose RMS angle over the transitions, deg.
    pub pose_rms_deg: f64,
    /// Largest |mean compensated rate| over the poses, deg/s.
    pub max_static_deg_s: f64,
    /// Each known turn: integrated rate about its axis, deg.
    pub turn_integrals_deg: Vec<f64>,
    /// Worst |(|∫| - angle)| / angle over the known turns, %.
    pub worst_turn_error_pct: Option<f64>,
}

/// One log of a calibration.
#[derive(Clone, Debug, Serialize)]
pub struct LogReport {
    /// The log.
    pub log: String,
    /// Its bias, rad/s.
    pub bias_rad_s: [f64; 3],
    /// The clock: uniform or fitted, rate, jitter, gaps.
    pub clock: serde_json::Value,
    /// The static intervals found.
    pub statics: Vec<StaticSummary>,
    /// The accelerometer fit (or the model given).
    pub accel: serde_json::Value,
    /// The raw gyro against the log's own poses (pose objective only).
    pub raw: Option<PoseCheck>,
    /// The calibrated gyro against them.
    pub calibrated: Option<PoseCheck>,
    /// The preparation's warnings.
    pub warnings: Vec<String>,
}

/// Everything a calibration of real logs produced ([`super::params::ParamsFile::of_real`]
/// of it is params.json).
#[derive(Clone, Debug, Serialize)]
pub struct RealCalibration {
    /// The objective it ran on.
    pub objective: ObjectiveKind,
    /// Why, in words.
    pub objective_reason: String,
    /// The calibration of the first log (method, model, J, identifiability, history).
    pub calibration: Calibration,
    /// The accelerometer model of the first log, if any.
    pub accel: Option<AccelModel>,
    /// Every log.
    pub logs: Vec<LogReport>,
    /// The pose-to-pose stages, the self-check and the family.
    pub poses: Option<PoseRun>,
    /// The eq. 5 path's held-out check and what it wrote.
    pub gravity_check: Option<GravityCheck>,
    /// The gyro timing applied to the first log (params.json's `gyro_timing`).
    pub timing: Option<timing::TimingReport>,
    /// Every warning, one line each.
    pub warnings: Vec<String>,
    /// Wall time, s.
    pub elapsed_s: f64,
}

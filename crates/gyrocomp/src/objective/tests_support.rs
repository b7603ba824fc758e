//! Test logs shared by the objective's tests.

use super::ObjectiveOptions;
use crate::attitude::from_euler;
use crate::imu::ImuLog;
use nalgebra::Vector3;

/// A log whose true attitude is a known smooth rotation (rates derived exactly),
/// with the accelerometer reading exact gravity.
pub fn wobble_log(n: usize, rate: f64) -> ImuLog {
    let att = |t: f64| from_euler(0.3 * (0.7 * t).sin(), 0.2 * (0.45 * t).cos() - 0.1, 1.5 * t);
    let t: Vec<f64> = (0..n).map(|k| k as f64 / rate).collect();
    let qs: Vec<_> = t.iter().map(|&x| att(x)).collect();
    let mut gyro = Vec::new();
    let mut accel = Vec::new();
    for k in 0..n {
        let j = if k + 1 < n { k } else { k - 1 };
        let d = (qs[j].inverse() * qs[j + 1]).scaled_axis() / (t[j + 1] - t[j]);
        gyro.push([d.x, d.y, d.z]);
        let g = qs[k].inverse() * Vector3::new(0.0, 0.0, 9.80665);
        accel.push([-g.x, -g.y, -g.z]);
    }
    ImuLog {
        t,
        gyro,
        accel,
        ..Default::default()
    }
}

/// The two track forms a test runs through: the default (1 s windows every 0.1 s) and
/// an epoch at every sample without windows, with the Earth rate.
pub fn windows_and_points() -> [ObjectiveOptions; 2] {
    [
        ObjectiveOptions::default(),
        ObjectiveOptions {
            epoch_every: Some(1),
            accel_window_s: 0.0,
            latitude_deg: Some(40.0),
            ..Default::default()
        },
    ]
}

//! What is known of the real log's truth, and how a model measures against it: each
//! `*_rot` section of `sections.json` (a [`Section`] of the session module) is one full
//! turn about that body axis (the integral of that axis' rate is ±360 deg, of the other
//! two 0), and the static poses have zero rate (Earth rate aside, ~0.004 deg/s). Targets:
//! every turn within 1 % of 360 deg, every static mean rate under 0.05 deg/s; the
//! calibration pipeline's own, stricter targets are 0.05 % and 0.01 deg/s.
//!
//! A model with a g-sensitivity `G` is compensated with the specific force of the log it
//! is checked on (`P (w - b - G f)`): the experiment checks every model on the log with
//! the session module's accelerometer calibration applied.
//!
//! Where gravity cannot reach a target the report says why: a rotation about the
//! vertical does not move gravity in the tool frame, so the part of a turn about the
//! vertical is invisible to the objective. For each turn the angle between the
//! instantaneous rotation axis and the accelerometer's gravity is computed (rate-weighted
//! mean): near 0 deg the turn is invisible, near 90 deg fully visible.

use gyrocomp::imu::ImuLog;
use gyrocomp::model::ErrorModel;
use gyrocomp::session::{Section, SectionKind};
use nalgebra::Vector3;

/// Turn target: |integral| within this fraction of 360 deg.
pub const TURN_TOL: f64 = 0.01;
/// Static target: |mean rate| under this, deg/s.
pub const STATIC_TOL_DEG_S: f64 = 0.05;
/// The calibration pipeline's turn target: within this fraction of the known angle
/// (0.2 %, 0.72 deg of 360). The held-out check may keep P diagonal (on the real log a
/// full P's cross-axis terms make the held-out transitions worse), and a diagonal P
/// leaves each turn's off-axis components (2-3.5 deg there), which imucal's full fit
/// folds into the axis to reach 0 by construction; the scales then balance the turns
/// against the transitions and poses.
pub const STRICT_TURN_TOL: f64 = 0.002;
/// The calibration pipeline's static target (issue 20's: imucal's 0.002-0.004 deg/s with
/// its g-sensitivity term), deg/s.
pub const STRICT_STATIC_TOL_DEG_S: f64 = 0.005;

/// True for a turn (a rotation section, `*_rot`).
pub fn is_turn(s: &Section) -> bool {
    s.kind() == SectionKind::Rotation
}

/// The body axis (0, 1, 2) a turn is about; `None` for a static pose.
pub fn turn_axis(s: &Section) -> Option<usize> {
    s.axis().map(|a| a.index())
}

/// Mean specific force over a section, m/s^2.
pub fn mean_accel(log: &ImuLog, s: &Section) -> [f64; 3] {
    let mut a = Vector3::zeros();
    for k in s.start..s.end {
        a += Vector3::from(log.accel[k]);
    }
    let v = a / (s.end - s.start) as f64;
    [v.x, v.y, v.z]
}

/// The compensated rate of sample `k`: `P (w - b - G f)` with the log's specific force
/// (`G` = 0 without a g-sensitivity).
fn rate(log: &ImuLog, m: &ErrorModel, k: usize) -> Vector3<f64> {
    m.compensate_with_force(&Vector3::from(log.gyro[k]), &Vector3::from(log.accel[k]))
}

/// Integral of each compensated axis over a section, deg (the g-sensitivity, if any,
/// compensated with the log's accelerometer).
pub fn integrals(log: &ImuLog, m: &ErrorModel, s: &Section) -> [f64; 3] {
    let mut acc = Vector3::zeros();
    for k in s.start..s.end {
        acc += rate(log, m, k) * log.dt(k);
    }
    [acc.x, acc.y, acc.z].map(f64::to_degrees)
}

/// Mean compensated rate of each axis over a section, deg/s (the g-sensitivity, if any,
/// compensated with the log's accelerometer).
pub fn mean_rate(log: &ImuLog, m: &ErrorModel, s: &Section) -> [f64; 3] {
    let mut acc = Vector3::zeros();
    for k in s.start..s.end {
        acc += rate(log, m, k);
    }
    let v = acc / (s.end - s.start) as f64;
    [v.x, v.y, v.z].map(f64::to_degrees)
}

/// Geometry of a turn against gravity.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TurnGeometry {
    /// Rate-weighted mean angle between the rotation axis and the gravity line, deg
    /// (0 = about the vertical, invisible to gravity; 90 = about a horizontal axis).
    pub axis_gravity_deg: f64,
    /// Fraction of the turn's angle about the vertical: rate-weighted mean |cos|.
    pub vertical_fraction: f64,
    /// Mean gravity direction in the tool frame during the turn (unit).
    pub gravity_body: [f64; 3],
}

/// The angle between the (raw) rotation axis and the accelerometer gravity during `s`.
pub fn turn_geometry(log: &ImuLog, s: &Section) -> TurnGeometry {
    let mut wsum = 0.0;
    let mut ang = 0.0;
    let mut cos = 0.0;
    let mut g = Vector3::zeros();
    for k in s.start..s.end {
        let w = Vector3::from(log.gyro[k]);
        let f = Vector3::from(log.accel[k]);
        g -= f;
        let (nw, nf) = (w.norm(), f.norm());
        if nw > 0.0 && nf > 0.0 {
            let c = (w.dot(&f) / (nw * nf)).abs().min(1.0);
            ang += nw * c.acos().to_degrees();
            cos += nw * c;
            wsum += nw;
        }
    }
    let gn = if g.norm() > 0.0 { g / g.norm() } else { g };
    TurnGeometry {
        axis_gravity_deg: if wsum > 0.0 { ang / wsum } else { f64::NAN },
        vertical_fraction: if wsum > 0.0 { cos / wsum } else { f64::NAN },
        gravity_body: [gn.x, gn.y, gn.z],
    }
}

/// Check numbers of one model on the log.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Checks {
    /// Per turn: (name, integrals x, y, z in deg).
    pub turns: Vec<(String, [f64; 3])>,
    /// Per static pose: (name, mean rate x, y, z in deg/s).
    pub statics: Vec<(String, [f64; 3])>,
    /// Worst |(|integral about the turn axis| - angle)| / angle over the turns of known
    /// angle (360 deg for `*_rot`).
    pub worst_turn_rel: f64,
    /// Worst |integral| about an axis other than the turn's, deg.
    pub worst_off_axis_deg: f64,
    /// Worst |mean rate| over the static poses and axes, deg/s.
    pub worst_static_deg_s: f64,
}

impl Checks {
    /// True if every turn is within 1 % of 360 deg.
    pub fn turns_ok(&self) -> bool {
        self.worst_turn_rel <= TURN_TOL
    }

    /// True if every static mean rate is under 0.05 deg/s.
    pub fn statics_ok(&self) -> bool {
        self.worst_static_deg_s < STATIC_TOL_DEG_S
    }

    /// True if every turn is within [`STRICT_TURN_TOL`] and every static mean rate under
    /// [`STRICT_STATIC_TOL_DEG_S`] (the calibration pipeline's targets).
    pub fn strict_ok(&self) -> bool {
        self.worst_turn_rel <= STRICT_TURN_TOL && self.worst_static_deg_s < STRICT_STATIC_TOL_DEG_S
    }
}

/// The check numbers of `m` on the log (turns against their known angle; a rotation
/// without one is integrated but not scored).
pub fn checks(log: &ImuLog, sections: &[Section], m: &ErrorModel) -> Checks {
    let mut turns = Vec::new();
    let mut statics = Vec::new();
    let mut worst_turn_rel: f64 = 0.0;
    let mut worst_off: f64 = 0.0;
    let mut worst_static: f64 = 0.0;
    for s in sections {
        if is_turn(s) {
            let i = integrals(log, m, s);
            if let (Some(a), Some(angle)) = (turn_axis(s), s.known_angle_deg()) {
                worst_turn_rel = worst_turn_rel.max((i[a].abs() - angle).abs() / angle);
                for (b, v) in i.iter().enumerate() {
                    if b != a {
                        worst_off = worst_off.max(v.abs());
                    }
                }
            }
            turns.push((s.name.clone(), i));
        } else {
            let r = mean_rate(log, m, s);
            worst_static = r.iter().fold(worst_static, |w, v| w.max(v.abs()));
            statics.push((s.name.clone(), r));
        }
    }
    Checks {
        turns,
        statics,
        worst_turn_rel,
        worst_off_axis_deg: worst_off,
        worst_static_deg_s: worst_static,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrals_and_geometry_of_a_synthetic_turn() {
        // 100 Hz, 1 s static, then 360 deg about x in 2 s with gravity along -z (x horizontal)
        let n = 300;
        let mut log = ImuLog {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            gyro: vec![[0.0; 3]; n],
            accel: vec![[0.0, 0.0, -9.8]; n],
            ..Default::default()
        };
        for k in 100..300 {
            log.gyro[k] = [std::f64::consts::PI, 0.0, 0.0];
        }
        let turn = Section::known("x_rot", 100, 300).unwrap();
        let pose = Section::known("x_p", 0, 100).unwrap();
        let i = integrals(&log, &ErrorModel::nominal(), &turn);
        assert!((i[0] - 360.0).abs() < 1e-9 && i[1].abs() < 1e-12);
        let g = turn_geometry(&log, &turn);
        assert!((g.axis_gravity_deg - 90.0).abs() < 1e-9 && g.vertical_fraction < 1e-12);
        let c = checks(&log, &[pose.clone(), turn], &ErrorModel::nominal());
        assert!(c.turns_ok() && c.statics_ok());
        let mut m = ErrorModel::nominal();
        m.bias.x = 0.1f64.to_radians();
        let c = checks(&log, &[pose], &m);
        assert!(!c.statics_ok());
        assert!((c.worst_static_deg_s - 0.1).abs() < 1e-9);
    }

    #[test]
    fn a_g_sensitivity_is_compensated_with_the_logs_specific_force() {
        // at rest with +z up; the gyro reads b + G f, G = 0.02 deg/s per g from z into x
        let n = 200;
        let f = [0.0, 0.0, gyrocomp::imu::G0];
        let (b, gxz) = (0.05f64.to_radians(), 0.02f64.to_radians());
        let log = ImuLog {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            gyro: vec![[b + gxz, 0.0, 0.0]; n],
            accel: vec![f; n],
            ..Default::default()
        };
        let pose = Section::known("z_p", 0, n).unwrap();
        let mut m = ErrorModel::nominal();
        m.bias.x = b;
        // without G the check sees the g-dependent part, with G nothing
        assert!((mean_rate(&log, &m, &pose)[0] - 0.02).abs() < 1e-9);
        let mut g = [0.0; 9];
        g[2] = gxz;
        let mg = m.with_g(&g);
        assert!(mean_rate(&log, &mg, &pose)[0].abs() < 1e-12);
        // a zero G is the model without one
        let m0 = m.with_g(&[0.0; 9]);
        assert_eq!(mean_rate(&log, &m0, &pose), mean_rate(&log, &m, &pose));
        let c = checks(&log, &[pose], &mg);
        assert!(c.strict_ok() && c.worst_static_deg_s < 1e-9);
    }

    #[test]
    fn a_rotation_of_unknown_angle_is_integrated_but_not_scored() {
        let n = 100;
        let log = ImuLog {
            t: (0..n).map(|k| k as f64 * 0.01).collect(),
            gyro: vec![[0.0, 0.0, 1.0]; n],
            accel: vec![[0.0, 0.0, gyrocomp::imu::G0]; n],
            ..Default::default()
        };
        let s = Section::custom_rotation("spin", 0, n, gyrocomp::session::Axis::Z, None);
        assert!(is_turn(&s) && turn_axis(&s) == Some(2));
        let c = checks(&log, &[s], &ErrorModel::nominal());
        assert_eq!(c.turns.len(), 1);
        assert!(c.turns[0].1[2] > 50.0 && c.worst_turn_rel == 0.0);
    }
}

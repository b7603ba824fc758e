//! What is known of the real log's truth, and how a model measures against it: each
//! `*_rot` section of `sections.json` is one full turn about that body axis (the integral
//! of that axis' rate is ±360 deg, of the other two 0), and the static poses have zero
//! rate (Earth rate aside, ~0.004 deg/s). Targets: every turn within 1 % of 360 deg,
//! every static mean rate under 0.05 deg/s.
//!
//! Where gravity cannot reach a target the report says why: a rotation about the
//! vertical does not move gravity in the tool frame, so the part of a turn about the
//! vertical is invisible to the objective. For each turn the angle between the
//! instantaneous rotation axis and the accelerometer's gravity is computed (rate-weighted
//! mean): near 0 deg the turn is invisible, near 90 deg fully visible.

use crate::imu::ImuLog;
use crate::model::ErrorModel;
use nalgebra::Vector3;

/// Turn target: |integral| within this fraction of 360 deg.
pub const TURN_TOL: f64 = 0.01;
/// Static target: |mean rate| under this, deg/s.
pub const STATIC_TOL_DEG_S: f64 = 0.05;

/// A named sample range `[start, end)` of the log.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Section {
    /// Name from sections.json (`x_p`, `x_rot`, ...).
    pub name: String,
    /// First sample.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
}

impl Section {
    /// True for the turns (`*_rot`).
    pub fn is_turn(&self) -> bool {
        self.name.ends_with("_rot")
    }

    /// The body axis (0, 1, 2) a turn is about, from its name.
    pub fn axis(&self) -> Option<usize> {
        match self.name.chars().next() {
            Some('x') => Some(0),
            Some('y') => Some(1),
            Some('z') => Some(2),
            _ => None,
        }
    }
}

/// A per-axis accelerometer correction `f' = (f - bias) / scale` from the six static
/// poses (the accelerometer step of a Ferraris calibration): for each axis, the pose with
/// that axis up reads `+g scale + bias`, the pose with it down `-g scale + bias`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AccelCorrection {
    /// Bias per axis, m/s^2.
    pub bias: [f64; 3],
    /// Scale per axis (1 = perfect).
    pub scale: [f64; 3],
}

impl AccelCorrection {
    /// From the static poses `x_p`/`x_a`, `y_p`/`y_a`, `z_p`/`z_a` (whichever of each pair
    /// reads positive along its axis is "up"); `None` when a pair is missing.
    pub fn from_poses(log: &ImuLog, sections: &[Section]) -> Option<Self> {
        let mean = |s: &Section| -> Vector3<f64> {
            let mut a = Vector3::zeros();
            for k in s.start..s.end {
                a += Vector3::from(log.accel[k]);
            }
            a / (s.end - s.start) as f64
        };
        let mut bias = [0.0; 3];
        let mut scale = [1.0; 3];
        for (a, name) in ["x", "y", "z"].iter().enumerate() {
            let pair: Vec<Vector3<f64>> = sections
                .iter()
                .filter(|s| !s.is_turn() && s.name.starts_with(name))
                .map(mean)
                .collect();
            if pair.len() != 2 {
                return None;
            }
            let (u, d) = if pair[0][a] > pair[1][a] {
                (pair[0][a], pair[1][a])
            } else {
                (pair[1][a], pair[0][a])
            };
            bias[a] = (u + d) / 2.0;
            scale[a] = (u - d) / (2.0 * crate::imu::G0);
            if !(scale[a] > 0.5 && scale[a] < 1.5) {
                return None;
            }
        }
        Some(Self { bias, scale })
    }

    /// Apply to a specific force, m/s^2.
    pub fn apply(&self, f: &[f64; 3]) -> [f64; 3] {
        core::array::from_fn(|a| (f[a] - self.bias[a]) / self.scale[a])
    }

    /// A copy of `log` with the accelerometer corrected.
    pub fn corrected(&self, log: &ImuLog) -> ImuLog {
        let mut out = log.clone();
        for f in &mut out.accel {
            *f = self.apply(f);
        }
        out
    }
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

/// Integral of each compensated axis over a section, deg.
pub fn integrals(log: &ImuLog, m: &ErrorModel, s: &Section) -> [f64; 3] {
    let mut acc = Vector3::zeros();
    for k in s.start..s.end {
        acc += m.compensate(&Vector3::from(log.gyro[k])) * log.dt(k);
    }
    [acc.x, acc.y, acc.z].map(f64::to_degrees)
}

/// Mean compensated rate of each axis over a section, deg/s.
pub fn mean_rate(log: &ImuLog, m: &ErrorModel, s: &Section) -> [f64; 3] {
    let mut acc = Vector3::zeros();
    for k in s.start..s.end {
        acc += m.compensate(&Vector3::from(log.gyro[k]));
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
    /// Worst |(|integral about the turn axis| - 360)| / 360 over the turns.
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
}

/// The check numbers of `m` on the log.
pub fn checks(log: &ImuLog, sections: &[Section], m: &ErrorModel) -> Checks {
    let mut turns = Vec::new();
    let mut statics = Vec::new();
    let mut worst_turn_rel: f64 = 0.0;
    let mut worst_off: f64 = 0.0;
    let mut worst_static: f64 = 0.0;
    for s in sections {
        if s.is_turn() {
            let i = integrals(log, m, s);
            if let Some(a) = s.axis() {
                worst_turn_rel = worst_turn_rel.max((i[a].abs() - 360.0).abs() / 360.0);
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
        let turn = Section {
            name: "x_rot".into(),
            start: 100,
            end: 300,
        };
        let pose = Section {
            name: "x_p".into(),
            start: 0,
            end: 100,
        };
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
}

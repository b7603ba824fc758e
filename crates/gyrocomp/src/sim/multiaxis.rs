//! Multi-axis calibration sequence (imu_tk-style multi-position calibration): start
//! level and static, then rotations about the body axes in both senses, each about an
//! axis that is horizontal at the time (so gravity sees that axis's scale and
//! cross-coupling), with static pauses in varied orientations (z down/up, x down/up,
//! y down/up) so every bias component is seen. All 12 entries of Q are identifiable
//! from gravity alone.
//!
//! Each rotation has a smooth rate profile: raised-cosine ramps of `ramp_s` up to
//! `rot_rate_deg_s`, a plateau, and a ramp down.

use super::error::{check_range, SimError};
use super::output::{assemble, Parts, Phase, SimOutput};
use super::rng::{rng, STREAM_MOTION};
use super::sensor::SensorNoise;
use super::tool::{ToolDefaults, ToolParams};
use super::trajectory;
use crate::spelling::opt;
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Default rotation sequence: `x+90,z+90,z-180,z+90,x-90,y+90,y-180,y+90,x+180,x-180,x-90,x+90`.
pub const DEFAULT_SEQUENCE: &str =
    "x+90,z+90,z-180,z+90,x-90,y+90,y-180,y+90,x+180,x-180,x-90,x+90";

/// Parameters of the multi-axis scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MultiaxisParams {
    /// Sample rate, Hz
    pub rate_hz: f64,
    /// Initial static (level, z down) interval, s
    pub static_start_s: f64,
    /// Static pause after each rotation, s
    pub pause_s: f64,
    /// Plateau rate of each rotation, deg/s
    pub rot_rate_deg_s: f64,
    /// Duration of each raised-cosine rate ramp, s
    pub ramp_s: f64,
    /// Rotations about body axes, comma-separated AXIS SIGN DEGREES, e.g. `x+90,z-180`
    pub sequence: String,
    /// Tool and environment options.
    pub tool: ToolParams,
}

impl Default for MultiaxisParams {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            static_start_s: 2.0,
            pause_s: 1.5,
            rot_rate_deg_s: 90.0,
            ramp_s: 0.3,
            sequence: DEFAULT_SEQUENCE.to_string(),
            tool: Default::default(),
        }
    }
}

/// Default noise of the scenario: [`SensorNoise::lab`].
pub fn default_noise() -> SensorNoise {
    SensorNoise::lab()
}

/// One rotation of the sequence: body axis index (0 = x) and signed angle, rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotation {
    /// Body axis: 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// Signed angle, rad (right-handed about the body axis).
    pub angle: f64,
}

/// Parse a sequence like `x+90,z-180` into rotations.
pub fn parse_sequence(text: &str) -> Result<Vec<Rotation>, SimError> {
    let bad = |item: &str, why: &str| SimError::invalid("sequence", item, why);
    let mut out = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let mut chars = item.chars();
        let axis = match chars.next().map(|c| c.to_ascii_lowercase()) {
            Some('x') => 0,
            Some('y') => 1,
            Some('z') => 2,
            _ => return Err(bad(item, "each rotation starts with the axis x, y or z")),
        };
        let deg: f64 = chars
            .as_str()
            .parse()
            .map_err(|_| bad(item, "expected AXIS then a signed angle in deg, e.g. x+90"))?;
        if !deg.is_finite() || deg == 0.0 || deg.abs() > 720.0 {
            return Err(bad(item, "angle must be non-zero and at most 720 deg"));
        }
        out.push(Rotation {
            axis,
            angle: deg.to_radians(),
        });
    }
    if out.is_empty() {
        return Err(bad(text, "needs at least one rotation"));
    }
    Ok(out)
}

/// Angle (rad, >= 0) swept after `tau` s by a rotation of total `total` rad with ramps
/// `r` s and plateau rate `omega` rad/s; returns also the rotation's duration.
fn profile(total: f64, omega: f64, r: f64) -> (f64, f64) {
    // duration T with area omega (T - r) = total; at least two ramps
    let t = (total / omega + r).max(2.0 * r);
    (t, total / (t - r))
}

fn swept(tau: f64, total: f64, dur: f64, omega: f64, r: f64) -> f64 {
    let up = |s: f64| omega * (s / 2.0 - r / (2.0 * PI) * (PI * s / r).sin());
    if tau <= 0.0 {
        0.0
    } else if tau >= dur {
        total
    } else if tau <= r {
        up(tau)
    } else if tau >= dur - r {
        total - up(dur - tau)
    } else {
        omega * (r / 2.0 + (tau - r))
    }
}

impl MultiaxisParams {
    /// Check the parameters are in range.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("rate_hz", self.rate_hz, 10.0, 100_000.0)?;
        check_range("static_start_s", self.static_start_s, 0.0, 3600.0)?;
        check_range("pause_s", self.pause_s, 0.0, 3600.0)?;
        check_range("rot_rate_deg_s", self.rot_rate_deg_s, 1.0, 2000.0)?;
        check_range("ramp_s", self.ramp_s, 0.0, 60.0)?;
        if self.rot_rate_deg_s / self.rate_hz >= 90.0 {
            return Err(SimError::invalid(
                "rot_rate_deg_s",
                self.rot_rate_deg_s,
                &format!(
                    "must turn less than 90 deg per sample (raise {})",
                    opt("rate_hz")
                ),
            ));
        }
        parse_sequence(&self.sequence).map(|_| ())
    }
}

/// Simulate the multi-axis sequence with motion/noise seed `seed`.
pub fn simulate(p: &MultiaxisParams, seed: u64) -> Result<SimOutput, SimError> {
    p.validate()?;
    let rots = parse_sequence(&p.sequence)?;
    let defaults = ToolDefaults::mwd(default_noise());
    let sensor = p.tool.resolve(&defaults)?;
    let faults = p.tool.faults(&defaults)?;
    let mut mrng = rng(seed, STREAM_MOTION);
    let heading = mrng.gen_range(0.0..std::f64::consts::TAU);
    let r = p.ramp_s.max(1e-3);
    let omega = p.rot_rate_deg_s.to_radians();
    let axes = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()];

    // segments: (start time, duration, start attitude, rotation, plateau rate)
    let mut segs = Vec::with_capacity(rots.len());
    let mut phases = vec![Phase {
        kind: "static".into(),
        t0_s: 0.0,
        t1_s: p.static_start_s,
    }];
    let mut t0 = p.static_start_s;
    let mut q = trajectory::rot_z(heading);
    for rot in &rots {
        let (dur, om) = profile(rot.angle.abs(), omega, r);
        segs.push((t0, dur, q, *rot, om));
        let name = ["x", "y", "z"][rot.axis];
        let sign = if rot.angle > 0.0 { "+" } else { "-" };
        phases.push(Phase {
            kind: format!("rotation-{name}{sign}"),
            t0_s: t0,
            t1_s: t0 + dur,
        });
        phases.push(Phase {
            kind: "static".into(),
            t0_s: t0 + dur,
            t1_s: t0 + dur + p.pause_s,
        });
        q *= UnitQuaternion::from_axis_angle(&axes[rot.axis], rot.angle);
        t0 += dur + p.pause_s;
    }
    let t_end = t0;
    let n = (t_end * p.rate_hz).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64 / p.rate_hz).collect();
    let first = trajectory::rot_z(heading);
    let mut att = Vec::with_capacity(n);
    let mut s = 0;
    for &tk in &t {
        while s + 1 < segs.len() && tk >= segs[s + 1].0 {
            s += 1;
        }
        let (st, dur, q0, rot, om) = segs[s];
        if tk < st {
            att.push(first);
            continue;
        }
        let a = swept(tk - st, rot.angle.abs(), dur, om, r) * rot.angle.signum();
        att.push(q0 * UnitQuaternion::from_axis_angle(&axes[rot.axis], a));
    }
    Ok(assemble(Parts {
        scenario: "multiaxis",
        seed,
        rate_hz: p.rate_hz,
        tool: &p.tool,
        sensor: &sensor,
        faults,
        t,
        q: att,
        extra_force: None,
        mag_field_n: None,
        phases,
        shock_times_s: Vec::new(),
        params: serde_json::to_value(p).expect("params serialise"),
        md: None,
    }))
}

#[cfg(test)]
mod tests {
    use super::super::{output::gravity_body, sensor::DEG};
    use super::*;
    use crate::model::ErrorModel;
    use nalgebra::{DMatrix, DVector, Matrix3};

    #[test]
    fn sequence_is_identifiable_by_construction() {
        let p = MultiaxisParams::default();
        let out = simulate(&p, 1).unwrap();
        let d = out.log.duration();
        assert!((30.0..=41.0).contains(&d), "duration {d}");
        let w = out.true_rates();
        // propagation reproduces the attitudes
        let prop = trajectory::propagate(out.true_attitude[0], &out.log.t, &w);
        let worst = prop
            .iter()
            .zip(&out.true_attitude)
            .map(|(a, b)| trajectory::angle_between(a, b))
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst:e}");
        // each rotation axis is horizontal; each axis turns in both senses
        let mut senses = [[false; 2]; 3];
        for ph in out
            .truth
            .phases
            .iter()
            .filter(|p| p.kind.starts_with("rotation"))
        {
            let k = (ph.t0_s * p.rate_hz).round() as usize;
            let axis = match &ph.kind[9..10] {
                "x" => 0,
                "y" => 1,
                _ => 2,
            };
            let a_n = out.true_attitude[k] * Vector3::ith(axis, 1.0);
            assert!(a_n.z.abs() < 1e-9, "{} axis not horizontal", ph.kind);
            senses[axis][(ph.kind.ends_with('+')) as usize] = true;
        }
        assert!(senses.iter().all(|s| s[0] && s[1]));
        // static poses see gravity along +-x, +-y, +-z
        let mut seen = [[false; 2]; 3];
        for ph in out.truth.phases.iter().filter(|p| p.kind == "static") {
            let k = (((ph.t0_s + ph.t1_s) / 2.0) * p.rate_hz).round() as usize;
            let g = gravity_body(&out.true_attitude[k]) / crate::imu::G0;
            for i in 0..3 {
                if g[i].abs() > 0.99 {
                    seen[i][(g[i] > 0.0) as usize] = true;
                }
            }
        }
        assert!(seen.iter().all(|s| s[0] && s[1]), "{seen:?}");
        // the peak rate is the plateau rate
        let peak = w.iter().map(|w| w.norm()).fold(0.0, f64::max) / DEG;
        assert!((peak - 90.0).abs() < 0.5, "{peak}");
    }

    /// Gauss-Newton on the gravity residuals `G x g_hat` (10 Hz epochs, unfiltered
    /// accelerometer, initial roll/pitch from 1 s of accelerometer) from the nominal
    /// model; returns the fitted Q and the Jacobian's condition number.
    fn gauss_newton(out: &SimOutput) -> (Vec<f64>, f64) {
        let log = &out.log;
        let n = log.len();
        let m = (log.rate_hz().round() as usize).min(n);
        let f: Vector3<f64> = log.accel[..m]
            .iter()
            .map(|a| Vector3::from(*a))
            .sum::<Vector3<f64>>()
            / m as f64;
        let g0 = -f.normalize();
        let q0 = UnitQuaternion::rotation_between(&g0, &Vector3::z()).unwrap();
        let epochs: Vec<usize> = (0..n).step_by(10).collect();
        let refs: Vec<Vector3<f64>> = epochs
            .iter()
            .map(|&k| -Vector3::from(log.accel[k]).normalize())
            .collect();
        let residuals = |q: &[f64]| -> DVector<f64> {
            let model = ErrorModel::from_slice(q).unwrap();
            let mut r = DVector::zeros(3 * epochs.len());
            let mut cur = q0;
            let mut e = 0;
            for k in 0..n {
                if e < epochs.len() && epochs[e] == k {
                    let g = cur.inverse_transform_vector(&Vector3::z());
                    r.fixed_rows_mut::<3>(3 * e).copy_from(&refs[e].cross(&g));
                    e += 1;
                }
                if k + 1 < n {
                    let w = model.compensate(&Vector3::from(log.gyro[k]));
                    cur *= trajectory::quat_exp(&(w * log.dt(k)));
                }
            }
            r
        };
        let mut x: Vec<f64> = ErrorModel::nominal().to_q().to_vec();
        let mut cond = f64::INFINITY;
        for _ in 0..5 {
            let r0 = residuals(&x);
            let mut jac = DMatrix::zeros(r0.len(), 12);
            for i in 0..12 {
                let h = 1e-6;
                let mut xp = x.clone();
                xp[i] += h;
                let mut xm = x.clone();
                xm[i] -= h;
                jac.set_column(i, &((residuals(&xp) - residuals(&xm)) / (2.0 * h)));
            }
            let svd = jac.svd(true, true);
            cond = svd.singular_values.max() / svd.singular_values.min();
            let dx = svd.solve(&(-&r0), 1e-12).unwrap();
            for i in 0..12 {
                x[i] += dx[i];
            }
        }
        (x, cond)
    }

    /// Least squares recovers every entry of Q within 2e-3 on the default log.
    #[test]
    fn least_squares_recovers_q() {
        let out = simulate(&MultiaxisParams::default(), 2).unwrap();
        let (x, cond) = gauss_newton(&out);
        assert!(cond < 1e4, "ill-conditioned: {cond}");
        let truth = out.truth.q.clone();
        let err: Vec<f64> = x.iter().zip(&truth).map(|(a, b)| (a - b).abs()).collect();
        let worst = err.iter().cloned().fold(0.0, f64::max);
        assert!(worst < 2e-3, "errors {err:?}");
        // and the true S is consistent with P
        let p = Matrix3::from_row_slice(&truth[..9]);
        let s = Matrix3::from_fn(|r, c| out.truth.s[r][c]);
        assert!((p * (Matrix3::identity() + s) - Matrix3::identity()).norm() < 1e-12);
    }

    #[test]
    fn sequence_parsing() {
        let r = parse_sequence("x+90, Z-180").unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].axis, 2);
        assert!((r[1].angle + PI).abs() < 1e-15);
        assert!(parse_sequence("w+90").is_err());
        assert!(parse_sequence("x+ab").is_err());
        assert!(parse_sequence("").is_err());
        assert!(parse_sequence("x0").is_err());
    }
}

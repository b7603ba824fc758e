//! A hand-held multi-position session (imu_tk's protocol): an initial static interval,
//! then poses of a few seconds, each reached from the last by a hand rotation that also
//! moves the tool (linear acceleration), recorded by a consumer-grade IMU with an
//! uncalibrated accelerometer, a g-sensitive gyro, a turn-on bias of its own, host time
//! stamps that jitter and a few dropped samples.
//!
//! Poses: the first is level (z down) at a random heading; each next one is the last
//! rotated by 40-140 deg about a random axis (uniform on the sphere), so that after a
//! few dozen poses gravity has been seen along every direction of the tool frame. Each
//! move follows the shortest rotation with a smooth (raised-cosine) angle profile; the
//! hand's acceleration is a half-sine pulse of up to `hand_accel_m_s2` along a random
//! horizontal-ish direction, zero at both ends of the move. With `tremor_deg` > 0 the
//! poses also shake a little (a hand rather than a table).

use super::error::{check_range, SimError};
use super::output::{assemble, Parts, Phase, SimOutput};
use super::rng::{rng, STREAM_MOTION};
use super::sensor::SensorNoise;
use super::tool::{Grade, MagParams, ToolDefaults, ToolParams};
use super::trajectory::{quat_exp, quat_log, rot_z, smoothstep, SlowNoise};
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Parameters of the hand-held scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandheldParams {
    /// Sample rate, Hz
    pub rate_hz: f64,
    /// Initial static interval (level, z down), s
    pub static_start_s: f64,
    /// Number of poses after the initial one
    pub poses: usize,
    /// Shortest and longest time in a pose, s (uniform)
    pub pose_s: [f64; 2],
    /// Shortest and longest hand move between poses, s (uniform)
    pub move_s: [f64; 2],
    /// Smallest and largest rotation of a move, deg (uniform)
    #[serde(default = "default_move_angle")]
    pub move_angle_deg: [f64; 2],
    /// Peak linear acceleration of the hand during a move, m/s^2
    pub hand_accel_m_s2: f64,
    /// RMS angle of the hand's tremor in the poses, deg (0 = resting on a surface)
    pub tremor_deg: f64,
    /// Magnetometer options.
    pub mag: MagParams,
    /// Tool and environment options.
    pub tool: ToolParams,
}

impl Default for HandheldParams {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            static_start_s: 30.0,
            poses: 36,
            pose_s: [4.0, 8.0],
            move_s: [1.5, 3.0],
            move_angle_deg: default_move_angle(),
            hand_accel_m_s2: 1.5,
            tremor_deg: 0.0,
            mag: MagParams::default(),
            tool: ToolParams::default(),
        }
    }
}

fn default_move_angle() -> [f64; 2] {
    [40.0, 140.0]
}

/// The scenario's tool when the user says nothing: a consumer IMU
/// ([`SensorNoise::consumer`]), a turn-on bias of 0.3 deg/s (1 sigma per axis), host
/// time stamps up to 8 ms late, three runs of dropped samples.
pub fn default_tool() -> ToolDefaults {
    ToolDefaults {
        grade: Grade::Consumer,
        noise: SensorNoise::consumer(),
        turn_on_bias_deg_s: 0.3,
        clock_jitter_ms: 8.0,
        dropouts: 3,
    }
}

impl HandheldParams {
    /// Check the parameters are in range.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("rate_hz", self.rate_hz, 10.0, 10_000.0)?;
        check_range("static_start_s", self.static_start_s, 0.0, 3600.0)?;
        if self.poses == 0 || self.poses > 1000 {
            return Err(SimError::invalid(
                "poses",
                self.poses,
                "must be in 1..=1000",
            ));
        }
        // a `[min, max]` pair is two options, `pose_min_s` and `pose_max_s`
        // (sim::scenario), each named on its own
        let pairs = [
            (("pose_min_s", "pose_max_s"), self.pose_s, (0.1, 600.0)),
            (("move_min_s", "move_max_s"), self.move_s, (0.1, 600.0)),
            (
                ("move_angle_min_deg", "move_angle_max_deg"),
                self.move_angle_deg,
                (1.0, 179.0),
            ),
        ];
        for ((lo_name, hi_name), r, (lo, hi)) in pairs {
            check_range(lo_name, r[0], lo, hi)?;
            check_range(hi_name, r[1], r[0], hi)?;
        }
        check_range("hand_accel_m_s2", self.hand_accel_m_s2, 0.0, 50.0)?;
        check_range("tremor_deg", self.tremor_deg, 0.0, 10.0)?;
        self.mag.validate()
    }
}

/// One leg of the session: a pose held, then a move to the next (none after the last).
struct Leg {
    start: f64,
    pose_end: f64,
    end: f64,
    from: UnitQuaternion<f64>,
    rotation: Vector3<f64>,
    push: Vector3<f64>,
}

/// The session's legs: the initial pose and every move, from the motion stream.
fn legs(p: &HandheldParams, mrng: &mut ChaCha8Rng) -> Vec<Leg> {
    let mut q = rot_z(mrng.gen_range(0.0..TAU));
    let mut t = 0.0;
    let mut out = Vec::with_capacity(p.poses + 1);
    for i in 0..=p.poses {
        let hold = if i == 0 {
            p.static_start_s
        } else {
            mrng.gen_range(p.pose_s[0]..=p.pose_s[1])
        };
        let last = i == p.poses;
        let dur = if last {
            0.0
        } else {
            mrng.gen_range(p.move_s[0]..=p.move_s[1])
        };
        let axis = random_unit(mrng);
        let [a0, a1] = p.move_angle_deg;
        let angle = mrng.gen_range(a0..=a1).to_radians();
        let d = random_unit(mrng);
        let push = Vector3::new(d.x, d.y, 0.3 * d.z).normalize()
            * (p.hand_accel_m_s2 * mrng.gen_range(0.5..1.0));
        // the new attitude: rotated about a body-frame axis
        let next = q * quat_exp(&(axis * angle));
        out.push(Leg {
            start: t,
            pose_end: t + hold,
            end: t + hold + dur,
            from: q,
            rotation: if last {
                Vector3::zeros()
            } else {
                quat_log(&(q.inverse() * next))
            },
            push: if last { Vector3::zeros() } else { push },
        });
        q = next;
        t += hold + dur;
    }
    out
}

fn random_unit(r: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| r.sample::<f64, _>(StandardNormal));
        let n = v.norm();
        if n > 1e-6 {
            return v / n;
        }
    }
}

/// The attitude and the hand's specific force (navigation frame) at `t` on `leg`.
fn at(leg: &Leg, t: f64) -> (UnitQuaternion<f64>, Vector3<f64>) {
    if t <= leg.pose_end || leg.end <= leg.pose_end {
        return (leg.from, Vector3::zeros());
    }
    let x = ((t - leg.pose_end) / (leg.end - leg.pose_end)).clamp(0.0, 1.0);
    let q = leg.from * quat_exp(&(leg.rotation * smoothstep(x)));
    (q, leg.push * (PI * x).sin())
}

/// Simulate a hand-held session with motion/noise seed `seed`.
pub fn simulate(p: &HandheldParams, seed: u64) -> Result<SimOutput, SimError> {
    p.validate()?;
    let defaults = default_tool();
    let sensor = p.tool.resolve(&defaults)?;
    let faults = p.tool.faults(&defaults)?;
    let mut mrng = rng(seed, STREAM_MOTION);
    let legs = legs(p, &mut mrng);
    let t_end = legs.last().map_or(0.0, |l| l.end);
    let n = (t_end * p.rate_hz).round() as usize + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64 / p.rate_hz).collect();
    let tremor = [0, 1, 2].map(|_| SlowNoise::new(&mut mrng, 4, 0.15, 0.6));
    let amp = p.tremor_deg.to_radians();
    let mut q = Vec::with_capacity(n);
    let mut extra = Vec::with_capacity(n);
    let mut li = 0;
    for &tk in &t {
        while li + 1 < legs.len() && tk >= legs[li + 1].start {
            li += 1;
        }
        let (mut qk, a_n) = at(&legs[li], tk);
        if amp > 0.0 {
            let shake = Vector3::new(tremor[0].at(tk), tremor[1].at(tk), tremor[2].at(tk)) * amp;
            qk *= quat_exp(&shake);
        }
        // the hand's acceleration adds to the specific force, in body axes
        extra.push(qk.inverse_transform_vector(&a_n));
        q.push(qk);
    }
    Ok(assemble(Parts {
        scenario: "handheld",
        seed,
        faults,
        rate_hz: p.rate_hz,
        tool: &p.tool,
        sensor: &sensor,
        phases: phases(&legs),
        t,
        q,
        extra_force: Some(extra),
        mag_field_n: p.mag.field_n(),
        shock_times_s: Vec::new(),
        params: serde_json::to_value(p).expect("params serialise"),
        md: None,
    }))
}

/// The time line: `static` for every pose (the initial one included), `move` between.
fn phases(legs: &[Leg]) -> Vec<Phase> {
    let mut out = Vec::new();
    for l in legs {
        out.push(Phase {
            kind: "static".into(),
            t0_s: l.start,
            t1_s: l.pose_end,
        });
        if l.end > l.pose_end {
            out.push(Phase {
                kind: "move".into(),
                t0_s: l.pose_end,
                t1_s: l.end,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::G0;

    #[test]
    fn poses_are_static_and_spread_and_the_log_has_its_faults() {
        let p = HandheldParams {
            poses: 24,
            ..Default::default()
        };
        let out = simulate(&p, 3).unwrap();
        let statics: Vec<&Phase> = out
            .truth
            .phases
            .iter()
            .filter(|ph| ph.kind == "static")
            .collect();
        assert_eq!(statics.len(), 25);
        // gravity in the tool frame over the poses covers both senses of every axis
        let mut lo = [1.0f64; 3];
        let mut hi = [-1.0f64; 3];
        for ph in &statics {
            let k = out
                .true_t
                .partition_point(|&t| t < 0.5 * (ph.t0_s + ph.t1_s));
            let g = out.true_attitude[k].inverse_transform_vector(&Vector3::z());
            for a in 0..3 {
                lo[a] = lo[a].min(g[a]);
                hi[a] = hi[a].max(g[a]);
            }
        }
        for a in 0..3 {
            assert!(lo[a] < -0.5 && hi[a] > 0.5, "axis {a}: {lo:?} {hi:?}");
        }
        // host clock: jitter and three dropped runs
        let clock = out.truth.clock.as_ref().unwrap();
        assert_eq!(clock.dropped.len(), 3);
        let dt: Vec<f64> = out.log.t.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(dt.iter().all(|&d| d > 0.0));
        assert!(dt.iter().any(|&d| (d - 0.01).abs() > 0.002), "jitter shows");
        // an uncalibrated accelerometer: the static |a| is off g by more than its noise
        let k = 100;
        let a = Vector3::from(out.log.accel[k]).norm();
        assert!((a - G0).abs() < 1.5, "{a}");
        assert!(out.truth.consumer.is_some() && out.truth.turn_on_bias_rad_s.is_some());
    }

    #[test]
    fn a_turn_on_bias_is_per_log_and_the_tool_is_per_tool_seed() {
        let p = HandheldParams {
            poses: 3,
            ..Default::default()
        };
        let a = simulate(&p, 1).unwrap();
        let b = simulate(&p, 2).unwrap();
        assert_eq!(a.truth.s, b.truth.s);
        assert_eq!(a.truth.consumer, b.truth.consumer);
        assert_ne!(a.truth.bias_rad_s, b.truth.bias_rad_s);
        let again = simulate(&p, 1).unwrap();
        assert_eq!(a.log, again.log);
    }
}

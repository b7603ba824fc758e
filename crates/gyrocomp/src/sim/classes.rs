//! The class of multi-position sessions a calibration must not harm, drawn at random: a
//! seed gives one session of one sensor, with the faults real sessions have and the
//! conventions real sensors follow (not only gyrocomp's own).
//!
//! What is drawn (each from the seed's own stream, [`draw`]):
//!
//! - **the sensor**: factory-calibrated (bias only is the right answer), industrial
//!   (an MWD tool's MEMS grade, small scale errors), consumer (scale errors of a few per
//!   cent, an uncalibrated accelerometer, g-sensitivity), hobby (biases of several deg/s,
//!   an accelerometer off by up to 0.15 g, a ±250 deg/s range), or a consumer part whose
//!   nominal scale is 15-35 % off;
//! - **the poses**: on a fixture or a table (still, 3-10 s), held by hand (tremor of
//!   0.005-0.05 deg at 1.7-7 Hz, 1.5-6 s) or short stops (0.8-1.6 s, moves of 0.5-1.5 s),
//!   8-40 of them, reached by rotations of 30-180 deg (fast ones clip a ±250 deg/s gyro);
//! - **the clock**: exact, stamped to 1 ms, host receive times late by up to 2-8 ms, a
//!   host that stamps on its own timer of about half a period (steps of 1.02 T with an
//!   occasional half step), with 0-3 runs of dropped samples;
//! - **the gyro's timing**: leading, trailing (an integrating gyro) or centred, with a
//!   group delay of 0-5 ms, and sometimes a warm-up drift of the bias.

use super::handheld::HandheldParams;
use super::rng::rng;
use super::tool::{Grade, ToolParams};
use crate::imu::GyroTiming;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// ChaCha8 stream of a drawn session's class (which sensor, poses, clock, timing).
pub const STREAM_CLASS: u64 = 9;

/// The sensor of a drawn session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorClass {
    /// A factory-calibrated IMU: only a small bias is left.
    Factory,
    /// An MWD tool's MEMS grade with a calibrated accelerometer.
    Industrial,
    /// A consumer IMU.
    Consumer,
    /// A hobby board read as raw counts.
    Hobby,
    /// A consumer IMU whose nominal scale is 15-35 % off.
    LargeScale,
}

/// How the poses are held.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseStyle {
    /// On a fixture or a table: still.
    Fixture,
    /// Held by hand: tremor.
    Hand,
    /// Short stops of about a second.
    ShortStops,
}

/// The host clock of a drawn session.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockClass {
    /// Exact sample times.
    Exact,
    /// Times written to 1 ms.
    Millisecond,
    /// Host receive times, late by up to a few ms.
    HostJitter,
    /// A host that stamps on its own timer of about half a period.
    HostTick,
}

/// One drawn session: what it is, and the simulator's parameters that make it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SessionDraw {
    /// The seed it was drawn from (also the simulation's seed).
    pub seed: u64,
    /// The sensor.
    pub sensor: SensorClass,
    /// How the poses are held.
    pub poses: PoseStyle,
    /// The clock.
    pub clock: ClockClass,
    /// The simulator's parameters.
    pub params: HandheldParams,
}

impl SessionDraw {
    /// A one-line description, e.g. `hobby, hand x12, host_tick, trailing`.
    pub fn label(&self) -> String {
        format!(
            "{}, {} x{}, {}, {}{}",
            name(&self.sensor),
            name(&self.poses),
            self.params.poses,
            name(&self.clock),
            name(&self.params.tool.gyro_timing),
            if self.params.tool.temp_warmup_c != 0.0 {
                ", warm-up"
            } else {
                ""
            }
        )
    }
}

/// A drawn choice's name, as in files (its serde name).
fn name<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

fn pick<T: Copy>(r: &mut ChaCha8Rng, items: &[(T, f64)]) -> T {
    let total: f64 = items.iter().map(|i| i.1).sum();
    let mut u = r.gen_range(0.0..total);
    for &(v, w) in items {
        if u < w {
            return v;
        }
        u -= w;
    }
    items[items.len() - 1].0
}

/// The session's sensor, pose style and clock, drawn in that order.
fn draw_classes(r: &mut ChaCha8Rng) -> (SensorClass, PoseStyle, ClockClass) {
    let sensor = pick(
        r,
        &[
            (SensorClass::Factory, 0.2),
            (SensorClass::Industrial, 0.15),
            (SensorClass::Consumer, 0.25),
            (SensorClass::Hobby, 0.25),
            (SensorClass::LargeScale, 0.15),
        ],
    );
    let style = pick(
        r,
        &[
            (PoseStyle::Fixture, 0.35),
            (PoseStyle::Hand, 0.4),
            (PoseStyle::ShortStops, 0.25),
        ],
    );
    let clock = pick(
        r,
        &[
            (ClockClass::Exact, 0.25),
            (ClockClass::Millisecond, 0.2),
            (ClockClass::HostJitter, 0.3),
            (ClockClass::HostTick, 0.25),
        ],
    );
    (sensor, style, clock)
}

/// The motion of a session at `rate_hz` whose poses are held in `style`: the first
/// rest, the number of poses, their durations, the tremor and the moves' angles.
fn draw_poses(r: &mut ChaCha8Rng, style: PoseStyle, rate_hz: f64) -> HandheldParams {
    let mut p = HandheldParams {
        rate_hz,
        static_start_s: r.gen_range(5.0..40.0),
        poses: r.gen_range(8..=40),
        ..Default::default()
    };
    match style {
        PoseStyle::Fixture => {
            p.pose_s = [3.0, 10.0];
            p.move_s = [1.0, 3.0];
            p.hand_accel_m_s2 = 0.5;
        }
        PoseStyle::Hand => {
            p.pose_s = [1.5, 6.0];
            p.move_s = [0.7, 2.5];
            p.tremor_deg = r.gen_range(0.005..0.05);
        }
        PoseStyle::ShortStops => {
            p.pose_s = [0.8, 1.6];
            p.move_s = [0.5, 1.5];
            p.tremor_deg = r.gen_range(0.0..0.01);
        }
    }
    p.move_angle_deg = [30.0, r.gen_range(90.0..179.0)];
    p
}

/// The tool of a `sensor`: its seed, grade, turn-on bias and scale error.
fn draw_sensor(r: &mut ChaCha8Rng, sensor: SensorClass) -> ToolParams {
    let mut tool = ToolParams {
        tool_seed: r.gen_range(1..1_000_000),
        ..Default::default()
    };
    match sensor {
        SensorClass::Factory => {
            tool.grade = Some(Grade::Factory);
            tool.turn_on_bias_deg_s = Some(0.02);
        }
        SensorClass::Industrial => {
            tool.grade = Some(Grade::Mwd);
            tool.turn_on_bias_deg_s = Some(0.05);
        }
        SensorClass::Consumer => {
            tool.grade = Some(Grade::Consumer);
        }
        SensorClass::Hobby => {
            tool.grade = Some(Grade::Hobby);
            tool.turn_on_bias_deg_s = Some(0.5);
        }
        SensorClass::LargeScale => {
            tool.grade = Some(Grade::Consumer);
            tool.gyro_scale_error = r.gen_range(0.15..0.35);
        }
    }
    tool
}

/// The host clock of `clock` at `rate_hz` on `tool`: jitter, tick and dropped runs.
fn draw_clock(r: &mut ChaCha8Rng, tool: &mut ToolParams, clock: ClockClass, rate_hz: f64) {
    let period_ms = 1e3 / rate_hz;
    match clock {
        ClockClass::Exact => {
            tool.clock_jitter_ms = Some(0.0);
        }
        ClockClass::Millisecond => {
            tool.clock_jitter_ms = Some(0.0);
            tool.host_tick_ms = Some(1.0);
        }
        ClockClass::HostJitter => {
            tool.clock_jitter_ms = Some(r.gen_range(2.0..8.0));
        }
        ClockClass::HostTick => {
            tool.clock_jitter_ms = Some(r.gen_range(0.0..1.0));
            tool.host_tick_ms = Some(period_ms * r.gen_range(0.45..0.55));
        }
    }
    tool.dropouts = Some(r.gen_range(0..=3));
}

/// The gyro's timing on `tool`: its convention, group delay and (sometimes) a warm-up
/// drift of the bias.
fn draw_timing(r: &mut ChaCha8Rng, tool: &mut ToolParams) {
    tool.gyro_timing = pick(
        r,
        &[
            (GyroTiming::Leading, 1.0),
            (GyroTiming::Trailing, 1.0),
            (GyroTiming::Centred, 1.0),
        ],
    );
    tool.gyro_delay_ms = r.gen_range(0.0..5.0);
    if r.gen_bool(0.3) {
        tool.temp_warmup_c = r.gen_range(3.0..15.0);
        tool.temp_warmup_tau_s = r.gen_range(60.0..300.0);
    }
}

/// Draw the session of `seed` (deterministic: the same seed, the same session).
pub fn draw(seed: u64) -> SessionDraw {
    let mut r = rng(seed, STREAM_CLASS);
    let (sensor, style, clock) = draw_classes(&mut r);
    let rate_hz = pick(&mut r, &[(100.0, 0.7), (50.0, 0.1), (200.0, 0.2)]);
    let mut p = draw_poses(&mut r, style, rate_hz);
    let mut tool = draw_sensor(&mut r, sensor);
    draw_clock(&mut r, &mut tool, clock, rate_hz);
    draw_timing(&mut r, &mut tool);
    p.tool = tool;
    SessionDraw {
        seed,
        sensor,
        poses: style,
        clock,
        params: p,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_deterministic_valid_and_cover_the_class() {
        let mut seen = std::collections::HashSet::new();
        for seed in 0..200 {
            let d = draw(seed);
            assert_eq!(d, draw(seed));
            d.params.validate().unwrap();
            seen.insert((d.sensor as u8, d.poses as u8, d.clock as u8));
        }
        // 5 sensors x 3 styles x 4 clocks = 60 combinations; 200 draws see most
        assert!(seen.len() > 45, "{}", seen.len());
        assert!(draw(3).label().contains(", "), "{}", draw(3).label());
    }
}

//! What a scenario produces: the log, its truth (`truth.json`), the true attitude, and
//! [`assemble`], which applies the sensor to a prescribed attitude series.
//!
//! Angles of a tool-frame gravity `G = C_n^b g_n` (docs/design.md §4): inclination
//! `atan2(sqrt(Gx^2 + Gy^2), Gz)`, gravity toolface `GTF = atan2(Gy, -Gx)` (deg, in
//! (-180, 180], [`crate::attitude::gravity_toolface`]). With
//! `q_nb = Rz(azimuth) Ry(inclination) Rz(tf)` this GTF is `tf`: it is 0 when body x
//! points to the high side of the hole.

use super::error::SimError;
use super::rng::{rng, STREAM_CLOCK, STREAM_NOISE, STREAM_SESSION};
use super::sensor::{ConsumerErrors, Sensor, SensorNoise, DEG, EARTH_RATE_RAD_S, TEMP_REF_C};
use super::tool::{LogFaults, ToolParams};
use super::trajectory;
use crate::fsio::write_atomic;
use crate::imu::{write_csv, ImuLog, G0};
use crate::model::ErrorModel;
use nalgebra::{UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A named time interval of a scenario (e.g. `static`, `rotating`, `connection`), s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// What happens: `static`, `rotating`, `connection`, `rotation-x+` ...
    pub kind: String,
    /// Start time, s.
    pub t0_s: f64,
    /// End time, s.
    pub t1_s: f64,
}

/// What `truth.json` holds: the true error model, the sensor, and the scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Scenario name: `turntable`, `multiaxis` or `drilling`.
    pub scenario: String,
    /// Seed of the motion and noise.
    pub seed: u64,
    /// Seed of the tool's errors (ignored when `sensor_source` is `explicit`).
    pub tool_seed: u64,
    /// `tool_seed` or `explicit` (the sensor was given).
    pub sensor_source: String,
    /// True compensation matrix P = (I + S)^-1, rows.
    #[serde(rename = "P")]
    pub p: [[f64; 3]; 3],
    /// True gyro bias, rad/s.
    pub bias_rad_s: [f64; 3],
    /// True gyro bias, deg/s.
    pub bias_deg_s: [f64; 3],
    /// True gyro bias, deg/h.
    pub bias_deg_h: [f64; 3],
    /// True 12-vector Q (row-major P, bias rad/s).
    pub q: Vec<f64>,
    /// Gyro scale/cross-coupling matrix S, rows.
    #[serde(rename = "S")]
    pub s: [[f64; 3]; 3],
    /// Gyro bias temperature coefficient, rad/s per deg C.
    pub temp_coeff_rad_s_per_c: [f64; 3],
    /// Reference temperature of the coefficient, deg C.
    pub temp_ref_c: f64,
    /// Accelerometer bias, m/s^2.
    pub accel_bias_m_s2: [f64; 3],
    /// Noise levels.
    pub noise: SensorNoise,
    /// Latitude of the Earth rate, deg (`null` = Earth rate off).
    pub latitude_deg: Option<f64>,
    /// Gravity magnitude, m/s^2.
    pub gravity_m_s2: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Number of samples.
    pub samples: usize,
    /// Duration first to last sample, s.
    pub duration_s: f64,
    /// Magnetic field in NED (relative units), if a magnetometer was simulated.
    pub mag_field_n: Option<[f64; 3]>,
    /// Time line of the scenario.
    pub phases: Vec<Phase>,
    /// Times of accelerometer shocks, s (drilling).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shock_times_s: Vec<f64>,
    /// This log's turn-on bias, rad/s (already in `bias_rad_s`, which is the total).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_on_bias_rad_s: Option<[f64; 3]>,
    /// The consumer-grade errors: the uncalibrated accelerometer and the gyro's
    /// g-sensitivity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub consumer: Option<ConsumerErrors>,
    /// The gyro's range, rad/s (saturation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_range_rad_s: Option<f64>,
    /// The host clock: jitter and dropped samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock: Option<ClockTruth>,
    /// The scenario parameters.
    pub params: serde_json::Value,
}

/// The host clock of a log: its samples are uniform at `period_s` in truth, their time
/// stamps late by up to `jitter_ms`, and some runs of samples are missing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClockTruth {
    /// The true sample period, s.
    pub period_s: f64,
    /// Each time stamp is late by a uniform 0 to this, ms (never before the previous).
    pub jitter_ms: f64,
    /// The host's tick the stamps were then quantised up to, ms (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub host_tick_ms: f64,
    /// The missing runs, in log order.
    pub dropped: Vec<DroppedRun>,
}

/// A run of samples missing from a log.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DroppedRun {
    /// The log's sample (row) after which the run is missing.
    pub after_sample: usize,
    /// How many samples are missing.
    pub missing: usize,
    /// The true time of the first missing sample, s.
    pub t_s: f64,
}

impl Truth {
    /// The true error model (P, bias).
    pub fn model(&self) -> ErrorModel {
        let q: [f64; 12] = self.q.as_slice().try_into().expect("q has 12 entries");
        ErrorModel::from_q(&q)
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// What a scenario produced: the log, the truth, and the true attitude of every sample.
#[derive(Clone, Debug)]
pub struct SimOutput {
    /// The simulated IMU log (SI units).
    pub log: ImuLog,
    /// The truth written to `truth.json`.
    pub truth: Truth,
    /// True attitude q_nb of every sample.
    pub true_attitude: Vec<UnitQuaternion<f64>>,
    /// True time of every sample, s (the log's time column unless the clock is faulty).
    pub true_t: Vec<f64>,
}

/// Everything a scenario hands to [`assemble`].
pub struct Parts<'a> {
    /// Scenario name (written into the truth).
    pub scenario: &'a str,
    /// Motion/noise seed.
    pub seed: u64,
    /// The log's turn-on bias and clock faults.
    pub faults: LogFaults,
    /// Nominal sample rate, Hz.
    pub rate_hz: f64,
    /// The tool options (Earth rate, temperature ramp, seed).
    pub tool: &'a ToolParams,
    /// The sensor to apply.
    pub sensor: &'a Sensor,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// True attitude q_nb of every sample.
    pub q: Vec<UnitQuaternion<f64>>,
    /// Extra specific force in body axes (vibration, shocks), m/s^2; `None` = none.
    pub extra_force: Option<Vec<Vector3<f64>>>,
    /// Earth field in NED, if a magnetometer is simulated.
    pub mag_field_n: Option<Vector3<f64>>,
    /// The scenario's time line.
    pub phases: Vec<Phase>,
    /// Shock times, s.
    pub shock_times_s: Vec<f64>,
    /// The scenario's parameters (written into the truth).
    pub params: serde_json::Value,
    /// Measured depth of every sample, m (drilling), if the scenario has one.
    pub md: Option<Vec<f64>>,
}

/// Apply the sensor to a prescribed attitude series and build the output: the sensor
/// (with this log's turn-on bias) on the true motion, then the host clock.
pub fn assemble(p: Parts<'_>) -> SimOutput {
    let n = p.t.len();
    let mut w = trajectory::body_rates(&p.t, &p.q);
    if let Some(wie) = p.tool.earth_rate_n() {
        for (wk, qk) in w.iter_mut().zip(&p.q) {
            *wk += qk.inverse_transform_vector(&wie);
        }
    }
    let g_n = Vector3::new(0.0, 0.0, G0);
    let mut f: Vec<Vector3<f64>> =
        p.q.iter()
            .map(|q| -q.inverse_transform_vector(&g_n))
            .collect();
    if let Some(extra) = &p.extra_force {
        for (fk, e) in f.iter_mut().zip(extra) {
            *fk += e;
        }
    }
    let temp = p.tool.temperatures(&p.t);
    let (sensor, turn_on) = with_turn_on_bias(p.sensor, p.faults.turn_on_bias_rad_s, p.seed);
    let mut noise_rng = rng(p.seed, STREAM_NOISE);
    let w = sensor_timing(&p.t, w, p.tool.gyro_timing, p.tool.gyro_delay_ms * 1e-3);
    let f = delayed(&p.t, f, p.tool.accel_delay_ms * 1e-3);
    let (gyro, accel) = sensor.measure(&p.t, &w, &f, temp.as_deref(), &mut noise_rng);
    let mag = p.mag_field_n.map(|m_n| {
        use rand::Rng;
        let sd = sensor.noise.mag_noise;
        p.q.iter()
            .map(|q| {
                let m = q.inverse_transform_vector(&m_n);
                let mut e = || noise_rng.sample::<f64, _>(rand_distr::StandardNormal) * sd;
                [m.x + e(), m.y + e(), m.z + e()]
            })
            .collect::<Vec<_>>()
    });
    let log = ImuLog {
        t: p.t.clone(),
        gyro,
        accel,
        mag,
        temp_c: temp,
        md: p.md.clone(),
        source: None,
    };
    let mut truth = truth_of(&p, &sensor, n);
    truth.turn_on_bias_rad_s = turn_on.map(|b| arr(&b));
    let (log, q, true_t, clock) = host_clock(log, p.q, &p.faults, p.rate_hz, p.seed);
    truth.clock = clock;
    SimOutput {
        log,
        truth,
        true_attitude: q,
        true_t,
    }
}

/// The gyro's rates as the sensor reports them: from the exact per-step rates `w`
/// (sample k over `[t_k, t_{k+1}]`), the mean over the step before (trailing), the rate
/// at the sample (centred: the mean of the two steps about it, to second order), then
/// `delay_s` late (linear interpolation in time).
fn sensor_timing(
    t: &[f64],
    w: Vec<Vector3<f64>>,
    timing: crate::imu::GyroTiming,
    delay_s: f64,
) -> Vec<Vector3<f64>> {
    use crate::imu::GyroTiming;
    let n = w.len();
    let w = match timing {
        GyroTiming::Leading => w,
        GyroTiming::Trailing => (0..n).map(|k| w[k.saturating_sub(1)]).collect(),
        GyroTiming::Centred => (0..n)
            .map(|k| 0.5 * (w[k.saturating_sub(1)] + w[k]))
            .collect(),
    };
    delayed(t, w, delay_s)
}

/// The series `x` (one value per time of `t`) as read `delay_s` late: `x(t_k - delay)`,
/// linear between samples, held at the ends.
fn delayed(t: &[f64], x: Vec<Vector3<f64>>, delay_s: f64) -> Vec<Vector3<f64>> {
    if delay_s == 0.0 || t.len() < 2 {
        return x;
    }
    t.iter()
        .map(|&tk| {
            let tq = tk - delay_s;
            let j = t.partition_point(|&v| v <= tq);
            if j == 0 {
                x[0]
            } else if j >= t.len() {
                x[t.len() - 1]
            } else {
                let a = (tq - t[j - 1]) / (t[j] - t[j - 1]);
                x[j - 1] * (1.0 - a) + x[j] * a
            }
        })
        .collect()
}

/// The sensor with this log's turn-on bias added (drawn from `seed`'s session stream
/// when `sigma` > 0), and the bias drawn.
fn with_turn_on_bias(sensor: &Sensor, sigma: f64, seed: u64) -> (Sensor, Option<Vector3<f64>>) {
    if sigma <= 0.0 {
        return (sensor.clone(), None);
    }
    use rand::Rng;
    let mut r = rng(seed, STREAM_SESSION);
    let b = Vector3::from_fn(|_, _| r.sample::<f64, _>(rand_distr::StandardNormal) * sigma);
    let mut s = sensor.clone();
    s.bias_rad_s += b;
    (s, Some(b))
}

/// The truth of a log of `n` samples measured by `sensor`.
fn truth_of(p: &Parts<'_>, sensor: &Sensor, n: usize) -> Truth {
    let model = sensor.error_model();
    let b = sensor.bias_rad_s;
    let duration = if n > 1 { p.t[n - 1] - p.t[0] } else { 0.0 };
    Truth {
        scenario: p.scenario.to_string(),
        seed: p.seed,
        tool_seed: p.tool.tool_seed,
        sensor_source: if p.tool.sensor.is_some() {
            "explicit".into()
        } else {
            "tool_seed".into()
        },
        p: model.p_rows(),
        bias_rad_s: arr(&b),
        bias_deg_s: arr(&(b / DEG)),
        bias_deg_h: model.bias_deg_h(),
        q: model.to_q().to_vec(),
        s: rows(&sensor.s),
        temp_coeff_rad_s_per_c: arr(&sensor.temp_coeff_rad_s_per_c),
        temp_ref_c: TEMP_REF_C,
        accel_bias_m_s2: arr(&sensor.accel_bias_m_s2),
        noise: sensor.noise,
        latitude_deg: p.tool.latitude_deg,
        gravity_m_s2: G0,
        rate_hz: p.rate_hz,
        samples: n,
        duration_s: duration,
        mag_field_n: p.mag_field_n.map(|m| arr(&m)),
        phases: p.phases.clone(),
        shock_times_s: p.shock_times_s.clone(),
        turn_on_bias_rad_s: None,
        consumer: sensor.consumer.clone(),
        gyro_range_rad_s: sensor.gyro_range_rad_s,
        clock: None,
        params: p.params.clone(),
    }
}

/// Which of `n` samples the host keeps: `dropouts` runs of 1-5 samples dropped at random
/// places in the middle of the log, drawn from `r`.
fn drop_mask(r: &mut ChaCha8Rng, n: usize, dropouts: usize) -> Vec<bool> {
    use rand::Rng;
    let mut keep = vec![true; n];
    for _ in 0..dropouts {
        let at = r.gen_range((n / 10).max(1)..(n * 19 / 20).max(2));
        let len = r.gen_range(1..=5usize);
        for k in keep.iter_mut().skip(at).take(len) {
            *k = false;
        }
    }
    keep
}

/// The runs of samples `keep` drops (their true times `true_t`), and how many samples it
/// keeps.
fn dropped_runs(keep: &[bool], true_t: &[f64]) -> (Vec<DroppedRun>, usize) {
    let n = keep.len();
    let mut dropped = Vec::new();
    let mut kept = 0usize;
    let mut k = 0;
    while k < n {
        if keep[k] {
            kept += 1;
            k += 1;
            continue;
        }
        let start = k;
        while k < n && !keep[k] {
            k += 1;
        }
        dropped.push(DroppedRun {
            after_sample: kept.saturating_sub(1),
            missing: k - start,
            t_s: true_t[start],
        });
    }
    (dropped, kept)
}

/// The host's time stamps of the `kept` samples `keep` keeps: each true time late by a
/// uniform 0 to the jitter of `faults` (drawn from `r` for every sample, kept or not),
/// quantised up to the host's tick if any, and never before the previous stamp.
fn host_stamps(
    r: &mut ChaCha8Rng,
    true_t: &[f64],
    keep: &[bool],
    kept: usize,
    faults: &LogFaults,
) -> Vec<f64> {
    use rand::Rng;
    let jitter = faults.clock_jitter_ms * 1e-3;
    let tick = faults.host_tick_ms * 1e-3;
    let mut stamps = Vec::with_capacity(kept);
    let mut prev = f64::NEG_INFINITY;
    for (k, &t) in true_t.iter().enumerate() {
        let late = if jitter > 0.0 {
            r.gen_range(0.0..jitter)
        } else {
            0.0
        };
        if keep[k] {
            let mut s = t + late;
            if tick > 0.0 {
                // the host's own timer: the next tick at or after the arrival
                s = (s / tick).ceil() * tick;
                if s <= prev {
                    s = prev + tick;
                }
            }
            let s = s.max(prev + 1e-6);
            stamps.push(s);
            prev = s;
        }
    }
    stamps
}

/// The entries of `v` that `keep` keeps.
fn keep_only<T>(v: Vec<T>, keep: &[bool]) -> Vec<T> {
    v.into_iter()
        .zip(keep)
        .filter(|(_, k)| **k)
        .map(|(x, _)| x)
        .collect()
}

/// The host clock: drop runs of samples and make the time stamps late by a uniform
/// 0..jitter (never before the previous stamp), from `seed`'s clock stream. Returns the
/// log, the true attitudes and times of the samples kept, and the clock's truth (`None`
/// when the clock is exact).
fn host_clock(
    mut log: ImuLog,
    q: Vec<UnitQuaternion<f64>>,
    faults: &LogFaults,
    rate_hz: f64,
    seed: u64,
) -> (
    ImuLog,
    Vec<UnitQuaternion<f64>>,
    Vec<f64>,
    Option<ClockTruth>,
) {
    let n = log.len();
    let true_t = log.t.clone();
    if faults.clock_jitter_ms <= 0.0 && faults.dropouts == 0 && faults.host_tick_ms <= 0.0 {
        return (log, q, true_t, None);
    }
    let mut r = rng(seed, STREAM_CLOCK);
    let keep = drop_mask(&mut r, n, faults.dropouts);
    let (dropped, kept_n) = dropped_runs(&keep, &true_t);
    let stamps = host_stamps(&mut r, &true_t, &keep, kept_n, faults);
    log.gyro = keep_only(std::mem::take(&mut log.gyro), &keep);
    log.accel = keep_only(std::mem::take(&mut log.accel), &keep);
    log.mag = log.mag.map(|v| keep_only(v, &keep));
    log.temp_c = log.temp_c.map(|v| keep_only(v, &keep));
    log.md = log.md.map(|v| keep_only(v, &keep));
    log.t = stamps;
    let clock = ClockTruth {
        period_s: 1.0 / rate_hz,
        jitter_ms: faults.clock_jitter_ms,
        host_tick_ms: faults.host_tick_ms,
        dropped,
    };
    (
        log,
        keep_only(q, &keep),
        keep_only(true_t, &keep),
        Some(clock),
    )
}

/// Inclination of a tool-frame gravity `G`, deg: `atan2(sqrt(Gx^2 + Gy^2), Gz)`.
pub fn inclination_deg(g: &Vector3<f64>) -> f64 {
    g.x.hypot(g.y).atan2(g.z) / DEG
}

/// Gravity toolface of a tool-frame gravity `G`, deg: [`crate::attitude::gravity_toolface`]
/// (0 = body x towards the high side of the hole).
pub fn gravity_toolface_deg(g: &Vector3<f64>) -> f64 {
    crate::attitude::gravity_toolface(g) / DEG
}

/// Tool-frame gravity `G = C_n^b g_n` (m/s^2) of attitude `q` (q_nb).
pub fn gravity_body(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    q.inverse_transform_vector(&Vector3::new(0.0, 0.0, G0))
}

/// Peak |error| and RMS error of a series of (time s, error deg) epochs, deg.
pub fn peak_and_rmse(errors: &[(f64, f64)]) -> (f64, f64) {
    if errors.is_empty() {
        return (0.0, 0.0);
    }
    let peak = errors.iter().map(|e| e.1.abs()).fold(0.0, f64::max);
    let ms = errors.iter().map(|e| e.1 * e.1).sum::<f64>() / errors.len() as f64;
    (peak, ms.sqrt())
}

impl SimOutput {
    /// True tool-frame gravity `G = C_n^b g_n` of every sample, m/s^2.
    pub fn true_gravity_body(&self) -> Vec<Vector3<f64>> {
        self.true_attitude.iter().map(gravity_body).collect()
    }

    /// True body rates w.r.t. the navigation frame (no Earth rate), rad/s.
    pub fn true_rates(&self) -> Vec<Vector3<f64>> {
        trajectory::body_rates(&self.log.t, &self.true_attitude)
    }

    /// Attitudes from the log's gyro compensated with `model`, propagated with the exact
    /// exponential map from the true initial attitude (Earth rate removed when the truth
    /// has a latitude).
    pub fn propagate_gyro(&self, model: &ErrorModel) -> Vec<UnitQuaternion<f64>> {
        let t = &self.log.t;
        let n = t.len();
        let wie = self.truth.latitude_deg.map(|lat| {
            let l = lat * DEG;
            Vector3::new(l.cos(), 0.0, -l.sin()) * EARTH_RATE_RAD_S
        });
        let mut q = Vec::with_capacity(n);
        let mut cur = self.true_attitude[0];
        for k in 0..n {
            q.push(cur);
            if k + 1 < n {
                let mut w = model.compensate(&Vector3::from(self.log.gyro[k]));
                if let Some(wie) = wie {
                    w -= cur.inverse_transform_vector(&wie);
                }
                cur *= trajectory::quat_exp(&(w * (t[k + 1] - t[k])));
            }
        }
        q
    }

    /// Inclination error (deg) of the gyro compensated with `model` and propagated from the
    /// true initial attitude, minus the true inclination, at epochs `every_s`, `2 every_s`,
    /// ... after the first sample (the sample nearest each epoch); pairs (t s, error deg).
    pub fn gyro_inclination_error(&self, model: &ErrorModel, every_s: f64) -> Vec<(f64, f64)> {
        let q = self.propagate_gyro(model);
        let t = &self.log.t;
        let mut out = Vec::new();
        if t.len() < 2 || every_s <= 0.0 {
            return out;
        }
        let mut j = 1;
        loop {
            let te = t[0] + j as f64 * every_s;
            if te > t[t.len() - 1] + 1e-9 {
                break;
            }
            let k = match t.binary_search_by(|v| v.total_cmp(&te)) {
                Ok(k) => k,
                Err(k) if k >= t.len() => t.len() - 1,
                Err(0) => 0,
                Err(k) => {
                    if te - t[k - 1] <= t[k] - te {
                        k - 1
                    } else {
                        k
                    }
                }
            };
            let est = inclination_deg(&gravity_body(&q[k]));
            let tru = inclination_deg(&gravity_body(&self.true_attitude[k]));
            out.push((t[k], est - tru));
            j += 1;
        }
        out
    }

    /// The rows of `truth_inclination.csv`: (t s, true inclination deg, true GTF deg).
    pub fn truth_angles(&self) -> Vec<(f64, f64, f64)> {
        self.log
            .t
            .iter()
            .zip(&self.true_attitude)
            .map(|(&t, q)| {
                let g = gravity_body(q);
                (t, inclination_deg(&g), gravity_toolface_deg(&g))
            })
            .collect()
    }

    /// Write `imu.csv`, `truth.json` and `truth_inclination.csv` (every sample) into
    /// `dir` (created if needed), each atomically.
    pub fn write(&self, dir: &Path) -> Result<(), SimError> {
        let io = |path: &Path, e: std::io::Error| SimError::Io {
            path: path.display().to_string(),
            msg: e.to_string(),
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        write_csv(&dir.join("imu.csv"), &self.log)?;
        let truth_path = dir.join("truth.json");
        let json = serde_json::to_vec_pretty(&self.truth).map_err(|e| SimError::Io {
            path: truth_path.display().to_string(),
            msg: e.to_string(),
        })?;
        write_atomic(&truth_path, &json).map_err(|e| io(&truth_path, e))?;
        let inc_path = dir.join("truth_inclination.csv");
        let mut text = String::from("t_s,inc_true_deg,gtf_true_deg\n");
        for (t, inc, gtf) in self.truth_angles() {
            use std::fmt::Write;
            let _ = writeln!(text, "{t:.6},{inc:.9},{gtf:.6}");
        }
        write_atomic(&inc_path, text.as_bytes()).map_err(|e| io(&inc_path, e))?;
        Ok(())
    }
}

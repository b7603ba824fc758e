//! Simulators: attitude first, seeded, deterministic (DESIGN.md §6).
//!
//! Each scenario prescribes the true attitude `q_nb` at every sample, derives the true
//! body rates as exact per-sample increments ([`trajectory::body_rates`]), and applies the
//! sensor model ([`sensor::Sensor`]). Scenarios: [`turntable`] (paper 3.1), [`multiaxis`]
//! (all 12 parameters identifiable) and [`drilling`] (paper 3.2).
//!
//! Seeds: the tool's deterministic errors come from `tool_seed` (default 1), the motion
//! and the noise from `seed`; two logs with different `seed` and the same `tool_seed` are
//! two logs of one tool. Random streams are ChaCha8 (rand_chacha).
//!
//! Angles of a tool-frame gravity `G = C_n^b g_n` (DESIGN.md §4): inclination
//! `atan2(sqrt(Gx^2 + Gy^2), Gz)`, gravity toolface `GTF = atan2(Gy, -Gx)` (deg, in
//! (-180, 180], [`crate::attitude::gravity_toolface`]). With
//! `q_nb = Rz(azimuth) Ry(inclination) Rz(tf)` this GTF is `tf`: it is 0 when body x
//! points to the high side of the hole.

pub mod drilling;
pub mod multiaxis;
pub mod sensor;
pub mod trajectory;
pub mod turntable;

pub use drilling::DrillingParams;
pub use multiaxis::MultiaxisParams;
pub use sensor::{Sensor, SensorNoise};
pub use turntable::TurntableParams;

use crate::imu::{ImuError, ImuLog, G0};
use crate::model::ErrorModel;
use nalgebra::{UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sensor::{DEG, EARTH_RATE_RAD_S, TEMP_REF_C};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// ChaCha8 stream of the motion (trajectory, vibration, shocks) drawn from `seed`.
pub(crate) const STREAM_MOTION: u64 = 1;
/// ChaCha8 stream of the sensor noise drawn from `seed`.
pub(crate) const STREAM_NOISE: u64 = 2;
/// ChaCha8 stream of the tool's errors drawn from `tool_seed`.
pub(crate) const STREAM_TOOL: u64 = 3;

/// A seeded ChaCha8 generator on one stream.
pub(crate) fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// Errors of the simulators.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A scenario or sensor parameter is out of range.
    #[error("invalid option --{name} = {value}: {reason}")]
    InvalidParam {
        /// Option name (kebab-case, as on the command line).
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
        SimError::InvalidParam {
            name,
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}

/// Check `v` is finite and inside `[lo, hi]`.
pub(crate) fn check_range(name: &'static str, v: f64, lo: f64, hi: f64) -> Result<(), SimError> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(SimError::invalid(
            name,
            v,
            &format!("must be finite and in [{lo}, {hi}]"),
        ));
    }
    Ok(())
}

/// The defaults of a clap `Args` struct (exactly what the command line gives with no
/// options), so `Default` and `--help` can never disagree.
pub(crate) fn args_default<T: clap::Args + clap::FromArgMatches>() -> T {
    let cmd = T::augment_args(clap::Command::new("defaults"));
    let m = cmd
        .try_get_matches_from(["defaults"])
        .expect("defaults parse");
    T::from_arg_matches(&m).expect("defaults parse")
}

/// Options of the simulated tool and environment shared by all scenarios.
///
/// Noise options left unset take the scenario's default (see each scenario), or the
/// explicit `sensor`'s noise when one is given.
#[derive(Clone, Debug, PartialEq, clap::Args, Serialize, Deserialize)]
pub struct ToolArgs {
    /// Seed of the tool's deterministic errors (S, bias, temperature coefficient,
    /// accelerometer bias); the same tool seed is the same tool in every scenario
    #[arg(long, default_value_t = 1)]
    pub tool_seed: u64,
    /// Gyro angle random walk, deg/sqrt(h)
    /// [default: turntable, drilling 0.3; multiaxis 0.1]
    #[arg(long)]
    pub arw_deg_rt_h: Option<f64>,
    /// Gyro bias instability (Gauss-Markov 1-sigma), deg/h
    /// [default: turntable, drilling 5; multiaxis 1]
    #[arg(long)]
    pub bias_instability_deg_h: Option<f64>,
    /// Gauss-Markov bias correlation time, s [default: 100]
    #[arg(long)]
    pub bias_tau_s: Option<f64>,
    /// Gyro quantisation step, rad/s, 0 = none [default: 0]
    #[arg(long)]
    pub gyro_quant_rad_s: Option<f64>,
    /// Accelerometer white noise, 1-sigma per sample, m/s^2
    /// [default: turntable, drilling 0.005; multiaxis 0.002]
    #[arg(long)]
    pub accel_noise_m_s2: Option<f64>,
    /// Magnetometer white noise, 1-sigma per sample, field units
    /// [default: turntable, drilling 0.002; multiaxis 0.001]
    #[arg(long)]
    pub mag_noise: Option<f64>,
    /// Temperature rise over the log, deg C, starting at 25 C; 0 = constant 25 C and no
    /// temperature column
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub temp_ramp_c: f64,
    /// Latitude, deg: adds Earth rate C_n^b w_ie^n to the gyro [default: Earth rate off]
    #[arg(long, allow_negative_numbers = true)]
    pub latitude_deg: Option<f64>,
    /// An explicit sensor (e.g. from `Sensor::from_truth_json`); replaces the tool drawn
    /// from `tool_seed`. Not a command-line option.
    #[arg(skip)]
    #[serde(skip)]
    pub sensor: Option<Sensor>,
}

impl Default for ToolArgs {
    fn default() -> Self {
        args_default()
    }
}

impl ToolArgs {
    /// The sensor to simulate: the explicit one or the tool of `tool_seed` (noise
    /// `default_noise`), with the noise options given here applied on top; validated.
    pub fn resolve(&self, default_noise: SensorNoise) -> Result<Sensor, SimError> {
        let mut s = match &self.sensor {
            Some(s) => s.clone(),
            None => Sensor::from_tool_seed(self.tool_seed, default_noise),
        };
        let n = &mut s.noise;
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        set(&mut n.arw_deg_rt_h, self.arw_deg_rt_h);
        set(&mut n.bias_instability_deg_h, self.bias_instability_deg_h);
        set(&mut n.bias_tau_s, self.bias_tau_s);
        set(&mut n.gyro_quant_rad_s, self.gyro_quant_rad_s);
        set(&mut n.accel_noise_m_s2, self.accel_noise_m_s2);
        set(&mut n.mag_noise, self.mag_noise);
        check_range("temp-ramp-c", self.temp_ramp_c, -100.0, 100.0)?;
        if let Some(lat) = self.latitude_deg {
            check_range("latitude-deg", lat, -90.0, 90.0)?;
        }
        s.validate()?;
        Ok(s)
    }

    /// Earth rate in the navigation frame (rad/s), if a latitude is given.
    pub fn earth_rate_n(&self) -> Option<Vector3<f64>> {
        self.latitude_deg.map(|lat| {
            let l = lat * DEG;
            Vector3::new(l.cos(), 0.0, -l.sin()) * EARTH_RATE_RAD_S
        })
    }

    /// Temperature series (deg C) for times `t`, or `None` when the ramp is 0.
    pub fn temperatures(&self, t: &[f64]) -> Option<Vec<f64>> {
        if self.temp_ramp_c == 0.0 || t.is_empty() {
            return None;
        }
        let (t0, t1) = (t[0], t[t.len() - 1]);
        let span = (t1 - t0).max(f64::MIN_POSITIVE);
        Some(
            t.iter()
                .map(|&tk| TEMP_REF_C + self.temp_ramp_c * (tk - t0) / span)
                .collect(),
        )
    }
}

/// Optional magnetometer (a fixed Earth field in the navigation frame).
#[derive(Clone, Debug, PartialEq, clap::Args, Serialize, Deserialize)]
pub struct MagArgs {
    /// Also simulate a magnetometer: body field = C_n^b m_n + noise
    #[arg(long)]
    pub mag: bool,
    /// Earth field m_n in NED (north,east,down), relative units
    #[arg(long, value_delimiter = ',', default_values_t = [0.2, 0.0, 0.45],
          allow_negative_numbers = true)]
    pub mag_field: Vec<f64>,
}

impl Default for MagArgs {
    fn default() -> Self {
        args_default()
    }
}

impl MagArgs {
    /// Check the field has 3 finite components.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.mag_field.len() != 3 || !self.mag_field.iter().all(|v| v.is_finite()) {
            return Err(SimError::invalid(
                "mag-field",
                format!("{:?}", self.mag_field),
                "must be three finite numbers north,east,down",
            ));
        }
        Ok(())
    }

    /// The field in n, if the magnetometer is on.
    pub fn field_n(&self) -> Option<Vector3<f64>> {
        self.mag
            .then(|| Vector3::new(self.mag_field[0], self.mag_field[1], self.mag_field[2]))
    }
}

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
    /// The scenario parameters.
    pub params: serde_json::Value,
}

impl Truth {
    /// The true error model (P, bias).
    pub fn model(&self) -> ErrorModel {
        let q: [f64; 12] = self.q.as_slice().try_into().expect("q has 12 entries");
        ErrorModel::from_q(&q)
    }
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
}

/// Everything a scenario hands to [`assemble`].
pub(crate) struct Parts<'a> {
    pub scenario: &'a str,
    pub seed: u64,
    pub rate_hz: f64,
    pub tool: &'a ToolArgs,
    pub sensor: &'a Sensor,
    pub t: Vec<f64>,
    pub q: Vec<UnitQuaternion<f64>>,
    /// Extra specific force in body axes (vibration, shocks), m/s^2; `None` = none.
    pub extra_force: Option<Vec<Vector3<f64>>>,
    pub mag_field_n: Option<Vector3<f64>>,
    pub phases: Vec<Phase>,
    pub shock_times_s: Vec<f64>,
    pub params: serde_json::Value,
}

/// Apply the sensor to a prescribed attitude series and build the output.
pub(crate) fn assemble(p: Parts<'_>) -> SimOutput {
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
    let mut noise_rng = rng(p.seed, STREAM_NOISE);
    let (gyro, accel) = p
        .sensor
        .measure(&p.t, &w, &f, temp.as_deref(), &mut noise_rng);
    let mag = p.mag_field_n.map(|m_n| {
        use rand::Rng;
        let sd = p.sensor.noise.mag_noise;
        p.q.iter()
            .map(|q| {
                let m = q.inverse_transform_vector(&m_n);
                let mut e = || noise_rng.sample::<f64, _>(rand_distr::StandardNormal) * sd;
                [m.x + e(), m.y + e(), m.z + e()]
            })
            .collect::<Vec<_>>()
    });
    let model = p.sensor.error_model();
    let b = p.sensor.bias_rad_s;
    let duration = if n > 1 { p.t[n - 1] - p.t[0] } else { 0.0 };
    let truth = Truth {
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
        s: rows(&p.sensor.s),
        temp_coeff_rad_s_per_c: arr(&p.sensor.temp_coeff_rad_s_per_c),
        temp_ref_c: TEMP_REF_C,
        accel_bias_m_s2: arr(&p.sensor.accel_bias_m_s2),
        noise: p.sensor.noise,
        latitude_deg: p.tool.latitude_deg,
        gravity_m_s2: G0,
        rate_hz: p.rate_hz,
        samples: n,
        duration_s: duration,
        mag_field_n: p.mag_field_n.map(|m| arr(&m)),
        phases: p.phases,
        shock_times_s: p.shock_times_s,
        params: p.params,
    };
    SimOutput {
        log: ImuLog {
            t: p.t,
            gyro,
            accel,
            mag,
            temp_c: temp,
            source: None,
        },
        truth,
        true_attitude: p.q,
    }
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
        crate::imu::write_csv(&dir.join("imu.csv"), &self.log)?;
        let truth_path = dir.join("truth.json");
        let json = serde_json::to_vec_pretty(&self.truth).map_err(|e| SimError::Io {
            path: truth_path.display().to_string(),
            msg: e.to_string(),
        })?;
        crate::imu::write_atomic(&truth_path, &json).map_err(|e| io(&truth_path, e))?;
        let inc_path = dir.join("truth_inclination.csv");
        let mut text = String::from("t_s,inc_true_deg,gtf_true_deg\n");
        for (t, inc, gtf) in self.truth_angles() {
            use std::fmt::Write;
            let _ = writeln!(text, "{t:.6},{inc:.9},{gtf:.6}");
        }
        crate::imu::write_atomic(&inc_path, text.as_bytes()).map_err(|e| io(&inc_path, e))?;
        Ok(())
    }
}

/// A scenario with its parameters (a clap subcommand: `turntable|multiaxis|drilling`).
#[derive(Clone, Debug, clap::Subcommand)]
pub enum Scenario {
    /// Turntable (paper 3.1): level, constant rate about the vertical z axis.
    Turntable(TurntableParams),
    /// Multi-position sequence: rotations about x, y, z in both senses with static
    /// pauses, so all 12 parameters are identifiable from gravity.
    Multiaxis(MultiaxisParams),
    /// Vertical drilling section (paper 3.2): string rotation with stick-slip, a
    /// connection pause, vibration and shocks.
    Drilling(DrillingParams),
}

impl Scenario {
    /// Scenario name (`turntable`, `multiaxis`, `drilling`).
    pub fn name(&self) -> &'static str {
        match self {
            Scenario::Turntable(_) => "turntable",
            Scenario::Multiaxis(_) => "multiaxis",
            Scenario::Drilling(_) => "drilling",
        }
    }

    /// The scenario's tool options (e.g. to set an explicit sensor).
    pub fn tool_mut(&mut self) -> &mut ToolArgs {
        match self {
            Scenario::Turntable(p) => &mut p.tool,
            Scenario::Multiaxis(p) => &mut p.tool,
            Scenario::Drilling(p) => &mut p.tool,
        }
    }

    /// Run the scenario with motion/noise seed `seed`.
    pub fn simulate(&self, seed: u64) -> Result<SimOutput, SimError> {
        match self {
            Scenario::Turntable(p) => turntable::simulate(p, seed),
            Scenario::Multiaxis(p) => multiaxis::simulate(p, seed),
            Scenario::Drilling(p) => drilling::simulate(p, seed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_of_a_known_attitude() {
        let (az, inc, tf) = (30.0 * DEG, 10.0 * DEG, 40.0 * DEG);
        let q = trajectory::rot_z(az)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), inc)
            * trajectory::rot_z(tf);
        let g = gravity_body(&q);
        assert!((inclination_deg(&g) - 10.0).abs() < 1e-12);
        assert!((gravity_toolface_deg(&g) - 40.0).abs() < 1e-9);
        assert!(inclination_deg(&gravity_body(&UnitQuaternion::identity())).abs() < 1e-15);
    }

    #[test]
    fn defaults_parse_and_validate() {
        assert_eq!(ToolArgs::default().tool_seed, 1);
        assert_eq!(MagArgs::default().mag_field, vec![0.2, 0.0, 0.45]);
        let t = ToolArgs {
            arw_deg_rt_h: Some(-1.0),
            ..Default::default()
        };
        let e = t
            .resolve(turntable::default_noise())
            .unwrap_err()
            .to_string();
        assert!(e.contains("arw-deg-rt-h"), "{e}");
    }

    #[test]
    fn scenario_subcommand_parses() {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Cli {
            #[command(subcommand)]
            s: Scenario,
        }
        let c = Cli::parse_from(["x", "drilling", "--rpm", "80", "--tool-seed", "4"]);
        match &c.s {
            Scenario::Drilling(p) => {
                assert_eq!(p.rpm, 80.0);
                assert_eq!(p.tool.tool_seed, 4);
            }
            _ => panic!("wrong scenario"),
        }
        let c = Cli::parse_from(["x", "turntable", "--table-rate-deg-s", "-90", "--mag"]);
        assert_eq!(c.s.name(), "turntable");
    }

    #[test]
    fn truth_json_reads_back_as_the_same_tool() {
        let p = TurntableParams {
            samples: 400,
            ..Default::default()
        };
        let out = turntable::simulate(&p, 9).unwrap();
        let text = String::from_utf8(serde_json::to_vec_pretty(&out.truth).unwrap()).unwrap();
        for key in [
            "\"scenario\"",
            "\"P\"",
            "\"S\"",
            "\"q\"",
            "\"bias_deg_h\"",
            "\"params\"",
        ] {
            assert!(text.contains(key), "{key} missing");
        }
        let back: Truth = serde_json::from_str(&text).unwrap();
        assert_eq!(back.q.len(), 12);
        let m = ErrorModel::from_json_str(&text).unwrap();
        assert!((m.p - out.truth.model().p).norm() < 1e-14);
        // the explicit sensor from truth.json gives the same log
        let sensor = Sensor::from_truth_json(&text).unwrap();
        let mut p2 = p.clone();
        p2.tool.sensor = Some(sensor);
        let again = turntable::simulate(&p2, 9).unwrap();
        assert_eq!(again.truth.sensor_source, "explicit");
        let diff = again
            .log
            .gyro
            .iter()
            .zip(&out.log.gyro)
            .map(|(a, b)| (Vector3::from(*a) - Vector3::from(*b)).norm())
            .fold(0.0, f64::max);
        assert!(diff < 1e-12, "{diff:e}");
    }

    #[test]
    fn earth_rate_and_temperature_ramp() {
        let mut p = TurntableParams {
            samples: 300,
            ..Default::default()
        };
        let mut s = Sensor::from_tool_seed(1, turntable::default_noise());
        s.noise = SensorNoise {
            arw_deg_rt_h: 0.0,
            bias_instability_deg_h: 0.0,
            bias_tau_s: 100.0,
            gyro_quant_rad_s: 0.0,
            accel_noise_m_s2: 0.0,
            mag_noise: 0.0,
        };
        p.tool.sensor = Some(s.clone());
        p.tool.latitude_deg = Some(50.0);
        p.tool.temp_ramp_c = 10.0;
        let out = turntable::simulate(&p, 1).unwrap();
        let temp = out.log.temp_c.as_ref().unwrap();
        assert!((temp[0] - 25.0).abs() < 1e-12 && (temp[299] - 35.0).abs() < 1e-12);
        let m = out.truth.model();
        let w = out.true_rates();
        let wie = p.tool.earth_rate_n().unwrap();
        assert!((wie.norm() - EARTH_RATE_RAD_S).abs() < 1e-18);
        for k in [0, 150, 299] {
            let c = m.compensate(&Vector3::from(out.log.gyro[k]));
            let expect = w[k]
                + out.true_attitude[k].inverse_transform_vector(&wie)
                + m.p * s.temp_coeff_rad_s_per_c * (temp[k] - 25.0);
            assert!((c - expect).norm() < 1e-12);
        }
        // without the temperature effect, propagation removes the Earth rate
        p.tool.temp_ramp_c = 0.0;
        let out = turntable::simulate(&p, 1).unwrap();
        let q = out.propagate_gyro(&out.truth.model());
        let worst = q
            .iter()
            .zip(&out.true_attitude)
            .map(|(a, b)| trajectory::angle_between(a, b))
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "{worst:e}");
    }

    #[test]
    fn help_states_units_and_defaults() {
        use clap::CommandFactory;
        #[derive(clap::Parser)]
        struct Cli {
            #[command(subcommand)]
            s: Scenario,
        }
        let mut cmd = Cli::command();
        for name in ["turntable", "multiaxis", "drilling"] {
            let help = cmd
                .find_subcommand_mut(name)
                .unwrap()
                .render_help()
                .to_string();
            assert!(help.contains("--tool-seed"), "{help}");
            assert!(help.contains("[default: 1]"), "{help}");
            assert!(help.contains("Hz"), "{help}");
        }
    }
}

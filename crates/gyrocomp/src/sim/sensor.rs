//! The IMU sensor model (docs/design.md §6): gyro scale/cross-coupling `S`, bias, bias
//! temperature coefficient, angle random walk, first-order Gauss-Markov bias instability,
//! quantisation; accelerometer bias and white noise; magnetometer white noise.
//!
//! Raw gyro: `w_raw = (I + S) w + b + b_gm(t) + k_T (T - T0) + n_arw`, then optional
//! quantisation. The deterministic part is the paper's model (eq. 1); its compensation
//! model is [`Sensor::error_model`] (`P = (I + S)^-1`).

use super::error::SimError;
use super::rng::{STREAM_TOOL, STREAM_TOOL_CONSUMER, STREAM_TOOL_FACTORY, STREAM_TOOL_HOBBY};
use crate::model::ErrorModel;
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Degrees to radians.
pub const DEG: f64 = std::f64::consts::PI / 180.0;
/// Earth rotation rate, rad/s.
pub const EARTH_RATE_RAD_S: f64 = 7.292115e-5;
/// Reference temperature T0 of the bias temperature coefficient, deg C.
pub const TEMP_REF_C: f64 = 25.0;

/// Random-noise parameters of the IMU (what the error model `Q` cannot remove).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorNoise {
    /// Gyro angle random walk, deg/sqrt(h) (per-sample sigma = ARW / sqrt(dt)).
    pub arw_deg_rt_h: f64,
    /// Gyro bias instability: stationary 1-sigma of the Gauss-Markov bias, deg/h.
    pub bias_instability_deg_h: f64,
    /// Correlation time of the Gauss-Markov bias, s.
    pub bias_tau_s: f64,
    /// Gyro quantisation step, rad/s (0 = no quantisation).
    pub gyro_quant_rad_s: f64,
    /// Accelerometer white noise, 1-sigma per sample, m/s^2.
    pub accel_noise_m_s2: f64,
    /// Magnetometer white noise, 1-sigma per sample, field units.
    pub mag_noise: f64,
}

impl SensorNoise {
    /// The MEMS grade of an MWD tool (the turntable and drilling scenarios): ARW
    /// 0.3 deg/sqrt(h), bias instability 5 deg/h (tau 100 s), no quantisation,
    /// accelerometer 0.005 m/s^2, magnetometer 0.002.
    pub fn mwd() -> Self {
        Self {
            arw_deg_rt_h: 0.3,
            bias_instability_deg_h: 5.0,
            bias_tau_s: 100.0,
            gyro_quant_rad_s: 0.0,
            accel_noise_m_s2: 0.005,
            mag_noise: 0.002,
        }
    }

    /// A quiet laboratory grade (the multi-axis scenario): ARW 0.1 deg/sqrt(h), bias
    /// instability 1 deg/h (tau 100 s), no quantisation, accelerometer 0.002 m/s^2,
    /// magnetometer 0.001.
    pub fn lab() -> Self {
        Self {
            arw_deg_rt_h: 0.1,
            bias_instability_deg_h: 1.0,
            bias_tau_s: 100.0,
            gyro_quant_rad_s: 0.0,
            accel_noise_m_s2: 0.002,
            mag_noise: 0.001,
        }
    }

    /// A consumer-grade MEMS IMU at 100 Hz (the hand-held scenario; an MPU-6050 class
    /// part): ARW 0.3 deg/sqrt(h), bias instability 15 deg/h (tau 100 s), gyro
    /// quantisation 0.061 deg/s (±2000 deg/s over 16 bits), accelerometer 0.03 m/s^2,
    /// magnetometer 0.002.
    pub fn consumer() -> Self {
        Self {
            arw_deg_rt_h: 0.3,
            bias_instability_deg_h: 15.0,
            bias_tau_s: 100.0,
            gyro_quant_rad_s: 2000.0 / 32768.0 * DEG,
            accel_noise_m_s2: 0.03,
            mag_noise: 0.002,
        }
    }

    /// A hobby board's MEMS IMU at 100 Hz (an MPU-6050 on its ±250 deg/s range, read
    /// as raw counts): ARW 0.3 deg/sqrt(h), bias instability 40 deg/h (tau 60 s), gyro
    /// quantisation 0.0076 deg/s (±250 deg/s over 16 bits), accelerometer 0.04 m/s^2,
    /// magnetometer 0.002.
    pub fn hobby() -> Self {
        Self {
            arw_deg_rt_h: 0.3,
            bias_instability_deg_h: 40.0,
            bias_tau_s: 60.0,
            gyro_quant_rad_s: 250.0 / 32768.0 * DEG,
            accel_noise_m_s2: 0.04,
            mag_noise: 0.002,
        }
    }

    /// A factory-calibrated industrial IMU (its maker's calibration applied, as a ROS
    /// driver publishes it): ARW 0.15 deg/sqrt(h), bias instability 5 deg/h (tau 100
    /// s), no quantisation, accelerometer 0.004 m/s^2, magnetometer 0.001.
    pub fn factory() -> Self {
        Self {
            arw_deg_rt_h: 0.15,
            bias_instability_deg_h: 5.0,
            bias_tau_s: 100.0,
            gyro_quant_rad_s: 0.0,
            accel_noise_m_s2: 0.004,
            mag_noise: 0.001,
        }
    }

    /// No noise at all.
    pub fn none() -> Self {
        Self {
            arw_deg_rt_h: 0.0,
            bias_instability_deg_h: 0.0,
            bias_tau_s: 100.0,
            gyro_quant_rad_s: 0.0,
            accel_noise_m_s2: 0.0,
            mag_noise: 0.0,
        }
    }

    /// Check every field is finite and non-negative (tau positive).
    pub fn validate(&self) -> Result<(), SimError> {
        let fields = [
            ("arw_deg_rt_h", self.arw_deg_rt_h),
            ("bias_instability_deg_h", self.bias_instability_deg_h),
            ("gyro_quant_rad_s", self.gyro_quant_rad_s),
            ("accel_noise_m_s2", self.accel_noise_m_s2),
            ("mag_noise", self.mag_noise),
        ];
        for (name, v) in fields {
            if !v.is_finite() || v < 0.0 {
                return Err(SimError::invalid(name, v, "must be finite and >= 0"));
            }
        }
        if !self.bias_tau_s.is_finite() || self.bias_tau_s <= 0.0 {
            return Err(SimError::invalid(
                "bias_tau_s",
                self.bias_tau_s,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

/// One IMU: deterministic errors (fixed per tool) and noise levels.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensor {
    /// Gyro scale-factor / cross-coupling matrix S (dimensionless): raw = (I + S) w + ...
    pub s: Matrix3<f64>,
    /// Gyro constant bias, rad/s, body axes.
    pub bias_rad_s: Vector3<f64>,
    /// Gyro bias temperature coefficient, rad/s per deg C (applied to T - 25 C).
    pub temp_coeff_rad_s_per_c: Vector3<f64>,
    /// Accelerometer constant bias, m/s^2, body axes.
    pub accel_bias_m_s2: Vector3<f64>,
    /// Noise levels.
    pub noise: SensorNoise,
    /// The errors of a consumer-grade IMU beyond the paper's model (`None` for the MWD
    /// and laboratory tools: a calibrated accelerometer, no g-sensitivity).
    pub consumer: Option<ConsumerErrors>,
    /// Gyro range, rad/s: raw rates are clipped to ± this (`None`: no saturation).
    pub gyro_range_rad_s: Option<f64>,
}

/// What a consumer-grade IMU adds to the paper's error model: an uncalibrated
/// accelerometer and a gyro that senses specific force.
///
/// Accelerometer (imu_tk's and Tedaldi et al.'s model): the calibration that undoes the
/// errors is `a_cal = T K (a_raw - b)` with `T` lower-triangular with unit diagonal
/// (`T[1][0] = t10`, `T[2][0] = t20`, `T[2][1] = t21`), `K = diag(k)` and `b` the
/// sensor's `accel_bias_m_s2`; the sensor therefore outputs
/// `a_raw = (T K)⁻¹ f + b + noise`. Gyro: `ω_raw += G f / g0` (imucal's K_ga).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConsumerErrors {
    /// `[t10, t20, t21]` of T, rad.
    pub accel_misalignment: [f64; 3],
    /// The diagonal of K (1 = perfect).
    pub accel_scale: [f64; 3],
    /// G, rad/s per g, rows.
    pub g_sensitivity_rad_s_per_g: [[f64; 3]; 3],
}

impl ConsumerErrors {
    /// `T K`, the calibration matrix of the accelerometer.
    pub fn accel_calibration(&self) -> Matrix3<f64> {
        let [t10, t20, t21] = self.accel_misalignment;
        let t = Matrix3::new(1.0, 0.0, 0.0, t10, 1.0, 0.0, t20, t21, 1.0);
        t * Matrix3::from_diagonal(&Vector3::from(self.accel_scale))
    }

    /// G as a matrix, rad/s per g.
    pub fn g_sensitivity(&self) -> Matrix3<f64> {
        let g = &self.g_sensitivity_rad_s_per_g;
        Matrix3::from_fn(|r, c| g[r][c])
    }
}

/// The JSON shape [`Sensor::from_truth_json`] reads (a subset of `truth.json`).
#[derive(Deserialize)]
struct SensorJson {
    #[serde(rename = "S")]
    s: [[f64; 3]; 3],
    bias_rad_s: [f64; 3],
    #[serde(default)]
    temp_coeff_rad_s_per_c: Option<[f64; 3]>,
    #[serde(default)]
    accel_bias_m_s2: Option<[f64; 3]>,
    #[serde(default)]
    noise: Option<SensorNoise>,
    #[serde(default)]
    consumer: Option<ConsumerErrors>,
    #[serde(default)]
    gyro_range_rad_s: Option<f64>,
}

fn signed_uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    let m = rng.gen_range(lo..hi);
    if rng.gen_bool(0.5) {
        m
    } else {
        -m
    }
}

impl Sensor {
    /// The tool with seed `tool_seed` (deterministic): errors drawn in realistic MEMS
    /// ranges (scale 0.5-2 %, cross-axis 1-10 mrad, cross-axial bias 0.07-0.15 deg/s,
    /// axial bias 0.05-0.3 deg/s, temperature coefficient 1-5 mdeg/s/C, accelerometer
    /// bias 0.1-0.5 mg, a calibrated accelerometer), each with a random sign; `noise`
    /// is used as given.
    pub fn from_tool_seed(tool_seed: u64, noise: SensorNoise) -> Sensor {
        let mut rng = ChaCha8Rng::seed_from_u64(tool_seed);
        rng.set_stream(STREAM_TOOL);
        let mut s = Matrix3::zeros();
        for r in 0..3 {
            for c in 0..3 {
                s[(r, c)] = if r == c {
                    signed_uniform(&mut rng, 0.005, 0.02)
                } else {
                    signed_uniform(&mut rng, 0.001, 0.010)
                };
            }
        }
        let bias_rad_s = Vector3::new(
            signed_uniform(&mut rng, 0.07, 0.15),
            signed_uniform(&mut rng, 0.07, 0.15),
            signed_uniform(&mut rng, 0.05, 0.3),
        ) * DEG;
        let temp_coeff_rad_s_per_c =
            Vector3::from_fn(|_, _| signed_uniform(&mut rng, 0.001, 0.005) * DEG);
        let accel_bias_m_s2 =
            Vector3::from_fn(|_, _| signed_uniform(&mut rng, 0.1e-3, 0.5e-3) * crate::imu::G0);
        Sensor {
            s,
            bias_rad_s,
            temp_coeff_rad_s_per_c,
            accel_bias_m_s2,
            noise,
            consumer: None,
            gyro_range_rad_s: None,
        }
    }

    /// A consumer-grade IMU with seed `tool_seed` (deterministic; the same seed is not
    /// the same tool as [`Sensor::from_tool_seed`]'s): gyro scale 0.5-3 %, cross-axis
    /// 2-10 mrad, bias 0.2-1.5 deg/s per axis, temperature coefficient 1-5 mdeg/s/C,
    /// g-sensitivity entries of 0.2-1 times `g_sens_deg_s_per_g`; an uncalibrated
    /// accelerometer: bias 0.1-1 m/s^2, scale 0.5-4 %, misalignment 1-10 mrad; each with
    /// a random sign. `noise` is used as given.
    pub fn consumer_from_seed(
        tool_seed: u64,
        noise: SensorNoise,
        g_sens_deg_s_per_g: f64,
    ) -> Sensor {
        let mut rng = ChaCha8Rng::seed_from_u64(tool_seed);
        rng.set_stream(STREAM_TOOL_CONSUMER);
        let s = Matrix3::from_fn(|r, c| {
            if r == c {
                signed_uniform(&mut rng, 0.005, 0.03)
            } else {
                signed_uniform(&mut rng, 0.002, 0.010)
            }
        });
        let bias_rad_s = Vector3::from_fn(|_, _| signed_uniform(&mut rng, 0.2, 1.5) * DEG);
        let temp_coeff_rad_s_per_c =
            Vector3::from_fn(|_, _| signed_uniform(&mut rng, 0.001, 0.005) * DEG);
        let accel_bias_m_s2 = Vector3::from_fn(|_, _| signed_uniform(&mut rng, 0.1, 1.0));
        let accel_scale = core::array::from_fn(|_| 1.0 + signed_uniform(&mut rng, 0.005, 0.04));
        let accel_misalignment = core::array::from_fn(|_| signed_uniform(&mut rng, 0.001, 0.010));
        let g_sensitivity_rad_s_per_g = core::array::from_fn(|_| {
            core::array::from_fn(|_| signed_uniform(&mut rng, 0.2, 1.0) * g_sens_deg_s_per_g * DEG)
        });
        Sensor {
            s,
            bias_rad_s,
            temp_coeff_rad_s_per_c,
            accel_bias_m_s2,
            noise,
            consumer: Some(ConsumerErrors {
                accel_misalignment,
                accel_scale,
                g_sensitivity_rad_s_per_g,
            }),
            gyro_range_rad_s: None,
        }
    }

    /// A hobby board's IMU with seed `tool_seed` (deterministic; an MPU-6050 class part
    /// as it leaves the reel): gyro scale 1-5 %, cross-axis 2-20 mrad, bias 0.5-20 deg/s
    /// per axis (log-uniform), temperature coefficient 5-30 mdeg/s/C, g-sensitivity
    /// entries of 0.2-1 times `g_sens_deg_s_per_g`, a ±250 deg/s range; an uncalibrated
    /// accelerometer: bias 0.2-1.5 m/s^2 (up to 0.15 g), scale 1-5 %, misalignment 2-20
    /// mrad; each with a random sign. `noise` is used as given.
    pub fn hobby_from_seed(tool_seed: u64, noise: SensorNoise, g_sens_deg_s_per_g: f64) -> Sensor {
        let mut rng = ChaCha8Rng::seed_from_u64(tool_seed);
        rng.set_stream(STREAM_TOOL_HOBBY);
        let s = Matrix3::from_fn(|r, c| {
            if r == c {
                signed_uniform(&mut rng, 0.01, 0.05)
            } else {
                signed_uniform(&mut rng, 0.002, 0.020)
            }
        });
        let bias_rad_s = Vector3::from_fn(|_, _| {
            let m = (rng.gen_range(0.5f64.ln()..20f64.ln())).exp();
            if rng.gen_bool(0.5) {
                m * DEG
            } else {
                -m * DEG
            }
        });
        let temp_coeff_rad_s_per_c =
            Vector3::from_fn(|_, _| signed_uniform(&mut rng, 0.005, 0.03) * DEG);
        let accel_bias_m_s2 = Vector3::from_fn(|_, _| signed_uniform(&mut rng, 0.2, 1.5));
        let accel_scale = core::array::from_fn(|_| 1.0 + signed_uniform(&mut rng, 0.01, 0.05));
        let accel_misalignment = core::array::from_fn(|_| signed_uniform(&mut rng, 0.002, 0.020));
        let g_sensitivity_rad_s_per_g = core::array::from_fn(|_| {
            core::array::from_fn(|_| signed_uniform(&mut rng, 0.2, 1.0) * g_sens_deg_s_per_g * DEG)
        });
        Sensor {
            s,
            bias_rad_s,
            temp_coeff_rad_s_per_c,
            accel_bias_m_s2,
            noise,
            consumer: Some(ConsumerErrors {
                accel_misalignment,
                accel_scale,
                g_sensitivity_rad_s_per_g,
            }),
            gyro_range_rad_s: Some(250.0 * DEG),
        }
    }

    /// A factory-calibrated IMU with seed `tool_seed` (deterministic): what its maker's
    /// calibration leaves, gyro scale 0.01-0.1 %, cross-axis 0.05-0.5 mrad, bias
    /// 0.005-0.1 deg/s per axis, temperature coefficient 0.1-0.5 mdeg/s/C, a calibrated
    /// accelerometer with a residual bias of 1-5 mg; each with a random sign; a ±2000
    /// deg/s range. Bias only is the right calibration of such a part. `noise` is used
    /// as given.
    pub fn factory_from_seed(tool_seed: u64, noise: SensorNoise) -> Sensor {
        let mut rng = ChaCha8Rng::seed_from_u64(tool_seed);
        rng.set_stream(STREAM_TOOL_FACTORY);
        let s = Matrix3::from_fn(|r, c| {
            if r == c {
                signed_uniform(&mut rng, 1e-4, 1e-3)
            } else {
                signed_uniform(&mut rng, 5e-5, 5e-4)
            }
        });
        let bias_rad_s = Vector3::from_fn(|_, _| signed_uniform(&mut rng, 0.005, 0.1) * DEG);
        let temp_coeff_rad_s_per_c =
            Vector3::from_fn(|_, _| signed_uniform(&mut rng, 1e-4, 5e-4) * DEG);
        let accel_bias_m_s2 =
            Vector3::from_fn(|_, _| signed_uniform(&mut rng, 1e-3, 5e-3) * crate::imu::G0);
        Sensor {
            s,
            bias_rad_s,
            temp_coeff_rad_s_per_c,
            accel_bias_m_s2,
            noise,
            consumer: None,
            gyro_range_rad_s: Some(2000.0 * DEG),
        }
    }

    /// Read a sensor back from a `truth.json` written by a simulator: `S`, `bias_rad_s`,
    /// and (when present) `temp_coeff_rad_s_per_c`, `accel_bias_m_s2`, `noise`; absent
    /// optional fields are zero (noise: none).
    pub fn from_truth_json(text: &str) -> Result<Sensor, SimError> {
        let j: SensorJson = serde_json::from_str(text).map_err(|e| {
            SimError::TruthJson(format!("line {}, column {}: {e}", e.line(), e.column()))
        })?;
        let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let sensor = Sensor {
            s: Matrix3::from_fn(|r, c| j.s[r][c]),
            bias_rad_s: v(j.bias_rad_s),
            temp_coeff_rad_s_per_c: v(j.temp_coeff_rad_s_per_c.unwrap_or_default()),
            accel_bias_m_s2: v(j.accel_bias_m_s2.unwrap_or_default()),
            noise: j.noise.unwrap_or(SensorNoise::none()),
            consumer: j.consumer,
            gyro_range_rad_s: j.gyro_range_rad_s,
        };
        sensor.validate()?;
        Ok(sensor)
    }

    /// Check the sensor is usable: finite entries, valid noise, `I + S` invertible.
    pub fn validate(&self) -> Result<(), SimError> {
        let finite = self.s.iter().all(|v| v.is_finite())
            && self.bias_rad_s.iter().all(|v| v.is_finite())
            && self.temp_coeff_rad_s_per_c.iter().all(|v| v.is_finite())
            && self.accel_bias_m_s2.iter().all(|v| v.is_finite());
        let consumer_ok = self.consumer.as_ref().is_none_or(|c| {
            c.accel_misalignment.iter().all(|v| v.is_finite())
                && c.accel_scale.iter().all(|v| v.is_finite() && *v > 0.1)
                && c.g_sensitivity_rad_s_per_g
                    .iter()
                    .flatten()
                    .all(|v| v.is_finite())
        });
        let range_ok = self
            .gyro_range_rad_s
            .is_none_or(|r| r.is_finite() && r > 0.0);
        if !finite || !consumer_ok || !range_ok {
            return Err(SimError::TruthJson(
                "sensor entries must be finite (accelerometer scales > 0.1, gyro range > 0)".into(),
            ));
        }
        self.noise.validate()?;
        if self.error_model_opt().is_none() {
            return Err(SimError::TruthJson("I + S is singular".into()));
        }
        Ok(())
    }

    fn error_model_opt(&self) -> Option<ErrorModel> {
        let m = ErrorModel::from_sensor(&self.s, &self.bias_rad_s)?;
        m.is_finite().then_some(m)
    }

    /// The true compensation model of this sensor: `P = (I + S)^-1`, `b = bias_rad_s`.
    ///
    /// Panics if `I + S` is singular (excluded by [`Sensor::validate`]).
    pub fn error_model(&self) -> ErrorModel {
        self.error_model_opt().expect("I + S must be invertible")
    }

    /// Apply the sensor to a true motion: `t` sample times (s), `w` true body rates
    /// w.r.t. inertial space (rad/s), `f` true specific force including vibration
    /// (m/s^2), `temp_c` temperature (deg C; `None` = 25 C). Returns (gyro rad/s,
    /// accel m/s^2). Noise comes from `rng` in a fixed order, so output is deterministic.
    pub fn measure(
        &self,
        t: &[f64],
        w: &[Vector3<f64>],
        f: &[Vector3<f64>],
        temp_c: Option<&[f64]>,
        rng: &mut ChaCha8Rng,
    ) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let n = t.len();
        assert!(w.len() == n && f.len() == n, "series lengths differ");
        let nz = &self.noise;
        let i_s = Matrix3::identity() + self.s;
        let arw = nz.arw_deg_rt_h * DEG / 60.0; // rad/sqrt(s)
        let sigma_gm = nz.bias_instability_deg_h * DEG / 3600.0; // rad/s
        let normal3 = |rng: &mut ChaCha8Rng| {
            Vector3::new(
                rng.sample::<f64, _>(StandardNormal),
                rng.sample::<f64, _>(StandardNormal),
                rng.sample::<f64, _>(StandardNormal),
            )
        };
        let mut b_gm = normal3(rng) * sigma_gm;
        // the consumer grade's accelerometer errors and g-sensitivity
        let accel_raw = self
            .consumer
            .as_ref()
            .and_then(|c| c.accel_calibration().try_inverse());
        let g_sens = self
            .consumer
            .as_ref()
            .map(|c| c.g_sensitivity() / crate::imu::G0);
        let mut gyro = Vec::with_capacity(n);
        let mut accel = Vec::with_capacity(n);
        for k in 0..n {
            let dt = step(t, k);
            let temp = temp_c.map_or(TEMP_REF_C, |tc| tc[k]);
            let white = normal3(rng) * (arw / dt.sqrt());
            let mut g = i_s * w[k]
                + self.bias_rad_s
                + b_gm
                + self.temp_coeff_rad_s_per_c * (temp - TEMP_REF_C)
                + white;
            if let Some(gs) = &g_sens {
                g += gs * f[k];
            }
            if nz.gyro_quant_rad_s > 0.0 {
                g = g.map(|v| (v / nz.gyro_quant_rad_s).round() * nz.gyro_quant_rad_s);
            }
            if let Some(r) = self.gyro_range_rad_s {
                g = g.map(|v| v.clamp(-r, r));
            }
            let fk = match &accel_raw {
                Some(m) => m * f[k],
                None => f[k],
            };
            let a = fk + self.accel_bias_m_s2 + normal3(rng) * nz.accel_noise_m_s2;
            gyro.push([g.x, g.y, g.z]);
            accel.push([a.x, a.y, a.z]);
            // Gauss-Markov bias for the next sample
            let phi = (-dt / nz.bias_tau_s).exp();
            b_gm = b_gm * phi + normal3(rng) * (sigma_gm * (1.0 - phi * phi).max(0.0).sqrt());
        }
        (gyro, accel)
    }
}

/// Step `t[k+1] - t[k]` (the last sample reuses the previous step), s.
pub fn step(t: &[f64], k: usize) -> f64 {
    let n = t.len();
    if n < 2 {
        1.0
    } else if k + 1 < n {
        t[k + 1] - t[k]
    } else {
        t[n - 1] - t[n - 2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> SensorNoise {
        SensorNoise {
            arw_deg_rt_h: 0.0,
            bias_instability_deg_h: 0.0,
            bias_tau_s: 100.0,
            gyro_quant_rad_s: 0.0,
            accel_noise_m_s2: 0.0,
            mag_noise: 0.0,
        }
    }

    #[test]
    fn tool_seed_is_deterministic_and_in_range() {
        let a = Sensor::from_tool_seed(1, quiet());
        assert_eq!(a, Sensor::from_tool_seed(1, quiet()));
        assert_ne!(a.s, Sensor::from_tool_seed(2, quiet()).s);
        for r in 0..3 {
            for c in 0..3 {
                let v = a.s[(r, c)].abs();
                if r == c {
                    assert!((0.005..=0.02).contains(&v));
                } else {
                    assert!((0.001..=0.01).contains(&v));
                }
            }
        }
        for v in a.bias_rad_s.iter() {
            assert!((0.01 * DEG..=0.5 * DEG).contains(&v.abs()));
        }
    }

    #[test]
    fn noiseless_measurement_is_the_paper_model() {
        let s = Sensor::from_tool_seed(3, quiet());
        let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.01).collect();
        let w: Vec<_> = (0..20).map(|k| Vector3::new(0.1, -0.2, k as f64)).collect();
        let f = vec![Vector3::new(0.0, 0.0, -9.8); 20];
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (g, a) = s.measure(&t, &w, &f, None, &mut rng);
        let m = s.error_model();
        for k in 0..20 {
            let c = m.compensate(&Vector3::from(g[k]));
            assert!((c - w[k]).norm() < 1e-12);
            assert!((Vector3::from(a[k]) - f[k] - s.accel_bias_m_s2).norm() < 1e-12);
        }
    }

    #[test]
    fn truth_json_round_trip() {
        let mut noise = quiet();
        noise.arw_deg_rt_h = 0.4;
        let s = Sensor::from_tool_seed(5, noise);
        let j = serde_json::json!({
            "S": [[s.s[(0,0)], s.s[(0,1)], s.s[(0,2)]],
                  [s.s[(1,0)], s.s[(1,1)], s.s[(1,2)]],
                  [s.s[(2,0)], s.s[(2,1)], s.s[(2,2)]]],
            "bias_rad_s": [s.bias_rad_s.x, s.bias_rad_s.y, s.bias_rad_s.z],
            "temp_coeff_rad_s_per_c": [s.temp_coeff_rad_s_per_c.x, s.temp_coeff_rad_s_per_c.y,
                                        s.temp_coeff_rad_s_per_c.z],
            "accel_bias_m_s2": [s.accel_bias_m_s2.x, s.accel_bias_m_s2.y, s.accel_bias_m_s2.z],
            "noise": s.noise,
        });
        let back = Sensor::from_truth_json(&j.to_string()).unwrap();
        // exactly: serde_json parses what it prints to the bit (float_roundtrip)
        assert_eq!((back.s, back.bias_rad_s), (s.s, s.bias_rad_s));
        assert_eq!(back.noise, s.noise);
        assert!(Sensor::from_truth_json("{\"S\": 1}").is_err());
        let singular =
            serde_json::json!({"S": [[-1.0,0,0],[0,0,0],[0,0,0]], "bias_rad_s": [0,0,0]});
        assert!(Sensor::from_truth_json(&singular.to_string()).is_err());
    }
}

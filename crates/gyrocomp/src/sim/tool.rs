//! The simulated tool and its environment, shared by every scenario: which sensor (the
//! tool of a seed, or an explicit one), noise overrides, temperature ramp, Earth rate,
//! and the optional magnetometer.

use super::error::{check_range, SimError};
use super::sensor::{Sensor, SensorNoise, DEG, EARTH_RATE_RAD_S, TEMP_REF_C};
use crate::imu::GyroTiming;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Options of the simulated tool and environment shared by all scenarios.
///
/// Noise options left unset take the scenario's default (see each scenario), or the
/// explicit `sensor`'s noise when one is given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ToolParams {
    /// Seed of the tool's deterministic errors (S, bias, temperature coefficient,
    /// accelerometer bias); the same tool seed is the same tool in every scenario
    pub tool_seed: u64,
    /// Gyro angle random walk, deg/sqrt(h)
    /// [default: turntable, drilling 0.3; multiaxis 0.1]
    pub arw_deg_rt_h: Option<f64>,
    /// Gyro bias instability (Gauss-Markov 1-sigma), deg/h
    /// [default: turntable, drilling 5; multiaxis 1]
    pub bias_instability_deg_h: Option<f64>,
    /// Gauss-Markov bias correlation time, s [default: 100]
    pub bias_tau_s: Option<f64>,
    /// Gyro quantisation step, rad/s, 0 = none [default: 0]
    pub gyro_quant_rad_s: Option<f64>,
    /// Accelerometer white noise, 1-sigma per sample, m/s^2
    /// [default: turntable, drilling 0.005; multiaxis 0.002]
    pub accel_noise_m_s2: Option<f64>,
    /// Magnetometer white noise, 1-sigma per sample, field units
    /// [default: turntable, drilling 0.002; multiaxis 0.001]
    pub mag_noise: Option<f64>,
    /// Temperature rise over the log, deg C, starting at 25 C; 0 = constant 25 C and no
    /// temperature column
    pub temp_ramp_c: f64,
    /// Latitude, deg: adds Earth rate C_n^b w_ie^n to the gyro [default: Earth rate off]
    pub latitude_deg: Option<f64>,
    /// Sensor grade of the tool drawn from `tool_seed` [default: the scenario's]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grade: Option<Grade>,
    /// Added to every gyro scale factor (e.g. 0.31: the nominal scale is 31 % off)
    #[serde(default, skip_serializing_if = "is_zero")]
    pub gyro_scale_error: f64,
    /// Typical gyro g-sensitivity of a consumer-grade tool, deg/s per g
    /// [default: 0.05; 0 = none]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub g_sensitivity_deg_s_per_g: Option<f64>,
    /// 1-sigma of the turn-on bias drawn per log (session) from `seed`, deg/s per axis
    /// [default: the scenario's; 0 = none]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_on_bias_deg_s: Option<f64>,
    /// Gyro range, deg/s: raw rates clip at ± this [default: none]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_range_deg_s: Option<f64>,
    /// Host time stamps: each sample's time is late by up to this much (uniform), ms,
    /// and never earlier than the previous one [default: the scenario's; 0 = exact]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock_jitter_ms: Option<f64>,
    /// Runs of 1-5 dropped samples, at random places [default: the scenario's]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dropouts: Option<usize>,
    /// Host time stamps quantised up to a host tick of this many ms (a host that
    /// stamps on its own timer, after the jitter) [default: none]
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host_tick_ms: Option<f64>,
    /// Which interval a gyro sample's rate stands for [default: leading, sample k over
    /// `[t_k, t_{k+1}]`]
    #[serde(default, skip_serializing_if = "is_leading")]
    pub gyro_timing: GyroTiming,
    /// The gyro's group delay, ms: it reports the motion this much late [default: 0]
    #[serde(default, skip_serializing_if = "is_zero")]
    pub gyro_delay_ms: f64,
    /// The accelerometer's group delay, ms [default: 0]
    #[serde(default, skip_serializing_if = "is_zero")]
    pub accel_delay_ms: f64,
    /// Warm-up after power-on: the temperature rises by this much, deg C, with time
    /// constant `temp_warmup_tau_s` (the bias drifts with the temperature coefficient)
    /// [default: 0]
    #[serde(default, skip_serializing_if = "is_zero")]
    pub temp_warmup_c: f64,
    /// Time constant of the warm-up, s [default: 120]
    #[serde(
        default = "default_warmup_tau",
        skip_serializing_if = "is_default_warmup_tau"
    )]
    pub temp_warmup_tau_s: f64,
    /// An explicit sensor (e.g. from `Sensor::from_truth_json`); replaces the tool drawn
    /// from `tool_seed`.
    #[serde(skip)]
    pub sensor: Option<Sensor>,
}

fn is_leading(t: &GyroTiming) -> bool {
    *t == GyroTiming::Leading
}

fn default_warmup_tau() -> f64 {
    120.0
}

fn is_default_warmup_tau(v: &f64) -> bool {
    *v == default_warmup_tau()
}

impl Default for ToolParams {
    fn default() -> Self {
        Self {
            tool_seed: 1,
            arw_deg_rt_h: None,
            bias_instability_deg_h: None,
            bias_tau_s: None,
            gyro_quant_rad_s: None,
            accel_noise_m_s2: None,
            mag_noise: None,
            temp_ramp_c: 0.0,
            latitude_deg: None,
            grade: None,
            gyro_scale_error: 0.0,
            g_sensitivity_deg_s_per_g: None,
            turn_on_bias_deg_s: None,
            gyro_range_deg_s: None,
            clock_jitter_ms: None,
            dropouts: None,
            host_tick_ms: None,
            gyro_timing: GyroTiming::Leading,
            gyro_delay_ms: 0.0,
            accel_delay_ms: 0.0,
            temp_warmup_c: 0.0,
            temp_warmup_tau_s: default_warmup_tau(),
            sensor: None,
        }
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The grade of a simulated tool: which error ranges its seed draws from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grade {
    /// An MWD tool's MEMS IMU with a calibrated accelerometer ([`Sensor::from_tool_seed`]).
    Mwd,
    /// A consumer IMU: uncalibrated accelerometer, g-sensitive gyro
    /// ([`Sensor::consumer_from_seed`]).
    Consumer,
    /// A hobby board read as raw counts: biases of several deg/s, scale errors of a
    /// few per cent, a ±250 deg/s range, an accelerometer off by up to 0.15 g
    /// ([`Sensor::hobby_from_seed`]).
    Hobby,
    /// A factory-calibrated IMU: bias only is left to calibrate
    /// ([`Sensor::factory_from_seed`]).
    Factory,
}

crate::choice::choices!(Grade {
    Mwd => "mwd", "an MWD tool's MEMS IMU, calibrated accelerometer";
    Consumer => "consumer", "a consumer IMU: uncalibrated accelerometer, g-sensitive gyro";
    Hobby => "hobby", "a hobby board: biases of deg/s, scale errors of %, ±250 deg/s, accelerometer off by up to 0.15 g";
    Factory => "factory", "a factory-calibrated IMU: only the bias is left";
});

/// What a scenario's tool is when the user says nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolDefaults {
    /// The grade.
    pub grade: Grade,
    /// The noise.
    pub noise: SensorNoise,
    /// 1-sigma turn-on bias per session, deg/s.
    pub turn_on_bias_deg_s: f64,
    /// Host-clock jitter, ms.
    pub clock_jitter_ms: f64,
    /// Runs of dropped samples.
    pub dropouts: usize,
}

impl ToolDefaults {
    /// An MWD tool with `noise`, exact clock, no turn-on bias.
    pub fn mwd(noise: SensorNoise) -> Self {
        Self {
            grade: Grade::Mwd,
            noise,
            turn_on_bias_deg_s: 0.0,
            clock_jitter_ms: 0.0,
            dropouts: 0,
        }
    }
}

/// What varies from one log (session) of a tool to the next, beyond the motion and the
/// noise: the turn-on bias and the host clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogFaults {
    /// 1-sigma of the turn-on bias per axis, rad/s (0: none).
    pub turn_on_bias_rad_s: f64,
    /// Host time stamps up to this late, ms (0: exact).
    pub clock_jitter_ms: f64,
    /// Runs of 1-5 dropped samples.
    pub dropouts: usize,
    /// Host stamps quantised up to ticks of this, ms (0: none).
    pub host_tick_ms: f64,
}

impl ToolParams {
    /// The sensor to simulate: the explicit one or the tool of `tool_seed` (grade and
    /// noise from `defaults` unless given here), with the noise options and the scale
    /// error given here applied on top; validated.
    pub fn resolve(&self, defaults: &ToolDefaults) -> Result<Sensor, SimError> {
        let g_sens = self.g_sensitivity_deg_s_per_g.unwrap_or(0.05);
        check_range("g_sensitivity_deg_s_per_g", g_sens, 0.0, 10.0)?;
        check_range("gyro_scale_error", self.gyro_scale_error, -0.9, 10.0)?;
        let mut s = match (&self.sensor, self.grade.unwrap_or(defaults.grade)) {
            (Some(s), _) => s.clone(),
            (None, Grade::Mwd) => Sensor::from_tool_seed(self.tool_seed, defaults.noise),
            (None, Grade::Consumer) => {
                Sensor::consumer_from_seed(self.tool_seed, defaults.noise, g_sens)
            }
            (None, Grade::Hobby) => Sensor::hobby_from_seed(
                self.tool_seed,
                self.grade_noise(defaults, SensorNoise::hobby()),
                g_sens.max(0.1),
            ),
            (None, Grade::Factory) => Sensor::factory_from_seed(
                self.tool_seed,
                self.grade_noise(defaults, SensorNoise::factory()),
            ),
        };
        if self.gyro_scale_error != 0.0 {
            for k in 0..3 {
                s.s[(k, k)] += self.gyro_scale_error;
            }
        }
        if let Some(r) = self.gyro_range_deg_s {
            check_range("gyro_range_deg_s", r, 1.0, 1e5)?;
            s.gyro_range_rad_s = Some(r * DEG);
        }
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
        // noise levels far beyond any sensor's (a log of them is not finite)
        check_range("arw_deg_rt_h", n.arw_deg_rt_h, 0.0, 1e5)?;
        check_range("bias_instability_deg_h", n.bias_instability_deg_h, 0.0, 1e6)?;
        check_range("bias_tau_s", n.bias_tau_s, 1e-3, 1e7)?;
        check_range("gyro_quant_rad_s", n.gyro_quant_rad_s, 0.0, 1.0)?;
        check_range("accel_noise_m_s2", n.accel_noise_m_s2, 0.0, 100.0)?;
        check_range("mag_noise", n.mag_noise, 0.0, 1e3)?;
        check_range("temp_ramp_c", self.temp_ramp_c, -100.0, 100.0)?;
        check_range("temp_warmup_c", self.temp_warmup_c, -100.0, 100.0)?;
        check_range("temp_warmup_tau_s", self.temp_warmup_tau_s, 1.0, 1e5)?;
        check_range("gyro_delay_ms", self.gyro_delay_ms, -100.0, 100.0)?;
        check_range("accel_delay_ms", self.accel_delay_ms, -100.0, 100.0)?;
        if let Some(t) = self.host_tick_ms {
            check_range("host_tick_ms", t, 0.001, 1000.0)?;
        }
        if let Some(lat) = self.latitude_deg {
            check_range("latitude_deg", lat, -90.0, 90.0)?;
        }
        s.validate()?;
        Ok(s)
    }

    /// The noise of a grade other than the scenario's own: the grade's preset, unless
    /// the scenario's default tool is of that grade.
    fn grade_noise(&self, defaults: &ToolDefaults, preset: SensorNoise) -> SensorNoise {
        if self.grade == Some(defaults.grade) {
            defaults.noise
        } else {
            preset
        }
    }

    /// The turn-on bias and clock faults of a log (defaults from the scenario).
    pub fn faults(&self, defaults: &ToolDefaults) -> Result<LogFaults, SimError> {
        let bias = self
            .turn_on_bias_deg_s
            .unwrap_or(defaults.turn_on_bias_deg_s);
        check_range("turn_on_bias_deg_s", bias, 0.0, 100.0)?;
        let jitter = self.clock_jitter_ms.unwrap_or(defaults.clock_jitter_ms);
        check_range("clock_jitter_ms", jitter, 0.0, 1000.0)?;
        let dropouts = self.dropouts.unwrap_or(defaults.dropouts);
        if dropouts > 10_000 {
            return Err(SimError::invalid(
                "dropouts",
                dropouts,
                "must be at most 10000",
            ));
        }
        Ok(LogFaults {
            turn_on_bias_rad_s: bias * DEG,
            clock_jitter_ms: jitter,
            dropouts,
            host_tick_ms: self.host_tick_ms.unwrap_or(0.0),
        })
    }

    /// Earth rate in the navigation frame (rad/s), if a latitude is given.
    pub fn earth_rate_n(&self) -> Option<Vector3<f64>> {
        self.latitude_deg.map(|lat| {
            let l = lat * DEG;
            Vector3::new(l.cos(), 0.0, -l.sin()) * EARTH_RATE_RAD_S
        })
    }

    /// Temperature series (deg C) for times `t`: the ramp over the log plus the
    /// warm-up `ΔT (1 - exp(-(t - t0) / τ))`; `None` when both are 0.
    pub fn temperatures(&self, t: &[f64]) -> Option<Vec<f64>> {
        if (self.temp_ramp_c == 0.0 && self.temp_warmup_c == 0.0) || t.is_empty() {
            return None;
        }
        let (t0, t1) = (t[0], t[t.len() - 1]);
        let span = (t1 - t0).max(f64::MIN_POSITIVE);
        let tau = self.temp_warmup_tau_s;
        Some(
            t.iter()
                .map(|&tk| {
                    TEMP_REF_C
                        + self.temp_ramp_c * (tk - t0) / span
                        + self.temp_warmup_c * (1.0 - (-(tk - t0) / tau).exp())
                })
                .collect(),
        )
    }
}

/// Optional magnetometer (a fixed Earth field in the navigation frame).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MagParams {
    /// Also simulate a magnetometer: body field = C_n^b m_n + noise
    pub mag: bool,
    /// Earth field m_n in NED (north,east,down), relative units
    pub mag_field: Vec<f64>,
}

impl Default for MagParams {
    fn default() -> Self {
        Self {
            mag: false,
            mag_field: vec![0.2, 0.0, 0.45],
        }
    }
}

impl MagParams {
    /// Check the field has 3 finite components.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.mag_field.len() != 3 || !self.mag_field.iter().all(|v| v.is_finite()) {
            return Err(SimError::invalid(
                "mag_field",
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

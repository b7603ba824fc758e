//! The simulated tool and its environment, shared by every scenario: which sensor (the
//! tool of a seed, or an explicit one), noise overrides, temperature ramp, Earth rate,
//! and the optional magnetometer.

use super::error::{check_range, SimError};
use super::sensor::{Sensor, SensorNoise, DEG, EARTH_RATE_RAD_S, TEMP_REF_C};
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
    /// An explicit sensor (e.g. from `Sensor::from_truth_json`); replaces the tool drawn
    /// from `tool_seed`.
    #[serde(skip)]
    pub sensor: Option<Sensor>,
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
            sensor: None,
        }
    }
}

impl ToolParams {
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

//! Turntable scenario (paper 3.1): tool z vertical (down), constant rate about z.
//!
//! True attitude `q_k = T * Rz(psi0 + Omega t_k)`, with `T` the (optional, default 0)
//! tilt of the table axis towards a random azimuth and `psi0` a random initial heading
//! (both from `seed`). The true body rate is `(0, 0, Omega)` exactly.

use super::error::{check_range, SimError};
use super::output::{assemble, Parts, Phase, SimOutput};
use super::rng::{rng, STREAM_MOTION};
use super::sensor::SensorNoise;
use super::tool::{MagParams, ToolDefaults, ToolParams};
use super::trajectory;
use crate::imu::MIN_SAMPLES;
use crate::spelling::opt;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Parameters of the turntable scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TurntableParams {
    /// Sample rate, Hz
    pub rate_hz: f64,
    /// Number of samples
    pub samples: usize,
    /// Table rate about the tool z axis (vertical, down), deg/s; positive = clockwise
    /// seen from above
    pub table_rate_deg_s: f64,
    /// Tilt of the table axis from vertical, deg (towards a random azimuth)
    pub tilt_deg: f64,
    /// Magnetometer options.
    pub mag: MagParams,
    /// Tool and environment options.
    pub tool: ToolParams,
}

impl Default for TurntableParams {
    fn default() -> Self {
        Self {
            rate_hz: 30.0,
            samples: 5000,
            table_rate_deg_s: 180.0,
            tilt_deg: 0.0,
            mag: Default::default(),
            tool: Default::default(),
        }
    }
}

/// Default noise of the scenario: [`SensorNoise::mwd`].
pub fn default_noise() -> SensorNoise {
    SensorNoise::mwd()
}

impl TurntableParams {
    /// Check the parameters are in range.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("rate_hz", self.rate_hz, 1.0, 100_000.0)?;
        if self.samples < MIN_SAMPLES || self.samples > 100_000_000 {
            return Err(SimError::invalid(
                "samples",
                self.samples,
                &format!("must be in [{MIN_SAMPLES}, 100000000]"),
            ));
        }
        check_range("table_rate_deg_s", self.table_rate_deg_s, -3600.0, 3600.0)?;
        if (self.table_rate_deg_s / self.rate_hz).abs() >= 170.0 {
            return Err(SimError::invalid(
                "table_rate_deg_s",
                self.table_rate_deg_s,
                &format!(
                    "must turn less than 170 deg per sample (raise {})",
                    opt("rate_hz")
                ),
            ));
        }
        check_range("tilt_deg", self.tilt_deg, 0.0, 90.0)?;
        self.mag.validate()
    }
}

/// Simulate the turntable with motion/noise seed `seed`.
pub fn simulate(p: &TurntableParams, seed: u64) -> Result<SimOutput, SimError> {
    p.validate()?;
    let defaults = ToolDefaults::mwd(default_noise());
    let sensor = p.tool.resolve(&defaults)?;
    let faults = p.tool.faults(&defaults)?;
    let mut mrng = rng(seed, STREAM_MOTION);
    let psi0 = mrng.gen_range(0.0..TAU);
    let tilt_az = mrng.gen_range(0.0..TAU);
    let tilt = p.tilt_deg.to_radians();
    let table = trajectory::tilted_spin([tilt * tilt_az.cos(), tilt * tilt_az.sin()], 0.0);
    let omega = p.table_rate_deg_s.to_radians();
    let t: Vec<f64> = (0..p.samples).map(|k| k as f64 / p.rate_hz).collect();
    let q = t
        .iter()
        .map(|&tk| table * trajectory::rot_z(psi0 + omega * tk))
        .collect();
    let t_end = t[t.len() - 1];
    Ok(assemble(Parts {
        scenario: "turntable",
        seed,
        rate_hz: p.rate_hz,
        tool: &p.tool,
        sensor: &sensor,
        faults,
        t,
        q,
        extra_force: None,
        mag_field_n: p.mag.field_n(),
        phases: vec![Phase {
            kind: "rotating".into(),
            t0_s: 0.0,
            t1_s: t_end,
        }],
        shock_times_s: Vec::new(),
        params: serde_json::to_value(p).expect("params serialise"),
        md: None,
    }))
}

#[cfg(test)]
mod tests {
    use super::super::sensor::DEG;
    use super::*;
    use crate::imu::G0;
    use nalgebra::Vector3;

    #[test]
    fn true_rates_integrate_to_30000_deg() {
        let p = TurntableParams::default();
        assert_eq!(
            (p.rate_hz, p.samples, p.table_rate_deg_s),
            (30.0, 5000, 180.0)
        );
        let out = simulate(&p, 1).unwrap();
        let w = out.true_rates();
        assert_eq!(w.len(), 5000);
        let dt = 1.0 / 30.0;
        let total_z: f64 = w.iter().map(|w| w.z * dt).sum::<f64>() / DEG;
        assert!((total_z - 30000.0).abs() < 1e-7, "{total_z}");
        assert!(w.iter().all(|w| w.x.abs() < 1e-12 && w.y.abs() < 1e-12));
        assert!(w.iter().all(|w| (w.z / DEG - 180.0).abs() < 1e-8));
        // propagation reproduces the attitudes
        let prop = trajectory::propagate(out.true_attitude[0], &out.log.t, &w);
        let worst = prop
            .iter()
            .zip(&out.true_attitude)
            .map(|(a, b)| trajectory::angle_between(a, b))
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst:e}");
        assert_eq!(out.truth.samples, 5000);
        assert_eq!(out.truth.q.len(), 12);
    }

    #[test]
    fn level_table_accelerometer_reads_minus_g() {
        let mut p = TurntableParams {
            samples: 300,
            ..Default::default()
        };
        let mut s = super::super::Sensor::from_tool_seed(1, default_noise());
        s.accel_bias_m_s2 = Vector3::zeros();
        s.noise.accel_noise_m_s2 = 0.0;
        p.tool.sensor = Some(s);
        let out = simulate(&p, 7).unwrap();
        for a in &out.log.accel {
            assert!((Vector3::from(*a) - Vector3::new(0.0, 0.0, -G0)).norm() < 1e-12);
        }
        assert!(out.truth_angles().iter().all(|r| r.1.abs() < 1e-6));
        assert_eq!(out.truth.sensor_source, "explicit");
        // with the default tool the mean reads -g within the bias and noise
        let d = simulate(&TurntableParams::default(), 7).unwrap();
        let mean_z = d.log.accel.iter().map(|a| a[2]).sum::<f64>() / d.log.len() as f64;
        assert!((mean_z + G0).abs() < 0.03);
    }

    #[test]
    fn deterministic_and_seeds_separate_tool_from_motion() {
        let mut p = TurntableParams {
            samples: 500,
            ..Default::default()
        };
        p.mag.mag = true;
        let a = simulate(&p, 3).unwrap();
        let b = simulate(&p, 3).unwrap();
        assert_eq!(a.log, b.log);
        assert_eq!(a.truth, b.truth);
        let c = simulate(&p, 4).unwrap();
        assert_eq!(a.truth.q, c.truth.q);
        assert_ne!(a.log.gyro, c.log.gyro);
        assert_ne!(a.log.mag, c.log.mag);
        let mut p2 = p.clone();
        p2.tool.tool_seed = 2;
        assert_ne!(simulate(&p2, 3).unwrap().truth.q, a.truth.q);
        // the magnetometer sees the field's norm
        let m = a.log.mag.as_ref().unwrap();
        let norm = Vector3::from(m[0]).norm();
        assert!((norm - 0.2_f64.hypot(0.45)).abs() < 0.01);
    }

    #[test]
    fn rejects_bad_parameters() {
        let p = TurntableParams {
            rate_hz: 0.0,
            ..Default::default()
        };
        assert!(simulate(&p, 1)
            .unwrap_err()
            .to_string()
            .contains("option `rate_hz`"));
        let p = TurntableParams {
            table_rate_deg_s: 6000.0,
            ..Default::default()
        };
        assert!(simulate(&p, 1).is_err());
        let mut p = TurntableParams::default();
        p.mag.mag_field = vec![1.0];
        assert!(simulate(&p, 1)
            .unwrap_err()
            .to_string()
            .contains("mag_field"));
    }
}

//! Simulators: attitude first, seeded, deterministic (docs/design.md §6).
//!
//! Each scenario prescribes the true attitude `q_nb` at every sample, derives the true
//! body rates as exact per-sample increments ([`trajectory::body_rates`]), and applies the
//! sensor model ([`sensor::Sensor`]). Scenarios: [`turntable`] (paper 3.1), [`multiaxis`]
//! (all 12 parameters identifiable), [`drilling`] (paper 3.2) and [`handheld`] (a
//! consumer IMU moved by hand between static poses, imu_tk's protocol, with the faults
//! of real logs).
//!
//! The parts, each importing only those listed before it: [`rng`] (the random streams),
//! [`error`], [`trajectory`], [`sensor`] (the IMU model, one noise preset per grade),
//! [`tool`] (the tool and environment every scenario shares), [`output`] (the log, the
//! truth and [`output::assemble`]), then one file per scenario, then [`scenario`] (a
//! scenario by name, from flat named options); this file only names the parts.
//!
//! Seeds: the tool's deterministic errors come from `tool_seed` (default 1), the motion
//! and the noise from `seed`; two logs with different `seed` and the same `tool_seed` are
//! two logs of one tool. Random streams are ChaCha8 (rand_chacha).

pub mod classes;
pub mod drilling;
pub mod error;
pub mod handheld;
pub mod inject;
pub mod multiaxis;
pub mod output;
pub mod rng;
pub mod scenario;
pub mod score;
pub mod sensor;
pub mod tool;
pub mod trajectory;
pub mod turntable;

pub use drilling::DrillingParams;
pub use error::SimError;
pub use handheld::HandheldParams;
pub use multiaxis::MultiaxisParams;
pub use output::{
    gravity_body, gravity_toolface_deg, inclination_deg, peak_and_rmse, Phase, SimOutput, Truth,
};
pub use scenario::{OptionError, Scenario, SCENARIOS};
pub use sensor::{Sensor, SensorNoise};
pub use tool::{Grade, LogFaults, MagParams, ToolDefaults, ToolParams};
pub use turntable::TurntableParams;

#[cfg(test)]
mod tests {
    use super::sensor::{DEG, EARTH_RATE_RAD_S};
    use super::*;
    use crate::model::ErrorModel;
    use nalgebra::{UnitQuaternion, Vector3};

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
        assert_eq!(ToolParams::default().tool_seed, 1);
        assert_eq!(MagParams::default().mag_field, vec![0.2, 0.0, 0.45]);
        let t = ToolParams {
            arw_deg_rt_h: Some(-1.0),
            ..Default::default()
        };
        let e = t
            .resolve(&ToolDefaults::mwd(turntable::default_noise()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("arw_deg_rt_h"), "{e}");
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
}

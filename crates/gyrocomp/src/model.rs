//! The gyro error model of the paper (eqs. 1-4): raw output `w_raw = (I + S) w + b + noise`,
//! compensation `w = P (w_raw - b)` with `P = (I + S)^-1`, and the 12-vector
//! `Q = [P11 P12 P13 P21 P22 P23 P31 P32 P33 bx by bz]` (row-major P, bias in rad/s).
//!
//! Beyond the paper, an optional g-sensitivity `G` (imucal's K_ga): a MEMS gyro's bias
//! moves with the specific force it feels, so `w = P (w_raw - b - G f)` with `f` the
//! specific force in g (21 parameters in all). Without it, `G = 0`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Number of error parameters in Q (paper eq. 4).
pub const NQ: usize = 12;

/// Names of the 12 entries of Q, in order (paper eq. 4).
pub const Q_NAMES: [&str; NQ] = [
    "P11", "P12", "P13", "P21", "P22", "P23", "P31", "P32", "P33", "bx", "by", "bz",
];

/// Deterministic gyro error model: compensation matrix `P` and bias `b` (rad/s).
///
/// Invariant: compensation is `w = P (w_raw - b - G f)` (paper eq. 2, with the optional
/// g-sensitivity G); the nominal model is `P = I, b = 0, G = 0`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorModel {
    /// Compensation matrix P = (I + S)^-1 (paper eq. 3).
    pub p: Matrix3<f64>,
    /// Bias b in rad/s, in gyro (body) axes.
    pub bias: Vector3<f64>,
    /// g-sensitivity G, rad/s per g of specific force (`None`: 0).
    pub g_sens: Option<Matrix3<f64>>,
}

impl Default for ErrorModel {
    fn default() -> Self {
        Self::nominal()
    }
}

impl ErrorModel {
    /// The nominal model: P = I, b = 0 (no compensation).
    pub fn nominal() -> Self {
        Self {
            p: Matrix3::identity(),
            bias: Vector3::zeros(),
            g_sens: None,
        }
    }

    /// The model from the paper's 12-vector Q (eq. 4).
    pub fn from_q(q: &[f64; NQ]) -> Self {
        Self {
            p: Matrix3::new(q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7], q[8]),
            bias: Vector3::new(q[9], q[10], q[11]),
            g_sens: None,
        }
    }

    /// The model from a slice of length 12; `None` if the length is wrong.
    pub fn from_slice(q: &[f64]) -> Option<Self> {
        let a: [f64; NQ] = q.try_into().ok()?;
        Some(Self::from_q(&a))
    }

    /// The paper's 12-vector Q (eq. 4): row-major P, then bias in rad/s.
    pub fn to_q(&self) -> [f64; NQ] {
        let p = &self.p;
        [
            p[(0, 0)],
            p[(0, 1)],
            p[(0, 2)],
            p[(1, 0)],
            p[(1, 1)],
            p[(1, 2)],
            p[(2, 0)],
            p[(2, 1)],
            p[(2, 2)],
            self.bias.x,
            self.bias.y,
            self.bias.z,
        ]
    }

    /// The compensation model of a sensor with scale/cross-coupling matrix S and bias b:
    /// `P = (I + S)^-1` (paper eq. 2). `None` if `I + S` is singular.
    pub fn from_sensor(s: &Matrix3<f64>, bias: &Vector3<f64>) -> Option<Self> {
        let p = (Matrix3::identity() + s).try_inverse()?;
        Some(Self {
            p,
            bias: *bias,
            g_sens: None,
        })
    }

    /// The sensor's scale/cross-coupling matrix `S = P^-1 - I`; `None` if P is singular.
    pub fn sensor_s(&self) -> Option<Matrix3<f64>> {
        Some(self.p.try_inverse()? - Matrix3::identity())
    }

    /// Compensated rate `P (w_raw - b)` (paper eq. 2), without the g-sensitivity (see
    /// [`ErrorModel::compensate_with_force`]).
    #[inline]
    pub fn compensate(&self, w_raw: &Vector3<f64>) -> Vector3<f64> {
        self.p * (w_raw - self.bias)
    }

    /// Compensated rate `P (w_raw - b - G f)` with the specific force `f_m_s2` (m/s^2).
    #[inline]
    pub fn compensate_with_force(
        &self,
        w_raw: &Vector3<f64>,
        f_m_s2: &Vector3<f64>,
    ) -> Vector3<f64> {
        match &self.g_sens {
            None => self.compensate(w_raw),
            Some(g) => self.p * (w_raw - self.bias - g * (f_m_s2 / crate::imu::G0)),
        }
    }

    /// G row-major, rad/s per g (zeros without one).
    pub fn g_vec(&self) -> [f64; 9] {
        let g = self.g_sens.unwrap_or_else(Matrix3::zeros);
        core::array::from_fn(|k| g[(k / 3, k % 3)])
    }

    /// The model with G from a row-major 9-vector (rad/s per g).
    pub fn with_g(mut self, g: &[f64; 9]) -> Self {
        self.g_sens = Some(Matrix3::from_fn(|r, c| g[3 * r + c]));
        self
    }

    /// Raw (error-laden) rate a sensor with this model outputs for a true rate `w`,
    /// without noise: `P^-1 w + b` (paper eq. 1). `None` if P is singular.
    pub fn corrupt(&self, w: &Vector3<f64>) -> Option<Vector3<f64>> {
        Some(self.p.try_inverse()? * w + self.bias)
    }

    /// Compensate every gyro sample of a rate series in place, with the specific force
    /// of the same samples (`accel`, m/s^2; used only with a g-sensitivity).
    pub fn compensate_all(&self, gyro: &mut [[f64; 3]], accel: &[[f64; 3]]) {
        for (w, f) in gyro.iter_mut().zip(accel) {
            let c = self.compensate_with_force(&Vector3::from(*w), &Vector3::from(*f));
            *w = [c.x, c.y, c.z];
        }
    }

    /// Bias in deg/h (the unit gyro data sheets use).
    pub fn bias_deg_h(&self) -> [f64; 3] {
        let k = 180.0 / std::f64::consts::PI * 3600.0;
        [self.bias.x * k, self.bias.y * k, self.bias.z * k]
    }

    /// Rows of P as nested arrays (the JSON form).
    pub fn p_rows(&self) -> [[f64; 3]; 3] {
        let p = &self.p;
        [
            [p[(0, 0)], p[(0, 1)], p[(0, 2)]],
            [p[(1, 0)], p[(1, 1)], p[(1, 2)]],
            [p[(2, 0)], p[(2, 1)], p[(2, 2)]],
        ]
    }

    /// The JSON form written into `params.json` and `truth.json`: `P`, `bias_rad_s`,
    /// `bias_deg_h`, `q`.
    pub fn to_json(&self) -> ModelJson {
        let g = self.g_sens.map(|g| {
            let r = |i: usize| [g[(i, 0)], g[(i, 1)], g[(i, 2)]];
            [r(0), r(1), r(2)]
        });
        ModelJson {
            p: Some(self.p_rows()),
            bias_rad_s: Some([self.bias.x, self.bias.y, self.bias.z]),
            bias_deg_h: Some(self.bias_deg_h()),
            q: Some(self.to_q().to_vec()),
            g_rad_s_per_g: g,
            g_deg_s_per_g: g.map(|g| g.map(|r| r.map(f64::to_degrees))),
            ..ModelJson::default()
        }
    }

    /// Read the model from any JSON object holding `P` and `bias_rad_s`, or `q`; other
    /// fields are ignored (so both `truth.json` and a `calibrate` result work).
    pub fn from_json_str(text: &str) -> Result<Self, ModelError> {
        let j: ModelJson = serde_json::from_str(text).map_err(|e| {
            // an imu_tk .calib (numbers, no braces) is not JSON at all
            let numbers = text
                .trim_start()
                .starts_with(|c: char| c.is_ascii_digit() || c == '-');
            ModelError::Json {
                line: e.line(),
                column: e.column(),
                msg: if numbers {
                    "not a params.json but plain numbers (an imu_tk .calib?): convert it \
                     with `gyrocomp import FILE --format imu_tk [--accel ACC.calib] --out \
                     params.json`"
                        .into()
                } else {
                    // serde names the Rust type it wanted; the user wants the file's shape
                    e.to_string()
                        .replace("struct ModelJson", "a params.json object")
                },
            }
        })?;
        j.model().map_err(|e| match e {
            ModelError::Shape(m) if j.k_g.is_some() || j.cal_type.is_some() => {
                ModelError::Shape(format!(
                    "{m}; this is an imucal calibration: convert it with `gyrocomp import \
                     FILE --format imucal --out params.json`"
                ))
            }
            e => e,
        })
    }

    /// Read the model from a JSON file (see [`ErrorModel::from_json_str`]).
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            msg: e.to_string(),
        })?;
        Self::from_json_str(&text).map_err(|e| e.in_file(path))
    }

    /// True if every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.to_q().iter().all(|v| v.is_finite()) && self.g_vec().iter().all(|v| v.is_finite())
    }
}

/// The JSON shape of an error model. Any of `P`+`bias_rad_s` or `q` identifies the model.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ModelJson {
    /// Compensation matrix, rows.
    #[serde(rename = "P", default, skip_serializing_if = "Option::is_none")]
    pub p: Option<[[f64; 3]; 3]>,
    /// Bias, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_rad_s: Option<[f64; 3]>,
    /// Bias, deg/h (informative; ignored on reading).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_deg_h: Option<[f64; 3]>,
    /// imucal's gyro gain (only to recognise an imucal file given as params).
    #[serde(rename = "K_g", default, skip_serializing)]
    pub k_g: Option<serde_json::Value>,
    /// imucal's calibration type (the same).
    #[serde(default, skip_serializing)]
    pub cal_type: Option<serde_json::Value>,
    /// The 12-vector Q.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q: Option<Vec<f64>>,
    /// The g-sensitivity G, rad/s per g, rows (absent: none).
    #[serde(
        rename = "G_rad_s_per_g",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub g_rad_s_per_g: Option<[[f64; 3]; 3]>,
    /// G in deg/s per g (informative; ignored on reading).
    #[serde(
        rename = "G_deg_s_per_g",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub g_deg_s_per_g: Option<[[f64; 3]; 3]>,
}

impl ModelJson {
    /// The model this JSON describes: `P` and `bias_rad_s` win over `q`.
    pub fn model(&self) -> Result<ErrorModel, ModelError> {
        let m = match (&self.p, &self.bias_rad_s, &self.q) {
            (Some(p), Some(b), _) => ErrorModel {
                p: Matrix3::from_fn(|r, c| p[r][c]),
                bias: Vector3::new(b[0], b[1], b[2]),
                g_sens: None,
            },
            (_, _, Some(q)) => ErrorModel::from_slice(q).ok_or(ModelError::Shape(format!(
                "`q` must have 12 entries, found {}",
                q.len()
            )))?,
            _ => {
                return Err(ModelError::Shape(
                    "expected an object with `P` (3x3) and `bias_rad_s` (3), or `q` (12)".into(),
                ))
            }
        };
        let m = match self.g_rad_s_per_g {
            Some(g) => ErrorModel {
                g_sens: Some(Matrix3::from_fn(|r, c| g[r][c])),
                ..m
            },
            None => m,
        };
        if let (Some(_), Some(_), Some(q)) = (&self.p, &self.bias_rad_s, &self.q) {
            let mq = m.to_q();
            if let Some(k) =
                (0..NQ.min(q.len())).find(|&k| (q[k] - mq[k]).abs() > 1e-9 * (1.0 + q[k].abs()))
            {
                return Err(ModelError::Shape(format!(
                    "`q` and `P`/`bias_rad_s` disagree (entry {k}: {} vs {}): remove one",
                    q[k], mq[k]
                )));
            }
        }
        m.check_plausible()?;
        Ok(m)
    }
}

/// Largest |P entry| a model file may hold: a compensation matrix is near I for any real
/// gyro (a 30 % scale error is 0.77); 10 is far beyond and still catches 1e300.
pub const MAX_P_ENTRY: f64 = 10.0;
/// Largest condition number of P: beyond it P nearly collapses a direction.
pub const MAX_P_CONDITION: f64 = 1e3;
/// Largest |bias|, rad/s (the reader's gyro range, about 2865 deg/s).
pub const MAX_BIAS_RAD_S: f64 = 50.0;
/// Largest |G entry|, rad/s per g (about 57 deg/s per g; MEMS gyros are below 0.1).
pub const MAX_G_ENTRY: f64 = 1.0;

impl ErrorModel {
    /// Check the model is one a gyro can have: finite, `|P_ij| <= MAX_P_ENTRY`, P's
    /// condition number at most [`MAX_P_CONDITION`], `|b| <= MAX_BIAS_RAD_S`,
    /// `|G_ij| <= MAX_G_ENTRY`.
    pub fn check_plausible(&self) -> Result<(), ModelError> {
        if !self.is_finite() {
            return Err(ModelError::Shape("model entries must be finite".into()));
        }
        let q = self.to_q();
        if let Some(k) = (0..9).find(|&k| q[k].abs() > MAX_P_ENTRY) {
            return Err(ModelError::Shape(format!(
                "P entry {} = {:e} is beyond {MAX_P_ENTRY}: not a gyro's compensation matrix",
                Q_NAMES[k], q[k]
            )));
        }
        let sv = self.p.singular_values();
        let (smax, smin) = (sv.max(), sv.min());
        if !(smin > 0.0 && smax / smin <= MAX_P_CONDITION) {
            return Err(ModelError::Shape(format!(
                "P is singular or nearly so (singular values {:.3e} to {:.3e}, condition over \
                 {MAX_P_CONDITION:e}): it would collapse a rotation axis",
                smin, smax
            )));
        }
        if let Some(k) = (9..12).find(|&k| q[k].abs() > MAX_BIAS_RAD_S) {
            return Err(ModelError::Shape(format!(
                "bias {} = {:e} rad/s is beyond {MAX_BIAS_RAD_S} rad/s",
                Q_NAMES[k], q[k]
            )));
        }
        if let Some(v) = self.g_vec().iter().find(|v| v.abs() > MAX_G_ENTRY) {
            return Err(ModelError::Shape(format!(
                "g-sensitivity entry {v:e} rad/s per g is beyond {MAX_G_ENTRY}"
            )));
        }
        Ok(())
    }
}

/// Errors reading an error model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{path}: {msg}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        msg: String,
    },
    /// The JSON did not parse or had the wrong types.
    #[error("line {line}, column {column}: {msg}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What went wrong.
        msg: String,
    },
    /// The JSON parsed but does not describe a model.
    #[error("{0}")]
    Shape(String),
    /// One of the above, in a named file.
    #[error("{path}: {inner}")]
    InFile {
        /// The file.
        path: String,
        /// The error inside it.
        inner: Box<ModelError>,
    },
}

impl ModelError {
    fn in_file(self, path: &Path) -> Self {
        match self {
            e @ ModelError::Io { .. } => e,
            e => ModelError::InFile {
                path: path.display().to_string(),
                inner: Box::new(e),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn another_tools_calibration_given_as_params_says_how_to_import_it() {
        let imucal = r#"{"K_g": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "b_g": [0, 0, 0],
            "cal_type": "Ferraris"}"#;
        let e = ErrorModel::from_json_str(imucal).unwrap_err().to_string();
        assert!(e.contains("gyrocomp import FILE --format imucal"), "{e}");
        let imu_tk = "1.0 0.0 0.0\n0.0 1.0 0.0\n0.0 0.0 1.0\n\n1 1 1\n";
        let e = ErrorModel::from_json_str(imu_tk).unwrap_err().to_string();
        assert!(e.contains("--format imu_tk"), "{e}");
        // JSON of another shape: serde's message without the Rust type's name
        let e = ErrorModel::from_json_str("true").unwrap_err().to_string();
        assert!(
            !e.contains("ModelJson") && e.contains("a params.json object"),
            "{e}"
        );
    }

    #[test]
    fn q_round_trip_and_order() {
        let q: [f64; NQ] = core::array::from_fn(|i| i as f64 * 0.1 + 1.0);
        let m = ErrorModel::from_q(&q);
        assert_eq!(m.to_q(), q);
        assert_eq!(m.p[(0, 1)], q[1]);
        assert_eq!(m.p[(1, 0)], q[3]);
        assert_eq!(m.bias.z, q[11]);
    }

    #[test]
    fn implausible_models_are_refused_with_a_reason() {
        let ok = r#"{"P": [[1,0,0],[0,1,0],[0,0,1]], "bias_rad_s": [0.01, 0, 0]}"#;
        assert!(ErrorModel::from_json_str(ok).is_ok());
        for (text, needle) in [
            (r#"{"q": [1e300,0,0,0,1,0,0,0,1,0,0,0]}"#, "beyond"),
            (r#"{"q": [0,0,0,0,0,0,0,0,0,0,0,0]}"#, "singular"),
            (r#"{"q": [1,0,0,0,1,0,0,0,1e-9,0,0,0]}"#, "singular"),
            (r#"{"q": [1,0,0,0,1,0,0,0,1,1e3,0,0]}"#, "bias"),
            (
                r#"{"P": [[1,0,0],[0,1,0],[0,0,1]], "bias_rad_s": [0,0,0], "q": [2,0,0,0,1,0,0,0,1,0,0,0]}"#,
                "disagree",
            ),
            (
                r#"{"q": [1,0,0,0,1,0,0,0,1,0,0,0], "G_rad_s_per_g": [[5,0,0],[0,0,0],[0,0,0]]}"#,
                "g-sensitivity",
            ),
        ] {
            let e = ErrorModel::from_json_str(text).unwrap_err().to_string();
            assert!(e.contains(needle), "{text}: {e}");
        }
        // a params.json round-trips
        let m = ErrorModel::from_q(&[
            1.01, 0.002, 0.0, -0.003, 0.99, 0.0, 0.0, 0.001, 1.0, 0.01, -0.02, 0.003,
        ]);
        let text = serde_json::to_string(&m.to_json()).unwrap();
        assert_eq!(ErrorModel::from_json_str(&text).unwrap(), m);
    }

    #[test]
    fn compensation_inverts_corruption() {
        let s = Matrix3::new(
            0.01, 0.003, -0.002, -0.004, -0.015, 0.005, 0.001, 0.002, 0.02,
        );
        let b = Vector3::new(0.001, -0.002, 0.003);
        let m = ErrorModel::from_sensor(&s, &b).unwrap();
        let w = Vector3::new(0.3, -1.2, 3.1);
        let raw = (Matrix3::identity() + s) * w + b;
        assert!((m.compensate(&raw) - w).norm() < 1e-14);
        assert!((m.corrupt(&w).unwrap() - raw).norm() < 1e-14);
        assert!((m.sensor_s().unwrap() - s).norm() < 1e-14);
    }

    #[test]
    fn json_round_trip_and_alternatives() {
        let m = ErrorModel::from_q(&[
            1.01, 0.002, 0.0, 0.0, 0.99, 0.0, 0.0, 0.0, 1.0, 1e-3, 0.0, -2e-3,
        ]);
        let text = serde_json::to_string(&m.to_json()).unwrap();
        assert_eq!(ErrorModel::from_json_str(&text).unwrap(), m);
        // q alone, with unrelated fields
        let q = serde_json::json!({"q": m.to_q(), "scenario": {"rate": 30}});
        assert_eq!(ErrorModel::from_json_str(&q.to_string()).unwrap(), m);
        assert!(ErrorModel::from_json_str("{\"q\": [1,2]}").is_err());
        assert!(ErrorModel::from_json_str("{}").is_err());
        assert!(ErrorModel::from_json_str("{\"q\": [1,2").is_err());
    }
}

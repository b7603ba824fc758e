//! Calibration files other tools read and write (`gyrocomp export`, `gyrocomp import`).
//!
//! gyrocomp applies `ω = P (ω_raw − b − G f)` (f the calibrated specific force in g) and
//! `a = T K (a_raw − b_a)` (T unit lower-triangular, K diagonal). The formats:
//!
//! - **imu_tk** (`CalibratedTriad::save`/`load`, Tedaldi et al. 2014): per sensor a text
//!   file of 21 numbers, the misalignment `T` (3×3, unit diagonal), the scale `K` (3×3
//!   diagonal) and the bias `B` (3), rows on lines, blocks separated by a blank line;
//!   applied as `X = T K (X_raw − B)`. The gyro's `P = T K` exactly with `K = diag(P)`,
//!   `T = P K⁻¹` (P's diagonal must be non-zero). imu_tk has no g-sensitivity: a non-zero
//!   G is dropped with a warning.
//! - **imucal** (`FerrarisCalibrationInfo.to_json`, format 2.0.0): `K_a, R_a, b_a, K_g,
//!   R_g, K_ga, b_g` with units, applied as `a = R_a⁻¹ K_a⁻¹ (a_raw − b_a)`,
//!   `ω = R_g⁻¹ K_g⁻¹ (ω_raw − K_ga a − b_g)`. Exported with `K` the row norms of the
//!   inverse matrix and `R` its rows normalised (imucal's convention), SI units
//!   (`rad/s`, `m/s^2`), so `K_ga = G / g0`.
//! - **Kalibr** (`imu.yaml`): the noise a Kalibr camera-IMU calibration needs, from an
//!   `allan --out` result: white noise densities (rad/s/√Hz, m/s²/√Hz) and random walks
//!   (rad/s²/√Hz, m/s³/√Hz, the larger over the axes; an upper bound when the log does not
//!   determine it, as it says in a comment) and the update rate. Export only.
//!
//! Every exported file says in words which way its matrices are applied.

use crate::model::ErrorModel;
use crate::noise::NoiseReport;
use crate::session::AccelModel;
use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

/// Standard gravity, m/s² (imucal's K_ga is per m/s², gyrocomp's G per g).
const G0: f64 = crate::imu::G0;

/// What can go wrong converting a calibration file.
#[derive(Debug, Error, PartialEq)]
pub enum InteropError {
    /// The file's content, in words, with where.
    #[error("{file}: {msg}")]
    Format {
        /// The file.
        file: String,
        /// What was wrong.
        msg: String,
    },
    /// The calibration cannot be written in this format.
    #[error("cannot export to {format}: {msg}")]
    Unrepresentable {
        /// The format.
        format: &'static str,
        /// Why.
        msg: String,
    },
}

/// A gyro model and, when there is one, the accelerometer's.
#[derive(Clone, Debug, PartialEq)]
pub struct Bundle {
    /// `P`, `b`, `G`.
    pub gyro: ErrorModel,
    /// The accelerometer.
    pub accel: Option<AccelModel>,
}

fn fmt_block(m: &[[f64; 3]; 3]) -> String {
    m.iter()
        .map(|r| format!("{:?} {:?} {:?}\n", r[0], r[1], r[2]))
        .collect()
}

/// The accelerometer's misalignment `T` as a matrix.
fn misalignment(a: &AccelModel) -> Matrix3<f64> {
    let t = a.t_matrix();
    Matrix3::from_fn(|r, c| t[r][c])
}

fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    core::array::from_fn(|r| core::array::from_fn(|c| m[(r, c)]))
}

/// One imu_tk triad file: `T`, `K`, `B` (module docs).
fn imu_tk_triad(t: &Matrix3<f64>, k: &Vector3<f64>, b: &Vector3<f64>) -> String {
    let kd = Matrix3::from_diagonal(k);
    format!(
        "{}\n{}\n{:?}\n{:?}\n{:?}\n",
        fmt_block(&rows(t)),
        fmt_block(&rows(&kd)),
        b.x,
        b.y,
        b.z
    )
}

/// The imu_tk files of a bundle: (gyro file, accelerometer file if any, warnings).
pub fn export_imu_tk(b: &Bundle) -> Result<(String, Option<String>, Vec<String>), InteropError> {
    let p = b.gyro.p;
    let k = Vector3::new(p[(0, 0)], p[(1, 1)], p[(2, 2)]);
    if k.iter().any(|v| v.abs() < 1e-12) {
        return Err(InteropError::Unrepresentable {
            format: "imu_tk",
            msg: format!("P has a zero on its diagonal ({k:?}): P = T K needs K = diag(P) != 0"),
        });
    }
    let t = Matrix3::from_fn(|r, c| p[(r, c)] / k[c]);
    let mut warnings = Vec::new();
    if b.gyro.g_vec().iter().any(|v| *v != 0.0) {
        warnings.push(
            "imu_tk has no g-sensitivity: G is not in the file (rates compensated by imu_tk \
             differ from gyrocomp's by P G f)"
                .to_string(),
        );
    }
    let gyro = imu_tk_triad(&t, &k, &b.gyro.bias);
    let accel = b.accel.as_ref().map(|a| {
        imu_tk_triad(
            &misalignment(a),
            &Vector3::from(a.scale()),
            &Vector3::from(a.bias()),
        )
    });
    Ok((gyro, accel, warnings))
}

/// An imu_tk triad: misalignment `T`, scale `K`, bias `B`.
type Triad = (Matrix3<f64>, Matrix3<f64>, Vector3<f64>);

/// The 21 numbers of an imu_tk triad file.
fn parse_imu_tk(text: &str, file: &str) -> Result<Triad, InteropError> {
    let mut v = Vec::with_capacity(21);
    for (i, line) in text.lines().enumerate() {
        for tok in line.split_whitespace() {
            let x: f64 = tok
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| InteropError::Format {
                    file: file.into(),
                    msg: format!("line {}: `{tok}` is not a finite number", i + 1),
                })?;
            v.push(x);
        }
    }
    if v.len() != 21 {
        return Err(InteropError::Format {
            file: file.into(),
            msg: format!(
                "expected 21 numbers (T 3x3, K 3x3, B 3 as imu_tk's CalibratedTriad writes), \
                 found {}",
                v.len()
            ),
        });
    }
    let t = Matrix3::from_row_slice(&v[0..9]);
    let k = Matrix3::from_row_slice(&v[9..18]);
    Ok((t, k, Vector3::new(v[18], v[19], v[20])))
}

/// An accelerometer model from a matrix `M` (a = M (a_raw − b)) if it has gyrocomp's
/// form `T K` (lower-triangular, positive diagonal).
fn accel_from_matrix(
    m: &Matrix3<f64>,
    b: &Vector3<f64>,
    file: &str,
) -> Result<AccelModel, InteropError> {
    let upper = m[(0, 1)].abs().max(m[(0, 2)].abs()).max(m[(1, 2)].abs());
    let scale = m.abs().max();
    if upper > 1e-12 * scale || (0..3).any(|i| m[(i, i)] <= 0.0) {
        return Err(InteropError::Format {
            file: file.into(),
            msg: format!(
                "its accelerometer matrix {:?} is not lower-triangular with a positive \
                 diagonal: gyrocomp's accelerometer model T K cannot hold its rotation part",
                rows(m)
            ),
        });
    }
    let k = [m[(0, 0)], m[(1, 1)], m[(2, 2)]];
    let t = [m[(1, 0)] / k[0], m[(2, 0)] / k[0], m[(2, 1)] / k[1]];
    AccelModel::new(t, k, [b.x, b.y, b.z]).map_err(|e| InteropError::Format {
        file: file.into(),
        msg: e.to_string(),
    })
}

/// A bundle from imu_tk's gyro file (and accelerometer file).
pub fn import_imu_tk(
    gyro: (&str, &str),
    accel: Option<(&str, &str)>,
) -> Result<Bundle, InteropError> {
    let (t, k, b) = parse_imu_tk(gyro.0, gyro.1)?;
    let model = ErrorModel {
        p: t * k,
        bias: b,
        g_sens: None,
    };
    let accel = match accel {
        Some((text, file)) => {
            let (t, k, b) = parse_imu_tk(text, file)?;
            Some(accel_from_matrix(&(t * k), &b, file)?)
        }
        None => None,
    };
    Ok(Bundle { gyro: model, accel })
}

/// `M⁻¹ = K R` with `K` the row norms of `M⁻¹` and `R` its rows normalised.
fn k_r(m: &Matrix3<f64>, what: &str) -> Result<(Matrix3<f64>, Matrix3<f64>), InteropError> {
    let inv = m
        .try_inverse()
        .ok_or_else(|| InteropError::Unrepresentable {
            format: "imucal",
            msg: format!("{what} is singular"),
        })?;
    let norms = Vector3::from_fn(|r, _| inv.row(r).norm());
    let r = Matrix3::from_fn(|i, j| inv[(i, j)] / norms[i]);
    Ok((Matrix3::from_diagonal(&norms), r))
}

/// imucal's calibration JSON of a bundle (it needs the accelerometer too: imucal applies
/// both; without one, the identity is written for it).
pub fn export_imucal(b: &Bundle) -> Result<String, InteropError> {
    let (kg, rg) = k_r(&b.gyro.p, "P")?;
    let am = match &b.accel {
        Some(a) => misalignment(a) * Matrix3::from_diagonal(&Vector3::from(a.scale())),
        None => Matrix3::identity(),
    };
    let ba = b.accel.as_ref().map_or([0.0; 3], |a| a.bias());
    let (ka, ra) = k_r(&am, "the accelerometer matrix T K")?;
    let g = b.gyro.g_vec();
    let kga: [[f64; 3]; 3] = core::array::from_fn(|r| core::array::from_fn(|c| g[3 * r + c] / G0));
    let doc = serde_json::json!({
        "acc_unit": "m/s^2",
        "gyr_unit": "rad/s",
        "from_acc_unit": "m/s^2",
        "from_gyr_unit": "rad/s",
        "comment": "exported by gyrocomp: a = inv(R_a) inv(K_a) (a_raw - b_a); \
                    w = inv(R_g) inv(K_g) (w_raw - K_ga a - b_g); gyrocomp's w = P (w_raw - b - G a/g0) \
                    with P = inv(K_g R_g), b = b_g, G = K_ga g0",
        "K_a": rows(&ka), "R_a": rows(&ra), "b_a": ba,
        "K_g": rows(&kg), "R_g": rows(&rg), "K_ga": kga,
        "b_g": [b.gyro.bias.x, b.gyro.bias.y, b.gyro.bias.z],
        "cal_type": "Ferraris",
        "_format_version": "2.0.0",
    });
    serde_json::to_string_pretty(&doc).map_err(|e| InteropError::Unrepresentable {
        format: "imucal",
        msg: e.to_string(),
    })
}

/// A bundle from imucal's calibration JSON (units rad/s or deg/s, m/s² or g), and
/// warnings: an accelerometer matrix with a rotation part (imucal's usual R_a) does not
/// fit gyrocomp's `T K` and is left out, with a warning, not an error.
pub fn import_imucal(text: &str, file: &str) -> Result<(Bundle, Vec<String>), InteropError> {
    let bad = |msg: String| InteropError::Format {
        file: file.into(),
        msg,
    };
    let doc: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| bad(format!("line {}, column {}: {e}", e.line(), e.column())))?;
    let mat = |k: &str| -> Result<Matrix3<f64>, InteropError> {
        let v: Vec<f64> = doc[k]
            .as_array()
            .map(|r| {
                r.iter()
                    .flat_map(|row| row.as_array().into_iter().flatten())
                    .filter_map(|x| x.as_f64())
                    .collect()
            })
            .unwrap_or_default();
        if v.len() != 9 || v.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!("`{k}` must be a 3x3 matrix of finite numbers")));
        }
        Ok(Matrix3::from_row_slice(&v))
    };
    let vec3 = |k: &str| -> Result<Vector3<f64>, InteropError> {
        let v: Vec<f64> = doc[k]
            .as_array()
            .map(|r| r.iter().filter_map(|x| x.as_f64()).collect())
            .unwrap_or_default();
        if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!("`{k}` must be 3 finite numbers")));
        }
        Ok(Vector3::new(v[0], v[1], v[2]))
    };
    let unit = |k: &str, default: &str| doc[k].as_str().unwrap_or(default).to_string();
    let gyro_si = |u: &str| match u {
        "rad/s" => Ok(1.0),
        "deg/s" => Ok(std::f64::consts::PI / 180.0),
        other => Err(bad(format!(
            "gyro unit `{other}`: gyrocomp reads rad/s or deg/s"
        ))),
    };
    let acc_si = |u: &str| match u {
        "m/s^2" => Ok(1.0),
        "g" => Ok(G0),
        other => Err(bad(format!(
            "accelerometer unit `{other}`: gyrocomp reads m/s^2 or g"
        ))),
    };
    let (gu_out, gu_in) = (
        gyro_si(&unit("gyr_unit", "deg/s"))?,
        gyro_si(&unit("from_gyr_unit", "deg/s"))?,
    );
    let (au_out, au_in) = (
        acc_si(&unit("acc_unit", "m/s^2"))?,
        acc_si(&unit("from_acc_unit", "m/s^2"))?,
    );
    // in SI: w_si = gu_out M (w_si/gu_in - K_ga a_si/au_out - b_g)
    let mg = (mat("K_g")? * mat("R_g")?)
        .try_inverse()
        .ok_or_else(|| bad("K_g R_g is singular".into()))?;
    let p = mg * (gu_out / gu_in);
    let bias = vec3("b_g")? * gu_in;
    let g = mat("K_ga")? * (gu_in / au_out * G0);
    let ma = (mat("K_a")? * mat("R_a")?)
        .try_inverse()
        .ok_or_else(|| bad("K_a R_a is singular".into()))?
        * (au_out / au_in);
    let ba = vec3("b_a")? * au_in;
    let identity = (ma - Matrix3::identity()).abs().max() < 1e-15 && ba.norm() == 0.0;
    let mut warnings = Vec::new();
    let accel = if identity {
        None
    } else {
        match accel_from_matrix(&ma, &ba, file) {
            Ok(a) => Some(a),
            Err(e) => {
                warnings.push(format!("{e}; the accelerometer part is not imported"));
                None
            }
        }
    };
    let gyro = ErrorModel {
        p,
        bias,
        g_sens: None,
    };
    let gyro = if g.iter().any(|v| *v != 0.0) {
        gyro.with_g(&core::array::from_fn(|k| g[(k / 3, k % 3)]))
    } else {
        gyro
    };
    Ok((Bundle { gyro, accel }, warnings))
}

/// Kalibr's `imu.yaml` from an Allan report (module docs); an error when some axis has
/// too few points to fit its noise (a log far too short).
pub fn export_kalibr(r: &NoiseReport, topic: &str) -> Result<String, InteropError> {
    if let Some(a) = r
        .axes
        .iter()
        .find(|a| a.white.is_none() || a.random_walk.is_none())
    {
        return Err(InteropError::Unrepresentable {
            format: "kalibr",
            msg: format!(
                "{}: {} has too few Allan points to fit its noise ({} samples): record a \
                 longer static log",
                r.log, a.axis, r.samples
            ),
        });
    }
    // back to SI: the report's white terms are per sqrt(h), random walks per sqrt(h)
    let deg = std::f64::consts::PI / 180.0;
    let worst = |range: std::ops::Range<usize>,
                 f: &dyn Fn(&crate::noise::AxisNoise) -> Option<(f64, bool)>| {
        r.axes[range]
            .iter()
            .filter_map(f)
            .fold((0.0f64, true), |(m, d), (v, det)| (m.max(v), d && det))
    };
    let (gn, gnd) = worst(0..3, &|a| {
        a.white.map(|t| (t.value * deg / 60.0, t.determined))
    });
    let (gw, gwd) = worst(0..3, &|a| {
        a.random_walk
            .map(|t| (t.value * deg / 3600.0 / 60.0, t.determined))
    });
    let (an, and) = worst(3..6, &|a| a.white.map(|t| (t.value / 60.0, t.determined)));
    let (aw, awd) = worst(3..6, &|a| {
        a.random_walk.map(|t| (t.value / 60.0, t.determined))
    });
    // a YAML of `inf` or `NaN` is no noise model: say which term, and why it may be
    let terms = [
        ("accelerometer_noise_density", an),
        ("accelerometer_random_walk", aw),
        ("gyroscope_noise_density", gn),
        ("gyroscope_random_walk", gw),
        ("update_rate", r.rate_hz),
    ];
    if let Some((name, v)) = terms.iter().find(|(_, v)| !v.is_finite()) {
        return Err(InteropError::Unrepresentable {
            format: "kalibr",
            msg: format!(
                "{}: {name} is {v}: the Allan fit of this log is not a number there (a \
                 channel that never changes, or time stamps without a rate); nothing written",
                r.log
            ),
        });
    }
    let note = |d: bool| {
        if d {
            ""
        } else {
            "  # an upper bound: the log does not determine it"
        }
    };
    Ok(format!(
        "# Kalibr IMU noise model, exported by gyrocomp from the Allan deviation of {log}\n\
         # ({samples} samples at {rate:.3} Hz): the largest of the three axes per term.\n\
         # No calibration matrices here: gyrocomp applies w = P (w_raw - b - G f) (params.json).\n\
         rostopic: {topic}\n\
         update_rate: {rate}\n\
         accelerometer_noise_density: {an:e}  # m/s^2/sqrt(Hz){n1}\n\
         accelerometer_random_walk: {aw:e}  # m/s^3/sqrt(Hz){n2}\n\
         gyroscope_noise_density: {gn:e}  # rad/s/sqrt(Hz){n3}\n\
         gyroscope_random_walk: {gw:e}  # rad/s^2/sqrt(Hz){n4}\n",
        log = r.log,
        samples = r.samples,
        rate = r.rate_hz,
        n1 = note(and),
        n2 = note(awd),
        n3 = note(gnd),
        n4 = note(gwd),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bundle() -> Bundle {
        let gyro = ErrorModel::from_q(&[
            1.031, 0.004, -0.012, -0.006, 0.968, 0.009, 0.011, -0.003, 1.005, 0.0021, -0.0013,
            0.0007,
        ])
        .with_g(&[1e-4, -2e-4, 3e-5, 0.0, 5e-5, -1e-4, 2e-4, 0.0, -3e-5]);
        let accel = AccelModel::new(
            [0.003, -0.002, 0.004],
            [1.01, 0.995, 1.02],
            [0.3, -0.5, 0.12],
        )
        .ok();
        Bundle { gyro, accel }
    }

    fn close(a: &Bundle, b: &Bundle, tol: f64) {
        let (qa, qb) = (a.gyro.to_q(), b.gyro.to_q());
        for k in 0..12 {
            assert!(
                (qa[k] - qb[k]).abs() <= tol * (1.0 + qa[k].abs()),
                "q[{k}]: {} vs {}",
                qa[k],
                qb[k]
            );
        }
        let (ga, gb) = (a.gyro.g_vec(), b.gyro.g_vec());
        for k in 0..9 {
            assert!((ga[k] - gb[k]).abs() <= tol, "G[{k}]");
        }
        match (&a.accel, &b.accel) {
            (Some(x), Some(y)) => {
                for (u, v) in x
                    .misalignment()
                    .iter()
                    .chain(&x.scale())
                    .chain(&x.bias())
                    .zip(y.misalignment().iter().chain(&y.scale()).chain(&y.bias()))
                {
                    assert!((u - v).abs() <= tol * (1.0 + u.abs()), "accel {u} vs {v}");
                }
            }
            (None, None) => {}
            _ => panic!("accel present in one only"),
        }
    }

    #[test]
    fn imucal_round_trip_is_exact() {
        let b = bundle();
        let text = export_imucal(&b).unwrap();
        let (back, w) = import_imucal(&text, "x.json").unwrap();
        assert!(w.is_empty());
        close(&b, &back, 1e-12);
    }

    #[test]
    fn imu_tk_round_trip_is_exact_without_g() {
        let mut b = bundle();
        let (g, a, w) = export_imu_tk(&b).unwrap();
        assert_eq!(w.len(), 1, "G is dropped with a warning");
        let back = import_imu_tk((&g, "g.calib"), a.as_deref().map(|t| (t, "a.calib"))).unwrap();
        b.gyro.g_sens = None;
        close(&b, &back, 1e-12);
    }

    #[test]
    fn bad_files_say_what_and_where() {
        let e = import_imu_tk(("1 2 3\nx 5\n", "g.calib"), None).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = import_imu_tk(("1 2 3\n", "g.calib"), None).unwrap_err();
        assert!(e.to_string().contains("21 numbers"), "{e}");
        let e = import_imucal("{\"K_g\": 1}", "c.json").unwrap_err();
        assert!(e.to_string().contains("K_g"), "{e}");
        // a rotated accelerometer matrix cannot be held by T K
        let mut doc: serde_json::Value =
            serde_json::from_str(&export_imucal(&bundle()).unwrap()).unwrap();
        doc["R_a"] = serde_json::json!([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        let (b, w) = import_imucal(&doc.to_string(), "c.json").unwrap();
        assert!(
            b.accel.is_none() && w[0].contains("lower-triangular"),
            "{w:?}"
        );
    }
}

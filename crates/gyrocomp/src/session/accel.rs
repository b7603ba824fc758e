//! Accelerometer calibration from static poses (Tedaldi et al. 2014, imu_tk, imucal).
//!
//! **Model** (9 parameters): `a_cal = T K (a_raw - b)` with
//!
//! ```text
//!     | 1    0    0 |        K = diag(kx, ky, kz)   (scales, 1 = perfect)
//! T = | t10  1    0 |        b = (bx, by, bz)       (biases, m/s²)
//!     | t20  t21  1 |
//! ```
//!
//! `T` is unit lower triangular: the frame gauge puts body x along the accelerometer's x
//! axis and body y in the accelerometer's x-y plane, so the three entries are the
//! (small-angle) misalignments, rad, of the sensor's y axis to body y in the x-y plane
//! (`t10`) and of its z axis to body z (`t20`, `t21`). Smaller models fix `T = I` (6:
//! bias + scale) or also `K = I` (3: bias only).
//!
//! **Norm fit** ([`fit_accel`]): at rest `|a_cal| = g`, so LM minimises
//! `Σ_i ((|a_cal(m_i)| - g) / w_i)²` over the pose means `m_i`, with `w_i` the standard
//! error of the pose's mean norm, `w_i² = Σ_c (m_ic/|m_i|)² s_ic² / N_i` (`s_ic` the
//! pose's sample std on axis `c`, `N_i` its samples; floored at 1e-6 m/s²) for
//! [`Weighting::StdErrorOfMean`], or `w_i = 1` for [`Weighting::Unweighted`].
//!
//! **Known-direction fit** ([`fit_accel_known`]): when each pose's up direction `u_i` is
//! known in the body frame (imucal's `x_p` ... `z_a`), the vector residuals
//! `(a_cal(m_i) - g u_i)_c / w_ic` join the norm residuals, with
//! `w_ic² = s_ic²/N_i + (g δ)²` where `δ` is `direction_tolerance_deg` (default 1 deg:
//! poses placed by hand on a table are tilted by about that). The directions remove
//! the norm fit's sign and pairing ambiguities and make six poses (±x, ±y, ±z) enough for
//! bias and scale (each opposite pair gives `b_c = (m_c⁺ + m_c⁻)/2` and
//! `k_c = 2g / (m_c⁺ - m_c⁻)` to first order); the off-axis components reach the
//! misalignments only to the extent `δ` allows: with `δ = 0` (a precision cube) six poses
//! determine all 9 parameters, with hand-placed poses the tilt hides them and the fit
//! says so.
//!
//! **Uncertainty.** LM runs in coordinates scaled by the plausible prior ranges
//! ([`PriorRange`]: bias 1 m/s², scale 0.1, misalignment 0.05 rad). The covariance is
//! `σ² (JᵀJ)⁻¹` with `J` the Jacobian of the weighted residuals and
//! `σ² = max(χ²/dof, p̄)` when `dof > 0`, else `p̄`, where `p̄` is the mean predicted
//! variance of a weighted residual from the poses' noise (1 when weighted): never below
//! the noise-floor prediction. A parameter is determined when its standard error is at
//! most `determined_fraction` (0.1) of its prior range. Otherwise, or with too few poses
//! (a norm fit needs as many poses as parameters), the fit falls back 9 → 6 → 3
//! parameters and says in `warnings` which parameters were not determined and why.

use super::error::{check_opt, SessionError};
use super::statics::StaticInterval;
use crate::imu::{ImuLog, G0};
use crate::optim::lm::{levenberg_marquardt, LeastSquares, LmOptions, Regularisation};
use nalgebra::{DMatrix, SymmetricEigen};

/// The model's form, as written in its JSON.
pub const FORM: &str = "a_cal = T K (a_raw - b)";

/// WGS84 normal gravity on the ellipsoid (Somigliana): `g(φ) = g_e (1 + k sin²φ) /
/// √(1 - e² sin²φ)`, m/s², for a geodetic latitude in deg within [-90, 90].
pub fn normal_gravity(latitude_deg: f64) -> Result<f64, SessionError> {
    check_opt(
        latitude_deg.is_finite() && latitude_deg.abs() <= 90.0,
        "latitude_deg",
        latitude_deg,
        "a latitude in deg within [-90, 90]",
    )?;
    const GE: f64 = 9.780_325_335_9;
    const K: f64 = 0.001_931_852_652_41;
    const E2: f64 = 0.006_694_379_990_13;
    let s2 = latitude_deg.to_radians().sin().powi(2);
    Ok(GE * (1.0 + K * s2) / (1.0 - E2 * s2).sqrt())
}

/// The scales an accelerometer calibration may hold (a MEMS part is within a few per
/// cent of 1; half or twice is a unit or a range mistake, not a calibration).
pub const PLAUSIBLE_ACCEL_SCALE: std::ops::RangeInclusive<f64> = 0.5..=2.0;
/// Largest |misalignment| of an accelerometer calibration, rad (about 11 deg; a mounted
/// part is within a few tenths of a degree).
pub const MAX_ACCEL_MISALIGNMENT_RAD: f64 = 0.2;
/// Largest |bias| of an accelerometer calibration, m/s² (2 g; hobby parts are within
/// 0.5).
pub const MAX_ACCEL_BIAS_M_S2: f64 = 2.0 * G0;

/// A 9-parameter accelerometer calibration `a_cal = T K (a_raw - b)` (module docs);
/// invariant: every entry finite and within the plausible ranges ([`PLAUSIBLE_ACCEL_SCALE`],
/// [`MAX_ACCEL_MISALIGNMENT_RAD`], [`MAX_ACCEL_BIAS_M_S2`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(into = "AccelModelJson", try_from = "AccelModelJson")]
pub struct AccelModel {
    mis: [f64; 3],
    scale: [f64; 3],
    bias: [f64; 3],
}

/// The JSON form of [`AccelModel`].
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct AccelModelJson {
    form: String,
    #[serde(rename = "T")]
    t: [[f64; 3]; 3],
    #[serde(rename = "K")]
    k: [[f64; 3]; 3],
    bias_m_s2: [f64; 3],
}

impl From<AccelModel> for AccelModelJson {
    fn from(m: AccelModel) -> Self {
        AccelModelJson {
            form: FORM.into(),
            t: m.t_matrix(),
            k: m.k_matrix(),
            bias_m_s2: m.bias,
        }
    }
}

impl TryFrom<AccelModelJson> for AccelModel {
    type Error = SessionError;
    fn try_from(j: AccelModelJson) -> Result<Self, SessionError> {
        check_opt(
            j.form == FORM,
            "AccelModel::form",
            &j.form,
            &format!("\"{FORM}\""),
        )?;
        let t = j.t;
        check_opt(
            t[0] == [1.0, 0.0, 0.0] && t[1][1] == 1.0 && t[1][2] == 0.0 && t[2][2] == 1.0,
            "AccelModel::T",
            format!("{t:?}"),
            "a unit lower-triangular matrix [[1,0,0],[t10,1,0],[t20,t21,1]]",
        )?;
        let k = j.k;
        let diag = (0..3).all(|r| (0..3).all(|c| r == c || k[r][c] == 0.0));
        check_opt(
            diag,
            "AccelModel::K",
            format!("{k:?}"),
            "a diagonal matrix of scales",
        )?;
        AccelModel::new(
            [t[1][0], t[2][0], t[2][1]],
            [k[0][0], k[1][1], k[2][2]],
            j.bias_m_s2,
        )
    }
}

impl AccelModel {
    /// The identity model (`T = K = I`, `b = 0`).
    pub fn nominal() -> Self {
        AccelModel {
            mis: [0.0; 3],
            scale: [1.0; 3],
            bias: [0.0; 3],
        }
    }

    /// A model from misalignments `[t10, t20, t21]` (rad), scales `[kx, ky, kz]` (> 0) and
    /// biases (m/s²); all finite.
    pub fn new(
        misalignment: [f64; 3],
        scale: [f64; 3],
        bias_m_s2: [f64; 3],
    ) -> Result<Self, SessionError> {
        let all = misalignment.iter().chain(&scale).chain(&bias_m_s2);
        check_opt(
            all.clone().all(|v| v.is_finite()),
            "AccelModel",
            format!("T {misalignment:?}, K {scale:?}, b {bias_m_s2:?}"),
            "finite parameters",
        )?;
        check_opt(
            scale.iter().all(|k| PLAUSIBLE_ACCEL_SCALE.contains(k)),
            "AccelModel::K",
            format!("{scale:?}"),
            &format!(
                "scales within [{}, {}] (an accelerometer's; a reading in other units needs \
                 its unit declared)",
                PLAUSIBLE_ACCEL_SCALE.start(),
                PLAUSIBLE_ACCEL_SCALE.end()
            ),
        )?;
        check_opt(
            misalignment
                .iter()
                .all(|t| t.abs() <= MAX_ACCEL_MISALIGNMENT_RAD),
            "AccelModel::T",
            format!("{misalignment:?}"),
            &format!("misalignments within ±{MAX_ACCEL_MISALIGNMENT_RAD} rad"),
        )?;
        check_opt(
            bias_m_s2.iter().all(|b| b.abs() <= MAX_ACCEL_BIAS_M_S2),
            "AccelModel::b",
            format!("{bias_m_s2:?}"),
            &format!("biases within ±{MAX_ACCEL_BIAS_M_S2} m/s^2"),
        )?;
        Ok(AccelModel {
            mis: misalignment,
            scale,
            bias: bias_m_s2,
        })
    }

    /// Misalignments `[t10, t20, t21]`, rad.
    pub fn misalignment(&self) -> [f64; 3] {
        self.mis
    }

    /// Scales `[kx, ky, kz]` (1 = perfect).
    pub fn scale(&self) -> [f64; 3] {
        self.scale
    }

    /// Biases, m/s².
    pub fn bias(&self) -> [f64; 3] {
        self.bias
    }

    /// `T` as rows.
    pub fn t_matrix(&self) -> [[f64; 3]; 3] {
        let [a, b, c] = self.mis;
        [[1.0, 0.0, 0.0], [a, 1.0, 0.0], [b, c, 1.0]]
    }

    /// `K` as rows (diagonal).
    pub fn k_matrix(&self) -> [[f64; 3]; 3] {
        let k = self.scale;
        [[k[0], 0.0, 0.0], [0.0, k[1], 0.0], [0.0, 0.0, k[2]]]
    }

    /// The calibrated specific force `T K (a_raw - b)`, m/s².
    pub fn apply(&self, a_raw: [f64; 3]) -> [f64; 3] {
        let v = [0, 1, 2].map(|c| self.scale[c] * (a_raw[c] - self.bias[c]));
        let [t10, t20, t21] = self.mis;
        [v[0], t10 * v[0] + v[1], t20 * v[0] + t21 * v[1] + v[2]]
    }

    /// The raw reading `(T K)⁻¹ a_cal + b` that calibrates to `a_cal`, m/s².
    pub fn invert(&self, a_cal: [f64; 3]) -> [f64; 3] {
        let [t10, t20, t21] = self.mis;
        let v0 = a_cal[0];
        let v1 = a_cal[1] - t10 * v0;
        let v2 = a_cal[2] - t20 * v0 - t21 * v1;
        let v = [v0, v1, v2];
        [0, 1, 2].map(|c| v[c] / self.scale[c] + self.bias[c])
    }

    /// A copy of `log` with every accelerometer sample calibrated.
    pub fn apply_log(&self, log: &ImuLog) -> ImuLog {
        let mut out = log.clone();
        self.apply_in_place(&mut out);
        out
    }

    /// Calibrate every accelerometer sample of `log` in place (no copy of the log).
    pub fn apply_in_place(&self, log: &mut ImuLog) {
        log.accel.iter_mut().for_each(|a| *a = self.apply(*a));
    }

    fn from_params(x: &[f64; 9]) -> Self {
        AccelModel {
            bias: [x[0], x[1], x[2]],
            scale: [x[3], x[4], x[5]],
            mis: [x[6], x[7], x[8]],
        }
    }
}

/// One static pose for the fit: its mean raw reading and noise.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Pose {
    /// A name for messages (section name, or `static@t`).
    pub label: String,
    /// Mean raw specific force, m/s².
    pub mean_accel: [f64; 3],
    /// Sample std per axis, m/s² (>= 0).
    pub accel_std: [f64; 3],
    /// Samples averaged (>= 1): for a detected interval, the effective number of
    /// independent ones (its batch-means standard error's, at most its samples).
    pub samples: usize,
    /// Known up direction in body axes (unit vector; the accelerometer reads +g along it).
    pub up: Option<[f64; 3]>,
}

impl Pose {
    /// A pose from a static interval, with an optional known up direction.
    pub fn from_interval(iv: &StaticInterval, up: Option<[f64; 3]>) -> Self {
        Pose {
            label: format!("static {:.2}-{:.2} s", iv.t_start, iv.t_end),
            mean_accel: iv.mean_accel,
            accel_std: iv.accel_std,
            samples: effective_samples(iv),
            up,
        }
    }
}

/// The independent samples interval `iv`'s mean is worth: `Σ std² / Σ se²` over the
/// axes with the batch-means standard errors (tremor and sway make neighbours agree),
/// between 1 and its samples.
fn effective_samples(iv: &StaticInterval) -> usize {
    let var: f64 = iv.accel_std.iter().map(|s| s * s).sum();
    let se2: f64 = iv.accel_se.iter().map(|s| s * s).sum();
    if !(se2 > 0.0 && var > 0.0) {
        return iv.samples;
    }
    ((var / se2).round() as usize).clamp(1, iv.samples)
}

/// How the norm residuals are weighted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// By each pose's standard error of its mean (norm or axis).
    #[default]
    StdErrorOfMean,
    /// All poses alike.
    Unweighted,
}

/// Plausible prior ranges of the parameters (the physical scale of "determined").
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PriorRange {
    /// Bias, m/s² (> 0). Default 1.
    pub bias_m_s2: f64,
    /// Scale deviation from 1 (> 0). Default 0.1 (10 %).
    pub scale: f64,
    /// Misalignment, rad (> 0). Default 0.05.
    pub misalignment_rad: f64,
}

impl Default for PriorRange {
    fn default() -> Self {
        PriorRange {
            bias_m_s2: 1.0,
            scale: 0.1,
            misalignment_rad: 0.05,
        }
    }
}

/// Options of [`fit_accel`] and [`fit_accel_known`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct AccelFitOptions {
    /// Local gravity, m/s² (finite, 9.7 to 9.9). Default 9.80665; see [`normal_gravity`].
    pub gravity_m_s2: f64,
    /// Residual weighting. Default by the poses' standard errors.
    pub weighting: Weighting,
    /// Prior ranges of the parameters.
    pub prior_range: PriorRange,
    /// A parameter is determined when its standard error is at most this fraction of its
    /// prior range (0 < f <= 1). Default 0.1.
    pub determined_fraction: f64,
    /// Known-direction fit: how far a pose's true up direction may be from its nominal
    /// one (hand-placed on a table), deg (finite, >= 0; 0 for a precision cube).
    /// Default 1 deg.
    pub direction_tolerance_deg: f64,
    /// Most LM iterations (>= 1). Default 100.
    pub max_iters: usize,
}

impl Default for AccelFitOptions {
    fn default() -> Self {
        AccelFitOptions {
            gravity_m_s2: G0,
            weighting: Weighting::StdErrorOfMean,
            prior_range: PriorRange::default(),
            determined_fraction: 0.1,
            direction_tolerance_deg: 1.0,
            max_iters: 100,
        }
    }
}

impl AccelFitOptions {
    /// Check every option is in its documented range.
    pub fn check(&self) -> Result<(), SessionError> {
        let g = self.gravity_m_s2;
        check_opt(
            g.is_finite() && (9.7..=9.9).contains(&g),
            "AccelFitOptions::gravity_m_s2",
            g,
            "local gravity within 9.7 to 9.9 m/s^2",
        )?;
        let pr = &self.prior_range;
        for (name, v) in [
            ("AccelFitOptions::prior_range.bias_m_s2", pr.bias_m_s2),
            ("AccelFitOptions::prior_range.scale", pr.scale),
            (
                "AccelFitOptions::prior_range.misalignment_rad",
                pr.misalignment_rad,
            ),
        ] {
            check_opt(v.is_finite() && v > 0.0, name, v, "a finite range > 0")?;
        }
        let f = self.determined_fraction;
        check_opt(
            f.is_finite() && f > 0.0 && f <= 1.0,
            "AccelFitOptions::determined_fraction",
            f,
            "a fraction in (0, 1]",
        )?;
        let d = self.direction_tolerance_deg;
        check_opt(
            d.is_finite() && (0.0..=45.0).contains(&d),
            "AccelFitOptions::direction_tolerance_deg",
            d,
            "an angle in [0, 45] deg",
        )?;
        check_opt(
            self.max_iters >= 1,
            "AccelFitOptions::max_iters",
            self.max_iters,
            "at least 1",
        )
    }
}

/// Standard errors of the fitted parameters; `None` for a parameter the model fixed.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AccelStdErrors {
    /// Of the biases, m/s².
    pub bias_m_s2: [Option<f64>; 3],
    /// Of the scales.
    pub scale: [Option<f64>; 3],
    /// Of the misalignments `[t10, t20, t21]`, rad.
    pub misalignment_rad: [Option<f64>; 3],
}

/// RMS and largest magnitude of a residual over the poses, m/s².
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ResidualStats {
    /// Root mean square, m/s².
    pub rms_m_s2: f64,
    /// Largest |residual|, m/s².
    pub max_m_s2: f64,
}

impl ResidualStats {
    fn of(r: impl Iterator<Item = f64>) -> Self {
        let (mut n, mut ss, mut mx) = (0usize, 0.0, 0.0f64);
        for v in r {
            n += 1;
            ss += v * v;
            mx = mx.max(v.abs());
        }
        ResidualStats {
            rms_m_s2: (ss / n.max(1) as f64).sqrt(),
            max_m_s2: mx,
        }
    }
}

/// The outcome of an accelerometer fit.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct AccelFit {
    /// The fitted model (fixed parameters at nominal).
    pub model: AccelModel,
    /// Standard errors per parameter (`None` where fixed).
    pub std_errors: AccelStdErrors,
    /// Parameters fitted: 9, 6 or 3.
    pub parameters: usize,
    /// True for the known-direction (vector) fit.
    pub uses_directions: bool,
    /// `|m_i| - g` over the poses before calibration.
    pub norm_before: ResidualStats,
    /// `|a_cal(m_i)| - g` over the poses after.
    pub norm_after: ResidualStats,
    /// `|a_cal(m_i) - g u_i|` after (known-direction fit only).
    pub vector_after: Option<ResidualStats>,
    /// The σ of the covariance `σ² (JᵀJ)⁻¹` (weighted-residual units).
    pub sigma: f64,
    /// Poses used.
    pub poses: usize,
    /// LM iterations of the accepted model.
    pub iterations: usize,
    /// One-line warnings: fallbacks and what is not determined.
    pub warnings: Vec<String>,
}

const NAMES: [&str; 9] = [
    "bias x",
    "bias y",
    "bias z",
    "scale x",
    "scale y",
    "scale z",
    "misalignment t10",
    "misalignment t20",
    "misalignment t21",
];
const UNITS: [&str; 3] = [" m/s^2", "", " rad"];
/// Noise floor of a standard error of a mean, m/s².
const MIN_SE: f64 = 1e-6;

/// The LM problem in coordinates `x̃_j = (x_j - nominal_j) / L_j` (L = prior ranges).
struct Fit<'a> {
    poses: &'a [Pose],
    g: f64,
    p: usize,
    vector: bool,
    /// Weights per residual, m/s².
    w: Vec<f64>,
    range: [f64; 9],
}

impl Fit<'_> {
    fn full(&self, x: &[f64]) -> [f64; 9] {
        let mut f = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
        for j in 0..self.p {
            f[j] += x[j] * self.range[j];
        }
        f
    }

    /// Residuals (weighted) and, if asked, the Jacobian in the scaled coordinates.
    fn eval(&self, x: &[f64], jac: bool) -> (Vec<f64>, DMatrix<f64>) {
        let f = self.full(x);
        let m = AccelModel::from_params(&f);
        let t = m.t_matrix();
        let per = if self.vector { 4 } else { 1 };
        let rows = per * self.poses.len();
        let mut r = Vec::with_capacity(rows);
        let pj = if jac { self.p } else { 0 };
        let mut j = DMatrix::zeros(if jac { rows } else { 0 }, self.p);
        for (i, pose) in self.poses.iter().enumerate() {
            let u = [0, 1, 2].map(|c| pose.mean_accel[c] - f[c]);
            let v = [0, 1, 2].map(|c| f[c + 3] * u[c]);
            let a = m.apply(pose.mean_accel);
            // d a / d params: rows a_0..a_2, columns the 9 parameters
            let mut da = [[0.0; 9]; 3];
            for row in 0..3 {
                for c in 0..3 {
                    da[row][c] = -t[row][c] * f[c + 3];
                    da[row][c + 3] = t[row][c] * u[c];
                }
            }
            da[1][6] = v[0];
            da[2][7] = v[0];
            da[2][8] = v[1];
            let base = per * i;
            let na = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            r.push((na - self.g) / self.w[base]);
            let n = if na > 0.0 {
                a.map(|c| c / na)
            } else {
                [0.0; 3]
            };
            for c in 0..pj {
                let d: f64 = (0..3).map(|row| n[row] * da[row][c]).sum();
                j[(base, c)] = d * self.range[c] / self.w[base];
            }
            if self.vector {
                let up = pose.up.unwrap_or([0.0; 3]);
                for row in 0..3 {
                    let k = base + 1 + row;
                    r.push((a[row] - self.g * up[row]) / self.w[k]);
                    for c in 0..pj {
                        j[(k, c)] = da[row][c] * self.range[c] / self.w[k];
                    }
                }
            }
        }
        (r, j)
    }
}

impl LeastSquares for Fit<'_> {
    fn n_params(&self) -> usize {
        self.p
    }
    fn residuals(&self, x: &[f64]) -> Vec<f64> {
        self.eval(x, false).0
    }
    fn residuals_jacobian(&self, x: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
        self.eval(x, true)
    }
}

/// Standard errors in the scaled coordinates, `σ √diag((JᵀJ)⁻¹)`; infinite along
/// directions the data do not see.
fn scaled_std_errors(j: &DMatrix<f64>, sigma: f64) -> Vec<f64> {
    let p = j.ncols();
    let eig = SymmetricEigen::new(j.transpose() * j);
    let lmax = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    (0..p)
        .map(|r| {
            let mut var = 0.0;
            for k in 0..p {
                let (l, v) = (eig.eigenvalues[k], eig.eigenvectors[(r, k)]);
                if l > 1e-12 * lmax && l > 0.0 {
                    var += v * v / l;
                } else if v.abs() > 1e-6 {
                    return f64::INFINITY;
                }
            }
            sigma * var.sqrt()
        })
        .collect()
}

fn check_poses(poses: &[Pose], vector: bool) -> Result<(), SessionError> {
    for p in poses {
        // beyond 1000 g no accelerometer reads: keeps the fit's arithmetic finite
        let finite = p
            .mean_accel
            .iter()
            .chain(&p.accel_std)
            .all(|v| v.is_finite() && v.abs() < 1e4);
        check_opt(
            finite && p.samples >= 1 && p.accel_std.iter().all(|&s| s >= 0.0),
            &format!("pose `{}`", p.label),
            format!(
                "mean {:?}, std {:?}, {} samples",
                p.mean_accel, p.accel_std, p.samples
            ),
            "finite means and stds within 1e4 m/s^2, stds >= 0 and at least 1 sample",
        )?;
        if vector {
            let ok = p.up.is_some_and(|u| {
                let n = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                u.iter().all(|v| v.is_finite()) && (n - 1.0).abs() < 1e-6
            });
            check_opt(
                ok,
                &format!("pose `{}`: up direction", p.label),
                format!("{:?}", p.up),
                "a known unit vector for a known-direction fit",
            )?;
        }
    }
    Ok(())
}

/// Fit the accelerometer from static poses by `|a_cal| = g` (module docs), falling back
/// 9 → 6 → 3 parameters when the poses do not determine the larger model.
pub fn fit_accel(poses: &[Pose], opts: &AccelFitOptions) -> Result<AccelFit, SessionError> {
    fit(poses, opts, false)
}

/// Fit the accelerometer from static poses with known up directions by
/// `a_cal = g u` (module docs); every pose needs `up`.
pub fn fit_accel_known(poses: &[Pose], opts: &AccelFitOptions) -> Result<AccelFit, SessionError> {
    fit(poses, opts, true)
}

fn fit(poses: &[Pose], opts: &AccelFitOptions, vector: bool) -> Result<AccelFit, SessionError> {
    opts.check()?;
    check_poses(poses, vector)?;
    let n = poses.len();
    let per = if vector { 4 } else { 1 };
    let sizes: Vec<usize> = [9, 6, 3].into_iter().filter(|&p| per * n >= p).collect();
    let what = if vector {
        "a known-direction fit of the 3 biases"
    } else {
        "a norm fit of the 3 biases"
    };
    if sizes.is_empty() {
        return Err(SessionError::TooFewPoses {
            found: n,
            needed: if vector { 1 } else { 3 },
            what: what.into(),
        });
    }
    let mut warnings = Vec::new();
    if sizes[0] < 9 {
        warnings.push(format!(
            "only {n} poses ({} residuals): at least 9 residuals are needed for the \
             misalignments and 6 for the scales; fitting {} parameters ({})",
            per * n,
            sizes[0],
            if sizes[0] == 6 {
                "bias and scale"
            } else {
                "bias only"
            }
        ));
    }
    let mut last = String::new();
    for (idx, &p) in sizes.iter().enumerate() {
        match fit_size(poses, opts, vector, p)? {
            Ok(mut f) => {
                warnings.append(&mut f.warnings);
                f.warnings = warnings;
                return Ok(f);
            }
            Err(reason) => {
                let next = sizes.get(idx + 1).map_or("none left".to_string(), |q| {
                    format!("falling back to {q} parameters")
                });
                warnings.push(format!("{p}-parameter model: {reason}; {next}"));
                last = reason;
            }
        }
    }
    Err(SessionError::AccelNotDetermined { poses: n, reason: format!("{last} (even with 3 parameters); the poses must point in at least 3 independent directions") })
}

/// The predicted standard error of each residual, m/s² (module docs): the norm's, and
/// with `vector` each axis' with the direction tolerance `tilt` (m/s²) added.
fn residual_std_errors(poses: &[Pose], vector: bool, tilt: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(poses.len() * if vector { 4 } else { 1 });
    for q in poses {
        let sn = (q.samples as f64).sqrt();
        let na = q
            .mean_accel
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
            .max(1e-12);
        let norm2: f64 = (0..3)
            .map(|c| (q.mean_accel[c] / na * q.accel_std[c]).powi(2))
            .sum();
        out.push((norm2.sqrt() / sn).max(MIN_SE));
        if vector {
            out.extend((0..3).map(|c| (q.accel_std[c] / sn).max(MIN_SE).hypot(tilt)));
        }
    }
    out
}

/// Fit a model of `p` parameters: `Ok(Err(reason))` when some parameter is not determined.
fn fit_size(
    poses: &[Pose],
    opts: &AccelFitOptions,
    vector: bool,
    p: usize,
) -> Result<Result<AccelFit, String>, SessionError> {
    let g = opts.gravity_m_s2;
    let (problem, se) = fit_problem(poses, opts, vector, p);
    let res = levenberg_marquardt(&problem, &vec![0.0; p], &lm_options(opts));
    let (r, j) = problem.residuals_jacobian(&res.x);
    let sigma = fit_sigma(&se, &problem.w, &r, p);
    let ses = scaled_std_errors(&j, sigma);
    let range = problem.range;
    if let Some(reason) = undetermined(&ses, &range, p, opts) {
        return Ok(Err(reason));
    }
    let full = problem.full(&res.x);
    // a fit out of any accelerometer's range is not a calibration (the poses are not
    // what the model assumes): fewer parameters are tried instead
    let model = match AccelModel::new(
        [full[6], full[7], full[8]],
        [full[3], full[4], full[5]],
        [full[0], full[1], full[2]],
    ) {
        Ok(m) => m,
        Err(e) => return Ok(Err(format!("implausible fit ({e})"))),
    };
    let se_of = |k: usize| if k < p { Some(ses[k] * range[k]) } else { None };
    let mut warnings = Vec::new();
    if !res.converged {
        warnings.push(format!(
            "accelerometer fit: LM stopped at its limit of {} iterations",
            opts.max_iters
        ));
    }
    let (norm_before, norm_after, vector_after) = pose_residuals(poses, &model, g, vector);
    Ok(Ok(AccelFit {
        std_errors: AccelStdErrors {
            bias_m_s2: [0, 1, 2].map(se_of),
            scale: [3, 4, 5].map(se_of),
            misalignment_rad: [6, 7, 8].map(se_of),
        },
        parameters: p,
        uses_directions: vector,
        norm_before,
        norm_after,
        vector_after,
        model,
        sigma,
        poses: poses.len(),
        iterations: res.iterations,
        warnings,
    }))
}

/// The least-squares problem of a `p`-parameter fit and each residual's predicted
/// standard error, m/s².
fn fit_problem<'a>(
    poses: &'a [Pose],
    opts: &AccelFitOptions,
    vector: bool,
    p: usize,
) -> (Fit<'a>, Vec<f64>) {
    let pr = &opts.prior_range;
    let range = [
        pr.bias_m_s2,
        pr.bias_m_s2,
        pr.bias_m_s2,
        pr.scale,
        pr.scale,
        pr.scale,
        pr.misalignment_rad,
        pr.misalignment_rad,
        pr.misalignment_rad,
    ];
    let g = opts.gravity_m_s2;
    let se = residual_std_errors(poses, vector, g * opts.direction_tolerance_deg.to_radians());
    let w: Vec<f64> = match opts.weighting {
        Weighting::StdErrorOfMean => se.clone(),
        Weighting::Unweighted => vec![1.0; se.len()],
    };
    let problem = Fit {
        poses,
        g,
        p,
        vector,
        w,
        range,
    };
    (problem, se)
}

/// The LM options of the accelerometer fit.
fn lm_options(opts: &AccelFitOptions) -> LmOptions {
    LmOptions {
        max_iters: opts.max_iters,
        regularisation: Regularisation::Subspace {
            rel_threshold: 1e-6,
            se_limit: None,
        },
        ..Default::default()
    }
}

/// The residuals' scale: the RMS of `r` over its degrees of freedom, at least the
/// predicted one from the standard errors `se` and weights `w`.
fn fit_sigma(se: &[f64], w: &[f64], r: &[f64], p: usize) -> f64 {
    let dof = r.len().saturating_sub(p);
    let predicted = se.iter().zip(w).map(|(s, w)| (s / w).powi(2)).sum::<f64>() / se.len() as f64;
    let chi2: f64 = r.iter().map(|v| v * v).sum();
    if dof > 0 {
        (chi2 / dof as f64).max(predicted)
    } else {
        predicted
    }
    .sqrt()
}

/// The reason when some of the `p` parameters' scaled standard errors `ses` exceed the
/// determined fraction, else `None`.
fn undetermined(ses: &[f64], range: &[f64; 9], p: usize, opts: &AccelFitOptions) -> Option<String> {
    let bad: Vec<String> = (0..p)
        .filter(|&k| ses[k].is_nan() || ses[k] > opts.determined_fraction)
        .map(|k| {
            format!(
                "{} (standard error {:.3e}{u} > limit {:.3e}{u})",
                NAMES[k],
                ses[k] * range[k],
                opts.determined_fraction * range[k],
                u = UNITS[k / 3]
            )
        })
        .collect();
    if bad.is_empty() {
        None
    } else {
        Some(format!("not determined: {}", bad.join(", ")))
    }
}

/// The poses' norm residuals before and after `model`, and with `vector` their vector
/// residuals against `g u` after it.
fn pose_residuals(
    poses: &[Pose],
    model: &AccelModel,
    g: f64,
    vector: bool,
) -> (ResidualStats, ResidualStats, Option<ResidualStats>) {
    let norm = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    (
        ResidualStats::of(poses.iter().map(|q| norm(q.mean_accel) - g)),
        ResidualStats::of(poses.iter().map(|q| norm(model.apply(q.mean_accel)) - g)),
        vector.then(|| {
            ResidualStats::of(poses.iter().map(|q| {
                let (a, u) = (model.apply(q.mean_accel), q.up.unwrap_or([0.0; 3]));
                norm([a[0] - g * u[0], a[1] - g * u[1], a[2] - g * u[2]])
            }))
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::synth::Rng;

    fn truth() -> AccelModel {
        AccelModel::new([0.01, -0.02, 0.015], [1.02, 0.97, 1.01], [0.3, -0.5, 0.2]).unwrap()
    }

    const NOISE: f64 = 0.015;
    const SAMPLES: usize = 300;

    /// A pose whose true up direction is `u`: raw mean = truth⁻¹(g u) + the noise of a mean.
    fn pose(m: &AccelModel, u: [f64; 3], rng: &mut Rng, noise: f64) -> Pose {
        let raw = m.invert(u.map(|c| G0 * c));
        let se = noise / (SAMPLES as f64).sqrt();
        Pose {
            label: "p".into(),
            mean_accel: raw.map(|c| c + se * rng.normal()),
            accel_std: [noise; 3],
            samples: SAMPLES,
            up: Some(u),
        }
    }

    fn random_poses(n: usize, seed: u64) -> Vec<Pose> {
        let mut rng = Rng::new(seed);
        (0..n)
            .map(|_| {
                let u = rng.unit_vector();
                pose(&truth(), [u[0], u[1], u[2]], &mut rng, NOISE)
            })
            .collect()
    }

    fn params(m: &AccelModel) -> [f64; 9] {
        let (b, k, t) = (m.bias(), m.scale(), m.misalignment());
        [b[0], b[1], b[2], k[0], k[1], k[2], t[0], t[1], t[2]]
    }

    fn ses(f: &AccelFit) -> [Option<f64>; 9] {
        let s = &f.std_errors;
        let (b, k, t) = (s.bias_m_s2, s.scale, s.misalignment_rad);
        [b[0], b[1], b[2], k[0], k[1], k[2], t[0], t[1], t[2]]
    }

    #[test]
    fn model_apply_invert_and_json() {
        let m = truth();
        let a = [1.0, -9.0, 3.0];
        let back = m.apply(m.invert(a));
        assert!((0..3).all(|c| (back[c] - a[c]).abs() < 1e-12));
        assert_eq!(AccelModel::nominal().apply(a), a);
        let v: serde_json::Value = serde_json::to_value(&m).unwrap();
        assert_eq!(v["form"], FORM);
        assert_eq!(v["T"][1][0], 0.01);
        assert_eq!(v["T"][0][1], 0.0);
        assert_eq!(v["K"][1][1], 0.97);
        assert_eq!(v["bias_m_s2"][1], -0.5);
        let back: AccelModel = serde_json::from_value(v.clone()).unwrap();
        assert_eq!(back, m);
        let mut bad = v.clone();
        bad["T"][0][1] = 0.1.into();
        let e = serde_json::from_value::<AccelModel>(bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("unit lower-triangular"), "{e}");
        let mut bad = v.clone();
        bad["K"][0][0] = (-1.0).into();
        assert!(serde_json::from_value::<AccelModel>(bad).is_err());
        let mut bad = v;
        bad["form"] = "a = K a".into();
        assert!(serde_json::from_value::<AccelModel>(bad).is_err());
        assert!(AccelModel::new([0.0; 3], [1.0, 0.0, 1.0], [0.0; 3]).is_err());
    }

    #[test]
    fn normal_gravity_is_wgs84_somigliana() {
        assert!((normal_gravity(0.0).unwrap() - 9.780_325_335_9).abs() < 1e-10);
        assert!((normal_gravity(90.0).unwrap() - 9.832_184_937_8).abs() < 1e-9);
        assert!((normal_gravity(-90.0).unwrap() - 9.832_184_937_8).abs() < 1e-9);
        let g45 = normal_gravity(45.0).unwrap();
        assert!(g45 > 9.78 && g45 < 9.832 && g45 == normal_gravity(-45.0).unwrap());
        assert!(normal_gravity(91.0).is_err() && normal_gravity(f64::NAN).is_err());
    }

    /// 30 random poses, 20 seeds: the 9 parameters come back within 3 standard errors
    /// (seed 0), and the standard errors match the Monte-Carlo spread within a factor 2.
    #[test]
    fn recovers_nine_parameters_with_honest_standard_errors() {
        let tr = params(&truth());
        let seeds = 20;
        let mut est = Vec::new();
        let mut se_all = Vec::new();
        for seed in 0..seeds {
            let f = fit_accel(&random_poses(30, seed), &AccelFitOptions::default()).unwrap();
            assert_eq!(f.parameters, 9, "seed {seed}: {:?}", f.warnings);
            assert!(f.warnings.is_empty(), "{:?}", f.warnings);
            assert!(
                f.norm_after.max_m_s2 < 5.0 * NOISE / (SAMPLES as f64).sqrt(),
                "{:?}",
                f.norm_after
            );
            assert!(f.norm_before.rms_m_s2 > 0.05);
            let s: Vec<f64> = ses(&f).iter().map(|s| s.unwrap()).collect();
            let x = params(&f.model);
            if seed == 0 {
                for j in 0..9 {
                    assert!(
                        (x[j] - tr[j]).abs() <= 3.0 * s[j],
                        "{}: {} vs {} (se {})",
                        NAMES[j],
                        x[j],
                        tr[j],
                        s[j]
                    );
                }
            }
            est.push(x);
            se_all.push(s);
        }
        for j in 0..9 {
            let mean = est.iter().map(|x| x[j]).sum::<f64>() / seeds as f64;
            let spread = (est.iter().map(|x| (x[j] - mean).powi(2)).sum::<f64>()
                / (seeds - 1) as f64)
                .sqrt();
            let se = (se_all.iter().map(|s| s[j] * s[j]).sum::<f64>() / seeds as f64).sqrt();
            let ratio = se / spread;
            eprintln!(
                "{:>17}: truth {:+.5} mean {:+.5} MC spread {:.2e} mean SE {:.2e} ratio {ratio:.2}",
                NAMES[j], tr[j], mean, spread, se
            );
            assert!(
                (0.5..=2.0).contains(&ratio),
                "{}: SE {se:.3e} vs spread {spread:.3e}",
                NAMES[j]
            );
            assert!(
                (mean - tr[j]).abs() <= 3.0 * se / (seeds as f64).sqrt() + 1e-12,
                "{}: biased",
                NAMES[j]
            );
        }
    }

    /// Five poses of an accelerometer whose errors are mostly bias (scales 0.2 %,
    /// misalignments 1 mrad): the fit warns and falls back to the 3 biases.
    #[test]
    fn five_poses_warn_and_fall_back_to_bias() {
        let m =
            AccelModel::new([1e-3, -1e-3, 5e-4], [1.002, 0.998, 1.001], [0.3, -0.5, 0.2]).unwrap();
        let mut rng = Rng::new(3);
        let p: Vec<Pose> = (0..5)
            .map(|_| {
                let u = rng.unit_vector();
                pose(&m, [u[0], u[1], u[2]], &mut rng, NOISE)
            })
            .collect();
        let f = fit_accel(&p, &AccelFitOptions::default()).unwrap();
        eprintln!(
            "5 poses: {:?} se {:?}; warnings {:?}",
            f.model.bias(),
            f.std_errors.bias_m_s2,
            f.warnings
        );
        for c in 0..3 {
            assert!(
                (f.model.bias()[c] - m.bias()[c]).abs() < 0.05,
                "{:?}",
                f.model.bias()
            );
        }
        assert_eq!(f.parameters, 3);
        assert!(f.warnings[0].contains("only 5 poses"), "{:?}", f.warnings);
        assert!(f.std_errors.scale.iter().all(|s| s.is_none()));
        assert!(f.std_errors.misalignment_rad.iter().all(|s| s.is_none()));
        assert!(f.std_errors.bias_m_s2.iter().all(|s| s.is_some()));
        assert_eq!(f.model.scale(), [1.0; 3]);
        assert!(f.norm_after.rms_m_s2 < f.norm_before.rms_m_s2);
        let e = fit_accel(&p[..2], &AccelFitOptions::default()).unwrap_err();
        assert!(
            matches!(
                e,
                SessionError::TooFewPoses {
                    found: 2,
                    needed: 3,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn one_orientation_is_not_determined() {
        let mut rng = Rng::new(5);
        let p: Vec<Pose> = (0..12)
            .map(|_| pose(&truth(), [0.0, 0.0, -1.0], &mut rng, NOISE))
            .collect();
        let e = fit_accel(&p, &AccelFitOptions::default()).unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(e, SessionError::AccelNotDetermined { poses: 12, .. }),
            "{msg}"
        );
        assert!(
            msg.contains("bias x") && msg.contains("not determined"),
            "{msg}"
        );
        assert!(e.is_bad_input());
    }

    #[test]
    fn poorly_spread_poses_fall_back_and_say_which() {
        // twelve poses within 15 deg of z up: the tilt is too small for scales x, y and
        // the misalignments
        let mut rng = Rng::new(9);
        let p: Vec<Pose> = (0..12)
            .map(|_| {
                let (a, b) = (rng.range(-0.26, 0.26), rng.range(-0.26, 0.26));
                let u = nalgebra::Vector3::new(a, b, 1.0).normalize();
                pose(&truth(), [u[0], u[1], u[2]], &mut rng, NOISE)
            })
            .collect();
        let f = fit_accel(&p, &AccelFitOptions::default());
        let text = match &f {
            Ok(f) => {
                assert!(f.parameters < 9);
                f.warnings.join(" | ")
            }
            Err(e) => e.to_string(),
        };
        assert!(
            text.contains("9-parameter model: not determined") && text.contains("misalignment"),
            "{text}"
        );
    }

    /// Six axis poses with exactly known directions (tolerance 0, a precision cube)
    /// determine all 9 parameters, noise-free exactly; with the default 1 deg tolerance
    /// of hand-placed poses the misalignments are not determined and the fit says so.
    #[test]
    fn known_directions_six_poses() {
        let dirs = [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let cube = AccelFitOptions {
            direction_tolerance_deg: 0.0,
            ..Default::default()
        };
        let mut rng = Rng::new(1);
        let exact: Vec<Pose> = dirs
            .iter()
            .map(|&u| pose(&truth(), u, &mut rng, 0.0))
            .collect();
        let f = fit_accel_known(&exact, &cube).unwrap();
        assert_eq!(f.parameters, 9);
        let (x, tr) = (params(&f.model), params(&truth()));
        assert!((0..9).all(|j| (x[j] - tr[j]).abs() < 1e-9), "{x:?}");
        assert!(f.vector_after.unwrap().max_m_s2 < 1e-8);
        let noisy: Vec<Pose> = dirs
            .iter()
            .map(|&u| pose(&truth(), u, &mut rng, NOISE))
            .collect();
        let f = fit_accel_known(&noisy, &cube).unwrap();
        let (x, s) = (params(&f.model), ses(&f));
        for j in 0..9 {
            assert!((x[j] - tr[j]).abs() <= 4.0 * s[j].unwrap(), "{}", NAMES[j]);
        }
        let hand = fit_accel_known(&noisy, &AccelFitOptions::default()).unwrap();
        assert_eq!(hand.parameters, 6, "{:?}", hand.warnings);
        assert!(
            hand.warnings[0].contains("misalignment"),
            "{:?}",
            hand.warnings
        );
        for j in 0..6 {
            let se = ses(&hand)[j].unwrap();
            assert!(se < 0.1 * [1.0, 0.1][j / 3], "{}: {se}", NAMES[j]);
        }
        let mut missing = noisy.clone();
        missing[2].up = None;
        assert!(fit_accel_known(&missing, &AccelFitOptions::default()).is_err());
    }

    /// The real Ferraris log: a norm fit on its six static sections (6 poses: bias and
    /// scale) puts |a_cal| of every pose within 0.005 m/s² of g, and so does the
    /// known-direction fit; the rests the detector found outside the
    /// sections (held out of both fits) come within 0.01 m/s² (1 mg) of g.
    #[test]
    fn ferraris_static_poses_reach_g() {
        use crate::session::sections::SectionKind;
        use crate::session::statics::{detect_statics, StaticInterval, StaticOptions};
        let (log, secs) = crate::session::synth::ferraris();
        let statics: Vec<&_> = secs
            .iter()
            .filter(|s| s.kind() == SectionKind::Static)
            .collect();
        let poses: Vec<Pose> = statics
            .iter()
            .map(|s| {
                Pose::from_interval(
                    &StaticInterval::from_range(&log, s.start, s.end).unwrap(),
                    s.up_direction(),
                )
            })
            .collect();
        let rep = detect_statics(&log, &StaticOptions::default()).unwrap();
        let held_out: Vec<Pose> = rep
            .intervals
            .iter()
            .filter(|iv| {
                statics
                    .iter()
                    .all(|s| iv.end <= s.start || iv.start >= s.end)
            })
            .map(|iv| Pose::from_interval(iv, None))
            .collect();
        assert!(held_out.len() >= 5, "{}", held_out.len());
        let opts = AccelFitOptions::default();
        for (name, f) in [
            ("norm", fit_accel(&poses, &opts).unwrap()),
            ("known", fit_accel_known(&poses, &opts).unwrap()),
        ] {
            let out = ResidualStats::of(held_out.iter().map(|p| {
                let a = f.model.apply(p.mean_accel);
                (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt() - G0
            }));
            eprintln!(
                "{name}: {} params, before {:?}, after {:?}, vector {:?}, held-out {out:?}\n  model {}\n  se {:?}\n  warnings {:?}",
                f.parameters, f.norm_before, f.norm_after, f.vector_after,
                serde_json::to_string(&f.model).unwrap(), f.std_errors, f.warnings
            );
            assert!(
                f.norm_before.max_m_s2 > 0.3,
                "the raw poses are off by tenths of m/s^2"
            );
            assert!(f.norm_after.max_m_s2 < 0.005, "{name}: {:?}", f.norm_after);
            // not fitted, so looser: within 1 mg (the six poses leave no dof to average)
            assert!(out.max_m_s2 < 0.01, "{name}: held-out {out:?}");
        }
        assert_eq!(fit_accel(&poses, &opts).unwrap().parameters, 6);
    }

    #[test]
    fn options_are_checked() {
        for o in [
            AccelFitOptions {
                gravity_m_s2: 1.0,
                ..Default::default()
            },
            AccelFitOptions {
                determined_fraction: 0.0,
                ..Default::default()
            },
            AccelFitOptions {
                max_iters: 0,
                ..Default::default()
            },
            AccelFitOptions {
                prior_range: PriorRange {
                    scale: -0.1,
                    ..Default::default()
                },
                ..Default::default()
            },
        ] {
            let e = o.check().unwrap_err();
            assert!(e.to_string().contains("AccelFitOptions::"), "{e}");
        }
    }
}

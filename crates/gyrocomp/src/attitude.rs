//! Attitude: exact per-sample exponential-map propagation, initial alignment from the
//! accelerometer (and magnetometer), optional Earth-rate correction, and the MWD angles
//! (docs/design.md §2, §4).
//!
//! Conventions: q_nb rotates body vectors into the NED navigation frame (Hamilton product,
//! scalar first); sample k's rate acts over `[t_k, t_{k+1}]`:
//! `q_{k+1} = q_k ⊗ exp(θ_k / 2)`, `θ_k = ω_k dt_k` (exact, not first-order Euler).

use crate::dual::Real;
use crate::imu::ImuLog;
use crate::model::ErrorModel;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Earth rotation rate, rad/s (WGS-84).
pub const EARTH_RATE: f64 = 7.292115e-5;

/// A quaternion over any [`Real`] scalar (scalar first, Hamilton product). Not
/// normalised by construction; the propagation keeps it unit to rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat<T> {
    /// Scalar part.
    pub w: T,
    /// Vector part, x.
    pub x: T,
    /// Vector part, y.
    pub y: T,
    /// Vector part, z.
    pub z: T,
}

/// The largest φ² = |θ|² (|θ| = 0.2 rad) the half-angle series [`HALF_COS_C`] and
/// [`HALF_SINC_C`] serve to under an ulp.
pub(crate) const HALF_ANGLE_MAX_PHI2: f64 = 0.04;

/// `cos h = Σ (-u)^k / (2k)!` in `u = h²` to `u⁴`, highest power first: with
/// `h = φ/2`, `u ≤ 0.01` below [`HALF_ANGLE_MAX_PHI2`], and the series alternating with
/// falling terms, the truncation error is below `u⁵/10! < 3e-17`, under one ulp.
pub(crate) const HALF_COS_C: [f64; 5] = [1.0 / 40320.0, -1.0 / 720.0, 1.0 / 24.0, -0.5, 1.0];

/// `sin h / h = Σ (-u)^k / (2k+1)!` in `u = h²` to `u⁴`, highest power first
/// (truncation below `u⁵/11! < 3e-18`).
pub(crate) const HALF_SINC_C: [f64; 5] =
    [1.0 / 362_880.0, -1.0 / 5040.0, 1.0 / 120.0, -1.0 / 6.0, 1.0];

/// The polynomial with coefficients `c` (highest power first) at `x`, by Horner's rule.
#[inline(always)]
fn horner<T: Real, const N: usize>(x: T, c: &[f64; N]) -> T {
    c[1..].iter().fold(T::cst(c[0]), |p, &k| p * x + k)
}

impl<T: Real> Quat<T> {
    /// The quaternion of a nalgebra unit quaternion, as constants.
    pub fn from_unit(q: &UnitQuaternion<f64>) -> Self {
        Self {
            w: T::cst(q.w),
            x: T::cst(q.i),
            y: T::cst(q.j),
            z: T::cst(q.k),
        }
    }

    /// Hamilton product `self ⊗ o`.
    #[inline(always)]
    pub fn mul(&self, o: &Self) -> Self {
        Self {
            w: self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            x: self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            y: self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            z: self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        }
    }

    /// The exact rotation increment `exp(θ/2) = (cos(|θ|/2), sin(|θ|/2) θ/|θ|)` of a
    /// rotation vector θ (rad). Below |θ| = 0.2 rad (every step of a gyro sampled at
    /// 100 Hz below 1,100 deg/s) the half angle's Taylor series ([`HALF_COS_C`],
    /// [`HALF_SINC_C`], the fast kernel's too), which costs a third of libm's sine and
    /// cosine, which took a quarter of a residual pass over a drilling log.
    #[inline(always)]
    pub fn exp_rotvec(th: [T; 3]) -> Self {
        let phi2 = th[0] * th[0] + th[1] * th[1] + th[2] * th[2];
        let (c, s) = if phi2.value() < HALF_ANGLE_MAX_PHI2 {
            // the half angle's Taylor series in u = φ²/4 (under an ulp; exact at 0, and
            // the dual numbers' derivatives with it)
            let u = phi2 * 0.25;
            (horner(u, &HALF_COS_C), horner(u, &HALF_SINC_C) * 0.5)
        } else {
            let phi = phi2.sqrt();
            let h = phi * 0.5;
            (h.cos(), h.sin() / phi)
        };
        Self {
            w: c,
            x: s * th[0],
            y: s * th[1],
            z: s * th[2],
        }
    }

    /// Rotate a navigation-frame vector into the body frame: `C_n^b v = R(q)^T v`.
    #[inline(always)]
    pub fn to_body(&self, v: [T; 3]) -> [T; 3] {
        let r = self.matrix();
        [
            r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
            r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
            r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
        ]
    }

    /// Direction of gravity (0, 0, 1) of the NED frame in body axes, scaled by |q|²:
    /// the third row of R(q) = C_b^n.
    #[inline(always)]
    pub fn down_in_body(&self) -> [T; 3] {
        let (w, x, y, z) = (self.w, self.x, self.y, self.z);
        [
            (x * z - w * y) * 2.0,
            (y * z + w * x) * 2.0,
            w * w - x * x - y * y + z * z,
        ]
    }

    /// The rotation matrix R(q) = C_b^n (rows), assuming |q| = 1.
    pub fn matrix(&self) -> [[T; 3]; 3] {
        let (w, x, y, z) = (self.w, self.x, self.y, self.z);
        let one = T::cst(1.0);
        [
            [
                one - (y * y + z * z) * 2.0,
                (x * y - w * z) * 2.0,
                (x * z + w * y) * 2.0,
            ],
            [
                (x * y + w * z) * 2.0,
                one - (x * x + z * z) * 2.0,
                (y * z - w * x) * 2.0,
            ],
            [
                (x * z - w * y) * 2.0,
                (y * z + w * x) * 2.0,
                one - (x * x + y * y) * 2.0,
            ],
        ]
    }

    /// Renormalise to unit length.
    pub fn normalized(&self) -> Self {
        let n = (self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z).sqrt();
        let inv = T::cst(1.0) / n;
        Self {
            w: self.w * inv,
            x: self.x * inv,
            y: self.y * inv,
            z: self.z * inv,
        }
    }
}

impl Quat<f64> {
    /// As a nalgebra unit quaternion (renormalised).
    pub fn to_unit(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(self.w, self.x, self.y, self.z))
    }
}

/// Earth-rate correction in the navigation frame: `w_ie^n = W (cos lat, 0, -sin lat)` (NED).
pub fn earth_rate_ned(latitude_deg: f64) -> Vector3<f64> {
    let l = latitude_deg.to_radians();
    Vector3::new(EARTH_RATE * l.cos(), 0.0, -EARTH_RATE * l.sin())
}

/// Attitude from roll, pitch, yaw (rad): `C_b^n = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn from_euler(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll, pitch, yaw)
}

/// Roll and pitch (rad) that put a measured body-frame gravity direction `g_b` (the
/// negated specific force) on the NED down axis:
/// `g_b ∝ (-sin θ, sin φ cos θ, cos φ cos θ)`.
pub fn roll_pitch_from_gravity(g_b: &Vector3<f64>) -> (f64, f64) {
    let roll = g_b.y.atan2(g_b.z);
    let pitch = (-g_b.x).atan2((g_b.y * g_b.y + g_b.z * g_b.z).sqrt());
    (roll, pitch)
}

/// An attitude whose gravity direction in body axes is `g` (roll and pitch from `g`,
/// heading 0): where a propagation restarts from at a reset or a static pose.
pub fn gravity_attitude(g: &[f64; 3]) -> UnitQuaternion<f64> {
    let (roll, pitch) = roll_pitch_from_gravity(&Vector3::from(*g));
    from_euler(roll, pitch, 0.0)
}

/// Magnetic heading (rad) from roll, pitch and a body-frame field `m_b`: level the field
/// with `Ry(pitch) Rx(roll)`, then `yaw = atan2(-m_h.y, m_h.x)`.
pub fn heading_from_mag(roll: f64, pitch: f64, m_b: &Vector3<f64>) -> f64 {
    let lev = Rotation3::from_euler_angles(roll, pitch, 0.0);
    let m_h = lev * m_b;
    (-m_h.y).atan2(m_h.x)
}

/// Options of the initial alignment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignOptions {
    /// Length of the initial window averaged for the alignment, s (default 1).
    pub window_s: f64,
    /// Use the magnetometer for the heading when the log has one (default true).
    pub use_mag: bool,
}

impl Default for AlignOptions {
    fn default() -> Self {
        Self {
            window_s: 1.0,
            use_mag: true,
        }
    }
}

/// Initial attitude from the mean accelerometer gravity (and magnetometer heading when
/// present) over the first `window_s` seconds; heading 0 without a magnetometer.
pub fn initial_alignment(log: &ImuLog, opts: &AlignOptions) -> UnitQuaternion<f64> {
    let n = samples_in(log, 0, opts.window_s).max(1);
    let mut f = Vector3::zeros();
    for a in &log.accel[..n] {
        f += Vector3::from(*a);
    }
    let g_b = -f / n as f64;
    let (roll, pitch) = roll_pitch_from_gravity(&g_b);
    let yaw = match (&log.mag, opts.use_mag) {
        (Some(m), true) => {
            let mut mb = Vector3::zeros();
            for v in &m[..n] {
                mb += Vector3::from(*v);
            }
            heading_from_mag(roll, pitch, &mb)
        }
        _ => 0.0,
    };
    from_euler(roll, pitch, yaw)
}

/// Number of samples from `start` within `span_s` seconds of `t[start]` (at least 1).
pub fn samples_in(log: &ImuLog, start: usize, span_s: f64) -> usize {
    let t0 = log.t[start];
    let mut k = start;
    while k < log.len() && log.t[k] - t0 < span_s {
        k += 1;
    }
    (k - start).max(1)
}

/// Propagate the attitude through a whole log with the compensated gyro: returns q_nb at
/// every sample time (`out[0] = q0`). With `earth_ned` (ω_ie^n), the Earth rate is
/// removed exactly: `q_nb(t) = exp(-ω_ie^n (t - t0)) ⊗ q_b(t)`, where q_b integrates the
/// gyro rates alone (the navigation-frame and body-frame rates commute in this product).
pub fn propagate(
    log: &ImuLog,
    model: &ErrorModel,
    q0: &UnitQuaternion<f64>,
    earth_ned: Option<&Vector3<f64>>,
) -> Vec<UnitQuaternion<f64>> {
    let mut out = Vec::with_capacity(log.len());
    propagate_visit(log, model, q0, earth_ned, |_, q| out.push(*q));
    out
}

/// [`propagate`] without storing it: `visit(k, q_k)` sees the attitude of every sample in
/// order (memory independent of the log's length).
pub fn propagate_visit(
    log: &ImuLog,
    model: &ErrorModel,
    q0: &UnitQuaternion<f64>,
    earth_ned: Option<&Vector3<f64>>,
    mut visit: impl FnMut(usize, &UnitQuaternion<f64>),
) {
    let Some(&t0) = log.t.first() else {
        return;
    };
    let mut p = Propagator::new(model, q0, earth_ned.copied(), t0);
    for k in 0..log.len() {
        visit(k, &p.attitude(log.t[k]));
        p.step(k, log.gyro[k], log.accel[k], log.dt(k));
    }
}

/// The propagation of [`propagate_visit`] one sample at a time, for a log that arrives
/// in pieces: [`Propagator::attitude`] at sample k's time, then [`Propagator::step`] with
/// its rates over its step.
#[derive(Clone, Copy, Debug)]
pub struct Propagator<'a> {
    model: &'a ErrorModel,
    q: Quat<f64>,
    earth_ned: Option<Vector3<f64>>,
    t0: f64,
}

impl<'a> Propagator<'a> {
    /// Start at `q0` at time `t0` (s), with the Earth rate `earth_ned` removed when given.
    pub fn new(
        model: &'a ErrorModel,
        q0: &UnitQuaternion<f64>,
        earth_ned: Option<Vector3<f64>>,
        t0: f64,
    ) -> Self {
        Propagator {
            model,
            q: Quat::<f64>::from_unit(q0),
            earth_ned,
            t0,
        }
    }

    /// q_nb now, the current sample being at time `t`.
    pub fn attitude(&self, t: f64) -> UnitQuaternion<f64> {
        let qb = self.q.to_unit();
        match &self.earth_ned {
            None => qb,
            Some(e) => UnitQuaternion::from_scaled_axis(-e * (t - self.t0)) * qb,
        }
    }

    /// Advance over sample `k`'s step `dt` with its raw `gyro` and `accel` (the model
    /// compensates them; renormalised every 1024 samples).
    pub fn step(&mut self, k: usize, gyro: [f64; 3], accel: [f64; 3], dt: f64) {
        let w = self
            .model
            .compensate_with_force(&Vector3::from(gyro), &Vector3::from(accel));
        self.q = self
            .q
            .mul(&Quat::exp_rotvec([w.x * dt, w.y * dt, w.z * dt]));
        if k % 1024 == 1023 {
            self.q = self.q.normalized();
        }
    }
}

/// Inclination (rad) of a tool-frame gravity direction G: `atan2(sqrt(Gx²+Gy²), Gz)`
/// (0 = tool axis vertical, pointing down-hole).
pub fn inclination(g: &Vector3<f64>) -> f64 {
    (g.x * g.x + g.y * g.y).sqrt().atan2(g.z)
}

/// Gravity toolface (rad) of a tool-frame gravity direction G: `atan2(Gy, -Gx)`, the
/// rotation about the tool axis in the attitude `C_b^n = Rz(azimuth) Ry(inc) Rz(toolface)`.
pub fn gravity_toolface(g: &Vector3<f64>) -> f64 {
    g.y.atan2(-g.x)
}

/// Magnetic azimuth (rad, in [0, 2π)) from tool-frame gravity G and field B (docs/design.md §4):
/// `atan2(|G| (Gx By - Gy Bx), Bz (Gx² + Gy²) - Gz (Gx Bx + Gy By))`.
pub fn magnetic_azimuth(g: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let num = g.norm() * (g.x * b.y - g.y * b.x);
    let den = b.z * (g.x * g.x + g.y * g.y) - g.z * (g.x * b.x + g.y * b.y);
    num.atan2(den).rem_euclid(std::f64::consts::TAU)
}

/// The tool attitude of an MWD survey station: `C_b^n = Rz(azimuth) Ry(inc) Rz(toolface)`
/// (angles in rad): the tool axis points down at inclination `inc` towards `azimuth`.
pub fn from_mwd_angles(azimuth: f64, inc: f64, toolface: f64) -> UnitQuaternion<f64> {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), azimuth)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), inc)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), toolface);
    UnitQuaternion::from_rotation_matrix(&r)
}

/// Body-frame gravity direction (unit) of attitude q: `C_n^b (0, 0, 1)`.
pub fn gravity_in_body(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    q.inverse() * Vector3::z()
}

/// The rotation matrix C_b^n of q as a nalgebra matrix.
pub fn dcm(q: &UnitQuaternion<f64>) -> Matrix3<f64> {
    *q.to_rotation_matrix().matrix()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::Dual;
    use std::f64::consts::PI;

    /// The series of `exp_rotvec` against the closed form through libm (itself within an
    /// ulp): within 2 ulp of w (≈ 1) and of the vector part's |θ|/2, from 1e-5 to 0.3
    /// rad and on both sides of the switch at 0.2 rad. Every term counts there: the
    /// smallest, u⁴/8! at u = 0.01, is 2.5e-13, a thousand ulps of w.
    #[test]
    fn the_small_angle_series_is_the_closed_form_to_rounding() {
        // the closed form through libm, as the branch above 0.2 rad computes it
        let closed = |th: [f64; 3]| {
            let phi = (th[0] * th[0] + th[1] * th[1] + th[2] * th[2]).sqrt();
            let h = phi * 0.5;
            (h.cos(), h.sin() / phi)
        };
        let dir = [0.48, -0.6, 0.64]; // a unit vector
        let mut worst = (0.0_f64, 0.0_f64);
        for k in 0..=4000 {
            // |θ| from 1e-5 to 0.3 rad, log-spaced, the switch at 0.2 rad from either
            // side, and 1e-4, where an earlier, shorter series ended
            let phi = 1e-5 * (0.3e5_f64).powf(k as f64 / 4000.0);
            for phi in [
                phi,
                1e-4 * (1.0 - 1e-12),
                1e-4 * (1.0 + 1e-12),
                0.2 - 1e-13,
                0.2 + 1e-13,
            ] {
                let th = [dir[0] * phi, dir[1] * phi, dir[2] * phi];
                let e = Quat::<f64>::exp_rotvec(th);
                let (c, s) = closed(th);
                worst.0 = worst.0.max((e.w - c).abs() / f64::EPSILON);
                worst.1 = worst.1.max(
                    (e.x - s * th[0]).abs().max((e.z - s * th[2]).abs())
                        / (f64::EPSILON * phi / 2.0),
                );
                // and a unit quaternion to rounding
                let n = e.w * e.w + e.x * e.x + e.y * e.y + e.z * e.z;
                assert!((n - 1.0).abs() < 4.0 * f64::EPSILON, "|exp| = {n} at {phi}");
            }
        }
        assert!(
            worst.0 <= 2.0 && worst.1 <= 2.0,
            "ulps from the closed form: {worst:?}"
        );
        // at 0 the identity, and the derivative ∂(x, y, z)/∂θ = I/2, exactly
        let zero: [Dual<3>; 3] = core::array::from_fn(|k| Dual::var(0.0, k));
        let e = Quat::exp_rotvec(zero);
        assert_eq!((e.w.v, e.x.v, e.y.v, e.z.v), (1.0, 0.0, 0.0, 0.0));
        assert_eq!(
            (e.x.d, e.y.d, e.z.d, e.w.d),
            ([0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5], [0.0; 3])
        );
    }

    #[test]
    fn quat_matches_nalgebra() {
        let a = UnitQuaternion::from_euler_angles(0.3, -0.7, 2.1);
        let b = UnitQuaternion::from_euler_angles(-1.2, 0.4, 0.2);
        let p = Quat::<f64>::from_unit(&a).mul(&Quat::from_unit(&b));
        let r = a * b;
        assert!((p.to_unit().angle_to(&r)).abs() < 1e-14);
        let th = Vector3::new(0.1, -0.25, 0.4);
        let e = Quat::<f64>::exp_rotvec([th.x, th.y, th.z]).to_unit();
        assert!(e.angle_to(&UnitQuaternion::from_scaled_axis(th)) < 1e-15);
        let tiny = Vector3::new(1e-6, 2e-6, -3e-6);
        let e = Quat::<f64>::exp_rotvec([tiny.x, tiny.y, tiny.z]).to_unit();
        assert!(e.angle_to(&UnitQuaternion::from_scaled_axis(tiny)) < 1e-18);
        let q = Quat::<f64>::from_unit(&a);
        let d = q.down_in_body();
        let g = gravity_in_body(&a);
        assert!((Vector3::new(d[0], d[1], d[2]) - g).norm() < 1e-15);
        let tb = q.to_body([0.0, 0.0, 1.0]);
        assert!((Vector3::new(tb[0], tb[1], tb[2]) - g).norm() < 1e-15);
        let m = q.matrix();
        let dm = dcm(&a);
        for i in 0..3 {
            for j in 0..3 {
                assert!((m[i][j] - dm[(i, j)]).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn mwd_angles_recovered_from_constructed_attitudes() {
        // field of a mid-latitude site, NED (dip ~ 60 deg)
        let b_n = Vector3::new(0.25, 0.0, 0.43);
        for &azi in &[0.0, 30.0, 95.0, 180.0, 250.0, 359.0] {
            for &inc in &[2.0, 15.0, 45.0, 89.0, 120.0] {
                for &tf in &[-170.0, -60.0, 0.0, 45.0, 135.0] {
                    let q = from_mwd_angles(
                        f64::to_radians(azi),
                        f64::to_radians(inc),
                        f64::to_radians(tf),
                    );
                    let g = gravity_in_body(&q) * 9.8;
                    let b = q.inverse() * b_n;
                    let d = |a: f64, b: f64| {
                        let e = (a - b).rem_euclid(360.0);
                        e.min(360.0 - e)
                    };
                    assert!((inclination(&g).to_degrees() - inc).abs() < 1e-9);
                    assert!(d(gravity_toolface(&g).to_degrees(), tf) < 1e-9, "tf {tf}");
                    assert!(
                        d(magnetic_azimuth(&g, &b).to_degrees(), azi) < 1e-9,
                        "azi {azi} inc {inc} tf {tf}: {}",
                        magnetic_azimuth(&g, &b).to_degrees()
                    );
                }
            }
        }
        // vertical tool: inclination 0
        assert_eq!(inclination(&Vector3::new(0.0, 0.0, 9.8)), 0.0);
    }

    #[test]
    fn alignment_recovers_roll_pitch_and_heading() {
        let q = from_euler(0.2, -0.35, 1.1);
        let g = gravity_in_body(&q);
        let (r, p) = roll_pitch_from_gravity(&(g * 9.81));
        assert!((r - 0.2).abs() < 1e-14 && (p + 0.35).abs() < 1e-14);
        let m_b = q.inverse() * Vector3::new(0.2, 0.0, 0.45);
        assert!((heading_from_mag(r, p, &m_b) - 1.1).abs() < 1e-14);
    }

    #[test]
    fn constant_rate_propagation_is_exact() {
        // The turntable: 5000 samples at 180 deg/s, 30 Hz integrate to exactly 30,000 deg.
        let n = 5001;
        let rate = PI; // rad/s
        let log = ImuLog {
            t: (0..n).map(|k| k as f64 / 30.0).collect(),
            gyro: vec![[0.0, 0.0, rate]; n],
            accel: vec![[0.0, 0.0, -9.80665]; n],
            ..Default::default()
        };
        let qs = propagate(
            &log,
            &ErrorModel::nominal(),
            &UnitQuaternion::identity(),
            None,
        );
        // after 5000 steps: 30000 deg = 83 1/3 turns, i.e. a net rotation of 120 deg about z
        let expect =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), (30000.0f64 % 360.0).to_radians());
        assert!(
            qs[5000].angle_to(&expect) < 1e-10,
            "{}",
            qs[5000].angle_to(&expect)
        );
        // and every intermediate step is exact
        for k in [1usize, 7, 2999] {
            let e = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rate * k as f64 / 30.0);
            assert!(qs[k].angle_to(&e) < 1e-12);
        }
    }

    #[test]
    fn earth_rate_is_removed() {
        // A static tool at 45 deg latitude: an ideal gyro senses only Earth rate; with the
        // correction the attitude stays put over an hour.
        let lat = 45.0;
        let we = earth_rate_ned(lat);
        let q0 = from_euler(0.1, 0.05, 0.7);
        let wb = q0.inverse() * we;
        let n = 3601;
        let log = ImuLog {
            t: (0..n).map(|k| k as f64).collect(),
            gyro: vec![[wb.x, wb.y, wb.z]; n],
            accel: vec![[0.0, 0.0, -9.8]; n],
            ..Default::default()
        };
        let qs = propagate(&log, &ErrorModel::nominal(), &q0, Some(&we));
        assert!(qs[n - 1].angle_to(&q0) < 1e-12);
        let raw = propagate(&log, &ErrorModel::nominal(), &q0, None);
        assert!(raw[n - 1].angle_to(&q0) > 0.2); // 15 deg/h for an hour
    }
}

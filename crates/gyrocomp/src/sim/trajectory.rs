//! Attitude trajectories: the exact exponential/logarithm maps, true body rates derived
//! from prescribed attitudes, exact propagation, and smooth bounded random signals.
//!
//! Convention (docs/design.md §4, §6): sample `k`'s rate acts over `[t_k, t_{k+1}]`, so
//! `q_{k+1} = q_k * exp(w_k dt_k)` and `w_k = log(q_k^-1 q_{k+1}) / dt_k`; the last
//! sample repeats the previous rate.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The unit quaternion of the rotation vector `phi` (rad): exact exponential map.
pub fn quat_exp(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    let theta = phi.norm();
    let half = 0.5 * theta;
    // sin(theta/2) / theta, with its series near 0
    let k = if theta < 1e-6 {
        0.5 - theta * theta / 48.0
    } else {
        half.sin() / theta
    };
    UnitQuaternion::new_unchecked(Quaternion::new(half.cos(), k * phi.x, k * phi.y, k * phi.z))
}

/// The rotation vector (rad, angle in [0, pi]) of a unit quaternion: exact logarithm,
/// accurate for small angles (uses atan2, not acos).
pub fn quat_log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let n = v.norm();
    if n == 0.0 {
        return Vector3::zeros();
    }
    v * (2.0 * n.atan2(w) / n)
}

/// Rotation angle between two attitudes, rad.
pub fn angle_between(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    quat_log(&(a.inverse() * b)).norm()
}

/// True body rates (rad/s) of a prescribed attitude series `q` at times `t` (s): the
/// exact per-sample increments `log(q_k^-1 q_{k+1}) / (t_{k+1} - t_k)`; the last sample
/// repeats the previous rate. Each increment must be below 180 deg.
pub fn body_rates(t: &[f64], q: &[UnitQuaternion<f64>]) -> Vec<Vector3<f64>> {
    assert_eq!(t.len(), q.len(), "times and attitudes differ in length");
    let n = t.len();
    let mut w = Vec::with_capacity(n);
    for k in 0..n.saturating_sub(1) {
        let dq = q[k].inverse() * q[k + 1];
        w.push(quat_log(&dq) / (t[k + 1] - t[k]));
    }
    if n >= 2 {
        let last = w[n - 2];
        w.push(last);
    } else if n == 1 {
        w.push(Vector3::zeros());
    }
    w
}

/// Propagate body rates `w` (rad/s) from `q0` with the exact exponential map:
/// `q_{k+1} = q_k * exp(w_k (t_{k+1} - t_k))`. Returns one attitude per sample.
pub fn propagate(
    q0: UnitQuaternion<f64>,
    t: &[f64],
    w: &[Vector3<f64>],
) -> Vec<UnitQuaternion<f64>> {
    let n = t.len();
    let mut q = Vec::with_capacity(n);
    if n == 0 {
        return q;
    }
    q.push(q0);
    for k in 0..n - 1 {
        let next = q[k] * quat_exp(&(w[k] * (t[k + 1] - t[k])));
        q.push(next);
    }
    q
}

/// Rotation about the z axis by `a` rad.
pub fn rot_z(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a)
}

/// Attitude q_nb of a tool whose axis (body z) is tilted from vertical by the horizontal
/// tilt vector `tilt` (rad; north, east components: inclination |tilt| towards azimuth
/// atan2(east, north)) with spin angle `spin` (rad) about its own axis. The tilt is the
/// minimal rotation about a horizontal axis, so no spin is induced near vertical.
pub fn tilted_spin(tilt: [f64; 2], spin: f64) -> UnitQuaternion<f64> {
    quat_exp(&Vector3::new(-tilt[1], tilt[0], 0.0)) * rot_z(spin)
}

/// Raised-cosine step: 0 for `x <= 0`, 1 for `x >= 1`, smooth in between.
pub fn smoothstep(x: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x >= 1.0 {
        1.0
    } else {
        0.5 - 0.5 * (std::f64::consts::PI * x).cos()
    }
}

/// A smooth, bounded random signal in [-1, 1]: a normalised sum of sinusoids with random
/// periods (drawn in a range, s), amplitudes and phases.
#[derive(Clone, Debug)]
pub struct SlowNoise {
    terms: Vec<(f64, f64, f64)>,
}

impl SlowNoise {
    /// Draw `n` sinusoids with periods in `[period_min_s, period_max_s]`.
    pub fn new(rng: &mut ChaCha8Rng, n: usize, period_min_s: f64, period_max_s: f64) -> Self {
        let mut terms = Vec::with_capacity(n);
        for _ in 0..n {
            let period = rng.gen_range(period_min_s..=period_max_s);
            let amp = rng.gen_range(0.5..1.0);
            let phase = rng.gen_range(0.0..std::f64::consts::TAU);
            terms.push((amp, std::f64::consts::TAU / period, phase));
        }
        let total: f64 = terms.iter().map(|t| t.0).sum();
        for t in terms.iter_mut() {
            t.0 /= total;
        }
        SlowNoise { terms }
    }

    /// Value at `t` (s), in [-1, 1].
    pub fn at(&self, t: f64) -> f64 {
        self.terms
            .iter()
            .map(|(a, w, p)| a * (w * t + p).sin())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn exp_log_round_trip_small_and_large() {
        for phi in [
            Vector3::new(1e-12, -2e-12, 3e-12),
            Vector3::new(1e-7, 0.0, -3e-7),
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(0.0, 0.0, 3.1),
        ] {
            let q = quat_exp(&phi);
            assert!((q.quaternion().norm() - 1.0).abs() < 1e-15);
            assert!((quat_log(&q) - phi).norm() < 1e-15 * (1.0 + phi.norm()));
            let reference = UnitQuaternion::from_scaled_axis(phi);
            assert!(reference.angle_to(&q) < 1e-12 || phi.norm() < 1e-6);
        }
    }

    #[test]
    fn propagating_body_rates_reproduces_attitudes() {
        // an arbitrary tumbling attitude with non-uniform steps
        let t: Vec<f64> = (0..4000)
            .map(|k| k as f64 * 0.01 + 0.002 * (k as f64 * 0.7).sin())
            .collect();
        let q: Vec<_> = t
            .iter()
            .map(|&t| {
                quat_exp(&Vector3::new(0.3 * (0.5 * t).sin(), 0.2 * t.cos(), 0.1))
                    * rot_z(2.0 * t + 0.3 * (3.0 * t).sin())
                    * quat_exp(&Vector3::new(0.01 * (7.0 * t).sin(), 0.0, 0.0))
            })
            .collect();
        let w = body_rates(&t, &q);
        let p = propagate(q[0], &t, &w);
        let worst = q
            .iter()
            .zip(&p)
            .map(|(a, b)| angle_between(a, b))
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "worst {worst:e}");
        assert_eq!(w[w.len() - 1], w[w.len() - 2]);
    }

    #[test]
    fn tilted_spin_axis_and_slow_noise_bounds() {
        let q = tilted_spin([0.01, 0.02], 1.0);
        let axis = q * Vector3::z();
        assert!((axis.x - 0.01_f64.hypot(0.02).sin() * 0.01 / 0.01_f64.hypot(0.02)).abs() < 1e-12);
        assert!((axis.z.acos() - 0.01_f64.hypot(0.02)).abs() < 1e-12);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let s = SlowNoise::new(&mut rng, 3, 10.0, 50.0);
        assert!((0..1000).all(|k| s.at(k as f64 * 0.37).abs() <= 1.0));
    }
}

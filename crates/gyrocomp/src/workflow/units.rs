//! The gyro's unit, checked against gravity: between two rests the accelerometer's
//! direction turns by the angle the tool tilted, and the gyro integrated over the move
//! must carry the first rest's gravity onto the second's. A log read in the wrong unit
//! (deg/s declared rad/s: every rate 57.3 times too large; or the reverse) carries it
//! nowhere, while the same rates rescaled by 180/π (or π/180) carry it onto the second
//! rest. Nothing here uses the gyro to find the rests (a wrong unit would break a rest
//! test on the rate): a rest is where the accelerometer's direction holds still.

use crate::attitude::Quat;
use crate::imu::ImuLog;
use crate::spelling::opt;

/// Rests are found in blocks of this length, s (and at least [`MIN_BLOCK`] samples).
pub const BLOCK_S: f64 = 0.5;
/// Samples of a block at least.
pub const MIN_BLOCK: usize = 5;
/// A block is quiet when every sample's accelerometer direction is within this of the
/// block's mean direction, deg (a hand-held pose's tremor passes, a move does not).
pub const QUIET_DEG: f64 = 3.0;
/// Transitions tilting by at least this much judge the unit, deg (a turn about the
/// vertical moves no gravity).
pub const MIN_TILT_DEG: f64 = 10.0;
/// Transitions that judge the unit at least.
pub const MIN_TRANSITIONS: usize = 2;
/// The unit as read is refused only when its median carried-gravity error exceeds this,
/// deg, and a rescaled unit's is below [`RATIO`] of it.
pub const WRONG_DEG: f64 = 10.0;
/// See [`WRONG_DEG`]: half (in the right unit, the rates scaled by 1/57.3 barely turn, so
/// they miss by the whole tilt, and by 57.3 they turn at random, missing by 90 deg in the
/// median; a gyro in the right unit misses by a fraction of the tilt).
pub const RATIO: f64 = 0.5;

/// A unit the log's rotations contradict.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitFinding {
    /// The factor that makes the rates carry gravity (180/π or π/180).
    pub factor: f64,
    /// Median carried-gravity error as read, deg.
    pub as_read_deg: f64,
    /// Median carried-gravity error with the factor, deg.
    pub rescaled_deg: f64,
    /// Transitions that judged.
    pub transitions: usize,
}

impl UnitFinding {
    /// What the user should do, in words.
    pub fn message(&self, log: &str) -> String {
        let (was, is) = if self.factor < 1.0 {
            ("rad/s", "deg/s")
        } else {
            ("deg/s", "rad/s")
        };
        format!(
            "{log}: the gyro's unit contradicts gravity: over {} moves between rests the rates \
             as read carry the first rest's gravity {:.1} deg (median) away from the next \
             rest's, and the same rates times {:.4} carry it to within {:.2} deg: the log is in \
             {is} read as {was}; give {} (nothing written)",
            self.transitions,
            self.as_read_deg,
            self.factor,
            self.rescaled_deg,
            opt("gyro_unit").is(is)
        )
    }
}

/// The rests of `log`: sample ranges where the accelerometer's direction holds still.
fn rests(log: &ImuLog) -> Vec<(usize, usize)> {
    let n = log.len();
    let w = ((BLOCK_S * log.rate_hz()).round() as usize).max(MIN_BLOCK);
    let unit = |a: [f64; 3]| {
        let m = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        [a[0] / m, a[1] / m, a[2] / m]
    };
    let cos_quiet = QUIET_DEG.to_radians().cos();
    let mut out: Vec<(usize, usize, [f64; 3])> = Vec::new();
    let mut a = 0;
    while a + w <= n {
        let b = a + w;
        let mut s = [0.0; 3];
        for v in &log.accel[a..b] {
            let u = unit(*v);
            (0..3).for_each(|c| s[c] += u[c]);
        }
        let mean = unit(s);
        let quiet = mean.iter().all(|x| x.is_finite())
            && log.accel[a..b].iter().all(|v| {
                let u = unit(*v);
                u[0] * mean[0] + u[1] * mean[1] + u[2] * mean[2] >= cos_quiet
            });
        if quiet {
            match out.last_mut() {
                // a block that continues the rest (same direction) extends it
                Some((_, e, d))
                    if *e == a && d[0] * mean[0] + d[1] * mean[1] + d[2] * mean[2] >= cos_quiet =>
                {
                    *e = b
                }
                _ => out.push((a, b, mean)),
            }
        }
        a = b;
    }
    out.into_iter().map(|(a, b, _)| (a, b)).collect()
}

/// The accelerometer's mean direction over `[a, b)`.
fn direction(log: &ImuLog, a: usize, b: usize) -> [f64; 3] {
    let mut s = [0.0; 3];
    for v in &log.accel[a..b] {
        (0..3).for_each(|c| s[c] += v[c]);
    }
    let m = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    [s[0] / m, s[1] / m, s[2] / m]
}

/// The angle between two unit vectors, deg.
fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

/// Median carried-gravity errors of the rates as read, times π/180 and times 180/π
/// (deg), over the transitions that tilt by [`MIN_TILT_DEG`], with their count; `None`
/// below [`MIN_TRANSITIONS`].
fn median_errors(log: &ImuLog) -> Option<([f64; 3], usize)> {
    let r = rests(log);
    let median = |v: &[f64]| crate::stats::upper_median(v.len(), |k| v[k]).unwrap_or(0.0);
    // the bias, in the unit as read: the rests' median rate per axis
    let bias: [f64; 3] = core::array::from_fn(|c| {
        let v: Vec<f64> = r
            .iter()
            .flat_map(|&(a, b)| log.gyro[a..b].iter().map(move |w| w[c]))
            .collect();
        median(&v)
    });
    let mut errors: [Vec<f64>; 3] = Default::default();
    for pair in r.windows(2) {
        let ((a0, a1), (b0, b1)) = (pair[0], pair[1]);
        let (g0, g1) = (direction(log, a0, a1), direction(log, b0, b1));
        if angle_deg(g0, g1) < MIN_TILT_DEG {
            continue;
        }
        for (f, err) in FACTORS.iter().zip(&mut errors) {
            // q: the body at the second rest's start in the body frame of the first's end
            let mut q = Quat::<f64>::from_unit(&nalgebra::UnitQuaternion::identity());
            for k in a1..b0 {
                let dt = log.dt(k);
                let th: [f64; 3] = core::array::from_fn(|c| f * (log.gyro[k][c] - bias[c]) * dt);
                q = q.mul(&Quat::exp_rotvec(th)).normalized();
            }
            err.push(angle_deg(q.to_body(g0), g1));
        }
    }
    let n = errors[0].len();
    (n >= MIN_TRANSITIONS).then(|| (errors.map(|e| median(&e)), n))
}

/// The unit as read, and the two rescalings the check tries.
const FACTORS: [f64; 3] = [
    1.0,
    std::f64::consts::PI / 180.0,
    180.0 / std::f64::consts::PI,
];

/// The gyro's unit against gravity (module docs): `Some` when the rates as read carry
/// gravity from rest to rest with a median error over [`WRONG_DEG`] and rates rescaled by
/// 180/π or π/180 miss by less than [`RATIO`] of that, over at least [`MIN_TRANSITIONS`] moves
/// that tilt by [`MIN_TILT_DEG`].
pub fn check_gyro_unit(log: &ImuLog) -> Option<UnitFinding> {
    let (med, n) = median_errors(log)?;
    let best = if med[1] <= med[2] { 1 } else { 2 };
    (med[0] > WRONG_DEG && med[best] < RATIO * med[0]).then(|| UnitFinding {
        factor: FACTORS[best],
        as_read_deg: med[0],
        rescaled_deg: med[best],
        transitions: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::handheld::{simulate, HandheldParams};

    #[test]
    fn a_log_in_the_right_unit_passes_and_either_wrong_unit_is_found() {
        for seed in [1, 2, 3] {
            let sim = simulate(&HandheldParams::default(), seed).expect("simulate");
            assert_eq!(check_gyro_unit(&sim.log), None, "seed {seed}");
            let (right, _) = median_errors(&sim.log).expect("transitions");
            for f in [1.0f64.to_degrees(), 1.0f64.to_radians()] {
                let mut log = sim.log.clone();
                log.gyro
                    .iter_mut()
                    .for_each(|w| w.iter_mut().for_each(|x| *x *= f));
                let found = check_gyro_unit(&log).unwrap_or_else(|| panic!("seed {seed}: {f}"));
                assert!((found.factor * f - 1.0).abs() < 1e-12, "{found:?}");
                // rescaled, the rates are the right unit's: the same error to rounding
                assert!(
                    (found.rescaled_deg - right[0]).abs() < 1e-6,
                    "{found:?} {right:?}"
                );
                assert!(found.as_read_deg > 2.0 * right[0] && found.transitions >= MIN_TRANSITIONS);
            }
        }
    }
}

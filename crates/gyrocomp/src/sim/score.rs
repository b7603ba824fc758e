//! How well a gyro model carries gravity from one static pose of a simulated session to
//! the next, against the truth: the measure a user of a multi-position calibration
//! relies on, computed without anything the calibration itself estimated (the poses are
//! the simulator's own static phases, the reference gravity its true attitude, the time
//! steps its true sample times).
//!
//! A transition starts at the last sample of a pose ([`TRIM_S`] inside the phase), takes
//! the true attitude there, carries it through the compensated gyro
//! `ω = P (ω_raw - b - G f)` (sample k over `[t_k, t_{k+1}]`, exact exponential map) to
//! the first sample of the next pose, and compares the carried gravity with the true one:
//! the angle between them.

use super::output::SimOutput;
use super::sensor::{DEG, EARTH_RATE_RAD_S};
use super::trajectory::quat_exp;
use crate::model::ErrorModel;
use crate::session::AccelModel;
use nalgebra::Vector3;

/// How far inside its static phase a pose is taken to start and end, s (the phase's
/// edges are where the hand starts and stops moving).
pub const TRIM_S: f64 = 0.2;

/// One scored transition.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Scored {
    /// Its first sample (the last of the pose it leaves).
    pub start: usize,
    /// Its last sample (the first of the pose it reaches).
    pub end: usize,
    /// The angle between the carried and the true gravity, deg.
    pub angle_deg: f64,
    /// True when the raw gyro sits at its range on some sample of it (clipped).
    pub clipped: bool,
}

/// The scored transitions of a session.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct PoseScore {
    /// Every transition between consecutive poses that start at or after the time asked.
    pub transitions: Vec<Scored>,
}

impl PoseScore {
    /// RMS angle over the transitions, deg (`clipped`: those that clip included).
    pub fn rms_deg(&self, clipped: bool) -> f64 {
        let a: Vec<f64> = self
            .transitions
            .iter()
            .filter(|s| clipped || !s.clipped)
            .map(|s| s.angle_deg)
            .collect();
        if a.is_empty() {
            return 0.0;
        }
        (a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64).sqrt()
    }

    /// Transitions that clip.
    pub fn n_clipped(&self) -> usize {
        self.transitions.iter().filter(|s| s.clipped).count()
    }
}

/// The static poses of `sim` as sample ranges `[start, end)`, trimmed by [`TRIM_S`] at
/// both ends, in time order (empty ranges dropped).
pub fn true_poses(sim: &SimOutput) -> Vec<(usize, usize)> {
    let idx = |t: f64| sim.true_t.partition_point(|&x| x < t);
    sim.truth
        .phases
        .iter()
        .filter(|ph| ph.kind == "static")
        .map(|ph| (idx(ph.t0_s + TRIM_S), idx(ph.t1_s - TRIM_S)))
        .filter(|(a, b)| b > a)
        .collect()
}

/// The bias a user would take from the static poses that end before `t_before` (true
/// time, s): the mean raw rate over their samples, rad/s.
pub fn static_bias(sim: &SimOutput, t_before: f64) -> [f64; 3] {
    let mut acc = [0.0; 3];
    let mut n = 0usize;
    for (a, b) in true_poses(sim) {
        if sim.true_t[b - 1] >= t_before {
            continue;
        }
        for g in &sim.log.gyro[a..b] {
            for c in 0..3 {
                acc[c] += g[c];
            }
        }
        n += b - a;
    }
    acc.map(|v| v / n.max(1) as f64)
}

/// Score `model` (with the accelerometer model `accel` its g-sensitivity reads, if
/// any) on the transitions between consecutive poses of `sim` that start at or after
/// true time `t_from`.
pub fn score(
    sim: &SimOutput,
    model: &ErrorModel,
    accel: Option<&AccelModel>,
    t_from: f64,
) -> PoseScore {
    let poses = true_poses(sim);
    let t = &sim.true_t;
    let range = sim.truth.gyro_range_rad_s;
    let wie = sim.truth.latitude_deg.map(|lat| {
        let l = lat * DEG;
        Vector3::new(l.cos(), 0.0, -l.sin()) * EARTH_RATE_RAD_S
    });
    let mut out = PoseScore::default();
    for w in poses.windows(2) {
        let (s, e) = (w[0].1 - 1, w[1].0);
        if t[w[0].0] < t_from || e <= s {
            continue;
        }
        let mut q = sim.true_attitude[s];
        let mut clipped = false;
        for k in s..e {
            let raw = Vector3::from(sim.log.gyro[k]);
            if let Some(r) = range {
                clipped |= raw.iter().any(|v| v.abs() >= r * (1.0 - 1e-9));
            }
            let f = match accel {
                Some(m) => m.apply(sim.log.accel[k]),
                None => sim.log.accel[k],
            };
            let mut om = model.compensate_with_force(&raw, &Vector3::from(f));
            if let Some(wie) = wie {
                om -= q.inverse_transform_vector(&wie);
            }
            q *= quat_exp(&(om * (t[k + 1] - t[k])));
        }
        let z = Vector3::z();
        let (est, tru) = (
            q.inverse_transform_vector(&z),
            sim.true_attitude[e].inverse_transform_vector(&z),
        );
        let angle = est.cross(&tru).norm().atan2(est.dot(&tru)) / DEG;
        out.transitions.push(Scored {
            start: s,
            end: e,
            angle_deg: angle,
            clipped,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::handheld::{simulate, HandheldParams};

    /// The true model carries gravity to the noise floor; the raw gyro does not; and a
    /// session with a clipped gyro marks the transitions that clip.
    #[test]
    fn the_truth_scores_near_zero_and_raw_does_not() {
        let mut p = HandheldParams {
            poses: 8,
            ..Default::default()
        };
        p.tool.g_sensitivity_deg_s_per_g = Some(0.0);
        let sim = simulate(&p, 3).unwrap();
        let truth = score(&sim, &sim.truth.model(), None, 0.0);
        assert_eq!(truth.transitions.len(), 8);
        assert!(truth.rms_deg(true) < 0.05, "{}", truth.rms_deg(true));
        let raw = score(&sim, &ErrorModel::nominal(), None, 0.0);
        assert!(raw.rms_deg(true) > 10.0 * truth.rms_deg(true));
        let later = score(
            &sim,
            &sim.truth.model(),
            None,
            sim.true_t[sim.true_t.len() / 2],
        );
        assert!(later.transitions.len() < 8 && !later.transitions.is_empty());
        // the bias of the static poses is the sensor's, to its noise
        let b = static_bias(&sim, f64::INFINITY);
        for c in 0..3 {
            assert!((b[c] - sim.truth.bias_rad_s[c]).abs() < 0.02 * DEG, "{b:?}");
        }
        p.tool.gyro_range_deg_s = Some(20.0);
        let clip = simulate(&p, 3).unwrap();
        assert!(score(&clip, &clip.truth.model(), None, 0.0).n_clipped() > 0);
    }
}

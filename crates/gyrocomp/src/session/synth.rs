//! Test logs with a known truth: a hand-moved multi-position session (imu_tk protocol).
//!
//! An initial rest, then poses at random orientations joined by minimum-jerk hand
//! rotations (`s(τ) = 10τ³ - 15τ⁴ + 6τ⁵` about the constant body axis of the relative
//! rotation) with a minimum-jerk hand translation and hand tremor (8-11 Hz rate and
//! acceleration, Hann-windowed) during the motion; optionally a slow turn about the
//! vertical after one pose. White noise on both sensors, a constant gyro bias, and an
//! optional accelerometer error model (`a_raw = (T K)⁻¹ f + b`). NED world frame (z down):
//! at rest `f = Rᵀ (0, 0, -g)`.

use super::accel::AccelModel;
use super::sections::{read_sections, Section};
use crate::imu::{read_csv, AccelUnit, GyroUnit, ImuLog, ReadOptions};
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// A small deterministic generator (splitmix64 with Box-Muller normals).
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    pub(crate) fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
    pub(crate) fn unit_vector(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(self.normal(), self.normal(), self.normal());
            if v.norm() > 1e-6 {
                return v.normalize();
            }
        }
    }
    /// A uniformly random rotation.
    pub(crate) fn rotation(&mut self) -> UnitQuaternion<f64> {
        let q =
            nalgebra::Quaternion::new(self.normal(), self.normal(), self.normal(), self.normal());
        UnitQuaternion::from_quaternion(q)
    }
}

/// What to simulate.
pub(crate) struct SynthSpec {
    pub rate_hz: f64,
    pub init_s: f64,
    pub poses: usize,
    pub pose_s: (f64, f64),
    pub move_s: (f64, f64),
    pub accel_noise: f64,
    pub gyro_noise_deg_s: f64,
    /// After this pose (index into the poses after the initial rest), a turn about the
    /// vertical at 5 deg/s for 3 s (with 0.2 s ramps), then a new rest of the same length.
    pub vertical_turn_after: Option<usize>,
    pub accel_truth: Option<AccelModel>,
    pub gravity: f64,
}

impl Default for SynthSpec {
    fn default() -> Self {
        SynthSpec {
            rate_hz: 100.0,
            init_s: 10.0,
            poses: 30,
            pose_s: (2.5, 4.5),
            move_s: (1.5, 3.0),
            accel_noise: 0.015,
            gyro_noise_deg_s: 0.05,
            vertical_turn_after: None,
            accel_truth: None,
            gravity: 9.80665,
        }
    }
}

/// The log and its truth.
pub(crate) struct Synth {
    pub log: ImuLog,
    /// Static segments `[start, end)` (the initial rest first).
    pub rests: Vec<(usize, usize)>,
    /// Motion segments `[start, end)` (including the vertical turn).
    pub motions: Vec<(usize, usize)>,
    /// The vertical turn's segment, if any.
    pub vertical_turn: Option<(usize, usize)>,
    /// Gyro bias, rad/s.
    pub gyro_bias: [f64; 3],
}

struct Builder<'a> {
    spec: &'a SynthSpec,
    rng: Rng,
    q: UnitQuaternion<f64>,
    truth_f: Vec<Vector3<f64>>,
    truth_w: Vec<Vector3<f64>>,
}

impl Builder<'_> {
    fn dt(&self) -> f64 {
        1.0 / self.spec.rate_hz
    }
    fn g_world(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.spec.gravity)
    }
    /// `m` samples of rest.
    fn rest(&mut self, m: usize) -> (usize, usize) {
        let s = self.truth_f.len();
        let f = self.q.inverse() * (-self.g_world());
        for _ in 0..m {
            self.truth_f.push(f);
            self.truth_w.push(Vector3::zeros());
        }
        (s, self.truth_f.len())
    }
    /// A minimum-jerk hand rotation to `target` over `m` samples, with translation and tremor.
    fn hand_move(&mut self, target: UnitQuaternion<f64>, m: usize) -> (usize, usize) {
        let s = self.truth_f.len();
        let rel = self.q.inverse() * target;
        let (axis, angle) = rel
            .axis_angle()
            .map_or((Vector3::x(), 0.0), |(a, ang)| (a.into_inner(), ang));
        let dur = m as f64 * self.dt();
        let disp = self.rng.unit_vector() * self.rng.range(0.05, 0.3);
        let (ftr, fta) = (self.rng.range(8.0, 11.0), self.rng.range(8.0, 11.0));
        let tr_rate = self.rng.unit_vector() * self.rng.range(2.0, 6.0) * DEG;
        let tr_acc = self.rng.unit_vector() * self.rng.range(0.1, 0.5);
        let ph = self.rng.range(0.0, std::f64::consts::TAU);
        for k in 0..m {
            let t = k as f64 * self.dt();
            let tau = t / dur;
            let sdot = 30.0 * tau * tau * (1.0 - tau).powi(2) / dur;
            let hann = (std::f64::consts::PI * tau).sin().powi(2);
            let w = axis * (sdot * angle)
                + tr_rate * (hann * (2.0 * std::f64::consts::PI * ftr * t + ph).sin());
            let acc_w = disp
                * ((60.0 * tau - 180.0 * tau * tau + 120.0 * tau.powi(3)) / (dur * dur))
                + tr_acc * (hann * (2.0 * std::f64::consts::PI * fta * t).sin());
            self.truth_f
                .push(self.q.inverse() * (acc_w - self.g_world()));
            self.truth_w.push(w);
            self.q *= UnitQuaternion::from_scaled_axis(w * self.dt());
        }
        (s, self.truth_f.len())
    }
    /// A turn about the vertical at `rate` for `secs` with 0.2 s linear ramps.
    fn vertical_turn(&mut self, rate: f64, secs: f64) -> (usize, usize) {
        let s = self.truth_f.len();
        let m = ((secs + 0.4) * self.spec.rate_hz).round() as usize;
        let ramp = 0.2;
        for k in 0..m {
            let t = k as f64 * self.dt();
            let f = ((t / ramp).min(1.0)).min(((secs + 0.4 - t) / ramp).clamp(0.0, 1.0));
            let w_b = self.q.inverse() * Vector3::new(0.0, 0.0, rate * f);
            self.truth_f.push(self.q.inverse() * (-self.g_world()));
            self.truth_w.push(w_b);
            self.q *= UnitQuaternion::from_scaled_axis(w_b * self.dt());
        }
        (s, self.truth_f.len())
    }
}

/// Simulate a session from `spec` with `seed`.
pub(crate) fn simulate(spec: &SynthSpec, seed: u64) -> Synth {
    let mut rng = Rng::new(seed);
    let q0 = rng.rotation();
    let mut b = Builder {
        spec,
        rng,
        q: q0,
        truth_f: Vec::new(),
        truth_w: Vec::new(),
    };
    let samples = |s: f64| (s * spec.rate_hz).round() as usize;
    let mut rests = vec![b.rest(samples(spec.init_s))];
    let mut motions = Vec::new();
    let mut vertical = None;
    for i in 0..spec.poses {
        let target = b.rng.rotation();
        let m = samples(b.rng.range(spec.move_s.0, spec.move_s.1));
        motions.push(b.hand_move(target, m));
        let p = samples(b.rng.range(spec.pose_s.0, spec.pose_s.1));
        rests.push(b.rest(p));
        if spec.vertical_turn_after == Some(i) {
            let v = b.vertical_turn(5.0 * DEG, 3.0);
            motions.push(v);
            vertical = Some(v);
            rests.push(b.rest(p));
        }
    }
    let mut rng = b.rng;
    let bias = [0, 1, 2].map(|_| {
        let s = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
        s * rng.range(0.5, 2.0) * DEG
    });
    let n = b.truth_f.len();
    let gn = spec.gyro_noise_deg_s * DEG;
    let mut log = ImuLog {
        t: (0..n).map(|k| k as f64 / spec.rate_hz).collect(),
        ..Default::default()
    };
    for k in 0..n {
        let w = b.truth_w[k];
        log.gyro
            .push([0, 1, 2].map(|c| w[c] + bias[c] + gn * rng.normal()));
        let f = [b.truth_f[k][0], b.truth_f[k][1], b.truth_f[k][2]];
        let raw = match &spec.accel_truth {
            Some(m) => m.invert(f),
            None => f,
        };
        log.accel
            .push([0, 1, 2].map(|c| raw[c] + spec.accel_noise * rng.normal()));
    }
    Synth {
        log,
        rests,
        motions,
        vertical_turn: vertical,
        gyro_bias: bias,
    }
}

/// The real Ferraris session (102.4 Hz, gyro deg/s) and its sections.
pub(crate) fn ferraris() -> (ImuLog, Vec<Section>) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/imucal_ferraris");
    let opts = ReadOptions {
        gyro_unit: GyroUnit::DegPerS,
        accel_unit: AccelUnit::MPerS2,
        rate_hz: Some(102.4),
        ..Default::default()
    };
    let log = read_csv(&dir.join("session.csv"), &opts).expect("the Ferraris log reads");
    let secs = read_sections(&dir.join("sections.json"), log.len()).expect("its sections parse");
    (log, secs)
}

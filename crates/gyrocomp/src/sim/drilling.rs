//! Vertical drilling section (paper 3.2).
//!
//! Time line: a static start (for alignment), string rotation with stick-slip, one
//! connection pause (no rotation), rotation again to the end. Spin-ups and spin-downs are
//! raised-cosine ramps. The spin rate is
//! `Omega(t) = Omega_mean e(t) max(0, 1 + a(t) sin(2 pi t / P + phase(t)))`, with `e` the
//! rotation envelope, `a(t)` a slowly varying stick-slip amplitude (`stick_slip` times
//! 0.6-1.2, so the string sometimes stalls) and a slowly wandering phase. The tool axis
//! wobbles: tilt vector `inc_mean (cos A, sin A) + wobble (n1, n2)` with slowly varying
//! azimuth `A` and smooth bounded `n1, n2`, advancing only while the string rotates
//! (a static tool does not move). Attitude `q = tilt * Rz(spin)` (minimal tilt rotation).
//!
//! While rotating, the accelerometer also sees lateral and axial vibration (AR(1)
//! coloured noise, 20 ms correlation) and occasional shocks (Poisson, tens of g, a few ms,
//! mostly lateral). The seed varies the connection start (+-30 s) and duration
//! (x 0.9-1.2), the initial toolface, the stick-slip and wobble signals, vibration and
//! shocks.

use super::error::{check_range, SimError};
use super::output::{assemble, Parts, Phase, SimOutput};
use super::rng::{rng, STREAM_MOTION};
use super::sensor::SensorNoise;
use super::tool::{MagParams, ToolDefaults, ToolParams};
use super::trajectory::{smoothstep, tilted_spin, SlowNoise};
use crate::imu::G0;
use crate::spelling::opt;
use nalgebra::{UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp, StandardNormal};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Parameters of the drilling scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DrillingParams {
    /// Sample rate, Hz
    pub rate_hz: f64,
    /// Log duration, s
    pub duration_s: f64,
    /// Initial static interval (alignment), s
    pub static_start_s: f64,
    /// Mean string rotation, rpm
    pub rpm: f64,
    /// Stick-slip severity: relative amplitude of the rate oscillation (x 0.6-1.2 over
    /// time; above 1 the string stalls); 0 = smooth rotation
    pub stick_slip: f64,
    /// Stick-slip period, s
    pub stick_slip_period_s: f64,
    /// Duration of each spin-up and spin-down ramp, s
    pub ramp_s: f64,
    /// Nominal start of the connection pause, s (the seed shifts it by up to +-30 s)
    pub connection_at_s: f64,
    /// Nominal duration of the connection pause, s (the seed scales it by 0.9-1.2);
    /// 0 = no connection
    pub connection_s: f64,
    /// Mean inclination of the tool axis, deg
    pub inclination_deg: f64,
    /// Amplitude of the tilt wobble (each horizontal component), deg
    pub wobble_deg: f64,
    /// Drift of the tilt azimuth while drilling, deg/min
    pub azimuth_drift_deg_min: f64,
    /// Lateral vibration while rotating, RMS per cross axis, g
    pub vib_lateral_g: f64,
    /// Axial vibration while rotating, RMS, g
    pub vib_axial_g: f64,
    /// Mean rate of shocks while rotating, per minute
    pub shocks_per_min: f64,
    /// Typical shock peak, g (each drawn in 0.5-1.5 times this)
    pub shock_g: f64,
    /// Rate of penetration while the string rotates (none while it rests), m/h
    #[serde(default = "default_rop")]
    pub rop_m_h: f64,
    /// Measured depth at the log's start, m
    #[serde(default = "default_start_md")]
    pub start_md_m: f64,
    /// Magnetometer options.
    pub mag: MagParams,
    /// Tool and environment options.
    pub tool: ToolParams,
}

fn default_rop() -> f64 {
    30.0
}

fn default_start_md() -> f64 {
    1000.0
}

impl Default for DrillingParams {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            duration_s: 360.0,
            static_start_s: 15.0,
            rpm: 60.0,
            stick_slip: 1.0,
            stick_slip_period_s: 4.0,
            ramp_s: 3.0,
            connection_at_s: 180.0,
            connection_s: 50.0,
            inclination_deg: 0.3,
            wobble_deg: 0.15,
            azimuth_drift_deg_min: 30.0,
            vib_lateral_g: 0.3,
            vib_axial_g: 0.15,
            shocks_per_min: 4.0,
            shock_g: 30.0,
            rop_m_h: default_rop(),
            start_md_m: default_start_md(),
            mag: Default::default(),
            tool: Default::default(),
        }
    }
}

/// Default noise of the scenario: [`SensorNoise::mwd`].
pub fn default_noise() -> SensorNoise {
    SensorNoise::mwd()
}

impl DrillingParams {
    /// Check the parameters are in range and the time line fits in the duration.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("rate_hz", self.rate_hz, 10.0, 100_000.0)?;
        check_range("duration_s", self.duration_s, 1.0, 86_400.0)?;
        check_range("static_start_s", self.static_start_s, 0.0, self.duration_s)?;
        check_range("rpm", self.rpm, 0.0, 600.0)?;
        check_range("stick_slip", self.stick_slip, 0.0, 3.0)?;
        check_range("stick_slip_period_s", self.stick_slip_period_s, 0.1, 600.0)?;
        check_range("ramp_s", self.ramp_s, 0.0, 600.0)?;
        check_range(
            "connection_at_s",
            self.connection_at_s,
            0.0,
            self.duration_s,
        )?;
        check_range("connection_s", self.connection_s, 0.0, self.duration_s)?;
        check_range("inclination_deg", self.inclination_deg, 0.0, 20.0)?;
        check_range("wobble_deg", self.wobble_deg, 0.0, 10.0)?;
        check_range(
            "azimuth_drift_deg_min",
            self.azimuth_drift_deg_min,
            -3600.0,
            3600.0,
        )?;
        check_range("vib_lateral_g", self.vib_lateral_g, 0.0, 20.0)?;
        check_range("vib_axial_g", self.vib_axial_g, 0.0, 20.0)?;
        check_range("shocks_per_min", self.shocks_per_min, 0.0, 600.0)?;
        check_range("shock_g", self.shock_g, 0.0, 500.0)?;
        check_range("rop_m_h", self.rop_m_h, 0.0, 1000.0)?;
        check_range("start_md_m", self.start_md_m, 0.0, 20_000.0)?;
        // peak rate (1 + 1.2 * stick_slip) * mean must stay below 90 deg per sample
        let peak_deg_per_sample = self.rpm * 6.0 * (1.0 + 1.2 * self.stick_slip) / self.rate_hz;
        if peak_deg_per_sample >= 90.0 {
            return Err(SimError::invalid(
                "rpm",
                self.rpm,
                &format!(
                    "peak stick-slip rate turns 90 deg or more per sample (raise {})",
                    opt("rate_hz")
                ),
            ));
        }
        if self.connection_s > 0.0 {
            let lo = self.static_start_s + 2.0 * self.ramp_s;
            let hi = self.duration_s - 1.2 * self.connection_s - 2.0 * self.ramp_s;
            if hi < lo {
                return Err(SimError::invalid(
                    "connection_s",
                    self.connection_s,
                    &format!(
                        "the static start, connection and ramps do not fit in {}",
                        opt("duration_s")
                    ),
                ));
            }
        }
        self.mag.validate()
    }
}

/// The rotation envelope: 0 static, 1 rotating, raised-cosine ramps in between.
struct Envelope {
    start: f64,
    conn: Option<(f64, f64)>,
    ramp: f64,
}

impl Envelope {
    fn at(&self, t: f64) -> f64 {
        let up = |x: f64| {
            if self.ramp > 0.0 {
                smoothstep(x / self.ramp)
            } else if x >= 0.0 {
                1.0
            } else {
                0.0
            }
        };
        let mut e = up(t - self.start);
        if let Some((c0, c1)) = self.conn {
            e *= if t < c0 {
                up(c0 - t)
            } else if t <= c1 {
                0.0
            } else {
                up(t - c1)
            };
        }
        e
    }
}

/// Simulate the drilling section with motion/noise seed `seed`.
pub fn simulate(p: &DrillingParams, seed: u64) -> Result<SimOutput, SimError> {
    p.validate()?;
    let defaults = ToolDefaults::mwd(default_noise());
    let sensor = p.tool.resolve(&defaults)?;
    let faults = p.tool.faults(&defaults)?;
    let mut mrng = rng(seed, STREAM_MOTION);
    let env = time_line(p, &mut mrng);
    let n = (p.duration_s * p.rate_hz).round() as usize + 1;
    let dt = 1.0 / p.rate_hz;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let q = attitudes(p, &env, &t, &mut mrng);
    let (extra, shocks) = vibration_and_shocks(p, &env, &t, &mut mrng);
    // the depth channel: the bit advances at the rate of penetration while rotating
    let mut depth = p.start_md_m;
    let md: Vec<f64> = t
        .iter()
        .map(|&tk| {
            let d = depth;
            depth += p.rop_m_h / 3600.0 * env.at(tk) * dt;
            d
        })
        .collect();
    Ok(assemble(Parts {
        scenario: "drilling",
        seed,
        rate_hz: p.rate_hz,
        tool: &p.tool,
        sensor: &sensor,
        faults,
        phases: phases(p, env.conn, t[n - 1]),
        t,
        q,
        extra_force: Some(extra),
        mag_field_n: p.mag.field_n(),
        shock_times_s: shocks,
        params: serde_json::to_value(p).expect("params serialise"),
        md: Some(md),
    }))
}

/// The rotation envelope: the static start, and the connection pause drawn from the
/// motion stream (two draws either way, so the stream stays aligned).
fn time_line(p: &DrillingParams, mrng: &mut ChaCha8Rng) -> Envelope {
    let conn = if p.connection_s > 0.0 {
        let dur = p.connection_s * mrng.gen_range(0.9..1.2);
        let lo = p.static_start_s + 2.0 * p.ramp_s;
        let hi = p.duration_s - dur - 2.0 * p.ramp_s;
        let c0 = (p.connection_at_s + mrng.gen_range(-30.0..30.0)).clamp(lo, hi.max(lo));
        Some((c0, c0 + dur))
    } else {
        mrng.gen_range(0.0..1.0); // keep the stream aligned
        mrng.gen_range(0.0..1.0);
        None
    };
    Envelope {
        start: p.static_start_s,
        conn,
        ramp: p.ramp_s,
    }
}

/// The true attitude at every sample: a tilted string spinning with stick-slip, its
/// tilt azimuth drifting with the drilling progress.
fn attitudes(
    p: &DrillingParams,
    env: &Envelope,
    t: &[f64],
    mrng: &mut ChaCha8Rng,
) -> Vec<UnitQuaternion<f64>> {
    let spin0 = mrng.gen_range(0.0..TAU);
    let ss_amp = SlowNoise::new(mrng, 3, 20.0, 90.0);
    let ss_phase = SlowNoise::new(mrng, 3, 10.0, 40.0);
    let wob_n = SlowNoise::new(mrng, 3, 15.0, 60.0);
    let wob_e = SlowNoise::new(mrng, 3, 15.0, 60.0);
    let az_wander = SlowNoise::new(mrng, 2, 60.0, 200.0);
    let az0 = mrng.gen_range(0.0..TAU);
    let omega_mean = p.rpm * TAU / 60.0;
    let rate = |t: f64| {
        let e = env.at(t);
        if e == 0.0 {
            return 0.0;
        }
        let a = p.stick_slip * (0.9 + 0.3 * ss_amp.at(t));
        let phase = TAU * t / p.stick_slip_period_s + 1.5 * ss_phase.at(t);
        omega_mean * e * (1.0 + a * phase.sin()).max(0.0)
    };
    // spin angle and drilling progress by midpoint integration (8 sub-steps per sample)
    const SUB: usize = 8;
    let h = 1.0 / p.rate_hz / SUB as f64;
    let (mut spin, mut prog) = (spin0, 0.0);
    let inc = p.inclination_deg.to_radians();
    let wob = p.wobble_deg.to_radians();
    let drift = p.azimuth_drift_deg_min.to_radians() / 60.0;
    let mut q = Vec::with_capacity(t.len());
    for &tk in t {
        let az = az0 + drift * prog + 0.5 * az_wander.at(prog);
        let tilt = [
            inc * az.cos() + wob * wob_n.at(prog),
            inc * az.sin() + wob * wob_e.at(prog),
        ];
        q.push(tilted_spin(tilt, spin.rem_euclid(TAU)));
        for j in 0..SUB {
            let tm = tk + (j as f64 + 0.5) * h;
            spin += rate(tm) * h;
            prog += env.at(tm) * h;
        }
    }
    q
}

/// Vibration (first-order Gauss-Markov, 20 ms) and shocks (Poisson times, half-sine
/// pulses), body frame, only while rotating; returns the extra specific force and the
/// shock times.
fn vibration_and_shocks(
    p: &DrillingParams,
    env: &Envelope,
    t: &[f64],
    mrng: &mut ChaCha8Rng,
) -> (Vec<Vector3<f64>>, Vec<f64>) {
    let n = t.len();
    let dt = 1.0 / p.rate_hz;
    let rho = (-dt / 0.02_f64).exp();
    let innov = (1.0 - rho * rho).sqrt();
    let sd = Vector3::new(p.vib_lateral_g, p.vib_lateral_g, p.vib_axial_g) * G0;
    let mut v = Vector3::zeros();
    let mut extra = Vec::with_capacity(n);
    for &tk in t {
        let z = Vector3::from_fn(|_, _| mrng.sample::<f64, _>(StandardNormal));
        v = v * rho + z.component_mul(&sd) * innov;
        extra.push(v * env.at(tk));
    }
    let mut shocks = Vec::new();
    if p.shocks_per_min > 0.0 && p.shock_g > 0.0 {
        let gap = Exp::new(p.shocks_per_min / 60.0).expect("positive rate");
        let mut ts = gap.sample(mrng);
        while ts < p.duration_s {
            let amp = p.shock_g * G0 * mrng.gen_range(0.5..1.5);
            let dir_angle = mrng.gen_range(0.0..TAU);
            let axial = mrng.gen_range(-0.3..0.3);
            // the sample falls at 20-80 % of a half-sine pulse of a few ms
            let frac: f64 = mrng.gen_range(0.2..0.8);
            if env.at(ts) > 0.5 {
                let k = ((ts * p.rate_hz).round() as usize).min(n - 1);
                let dir = Vector3::new(dir_angle.cos(), dir_angle.sin(), axial).normalize();
                extra[k] += dir * (amp * (PI * frac).sin());
                shocks.push(t[k]);
            }
            ts += gap.sample(mrng);
        }
    }
    (extra, shocks)
}

/// The scenario's time line: static, rotating, connection, rotating.
fn phases(p: &DrillingParams, conn: Option<(f64, f64)>, t_end: f64) -> Vec<Phase> {
    let phase = |kind: &str, t0_s: f64, t1_s: f64| Phase {
        kind: kind.into(),
        t0_s,
        t1_s,
    };
    let mut phases = vec![phase("static", 0.0, p.static_start_s)];
    match conn {
        Some((c0, c1)) => {
            phases.push(phase("rotating", p.static_start_s, c0));
            phases.push(phase("connection", c0, c1));
            phases.push(phase("rotating", c1, t_end));
        }
        None => phases.push(phase("rotating", p.static_start_s, t_end)),
    }
    phases
}

#[cfg(test)]
mod tests {
    use super::super::{output::peak_and_rmse, sensor::DEG, trajectory};
    use super::*;
    use crate::model::ErrorModel;

    #[test]
    fn raw_gyro_inclination_error_grows_compensated_stays_small() {
        let out = simulate(&DrillingParams::default(), 1).unwrap();
        assert_eq!(out.log.len(), 36001);
        let raw = out.gyro_inclination_error(&ErrorModel::nominal(), 30.0);
        assert_eq!(raw.len(), 12);
        let (peak, rmse) = peak_and_rmse(&raw);
        eprintln!("raw: peak {peak:.2} deg, rmse {rmse:.2} deg: {raw:?}");
        assert!(peak > 3.0, "raw peak {peak}");
        let comp = out.gyro_inclination_error(&out.truth.model(), 30.0);
        let (cpeak, crmse) = peak_and_rmse(&comp);
        eprintln!("compensated: peak {cpeak:.3} deg, rmse {crmse:.3} deg");
        assert!(cpeak < 0.5, "compensated peak {cpeak}");
        // the true inclination stays near vertical
        let inc_max = out.truth_angles().iter().map(|r| r.1).fold(0.0, f64::max);
        assert!(inc_max < 1.0, "{inc_max}");
    }

    #[test]
    fn time_line_rates_and_exactness() {
        let out = simulate(&DrillingParams::default(), 5).unwrap();
        let w = out.true_rates();
        let rate = out.log.rate_hz();
        let idx = |t: f64| (t * rate).round() as usize;
        let ph = &out.truth.phases;
        assert_eq!(ph[2].kind, "connection");
        let (c0, c1) = (ph[2].t0_s, ph[2].t1_s);
        assert!((45.0..=60.0).contains(&(c1 - c0)), "{}", c1 - c0);
        // static start and connection: no motion, no vibration
        for k in (0..idx(15.0)).chain(idx(c0) + 1..idx(c1)) {
            assert!(w[k].norm() < 1e-12, "k {k} w {}", w[k]);
        }
        let a = &out.log.accel;
        let quiet = (idx(c0) + 1..idx(c1)).map(|k| (a[k][0].powi(2) + a[k][1].powi(2)).sqrt());
        assert!(quiet.fold(0.0, f64::max) < 0.2);
        // rotating: mean about 60 rpm, stalls occur
        let rot: Vec<f64> = (idx(20.0)..idx(c0 - 5.0)).map(|k| w[k].z).collect();
        let mean_rpm = rot.iter().sum::<f64>() / rot.len() as f64 / (TAU / 60.0);
        assert!((50.0..=80.0).contains(&mean_rpm), "{mean_rpm}");
        assert!(rot.iter().any(|&r| r.abs() < 1e-9), "no stall");
        assert!(rot.iter().cloned().fold(0.0, f64::max) > 1.8 * TAU);
        // shocks while rotating only, tens of g
        assert!(!out.truth.shock_times_s.is_empty());
        let big = a
            .iter()
            .filter(|a| Vector3::from(**a).norm() > 10.0 * G0)
            .count();
        assert!(big > 0 && big <= out.truth.shock_times_s.len());
        // propagation of the true rates reproduces the attitudes
        let prop = trajectory::propagate(out.true_attitude[0], &out.log.t, &w);
        let worst = prop
            .iter()
            .zip(&out.true_attitude)
            .map(|(a, b)| trajectory::angle_between(a, b))
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "{worst:e}");
        // x/y true rates are small (the wobble)
        let xy = w.iter().map(|w| w.x.hypot(w.y)).fold(0.0, f64::max) / DEG;
        assert!(xy < 2.0, "{xy}");
    }

    #[test]
    fn same_tool_different_motion() {
        let p = DrillingParams {
            duration_s: 100.0,
            connection_at_s: 40.0,
            connection_s: 20.0,
            ..Default::default()
        };
        let a = simulate(&p, 1).unwrap();
        let b = simulate(&p, 1).unwrap();
        assert_eq!(a.log, b.log);
        let c = simulate(&p, 2).unwrap();
        assert_eq!(a.truth.q, c.truth.q);
        assert_ne!(a.log.gyro, c.log.gyro);
        assert_ne!(a.truth.phases, c.truth.phases);
        let mut bad = p.clone();
        bad.connection_s = 90.0;
        assert!(simulate(&bad, 1).is_err());
    }
}

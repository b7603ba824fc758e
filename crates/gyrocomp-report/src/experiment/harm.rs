//! Do no harm: sessions drawn from the class real sensors make ([`gyrocomp::sim::classes`])
//! are calibrated from `gyrocomp calibrate`'s defaults on their first part and scored on
//! their later poses ([`gyrocomp::sim::score`]), against the raw gyro and against a bias-only
//! correction from the same first part. A calibration tool is used only if the written
//! calibration is never worse than the better of those two by more than the noise.

use gyrocomp::error::Result;
use gyrocomp::model::ErrorModel;
use gyrocomp::sim::classes::{draw, SessionDraw};
use gyrocomp::sim::handheld::simulate;
use gyrocomp::sim::inject::Fault;
use gyrocomp::sim::score::{score, static_bias, PoseScore};
use gyrocomp::workflow::{calibrate_with_settings_owned, CheckedSettings};
use serde::Serialize;

/// The fraction of a session (of its duration) the calibration sees.
pub const CALIBRATED_FRACTION: f64 = 0.6;

/// How much worse than the better of raw and bias-only a session may end: 5 % or
/// 0.03 deg, whichever is larger (the noise of a later-pose RMS over a handful of
/// transitions).
pub const TOLERANCE: (f64, f64) = (0.05, 0.03);

/// One session, calibrated on its first part and scored on its later poses.
#[derive(Clone, Debug, Serialize)]
pub struct HarmRow {
    /// The draw's seed.
    pub seed: u64,
    /// What it is, in words.
    pub label: String,
    /// Where the calibrated part ends, s.
    pub cut_s: f64,
    /// Later transitions scored (clipped ones left out).
    pub later: usize,
    /// Later transitions that clip (not scored).
    pub clipped: usize,
    /// The raw gyro on the later poses, RMS deg.
    pub raw_deg: f64,
    /// A bias-only correction from the first part's static poses, RMS deg.
    pub bias_deg: f64,
    /// The written calibration, RMS deg.
    pub written_deg: f64,
    /// The truth (the floor the noise leaves), RMS deg.
    pub truth_deg: f64,
    /// The model family written (or the objective when eq. 5 ran).
    pub family: String,
    /// Wall time of the calibration, s.
    pub elapsed_s: f64,
    /// True when the written calibration is worse than the better of raw and bias-only
    /// beyond [`TOLERANCE`].
    pub beyond_tolerance: bool,
    /// True when it is also worse beyond the noise of the comparison: its mean squared
    /// later-pose angle above the better baseline's by more than two standard errors of
    /// the paired difference over the same transitions.
    pub harmed: bool,
}

/// The allowed worst later-pose RMS for a session whose better baseline is `best`, deg.
pub fn allowed(best: f64) -> f64 {
    (best * (1.0 + TOLERANCE.0)).max(best + TOLERANCE.1)
}

/// Calibrate the session of `draw` from `settings` on its first
/// [`CALIBRATED_FRACTION`] and score it on the poses after that.
pub fn evaluate(d: &SessionDraw, settings: &CheckedSettings) -> Result<HarmRow> {
    Ok(evaluate_with(d, settings, None)?.0)
}

/// What a calibration of a session with an injected fault did.
#[derive(Clone, Debug)]
pub enum Injected {
    /// It refused the log, with this message.
    Refused(String),
    /// It wrote a calibration: its score and its warnings.
    Calibrated(Box<HarmRow>, Vec<String>),
}

/// [`evaluate`] with `fault` injected into the part the calibration sees (the later
/// poses are scored against the truth, as without it).
pub fn evaluate_injected(
    d: &SessionDraw,
    settings: &CheckedSettings,
    fault: Fault,
) -> Result<Injected> {
    match evaluate_with(d, settings, Some(fault)) {
        Ok((row, warnings)) => Ok(Injected::Calibrated(Box::new(row), warnings)),
        Err(e) if e.kind() == gyrocomp::error::Kind::BadInput => {
            Ok(Injected::Refused(e.to_string()))
        }
        Err(e) => Err(e),
    }
}

/// [`evaluate`] with an optional fault, and the calibration's warnings.
fn evaluate_with(
    d: &SessionDraw,
    settings: &CheckedSettings,
    fault: Option<Fault>,
) -> Result<(HarmRow, Vec<String>)> {
    let sim = simulate(&d.params, d.seed)?;
    let t = &sim.true_t;
    let cut_t = t[0] + CALIBRATED_FRACTION * (t[t.len() - 1] - t[0]);
    let cut = t.partition_point(|&x| x < cut_t);
    let mut head = sim.log.slice(0..cut);
    if let Some(f) = fault {
        let poses: Vec<(usize, usize)> = gyrocomp::sim::score::true_poses(&sim)
            .into_iter()
            .filter(|p| p.1 <= cut)
            .collect();
        f.apply(&mut head, &poses);
    }
    let (r, _) = calibrate_with_settings_owned(vec![head], settings, None)?;
    let mut written = r.calibration.model;
    if let Some(p) = &r.poses {
        if let Some(g) = p.fit.model.biases.first() {
            // the first log's bias, as params.json writes it
            written.bias = nalgebra::Vector3::from(*g);
        }
    }
    let bias = ErrorModel {
        bias: nalgebra::Vector3::from(static_bias(&sim, cut_t)),
        ..ErrorModel::nominal()
    };
    let accel = r.accel.as_ref();
    let s = |m: &ErrorModel, a| score(&sim, m, a, cut_t);
    let (raw, b, w, tr) = (
        s(&ErrorModel::nominal(), None),
        s(&bias, None),
        s(&written, accel),
        s(&true_model(&sim), None),
    );
    let (raw_deg, bias_deg, written_deg) = (raw.rms_deg(false), b.rms_deg(false), w.rms_deg(false));
    let best = if raw_deg < bias_deg { &raw } else { &b };
    let beyond_tolerance = written_deg > allowed(raw_deg.min(bias_deg));
    let family = match &r.poses {
        Some(p) => p.family.name().to_string(),
        None => format!("eq. 5 {}", r.calibration.method.label()),
    };
    let row = HarmRow {
        seed: d.seed,
        label: d.label(),
        cut_s: cut_t - t[0],
        later: raw.transitions.len() - raw.n_clipped(),
        clipped: raw.n_clipped(),
        raw_deg,
        bias_deg,
        written_deg,
        truth_deg: tr.rms_deg(false),
        family,
        elapsed_s: r.elapsed_s,
        beyond_tolerance,
        harmed: beyond_tolerance && beyond_noise(&w, best),
    };
    Ok((row, r.warnings))
}

/// True when `a`'s mean squared angle over the unclipped transitions exceeds `b`'s (the
/// same transitions) by more than two standard errors of the paired difference.
fn beyond_noise(a: &PoseScore, b: &PoseScore) -> bool {
    let d: Vec<f64> = a
        .transitions
        .iter()
        .zip(&b.transitions)
        .filter(|(x, _)| !x.clipped)
        .map(|(x, y)| x.angle_deg.powi(2) - y.angle_deg.powi(2))
        .collect();
    let n = d.len();
    if n < 2 {
        return !d.is_empty() && d[0] > 0.0;
    }
    let m = d.iter().sum::<f64>() / n as f64;
    let var = d.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64;
    m > 2.0 * (var / n as f64).sqrt()
}

/// The true model of `sim`, its g-sensitivity included.
fn true_model(sim: &gyrocomp::sim::SimOutput) -> ErrorModel {
    let m = sim.truth.model();
    match &sim.truth.consumer {
        Some(c) => {
            let g = c.g_sensitivity_rad_s_per_g;
            m.with_g(&core::array::from_fn(|k| g[k / 3][k % 3]))
        }
        None => m,
    }
}

/// The first [`CALIBRATED_FRACTION`] of the session of `d` (the log a calibration sees)
/// and the simulation.
pub fn head(d: &SessionDraw) -> Result<(gyrocomp::imu::ImuLog, gyrocomp::sim::SimOutput)> {
    let sim = simulate(&d.params, d.seed)?;
    let t = &sim.true_t;
    let cut_t = t[0] + CALIBRATED_FRACTION * (t[t.len() - 1] - t[0]);
    let cut = t.partition_point(|&x| x < cut_t);
    Ok((sim.log.slice(0..cut), sim))
}

/// [`evaluate`] on the session of seed `seed`.
pub fn evaluate_seed(seed: u64, settings: &CheckedSettings) -> Result<HarmRow> {
    evaluate(&draw(seed), settings)
}

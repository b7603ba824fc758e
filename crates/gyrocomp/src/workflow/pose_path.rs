//! The pose-to-pose calibration of one or several logs of one sensor, from their
//! defaults:
//!
//! 1. **Start** at P = I, G = 0 with each log's bias from its own static poses.
//! 2. **Reach**: when LM from the start leaves the transitions far above their noise
//!    floor (normalised RMS over [`FAR`]: a missed minimum does), or always when asked, search a
//!    wide box around the start with the global method (the paper's IMOA by default;
//!    scale ±50 %, bias ±max(10 deg/s, 3 × the statics' bias)), then refine by LM, and
//!    keep it if it beats LM from the start.
//! 3. **Self-check** ([`super::check`]): which family (bias, bias + scale, 12, 21) the
//!    held-out data support.
//! 4. **Final fit** of the chosen family on all logs, from the reached model.
//! 5. **Do no harm**: a fitted P that carries the poses worse than a bias-only correction
//!    of the same logs is dropped for bias only. A final fit whose transitions stay over
//!    [`FAR`] times their noise floor is reported: the log carries errors the model does
//!    not have (or the global search missed the minimum).

use super::check::{self_check, static_start, SelfCheck};
use super::options::GlobalSearch;
use crate::calibrate::pose_fit::{fit_family, Family, FamilyFit, SessionModels};
use crate::calibrate::{calibrate, Bounds, CalibOptions, Calibration, LmMode};
use crate::error::Result;
use crate::objective::{Objective, PoseObjective};
use crate::optim::Observer;
use serde::Serialize;

/// Normalised RMS of the transitions beyond which a model leaves the poses "far apart":
/// ten times the noise floor the log's own static poses predict.
pub const FAR: f64 = 10.0;

/// The wide box of the global stage: half-width on each P entry.
pub const WIDE_P: f64 = 0.5;
/// The wide box of the global stage: the least half-width on each bias, deg/s.
pub const WIDE_BIAS_DEG_S: f64 = 10.0;

/// The global stage, when it ran.
#[derive(Clone, Debug, Serialize)]
pub struct GlobalStage {
    /// The calibration of the first log by the global method in the wide box, then LM.
    pub calibration: Calibration,
    /// The box it searched.
    pub bounds: Bounds,
    /// True when it ended better than LM from the start (else LM's result was kept).
    pub kept: bool,
}

/// What the pose-to-pose calibration found.
#[derive(Clone, Debug, Serialize)]
pub struct PoseRun {
    /// The start (static biases).
    pub start: SessionModels,
    /// Transition normalised RMS at the start.
    pub start_chi: f64,
    /// LM (12 parameters) from the start.
    pub from_start: FamilyFit,
    /// The global stage.
    pub global: Option<GlobalStage>,
    /// The self-check (`None`: too little data to hold any out).
    pub check: Option<SelfCheck>,
    /// The family fitted at the end.
    pub family: Family,
    /// Why that family, in words.
    pub family_reason: String,
    /// The final fit.
    pub fit: FamilyFit,
    /// Its transitions' normalised RMS (1 = the noise floor).
    pub transition_chi: f64,
    /// True when the final fit stays far above the noise floor.
    pub far: bool,
}

/// The normalised RMS of the transitions alone of every log under `m`.
pub fn transition_chi(objs: &[&PoseObjective], m: &SessionModels) -> f64 {
    let mut ss = 0.0;
    let mut n = 0usize;
    for (s, po) in objs.iter().enumerate() {
        let q = m.q(s);
        for (a, t) in po.transition_angles(&q, &m.g).iter().zip(&po.transitions) {
            ss += (a / t.sigma).powi(2);
            n += 1;
        }
    }
    (ss / n.max(1) as f64).sqrt()
}

/// The pose-to-pose RMS angle of every log's transitions under `m`, rad.
pub fn pose_rms(objs: &[&PoseObjective], m: &SessionModels) -> f64 {
    let mut ss = 0.0;
    let mut n = 0usize;
    for (s, po) in objs.iter().enumerate() {
        for a in po.transition_angles(&m.q(s), &m.g) {
            ss += a * a;
            n += 1;
        }
    }
    (ss / n.max(1) as f64).sqrt()
}

/// Calibrate the logs of pose objectives `objs` as the module docs say; `calib`
/// gives the global method, its budget and seed, and the box scales of LM.
pub fn run(
    objs: &[Objective],
    calib: &CalibOptions,
    search: GlobalSearch,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<PoseRun> {
    let pos: Vec<&PoseObjective> = objs.iter().filter_map(|o| o.poses()).collect();
    let bounds = calib.bounds;
    let start = static_start(&pos);
    let start_chi = transition_chi(&pos, &start);
    let from_start = fit_family(&pos, Family::Full, &start, &bounds, LmMode::Subspace);
    let mut reached = from_start.clone();
    let mut global = None;
    // the global stage only where LM from the start is left far from the floor
    if search == GlobalSearch::Always || transition_chi(&pos, &from_start.model) > FAR {
        let g = global_stage(objs, &start, calib, observer)?;
        let mut st = start.clone();
        st.p = core::array::from_fn(|k| g.calibration.model.to_q()[k]);
        st.biases[0] = g.calibration.model.to_q()[9..12]
            .try_into()
            .unwrap_or(st.biases[0]);
        let refined = fit_family(&pos, Family::Full, &st, &bounds, LmMode::Subspace);
        let kept = refined.cost < from_start.cost;
        if kept {
            reached = refined;
        }
        global = Some(GlobalStage { kept, ..g });
    }
    let check = self_check(&pos, &reached.model, &bounds);
    let (family, family_reason) = match &check {
        Some(c) => (c.chosen, family_reason(c)),
        None => (
            Family::Full,
            "the logs are too short to hold poses out; the paper's 12 parameters are fitted \
             without a held-out check"
                .to_string(),
        ),
    };
    let mut fit = fit_family(&pos, family, &reached.model, &bounds, LmMode::Subspace);
    let (mut family, mut family_reason) = (family, family_reason);
    // do no harm: a model that carries the poses worse than a bias-only correction of
    // the same logs is not kept
    if family > Family::Bias {
        let bias = fit_family(&pos, Family::Bias, &start, &bounds, LmMode::Subspace);
        if pose_rms(&pos, &fit.model) > pose_rms(&pos, &bias.model) {
            family_reason = format!(
                "{} carried the poses worse than a bias-only correction, so bias only is kept",
                family.name()
            );
            family = Family::Bias;
            fit = bias;
        }
    }
    let chi = transition_chi(&pos, &fit.model);
    Ok(PoseRun {
        start,
        start_chi,
        from_start,
        global,
        check,
        family,
        family_reason,
        fit,
        transition_chi: chi,
        far: chi > FAR,
    })
}

/// Why the self-check chose its family, in words.
fn family_reason(c: &SelfCheck) -> String {
    format!("{}: {}", c.split, c.reason)
}

/// The global method on the first log in the wide box around the start, then LM.
fn global_stage(
    objs: &[Objective],
    start: &SessionModels,
    calib: &CalibOptions,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<GlobalStage> {
    let b0 = start.biases[0];
    let bias_half = b0
        .iter()
        .fold(WIDE_BIAS_DEG_S.to_radians(), |m, v| m.max(3.0 * v.abs()));
    let bounds = Bounds {
        p_half: WIDE_P,
        bias_half_rad_s: bias_half,
        center: start.q(0),
    };
    let method = match calib.method {
        crate::calibrate::Method::Imoa(s) => crate::calibrate::Method::ImoaLm(s, s.lm),
        crate::calibrate::Method::Lm(l) => crate::calibrate::Method::Lm(l),
        m => m,
    };
    let opts = CalibOptions {
        method,
        bounds,
        ..calib.clone()
    };
    let calibration = calibrate(&objs[0], &opts, observer)?;
    Ok(GlobalStage {
        calibration,
        bounds,
        kept: false,
    })
}

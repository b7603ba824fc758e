//! The library's front door: the work a user asks for, from settings to results and
//! files, which the command line and the Python package both call and only print or
//! wrap. Calibrate logs from their defaults ([`calibrate_with_settings`], what
//! `gyrocomp calibrate` runs), evaluate J ([`evaluate`]), apply a params.json to a log
//! file, read whole or streamed as it needs ([`files`]), survey it, also against a known
//! inclination ([`truth`]), with the settings checked once ([`settings`]) and
//! params.json typed ([`params`]).
//!
//! Calibrating: each log is prepared ([`crate::session`]: the clock fitted when its time stamps
//! jitter, the static poses found, the accelerometer calibrated from them), then the
//! logs get the objective they can support ([`prep::choose_objective`]): the
//! pose-to-pose objective when they rest in enough static poses ([`pose_path`]: one P
//! and G for every log, a bias per log, a global search when the start is far off, a
//! self-check that picks the model family the held-out data support), else the paper's
//! eq. 5 with the chosen method ([`crate::calibrate::calibrate`]). Everything that
//! happened is in the [`RealCalibration`] ([`outcome`]), and [`ParamsFile::of_real`] of it
//! is params.json ([`params`]).
//!
//! The parts, each importing only those listed before it: [`options`], [`limits`] (every
//! numeric option's range), [`params`] (params.json, typed), [`units`], [`apply`],
//! [`prep`], [`check`], [`pose_path`], [`stream`] (logs of any length), [`source`] (JSON
//! inputs from files or text), [`truth`] (a survey against a known inclination), [`files`] (a log file compensated or
//! surveyed, read whole or streamed as it needs), [`stations`] (a survey's options, stations
//! by depth), [`threads`] (the worker pool), [`settings`] (what a user asks `calibrate` for, with the
//! command line's defaults), [`evaluate`] (`objective` and `allan`'s computations).
//! [`calibrate_with_settings`] is what `gyrocomp calibrate` and the Python package's
//! `calibrate` run.

pub mod apply;
pub mod check;
pub mod evaluate;
pub mod files;
pub mod gravity;
pub mod limits;
pub mod options;
pub mod outcome;
pub mod params;
pub mod pose_path;
pub mod prep;
pub mod settings;
pub mod source;
pub mod stations;
pub mod stream;
pub mod threads;
pub mod timing;
pub mod truth;
pub mod units;

pub use gravity::{GravityCheck, PLAUSIBLE_P_GAIN};
pub use options::{GlobalSearch, ObjectiveChoice, ObjectiveKind, PipelineOptions};
pub use outcome::{LogReport, PoseCheck, RealCalibration};
pub use params::ParamsFile;
pub use settings::{
    CalibrateSettings, CheckedSettings, GravitySettings, OptimSettings, ReadSettings,
};
pub use source::{Params, Source};

use crate::calibrate::pose_fit::{q_identifiability, Family};
use crate::calibrate::{CalibOptions, Calibration, MethodKind};
use crate::error::{Error, Result};
use crate::imu::ImuLog;
use crate::model::ErrorModel;
use crate::objective::{Objective, PoseObjective, NG};
use crate::optim::HistoryPoint;
use crate::optim::Observer;
use crate::spelling::opt;
use pose_path::PoseRun;
use prep::{choose_objective, prepare_log_owned, PreparedLog};
use std::time::Instant;

/// Calibrate `logs` of one sensor (see the module docs).
pub fn calibrate_logs(logs: &[ImuLog], opts: &PipelineOptions) -> Result<RealCalibration> {
    calibrate_logs_observed(logs, opts, None)
}

/// [`calibrate_logs`] with an observer of the metaheuristic's iterations (eq. 5, or the
/// pose-to-pose global stage).
pub fn calibrate_logs_observed(
    logs: &[ImuLog],
    opts: &PipelineOptions,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<RealCalibration> {
    calibrate_owned(logs.to_vec(), opts, observer)
}

/// [`calibrate_logs_observed`] on logs it may keep: each is prepared in place (no copy
/// of its samples) and its samples are released as soon as its objective is built, so
/// that a log is held once, then only as the objective's track.
pub fn calibrate_owned(
    logs: Vec<ImuLog>,
    opts: &PipelineOptions,
    mut observer: Option<&mut (dyn Observer + Send)>,
) -> Result<RealCalibration> {
    let start = Instant::now();
    opts.calib.check()?;
    if logs.is_empty() {
        return Err(Error::bad_input("no log to calibrate"));
    }
    if logs.len() > crate::calibrate::pose_fit::MAX_SESSIONS {
        return Err(Error::bad_input(format!(
            "at most {} logs are calibrated together",
            crate::calibrate::pose_fit::MAX_SESSIONS
        )));
    }
    if !opts.sections.is_empty() && opts.sections.len() != logs.len() {
        return Err(Error::bad_input(format!(
            "{} sections files for {} logs: give one per log, in the logs' order, or none",
            opts.sections.len(),
            logs.len()
        )));
    }
    // the magnetometer gives the initial heading, which only the Earth rate sees
    let heading_matters = opts.gravity.latitude_deg.is_some() || opts.poses.latitude_deg.is_some();
    let mut prepared: Vec<PreparedLog> = logs
        .into_iter()
        .map(|mut l| {
            // no calibration reads the temperature or depth columns
            (l.temp_c, l.md) = (None, None);
            if !heading_matters {
                l.mag = None;
            }
            l
        })
        .enumerate()
        .map(|(i, l)| prepare_log_owned(l, &opts.for_log(i)))
        .collect::<Result<_>>()?;
    let (objective, reason) = choose_objective(&prepared, opts)?;
    let mut out = match objective {
        ObjectiveKind::Gravity => gravity(&mut prepared[0], opts, reason, observer.take())?,
        ObjectiveKind::Poses => poses(&mut prepared, opts, reason, observer.take())?,
    };
    out.elapsed_s = start.elapsed().as_secs_f64();
    out.calibration.elapsed_s = out.elapsed_s;
    Ok(out)
}

/// Calibrate `logs` as `gyrocomp calibrate` does with `settings`: the calibration, and
/// params.json's document (the calibration's, with the first log's name and eq. 5's
/// options). A calibration that is not a number (a degenerate log) is an error.
pub fn calibrate_with_settings(
    logs: &[ImuLog],
    settings: &CheckedSettings,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<(RealCalibration, ParamsFile)> {
    calibrate_with_settings_owned(logs.to_vec(), settings, observer)
}

/// [`calibrate_with_settings`] on logs it may keep ([`calibrate_owned`]: each log held
/// once, its samples released once its objective is built).
pub fn calibrate_with_settings_owned(
    logs: Vec<ImuLog>,
    settings: &CheckedSettings,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<(RealCalibration, ParamsFile)> {
    let opts = settings.pipeline_options(&logs)?;
    let first = logs.first().map(ImuLog::name).unwrap_or_default();
    let seconds: f64 = logs.iter().map(ImuLog::duration).sum();
    let r = calibrate_owned(logs, &opts, observer)?;
    if !(r.calibration.model.is_finite() && r.calibration.objective.is_finite()) {
        return Err(Error::bad_input(format!(
            "{first}: the calibration is not a number (a degenerate log): nothing written"
        )));
    }
    // the readers' plausibility, on writing: a file `compensate` would refuse is not written
    if let Err(e) = r.calibration.model.check_plausible() {
        return Err(Error::bad_input(format!(
            "{first}: the calibration is not a gyro's ({e}); nothing written: check the \
             gyro's unit ({}) and that the log rests between its moves",
            opt("gyro_unit")
        )));
    }
    refuse_when_nothing_is_determined(&r, &first, seconds)?;
    let mut r = r;
    let limit = settings.optim.time_limit_s();
    if r.elapsed_s >= limit {
        r.warnings.push(format!(
            "the calibration stopped at its time limit of {limit} s ({}): the result is the \
             best found by then",
            opt("max_time_s")
        ));
    }
    let doc = ParamsFile {
        log: Some(first),
        objective_options: Some(settings.gravity_objective.to_json()),
        ..ParamsFile::of_real(&r)
    };
    Ok((r, doc))
}

/// A calibration that learned nothing is not written: the paper's objective determined
/// none of the 12 directions, no static pose gives the bias, and the held-out check did
/// not fall back to a simpler model (a 10-sample log, say). Writing it would hand the user
/// the nominal model dressed as a calibration.
fn refuse_when_nothing_is_determined(r: &RealCalibration, first: &str, seconds: f64) -> Result<()> {
    let fell_back = r
        .gravity_check
        .as_ref()
        .is_some_and(|g| g.written != gravity::Written::Calibration);
    let nothing = r.objective == ObjectiveKind::Gravity
        && r.calibration.identifiability.identifiable == 0
        && !fell_back
        && r.logs.iter().all(|l| l.statics.is_empty());
    if !nothing {
        return Ok(());
    }
    Err(Error::bad_input(format!(
        "{first}: the log ({seconds:.1} s) determines none of the 12 parameter directions and \
         has no static pose: there is nothing to calibrate, and nothing was written. A \
         calibration needs static poses (3 or more for the pose-to-pose objective, each at \
         least 0.5 s) or turns about a horizontal axis that gravity sees; a multi-axis log \
         (`gyrocomp simulate multiaxis`) determines all 12"
    )))
}

/// params.json's text: the document, pretty-printed ([`ParamsFile::to_text`]).
pub fn params_text(doc: &ParamsFile) -> Result<Vec<u8>> {
    doc.to_text()
}

/// The paper's objective on the prepared log, with its held-out check
/// ([`gravity::gravity_calibration`]).
fn gravity(
    log: &mut PreparedLog,
    opts: &PipelineOptions,
    reason: String,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<RealCalibration> {
    let (calibration, check, extra, timing) = gravity::gravity_calibration(log, opts, observer)?;
    let mut report = log_report(
        log,
        calibration.model.to_q()[9..12]
            .try_into()
            .unwrap_or([0.0; 3]),
        None,
    );
    report.warnings.extend(extra);
    report.warnings.extend(at_the_box_edge(&calibration));
    Ok(RealCalibration {
        objective: ObjectiveKind::Gravity,
        objective_reason: reason,
        warnings: report.warnings.clone(),
        accel: log.accel.clone(),
        logs: vec![report],
        calibration,
        poses: None,
        gravity_check: Some(check),
        timing: Some(timing),
        elapsed_s: 0.0,
    })
}

/// A written parameter this close to its search box's edge (a fraction of the
/// half-width) is reported: the box, not the log, may have set it.
pub const BOX_EDGE: f64 = 0.98;

/// A warning naming every parameter of `c` on (or beyond) [`BOX_EDGE`] of its box.
fn at_the_box_edge(c: &Calibration) -> Option<String> {
    let q = c.model.to_q();
    let half = c.bounds.half_widths();
    let edge: Vec<String> = (0..q.len())
        .filter(|&k| half[k] > 0.0 && ((q[k] - c.bounds.center[k]) / half[k]).abs() >= BOX_EDGE)
        .map(|k| {
            let (v, h) = if k >= 9 {
                (q[k].to_degrees(), half[k].to_degrees())
            } else {
                (q[k], half[k])
            };
            let unit = if k >= 9 { " deg/s" } else { "" };
            let centre = if k >= 9 {
                c.bounds.center[k].to_degrees()
            } else {
                c.bounds.center[k]
            };
            format!(
                "{} = {v:.4}{unit} (box {centre:.4} ± {h:.4})",
                crate::model::Q_NAMES[k]
            )
        })
        .collect();
    (!edge.is_empty()).then(|| {
        format!(
            "box: {} on the edge of the search box: the box, not the log, may have set it; \
             widen it ({}, {}) and compare",
            edge.join(", "),
            opt("p_half_width"),
            opt("bias_half_width")
        )
    })
}

/// The pose-to-pose calibration of every log.
fn poses(
    logs: &mut [PreparedLog],
    opts: &PipelineOptions,
    reason: String,
    observer: Option<&mut (dyn Observer + Send)>,
) -> Result<RealCalibration> {
    let mut objs: Vec<Objective> = Vec::with_capacity(logs.len());
    let mut timing = None;
    for l in logs.iter_mut() {
        // the declared timing: the pose objective integrates from rest to rest, which no
        // shift in time changes, so it cannot fit a lag (super::timing)
        let period = crate::imu::median_step(&l.prepared.log.t);
        let t = gravity::declared_timing(
            opts,
            period,
            format!(
                "as declared ({}, {}): the pose-to-pose objective integrates from rest to \
                 rest, which no lag changes, so it cannot fit one",
                opt("gyro_timing"),
                opt("gyro_delay_ms")
            ),
        );
        crate::imu::retime_gyro(&mut l.prepared.log, t.lag_s);
        timing.get_or_insert(t);
        objs.push(l.pose_objective(&opts.poses)?);
        // the pose objective holds its poses' statistics and its transitions' samples
        l.prepared.log.release();
    }
    let logs = &*logs;
    let global = CalibOptions {
        budget: opts.global_budget(),
        ..opts.calib.clone()
    };
    let run = pose_path::run(&objs, &global, opts.search, observer)?;
    let pos: Vec<&PoseObjective> = objs.iter().filter_map(|o| o.poses()).collect();
    let m = &run.fit.model;
    let mut warnings = Vec::new();
    let mut reports = Vec::new();
    for (s, (log, po)) in logs.iter().zip(&pos).enumerate() {
        let raw = pose_check(po, &ErrorModel::nominal().to_q(), &[0.0; NG]);
        let cal = pose_check(po, &m.q(s), &m.g);
        let r = log_report(log, m.biases[s], Some((raw, cal)));
        warnings.extend(r.warnings.iter().map(|w| format!("{}: {w}", r.log)));
        reports.push(r);
    }
    warnings.extend(trust_warnings(&run, logs.len()));
    let calibration = pose_calibration(&run, &pos, &opts.calib);
    Ok(RealCalibration {
        objective: ObjectiveKind::Poses,
        objective_reason: reason,
        calibration,
        accel: logs[0].accel.clone(),
        logs: reports,
        poses: Some(run),
        gravity_check: None,
        timing,
        warnings,
        elapsed_s: 0.0,
    })
}

/// The warnings of the pose-to-pose stages, one line each.
fn trust_warnings(run: &PoseRun, n_logs: usize) -> Vec<String> {
    let mut w = Vec::new();
    if run.far {
        w.push(format!(
            "the calibrated gyro leaves the poses {:.1} times the noise floor apart that \
             the log's static poses predict: the log carries errors the model does not have \
             (accelerometer misalignment, motion at the pose edges) or a minimum was missed; \
             the self-check's held-out numbers say what the calibration is worth",
            run.transition_chi
        ));
    }
    if let Some(g) = &run.global {
        if g.kept {
            w.push(format!(
                "LM from the start (P = I, bias from the static poses) left the poses far \
                 from their noise floor (the start: {:.0} times it): the global search over a \
                 wide box ({} then LM) found the calibration",
                run.start_chi,
                g.calibration.method.label()
            ));
        }
    }
    if run.check.is_none() {
        w.push(
            "too few poses to hold any out: the model is fitted without a held-out check".into(),
        );
    } else if n_logs == 1 && run.family > Family::Bias {
        w.push(
            "one log shows whether P fits it, not whether P carries over to the next \
             session (the turn-on bias changes, and P may too): calibrate two logs of the \
             sensor together to check that"
                .into(),
        );
    }
    w
}

/// How model `q`, `g` checks against a log's own poses and turns.
pub fn pose_check(po: &PoseObjective, q: &[f64; 12], g: &[f64; NG]) -> PoseCheck {
    let angles = po.transition_angles(q, g);
    let rms = (angles.iter().map(|a| a * a).sum::<f64>() / angles.len().max(1) as f64).sqrt();
    let max_static = po
        .static_rates(q, g)
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let ints = po.turn_integrals(q, g);
    let turn_integrals_deg: Vec<f64> = po
        .turns
        .iter()
        .zip(&ints)
        .map(|(t, i)| i[t.turn.axis].to_degrees())
        .collect();
    let worst = po
        .turns
        .iter()
        .zip(&turn_integrals_deg)
        .map(|(t, i)| {
            let a = t.turn.angle_rad.to_degrees();
            100.0 * (i.abs() - a).abs() / a
        })
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    PoseCheck {
        pose_rms_deg: rms.to_degrees(),
        max_static_deg_s: max_static.to_degrees(),
        turn_integrals_deg,
        worst_turn_error_pct: worst,
    }
}

/// The first log's calibration, as params.json's core holds it.
fn pose_calibration(run: &PoseRun, pos: &[&PoseObjective], calib: &CalibOptions) -> Calibration {
    let m = &run.fit.model;
    let q = m.q(0);
    let model = ErrorModel::from_q(&q);
    let model = if run.family.fits_g() {
        model.with_g(&m.g)
    } else {
        model
    };
    let (mut evaluations, mut iterations) = (0u64, 0u64);
    let mut history: Vec<HistoryPoint> = Vec::new();
    let mut method = MethodKind::Lm;
    if let Some(g) = &run.global {
        evaluations += g.calibration.evaluations;
        iterations += g.calibration.iterations;
        history = g.calibration.history.clone();
        if g.kept {
            method = g.calibration.method;
        }
    }
    for f in [&run.from_start, &run.fit] {
        evaluations += f.evaluations;
        iterations += f.iterations as u64;
    }
    let objective = pos[0].eval_reference(&q, &m.g);
    history.push(HistoryPoint {
        iter: iterations,
        evals: evaluations,
        best_f: objective,
    });
    Calibration {
        method,
        seed: calib.seed,
        model,
        objective_initial: pos[0].eval_reference(&ErrorModel::nominal().to_q(), &[0.0; NG]),
        objective,
        evaluations,
        iterations,
        elapsed_s: 0.0,
        bounds: calib.bounds,
        identifiability: q_identifiability(
            pos,
            m,
            &calib.bounds,
            calib.ident_threshold,
            run.family.fits_g(),
        )
        .0,
        history,
        nuisance: [0.0; crate::objective::NNUIS],
    }
}

/// One log's report.
fn log_report(
    log: &PreparedLog,
    bias: [f64; 3],
    checks: Option<(PoseCheck, PoseCheck)>,
) -> LogReport {
    let c = &log.prepared.clock;
    let clock = serde_json::json!({
        "applied": c.applied,
        "uniform": c.uniform,
        "rate_hz": c.rate_hz,
        "period_s": c.period_s,
        "jitter_rms_s": c.jitter_rms_s,
        "jitter_max_s": c.jitter_max_s,
        "gaps": c.gaps,
        "missing_samples": c.missing_samples,
    });
    let accel = match (&log.prepared.accel, &log.accel) {
        (Some(fit), _) => serde_json::to_value(fit).unwrap_or_default(),
        (None, Some(m)) => serde_json::json!({"model": m, "given": true}),
        (None, None) => serde_json::Value::Null,
    };
    let (raw, calibrated) = match checks {
        Some((r, c)) => (Some(r), Some(c)),
        None => (None, None),
    };
    LogReport {
        log: log.name.clone(),
        bias_rad_s: bias,
        clock,
        statics: log.static_summaries(),
        accel,
        raw,
        calibrated,
        warnings: log.prepared.warnings.clone(),
    }
}

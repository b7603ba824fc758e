//! Applying a calibration to a log: what `gyrocomp compensate` and `survey` run before
//! they use the gyro.
//!
//! The log's clock is analysed and, when its steps jitter around a uniform rate, the
//! fitted clock replaces the times ([`crate::session::clock`]); the accelerometer block of
//! the params file, when there is one, calibrates the accelerometer; with `rebias` the
//! gyro bias is re-estimated from the log's own static intervals with P and G kept
//! ([`crate::objective::rebias`]): the turn-on bias of a MEMS gyro changes from one
//! session to the next, its P does not.

use super::options::PipelineOptions;
use crate::error::{Error, Result};
use crate::imu::{median_step, retime_gyro, GyroLag, ImuLog};
use crate::model::ErrorModel;
use crate::objective::{pose_stats, rebias};
use crate::session::{prepare_owned, AccelModel, ClockOptions, PrepareOptions, StaticOptions};
use crate::spelling::opt;
use std::path::Path;

/// How a calibration is applied.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ApplyOptions {
    /// The clock step.
    pub clock: ClockOptions,
    /// The static detection (for `rebias`).
    pub statics: StaticOptions,
    /// Re-estimate the bias from the log's static intervals.
    pub rebias: bool,
    /// Leave the accelerometer as it is even when the params file has an `accel` block.
    pub no_accel: bool,
    /// Latitude for the Earth rate in the rebias (its vertical component), deg.
    pub latitude_deg: Option<f64>,
    /// The gyro's timing the calibration found (params.json's `gyro_timing`): the gyro
    /// is re-timed into gyrocomp's convention, aligned with the accelerometer.
    pub timing: GyroLag,
}

/// A log ready for the model, and the model.
#[derive(Clone, Debug)]
pub struct Applied {
    /// The log on its (possibly fitted) clock with its accelerometer calibrated.
    pub log: ImuLog,
    /// The model (its bias re-estimated with `rebias`).
    pub model: ErrorModel,
    /// What was done, one line each (the accelerometer, the rebias).
    pub notes: Vec<String>,
    /// The clock step's lines (the fit, the gaps) and what may be wrong, one line each.
    pub warnings: Vec<String>,
}

/// The `accel` block of a params file (`None` when absent or null; [`accel_block`]).
pub fn load_accel(path: &Path) -> Result<Option<AccelModel>> {
    accel_block(&read_json(path)?, &path.display().to_string())
}

/// The `accel` block of a document named `name` (`None` when absent or null); a document
/// that is an accelerometer model itself (what `calibrate-accel` writes) is its own block.
pub fn accel_block(doc: &serde_json::Value, name: &str) -> Result<Option<AccelModel>> {
    let block = match doc.get("accel") {
        Some(b) => b.clone(),
        None if doc.get("form").is_some() => doc.clone(),
        None => return Ok(None),
    };
    if block.is_null() {
        return Ok(None);
    }
    let m: AccelModel = serde_json::from_value(block).map_err(|e| {
        Error::bad_input(format!(
            "{name}: the accel block is not an accelerometer model: {e}"
        ))
    })?;
    Ok(Some(m))
}

/// A JSON file, or an error naming it.
pub fn read_json(path: &Path) -> Result<serde_json::Value> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, "cannot read", e))?;
    serde_json::from_str(&text)
        .map_err(|e| Error::bad_input(format!("{}: not JSON: {e}", path.display())))
}

/// Apply `model` (and the accelerometer model `accel`) to `log` as the module docs say.
pub fn apply_calibration(
    log: &ImuLog,
    model: &ErrorModel,
    accel: Option<&AccelModel>,
    opts: &ApplyOptions,
) -> Result<Applied> {
    apply_calibration_owned(log.clone(), model, accel, opts)
}

/// [`apply_calibration`] on a log it may keep (changed in place: no copy of the samples).
pub fn apply_calibration_owned(
    log: ImuLog,
    model: &ErrorModel,
    accel: Option<&AccelModel>,
    opts: &ApplyOptions,
) -> Result<Applied> {
    let name = log.name();
    let popts = PrepareOptions {
        clock: opts.clock.clone(),
        statics: opts.statics.clone(),
        no_accel_fit: true,
        ..PrepareOptions::default()
    };
    let mut prepared = prepare_owned(log, &popts)?;
    let mut notes = Vec::new();
    let mut warnings: Vec<String> = Vec::new();
    // the clock step's own lines say when the fitted clock replaced the times
    warnings.extend(
        prepared
            .warnings
            .iter()
            .filter(|w| w.starts_with("clock:"))
            .cloned(),
    );
    let mut out = std::mem::take(&mut prepared.log);
    if !opts.timing.is_none() {
        let period = median_step(&out.t);
        let lag = opts.timing.lag_s(period);
        retime_gyro(&mut out, lag);
        notes.push(timing_note(&opts.timing, lag));
    }
    let (accel, accel_notes) = accel_choice(accel, opts);
    if let Some(a) = accel {
        a.apply_in_place(&mut out);
    }
    notes.extend(accel_notes);
    let mut model = *model;
    if opts.rebias {
        let spans = super::prep::static_spans(&prepared);
        let poses: Vec<_> = spans
            .iter()
            .filter(|s| s.end >= s.start + 2)
            .map(|s| pose_stats(&out, *s, opts.latitude_deg, 0.0))
            .collect();
        let q = model.to_q();
        let p: [f64; 9] = core::array::from_fn(|k| q[k]);
        let g = model.g_vec();
        let Some(b) = rebias(&poses, &p, &g) else {
            return Err(Error::bad_input(format!(
                "{}: {} needs static intervals in the log, and none was found",
                name,
                opt("rebias")
            )));
        };
        let old = [q[9], q[10], q[11]];
        model.bias = nalgebra::Vector3::from(b);
        let secs: f64 = poses
            .iter()
            .map(|p| out.t[p.span.end - 1] - out.t[p.span.start])
            .sum();
        notes.push(format!(
            "rebias: bias re-estimated from {} static intervals ({secs:.1} s): [{:+.4} {:+.4} \
             {:+.4}] deg/s (params file: [{:+.4} {:+.4} {:+.4}])",
            poses.len(),
            b[0].to_degrees(),
            b[1].to_degrees(),
            b[2].to_degrees(),
            old[0].to_degrees(),
            old[1].to_degrees(),
            old[2].to_degrees()
        ));
    }
    Ok(Applied {
        log: out,
        model,
        notes,
        warnings,
    })
}

/// The accelerometer model to apply (the params file's, unless `no_accel`) and the note
/// that says what was done.
pub fn accel_choice<'a>(
    accel: Option<&'a AccelModel>,
    opts: &ApplyOptions,
) -> (Option<&'a AccelModel>, Vec<String>) {
    match (accel, opts.no_accel) {
        (Some(a), false) => (
            Some(a),
            vec!["accel: the params file's accelerometer calibration is applied".into()],
        ),
        (Some(_), true) => (
            None,
            vec![format!("accel: left uncalibrated ({})", opt("no_accel"))],
        ),
        (None, _) => (None, Vec::new()),
    }
}

impl ApplyOptions {
    /// The apply options matching a calibration's preparation (clock, statics).
    pub fn from_pipeline(p: &PipelineOptions) -> Self {
        Self {
            clock: p.prepare.clock.clone(),
            statics: p.prepare.statics.clone(),
            latitude_deg: p.poses.latitude_deg,
            ..Self::default()
        }
    }
}

/// The note of a log whose gyro was re-timed by `lag_s` (the params file's `timing`), on
/// the whole-log path and the streamed one.
pub(crate) fn timing_note(timing: &GyroLag, lag_s: f64) -> String {
    format!(
        "timing: the gyro re-timed by {:.3} ms (the {} convention, a delay of {:.3} ms): \
         sample k is now the mean rate over [t_k, t_k+1], aligned with the accelerometer",
        lag_s * 1e3,
        timing.convention.name(),
        timing.delay_s * 1e3
    )
}

//! What `gyrocomp objective` and `gyrocomp allan` compute, for the command line and the
//! Python package alike: J of a log under a model ([`evaluate_objective`]) and a stretch
//! of a log by time ([`log_span`]).

use super::apply::{apply_calibration, ApplyOptions};
use super::options::{ObjectiveChoice, PipelineOptions};
use super::prep::prepare_log;
use super::settings::GravitySettings;
use super::source::{Params, Source};
use crate::error::{Error, Result};
use crate::imu::{ImuLog, MIN_SAMPLES};
use crate::model::ErrorModel;
use crate::objective::{Objective, NNUIS};
use crate::spelling::opt;

/// What to evaluate: which objective, eq. 5's options, the pose objective's sections.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjectiveSettings {
    /// Eq. 5, pose to pose, or auto: the one the params document records
    /// (`objective.kind`), eq. 5 without one.
    pub objective: ObjectiveChoice,
    /// Eq. 5's options (the latitude is the pose objective's too).
    pub gravity: GravitySettings,
    /// The sections of the pose objective.
    pub sections: Option<Source>,
}

/// J of a log under a model.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectiveValue {
    /// J, deg.
    pub objective_deg: f64,
    /// `eq. 5` or `pose to pose`.
    pub kind: &'static str,
    /// What it averages: `epochs` or `transitions`.
    pub what: &'static str,
    /// How many.
    pub items: usize,
    /// The log's name.
    pub log: String,
    /// The log's samples (after the preparation).
    pub samples: usize,
}

impl ObjectiveValue {
    /// `gyrocomp objective --json`'s document.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({ "objective_deg": self.objective_deg, "objective": self.kind,
            self.what: self.items })
    }
}

/// J of `raw` under the model of `params` (the nominal model without), as `gyrocomp
/// objective` evaluates it: with a params document, on the log as the calibration saw it
/// (its clock decision and accelerometer block applied, LM's nuisance values), so that
/// params.json's `objective_deg` is reproduced. The objective's and the preparation's
/// warnings go to `warn` as they come (before an error they may explain).
pub fn evaluate_objective(
    raw: &ImuLog,
    params: Option<&Params>,
    s: &ObjectiveSettings,
    warn: &mut dyn FnMut(&str),
) -> Result<ObjectiveValue> {
    let model = params.map_or_else(ErrorModel::nominal, |p| p.model);
    let poses = match s.objective {
        ObjectiveChoice::Poses => true,
        ObjectiveChoice::Gravity => false,
        // the objective the params file records
        ObjectiveChoice::Auto => params.is_some_and(|p| {
            p.file.objective.as_ref().map(|o| o.kind) == Some(super::options::ObjectiveKind::Poses)
        }),
    };
    if poses {
        return pose_objective(raw, params, &model, s, warn);
    }
    if s.sections.is_some() {
        return Err(Error::bad_input(format!(
            "{} belongs to the pose objective: add {} (or drop it)",
            opt("sections"),
            opt("objective").is("poses")
        )));
    }
    let (mut log, nuisance) = match params {
        Some(p) => {
            let accel = p.accel()?;
            let apply = ApplyOptions {
                timing: p.timing()?,
                ..ApplyOptions::default()
            };
            let applied = apply_calibration(raw, &model, accel.as_ref(), &apply)?;
            (applied.log, nuisance_of(&p.file))
        }
        // no params: the clock decision `calibrate` would make (a jittery host clock
        // fitted), nothing else
        None => (
            apply_calibration(raw, &model, None, &ApplyOptions::default())?.log,
            [0.0; NNUIS],
        ),
    };
    // as `calibrate` prepares a log: its single-sample spikes repaired
    if let (_, Some(w)) = crate::objective::faults::repair_spikes(&mut log) {
        warn(&format!("faults: {w}"));
    }
    let log = &log;
    let obj = Objective::new(log, &s.gravity.options())?;
    obj.warnings().iter().for_each(|w| warn(w));
    let q = model.to_q();
    let j = if nuisance == [0.0; NNUIS] {
        obj.eval(&q)
    } else {
        obj.eval_with_nuisance(&q, &nuisance)
    };
    finite(ObjectiveValue {
        objective_deg: j.to_degrees(),
        kind: "eq. 5",
        what: "epochs",
        items: obj.epochs().len(),
        log: log.name(),
        samples: log.len(),
    })
}

/// The pose-to-pose objective of a log under a model (with its G), on the log prepared
/// as `calibrate` prepares it: the clock decision, the params file's accelerometer block
/// (fitted from the poses when the file has none), the statics or the given sections.
fn pose_objective(
    raw: &ImuLog,
    params: Option<&Params>,
    model: &ErrorModel,
    s: &ObjectiveSettings,
    warn: &mut dyn FnMut(&str),
) -> Result<ObjectiveValue> {
    let mut opts = PipelineOptions::default();
    if let Some(src) = &s.sections {
        opts.prepare.sections = Some(src.sections(raw.len())?);
    }
    if let Some(p) = params {
        opts.accel = p.accel()?;
    }
    opts.poses.latitude_deg = s.gravity.latitude_deg;
    let pl = prepare_log(raw, &opts)?;
    pl.prepared.warnings.iter().for_each(|w| warn(w));
    let obj = pl.pose_objective(&opts.poses)?;
    let po = obj
        .poses()
        .ok_or_else(|| Error::Internal("the pose objective has no poses".into()))?;
    if po.transitions.is_empty() {
        return Err(Error::bad_input(format!(
            "{}: no pose-to-pose transition to evaluate ({} static poses found): give \
             {}, or use {}",
            raw.name(),
            pl.poses.len(),
            opt("sections"),
            opt("objective").is("eq5")
        )));
    }
    let j = po.eval_reference(&model.to_q(), &model.g_vec());
    finite(ObjectiveValue {
        objective_deg: j.to_degrees(),
        kind: "pose to pose",
        what: "transitions",
        items: po.transitions.len(),
        log: pl.prepared.log.name(),
        samples: pl.prepared.log.len(),
    })
}

/// The value, refusing a NaN.
fn finite(v: ObjectiveValue) -> Result<ObjectiveValue> {
    if v.objective_deg.is_finite() {
        Ok(v)
    } else {
        Err(Error::bad_input(format!(
            "{}: the objective is not a number under this model (a degenerate log or model)",
            v.log
        )))
    }
}

/// LM's nuisance values stored in a params file (zeros when absent or implausible): the
/// initial attitude offset about body x and y (deg) and the reference offset (mg).
fn nuisance_of(file: &super::params::ParamsFile) -> [f64; NNUIS] {
    let num = |v: f64| {
        if v.is_finite() && v.abs() < 1e3 {
            v
        } else {
            0.0
        }
    };
    let mut n = [0.0; NNUIS];
    if let Some(a) = file.initial_attitude_offset_deg {
        for (k, v) in a.iter().enumerate() {
            n[k] = num(*v).to_radians();
        }
    }
    if let Some(a) = file.reference_offset_mg {
        for (k, v) in a.iter().enumerate() {
            n[2 + k] = num(*v) * 1e-3;
        }
    }
    n
}

/// The samples of `log` from `start_s` to `end_s` after its first sample (`gyrocomp
/// allan --start-s --end-s`); the whole log when both are `None`.
pub fn log_span(log: ImuLog, start_s: Option<f64>, end_s: Option<f64>) -> Result<ImuLog> {
    if start_s.is_none() && end_s.is_none() {
        return Ok(log);
    }
    let (t0, dur) = (log.t[0], log.duration());
    let (s0, s1) = (start_s.unwrap_or(0.0), end_s.unwrap_or(dur));
    if !(s0.is_finite() && s1.is_finite() && 0.0 <= s0 && s0 < s1) {
        return Err(Error::bad_input(format!(
            "{} / {}: expected 0 <= start < end (the log lasts {dur:.3} s)",
            opt("start_s").is(&s0.to_string()),
            opt("end_s").is(&s1.to_string())
        )));
    }
    let lo = log.t.partition_point(|&t| t - t0 < s0);
    let hi = log.t.partition_point(|&t| t - t0 <= s1);
    if hi < lo + MIN_SAMPLES {
        return Err(Error::bad_input(format!(
            "{}: {s0}-{s1} s holds {} samples, fewer than {}",
            log.name(),
            hi.saturating_sub(lo),
            MIN_SAMPLES
        )));
    }
    Ok(log.slice(lo..hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{multiaxis, MultiaxisParams};

    #[test]
    fn the_nominal_objective_and_a_span() {
        let sim = multiaxis::simulate(&MultiaxisParams::default(), 1).unwrap();
        let v =
            evaluate_objective(&sim.log, None, &ObjectiveSettings::default(), &mut |_| {}).unwrap();
        assert_eq!(v.kind, "eq. 5");
        assert!(v.objective_deg > 0.0 && v.items > 0);
        assert_eq!(v.to_json()["epochs"], v.items);
        let with_sections = ObjectiveSettings {
            sections: Some(Source::Text {
                name: "s".into(),
                text: "{}".into(),
            }),
            ..ObjectiveSettings::default()
        };
        let e = evaluate_objective(&sim.log, None, &with_sections, &mut |_| {}).unwrap_err();
        assert!(e.to_string().contains("option `objective=poses`"), "{e}");
        let n = sim.log.len();
        let part = log_span(sim.log.clone(), Some(1.0), Some(3.0)).unwrap();
        assert!(part.len() < n && part.len() >= MIN_SAMPLES);
        assert_eq!(log_span(sim.log.clone(), None, None).unwrap().len(), n);
        assert!(log_span(sim.log, Some(3.0), Some(1.0)).is_err());
    }
}

//! `objective`, `compensate`, `survey` and `allan`: a model applied to a log, and the
//! noise of a log.

use crate::log::{Log, Logs};
use crate::util::{gravity_settings, source, to_object, Kw, OrPy};
use gyrocomp::imu::ImuLog;
use gyrocomp::workflow::apply::{Applied, ApplyOptions};
use gyrocomp::workflow::evaluate::{evaluate_objective, log_span, ObjectiveSettings};
use gyrocomp::workflow::ObjectiveChoice;
use gyrocomp::workflow::Params;
use gyrocomp::session::ClockMode;
use gyrocomp::session::ClockOptions;
use gyrocomp::survey::{compare_at_rest, depth_csv, to_csv, SurveyOptions};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The one log `obj` names (a Log or a path).
fn one_log<'py>(obj: &Bound<'py, PyAny>, kw: &mut Kw<'py>) -> PyResult<Logs<'py>> {
    if obj.is_instance_of::<pyo3::types::PyList>() || obj.is_instance_of::<pyo3::types::PyTuple>() {
        return Err(PyValueError::new_err(
            "expected one log (a Log or a path), got a sequence",
        ));
    }
    crate::log::logs(obj, kw)
}

/// J of a log under a model, as ``gyrocomp objective --json`` reports it.
///
/// ``params`` (a Calibration, a params.json path or a dict; None: the nominal model,
/// i.e. the raw gyro). With params, J is evaluated on the log as the calibration saw it
/// (its clock decision and accelerometer block applied, LM's nuisance values), so that a
/// calibration's ``objective_deg`` is reproduced. Options: ``objective`` "auto" (the one
/// the params record) | "eq5" | "poses", ``sections`` (the pose objective's), eq. 5's
/// ``epoch_every``, ``accel_window``, ``static_only``, ``aggregate``, ``align_window``,
/// ``no_mag``, ``latitude``, ``residual_floor``, and the reading options for a path.
///
/// Returns ``{"objective_deg", "objective", "epochs" | "transitions", "log", "samples",
/// "warnings"}``.
#[pyfunction]
#[pyo3(signature = (log, params=None, **options))]
pub fn objective<'py>(
    py: Python<'py>,
    log: &Bound<'py, PyAny>,
    params: Option<&Bound<'py, PyAny>>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut kw = Kw::new("objective", options)?;
    let which = kw.choice("objective", ObjectiveChoice::Auto)?;
    let sections = kw
        .raw("sections")?
        .map(|s| source(&s, "<sections>"))
        .transpose()?;
    let s = ObjectiveSettings {
        objective: which,
        gravity: gravity_settings(&mut kw)?,
        sections,
    };
    let logs = one_log(log, &mut kw)?;
    kw.finish()?;
    let params = params.map(crate::util::params).transpose()?;
    let mut warnings = Vec::new();
    let raw = &logs.slice()[0];
    let v = py
        .detach(|| {
            evaluate_objective(raw, params.as_ref(), &s, &mut |w| {
                warnings.push(w.to_string())
            })
        })
        .py()?;
    let mut doc = v.to_json();
    doc["log"] = serde_json::json!(v.log);
    doc["samples"] = serde_json::json!(v.samples);
    doc["warnings"] = serde_json::json!(warnings);
    to_object(py, &doc)
}

/// How a params input is applied (``clock``, ``rebias``, ``no_accel``, ``latitude``).
fn apply_options(kw: &mut Kw<'_>) -> PyResult<ApplyOptions> {
    let clock = kw.choice("clock", ClockMode::Auto)?;
    Ok(ApplyOptions {
        clock: ClockOptions {
            mode: clock,
            ..ClockOptions::default()
        },
        rebias: kw.or("rebias", false)?,
        no_accel: kw.or("no_accel", false)?,
        latitude_deg: kw.get("latitude")?,
        ..ApplyOptions::default()
    })
}

/// The log with the params applied (clock, accel block, rebias), as ``gyrocomp
/// compensate`` and ``survey`` apply a params file (the library's
/// [`gyrocomp::workflow::source::apply_params`], the command line's too).
fn applied(
    raw: &ImuLog,
    params: Option<&Params>,
    opts: &ApplyOptions,
) -> gyrocomp::Result<Applied> {
    gyrocomp::workflow::source::apply_params(raw.clone(), params, opts)
}

/// A compensated log: what ``gyrocomp compensate`` writes, and what it did.
#[pyclass(name = "Compensated", module = "gyrocomp", frozen)]
pub struct Compensated {
    log: Py<Log>,
    model: serde_json::Value,
    notes: Vec<String>,
    warnings: Vec<String>,
}

#[pymethods]
impl Compensated {
    /// The compensated log (gyro compensated, accelerometer calibrated when the params
    /// have an accelerometer block, times on the fitted clock when it was applied).
    #[getter]
    fn log(&self, py: Python<'_>) -> Py<Log> {
        self.log.clone_ref(py)
    }

    /// Sample times, s (a read-only view of ``log.t``).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.log.bind(py).getattr("t")
    }

    /// Compensated gyro rates, rad/s (n, 3) (a read-only view of ``log.gyro``).
    #[getter]
    fn gyro<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.log.bind(py).getattr("gyro")
    }

    /// Accelerometer, m/s^2 (n, 3) (a read-only view of ``log.accel``).
    #[getter]
    fn accel<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.log.bind(py).getattr("accel")
    }

    /// The model applied (its bias re-estimated with ``rebias``): P, bias_rad_s, q, ...
    #[getter]
    fn model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_object(py, &self.model)
    }

    /// What was done, one line each (the accelerometer, the rebias).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.notes.iter().map(|n| crate::util::spelled(n)).collect()
    }

    /// The clock step's lines and what may be wrong, one line each.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.iter().map(|w| crate::util::spelled(w)).collect()
    }

    /// Write the compensated log as ``gyrocomp compensate --out`` does.
    fn write_csv(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let log = self.log.bind(py).get();
        py.detach(|| gyrocomp::imu::write_csv(&path, &log.log)).py()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!("Compensated({})", self.log.bind(py).get().repr())
    }
}

/// Apply a calibration to a log's gyro, as ``gyrocomp compensate`` does: the log on its
/// clock (fitted when the times jitter), the params' accelerometer block applied, the
/// gyro compensated: omega = P (raw - bias - G f).
///
/// ``params`` is a Calibration, a params.json path (or truth.json, or any JSON with P and
/// bias_rad_s, or q) or a dict. Options: ``rebias`` (re-estimate the bias from the log's
/// own static intervals, P and G kept), ``no_accel``, ``clock`` "auto" | "as-is" | "fit",
/// ``latitude`` (deg, for the rebias), and the reading options for a path.
#[pyfunction]
#[pyo3(signature = (log, params, **options))]
pub fn compensate(
    py: Python<'_>,
    log: &Bound<'_, PyAny>,
    params: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Compensated> {
    let mut kw = Kw::new("compensate", options)?;
    let opts = apply_options(&mut kw)?;
    let logs = one_log(log, &mut kw)?;
    kw.finish()?;
    let params = crate::util::params(params)?;
    let raw = &logs.slice()[0];
    let ap = py
        .detach(|| -> gyrocomp::Result<Applied> {
            let mut ap = applied(raw, Some(&params), &opts)?;
            let ImuLog { gyro, accel, .. } = &mut ap.log;
            ap.model.compensate_all(gyro, accel);
            Ok(ap)
        })
        .py()?;
    let model = serde_json::to_value(ap.model.to_json())
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(Compensated {
        log: Py::new(py, Log { log: ap.log })?,
        model,
        notes: ap.notes,
        warnings: ap.warnings,
    })
}

/// A CSV text of numbers as columns of numpy arrays (the library's survey CSV: every
/// value in its shortest round-trip form, so nothing is lost).
fn columns<'py>(py: Python<'py>, csv: &str) -> PyResult<Bound<'py, PyDict>> {
    let mut lines = csv.lines();
    let names: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for l in lines.filter(|l| !l.is_empty()) {
        for (c, v) in cols.iter_mut().zip(l.split(',')) {
            c.push(v.parse().unwrap_or(f64::NAN));
        }
    }
    let d = PyDict::new(py);
    for (n, c) in names.iter().zip(cols) {
        d.set_item(*n, PyArray1::from_vec(py, c))?;
    }
    Ok(d)
}

/// Inclination, toolface (and azimuth) every ``every`` seconds, accelerometer against
/// gyro, as ``gyrocomp survey`` computes them; with ``every_m``, stations by measured
/// depth with minimum-curvature positions (the log needs an ``md`` column).
///
/// ``params``: a Calibration, a path or a dict (None: the raw gyro). Options: ``every``
/// (30 s), ``every_m``, ``accel_window`` (1 s), ``align_window`` (1 s), ``latitude``,
/// ``rebias``, ``no_accel``, ``clock``, and the reading options for a path. Returns
/// ``{"stations": {column: array}, "csv": text, ...}``: the columns and text of the
/// command line's survey.csv, with its summary (``gyro_vs_accel_at_rest``, or ``last``
/// for a depth survey).
#[pyfunction]
#[pyo3(signature = (log, params=None, **options))]
pub fn survey<'py>(
    py: Python<'py>,
    log: &Bound<'py, PyAny>,
    params: Option<&Bound<'py, PyAny>>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut kw = Kw::new("survey", options)?;
    let d = SurveyOptions::default();
    let every: f64 = kw.or("every", d.every_s)?;
    let accel_window: f64 = kw.or("accel_window", d.accel_window_s)?;
    let align_window: f64 = kw.or("align_window", d.align.window_s)?;
    let every_m: Option<f64> = kw.get("every_m")?;
    let truth: Option<std::path::PathBuf> = kw.get("truth")?;
    let opts = apply_options(&mut kw)?;
    let logs = one_log(log, &mut kw)?;
    kw.finish()?;
    // the command line's checks and messages
    let sopts = gyrocomp::workflow::stations::survey_options(
        every,
        accel_window,
        align_window,
        opts.latitude_deg,
    )
    .py()?;
    let params = params.map(crate::util::params).transpose()?;
    let raw = &logs.slice()[0];
    let (doc, csv) = py
        .detach(|| -> gyrocomp::Result<(serde_json::Value, String)> {
            let ap = applied(raw, params.as_ref(), &opts)?;
            let mut doc = serde_json::json!({
                "notes": ap.notes, "warnings": ap.warnings,
            });
            if let Some(m) = every_m {
                let st = gyrocomp::workflow::stations::depth_survey(&ap.log, &ap.model, &sopts, m)?;
                let l = &st[st.len() - 1];
                doc["every_m"] = serde_json::json!(m);
                doc["last"] = serde_json::json!({ "md_m": l.md_m, "raw": l.raw_pos,
                    "compensated": l.cal_pos });
                return Ok((doc, depth_csv(&st)));
            }
            let st = gyrocomp::survey::survey(&ap.log, &ap.model, &sopts);
            doc["every_s"] = serde_json::json!(every);
            doc["gyro_vs_accel_at_rest"] = serde_json::json!(compare_at_rest(&st));
            if let Some(p) = &truth {
                let tr = gyrocomp::workflow::truth::TrueInclination::read(p)?;
                doc["truth"] =
                    serde_json::to_value(tr.compare(&st, ap.log.t[0])?).unwrap_or_default();
            }
            Ok((doc, to_csv(&st)))
        })
        .py()?;
    let out = to_object(py, &doc)?;
    out.set_item("stations", columns(py, &csv)?)?;
    out.set_item("csv", csv)?;
    Ok(out)
}

/// The noise of a static log, as ``gyrocomp allan --json`` reports it: the overlapping
/// Allan deviation of the six axes and the fitted noise terms (angle random walk, bias
/// instability, rate random walk, ...).
///
/// Options: ``start_s``, ``end_s`` (a stretch of a longer log, s after its first
/// sample), ``threads``, and the reading options for a path. The GIL is released while
/// the deviation is computed; the result does not depend on the thread count.
#[pyfunction]
#[pyo3(signature = (log, **options))]
pub fn allan<'py>(
    py: Python<'py>,
    log: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut kw = Kw::new("allan", options)?;
    let start_s: Option<f64> = kw.get("start_s")?;
    let end_s: Option<f64> = kw.get("end_s")?;
    let threads: Option<usize> = kw.get("threads")?;
    let logs = one_log(log, &mut kw)?;
    kw.finish()?;
    let log = &logs.slice()[0];
    let report = py
        .detach(|| -> gyrocomp::Result<_> {
            let part;
            let log = if start_s.is_some() || end_s.is_some() {
                part = log_span(log.clone(), start_s, end_s)?;
                &part
            } else {
                log
            };
            gyrocomp::workflow::threads::with_threads(threads, || gyrocomp::noise::analyse(log))
        })
        .py()?;
    let doc = serde_json::to_value(&report)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    to_object(py, &doc)
}

//! `gyrocomp.calibrate` and its result, `gyrocomp.Calibration`.

use crate::util::{calibrate_settings, to_object, Kw, OrPy};
use gyrocomp::workflow::{calibrate_with_settings, params_text, RealCalibration};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// A calibration: what ``gyrocomp calibrate`` writes to params.json, as attributes.
///
/// ``to_json()`` is the params.json text itself (the same bytes the command line writes
/// for the same log and options, but for ``elapsed_s`` and the log's name); pass the
/// Calibration to ``compensate``, ``survey`` or ``objective`` as their ``params``, or
/// ``save`` it and give the file to the command line.
#[pyclass(name = "Calibration", module = "gyrocomp", frozen)]
pub struct Calibration {
    pub real: RealCalibration,
    pub doc: serde_json::Value,
    /// params.json's text.
    pub text: String,
}

/// A 3x3 matrix as a numpy array.
fn matrix<'py>(py: Python<'py>, m: [[f64; 3]; 3]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    Ok(PyArray1::from_vec(py, flat).reshape([3, 3])?.into_any())
}

#[pymethods]
impl Calibration {
    /// The compensation matrix P (3, 3): omega = P (raw - bias - G f).
    #[getter(P)]
    fn p<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        matrix(py, self.real.calibration.model.p_rows())
    }

    /// The gyro bias, rad/s (3,).
    #[getter]
    fn bias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let b = self.real.calibration.model.bias;
        PyArray1::from_vec(py, vec![b.x, b.y, b.z])
    }

    /// The gyro bias, deg/s (3,).
    #[getter]
    fn bias_deg_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let b = self.real.calibration.model.bias;
        PyArray1::from_vec(
            py,
            vec![b.x, b.y, b.z]
                .into_iter()
                .map(f64::to_degrees)
                .collect(),
        )
    }

    /// The g-sensitivity G, rad/s per g (3, 3), or None when the model has none.
    #[getter(G)]
    fn g<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let m = &self.real.calibration.model;
        m.g_sens
            .map(|g| {
                matrix(
                    py,
                    std::array::from_fn(|r| std::array::from_fn(|c| g[(r, c)])),
                )
            })
            .transpose()
    }

    /// The paper's 12-vector Q = [P11 .. P33, bx, by, bz] (bias in rad/s).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.real.calibration.model.to_q().to_vec())
    }

    /// The method that found the model (``"imoa"``, ``"lm"``, ...).
    #[getter]
    fn method(&self) -> &'static str {
        self.real.calibration.method.name()
    }

    /// The metaheuristics' seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.real.calibration.seed
    }

    /// The objective the calibration ran on: ``"gravity"`` (eq. 5) or ``"poses"``.
    #[getter]
    fn objective_kind(&self) -> PyResult<String> {
        Ok(self.doc["objective"]["kind"]
            .as_str()
            .unwrap_or("")
            .to_string())
    }

    /// Why that objective, in words.
    #[getter]
    fn objective_reason(&self) -> String {
        self.real.objective_reason.clone()
    }

    /// J at the estimate, deg.
    #[getter]
    fn objective_deg(&self) -> f64 {
        self.real.calibration.objective.to_degrees()
    }

    /// J at the nominal model, deg.
    #[getter]
    fn objective_initial_deg(&self) -> f64 {
        self.real.calibration.objective_initial.to_degrees()
    }

    /// Objective evaluations (metaheuristics) plus residual evaluations (LM).
    #[getter]
    fn evaluations(&self) -> u64 {
        self.real.calibration.evaluations
    }

    /// Iterations.
    #[getter]
    fn iterations(&self) -> u64 {
        self.real.calibration.iterations
    }

    /// Wall time, s.
    #[getter]
    fn elapsed_s(&self) -> f64 {
        self.real.elapsed_s
    }

    /// Which of the 12 parameter directions the log determines (params.json's
    /// ``identifiability``: ``identifiable``, ``determined``, ``standard_errors``, ...).
    #[getter]
    fn identifiability<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_object(py, &self.doc["identifiability"])
    }

    /// Each of the 12 parameters: name, value, determined, standard_error (when
    /// determined).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_object(py, &self.doc["parameters"])
    }

    /// The convergence: ``{"iter", "evals", "best_deg"}`` as numpy arrays, one entry per
    /// iteration (params.json's ``history``).
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let h = &self.real.calibration.history;
        let d = PyDict::new(py);
        d.set_item(
            "iter",
            PyArray1::from_vec(py, h.iter().map(|p| p.iter).collect()),
        )?;
        d.set_item(
            "evals",
            PyArray1::from_vec(py, h.iter().map(|p| p.evals).collect()),
        )?;
        d.set_item(
            "best_deg",
            PyArray1::from_vec(py, h.iter().map(|p| p.best_f.to_degrees()).collect()),
        )?;
        Ok(d)
    }

    /// The accelerometer calibration applied (params.json's ``accel``), or None.
    #[getter]
    fn accel<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_object(py, &self.doc["accel"])
    }

    /// Each log: bias, clock, static intervals, accelerometer fit, pose checks.
    #[getter]
    fn logs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_object(py, &self.doc["logs"])
    }

    /// Every warning, one line each.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.real.warnings.iter().map(|w| crate::util::spelled(w)).collect()
    }

    /// params.json's text (the command line's bytes for the same log and options, but for
    /// ``elapsed_s`` and the log's name).
    fn to_json(&self) -> String {
        self.text.clone()
    }

    /// params.json as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_object(py, &self.doc)
    }

    /// Write params.json (atomically), for ``gyrocomp compensate --params`` and friends.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| {
            gyrocomp::fsio::write_atomic(&path, self.text.as_bytes())
                .map_err(|e| gyrocomp::Error::io(&path, "cannot write", e))
        })
        .py()
    }

    fn __repr__(&self) -> String {
        let c = &self.real.calibration;
        format!(
            "Calibration(method={:?}, objective={:?}, J {:.4} -> {:.4} deg, {} of 12 \
             directions identifiable)",
            c.method.name(),
            self.doc["objective"]["kind"].as_str().unwrap_or(""),
            c.objective_initial.to_degrees(),
            c.objective.to_degrees(),
            c.identifiability.identifiable
        )
    }
}

/// Calibrate the gyro (and the accelerometer) from one or several logs of one sensor, as
/// ``gyrocomp calibrate`` does, with its options and defaults.
///
/// ``logs`` is a Log, a path, or a list of them (several sessions: one P and G, a bias
/// each). Paths are read with the reading options (``gyro_unit``, ``rate_hz``, ...).
/// Options (the command line's, underscores for dashes; defaults as there):
/// ``objective`` "auto" | "eq5" | "poses", ``sections`` (a path or a dict in imucal's
/// format, or a list, one per log), ``accel_params`` (a path, dict or Calibration),
/// ``no_accel_fit``, ``clock`` "auto" | "as-is" | "fit", ``gravity`` (m/s^2),
/// ``latitude`` (deg), ``method`` "pso" | "moa" | "imoa" | "lm" | "imoa+lm",
/// ``seed`` (1), ``pop`` (50), ``iters``, ``max_evals``, ``target_deg``, ``max_time_s``,
/// ``threads``, ``p_half_width`` (0.1), ``bias_half_width`` (2 deg/s), ``lm_mode``,
/// ``lm_fixed_attitude``, ``lm_reference_offset``, ``imoa_reference``, ``eq6``,
/// ``ident_se``, ``no_team``, and eq. 5's ``epoch_every``, ``accel_window``,
/// ``static_only``, ``aggregate``, ``align_window``, ``no_mag``, ``residual_floor``.
///
/// The GIL is released while the core works; the same seed gives the same result on any
/// number of threads. Bad input raises ``ValueError`` with the command line's message.
#[pyfunction]
#[pyo3(signature = (logs, **options))]
pub fn calibrate(
    py: Python<'_>,
    logs: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Calibration> {
    let mut kw = Kw::new("calibrate", options)?;
    let n = if logs.is_instance_of::<pyo3::types::PyList>()
        || logs.is_instance_of::<pyo3::types::PyTuple>()
    {
        logs.len()?
    } else {
        1
    };
    let settings = calibrate_settings(&mut kw, n)?;
    let settings = settings.check().py()?;
    let logs = crate::log::logs(logs, &mut kw)?;
    kw.finish()?;
    let slice = logs.slice();
    let (real, file) = py
        .detach(|| {
            gyrocomp::workflow::threads::with_threads(settings.optim.threads, || {
                calibrate_with_settings(slice, &settings, None)
            })
            .and_then(|r| r)
        })
        .py()?;
    let text = String::from_utf8(params_text(&file).py()?)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    let doc = file.to_value();
    Ok(Calibration { real, doc, text })
}

/// The defaults of ``calibrate``'s options (the command line's), by option name.
#[pyfunction]
pub fn calibrate_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use crate::util::choice_name;
    let s = gyrocomp::workflow::CalibrateSettings::default();
    let r = gyrocomp::workflow::ReadSettings::default();
    let (g, o) = (&s.gravity_objective, &s.optim);
    let d = PyDict::new(py);
    let clock = choice_name(&s.clock);
    d.set_item("objective", choice_name(&s.objective))?;
    d.set_item("sections", py.None())?;
    d.set_item("accel_params", py.None())?;
    d.set_item("no_accel_fit", s.no_accel_fit)?;
    d.set_item("clock", clock)?;
    d.set_item("gravity", s.gravity_m_s2)?;
    d.set_item("latitude", g.latitude_deg)?;
    d.set_item("method", choice_name(&s.method))?;
    d.set_item("search", choice_name(&s.search))?;
    d.set_item("gyro_timing", choice_name(&s.gyro_timing))?;
    d.set_item("gyro_delay_ms", s.gyro_delay_ms)?;
    d.set_item("seed", s.seed)?;
    d.set_item("pop", o.pop)?;
    d.set_item("iters", o.iters)?;
    d.set_item("max_evals", o.max_evals)?;
    d.set_item("target_deg", o.target_deg)?;
    d.set_item("max_time_s", o.max_time_s)?;
    d.set_item("threads", o.threads)?;
    d.set_item("p_half_width", o.p_half_width)?;
    d.set_item("bias_half_width", o.bias_half_width_deg_s)?;
    d.set_item("lm_mode", choice_name(&o.lm_mode))?;
    d.set_item("lm_fixed_attitude", o.lm_fixed_attitude)?;
    d.set_item("lm_reference_offset", o.lm_reference_offset)?;
    d.set_item("imoa_reference", choice_name(&o.imoa_reference))?;
    d.set_item("eq6", choice_name(&o.eq6))?;
    d.set_item("ident_se", o.ident_threshold)?;
    d.set_item("no_team", o.no_team)?;
    d.set_item("epoch_every", g.epoch_every)?;
    d.set_item("accel_window", g.accel_window_s)?;
    d.set_item("static_only", g.static_only)?;
    d.set_item("aggregate", choice_name(&g.aggregate))?;
    d.set_item("align_window", g.align_window_s)?;
    d.set_item("no_mag", g.no_mag)?;
    d.set_item("residual_floor", g.residual_floor_deg)?;
    d.set_item("gyro_unit", choice_name(&r.gyro_unit))?;
    d.set_item("accel_unit", choice_name(&r.accel_unit))?;
    d.set_item("rate_hz", r.rate_hz)?;
    d.set_item("max_accel_g", r.max_accel_g)?;
    d.set_item("min_step_s", r.min_step_s)?;
    d.set_item("max_step_s", r.max_step_s)?;
    d.set_item("gyro_scale", r.gyro_scale)?;
    d.set_item("accel_scale", r.accel_scale)?;
    d.set_item("zero_offset", r.zero_offset)?;
    d.set_item("accel_file", py.None())?;
    Ok(d)
}

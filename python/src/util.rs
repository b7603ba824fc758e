//! Shared pieces: errors as Python exceptions, keyword options, JSON to Python objects,
//! the library's choices parsed by their names (the library's own tables, which the
//! command line reads too).

use gyrocomp::workflow::{CalibrateSettings, Params, Source};
use gyrocomp::Choice;
use gyrocomp::{Error, Kind};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

/// A library message in Python's spelling: options by their keyword, a suggested value
/// as a literal (``option `gyro_unit="deg/s"` ``); see `gyrocomp::spelling`.
pub fn spelled(msg: &str) -> String {
    gyrocomp::spelling::respell(msg, gyrocomp::spelling::keyword)
}

/// The library's error as a Python exception with the command line's message, options
/// named by their keywords: bad input is `ValueError`, a file that cannot be read or
/// written `OSError`, an internal failure `RuntimeError`.
pub fn to_py(e: Error) -> PyErr {
    let msg = spelled(&e.to_string());
    match e.kind() {
        Kind::BadInput => PyValueError::new_err(msg),
        Kind::Io => PyOSError::new_err(msg),
        Kind::Internal => PyRuntimeError::new_err(msg),
    }
}

/// `?` for the library's results.
pub trait OrPy<T> {
    /// The result with its error as a Python exception.
    fn py(self) -> PyResult<T>;
}

impl<T, E: Into<Error>> OrPy<T> for Result<T, E> {
    fn py(self) -> PyResult<T> {
        self.map_err(|e| to_py(e.into()))
    }
}

/// A function's keyword options, taken one by one; what is left is an error.
pub struct Kw<'py> {
    func: &'static str,
    dict: Option<Bound<'py, PyDict>>,
}

impl<'py> Kw<'py> {
    /// The options of `func` (for messages).
    pub fn new(func: &'static str, dict: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        // a copy: the caller's dict is left as it was
        let dict = dict.map(|d| d.copy()).transpose()?;
        Ok(Self { func, dict })
    }

    /// Remove and return option `name` (`None` when absent or `None`).
    pub fn raw(&mut self, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(d) = &self.dict else {
            return Ok(None);
        };
        let v = d.get_item(name)?;
        if v.is_some() {
            d.del_item(name)?;
        }
        Ok(v.filter(|v| !v.is_none()))
    }

    /// Option `name` converted to `T`; a value of the wrong type is a `TypeError`, an int
    /// out of range a `ValueError`, both naming the option.
    pub fn get<T: FromPyObjectOwned<'py>>(&mut self, name: &str) -> PyResult<Option<T>> {
        let Some(v) = self.raw(name)? else {
            return Ok(None);
        };
        let got = v.extract::<T>();
        match got {
            Ok(x) => Ok(Some(x)),
            Err(e) => {
                let e: PyErr = e.into();
                let ty = v.get_type().name()?.to_string();
                let msg = format!(
                    "{}(): option `{name}`: {} ({ty} given)",
                    self.func,
                    e.value(v.py())
                );
                if v.is_instance_of::<pyo3::types::PyInt>()
                    || v.is_instance_of::<pyo3::types::PyFloat>()
                {
                    Err(PyValueError::new_err(msg))
                } else {
                    Err(PyTypeError::new_err(msg))
                }
            }
        }
    }

    /// Option `name`, or `default`.
    pub fn or<T: FromPyObjectOwned<'py>>(&mut self, name: &str, default: T) -> PyResult<T> {
        Ok(self.get(name)?.unwrap_or(default))
    }

    /// A choice by its name (`"deg/s"`, `"imoa+lm"`), or `default`.
    pub fn choice<T: Choice>(&mut self, name: &str, default: T) -> PyResult<T> {
        match self.get::<String>(name)? {
            None => Ok(default),
            Some(s) => parse_choice(name, &s),
        }
    }

    /// An error for any option not taken.
    pub fn finish(self) -> PyResult<()> {
        let Some(d) = self.dict else { return Ok(()) };
        if let Some((k, _)) = d.iter().next() {
            return Err(PyTypeError::new_err(format!(
                "{}() got an unexpected keyword argument '{}'",
                self.func,
                k.str()?
            )));
        }
        Ok(())
    }
}

/// A choice by its name.
pub fn parse_choice<T: Choice>(option: &str, s: &str) -> PyResult<T> {
    T::from_name(s).ok_or_else(|| {
        PyValueError::new_err(format!("{option}: '{s}' is not one of {}", T::names()))
    })
}

/// The name of a choice.
pub fn choice_name<T: Choice>(v: &T) -> String {
    v.name().to_string()
}

/// A Python value as JSON (a bool, an int, a float, a str, None, or a list or tuple of
/// them).
pub fn to_json(v: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyString, PyTuple};
    use serde_json::Value;
    Ok(if v.is_none() {
        Value::Null
    } else if v.is_instance_of::<PyBool>() {
        Value::Bool(v.extract()?)
    } else if v.is_instance_of::<PyInt>() {
        match v.extract::<i64>() {
            Ok(i) => Value::from(i),
            Err(_) => Value::from(v.extract::<u64>()?),
        }
    } else if v.is_instance_of::<PyFloat>() {
        serde_json::Number::from_f64(v.extract()?)
            .map(Value::Number)
            .unwrap_or(Value::Null)
    } else if v.is_instance_of::<PyString>() {
        Value::String(v.extract()?)
    } else if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        Value::Array(
            v.try_iter()?
                .map(|x| to_json(&x?))
                .collect::<PyResult<Vec<_>>>()?,
        )
    } else {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "a number, a bool, a str or a list was expected, not {}",
            v.get_type().name()?
        )));
    })
}

/// A JSON value as Python objects (through `json.loads`: numbers exactly).
pub fn to_object<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// The class name of `gyrocomp.Calibration` (`calib.rs`), whose `to_json()` is its
/// params.json text; recognised by name so that this module, which `calib.rs` uses, does
/// not depend on it in turn.
const CALIBRATION: &str = "Calibration";

/// A JSON input from Python: a path (`str` or `os.PathLike`), a dict (JSON-like, written
/// with `json.dumps`), or a `gyrocomp.Calibration` (its params.json text); `name` names a
/// dict in messages.
pub fn source(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Source> {
    let ty = obj.get_type();
    if ty.name()?.extract::<String>()? == CALIBRATION
        && ty.module()?.extract::<String>()? == "gyrocomp"
    {
        return Ok(Source::Text {
            name: "<calibration>".into(),
            text: obj.call_method0("to_json")?.extract()?,
        });
    }
    if obj.is_instance_of::<PyDict>() {
        let text: String = obj
            .py()
            .import("json")?
            .call_method1("dumps", (obj,))?
            .extract()?;
        return Ok(Source::Text {
            name: name.into(),
            text,
        });
    }
    if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
        return Ok(Source::File(obj.extract::<PathBuf>()?));
    }
    Err(PyTypeError::new_err(format!(
        "{name}: expected a path, a dict or a Calibration, got {}",
        obj.get_type().name()?
    )))
}

/// A params input (model and document), read as `gyrocomp` reads a params file.
pub fn params(obj: &Bound<'_, PyAny>) -> PyResult<Params> {
    let src = source(obj, "<params>")?;
    obj.py().detach(|| Params::read(&src)).py()
}

/// Calibrate's settings from keyword options (the command line's names, underscores for
/// dashes; every option left out takes the command line's default).
pub fn calibrate_settings(kw: &mut Kw<'_>, n_logs: usize) -> PyResult<CalibrateSettings> {
    let d = CalibrateSettings::default();
    let sections = match kw.raw("sections")? {
        None => Vec::new(),
        Some(s)
            if s.is_instance_of::<pyo3::types::PyList>()
                || s.is_instance_of::<pyo3::types::PyTuple>() =>
        {
            s.try_iter()?
                .map(|x| source(&x?, "<sections>"))
                .collect::<PyResult<_>>()?
        }
        Some(s) => {
            if n_logs > 1 {
                return Err(PyValueError::new_err(format!(
                    "1 --sections files for {n_logs} logs: give one per log, in the logs' order"
                )));
            }
            vec![source(&s, "<sections>")?]
        }
    };
    let accel_params = kw
        .raw("accel_params")?
        .map(|a| source(&a, "<accel_params>"))
        .transpose()?;
    let clock = kw.choice("clock", d.clock)?;
    let objective = kw.choice("objective", d.objective)?;
    Ok(CalibrateSettings {
        objective,
        gravity_objective: gravity_settings(kw)?,
        sections,
        accel_params,
        no_accel_fit: kw.or("no_accel_fit", d.no_accel_fit)?,
        clock,
        gravity_m_s2: kw.get("gravity")?,
        method: kw.choice("method", d.method)?,
        seed: kw.or("seed", d.seed)?,
        optim: optim_settings(kw)?,
        search: kw.choice("search", d.search)?,
        gyro_timing: kw.choice("gyro_timing", d.gyro_timing)?,
        gyro_delay_ms: kw.get("gyro_delay_ms")?,
    })
}

/// Eq. 5's settings from keyword options.
pub fn gravity_settings(kw: &mut Kw<'_>) -> PyResult<gyrocomp::workflow::GravitySettings> {
    let d = gyrocomp::workflow::GravitySettings::default();
    Ok(gyrocomp::workflow::GravitySettings {
        epoch_every: kw.get("epoch_every")?.or(d.epoch_every),
        accel_window_s: kw.or("accel_window", d.accel_window_s)?,
        static_only: kw.or("static_only", d.static_only)?,
        aggregate: kw.choice("aggregate", d.aggregate)?,
        align_window_s: kw.or("align_window", d.align_window_s)?,
        no_mag: kw.or("no_mag", d.no_mag)?,
        latitude_deg: kw.get("latitude")?.or(d.latitude_deg),
        residual_floor_deg: kw.or("residual_floor", d.residual_floor_deg)?,
    })
}

/// The optimisers' settings from keyword options.
pub fn optim_settings(kw: &mut Kw<'_>) -> PyResult<gyrocomp::workflow::OptimSettings> {
    let d = gyrocomp::workflow::OptimSettings::default();
    Ok(gyrocomp::workflow::OptimSettings {
        pop: kw.or("pop", d.pop)?,
        iters: kw.get("iters")?.or(d.iters),
        max_evals: kw.get("max_evals")?.or(d.max_evals),
        target_deg: kw.get("target_deg")?.or(d.target_deg),
        max_time_s: kw.get("max_time_s")?.or(d.max_time_s),
        threads: kw.get("threads")?.or(d.threads),
        p_half_width: kw.or("p_half_width", d.p_half_width)?,
        bias_half_width_deg_s: kw.or("bias_half_width", d.bias_half_width_deg_s)?,
        lm_mode: kw.choice("lm_mode", d.lm_mode)?,
        lm_fixed_attitude: kw.or("lm_fixed_attitude", d.lm_fixed_attitude)?,
        lm_reference_offset: kw.or("lm_reference_offset", d.lm_reference_offset)?,
        imoa_reference: kw.choice("imoa_reference", d.imoa_reference)?,
        eq6: kw.choice("eq6", d.eq6)?,
        ident_threshold: kw.or("ident_se", d.ident_threshold)?,
        no_team: kw.or("no_team", d.no_team)?,
    })
}

/// How to read a log file, from keyword options.
pub fn read_settings(kw: &mut Kw<'_>) -> PyResult<gyrocomp::workflow::ReadSettings> {
    let d = gyrocomp::workflow::ReadSettings::default();
    Ok(gyrocomp::workflow::ReadSettings {
        gyro_unit: kw.choice("gyro_unit", d.gyro_unit)?,
        accel_unit: kw.choice("accel_unit", d.accel_unit)?,
        rate_hz: kw.get("rate_hz")?.or(d.rate_hz),
        max_accel_g: kw.or("max_accel_g", d.max_accel_g)?,
        min_step_s: kw.or("min_step_s", d.min_step_s)?,
        max_step_s: kw.or("max_step_s", d.max_step_s)?,
        gyro_scale: kw.get("gyro_scale")?.or(d.gyro_scale),
        accel_scale: kw.get("accel_scale")?.or(d.accel_scale),
        zero_offset: kw.or("zero_offset", d.zero_offset)?,
        accel_file: kw.get("accel_file")?.or(d.accel_file),
    })
}

/// The names of the reading options (they apply to logs given as paths).
pub const READ_OPTIONS: [&str; 10] = [
    "gyro_unit",
    "accel_unit",
    "rate_hz",
    "max_accel_g",
    "min_step_s",
    "max_step_s",
    "gyro_scale",
    "accel_scale",
    "zero_offset",
    "accel_file",
];

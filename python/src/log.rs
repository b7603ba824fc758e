//! `gyrocomp.Log`: an IMU log in SI units, from numpy arrays or a file.

use crate::util::{read_settings, Kw, OrPy};
use gyrocomp::imu::{ArrayColumns, ArrayReader, ImuLog};
use numpy::ndarray::{ArrayView1, ArrayView2};
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// An IMU log in SI units: times (s), gyro (rad/s), accelerometer (m/s^2), optionally
/// magnetometer, temperature (deg C) and measured depth (m).
///
/// ``Log(t=None, gyro=..., accel=..., mag=None, *, temp_c=None, md=None, rate_hz=None,
/// gyro_unit="rad/s", accel_unit="m/s2", name="<arrays>", ...)`` builds one from arrays:
/// ``t`` of shape (n,), ``gyro``, ``accel``, ``mag`` of shape (n, 3), anything numpy
/// turns into float64 (numpy arrays, pandas columns, lists). Without ``t``, ``rate_hz``
/// gives ``t = row / rate_hz``. The reading options are the command line's (``gyro_unit``
/// "rad/s" | "deg/s", ``accel_unit`` "m/s2" | "g", ``max_accel_g``, ``min_step_s``,
/// ``max_step_s``, ``gyro_scale``, ``accel_scale``, ``zero_offset``) and every row goes
/// through the checks the CSV reader applies, with its messages: a NaN, time that does
/// not increase, a wrong unit raise ``ValueError`` (``line N`` is row N, 0-based). A
/// wrong shape or length raises ``ValueError`` too.
///
/// The log owns its samples: one pass (in Rust, no Python loop, any strides) copies them
/// out of the arrays while checking and converting them. float64 arrays are read where
/// they are; other dtypes are converted by ``numpy.asarray`` first. The arrays a Log hands
/// out (``log.gyro``, ...) are read-only views of its own memory: no copy.
#[pyclass(name = "Log", module = "gyrocomp", frozen)]
pub struct Log {
    pub log: ImuLog,
}

/// `obj` as a float64 array (numpy's `asarray`: no copy when it is one already); only
/// real numbers (float, int and unsigned dtypes): a complex array would lose its
/// imaginary part, strings would be parsed and booleans read as 0 and 1, silently.
fn as_f64<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let np = obj.py().import("numpy")?;
    let raw = np.call_method1("asarray", (obj,))?;
    let dtype = raw.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(PyValueError::new_err(format!(
            "expected an array of real numbers (a float or int dtype), got dtype {}",
            dtype.str()?
        )));
    }
    let kw = PyDict::new(obj.py());
    kw.set_item("dtype", np.getattr("float64")?)?;
    let a = np.call_method("asarray", (raw,), Some(&kw))?;
    Ok(a.cast_into::<PyArrayDyn<f64>>()?)
}

/// A (n, 3) array named `name`.
fn triple<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let a = as_f64(obj)?;
    if a.ndim() != 2 || a.shape()[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{name}: expected an array of shape (n, 3), got shape {:?}",
            a.shape()
        )));
    }
    Ok(a)
}

/// A (n,) array named `name`.
fn single<'py>(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let a = as_f64(obj)?;
    if a.ndim() != 1 {
        return Err(PyValueError::new_err(format!(
            "{name}: expected an array of shape (n,), got shape {:?}",
            a.shape()
        )));
    }
    Ok(a)
}

/// The arrays of a log, checked for shape.
struct Arrays<'py> {
    t: Option<Bound<'py, PyArrayDyn<f64>>>,
    gyro: Bound<'py, PyArrayDyn<f64>>,
    accel: Bound<'py, PyArrayDyn<f64>>,
    mag: Option<Bound<'py, PyArrayDyn<f64>>>,
    temp: Option<Bound<'py, PyArrayDyn<f64>>>,
    md: Option<Bound<'py, PyArrayDyn<f64>>>,
}

impl<'py> Arrays<'py> {
    /// Rows, the same in every array.
    fn rows(&self) -> PyResult<usize> {
        let n = self.gyro.shape()[0];
        let named = [
            ("t", &self.t),
            ("accel", &Some(self.accel.clone())),
            ("mag", &self.mag),
            ("temp_c", &self.temp),
            ("md", &self.md),
        ];
        for (name, a) in named {
            if let Some(a) = a {
                if a.shape()[0] != n {
                    return Err(PyValueError::new_err(format!(
                        "{name} has {} rows but gyro has {n}: every array needs one row per \
                         sample",
                        a.shape()[0]
                    )));
                }
            }
        }
        Ok(n)
    }

    /// The log, every row through the reader's checks.
    fn read(&self, name: &str, opts: &gyrocomp::imu::ReadOptions) -> PyResult<ImuLog> {
        let n = self.rows()?;
        let cols = ArrayColumns {
            time: self.t.is_some(),
            mag: self.mag.is_some(),
            temp: self.temp.is_some(),
            depth: self.md.is_some(),
        };
        let ro = |a: &Option<Bound<'py, PyArrayDyn<f64>>>| a.as_ref().map(|a| a.readonly());
        let (t, g, acc, m, tc, md) = (
            ro(&self.t),
            self.gyro.readonly(),
            self.accel.readonly(),
            ro(&self.mag),
            ro(&self.temp),
            ro(&self.md),
        );
        let (t, tc, md) = (one(t.as_ref())?, one(tc.as_ref())?, one(md.as_ref())?);
        let (g, acc) = (three(&g)?, three(&acc)?);
        let m = m.as_ref().map(three).transpose()?;
        let mut r = ArrayReader::new(name, cols, n, opts).py()?;
        let mut row = vec![0.0; cols.width()];
        for i in 0..n {
            let mut k = 0;
            let mut put = |v: f64| {
                row[k] = v;
                k += 1;
            };
            if let Some(t) = &t {
                put(t[i]);
            }
            for j in 0..3 {
                put(g[[i, j]]);
            }
            for j in 0..3 {
                put(acc[[i, j]]);
            }
            if let Some(m) = &m {
                for j in 0..3 {
                    put(m[[i, j]]);
                }
            }
            if let Some(tc) = &tc {
                put(tc[i]);
            }
            if let Some(md) = &md {
                put(md[i]);
            }
            r.push(&row).py()?;
        }
        r.finish().py()
    }
}

/// A 1-D view of a float64 array (its shape checked already).
fn one<'a>(
    v: Option<&'a numpy::PyReadonlyArrayDyn<'_, f64>>,
) -> PyResult<Option<ArrayView1<'a, f64>>> {
    v.map(|v| {
        v.as_array()
            .into_dimensionality()
            .map_err(|e| PyValueError::new_err(e.to_string()))
    })
    .transpose()
}

/// A 2-D view of a float64 array (its shape checked already).
fn three<'a>(v: &'a numpy::PyReadonlyArrayDyn<'_, f64>) -> PyResult<ArrayView2<'a, f64>> {
    v.as_array()
        .into_dimensionality()
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A read-only numpy view of `data` (rows of `width` values) that keeps `owner` alive.
fn view<'py>(owner: &Bound<'py, Log>, data: &[f64], width: usize) -> PyResult<Bound<'py, PyAny>> {
    let rows = data.len() / width.max(1);
    let arr = if width == 1 {
        let v = ArrayView1::from(data);
        // SAFETY: the log is frozen (never changed after construction), so `data` stays
        // where it is for as long as `owner`, the array's base object, lives
        unsafe { PyArray1::borrow_from_array(&v, owner.clone().into_any()) }.into_any()
    } else {
        let v = ArrayView2::from_shape((rows, width), data)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        // SAFETY: as above
        unsafe { PyArray2::borrow_from_array(&v, owner.clone().into_any()) }.into_any()
    };
    arr.getattr("flags")?.setattr("writeable", false)?;
    Ok(arr)
}

impl Log {
    /// `repr(log)`.
    pub fn repr(&self) -> String {
        format!(
            "Log({:?}, {} samples, {:.1} s at {:.2} Hz{})",
            self.log.name(),
            self.log.len(),
            self.log.duration(),
            self.log.rate_hz(),
            if self.log.mag.is_some() { ", mag" } else { "" }
        )
    }
}

#[pymethods]
impl Log {
    #[new]
    #[pyo3(signature = (t=None, gyro=None, accel=None, mag=None, *, temp_c=None, md=None, name=None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        t: Option<&Bound<'_, PyAny>>,
        gyro: Option<&Bound<'_, PyAny>>,
        accel: Option<&Bound<'_, PyAny>>,
        mag: Option<&Bound<'_, PyAny>>,
        temp_c: Option<&Bound<'_, PyAny>>,
        md: Option<&Bound<'_, PyAny>>,
        name: Option<String>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let (Some(gyro), Some(accel)) = (gyro, accel) else {
            return Err(PyTypeError::new_err(
                "Log() needs gyro and accel arrays of shape (n, 3)",
            ));
        };
        let mut kw = Kw::new("Log", options)?;
        let read = read_settings(&mut kw)?;
        kw.finish()?;
        if read.accel_file.is_some() {
            return Err(PyTypeError::new_err(
                "Log() got an unexpected keyword argument 'accel_file' (read_log takes it)",
            ));
        }
        let arrays = Arrays {
            t: t.map(|t| single("t", t)).transpose()?,
            gyro: triple("gyro", gyro)?,
            accel: triple("accel", accel)?,
            mag: mag.map(|m| triple("mag", m)).transpose()?,
            temp: temp_c.map(|m| single("temp_c", m)).transpose()?,
            md: md.map(|m| single("md", m)).transpose()?,
        };
        let name = name.unwrap_or_else(|| "<arrays>".into());
        let log = arrays.read(&name, &read.options())?;
        Ok(Log { log })
    }

    /// Sample times, s (read-only view, shape (n,)).
    #[getter]
    fn t<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        view(slf, &slf.get().log.t, 1)
    }

    /// Gyro rates, rad/s (read-only view, shape (n, 3)).
    #[getter]
    fn gyro<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        view(slf, slf.get().log.gyro.as_flattened(), 3)
    }

    /// Accelerometer specific force, m/s^2 (read-only view, shape (n, 3)).
    #[getter]
    fn accel<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        view(slf, slf.get().log.accel.as_flattened(), 3)
    }

    /// Magnetometer, the log's unit (read-only view, shape (n, 3)), or None.
    #[getter]
    fn mag<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyAny>>> {
        slf.get()
            .log
            .mag
            .as_ref()
            .map(|m| view(slf, m.as_flattened(), 3))
            .transpose()
    }

    /// Temperature, deg C (read-only view, shape (n,)), or None.
    #[getter]
    fn temp_c<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyAny>>> {
        slf.get()
            .log
            .temp_c
            .as_ref()
            .map(|m| view(slf, m, 1))
            .transpose()
    }

    /// Measured depth, m (read-only view, shape (n,)), or None.
    #[getter]
    fn md<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyAny>>> {
        slf.get()
            .log
            .md
            .as_ref()
            .map(|m| view(slf, m, 1))
            .transpose()
    }

    /// The log's name in messages: its file, or the name given (``"<arrays>"``).
    #[getter]
    fn name(&self) -> String {
        self.log.name()
    }

    /// Mean sample rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.log.rate_hz()
    }

    /// First to last sample, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.log.duration()
    }

    fn __len__(&self) -> usize {
        self.log.len()
    }

    fn __repr__(&self) -> String {
        self.repr()
    }

    /// Write the log as a canonical CSV (the columns ``gyrocomp compensate`` writes, SI
    /// units, every value in its shortest round-trip form), atomically.
    fn write_csv(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| gyrocomp::imu::write_csv(&path, &self.log))
            .py()
    }
}

/// Read a log file as the command line does (CSV with a header, aliases, units; imu_tk's
/// pair with ``accel_file``), with its reading options.
#[pyfunction]
#[pyo3(signature = (path, **options))]
pub fn read_log(
    py: Python<'_>,
    path: PathBuf,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Log> {
    let mut kw = Kw::new("read_log", options)?;
    let read = read_settings(&mut kw)?;
    kw.finish()?;
    let log = py.detach(|| read.read(&path)).py()?;
    Ok(Log { log })
}

/// The logs of `obj` (a Log, a path, or a sequence of them), paths read with the reading
/// options in `kw` (which must be absent when every log is a Log already). A single Log
/// is borrowed, never copied.
pub enum Logs<'py> {
    /// One Log object.
    One(Bound<'py, Log>),
    /// Several logs (read, or copied out of Log objects).
    Many(Vec<ImuLog>),
}

impl Logs<'_> {
    /// The logs as a slice.
    pub fn slice(&self) -> &[ImuLog] {
        match self {
            Logs::One(l) => std::slice::from_ref(&l.get().log),
            Logs::Many(v) => v,
        }
    }
}

/// The logs `obj` names (see [`Logs`]).
pub fn logs<'py>(obj: &Bound<'py, PyAny>, kw: &mut Kw<'py>) -> PyResult<Logs<'py>> {
    if let Ok(l) = obj.cast::<Log>() {
        no_read_options(kw)?;
        return Ok(Logs::One(l.clone()));
    }
    let items: Vec<Bound<'py, PyAny>> = if obj.is_instance_of::<pyo3::types::PyList>()
        || obj.is_instance_of::<pyo3::types::PyTuple>()
    {
        obj.try_iter()?.collect::<PyResult<_>>()?
    } else {
        vec![obj.clone()]
    };
    if items.is_empty() {
        return Err(PyValueError::new_err("no log to calibrate"));
    }
    let paths = items.iter().any(|i| i.cast::<Log>().is_err());
    let read = if paths {
        Some(read_settings(kw)?)
    } else {
        no_read_options(kw)?;
        None
    };
    let mut out = Vec::with_capacity(items.len());
    for it in &items {
        match it.cast::<Log>() {
            Ok(l) => out.push(l.get().log.clone()),
            Err(_) => {
                let path: PathBuf = it.extract().map_err(|_| {
                    PyTypeError::new_err(format!(
                        "expected a Log or a path, got {}",
                        it.get_type()
                            .name()
                            .map(|n| n.to_string())
                            .unwrap_or_default()
                    ))
                })?;
                let r = read.as_ref().expect("paths have reading options");
                out.push(it.py().detach(|| r.read(&path)).py()?);
            }
        }
    }
    Ok(Logs::Many(out))
}

/// A reading option given with logs that are read already is a mistake: say so.
fn no_read_options(kw: &mut Kw<'_>) -> PyResult<()> {
    for name in crate::util::READ_OPTIONS {
        if kw.raw(name)?.is_some() {
            return Err(PyValueError::new_err(format!(
                "{name}: reading options apply to logs given as paths; this Log was read \
                 already (give them to Log() or read_log())"
            )));
        }
    }
    Ok(())
}

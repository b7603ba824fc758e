//! gyrocomp's Python module (`gyrocomp._gyrocomp`, re-exported by the `gyrocomp`
//! package): the library, not the command line, on numpy arrays and log files.
//!
//! Every function takes the command line's options under the same names (underscores
//! for dashes) and builds them into the library's settings the way the command line does
//! (`gyrocomp::workflow::CalibrateSettings`, `ReadSettings`, ...), so a calibration from
//! Python equals the command line's params.json bit for bit. Errors are the library's,
//! with its messages: bad input `ValueError`, files `OSError`, internal `RuntimeError`.
//! The GIL is released while the core works.

// the library's error type is what it is; its size costs nothing next to a calibration
#![allow(clippy::result_large_err)]

mod apply;
mod calib;
mod log;
mod sim;
mod util;

use pyo3::prelude::*;

/// gyrocomp: calibrate the MEMS gyroscope of a drilling tool (12-parameter model
/// omega = P (raw - b), PSO / MOA / IMOA / LM) from numpy arrays or log files.
#[pymodule]
fn _gyrocomp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<log::Log>()?;
    m.add_class::<calib::Calibration>()?;
    m.add_class::<apply::Compensated>()?;
    m.add_class::<sim::Simulation>()?;
    m.add_function(wrap_pyfunction!(log::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(calib::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(apply::objective, m)?)?;
    m.add_function(wrap_pyfunction!(apply::compensate, m)?)?;
    m.add_function(wrap_pyfunction!(apply::survey, m)?)?;
    m.add_function(wrap_pyfunction!(apply::allan, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_options, m)?)?;
    m.add_function(wrap_pyfunction!(calib::calibrate_defaults, m)?)?;
    Ok(())
}

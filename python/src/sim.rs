//! `gyrocomp.simulate`: a log with known truth, its options read by the library's own
//! table of a scenario's options (`gyrocomp::sim::scenario`), which `gyrocomp simulate`
//! spells with dashes; their defaults and checks are the library's.

use crate::log::Log;
use crate::util::{source, to_json, to_object, OrPy};
use gyrocomp::workflow::Source;
use gyrocomp::sim::scenario::{options_of, scenario_with, OptionError};
use gyrocomp::sim::{Sensor, SimOutput};
use gyrocomp::Error;
use numpy::PyArray1;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The keyword options as the library's named options.
fn arguments(options: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, serde_json::Value)>> {
    let Some(d) = options else {
        return Ok(Vec::new());
    };
    d.iter()
        .filter(|(_, v)| !v.is_none())
        .map(|(k, v)| Ok((k.extract::<String>()?, to_json(&v)?)))
        .collect()
}

/// A scenario's option error as Python's: an unknown keyword is a TypeError, a bad value
/// a ValueError.
fn option_error(e: OptionError) -> PyErr {
    match e {
        OptionError::UnknownOption { .. } => PyTypeError::new_err(format!("simulate(): {e}")),
        _ => PyValueError::new_err(format!("simulate(): {e}")),
    }
}

/// A simulated log and its truth: ``log``, ``truth`` (truth.json), ``true_angles``, and
/// ``write(dir)`` (the files ``gyrocomp simulate --out DIR`` writes).
#[pyclass(name = "Simulation", module = "gyrocomp", frozen)]
pub struct Simulation {
    sim: SimOutput,
    log: Py<Log>,
}

#[pymethods]
impl Simulation {
    /// The simulated log (SI units), as imu.csv holds it.
    #[getter]
    fn log(&self, py: Python<'_>) -> Py<Log> {
        self.log.clone_ref(py)
    }

    /// The truth (truth.json): the scenario, seeds, the sensor's S and bias, the true
    /// model, the phases, ...
    #[getter]
    fn truth<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(&self.sim.truth)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        to_object(py, &v)
    }

    /// The true inclination and gravity toolface of every sample
    /// (truth_inclination.csv): ``{"t_s", "inc_true_deg", "gtf_true_deg"}`` arrays.
    #[getter]
    fn true_angles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let a = self.sim.truth_angles();
        let d = PyDict::new(py);
        d.set_item(
            "t_s",
            PyArray1::from_vec(py, a.iter().map(|x| x.0).collect()),
        )?;
        d.set_item(
            "inc_true_deg",
            PyArray1::from_vec(py, a.iter().map(|x| x.1).collect()),
        )?;
        d.set_item(
            "gtf_true_deg",
            PyArray1::from_vec(py, a.iter().map(|x| x.2).collect()),
        )?;
        Ok(d)
    }

    /// Write imu.csv, truth.json and truth_inclination.csv into ``dir``, as ``gyrocomp
    /// simulate --out DIR`` does.
    fn write(&self, py: Python<'_>, dir: PathBuf) -> PyResult<()> {
        py.detach(|| self.sim.write(&dir)).py()
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation({:?}, seed {}, {} samples)",
            self.sim.truth.scenario,
            self.sim.truth.seed,
            self.sim.log.len()
        )
    }
}

/// Simulate a log with known truth, as ``gyrocomp simulate SCENARIO`` does.
///
/// ``scenario`` is "turntable", "multiaxis", "drilling" or "handheld"; ``seed`` the
/// motion and noise seed; ``truth`` (a truth.json path or dict) takes the tool from an
/// earlier simulation; ``out`` also writes the files. Every other option is the
/// scenario's command-line option with underscores (``duration_s=600``,
/// ``tool_seed=2``, ``mag=True``, ``mag_field=[0.2, 0.0, 0.4]``), parsed by the command
/// line's own parser: ``simulate_options(scenario)`` lists them with their defaults.
#[pyfunction]
#[pyo3(signature = (scenario, *, seed=1, truth=None, out=None, **options))]
pub fn simulate(
    py: Python<'_>,
    scenario: &str,
    seed: u64,
    truth: Option<&Bound<'_, PyAny>>,
    out: Option<PathBuf>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Simulation> {
    let mut sc = scenario_with(scenario, &arguments(options)?).map_err(option_error)?;
    if let Some(t) = truth {
        let src = source(t, "<truth>")?;
        let text = match &src {
            Source::File(p) => std::fs::read_to_string(p)
                .map_err(|e| crate::util::to_py(Error::io(p, "cannot read", e)))?,
            Source::Text { text, .. } => text.clone(),
        };
        let sensor = Sensor::from_truth_json(&text)
            .map_err(|e| PyValueError::new_err(format!("{}: {e}", src.name())))?;
        sc.tool_mut().sensor = Some(sensor);
    }
    let sim = py
        .detach(|| -> gyrocomp::Result<SimOutput> {
            let sim = sc.simulate(seed)?;
            if let Some(dir) = &out {
                sim.write(dir)?;
            }
            Ok(sim)
        })
        .py()?;
    let log = Py::new(
        py,
        Log {
            log: sim.log.clone(),
        },
    )?;
    Ok(Simulation { sim, log })
}

/// The options of a scenario with their defaults, one ``name = default`` a line (the
/// names carry their units: ``duration_s``, ``rpm``, ``arw_deg_rt_h``; ``gyrocomp
/// simulate SCENARIO --help`` describes each).
#[pyfunction]
pub fn simulate_options(scenario: &str) -> PyResult<String> {
    let options = options_of(scenario).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(options
        .iter()
        .map(|(name, default)| match default {
            // an option the scenario's own default or the tool's grade decides
            serde_json::Value::Null => format!("{name} = (the scenario's default)\n"),
            d => format!("{name} = {d}\n"),
        })
        .collect())
}

//! `shepherd._shepherd`: the Python module's native half. It only converts types and calls
//! the library's verbs (`run_experiment`, the sweep, `compare`); the Python package
//! `shepherd` over it holds the docstrings, the stubs and the conveniences.
//!
//! Long work runs with the GIL released, on a worker thread, while the calling thread waits
//! and polls for signals: Ctrl-C sets the run's interrupt flag (the run ends as `interrupted`
//! with its files finished) and is raised as `KeyboardInterrupt` when the work has stopped
//! (`threads`). A Python controller re-takes the GIL only for its own call (`law`). The
//! experiment (`experiment`), the studies (`studies`), the environments' episodes (`gym`)
//! and the conversions of Python values (`convert`) each have their file; this one holds the
//! exceptions and the module.

mod convert;
mod experiment;
mod gym;
mod law;
mod studies;
mod threads;

use numpy::PyArray1;
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use shepherd::error::Error;

use experiment::{load, PyExperiment};
use law::{controllers, register_controller};
use studies::{run_compare, run_sweep};

create_exception!(
    _shepherd,
    ConfigError,
    PyValueError,
    "Bad input: an experiment, a key, a value or a file (the command line's exit code 2)."
);
create_exception!(
    _shepherd,
    SimulationError,
    PyRuntimeError,
    "A run failed numerically (non-finite state, step limit, solver failure): exit code 3."
);
create_exception!(
    _shepherd,
    OutputError,
    PyOSError,
    "An output could not be written or its location cannot be used: exit codes 2 and 4."
);
create_exception!(
    _shepherd,
    StudyError,
    PyRuntimeError,
    "A study could not compute its result (exit code 1)."
);

/// The Python exception for a library error, chosen by its kind; `ConfigError` carries the
/// experiment key it concerns as `.key`.
pub(crate) fn to_py(py: Python<'_>, e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Config(c) => {
            let err = ConfigError::new_err(in_python_words(&msg));
            let _ = err.value(py).setattr("key", c.key);
            err
        }
        Error::Output { .. } | Error::File(_) | Error::Sim(_) | Error::Observe(_) => {
            let path = e.path().map(|p| p.display().to_string());
            let err = OutputError::new_err(msg);
            // `.path`, not OSError's `filename`: setting that would change the message.
            let _ = err.value(py).setattr("path", path);
            err
        }
        Error::Numerical { time, .. } | Error::Law { time, .. } => {
            let err = SimulationError::new_err(msg);
            let _ = err.value(py).setattr("time", time);
            err
        }
        Error::Study(_) => StudyError::new_err(msg),
        Error::Interrupted(_) => pyo3::exceptions::PyKeyboardInterrupt::new_err(msg),
        Error::Worker(_) => pyo3::exceptions::PyRuntimeError::new_err(msg),
    }
}

pub(crate) fn config_err(py: Python<'_>, e: shepherd::config::ConfigError) -> PyErr {
    to_py(py, Error::Config(e))
}

/// A message of the command line's in a Python caller's words: an override is a `set=`
/// entry there, not `--set`.
fn in_python_words(message: &str) -> String {
    match message.strip_prefix("--set ") {
        Some(rest) => format!("set entry {rest}"),
        None => message.to_string(),
    }
}

/// Every stop reason and what it means, from the one place that says (`StopReason`):
/// {name: {"failure": bool, "complete": bool, "ends_episode": "terminated" | "truncated"}}.
fn stop_reasons(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use shepherd::run::{EpisodeEnd, StopReason};
    let all = PyDict::new(py);
    for r in StopReason::ALL {
        let d = PyDict::new(py);
        d.set_item("failure", r.is_failure())?;
        d.set_item("complete", r.is_complete())?;
        let end = match r.ends_episode_as() {
            EpisodeEnd::Terminated => "terminated",
            EpisodeEnd::Truncated => "truncated",
        };
        d.set_item("ends_episode", end)?;
        all.set_item(r.as_str(), d)?;
    }
    Ok(all)
}

/// The version of the native module (the crate's).
/// A run's MCAP read back (`shepherd.read`): `meta` (the file's `shepherd` metadata),
/// `summary_record` (its `shepherd.summary` metadata: a finished run's own values), the
/// arrays of [`convert::trace_arrays`] (positions as the file keeps them, float32 widened),
/// `steps` and `rhs_evals` per sample, `events` as a run's summary lists them, and its
/// `provenance` (if it holds one: the run's, less the command line).
#[pyfunction]
fn read_mcap<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let r = shepherd::record::read_mcap(&path).map_err(|e| to_py(py, e.into()))?;
    let d = PyDict::new(py);
    d.set_item("meta", r.meta.clone())?;
    d.set_item("summary_record", r.summary.clone())?;
    let (s, n) = (r.t.len(), r.sheep.first().map_or(0, Vec::len));
    let (k, m) = (
        r.targets.first().map_or(0, Vec::len),
        r.shepherds.first().map_or(0, Vec::len),
    );
    let flat = |rows: &[Vec<shepherd::model::Vec2>]| -> Vec<f64> {
        rows.iter().flatten().flatten().copied().collect()
    };
    let (sheep, targets, shepherds) = (flat(&r.sheep), flat(&r.targets), flat(&r.shepherds));
    d.set_item("t", PyArray1::from_vec(py, r.t))?;
    d.set_item("V", PyArray1::from_vec(py, r.v))?;
    d.set_item("target_distance", PyArray1::from_vec(py, r.target_distance))?;
    d.set_item("tracking_error", PyArray1::from_vec(py, r.tracking_error))?;
    d.set_item(
        "min_pair_distance",
        PyArray1::from_vec(py, r.min_pair_distance),
    )?;
    d.set_item("sliding", PyArray1::from_vec(py, r.sliding))?;
    d.set_item("steps", PyArray1::from_vec(py, r.steps))?;
    d.set_item("rhs_evals", PyArray1::from_vec(py, r.rhs_evals))?;
    convert::set_positions(&d, [s, n, k, m], sheep, targets, shepherds)?;
    // The recording's provenance: the build's, less the command line it leaves out.
    if let Some(p) = shepherd::provenance::Provenance::from_properties(&r.meta) {
        d.set_item("provenance", convert::to_python(py, &p)?)?;
    }
    let events = pyo3::types::PyList::empty(py);
    for e in &r.events {
        let ev = PyDict::new(py);
        ev.set_item("t", e.t)?;
        ev.set_item("kind", &e.kind)?;
        ev.set_item("message", &e.message)?;
        events.append(ev)?;
    }
    d.set_item("events", events)?;
    Ok(d)
}

/// The `shepherd` command line run in this process (`python -m shepherd`, the `shepherd`
/// script a wheel installs): the binary's program, `shepherd::cli::main`, with `argv` (the
/// program's name first). Returns its exit code.
#[pyfunction]
fn cli_main(py: Python<'_>, argv: Vec<String>) -> u8 {
    py.detach(|| shepherd::cli::main(argv))
}

#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[pymodule]
fn _shepherd(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // Plain progress lines (where stderr is not a terminal) go through `sys.stderr`, so that a
    // notebook shows them under the cell and pytest's capture sees them.
    shepherd::observe::route_progress_lines(|line| {
        Python::attach(|py| {
            let text = format!("{line}\n");
            let written = py
                .import("sys")
                .and_then(|sys| sys.getattr("stderr"))
                .and_then(|err| err.call_method1("write", (text.as_str(),)).map(|_| err))
                .and_then(|err| err.call_method0("flush"));
            if written.is_err() {
                eprint!("{text}");
            }
        })
    });
    m.add(
        "PROGRESS_EVERY",
        shepherd::observe::PROGRESS_EVERY.as_secs_f64(),
    )?;
    m.add("STOP_REASONS", stop_reasons(py)?)?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    m.add("StudyError", py.get_type::<StudyError>())?;
    m.add_class::<PyExperiment>()?;
    m.add_class::<gym::PyEpisodes>()?;
    m.add_function(wrap_pyfunction!(gym::render_frame, m)?)?;
    m.add_function(wrap_pyfunction!(gym::obs_rows, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(register_controller, m)?)?;
    m.add_function(wrap_pyfunction!(controllers, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(run_compare, m)?)?;
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(cli_main, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    Ok(())
}

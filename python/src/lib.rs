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

/// A run's saved CSV or MCAP read back (`shepherd.read`), by its extension: the arrays and
/// summary of [`convert::saved_arrays`].
#[pyfunction]
fn read_run<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let r = shepherd::record::read_run(&path).map_err(|e| to_py(py, e.into()))?;
    convert::saved_arrays(py, r)
}

/// The `shepherd` command line run in this process (`python -m shepherd`, the `shepherd`
/// script a wheel installs): the binary's program, `shepherd::cli::main`, with `argv` (the
/// program's name first). Returns its exit code.
#[pyfunction]
fn cli_main(py: Python<'_>, argv: Vec<String>) -> u8 {
    py.detach(|| shepherd::cli::main(argv))
}

/// Each of `m` shepherds' target among `k` when a law does not choose
/// (`shepherd::control::assigned`): the rule the team laws, the observations and the
/// multi-agent environments' infos share.
#[pyfunction]
fn assignment(m: usize, k: usize) -> PyResult<Vec<usize>> {
    if k == 0 {
        return Err(crate::ConfigError::new_err("assignment: no targets"));
    }
    Ok((0..m).map(|j| shepherd::control::assigned(j, k)).collect())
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
    // The crate's version, the package's `shepherd.__version__`.
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("STOP_REASONS", stop_reasons(py)?)?;
    // The stop reasons the built-in rewards score.
    m.add(
        "TARGET_REACHED",
        shepherd::run::StopReason::TargetReached.as_str(),
    )?;
    m.add("COLLISION", shepherd::run::StopReason::Collision.as_str())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    m.add("StudyError", py.get_type::<StudyError>())?;
    m.add_class::<PyExperiment>()?;
    m.add_class::<gym::PyEpisodes>()?;
    m.add_function(wrap_pyfunction!(gym::render_frame, m)?)?;
    m.add_function(wrap_pyfunction!(gym::obs_rows, m)?)?;
    m.add_function(wrap_pyfunction!(gym::info_keys, m)?)?;
    m.add_function(wrap_pyfunction!(assignment, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(register_controller, m)?)?;
    m.add_function(wrap_pyfunction!(controllers, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(run_compare, m)?)?;
    m.add_function(wrap_pyfunction!(read_run, m)?)?;
    m.add_function(wrap_pyfunction!(cli_main, m)?)?;
    Ok(())
}

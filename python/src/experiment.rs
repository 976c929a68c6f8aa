//! The native `Experiment`: a validated experiment, loaded as the command line loads one, and
//! its run (arrays out, the GIL released).

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use shepherd::config::Experiment;
use shepherd::control::Controller;
use shepherd::record::Outputs;
use shepherd::run::{run_experiment, Keep, Limits, RunRequest};

use crate::convert::{overrides, to_python, trace_arrays};
use crate::law::PyController;
use crate::threads::{detached, progress_mode};
use crate::{config_err, to_py};

/// A validated experiment.
#[pyclass(name = "Experiment", module = "shepherd._shepherd", frozen)]
pub(crate) struct PyExperiment {
    pub(crate) exp: Experiment,
    /// What it was loaded from, so that more overrides load it again as the CLI would.
    path: Option<PathBuf>,
    sets: Vec<String>,
}

#[pymethods]
impl PyExperiment {
    /// The experiment as a commented TOML file (what `shepherd config` prints).
    fn to_toml(&self) -> String {
        self.exp.to_commented_toml()
    }

    /// The resolved experiment as a dict of sections (every value explicit).
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.exp.canonical_spec())
    }

    /// The experiment's name (its output files' stem).
    #[getter]
    fn name(&self) -> String {
        self.exp.name.clone()
    }

    /// Number of sheep N.
    #[getter]
    fn n_sheep(&self) -> usize {
        self.exp.n_sheep()
    }

    /// Number of shepherds M.
    #[getter]
    fn n_shepherds(&self) -> usize {
        self.exp.n_shepherds()
    }

    /// Number of targets K.
    #[getter]
    fn n_targets(&self) -> usize {
        self.exp.team.targets.len()
    }

    /// Settings given that the chosen method or law does not use, and for a sweep file that
    /// its `[sweep]` does not apply to `run` (as the command line warns).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        let mut w = self.exp.warnings.clone();
        w.extend(self.exp.ignored_sweep());
        w
    }

    /// The same experiment with `set` applied on top of it.
    fn with_set(&self, py: Python<'_>, set: &Bound<'_, PyAny>) -> PyResult<Self> {
        // The file loaded again with the earlier overrides and then these (a later one wins),
        // as `shepherd run FILE --set … --set …`: the same validation and warnings.
        let mut sets = self.sets.clone();
        sets.extend(overrides(Some(set))?);
        load_experiment(py, self.path.clone(), sets)
    }

    /// Runs the experiment. Returns (summary JSON, arrays dict, files list, the failure
    /// message of a run that failed numerically or None); the Python layer makes a `Run`.
    #[pyo3(signature = (controller=None, out=None, csv=false, rrd=false, mcap=false, force=false, states=true, max_wall=None, progress=None))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        &self,
        py: Python<'py>,
        controller: Option<Bound<'py, PyAny>>,
        out: Option<PathBuf>,
        csv: bool,
        rrd: bool,
        mcap: bool,
        force: bool,
        states: bool,
        max_wall: Option<f64>,
        progress: Option<f64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let given: Option<Arc<PyController>> = match controller {
            None => None,
            Some(c) => Some(Arc::new(PyController::from_py(&c)?)),
        };
        let exp = &self.exp;
        let outputs = Outputs {
            csv,
            rrd,
            mcap,
            viewer: None,
            force,
            csv_sheep: exp.csv_sheep,
        };
        let ctrl = given.clone().map(|c| c as Arc<dyn Controller>);
        let progress = progress_mode(progress)?;
        let result = detached(py, move |flag| {
            run_experiment(
                exp,
                RunRequest {
                    controller: ctrl,
                    outputs,
                    dir: out,
                    limits: Limits {
                        interrupt: Some(flag),
                        max_wall,
                        ..Limits::default()
                    },
                    keep: if states { Keep::States } else { Keep::Scalars },
                    progress,
                    ..RunRequest::default()
                },
            )
        })?;
        if let Some(e) = given.as_ref().and_then(|c| c.take_error()) {
            return Err(e);
        }
        let r = result.map_err(|e| to_py(py, e))?;
        let summary = to_python(py, &r.reported())?;
        let failure = r.summary.failure_error().map(|e| e.to_string());
        let files = PyList::new(py, r.files.iter().map(|p| p.display().to_string()))?;
        let arrays = match &r.trace {
            Some(trace) => trace_arrays(py, exp, trace)?,
            None => PyDict::new(py),
        };
        PyTuple::new(
            py,
            [
                summary,
                arrays.into_any(),
                files.into_any(),
                failure.into_pyobject(py)?.into_any(),
            ],
        )
    }
}

/// Loads an experiment file (the embedded default, Fig. 1a, if `path` is None) with `set`
/// overrides.
#[pyfunction]
#[pyo3(signature = (path=None, set=None))]
pub(crate) fn load(
    py: Python<'_>,
    path: Option<PathBuf>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyExperiment> {
    load_experiment(py, path, overrides(set)?)
}

pub(crate) fn load_experiment(
    py: Python<'_>,
    path: Option<PathBuf>,
    sets: Vec<String>,
) -> PyResult<PyExperiment> {
    let exp = Experiment::load(path.as_deref(), &sets).map_err(|e| config_err(py, e))?;
    Ok(PyExperiment { exp, path, sets })
}

//! The studies from Python: a sweep and an integrator comparison, run as the command line runs
//! them (the same folders), with the GIL released and a Python law's exception re-raised.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::PyList;

use shepherd::config::Experiment;
use shepherd::control::Controller;
use shepherd::study::{compare, sweep};

use crate::convert::{overrides, table_rows, to_python, to_toml};
use crate::experiment::PyExperiment;
use crate::law::{clear_law_errors, take_law_error, PyController};
use crate::threads::{detached, progress_mode, python_ensemble};
use crate::{config_err, to_py};

/// A sweep's answer: its folder, the files written, the warnings, the run records, the
/// outcome rows.
type SweepAnswer<'py> = (
    String,
    Vec<String>,
    Vec<String>,
    Bound<'py, PyList>,
    Bound<'py, PyList>,
);

/// Runs (or resumes) a sweep into `out`; returns the folder, the files written, the warnings,
/// every run record of the folder in task order (dicts, as `runs.jsonl` holds them) and the
/// rows of `outcomes.csv` (dicts of typed values). `warn` is called with each warning once
/// the folder is open, before any run (the lines `shepherd sweep` prints).
#[pyfunction]
#[pyo3(signature = (path=None, set=None, jobs=None, out=None, record_failures=0, progress=None, fresh=false, adaptive=None, warn=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_sweep<'py>(
    py: Python<'py>,
    path: Option<PathBuf>,
    set: Option<&Bound<'_, PyAny>>,
    jobs: Option<usize>,
    out: Option<PathBuf>,
    record_failures: usize,
    progress: Option<f64>,
    fresh: bool,
    adaptive: Option<&Bound<'_, PyAny>>,
    warn: Option<&Bound<'_, PyAny>>,
) -> PyResult<SweepAnswer<'py>> {
    shepherd::study::check_jobs(jobs, "jobs").map_err(|e| config_err(py, e))?;
    let mut sets = overrides(set)?;
    // `adaptive={...}` is `[sweep.adaptive]`, after (and over) any `set=` entry of it.
    if let Some(a) = adaptive {
        let value =
            to_toml(a).map_err(|why| crate::ConfigError::new_err(format!("adaptive: {why}")))?;
        sets.push(format!("sweep.adaptive={value}"));
    }
    let def = sweep::SweepDef::load(path.as_deref(), &sets).map_err(|e| config_err(py, e))?;
    let out = out.unwrap_or_else(|| def.default_out());
    clear_law_errors();
    let mode = progress_mode(progress)?;
    let opened = py
        .detach(|| sweep::open_as(&def, &out, (1, 1), fresh))
        .map_err(|e| to_py(py, e))?;
    let warnings = opened.warnings();
    if let Some(w) = warn {
        for line in &warnings {
            w.call1((line,))?;
        }
    }
    let report = detached(py, |flag| {
        let ensemble = python_ensemble(jobs, flag).with_progress(def.name.clone(), mode);
        opened.run(&ensemble, record_failures)
    })?;
    if let Some(e) = take_law_error() {
        return Err(e);
    }
    let report = report.map_err(|e| to_py(py, e))?;
    if report.interrupted {
        return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "interrupted; run the same sweep again to resume",
        ));
    }
    let runs = PyList::empty(py);
    for r in &report.runs {
        runs.append(to_python(py, &sweep::record_value(r))?)?;
    }
    Ok((
        out.display().to_string(),
        report
            .files
            .iter()
            .map(|f| f.display().to_string())
            .collect(),
        warnings,
        runs,
        table_rows(py, &report.outcomes)?,
    ))
}

/// A comparison's answer: its folder, the files written, the printed table, the rows of
/// `results.csv` and of `recommendation.csv`.
type CompareAnswer<'py> = (
    String,
    Vec<String>,
    String,
    Bound<'py, PyList>,
    Bound<'py, PyList>,
);

/// The experiment with the caller's controller object in place of its law, if one is given,
/// and that controller (whose errors are asked for after the run).
fn with_given(
    py: Python<'_>,
    experiment: &PyExperiment,
    controller: Option<Bound<'_, PyAny>>,
) -> PyResult<(Experiment, Option<Arc<PyController>>)> {
    let Some(c) = controller else {
        return Ok((experiment.exp.clone(), None));
    };
    let c = Arc::new(PyController::from_py(&c)?);
    let exp = experiment
        .exp
        .with_controller(c.clone() as Arc<dyn Controller>)
        .map_err(|e| config_err(py, e))?;
    Ok((exp, Some(c)))
}

/// Compares integrators on an experiment into `out`; returns the folder, the files, the
/// table `shepherd compare` prints and the rows of `results.csv` and `recommendation.csv`.
/// `warn` is called with each line the command line tells before it runs.
#[pyfunction]
#[pyo3(signature = (experiment, integrators=None, tol=None, dts=None, atol_factor=None, dynamics=None, reference=None, seeds=None, repeats=None, norm=None, max_wall=None, out=None, rrd=true, jobs=None, controller=None, progress=None, warn=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_compare<'py>(
    py: Python<'py>,
    experiment: &PyExperiment,
    integrators: Option<Vec<String>>,
    tol: Option<Vec<f64>>,
    dts: Option<Vec<f64>>,
    atol_factor: Option<f64>,
    dynamics: Option<Vec<String>>,
    reference: Option<String>,
    seeds: Option<String>,
    repeats: Option<i64>,
    norm: Option<String>,
    max_wall: Option<f64>,
    out: Option<PathBuf>,
    rrd: bool,
    jobs: Option<usize>,
    controller: Option<Bound<'_, PyAny>>,
    progress: Option<f64>,
    warn: Option<&Bound<'_, PyAny>>,
) -> PyResult<CompareAnswer<'py>> {
    let cerr = |e| config_err(py, e);
    shepherd::study::check_jobs(jobs, "jobs").map_err(cerr)?;
    let (exp, given) = with_given(py, experiment, controller)?;
    let mut settings = compare::CompareSettings {
        seeds,
        repeats,
        max_wall,
        out,
        rrd,
        ..compare::CompareSettings::default()
    };
    let grid = &mut settings.grid;
    if let Some(m) = integrators {
        grid.methods = m
            .iter()
            .map(|s| s.parse())
            .collect::<Result<_, _>>()
            .map_err(cerr)?;
    }
    if let Some(t) = tol {
        grid.tols = t;
    }
    if let Some(d) = dts {
        grid.dts = d;
    }
    if let Some(a) = atol_factor {
        grid.atol_factor = a;
    }
    if let Some(d) = dynamics {
        grid.dynamics = d
            .iter()
            .map(|s| s.parse())
            .collect::<Result<_, _>>()
            .map_err(cerr)?;
    }
    grid.reference = reference;
    if let Some(n) = norm {
        settings.norm = n.parse().map_err(cerr)?;
    }
    let compare::Prepared {
        options: opts,
        notes,
    } = settings.prepare(&exp).map_err(|e| to_py(py, e))?;
    if let Some(w) = warn {
        for line in &notes {
            w.call1((line,))?;
        }
    }
    let out = opts.out.clone();
    clear_law_errors();
    let mode = progress_mode(progress)?;
    let result = detached(py, |flag| {
        let ensemble = python_ensemble(jobs, flag).with_progress("compare", mode);
        compare::compare(&exp, &opts, &ensemble)
    })?;
    if let Some(e) = given
        .as_ref()
        .and_then(|c| c.take_error())
        .or_else(take_law_error)
    {
        return Err(e);
    }
    let c = result.map_err(|e| to_py(py, e))?;
    Ok((
        out.display().to_string(),
        c.files.iter().map(|f| f.display().to_string()).collect(),
        compare::table(&c),
        table_rows(py, &compare::results(&c))?,
        table_rows(py, &compare::recommendation(&c))?,
    ))
}

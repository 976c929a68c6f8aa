//! `shepherd._shepherd`: the Python module's native half. It only converts types and calls
//! the library's verbs (`run_experiment`, the sweep, `compare`); the Python package
//! `shepherd` over it holds the docstrings, the stubs and the conveniences.
//!
//! Long work runs with the GIL released, on a worker thread, while the calling thread waits
//! and polls for signals: Ctrl-C sets the run's interrupt flag (the run ends as `interrupted`
//! with its files finished) and is raised as `KeyboardInterrupt` when the work has stopped.
//! A Python controller re-takes the GIL only for its own call.

mod gym;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use shepherd::config::Experiment;
use shepherd::control::{self, ControlInput, Controller, Domain, FnLaw, Param};
use shepherd::error::Error;
use shepherd::model::Vec2;
use shepherd::observe::ProgressMode;
use shepherd::record::Outputs;
use shepherd::run::{run_experiment, Keep, Limits, RunRequest};
use shepherd::study::ensemble::WorkerLoop;
use shepherd::study::{compare, sweep, Ensemble, WorkerScope};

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
fn to_py(py: Python<'_>, e: Error) -> PyErr {
    let msg = e.to_string();
    match e {
        Error::Config(c) => {
            let err = ConfigError::new_err(msg);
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

fn config_err(py: Python<'_>, e: shepherd::config::ConfigError) -> PyErr {
    to_py(py, Error::Config(e))
}

/// Runs `work` with the GIL released on a worker thread; the calling thread polls for
/// signals meanwhile. On Ctrl-C the interrupt flag is set and, once `work` has returned, the
/// `KeyboardInterrupt` is raised (what `work` returned is dropped: its files are finished).
fn detached<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(Arc<AtomicBool>) -> T + Send,
) -> PyResult<T> {
    let flag = Arc::new(AtomicBool::new(false));
    let (result, signal) = py.detach(|| {
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        std::thread::scope(|s| {
            let f = flag.clone();
            let h = s.spawn(move || {
                let r = with_thread_state(|| work(f));
                let _ = tx.send(());
                r
            });
            let mut signal: Option<PyErr> = None;
            loop {
                match rx.recv_timeout(Duration::from_millis(50)) {
                    Ok(()) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                        if signal.is_none() {
                            if let Err(e) = Python::attach(|py| py.check_signals()) {
                                flag.store(true, Ordering::SeqCst);
                                signal = Some(e);
                            }
                        }
                    }
                }
            }
            (h.join(), signal)
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    result.map_err(|_| PyRuntimeError::new_err("shepherd: the run's worker thread panicked"))
}

/// Runs `f` on this (non-Python) thread with a Python thread state made once and the GIL
/// released: a Python controller's calls inside then only re-take the GIL (cheap) instead of
/// making and dropping a thread state each time (8.4 µs against 0.5 µs per call).
fn with_thread_state<T>(f: impl FnOnce() -> T + Send) -> T
where
    T: Send,
{
    Python::attach(|py| py.detach(f))
}

/// The progress report of a call given `progress` seconds between lines in a log (`None`:
/// no report); on a terminal it is the command line's redrawn line or bar.
fn progress_mode(every: Option<f64>) -> PyResult<Option<ProgressMode>> {
    let Some(s) = every else { return Ok(None) };
    let every = shepherd::observe::progress_interval(s)
        .map_err(|why| ConfigError::new_err(format!("progress: {s}: {why}")))?;
    Ok(ProgressMode::stderr(true, every))
}

/// An ensemble whose workers each hold a Python thread state ([`with_thread_state`]).
fn python_ensemble(jobs: Option<usize>, flag: Arc<AtomicBool>) -> Ensemble {
    let mut e = Ensemble::new(jobs, flag);
    e.worker_scope = Some(WorkerScope(Arc::new(|body: &mut WorkerLoop<'_>| {
        with_thread_state(body)
    })));
    e
}

/// `--set`-style overrides from a dict {"section.key": value}, or from "section.key=value"
/// strings as the command line takes them (one, or a list or tuple of them).
fn overrides(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    let Some(set) = set else {
        return Ok(out);
    };
    let bad = |v: &Bound<'_, PyAny>| {
        ConfigError::new_err(format!(
            "set: give a dict {{\"model.K1\": 3.0}} or \"key=value\" strings, got {}",
            v.repr().map_or_else(|_| "?".into(), |r| r.to_string())
        ))
    };
    // A string is checked as `--set` is: Experiment::load parses it (Override::parse).
    let raw = |v: &Bound<'_, PyAny>| v.extract::<String>().map_err(|_| bad(v));
    if let Ok(d) = set.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                ConfigError::new_err(format!(
                    "set: keys must be strings like \"model.K1\", got {k}"
                ))
            })?;
            let value =
                to_toml(&v).map_err(|why| ConfigError::new_err(format!("set: {key}: {why}")))?;
            out.push(format!("{key}={value}"));
        }
    } else if set.is_instance_of::<pyo3::types::PyString>() {
        out.push(raw(set)?);
    } else if set.is_instance_of::<pyo3::types::PyList>()
        || set.is_instance_of::<pyo3::types::PyTuple>()
    {
        for v in set.try_iter()? {
            out.push(raw(&v?)?);
        }
    } else {
        return Err(bad(set));
    }
    Ok(out)
}

/// A Python value as a TOML value.
fn to_toml(v: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    use toml::Value;
    if v.is_none() {
        return Err("None has no TOML form".into());
    }
    // A numpy scalar (np.int64 from np.arange, np.float64, np.bool_) as the Python number it
    // holds: np.int64 is no Python int, and read as a float it would be refused by an
    // integer key. Arrays (they have a length) are sequences, below.
    let numpy = v.get_type().module().is_ok_and(|m| m == "numpy");
    if numpy && !v.hasattr("__len__").unwrap_or(true) {
        if let Ok(item) = v.call_method0("item") {
            return to_toml(&item);
        }
    }
    if let Ok(b) = v.cast::<pyo3::types::PyBool>() {
        return Ok(Value::Boolean(b.is_true()));
    }
    if let Ok(i) = v.cast::<pyo3::types::PyInt>() {
        return i
            .extract::<i64>()
            .map(Value::Integer)
            .map_err(|e| e.to_string());
    }
    if let Ok(f) = v.extract::<f64>() {
        if v.cast::<pyo3::types::PyString>().is_err() {
            return Ok(Value::Float(f));
        }
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(Value::String(s));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| "table keys must be strings".to_string())?;
            t.insert(k, to_toml(&x)?);
        }
        return Ok(Value::Table(t));
    }
    if let Ok(it) = v.try_iter() {
        let mut a = Vec::new();
        for x in it {
            a.push(to_toml(&x.map_err(|e| e.to_string())?)?);
        }
        return Ok(Value::Array(a));
    }
    Err(format!(
        "{} has no TOML form",
        v.get_type().name().map_or("?".into(), |n| n.to_string())
    ))
}

/// A validated experiment.
#[pyclass(name = "Experiment", module = "shepherd._shepherd", frozen)]
struct PyExperiment {
    exp: Experiment,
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

    /// The resolved experiment as JSON text (every value explicit).
    fn config_json(&self) -> String {
        serde_json::to_string(&self.exp.canonical_spec()).expect("a spec serialises")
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
        let summary = serde_json::to_string(&r.summary).expect("a summary serialises");
        let failure = r.summary.failure_error().map(|e| e.to_string());
        let files = PyList::new(py, r.files.iter().map(|p| p.display().to_string()))?;
        let arrays = PyDict::new(py);
        if let Some(trace) = &r.trace {
            let t: Vec<f64> = trace.samples.iter().map(|s| s.t).collect();
            let s = t.len();
            arrays.set_item("t", PyArray1::from_vec(py, t))?;
            let col = |f: &dyn Fn(&shepherd::observe::TracePoint) -> f64| {
                trace.samples.iter().map(f).collect::<Vec<f64>>()
            };
            arrays.set_item("V", PyArray1::from_vec(py, col(&|p| p.v)))?;
            arrays.set_item(
                "target_distance",
                PyArray1::from_vec(py, col(&|p| p.target_distance)),
            )?;
            arrays.set_item(
                "tracking_error",
                PyArray1::from_vec(py, col(&|p| p.tracking_error)),
            )?;
            arrays.set_item(
                "min_pair_distance",
                PyArray1::from_vec(py, col(&|p| p.min_pair_distance)),
            )?;
            arrays.set_item(
                "sliding",
                PyArray1::from_vec(
                    py,
                    trace
                        .samples
                        .iter()
                        .map(|p| p.mode == shepherd::Mode::Sliding)
                        .collect::<Vec<bool>>(),
                ),
            )?;
            if !trace.states.is_empty() {
                let n = exp.n_sheep();
                let target = exp.target;
                let mut sheep = Vec::with_capacity(s * n * 2);
                let mut tgt = Vec::with_capacity(s * 2);
                let mut shp = Vec::with_capacity(s * 2);
                for st in &trace.states {
                    for i in 0..n {
                        sheep.push(st[i]);
                        sheep.push(st[n + i]);
                    }
                    tgt.push(st[target]);
                    tgt.push(st[n + target]);
                    shp.push(st[2 * n]);
                    shp.push(st[2 * n + 1]);
                }
                arrays.set_item("sheep", PyArray1::from_vec(py, sheep).reshape([s, n, 2])?)?;
                arrays.set_item("target", PyArray1::from_vec(py, tgt).reshape([s, 2])?)?;
                arrays.set_item("shepherd", PyArray1::from_vec(py, shp).reshape([s, 2])?)?;
            }
        }
        PyTuple::new(
            py,
            [
                summary.into_pyobject(py)?.into_any(),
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
fn load(
    py: Python<'_>,
    path: Option<PathBuf>,
    set: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyExperiment> {
    load_experiment(py, path, overrides(set)?)
}

fn load_experiment(
    py: Python<'_>,
    path: Option<PathBuf>,
    sets: Vec<String>,
) -> PyResult<PyExperiment> {
    let exp = Experiment::load(path.as_deref(), &sets).map_err(|e| config_err(py, e))?;
    Ok(PyExperiment { exp, path, sets })
}

/// A Python callable as a controller: `law(x_T, y, w_T, xdot_T)` or, with `swarm`,
/// `law(x_T, y, w_T, xdot_T, positions)` → (u_x, u_y). The first exception it raises is kept
/// (and re-raised when the run returns); the controller then returns NaN, so that the run
/// stops at once (`non_finite` or `solver_failure`).
struct PyController {
    name: String,
    law: Py<PyAny>,
    swarm: bool,
    error: ErrorSlot,
    /// The positions array handed to a swarm law (taken only with the GIL held).
    positions: Mutex<Option<Py<PyArray2<f64>>>>,
}

impl std::fmt::Debug for PyController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PyController({})", self.name)
    }
}

impl PyController {
    fn from_py(c: &Bound<'_, PyAny>) -> PyResult<Self> {
        // A shepherd.Controller (Python) carries its law, name and what it observes.
        let (law, name, swarm) = if c.hasattr("law")? && c.hasattr("swarm")? {
            (
                c.getattr("law")?,
                c.getattr("name")?.extract::<String>()?,
                c.getattr("swarm")?.extract::<bool>()?,
            )
        } else {
            let name = c
                .getattr("__name__")
                .and_then(|n| n.extract::<String>())
                .unwrap_or_else(|_| "python".to_string());
            (c.clone(), name, false)
        };
        if !law.is_callable() {
            return Err(ConfigError::new_err(format!(
                "controller: {name} is not callable; give a function law(x_T, y, w_T, xdot_T) -> (ux, uy)"
            )));
        }
        Ok(PyController {
            name,
            law: law.unbind(),
            swarm,
            error: Arc::new(Mutex::new(None)),
            positions: Mutex::new(None),
        })
    }

    fn take_error(&self) -> Option<PyErr> {
        let mut slot = self.error.lock().unwrap_or_else(|e| e.into_inner());
        slot.take().map(|(e, _)| e)
    }

    /// The (N, 2) positions as the read-only array this controller reuses at every call:
    /// made once, refilled from the state (no allocation per call).
    fn positions<'py>(
        &self,
        py: Python<'py>,
        s: &ControlInput<'_>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = s.swarm.len();
        let mut cached = self.positions.lock().unwrap_or_else(|e| e.into_inner());
        let pos = match cached.as_ref().map(|p| p.bind(py).clone()) {
            Some(p) if p.len().ok() == Some(n) => p,
            _ => {
                let p = PyArray2::<f64>::zeros(py, [n, 2], false);
                p.getattr("flags")?.setattr("writeable", false)?;
                *cached = Some(p.clone().unbind());
                p
            }
        };
        // SAFETY: the array is ours, C-contiguous, and only ever touched with the GIL held
        // (which this thread holds); Python sees it read-only, so nothing else writes it, and
        // no borrow of it outlives this block.
        let a = unsafe { pos.as_slice_mut() }
            .map_err(|e| PyRuntimeError::new_err(format!("positions buffer: {e}")))?;
        for i in 0..n {
            a[2 * i] = s.swarm.xs[i];
            a[2 * i + 1] = s.swarm.ys[i];
        }
        Ok(pos)
    }

    fn call(&self, py: Python<'_>, s: &ControlInput<'_>) -> PyResult<Vec2> {
        let v = |a: Vec2| PyArray1::from_slice(py, &a);
        // No allocation on the Rust side per call: the arguments go straight into the tuple.
        let paper = [v(s.x_t), v(s.y), v(s.w_t), v(s.xdot_t)].map(|a| a.into_any());
        let args = if self.swarm {
            let [a, b, c, d] = paper;
            PyTuple::new(py, [a, b, c, d, self.positions(py, s)?.into_any()])?
        } else {
            PyTuple::new(py, paper)?
        };
        let u = self.law.bind(py).call1(args)?;
        let u: (f64, f64) = u.extract().or_else(|_| {
            let seq: Vec<f64> = u.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "controller {} returned {}; it must return (ux, uy), two numbers",
                    self.name,
                    u.repr().map_or_else(|_| "?".into(), |r| r.to_string())
                ))
            })?;
            match seq.as_slice() {
                [a, b] => Ok((*a, *b)),
                _ => Err(PyValueError::new_err(format!(
                    "controller {} returned {} numbers; it must return (ux, uy)",
                    self.name,
                    seq.len()
                ))),
            }
        })?;
        Ok([u.0, u.1])
    }
}

impl Controller for PyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        // The slot is never held while the GIL is waited for (another thread may hold the
        // GIL and want the slot).
        if self
            .error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .is_some()
        {
            return [f64::NAN, f64::NAN];
        }
        match Python::attach(|py| self.call(py, s).map_err(|e| (exception_text(py, &e), e))) {
            Ok(u) => u,
            Err((what, e)) => {
                let mut slot = self.error.lock().unwrap_or_else(|e| e.into_inner());
                slot.get_or_insert((e, what));
                [f64::NAN, f64::NAN]
            }
        }
    }

    fn failure(&self) -> Option<String> {
        let slot = self.error.lock().unwrap_or_else(|e| e.into_inner());
        slot.as_ref().map(|(_, what)| what.clone())
    }
}

/// An exception as its type and message, `ValueError: …` (what a run's stop names).
fn exception_text(py: Python<'_>, e: &PyErr) -> String {
    let kind = e
        .get_type(py)
        .name()
        .map_or_else(|_| "exception".to_string(), |n| n.to_string());
    let text = e
        .value(py)
        .str()
        .map_or_else(|_| String::new(), |s| s.to_string());
    if text.is_empty() {
        kind
    } else {
        format!("{kind}: {text}")
    }
}

/// Where a Python law keeps the first exception it raised, with its type and message.
type ErrorSlot = Arc<Mutex<Option<(PyErr, String)>>>;

/// A law's parameters as Python sees them: (key, default, doc).
type ParamRow = (String, f64, String);

/// The registered Python laws' error slots, to raise what a controller raised during a study.
fn py_law_errors() -> &'static Mutex<Vec<ErrorSlot>> {
    static SLOTS: std::sync::OnceLock<Mutex<Vec<ErrorSlot>>> = std::sync::OnceLock::new();
    SLOTS.get_or_init(|| Mutex::new(Vec::new()))
}

fn take_law_error() -> Option<PyErr> {
    let slots = py_law_errors().lock().unwrap_or_else(|e| e.into_inner());
    slots
        .iter()
        .find_map(|s| s.lock().unwrap_or_else(|e| e.into_inner()).take())
        .map(|(e, _)| e)
}

fn clear_law_errors() {
    let slots = py_law_errors().lock().unwrap_or_else(|e| e.into_inner());
    for s in slots.iter() {
        s.lock().unwrap_or_else(|e| e.into_inner()).take();
    }
}

/// Registers a Python law under `name`, with parameters {key: (default, doc)}; `factory`
/// is called with the parameter values as keywords and returns the law for one run;
/// `fingerprint()` gives the law's version each time a study asks for it.
#[pyfunction]
#[pyo3(signature = (name, factory, params, swarm=false, describe=String::new(), fingerprint=None))]
fn register_controller(
    py: Python<'_>,
    name: String,
    factory: Bound<'_, PyAny>,
    params: Vec<ParamRow>,
    swarm: bool,
    describe: String,
    fingerprint: Option<Py<PyAny>>,
) -> PyResult<()> {
    if !factory.is_callable() {
        return Err(ConfigError::new_err(format!(
            "register_controller: factory of {name} is not callable"
        )));
    }
    let error: ErrorSlot = Arc::new(Mutex::new(None));
    let describe = if describe.is_empty() {
        format!("{name}, a law registered from Python")
    } else {
        describe
    };
    let params = params
        .into_iter()
        .map(|(k, d, doc)| Param::new(&k, d, &doc, Domain::Finite))
        .collect();
    let (factory, slot, law_name) = (factory.unbind(), error.clone(), name.clone());
    // Built once per run: `factory(**values)` is called for the law of that run.
    let law = FnLaw::new(&name, &describe, params, move |values, _| {
        Python::attach(|py| {
            let kwargs = PyDict::new(py);
            for (k, v) in values.iter() {
                kwargs.set_item(k, v).ok();
            }
            let law = factory.bind(py).call((), Some(&kwargs)).map_err(|e| {
                shepherd::config::ConfigError::new(format!(
                    "controller {law_name}: its factory raised {e}"
                ))
            })?;
            Ok(Arc::new(PyController {
                name: law_name.clone(),
                law: law.unbind(),
                swarm,
                error: slot.clone(),
                positions: Mutex::new(None),
            }) as Arc<dyn Controller>)
        })
    });
    let law = match fingerprint {
        Some(f) => law.with_version_fn(move || {
            Python::attach(|py| {
                f.call0(py)
                    .and_then(|v| v.extract::<String>(py))
                    .unwrap_or_else(|e| {
                        format!("python, not fingerprinted: {}", exception_text(py, &e))
                    })
            })
        }),
        None => law,
    };
    control::register(Arc::new(law)).map_err(|e| config_err(py, e))?;
    py_law_errors()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(error);
    Ok(())
}

/// The registered laws: (name, description, [(key, default, doc)]).
#[pyfunction]
fn controllers() -> Vec<(String, String, Vec<ParamRow>)> {
    control::laws()
        .iter()
        .map(|l| {
            (
                l.name().to_string(),
                l.describe().to_string(),
                l.params()
                    .iter()
                    .map(|p| (p.key.clone(), p.default, p.doc.clone()))
                    .collect(),
            )
        })
        .collect()
}

/// Runs (or resumes) a sweep into `out`; returns the folder and the files written.
#[pyfunction]
#[pyo3(signature = (path=None, set=None, jobs=None, out=None, record_failures=0, progress=None, fresh=false))]
#[allow(clippy::too_many_arguments)]
fn run_sweep(
    py: Python<'_>,
    path: Option<PathBuf>,
    set: Option<&Bound<'_, PyAny>>,
    jobs: Option<usize>,
    out: Option<PathBuf>,
    record_failures: usize,
    progress: Option<f64>,
    fresh: bool,
) -> PyResult<(String, Vec<String>, Vec<String>)> {
    if jobs == Some(0) {
        return Err(ConfigError::new_err("jobs must be at least 1"));
    }
    let sets = overrides(set)?;
    let def = sweep::SweepDef::load(path.as_deref(), &sets).map_err(|e| config_err(py, e))?;
    let out = out.unwrap_or_else(|| def.base.out_dir.join(&def.name));
    let warnings = def.warnings();
    clear_law_errors();
    let mode = progress_mode(progress)?;
    let report = detached(py, |flag| {
        let ensemble = python_ensemble(jobs, flag).with_progress(def.name.clone(), mode);
        let opened = if fresh {
            sweep::open_fresh(&def, &out, (1, 1))
        } else {
            sweep::open(&def, &out, (1, 1))
        };
        opened.and_then(|o| o.run(&ensemble, record_failures))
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
    Ok((
        out.display().to_string(),
        report
            .files
            .iter()
            .map(|f| f.display().to_string())
            .collect(),
        warnings,
    ))
}

/// Compares integrators on an experiment into `out`; returns the folder and the files.
#[pyfunction]
#[pyo3(signature = (experiment, integrators=None, tol=None, dts=None, atol_factor=None, dynamics=None, reference=None, seeds=None, repeats=None, norm=None, max_wall=None, out=None, rrd=true, jobs=None, controller=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn run_compare(
    py: Python<'_>,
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
) -> PyResult<(String, Vec<String>, String)> {
    let cerr = |e| config_err(py, e);
    if jobs == Some(0) {
        return Err(ConfigError::new_err("jobs must be at least 1"));
    }
    let given = match controller {
        None => None,
        Some(c) => Some(Arc::new(PyController::from_py(&c)?)),
    };
    let exp = match &given {
        None => experiment.exp.clone(),
        Some(c) => experiment
            .exp
            .with_controller(c.clone() as Arc<dyn Controller>)
            .map_err(cerr)?,
    };
    let mut grid = compare::CompareGrid::default();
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
    let (points, reference) = grid.points(&exp).map_err(cerr)?;
    let out = out.unwrap_or_else(|| exp.out_dir.join(format!("compare-{}", exp.name)));
    let opts = compare::CompareOptions {
        grid: points,
        reference,
        seeds: seeds
            .as_deref()
            .map(compare::parse_seeds)
            .transpose()
            .map_err(cerr)?
            .unwrap_or_default(),
        repeats: compare::Repeats::from_flag(repeats).map_err(cerr)?,
        norm: match norm {
            Some(n) => n.parse().map_err(cerr)?,
            None => compare::Norm::Max,
        },
        max_wall,
        out: out.clone(),
        rrd,
    };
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
    ))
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
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(register_controller, m)?)?;
    m.add_function(wrap_pyfunction!(controllers, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(run_compare, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    Ok(())
}

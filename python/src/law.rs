//! Python laws as controllers: a callable called with what the shepherd knows (one shepherd's
//! arrays, or a team's), its first exception kept for the run's stop and re-raised, and
//! `register_controller` with the law's fingerprint for studies.

use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use shepherd::control::{self, ControlInput, Controller, Domain, FnLaw, Param, Target, TeamInput};
use shepherd::model::{ModelParams, Vec2};

use crate::{config_err, ConfigError};

/// A Python callable as a controller: `law(x_T, y, w_T, xdot_T)` or, with `swarm`,
/// `law(x_T, y, w_T, xdot_T, positions)` → (u_x, u_y), each argument of shape (2,) (in a team,
/// each shepherd on its assigned target). A team law (`team`) gets the whole team at once:
/// `x_T` (K, 2), `y` (M, 2), `w_T` (K, 2), `xdot_T` (K, 2) in the field's coordinates, and
/// returns an (M, 2) array. The first exception it raises is kept (and re-raised when the run
/// returns); the controller then returns NaN, so that the run stops at once
/// (`controller_error`).
pub(crate) struct PyController {
    name: String,
    law: Py<PyAny>,
    swarm: bool,
    team: bool,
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
    pub(crate) fn from_py(c: &Bound<'_, PyAny>) -> PyResult<Self> {
        // A shepherd.Controller (Python) carries its law, name and what it observes.
        let (law, name, swarm, team) = if c.hasattr("law")? && c.hasattr("swarm")? {
            let team = c
                .getattr("team")
                .map_or(Ok(false), |t| t.extract::<bool>())?;
            (
                c.getattr("law")?,
                c.getattr("name")?.extract::<String>()?,
                c.getattr("swarm")?.extract::<bool>()?,
                team,
            )
        } else {
            let name = c
                .getattr("__name__")
                .and_then(|n| n.extract::<String>())
                .unwrap_or_else(|_| "python".to_string());
            (c.clone(), name, false, false)
        };
        if !law.is_callable() {
            return Err(ConfigError::new_err(format!(
                "controller: {name} is not callable; give a function law(x_T, y, w_T, xdot_T) -> (ux, uy)"
            )));
        }
        Ok(PyController::new(
            name,
            law.unbind(),
            swarm,
            team,
            Arc::new(Mutex::new(None)),
        ))
    }

    fn new(name: String, law: Py<PyAny>, swarm: bool, team: bool, error: ErrorSlot) -> Self {
        PyController {
            name,
            law,
            swarm,
            team,
            error,
            positions: Mutex::new(None),
        }
    }

    pub(crate) fn take_error(&self) -> Option<PyErr> {
        let mut slot = self.error.lock().unwrap_or_else(|e| e.into_inner());
        slot.take().map(|(e, _)| e)
    }

    /// The (N, 2) positions as the read-only array this controller reuses at every call:
    /// made once, refilled from the state (no allocation per call).
    fn positions<'py>(
        &self,
        py: Python<'py>,
        xs: &[f64],
        ys: &[f64],
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = xs.len();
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
            a[2 * i] = xs[i];
            a[2 * i + 1] = ys[i];
        }
        Ok(pos)
    }

    /// A team law's call: the team's arrays in, an (M, 2) array out (its shape checked).
    fn call_team(&self, py: Python<'_>, s: &TeamInput<'_>, out: &mut [Vec2]) -> PyResult<()> {
        let (m, k) = (s.n_shepherds(), s.n_targets());
        let rows = |v: Vec<f64>, r: usize| PyArray1::from_vec(py, v).reshape([r, 2]);
        let x: Vec<f64> = (0..k).flat_map(|i| s.target_position(i)).collect();
        let mut args = vec![
            rows(x, k)?.into_any(),
            rows(s.shepherds.to_vec(), m)?.into_any(),
            rows(s.w.iter().flatten().copied().collect(), k)?.into_any(),
            rows(s.xdot.iter().flatten().copied().collect(), k)?.into_any(),
        ];
        if self.swarm {
            args.push(self.positions(py, s.xs, s.ys)?.into_any());
        }
        let u = self.law.bind(py).call1(PyTuple::new(py, args)?)?;
        let np = py.import("numpy")?;
        let a = np
            .call_method1("asarray", (&u, "float64"))
            .map_err(|_| self.wrong_shape(&u, m))?;
        let shape: Vec<usize> = a.getattr("shape")?.extract()?;
        if shape != [m, 2] {
            return Err(self.wrong_shape(&u, m));
        }
        let flat: Vec<f64> = a.call_method0("ravel")?.call_method0("tolist")?.extract()?;
        for (o, c) in out.iter_mut().zip(flat.chunks_exact(2)) {
            *o = [c[0], c[1]];
        }
        Ok(())
    }

    /// The refusal of what a team law returned: the shape it gave and the one expected.
    fn wrong_shape(&self, u: &Bound<'_, PyAny>, m: usize) -> PyErr {
        let got = u
            .getattr("shape")
            .and_then(|s| s.repr())
            .map(|r| format!("an array of shape {r}"))
            .or_else(|_| u.repr().map(|r| r.to_string()))
            .unwrap_or_else(|_| "?".into());
        ConfigError::new_err(format!(
            "controller {} returned {got}; a team law returns one velocity per shepherd, shape ({m}, 2)",
            self.name
        ))
    }

    /// Runs `f` with the GIL unless the law failed before, keeping its first exception; false
    /// if it failed (now or before).
    fn guarded(&self, f: impl FnOnce(Python<'_>) -> PyResult<()>) -> bool {
        // The slot is never held while the GIL is waited for (another thread may hold the
        // GIL and want the slot).
        if self
            .error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .is_some()
        {
            return false;
        }
        match Python::attach(|py| f(py).map_err(|e| (exception_text(py, &e), e))) {
            Ok(()) => true,
            Err((what, e)) => {
                let mut slot = self.error.lock().unwrap_or_else(|e| e.into_inner());
                slot.get_or_insert((e, what));
                false
            }
        }
    }

    fn call(&self, py: Python<'_>, s: &ControlInput<'_>) -> PyResult<Vec2> {
        if self.team {
            // A team law with one shepherd and one target: its arrays have one row each, in
            // the field's coordinates.
            let o = s.swarm.origin;
            let field = |p: Vec2| [p[0] + o[0], p[1] + o[1]];
            let team = TeamInput {
                targets: &[Target {
                    index: s.swarm.target,
                    goal: o,
                }],
                w: &[s.w_t],
                xdot: &[s.xdot_t],
                shepherds: &field(s.y),
                xs: s.swarm.xs,
                ys: s.swarm.ys,
                model: &ModelParams::default(),
            };
            let mut u = [[0.0; 2]];
            self.call_team(py, &team, &mut u)?;
            return Ok(u[0]);
        }
        let v = |a: Vec2| PyArray1::from_slice(py, &a);
        // No allocation on the Rust side per call: the arguments go straight into the tuple.
        let paper = [v(s.x_t), v(s.y), v(s.w_t), v(s.xdot_t)].map(|a| a.into_any());
        let args = if self.swarm {
            let [a, b, c, d] = paper;
            let pos = self.positions(py, s.swarm.xs, s.swarm.ys)?;
            PyTuple::new(py, [a, b, c, d, pos.into_any()])?
        } else {
            PyTuple::new(py, paper)?
        };
        let u = self.law.bind(py).call1(args)?;
        let u: (f64, f64) = u.extract().or_else(|_| {
            let seq: Vec<f64> = u.extract().map_err(|_| {
                // One velocity per shepherd, (M, 2): a team law given as a plain function.
                let rows = u
                    .getattr("shape")
                    .ok()
                    .and_then(|s| s.extract::<Vec<usize>>().ok())
                    .is_some_and(|s| s.len() == 2)
                    || u.extract::<Vec<Vec<f64>>>().is_ok();
                ConfigError::new_err(format!(
                    "controller {} returned {}; it must return (ux, uy), two numbers{}",
                    self.name,
                    u.repr().map_or_else(
                        |_| "?".into(),
                        |r| {
                            r.to_string()
                                .split_whitespace()
                                .collect::<Vec<_>>()
                                .join(" ")
                        }
                    ),
                    if rows {
                        " (for a team law, one velocity per shepherd, use \
                         shepherd.Controller(law, team=True))"
                    } else {
                        ""
                    }
                ))
            })?;
            match seq.as_slice() {
                [a, b] => Ok((*a, *b)),
                _ => Err(ConfigError::new_err(format!(
                    "controller {} returned {} numbers; it must return (ux, uy), shape (2,)",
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
        let mut u = [f64::NAN, f64::NAN];
        if !self.guarded(|py| self.call(py, s).map(|v| u = v)) {
            return [f64::NAN, f64::NAN];
        }
        u
    }

    fn control_team(&self, s: &TeamInput<'_>, out: &mut [Vec2]) {
        if !self.team {
            // A one-shepherd law: each shepherd on its assigned target.
            for (j, u) in out.iter_mut().enumerate() {
                *u = self.control(&s.input(j));
            }
            return;
        }
        if !self.guarded(|py| self.call_team(py, s, out)) {
            out.fill([f64::NAN, f64::NAN]);
        }
    }

    fn failure(&self) -> Option<String> {
        let slot = self.error.lock().unwrap_or_else(|e| e.into_inner());
        slot.as_ref().map(|(_, what)| what.clone())
    }
}

/// An exception as its type and message, `ValueError: …` (what a run's stop names).
pub(crate) fn exception_text(py: Python<'_>, e: &PyErr) -> String {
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

pub(crate) fn take_law_error() -> Option<PyErr> {
    let slots = py_law_errors().lock().unwrap_or_else(|e| e.into_inner());
    slots
        .iter()
        .find_map(|s| s.lock().unwrap_or_else(|e| e.into_inner()).take())
        .map(|(e, _)| e)
}

pub(crate) fn clear_law_errors() {
    let slots = py_law_errors().lock().unwrap_or_else(|e| e.into_inner());
    for s in slots.iter() {
        s.lock().unwrap_or_else(|e| e.into_inner()).take();
    }
}

/// Registers a Python law under `name`, with parameters {key: (default, doc)}; `factory`
/// is called with the parameter values as keywords and returns the law for one run;
/// `fingerprint()` gives the law's version each time a study asks for it.
#[pyfunction]
#[pyo3(signature = (name, factory, params, swarm=false, describe=String::new(), fingerprint=None, team=false, replace=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn register_controller(
    py: Python<'_>,
    name: String,
    factory: Bound<'_, PyAny>,
    params: Vec<ParamRow>,
    swarm: bool,
    describe: String,
    fingerprint: Option<Py<PyAny>>,
    team: bool,
    replace: bool,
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
            Ok(Arc::new(PyController::new(
                law_name.clone(),
                law.unbind(),
                swarm,
                team,
                slot.clone(),
            )) as Arc<dyn Controller>)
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
    let law = Arc::new(law);
    if replace {
        control::register_replacing(law)
    } else {
        control::register(law)
    }
    .map_err(|e| config_err(py, e))?;
    py_law_errors()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(error);
    Ok(())
}

/// The registered laws: (name, description, [(key, default, doc)]).
#[pyfunction]
pub(crate) fn controllers() -> Vec<(String, String, Vec<ParamRow>)> {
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

//! The environment's native half: [`PyEpisodes`], a batch of episodes ([`EpisodeBatch`]) that
//! `shepherd.gym` steps. One call steps every episode on the library's worker threads with the
//! GIL released and answers with batched numpy arrays; rewards, spaces, seeding and autoreset
//! live in Python.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use shepherd::config::Experiment;
use shepherd::error::Error;
use shepherd::model::Vec2;
use shepherd::plot::{frame_rgb, Frame};
use shepherd::record::Outputs;
use shepherd::run::{Episode, EpisodeBatch, EpisodeSpec, Snapshot};

use crate::experiment::PyExperiment;
use crate::to_py;

/// What one episode reports after a call.
struct Report {
    snap: Snapshot,
    /// The observation rows, flattened (x, y per row).
    obs: Vec<f32>,
    /// Events logged during the call: (t, kind, message).
    events: Vec<(f64, &'static str, String)>,
    /// The summary (JSON) when the episode ended during the call.
    summary: Option<String>,
}

/// The observation layouts.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Obs {
    /// Target, shepherd, then every sheep (N + 2 rows).
    Full,
    /// x_T, y, w_T, ẋ_T (4 rows): what the paper's shepherd knows.
    Paper,
}

fn report(e: &mut Episode, obs: Obs, ended_now: bool) -> Report {
    let snap = e.snapshot();
    let rows: Vec<f32> = match obs {
        Obs::Paper => [snap.x_t, snap.y, snap.w_t, snap.xdot_t]
            .iter()
            .flatten()
            .map(|v| *v as f32)
            .collect(),
        Obs::Full => {
            let l = e.problem().layout();
            let s = e.state();
            let mut v = Vec::with_capacity(2 * (l.n + 2));
            v.extend([snap.x_t[0] as f32, snap.x_t[1] as f32]);
            v.extend([snap.y[0] as f32, snap.y[1] as f32]);
            for (x, y) in l.xs(s).iter().zip(l.ys(s)) {
                v.push(*x as f32);
                v.push(*y as f32);
            }
            v
        }
    };
    let events = e
        .take_events()
        .iter()
        .map(|ev| (ev.t, ev.kind.as_str(), ev.message.clone()))
        .collect();
    let summary = if ended_now {
        e.summary()
            .map(|s| serde_json::to_string(s).expect("a summary serialises"))
    } else {
        None
    };
    Report {
        snap,
        obs: rows,
        events,
        summary,
    }
}

/// A batch of episodes stepped together (`shepherd.gym`'s engine; not for direct use).
#[pyclass(name = "Episodes", module = "shepherd._shepherd")]
pub struct PyEpisodes {
    batch: EpisodeBatch,
    control_period: f64,
    obs: Obs,
}

impl PyEpisodes {
    fn reports<'py>(&self, py: Python<'py>, reports: Vec<Report>) -> PyResult<Bound<'py, PyDict>> {
        let n = reports.len();
        let rows = reports.first().map_or(0, |r| r.obs.len() / 2);
        if reports.iter().any(|r| r.obs.len() != 2 * rows) {
            return Err(PyValueError::new_err(
                "the episodes of a batch have different numbers of sheep",
            ));
        }
        let d = PyDict::new(py);
        let obs: Vec<f32> = reports.iter().flat_map(|r| r.obs.iter().copied()).collect();
        d.set_item("obs", PyArray1::from_vec(py, obs).reshape([n, rows, 2])?)?;
        let col = |f: &dyn Fn(&Snapshot) -> f64| -> Vec<f64> {
            reports.iter().map(|r| f(&r.snap)).collect()
        };
        d.set_item("t", PyArray1::from_vec(py, col(&|s| s.t)))?;
        d.set_item(
            "target_distance",
            PyArray1::from_vec(py, col(&|s| s.target_distance)),
        )?;
        d.set_item(
            "pair_distance",
            PyArray1::from_vec(py, col(&|s| s.pair_distance)),
        )?;
        d.set_item(
            "min_pair_distance",
            PyArray1::from_vec(py, col(&|s| s.min_pair_distance)),
        )?;
        d.set_item("V", PyArray1::from_vec(py, col(&|s| s.v)))?;
        let stops: Vec<Option<&str>> = reports
            .iter()
            .map(|r| r.snap.stop.map(|s| s.as_str()))
            .collect();
        d.set_item("stop", PyList::new(py, stops)?)?;
        let events = PyList::empty(py);
        for r in &reports {
            let evs = PyList::empty(py);
            for (t, k, m) in &r.events {
                evs.append(PyTuple::new(
                    py,
                    [
                        t.into_pyobject(py)?.into_any(),
                        k.into_pyobject(py)?.into_any(),
                        m.into_pyobject(py)?.into_any(),
                    ],
                )?)?;
            }
            events.append(evs)?;
        }
        d.set_item("events", events)?;
        let summaries: Vec<Option<String>> = reports.into_iter().map(|r| r.summary).collect();
        d.set_item("summary", PyList::new(py, summaries)?)?;
        Ok(d)
    }
}

#[pymethods]
impl PyEpisodes {
    /// `n` empty slots stepped on `threads` worker threads (default: one per core, at most n).
    #[new]
    #[pyo3(signature = (n, control_period, obs, threads=None))]
    fn new(n: usize, control_period: f64, obs: &str, threads: Option<usize>) -> PyResult<Self> {
        let obs = match obs {
            "full" => Obs::Full,
            "paper" => Obs::Paper,
            other => {
                return Err(PyValueError::new_err(format!(
                    "obs must be \"full\" or \"paper\", not {other:?}"
                )))
            }
        };
        if !(control_period.is_finite() && control_period > 0.0) {
            return Err(PyValueError::new_err(format!(
                "control_period must be a positive number, not {control_period}"
            )));
        }
        let threads =
            threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |p| p.get()));
        let batch = EpisodeBatch::new(n, threads).map_err(|e| Python::attach(|py| to_py(py, e)))?;
        Ok(PyEpisodes {
            batch,
            control_period,
            obs,
        })
    }

    /// Number of worker threads.
    #[getter]
    fn threads(&self) -> usize {
        self.batch.threads()
    }

    /// Starts episodes in the slots `index` (ending what ran there) from `experiment`, each
    /// with its placement seed or its positions ((N, 2) array); `record` is a list of
    /// "csv"/"rrd"/"mcap". Returns the answers of every slot (as `step`).
    #[pyo3(signature = (index, experiment, seeds, positions=None, record=Vec::new(), out=None))]
    #[allow(clippy::too_many_arguments)]
    fn start<'py>(
        &mut self,
        py: Python<'py>,
        index: Vec<usize>,
        experiment: &PyExperiment,
        seeds: Vec<Option<u64>>,
        positions: Option<Vec<Option<PyReadonlyArray2<'py, f64>>>>,
        record: Vec<String>,
        out: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.batch.len();
        if seeds.len() != index.len() || index.iter().any(|&i| i >= n) {
            return Err(PyValueError::new_err("start: bad slot indices or seeds"));
        }
        let mut outputs = Outputs::default();
        for r in &record {
            match r.as_str() {
                "csv" => outputs.csv = true,
                "rrd" => outputs.rrd = true,
                "mcap" => outputs.mcap = true,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "record: {other:?} is not one of \"csv\", \"rrd\", \"mcap\""
                    )))
                }
            }
        }
        // The experiments are made here (bad input is raised before anything starts).
        let mut specs: BTreeMap<usize, EpisodeSpec> = BTreeMap::new();
        for (k, (&i, seed)) in index.iter().zip(&seeds).enumerate() {
            let given = positions
                .as_ref()
                .and_then(|p| p.get(k))
                .and_then(|p| p.as_ref());
            let exp: Experiment = match (given, seed) {
                (Some(p), _) => {
                    let a = p.as_array();
                    if a.ncols() != 2 {
                        return Err(PyValueError::new_err(format!(
                            "positions must have shape (N, 2), not {:?}",
                            p.shape()
                        )));
                    }
                    let rows: Vec<Vec2> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
                    experiment
                        .exp
                        .with_positions(rows, "reset options positions")
                        .map_err(|e| to_py(py, e.into()))?
                }
                (None, Some(s)) => experiment
                    .exp
                    .with(|spec| spec.scenario.seed = *s)
                    .map_err(|e| to_py(py, e.into()))?,
                (None, None) => experiment.exp.clone(),
            };
            specs.insert(
                i,
                EpisodeSpec {
                    experiment: Arc::new(exp),
                    control_period: self.control_period,
                    outputs: outputs.clone(),
                    dir: out.clone(),
                },
            );
        }
        let specs = Arc::new(specs);
        let obs = self.obs;
        let reports = py.detach(|| {
            self.batch
                .map(Arc::new(move |i, slot: &mut Option<Episode>| {
                    let Some(spec) = specs.get(&i) else {
                        return Ok(slot.as_mut().map(|e| report(e, obs, false)));
                    };
                    if let Some(old) = slot.as_mut() {
                        old.end()?;
                    }
                    let mut e = Episode::start(spec)?;
                    let over = e.summary().is_some();
                    let r = report(&mut e, obs, over);
                    *slot = Some(e);
                    Ok::<_, Error>(Some(r))
                }))
        });
        let reports = collect(py, reports)?;
        self.reports(py, reports)
    }

    /// Holds `actions[i]` for one control period in every episode i with `active[i]` (all by
    /// default); answers with batched arrays.
    #[pyo3(signature = (actions, active=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        active: Option<Vec<bool>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.batch.len();
        let a = actions.as_array();
        if a.nrows() != n || a.ncols() != 2 {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}, 2), not {:?}",
                actions.shape()
            )));
        }
        let u: Vec<Vec2> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
        if u.iter().flatten().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("an action is not finite"));
        }
        let active = active.unwrap_or_else(|| vec![true; n]);
        if active.len() != n {
            return Err(PyValueError::new_err(
                "active must have one entry per episode",
            ));
        }
        let (u, active) = (Arc::new(u), Arc::new(active));
        let obs = self.obs;
        let reports = py.detach(|| {
            self.batch
                .map(Arc::new(move |i, slot: &mut Option<Episode>| {
                    let Some(e) = slot.as_mut() else {
                        return Ok(None);
                    };
                    let was_over = e.summary().is_some();
                    if active[i] && !was_over {
                        e.step(u[i])?;
                    }
                    let ended = !was_over && e.summary().is_some();
                    Ok::<_, Error>(Some(report(e, obs, ended)))
                }))
        });
        let reports = collect(py, reports)?;
        self.reports(py, reports)
    }

    /// The velocity the registered law `name` (with `params`) commands in every episode now,
    /// as an (n, 2) array: the baselines act through this.
    #[pyo3(signature = (name, params=None))]
    fn law<'py>(
        &self,
        py: Python<'py>,
        name: String,
        params: Option<BTreeMap<String, f64>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let params = Arc::new(params.unwrap_or_default());
        let name = Arc::new(name);
        let out = py.detach(|| {
            self.batch
                .map(Arc::new(move |_, slot: &mut Option<Episode>| {
                    match slot.as_mut() {
                        Some(e) => e.law_velocity(&name, &params),
                        // A slot with no episode yet stands still.
                        None => Ok([0.0, 0.0]),
                    }
                }))
        });
        let rows: Vec<Vec2> = match out {
            Ok(v) => v
                .into_iter()
                .collect::<Result<_, _>>()
                .map_err(|e| to_py(py, e))?,
            Err(e) => return Err(to_py(py, e)),
        };
        let n = rows.len();
        let flat: Vec<f64> = rows.into_iter().flatten().collect();
        Ok(PyArray1::from_vec(py, flat).reshape([n, 2])?.into_any())
    }

    /// Ends the episodes in the slots `index` that are not over (their recordings are
    /// finished); returns each one's summary JSON and files.
    fn end<'py>(&mut self, py: Python<'py>, index: Vec<usize>) -> PyResult<Bound<'py, PyList>> {
        let index = Arc::new(index);
        let out = py.detach(|| {
            self.batch
                .map(Arc::new(move |i, slot: &mut Option<Episode>| {
                    if !index.contains(&i) {
                        return Ok(None);
                    }
                    let Some(e) = slot.as_mut() else {
                        return Ok(None);
                    };
                    let s = serde_json::to_string(e.end()?).expect("a summary serialises");
                    let files: Vec<String> =
                        e.files().iter().map(|p| p.display().to_string()).collect();
                    Ok::<_, Error>(Some((s, files)))
                }))
        });
        let list = PyList::empty(py);
        for r in collect(py, out)? {
            list.append(r)?;
        }
        Ok(list)
    }

    /// Slot `i`'s sheep positions (N, 2), shepherd (2,) and target index, for pictures.
    fn positions<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyTuple>> {
        let out = py.detach(|| {
            self.batch
                .map(Arc::new(move |k, slot: &mut Option<Episode>| {
                    if k != i {
                        return None;
                    }
                    let e = slot.as_ref()?;
                    let l = e.problem().layout();
                    let s = e.state();
                    let sheep: Vec<f64> = l
                        .xs(s)
                        .iter()
                        .zip(l.ys(s))
                        .flat_map(|(x, y)| [*x, *y])
                        .collect();
                    Some((
                        sheep,
                        l.shepherd(s),
                        e.problem().target(),
                        e.problem().stop_radius,
                    ))
                }))
        });
        let found = out.map_err(|e| to_py(py, e))?.into_iter().flatten().next();
        let Some((sheep, y, target, r)) = found else {
            return Err(PyValueError::new_err(format!("no episode in slot {i}")));
        };
        let n = sheep.len() / 2;
        PyTuple::new(
            py,
            [
                PyArray1::from_vec(py, sheep).reshape([n, 2])?.into_any(),
                PyArray1::from_vec(py, y.to_vec()).into_any(),
                target.into_pyobject(py)?.into_any(),
                r.into_pyobject(py)?.into_any(),
            ],
        )
    }
}

/// The answers of every slot, or the first error raised as its Python exception.
fn collect<R>(
    py: Python<'_>,
    answers: Result<Vec<Result<Option<R>, Error>>, Error>,
) -> PyResult<Vec<R>> {
    let answers = answers.map_err(|e| to_py(py, e))?;
    let mut out = Vec::with_capacity(answers.len());
    for a in answers {
        match a {
            Ok(Some(r)) => out.push(r),
            Ok(None) => {}
            Err(e) => return Err(to_py(py, e)),
        }
    }
    Ok(out)
}

/// The field drawn as an RGB image (height, width, 3) uint8, +y up, as the figures.
#[pyfunction]
#[pyo3(signature = (sheep, target, shepherd, target_trail, shepherd_trail, stop_radius, bounds, title, width=480, height=480))]
#[allow(clippy::too_many_arguments)]
pub fn render_frame<'py>(
    py: Python<'py>,
    sheep: PyReadonlyArray2<'py, f64>,
    target: usize,
    shepherd: [f64; 2],
    target_trail: PyReadonlyArray2<'py, f64>,
    shepherd_trail: PyReadonlyArray2<'py, f64>,
    stop_radius: f64,
    bounds: ((f64, f64), (f64, f64)),
    title: String,
    width: u32,
    height: u32,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = |a: &PyReadonlyArray2<'py, f64>| -> Vec<[f64; 2]> {
        a.as_array()
            .rows()
            .into_iter()
            .map(|r| [r[0], r[1]])
            .collect()
    };
    let frame = Frame {
        title,
        sheep: pts(&sheep),
        target,
        shepherd,
        target_trail: pts(&target_trail),
        shepherd_trail: pts(&shepherd_trail),
        stop_radius,
        bounds,
    };
    let rgb =
        frame_rgb(&frame, width, height).map_err(pyo3::exceptions::PyRuntimeError::new_err)?;
    Ok(PyArray1::from_vec(py, rgb)
        .reshape([height as usize, width as usize, 3])?
        .into_any())
}

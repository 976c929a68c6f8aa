//! What the episodes answer a call with: each episode's report (its snapshot, observation,
//! targets' distances, events and summary), built into one environment's info or a batch's
//! arrays in Python's own objects.

use numpy::ndarray::{Dimension, IntoDimension};
use numpy::{Element, PyArray, PyArray1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use shepherd::run::{Episode, EpisodeEnd, Observation, Snapshot};
use shepherd::summary::Summary;

use super::PyEpisodes;
use crate::convert::to_python;

/// What one episode reports after a call.
pub(super) struct Report {
    pub(super) snap: Snapshot,
    /// The observation rows, flattened (x, y per row).
    pub(super) obs: Vec<f32>,
    /// |x_k − g_k| of each target k.
    pub(super) target_distances: Vec<f64>,
    /// Events logged during the call: (t, kind, message).
    pub(super) events: Vec<(f64, &'static str, String)>,
    /// The summary when the episode ended during the call (boxed: a report is moved several
    /// times on its way out of a batch, and a summary inline made each move a large copy,
    /// a sixth of a small swarm's report work).
    pub(super) summary: Option<Box<Summary>>,
}

impl Report {
    /// The observation as one environment hands it out: an (rows, 2) float32 array.
    pub(super) fn obs_array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(array_of(py, &self.obs, [self.obs.len() / 2, 2])?.into_any())
    }

    /// Whether the episode's stop reason ends it as `end` (the library's rule,
    /// `StopReason::ends_episode_as`); false while it runs.
    pub(super) fn ends_as(&self, end: EpisodeEnd) -> bool {
        self.snap.stop.is_some_and(|s| s.ends_episode_as() == end)
    }
}

/// One scalar of an episode's snapshot, a column of a batch's answer.
type Column = fn(&Snapshot) -> f64;

/// An episode's scalars as the environments hand them out, key and value: a batch's columns
/// and one environment's info alike, and the keys the vector environments' infos take
/// ([`info_keys`]).
const SCALARS: [(&str, Column); 5] = [
    ("t", |s| s.t),
    ("target_distance", |s| s.target_distance),
    ("pair_distance", |s| s.pair_distance),
    ("min_pair_distance", |s| s.min_pair_distance),
    ("V", |s| s.v),
];

/// [`SCALARS`] with their keys as Python strings, made once (`PyString::intern` would look
/// each up at every call).
pub(super) fn scalars(py: Python<'_>) -> impl Iterator<Item = (&Bound<'_, PyString>, Column)> {
    static KEYS: pyo3::sync::PyOnceLock<Vec<Py<PyString>>> = pyo3::sync::PyOnceLock::new();
    let keys = KEYS.get_or_init(py, || {
        SCALARS
            .iter()
            .map(|(k, _)| PyString::intern(py, k).unbind())
            .collect()
    });
    keys.iter()
        .zip(SCALARS)
        .map(move |(k, (_, f))| (k.bind(py), f))
}

/// The keys of a vector environment's infos that are an episode's values (its scalars, its
/// targets' distances with `agents`, its stop reason), in their order: the Python vector
/// environments read them here.
#[pyfunction]
pub fn info_keys(agents: bool) -> Vec<&'static str> {
    let mut keys: Vec<&str> = SCALARS.iter().map(|(k, _)| *k).collect();
    if agents {
        // After the largest target distance, each target's.
        keys.insert(2, "target_distances");
    }
    keys.push("stop_reason");
    keys
}

pub(super) fn report(e: &mut Episode, obs: Observation, ended_now: bool) -> Report {
    let snap = e.snapshot();
    let p = e.problem();
    let s = e.state();
    let mut rows: Vec<f32> = Vec::new();
    obs.write(p, s, &snap, &mut rows);
    let target_distances = (0..p.n_targets())
        .map(|k| p.target_distance_of(s, k))
        .collect();
    let events = e
        .take_events()
        .iter()
        .map(|ev| (ev.t, ev.kind.as_str(), ev.message.clone()))
        .collect();
    let summary = if ended_now {
        e.summary().cloned().map(Box::new)
    } else {
        None
    };
    Report {
        snap,
        obs: rows,
        target_distances,
        events,
        summary,
    }
}

impl PyEpisodes {
    /// One episode's info as the single environments hand it out (the one builder of it):
    /// its scalars, its events, whether `v_max` clipped the actions just held (`clipped`: one
    /// bool; per shepherd, a list, where the batch is per agent), once it is over its
    /// `stop_reason` and, at the call it ended, its `summary`; per agent also every target's
    /// distance to its goal (`target_distances`).
    pub(super) fn info<'py>(
        &self,
        py: Python<'py>,
        r: &Report,
        clipped_rows: Option<&[bool]>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let info = PyDict::new(py);
        for (key, f) in scalars(py) {
            info.set_item(key, f(&r.snap))?;
        }
        info.set_item(pyo3::intern!(py, "events"), events_list(py, &r.events)?)?;
        let agents = self.obs.per_agent();
        if let Some(rows) = clipped_rows {
            let key = pyo3::intern!(py, "clipped");
            if agents {
                info.set_item(key, rows)?;
            } else {
                info.set_item(key, rows.contains(&true))?;
            }
        }
        if let Some(stop) = r.snap.stop {
            info.set_item(pyo3::intern!(py, "stop_reason"), stop.as_str())?;
        }
        if let Some(summary) = &r.summary {
            info.set_item(
                pyo3::intern!(py, "summary"),
                to_python(py, summary.as_ref())?,
            )?;
        }
        if agents {
            info.set_item(pyo3::intern!(py, "target_distances"), &r.target_distances)?;
        }
        Ok(info)
    }

    pub(super) fn reports<'py>(
        &self,
        py: Python<'py>,
        reports: Vec<Report>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = reports.len();
        let rows = reports.first().map_or(0, |r| r.obs.len() / 2);
        if reports.iter().any(|r| r.obs.len() != 2 * rows) {
            return Err(PyValueError::new_err(
                "the episodes of a batch have different numbers of sheep",
            ));
        }
        let d = PyDict::new(py);
        let obs: Vec<f32> = reports.iter().flat_map(|r| r.obs.iter().copied()).collect();
        d.set_item(pyo3::intern!(py, "obs"), array_of(py, &obs, [n, rows, 2])?)?;
        // Each episode's scalars, a column apiece.
        for (key, f) in scalars(py) {
            let col: Vec<f64> = reports.iter().map(|r| f(&r.snap)).collect();
            d.set_item(key, PyArray1::from_slice(py, &col))?;
        }
        let k = reports.first().map_or(0, |r| r.target_distances.len());
        let dist: Vec<f64> = reports
            .iter()
            .flat_map(|r| r.target_distances.iter().copied())
            .collect();
        d.set_item(
            pyo3::intern!(py, "target_distances"),
            array_of(py, &dist, [n, k])?,
        )?;
        // The stop reasons ("" while an episode runs; one Python string per reason, not per
        // episode) and how each ends the episode, by the library's rule
        // (`StopReason::ends_episode_as`): masks, so that Python matches no strings per step.
        let mut names: Vec<(&'static str, Py<PyAny>)> = Vec::new();
        let stops: Vec<Py<PyAny>> = reports
            .iter()
            .map(|r| {
                let s = r.snap.stop.map_or("", |s| s.as_str());
                if let Some((_, o)) = names.iter().find(|(n, _)| *n == s) {
                    return o.clone_ref(py);
                }
                let o = PyString::new(py, s).into_any().unbind();
                names.push((s, o.clone_ref(py)));
                o
            })
            .collect();
        // How many episodes have a stop reason: 0 lets the Python side skip the masks and
        // string matches of a step where every episode runs on.
        let stopped = reports.iter().filter(|r| r.snap.stop.is_some()).count();
        d.set_item(pyo3::intern!(py, "n_stopped"), stopped)?;
        d.set_item(
            pyo3::intern!(py, "stop_reason"),
            PyArray1::from_vec(py, stops),
        )?;
        let ends =
            |end: EpisodeEnd| -> Vec<bool> { reports.iter().map(|r| r.ends_as(end)).collect() };
        d.set_item(
            pyo3::intern!(py, "terminated"),
            PyArray1::from_slice(py, &ends(EpisodeEnd::Terminated)),
        )?;
        d.set_item(
            pyo3::intern!(py, "truncated"),
            PyArray1::from_slice(py, &ends(EpisodeEnd::Truncated)),
        )?;
        let ended: Vec<bool> = reports.iter().map(|r| r.summary.is_some()).collect();
        d.set_item(pyo3::intern!(py, "ended"), PyArray1::from_slice(py, &ended))?;
        // An episode's events: a list of (t, kind, message); the empty tuple (one shared
        // object) where there were none, the usual case.
        let events = PyList::empty(py);
        for r in &reports {
            if r.events.is_empty() {
                events.append(PyTuple::empty(py))?;
            } else {
                events.append(events_list(py, &r.events)?)?;
            }
        }
        d.set_item(pyo3::intern!(py, "events"), events)?;
        let summaries = PyList::empty(py);
        for r in &reports {
            match &r.summary {
                Some(s) => summaries.append(to_python(py, s.as_ref())?)?,
                None => summaries.append(py.None())?,
            }
        }
        d.set_item(pyo3::intern!(py, "summary"), summaries)?;
        Ok(d)
    }
}

/// The answers of every slot, or the first error raised as its Python exception.
/// A new C-ordered array of shape `dims` holding `data`: one Python object, where `from_vec`
/// adds an owner of the Rust buffer and `reshape` a view (a small batch's step made a dozen of
/// them, a fifth of its fixed cost).
pub(super) fn array_of<'py, T: Element + Copy, D: Dimension>(
    py: Python<'py>,
    data: &[T],
    dims: impl IntoDimension<Dim = D>,
) -> PyResult<Bound<'py, PyArray<T, D>>> {
    let dims = dims.into_dimension();
    if dims.size() != data.len() {
        return Err(PyValueError::new_err(format!(
            "{} values for an array of shape {:?}",
            data.len(),
            dims.slice()
        )));
    }
    let a = PyArray::<T, D>::zeros(py, dims, false);
    // SAFETY: `a` is new (no other reference to its data exists) and C-contiguous, of
    // `data.len()` initialised elements.
    let out = unsafe { a.as_slice_mut() }.map_err(|e| PyValueError::new_err(e.to_string()))?;
    out.copy_from_slice(data);
    Ok(a)
}

/// An episode's events as Python's list of (t, kind, message).
pub(super) fn events_list<'py>(
    py: Python<'py>,
    events: &[(f64, &'static str, String)],
) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for (t, k, m) in events {
        out.append(PyTuple::new(
            py,
            [
                t.into_pyobject(py)?.into_any(),
                k.into_pyobject(py)?.into_any(),
                m.into_pyobject(py)?.into_any(),
            ],
        )?)?;
    }
    Ok(out)
}

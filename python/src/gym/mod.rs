//! The environment's native half: [`PyEpisodes`], a batch of episodes ([`EpisodeBatch`]) that
//! `shepherd.gym` steps. One call steps every episode with the GIL released, on the caller's
//! thread and the library's worker threads, and answers with batched numpy arrays; rewards,
//! spaces, seeding and autoreset live in Python, the observations in the library
//! (`shepherd::run::Observation`). Its answers are built in [`answer`], frames drawn in
//! [`render`].

mod answer;
mod render;

pub use answer::info_keys;
pub use render::render_frame;

use answer::{array_of, report, Report};

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use numpy::{
    PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArrayDyn,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyTuple};

use shepherd::config::Experiment;
use shepherd::error::Error;
use shepherd::model::Vec2;
use shepherd::record::Outputs;
use shepherd::run::{field_rows, Episode, EpisodeBatch, EpisodeEnd, EpisodeSpec, Observation};

use crate::convert::to_python;
use crate::experiment::PyExperiment;
use crate::to_py;

/// Rows of an observation `obs` of `n_sheep` sheep, `n_shepherds` shepherds and `n_targets`
/// targets: the observation space's shape is (rows, 2). Centralised ("full", "paper"), or
/// one agent's (`agents`: "full", "paper", "local"); an unknown name is a ValueError.
#[pyfunction]
#[pyo3(signature = (obs, n_sheep, n_shepherds, n_targets, agents=false, sensing_radius=None))]
pub fn obs_rows(
    obs: &str,
    n_sheep: usize,
    n_shepherds: usize,
    n_targets: usize,
    agents: bool,
    sensing_radius: Option<f64>,
) -> PyResult<usize> {
    let obs = Observation::parse(obs, agents, sensing_radius)
        .map_err(|e| Python::attach(|py| crate::config_err(py, e)))?;
    Ok(obs.agent_rows(n_sheep, n_shepherds, n_targets))
}

/// What a step did, before its answer is built: each episode's report, the velocities as
/// held (n·M rows, each component within `v_max`: the rows the episodes were given), which
/// rows `v_max` changed, and M.
struct Advanced {
    reports: Vec<Report>,
    held: Arc<Vec<Vec2>>,
    clipped_rows: Vec<bool>,
    m: usize,
}

/// A batch of episodes stepped together (`shepherd.gym`'s engine; not for direct use).
#[pyclass(name = "Episodes", module = "shepherd._shepherd")]
pub struct PyEpisodes {
    batch: EpisodeBatch,
    control_period: f64,
    obs: Observation,
    /// The law a policy asks for at every step, computed ahead ([`LawAhead`]).
    ahead: Option<LawAhead>,
}

/// A built-in law's velocities computed at the end of each step, where the step already runs
/// (the caller's thread and the workers), for the law asked for since the last step: a
/// baseline policy acting through the environment then costs one hand-off to the workers a
/// step, not two (law, then step). A built-in law is a function of the state alone, so this
/// is the same call on the same state, the same bits as asking after the step; a law
/// registered from outside may keep state between calls or read the world and is always
/// called when asked. A step with no ask
/// since the last one stops it; a start or an end of slots clears what was computed.
struct LawAhead {
    name: Arc<String>,
    params: Arc<BTreeMap<String, f64>>,
    /// Every slot's answer at its current state, until handed out.
    answers: Option<Vec<Result<Option<Vec<Vec2>>, Error>>>,
    /// Whether the law was asked for since the last step.
    asked: bool,
}

/// The velocities the law `name` commands in slot `slot` now; `None` for a slot with no
/// episode yet (there is no state to ask the law about).
fn law_answer(
    slot: &mut Option<Episode>,
    name: &str,
    params: &BTreeMap<String, f64>,
) -> Result<Option<Vec<Vec2>>, Error> {
    slot.as_mut()
        .map(|e| e.law_velocities(name, params))
        .transpose()
}

/// Episodes still running when the environment goes finish their recordings without the
/// GIL (a Rerun recording's file is written then; other Python threads go on meanwhile).
impl Drop for PyEpisodes {
    fn drop(&mut self) {
        let batch = &mut self.batch;
        Python::attach(|py| py.detach(|| batch.end_running()));
    }
}

impl PyEpisodes {
    /// Slots start or end: what the step computed of the law no longer holds.
    fn forget_law_answers(&mut self) {
        if let Some(a) = self.ahead.as_mut() {
            a.answers = None;
        }
    }

    /// One control period of every episode i with `active[i]` (all by default): `step`'s
    /// work before its answer is built.
    /// `u`: every episode's M rows, episode after episode (checked here: n·M rows, M ≥ 1).
    fn advance(
        &mut self,
        py: Python<'_>,
        mut u: Vec<Vec2>,
        active: Option<PyReadonlyArray1<'_, bool>>,
        v_max: Option<f64>,
    ) -> PyResult<Advanced> {
        let n = self.batch.len();
        if u.is_empty() || !u.len().is_multiple_of(n) {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}·M, 2), M rows per episode, not ({}, 2)",
                u.len()
            )));
        }
        let m = u.len() / n;
        if let Some(r) = u.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
            // Which environment's (and which shepherd's) action, in the caller's indices.
            let (i, j) = (r / m, r % m);
            let whose = match (n, m) {
                (1, 1) => "the action".to_string(),
                (1, _) => format!("the action of shepherd {j}"),
                (_, 1) => format!("the action of environment {i}"),
                _ => format!("the action of environment {i}, shepherd {j}"),
            };
            return Err(PyValueError::new_err(format!(
                "{whose} is not finite: [{}, {}]",
                u[r][0], u[r][1]
            )));
        }
        // Each component bounded by v_max (the action space's bound), and which rows it
        // changed.
        let mut clipped_rows = vec![false; u.len()];
        if let Some(v) = v_max {
            for (row, c) in u.iter_mut().zip(&mut clipped_rows) {
                let bounded = [row[0].clamp(-v, v), row[1].clamp(-v, v)];
                *c = bounded != *row;
                *row = bounded;
            }
        }
        let active = match active {
            Some(a) => a.as_slice()?.to_vec(),
            None => vec![true; n],
        };
        if active.len() != n {
            return Err(PyValueError::new_err(
                "active must have one entry per episode",
            ));
        }
        let (u, active) = (Arc::new(u), Arc::new(active));
        let held = u.clone();
        let obs = self.obs;
        // The law asked for since the last step is computed at the states this step ends in.
        let law = match self.ahead.as_mut() {
            Some(a) if a.asked => {
                a.asked = false;
                a.answers = None;
                Some((a.name.clone(), a.params.clone()))
            }
            _ => {
                self.ahead = None;
                None
            }
        };
        let answers = py.detach(|| {
            self.batch
                .map(Arc::new(move |i, slot: &mut Option<Episode>| {
                    let r = slot.as_mut().map_or(Ok(None), |e| {
                        let was_over = e.summary().is_some();
                        if active[i] && !was_over {
                            e.step_team(&u[i * m..(i + 1) * m])?;
                        }
                        let ended = !was_over && e.summary().is_some();
                        Ok::<_, Error>(Some(report(e, obs, ended)))
                    });
                    let velocities = law
                        .as_ref()
                        .filter(|_| r.is_ok())
                        .map(|(name, params)| law_answer(slot, name, params));
                    (r, velocities)
                }))
        });
        let (reports, velocities) = match answers {
            Ok(a) => {
                let (r, v): (Vec<_>, Vec<_>) = a.into_iter().unzip();
                (Ok(r), v)
            }
            Err(e) => (Err(e), Vec::new()),
        };
        let reports = collect(py, reports)?;
        if let Some(a) = self.ahead.as_mut() {
            a.answers = velocities.into_iter().collect();
        }
        Ok(Advanced {
            reports,
            held,
            clipped_rows,
            m,
        })
    }

    /// Refuses a call made for a batch of one episode on a larger batch.
    fn one(&self, what: &str) -> PyResult<()> {
        match self.batch.len() {
            1 => Ok(()),
            n => Err(PyValueError::new_err(format!(
                "{what} answers a batch of one episode, not {n}"
            ))),
        }
    }

    /// `start`'s work before its answer is built: each slot's report.
    #[allow(clippy::too_many_arguments)]
    fn begin<'py>(
        &mut self,
        py: Python<'py>,
        index: Vec<usize>,
        experiment: &PyExperiment,
        seeds: Vec<Option<u64>>,
        positions: Option<Vec<Option<PyReadonlyArray2<'py, f64>>>>,
        record: Vec<String>,
        out: Option<PathBuf>,
    ) -> PyResult<Vec<Report>> {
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
        self.forget_law_answers();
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
        collect(py, reports)
    }
}

#[pymethods]
impl PyEpisodes {
    /// `n` empty slots stepped on `threads` threads, the caller's and workers (default: one per
    /// core, at most n); `agents`: one observation per shepherd (`obs` "paper", "full" or "local" with a
    /// `sensing_radius`), else one per episode.
    #[new]
    #[pyo3(signature = (n, control_period, obs, threads=None, agents=false, sensing_radius=None))]
    fn new(
        n: usize,
        control_period: f64,
        obs: &str,
        threads: Option<usize>,
        agents: bool,
        sensing_radius: Option<f64>,
    ) -> PyResult<Self> {
        let obs = Observation::parse(obs, agents, sensing_radius)
            .map_err(|e| Python::attach(|py| crate::config_err(py, e)))?;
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
            ahead: None,
        })
    }

    /// Number of threads stepping the episodes (the caller's and the workers).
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
        let reports = self.begin(py, index, experiment, seeds, positions, record, out)?;
        self.reports(py, reports)
    }

    /// `start` for a batch of one episode (the single environments), answered in Python's
    /// own objects: `(obs, info)`, the info as `step_one` builds it (without `clipped`: no
    /// action was held yet).
    #[pyo3(signature = (experiment, seed, positions=None, record=Vec::new(), out=None))]
    fn start_one<'py>(
        &mut self,
        py: Python<'py>,
        experiment: &PyExperiment,
        seed: Option<u64>,
        positions: Option<PyReadonlyArray2<'py, f64>>,
        record: Vec<String>,
        out: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        self.one("start_one")?;
        let reports = self.begin(
            py,
            vec![0],
            experiment,
            vec![seed],
            Some(vec![positions]),
            record,
            out,
        )?;
        let r = reports
            .first()
            .ok_or_else(|| PyRuntimeError::new_err("no episode was started"))?;
        PyTuple::new(py, [r.obs_array(py)?, self.info(py, r, None)?.into_any()])
    }

    /// Holds `actions[i]` for one control period in every episode i with `active[i]` (all by
    /// default); answers with batched arrays. A team's episodes take M rows each, episode
    /// after episode (an (n·M, 2) array).
    #[pyo3(signature = (actions, active=None, v_max=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        active: Option<PyReadonlyArray1<'py, bool>>,
        v_max: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.batch.len();
        let a = actions.as_array();
        if a.ncols() != 2 {
            return Err(PyValueError::new_err(format!(
                "actions must have shape ({n}·M, 2), M rows per episode, not {:?}",
                actions.shape()
            )));
        }
        let u: Vec<Vec2> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
        let Advanced {
            reports,
            held,
            clipped_rows,
            m,
        } = self.advance(py, u, active, v_max)?;
        let d = self.reports(py, reports)?;
        // The actions as held, (n·M, 2), and whether any of an episode's (n) or an agent's
        // (n, M) was clipped.
        d.set_item(
            pyo3::intern!(py, "actions"),
            array_of(py, held.as_flattened(), [n * m, 2])?,
        )?;
        let per_episode: Vec<bool> = clipped_rows.chunks(m).map(|c| c.contains(&true)).collect();
        d.set_item(
            pyo3::intern!(py, "clipped"),
            PyArray1::from_slice(py, &per_episode),
        )?;
        d.set_item(
            pyo3::intern!(py, "clipped_agents"),
            array_of(py, &clipped_rows, [n, m])?,
        )?;
        Ok(d)
    }

    /// `step` for a batch of one episode (the single environment), answered in Python's own
    /// objects rather than arrays of one: `(obs, info, terminated, truncated, actions)`, with
    /// `info` the environment's (`t`, `target_distance`, `pair_distance`,
    /// `min_pair_distance`, `V`, `events`, `clipped`, and once the episode is over
    /// `stop_reason` and, at the step it ended, `summary`; a per-agent batch's: `clipped` per
    /// shepherd and `target_distances`), the ends by the stop reason's rule, and the
    /// velocities as held, (M, 2). `actions`: the M velocities as a float64 or float32 array
    /// of any shape holding 2·M values in C order (an action space's (2,) or (M, 2)). The same
    /// step as `step`, the same bits.
    #[pyo3(signature = (actions, v_max=None))]
    fn step_one<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        v_max: Option<f64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        self.one("step_one")?;
        let Advanced {
            reports,
            held,
            clipped_rows,
            m,
        } = self.advance(py, velocity_rows(actions)?, None, v_max)?;
        let Some(r) = reports.into_iter().next() else {
            return Err(PyRuntimeError::new_err(
                "no episode was started: call reset() first",
            ));
        };
        let info = self.info(py, &r, Some(&clipped_rows))?;
        PyTuple::new(
            py,
            [
                r.obs_array(py)?,
                info.into_any(),
                PyBool::new(py, r.ends_as(EpisodeEnd::Terminated))
                    .to_owned()
                    .into_any(),
                PyBool::new(py, r.ends_as(EpisodeEnd::Truncated))
                    .to_owned()
                    .into_any(),
                array_of(py, held.as_flattened(), [m, 2])?.into_any(),
            ],
        )
    }

    /// The velocities the registered law `name` (with `params`) commands in every episode now,
    /// as an (n·M, 2) array (M rows per episode; `float32`: in the action spaces' dtype): the
    /// baselines act through this.
    #[pyo3(signature = (name, params=None, float32=false))]
    fn law<'py>(
        &mut self,
        py: Python<'py>,
        name: String,
        params: Option<BTreeMap<String, f64>>,
        float32: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let params = params.unwrap_or_default();
        let computed = match self.ahead.as_mut() {
            Some(a) if *a.name == name && *a.params == params => {
                a.asked = true;
                a.answers.take()
            }
            _ => None,
        };
        let out = match computed {
            Some(answers) => Ok(answers),
            None => {
                let (name, params) = (Arc::new(name), Arc::new(params));
                self.ahead = shepherd::control::is_builtin(&name).then(|| LawAhead {
                    name: name.clone(),
                    params: params.clone(),
                    answers: None,
                    asked: true,
                });
                py.detach(|| {
                    self.batch
                        .map(Arc::new(move |_, slot: &mut Option<Episode>| {
                            law_answer(slot, &name, &params)
                        }))
                })
            }
        };
        let per: Vec<Option<Vec<Vec2>>> = out
            .and_then(|v| v.into_iter().collect())
            .map_err(|e| to_py(py, e))?;
        let Some(per) = per.into_iter().collect::<Option<Vec<_>>>() else {
            return Err(PyRuntimeError::new_err(
                "call reset() before asking a policy for an action: an episode has not started",
            ));
        };
        let rows: Vec<Vec2> = per.into_iter().flatten().collect();
        let n = rows.len();
        if float32 {
            // Rounded to nearest as numpy's astype(float32) rounds: the same values.
            let flat: Vec<f32> = rows.iter().flatten().map(|&v| v as f32).collect();
            return Ok(array_of(py, &flat, [n, 2])?.into_any());
        }
        let flat: Vec<f64> = rows.into_iter().flatten().collect();
        Ok(array_of(py, &flat, [n, 2])?.into_any())
    }

    /// Ends the episodes in the slots `index` that are not over (their recordings are
    /// finished); returns each one's summary (a dict) and files.
    fn end<'py>(&mut self, py: Python<'py>, index: Vec<usize>) -> PyResult<Bound<'py, PyList>> {
        self.forget_law_answers();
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
                    let s = e.end()?.clone();
                    let files: Vec<String> =
                        e.files().iter().map(|p| p.display().to_string()).collect();
                    Ok::<_, Error>(Some((s, files)))
                }))
        });
        let list = PyList::empty(py);
        for (s, files) in collect(py, out)? {
            list.append((to_python(py, &s)?, files))?;
        }
        Ok(list)
    }

    /// The whole field of every slot as an (n, K + M + N, 2) float32 array: every target, every
    /// shepherd, then every sheep (a centralised critic's state); a slot with no episode is
    /// zeros.
    fn field<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let out = py.detach(|| {
            self.batch.map(Arc::new(|_, slot: &mut Option<Episode>| {
                slot.as_ref().map(|e| {
                    let mut rows = Vec::new();
                    field_rows(e.problem(), e.state(), &mut rows);
                    rows
                })
            }))
        });
        let per = out.map_err(|e| to_py(py, e))?;
        let len = per.iter().flatten().map(Vec::len).max().unwrap_or(0);
        let n = per.len();
        let mut flat = Vec::with_capacity(n * len);
        for r in per {
            match r {
                None => flat.resize(flat.len() + len, 0.0),
                Some(r) if r.len() == len => flat.extend(r),
                Some(_) => {
                    return Err(PyValueError::new_err(
                        "the episodes of a batch have different numbers of sheep",
                    ))
                }
            }
        }
        Ok(array_of(py, &flat, [n, len / 2, 2])?.into_any())
    }

    /// Slot `i`'s sheep positions (N, 2), shepherds (M, 2), target indices, goals (K, 2) and
    /// stop radius, for pictures.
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
                    let p = e.problem();
                    let targets: Vec<usize> = p.targets.iter().map(|t| t.index).collect();
                    let goals: Vec<f64> = p.targets.iter().flat_map(|t| t.goal).collect();
                    Some((
                        sheep,
                        l.shepherds(s).to_vec(),
                        targets,
                        goals,
                        p.stop_radius,
                    ))
                }))
        });
        let found = out.map_err(|e| to_py(py, e))?.into_iter().flatten().next();
        let Some((sheep, y, targets, goals, r)) = found else {
            return Err(PyValueError::new_err(format!("no episode in slot {i}")));
        };
        let (n, m, k) = (sheep.len() / 2, y.len() / 2, targets.len());
        PyTuple::new(
            py,
            [
                PyArray1::from_vec(py, sheep).reshape([n, 2])?.into_any(),
                PyArray1::from_vec(py, y).reshape([m, 2])?.into_any(),
                targets.into_pyobject(py)?.into_any(),
                PyArray1::from_vec(py, goals).reshape([k, 2])?.into_any(),
                r.into_pyobject(py)?.into_any(),
            ],
        )
    }
}

/// The rows (vx, vy) of a float64 or float32 array of any shape, in C order: one
/// environment's action as its space gives it ((2,), or (M, 2) for a team), with no
/// conversion on the Python side; float32 widens exactly.
fn velocity_rows(actions: &Bound<'_, PyAny>) -> PyResult<Vec<Vec2>> {
    fn rows(len: usize, mut v: impl Iterator<Item = f64>) -> PyResult<Vec<Vec2>> {
        if len == 0 || !len.is_multiple_of(2) {
            return Err(PyValueError::new_err(format!(
                "actions must hold two values per shepherd, not {len}"
            )));
        }
        Ok((0..len / 2)
            .map(|_| [v.next().unwrap_or(f64::NAN), v.next().unwrap_or(f64::NAN)])
            .collect())
    }
    if let Ok(a) = actions.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        let a = a.as_array();
        return rows(a.len(), a.iter().copied());
    }
    if let Ok(a) = actions.extract::<PyReadonlyArrayDyn<'_, f32>>() {
        let a = a.as_array();
        return rows(a.len(), a.iter().map(|&x| f64::from(x)));
    }
    Err(PyValueError::new_err(
        "actions must be a float64 or float32 numpy array",
    ))
}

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

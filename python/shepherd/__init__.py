"""shepherd: collision-free shepherding (Deng, Li, Ogura, Wakamiya) from Python.

A thin skin over the Rust library that the ``shepherd`` command line uses: the same
experiment files and keys, the same integrators with located events, the same recordings
and studies, and the same numbers (``Run.summary`` is exactly ``shepherd run --json``).

>>> import shepherd
>>> exp = shepherd.load()                       # the embedded default, Fig. 1a
>>> run = exp.run()                             # no files unless asked
>>> run.summary["stop_reason"]
'target_reached'
>>> run.sheep.shape[1:]                         # (samples, N, 2)
(10, 2)

Your own law is a Python function of what the paper's shepherd knows::

    def behind(x_T, y, w_T, xdot_T):
        ...
        return ux, uy

    run = exp.run(controller=behind)

It runs through the same adaptive integrators and events as the built-in laws. Give it a
name and parameters with :func:`register_controller` to use it in :func:`sweep` (by name, in
``sweep.controllers``) and in experiment files.

Errors: bad input raises :class:`ConfigError` (a ``ValueError``, with the command line's
one-line message and the key in ``.key``); a run that fails numerically
:class:`SimulationError` (with the ``Run`` in ``.run`` and the time in ``.time``); an output
that cannot be written :class:`OutputError` (an ``OSError``, the file or folder in ``.path``); an exception inside your controller propagates as
itself. Ctrl-C stops a run as ``interrupted`` with its files finished and raises
``KeyboardInterrupt``.
"""

from __future__ import annotations

import os as _os
import warnings as _warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _fingerprint, _shepherd
from ._shepherd import ConfigError, OutputError, SimulationError, StudyError

__all__ = [
    "ConfigError",
    "Controller",
    "Comparison",
    "Experiment",
    "OutputError",
    "Overrides",
    "Run",
    "SimulationError",
    "StudyError",
    "Sweep",
    "compare",
    "controllers",
    "load",
    "read",
    "register_controller",
    "sweep",
]

__version__ = _shepherd.__version__

PathLike = Union[str, "_os.PathLike[str]"]
#: Overrides as ``shepherd run --set`` takes them: a mapping ``{"model.K1": 3.0}``, or
#: ``"key=value"`` strings (one, or a list of them) with the value written as in TOML.
Overrides = Union[Mapping[str, Any], str, Sequence[str]]


@dataclass(frozen=True)
class Controller:
    """A Python law with a name and what it observes.

    ``law(x_T, y, w_T, xdot_T)`` returns the shepherd velocity ``(ux, uy)``; each argument is
    a float64 array of shape (2,): the target's position, the shepherd's, the target's
    interaction force w_T (eq. wt) and the target's velocity (eq. dotxt). With
    ``swarm=True`` the law gets a fifth argument, every sheep position as a read-only
    (N, 2) array (row T is the target). It is the same array at every call, refilled from
    the state (no allocation per call): copy it (``np.array(swarm)``) to keep it.

    The law is continuous-time: it is evaluated at every right-hand-side call of the
    integrator, including the stages of rejected steps, so it must be a pure function of
    its arguments. It has no sliding surface: it is integrated raw.

    In a team (``scenario.n_shepherds`` > 1), such a law drives each shepherd on its
    assigned target (shepherd j on target j mod K), its arguments that shepherd's: ``w_T``
    then counts the other shepherds' pushes on the target. With ``team=True`` the law gets
    the whole team in one call instead: ``law(x_T, y, w_T, xdot_T)`` with ``x_T`` (K, 2) every
    target's position, ``y`` (M, 2) every shepherd's, ``w_T`` (K, 2) the swarm's force on
    each target (no shepherd's push) and ``xdot_T`` (K, 2) each target's velocity, all in the
    field's coordinates (the goals are ``scenario.goals``, the origin by default), and it
    returns an (M, 2) array, one velocity per shepherd (another shape is a
    :class:`ConfigError` saying so).
    """

    law: Callable[..., Sequence[float]]
    name: str = "python"
    swarm: bool = False
    team: bool = False


def _controller(c: Union[Controller, Callable[..., Sequence[float]], None]) -> Any:
    if c is None or isinstance(c, Controller):
        return c
    if not callable(c):
        raise ConfigError(f"controller: {c!r} is not callable")
    return Controller(law=c, name=getattr(c, "__name__", "python"))


def _count(name: str, value: Optional[int], least: int) -> Optional[int]:
    """A whole-number argument (``jobs``, ``record_failures``), checked here so
    that a bad one is a :class:`ConfigError`, not the conversion's ``OverflowError``."""
    if value is None:
        return None
    if isinstance(value, bool) or not hasattr(value, "__index__") or value.__index__() < least:
        raise ConfigError(f"{name} must be a whole number ≥ {least}, got {value!r}")
    return value.__index__()


def _overrides(set: Optional[Overrides]) -> Any:
    """``set`` for the native module: a dict, or the strings as they are (it checks both and
    raises :class:`ConfigError` for anything else)."""
    if isinstance(set, Mapping) and not isinstance(set, dict):
        return dict(set)
    return set


@dataclass
class Run:
    """One run: its summary and, as numpy arrays, its samples.

    ``summary`` holds exactly the keys and values of ``shepherd run --json``. The arrays have
    one entry per sample (the output grid plus the instants of events): ``t`` (S,),
    ``sheep`` (S, N, 2), ``targets`` (S, K, 2) and ``shepherds`` (S, M, 2) (every target and
    shepherd), ``target`` (S, 2) and ``shepherd`` (S, 2) (the first of each: the one of a
    one-shepherd run), ``V`` (S,) (eq. V>0), ``target_distance`` (S,) (|x_T|; the largest
    target's distance to its goal in a team), ``tracking_error`` |e_y| (S,),
    ``min_pair_distance`` (S,), ``sliding`` (S,) bool (the first shepherd's). ``events`` is
    the list of located events; ``files`` the files written.
    """

    summary: Dict[str, Any]
    t: np.ndarray
    V: np.ndarray
    target_distance: np.ndarray
    tracking_error: np.ndarray
    min_pair_distance: np.ndarray
    sliding: np.ndarray
    sheep: Optional[np.ndarray] = None
    target: Optional[np.ndarray] = None
    shepherd: Optional[np.ndarray] = None
    targets: Optional[np.ndarray] = None
    shepherds: Optional[np.ndarray] = None
    files: List[str] = field(default_factory=list)

    @property
    def events(self) -> List[Dict[str, Any]]:
        """The located events (start, sliding entry/exit, the stop), in time order."""
        return self.summary["events"]

    @property
    def stop_reason(self) -> str:
        """Why the run ended: target_reached, t_max, collision, non_finite, ..."""
        return self.summary["stop_reason"]

    def to_pandas(self) -> Any:
        """The samples as a pandas DataFrame, one row per sample: ``t``, ``V``,
        ``target_distance``, ``tracking_error``, ``min_pair_distance``, ``sliding`` and, where
        the run kept its states, ``target_x``/``target_y`` and ``shepherd_x``/``shepherd_y``
        (the first of each; ``sheep`` and the teams' arrays stay arrays). pandas is an
        optional extra: ``pip install 'shepherding[pandas]'``."""
        pd = _pandas()
        columns: Dict[str, Any] = {
            k: getattr(self, k)
            for k in ("t", "V", "target_distance", "tracking_error", "min_pair_distance", "sliding")
        }
        for name in ("target", "shepherd"):
            xy = getattr(self, name)
            if xy is not None:
                columns[f"{name}_x"], columns[f"{name}_y"] = xy[:, 0], xy[:, 1]
        return pd.DataFrame(columns)


class Experiment:
    """A validated experiment (an experiment file with overrides applied).

    Make one with :func:`load`. ``config`` is the resolved experiment as a dict (every value
    explicit), ``to_toml()`` the commented file ``shepherd config`` prints.
    """

    def __init__(self, native: Any) -> None:
        self._native = native

    @property
    def name(self) -> str:
        """The name its output files take."""
        return self._native.name

    @property
    def n_sheep(self) -> int:
        """Number of sheep N."""
        return self._native.n_sheep

    @property
    def n_shepherds(self) -> int:
        """Number of shepherds M (``scenario.n_shepherds``)."""
        return self._native.n_shepherds

    @property
    def n_targets(self) -> int:
        """Number of targets K (``scenario.n_targets``)."""
        return self._native.n_targets

    @property
    def warnings(self) -> List[str]:
        """Keys given that the chosen method or law does not use; for a sweep file, also that
        its ``[sweep]`` does not apply to :meth:`run` (use :func:`sweep`)."""
        return list(self._native.warnings)

    @property
    def config(self) -> Dict[str, Any]:
        """The resolved experiment as a dict of sections."""
        return self._native.config()

    def to_toml(self) -> str:
        """The experiment as a commented TOML file that loads back to the same experiment."""
        return self._native.to_toml()

    def with_set(self, set: Overrides) -> "Experiment":
        """The same experiment with more overrides, e.g. ``{"model.K1": 3.0}`` or
        ``"model.K1=3"`` (as ``--set``)."""
        return Experiment(self._native.with_set(_overrides(set)))

    def run(
        self,
        controller: Union[Controller, Callable[..., Sequence[float]], None] = None,
        *,
        out: Optional[PathLike] = None,
        csv: bool = False,
        rrd: bool = False,
        mcap: bool = False,
        force: bool = False,
        states: bool = True,
        max_wall: Optional[float] = None,
        progress: Union[bool, float] = False,
    ) -> Run:
        """Runs the experiment and returns its :class:`Run`.

        ``controller`` replaces the experiment's law for this run. No file is written unless
        asked: ``csv``, ``rrd``, ``mcap`` write ``<out>/<name>.{csv,rrd,mcap}`` (``out``
        defaults to the experiment's ``output.dir``; an existing name gets ``-2``, ``-3``…
        unless ``force``). ``states=False`` keeps only the scalar series (no positions).
        ``max_wall`` bounds the run's wall time (it then ends as ``wall_limit``).
        ``progress`` reports on stderr: a redrawn line on a terminal, a plain line a minute
        elsewhere (a notebook, a batch log), or every ``progress`` seconds if it is a number.

        Raises :class:`SimulationError` when the run fails numerically (the run is in
        ``.run``), :class:`OutputError` when a file cannot be written.
        """
        summary, arrays, files, failure = self._native.run(
            controller=_controller(controller),
            out=None if out is None else _os.fspath(out),
            csv=csv,
            rrd=rrd,
            mcap=mcap,
            force=force,
            states=states,
            max_wall=max_wall,
            progress=_progress_every(progress),
        )
        run = Run(summary=summary, files=list(files), **arrays)
        if failure is not None:
            err = SimulationError(failure)
            err.run = run  # type: ignore[attr-defined]
            err.time = run.summary["t_end"]  # type: ignore[attr-defined]
            raise err
        return run

    def __repr__(self) -> str:
        return f"<shepherd.Experiment {self.name!r}: N = {self.n_sheep}>"


def _progress_every(progress: Union[bool, float, None]) -> Optional[float]:
    """Seconds between progress lines in a log for a ``progress=`` argument (``None``: no
    report; the native module checks the number)."""
    if progress is None or progress is False:
        return None
    if progress is True:
        return _shepherd.PROGRESS_EVERY
    try:
        return float(progress)
    except (TypeError, ValueError):
        raise ConfigError(
            f"progress: {progress!r} is not True, False or a number of seconds"
        ) from None


def read(path: PathLike) -> Run:
    """A run's saved CSV (``<name>.csv``) or MCAP (``<name>.mcap``) back as a :class:`Run`.

    From the CSV, the arrays are as the run gave them (the CSV writes every float in its
    shortest exact form, so they are the same bits): ``t``, ``V``, ``target_distance``,
    ``tracking_error``, ``min_pair_distance``, ``sliding`` (the first shepherd's mode),
    ``target``/``targets`` and ``shepherd``/``shepherds``, and ``sheep`` only if the run wrote
    them (``output.csv_sheep = true``; else ``None``). Its ``summary`` has what the rows tell
    (``t_end``, ``samples``, ``steps_accepted``, ``rhs_evals``, ``min_pair_distance``,
    ``x_T_norm_final``), not what only the run knew (the stop reason, the events, the
    experiment).

    From the MCAP, the same samples: the series the same bits, the positions (every sheep,
    target and shepherd) as the file keeps them, float32 widened to float64 (within 6e-8
    relative of the run's); and the summary besides has ``stop_reason``, ``events`` (as the
    run listed them), ``name``, ``controller``, ``integrator``, ``integrator_settings``,
    ``shepherd_dynamics``,
    ``n_sheep``, ``seed``, ``V_initial``, ``V_final``, ``sliding_entry_time``,
    ``sliding_exits`` and ``experiment_toml`` (the resolved experiment). The summary's
    ``min_pair_distance_sampled`` is the least over the samples; its ``min_pair_distance`` is
    the run's own (over every step and event, so it can be smaller), with
    ``min_pair_distance_settled``, from a finished run's MCAP, which keeps them — from a CSV
    (or a killed run's MCAP) it is the samples' too. The ``.rrd`` is not read: open it in
    Rerun.

    A file that is not a shepherd run's CSV or MCAP is a :class:`ConfigError` naming what is
    missing (what is read, and the summary, are the same ones ``shepherd summary`` prints).
    """
    # Both files are read in Rust, with the columns and records their writers define.
    d = _shepherd.read_run(_os.fspath(path))
    summary = d.pop("summary")
    provenance = d.pop("provenance", None)
    if provenance is not None:
        summary["provenance"] = provenance
    return Run(summary=summary, files=[_os.fspath(path)], **d)


def load(path: Optional[PathLike] = None, set: Optional[Overrides] = None) -> Experiment:
    """Loads an experiment file, or the embedded default (Fig. 1a) when ``path`` is None.

    ``set`` overrides keys as ``shepherd run --set`` does: ``{"model.K1": 3.0,
    "scenario.seed": 4}``, or the same as strings, ``["model.K1=3", "scenario.seed=4"]``.
    Raises :class:`ConfigError` with the command line's message.
    """
    p = None if path is None else _os.fspath(path)
    return Experiment(_shepherd.load(p, _overrides(set)))


def register_controller(
    name: str,
    law: Optional[Callable[..., Sequence[float]]] = None,
    *,
    factory: Optional[Callable[..., Callable[..., Sequence[float]]]] = None,
    params: Optional[Mapping[str, Union[float, tuple]]] = None,
    swarm: bool = False,
    describe: str = "",
    team: bool = False,
    replace: bool = False,
) -> None:
    """Makes a Python law available by name, as the built-in ``lyapunov`` and ``farthest``.

    Then ``[controller] law = "name"`` in a file, ``set={"controller.law": "name"}``, and
    ``sweep.controllers = ["lyapunov", "name"]`` all use it. Give either ``law`` (a function
    of ``(x_T, y, w_T, xdot_T)``) or ``factory``: called once per run with the parameter
    values as keywords, it returns the law. ``params`` maps each parameter (the key
    ``controller.<param>``) to its default, or to ``(default, doc)``. A name already taken is
    refused with :class:`ConfigError`, unless ``replace=True`` (a notebook cell run again):
    then the new law takes the name; experiments loaded before keep the old one, and the
    built-in laws cannot be replaced. ``team=True`` registers a team law (see
    :class:`Controller`: one call for the whole team, (M, 2) out).

    A sweep records the law's identity with its runs: the name, the parameter values and a
    fingerprint of the function given (``law`` or ``factory``: its code, defaults, closure
    and the module globals it names; ``shepherd._fingerprint`` says exactly what is hashed
    and what cannot be seen), taken when the sweep starts. Resuming a folder whose runs were
    made by a law of another fingerprint is refused.
    """
    if (law is None) == (factory is None):
        raise ConfigError("register_controller: give exactly one of law= and factory=")
    # What a study records as the law's version: a fingerprint of the function given (see
    # shepherd._fingerprint for what it covers), taken when the study starts.
    given = law if law is not None else factory
    declared_swarm = swarm

    declared_team = team

    def fingerprint() -> str:
        return _fingerprint.fingerprint(given, declared_swarm, declared_team)

    if factory is None:
        fixed = law

        def factory(**_: float) -> Callable[..., Sequence[float]]:
            return fixed  # type: ignore[return-value]

    declared = []
    for key, spec in (params or {}).items():
        first, doc = (spec[0], str(spec[1]) if len(spec) > 1 else "") if isinstance(spec, tuple) else (spec, "")
        try:
            default = float(first)
        except (TypeError, ValueError):
            raise ConfigError(
                f"register_controller: params {key}: the default must be a number, got {first!r}"
            ) from None
        declared.append((key, default, doc or f"parameter of {name}"))
    _shepherd.register_controller(
        name, factory, declared, swarm=swarm, describe=describe, fingerprint=fingerprint,
        team=team, replace=bool(replace),
    )


def controllers() -> Dict[str, Dict[str, Any]]:
    """The registered laws: name -> {"describe": ..., "params": {key: (default, doc)}}."""
    return {
        name: {"describe": desc, "params": {k: (d, doc) for k, d, doc in params}}
        for name, desc, params in _shepherd.controllers()
    }


def _pandas() -> Any:
    """pandas, or an ImportError that says how to get it (it is an optional extra)."""
    try:
        import pandas as pd
    except ImportError:
        raise ImportError(
            "to_pandas() needs pandas: pip install 'shepherding[pandas]' (or pip install pandas)"
        ) from None
    return pd


class _Rows:
    def to_pandas(self, what: str) -> Any:
        return _pandas().DataFrame(getattr(self, what))


@dataclass
class Sweep(_Rows):
    """A finished sweep folder: ``outcomes`` (one dict per cell, N and law: the rows of
    outcomes.csv, typed: counts ``int``, rates and times ``float``, an empty field ``None``),
    ``runs`` (one dict per run: runs.jsonl), the folder and the files written, and which
    sweep file ran (``experiment``: its path, or ``"the embedded Fig. 2 campaign"``)."""

    folder: str
    files: List[str]
    warnings: List[str]
    outcomes: List[Dict[str, Any]]
    runs: List[Dict[str, Any]]
    experiment: str = "the embedded Fig. 2 campaign"

    def to_pandas(self, what: str = "outcomes") -> Any:  # type: ignore[override]
        """``outcomes`` or ``runs`` as a pandas DataFrame (pandas must be installed)."""
        return super().to_pandas(what)


def sweep(
    path: Optional[PathLike] = None,
    set: Optional[Overrides] = None,
    *,
    jobs: Optional[int] = None,
    out: Optional[PathLike] = None,
    record_failures: int = 0,
    progress: Union[bool, float] = True,
    fresh: bool = False,
    adaptive: Optional[Mapping[str, Any]] = None,
) -> Sweep:
    """Runs (or resumes) a sweep, as ``shepherd sweep``: the file at ``path``, or the embedded
    Fig. 2 campaign (both laws, N = 10 … 200, seeds 1–100) if none is given.

    ``set`` overrides keys of the file (``{"sweep.seeds": [1, 10]}``: the first and the last
    seed, inclusive — ten placements); ``jobs`` worker
    threads (default: all cores); ``out`` the folder (default ``<output.dir>/<name>``);
    ``record_failures`` records that many failed runs per group; ``progress`` draws the
    command line's progress bar on a terminal's stderr, and elsewhere (a notebook, a batch
    log) prints a plain line a minute, or every ``progress`` seconds if it is a number. A
    folder that holds the same sweep is resumed; one that holds another, or runs of a law
    whose identity differs (a Python law is told by a fingerprint of its function: see
    :func:`register_controller`), is refused (:class:`OutputError`); ``fresh=True`` removes
    the folder's records and starts over.

    ``adaptive`` is ``[sweep.adaptive]`` (``{"half_width": 0.1}``; also ``confidence``,
    ``batch``, ``max_seeds``, ``decide``): each (cell, N) runs its seeds a batch at a time and
    stops when every law's confidence sequence is that narrow, the paired test has decided
    between the laws, or at ``max_seeds``; the outcomes then carry the sequence (``interval``),
    why each stopped (``stopped``) and the pairing (``versus``, ``won``, ``lost``, ``e_value``,
    ``verdict``). The studies guide, "Adaptive sweeps", says what is guaranteed.

    What ``shepherd sweep`` warns of (a key no law of the sweep uses, cells that cannot
    succeed, a switching law in continuous time, a folder begun by another build) is
    ``warnings.warn``-ed before any run, and kept in :attr:`Sweep.warnings`.

    An exception raised by a Python law stops the sweep: the exception propagates with its
    traceback, the folder's ``status.json`` says it is unfinished and which run failed, and
    running the sweep again runs that run again.
    """
    folder, files, warnings, runs, outcomes = _shepherd.run_sweep(
        None if path is None else _os.fspath(path),
        _overrides(set),
        jobs=_count("jobs", jobs, 1),
        out=None if out is None else _os.fspath(out),
        record_failures=_count("record_failures", record_failures, 0),
        progress=_progress_every(progress),
        fresh=bool(fresh),
        adaptive=None if adaptive is None else dict(adaptive),
        # The lines `shepherd sweep` prints, before any run.
        warn=lambda line: _warnings.warn(line, stacklevel=3),
    )
    return Sweep(
        folder=folder,
        files=list(files),
        warnings=list(warnings),
        outcomes=outcomes,
        runs=runs,
        experiment="the embedded Fig. 2 campaign" if path is None else _os.fspath(path),
    )


@dataclass
class Comparison(_Rows):
    """A finished comparison: ``results`` (the rows of results.csv), ``recommendation`` (the
    rows of recommendation.csv), typed as :class:`Sweep`'s outcomes; the table ``shepherd
    compare`` prints, the folder, files."""

    folder: str
    files: List[str]
    table: str
    results: List[Dict[str, Any]]
    recommendation: List[Dict[str, Any]]

    def to_pandas(self, what: str = "results") -> Any:  # type: ignore[override]
        """``results`` or ``recommendation`` as a pandas DataFrame."""
        return super().to_pandas(what)


def compare(
    experiment: Experiment,
    *,
    integrators: Optional[Sequence[str]] = None,
    tol: Optional[Sequence[float]] = None,
    dts: Optional[Sequence[float]] = None,
    atol_factor: Optional[float] = None,
    dynamics: Optional[Sequence[str]] = None,
    reference: Optional[str] = None,
    seeds: Optional[str] = None,
    repeats: Optional[int] = None,
    norm: Optional[str] = None,
    max_wall: Optional[float] = None,
    out: Optional[PathLike] = None,
    rrd: bool = True,
    jobs: Optional[int] = None,
    controller: Union[Controller, Callable[..., Sequence[float]], None] = None,
    progress: Union[bool, float] = True,
) -> Comparison:
    """Compares integrators on an experiment, as ``shepherd compare`` (same defaults).

    Every method and setting is run against a reference (DOP853 1000x tighter than the
    grid, with its own error checked); ``results`` has the errors, costs and timings of each
    cell. ``integrators`` names the methods (default: all); ``"auto"`` among them is the one
    ``integrator.method = "auto"`` picks for the experiment. ``controller`` runs the
    comparison on a Python law. ``progress`` is as :func:`sweep`'s.
    """
    folder, files, table, results, recommendation = _shepherd.run_compare(
        experiment._native,
        integrators=None if integrators is None else list(integrators),
        tol=None if tol is None else [float(x) for x in tol],
        dts=None if dts is None else [float(x) for x in dts],
        atol_factor=atol_factor,
        dynamics=None if dynamics is None else list(dynamics),
        reference=reference,
        seeds=seeds,
        repeats=repeats,
        norm=norm,
        max_wall=max_wall,
        out=None if out is None else _os.fspath(out),
        rrd=rrd,
        jobs=_count("jobs", jobs, 1),
        controller=_controller(controller),
        progress=_progress_every(progress),
        # The lines `shepherd compare` tells first (the method auto stands for).
        warn=lambda line: _warnings.warn(line, stacklevel=3),
    )
    return Comparison(
        folder=folder,
        files=list(files),
        table=table,
        results=results,
        recommendation=recommendation,
    )

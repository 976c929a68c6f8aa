"""Gymnasium environments: the agent is the shepherd.

``import shepherd.gym`` registers ``"shepherd/Shepherding-v0"``::

    import gymnasium, shepherd.gym
    env = gymnasium.make("shepherd/Shepherding-v0", set={"scenario.n_sheep": 50})
    envs = gymnasium.make_vec("shepherd/Shepherding-v0", num_envs=64,
                              vectorization_mode="vector_entry_point")

One ``step`` holds the action (the shepherd's velocity u) for one control period and
integrates the paper's swarm over it with the experiment's integrator and tolerances; the
stop radius and collisions are located inside the period, as in any ``shepherd run``. The
model, placement (``reset(seed=s)`` is the placement of ``scenario.seed = s``), stop radius,
collision distance, ``t_max`` and integrator all come from the experiment (the embedded
Fig. 1a default unless given, whose ``integrator.method = "auto"`` runs rkc).

Where episodes start: ``reset(seed=s)`` places the non-target sheep uniformly in the square
(the placement of ``scenario.seed = s``); by default the target starts at
``scenario.target_start`` and the shepherd at ``shepherd_start`` in every episode. Set
``scenario.random_target_start`` (the target placed as any sheep) and
``scenario.random_shepherd_start`` (the shepherd on the square's far edges), both seeded by
``s``, for episodes that vary those too. A placed swarm is far from its own equilibrium: it
contracts in the first 0.05 s whatever the shepherd does, so the first step's reward is
large (about 6 on the Fig. 1a default) and owes nothing to the action.
``scenario.settle = T`` relaxes the placed swarm for T seconds without the shepherd before
the episode begins (deterministic, so still one start per seed); 0.5 is plenty for the
presets. Each is a key of the experiment and a reset option of the same name.

Observations (float32):

* ``obs="full"``: shape (N + 2, 2): row 0 the target x_T, row 1 the shepherd y, rows 2..N+1
  every sheep in index order (the target among them, at row 2 + T).
* ``obs="paper"``: shape (4, 2): x_T, y, w_T = f_aT + f_bT (the swarm's force on the target,
  eq. ``wt``) and ẋ_T (eq. ``dotxt``) — what the paper's shepherd knows, so a learned policy
  meets the Lyapunov law on equal information.

A team (``scenario.n_shepherds`` = M > 1 or ``n_targets`` = K > 1) is one centralised agent:
``"full"`` is (K + M + N, 2), every target, every shepherd, then every sheep, in the field's
coordinates; ``"paper"`` is (4M, 2), each shepherd's four rows on its assigned target
(target j mod K; w_T counts the other shepherds' pushes), shepherd after shepherd. The rows
are the library's rule (``shepherd._shepherd.obs_rows``).

Actions: a ``Box(-v_max, v_max, (2,))`` (a team: ``(M, 2)``, one velocity per shepherd);
each component is clipped to it (``info["clipped"]`` says when). The default ``v_max = 20`` holds the sampled-data Lyapunov law's commands on the
presets in most periods (``scripts/gym-bench.py`` measures how often it saturates; README).

Reward (:class:`Reward`, override with ``reward_fn``): the decrease of |x_T| over the step,
plus ``reached_bonus`` when the target enters the stop radius, minus ``collision_penalty`` at a
collision. ``terminated`` at the stop radius or a collision (or a numerical failure, with the
failure in ``info["summary"]``); ``truncated`` at ``t_max``. The episode is then over: a
further ``step`` raises RuntimeError until ``reset`` (the vector environments reset it
themselves, at the next step).

``info``: ``t``, ``target_distance``, ``pair_distance`` (smallest sheep distance now),
``min_pair_distance`` (over the episode), ``V`` (eq. ``V``), ``events`` (logged in the
step: (t, kind, message)), ``clipped``; at the end ``stop_reason`` and ``summary`` (the dict
``shepherd run --json`` prints for the episode's run).

Rendering: ``render_mode="rgb_array"`` draws the field (+y up, as the figures: sheep grey,
target red, shepherd blue, the goal and stop radius green, the trails of the episode);
``render_mode="rerun"`` records every episode to ``<out>/<name>.rrd`` and ``.mcap`` with the
recorders ``shepherd run`` uses (the same viewer layout); paths in ``env.recordings``.
"""

from __future__ import annotations

import os as _os
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .. import Experiment, Overrides, load
from .. import _shepherd

__all__ = [
    "COLLISION_PENALTY",
    "DEFAULT_CONTROL_PERIOD",
    "DEFAULT_V_MAX",
    "REACHED_BONUS",
    "Reward",
    "ShepherdingEnv",
    "ShepherdingVectorEnv",
    "policies",
]

DEFAULT_V_MAX = 20.0
"""Default bound of each action component."""

DEFAULT_CONTROL_PERIOD = 0.05
"""Default control period T: each step holds the action this long (every environment's)."""

REACHED_BONUS = 10.0
"""The built-in rewards' bonus when the target (every target) is in."""

COLLISION_PENALTY = 100.0
"""The built-in rewards' penalty at a collision."""

# The stop reasons the rewards score, by Rust's names.
_REACHED = _shepherd.TARGET_REACHED
_COLLISION = _shepherd.COLLISION

#: The render modes of the environments that render.
RENDER_MODES = (None, "rgb_array", "rerun")


def _check_render_mode(render_mode: Optional[str]) -> None:
    if render_mode not in RENDER_MODES:
        raise ValueError(f'render_mode must be None, "rgb_array" or "rerun", not {render_mode!r}')



@dataclass(frozen=True)
class Reward:
    """The default reward: progress of the target towards the goal, a bonus on arrival, a
    penalty at a collision. Works on scalars (one env) and on arrays (a vector env)."""

    reached_bonus: float = REACHED_BONUS
    collision_penalty: float = COLLISION_PENALTY

    def __call__(self, before: Mapping[str, Any], after: Mapping[str, Any], action: Any) -> Any:
        stop = after["stop_reason"]
        if isinstance(stop, str):
            # One environment: the same operations on Python floats (the same bits), without
            # the array machinery, which cost a third of a small swarm's step.
            progress = float(before["target_distance"]) - float(after["target_distance"])
            reached = 1.0 if stop == _REACHED else 0.0
            collided = 1.0 if stop == _COLLISION else 0.0
            return progress + self.reached_bonus * reached - self.collision_penalty * collided
        progress = np.asarray(before["target_distance"]) - np.asarray(after["target_distance"])
        if _none_stopped(after):
            # No bonus, no penalty: the same bits as adding their zeros, without matching
            # strings.
            return progress + 0.0
        reached = np.asarray(stop == _REACHED, dtype=float)
        collided = np.asarray(stop == _COLLISION, dtype=float)
        return progress + self.reached_bonus * reached - self.collision_penalty * collided


RewardFn = Callable[[Mapping[str, Any], Mapping[str, Any], Any], Any]


def _none_stopped(d: Mapping[str, Any]) -> bool:
    """Whether a batch's answers say that no episode has a stop reason (``n_stopped``, Rust's
    count; a mapping without it may have some)."""
    return d.get("n_stopped") == 0


def _experiment(experiment: Union[None, str, "_os.PathLike[str]", Experiment],
                set: Optional[Overrides]) -> Experiment:
    if experiment is None or isinstance(experiment, (str, _os.PathLike)):
        exp = load(experiment, set)
    elif isinstance(experiment, Experiment):
        exp = experiment.with_set(set) if set else experiment
    else:
        raise TypeError(f"experiment must be a path, a shepherd.Experiment or None, not {experiment!r}")
    return exp


def _obs_space(obs: str, exp: Experiment) -> spaces.Box:
    # The observation's rows are Rust's rule (it also refuses an unknown `obs`).
    rows = _shepherd.obs_rows(obs, exp.n_sheep, exp.n_shepherds, exp.n_targets)
    return spaces.Box(-np.inf, np.inf, shape=(rows, 2), dtype=np.float32)


_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))


def _checked_action(action: Any, shape: Tuple[int, ...], what: str = "action") -> np.ndarray:
    """``action`` as a float array of exactly ``shape`` (an action space's), or a ValueError
    saying what was given: no silent reshape of a (1, 2) or a (4,) into (2,). A float32 or
    float64 array passes as it is (the layers below read either), anything else becomes
    float64."""
    if isinstance(action, np.ndarray) and action.dtype in _FLOATS:
        a = action
    elif isinstance(action, Mapping):
        # The dict form is the parallel environment's (one velocity per agent name).
        raise ValueError(f"{what} must be an array of shape {tuple(shape)}, not a dict")
    else:
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{what} must be an array of shape {tuple(shape)} of numbers, "
                             f"not {type(action).__name__}") from None
    if a.shape != tuple(shape):
        raise ValueError(f"{what} must have shape {tuple(shape)}, got {a.shape}")
    return a


def _no_render_mode(cls: str) -> None:
    """The warning Gymnasium's own environments give for render() without a render_mode."""
    gymnasium.logger.warn(
        f"{cls}.render() was called without a render_mode: make the environment with "
        'render_mode="rgb_array" (frames) or "rerun" (recordings); render() returns None'
    )


def _action_shape(exp: Experiment) -> Tuple[int, ...]:
    """One shepherd's velocity, (2,); a team's, one per shepherd, (M, 2)."""
    return (2,) if exp.n_shepherds == 1 else (exp.n_shepherds, 2)


class _Batch:
    """The native episodes and the bookkeeping both environment kinds share."""

    def __init__(self, n: int, experiment: Experiment, control_period: float, obs: str,
                 v_max: float, reward_fn: Optional[RewardFn], record: Sequence[str],
                 out: Optional[str], threads: Optional[int], agents: bool = False,
                 sensing_radius: Optional[float] = None) -> None:
        if not (np.isfinite(v_max) and v_max > 0):
            raise ValueError(f"v_max must be a positive number, not {v_max!r}")
        self.experiment = experiment
        self.control_period = float(control_period)
        self.obs = obs
        self.v_max = float(v_max)
        self.reward_fn: RewardFn = reward_fn if reward_fn is not None else Reward()
        self.record = list(record)
        self.out = out
        self.native = _shepherd.Episodes(n, self.control_period, obs, threads, agents,
                                         sensing_radius)
        self.n = n
        self.m = experiment.n_shepherds
        self.last: Optional[Dict[str, Any]] = None
        self.recordings: List[str] = []
        self.recorded: List[Tuple[Dict[str, Any], List[str]]] = []

    def start(self, index: Sequence[int], seeds: Sequence[Optional[int]],
              positions: Optional[Sequence[Any]] = None,
              experiment: Optional[Experiment] = None) -> Dict[str, Any]:
        exp = experiment or self.experiment
        pos = None
        if positions is not None:
            pos = [None if p is None else _positions(p, exp) for p in positions]
        if self.record:
            self.end(index)
        d = self.native.start(list(index), exp._native, [None if s is None else int(s) for s in seeds],
                              pos, self.record, self.out)
        self.last = d
        return d

    def start_one(self, seed: Optional[int], positions: Any = None,
                  experiment: Optional[Experiment] = None) -> Tuple[np.ndarray, Dict[str, Any]]:
        """One environment's start (a batch of one), answered in Python's own objects:
        (obs, info), the info built in Rust as ``step_one``'s. The batch keeps no ``last``
        answer."""
        exp = experiment or self.experiment
        if positions is not None:
            positions = _positions(positions, exp)
        if self.record:
            self.end([0])
        obs, info = self.native.start_one(exp._native, None if seed is None else int(seed),
                                          positions, self.record, self.out)
        self.last = None
        return obs, info

    def step(self, actions: np.ndarray, active: Optional[np.ndarray] = None) -> Tuple[Dict[str, Any], np.ndarray, np.ndarray]:
        # (n, 2) for one shepherd, (n, M, 2) for a team: every episode's M rows. Rust checks
        # them, clips them to v_max and says which it clipped (`clipped`, `clipped_agents`).
        a = np.asarray(actions, dtype=np.float64).reshape(self.n * self.m, 2)
        if active is not None:
            active = np.ascontiguousarray(active, dtype=bool)
        d = self.native.step(a, active, self.v_max)
        clipped_a = d.pop("actions").reshape(self.n, self.m, 2)
        before = self.last
        self.last = d
        return d, before, clipped_a if self.m > 1 else clipped_a[:, 0, :]

    def step_one(self, action: np.ndarray) -> Tuple[np.ndarray, Dict[str, Any], bool, bool, np.ndarray]:
        """One environment's step (a batch of one; ``action`` float32 or float64, as
        ``_checked_action`` passes it), answered in Python's own objects: (obs, info,
        terminated, truncated, the actions as held and clipped, (M, 2)). The batch keeps no
        ``last`` answer: the single environment keeps its own."""
        obs, info, terminated, truncated, held = self.native.step_one(action, self.v_max)
        self.last = None
        return obs, info, terminated, truncated, held

    def end(self, index: Sequence[int]) -> None:
        for r in self.native.end(list(index)):
            if r is not None and r[1]:
                self.recordings.extend(r[1])
                self.recorded.append((r[0], list(r[1])))


def _positions(positions: Any, exp: Experiment) -> np.ndarray:
    """The ``positions`` reset option as a float64 (N, 2) array, N the experiment's: an
    environment's spaces are fixed for its life, so another count is refused, naming both."""
    p = np.ascontiguousarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2), not {p.shape}")
    if p.shape[0] != exp.n_sheep:
        raise ValueError(f"positions has {p.shape[0]} rows, but this environment has N = "
                         f"{exp.n_sheep} sheep; its spaces are fixed for its life (make another "
                         f"with set={{'scenario.n_sheep': {p.shape[0]}}})")
    return p


#: Reset options that change the experiment, and the key each sets (they hold afterwards).
_START_OPTIONS = {
    "n_sheep": "scenario.n_sheep",
    "random_target_start": "scenario.random_target_start",
    "random_shepherd_start": "scenario.random_shepherd_start",
    "settle": "scenario.settle",
}


def _draw_placement(rng: np.random.Generator) -> int:
    """The placement seed of an episode started without one, drawn from its generator."""
    return int(rng.integers(0, 2**31 - 1))


class _Autoreset:
    """What both vector forms (single- and multi-agent) share: the seeds of ``reset(seed=s)``
    (environment i gets s + i, its placement and its generator, later placements drawn from
    that generator as a single environment reset without a seed does) and next-step autoreset
    (the step after an episode ends starts the next one in its slot)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.rngs: List[np.random.Generator] = []
        self.needs_reset = np.zeros(n, dtype=bool)
        # Whether any slot needs a reset: most steps none does, and they skip the masks.
        self.pending = False
        self.started = False

    def placements(self, seed: Union[None, int, Sequence[Optional[int]]]) -> List[int]:
        """The placements of a reset, seeding every environment's generator."""
        if seed is None:
            seeds: List[Optional[int]] = [None] * self.n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.n)]
        else:
            seeds = list(seed)
            if len(seeds) != self.n:
                raise ValueError(f"{len(seeds)} seeds for {self.n} environments")
        self.rngs = [gymnasium.utils.seeding.np_random(s)[0] for s in seeds]
        self.needs_reset[:] = False
        self.pending = False
        self.started = True
        return [s if s is not None else _draw_placement(self.rngs[i]) for i, s in enumerate(seeds)]

    def restart(self, start: Callable[[List[int], List[int]], Any]) -> Optional[np.ndarray]:
        """Starts the next episode (``start(slots, placements)``) in every slot whose episode
        ended at the last step; returns the mask of those slots, or None if there are none
        (the usual step)."""
        if not self.started:
            raise RuntimeError("call reset() before step()")
        if not self.pending:
            return None
        resetting = self.needs_reset.copy()
        idx = [int(i) for i in np.flatnonzero(resetting)]
        start(idx, [_draw_placement(self.rngs[i]) for i in idx])
        return resetting

    @staticmethod
    def active(resetting: Optional[np.ndarray]) -> Optional[np.ndarray]:
        """The slots a step advances: all but those just reset (None: all)."""
        return None if resetting is None else ~resetting

    def ends(self, d: Mapping[str, Any],
             resetting: Optional[np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
        """(terminated, truncated) of a step's answers, by Rust's rule for each stop reason
        (its masks); the slots that ended start again at the next step."""
        if resetting is None:
            terminated, truncated = d["terminated"], d["truncated"]
        else:
            terminated, truncated = d["terminated"] & ~resetting, d["truncated"] & ~resetting
        # With no episode stopped (Rust's count) both masks are all False as they stand.
        if _none_stopped(d):
            self.pending = False
        else:
            self.needs_reset = terminated | truncated
            self.pending = bool(self.needs_reset.any())
        return terminated, truncated


def _with_summaries(infos: Dict[str, Any], d: Mapping[str, Any]) -> Dict[str, Any]:
    """``infos`` with ``summary`` and its mask ``_summary`` where an episode ended."""
    ended = d["ended"]
    if not _none_stopped(d) and ended.any():
        summ = np.empty(len(ended), dtype=object)
        summ[:] = d["summary"]
        infos["summary"], infos["_summary"] = summ, ended
    return infos


class _Seen:
    """One environment's last info, as its reward reads it: with a stop reason on both sides
    ("" while the episode runs), and what the reward saw as ``after`` is the next step's
    ``before`` (a copy, so that neither it nor the caller changes what the next reward sees)."""

    def __init__(self) -> None:
        self.last: Dict[str, Any] = {}

    def start(self, info: Mapping[str, Any]) -> None:
        self.last = {"stop_reason": "", **info}

    def step(self, info: Mapping[str, Any]) -> Tuple[Dict[str, Any], Dict[str, Any]]:
        """(before, after) of a step whose info is ``info``."""
        before, after = self.last, {"stop_reason": "", **info}
        self.last = dict(after)
        return before, after


class _Film:
    """The trails of one episode and the frame drawn of it (slot 0 of a batch): the picture
    both the single-agent and the multi-agent environments render."""

    def __init__(self) -> None:
        self.trail: List[Tuple[np.ndarray, np.ndarray]] = []
        self.bounds: Any = None

    def remember(self, b: _Batch) -> None:
        sheep, shepherds, targets, _, _ = b.native.positions(0)
        self.trail.append((sheep[targets], shepherds))

    def frame(self, b: _Batch, info: Mapping[str, Any]) -> np.ndarray:
        """The frame of the episode's last info (its ``t``, titled with its target distance)."""
        t, dist = info["t"], info["target_distance"]
        sheep, shepherds, targets, goals, r = b.native.positions(0)
        k, m = len(targets), len(shepherds)
        target_trails = np.array([t for t, _ in self.trail]) if self.trail else np.zeros((0, k, 2))
        shepherd_trails = np.array([s for _, s in self.trail]) if self.trail else np.zeros((0, m, 2))
        # The frame holds the goals, the swarm and the whole of every trail; it only grows
        # (a film of frames keeps its scale until something leaves it).
        pts = np.vstack([sheep, shepherds, goals, target_trails.reshape(-1, 2),
                         shepherd_trails.reshape(-1, 2)])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        if self.bounds is not None:
            (x0, x1), (y0, y1) = self.bounds
            if x0 <= lo[0] and y0 <= lo[1] and hi[0] <= x1 and hi[1] <= y1:
                lo, hi = None, None
        if lo is not None:
            c, half = (lo + hi) / 2, 0.55 * float(np.max(hi - lo)) + 0.5
            self.bounds = ((c[0] - half, c[0] + half), (c[1] - half, c[1] + half))
        what = "|x_T|" if k == 1 else "max |x_k − g_k|"
        return _shepherd.render_frame(
            np.ascontiguousarray(sheep), [int(i) for i in targets], np.ascontiguousarray(shepherds),
            np.ascontiguousarray(target_trails), np.ascontiguousarray(shepherd_trails),
            np.ascontiguousarray(goals), float(r), self.bounds,
            f"t = {t:.2f}   {what} = {dist:.3f}")


class ShepherdingEnv(gymnasium.Env):
    """One shepherd, one target sheep, a swarm: the paper's model as a Gymnasium environment.

    Parameters
    ----------
    experiment:
        An experiment file, a :class:`shepherd.Experiment`, or None for the embedded default
        (Fig. 1a: N = 10, t_max = 200).
    set:
        Overrides on it, as ``shepherd run --set``: ``{"scenario.n_sheep": 50}``.
    control_period:
        T: each step holds the action for T simulated time units.
    obs:
        ``"full"`` or ``"paper"`` (see the module doc).
    render_mode:
        None, ``"rgb_array"`` or ``"rerun"``.
    v_max:
        Bound of each action component.
    reward_fn:
        ``reward_fn(before, after, action)`` with the step's info dicts (``target_distance``,
        ``pair_distance``, ``min_pair_distance``, ``V``, ``t``, ``stop_reason``); default
        :class:`Reward`.
    out:
        Folder of the ``"rerun"`` recordings (default: the experiment's ``output.dir``).
    """

    metadata = {"render_modes": ["rgb_array", "rerun"], "render_fps": 20}

    def __init__(self, experiment: Union[None, str, "_os.PathLike[str]", Experiment] = None,
                 set: Optional[Overrides] = None,
                 control_period: float = DEFAULT_CONTROL_PERIOD,
                 obs: str = "full", render_mode: Optional[str] = None,
                 v_max: float = DEFAULT_V_MAX, reward_fn: Optional[RewardFn] = None,
                 out: Optional[Union[str, "_os.PathLike[str]"]] = None) -> None:
        _check_render_mode(render_mode)
        self.render_mode = render_mode
        exp = _experiment(experiment, set)
        record = ("rrd", "mcap") if render_mode == "rerun" else ()
        self._b = _Batch(1, exp, control_period, obs, v_max, reward_fn, record,
                         None if out is None else _os.fspath(out), threads=1)
        self._exp = exp
        self.observation_space = _obs_space(obs, exp)
        self.action_space = spaces.Box(-self._b.v_max, self._b.v_max, shape=_action_shape(exp),
                                       dtype=np.float32)
        self._film = _Film()
        self._started = False
        self._over = False
        self._seen = _Seen()

    @property
    def experiment(self) -> Experiment:
        """The experiment the episodes run (after ``options["n_sheep"]``, the last one)."""
        return self._exp

    @property
    def control_period(self) -> float:
        return self._b.control_period

    @property
    def v_max(self) -> float:
        return self._b.v_max

    @property
    def recordings(self) -> List[str]:
        """Files of the episodes recorded so far (``render_mode="rerun"``), finished ones."""
        return list(self._b.recordings)

    @property
    def recorded_episodes(self) -> List[Tuple[Dict[str, Any], List[str]]]:
        """(summary, files) of every finished recorded episode (``render_mode="rerun"``)."""
        return list(self._b.recorded)

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        """Starts an episode. ``seed`` picks the placement (that of ``scenario.seed = seed``;
        without one, a seed is drawn from ``np_random``). ``options``: ``{"n_sheep": N}``
        changes the swarm size where the spaces do not depend on it (``obs="paper"``; with
        ``"full"`` another N is a ValueError: the spaces are fixed for the environment's
        life), ``{"positions": (N, 2) array}`` starts the sheep there (row T is the target;
        N rows, the environment's); ``random_target_start``,
        ``random_shepherd_start`` (bools) and ``settle`` (seconds) set the scenario keys of the
        same names (see "Where episodes start" in the module doc). Like ``n_sheep``, they hold
        for the later episodes too."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"positions", *_START_OPTIONS}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; known: "
                             f"{', '.join(sorted(['positions', *_START_OPTIONS]))}")
        changes = {key: options[name] for name, key in _START_OPTIONS.items() if name in options}
        if changes:
            exp = self._exp.with_set(changes)
            shape = _obs_space(self._b.obs, exp).shape
            if shape != self.observation_space.shape:
                raise ValueError(
                    f"reset option n_sheep = {exp.n_sheep}: this environment has N = "
                    f"{self._exp.n_sheep} sheep and its observation space {self.observation_space.shape}"
                    f" would become {shape}; spaces are fixed for an environment's life (make "
                    f"another with set={{'scenario.n_sheep': {exp.n_sheep}}}, or use obs=\"paper\", "
                    f"whose space does not depend on N)")
            self._exp = self._b.experiment = exp
        placement = seed if seed is not None else _draw_placement(self.np_random)
        obs, info = self._b.start_one(placement, options.get("positions"), self._exp)
        self._started = True
        self._over = False
        self._film = _Film()
        if self.render_mode == "rgb_array":
            self._film.remember(self._b)
        self._seen.start(info)
        return obs, info

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self._over:
            # A step after the end would hold the last answer again (and pay its reward
            # again): refused, as the multi-agent environment does.
            raise RuntimeError("the episode is over (terminated or truncated): call reset()")
        a = _checked_action(action, self.action_space.shape)
        # Rust builds the info and says how the stop reason ends the episode.
        obs, info, terminated, truncated, held = self._b.step_one(a)
        self._over = terminated or truncated
        before, after = self._seen.step(info)
        reward = float(self._b.reward_fn(before, after, held.reshape(self.action_space.shape)))
        if self.render_mode == "rgb_array":
            self._film.remember(self._b)
        return obs, reward, terminated, truncated, info

    def render(self):
        """The field as an (H, W, 3) uint8 image (``"rgb_array"``); None otherwise (with a
        warning if the environment has no render_mode)."""
        if self.render_mode is None:
            _no_render_mode(type(self).__name__)
        if self.render_mode != "rgb_array" or not self._started:
            return None
        return self._film.frame(self._b, self._seen.last)

    def close(self):
        if self._started:
            self._b.end([0])
            self._started = False
        super().close()


class ShepherdingVectorEnv(VectorEnv):
    """``num_envs`` :class:`ShepherdingEnv` s stepped together in Rust: one call steps every
    environment with the GIL released, a share on the calling thread and the others on worker
    threads (``threads`` in all, default one per core; 1: the caller's thread alone).

    Autoreset: ``AutoresetMode.NEXT_STEP`` (in ``metadata["autoreset_mode"]``): the step after
    an episode ends resets that environment (its action is ignored; reward 0, not terminated)
    and returns the first observation of the next episode. ``reset(seed=s)`` seeds
    environment i with s + i (its placement and its ``np_random``, as Gymnasium's vector
    environments do); later episodes draw their placement seed from that generator, exactly as
    a single environment reset without a seed does.

    ``infos`` is a dict of arrays (``t``, ``target_distance``, ``pair_distance``,
    ``min_pair_distance``, ``V``, ``clipped``, ``stop_reason``) and ``summary`` with its
    mask ``_summary`` where an episode ended. A ``reward_fn`` is called on the batch's arrays,
    with ``n_stopped`` in ``after``: how many episodes have a stop reason (0 on most steps;
    :class:`Reward` then skips its string matches).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8,
                 experiment: Union[None, str, "_os.PathLike[str]", Experiment] = None,
                 set: Optional[Overrides] = None,
                 control_period: float = DEFAULT_CONTROL_PERIOD,
                 obs: str = "full", v_max: float = DEFAULT_V_MAX,
                 reward_fn: Optional[RewardFn] = None, threads: Optional[int] = None,
                 render_mode: Optional[str] = None) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, not {num_envs}")
        if render_mode is not None:
            raise ValueError("the vector environment does not render; use ShepherdingEnv")
        self.num_envs = int(num_envs)
        exp = _experiment(experiment, set)
        self._b = _Batch(self.num_envs, exp, control_period, obs, v_max, reward_fn, (), None, threads)
        self.single_observation_space = _obs_space(obs, exp)
        self.single_action_space = spaces.Box(-self._b.v_max, self._b.v_max, shape=_action_shape(exp),
                                              dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._auto = _Autoreset(self.num_envs)

    @property
    def experiment(self) -> Experiment:
        return self._b.experiment

    @property
    def threads(self) -> int:
        """Threads stepping the environments: the caller's and its workers."""
        return self._b.native.threads

    def reset(self, *, seed: Union[None, int, Sequence[Optional[int]]] = None,
              options: Optional[Dict[str, Any]] = None):
        if options:
            raise ValueError("the vector environment takes no reset options (make one per swarm size)")
        d = self._b.start(range(self.num_envs), self._auto.placements(seed))
        return d["obs"], self._infos(d)

    def step(self, actions):
        resetting = self._auto.restart(self._b.start)
        actions = _checked_action(actions, self.action_space.shape, "actions")
        d, before, a = self._b.step(actions, active=self._auto.active(resetting))
        rewards = np.asarray(self._b.reward_fn(before, d, a), dtype=np.float64)
        if resetting is not None:
            rewards = np.where(resetting, 0.0, rewards)
        terminated, truncated = self._auto.ends(d, resetting)
        return d["obs"], rewards, terminated, truncated, self._infos(d)

    _INFO_KEYS = tuple(_shepherd.info_keys(False))

    def _infos(self, d: Mapping[str, Any]) -> Dict[str, Any]:
        infos: Dict[str, Any] = {k: d[k] for k in self._INFO_KEYS}
        if "clipped" in d:
            infos["clipped"] = d["clipped"]
        return _with_summaries(infos, d)

    def close_extras(self, **kwargs: Any) -> None:
        if self._auto.started:
            self._b.end(range(self.num_envs))
            self._auto.started = False


from . import policies  # noqa: E402  (after the environments it acts through)

gymnasium.register(
    id="shepherd/Shepherding-v0",
    entry_point="shepherd.gym:ShepherdingEnv",
    vector_entry_point="shepherd.gym:ShepherdingVectorEnv",
)

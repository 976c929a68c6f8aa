"""PettingZoo environments: each shepherd an agent.

::

    from shepherd.gym import multi
    env = multi.parallel_env(set={"scenario.n_sheep": 20}, obs="paper")
    obs, infos = env.reset(seed=1)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

:func:`parallel_env` is a ``pettingzoo.ParallelEnv`` (:class:`ShepherdingParallelEnv`) whose
agents ``shepherd_0 … shepherd_{M-1}`` are the experiment's shepherds. One ``step`` holds
every agent's velocity for one control period and integrates the paper's swarm over it with
the experiment's integrator, exactly as :class:`shepherd.gym.ShepherdingEnv` does for one
shepherd (the stop radius and collisions are located inside the period). Without an
experiment the environment runs the embedded default (Fig. 1a, N = 10) with two shepherds
on its one target (``scenario.n_shepherds = 2``, ``controller.law = "farthest"``: the law
only names the baseline and V; the agents act), under the embedded default's
``integrator.method = "auto"`` (rkc on the paper's stiff swarm, dopri5 below m_a·N = 20). M = 1 is allowed (one agent) and is the
single environment's episode.

Assignment: agent j works on target j mod K (``shepherd.control.assigned``, the rule the
team laws use); ``infos[agent]["target"]`` is that k and ``["target_sheep"]`` the sheep.

Observations (float32, per agent, ``observation_space(agent)`` of shape (rows, 2)):

* ``obs="paper"`` (4 + M − 1 rows): x_T, y, w_T and ẋ_T on its target, in the frame of that
  target's goal, as the team laws see them (w_T counts the other shepherds' pushes), then the
  other shepherds' positions in shepherd order, in the same frame.
* ``obs="full"`` (1 + K + M + N rows): the agent's own position, then every target, every
  shepherd and every sheep (the field's coordinates).
* ``obs="local"`` with ``sensing_radius=r`` (4 + N + M rows): row 0 the agent's position y,
  row 1 its target's goal, row 2 (sheep seen, other shepherds seen), row 3 (1 if its target
  is within r else 0, k), row 4 the target's offset x_T − y (zeros unless seen), then the
  offsets of the sheep within r, nearest first (the target among them), padded with zero
  rows to N, then those of the other shepherds within r, nearest first, padded to M − 1. The
  counts of row 2 say how many rows of each list are real.

``state()`` is the whole field, (K + M + N, 2): every target, every shepherd, every sheep
(``state_space``), for centralised critics.

Actions: ``action_space(agent)`` is ``Box(-v_max, v_max, (2,))``, the agent's velocity;
``step`` takes a dict with one action for every live agent, clipped to the box
(``infos[agent]["clipped"]``).

Rewards (:class:`TeamReward`): ``reward="team"`` gives every agent the summed decrease of
|x_k − g_k| over all targets in the step, ``reward="own"`` each agent that of its own target;
both add ``reached_bonus`` when every target is in (the run's ``target_reached``) and take
``collision_penalty`` at a collision, as the single environment's :class:`shepherd.gym.Reward`.
``reward_fn(before, after, actions)`` replaces them: ``before``/``after`` are the step's
info dicts (``t``, ``target_distance``, ``target_distances`` (K,), ``pair_distance``,
``min_pair_distance``, ``V``, ``stop_reason``), ``actions`` the clipped action dict, and it
returns a dict of rewards. Every agent is terminated when the targets are in, at a collision
or a numerical failure, and truncated at ``t_max``; the episode is then over
(``env.agents == []``).

Seeding: ``reset(seed=s)`` is the placement of ``scenario.seed = s`` (and seeds the
generator later resets without a seed draw their placements from), as the single
environment. ``reset(options={"positions": (N, 2) array})`` starts the sheep there.

:class:`ShepherdingParallelVectorEnv` steps ``num_envs`` such episodes in Rust, on the calling
thread and worker threads with the GIL released, arrays shaped (num_envs, M, …), with the
autoreset of :class:`shepherd.gym.ShepherdingVectorEnv` (next step); it equals the parallel
environments stepped one by one, bit for bit.

Rendering (:class:`ShepherdingParallelEnv`): ``render_mode="rgb_array"`` draws the field
with every shepherd labelled, ``"rerun"`` records every episode as ``shepherd run`` does
(``env.recordings``).
"""

from __future__ import annotations

import os as _os
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Union

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .. import Experiment, Overrides, load
from .. import _shepherd
from . import (COLLISION_PENALTY, DEFAULT_CONTROL_PERIOD, DEFAULT_V_MAX, REACHED_BONUS,
               _COLLISION, _REACHED, _Autoreset, _Batch, _Film, _Seen, _check_render_mode,
               _checked_action, _draw_placement, _no_render_mode, _none_stopped,
               _START_OPTIONS, _experiment, _with_summaries)

__all__ = [
    "ShepherdingParallelEnv",
    "ShepherdingParallelVectorEnv",
    "TeamReward",
    "parallel_env",
]

REWARDS = ("team", "own")
"""The built-in rewards (:class:`TeamReward`'s scopes)."""

# The default team when no experiment is given: the embedded default's one target (and its
# integrator.method = "auto"), two shepherds of the farthest-agent baseline (the Lyapunov
# law needs one shepherd per target).
_DEFAULT_TEAM = {"scenario.n_shepherds": 2, "controller.law": "farthest"}


@dataclass(frozen=True)
class TeamReward:
    """The built-in rewards: progress towards the goals, a bonus when every target is in, a
    penalty at a collision; ``scope`` ``"team"`` (all targets' progress, shared) or ``"own"``
    (each agent's target). Called on the batched arrays of a step, it returns (n, M)."""

    scope: str = "team"
    reached_bonus: float = REACHED_BONUS
    collision_penalty: float = COLLISION_PENALTY

    def __post_init__(self) -> None:
        if self.scope not in REWARDS:
            raise ValueError(f"reward must be one of {', '.join(map(repr, REWARDS))}, not {self.scope!r}")

    def __call__(self, before: Mapping[str, Any], after: Mapping[str, Any],
                 assignment: Sequence[int]) -> np.ndarray:
        """(n, M) rewards; ``assignment[j]`` is agent j's target."""
        progress = np.asarray(before["target_distances"]) - np.asarray(after["target_distances"])
        if self.scope == "team":
            per = progress.sum(axis=1, keepdims=True).repeat(len(assignment), axis=1)
        else:
            per = progress[:, list(assignment)]
        if _none_stopped(after):
            # No episode has a stop reason: the bonus and penalty are zeros (the same bits).
            return per + 0.0
        stop = np.asarray(after["stop_reason"])
        end = (self.reached_bonus * (stop == _REACHED)
               - self.collision_penalty * (stop == _COLLISION))
        return per + end[:, None]

    def one(self, before: Mapping[str, Any], after: Mapping[str, Any],
            assignment: Sequence[int]) -> np.ndarray:
        """(M,) rewards of one episode from its info dicts (``target_distances`` a list of K,
        ``stop_reason`` a string): the batched formula on a batch of one, so its bits."""
        stop = after["stop_reason"]
        row = {"target_distances": [after["target_distances"]],
               "stop_reason": np.array([stop], dtype=object), "n_stopped": int(stop != "")}
        return self({"target_distances": [before["target_distances"]]}, row, assignment)[0]


RewardFn = Callable[[Mapping[str, Any], Mapping[str, Any], Any], Any]


def _team_experiment(experiment: Union[None, str, "_os.PathLike[str]", Experiment],
                     set: Optional[Overrides]) -> Experiment:
    if experiment is None:
        exp = load(None, _DEFAULT_TEAM)
        return exp.with_set(set) if set else exp
    return _experiment(experiment, set)


class _Team:
    """The native episodes of a multi-agent environment and what both forms share: spaces,
    the reward, the per-agent view of the batched answers."""

    def __init__(self, n: int, experiment: Experiment, control_period: float, obs: str,
                 sensing_radius: Optional[float], reward: str, reward_fn: Optional[RewardFn],
                 v_max: float, record: Sequence[str], out: Optional[str],
                 threads: Optional[int]) -> None:
        if sensing_radius is not None:
            sensing_radius = float(sensing_radius)
        self.reward = TeamReward(scope=reward)
        self.reward_fn = reward_fn
        self.b = _Batch(n, experiment, control_period, obs, v_max, None, record, out, threads,
                        agents=True, sensing_radius=sensing_radius)
        exp = experiment
        self.m, self.k = exp.n_shepherds, exp.n_targets
        # Agent j's target: Rust's rule (shepherd::control::assigned), the one the team laws
        # and the "paper" observation use.
        self.assignment = _shepherd.assignment(self.m, self.k)
        self.rows = _shepherd.obs_rows(obs, exp.n_sheep, self.m, self.k, True, sensing_radius)
        self.agents = [f"shepherd_{j}" for j in range(self.m)]
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(self.rows, 2), dtype=np.float32)
        self.action_space = spaces.Box(-self.b.v_max, self.b.v_max, shape=(2,), dtype=np.float32)
        self.state_space = spaces.Box(-np.inf, np.inf, shape=(self.k + self.m + exp.n_sheep, 2),
                                      dtype=np.float32)
        self.target_sheep: List[int] = []

    def start(self, index: Sequence[int], seeds: Sequence[Optional[int]],
              positions: Optional[Sequence[Any]] = None) -> Dict[str, Any]:
        d = self.b.start(index, seeds, positions)
        if not self.target_sheep:
            self.target_sheep = [int(i) for i in self.b.native.positions(int(index[0]))[2]]
        return d

    def start_one(self, seed: Optional[int], positions: Any = None):
        """One episode's start (a batch of one): (every agent's observation (M, rows, 2),
        the episode's info)."""
        obs, info = self.b.start_one(seed, positions)
        if not self.target_sheep:
            self.target_sheep = [int(i) for i in self.b.native.positions(0)[2]]
        return obs.reshape(self.m, self.rows, 2), info

    def step_one(self, actions: np.ndarray):
        """One episode's step with (M, 2) actions: (observations (M, rows, 2), info,
        terminated, truncated, the actions as held (M, 2))."""
        obs, info, terminated, truncated, held = self.b.step_one(actions)
        return obs.reshape(self.m, self.rows, 2), info, terminated, truncated, held

    def obs(self, d: Mapping[str, Any]) -> np.ndarray:
        """(n, M, rows, 2)."""
        return d["obs"].reshape(self.b.n, self.m, self.rows, 2)

    def step(self, actions: np.ndarray, active: Optional[np.ndarray] = None):
        """Steps with (n, M, 2) actions; (answers, answers before, clipped actions, clipped
        per agent (n, M))."""
        d, before, clipped_a = self.b.step(actions, active)
        return d, before, clipped_a.reshape(self.b.n, self.m, 2)


def _agent_infos(team: _Team, info: Mapping[str, Any], agents: Sequence[str]) -> Dict[str, Dict[str, Any]]:
    """Every agent's info from its episode's (built in Rust): the episode's, its target,
    whether its action was clipped."""
    clipped = info.get("clipped")
    infos = {}
    for j, a in enumerate(agents):
        k = team.assignment[j]
        agent = dict(info, events=list(info["events"]), target=k, target_sheep=team.target_sheep[k])
        if clipped is not None:
            agent["clipped"] = clipped[j]
        infos[a] = agent
    return infos


class ShepherdingParallelEnv(ParallelEnv):
    """A team of shepherds, each an agent, on the paper's model (see the module doc).

    Parameters
    ----------
    experiment:
        An experiment file, a :class:`shepherd.Experiment`, or None for the embedded default
        with two shepherds on its target.
    set:
        Overrides, as ``shepherd run --set``: ``{"scenario.n_shepherds": 4}``.
    control_period:
        T: each step holds the actions for T simulated time units.
    obs:
        ``"paper"``, ``"full"`` or ``"local"`` (with ``sensing_radius``).
    sensing_radius:
        How far each agent senses (``obs="local"`` only).
    reward:
        ``"team"`` or ``"own"`` (:class:`TeamReward`).
    render_mode:
        None, ``"rgb_array"`` or ``"rerun"``.
    v_max:
        Bound of each action component.
    reward_fn:
        ``reward_fn(before, after, actions)`` returning a dict of rewards; replaces ``reward``.
    out:
        Folder of the ``"rerun"`` recordings (default: the experiment's ``output.dir``).
    """

    metadata = {"name": "shepherding_v0", "render_modes": ["rgb_array", "rerun"],
                "render_fps": 20, "is_parallelizable": True}

    def __init__(self, experiment: Union[None, str, "_os.PathLike[str]", Experiment] = None,
                 set: Optional[Overrides] = None, control_period: float = DEFAULT_CONTROL_PERIOD,
                 obs: str = "paper", sensing_radius: Optional[float] = None,
                 reward: str = "team", render_mode: Optional[str] = None,
                 v_max: float = DEFAULT_V_MAX, reward_fn: Optional[RewardFn] = None,
                 out: Optional[Union[str, "_os.PathLike[str]"]] = None) -> None:
        _check_render_mode(render_mode)
        self.render_mode = render_mode
        exp = _team_experiment(experiment, set)
        record = ("rrd", "mcap") if render_mode == "rerun" else ()
        self._t = _Team(1, exp, control_period, obs, sensing_radius, reward, reward_fn, v_max,
                        record, None if out is None else _os.fspath(out), threads=1)
        self._b = self._t.b
        self.possible_agents: List[str] = list(self._t.agents)
        self.agents: List[str] = []
        self.state_space = self._t.state_space
        self._np_random: Optional[np.random.Generator] = None
        self._film = _Film()
        self._started = False
        self._seen = _Seen()

    @property
    def experiment(self) -> Experiment:
        """The experiment the episodes run."""
        return self._b.experiment

    @property
    def control_period(self) -> float:
        return self._b.control_period

    @property
    def recordings(self) -> List[str]:
        """Files of the episodes recorded so far (``render_mode="rerun"``), finished ones."""
        return list(self._b.recordings)

    def observation_space(self, agent: str) -> spaces.Box:
        self._check_agent(agent)
        return self._t.observation_space

    def action_space(self, agent: str) -> spaces.Box:
        self._check_agent(agent)
        return self._t.action_space

    def _check_agent(self, agent: str) -> None:
        if agent not in self.possible_agents:
            raise ValueError(f"{agent!r} is not an agent of this environment "
                             f"({', '.join(self.possible_agents)})")

    def reset(self, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        """Starts an episode: ``seed`` picks the placement (that of ``scenario.seed = seed``;
        without one, a seed is drawn from the generator a seeded reset made). ``options``:
        ``{"positions": (N, 2) array}`` starts the sheep there; ``random_target_start``,
        ``random_shepherd_start`` and ``settle`` set the ``scenario`` keys of those names
        (where episodes start, as in :meth:`shepherd.gym.ShepherdingEnv.reset`; they hold for
        the later episodes too); ``n_sheep`` is refused (the spaces are fixed: make another
        environment). Other keys are ignored with a warning (PettingZoo's API test passes
        some)."""
        options = dict(options or {})
        if "n_sheep" in options:
            raise ValueError("reset option n_sheep: a multi-agent environment's spaces are fixed; "
                             "make another with set={'scenario.n_sheep': …}")
        starts = {name: key for name, key in _START_OPTIONS.items() if name != "n_sheep"}
        unknown = sorted(set(options) - {"positions", *starts})
        if unknown:
            warnings.warn(f"reset options {unknown} are not used (known: "
                          f"{', '.join(['positions', *starts])})", stacklevel=2)
        changes = {key: options[name] for name, key in starts.items() if name in options}
        if changes:
            self._b.experiment = self._b.experiment.with_set(changes)
        if seed is not None or self._np_random is None:
            self._np_random, _ = gymnasium.utils.seeding.np_random(seed)
        placement = int(seed) if seed is not None else _draw_placement(self._np_random)
        obs, info = self._t.start_one(placement, options.get("positions"))
        self.agents = list(self.possible_agents)
        self._started = True
        self._seen.start(info)
        self._film = _Film()
        if self.render_mode == "rgb_array":
            self._film.remember(self._b)
        return ({a: obs[j] for j, a in enumerate(self.agents)},
                _agent_infos(self._t, info, self.agents))

    def step(self, actions: Mapping[str, Any]):
        if not self.agents:
            raise RuntimeError("the episode is over (or never started): call reset()")
        # A dict first: the Mapping check alone (an abstract class's) cost 6 µs a step.
        if not (isinstance(actions, dict) or isinstance(actions, Mapping)):
            raise ValueError(f"actions must be a dict of agent → velocity, not {type(actions).__name__}")
        for a in actions:
            if a not in self.agents:
                raise ValueError(f"actions: {a!r} is not a live agent ({', '.join(self.agents)})")
        # The (1, M, 2) batch written row by row (np.stack cost 12 µs a step).
        rows = np.empty((1, len(self.agents), 2))
        for j, a in enumerate(self.agents):
            if a not in actions:
                raise ValueError(f"actions: no action for {a}")
            rows[0, j] = _checked_action(actions[a], (2,), f"actions[{a!r}]")
        obs, info, term, trunc, clipped = self._t.step_one(rows[0])
        infos = _agent_infos(self._t, info, self.agents)
        before, after = self._seen.step(info)
        if self._t.reward_fn is not None:
            r = self._t.reward_fn(before, after, {a: clipped[j] for j, a in enumerate(self.agents)})
            rewards = {a: float(r[a]) for a in self.agents}
        else:
            r = self._t.reward.one(before, after, self._t.assignment)
            rewards = {a: float(r[j]) for j, a in enumerate(self.agents)}
        observations = {a: obs[j] for j, a in enumerate(self.agents)}
        terminations = {a: term for a in self.agents}
        truncations = {a: trunc for a in self.agents}
        if self.render_mode == "rgb_array":
            self._film.remember(self._b)
        if term or trunc:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """The whole field (K + M + N, 2): every target, every shepherd, every sheep."""
        return self._b.native.field()[0]

    def render(self):
        """The field as an (H, W, 3) uint8 image (``"rgb_array"``); None otherwise (with a
        warning if the environment has no render_mode)."""
        if self.render_mode is None:
            _no_render_mode(type(self).__name__)
        if self.render_mode != "rgb_array" or not self._started:
            return None
        return self._film.frame(self._b, self._seen.last)

    def close(self) -> None:
        if self._started:
            self._b.end([0])
            self._started = False
        self.agents = []

    def _law_action(self, u: np.ndarray) -> Dict[str, np.ndarray]:
        # A law's (M, 2) velocities as this environment's action dict (shepherd.gym.policies).
        return {a: u[0, j] for j, a in enumerate(self.possible_agents) if a in self.agents}


def parallel_env(experiment: Union[None, str, "_os.PathLike[str]", Experiment] = None,
                 set: Optional[Overrides] = None, control_period: float = DEFAULT_CONTROL_PERIOD,
                 obs: str = "paper", sensing_radius: Optional[float] = None,
                 reward: str = "team", render_mode: Optional[str] = None,
                 **kwargs: Any) -> ShepherdingParallelEnv:
    """A :class:`ShepherdingParallelEnv` (PettingZoo's Parallel API); see the module doc.
    ``kwargs``: ``v_max``, ``reward_fn``, ``out``."""
    return ShepherdingParallelEnv(experiment, set, control_period, obs, sensing_radius, reward,
                                  render_mode, **kwargs)


class ShepherdingParallelVectorEnv:
    """``num_envs`` :class:`ShepherdingParallelEnv` episodes stepped together in Rust: one call
    steps every episode with the GIL released, a share on the calling thread and the others on
    worker threads (``threads`` in all, default one per core; 1: the caller's thread alone).

    ``reset(seed=s)`` returns observations (num_envs, M, rows, 2) and infos; ``step(actions)``
    takes (num_envs, M, 2) and returns observations, rewards (num_envs, M), terminations and
    truncations (num_envs, M) and infos, a dict of arrays (``t``, ``target_distance``,
    ``target_distances`` (num_envs, K), ``pair_distance``, ``min_pair_distance``, ``V``,
    ``clipped`` (num_envs, M), ``stop_reason``; ``summary`` with its mask ``_summary`` where an
    episode ended) and ``target`` (M,), each agent's target.

    Autoreset as :class:`shepherd.gym.ShepherdingVectorEnv` (next step): the step after an
    episode ends starts the next one in that slot (its actions are ignored; rewards 0, not
    terminated) and returns its first observation. ``reset(seed=s)`` seeds environment i with
    s + i; later episodes draw their placement from that generator, as a
    :class:`ShepherdingParallelEnv` reset without a seed does, so that the two agree bit for
    bit. ``reward_fn(before, after, actions)`` here takes the batched dicts and the clipped
    (num_envs, M, 2) actions and returns (num_envs, M).
    """

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8,
                 experiment: Union[None, str, "_os.PathLike[str]", Experiment] = None,
                 set: Optional[Overrides] = None, control_period: float = DEFAULT_CONTROL_PERIOD,
                 obs: str = "paper", sensing_radius: Optional[float] = None,
                 reward: str = "team", v_max: float = DEFAULT_V_MAX,
                 reward_fn: Optional[RewardFn] = None, threads: Optional[int] = None) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, not {num_envs}")
        self.num_envs = int(num_envs)
        exp = _team_experiment(experiment, set)
        self._t = _Team(self.num_envs, exp, control_period, obs, sensing_radius, reward,
                        reward_fn, v_max, (), None, threads)
        self._b = self._t.b
        self.possible_agents = list(self._t.agents)
        self.single_observation_space = self._t.observation_space
        self.single_action_space = self._t.action_space
        self.observation_space = spaces.Box(-np.inf, np.inf,
                                            shape=(self.num_envs, self._t.m, self._t.rows, 2),
                                            dtype=np.float32)
        self.action_space = spaces.Box(-self._b.v_max, self._b.v_max,
                                       shape=(self.num_envs, self._t.m, 2), dtype=np.float32)
        self.state_space = self._t.state_space
        self._auto = _Autoreset(self.num_envs)

    @property
    def experiment(self) -> Experiment:
        return self._b.experiment

    @property
    def threads(self) -> int:
        """Threads stepping the episodes: the caller's and its workers."""
        return self._b.native.threads

    def reset(self, *, seed: Union[None, int, Sequence[Optional[int]]] = None,
              options: Optional[Dict[str, Any]] = None):
        if options:
            raise ValueError("the vector environment takes no reset options")
        d = self._t.start(range(self.num_envs), self._auto.placements(seed))
        return self._t.obs(d), self._infos(d)

    def step(self, actions: Any):
        if not self._auto.started:
            raise RuntimeError("call reset() before step()")
        a = _checked_action(actions, (self.num_envs, self._t.m, 2), "actions")
        resetting = self._auto.restart(self._t.start)
        d, before, clipped = self._t.step(a, active=self._auto.active(resetting))
        if self._t.reward_fn is not None:
            rewards = np.asarray(self._t.reward_fn(before, d, clipped), dtype=np.float64)
        else:
            rewards = self._t.reward(before, d, self._t.assignment)
        if resetting is not None:
            rewards = np.where(resetting[:, None], 0.0, rewards)
        term, trunc = self._auto.ends(d, resetting)
        m = self._t.m
        return (self._t.obs(d), rewards, term[:, None].repeat(m, axis=1),
                trunc[:, None].repeat(m, axis=1), self._infos(d))

    def state(self) -> np.ndarray:
        """Every episode's whole field, (num_envs, K + M + N, 2)."""
        return self._b.native.field()

    _INFO_KEYS = tuple(_shepherd.info_keys(True))

    def _infos(self, d: Mapping[str, Any]) -> Dict[str, Any]:
        infos: Dict[str, Any] = {k: d[k] for k in self._INFO_KEYS}
        if "clipped_agents" in d:
            infos["clipped"] = d["clipped_agents"]
        infos["target"] = np.array(self._t.assignment)
        return _with_summaries(infos, d)

    def close(self) -> None:
        if self._auto.started:
            self._b.end(range(self.num_envs))
            self._auto.started = False

    def _law_action(self, u: np.ndarray) -> np.ndarray:
        return u

"""The paper's laws (and their team forms) as policies of the environment, so that a learned policy is scored
against them on the same footing: the same control period, the same action bound, the same
reward and episodes.

A policy here is evaluated by the library on the environment's current state (the same law
code ``shepherd run`` integrates, built for the environment's model and control period) and
returns the action to pass to ``step``; it works for :class:`ShepherdingEnv` (an action of
shape (2,); a team's (M, 2)) and :class:`ShepherdingVectorEnv` (shape (num_envs, 2) or
(num_envs, M, 2)), in either observation mode, and for the multi-agent environments of
:mod:`shepherd.gym.multi` (a dict of each live agent's velocity; (num_envs, M, 2))::

    env = gymnasium.make("shepherd/Shepherding-v0", obs="paper")
    act = policies.lyapunov(env)
    obs, info = env.reset(seed=1)
    while True:
        obs, r, term, trunc, info = env.step(act(obs))
        if term or trunc:
            break

Held for a period T, the switching law of eq. ``uy`` overshoots its surface e_y = 0 by about
its gain × T; ``lyapunov(env)`` is therefore its sampled-data form by default
(``lyapunov_sampled``: the equivalent control K1·ẋ_T plus e_y/T, which reaches e_y = 0 within
one period, capped by the law's gain); ``lyapunov(env, sampled=False)`` is the literal law.
"""

from __future__ import annotations

from typing import Any, Dict, Optional

import numpy as np

__all__ = ["LawPolicy", "arc", "farthest", "farthest_assigned", "farthest_sectors", "law", "lyapunov"]


class LawPolicy:
    """A registered law acting through an environment (see the module doc)."""

    def __init__(self, env: Any, name: str, params: Optional[Dict[str, float]] = None) -> None:
        base = getattr(env, "unwrapped", env)
        if not hasattr(base, "_b"):
            raise TypeError(f"{env!r} is not a shepherd environment")
        self._base = base
        self.name = name
        if params is None:
            c = dict(base.experiment.config.get("controller", {}))
            params = {k: float(v) for k, v in c.items()
                      if c.get("law") == name and k not in ("law", "sample_period")}
        self.params = dict(params)
        self._single = not hasattr(base, "num_envs")

    def __call__(self, obs: Any = None, info: Any = None) -> np.ndarray:
        # A law's non-finite velocity raises shepherd.SimulationError ("law … returned NaN at
        # t = …"), never an action the environment would refuse or silently zero.
        b = self._base._b
        u = b.native.law(self.name, self.params, True)  # float32, the action spaces' dtype
        form = getattr(self._base, "_law_action", None)
        if form is not None:
            # A multi-agent environment: its own action form, from (n, M, 2).
            return form(u.reshape(b.n, b.m, 2))
        if b.m > 1:
            u = u.reshape(b.n, b.m, 2)
        return u[0] if self._single else u

    def __repr__(self) -> str:
        return f"<shepherd.gym.policies.LawPolicy {self.name} {self.params}>"


def law(env: Any, name: str, **params: float) -> LawPolicy:
    """Any registered law (``shepherd.controllers()``) as a policy of ``env``."""
    return LawPolicy(env, name, params or None)


def lyapunov(env: Any, sampled: bool = True, **params: float) -> LawPolicy:
    """The proposed law (eq. ``uy``): its sampled-data form by default, or the literal one."""
    return LawPolicy(env, "lyapunov_sampled" if sampled else "lyapunov", params or None)


def farthest(env: Any, **params: float) -> LawPolicy:
    """The farthest-agent baseline (Tsunoda et al. 2018), with the experiment's c1, c2, c3
    unless given."""
    return LawPolicy(env, "farthest", params or None)


def farthest_assigned(env: Any, **params: float) -> LawPolicy:
    """The farthest-agent baseline for a team on several targets: the shepherds share the
    targets out (``farthest_assigned``), with the experiment's gains unless given."""
    return LawPolicy(env, "farthest_assigned", params or None)


def farthest_sectors(env: Any, **params: float) -> LawPolicy:
    """The farthest-agent baseline with a sector each (``farthest_sectors``): each target's
    shepherds push from their own directions behind it, spread over ``spread`` as the arc's,
    with the experiment's gains unless given."""
    return LawPolicy(env, "farthest_sectors", params or None)


def arc(env: Any, **params: float) -> LawPolicy:
    """The arc formation (``arc``, after Pierson & Schwager 2018): each target's shepherds
    spread on an arc behind it, facing its goal, with the experiment's standoff, spread and
    gain unless given; the team law for which more shepherds help."""
    return LawPolicy(env, "arc", params or None)

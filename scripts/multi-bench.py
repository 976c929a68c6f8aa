#!/usr/bin/env python3
"""Benchmark of shepherd.gym.multi (numbers for the guide, docs/guide/python.md; not a test).

1. Multi-agent environment steps per second (control period T = 0.05, the farthest-agent
   baseline acting for every shepherd, autoreset on) for a 64-env
   ShepherdingParallelVectorEnv at N = 50 with M = 2 and M = 4 shepherds on one target, with
   the default method (auto) and with dopri5 and rkc given; and one ShepherdingParallelEnv
   stepped through PettingZoo's dict API.
2. The 64-env vector form again with the stand-in's own commands (every shepherd held at
   u = (−1, −1), as in 3), the like-for-like figure against it, and with uniformly random
   actions (an untrained learner's): the baseline circles inside the swarm, where sheep keep
   crossing ℓ_y, and takes about twice the RHS calls a step (scripts/env-ceiling.py).
3. The same step written in plain numpy, as the public Python multi-herder environments are:
   the same model (attraction, bounded repulsion, every shepherd's repulsion), forward Euler
   with the largest stable fixed step (dt = 1/(m_a·N), at least T/dt sub-steps per control
   period), one environment, timed side by side.

With ``--baseline DIR`` (a folder holding another build's ``shepherd`` package), every figure
of 1 is measured for both builds, interleaved round by round in fresh processes, best of
``--rounds`` (scripts/gym-bench.py says why).

    python3 scripts/multi-bench.py [--baseline DIR] [--rounds 3] [--seconds 2]
"""

import os
import time

from machine import bench_cli, cpu, fmt, side_by_side  # scripts/machine.py

T = 0.05
N = 50
METHODS = ("auto", "dopri5", "rkc")


def settings(m, method):
    s = {"scenario.side": 30.0, "scenario.n_sheep": N, "scenario.n_shepherds": m}
    if method != "auto":
        s["integrator.method"] = method
    return s


def rate(step, seconds):
    """Calls ``step()`` for ``seconds``; answers the calls per second."""
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        step()
        steps += 1
    return steps / (time.perf_counter() - t0)


def measure(kind, m, method, seconds, n_envs=64):
    """One figure, in this process: env-steps/s of the vector form (``vector``; the farthest
    baseline acting, or ``vector:constant`` the stand-in's commands, ``vector:random``
    uniformly random actions) or steps/s of one ParallelEnv through the dict API
    (``parallel``)."""
    import numpy as np
    from shepherd.gym import multi, policies

    kind, _, policy = kind.partition(":")
    if kind == "vector":
        env = multi.ShepherdingParallelVectorEnv(n_envs, set=settings(m, method),
                                                 control_period=T)
        env.reset(seed=0)
        if policy == "constant":
            u = np.full(env.action_space.shape, -1.0, dtype=np.float32)
            act = lambda: u  # noqa: E731
        elif policy == "random":
            rng = np.random.default_rng(0)
            lo, hi = env.action_space.low, env.action_space.high
            act = lambda: rng.uniform(lo, hi).astype(np.float32)  # noqa: E731
        else:
            act = policies.farthest(env)
        r = n_envs * rate(lambda: env.step(act()), seconds)
        env.close()
        return r
    env = multi.parallel_env(set=settings(m, method), control_period=T)
    env.reset(seed=0)
    act = policies.farthest(env)

    def step():
        env.step(act())
        if not env.agents:
            env.reset()

    return rate(step, seconds)


def main():
    args, builds = bench_cli(__doc__, measure)
    names = [name for name, _ in builds]
    print(f"CPU: {cpu()}, {os.cpu_count()} cores; N = {N}, T = {T}; best of {args.rounds} "
          f"{args.seconds}-s runs, builds interleaved\n")
    head = " | ".join(f"64-env vector, {b}" for b in names) + " | " + \
        " | ".join(f"one ParallelEnv, {b}" for b in names)
    print(f"| M | method | {head} |")
    print("|---|---|" + "---|" * (2 * len(names)))
    for m in (2, 4):
        for method in METHODS:
            vec, one = (side_by_side(__file__, [kind, m, method, args.seconds], builds,
                                     args.rounds) for kind in ("vector", "parallel"))
            cells = [fmt(vec[b]) for b in names] + [fmt(one[b]) for b in names]
            print(f"| {m} | {method} | " + " | ".join(cells) + " |", flush=True)

    print("\nThe 64-env vector form with other commands (auto): the stand-in's u = (−1, −1) for "
          "every shepherd, and uniformly random actions\n")
    head = " | ".join(f"{p}, {b}" for p in ("constant", "random") for b in names)
    print(f"| M | {head} |")
    print("|---|" + "---|" * (2 * len(names)))
    for m in (2, 4):
        figs = [side_by_side(__file__, [f"vector:{p}", m, "auto", args.seconds], builds, args.rounds)
                for p in ("constant", "random")]
        print(f"| {m} | " + " | ".join(fmt(f[b]) for f in figs for b in names) + " |", flush=True)

    from numpy_standin import euler_rate  # scripts/numpy_standin.py

    print("\n| M | numpy forward Euler, one env (steps/s) | Euler sub-steps per step |")
    print("|---|---|---|")
    for m in (2, 4):
        r, sub = euler_rate(N, m, T, args.seconds)
        print(f"| {m} | {fmt(r)} | {sub} |")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Benchmark of shepherd.gym.multi (numbers for the guide, docs/guide/python.md; not a test).

1. Multi-agent environment steps per second (control period T = 0.05, the farthest-agent
   baseline acting for every shepherd, autoreset on) for a 64-env
   ShepherdingParallelVectorEnv at N = 50 with M = 2 and M = 4 shepherds on one target, with
   the experiment's dopri5 (the default) and with rkc; and one ShepherdingParallelEnv
   stepped through PettingZoo's dict API.
2. The same step written in plain numpy, as the public Python multi-herder environments are:
   the same model (attraction, bounded repulsion, every shepherd's repulsion), forward Euler
   with the largest stable fixed step (dt = 1/(m_a·N), at least T/dt sub-steps per control
   period), one environment, timed side by side.

    python3 scripts/multi-bench.py
"""

import os
import time

from shepherd.gym import multi, policies

from machine import cpu  # scripts/machine.py
from numpy_standin import euler_rate  # scripts/numpy_standin.py

T = 0.05
SECONDS = 4.0
N = 50


def settings(m, method):
    return {"scenario.side": 30.0, "scenario.n_sheep": N, "scenario.n_shepherds": m,
            "integrator.method": method}


def vector_rate(m, method, n_envs=64):
    env = multi.ShepherdingParallelVectorEnv(n_envs, set=settings(m, method), control_period=T)
    env.reset(seed=0)
    act = policies.farthest(env)
    # The law's commands are taken once: the figure is the environment's step alone.
    steps, t0 = 0, time.perf_counter()
    u = act()
    while time.perf_counter() - t0 < SECONDS:
        env.step(u)
        steps += 1
        if steps % 10 == 0:
            u = act()
    rate = steps * n_envs / (time.perf_counter() - t0)
    env.close()
    return rate


def parallel_rate(m, method):
    env = multi.parallel_env(set=settings(m, method), control_period=T)
    env.reset(seed=0)
    act = policies.farthest(env)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < SECONDS:
        env.step(act())
        steps += 1
        if not env.agents:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main():
    print(f"CPU: {cpu()}, {os.cpu_count()} cores; N = {N}, T = {T}; {SECONDS} s per figure\n")
    print("| M | method | 64-env vector (env-steps/s) | one ParallelEnv (steps/s) |")
    print("|---|---|---|---|")
    for m in (2, 4):
        for method in ("dopri5", "rkc"):
            print(f"| {m} | {method} | {vector_rate(m, method):,.0f} | {parallel_rate(m, method):,.0f} |",
                  flush=True)
    print("\n| M | numpy forward Euler, one env (steps/s) | Euler sub-steps per step |")
    print("|---|---|---|")
    for m in (2, 4):
        r, sub = euler_rate(N, m, T, SECONDS)
        print(f"| {m} | {r:,.0f} | {sub} |")


if __name__ == "__main__":
    main()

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
import platform
import time

import numpy as np

import shepherd
from shepherd.gym import multi, policies

T = 0.05
SECONDS = 4.0
N = 50


def cpu():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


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


def numpy_euler_rate(m):
    p = shepherd.load().config["model"]
    m_a, m_b, M_b, g1, l_y = p["m_a"], p["m_b"], p["M_b"], p["gamma1"], p["l_y"]
    l_b = m_b / M_b
    g2 = g1 * np.exp(1.0 / l_y)
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 30, size=(N, 2))
    y = np.array([[30.0, 30.0]] * m) + rng.uniform(-1, 1, size=(m, 2))
    dt = 1.0 / (m_a * N)
    sub = int(np.ceil(T / dt))
    dt = T / sub

    def rhs(x, y):
        d = x[:, None, :] - x[None, :, :]
        r2 = (d ** 2).sum(-1)
        np.fill_diagonal(r2, np.inf)
        far = r2 > l_b * l_b
        s = np.where(far, m_b / r2, M_b / np.sqrt(r2))
        f = (-m_a * d).sum(1) + (s[..., None] * d).sum(1)
        e = x[:, None, :] - y[None, :, :]  # (N, M, 2)
        q2 = (e ** 2).sum(-1)
        sy = np.where(q2 > l_y * l_y, g1 / q2, g2 / q2 * np.exp(-1.0 / np.sqrt(q2)))
        return f + (sy[..., None] * e).sum(1)

    u = -np.ones((m, 2))
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < SECONDS:
        for _ in range(sub):
            x = x + dt * rhs(x, y)
            y = y + dt * u
        steps += 1
    return steps / (time.perf_counter() - t0), sub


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
        r, sub = numpy_euler_rate(m)
        print(f"| {m} | {r:,.0f} | {sub} |")


if __name__ == "__main__":
    main()

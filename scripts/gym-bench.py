#!/usr/bin/env python3
"""Benchmark of shepherd.gym (numbers for the guide, docs/guide; not a test).

1. Environment steps per second (control period T = 0.05, the sampled-data Lyapunov policy
   acting, autoreset on) for one ShepherdingEnv and for a 64-env ShepherdingVectorEnv, at
   N = 10 and N = 50, with the experiment's dopri5 and with rkc.
2. The same step written in plain numpy (scripts/numpy_standin.py), as the public Python shepherding environments are: the
   same model (attraction, bounded repulsion, shepherd repulsion), forward Euler with the
   largest stable fixed step (dt = 1/(m_a·N), at least T/dt sub-steps per control period),
   one environment, timed side by side.
3. How often the policy's command exceeds the action bound v_max on the presets (so that
   the default v_max is justified by a number).

    python3 scripts/gym-bench.py
"""

import os
import time

import numpy as np

import shepherd.gym as sg
from shepherd.gym import policies

from numpy_standin import euler_rate  # scripts/numpy_standin.py

T = 0.05
SECONDS = 3.0
SET = {"scenario.side": 30.0}


def rate(env, n_envs):
    obs, _ = env.reset(seed=0)
    act = policies.lyapunov(env)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < SECONDS:
        obs, r, term, trunc, _ = env.step(act(obs))
        steps += 1
        if n_envs == 1 and (term or trunc):
            obs, _ = env.reset()
    return steps * n_envs / (time.perf_counter() - t0)


def saturation(path, v_max=sg.DEFAULT_V_MAX):
    env = sg.ShepherdingEnv(path, control_period=T, v_max=1e12)
    act = policies.lyapunov(env)
    over = total = 0
    for seed in range(3):
        obs, _ = env.reset(seed=seed + 1)
        while True:
            a = act(obs)
            over += bool(np.any(np.abs(a) > v_max))
            total += 1
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break
    return over, total


def main():
    print(f"CPU: {os.cpu_count()} cores; T = {T}; {SECONDS} s per figure\n")
    print("| N | method | one env (steps/s) | 64-env vector (env-steps/s) |")
    print("|---|---|---|---|")
    for n in (10, 50):
        for method in ("dopri5", "rkc"):
            s = {**SET, "scenario.n_sheep": n, "integrator.method": method}
            one = rate(sg.ShepherdingEnv(set=s, control_period=T), 1)
            vec = sg.ShepherdingVectorEnv(64, set=s, control_period=T)
            many = rate(vec, 64)
            vec.close()
            print(f"| {n} | {method} | {one:,.0f} | {many:,.0f} |")
    print("\n| N | numpy forward Euler, one env (steps/s) | Euler sub-steps per step |")
    print("|---|---|---|")
    for n in (10, 50):
        r, sub = euler_rate(n, 1, T, SECONDS)
        print(f"| {n} | {r:,.0f} | {sub} |")
    print(f"\nv_max = {sg.DEFAULT_V_MAX}: periods in which lyapunov_sampled asks for more")
    root = os.path.join(os.path.dirname(__file__), "..", "experiments")
    for name in ("fig1a", "fig1c", "fig1d", "section5"):
        path = os.path.join(root, name + ".toml")
        over, total = saturation(path)
        print(f"- {name}: {over} of {total} periods ({100.0 * over / total:.2f} %)")


if __name__ == "__main__":
    main()

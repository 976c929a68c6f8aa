#!/usr/bin/env python3
"""Benchmark of shepherd.gym (numbers for the guide, docs/guide; not a test).

1. Environment steps per second (control period T = 0.05, the sampled-data Lyapunov policy
   acting, autoreset on) for one ShepherdingEnv and for a 64-env ShepherdingVectorEnv, at
   N = 10 and N = 50, with the default method (auto) and with dopri5 and rkc given.
2. Where a vector step's time goes in the acting loop, in µs per vector step: the native
   step, the policy's law call (the hand-offs to the worker threads and their work) and the
   Python of the environment, the policy and the loop.
3. The same step written in plain numpy (scripts/numpy_standin.py), as the public Python
   shepherding environments are: the same model (attraction, bounded repulsion, shepherd
   repulsion), forward Euler with the largest stable fixed step (dt = 1/(m_a·N), at least T/dt
   sub-steps per control period), one environment.
4. How often the policy's command exceeds the action bound v_max on the presets (so that the
   default v_max is justified by a number).

With ``--baseline DIR`` (a folder holding another build's ``shepherd`` package, e.g. a copy
of site-packages/shepherd made before installing this one), every figure of 1 and 2 is
measured for both builds, interleaved round by round in fresh processes, and the best of
``--rounds`` is printed side by side: timings on a shared machine drift by tens of per cent
within minutes, so only figures taken this way compare.

    python3 scripts/gym-bench.py
    cp -r "$(python3 -c 'import shepherd, os; print(os.path.dirname(shepherd.__file__))')" /tmp/main/
    ...install this build..., then
    python3 scripts/gym-bench.py --baseline /tmp/main
"""

import os
import time

import numpy as np

from machine import bench_cli, cpu, fmt, side_by_side  # scripts/machine.py

T = 0.05
SIZES = (10, 50)
METHODS = ("auto", "dopri5", "rkc")


def settings(n, method):
    s = {"scenario.side": 30.0, "scenario.n_sheep": n}
    if method != "auto":
        s["integrator.method"] = method
    return s


def measure(kind, n, method, seconds):
    """One figure, in this process: env steps/s (``one``, ``vector``) or the µs of a vector
    step's parts (``parts``)."""
    import shepherd.gym as sg
    from shepherd.gym import policies

    s = settings(n, method)
    if kind == "one":
        env = sg.ShepherdingEnv(set=s, control_period=T)
    else:
        env = sg.ShepherdingVectorEnv(64, set=s, control_period=T)
    obs, _ = env.reset(seed=0)
    act = policies.lyapunov(env)
    if kind == "parts":
        # The acting loop, its native calls timed where the environment makes them.
        b = env.unwrapped._b
        native, spent = b.native, {"law call": 0.0, "native step": 0.0}

        class Timed:
            def __getattr__(self, name):
                return getattr(native, name)

            def law(self, *a):
                t = time.perf_counter()
                r = native.law(*a)
                spent["law call"] += time.perf_counter() - t
                return r

            def step(self, *a):
                t = time.perf_counter()
                r = native.step(*a)
                spent["native step"] += time.perf_counter() - t
                return r

        b.native = Timed()
        steps, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            obs = env.step(act(obs))[0]
            steps += 1
        whole = time.perf_counter() - t0
        b.native = native
        env.close()
        out = {k: 1e6 * v / steps for k, v in spent.items()}
        out["Python"] = 1e6 * whole / steps - out["law call"] - out["native step"]
        out["acting step"] = 1e6 * whole / steps
        return out
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        obs, _, term, trunc, _ = env.step(act(obs))
        steps += 1
        if kind == "one" and (term or trunc):
            obs, _ = env.reset()
    rate = steps * (1 if kind == "one" else 64) / (time.perf_counter() - t0)
    env.close()
    return rate


def best(values, kind):
    if kind == "parts":
        # The round with the fastest whole step, its parts as measured together.
        return min(values, key=lambda v: v["acting step"])
    return max(values)


def main():
    args, builds = bench_cli(__doc__, measure)
    print(f"CPU: {cpu()}, {os.cpu_count()} cores; T = {T}; best of {args.rounds} "
          f"{args.seconds}-s runs, builds interleaved\n")

    def figure(kind, n, method):
        return side_by_side(__file__, [kind, n, method, args.seconds], builds, args.rounds,
                            lambda v: best(v, kind))

    names = [name for name, _ in builds]
    head = " | ".join(f"one env, {b}" for b in names) + " | " + \
        " | ".join(f"64-env vector, {b}" for b in names)
    print(f"| N | method | {head} |")
    print("|---|---|" + "---|" * (2 * len(names)))
    for n in SIZES:
        for method in METHODS:
            one, vec = figure("one", n, method), figure("vector", n, method)
            cells = [fmt(one[b]) for b in names] + [fmt(vec[b]) for b in names]
            print(f"| {n} | {method} | " + " | ".join(cells) + " |", flush=True)

    print("\nWhere a 64-env vector step's time goes (µs per vector step, default method):\n")
    print("| N | build | native step | law call | Python | whole step |")
    print("|---|---|---|---|---|---|")
    for n in SIZES:
        parts = figure("parts", n, "auto")
        for b in names:
            p = parts[b]
            if p is None:
                print(f"| {n} | {b} | – | – | – | – |")
                continue
            print(f"| {n} | {b} | {p['native step']:.0f} | {p['law call']:.0f} | "
                  f"{p['Python']:.0f} | {p['acting step']:.0f} |")

    from numpy_standin import euler_rate  # scripts/numpy_standin.py

    print("\n| N | numpy forward Euler, one env (steps/s) | Euler sub-steps per step |")
    print("|---|---|---|")
    for n in SIZES:
        r, sub = euler_rate(n, 1, T, args.seconds)
        print(f"| {n} | {fmt(r)} | {sub} |")

    import shepherd.gym as sg
    from shepherd.gym import policies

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

    print(f"\nv_max = {sg.DEFAULT_V_MAX}: periods in which lyapunov_sampled asks for more")
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "experiments")
    for name in ("fig1a", "fig1c", "fig1d", "section5"):
        over, total = saturation(os.path.join(root, name + ".toml"))
        print(f"- {name}: {over} of {total} periods ({100.0 * over / total:.2f} %)")


if __name__ == "__main__":
    main()

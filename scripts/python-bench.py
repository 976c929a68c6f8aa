#!/usr/bin/env python3
"""Benchmarks of the Python package (numbers for the guide, docs/guide; not a test).

1. The overhead of `exp.run()` over the library's own run time on Fig. 1a, against the
   command line's (`shepherd run --json`, no files) on the same experiment.
2. The cost of a Python controller per RHS call: the farthest baseline written in Python
   against the built-in one on the same integrator (same steps, same RHS calls).

Run after the README's test command (it needs the release binary and the installed package):
    python3 scripts/python-bench.py
"""

import json
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

import shepherd

ROOT = pathlib.Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "shepherd"
REPEATS = 30


def median_time(f, repeats=REPEATS):
    f()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def cli_run():
    p = subprocess.run(
        [str(BIN), "run", "--json", "--no-csv", "--no-rrd", "--no-mcap"],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(p.stdout)["wall_s"]


def overhead():
    exp = shepherd.load()
    walls = []

    def py_states():
        walls.append(exp.run().summary["wall_s"])

    def py_scalars():
        exp.run(states=False)

    cli_total, _ = median_time(lambda: subprocess.run(
        [str(BIN), "run", "--json", "--no-csv", "--no-rrd", "--no-mcap"],
        capture_output=True, check=True))
    cli_wall = statistics.median(cli_run() for _ in range(REPEATS))
    t_states, _ = median_time(py_states)
    t_scalars, _ = median_time(py_scalars)
    lib = statistics.median(walls)
    print("Fig. 1a (N = 10, dopri5, 945 samples), medians of", REPEATS, "runs:")
    print(f"  library run time (summary wall_s)        {lib * 1e3:8.2f} ms")
    print(f"  CLI process, start to exit               {cli_total * 1e3:8.2f} ms "
          f"(its own wall_s {cli_wall * 1e3:.2f} ms)")
    print(f"  exp.run(states=False)                    {t_scalars * 1e3:8.2f} ms "
          f"(+{100 * (t_scalars / lib - 1):.1f} % over the library)")
    print(f"  exp.run() with every state as numpy      {t_states * 1e3:8.2f} ms "
          f"(+{100 * (t_states / lib - 1):.1f} %)")
    print(f"  exp.run(states=False) against the CLI    {100 * (t_scalars / cli_total - 1):+.1f} %")


def farthest_py(x_T, y, w_T, xdot_T, c1=2.0, c2=0.5, c3=1.0):
    r0, r1 = x_T[0] - y[0], x_T[1] - y[1]
    d = np.hypot(r0, r1)
    ny = np.hypot(y[0], y[1])
    away = c3 / ny if ny > 0.0 else 0.0
    a = c1 / d - c2 / (d * d * d)
    return a * r0 + away * y[0], a * r1 + away * y[1]


def controller_cost():
    print("A Python controller per RHS call (farthest baseline, t in [0, 20], dopri5):")
    for n in (10, 50, 200):
        exp = shepherd.load(set={"controller.law": "farthest", "run.t_max": 20.0,
                                 "scenario.n_sheep": n})
        builtin = exp.run(states=False)
        rhs = builtin.summary["rhs_evals"]
        t_builtin, _ = median_time(lambda: exp.run(states=False), 5)
        t_py, _ = median_time(lambda: exp.run(controller=farthest_py, states=False), 5)
        same = exp.run(controller=farthest_py, states=False).summary["rhs_evals"] == rhs
        print(f"  N = {n:4d}: {rhs:7d} RHS calls; built-in {t_builtin * 1e3:8.1f} ms, "
              f"Python law {t_py * 1e3:8.1f} ms: {1e6 * (t_py - t_builtin) / rhs:5.2f} us per call"
              f"{'' if same else ' (NOT the same RHS calls!)'}")


if __name__ == "__main__":
    if not BIN.exists():
        sys.exit(f"{BIN} is missing: run the README's test command first")
    overhead()
    controller_cost()

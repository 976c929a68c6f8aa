"""The machine a benchmark ran on, named with its figures (timings compare only within one
machine and one session), other builds measured beside this one, and the command line both
benchmarks take. Imported by scripts/gym-bench.py and scripts/multi-bench.py."""

import argparse

import json
import os
import platform
import subprocess
import sys


def cpu():
    """The CPU's model name (Linux's /proc/cpuinfo, else what the platform says)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def figure_in(script, args, path):
    """``script --figure ARGS...`` run in a fresh interpreter importing shepherd from
    ``path`` (None: the installed build); its JSON answer, or None if that build cannot give
    it (e.g. a method it does not know)."""
    env = dict(os.environ)
    if path:
        env["PYTHONPATH"] = os.pathsep.join([path, env.get("PYTHONPATH", "")])
    cmd = [sys.executable, script, "--figure", *map(str, args)]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        return None
    return json.loads(r.stdout)


def side_by_side(script, args, builds, rounds, best=max):
    """One figure for every build (``builds``: (name, path) pairs, see :func:`figure_in`),
    the builds interleaved round by round so that the machine's drift falls on all alike;
    the ``best`` of each build's rounds (None if it gave none)."""
    runs = {name: [] for name, _ in builds}
    for _ in range(rounds):
        for name, path in builds:
            v = figure_in(script, args, path)
            if v is not None:
                runs[name].append(v)
    return {name: best(v) if v else None for name, v in runs.items()}


def fmt(v):
    """A figure as the guide's tables print it (thin thousands spaces; – for none)."""
    return "–" if v is None else f"{v:,.0f}".replace(",", " ")


def bench_cli(doc, measure):
    """Parses the benchmarks' command line (``--baseline``, ``--rounds``, ``--seconds``). Asked
    for one figure (``--figure KIND SIZE METHOD SECONDS``, as :func:`figure_in` runs it), prints
    ``measure(kind, size, method, seconds)`` as JSON and exits; else returns the arguments and
    the builds to measure: (name, path) pairs, this build first."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("--baseline", metavar="DIR",
                    help="a folder with another build's shepherd package, measured side by side")
    ap.add_argument("--rounds", type=int, default=3, help="rounds per figure; the best is kept (3)")
    ap.add_argument("--seconds", type=float, default=2.0, help="seconds per measurement (2)")
    ap.add_argument("--figure", nargs=4, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.figure:
        kind, size, method, seconds = args.figure
        print(json.dumps(measure(kind, int(size), method, float(seconds))))
        sys.exit(0)
    builds = [("this build", None)] + ([("baseline", args.baseline)] if args.baseline else [])
    return args, builds

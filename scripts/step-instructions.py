#!/usr/bin/env python3
"""Instructions per environment step, counted by Valgrind's callgrind: the measure of a
change that timings on a shared or virtual machine cannot resolve (they drift by tens of per
cent within minutes; an instruction count repeats to a few parts in 10⁴).

For each build (this one, and with ``--baseline DIR`` another build's ``shepherd`` package)
and each case (a 64-env ShepherdingVectorEnv and one ShepherdingEnv, N = 10 and N = 50,
T = 0.05, the default method, the sampled-data Lyapunov policy acting), the acting loop is
run twice under callgrind in a fresh interpreter, ``--steps`` more steps the second time;
the difference, divided by the environment steps it adds, is what one environment step
costs: the whole loop, and its parts by the functions that do them (the native step, within
it the RHS calls and the answer's assembly, the policy's law call, and the rest: the
Python of the environment, the policy and the loop). Everything runs on one thread
(``threads=1``, numpy's BLAS on one thread too), and ``PYTHONHASHSEED=0``, so that both runs
do the same work.

Instructions are not time: a division or a square root costs many cycles, a cache miss
more; the counts say what a change removed, the timings (scripts/gym-bench.py) what it is
worth. Needs ``valgrind`` (Debian: ``apt-get install valgrind``); about ten minutes a build.

    python3 scripts/step-instructions.py
    python3 scripts/step-instructions.py --baseline /tmp/main   # a copy of another build
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

T = 0.05
CASES = (("vector", 10), ("vector", 50), ("one", 10), ("one", 50))
WARMUP = 20
ENVS = 64

#: The parts, each the inclusive count of the functions named (the largest where a name
#: appears for several of its inlined copies).
PARTS = {
    "native step": ["_shepherd::gym::PyEpisodes::__pymethod_step__",
                    "_shepherd::gym::PyEpisodes::__pymethod_step_one__"],
    "RHS": ["<shepherd::run::driver::Counted as shepherd::integrate::Rhs>::eval"],
    "answer": ["_shepherd::gym::report", "_shepherd::gym::PyEpisodes::reports"],
    "law call": ["_shepherd::gym::PyEpisodes::__pymethod_law__"],
}
#: One environment's step (`step_one`, where a build has it) builds its answer itself, after
#: the step's work (`advance`): the difference is answer too.
ONE, ADVANCE = "_shepherd::gym::PyEpisodes::__pymethod_step_one__", "_shepherd::gym::PyEpisodes::advance"
RHS_CALLS = "<shepherd::problem::ShepherdingRhs as shepherd::integrate::Rhs>::eval"


def child(kind, n, steps):
    """The acting loop measured: WARMUP + ``steps`` steps."""
    import shepherd.gym as sg
    from shepherd.gym import policies

    s = {"scenario.side": 30.0, "scenario.n_sheep": n}
    if kind == "vector":
        env = sg.ShepherdingVectorEnv(ENVS, set=s, control_period=T, threads=1)
    else:
        env = sg.ShepherdingEnv(set=s, control_period=T)
    obs, _ = env.reset(seed=0)
    act = policies.lyapunov(env)
    for _ in range(WARMUP + steps):
        obs, _, term, trunc, _ = env.step(act(obs))
        if kind == "one" and (term or trunc):
            obs, _ = env.reset()
    env.close()


def counted(path, kind, n, steps, out):
    """Runs the loop under callgrind; (total, {function: inclusive}, {function: calls})."""
    # numpy's BLAS threads spin between calls, an instruction count that varies run to run.
    env = dict(os.environ, PYTHONHASHSEED="0", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    if path:
        env["PYTHONPATH"] = os.pathsep.join([path, env.get("PYTHONPATH", "")])
    exe = os.path.realpath(sys.executable)
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", exe,
           os.path.abspath(__file__), "--child", kind, str(n), str(steps)]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"callgrind run failed ({' '.join(cmd)}):\n{r.stderr[-2000:]}")
    total = int(re.search(r"Collected : (\d+)", r.stderr).group(1))
    ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--auto=no",
                          "--threshold=100", out], capture_output=True, text=True).stdout
    incl = {}
    for line in ann.splitlines():
        m = re.match(r"\s*([\d,]+) \([^)]*\)\s+\S*?:(.*?)(?: \[.*\])?$", line)
        if m:
            name, cost = m.group(2).strip(), int(m.group(1).replace(",", ""))
            incl[name] = max(cost, incl.get(name, 0))
    # The RHS calls: callgrind's caller tree lists a function's callers ("< caller (Nx)")
    # just above its own line ("*  function").
    tree = subprocess.run(["callgrind_annotate", "--tree=caller", "--auto=no",
                           "--threshold=100", out], capture_output=True, text=True).stdout
    calls, pending = 0, 0
    for line in tree.splitlines():
        m = re.match(r"\s*[\d,]+ \([^)]*\)\s+<\s.*\(([\d,]+)x\)", line)
        if m:
            pending += int(m.group(1).replace(",", ""))
            continue
        if re.match(r"\s*[\d,]+ \([^)]*\)\s+\*\s", line) and f":{RHS_CALLS} [" in line:
            calls += pending
        pending = 0
    return total, incl, calls


def per_step(path, kind, n, steps, tmp):
    """Instructions per environment step, whole and by part, and RHS calls per step."""
    a = counted(path, kind, n, 0, os.path.join(tmp, "a.out"))
    b = counted(path, kind, n, steps, os.path.join(tmp, "b.out"))
    env_steps = steps * (ENVS if kind == "vector" else 1)
    out = {"whole": (b[0] - a[0]) / env_steps}
    for part, names in PARTS.items():
        out[part] = sum(b[1].get(f, 0) - a[1].get(f, 0) for f in names) / env_steps
    if b[1].get(ONE):
        out["answer"] += (b[1][ONE] - a[1].get(ONE, 0) - b[1][ADVANCE] + a[1].get(ADVANCE, 0)) / env_steps
    out["rest"] = out["whole"] - out["native step"] - out["law call"]
    out["RHS calls"] = (b[2] - a[2]) / env_steps
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", metavar="DIR",
                    help="a folder with another build's shepherd package, counted beside this one")
    ap.add_argument("--steps", type=int, default=200,
                    help="steps the second run adds (200; one env: 2000)")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        kind, n, steps = args.child
        child(kind, int(n), int(steps))
        return
    if args.steps < 1:
        ap.error("--steps must be at least 1")
    if args.baseline and not os.path.isfile(os.path.join(args.baseline, "shepherd", "__init__.py")):
        # Without the package there, the baseline would be this build counted twice.
        ap.error(f"--baseline {args.baseline}: no shepherd package in that folder")
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        raise SystemExit("valgrind (with callgrind_annotate) is needed: apt-get install valgrind")
    builds = [("this build", None)] + ([("baseline", args.baseline)] if args.baseline else [])
    from machine import cpu  # scripts/machine.py

    print(f"CPU: {cpu()}; T = {T}; instructions per environment step (callgrind, one thread; "
          f"{args.steps} steps, one env {10 * args.steps}, after {WARMUP})\n")
    print("| case | N | build | whole | native step | of it RHS | of it answer | law call | "
          "rest (Python) | RHS calls |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for kind, n in CASES:
            steps = args.steps if kind == "vector" else 10 * args.steps
            for name, path in builds:
                p = per_step(path, kind, n, steps, tmp)
                case = f"{ENVS}-env vector" if kind == "vector" else "one env"
                print(f"| {case} | {n} | {name} | {p['whole']:,.0f} | {p['native step']:,.0f} | "
                      f"{p['RHS']:,.0f} | {p['answer']:,.0f} | {p['law call']:,.0f} | "
                      f"{p['rest']:,.0f} | {p['RHS calls']:.2f} |".replace(",", " "), flush=True)


if __name__ == "__main__":
    main()

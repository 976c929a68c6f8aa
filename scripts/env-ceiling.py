#!/usr/bin/env python3
"""What bounds an environment step on this machine: the RHS calls an env step makes, times
what the pair loop of one RHS call costs alone, against the rate the environment reaches
(numbers for the performance guide; not a test).

For each case (the 64-env ShepherdingVectorEnv at N = 10 and N = 50 with the sampled-data
Lyapunov policy acting, and the 64-env ShepherdingParallelVectorEnv at N = 50, M = 2 with the
farthest-agent baseline acting; T = 0.05, the default method, side 30, as
scripts/gym-bench.py and scripts/multi-bench.py run them):

1. RHS calls per env step, counted over whole episodes of one environment of the same
   settings (each episode's summary: ``rhs_evals`` over its steps), seeds 0 … ``--episodes``−1;
2. the pair loop of one RHS call alone at that N (the criterion benchmark
   ``rhs/pairs_whole/N`` of ``cargo bench --bench rhs``: the dispatched kernel, one thread),
   its median, and the whole RHS beside it (``rhs/eval/N``, one shepherd);
3. the ceiling: cores / (calls × pair loop), the env-steps/s the machine would reach if
   everything but the pair loops were free (the RHS's O(N) terms, the integrator's vector
   arithmetic, the observations, Python), on every core. The pair loop is part of every RHS
   call at N sheep whatever the team, so no environment of these settings can go faster;
4. the environment's rate, best of ``--rounds`` runs of ``--seconds``, and its share of the
   ceiling.

A goal above the ceiling cannot be met by work outside the RHS; only a cheaper RHS call (the
pair loop: one square root and one division per pair, see the guide) or fewer of them (the
integrator) can move it.

    python3 scripts/env-ceiling.py [--episodes 2] [--rounds 3] [--seconds 2]
"""

import argparse
import os
import re
import subprocess
import sys
import time

from machine import cpu, fmt  # scripts/machine.py

T = 0.05
ENVS = 64
#: (name, N, M, policy)
CASES = (
    ("64-env vector, Lyapunov (sampled)", 10, 1, "lyapunov"),
    ("64-env vector, Lyapunov (sampled)", 50, 1, "lyapunov"),
    ("64-env multi-agent vector, farthest, M = 2", 50, 2, "farthest"),
)


def settings(n, m):
    s = {"scenario.side": 30.0, "scenario.n_sheep": n}
    if m > 1:
        s["scenario.n_shepherds"] = m
    return s


def calls_per_step(n, m, policy, episodes):
    """RHS calls per env step over whole episodes of one environment (seeds 0, 1, …)."""
    import shepherd.gym as sg
    from shepherd.gym import multi, policies

    calls = steps = 0
    for seed in range(episodes):
        if m == 1:
            env = sg.ShepherdingEnv(set=settings(n, m), control_period=T)
            env.reset(seed=seed)
            act = getattr(policies, policy)(env)
            k = 0
            while True:
                *_, term, trunc, info = env.step(act())
                k += 1
                if term or trunc:
                    break
            summary = info["summary"]
        else:
            env = multi.parallel_env(set=settings(n, m), control_period=T)
            env.reset(seed=seed)
            act = getattr(policies, policy)(env)
            k = 0
            while env.agents:
                *_, infos = env.step(act())
                k += 1
            summary = infos["shepherd_0"]["summary"]
        env.close()
        calls += summary["rhs_evals"]
        steps += k
    return calls / steps


def rhs_seconds(bench):
    """One RHS call's median time (s), from the criterion benchmark ``bench``."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    cmd = ["cargo", "bench", "--quiet", "--bench", "rhs", "--", f"^{bench}$",
           "--warm-up-time", "1", "--measurement-time", "3"]
    out = subprocess.run(cmd, cwd=root, capture_output=True, text=True)
    m = re.search(r"time:\s+\[\S+ \S+ (\S+) (\S+) \S+ \S+\]", out.stdout)
    if out.returncode != 0 or not m:
        sys.exit(f"env-ceiling: cargo bench {bench} gave no time:\n{out.stderr[-2000:]}")
    value, unit = float(m.group(1)), m.group(2)
    return value * {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}[unit]


def env_rate(n, m, policy, seconds):
    """Env-steps/s of the 64-env vector form, as the benchmarks time it."""
    import shepherd.gym as sg
    from shepherd.gym import multi, policies

    if m == 1:
        env = sg.ShepherdingVectorEnv(ENVS, set=settings(n, m), control_period=T)
    else:
        env = multi.ShepherdingParallelVectorEnv(ENVS, set=settings(n, m), control_period=T)
    env.reset(seed=0)
    act = getattr(policies, policy)(env)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        env.step(act())
        steps += 1
    rate = ENVS * steps / (time.perf_counter() - t0)
    env.close()
    return rate


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=2, help="episodes counted per case (default 2)")
    ap.add_argument("--rounds", type=int, default=3, help="timed runs per case, best kept (default 3)")
    ap.add_argument("--seconds", type=float, default=2.0, help="length of a timed run (default 2)")
    args = ap.parse_args()
    if args.episodes < 1 or args.rounds < 1 or not args.seconds > 0:
        print("env-ceiling: --episodes and --rounds must be at least 1, --seconds positive",
              file=sys.stderr)
        sys.exit(2)
    cores = os.cpu_count() or 1
    print(f"CPU: {cpu()}, {cores} cores; T = {T}, the default method, {ENVS} envs\n")
    print("| case | N | RHS calls per env step | one RHS call (M = 1) | its pair loop | per pair "
          "| ceiling (env-steps/s) | measured | share of the ceiling |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, n, m, policy in CASES:
        calls = calls_per_step(n, m, policy, args.episodes)
        whole, pairs = rhs_seconds(f"rhs/eval/{n}"), rhs_seconds(f"rhs/pairs_whole/{n}")
        ceiling = cores / (calls * pairs)
        rate = max(env_rate(n, m, policy, args.seconds) for _ in range(args.rounds))
        per_pair = pairs / (n * (n - 1) / 2)
        print(f"| {name} | {n} | {calls:.2f} | {whole * 1e6:.2f} µs | {pairs * 1e6:.2f} µs "
              f"| {per_pair * 1e9:.2f} ns | {fmt(ceiling)} | {fmt(rate)} "
              f"| {100 * rate / ceiling:.0f} % |", flush=True)


if __name__ == "__main__":
    main()

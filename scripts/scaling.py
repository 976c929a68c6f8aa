#!/usr/bin/env python3
"""How the cost of a run grows with the swarm size N (numbers for the README; not a test).

Runs Section V's experiment (experiments/section5.toml) with rkc over t ∈ [0, 10] for each N,
one run per N on one thread, and reports the whole run's wall time, its RHS calls, the time
per RHS call (wall / calls: the integrator's own work is O(N) per call, small beside the O(N²)
pair kernel from N ≈ 50) and per pair, with the fitted exponent of the RHS time in N. The
placement's side grows with N so that every swarm can be placed (side = max(17, ⌈0.5·√(N·π/0.8)⌉),
the size `shepherd run` suggests when a swarm does not fit).

    python3 scripts/scaling.py                    # N = 10 … 5 000 (about 3 minutes)
    python3 scripts/scaling.py --sizes 10,100,1000 --plot ""
"""

import argparse
import json
import math
import os
import pathlib
import subprocess
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "shepherd"


def run(n):
    side = max(17, math.ceil(0.5 * math.sqrt(n * math.pi / 0.8)))
    cmd = [str(BIN), "run", str(ROOT / "experiments" / "section5.toml"), "--sheep", str(n),
           "--set", f"scenario.side={side}.0", "--integrator", "rkc", "--t-max", "10",
           "--json", "--no-csv", "--no-rrd", "--no-mcap"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    s = json.loads(p.stdout)
    return {"n": n, "side": side, "wall": wall, "run_wall": s["wall_s"], "rhs": s["rhs_evals"],
            "steps": s["steps_accepted"], "stop": s["stop_reason"], "t_end": s["t_end"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,20,50,100,200,500,1000,2000,5000")
    ap.add_argument("--plot", default="docs/scaling.png")
    args = ap.parse_args()
    rows = []
    print(f"CPU: {os.cpu_count()} cores; one run per N, one thread\n")
    print("| N | side | whole run (s) | RHS calls | µs per RHS | ns per pair | stop |")
    print("|---|---|---|---|---|---|---|")
    for n in [int(x) for x in args.sizes.split(",")]:
        r = run(n)
        per = r["run_wall"] / r["rhs"]
        pairs = n * (n - 1) / 2
        r["per_rhs"] = per
        rows.append(r)
        print(f"| {n} | {r['side']} | {r['run_wall']:.3g} | {r['rhs']} | {per * 1e6:.3g} | "
              f"{per / pairs * 1e9:.3g} | {r['stop']} at t = {r['t_end']:.3g} |", flush=True)
    big = [r for r in rows if r["n"] >= 100]
    if len(big) >= 2:
        xs = [math.log(r["n"]) for r in big]
        ys = [math.log(r["per_rhs"]) for r in big]
        mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
        k = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
        print(f"\nRHS time ∝ N^{k:.2f} for N ≥ 100")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        ns = [r["n"] for r in rows]
        ax[0].loglog(ns, [r["per_rhs"] * 1e6 for r in rows], "o-", label="measured")
        ref = rows[-1]
        ax[0].loglog(ns, [ref["per_rhs"] * 1e6 * (n / ref["n"]) ** 2 for n in ns], "--",
                     color="grey", label="∝ N²")
        ax[0].set_xlabel("N")
        ax[0].set_ylabel("µs per RHS call")
        ax[0].legend()
        ax[1].loglog(ns, [r["run_wall"] for r in rows], "o-")
        ax[1].set_xlabel("N")
        ax[1].set_ylabel("whole run (s), rkc, t ∈ [0, 10]")
        fig.suptitle("Cost against swarm size (Section V, one thread)")
        fig.tight_layout()
        fig.savefig(ROOT / args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()

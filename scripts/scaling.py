#!/usr/bin/env python3
"""How the cost of a run grows with the swarm size N (numbers for the guide, docs/guide; not a test).

Runs Section V's experiment (experiments/section5.toml) with rkc over t ∈ [0, 10] for each N,
one run at a time, on one thread and on two (`shepherd run --threads`; the RHS is split from
N = 512 on, and the two runs must agree bit for bit, which this script checks on their
summaries), and reports the whole run's wall time, its RHS calls, the time per RHS call
(wall / calls: the integrator's own work is O(N) per call, small beside the O(N²) pair kernel
from N ≈ 50) and per pair, with the fitted exponents in N. The placement's side grows with N so
that every swarm can be placed (side = max(17, ⌈0.5·√(N·π/0.8)⌉), the size `shepherd run`
suggests when a swarm does not fit). Recordings are off: their cost is measured apart
(docs/guide/performance.md).

    python3 scripts/scaling.py                    # N = 10 … 10 000 (about 20 minutes on 2 cores)
    python3 scripts/scaling.py --sizes 10,100,1000 --threads 1 --plot ""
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


def run(n, threads):
    side = max(17, math.ceil(0.5 * math.sqrt(n * math.pi / 0.8)))
    cmd = [str(BIN), "run", str(ROOT / "experiments" / "section5.toml"), "--sheep", str(n),
           "--set", f"scenario.side={side}.0", "--integrator", "rkc", "--t-max", "10",
           "--threads", str(threads), "--json", "--no-csv", "--no-rrd", "--no-mcap"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    s = json.loads(p.stdout)
    run_wall = s.pop("wall_s")
    return {"n": n, "side": side, "wall": wall, "run_wall": run_wall, "rhs": s["rhs_evals"],
            "steps": s["steps_accepted"], "stop": s["stop_reason"], "t_end": s["t_end"],
            "summary": s}


def slope(rows, key, n_min=100):
    big = [r for r in rows if r["n"] >= n_min]
    if len(big) < 2:
        return float("nan")
    xs = [math.log(r["n"]) for r in big]
    ys = [math.log(r[key]) for r in big]
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,20,50,100,200,500,1000,2000,5000,10000")
    ap.add_argument("--threads", default="1,2", help="thread counts to time, e.g. 1,2")
    ap.add_argument("--plot", default="docs/scaling.png")
    ap.add_argument("--json", default="", help="also write the rows to this file")
    args = ap.parse_args()
    counts = [int(t) for t in args.threads.split(",")]
    rows = []
    print(f"CPU: {os.cpu_count()} cores; one run at a time\n")
    head = " | ".join(f"run, {t} thr (s)" for t in counts)
    print(f"| N | side | RHS calls | {head} | µs per RHS (1 thr) | ns per pair | speed-up | stop |")
    print("|---|---|---|" + "---|" * len(counts) + "---|---|---|---|")
    for n in [int(x) for x in args.sizes.split(",")]:
        by = {t: run(n, t) for t in counts}
        first = by[counts[0]]
        for t, r in by.items():
            if r["summary"] != first["summary"]:
                raise SystemExit(f"N = {n}: the run on {t} threads differs from {counts[0]}")
        row = {"n": n, "side": first["side"], "rhs": first["rhs"], "stop": first["stop"],
               "t_end": first["t_end"]}
        for t, r in by.items():
            row[f"wall{t}"] = r["run_wall"]
            row[f"per{t}"] = r["run_wall"] / r["rhs"]
        rows.append(row)
        pairs = n * (n - 1) / 2
        walls = " | ".join(f"{row[f'wall{t}']:.3g}" for t in counts)
        speed = row[f"wall{counts[0]}"] / row[f"wall{counts[-1]}"]
        per = row[f"per{counts[0]}"]
        print(f"| {n} | {row['side']} | {row['rhs']} | {walls} | {per * 1e6:.3g} | "
              f"{per / pairs * 1e9:.3g} | {speed:.2f}× | {row['stop']} at t = {row['t_end']:.3g} |",
              flush=True)
    for t in counts:
        print(f"\n{t} thread(s), N ≥ 100: RHS time ∝ N^{slope(rows, f'per{t}'):.2f}, "
              f"whole run ∝ N^{slope(rows, f'wall{t}'):.2f}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(rows, indent=1))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        ns = [r["n"] for r in rows]
        for t in counts:
            ax[0].loglog(ns, [r[f"per{t}"] * 1e6 for r in rows], "o-", label=f"{t} thread(s)")
            ax[1].loglog(ns, [r[f"wall{t}"] for r in rows], "o-", label=f"{t} thread(s)")
        ref = rows[-1]
        ax[0].loglog(ns, [ref[f"per{counts[0]}"] * 1e6 * (n / ref["n"]) ** 2 for n in ns], "--",
                     color="grey", label="∝ N²")
        ax[0].set_xlabel("N")
        ax[0].set_ylabel("µs per RHS call")
        ax[0].legend()
        ax[1].set_xlabel("N")
        ax[1].set_ylabel("whole run (s), rkc, t ∈ [0, 10]")
        ax[1].axhline(300, color="grey", lw=0.8, ls=":")
        ax[1].text(ns[0], 330, "5 min", color="grey", fontsize=8)
        ax[1].legend()
        fig.suptitle(f"Cost against swarm size (Section V, rkc, {os.cpu_count()} cores)")
        fig.tight_layout()
        fig.savefig(ROOT / args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()

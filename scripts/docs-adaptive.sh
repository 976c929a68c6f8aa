#!/usr/bin/env bash
# The adaptive studies in docs/ (docs/guide/studies.md, "Adaptive sweeps"): the Fig. 2
# campaign and the baseline's gain map, each fixed and with [sweep.adaptive] half_width = 0.1,
# side by side on this machine. Writes docs/fig2-adaptive-outcomes.csv and
# docs/baseline-gains-adaptive-outcomes.csv (and, with decide = 0.5 as well,
# docs/baseline-gains-decide-outcomes.csv) and prints the runs and wall time of each, and per
# size of Fig. 2 the verdicts: the adaptive paired test's, and on the fixed campaign's 100 seeds
# the fixed-n sign test's and the Wilson intervals'. About 8 minutes on 2 cores.
#   scripts/docs-adaptive.sh [path/to/shepherd]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/shepherd}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
grep -m1 'model name' /proc/cpuinfo || true
timed() {
  local out=$1; shift
  local t0=$(date +%s.%N)
  "$bin" sweep "$@" --out "$work/$out" -q >/dev/null
  echo "$out: $(wc -l <"$work/$out/runs.jsonl") runs, $(echo "$(date +%s.%N) - $t0" | bc | cut -c1-6) s"
}
timed fig2 experiments/fig2.toml
timed fig2-adaptive experiments/fig2.toml --set 'name="fig2-adaptive"' --set 'sweep.adaptive={half_width=0.1}'
timed gains experiments/baseline-gains.toml
timed gains-adaptive experiments/baseline-gains.toml --set 'name="baseline-gains-adaptive"' \
  --set 'sweep.adaptive={half_width=0.1}'
timed gains-decide experiments/baseline-gains.toml --set 'name="baseline-gains-decide"' \
  --set 'sweep.adaptive={half_width=0.1, decide=0.5}'
cp "$work/fig2-adaptive/outcomes.csv" docs/fig2-adaptive-outcomes.csv
cp "$work/gains-adaptive/outcomes.csv" docs/baseline-gains-adaptive-outcomes.csv
cp "$work/gains-decide/outcomes.csv" docs/baseline-gains-decide-outcomes.csv
python3 - "$work" <<'PY'
import csv, json, math, sys
from math import comb
work = sys.argv[1]
reached = {}
for line in open(f"{work}/fig2/runs.jsonl"):
    r = json.loads(line)
    reached[(r["n_sheep"], r["controller"], r["seed"])] = r["summary"]["stop_reason"] == "target_reached"
fixed = {(int(r["n_sheep"]), r["controller"]): r for r in csv.DictReader(open(f"{work}/fig2/outcomes.csv"))}
adaptive = {(int(r["n_sheep"]), r["controller"]): r for r in csv.DictReader(open(f"{work}/fig2-adaptive/outcomes.csv"))}
print("N | adaptive: seeds, verdict (e-value) | fixed 100 seeds: lyapunov alone : farthest alone, sign test p | Wilson intervals overlap?")
for n in sorted({k[0] for k in fixed}):
    seeds = [s for (m, c, s) in reached if m == n and c == "lyapunov"]
    won = sum(reached[(n, "lyapunov", s)] and not reached[(n, "farthest", s)] for s in seeds)
    lost = sum(reached[(n, "farthest", s)] and not reached[(n, "lyapunov", s)] for s in seeds)
    k, m = won + lost, min(won, lost)
    p = min(1.0, 2 * sum(comb(k, i) for i in range(m + 1)) / 2 ** k) if k else 1.0
    f, l = fixed[(n, "farthest")], fixed[(n, "lyapunov")]
    overlap = float(f["success_lo95"]) <= float(l["success_hi95"]) and float(l["success_lo95"]) <= float(f["success_hi95"])
    a = adaptive[(n, "farthest")]
    verdict = {"better": "farthest better", "worse": "lyapunov better", "undecided": "undecided"}[a["verdict"]]
    print(f"{n} | {a['runs']}, {verdict} (e = {float(a['e_value']):.3g}) | {won} : {lost}, p = {p:.2g} | {'overlap' if overlap else 'apart'}")
gf = list(csv.DictReader(open(f"{work}/gains/outcomes.csv")))
ga = {tuple(r[k] for k in ("controller.c1", "controller.c2", "controller.c3")): r for r in csv.DictReader(open(f"{work}/gains-adaptive/outcomes.csv"))}
inside = sum(float(ga[key]["success_lo"]) <= float(r["success_rate"]) <= float(ga[key]["success_hi"])
             for r in gf for key in [tuple(r[k] for k in ("controller.c1", "controller.c2", "controller.c3"))])
best_f = max(gf, key=lambda r: float(r["success_rate"]))
best_a = max(ga.values(), key=lambda r: float(r["success_rate"]))
stops = {}
for r in ga.values():
    stops[r["stopped"]] = stops.get(r["stopped"], 0) + 1
gd = {tuple(r[k] for k in ("controller.c1", "controller.c2", "controller.c3")): r for r in csv.DictReader(open(f"{work}/gains-decide/outcomes.csv"))}
fixed_rate = {tuple(r[k] for k in ("controller.c1", "controller.c2", "controller.c3")): float(r["success_rate"]) for r in gf}
above = [k for k, r in gd.items() if float(r["success_lo"]) > 0.5]
below = [k for k, r in gd.items() if float(r["success_hi"]) < 0.5]
contradict = [k for k in above if fixed_rate[k] < 0.5] + [k for k in below if fixed_rate[k] > 0.5]
print(f"gains, decide 0.5: {sum(int(r['runs']) for r in gd.values())} runs; above 0.5: {above}; below: {len(below)}; "
      f"undecided: {len(gd) - len(above) - len(below)}; against the fixed map's rates: {len(contradict)} contradictions")
print(f"gains: {inside} of {len(gf)} fixed rates inside the adaptive sequence; stopped {stops}; "
      f"best cell fixed {[best_f[k] for k in ('controller.c1','controller.c2','controller.c3')]} at {best_f['success_rate']}, "
      f"adaptive {[best_a[k] for k in ('controller.c1','controller.c2','controller.c3')]} at {float(best_a['success_rate']):.2f} over {best_a['runs']}")
PY

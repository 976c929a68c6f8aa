#!/usr/bin/env bash
# How loose may the Fig. 2 campaign's tolerance be? Runs the campaign at rtol = atol = 1e-8
# (the reference), 1e-6 (experiments/fig2.toml), 1e-5 and 1e-4, times each, and prints per
# tolerance the wall time, how many of the 1 000 outcomes (reached or not) differ from the
# reference, and how far the times to reach move. About 5 minutes on 2 cores.
#   scripts/fig2-tolerances.sh [path/to/shepherd]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-target/release/shepherd}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for tol in 1e-8 1e-6 1e-5 1e-4; do
  start=$(date +%s.%N)
  "$bin" sweep experiments/fig2.toml --set "integrator.rtol=$tol" --set "integrator.atol=$tol" \
    --out "$work/$tol" -q >/dev/null
  echo "$tol $(echo "$(date +%s.%N) - $start" | bc)" >>"$work/times"
done
python3 - "$work" <<'EOF'
import json, sys
work = sys.argv[1]
def outcomes(tol):
    runs = {}
    for line in open(f"{work}/{tol}/runs.jsonl"):
        r = json.loads(line)
        s = r["summary"]
        runs[(r["n_sheep"], r["controller"], r["seed"])] = (
            s["stop_reason"] == "target_reached", s["t_end"])
    return runs
times = dict(l.split() for l in open(f"{work}/times"))
ref = outcomes("1e-8")
print("| rtol = atol | wall (s) | outcomes unlike 1e-8 | median / max shift of the time to reach |")
print("|---|---|---|---|")
for tol in ["1e-8", "1e-6", "1e-5", "1e-4"]:
    runs = outcomes(tol)
    changed = sorted(k for k in ref if ref[k][0] != runs[k][0])
    shift = sorted(abs(runs[k][1] - ref[k][1]) for k in ref if ref[k][0] and runs[k][0])
    moved = f"{shift[len(shift) // 2]:.1e} / {shift[-1]:.1f}" if tol != "1e-8" else "–"
    named = " ".join(f"N{n}-{c}-s{s}" for n, c, s in changed)
    print(f"| {tol} | {float(times[tol]):.0f} | {len(changed)} {named} | {moved} |")
EOF

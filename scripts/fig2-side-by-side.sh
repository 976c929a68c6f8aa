#!/usr/bin/env bash
# The Fig. 2 campaign (experiments/fig2.toml, 1 000 runs) timed with two builds of shepherd on
# this machine, one after the other, and their outcomes (reached or not, per run) held against
# each other and against docs/fig2-outcomes.csv.
#   scripts/fig2-side-by-side.sh OLD [NEW]
# OLD and NEW are each a path to a built `shepherd` binary or a git revision. A revision is
# built (release) in a worktree with its own target folder, target/side-by-side, whose
# dependencies stay built for the next comparison (the first build takes as long as a fresh
# one, about 20 minutes on 2 cores). NEW defaults to target/release/shepherd. Each campaign
# takes 1 to 5 minutes, depending on the CPU (see docs/guide/performance.md); run nothing else
# meanwhile: the two timings share the machine, not the moment.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
[ $# -ge 1 ] || { echo "usage: scripts/fig2-side-by-side.sh OLD [NEW] (binaries or git revisions)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"; git -C "$root" worktree prune' EXIT

binary() {
  if [ -x "$1" ] && [ -f "$1" ]; then
    realpath "$1"
    return
  fi
  local rev
  rev=$(git rev-parse --verify --quiet "$1^{commit}") || { echo "neither a binary nor a revision: $1" >&2; exit 2; }
  git worktree add --detach -q "$work/tree-$rev" "$rev"
  CARGO_TARGET_DIR="$root/target/side-by-side" cargo build --release --bin shepherd \
    --manifest-path "$work/tree-$rev/Cargo.toml" -q >&2
  cp "$root/target/side-by-side/release/shepherd" "$work/shepherd-$rev"
  echo "$work/shepherd-$rev"
}

old=$(binary "$1")
new=$(binary "${2:-target/release/shepherd}")
for side in old new; do
  bin=${!side}
  start=$(date +%s.%N)
  "$bin" sweep experiments/fig2.toml --out "$work/$side" -q >/dev/null
  echo "$side $(echo "$(date +%s.%N) - $start" | bc)" >>"$work/times"
done
python3 - "$work" <<'EOF'
import csv, json, sys
work = sys.argv[1]
times = dict(l.split() for l in open(f"{work}/times"))
def outcomes(side):
    runs = {}
    for line in open(f"{work}/{side}/runs.jsonl"):
        r = json.loads(line)
        runs[(r["n_sheep"], r["controller"], r["seed"])] = r["summary"]["stop_reason"] == "target_reached"
    return runs
old, new = outcomes("old"), outcomes("new")
docs = {}
for row in csv.DictReader(open("docs/fig2-outcomes.csv")):
    missed = {int(s) for s in row["not_reached_seeds"].split()}
    for seed in range(1, int(row["runs"]) + 1):
        docs[(int(row["n_sheep"]), row["controller"], seed)] = seed not in missed
for side, runs in (("old", old), ("new", new)):
    differ = sum(runs[k] != docs[k] for k in docs)
    print(f"{side}: {float(times[side]):6.1f} s wall, {differ} of {len(docs)} outcomes differ from docs/fig2-outcomes.csv")
print(f"new / old: {float(times['new']) / float(times['old']):.3f}; "
      f"{sum(old[k] != new[k] for k in old)} outcomes differ between the two")
EOF

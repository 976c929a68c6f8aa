#!/usr/bin/env bash
# Regenerates the parameter studies in docs/ (docs/guide/studies.md, "Parameter studies"): the Fig. 2
# campaign, the K1 × ℓ_y map of the proposed law, the baseline's gain grid, and Fig. 2 again
# with each law at its best setting from those maps, teams (the team laws, their tuning of the
# sector law, two targets). About 10 minutes on 2 cores.
#   scripts/docs-studies.sh [path/to/shepherd]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/shepherd}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() { local out=$1; shift; "$bin" sweep "$@" --out "$work/$out" -q >/dev/null; }

run fig2 experiments/fig2.toml
cp "$work/fig2/fig2.png" docs/fig2.png
cp "$work/fig2/outcomes.csv" docs/fig2-outcomes.csv

run map experiments/k1-ly-map.toml --record-failures 1
for f in success final boxes; do cp "$work/map/k1-ly-map-$f.png" "docs/k1-ly-map-$f.png"; done
cp "$work/map/outcomes.csv" docs/k1-ly-map-outcomes.csv

run gains experiments/baseline-gains.toml
cp "$work/gains/baseline-gains-success.png" docs/baseline-gains-success.png
cp "$work/gains/outcomes.csv" docs/baseline-gains-outcomes.csv

# Fig. 2 with the best cell of each map: the baseline at (C1, C2, C3) = (8, 2, 4), the
# proposed law at K1 = 3.
run tuned-baseline experiments/fig2.toml --set controller.c1=8.0 --set controller.c2=2.0 \
  --set controller.c3=4.0 --set 'sweep.controllers=["farthest"]'
run tuned-proposed experiments/fig2.toml --set model.K1=3.0 --set 'sweep.controllers=["lyapunov"]'
{
  head -1 "$work/tuned-baseline/outcomes.csv"
  tail -n +2 "$work/tuned-baseline/outcomes.csv"
  tail -n +2 "$work/tuned-proposed/outcomes.csv"
} >docs/fig2-tuned-outcomes.csv
# Teams on one target (the team laws; the tuning of the sector law), and on two.
run teams experiments/teams.toml
cp "$work/teams/teams-success.png" docs/teams-success.png
cp "$work/teams/teams-boxes.png" docs/teams-boxes.png
cp "$work/teams/outcomes.csv" docs/teams-outcomes.csv
python3 scripts/teams-figure.py docs/teams-outcomes.csv docs/teams-laws.png >/dev/null
run sectors-gains experiments/sectors-gains.toml
cp "$work/sectors-gains/outcomes.csv" docs/sectors-gains-outcomes.csv
run two experiments/teams-two-targets.toml
cp "$work/two/outcomes.csv" docs/teams-two-targets-outcomes.csv
run lyapunov-team experiments/teams-lyapunov.toml
cp "$work/lyapunov-team/outcomes.csv" docs/teams-lyapunov-outcomes.csv
echo "wrote docs/fig2*.{png,csv}, docs/k1-ly-map-*, docs/baseline-gains-*, docs/teams-*"

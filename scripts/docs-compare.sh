#!/usr/bin/env bash
# Regenerates the integrator comparisons in docs/compare-n{10,50,200}/ (docs/guide/studies.md, "Choosing an
# integrator"). About 5 minutes on 2 cores with a release build.
#   scripts/docs-compare.sh [path/to/shepherd]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/shepherd}
common=(--no-rrd -q)
mkdir -p docs/compare-n10 docs/compare-n50 docs/compare-n200

# Fig. 1a (N = 10) to the stop radius or t = 200, five placements (seed 1, the paper's, reaches
# the goal at t ≈ 47; the other four stall), both shepherd dynamics: raw runs that chatter are
# stopped by the 5 s wall limit and show as failures.
"$bin" compare experiments/fig1a.toml --dynamics raw,ideal_sliding --seeds 1..5 \
  --max-wall 5 --out docs/compare-n10 "${common[@]}" | tee docs/compare-n10/table.txt.partial
mv docs/compare-n10/table.txt.partial docs/compare-n10/table.txt

# Section V at N = 50 and N = 200, the first 10 s (the swarm contracts, the stiffness grows),
# five placements, ideal sliding; euler is left out (unstable at dt = 1e-3 for N = 200).
for n in 50 200; do
  "$bin" compare experiments/section5.toml --sheep "$n" --t-max 10 --seeds 1..5 \
    --integrators rk4,dopri5,dop853,bdf,rkc --dts 1e-3,5e-4,2.5e-4 \
    --out "docs/compare-n$n" "${common[@]}" | tee "docs/compare-n$n/table.txt.partial"
  mv "docs/compare-n$n/table.txt.partial" "docs/compare-n$n/table.txt"
done

#!/usr/bin/env bash
# The measurements behind `integrator.method = "auto"` (docs/guide/numerics.md, "Choosing the
# method"): `shepherd compare` of dopri5, bdf and rkc at rtol 1e-4, 1e-6, 1e-8 on three
# placements, t_max = 20, for both laws (the proposed one with ideal sliding, the baseline
# raw), over N = 5 … 200 at the paper's m_a = 10 and over m_a = 0.1, 1 at N = 10 and 50 (the
# stiffness m_a·N from 0.5 to 2000). Then scripts/auto-table.py reduces the folders to
# docs/auto-method.csv.
#
#   scripts/auto-table.sh target/release/shepherd /tmp/auto   # ~10 minutes on 2 cores
set -euo pipefail
bin=$(realpath "$1")
out=$2
mkdir -p "$out"
here=$(cd "$(dirname "$0")/.." && pwd)
cmp() {
  local name=$1
  shift
  [ -f "$out/$name/results.csv" ] && return 0
  "$bin" compare --integrators dopri5,bdf,rkc --tol 1e-4,1e-6,1e-8 --seeds 1..3 --t-max 20 \
    --no-rrd -q --out "$out/$name" "$@" >/dev/null
  echo "$name done" >&2
}
for law in lyapunov farthest; do
  for n in 5 10 20 50 100 200; do
    cmp "$law-n$n-ma10" --sheep "$n" --controller "$law"
  done
  for n in 10 50; do
    for ma in 0.1 1; do
      cmp "$law-n$n-ma$ma" --sheep "$n" --controller "$law" --set "model.m_a=$ma"
    done
  done
done
python3 "$here/scripts/auto-table.py" "$out" "$here/docs/auto-method.csv"

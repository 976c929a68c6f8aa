#!/usr/bin/env bash
# The outputs of one-shepherd runs, for comparing two builds byte for byte: every preset as it
# is, and every preset with every method over its first 20 time units. Writes into OUT, per
# run, the JSON summary without its wall time (<name>.json) and the run's CSV, .rrd and .mcap.
#
#   scripts/one-shepherd-bytes.sh /tmp/shepherd-old /tmp/old
#   scripts/one-shepherd-bytes.sh target/release/shepherd /tmp/new
#   diff -r /tmp/old /tmp/new && echo identical      # the same build, or one that adds nothing
#   python3 scripts/compare-recordings.py /tmp/old /tmp/new   # two builds: every value
#
# Two builds differ in their provenance (git revision, dirty tree) by definition, and a build
# may add a summary key or an MCAP record; compare-recordings.py leaves those out and compares
# every other value (the CSVs byte for byte).
#
# Both builds must run on the same machine (the pair kernel is chosen per CPU).
set -euo pipefail
bin=$(realpath "$1")
out=$2
here=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
out=$(realpath "$out")
run() {
  local name=$1
  shift
  # Written from inside OUT: the recordings hold the experiment, its output.dir among it.
  (cd "$out" && "$bin" run "$@" --set "name=\"$name\"" --set 'output.dir="."' --force --json 2>/dev/null) |
    python3 -c 'import json,sys; d=json.load(sys.stdin); d.pop("wall_s"); print(json.dumps(d, sort_keys=True))' \
      >"$out/$name.json" || echo "$name: exit ${PIPESTATUS[0]}" >>"$out/exits.txt"
}
for f in "$here"/experiments/fig1?.toml "$here"/experiments/section5.toml; do
  p=$(basename "$f" .toml)
  run "$p" "$f"
  for m in euler rk4 dopri5 dop853 bdf rkc; do
    run "$p-$m" "$f" --integrator "$m" --t-max 20
  done
done
# The sweep presets' base experiments, and a sampled-data run.
for f in "$here"/experiments/{fig2,k1-ly-map,baseline-gains,sampling}.toml; do
  p=$(basename "$f" .toml)
  run "$p-base" "$f" --t-max 30
done
run sampled "$here/experiments/fig1a.toml" --set controller.law=\"lyapunov_sampled\" --set controller.sample_period=0.05 --t-max 30
run farthest "$here/experiments/fig1a.toml" --controller farthest --t-max 30
ls "$out" | wc -l

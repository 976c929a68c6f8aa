#!/usr/bin/env python3
"""Checks a K1 threshold study (reached) against the K1 × ℓ_y success map on the same
placements: the outcome the study implies at each of the map's K1 values (from its verdict at
LO and the flips it found) against the map's per-seed outcome at ℓ_y = 0.5.

    shepherd threshold experiments/k1-ly-map.toml --sizes 50 --key model.K1 --range 1.25,4 \\
        --until reached --seeds 1..20 --scan 12 --tol 0.01 --out docs/thresholds/k1-reached
    python3 scripts/threshold-vs-map.py docs/thresholds/k1-reached docs/k1-ly-map-outcomes.csv
"""

import csv
import json
import sys


def implied(rec, lo, v):
    """The outcome the record implies at v: True/False, or None inside a flip's bracket."""
    holds = rec["verdict"] == "below-range"
    for f in rec["flips"]:
        if v < f["a"]:
            break
        if v <= f["b"]:
            return None
        holds = f["rising"]
    return holds


def main():
    study, outcomes = sys.argv[1], sys.argv[2]
    recs = [json.loads(l) for l in open(f"{study}/thresholds.jsonl")]
    lo = json.load(open(f"{study}/threshold.json"))["range"][0]
    hi = json.load(open(f"{study}/threshold.json"))["range"][1]
    agree = disagree = unknown = 0
    for row in csv.DictReader(open(outcomes)):
        if float(row["model.l_y"]) != 0.5:
            continue
        k1 = float(row["model.K1"])
        if not lo <= k1 <= hi:
            continue
        missed = {int(s) for s in row["not_reached_seeds"].split()}
        for r in recs:
            got = implied(r, lo, k1)
            want = r["seed"] not in missed
            if got is None:
                unknown += 1
            elif got == want:
                agree += 1
            else:
                disagree += 1
                print(f"seed {r['seed']}, K1 = {k1}: study implies {got}, map says {want}")
    print(f"{agree} agree, {disagree} disagree, {unknown} inside a bracket")
    return 1 if disagree else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Reduces the comparisons of scripts/auto-table.sh to the table behind
`integrator.method = "auto"` (docs/auto-method.csv; docs/guide/numerics.md).

For each case (law, N, m_a, tolerance) it lists every method's error (max norm over the output
grid against the reference, median of the placements) and its wall time (fastest of the
repeats, median of the placements), and picks the fastest method whose error is within 10× of
the most accurate method's at that tolerance: what a numerical analyst would run for a
requested tolerance, not trading an order of magnitude of accuracy for speed.

    python3 scripts/auto-table.py /tmp/auto docs/auto-method.csv
"""

import csv
import os
import re
import sys

METHODS = ("dopri5", "bdf", "rkc")
WITHIN = 10.0


def cases(folder):
    for name in sorted(os.listdir(folder)):
        m = re.fullmatch(r"(\w+)-n(\d+)-ma([\d.]+)", name)
        path = os.path.join(folder, name, "results.csv")
        if not m or not os.path.exists(path):
            continue
        law, n, ma = m.group(1), int(m.group(2)), float(m.group(3))
        rows = list(csv.DictReader(open(path)))
        for tol in sorted({r["setting"] for r in rows}, key=float, reverse=True):
            cells = {r["method"]: r for r in rows if r["setting"] == tol and r["method"] in METHODS}
            yield law, n, ma, tol, cells


def pick(cells):
    ok = {m: c for m, c in cells.items() if int(c["failures"]) == 0 and c["state_error_max"]}
    if not ok:
        return "", ""
    best = min(float(c["state_error_max"]) for c in ok.values())
    fine = {m: c for m, c in ok.items() if float(c["state_error_max"]) <= WITHIN * best}
    m = min(fine, key=lambda m: float(fine[m]["wall_s_min"]))
    others = [float(c["wall_s_min"]) for k, c in ok.items() if k != m]
    return m, min(others) / float(fine[m]["wall_s_min"]) if others else ""


def main():
    folder, out = sys.argv[1], sys.argv[2]
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        head = ["law", "n_sheep", "m_a", "m_a_N", "rtol"]
        for m in METHODS:
            head += [f"{m}_error", f"{m}_wall_s"]
        w.writerow(head + ["fastest_within_10x", "speedup_over_next"])
        for law, n, ma, tol, cells in sorted(cases(folder), key=lambda c: (c[0], c[2], c[1], -float(c[3]))):
            row = [law, n, f"{ma:g}", f"{ma * n:g}", tol]
            for m in METHODS:
                c = cells.get(m)
                row += [c["state_error_max"], c["wall_s_min"]] if c else ["", ""]
            p, s = pick(cells)
            w.writerow(row + [p, f"{s:.2f}" if s != "" else ""])
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

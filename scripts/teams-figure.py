#!/usr/bin/env python3
"""The teams study by law: success rate and median time to goal against the number of shepherds,
one panel pair, a line per law and a marker per swarm size (docs/teams-laws.png).

    python3 scripts/teams-figure.py [docs/teams-outcomes.csv] [docs/teams-laws.png]

Reads the outcomes a `shepherd sweep experiments/teams.toml` wrote; the bands are each cell's
95 % confidence sequence for its rate (the adaptive sweep's own, valid at the look it stopped at).
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import pandas as pd  # noqa: E402

src = sys.argv[1] if len(sys.argv) > 1 else "docs/teams-outcomes.csv"
dst = sys.argv[2] if len(sys.argv) > 2 else "docs/teams-laws.png"
d = pd.read_csv(src)
laws = {  # name: (legend, colour, line style); the arc dashed, so the sectors' line at 1 shows
    "arc": ("arc formation", "tab:blue", "--"),
    "farthest_sectors": ("baseline, a sector each", "tab:green", "-"),
    "lyapunov_arc": ("eq. (uy) + arc shepherds", "tab:purple", "-"),
    "farthest": ("copies of the baseline", "tab:red", "-"),
}
marks = {20: "o", 50: "s", 100: "^"}
fig, (ax_r, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2))
for law, (label, colour, style) in laws.items():
    x = d[d.controller == law]
    for n, mark in marks.items():
        c = x[x.n_sheep == n].sort_values("scenario.n_shepherds")
        m = c["scenario.n_shepherds"] + {20: -0.12, 50: 0.0, 100: 0.12}[n]
        first = n == 20
        ax_r.plot(m, c.success_rate, mark + style, color=colour, lw=1.2, ms=4,
                  label=label if first else None, alpha=0.9)
        ax_r.vlines(m, c.success_lo, c.success_hi, color=colour, lw=0.6, alpha=0.5)
        ax_t.plot(m, c.time_to_reach_median, mark + style, color=colour, lw=1.2, ms=4,
                  label=label if first else None, alpha=0.9)
for n, mark in marks.items():
    ax_t.plot([], [], mark, color="grey", label=f"N = {n}")
ax_r.set(xlabel="shepherds M", ylabel="success rate (|x_T| < 0.1 by t = 200)", ylim=(-0.03, 1.05),
         title="success rate (bars: 95 % confidence sequence)")
ax_t.set(xlabel="shepherds M", ylabel="median time to reach (s, reached runs)",
         title="time to goal", yscale="log")
ax_t.set_yticks([5, 10, 20, 40])
ax_t.set_yticklabels(["5", "10", "20", "40"])
ax_t.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
for ax in (ax_r, ax_t):
    ax.set_xticks(range(1, 7))
    ax.grid(alpha=0.3)
# One legend, where the time panel has no data (above the slowest team of two or more).
ax_t.legend(loc="upper right", fontsize=8, ncol=2, framealpha=0.9)
fig.suptitle("experiments/teams.toml: M = 1…6 shepherds on one target, N = 20, 50, 100 (adaptive)",
             fontsize=10)
fig.tight_layout()
fig.savefig(dst, dpi=110)
print(f"wrote {dst}")

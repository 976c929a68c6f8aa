"""Independent check of a shepherd run's recordings with the formats' reference readers.

usage: check_recordings.py RUN.rrd RUN.mcap SUMMARY.json

Reads /metrics/V from the .rrd with rerun-sdk's RrdReader and /metrics from the MCAP with the
mcap package, and checks both against the run's `--json` summary: as many samples as the
summary says, the same V series in both files, V at t = 0 and at the end equal to
V_initial and V_final, and the run's minimum pair distance no larger than every sample's.
Prints "ok" and exits 0, or names the first mismatch and exits 1.
"""

import json
import sys

import pyarrow as pa
import rerun.experimental as rrx
from mcap.reader import make_reader


def fail(msg):
    print(f"mismatch: {msg}")
    sys.exit(1)


def rrd_series(path, entity):
    chunks = rrx.RrdReader(path).stream().filter(content=entity).to_chunks()
    out = []
    for chunk in chunks:
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        t_col = next(n for n in names if n == "sim_time" or n.endswith(":sim_time") or n.endswith("sim_time"))
        v_col = next(n for n in names if n.endswith("Scalars:scalars") or n.endswith(":scalars"))
        times = batch.column(names.index(t_col)).cast(pa.int64()).to_pylist()
        values = batch.column(names.index(v_col)).to_pylist()
        out += [(t, v[0]) for t, v in zip(times, values)]
    return sorted(out)


def mcap_metrics(path):
    out = []
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(topics=["/metrics"]):
            m = json.loads(message.data)
            out.append((message.log_time, m))
    return out


def main():
    rrd, mcap_path, summary_path = sys.argv[1:4]
    summary = json.load(open(summary_path))
    n = summary["samples"]
    v_rrd = rrd_series(rrd, "/metrics/V")
    d_rrd = rrd_series(rrd, "/metrics/min_pair_distance")
    metrics = mcap_metrics(mcap_path)
    if len(v_rrd) != n:
        fail(f".rrd has {len(v_rrd)} V samples, the summary {n}")
    if len(metrics) != n:
        fail(f".mcap has {len(metrics)} /metrics messages, the summary {n}")
    v_mcap = sorted((t, m["V"]) for t, m in metrics)
    if v_rrd != v_mcap:
        first = next(i for i, (a, b) in enumerate(zip(v_rrd, v_mcap)) if a != b)
        fail(f"V differs between .rrd and .mcap at sample {first}: {v_rrd[first]} vs {v_mcap[first]}")
    if v_rrd[0][1] != summary["V_initial"]:
        fail(f"V(0) = {v_rrd[0][1]}, summary V_initial = {summary['V_initial']}")
    if v_rrd[-1][1] != summary["V_final"]:
        fail(f"last V = {v_rrd[-1][1]}, summary V_final = {summary['V_final']}")
    if abs(v_rrd[-1][0] - round(summary["t_end"] * 1e9)) > 1:
        fail(f"last sample at {v_rrd[-1][0]} ns, summary t_end = {summary['t_end']}")
    if min(d for _, d in d_rrd) < summary["min_pair_distance"]:
        fail("a sample's pair distance is below the summary's minimum")
    print(f"ok: {n} samples, V {v_rrd[0][1]:.6g} -> {v_rrd[-1][1]:.6g} in both files")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Compares the recordings of two builds, run by run: every .rrd's entities and their data
(read with rerun-sdk's RrdReader) and every .mcap's messages and metadata (read with the mcap
package), leaving out only the experiment's text that each holds (a build that adds keys to
the experiment format writes them into it).

    scripts/one-shepherd-bytes.sh /tmp/shepherd-old /tmp/old
    scripts/one-shepherd-bytes.sh target/release/shepherd /tmp/new
    python3 scripts/compare-recordings.py /tmp/old /tmp/new

Prints each run whose recordings differ otherwise, and exits 1 if any does.
"""

import os
import sys

import pyarrow as pa  # noqa: F401  (the column types)
import rerun.experimental as rrx
from mcap.reader import make_reader

EXPERIMENT_TEXT = ("experiment", "experiment_toml")


def rrd_content(path):
    """(entity, static, columns) of every chunk, the experiment's text left out."""
    out = []
    for chunk in rrx.RrdReader(path).stream().to_chunks():
        batch = chunk.to_record_batch()
        entity = str(getattr(chunk, "entity_path", ""))
        if entity == "/experiment":
            continue
        columns = {}
        for name, column in zip(batch.schema.names, batch.columns):
            # Row ids and chunk ids are fresh per recording; the experiment's text may move.
            if "RowId" in name or "row_id" in name.lower() or any(k in name.lower() for k in EXPERIMENT_TEXT):
                continue
            if str(column.type).startswith(("duration", "timestamp")):
                column = column.cast("int64")
            columns[name] = column.to_pylist()
        out.append((entity, chunk.is_static, sorted(columns.items())))
    return sorted(out, key=repr)


def mcap_content(path):
    with open(path, "rb") as f:
        messages = [
            (c.topic, m.log_time, m.publish_time, m.data)
            for _, c, m in make_reader(f).iter_messages()
            if c.topic != "/config"
        ]
    with open(path, "rb") as f:
        meta = sorted(
            (m.name, sorted((k, v) for k, v in m.metadata.items() if k not in EXPERIMENT_TEXT))
            for m in make_reader(f).iter_metadata()
        )
    return messages, meta


def main():
    old, new = sys.argv[1:3]
    differ = []
    names = sorted(n for n in os.listdir(old) if n.endswith((".rrd", ".mcap")))
    for name in names:
        a, b = os.path.join(old, name), os.path.join(new, name)
        if not os.path.exists(b):
            differ.append(f"{name}: missing from {new}")
            continue
        read = rrd_content if name.endswith(".rrd") else mcap_content
        if read(a) != read(b):
            differ.append(name)
    for d in differ:
        print(f"differs: {d}")
    print(f"{len(names) - len(differ)} of {len(names)} recordings the same but for the experiment's text")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Compares the recordings of two builds, run by run: every .rrd's entities and their data
(read with rerun-sdk's RrdReader) and every .mcap's messages and metadata (read with the mcap
package), leaving out only the experiment's text that each holds (a build that adds keys to
the experiment format writes them into it), the build's own identity (its git revision and
whether its tree was dirty: two builds differ there by definition), and what only the newer
build keeps: a summary key the old one's summary lacks (the `/summary` document), a metadata
record it did not write (the MCAP's `shepherd.summary`). A run whose values differ anywhere
else differs.

    scripts/one-shepherd-bytes.sh /tmp/shepherd-old /tmp/old
    scripts/one-shepherd-bytes.sh target/release/shepherd /tmp/new
    python3 scripts/compare-recordings.py /tmp/old /tmp/new

The runs' JSON summaries and CSVs are compared too: the CSVs byte for byte, the summaries less
the build's provenance and any key the old build's lacks. Prints each run whose files differ
otherwise, and exits 1 if any does.
"""

import json
import os
import sys

import pyarrow as pa  # noqa: F401  (the column types)
import rerun.experimental as rrx
from mcap.reader import make_reader

EXPERIMENT_TEXT = ("experiment", "experiment_toml")
BUILD = ("git_revision", "git_dirty")


def without_build(text):
    """A properties document (`key = "value"` lines) less the build's identity."""
    return "\n".join(l for l in text.split("\n") if l.split(" = ")[0] not in BUILD)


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
            if any(k in name for k in BUILD):
                continue
            if str(column.type).startswith(("duration", "timestamp")):
                column = column.cast("int64")
            values = column.to_pylist()
            if entity == "/properties" and name.endswith(":text"):
                values = [[without_build(t) for t in v] if isinstance(v, list) else v for v in values]
            if entity == "/summary" and name.endswith(":text"):
                values = [[json.loads(t) for t in v] if isinstance(v, list) else v for v in values]
            columns[name] = values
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
        meta = {
            m.name: sorted((k, v) for k, v in m.metadata.items()
                           if k not in EXPERIMENT_TEXT and k not in BUILD)
            for m in make_reader(f).iter_metadata()
        }
    return messages, meta


def same_summaries(a, b):
    """Whether the old build's /summary JSON (a) is the new one's (b) but for keys b adds."""
    return all(k in b and b[k] == v for k, v in a.items())


def same(name, old, new):
    """Whether two runs' recordings hold the same, but for what only the newer build keeps."""
    a, b = old, new
    if name.endswith(".mcap"):
        (ma, da), (mb, db) = a, b
        return ma == mb and all(db.get(k) == v for k, v in da.items())
    if len(a) != len(b):
        return False
    for (ea, sa, ca), (eb, sb, cb) in zip(a, b):
        if (ea, sa) != (eb, sb):
            return False
        if ea == "/summary":
            ta, tb = dict(ca), dict(cb)
            if ta.keys() != tb.keys():
                return False
            for k in ta:
                for ra, rb in zip(ta[k], tb[k]):
                    if isinstance(ra, list) and isinstance(rb, list):
                        if not all(same_summaries(x, y) if isinstance(x, dict) else x == y
                                   for x, y in zip(ra, rb)):
                            return False
                    elif ra != rb:
                        return False
        elif ca != cb:
            return False
    return True


def summaries_and_tables(old, new):
    """The runs' JSON summaries (less the build's provenance; a key only the new build writes
    is left out) and their CSVs (byte for byte): the names that differ, and how many there were."""
    differ, count = [], 0
    for name in sorted(os.listdir(old)):
        a, b = os.path.join(old, name), os.path.join(new, name)
        if not name.endswith((".json", ".csv")):
            continue
        count += 1
        if not os.path.exists(b):
            differ.append(f"{name}: missing from {new}")
        elif name.endswith(".csv"):
            if open(a, "rb").read() != open(b, "rb").read():
                differ.append(name)
        else:
            x, y = json.load(open(a)), json.load(open(b))
            for d in (x, y):
                d.pop("provenance", None)
            if not same_summaries(x, y):
                differ.append(name)
    return differ, count


def main():
    old, new = sys.argv[1:3]
    differ, count = summaries_and_tables(old, new)
    for d in differ:
        print(f"differs: {d}")
    print(f"{count - len(differ)} of {count} summaries and CSVs the same (summaries less the "
          "build's provenance and the keys only the newer build writes; CSVs byte for byte)")
    tables_differ = bool(differ)
    differ = []
    names = sorted(n for n in os.listdir(old) if n.endswith((".rrd", ".mcap")))
    for name in names:
        a, b = os.path.join(old, name), os.path.join(new, name)
        if not os.path.exists(b):
            differ.append(f"{name}: missing from {new}")
            continue
        read = rrd_content if name.endswith(".rrd") else mcap_content
        if not same(name, read(a), read(b)):
            differ.append(name)
    for d in differ:
        print(f"differs: {d}")
    print(f"{len(names) - len(differ)} of {len(names)} recordings the same but for the experiment's "
          "text, the build's identity and what only the newer build keeps")
    sys.exit(1 if differ or tables_differ else 0)


if __name__ == "__main__":
    main()

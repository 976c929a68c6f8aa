"""Validates the /scene and /events messages of a shepherd MCAP file against Foxglove's
published JSON schemas (vendored in tests/foxglove/), and checks the Metadata record.

usage: check_foxglove.py RUN.mcap SCHEMA_DIR

Prints "ok: N messages valid" and exits 0, or names the first invalid message and exits 1.
"""

import json
import sys

import jsonschema
from mcap.reader import make_reader


def main():
    path, schema_dir = sys.argv[1:3]
    schemas = {
        "/scene": json.load(open(f"{schema_dir}/SceneUpdate.json")),
        "/events": json.load(open(f"{schema_dir}/Log.json")),
    }
    validators = {t: jsonschema.Draft7Validator(s) for t, s in schemas.items()}
    counts = {t: 0 for t in schemas}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages(topics=list(schemas)):
            data = json.loads(message.data)
            errors = sorted(validators[channel.topic].iter_errors(data), key=str)
            if errors:
                print(f"invalid {channel.topic} message at {message.log_time}: {errors[0].message}")
                sys.exit(1)
            counts[channel.topic] += 1
        f.seek(0)
        metadata = [m for m in make_reader(f).iter_metadata() if m.name == "shepherd"]
    if not metadata or "experiment_toml" not in metadata[0].metadata:
        print("no shepherd Metadata record with the experiment")
        sys.exit(1)
    if min(counts.values()) == 0:
        print(f"missing messages: {counts}")
        sys.exit(1)
    print(f"ok: {sum(counts.values())} messages valid ({counts})")


main()

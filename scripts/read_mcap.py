"""Reads an MCAP file with the `mcap` Python package (an independent reader) and prints, as JSON, the number of
messages per topic and the schema name of each topic. Used by the recording tests; handy by hand too:

    .venv/bin/python scripts/read_mcap.py runs/RUN/episodes/SI-000.mcap
"""

import json
import sys

from mcap.reader import make_reader


def main(path: str) -> None:
    counts: dict[str, int] = {}
    schemas: dict[str, str] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, _message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name if schema else ""
    print(json.dumps({"counts": counts, "schemas": schemas}, sort_keys=True))


if __name__ == "__main__":
    main(sys.argv[1])

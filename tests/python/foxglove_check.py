"""Checks every Foxglove message of an MCAP file against Foxglove's own message
definitions (PyPI foxglove-schemas-protobuf): each JSON message of a channel whose schema is
named foxglove.X is parsed into Foxglove's protobuf X with protobuf's JSON parser, which
refuses unknown fields and values of the wrong type. Foxglove's JSON times ({"sec", "nsec"})
are turned into protobuf's RFC 3339 form first, and a LaserScan's null ranges (no return;
JSON has no NaN) into NaN. Prints, as JSON, the messages checked per schema; exits non-zero
at the first message that does not parse, naming its topic and the reason.

    python3 foxglove_check.py FILE.mcap
"""

import datetime
import importlib
import json
import sys

from google.protobuf import json_format
from mcap.reader import make_reader


def rfc3339(t):
    """A foxglove.Time object as protobuf's JSON Timestamp string."""
    when = datetime.datetime.fromtimestamp(t["sec"], tz=datetime.timezone.utc)
    return when.strftime("%Y-%m-%dT%H:%M:%S") + f".{t['nsec']:09d}Z"


def protobuf_json(value):
    """The message with its times in protobuf's form and nulls in number lists as NaN."""
    if isinstance(value, dict):
        if set(value) == {"sec", "nsec"}:
            return rfc3339(value)
        return {k: protobuf_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return ["NaN" if v is None else protobuf_json(v) for v in value]
    return value


def message_class(schema_name):
    name = schema_name.removeprefix("foxglove.")
    module = importlib.import_module(f"foxglove_schemas_protobuf.{name}_pb2")
    return getattr(module, name)


def main():
    counts = {}
    with open(sys.argv[1], "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if schema is None or not schema.name.startswith("foxglove."):
                continue
            cls = message_class(schema.name)
            try:
                json_format.ParseDict(protobuf_json(json.loads(message.data)), cls())
            except (json_format.ParseError, ValueError) as e:
                sys.exit(f"{channel.topic}: not a {schema.name}: {e}")
            counts[schema.name] = counts.get(schema.name, 0) + 1
    print(json.dumps(counts))


if __name__ == "__main__":
    main()

"""Reads an MCAP file with the reference Python reader (PyPI `mcap`) and prints, as JSON,
its channels (topic, message encoding, schema name, schema encoding), the messages per
topic and whether the file ended before its summary. A complete file is read twice: through
its summary and index (make_reader), and record by record (StreamReader); both must agree.
A file cut short (a killed writer) is read record by record up to its last whole record.

    python3 mcap_count.py FILE.mcap
"""

import json
import sys

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader


def stream_counts(path):
    """Channels and message counts by reading every record in order."""
    schemas, channels, counts = {}, {}, {}
    complete = False
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    topic = channels[record.channel_id].topic
                    counts[topic] = counts.get(topic, 0) + 1
                elif isinstance(record, Footer):
                    complete = True
        except (McapError, EOFError, ValueError) as e:
            if complete:
                raise
            print(f"read to the last whole record: {e!r}", file=sys.stderr)
    described = {
        c.topic: {
            "message_encoding": c.message_encoding,
            "schema": schemas[c.schema_id].name if c.schema_id in schemas else "",
            "schema_encoding": schemas[c.schema_id].encoding if c.schema_id in schemas else "",
        }
        for c in channels.values()
    }
    return described, counts, complete


def indexed_counts(path):
    """Message counts through the summary's statistics and the indexed reader."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        stats = {
            summary.channels[cid].topic: n
            for cid, n in summary.statistics.channel_message_counts.items()
        }
        counted = {}
        for _schema, channel, _message in reader.iter_messages():
            counted[channel.topic] = counted.get(channel.topic, 0) + 1
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = sorted(a.name for a in reader.iter_attachments())
    return stats, counted, metadata, attachments


def main():
    path = sys.argv[1]
    channels, counts, complete = stream_counts(path)
    out = {"channels": channels, "messages": counts, "complete": complete}
    if complete:
        stats, counted, metadata, attachments = indexed_counts(path)
        if stats != counts or counted != counts:
            sys.exit(f"readers disagree: stream {counts}, statistics {stats}, indexed {counted}")
        out["metadata"] = sorted(metadata)
        out["attachments"] = attachments
    print(json.dumps(out))


if __name__ == "__main__":
    main()

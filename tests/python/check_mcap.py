"""Reads an episode recording with the reference Python `mcap` reader and prints, as JSON,
the topics with their schema names, encodings and message counts, and the episode metadata.
Used by tests/demos.rs to check that files written by kt are standard MCAP."""
import json
import sys

from mcap.reader import make_reader


def main(path):
    topics = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            entry = topics.setdefault(
                channel.topic,
                {
                    "schema": schema.name if schema else None,
                    "schema_encoding": schema.encoding if schema else None,
                    "message_encoding": channel.message_encoding,
                    "count": 0,
                },
            )
            entry["count"] += 1
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        summary = reader.get_summary()
        stats = summary.statistics.message_count if summary and summary.statistics else None
    print(json.dumps({"topics": topics, "metadata": metadata, "message_count": stats}, sort_keys=True))


if __name__ == "__main__":
    main(sys.argv[1])

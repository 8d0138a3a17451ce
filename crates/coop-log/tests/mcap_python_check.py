#!/usr/bin/env python3
"""Independent check of a coop MCAP log with the official Python `mcap` package.

Usage: mcap_python_check.py FILE.mcap

Reads FILE three ways and cross-checks them:
  1. the summary section (statistics, chunk indexes, attachment and metadata indexes),
  2. the indexed (seeking) reader, which reaches messages through the chunk indexes,
  3. the linear stream reader with CRC validation, which reads every record in file order.
Chunk and data-section CRCs are validated when the file has them (coop-log writes them only
with LoggerOptions::chunk_crcs); the report says whether every chunk had one.
Every message must be valid JSON on a "json" channel with a "jsonschema" schema whose text is
valid JSON. Prints a JSON report on stdout; exits 1 with a message on stderr on any mismatch.
"""

import json
import sys
from collections import Counter

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Attachment, Message, Metadata


def fail(msg):
    print(f"mcap_python_check: {msg}", file=sys.stderr)
    sys.exit(1)


def _chunk_crc(f, chunk_index):
    """The uncompressed CRC stored in a chunk's header (0: none was written)."""
    import struct
    pos = f.tell()
    # Chunk record: opcode (1), length (8), message start/end time (8+8), uncompressed size (8),
    # uncompressed CRC (4).
    f.seek(chunk_index.chunk_start_offset + 1 + 8 + 8 + 8 + 8)
    (crc,) = struct.unpack("<I", f.read(4))
    f.seek(pos)
    return crc


def main(path):
    import mcap

    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        summary = reader.get_summary()
        if summary is None:
            fail("no summary section")
        stats = summary.statistics
        if stats is None:
            fail("no statistics record in the summary")
        if not summary.chunk_indexes:
            fail("no chunk indexes in the summary")
        chunk_crcs_checked = all(
            _chunk_crc(f, ci) != 0 for ci in summary.chunk_indexes
        )
        if len(summary.chunk_indexes) != stats.chunk_count:
            fail(f"{len(summary.chunk_indexes)} chunk indexes but statistics say {stats.chunk_count}")
        topics = {cid: ch.topic for cid, ch in summary.channels.items()}
        schemas = {}
        for cid, ch in summary.channels.items():
            if ch.message_encoding != "json":
                fail(f"{ch.topic}: message encoding {ch.message_encoding!r}, expected 'json'")
            schema = summary.schemas.get(ch.schema_id)
            if schema is None:
                fail(f"{ch.topic}: no schema")
            if schema.encoding != "jsonschema":
                fail(f"{ch.topic}: schema encoding {schema.encoding!r}, expected 'jsonschema'")
            try:
                json.loads(schema.data)
            except ValueError as e:
                fail(f"{ch.topic}: schema {schema.name} is not valid JSON: {e}")
            schemas[ch.topic] = schema.name
        statistics_counts = {topics[cid]: n for cid, n in stats.channel_message_counts.items()}

        indexed = Counter()
        last_time = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            indexed[channel.topic] += 1
            try:
                json.loads(message.data)
            except ValueError as e:
                fail(f"{channel.topic}: message at {message.log_time} ns is not valid JSON: {e}")
            if message.log_time < last_time.get(channel.topic, 0):
                fail(f"{channel.topic}: log times go backwards")
            last_time[channel.topic] = message.log_time

        attachments = [
            {"name": a.name, "media_type": a.media_type, "size": len(a.data)}
            for a in reader.iter_attachments()
        ]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        if len(attachments) != stats.attachment_count:
            fail(f"{len(attachments)} attachments but statistics say {stats.attachment_count}")
        if len(metadata) != stats.metadata_count:
            fail(f"{len(metadata)} metadata records but statistics say {stats.metadata_count}")

    with open(path, "rb") as f:
        streamed = Counter()
        stream_channels = {}
        n_attach = n_meta = 0
        for record in StreamReader(f, skip_magic=False, emit_chunks=False, validate_crcs=True).records:
            kind = type(record).__name__
            if kind == "Channel":
                stream_channels[record.id] = record.topic
            elif isinstance(record, Message):
                streamed[stream_channels[record.channel_id]] += 1
            elif isinstance(record, Attachment):
                n_attach += 1
            elif isinstance(record, Metadata):
                n_meta += 1

    indexed = dict(indexed)
    streamed = dict(streamed)
    if indexed != statistics_counts:
        fail(f"indexed counts {indexed} differ from the statistics {statistics_counts}")
    if streamed != statistics_counts:
        fail(f"streamed counts {streamed} differ from the statistics {statistics_counts}")
    if sum(indexed.values()) != stats.message_count:
        fail(f"{sum(indexed.values())} messages but statistics say {stats.message_count}")
    if n_attach != len(attachments) or n_meta != len(metadata):
        fail("the stream reader found a different number of attachments or metadata records")

    print(json.dumps({
        "mcap_version": getattr(mcap, "__version__", "unknown"),
        "library": header.library,
        "profile": header.profile,
        "message_count": stats.message_count,
        "chunk_count": stats.chunk_count,
        "chunk_crcs_checked": chunk_crcs_checked,
        "counts": indexed,
        "schemas": schemas,
        "attachments": attachments,
        "metadata": metadata,
    }, sort_keys=True))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        fail("usage: mcap_python_check.py FILE.mcap")
    main(sys.argv[1])

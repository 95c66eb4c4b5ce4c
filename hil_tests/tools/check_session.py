#!/usr/bin/env python3
"""Independent check of a sonotrack session file (MCAP, ros2 profile) by the reference readers.

The tests run this on the files our code writes (shared/src/session/tests.rs,
edge/tests/process.rs, edge/tests/refine.rs, edge/tests/run_graph.rs,
hil_tests/tests/simulator.rs) so that the format is judged by code nobody here wrote: the
`mcap` package reads the container and `mcap-ros2-support` decodes every CDR message from the
`ros2msg` schema stored in the file (both installed by scripts/bootstrap.sh).

    check_session.py FILE.mcap [--require TOPIC [TOPIC ...]] [--json]

What counts as a failure (exit status 1):
  * the file cannot be opened or read to its end (bad magic, truncation, a chunk CRC mismatch);
  * the file has no summary section, or its statistics disagree with the messages in it;
  * reading through the summary's index and reading the file front to back give different
    message counts for a channel;
  * a channel whose messages cannot be decoded as ROS 2 CDR from a ros2msg schema (no schema,
    another encoding, a schema that does not parse), or any single message that does not decode;
  * a topic named after --require that has no message.

Per topic it prints the message count, the schema and encodings, and the range of the messages'
`header.stamp`; a topic whose header stamps go backwards in file order is marked NOT MONOTONIC
(a note, not a failure: a stream written with a declared lag may do that on purpose). The last
line always reads `N messages on M topics, F failures`; with --json the same facts are printed
as one JSON object instead. Exit status: 0 when every check passed, 1 when one failed, 2 when the
readers are not installed or the command line is wrong.
"""

import argparse
import json
import sys

try:
    from mcap.reader import NonSeekingReader, SeekingReader
    from mcap_ros2.decoder import DecoderFactory
except ImportError as missing:
    print(
        f"check_session.py: the reference readers are not installed ({missing}); "
        "run scripts/bootstrap.sh or: python3 -m pip install mcap mcap-ros2-support",
        file=sys.stderr,
    )
    sys.exit(2)


class Topic:
    """What was seen on one topic while reading the file front to back."""

    def __init__(self, channel, schema):
        self.schema = schema.name if schema is not None else None
        self.schema_encoding = schema.encoding if schema is not None else None
        self.message_encoding = channel.message_encoding
        self.messages = 0
        self.undecodable = 0  # messages not decoded, for whatever reason
        self.decode_errors = 0  # messages the channel's decoder refused
        self.first_stamp = None
        self.last_stamp = None
        self.backwards = 0

    def stamp(self, ns):
        if self.last_stamp is not None and ns < self.last_stamp:
            self.backwards += 1
        if self.first_stamp is None:
            self.first_stamp = ns
        self.last_stamp = ns

    def as_dict(self):
        return {
            "messages": self.messages,
            "schema": self.schema,
            "schema_encoding": self.schema_encoding,
            "message_encoding": self.message_encoding,
            "undecodable": self.undecodable,
            "first_stamp_ns": self.first_stamp,
            "last_stamp_ns": self.last_stamp,
            "stamps_monotonic": self.backwards == 0,
        }


def header_stamp_ns(decoded):
    """The message's header.stamp in nanoseconds, or None for a type without a header."""
    header = getattr(decoded, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is None:
        return None
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def read_front_to_back(path, failures):
    """Decodes every message in file order; returns (topics, messages per channel id)."""
    topics = {}
    per_channel = {}
    decoders = {}  # channel id -> decoding function, or None when the channel cannot be decoded
    factory = DecoderFactory()
    with open(path, "rb") as stream:
        reader = NonSeekingReader(stream, validate_crcs=True)
        records = reader.iter_messages()
        while True:
            try:
                schema, channel, message = next(records)
            except StopIteration:
                break
            except Exception as e:
                done = sum(per_channel.values())
                failures.append(f"reading the file stopped after {done} messages: {type(e).__name__}: {e}")
                break
            topic = topics.get(channel.topic)
            if topic is None:
                topic = topics[channel.topic] = Topic(channel, schema)
            topic.messages += 1
            per_channel[channel.id] = per_channel.get(channel.id, 0) + 1

            if channel.id not in decoders:
                decoders[channel.id] = channel_decoder(factory, channel, schema, failures)
            decode = decoders[channel.id]
            if decode is None:
                topic.undecodable += 1
                continue
            try:
                decoded = decode(message.data)
            except Exception as e:
                if topic.decode_errors == 0:
                    failures.append(
                        f"{channel.topic}: message at log time {message.log_time} does not decode "
                        f"as {schema.name}: {type(e).__name__}: {e}"
                    )
                topic.decode_errors += 1
                topic.undecodable += 1
                continue
            ns = header_stamp_ns(decoded)
            if ns is not None:
                topic.stamp(ns)
    for name, topic in topics.items():
        if topic.decode_errors > 1:
            failures.append(f"{name}: {topic.decode_errors} of {topic.messages} messages do not decode")
    return topics, per_channel


def channel_decoder(factory, channel, schema, failures):
    if schema is None:
        failures.append(f"{channel.topic}: channel {channel.id} has no schema")
        return None
    if channel.message_encoding != "cdr" or schema.encoding != "ros2msg":
        failures.append(
            f"{channel.topic}: message encoding {channel.message_encoding!r} with schema encoding "
            f"{schema.encoding!r}, not cdr with ros2msg"
        )
        return None
    try:
        decode = factory.decoder_for(channel.message_encoding, schema)
    except Exception as e:
        failures.append(f"{channel.topic}: schema {schema.name} does not parse: {type(e).__name__}: {e}")
        return None
    if decode is None:
        failures.append(f"{channel.topic}: the ROS 2 decoder does not take schema {schema.name}")
    return decode


def read_through_summary(path, per_channel, failures):
    """Checks the summary section against the front-to-back read; returns attachment notes."""
    attachments = []
    with open(path, "rb") as stream:
        reader = SeekingReader(stream, validate_crcs=True)
        try:
            summary = reader.get_summary()
        except Exception as e:
            failures.append(f"the summary section does not read: {type(e).__name__}: {e}")
            return attachments
        if summary is None:
            failures.append("no summary section (the writer did not finish the file)")
            return attachments

        stats = summary.statistics
        if stats is None:
            failures.append("the summary has no statistics record")
        else:
            seen = sum(per_channel.values())
            if stats.message_count != seen:
                failures.append(f"the statistics count {stats.message_count} messages, the file holds {seen}")
            for cid, n in sorted(stats.channel_message_counts.items()):
                if per_channel.get(cid, 0) != n:
                    topic = summary.channels[cid].topic if cid in summary.channels else f"channel {cid}"
                    failures.append(f"{topic}: the statistics count {n} messages, the file holds {per_channel.get(cid, 0)}")

        indexed = {}
        try:
            for _, channel, _ in reader.iter_messages(log_time_order=True):
                indexed[channel.id] = indexed.get(channel.id, 0) + 1
        except Exception as e:
            failures.append(f"reading through the chunk index failed: {type(e).__name__}: {e}")
        else:
            for cid in sorted(set(indexed) | set(per_channel)):
                if indexed.get(cid, 0) != per_channel.get(cid, 0):
                    topic = summary.channels[cid].topic if cid in summary.channels else f"channel {cid}"
                    failures.append(
                        f"{topic}: {indexed.get(cid, 0)} messages through the index, "
                        f"{per_channel.get(cid, 0)} front to back"
                    )

        try:
            for a in reader.iter_attachments():
                attachments.append({"name": a.name, "media_type": a.media_type, "bytes": len(a.data)})
        except Exception as e:
            failures.append(f"the attachments do not read: {type(e).__name__}: {e}")
    return attachments


def main():
    parser = argparse.ArgumentParser(description="Check an MCAP session with the reference readers.")
    parser.add_argument("file", help="the .mcap file")
    parser.add_argument(
        "--require", nargs="+", action="extend", default=[], metavar="TOPIC",
        help="topics that must carry at least one message (may be repeated)",
    )
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    args = parser.parse_args()

    failures = []
    try:
        topics, per_channel = read_front_to_back(args.file, failures)
        attachments = read_through_summary(args.file, per_channel, failures)
    except OSError as e:
        topics, attachments = {}, []
        failures.append(f"cannot read {args.file}: {e}")

    for name in args.require:
        if name not in topics:
            failures.append(f"required topic {name} has no message")

    total = sum(t.messages for t in topics.values())
    if args.json:
        print(json.dumps({
            "file": args.file,
            "messages": total,
            "topics": {name: t.as_dict() for name, t in sorted(topics.items())},
            "attachments": attachments,
            "failures": failures,
        }, indent=2))
    else:
        print(f"{args.file}:")
        for name, t in sorted(topics.items()):
            stamps = "no header" if t.first_stamp is None else f"header stamps {t.first_stamp}..{t.last_stamp} ns"
            line = f"  {name}: {t.messages} x {t.schema} ({t.message_encoding}/{t.schema_encoding}), {stamps}"
            if t.backwards:
                line += f", NOT MONOTONIC ({t.backwards} steps back)"
            if t.undecodable:
                line += f", {t.undecodable} undecodable"
            print(line)
        for a in attachments:
            print(f"  attachment {a['name']} ({a['media_type']}, {a['bytes']} bytes)")
        for f in failures:
            print(f"FAIL: {f}")
        print(f"{total} messages on {len(topics)} topics, {len(failures)} failures")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
